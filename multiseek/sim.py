"""The batched simulator: the one place where world, sensor, belief, rewards and metrics meet.

``Simulator(config, batch_size)`` holds ``B`` environments. ``reset(rngs, options, env_ids)``
draws initial states; ``step(seeker_u, target_u)`` moves seekers ``(B, S, 2)`` and targets
``(B, T, 2)`` (velocities as fractions of full speed, ``[north, east]``), draws the readings,
updates the belief (predict, weight, resample) and scores the new state. Everything is
batch-first; the PettingZoo env is this at ``B = 1``.
"""

from __future__ import annotations

import operator
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from multiseek.arrays import Floats, mean_last, sum_last
from multiseek.belief.particle import ParticleBelief
from multiseek.config import ScenarioConfig, check_belief_memory
from multiseek.metrics import EpisodeMetrics
from multiseek.rewards import seeker_rewards_of, target_rewards
from multiseek.rng import Generators, check_generators, standard_normal
from multiseek.world import dynamics
from multiseek.world import kernels as world_kernels
from multiseek.world.sensors import BearingSensor, Sensor, make_sensor, reading_draws
from multiseek.world.state import WorldState


class Belief(Protocol):
    """What the simulator needs of a belief (particle filter or EKF), batch-first."""

    reset_flags: NDArray[np.bool_]

    @property
    def particles(self) -> NDArray[np.float32]: ...
    @property
    def weights(self) -> NDArray[np.float64]: ...

    def initialize(self, rngs: Generators, env_ids: Sequence[int] | None = None) -> None: ...
    def predict(self, rngs: Generators, dt: float) -> None: ...
    def update(
        self, rngs: Generators, z: Floats, seekers: Floats, sensor: Sensor
    ) -> NDArray[np.bool_]: ...
    def resample(self, rngs: Generators) -> None: ...
    def advance(
        self, rngs: Generators, dt: float, z: Floats, seekers: Floats, sensor: Sensor, radius: float
    ) -> NDArray[np.float64]:
        """``predict``, ``update``, ``resample``; the mass within ``radius`` of each seeker."""
        ...

    def estimate(self) -> NDArray[np.float64]: ...
    def covariance(self) -> NDArray[np.float64]: ...
    def spread(self) -> NDArray[np.float64]: ...
    def entropy(self) -> NDArray[np.float64]: ...
    def mass_within(self, points: Floats, radius: float) -> NDArray[np.float64]: ...
    def image(self) -> NDArray[np.float32]: ...


def make_belief(config: ScenarioConfig, batch_size: int) -> Belief:
    """The belief the config names (``particle``, ``ekf`` or ``ukf``) on its ``backend``;
    a ValueError before allocating anything when it would not fit in memory."""
    check_belief_memory(config, batch_size)
    if config.belief == "ukf":
        from multiseek.belief.ukf import UKFBelief

        return UKFBelief(config, batch_size)
    if config.belief == "ekf":
        from multiseek.belief.ekf import EKFBelief

        return EKFBelief(config, batch_size)
    if config.backend == "torch":
        from multiseek.belief.torch_particle import TorchParticleBelief

        return TorchParticleBelief(config, batch_size)
    return ParticleBelief(config, batch_size)


@dataclass
class StepResult:
    """What one batched step produced (all after the step's motion and update)."""

    seeker_rewards: NDArray[np.float64]  # (B, S)
    target_rewards: NDArray[np.float64]  # (B, T)
    truncated: NDArray[np.bool_]  # (B,)


def _check_states(
    name: str, value: Any, shape: tuple[int, int], area: float
) -> NDArray[np.float64]:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"reset option {name!r} must be numbers, got {value!r}") from err
    if arr.shape != shape:
        raise ValueError(f"reset option {name!r} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"reset option {name!r} must be finite, got {arr.tolist()}")
    pos = arr[:, :2]
    if np.any(pos < 0) or np.any(pos > area):
        raise ValueError(
            f"reset option {name!r} positions must lie in [0, {area}], got {pos.tolist()}"
        )
    return arr


def check_velocities(
    name: str, value: Any, shape: tuple[int, int, int]
) -> NDArray[np.integer | np.floating]:
    """``value`` as an array (no copy of an array), or a ValueError naming ``name``, the
    expected shape ``shape`` (``(B, n, 2)``) and the value: velocities are finite numbers
    (fractions of full speed, ``[north, east]``) of exactly that shape."""
    what = "(B, S, 2)" if name == "seeker_u" else "(B, T, 2)"
    try:
        arr = value if isinstance(value, np.ndarray) else np.asarray(value)
    except (TypeError, ValueError) as err:
        raise ValueError(
            f"{name} must be finite numbers of shape {what} = {shape}, got {value!r}"
        ) from err
    if arr.shape != shape:
        raise ValueError(
            f"{name} must have shape {what} = {shape} (velocities as fractions of full "
            f"speed), got shape {arr.shape}: {value!r}"
        )
    if arr.dtype.kind not in "iuf":
        raise ValueError(f"{name} must be finite numbers, got dtype {arr.dtype}: {value!r}")
    if np.count_nonzero(np.isfinite(arr)) != arr.size:  # (cheaper than .all() on small arrays)
        raise ValueError(f"{name} must be finite, got {value!r}")
    return arr


def check_batch_size(value: object, name: str = "batch_size") -> int:
    """``value`` as an int, or a ValueError naming ``name`` and the value: a batch of
    environments is a positive integer (not a bool)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


#: the keys of ``reset``'s ``options`` that the simulator reads (``reset_options``)
RESET_OPTIONS = ("seekers", "targets")


def reset_options(
    config: ScenarioConfig, options: Any, extra: tuple[str, ...] = ()
) -> dict[str, NDArray[np.float64]]:
    """The checked initial ``seekers`` ``(S, 3)`` (heading wrapped to ``[0, 2 pi)``) and
    ``targets`` ``(T, 4)`` of ``reset``'s ``options`` (a mapping or None), as new arrays, or a
    ValueError naming the option and the value. A key neither of ``RESET_OPTIONS`` nor of
    ``extra`` (the keys a face reads itself, such as ``reset_mask``) is ignored with a
    UserWarning listing the known ones (PettingZoo's ``api_test`` passes ``{"options": 1}``).
    The faces call it before they re-seed, so that a refused reset changes nothing."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ValueError(f"reset options must be a dict or None, got {options!r}")
    known = RESET_OPTIONS + extra
    unknown = [key for key in options if key not in known]
    if unknown:  # ignored, as Gymnasium's and PettingZoo's envs do, but never silently
        warnings.warn(
            f"unknown reset option(s) {', '.join(repr(k) for k in unknown)} ignored; the known "
            f"options are {', '.join(repr(k) for k in known)}",
            UserWarning,
            stacklevel=3,
        )
    fixed: dict[str, NDArray[np.float64]] = {}
    if options.get("seekers") is not None:
        seekers = _check_states(
            "seekers", options["seekers"], (config.n_seekers, 3), config.area_size
        )
        seekers[:, 2] = np.mod(seekers[:, 2], 2 * np.pi)
        fixed["seekers"] = seekers
    if options.get("targets") is not None:
        targets = _check_states(
            "targets", options["targets"], (config.n_targets, 4), config.area_size
        )
        speed = np.hypot(targets[:, 2], targets[:, 3])
        if np.any(speed > config.target_speed * (1 + 1e-9)):
            raise ValueError(
                f"reset option 'targets' velocities must not exceed target_speed "
                f"{config.target_speed} m/s, got speeds {speed.tolist()}"
            )
        fixed["targets"] = targets
    return fixed


class Simulator:
    """``B`` environments of one scenario, stepped together."""

    def __init__(self, config: ScenarioConfig, batch_size: int = 1) -> None:
        batch_size = check_batch_size(batch_size)
        check_belief_memory(config, batch_size)  # before any (B, ...) array
        self.config = config
        self.batch_size = batch_size
        self.sensor: Sensor = make_sensor(config)
        # the bearing sensor's noise (radians) where the world's step may run compiled
        self._bearing_sigma = self.sensor.sigma if type(self.sensor) is BearingSensor else None
        self.state = WorldState.empty(batch_size, config.n_seekers, config.n_targets)
        self.belief = make_belief(config, batch_size)
        self.metrics = EpisodeMetrics(config, batch_size)
        # world stream (targets, sensor noise) and belief stream of each environment
        self.rngs: list[np.random.Generator] = [np.random.default_rng(0)] * batch_size
        self.belief_rngs: list[np.random.Generator] = [np.random.default_rng(1)] * batch_size
        self.belief_seeds = np.zeros(batch_size, dtype=np.int64)
        b, s, t = batch_size, config.n_seekers, config.n_targets
        self.measurements = np.full((b, s, t), np.nan)
        self.seeker_reward = np.zeros((b, s))
        self.target_reward = np.zeros((b, t))
        self._refresh(np.arange(b))
        self._ever_reset = np.zeros(b, dtype=bool)  # which environments have had a reset
        self._all_reset = False

    # ------------------------------------------------------------------ reset
    def reset(
        self,
        rngs: Generators,
        options: Mapping[str, Any] | None = None,
        env_ids: Sequence[int] | None = None,
    ) -> None:
        """Start new episodes in ``env_ids`` (all if None; distinct integers in ``[0, B)``),
        ``rngs[i]`` (a ``numpy.random.Generator``) driving ``env_ids[i]`` from now on.
        ``options`` may fix ``seekers`` ``(S, 3)`` and ``targets`` ``(T, 4)``. A bad argument
        is a ValueError naming it, before anything changes."""
        c = self.config
        ids = self._check_env_ids(env_ids)
        # one per environment reset
        rngs = check_generators(rngs, len(ids))
        fixed = reset_options(c, options)
        seekers, targets = fixed.get("seekers"), fixed.get("targets")
        st = self.state
        for rng, b in zip(rngs, ids, strict=True):
            self.rngs[b] = rng
            # the belief draws from its own stream, seeded from the world's, so that a filter
            # replayed on the same readings with `belief_seeds[b]` reproduces it exactly
            self.belief_seeds[b] = rng.integers(0, 2**62)
            self.belief_rngs[b] = np.random.default_rng(int(self.belief_seeds[b]))
            motions = c.episode_motions()
            # a mixture draws the episode's motion first; a single motion draws nothing here
            st.motion[b] = rng.integers(len(motions)) if len(motions) > 1 else 0
            init_targets, waypoints = dynamics.initial_targets(rng, c, motions[st.motion[b]])
            st.targets[b] = init_targets if targets is None else targets
            st.waypoints[b] = waypoints
            if seekers is None:
                st.seekers[b, :, :2] = c.area_size / 2
                st.seekers[b, :, 2] = 0.0
            else:
                st.seekers[b] = seekers
            st.step[b] = 0
        self.belief.initialize([self.belief_rngs[b] for b in ids], ids)
        self.metrics.reset(ids)
        self.measurements[ids] = np.nan
        self.seeker_reward[ids] = 0.0
        self.target_reward[ids] = 0.0
        self._refresh(np.asarray(ids))
        self._ever_reset[ids] = True
        self._all_reset = bool(self._ever_reset.all())

    def _check_env_ids(self, env_ids: Sequence[int] | None) -> list[int]:
        """``env_ids`` as a list of ints (all environments for None), or a ValueError naming
        it and the value: distinct integers (not bools) in ``[0, B)``."""
        b = self.batch_size
        if env_ids is None:
            return list(range(b))
        problem = f"env_ids must be distinct integers in [0, {b}) (batch_size {b})"
        if isinstance(env_ids, (str, bytes, Mapping)):
            raise ValueError(f"{problem}, got {env_ids!r}")
        try:
            ids = list(env_ids)
        except TypeError as err:
            raise ValueError(f"{problem}, got {env_ids!r}") from err
        out = []
        for i in ids:
            try:  # any integer-like entry (numpy's, a 0-d integer tensor), never a bool
                index = None if isinstance(i, (bool, np.bool_)) else operator.index(i)
            except TypeError:
                index = None
            if index is None or not 0 <= index < b:
                raise ValueError(f"{problem}, got {env_ids!r} (entry {i!r})")
            out.append(index)
        if len(set(out)) != len(out):
            raise ValueError(f"{problem}, got {env_ids!r} (an environment named twice)")
        return out

    # ------------------------------------------------------------------- step
    def step(self, seeker_u: Any, target_u: Any = None) -> StepResult:
        """Advance every environment by one step ``dt`` (each must have been reset) with the
        seekers' velocities ``seeker_u`` ``(B, S, 2)`` and, with ``learned_target``, the
        targets' ``target_u`` ``(B, T, 2)`` (fractions of full speed, ``[north, east]``; the
        norm is clipped to 1). Velocities of another shape, not numbers or not finite are a
        ValueError naming ``seeker_u`` or ``target_u``, before anything moves."""
        c = self.config
        seeker_u = check_velocities("seeker_u", seeker_u, (self.batch_size, c.n_seekers, 2))
        if target_u is not None:
            target_u = check_velocities("target_u", target_u, (self.batch_size, c.n_targets, 2))
        return self.step_unchecked(seeker_u, target_u)

    def step_unchecked(self, seeker_u: Floats, target_u: Floats | None = None) -> StepResult:
        """``step`` without the checks of the velocities (``check_velocities``): for the faces,
        whose checked actions give velocities of the right shape and finite values."""
        if not self._all_reset:
            never = np.flatnonzero(~self._ever_reset).tolist()
            raise ValueError(f"step() called before reset(): environments {never} never reset")
        c = self.config
        st = self.state
        rngs = self.rngs
        if c.learned_target:
            if target_u is None:
                raise ValueError("learned_target=True needs target velocities")
            target_vel = dynamics.clip_norm(target_u) * c.target_speed
        else:
            target_vel, st.waypoints = dynamics.scripted_target_velocity(
                st.targets, st.seekers, st.waypoints, rngs, c, st.motion
            )
        z: NDArray[np.float64]
        sigma = self._compiled_world_sigma()
        if sigma is not None:  # the same arithmetic compiled (world.kernels.move_and_read)
            # the sensor's draws, as BearingSensor.sample makes them (shapes only)
            noise = reading_draws(standard_normal, rngs, st.seekers, st.targets)
            seekers, targets = np.empty_like(st.seekers), np.empty_like(st.targets)
            z = np.empty(noise.shape)
            world_kernels.move_and_read(
                st.seekers,
                np.ascontiguousarray(seeker_u, dtype=np.float64),
                st.targets,
                np.ascontiguousarray(target_vel, dtype=np.float64),
                noise,
                c.seeker_speed,
                c.dt,
                c.area_size,
                sigma,
                c.learned_target,
                seekers,
                targets,
                z,
            )
            st.seekers, st.targets = seekers, targets
        else:
            st.seekers = dynamics.move_seekers(st.seekers, seeker_u, c)
            st.targets = dynamics.move_targets(st.targets, target_vel, c, clip=c.learned_target)
            z = self.sensor.sample(rngs, st.seekers, st.targets)
        st.step = st.step + 1
        self.measurements = z
        belief = self.belief
        belief_rngs = self.belief_rngs
        collision = belief.advance(belief_rngs, c.dt, z, st.seekers, self.sensor, c.safe_distance)
        self._refresh(None, collision)
        self.metrics.record(
            st.step, self.mean_error, self.collided, mean_last(self.seeker_reward), st.seekers
        )
        return StepResult(self.seeker_reward, self.target_reward, st.step >= c.max_steps)

    def _refresh(
        self, env_ids: NDArray[np.integer] | None, collision: NDArray[np.float64] | None = None
    ) -> None:
        """Recompute the scores of the current state and belief: the tracking error, the true
        distances, ``collided`` (some seeker within ``safe_distance`` of a true target) and the
        rewards (``collision``: the belief mass within ``safe_distance`` of each seeker, when
        already known)."""
        c = self.config
        st = self.state
        self.entropy = self.belief.entropy()
        if collision is None:
            collision = self.belief.mass_within(st.seekers, c.safe_distance)
        self.collision = collision
        est = self.belief.estimate()
        targets, seekers = st.targets, st.seekers
        self.tracking_error: NDArray[np.float64]
        self.true_distance: NDArray[np.float64]
        if self._compiled_world_sigma() is not None:
            self.tracking_error = np.empty(targets.shape[:2])
            self.true_distance = np.empty((*seekers.shape[:2], targets.shape[1]))
            self.collided = np.empty(targets.shape[0], dtype=bool)
            world_kernels.get()["distances"](
                seekers,
                targets,
                est,
                c.safe_distance,
                self.tracking_error,
                self.true_distance,
                self.collided,
            )
        else:
            self.tracking_error = np.hypot(
                targets[..., 0] - est[..., 0], targets[..., 1] - est[..., 1]
            )  # (B, T)
            self.true_distance = np.hypot(
                targets[:, None, :, 0] - seekers[:, :, None, 0],
                targets[:, None, :, 1] - seekers[:, :, None, 1],
            )  # (B, S, T)
            near = self.true_distance < c.safe_distance  # (B, S, T)
            self.collided = np.logical_or.reduce(near.reshape(near.shape[0], -1), axis=1)
        # the per-environment summaries of the rewards, the metrics and the infos, once
        self.mean_entropy = mean_last(self.entropy)
        self.mean_error = mean_last(self.tracking_error)
        self.collision_mass = sum_last(collision)  # (B, S)
        if env_ids is None:
            self.seeker_reward = seeker_rewards_of(self.mean_entropy, self.collision_mass, c)
            self.target_reward = target_rewards(self.entropy, self.tracking_error, c)

    def _compiled_world_sigma(self) -> float | None:
        """The bearing sensor's noise (radians) where the world's step runs through
        ``world.kernels`` (numba, the bearing sensor, the kernels matching numpy here: the
        numpy functions' numbers), else None."""
        return self._bearing_sigma if world_kernels.enabled() else None

    # -------------------------------------------------------------- summaries
    def episode_metrics(self, env: int) -> dict[str, Any]:
        """SPEC 4 metrics of environment ``env`` over the steps taken so far."""
        return self.metrics.summary(env, int(self.state.step[env]))
