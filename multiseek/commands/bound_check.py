"""``multiseek bound-check``: controllers on the scenario where the tracking bound holds by
construction (SPEC 7; ``baselines.bound_check``)."""

from __future__ import annotations

import argparse

from multiseek.commands import common


def add_parser(new_parser: common.NewParser) -> None:
    p = new_parser(
        "bound-check",
        help="controllers against a Bayesian tracking bound that holds by construction",
        parents=[*common.evaluation_flags("write the figures as JSON"), common.action_mode_flag()],
    )
    p.add_argument(
        "--controllers",
        default="hover,random,circle",
        help="comma-separated names (default hover,random,circle)",
    )
    p.add_argument(
        "--oracle-particles",
        type=int,
        default=20_000,
        help="particles of the oracle filter (0: no oracle)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from baselines.bound_check import BOUND_CHECK_CONFIG, run_bound_check, table_rows

    if args.episodes is None or args.episodes < 2:
        raise ValueError(f"--episodes must be an integer of at least 2, got {args.episodes}")
    if args.oracle_particles < 0:
        raise ValueError(f"--oracle-particles must be >= 0, got {args.oracle_particles}")
    json_path = common.writable_path(args.json, "--json")
    names = [n.strip() for n in args.controllers.split(",") if n.strip()]
    result = run_bound_check(
        names,
        episodes=args.episodes,
        seed=args.seed,
        config=BOUND_CHECK_CONFIG.replace(action_mode=args.action_mode),
        oracle_particles=args.oracle_particles or None,
        progress=not args.no_progress,
    )
    columns, rows = table_rows(result)
    common.print_table(
        f"multiseek bound-check: {args.episodes} episodes, regular_prior target, seed {args.seed},"
        f" {args.action_mode} actions"
        " (efficiency = RMS error / Bayesian bound; >= 1 up to sampling error)",
        columns,
        rows,
    )
    common.write_json_file(json_path, result.to_json())
    return 0
