"""What the belief allows a team that holds the best geometry: issue 16's settled-error targets
(two seekers <= 1.0 m, three <= 0.8 m) set against the belief's motion model.

Two figures per team size ``S`` and stand-off ``d`` (metres from the true target):

- ``linear``: ``multiseek.bounds.held_geometry_limit``, the steady state of the Kalman filter
  with the belief's motion model (1 m of position noise a step on top of constant velocity)
  while the seekers hold ``d`` at bearings ``i pi / S`` (``ring_bearings``), on a target with
  no process noise: the filter's mean position error when it has nothing left to search for.
- ``held``: the simulator with the default belief (the 2,000-particle Rao-Blackwellised
  filter), the seekers flown each step to those places around the *true* target (an oracle
  that sees the truth, which no controller does), ``--seeds`` (default 0-99), the patrol and
  constant-velocity targets: the settled error (mean, 95 % interval), collision steps.

    python benchmarks/team_limit.py --json benchmarks/results/team_limit.json

No controller that keeps the safe distance (15 m) can place its seekers better than the
oracle does, so the oracle's settled error at 15 m is what this belief gives the best team.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import LOST_M, seed_range
from numpy.typing import NDArray

from multiseek.benchmark import machine
from multiseek.bounds import bearing_offsets, held_geometry_limit, ring_bearings, ring_offsets
from multiseek.config import ScenarioConfig
from multiseek.metrics import mean_interval
from multiseek.rng import spawn
from multiseek.sim import Simulator
from multiseek.world.sensors import bearing_of

TARGETS = ("patrol", "constant_velocity")


def ring_places(config: ScenarioConfig, targets: NDArray[np.float64], distance: float) -> Any:
    """Seeker places ``(B, S, 2)`` ``distance`` metres from each environment's target ``(B,
    2)``, at ``ring_offsets`` turned so that the ring's middle faces the area's centre (the
    seekers stay inside the area where the target allows)."""
    centre = config.area_size / 2
    towards = bearing_of(centre - targets[:, 0], centre - targets[:, 1])  # (B,) east of north
    # seeker i sees the target at turn + i pi / S: the ring's middle lies towards the centre
    turn = towards - math.pi - ring_bearings(config.n_seekers)[-1] / 2
    return targets[:, None, :] + ring_offsets(config.n_seekers, distance, turn)


def spread_check(config: ScenarioConfig, distance: float) -> dict[str, Any]:
    """The linear limit of other geometries at ``distance``: two seekers at separations of 45
    to 135 degrees, three at the best of 300 random spreads (seed 0) against the even one, and
    the pair with one seeker 5 m farther out (metres of mean error)."""

    def error(angles: Any, ranges: Any = distance) -> float:
        return held_geometry_limit(config, bearing_offsets(angles, ranges)).mean_error

    rng = np.random.default_rng(0)
    random3 = [error(np.sort(rng.uniform(0.0, math.pi, 3))) for _ in range(300)]
    return {
        "distance_m": distance,
        "pair_by_separation_deg": {
            str(sep): error([0.0, math.radians(sep)]) for sep in (45, 60, 75, 90, 105, 120, 135)
        },
        "trio_even": error(ring_bearings(3)),
        "trio_best_of_300_random": min(random3),
        "pair_one_5m_farther": error([0.0, math.pi / 2], np.array([distance, distance + 5.0])),
    }


def held(target: str, n_seekers: int, distance: float, seeds: range) -> dict[str, Any]:
    """The oracle run of ``held`` (module docstring) over ``seeds``, one batch."""
    config = ScenarioConfig(n_seekers=n_seekers, target_motion=target)
    b = len(seeds)
    sim = Simulator(config, b)
    sim.reset(spawn(seeds.start, b))
    first = sim.state.targets[:, 0, :2].copy()
    # place the seekers at the ring before step 1 (the same episodes: the same streams again)
    for env in range(b):
        places = ring_places(config, first[env : env + 1], distance)[0]
        seekers = np.zeros((n_seekers, 3))
        seekers[:, :2] = np.clip(places, 0.0, config.area_size)
        sim.reset(spawn(seeds.start + env, 1), {"seekers": seekers}, [env])
    gaps: list[NDArray[np.float64]] = []
    for _ in range(config.max_steps):
        t = sim.state.targets[:, 0]
        ahead = t[:, :2] + t[:, 2:] * config.dt  # where the target will be after this step
        places = ring_places(config, ahead, distance)
        u = (places - sim.state.seekers[:, :, :2]) / (config.seeker_speed * config.dt)
        sim.step(u)
        gaps.append(np.abs(sim.true_distance[:, :, 0] - distance))
    rows = [sim.episode_metrics(env) for env in range(b)]
    settled = [r["tracking_error_settled"] for r in rows]
    summary = mean_interval(settled)
    gap = np.stack(gaps)[config.settle_steps :]
    return {
        "target": target,
        "n_seekers": n_seekers,
        "distance_m": distance,
        "settled_m": summary.mean,
        "settled_ci95": summary.ci95,
        "collision_pct": 100 * float(np.mean([r["collision_rate"] for r in rows])),
        "lost": int(sum(v > LOST_M for v in settled)),
        "held_within_0.5m_pct": 100 * float(np.mean(gap < 0.5)),
        "per_episode_settled_m": settled,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=seed_range, default=range(0, 100))
    parser.add_argument("--seekers", default="2,3,4", help="team sizes, comma separated")
    parser.add_argument("--distances", default="15,16,20", help="metres, comma separated")
    parser.add_argument(
        "--position-noise",
        default="1.0,0.5,0.35,0.25",
        help="the belief's position noise (m per step) of the linear rows, comma separated",
    )
    parser.add_argument("--json", type=Path, help="write the rows here")
    args = parser.parse_args()
    sizes = [int(s) for s in args.seekers.split(",")]
    distances = [float(d) for d in args.distances.split(",")]
    noises = [float(x) for x in args.position_noise.split(",")]
    linear = [
        {
            "position_noise_m": noise,
            "n_seekers": s,
            "distance_m": d,
            "model_mean_error_m": (
                limit := held_geometry_limit(
                    ScenarioConfig(position_noise=noise), ring_offsets(s, d)
                )
            ).model_mean_error,
            "mean_error_m": limit.mean_error,
        }
        for noise in noises
        for s in sizes
        for d in distances
    ]
    default_noise = ScenarioConfig().position_noise
    for noise in noises:
        cells = [
            f"S={x['n_seekers']} d={x['distance_m']:g}: {x['mean_error_m']:.3f}"
            for x in linear
            if x["position_noise_m"] == noise
        ]
        print(f"linear, position noise {noise:g} m: " + ", ".join(cells), flush=True)
    spreads = spread_check(ScenarioConfig(), min(distances))
    print(f"spreads at {min(distances):g} m: {spreads}", flush=True)
    rows = []
    start = time.perf_counter()
    for target in TARGETS:
        for s in sizes:
            for d in distances:
                row = held(target, s, d, args.seeds)
                rows.append(row)
                lin = next(
                    x
                    for x in linear
                    if (x["n_seekers"], x["distance_m"], x["position_noise_m"])
                    == (s, d, default_noise)
                )
                low, high = row["settled_ci95"]
                print(
                    f"{target:17s} S={s} d={d:4.1f} m  held {row['settled_m']:.3f} m "
                    f"({low:.3f}-{high:.3f})  linear {lin['mean_error_m']:.3f} m  "
                    f"collisions {row['collision_pct']:.2f} %  lost {row['lost']}  "
                    f"held within 0.5 m {row['held_within_0.5m_pct']:.1f} %",
                    flush=True,
                )
    record = {
        "command": "python benchmarks/team_limit.py " + " ".join(sys.argv[1:]),
        "seeds": f"{args.seeds.start}-{args.seeds.stop - 1}",
        "seconds": round(time.perf_counter() - start, 1),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": machine(),
        "linear": linear,
        "spreads": spreads,
        "held": rows,
    }
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(record, indent=1) + "\n")


if __name__ == "__main__":
    main()
