"""Rao-Blackwellised particle filter variants against the 50,000-particle bootstrap filter on the
tuning seeds, with benchmarks/belief_study.py's harness (circle; settled error per episode).

    MULTISEEK_THREADS=1 PYTHONPATH=$PWD python benchmarks/rbpf/run.py --seeds 100 \
        --variants regularised_2k bootstrap_50k rb_j0 rb_j0.4 \
        --out benchmarks/results/rbpf/tuning.json

Variant names: ``regularised_2k`` (the default filter until 2026-12-22), ``rao_blackwellised_2k``
(the library's Rao-Blackwellised filter, the default since), ``bootstrap_50k`` (the reference:
the paper's filter at 50,000 particles), ``rb_j<J>[_p<P>][_n<N>][_m0]``: the prototype
``RBParticleBelief`` (rb_pf.py) with Musso's jitter at ``J`` x musso_bandwidth (0: none),
``P0_SCALE = P``, ``N`` particles (2000), ``_m0``: every velocity mean starts at 0;
``temp_t<TAU>[_j<J>][_s<S>]``: ``TemperedParticleBelief`` (tempered_pf.py), ESS threshold
``TAU``, stage jitter ``J`` (0.4), at most ``S`` stages (8).
A variant already in ``--out`` for the same seeds is not rerun. Seeds 10,000 and up, or with
``--evaluation --first 0`` the evaluation seeds, for filters chosen on the tuning seeds.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import belief_study  # noqa: E402
import rb_pf  # noqa: E402
import tempered_pf  # noqa: E402

import multiseek.sim  # noqa: E402
from multiseek.belief.particle import ParticleBelief  # noqa: E402
from multiseek.config import ScenarioConfig  # noqa: E402


def parse(name: str) -> tuple[type, dict]:
    """(filter class, config overrides) of a variant name; sets the prototypes' settings."""
    if name == "regularised_2k":
        return ParticleBelief, {"particle_filter": "regularised"}
    if name == "rao_blackwellised_2k":  # the library's filter (multiseek.belief.particle)
        return ParticleBelief, {"particle_filter": "rao_blackwellised"}
    if name == "bootstrap_50k":
        return ParticleBelief, {"particle_filter": "bootstrap", "n_particles": 50_000}
    m = re.fullmatch(r"temp_t([0-9.]+)(?:_j([0-9.]+))?(?:_s([0-9]+))?", name)
    if m:
        tempered_pf.TAU = float(m.group(1))
        tempered_pf.JITTER = 0.4 if m.group(2) is None else float(m.group(2))
        tempered_pf.MAX_STAGES = 8 if m.group(3) is None else int(m.group(3))
        return tempered_pf.TemperedParticleBelief, {}
    m = re.fullmatch(r"rb_j([0-9.]+)(?:_p([0-9.]+))?(?:_n([0-9]+))?(?:_pn([0-9.]+))?(_m0)?", name)
    if not m:
        raise ValueError(f"unknown variant {name!r}")
    rb_pf.JITTER = float(m.group(1))
    rb_pf.P0_SCALE = 1.0 if m.group(2) is None else float(m.group(2))
    rb_pf.ZERO_MEANS = m.group(5) is not None
    overrides: dict = {}
    if m.group(3):
        overrides["n_particles"] = int(m.group(3))
    if m.group(4):
        overrides["position_noise"] = float(m.group(4))
    return rb_pf.RBParticleBelief, overrides


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--first", type=int, default=10_000)
    ap.add_argument("--controller", default="circle")
    ap.add_argument("--targets", nargs="+", default=["patrol", "constant_velocity"])
    ap.add_argument("--variants", nargs="+", required=True)
    ap.add_argument("--reference", default="bootstrap_50k")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument(
        "--evaluation",
        action="store_true",
        help="evaluation seeds (from --first, 0): for filters already chosen on tuning seeds",
    )
    args = ap.parse_args()
    if args.first < 10_000 and not args.evaluation:
        raise SystemExit("tuning seeds start at 10,000 (--evaluation for seeds 0-99)")
    seeds = range(args.first, args.first + args.seeds)
    threshold = ScenarioConfig().localize_threshold
    args.out.parent.mkdir(parents=True, exist_ok=True)
    data = json.loads(args.out.read_text()) if args.out.exists() else {"runs": {}, "summary": {}}
    for target in args.targets:
        key = f"{args.controller}/{target}"
        runs = data["runs"].setdefault(key, {})
        for name in args.variants:
            if runs.get(name, {}).get("seeds") == [seeds.start, seeds.stop]:
                continue
            cls, overrides = parse(name)
            multiseek.sim.ParticleBelief = cls
            rb_pf.reset_times()
            tempered_pf.reset_times()
            run = belief_study.episodes(
                args.controller, target, seeds, overrides=overrides, nees=True, label=name
            )
            times = {
                rb_pf.RBParticleBelief: rb_pf.TIMES,
                tempered_pf.TemperedParticleBelief: tempered_pf.TIMES,
            }.get(cls)
            if times is not None:
                run["step_us"] = 1e6 * times["step_s"] / max(times["steps"], 1)
                run["times"] = dict(times)
            run["seeds"] = [seeds.start, seeds.stop]
            runs[name] = run
            args.out.write_text(json.dumps(data, indent=1) + "\n")
        done = {k: v for k, v in runs.items() if v.get("seeds") == [seeds.start, seeds.stop]}
        summ = belief_study.summary(done, threshold, args.reference)
        data["summary"][key] = summ
        args.out.write_text(json.dumps(data, indent=1) + "\n")
        for name, s in summ.items():
            rel = s.get("relative_to_reference")
            print(
                f"{target:18s} {name:16s} {s['mean']:.3f} ± {s['ci95']:.3f}  "
                + (
                    f"diff {s['diff_to_reference']:+.3f} ± {s['diff_ci95']:.3f}  "
                    f"rel {100 * rel:+.1f} %  "
                    if rel is not None
                    else ""
                )
                + f"lost {s['lost']}  NEES {s.get('nees_in_bounds', float('nan')):.3f}  "
                f"resets {s['resets']}",
                flush=True,
            )


if __name__ == "__main__":
    main()
