"""``multiseek render``: one episode of a controller, as a GIF or a PNG strip of frames."""

from __future__ import annotations

import argparse

from multiseek.commands import common


def add_parser(new_parser: common.NewParser) -> None:
    from multiseek.config import TARGET_MOTIONS

    p = new_parser(
        "render",
        help="render an episode of a controller to a GIF or PNG",
        parents=[
            common.seed_flag(0),
            common.out_flag("FILE.gif or FILE.png", required=True),
            common.action_mode_flag(),
        ],
    )
    p.add_argument("--controller", default="circle")
    p.add_argument("--target", default="patrol", choices=[*TARGET_MOTIONS, "evasive"])
    p.add_argument("--n-seekers", type=int, default=1)
    p.add_argument("--frames", type=common.positive_int, default=6, help="frames in a PNG strip")
    p.add_argument("--log", metavar="LOG.csv", help="also write the episode's bearing log")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from baselines.render_episode import render_episode

    out = common.writable_path(args.out, "--out")
    log = common.writable_path(args.log, "--log")
    assert out is not None
    if out.suffix.lower() not in (".gif", ".png"):
        raise ValueError(f"--out must end in .gif or .png, got {args.out!r}")
    info = render_episode(
        out=out,
        log=log,
        **common.flag_values(args, "controller target seed n_seekers frames action_mode"),
    )
    common.print_table(
        f"multiseek render --controller {args.controller} --target {args.target} "
        f"--seed {args.seed}: the episode",
        ["metric", "value"],
        list(info["metrics"].items()),
    )
    print(f"wrote {out} ({info['frames']} frames)")
    if log is not None:
        print(f"wrote the bearing log {log}")
    return 0
