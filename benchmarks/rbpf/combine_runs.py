"""Join filter runs of the evaluation seeds run in pieces into one file of ``runs``, for
``merge_evaluation.py``: each input is a ``benchmarks/rbpf/run.py --out`` JSON (``runs`` at the
top, each run with ``seeds: [first, count]``) or a ``belief_study.py evaluation --out
--section S`` JSON (``S`` holding ``seeds`` and ``runs``). The pieces of one controller/target
and filter are put in the order of their first seed and must cover consecutive seeds from 0.

    PYTHONPATH=$PWD python benchmarks/rbpf/combine_runs.py [--only F1,F2] OUT.json IN.json ...

``--only`` keeps those filters' runs only.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

#: per-episode lists of a run
EPISODE_KEYS = ("per_episode", "resets", "nees_in_bounds")


def pieces(path: Path) -> list[tuple[str, str, int, dict[str, Any]]]:
    """``(key, filter, first seed, run)`` of every run in the file at ``path``."""
    doc = json.loads(path.read_text())
    out = []
    if "runs" in doc:
        for key, runs in doc["runs"].items():
            for name, run in runs.items():
                out.append((key, name, int(run.get("seeds", [0])[0]), run))
        return out
    for section in doc.values():
        first = int(section["seeds"].get("first", 0))
        for key, runs in section["runs"].items():
            for name, run in runs.items():
                out.append((key, name, first, run))
    return out


def combine(
    paths: list[Path], only: set[str] | None = None
) -> dict[str, dict[str, dict[str, Any]]]:
    """The runs of ``paths`` (of the filters ``only``, all when None) joined by
    controller/target and filter (a ValueError where the pieces leave a gap or overlap)."""
    grouped: dict[tuple[str, str], list[tuple[int, dict[str, Any]]]] = {}
    for path in paths:
        for key, name, first, run in pieces(path):
            if only is not None and name not in only:
                continue
            grouped.setdefault((key, name), []).append((first, run))
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for (key, name), parts in grouped.items():
        parts.sort(key=lambda p: p[0])
        joined: dict[str, Any] = {k: [] for k in EPISODE_KEYS if k in parts[0][1]}
        next_seed, wall = 0, 0.0
        for first, run in parts:
            if first != next_seed:
                raise ValueError(f"{key} {name}: a piece starts at seed {first}, not {next_seed}")
            for k in joined:
                joined[k].extend(run[k])
            next_seed += len(run["per_episode"])
            wall += float(run.get("wall_s", 0.0))
        machines = {run.get("machine") for _, run in parts}
        if len(machines) != 1:
            raise ValueError(f"{key} {name}: pieces from more than one machine: {machines}")
        joined.update(
            wall_s=wall,
            machine=machines.pop(),
            date=max(str(run.get("date", "")) for _, run in parts),
            seeds=[0, next_seed],
        )
        out.setdefault(key, {})[name] = joined
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description="Join filter runs of the evaluation seeds run in pieces into one file."
    )
    parser.add_argument("--only", metavar="F1,F2", help="keep those filters' runs only")
    parser.add_argument("out", type=Path, metavar="OUT.json", help="the joined runs")
    parser.add_argument("inputs", type=Path, nargs="+", metavar="IN.json", help="the pieces")
    args = parser.parse_args(argv)
    only = None if args.only is None else set(args.only.split(","))
    runs = combine(args.inputs, only)
    args.out.write_text(json.dumps({"runs": runs}, indent=1) + "\n")
    for key, by_filter in runs.items():
        for name, run in by_filter.items():
            print(f"{key} {name}: {run['seeds'][1]} episodes ({run['machine']})")


if __name__ == "__main__":
    main()
