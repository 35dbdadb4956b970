"""How well the Gaussian filters start from their first readings of S seekers: random seekers
(poses anywhere in the 200 m area) and a random static target, one noisy bearing each (the
default 5 degrees), one ``update``; the error and the position NEES of the start (2 is
consistent, 95 % of the episodes under the chi-square bound 5.99).

    PYTHONPATH=$PWD python benchmarks/first_readings.py --trials 1500 --seed 10000

(the closing note of 2026-12-24 compares it with the start before the posterior moments)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from multiseek.belief.ekf import BearingEKF
from multiseek.belief.ukf import BearingUKF
from multiseek.world.sensors import BearingSensor

CHI2_95_2D = 5.991


def trials(filter_class: type, n_seekers: int, count: int, seed: int) -> dict[str, float]:
    """The start's error (m) and NEES over ``count`` random geometries."""
    rng = np.random.default_rng(seed)
    sensor = BearingSensor(np.radians(5.0))
    errors, nees = [], []
    for _ in tqdm(range(count), desc=f"{filter_class.__name__} S={n_seekers}", leave=False):
        seekers = np.concatenate(
            [rng.uniform(0, 200, (n_seekers, 2)), rng.uniform(-np.pi, np.pi, (n_seekers, 1))], 1
        )
        target = np.concatenate([rng.uniform(0, 200, 2), [0.0, 0.0]])
        z = sensor.sample(rng, seekers[None], target[None, None])[0, :, 0]
        f = filter_class()
        f.update(z, seekers)
        e = f.estimate[:2] - target[:2]
        errors.append(float(np.hypot(*e)))
        nees.append(float(e @ np.linalg.solve(f.cov[:2, :2], e)))
    return {
        "mean_error_m": float(np.mean(errors)),
        "median_error_m": float(np.median(errors)),
        "mean_nees": float(np.mean(nees)),
        "within_95": float(np.mean(np.array(nees) <= CHI2_95_2D)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1500)
    parser.add_argument("--seed", type=int, default=10_000)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    rows = []
    for n_seekers in (2, 3):
        for filter_class in (BearingEKF, BearingUKF):
            row = trials(filter_class, n_seekers, args.trials, args.seed)
            rows.append({"filter": filter_class.__name__, "S": n_seekers, **row})
    print("| filter | S | mean error (m) | median (m) | mean NEES | within 95 % |")
    print("|---|---:|---:|---:|---:|---:|")
    for r in rows:
        print(
            f"| {r['filter']} | {r['S']} | {r['mean_error_m']:.1f} | {r['median_error_m']:.1f} "
            f"| {r['mean_nees']:.2f} | {100 * r['within_95']:.1f} % |"
        )
    if args.json is not None:
        args.json.write_text(json.dumps({"trials": args.trials, "seed": args.seed, "rows": rows}))


if __name__ == "__main__":
    main()
