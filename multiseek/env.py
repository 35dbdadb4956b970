"""The PettingZoo face: ``MultiSeekEnv``, a ``ParallelEnv`` over the batched Simulator at B = 1.

Agents ``seeker_0 ... seeker_{S-1}`` and, with ``learned_target=True``, ``target_0 ...``.
Actions: ``Discrete(13)`` (``k < 12``: full speed on heading ``k * 30 deg`` east of north;
``12``: hold) or ``Box(-1, 1, (2,), float32)`` (velocity ``[north, east]`` as a fraction of
full speed). Observations as in ``multiseek.observations``. Every bad call raises
``ValueError`` before anything changes.
"""

from __future__ import annotations

import collections
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from numpy.typing import NDArray
from pettingzoo import ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec_wrapper
from pettingzoo.utils.env import AECEnv
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

from multiseek import observations as obs_lib
from multiseek.actions import action_space, discrete_action_index, parse_action
from multiseek.config import ScenarioConfig
from multiseek.infos import AgentID, agent_infos
from multiseek.rng import check_seed
from multiseek.sim import Simulator, reset_options
from multiseek.views import BeliefView, belief_view
from multiseek.world.dynamics import DISCRETE_VELOCITIES

if TYPE_CHECKING:
    from multiseek.render import FrameRenderer, HumanViewer


class MultiSeekEnv(ParallelEnv[AgentID, NDArray[np.float32], Any]):
    """Seekers with bearing-only antennas tracking radio targets (PettingZoo ParallelEnv)."""

    metadata: ClassVar[dict[str, Any]] = {
        "name": "multiseek_v0",
        "render_modes": ["human", "rgb_array"],
        "is_parallelizable": True,
        "render_fps": 4,
    }

    def __init__(
        self, render_mode: str | None = None, config: ScenarioConfig | None = None, **kwargs: Any
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        self.config = ScenarioConfig.from_kwargs(config, **kwargs)
        self.render_mode = render_mode
        c = self.config
        self.seekers = c.seeker_names
        self.targets = c.target_names
        self.possible_agents = self.seekers + self.targets
        self.agents: list[AgentID] = []
        # one space object per agent (seeding one agent's space leaves the others' alone)
        self.observation_spaces = {a: obs_lib.seeker_observation_space(c) for a in self.seekers}
        self.action_spaces = {a: action_space(c.action_mode) for a in self.seekers}
        if self.targets:
            self.observation_spaces.update(
                {a: obs_lib.target_observation_space(c) for a in self.targets}
            )
            self.action_spaces.update({a: action_space(c.target_actions) for a in self.targets})
        self.state_space = state_space(c)
        self._sim = Simulator(c, 1)
        self._has_reset = False
        self._history: collections.deque[NDArray[np.float64]] = collections.deque(
            maxlen=max(c.render_history, 1)
        )
        self._renderer: FrameRenderer | None = None
        self._viewer: HumanViewer | None = None
        self.np_random, self._np_random_seed = seeding.np_random()

    # ------------------------------------------------------------------ spaces
    def _check_agent(self, agent: AgentID) -> None:
        """A ValueError naming ``agent`` unless it is one of ``possible_agents``."""
        if agent not in self.possible_agents:
            raise ValueError(f"unknown agent {agent!r}; the agents are {self.possible_agents}")

    def observation_space(self, agent: AgentID) -> spaces.Space[Any]:
        self._check_agent(agent)
        return self.observation_spaces[agent]

    def action_space(self, agent: AgentID) -> spaces.Space[Any]:
        self._check_agent(agent)
        return self.action_spaces[agent]

    def check_action(self, agent: AgentID, action: Any) -> None:
        """A ValueError naming ``agent`` and the value if ``action`` is not one of its actions
        (or ``agent`` not an agent); changes nothing."""
        self._check_agent(agent)
        mode = self.config.action_mode if agent in self.seekers else self.config.target_actions
        parse_action(agent, action, mode)

    # ------------------------------------------------------------------- reset
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[AgentID, NDArray[np.float32]], dict[AgentID, dict[str, Any]]]:
        seed = check_seed(seed)
        fixed = reset_options(self.config, options)  # checked before anything changes
        if seed is not None:
            self.np_random, self._np_random_seed = seeding.np_random(seed)
        self._sim.reset([self.np_random], fixed)
        self._has_reset = True
        self.agents = self.possible_agents[:]
        self._history.clear()
        self._history.append(self._sim.state.seekers[0].copy())
        return self._observations(), self._infos(first=True)

    # -------------------------------------------------------------------- step
    def _parse_actions(
        self, actions: Mapping[AgentID, Any]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        if not self._has_reset:
            raise ValueError("step() called before reset(); call reset() first")
        if not self.agents:
            raise ValueError("step() called after the episode ended; call reset() first")
        if not isinstance(actions, Mapping):
            raise ValueError(f"actions must be a dict keyed by agent, got {type(actions).__name__}")
        missing = [a for a in self.agents if a not in actions]
        unknown = [a for a in actions if a not in self.agents]
        if missing or unknown:
            raise ValueError(f"actions must name every agent: missing {missing}, unknown {unknown}")
        c = self.config
        if c.action_mode == "discrete":
            # one table lookup for every seeker (parse_action checks each action first)
            index = [discrete_action_index(a, actions[a]) for a in self.seekers]
            seeker_u = DISCRETE_VELOCITIES.take(index, axis=0)
        else:
            seeker_u = np.stack([parse_action(a, actions[a], c.action_mode) for a in self.seekers])
        target_u = None
        if self.targets:
            target_u = np.stack(
                [parse_action(a, actions[a], c.target_actions) for a in self.targets]
            )[None]
        return seeker_u[None], target_u

    def step(
        self, actions: Mapping[AgentID, Any]
    ) -> tuple[
        dict[AgentID, NDArray[np.float32]],
        dict[AgentID, float],
        dict[AgentID, bool],
        dict[AgentID, bool],
        dict[AgentID, dict[str, Any]],
    ]:
        seeker_u, target_u = self._parse_actions(actions)
        result = self._sim.step_unchecked(seeker_u, target_u)  # actions checked above
        self._history.append(self._sim.state.seekers[0].copy())
        observations = self._observations()
        rewards = {a: float(r) for a, r in zip(self.seekers, result.seeker_rewards[0], strict=True)}
        if self.targets:
            rewards.update(
                {a: float(r) for a, r in zip(self.targets, result.target_rewards[0], strict=True)}
            )
        done = bool(result.truncated[0])
        terminations = dict.fromkeys(self.agents, False)
        truncations = dict.fromkeys(self.agents, done)
        infos = self._infos(first=False)  # with the episode_* metrics on the last step
        if done:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return observations, rewards, terminations, truncations, infos

    # ----------------------------------------------------------- obs and infos
    def _observations(self) -> dict[AgentID, NDArray[np.float32]]:
        seeker_obs = obs_lib.seeker_observations(self._sim)[0]
        out = {a: seeker_obs[i] for i, a in enumerate(self.seekers)}
        if self.targets:
            target_obs = obs_lib.target_observations(self._sim)[0]
            out.update({a: target_obs[j] for j, a in enumerate(self.targets)})
        return out

    def _infos(self, first: bool) -> dict[AgentID, dict[str, Any]]:
        return agent_infos(self._sim, 0, self.seekers, self.targets, first)

    # ---------------------------------------------------------------- controllers
    def belief_view(self, agent: AgentID | None = None) -> BeliefView:
        """A read-only view of the belief for a controller (never the true targets)."""
        if not self._has_reset:
            raise ValueError("belief_view() called before reset()")
        if agent is not None:
            self._check_agent(agent)
        index = self.seekers.index(agent) if agent in self.seekers else -1
        return belief_view(self._sim, 0, index)

    def episode_metrics(self) -> dict[str, Any]:
        """The metrics of SPEC 4 of the episode that has just ended (a ValueError before)."""
        if not self._has_reset or self.agents:
            raise ValueError("episode_metrics() is defined once the episode has ended")
        return self._sim.episode_metrics(0)

    @property
    def simulator(self) -> Simulator:
        """The batched core under this env (B = 1)."""
        return self._sim

    def state(self) -> NDArray[np.float32]:
        """The global true state (for centralised critics, in ``state_space``): seekers
        ``[n, e, h]`` then targets ``[n, e, vn, ve]``, flattened (metres, radians east of
        north, m/s)."""
        if not self._has_reset:
            raise ValueError("state() called before reset(); call reset() first")
        st = self._sim.state
        return np.concatenate([st.seekers[0].ravel(), st.targets[0].ravel()]).astype(np.float32)

    # ------------------------------------------------------------------ render
    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            import gymnasium

            gymnasium.logger.warn("render() called without a render_mode; pass render_mode=...")
            return None
        if not self._has_reset:
            raise ValueError("render() called before reset(); call reset() first")
        if self._renderer is None:
            from multiseek.render import FrameRenderer  # matplotlib, only when rendering

            self._renderer = FrameRenderer()
        sim = self._sim
        c = self.config
        frame = self._renderer.render(
            area=c.area_size,
            particles=sim.belief.particles[0],
            seeker_history=list(self._history),
            targets=sim.state.targets[0],
            estimates=sim.belief.estimate()[0],
            title=f"step {int(sim.state.step[0])}  H = {float(sim.entropy[0].mean()):.2f} nats",
            safe_distance=c.safe_distance,
        )
        if self.render_mode == "rgb_array":
            return frame
        if self._viewer is None:
            from multiseek.render import HumanViewer

            self._viewer = HumanViewer()
        self._viewer.show(frame)
        return None

    def close(self) -> None:
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
        self._renderer = None


def state_space(config: ScenarioConfig) -> spaces.Box:
    """The space of ``MultiSeekEnv.state()``: positions in ``[0, area_size]`` m, headings in
    ``[0, 2 pi]`` rad, target velocity components in ``[-target_speed, target_speed]`` m/s."""
    area, speed = config.area_size, config.target_speed
    seeker_low, seeker_high = [0.0, 0.0, 0.0], [area, area, 2 * np.pi]
    target_low, target_high = [0.0, 0.0, -speed, -speed], [area, area, speed, speed]
    low = np.array(seeker_low * config.n_seekers + target_low * config.n_targets, np.float32)
    high = np.array(seeker_high * config.n_seekers + target_high * config.n_targets, np.float32)
    return spaces.Box(low, high, dtype=np.float32)


class _CheckedAEC(parallel_to_aec_wrapper):
    """``parallel_to_aec`` that checks each agent's action when it is given, so that a bad
    action raises at once (naming the agent) and is not stored."""

    def step(self, action: Any) -> None:
        agent = self.agent_selection
        if not (self.terminations.get(agent) or self.truncations.get(agent)):
            self.env.check_action(agent, action)
        super().step(action)


def parallel_env(render_mode: str | None = None, **kwargs: Any) -> MultiSeekEnv:
    """The PettingZoo ``ParallelEnv``; keywords are ``ScenarioConfig`` fields or ``config=``."""
    return MultiSeekEnv(render_mode=render_mode, **kwargs)


def env(render_mode: str | None = None, **kwargs: Any) -> AECEnv[AgentID, Any, Any]:
    """The AEC form (``parallel_to_aec``, each action checked as it is given) of
    ``parallel_env``."""
    return OrderEnforcingWrapper(_CheckedAEC(parallel_env(render_mode=render_mode, **kwargs)))
