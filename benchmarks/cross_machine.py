"""The same ``multiseek compare`` run on two machines, episode by episode.

numpy dispatches its vectorised ``log``/``sin``/``cos``/``exp``/``arctan2`` loops by CPU (AVX-512,
AVX2, baseline), and those loops round some results differently, so the same seeds give other
bits on another CPU, and the particle filter's resampling turns a last-bit difference into
another episode. This prints, for every controller in both files, each machine's mean settled
error and collision share, the mean of the paired differences (B - A, the same seeds) with its
95 % interval, and how many episodes came out identical::

    python benchmarks/cross_machine.py docs/compare_patrol.json \
        benchmarks/results/compare_patrol_amd_epyc.json \
        [--json benchmarks/results/cross_machine.json]
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np
from _common import paired_difference
from rich.console import Console
from rich.table import Table

from multiseek.metrics import mean_interval

FIGURES = ("tracking_error_settled", "collision_rate")


def episodes_by_seed(result: dict[str, Any]) -> dict[int, dict[str, Any]]:
    """``per_episode`` records of one controller, keyed by seed."""
    return {int(record["seed"]): record for record in result["per_episode"]}


def compare(a: dict[str, Any], b: dict[str, Any]) -> list[dict[str, Any]]:
    """One row per controller present in both ``results``: means, paired differences over the
    shared seeds, and the share of episodes identical in every figure but ``decision_ms``."""
    rows = []
    for name, result_a in a["results"].items():
        result_b = b["results"].get(name)
        if result_b is None or "per_episode" not in result_a or "per_episode" not in result_b:
            continue
        first, second = episodes_by_seed(result_a), episodes_by_seed(result_b)
        seeds = sorted(set(first) & set(second))
        row: dict[str, Any] = {"controller": name, "episodes": len(seeds)}
        for figure in FIGURES:
            x = np.array([first[s][figure] for s in seeds], dtype=np.float64)
            y = np.array([second[s][figure] for s in seeds], dtype=np.float64)
            row[f"{figure}_a"] = _interval(x)
            row[f"{figure}_b"] = _interval(y)
            mean, half = paired_difference(y, x)
            row[f"{figure}_b_minus_a"] = [mean, mean - half, mean + half]
        row["identical_episodes"] = sum(
            {k: v for k, v in first[s].items() if k != "decision_ms"}
            == {k: v for k, v in second[s].items() if k != "decision_ms"}
            for s in seeds
        )
        rows.append(row)
    return rows


def _interval(values: np.ndarray) -> list[float]:
    """``[mean, low, high]``: the mean and its 95 % interval (``metrics.mean_interval``)."""
    summary = mean_interval(values)
    if summary.mean is None or summary.ci95 is None:
        raise ValueError(f"need at least two episodes, got {len(values)}")
    return [summary.mean, *summary.ci95]


def _cell(interval: list[float], scale: float = 1.0, digits: int = 2) -> str:
    mean, low, high = (scale * v for v in interval)
    return f"{mean:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", help="compare JSON of machine A")
    parser.add_argument("b", help="compare JSON of machine B (the same seeds)")
    parser.add_argument("--json", help="write the rows here")
    args = parser.parse_args()
    with open(args.a) as fa, open(args.b) as fb:
        a, b = json.load(fa), json.load(fb)
    rows = compare(a, b)
    table = Table(title=f"B - A: {args.b} - {args.a} (paired by seed, 95 % intervals)")
    for column in ("controller", "settled A (m)", "settled B (m)", "B - A (m)", "coll. B - A (%)"):
        table.add_column(column)
    table.add_column("identical", justify="right")
    for row in rows:
        table.add_row(
            row["controller"],
            _cell(row["tracking_error_settled_a"]),
            _cell(row["tracking_error_settled_b"]),
            _cell(row["tracking_error_settled_b_minus_a"]),
            _cell(row["collision_rate_b_minus_a"], 100.0),
            f"{row['identical_episodes']} / {row['episodes']}",
        )
    Console().print(table)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"a": args.a, "b": args.b, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
