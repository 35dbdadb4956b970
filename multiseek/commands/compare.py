"""``multiseek compare``: every controller on the same episodes (SPEC 7).

Every argument is checked before the first episode (unknown or unavailable controllers, counts
that are not positive, an unknown target, output paths that cannot be written), each failure a
one-line message and exit status 2.
"""

from __future__ import annotations

import argparse

from multiseek.commands import common

TARGETS_HELP = (
    "patrol|patrol_random|constant_velocity|stationary|waypoints|flee|zigzag|regular_prior|evasive"
)


def add_parser(new_parser: common.NewParser) -> None:
    p = new_parser(
        "compare",
        help="compare seekers on common episodes",
        parents=[
            *common.evaluation_flags(
                "write the comparison as JSON", "a figure file (.png, .pdf, .svg, ...)"
            ),
            common.action_mode_flag(),
        ],
    )
    p.add_argument(
        "--controllers",
        default=None,
        help="comma-separated names, e.g. hover,random,circle,greedy,mpc,dqn,ddpg,td3; "
        "NAME=PATH flies a model file (td3=runs/td3/td3.zip) "
        "(default: every registered controller that can be built)",
    )
    p.add_argument("--target", default="patrol", help=TARGETS_HELP)
    p.add_argument("--n-seekers", type=int, default=1)
    p.add_argument("--workers", type=int, default=None, help="processes (default min(2, cores))")
    p.add_argument(
        "--no-floor",
        action="store_true",
        help="skip the optimised-path geometry row (patrol; knows the true target path)",
    )
    p.add_argument(
        "--vs",
        default=None,
        metavar="NAME",
        help="add each controller's paired differences against controller NAME (95 %% CIs)",
    )
    p.set_defaults(func=run)


def _positive(value: int | None, flag: str) -> None:
    if value is not None and value <= 0:
        raise ValueError(f"{flag} must be a positive integer, got {value}")


def run(args: argparse.Namespace) -> int:
    from baselines.evaluate import (
        TABLE_NOTE,
        buildable_controllers,
        compare,
        paired_table_rows,
        plot,
        table_rows,
    )
    from baselines.render_episode import scenario
    from multiseek.config import TARGET_MOTIONS

    _positive(args.episodes, "--episodes")
    _positive(args.n_seekers, "--n-seekers")
    _positive(args.workers, "--workers")
    if args.target not in (*TARGET_MOTIONS, "evasive"):
        raise ValueError(f"--target must be one of {TARGETS_HELP}, got {args.target!r}")
    json_path = common.writable_path(args.json, "--json")
    plot_path = common.figure_path(args.plot)
    config = scenario(args.target, args.n_seekers, action_mode=args.action_mode)
    if args.controllers is None:
        names, skipped = buildable_controllers(config)
        for reason in skipped.values():
            print(f"skipping: {reason}")
    else:
        names = [n.strip() for n in args.controllers.split(",") if n.strip()]
    if args.vs is not None and args.vs not in names:
        raise ValueError(f"--vs {args.vs!r} is not one of the controllers {names}")
    result = compare(  # checks every controller and the target before the first episode
        names,
        floor=not args.no_floor,
        progress=not args.no_progress,
        config=config,
        **common.flag_values(args, "episodes seed target n_seekers workers"),
    )
    columns, rows = table_rows(result)
    common.print_table(
        f"multiseek compare: {args.episodes} episodes, {args.target} target, seed {args.seed}",
        columns,
        rows,
    )
    print(TABLE_NOTE)
    if args.vs is not None and len(names) > 1:
        columns, rows = paired_table_rows(result, args.vs)
        common.print_table(
            f"paired differences against {args.vs} (mean over seeds [95 % CI, normal approx.])",
            columns,
            rows,
        )
    common.write_json_file(json_path, result.to_json(vs=args.vs))
    if plot_path is not None:
        plot(result, plot_path)
        print(f"wrote {plot_path}")
    return 0
