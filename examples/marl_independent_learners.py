"""Both sides learning at once in the PettingZoo parallel env: independent learners.

One seeker (``seeker_0``) and one learned target (``target_0``) each run their own small torch
policy-gradient learner (REINFORCE with a running-mean baseline, a categorical policy over the
13 discrete actions). Each sees only its own observation and its own reward: the seeker is paid
``-(entropy + collision penalty)``, the target its tracking error (``target_reward=
"tracking_error"``), so the game is adversarial. Nothing here is specific to two agents: every
agent of ``env.agents`` gets a learner.

    python examples/marl_independent_learners.py --episodes 40

(about a minute on one core with the small defaults; the curves are noisy at this size).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from gymnasium.spaces import Box, Discrete
from torch import nn

import multiseek
from multiseek.rng import training_seed


class Learner:
    """REINFORCE on one agent's trajectories: ``act`` samples, ``finish`` updates."""

    def __init__(self, obs_dim: int, n_actions: int, lr: float = 3e-3, seed: int = 0) -> None:
        torch.manual_seed(seed)
        self.net = nn.Sequential(
            nn.Linear(obs_dim, 64), nn.Tanh(), nn.Linear(64, 64), nn.Tanh(),
            nn.Linear(64, n_actions),
        )  # fmt: skip
        self.opt = torch.optim.Adam(self.net.parameters(), lr=lr)
        self.log_probs: list[torch.Tensor] = []
        self.rewards: list[float] = []
        self.baseline = 0.0

    def act(self, obs: np.ndarray) -> int:
        logits = self.net(torch.as_tensor(obs, dtype=torch.float32))
        dist = torch.distributions.Categorical(logits=logits)
        action = dist.sample()
        self.log_probs.append(dist.log_prob(action))
        return int(action)

    def finish(self, gamma: float = 0.98) -> float:
        """One gradient step on the episode just played; returns its (undiscounted) return."""
        returns, g = [], 0.0
        for r in reversed(self.rewards):
            g = r + gamma * g
            returns.append(g)
        ret = torch.tensor(returns[::-1], dtype=torch.float32)
        self.baseline = 0.9 * self.baseline + 0.1 * float(ret.mean())
        adv = ret - self.baseline
        adv = adv / (adv.std() + 1e-6)
        loss = -(torch.stack(self.log_probs) * adv).sum()
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        total = float(sum(self.rewards))
        self.log_probs, self.rewards = [], []
        return total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--steps", type=int, default=50, help="episode length")
    parser.add_argument("--particles", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)

    env = multiseek.parallel_env(
        learned_target=True,
        action_mode="discrete",
        target_action_mode="discrete",
        obs_mode="rich",
        target_reward="tracking_error",
        max_steps=args.steps,
        n_particles=args.particles,
    )
    learners = {}
    for i, agent in enumerate(env.possible_agents):
        obs_space, act_space = env.observation_space(agent), env.action_space(agent)
        assert isinstance(obs_space, Box) and isinstance(act_space, Discrete)
        learners[agent] = Learner(obs_space.shape[0], int(act_space.n), seed=i)
    t0 = time.time()
    print(f"{'episode':>7} {'seeker return':>14} {'target return':>14} {'settled error m':>16}")
    for episode in range(args.episodes):
        # training episodes on seeds of their own, apart from the evaluation seeds 0-99
        observations, _ = env.reset(seed=training_seed(args.seed, episode))
        while env.agents:
            actions = {a: learners[a].act(observations[a]) for a in env.agents}
            observations, rewards, _, _, _ = env.step(actions)
            for agent, reward in rewards.items():
                learners[agent].rewards.append(reward)
        returns = {agent: learner.finish() for agent, learner in learners.items()}
        if episode % 5 == 0 or episode == args.episodes - 1:
            settled = env.episode_metrics()["tracking_error_settled"]
            print(
                f"{episode:7d} {returns['seeker_0']:14.2f} {returns['target_0']:14.2f} "
                f"{settled:16.2f}"
            )
    print(f"{args.episodes} episodes in {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
