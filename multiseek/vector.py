"""Vector envs over the batched core: ``K`` copies of ``multiseek.SeekerEnv`` stepped as one
``Simulator`` at ``B = K``, with automatic reset.

- ``SeekerVecEnv``: a Stable-Baselines3 ``VecEnv`` (reset on the ending step; the last
  observation in ``infos[i]["terminal_observation"]``, the new episode's reset info in
  ``reset_infos[i]``; on the ending step ``infos[i]["episode"]`` holds the SPEC 4 metrics plus
  SB3's ``r``, ``l``, ``t``, as SB3's ``Monitor`` writes it and its ``ep_info_buffer`` reads it).
- ``SeekerVectorEnv``: a ``gymnasium.vector.VectorEnv`` with ``autoreset_mode`` ``next_step``
  (Gymnasium's default: the step after an episode's end resets that sub-env, ignores its action
  and returns its first observation with reward 0) or ``same_step`` (the ending step resets at
  once; ``infos["final_obs"]`` and ``infos["final_info"]`` hold the last observation and info).

One seeker (``seeker_0``) learns against the scripted target; teammates hold, as in
``SeekerEnv``. Observation and action spaces are ``SeekerEnv``'s; observations come from
``multiseek.observations``, infos from ``multiseek.infos.agent_infos`` (as ``SeekerEnv`` gives them:
the ``episode_*`` keys on the ending step only). Sub-env ``i`` seeded with
``seed + i`` gives exactly what a ``SeekerEnv`` reset with ``seed + i`` gives (and later resets
continue its generator, as ``SeekerEnv.reset()`` without a seed does).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from multiseek.actions import action_space
from multiseek.config import ScenarioConfig
from multiseek.infos import agent_infos, single_agent_info
from multiseek.observations import seeker_observation_space, seeker_observations
from multiseek.rng import check_seed
from multiseek.sim import Simulator, check_batch_size, reset_options
from multiseek.world.dynamics import DISCRETE_VELOCITIES, N_DISCRETE_ACTIONS

__all__ = ["SeekerBatch", "SeekerVecEnv", "SeekerVectorEnv"]


class SeekerBatch:
    """The batching shared by both faces: ``num_envs`` seeker envs in one ``Simulator``.

    ``reset(ids, seeds)`` starts episodes (a seed replaces that sub-env's generator, None
    continues it); ``step(actions)`` steps every sub-env and returns observations ``(K, ...)``,
    rewards ``(K,)``, truncations ``(K,)`` and the per-env infos of ``seeker_0``.
    """

    def __init__(self, num_envs: int, config: ScenarioConfig) -> None:
        num_envs = check_batch_size(num_envs, "num_envs")
        if config.learned_target:
            raise ValueError("the vector envs play against the scripted target: learned_target")
        self.num_envs = num_envs
        self.config = config
        self.sim = Simulator(config, self.num_envs)
        self.observation_space = seeker_observation_space(config)
        self.action_space = action_space(config.action_mode)
        self.seekers = config.seeker_names
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        #: each sub-env's return so far and the perf_counter time its episode started (s)
        self.episode_returns = np.zeros(self.num_envs)
        self.episode_started = np.full(self.num_envs, time.perf_counter())

    # ------------------------------------------------------------------ reset
    def reset(
        self, ids: Sequence[int], seeds: Sequence[int | None], options: dict[str, Any] | None = None
    ) -> list[dict[str, Any]]:
        """Start episodes in ``ids``; returns their reset infos (of ``seeker_0``)."""
        ids = list(ids)
        seeds = [check_seed(seed) for seed in seeds]
        fixed = reset_options(self.config, options)  # checked before any generator changes
        rngs = []
        for i, seed in zip(ids, seeds, strict=True):
            rng = self._rngs[i]
            if seed is not None or rng is None:
                # what MultiSeekEnv.reset(seed) uses: gymnasium's seeding of the seed
                rng, _ = gym.utils.seeding.np_random(seed)
                self._rngs[i] = rng
            rngs.append(rng)
        self.sim.reset(rngs, fixed, env_ids=ids)
        self.episode_returns[ids] = 0.0
        self.episode_started[ids] = time.perf_counter()
        return [self.info(i, first=True) for i in ids]

    # ------------------------------------------------------------------- step
    def velocities(self, actions: Any) -> NDArray[np.float64]:
        """Seeker velocities ``(K, S, 2)`` (fractions of full speed) for ``seeker_0``'s actions
        ``(K,)`` or ``(K, 2)``; teammates hold. Raises ValueError on a bad action."""
        k, s = self.num_envs, self.config.n_seekers
        u = np.zeros((k, s, 2))
        if self.config.action_mode == "discrete":
            a = np.asarray(actions)
            if a.shape not in ((k,), (k, 1)) or a.dtype.kind not in "iu":
                raise ValueError(f"actions must be {k} integers, got {actions!r}")
            a = a.reshape(k)
            if np.any((a < 0) | (a >= N_DISCRETE_ACTIONS)):
                raise ValueError(f"actions must lie in [0, {N_DISCRETE_ACTIONS}), got {a}")
            u[:, 0] = DISCRETE_VELOCITIES[a]
        else:
            a = np.asarray(actions)
            if a.dtype.kind not in "iuf":
                raise ValueError(f"actions must be numbers, got {actions!r}")
            a = a.astype(np.float64)
            if a.shape != (k, 2):
                raise ValueError(f"actions must have shape ({k}, 2), got {a.shape}")
            if not np.all(np.isfinite(a)) or np.any(np.abs(a) > 1.0):
                raise ValueError(f"actions must be finite and lie in [-1, 1], got {a.tolist()}")
            u[:, 0] = a
        return u

    def step(
        self, actions: Any
    ) -> tuple[NDArray[np.float32], NDArray[np.float64], NDArray[np.bool_], list[dict[str, Any]]]:
        """One step of every sub-env with ``seeker_0``'s ``actions`` (``velocities``)."""
        return self.step_velocities(self.velocities(actions))

    def step_velocities(
        self, u: NDArray[np.float64]
    ) -> tuple[NDArray[np.float32], NDArray[np.float64], NDArray[np.bool_], list[dict[str, Any]]]:
        """One step with the seekers' velocities ``u (K, S, 2)`` (fractions of full speed)."""
        result = self.sim.step_unchecked(u)  # from checked actions (velocities)
        rewards = result.seeker_rewards[:, 0].copy()
        self.episode_returns += rewards
        truncated = result.truncated.copy()
        infos = [self.info(i, first=False) for i in range(self.num_envs)]
        return self.observations(), rewards, truncated, infos

    def observations(self) -> NDArray[np.float32]:
        """``seeker_0``'s observation of every sub-env ``(K, ...)``."""
        return np.ascontiguousarray(seeker_observations(self.sim)[:, 0])

    def info(self, env: int, first: bool) -> dict[str, Any]:
        return single_agent_info(
            agent_infos(self.sim, env, self.seekers, [], first)[self.seekers[0]]
        )

    def generator_states(self, ids: Sequence[int]) -> list[dict[str, Any]]:
        """The world generators' states of ``ids`` (to undo a step's draws before a reset)."""
        return [dict(self.sim.rngs[i].bit_generator.state) for i in ids]

    def restore_generators(self, ids: Sequence[int], states: list[dict[str, Any]]) -> None:
        for i, state in zip(ids, states, strict=True):
            self.sim.rngs[i].bit_generator.state = state


_AUTORESET = {
    "next_step": AutoresetMode.NEXT_STEP,
    "same_step": AutoresetMode.SAME_STEP,
    AutoresetMode.NEXT_STEP.value: AutoresetMode.NEXT_STEP,
    AutoresetMode.SAME_STEP.value: AutoresetMode.SAME_STEP,
}


def _config(config: ScenarioConfig | None, kwargs: dict[str, Any]) -> ScenarioConfig:
    return ScenarioConfig.from_kwargs(config, **kwargs)


# --------------------------------------------------------------------- Gymnasium
class SeekerVectorEnv(VectorEnv[NDArray[np.float32], Any, NDArray[Any]]):
    """``num_envs`` seeker envs as a Gymnasium ``VectorEnv`` (``autoreset_mode`` ``next_step``
    or ``same_step``). Keywords are ``ScenarioConfig`` fields, or ``config=``."""

    metadata: dict[str, Any] = {  # noqa: RUF012  (Gymnasium's convention)
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": [],
    }

    def __init__(
        self,
        num_envs: int,
        config: ScenarioConfig | None = None,
        seed: int | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        **config_kwargs: Any,
    ) -> None:
        seed = check_seed(seed)
        self._batch = SeekerBatch(num_envs, _config(config, config_kwargs))
        mode = _AUTORESET.get(autoreset_mode) if isinstance(autoreset_mode, str) else autoreset_mode
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(
                f"autoreset_mode must be next_step or same_step, got {autoreset_mode!r}"
            )
        self.autoreset_mode = mode
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self.num_envs = self._batch.num_envs
        self.single_observation_space = self._batch.observation_space
        self.single_action_space = self._batch.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        self.config = self._batch.config
        self._seed = seed
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._has_reset = False

    @property
    def simulator(self) -> Simulator:
        """The batched core (``B = num_envs``)."""
        return self._batch.sim

    def reset(
        self, *, seed: int | Sequence[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset every sub-env (or those of ``options["reset_mask"]``): ``seed`` an int (sub-env
        ``i`` gets ``seed + i``), a list of seeds, or None (the constructor's seed the first
        time, then each sub-env continues its generator). ``options`` may also fix the initial
        ``seekers`` and ``targets`` as ``SeekerEnv.reset`` does."""
        n = self.num_envs
        if seed is None and not self._has_reset and self._seed is not None:
            seed = self._seed
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(n)]
        elif isinstance(seed, (Sequence, np.ndarray)) and not isinstance(seed, (str, bytes)):
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"expected {n} seeds, got {len(seeds)}")
        else:
            raise ValueError(f"seed must be None, an integer or {n} integers, got {seed!r}")
        seeds = [check_seed(s, "seed") for s in seeds]
        # a bad option raises before anything changes
        fixed = reset_options(self.config, options, ("reset_mask",))
        mask = None if options is None else options.get("reset_mask")
        if mask is None:
            ids = list(range(n))
        else:
            mask_array = np.asarray(mask)
            if mask_array.shape != (n,) or mask_array.dtype != np.bool_:
                raise ValueError(f"reset_mask must be {n} booleans (shape ({n},)), got {mask!r}")
            if not mask_array.any():
                raise ValueError(f"reset_mask must have at least one True, got {mask!r}")
            if not self._has_reset:
                raise ValueError("reset_mask needs a full reset() first")
            ids = np.nonzero(mask_array)[0].tolist()
        if seed is not None:
            super().reset(seed=seeds[0])
        # the batch reads the checked initial states (an unknown key was warned of once, here)
        reset_infos = self._batch.reset(ids, [seeds[i] for i in ids], fixed)
        self._autoreset[ids] = False
        self._has_reset = True
        infos: dict[str, Any] = {}
        for i, info in zip(ids, reset_infos, strict=True):
            infos = self._add_info(infos, info, i)
        return self._batch.observations(), infos

    def step(
        self, actions: Any
    ) -> tuple[
        NDArray[np.float32],
        NDArray[np.float64],
        NDArray[np.bool_],
        NDArray[np.bool_],
        dict[str, Any],
    ]:
        if not self._has_reset:
            raise ValueError("step() called before reset(); call reset() first")
        batch = self._batch
        u = batch.velocities(actions)  # a bad action raises here, before the autoreset below
        restart = np.nonzero(self._autoreset)[0].tolist()
        if restart:  # next_step: these sub-envs start over now; the step must not draw for them
            # they fly action 0 (heading north, or zero velocity) in the discarded step
            u[restart, 0] = (
                DISCRETE_VELOCITIES[0] if batch.config.action_mode == "discrete" else 0.0
            )
            states = batch.generator_states(restart)
        obs, rewards, truncated, step_infos = batch.step_velocities(u)
        terminated = np.zeros(self.num_envs, dtype=bool)
        infos: dict[str, Any] = {}
        if restart:
            batch.restore_generators(restart, states)
            reset_infos = batch.reset(restart, [None] * len(restart))
            obs = batch.observations()
            for i, info in zip(restart, reset_infos, strict=True):
                rewards[i] = 0.0
                truncated[i] = False
                step_infos[i] = info
        if self.autoreset_mode == AutoresetMode.SAME_STEP and truncated.any():
            ended = np.nonzero(truncated)[0].tolist()
            for i in ended:
                infos = self._add_info(infos, {"final_obs": obs[i], "final_info": step_infos[i]}, i)
            for i, info in zip(ended, batch.reset(ended, [None] * len(ended)), strict=True):
                step_infos[i] = info
            obs = batch.observations()
        else:
            self._autoreset = truncated.copy()
        for i, info in enumerate(step_infos):
            infos = self._add_info(infos, info, i)
        return obs, rewards, terminated, truncated, infos

    def close_extras(self, **kwargs: Any) -> None:
        pass


# ------------------------------------------------------------------ Stable-Baselines3
try:
    from stable_baselines3.common.vec_env import VecEnv as _SB3VecEnv
except ImportError:  # pragma: no cover - the `rl` extra is not installed
    _SB3VecEnv = None  # type: ignore[assignment,misc,unused-ignore]


if _SB3VecEnv is not None:

    class SeekerVecEnv(_SB3VecEnv):
        """``num_envs`` seeker envs as a Stable-Baselines3 ``VecEnv`` over the batched core.
        Keywords are ``ScenarioConfig`` fields, or ``config=``; ``seed`` seeds sub-env ``i``
        with ``seed + i`` at the first reset."""

        def __init__(
            self,
            num_envs: int,
            config: ScenarioConfig | None = None,
            seed: int | None = None,
            **config_kwargs: Any,
        ) -> None:
            seed = check_seed(seed)
            self._batch = SeekerBatch(num_envs, _config(config, config_kwargs))
            self.render_mode = None
            super().__init__(num_envs, self._batch.observation_space, self._batch.action_space)
            self.config = self._batch.config
            self._actions: Any = None
            if seed is not None:
                self.seed(seed)

        @property
        def simulator(self) -> Simulator:
            """The batched core (``B = num_envs``)."""
            return self._batch.sim

        def seed(self, seed: int | None = None) -> Sequence[int | None]:
            """Sub-env ``i``'s next reset uses ``seed + i`` (SB3's ``VecEnv.seed``); a bad seed
            is a ValueError before anything is stored."""
            return super().seed(check_seed(seed))

        def reset(self) -> NDArray[np.float32]:
            options = self._options[0] if self._options and self._options[0] else None
            self.reset_infos = self._batch.reset(range(self.num_envs), self._seeds, options)
            self._reset_seeds()
            self._reset_options()
            return self._batch.observations()

        def step_async(self, actions: NDArray[Any]) -> None:
            self._actions = actions

        def step_wait(
            self,
        ) -> tuple[
            NDArray[np.float32], NDArray[np.float32], NDArray[np.bool_], list[dict[str, Any]]
        ]:
            batch = self._batch
            obs, rewards, truncated, infos = batch.step(self._actions)
            now = time.perf_counter()
            for i, info in enumerate(infos):
                info["TimeLimit.truncated"] = bool(truncated[i])  # episodes end by truncation
            for i in np.nonzero(truncated)[0].tolist():
                info = infos[i]
                info["episode"] = {  # SB3's Monitor convention, read by its ep_info_buffer
                    **batch.sim.episode_metrics(i),
                    "r": float(batch.episode_returns[i]),
                    "l": int(batch.sim.state.step[i]),
                    "t": round(now - batch.episode_started[i], 6),
                }
                info["terminal_observation"] = obs[i].copy()
            ended = np.nonzero(truncated)[0].tolist()
            if ended:
                reset_infos = batch.reset(ended, [None] * len(ended))
                for i, info in zip(ended, reset_infos, strict=True):
                    self.reset_infos[i] = info
                obs = batch.observations()
            # the infos are built afresh each step (arrays copied): no deepcopy needed
            return obs, rewards.astype(np.float32), truncated.copy(), infos

        def close(self) -> None:
            pass

        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            return [getattr(self, attr_name) for _ in self._get_indices(indices)]

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            for _ in self._get_indices(indices):
                setattr(self, attr_name, value)

        def env_method(
            self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any
        ) -> list[Any]:
            method = getattr(self, method_name)
            return [method(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

        def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
            return [False for _ in self._get_indices(indices)]

        def _get_indices(self, indices: Any) -> list[int]:
            if indices is None:
                return list(range(self.num_envs))
            if isinstance(indices, int):
                return [indices]
            return list(indices)

else:  # pragma: no cover

    class SeekerVecEnv:  # type: ignore[no-redef]
        """Needs Stable-Baselines3 (``pip install multiseek[rl]``)."""

        def __init__(self, *args: Any, **kwargs: Any) -> None:
            raise ImportError("SeekerVecEnv needs stable-baselines3: pip install 'multiseek[rl]'")
