"""One episode of a team, step by step: the steps on which a seeker is inside the safe
distance of the true target, with each seeker's distance (m), the estimate's error (m) and the
positions ``[north, east]`` (m) of the target and the seekers (docs/team.md, "where the tails
come from") and, for ``greedy``, the seekers its escape rule moved on the way to that step::

    PYTHONPATH=$PWD python benchmarks/trace_episode.py --controller greedy --n-seekers 3 \\
        --target constant_velocity --seed 2 [--settings '{"standoff_horizon": 3}']
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from baselines.evaluate import build_controller
from baselines.render_episode import scenario, target_policies
from multiseek.env import MultiSeekEnv
from multiseek.rollout import rollout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", required=True)
    parser.add_argument("--n-seekers", type=int, default=1)
    parser.add_argument("--target", default="constant_velocity")
    parser.add_argument("--seed", type=int, required=True, help="an episode seed")
    parser.add_argument("--settings", type=json.loads, default={}, help="constructor settings")
    args = parser.parse_args()
    config = scenario(args.target, args.n_seekers)
    env = MultiSeekEnv(config=config)
    policy = build_controller(args.controller, config, **args.settings)
    rows: list[str] = []

    def on_step(env: MultiSeekEnv) -> None:
        sim = env.simulator
        target, seekers = sim.state.targets[0, 0], sim.state.seekers[0]
        distances = sim.true_distance[0, :, 0]
        if distances.min() < config.safe_distance:
            escaping = getattr(policy, "escaping", None)
            escaped = "" if escaping is None else ", ".join(str(i) for i in np.nonzero(escaping)[0])
            rows.append(
                f"| {int(sim.state.step[0])} | {' / '.join(f'{d:.1f}' for d in distances)} "
                f"| {sim.tracking_error[0, 0]:.1f} | {np.round(target[:2], 1).tolist()} "
                f"| {np.round(seekers[:, :2], 1).tolist()} | {escaped} |"
            )

    env.reset(seed=args.seed)  # the start alone; rollout resets to the same start
    start_distance = float(env.simulator.true_distance[0, :, 0].min())
    episode = rollout(
        env,
        dict.fromkeys(env.seekers, policy) | target_policies(env, args.target),
        seed=args.seed,
        on_step=on_step,
    )
    metrics = episode.metrics
    print(
        f"seed {args.seed}: the target starts {start_distance:.1f} m from the seekers; "
        f"collision steps {100 * metrics['collision_rate']:.0f} %, settled "
        f"{metrics['tracking_error_settled']:.3f} m"
    )
    print(
        "| step | seeker distances (m) | estimate error (m) | target (m) | seekers (m) | escaping |"
    )
    print("|---:|---|---:|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
