"""Sampling throughput of ``MultiSeekTorchEnv`` with the MAPPO actor in the loop.

The policy is the actor that ``multiseek.integrations.torchrl_mappo`` trains, built by its own
``build_actor`` from ``TeamConfig`` (default: one ``MultiAgentMLP`` shared by every seeker,
decentralised, depth 2 x 128 tanh cells, a ``TanhNormal`` continuous action with its
log-probability), on its training scenario (``rich`` observations, ``continuous`` actions,
``collision_weight`` 10; ``--obs-mode paper`` swaps in the paper's observations, which need
no belief spread), driven as a collector drives it: ``torch.no_grad``, exploration
``RANDOM`` (sampled actions), ``env.rollout`` over ``B`` environments (or a ``Collector``).

``python benchmarks/torchrl_sampling.py --num-envs 256 --steps 100 --repeats 3`` prints one JSON
line with, for each repeat (a fresh episode of ``steps`` steps from the same seeds):

- ``rollout_env_steps_per_s``: ``B * steps / seconds`` of the rollout, the median (``_all``:
  every repeat);
- ``core_env_steps_per_s``: the bare ``Simulator.step`` replaying the very actions of that
  rollout from the same seeds (the same episodes, so the same filter work), run straight after
  it, so that both see the same load: the rate without TorchRL and the policy;
- ``face_share``: ``1 - rollout / core`` (the share of the rollout spent outside the core:
  TorchRL's step, the env's tensordicts and the policy), the median;
- ``*_cpu_env_steps_per_s``: the same rates per CPU-second of the process (all threads), less
  sensitive to other jobs on a shared machine;
- ``policy_ms_per_batched_step``: the actor alone on one batch of observations;
- ``load_avg``: the 1-minute load average before and after.

One untimed two-step rollout first warms everything up.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from typing import Any

import numpy as np
import torch
from torchrl.collectors import Collector
from torchrl.envs.utils import ExplorationType, set_exploration_type

from multiseek.integrations.torchrl import SEEKER_GROUP, MultiSeekTorchEnv
from multiseek.integrations.torchrl_mappo import TeamConfig, build_actor

SEED = 0


def rollout(env: MultiSeekTorchEnv, actor: Any, steps: int) -> tuple[float, float, Any]:
    """Wall and CPU seconds of one ``env.rollout(steps, actor)`` from a reset with ``SEED``,
    and the seekers' actions it took ``(B, steps, S, 2)``."""
    env.set_seed(SEED)
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        wall, cpu = time.perf_counter(), time.process_time()
        td = env.rollout(steps, actor, break_when_any_done=False)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    if td.shape != (env.num_envs, steps):
        raise RuntimeError(f"rollout shape {tuple(td.shape)}, expected {(env.num_envs, steps)}")
    return wall, cpu, td.get((SEEKER_GROUP, "action"))


def core_replay(env: MultiSeekTorchEnv, actions: torch.Tensor) -> tuple[float, float]:
    """Wall and CPU seconds of the bare ``Simulator.step`` replaying ``actions`` ``(B, steps, S,
    2)`` (velocity fractions) from a reset with ``SEED``: the rollout's episodes without
    TorchRL or the policy."""
    velocities = actions.numpy().astype(np.float64)
    env.set_seed(SEED)
    env.reset()
    sim = env.simulator
    wall, cpu = time.perf_counter(), time.process_time()
    for t in range(velocities.shape[1]):
        sim.step(velocities[:, t])
    return time.perf_counter() - wall, time.process_time() - cpu


def collector_rate(env: MultiSeekTorchEnv, actor: Any, steps: int, batches: int) -> float:
    """Env-steps per second of a ``Collector`` gathering ``batches`` batches of
    ``B * steps`` frames (the first batch, which builds the collector's buffers, not timed)."""
    frames = env.num_envs * steps
    collector = Collector(
        env,
        actor,
        frames_per_batch=frames,
        total_frames=frames * (batches + 1),
        auto_register_policy_transforms=False,
    )
    times = []
    t0 = time.perf_counter()
    for _ in collector:
        t1 = time.perf_counter()
        times.append(t1 - t0)
        t0 = t1
    collector.shutdown()
    return frames / statistics.median(times[1:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=256)
    parser.add_argument("--steps", type=int, default=100, help="steps per rollout (max_steps)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--n-seekers", type=int, default=1)
    parser.add_argument("--hidden", type=int, default=TeamConfig.hidden, help="actor cells")
    parser.add_argument("--obs-mode", default="rich", help="observations (MAPPO trains on rich)")
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    parser.add_argument("--collector", action="store_true", help="also time a collector")
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    team = TeamConfig(n_seekers=args.n_seekers, hidden=args.hidden, num_envs=args.num_envs)
    env = MultiSeekTorchEnv(
        args.num_envs, config=team.train_config(), max_steps=args.steps, obs_mode=args.obs_mode
    )
    actor = build_actor(env, team)
    frames = args.num_envs * args.steps
    rates, cores, shares, cpu_rates, cpu_cores = [], [], [], [], []
    rollout(env, actor, 2)  # warm-up, untimed: first calls, compiled kernels, allocations
    for _ in range(args.repeats):  # interleaved, so that both see the same load
        wall, cpu, actions = rollout(env, actor, args.steps)
        core_wall, core_cpu = core_replay(env, actions)
        rates.append(frames / wall)
        cores.append(frames / core_wall)
        shares.append(1.0 - core_wall / wall)
        cpu_rates.append(frames / cpu)
        cpu_cores.append(frames / core_cpu)
    # the policy alone on the same observations, for its share of a step
    obs = env.reset()
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        t0 = time.perf_counter()
        for _ in range(args.steps):
            actor(obs.copy())
        policy_s = (time.perf_counter() - t0) / args.steps
    out: dict[str, Any] = {
        "policy": f"torchrl_mappo.build_actor: shared MultiAgentMLP {team.depth}x{team.hidden} "
        f"tanh, TanhNormal (continuous, {args.obs_mode} obs)",
        "num_envs": args.num_envs,
        "n_seekers": args.n_seekers,
        "steps": args.steps,
        "rollout_env_steps_per_s": round(statistics.median(rates)),
        "rollout_env_steps_per_s_all": [round(r) for r in rates],
        "core_env_steps_per_s": round(statistics.median(cores)),
        "core_env_steps_per_s_all": [round(r) for r in cores],
        "face_share": round(statistics.median(shares), 3),
        "rollout_cpu_env_steps_per_s": round(statistics.median(cpu_rates)),
        "core_cpu_env_steps_per_s": round(statistics.median(cpu_cores)),
        "policy_ms_per_batched_step": round(policy_s * 1e3, 3),
    }
    if args.collector:
        out["collector_env_steps_per_s"] = round(collector_rate(env, actor, args.steps, 2))
    out["load_avg"] = [round(load_before, 2), round(os.getloadavg()[0], 2)]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
