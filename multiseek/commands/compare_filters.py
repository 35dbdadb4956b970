"""``multiseek compare-filters``: the particle filters, the EKF and the UKF on the same readings
(SPEC 7)."""

from __future__ import annotations

import argparse

from multiseek.commands.common import positive_int, print_table, writable_path, write_json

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


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from multiseek.config import TARGET_MOTIONS

    p = sub.add_parser(
        "compare-filters",
        help="particle filter vs EKF on the same measurement stream of the same episodes",
    )
    p.add_argument("--controller", default="circle", help="controller flying on the PF estimate")
    p.add_argument("--episodes", type=positive_int, default=50)
    p.add_argument("--seed", type=int, default=0, help="episode k uses seed + k")
    p.add_argument("--target", default="patrol", choices=TARGET_MOTIONS)
    p.add_argument("--n-seekers", type=positive_int, default=1)
    p.add_argument("--json", metavar="PATH", help="write the figures as JSON")
    p.add_argument("--plot", metavar="PATH", help="PNG of the error over time")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from baselines.filter_compare import compare_filters, plot_errors
    from multiseek.config import ScenarioConfig

    json_path = writable_path(args.json, "--json")
    plot_path = writable_path(args.plot, "--plot")
    config = ScenarioConfig(target_motion=args.target, n_seekers=args.n_seekers)
    result = compare_filters(
        controller=args.controller, episodes=args.episodes, seed=args.seed, config=config
    )
    figures = result.results()
    print_table(
        f"compare-filters: {args.controller} controller, {args.target} target, "
        f"{args.episodes} episodes (position NEES, 2 dof, 95 % bounds)",
        ["figure", *figures],
        [(f, *(row[f] for row in figures.values())) for f in FIGURES],
    )
    write_json(json_path, result.to_json())
    if plot_path is not None:
        plot_errors(result, plot_path)
        print(f"wrote {plot_path}")
    if json_path is not None:
        print(f"wrote {json_path}")
    return 0
