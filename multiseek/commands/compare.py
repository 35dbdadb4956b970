"""``multiseek compare``: every controller on the same episodes (SPEC 7)."""

from __future__ import annotations

import argparse

from multiseek.commands.common import positive_int, print_table, writable_path, write_json

DEFAULT_CONTROLLERS = ("hover", "random", "circle", "greedy", "mpc", "dqn", "ddpg", "td3")


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from multiseek.config import TARGET_MOTIONS

    p = sub.add_parser("compare", help="compare seekers on common episodes")
    p.add_argument(
        "--controllers",
        default=None,
        help="comma-separated names (default: every one of "
        f"{','.join(DEFAULT_CONTROLLERS)} that is available)",
    )
    p.add_argument("--episodes", type=positive_int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--target", default="patrol", choices=[*TARGET_MOTIONS, "evasive"])
    p.add_argument("--n-seekers", type=positive_int, default=1)
    p.add_argument("--workers", type=positive_int, default=None)
    p.add_argument("--no-floor", action="store_true", help="skip the optimised floor row")
    p.add_argument("--json", metavar="PATH")
    p.add_argument("--plot", metavar="PATH")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from baselines.base import available
    from baselines.evaluate import build_controller, compare, plot, table_rows
    from baselines.render_episode import scenario

    json_path = writable_path(args.json, "--json")
    plot_path = writable_path(args.plot, "--plot")
    config = scenario(args.target, args.n_seekers)
    if args.controllers is None:
        names = []
        for name in DEFAULT_CONTROLLERS:
            if name not in available():
                continue
            try:
                build_controller(name, config)
            except ValueError as err:
                print(f"skipping {name}: {err}")
                continue
            names.append(name)
    else:
        names = [n.strip() for n in args.controllers.split(",") if n.strip()]
    result = compare(
        names,
        episodes=args.episodes,
        seed=args.seed,
        target=args.target,
        n_seekers=args.n_seekers,
        workers=args.workers,
        floor=not args.no_floor,
        config=config,
    )
    columns, rows = table_rows(result)
    print_table(
        f"multiseek compare: {args.episodes} episodes, {args.target} target, seed {args.seed}",
        columns,
        rows,
    )
    write_json(json_path, result.to_json())
    if plot_path is not None:
        plot(result, plot_path)
        print(f"wrote {plot_path}")
    return 0
