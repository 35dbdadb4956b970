"""Filter time per step on the numpy path (kernels off), single thread.

    MULTISEEK_THREADS=1 OMP_NUM_THREADS=1 PYTHONPATH=$PWD \
        python benchmarks/mcmc_move/timing.py --seeds 5 --variants plain mcmc_tr_h0.7_j0.4 --out F

Rows: ``original`` (the unmodified ParticleBelief.advance: predict, update, resample and the
summaries, numpy passes), ``plain`` (MCMCParticleBelief, separate calls, no move) and each
variant (plus the MCMC move alone). Same episodes (circle, patrol, seeds 10,000+), interleaved
per seed, one repeat each.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import belief_study  # noqa: E402
import mcmc_pf  # noqa: E402
from run import parse  # noqa: E402

import multiseek.sim  # noqa: E402
from multiseek.belief import kernels  # noqa: E402
from multiseek.belief.particle import ParticleBelief  # noqa: E402

ORIG = {"s": 0.0, "steps": 0}


class TimedOriginal(ParticleBelief):
    def advance(self, *a, **k):
        t0 = time.perf_counter()
        out = super().advance(*a, **k)
        ORIG["s"] += time.perf_counter() - t0
        ORIG["steps"] += 1
        return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--target", default="patrol")
    ap.add_argument("--variants", nargs="+", required=True)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    kernels.set_enabled(False)
    names = ["original", *args.variants]
    acc = {n: {"step_s": 0.0, "mcmc_s": 0.0, "steps": 0} for n in names}
    for seed in range(10_000, 10_000 + args.seeds):
        for name in names:
            if name == "original":
                multiseek.sim.ParticleBelief = TimedOriginal
                ORIG["s"], ORIG["steps"] = 0.0, 0
                belief_study.episodes("circle", args.target, range(seed, seed + 1), overrides={})
                acc[name]["step_s"] += ORIG["s"]
                acc[name]["steps"] += ORIG["steps"]
                continue
            mcmc_pf.install()
            setting, overrides = parse(name)
            mcmc_pf.SETTING = setting
            mcmc_pf.reset_times()
            belief_study.episodes("circle", args.target, range(seed, seed + 1), overrides=overrides)
            acc[name]["step_s"] += mcmc_pf.TIMES["step_s"]
            acc[name]["mcmc_s"] += mcmc_pf.TIMES["mcmc_s"]
            acc[name]["steps"] += mcmc_pf.TIMES["steps"]
    result = {
        n: {
            "step_us": 1e6 * a["step_s"] / a["steps"],
            "mcmc_us": 1e6 * a["mcmc_s"] / a["steps"],
            "steps": a["steps"],
        }
        for n, a in acc.items()
    }
    result["_note"] = {"kernels": "disabled (numpy path)", "threads": 1, "target": args.target}
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    for n, r in result.items():
        if not n.startswith("_"):
            print(
                f"{n:22s} step {r['step_us']:8.0f} us  mcmc {r['mcmc_us']:8.0f} us  ({r['steps']})"
            )


if __name__ == "__main__":
    main()
