"""Markdown tables of the Rao-Blackwellised filter study (docs/belief.md): each filter's settled
error against the 50,000-particle bootstrap filter on the same seeds (paired difference, 95 %
interval, relative, lost episodes and those the reference keeps).

    python benchmarks/rbpf/table.py benchmarks/results/rbpf/tuning.json [--only a b ...]
    python benchmarks/rbpf/table.py benchmarks/results/rbpf/evaluation_circle.json \
        benchmarks/results/rbpf/evaluation_greedy.json --stored-reference greedy

``--stored-reference CONTROLLER``: that controller's reference rows are the stored
``bootstrap_50k`` per-episode errors of docs/belief_study.json's ``evaluation`` section (the same
seeds 0-99, run on another machine, 2026-12-15: greedy planning on 50,000 particles takes
about 40 s per episode here with a second job running), named ``bootstrap_50k (stored)``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import belief_study  # noqa: E402

from multiseek.config import ScenarioConfig  # noqa: E402

REFERENCE = "bootstrap_50k"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="+", type=Path)
    ap.add_argument("--only", nargs="+", default=None, help="filters to show (and the reference)")
    ap.add_argument("--stored-reference", nargs="*", default=[])
    args = ap.parse_args()
    threshold = ScenarioConfig().localize_threshold
    stored = json.loads((ROOT / "docs" / "belief_study.json").read_text())["evaluation"]["runs"]
    print(
        "| controller | target | filter | settled error (m) | paired diff to the 50k filter "
        "| relative | lost (kept by the 50k filter) | NEES in 95 % bounds |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for path in args.files:
        data = json.loads(path.read_text())
        for key, runs in data["runs"].items():
            controller, target = key.split("/")
            runs = dict(runs)
            if controller in args.stored_reference:
                runs[REFERENCE] = stored[key][REFERENCE]
            names = [n for n in runs if args.only is None or n in args.only or n == REFERENCE]
            summ = belief_study.summary({n: runs[n] for n in names}, threshold, REFERENCE)
            for name in names:
                s = summ[name]
                nees = runs[name].get("nees_in_bounds")
                label = (
                    f"{name} (stored)"
                    if name == REFERENCE and key in stored and (controller in args.stored_reference)
                    else name
                )
                print(
                    f"| {controller} | {target} | {label} | {s['mean']:.3f} ± {s['ci95']:.3f} | "
                    f"{s['diff_to_reference']:+.3f} ± {s['diff_ci95']:.3f} | "
                    f"{100 * s['relative_to_reference']:+.1f} % | {s['lost']} "
                    f"({s['lost_kept_by_reference']}) | "
                    + (f"{np.nanmean(nees):.3f}" if nees else "")
                    + " |"
                )


if __name__ == "__main__":
    main()
