"""Put the evaluation runs of this machine (seeds 0-99) into docs/belief_study.json's
``evaluation`` section, which docs/belief.md's table reads.

The runs are what ``belief_study.py evaluation`` computes for those filters (the same
``belief_study.episodes`` on the same seeds): ``default_2k`` (the Rao-Blackwellised default,
``rao_blackwellised_2k`` there), ``regularised_2k`` (the default before) and circle's
``bootstrap_50k`` (``benchmarks/rbpf/run.py --evaluation``: ``evaluation_circle.json``,
``evaluation_greedy.json``, 2026-12-22); the bootstrap filter at 2,000 and 10,000 particles
(``evaluation_bootstrap.json``) and greedy's 50,000-particle reference
(``evaluation_greedy50k.json``, about 25 s an episode), both joined from pieces by
``combine_runs.py`` (2026-12-23). A run no file replaces is kept from the run of 2026-12-15 on
the Intel machine and stamped so. Every run names its machine.

    PYTHONPATH=$PWD python benchmarks/rbpf/merge_evaluation.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import belief_study  # noqa: E402

from multiseek.benchmark import machine  # noqa: E402
from multiseek.config import ScenarioConfig  # noqa: E402

STUDY = ROOT / "benchmarks" / "results" / "rbpf"
EARLIER = "Intel Xeon (AVX-512), 2 cores, 2026-12-15 (the run before this change)"
NAMES = {"rao_blackwellised_2k": "default_2k", "regularised_2k": "regularised_2k"}
#: the runs of this machine, in the order they are put in (a later file's run replaces an
#: earlier one's)
SOURCES = (
    "evaluation_circle.json",
    "evaluation_greedy.json",
    "evaluation_bootstrap.json",
    "evaluation_greedy50k.json",
)


def main() -> None:
    path = ROOT / "docs" / "belief_study.json"
    doc = json.loads(path.read_text())
    section = doc["evaluation"]
    here = machine()
    for runs in section["runs"].values():
        if "regularised_2k" not in runs and "machine" not in runs.get("default_2k", {}):
            runs.pop("default_2k", None)  # the regularised filter's run of 2026-12-15
        for run in runs.values():
            run.setdefault("machine", EARLIER)
    for name in SOURCES:
        if not (STUDY / name).exists():
            print(f"{name}: not there, its runs are kept as they are")
            continue
        new = json.loads((STUDY / name).read_text())["runs"]
        for key, runs in new.items():
            target = section["runs"][key]
            for source, run in runs.items():
                label = NAMES.get(source, source)
                if source.startswith("bootstrap_") or source in NAMES:
                    target[label] = {**run, "machine": run.get("machine", here)}
    order = ["default_2k", "regularised_2k", "bootstrap_2k", "bootstrap_10k", "bootstrap_50k"]
    threshold = ScenarioConfig().localize_threshold
    for key in section["runs"]:
        runs = section["runs"][key]
        section["runs"][key] = {n: runs[n] for n in order if n in runs}
        section["summary"][key] = belief_study.summary(section["runs"][key], threshold)
    path.write_text(json.dumps(doc, indent=1) + "\n")
    print(belief_study.filter_table(section["summary"]))


if __name__ == "__main__":
    main()
