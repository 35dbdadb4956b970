"""``multiseek track LOG.csv``: replay a recorded bearing log through a filter (SPEC 7)."""

from __future__ import annotations

import argparse

from multiseek.commands import common


def add_parser(new_parser: common.NewParser) -> None:
    p = new_parser(
        "track",
        help="replay a bearing log (CSV) through the particle filter, the EKF or the UKF",
        parents=[
            common.seed_flag(None, "particle filter seed (default: the log's)"),
            common.out_flag("write the per-step estimates", metavar="EST.csv"),
            common.plot_flag("PNG of the track"),
            common.json_flag("write the summary as JSON"),
        ],
    )
    p.add_argument("log", metavar="LOG.csv", help="time, seeker_n, seeker_e, heading_deg, ...")
    p.add_argument("--filter", default="particle", choices=("particle", "ekf", "ukf"))
    p.add_argument("--area-size", type=float, default=None, help="metres (default: the log's)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from multiseek.config import ScenarioConfig
    from multiseek.tracklog import plot_track, read_log, replay, write_estimates

    out = common.writable_path(args.out, "--out")
    plot = common.figure_path(args.plot)
    json_path = common.writable_path(args.json, "--json")
    log = read_log(args.log)
    config = log.config or ScenarioConfig()
    if args.area_size is not None:
        config = config.replace(area_size=args.area_size)
    est = replay(log, filter=args.filter, seed=args.seed, config=config)
    summary = est.summary()
    summary["seed"] = est.seed
    summary["readings"] = len(log)
    common.print_table(f"multiseek track {args.log}", ["figure", "value"], list(summary.items()))
    every = max(len(est.time) // 10, 1)
    std = est.std
    err = est.error
    rows: list[list[str | float | None]] = []
    shown = list(range(0, len(est.time), every))[:11]
    if shown[-1] != len(est.time) - 1:
        shown.append(len(est.time) - 1)  # the last row, once
    for k in shown:
        # the log's time as written there (an epoch time keeps its fraction)
        row: list[str | float | None] = [repr(float(est.time[k])), *map(float, est.state[k])]
        row += [float(std[k, 0]), float(std[k, 1])]
        row.append(None if err is None else float(err[k]))
        rows.append(row)
    common.print_table(
        "estimates (m, m/s)",
        ["time", "n", "e", "vn", "ve", "std_n", "std_e", "error"],
        rows,
    )
    if out is not None:
        write_estimates(out, est)
        print(f"wrote {out}")
    if plot is not None:
        plot_track(log, est, plot, area_size=config.area_size)
        print(f"wrote {plot}")
    common.write_json(json_path, summary)
    return 0
