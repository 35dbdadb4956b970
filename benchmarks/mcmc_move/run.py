"""Run MCMC-move variants on the tuning seeds with benchmarks/belief_study.py's harness.

    MULTISEEK_THREADS=1 OMP_NUM_THREADS=1 PYTHONPATH=$PWD \
        python benchmarks/mcmc_move/run.py --seeds 30 --variants mcmc_lik_h0.7 ... --out FILE

Variant names: ``plain`` (the default filter through MCMCParticleBelief's separate calls, no
move), ``mcmc_<accept>_h<H>[_j<J>]``: accept in lik/ss/tr/q, H the MCMC bandwidth factor
(x musso_bandwidth), J the filter's regularisation_bandwidth (default 0.4).
Reference rows (bootstrap_50k, default_2k) are the stored per-seed results of
docs/belief_tuning.json (first N tuning seeds), summarised by belief_study.summary.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import belief_study  # noqa: E402
import mcmc_pf  # noqa: E402

from multiseek.config import ScenarioConfig  # noqa: E402

STORED = ROOT / "docs" / "belief_tuning.json"


def parse(name: str) -> tuple[dict | None, dict]:
    if name == "plain":
        return None, {}
    m = re.fullmatch(r"mcmc_(lik|ss|tr|q)_h([0-9.]+)(?:_j([0-9.]+))?", name)
    if not m:
        raise ValueError(name)
    setting = {"accept": m.group(1), "h": float(m.group(2))}
    overrides = {} if m.group(3) is None else {"regularisation_bandwidth": float(m.group(3))}
    return setting, overrides


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--first", type=int, default=10_000)
    ap.add_argument("--targets", nargs="+", default=["patrol", "constant_velocity"])
    ap.add_argument("--variants", nargs="+", required=True)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    assert args.first >= 10_000
    mcmc_pf.install()
    stored = json.loads(STORED.read_text())["tuning"]["runs"]
    k0 = args.first - 10_000
    seeds = range(args.first, args.first + args.seeds)
    threshold = ScenarioConfig().localize_threshold
    data = json.loads(args.out.read_text()) if args.out.exists() else {"runs": {}, "summary": {}}
    for target in args.targets:
        key = f"circle/{target}"
        runs = data["runs"].setdefault(key, {})
        for ref in ("bootstrap_50k", "default_2k"):
            r = stored[key][ref]
            runs[f"stored_{ref}"] = {
                "per_episode": r["per_episode"][k0 : k0 + args.seeds],
                "resets": r["resets"][k0 : k0 + args.seeds],
            }
        for name in args.variants:
            setting, overrides = parse(name)
            mcmc_pf.SETTING = setting
            mcmc_pf.reset_times()
            run = belief_study.episodes("circle", target, seeds, overrides=overrides, label=name)
            t = mcmc_pf.TIMES
            run["step_us"] = 1e6 * t["step_s"] / max(t["steps"], 1)
            run["mcmc_us"] = 1e6 * t["mcmc_s"] / max(t["steps"], 1)
            run["acceptance"] = t["accepted"] / t["proposed"] if t["proposed"] else None
            run["seeds"] = [seeds.start, seeds.stop]
            runs[name] = run
            summ = belief_study.summary(
                {k: v for k, v in runs.items() if len(v["per_episode"]) == args.seeds},
                threshold,
                "stored_bootstrap_50k",
            )
            data["summary"][key] = summ
            args.out.write_text(json.dumps(data, indent=1) + "\n")
            s = summ[name]
            print(
                f"{target:18s} {name:20s} {s['mean']:.3f} ± {s['ci95']:.3f}  "
                f"diff {s['diff_to_reference']:+.3f} ± {s['diff_ci95']:.3f}  "
                f"rel {100 * s['relative_to_reference']:+.1f} %  lost {s['lost']}  "
                f"acc {run['acceptance']}  {run['wall_s'] / args.seeds:.2f} s/ep",
                flush=True,
            )
            if name == "plain":
                same = np.array_equal(
                    np.array(run["per_episode"]), np.array(runs["stored_default_2k"]["per_episode"])
                )
                print(f"  plain == stored default_2k exactly: {same}", flush=True)


if __name__ == "__main__":
    main()
