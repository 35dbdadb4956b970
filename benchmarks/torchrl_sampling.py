"""Sampling throughput of ``MultiSeekTorchEnv`` with a MAPPO-style policy in the loop: one
small MLP actor shared by every seeker (TorchRL's ``MultiAgentMLP``, decentralised, shared
parameters) drawing discrete actions from its logits, driven by ``env.rollout`` (or a
``Collector``) over ``B`` environments of the default scenario.

``python benchmarks/torchrl_sampling.py --num-envs 256 --steps 100 --repeats 3`` prints one JSON
line: env-steps per second (``B * steps / seconds``, the median over repeats, each a fresh
episode of ``steps`` steps), the bare ``Simulator.step`` rate of the same minutes (interleaved
with the rollouts), and the policy's time per batched step.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from typing import Any

import numpy as np
import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.collectors import Collector
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import MultiAgentMLP, ProbabilisticActor

from multiseek.integrations.torchrl import SEEKER_GROUP, MultiSeekTorchEnv


def mappo_actor(env: MultiSeekTorchEnv, hidden: int = 64) -> ProbabilisticActor:
    """A decentralised actor shared by the seekers: observation ``(B, S, obs)`` -> logits
    ``(B, S, 13)`` -> a categorical action per seeker."""
    spec = env.full_action_spec[SEEKER_GROUP, "action"]
    obs_dim = env.observation_spec[SEEKER_GROUP, "observation"].shape[-1]
    net = MultiAgentMLP(
        n_agent_inputs=obs_dim,
        n_agent_outputs=int(spec.space.n),
        n_agents=env.config.n_seekers,
        centralised=False,
        share_params=True,
        depth=2,
        num_cells=hidden,
        activation_class=nn.Tanh,
    )
    module = TensorDictModule(
        net, in_keys=[(SEEKER_GROUP, "observation")], out_keys=[(SEEKER_GROUP, "logits")]
    )
    return ProbabilisticActor(
        module,
        spec=env.full_action_spec,
        in_keys={"logits": (SEEKER_GROUP, "logits")},
        out_keys=[(SEEKER_GROUP, "action")],
        distribution_class=torch.distributions.Categorical,
        return_log_prob=True,
        log_prob_key=(SEEKER_GROUP, "sample_log_prob"),
    )


def rollout_rate(env: MultiSeekTorchEnv, actor: Any, steps: int) -> float:
    """Env-steps per second of one ``env.rollout(steps, actor)`` from a fresh reset."""
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        t0 = time.perf_counter()
        td = env.rollout(steps, actor, break_when_any_done=False)
        seconds = time.perf_counter() - t0
    assert td.shape == (env.num_envs, steps)
    return env.num_envs * steps / seconds


def core_rate(env: MultiSeekTorchEnv, steps: int) -> float:
    """Env-steps per second of the bare ``Simulator.step`` under the env (every seeker
    flying one fixed heading): the baseline of the same minutes, without TorchRL or policy."""
    sim = env.simulator
    env.reset()
    u = np.zeros((env.num_envs, env.config.n_seekers, 2))
    u[..., 0] = 1.0
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step(u)
    return env.num_envs * steps / (time.perf_counter() - t0)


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
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    parser.add_argument("--collector", action="store_true", help="also time a collector")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    env = MultiSeekTorchEnv(args.num_envs, seed=0, n_seekers=args.n_seekers, max_steps=args.steps)
    actor = mappo_actor(env)
    rates, cores = [], []
    for _ in range(args.repeats):  # interleaved, so that both see the same load
        rates.append(rollout_rate(env, actor, args.steps))
        cores.append(core_rate(env, args.steps))
    # the policy alone on the same observations, for its share of a step
    obs = env.reset()
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        t0 = time.perf_counter()
        for _ in range(args.steps):
            actor(obs)
        policy_s = (time.perf_counter() - t0) / args.steps
    out: dict[str, Any] = {
        "num_envs": args.num_envs,
        "n_seekers": args.n_seekers,
        "steps": args.steps,
        "rollout_env_steps_per_s": round(statistics.median(rates)),
        "rollout_env_steps_per_s_all": [round(r) for r in rates],
        "core_env_steps_per_s": round(statistics.median(cores)),
        "core_env_steps_per_s_all": [round(r) for r in cores],
        "policy_ms_per_batched_step": round(policy_s * 1e3, 3),
    }
    if args.collector:
        out["collector_env_steps_per_s"] = round(collector_rate(env, actor, args.steps, 2))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
