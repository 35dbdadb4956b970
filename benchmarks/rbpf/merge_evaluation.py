"""Put the evaluation runs of seeds 0-99 into docs/belief_study.json's ``evaluation`` section,
which docs/belief.md's table reads: what ``belief_study.py evaluation --seeds 100
--greedy-seeds 100`` computes, run in pieces on one machine (the AMD EPYC with AVX-512,
2026-12-25, after the box margin 0.5 became the default).

The pieces (``benchmarks/results/belief_eval/``, ``belief_study.py evaluation --section
evaluation --out``): ``circle.json``, every filter of ``belief_study.FILTERS`` for circle;
``greedy_2k_10k.json``, every filter but the 50,000-particle reference for greedy. Greedy's
reference (about 10 s an episode), which no margin touches (the bootstrap filter has none), is
the one flown on the same seeds on the same machine the day before the change
(``benchmarks/results/box_margin/evaluation_greedy_{patrol,constant_velocity}.json``, run by
docs/make_results.sh at the time). Those files' other two runs are checked against the pieces
episode for episode: their ``default_2k`` (the margin 0 then) against ``margin0_2k``, and
their ``margin0.5`` against ``default_2k``; a mismatch stops the merge.

    PYTHONPATH=$PWD python benchmarks/rbpf/merge_evaluation.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import belief_study  # noqa: E402

from multiseek.config import ScenarioConfig  # noqa: E402

PIECES = ROOT / "benchmarks" / "results" / "belief_eval"
BOX_MARGIN = ROOT / "benchmarks" / "results" / "box_margin"
#: in a box-margin file, the run of a filter named otherwise in the pieces
RENAMED = {"default_2k": "margin0_2k", "margin0.5": "default_2k"}


def evaluation_of(path: Path) -> dict[str, Any]:
    """The ``evaluation`` section of a ``belief_study.py --out`` file."""
    return json.loads(path.read_text())["evaluation"]


def main() -> None:
    runs: dict[str, dict[str, Any]] = {}
    #: each controller's episode count from its own piece, and the first seed they share
    seeds: dict[str, int] = {}
    firsts: set[int] = set()
    for controller, name in (("circle", "circle.json"), ("greedy", "greedy_2k_10k.json")):
        piece = evaluation_of(PIECES / name)
        seeds[controller] = piece["seeds"][controller]
        firsts.add(piece["seeds"]["first"])
        for key, filters in piece["runs"].items():
            runs.setdefault(key, {}).update(filters)
    if len(firsts) != 1:
        raise SystemExit(f"the pieces start at different seeds: {sorted(firsts)}")
    seeds["first"] = firsts.pop()
    for target in ("patrol", "constant_velocity"):
        key = f"greedy/{target}"
        earlier = evaluation_of(BOX_MARGIN / f"evaluation_greedy_{target}.json")["runs"][key]
        for name, label in RENAMED.items():
            if earlier[name]["per_episode"] != runs[key][label]["per_episode"]:
                raise SystemExit(f"{key}: {name} of the box-margin run is not {label} here")
        runs[key]["bootstrap_50k"] = earlier["bootstrap_50k"]
    threshold = ScenarioConfig().localize_threshold
    summary: dict[str, Any] = {}
    for key in runs:
        runs[key] = {n: runs[key][n] for n in belief_study.FILTERS if n in runs[key]}
        missing = set(belief_study.FILTERS) - set(runs[key])
        if missing:
            raise SystemExit(f"{key}: no run of {sorted(missing)}")
        summary[key] = belief_study.summary(runs[key], threshold)
    belief_study.save("evaluation", {"seeds": seeds, "summary": summary, "runs": runs})
    print(belief_study.filter_table(summary))


if __name__ == "__main__":
    main()
