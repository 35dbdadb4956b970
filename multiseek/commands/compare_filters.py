"""``multiseek compare-filters``: the particle filters, the EKF and the UKF on the same readings
(SPEC 7)."""

from __future__ import annotations

import argparse

from multiseek.commands import common

FIGURES = (
    "tracking_error",
    "tracking_error_settled",
    "tracking_error_settled_median",
    "nees_in_bounds",
    "nees_median",
    "update_us",
    "resets",
    "episodes_with_reset",
    "lost_episodes",
)


def add_parser(new_parser: common.NewParser) -> None:
    from multiseek.config import TARGET_MOTIONS

    p = new_parser(
        "compare-filters",
        help="the particle filters (default, bootstrap, 50k reference), the EKF and the UKF "
        "on the same readings of the same episodes",
        parents=[
            common.episodes_flag(50),
            common.seed_flag(0, "episode k uses seed + k"),
            common.json_flag("write the figures as JSON"),
            common.plot_flag("PNG of the error over time"),
        ],
    )
    p.add_argument("--controller", default="circle", help="controller flying on the PF estimate")
    p.add_argument("--target", default="patrol", choices=TARGET_MOTIONS)
    p.add_argument("--n-seekers", type=common.positive_int, default=1)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from baselines.filter_compare import compare_filters, plot_errors
    from multiseek.config import ScenarioConfig

    json_path = common.writable_path(args.json, "--json")
    plot_path = common.figure_path(args.plot)
    config = ScenarioConfig(target_motion=args.target, n_seekers=args.n_seekers)
    result = compare_filters(
        controller=args.controller, episodes=args.episodes, seed=args.seed, config=config
    )
    figures = result.results()
    common.print_table(
        f"compare-filters: {args.controller} controller, {args.target} target, "
        f"{args.episodes} episodes (position NEES, 2 dof, 95 % bounds)",
        ["figure", *figures],
        [(f, *(row[f] for row in figures.values())) for f in FIGURES],
    )
    common.write_json(json_path, result.to_json())
    if plot_path is not None:
        plot_errors(result, plot_path)
        print(f"wrote {plot_path}")
    if json_path is not None:
        print(f"wrote {json_path}")
    return 0
