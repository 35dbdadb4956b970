"""Single-agent Gymnasium faces over the PettingZoo env: ``SeekerEnv`` (one seeker learns,
the targets and any teammates follow embedded policies) and ``TargetEnv`` (one target learns
against embedded seeker controllers).

An embedded policy is any callable ``policy(observation, view) -> action`` where ``view`` is
the read-only ``BeliefView`` of that agent (``baselines`` controllers are such callables).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from multiseek.actions import velocity_to_action
from multiseek.config import ScenarioConfig
from multiseek.env import MultiSeekEnv
from multiseek.infos import single_agent_info
from multiseek.rng import check_seed
from multiseek.sim import reset_options
from multiseek.views import BeliefView
from multiseek.world.dynamics import HOLD_ACTION

Policy = Callable[[NDArray[np.float32], BeliefView], Any]


def hold_policy(mode: str) -> Policy:
    """A policy that holds position (``12`` or a zero velocity)."""
    action: Any = HOLD_ACTION if mode == "discrete" else np.zeros(2, dtype=np.float32)
    return lambda obs, view: action


def keep_velocity_policy(mode: str) -> Policy:
    """A target policy that keeps its current velocity (read from its own observation,
    ``obs[2:4]`` = velocity / target speed), as the scripted patrol does: that velocity as an
    action of ``mode`` (``multiseek.actions.velocity_to_action``)."""

    def policy(obs: NDArray[np.float32], view: BeliefView) -> Any:
        return velocity_to_action(np.asarray(obs[2:4], dtype=np.float64), mode)

    return policy


def check_policy(name: str, policy: Any) -> None:
    """A ValueError naming ``name`` and the value unless ``policy`` is None or a callable
    ``policy(observation, view) -> action``."""
    if policy is not None and not callable(policy):
        raise ValueError(
            f"{name} must be None or a callable policy(observation, view) -> action, got {policy!r}"
        )


class _SingleAgentEnv(gym.Env[NDArray[np.float32], Any]):
    """One agent of a ``MultiSeekEnv`` as a ``gymnasium.Env``; the others are policies."""

    metadata = MultiSeekEnv.metadata

    def __init__(self, agent: str, policies: dict[str, Policy], env: MultiSeekEnv) -> None:
        self.env = env
        self.agent = agent
        self.policies = policies
        self.render_mode = env.render_mode
        self.observation_space = env.observation_space(agent)
        self.action_space = env.action_space(agent)
        self.config = env.config
        self._obs: dict[str, NDArray[np.float32]] = {}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        seed = check_seed(seed)
        fixed = reset_options(self.config, options)  # a refused reset re-seeds nothing
        super().reset(seed=seed)
        if seed is None and not hasattr(self, "_seeded"):
            seed = int(self.np_random.integers(0, 2**31))
        self._seeded = True
        # the checked states only: an unknown key was warned of once, here
        self._obs, infos = self.env.reset(seed=seed, options=fixed)
        # embedded controllers with their own randomness are re-seeded from the env's seed
        for policy in {id(p): p for p in self.policies.values()}.values():
            reset = getattr(policy, "reset", None)
            if callable(reset):
                reset(int(self.np_random.integers(0, 2**31)))
        return self._obs[self.agent], single_agent_info(infos[self.agent])

    def step(self, action: Any) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        # checked before the embedded policies act (they may draw), so a refused step changes
        # nothing
        if not self._obs:
            raise ValueError("step() called before reset(); call reset() first")
        if not self.env.agents:
            raise ValueError("step() called after the episode ended; call reset() first")
        self.env.check_action(self.agent, action)
        actions = {a: p(self._obs[a], self.env.belief_view(a)) for a, p in self.policies.items()}
        actions[self.agent] = action
        self._obs, rewards, terms, truncs, infos = self.env.step(actions)
        return (
            self._obs[self.agent],
            rewards[self.agent],
            terms[self.agent],
            truncs[self.agent],
            single_agent_info(infos[self.agent]),
        )

    def belief_view(self) -> BeliefView:
        return self.env.belief_view(self.agent)

    def render(self) -> NDArray[np.uint8] | None:  # type: ignore[override]
        return self.env.render()

    def close(self) -> None:
        self.env.close()


class SeekerEnv(_SingleAgentEnv):
    """``seeker_0`` as a ``gymnasium.Env`` (registered as ``multiseek/Seeker-v0``).

    ``target_policy``: None for the scripted ``target_motion``, or a callable driving every
    target (learned-target mode). ``teammate_policy`` drives the other seekers (default: hold).
    Other keywords are ``ScenarioConfig`` fields, or ``config=``.
    """

    def __init__(
        self,
        render_mode: str | None = None,
        target_policy: Policy | None = None,
        teammate_policy: Policy | None = None,
        config: ScenarioConfig | None = None,
        **kwargs: Any,
    ) -> None:
        check_policy("target_policy", target_policy)
        check_policy("teammate_policy", teammate_policy)
        cfg = ScenarioConfig.from_kwargs(config, **kwargs)
        if target_policy is not None and not cfg.learned_target:
            cfg = cfg.replace(learned_target=True)
        env = MultiSeekEnv(render_mode=render_mode, config=cfg)
        if cfg.learned_target and target_policy is None:
            target_policy = keep_velocity_policy(cfg.target_actions)
        policies: dict[str, Policy] = {}
        teammate = teammate_policy if teammate_policy is not None else hold_policy(cfg.action_mode)
        for a in env.seekers[1:]:
            policies[a] = teammate
        for a in env.targets:
            assert target_policy is not None
            policies[a] = target_policy
        super().__init__("seeker_0", policies, env)


class TargetEnv(_SingleAgentEnv):
    """``target_0`` (learned) as a ``gymnasium.Env`` against embedded seeker controllers.

    ``seeker_policy`` drives every seeker (default: hold); ``other_target_policy`` the other
    targets (default: keep velocity). Its reward is set by ``config.target_reward``: with
    ``"entropy"`` (the default) the entropy of the seekers' belief of it (zero-sum with their
    information term), with ``"tracking_error"`` its tracking error (the distance from the
    belief's estimate to its true position) over ``safe_distance``
    (``multiseek.rewards.target_rewards``).
    """

    def __init__(
        self,
        render_mode: str | None = None,
        seeker_policy: Policy | None = None,
        other_target_policy: Policy | None = None,
        config: ScenarioConfig | None = None,
        **kwargs: Any,
    ) -> None:
        check_policy("seeker_policy", seeker_policy)
        check_policy("other_target_policy", other_target_policy)
        cfg = ScenarioConfig.from_kwargs(config, **kwargs)
        if not cfg.learned_target:
            cfg = cfg.replace(learned_target=True)
        env = MultiSeekEnv(render_mode=render_mode, config=cfg)
        seeker = seeker_policy if seeker_policy is not None else hold_policy(cfg.action_mode)
        policies: dict[str, Policy] = dict.fromkeys(env.seekers, seeker)
        other = (
            other_target_policy
            if other_target_policy is not None
            else keep_velocity_policy(cfg.target_actions)
        )
        for a in env.targets[1:]:
            policies[a] = other
        super().__init__("target_0", policies, env)
