"""The MPC's decision time at ``S`` seekers: median milliseconds per seeker per decision.

The team's joint plan is solved once per step (by the first seeker to ask), so the time of a
step is the sum over its seekers' calls; per seeker it is that sum over ``S``. Episodes with
the constant-velocity target, seeds ``--seeds`` (default 0-4)::

    PYTHONPATH=$PWD python benchmarks/mpc_decision.py --n-seekers 2
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np
from _common import seed_range, step_ms_per_seeker

from baselines.base import make
from baselines.render_episode import scenario, target_policies
from multiseek.env import MultiSeekEnv
from multiseek.rollout import rollout


def decision_ms(n_seekers: int, seeds: list[int], target: str = "constant_velocity") -> dict:
    """Median and 90th percentile (ms per seeker per decision), solver fallbacks and Ipopt
    calls of the MPC over episodes ``seeds``."""
    env = MultiSeekEnv(config=scenario(target, n_seekers))
    mpc = make("mpc", env.config, seed=0)
    policies: dict[str, Any] = dict.fromkeys(env.seekers, mpc)
    policies.update(target_policies(env, target))
    times: list[float] = []
    fallbacks = solves = 0
    for seed in seeds:
        episode = rollout(env, policies, seed=seed)  # resets the MPC (and its counters)
        times.extend(step_ms_per_seeker(episode, n_seekers))
        fallbacks += getattr(mpc, "fallbacks", 0)
        solves += getattr(mpc, "solves", 0)
    return {
        "n_seekers": n_seekers,
        "episodes": len(seeds),
        "median_ms_per_seeker": float(np.median(times)),
        "p90_ms_per_seeker": float(np.percentile(times, 90)),
        "fallbacks": fallbacks,
        "solves": solves,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-seekers", type=int, default=2)
    parser.add_argument("--seeds", type=seed_range, default="0-4", help="first-last, inclusive")
    args = parser.parse_args()
    print(json.dumps(decision_ms(args.n_seekers, list(args.seeds)), indent=1))


if __name__ == "__main__":
    main()
