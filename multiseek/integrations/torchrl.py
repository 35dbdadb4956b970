"""TorchRL: ``MultiSeekTorchEnv``, a batched TorchRL ``EnvBase`` over the batched core.

In the style of TorchRL's ``VmasEnv``: ``batch_size=[B]`` environments stepped together as one
``multiseek.sim.Simulator``, agents grouped as ``seeker`` (``S`` seekers) and, with
``learned_target=True``, ``target`` (``T`` targets). Keys, shapes ``(B, ...)``:

- ``("seeker", "observation")`` ``(B, S, *obs)`` float32 (``multiseek.observations``),
  ``("seeker", "action")`` ``(B, S)`` int64 in ``[0, 13)`` (``discrete``: heading ``k * 30``
  deg east of north, 12 holds) or ``(B, S, 2)`` float32 in ``[-1, 1]`` (``continuous``:
  ``[north, east]`` velocity as a fraction of full speed, norm clipped to 1),
  ``("seeker", "reward")`` ``(B, S, 1)``, ``("seeker", "done" | "terminated" | "truncated")``
  ``(B, S, 1)``, ``("seeker", "info", key)`` ``(B, S)`` float32 (``entropy`` nats,
  ``collision_penalty``, ``tracking_error`` metres, ``filter_reset``, the SPEC 4 metrics as
  ``episode_<metric>``, NaN until the episode's last step) and ``measurement`` ``(B, S, T)``
  radians (NaN after a reset);
- the same under ``"target"`` (``(B, T, ...)``) with a learned target;
- ``done``, ``terminated``, ``truncated`` ``(B, 1)``: episodes end by truncation at
  ``max_steps`` (``terminated`` stays False).

``reset`` with a ``_reset`` mask ``(B, 1)`` starts new episodes only there (what collectors and
``rollout(..., break_when_any_done=False)`` do). ``set_seed(seed)`` makes sub-env ``i``'s next
reset use ``seed + i``, which gives exactly the episode of ``multiseek.parallel_env()`` reset
with ``seed + i``; later resets continue each sub-env's generator. The belief runs on the
config's ``backend`` (``numpy`` or ``torch``); tensors are handed out on ``device``.

Needs the ``marl`` extra (``pip install 'multiseek[marl]'``).
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
import torch
from gymnasium.utils import seeding
from numpy.typing import NDArray
from tensordict import NestedKey, TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from multiseek.config import ScenarioConfig
from multiseek.infos import EPISODE_KEYS, batched_infos
from multiseek.observations import (
    seeker_observation_space,
    seeker_observations,
    target_observation_space,
    target_observations,
)
from multiseek.rng import check_seed
from multiseek.sim import Simulator, check_batch_size
from multiseek.world.dynamics import DISCRETE_VELOCITIES, N_DISCRETE_ACTIONS

__all__ = ["SEEKER_GROUP", "TARGET_GROUP", "MultiSeekTorchEnv"]

SEEKER_GROUP = "seeker"
TARGET_GROUP = "target"
_SEEKER_INFO = ("entropy", "collision_penalty", "tracking_error", "filter_reset", *EPISODE_KEYS)
_TARGET_INFO = ("entropy", "tracking_error", "filter_reset", *EPISODE_KEYS)
#: each group's scalar info keys (``(B, n)`` float32), in the order of its info buffer
_INFO_KEYS = {SEEKER_GROUP: _SEEKER_INFO, TARGET_GROUP: _TARGET_INFO}


class MultiSeekTorchEnv(EnvBase):
    """``num_envs`` multiseek scenarios as one batched TorchRL env (``batch_size=[num_envs]``).

    Keywords are ``ScenarioConfig`` fields, or ``config=``; ``seed`` seeds sub-env ``i`` with
    ``seed + i`` at the first reset; ``device`` is where the tensors go (the simulator runs on
    the CPU, its particle filter on ``config.backend``/``config.device``)."""

    def __init__(
        self,
        num_envs: int,
        config: ScenarioConfig | None = None,
        seed: int | None = None,
        device: str | torch.device = "cpu",
        **config_kwargs: Any,
    ) -> None:
        self.num_envs = check_batch_size(num_envs, "num_envs")
        self.config = ScenarioConfig.from_kwargs(config, **config_kwargs)
        super().__init__(device=device, batch_size=torch.Size([self.num_envs]))
        self._sim = Simulator(self.config, self.num_envs)
        # outputs are built on the CPU (the simulator's arrays) and moved once when needed
        self._on_cpu = self.device.type == "cpu"
        self._build_device = self.device if self._on_cpu else None
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._pending_seeds: list[int | None] = [None] * self.num_envs
        self.group_map = {SEEKER_GROUP: self.config.seeker_names}
        if self.config.learned_target:
            self.group_map[TARGET_GROUP] = self.config.target_names
        self._make_specs()
        if seed is not None:
            self.set_seed(seed)

    @property
    def simulator(self) -> Simulator:
        """The batched core (``B = num_envs``)."""
        return self._sim

    # ------------------------------------------------------------------ specs
    def _group_specs(
        self, n_agents: int, obs_space: Any, action_mode: str, info_keys: tuple[str, ...]
    ) -> tuple[Composite, Composite, Composite]:
        """Observation (with info), action and reward specs of one group of ``n_agents``."""
        b, dev = self.num_envs, self.device
        shape = torch.Size([b, n_agents])
        obs_shape = shape + torch.Size(obs_space.shape)
        low = torch.as_tensor(obs_space.low, dtype=torch.float32).expand(obs_shape)
        high = torch.as_tensor(obs_space.high, dtype=torch.float32).expand(obs_shape)
        info = Composite(
            {key: Unbounded(shape=shape, dtype=torch.float32, device=dev) for key in info_keys},
            shape=shape,
            device=dev,
        )
        if "collision_penalty" in info_keys:  # a seeker group: its readings of every target
            t = self.config.n_targets
            info["measurement"] = Unbounded(shape=(*shape, t), dtype=torch.float32, device=dev)
        observation = Composite(
            {
                "observation": Bounded(low, high, obs_shape, dtype=torch.float32, device=dev),
                "info": info,
            },
            shape=shape,
            device=dev,
        )
        if action_mode == "discrete":
            act: Categorical | Bounded = Categorical(
                N_DISCRETE_ACTIONS, shape=shape, dtype=torch.int64, device=dev
            )
        else:
            act = Bounded(-1.0, 1.0, (*shape, 2), dtype=torch.float32, device=dev)
        action = Composite({"action": act}, shape=shape, device=dev)
        reward = Composite(
            {"reward": Unbounded(shape=(*shape, 1), dtype=torch.float32, device=dev)},
            shape=shape,
            device=dev,
        )
        return observation, action, reward

    def _done_spec(self, shape: tuple[int, ...]) -> dict[str, Categorical]:
        return {
            key: Categorical(2, shape=(*shape, 1), dtype=torch.bool, device=self.device)
            for key in ("done", "terminated", "truncated")
        }

    def _make_specs(self) -> None:
        c, b, dev = self.config, self.num_envs, self.device
        groups = {
            SEEKER_GROUP: self._group_specs(
                c.n_seekers, seeker_observation_space(c), c.action_mode, _SEEKER_INFO
            )
        }
        if c.learned_target:
            groups[TARGET_GROUP] = self._group_specs(
                c.n_targets, target_observation_space(c), c.target_actions, _TARGET_INFO
            )
        sizes = {SEEKER_GROUP: c.n_seekers, TARGET_GROUP: c.n_targets}
        self.full_observation_spec = Composite(
            {g: spec[0] for g, spec in groups.items()}, shape=(b,), device=dev
        )
        self.full_action_spec = Composite(
            {g: spec[1] for g, spec in groups.items()}, shape=(b,), device=dev
        )
        self.full_reward_spec = Composite(
            {g: spec[2] for g, spec in groups.items()}, shape=(b,), device=dev
        )
        done: dict[str, Any] = self._done_spec((b,))
        for g in groups:
            done[g] = Composite(self._done_spec((b, sizes[g])), shape=(b, sizes[g]), device=dev)
        self.full_done_spec = Composite(done, shape=(b,), device=dev)

    # ------------------------------------------------------------------ seeds
    def _set_seed(self, seed: int | None) -> None:
        """Sub-env ``i``'s next reset uses ``seed + i`` (None: fresh OS entropy); a seed that
        is not None or a non-negative integer is a ValueError before anything is stored."""
        seed = check_seed(seed)
        if seed is None:
            self._pending_seeds = [None] * self.num_envs
            self._rngs = [None] * self.num_envs
            return
        self._pending_seeds = [seed + i for i in range(self.num_envs)]

    # ------------------------------------------------------------------ reset
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        ids = self._reset_ids(tensordict)
        if ids:
            rngs = []
            for i in ids:
                rng = self._rngs[i]
                if self._pending_seeds[i] is not None or rng is None:
                    # what MultiSeekEnv.reset(seed) uses: gymnasium's seeding of the seed
                    rng, _ = seeding.np_random(self._pending_seeds[i])
                    self._rngs[i] = rng
                    self._pending_seeds[i] = None
                rngs.append(rng)
            self._sim.reset(rngs, env_ids=ids)
        not_done = np.zeros(self.num_envs, dtype=bool)
        return self._output(not_done, None)

    def _reset_ids(self, tensordict: TensorDictBase | None) -> list[int]:
        """The sub-envs a reset call starts over: those of ``_reset`` (root, or any agent's
        in a group), all without a mask."""
        if tensordict is None:
            return list(range(self.num_envs))
        mask = tensordict.get("_reset", None)
        if mask is None:
            masks = [tensordict.get((g, "_reset"), None) for g in self.group_map]
            found = [m.reshape(self.num_envs, -1).any(-1) for m in masks if m is not None]
            if not found:
                return list(range(self.num_envs))
            mask = torch.stack(found).any(0)
        return torch.nonzero(mask.reshape(self.num_envs)).reshape(-1).tolist()

    # ------------------------------------------------------------------- step
    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        c = self.config
        seeker_u = self._velocities(tensordict, SEEKER_GROUP, c.action_mode)
        target_u = None
        if c.learned_target:
            target_u = self._velocities(tensordict, TARGET_GROUP, c.target_actions)
        result = self._sim.step_unchecked(seeker_u, target_u)  # checked by _velocities
        rewards = {SEEKER_GROUP: result.seeker_rewards, TARGET_GROUP: result.target_rewards}
        return self._output(result.truncated, rewards)

    def _velocities(self, tensordict: TensorDictBase, group: str, mode: str) -> NDArray[np.float64]:
        """Velocity fractions ``(B, n, 2)`` of a group's actions; a ValueError for an action
        outside its spec (a wrong shape, an index not in ``[0, 13)``, a value outside
        ``[-1, 1]`` or NaN)."""
        a = tensordict.get((group, "action")).detach().cpu().numpy()
        n = self.config.n_seekers if group == SEEKER_GROUP else self.config.n_targets
        shape = (self.num_envs, n) if mode == "discrete" else (self.num_envs, n, 2)
        if a.shape != shape:
            raise ValueError(
                f"({group!r}, 'action') must have shape {shape} ({mode} actions), got {a.shape}"
            )
        if mode == "discrete":
            if a.dtype.kind not in "iu" or np.any((a < 0) | (a >= N_DISCRETE_ACTIONS)):
                raise ValueError(
                    f"discrete actions must be integers in [0, {N_DISCRETE_ACTIONS}), got {a}"
                )
            return cast("NDArray[np.float64]", DISCRETE_VELOCITIES[a])
        a = a.astype(np.float64)
        if not np.all(np.isfinite(a)) or np.any(np.abs(a) > 1.0):
            raise ValueError(f"continuous actions must be finite and lie in [-1, 1], got {a}")
        return cast("NDArray[np.float64]", a)

    # ----------------------------------------------------------------- output
    def _output(
        self, truncated: NDArray[np.bool_], rewards: dict[str, NDArray[np.float64]] | None
    ) -> TensorDictBase:
        """The tensordict of the current state: observations, infos, done flags and (after a
        step) rewards of every group.

        Every leaf is a fresh tensor (nothing aliases the simulator's arrays, which a later
        reset writes into), made with few copies: the float32 infos of a group are rows of one
        buffer, its done flags rows of another, each handed to torch without a copy. The
        tensordicts are built unchecked (``TensorDict._new_unsafe``, as TorchRL's own
        ``GymLikeEnv`` and ``BraxEnv`` steps do): every leaf is made here with the shape and
        dtype of its spec (``check_env_specs`` in the tests holds this)."""
        sim, b = self._sim, self.num_envs
        seeker_info, target_info = batched_infos(sim)
        flags = np.zeros((3, b, 1), dtype=bool)  # done, terminated, truncated
        flags[0, :, 0] = truncated
        flags[2, :, 0] = truncated
        done, terminated, trunc = torch.from_numpy(flags).unbind(0)
        source: dict[NestedKey, Any] = {"done": done, "terminated": terminated, "truncated": trunc}
        source[SEEKER_GROUP] = self._group_output(
            SEEKER_GROUP, seeker_observations(sim), seeker_info, truncated, rewards
        )
        if self.config.learned_target:
            source[TARGET_GROUP] = self._group_output(
                TARGET_GROUP, target_observations(sim), target_info, truncated, rewards
            )
        out = TensorDict._new_unsafe(source, batch_size=self.batch_size, device=self._build_device)
        return out if self._on_cpu else out.to(self.device)

    def _group_output(
        self,
        group: str,
        observation: NDArray[np.float32],
        info: dict[str, NDArray[np.float64]],
        truncated: NDArray[np.bool_],
        rewards: dict[str, NDArray[np.float64]] | None,
    ) -> TensorDict:
        """One group's tensordict ``(B, n)``: observation, info (the spec's scalar keys as rows
        of one float32 buffer, then ``measurement`` for seekers), done flags and reward."""
        keys = _INFO_KEYS[group]
        b, n = observation.shape[:2]
        rows = np.empty((len(keys), b, n), dtype=np.float32)
        for row, key in zip(rows, keys, strict=True):
            np.copyto(row, info[key], casting="same_kind")
        info_td: dict[str, torch.Tensor] = dict(
            zip(keys, torch.from_numpy(rows).unbind(0), strict=True)
        )
        if "measurement" in info:
            info_td["measurement"] = torch.from_numpy(np.array(info["measurement"], np.float32))
        flags = np.zeros((3, b, n, 1), dtype=bool)  # done, terminated, truncated
        flags[0] = flags[2] = truncated[:, None, None]
        done, terminated, trunc = torch.from_numpy(flags).unbind(0)
        fields: dict[NestedKey, Any] = {
            "observation": torch.from_numpy(np.ascontiguousarray(observation, dtype=np.float32)),
            "info": info_td,
            "done": done,
            "terminated": terminated,
            "truncated": trunc,
        }
        if rewards is not None:
            reward = np.array(rewards[group], dtype=np.float32)[..., None]
            fields["reward"] = torch.from_numpy(reward)
        # the nested info dict becomes a sub-tensordict of the same batch size
        return TensorDict._new_unsafe(
            fields, batch_size=torch.Size((b, n)), device=self._build_device
        )
