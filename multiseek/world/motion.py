"""The target motion the beliefs assume (SPEC 3), written once: ``TargetMotionModel``.

State ``[n, e, vn, ve]`` (metres north and east in ``[0, area]``, m/s). One predict step:

    pos += vel dt + N(0, position_noise^2),   vel += N(0, sigma_v^2)   (per axis),

velocities clipped to ``[-prior_velocity, prior_velocity]``, positions reflected at the walls
``0`` and ``area`` (the velocity component flipped where a position was reflected). The noise is
per predict step, whatever ``dt``. ``sigma_v`` is ``velocity_noise``; with
``motion_model="manoeuvre"`` a fixed, evenly spread fraction ``manoeuvre_fraction`` of a
filter's particle slots uses ``manoeuvre_velocity_noise`` instead (a two-component mixture:
``velocity_noise_per_slot``), whose moment-matched Gaussian is what ``process_noise`` gives
the EKF and the Cramér-Rao bound. The prior: positions uniform over the area, velocities
uniform in ``[-prior_velocity, prior_velocity]`` per axis.

The particle filter (``belief.particle``, numpy reference), its torch backend, the EKF, the
bound (``multiseek.bounds``), the floor and the ``greedy`` controller take this model from here;
the compiled kernels of ``belief.kernels`` implement ``predict`` in one loop and are tested
against it bit for bit. ``world.dynamics.move_targets`` bounces the true scripted targets with
the same ``reflect_at_walls``; a learned target, whose action sets its velocity, is clipped to
the area instead (SPEC 1), so there the belief's reflection is a model of the truth, not it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from multiseek.arrays import Floats
from multiseek.config import ScenarioConfig

if TYPE_CHECKING:
    import torch

#: particles are float32
DTYPE = np.float32


def reflect_at_walls(pos: Floats, vel: Floats | None, area: float) -> None:
    """Reflect positions ``pos (2, ...)`` or ``(..., 2)`` in place at the walls ``0`` and
    ``area`` (metres; ``-p`` below 0, ``2 area - p`` above), flip the matching components of
    ``vel`` (same shape; None: positions only) and clip what is still outside (a step longer
    than the area). Exact where a position stayed inside; computed in ``pos``'s dtype."""
    dtype = pos.dtype.type
    edge = dtype(area)
    low = pos < 0
    high = pos > edge
    np.negative(pos, out=pos, where=low)
    np.subtract(dtype(2) * edge, pos, out=pos, where=high)
    if vel is not None:
        low |= high
        np.negative(vel, out=vel, where=low)
    np.minimum(pos, edge, out=pos)
    np.maximum(pos, 0, out=pos)


@dataclass(frozen=True)
class TargetMotionModel:
    """The belief's target motion (see the module docstring). Metres, m/s, per predict step.

    ``manoeuvre_fraction`` is 0 for the plain constant-velocity model (``motion_model="cv"``).
    """

    area_size: float
    position_noise: float
    velocity_noise: float
    prior_velocity: float
    manoeuvre_fraction: float = 0.0
    manoeuvre_velocity_noise: float = 0.0

    def __post_init__(self) -> None:
        for name in ("area_size", "prior_velocity"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"TargetMotionModel {name} must be positive, got {value!r}")
        for name in ("position_noise", "velocity_noise", "manoeuvre_velocity_noise"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"TargetMotionModel {name} must be >= 0, got {value!r}")
        if not 0.0 <= self.manoeuvre_fraction <= 1.0:
            raise ValueError(
                f"TargetMotionModel manoeuvre_fraction must lie in [0, 1], "
                f"got {self.manoeuvre_fraction!r}"
            )

    @classmethod
    def from_config(cls, config: ScenarioConfig) -> TargetMotionModel:
        """The model of ``config`` (``motion_model`` ``"cv"`` or ``"manoeuvre"``)."""
        manoeuvre = config.motion_model == "manoeuvre"
        return cls(
            area_size=float(config.area_size),
            position_noise=float(config.position_noise),
            velocity_noise=float(config.velocity_noise),
            prior_velocity=float(config.prior_velocity),
            manoeuvre_fraction=float(config.manoeuvre_fraction) if manoeuvre else 0.0,
            manoeuvre_velocity_noise=float(config.manoeuvre_velocity_noise),
        )

    # ------------------------------------------------------------ linear model
    def transition(self, dt: float) -> NDArray[np.float64]:
        """Constant-velocity transition ``F (4, 4)`` over ``dt`` seconds."""
        f = np.eye(4)
        f[0, 2] = f[1, 3] = dt
        return f

    def velocity_variance(self) -> float:
        """Variance (m/s)^2 per axis of the velocity noise of one step: the mixture's
        ``(1 - f) velocity_noise^2 + f manoeuvre_velocity_noise^2`` (``velocity_noise^2`` for
        the constant-velocity model)."""
        f = self.manoeuvre_fraction
        if f == 0.0:
            return self.velocity_noise**2
        return (1 - f) * self.velocity_noise**2 + f * self.manoeuvre_velocity_noise**2

    def process_noise(self, dt: float = 1.0) -> NDArray[np.float64]:
        """Process noise ``Q (4, 4)`` of one predict step: ``position_noise^2`` m^2 per position
        axis and ``velocity_variance()`` per velocity axis, diagonal. The particle filter adds
        its noise per step, independently of the velocity integration, so ``Q`` does not
        depend on ``dt`` (accepted for the interface, seconds)."""
        return np.diag([self.position_noise**2] * 2 + [self.velocity_variance()] * 2)

    def velocity_noise_per_slot(self, n_particles: int) -> NDArray[np.float64]:
        """Velocity noise ``(N,)`` m/s of each particle slot: ``manoeuvre_velocity_noise`` on an
        evenly spread ``manoeuvre_fraction`` of the slots, ``velocity_noise`` on the rest."""
        k = np.arange(n_particles)
        f = self.manoeuvre_fraction
        manoeuvring = np.floor((k + 1) * f) > np.floor(k * f)
        return np.where(manoeuvring, self.manoeuvre_velocity_noise, self.velocity_noise)

    # ------------------------------------------------------------------ prior
    def prior_mean(self) -> NDArray[np.float64]:
        """Mean ``(4,)`` of the prior: the centre of the area, at rest."""
        a = self.area_size
        return np.array([a / 2, a / 2, 0.0, 0.0])

    def prior_covariance(self) -> NDArray[np.float64]:
        """Covariance ``(4, 4)`` of the uniform prior: ``area^2 / 12`` m^2 per position axis,
        ``prior_velocity^2 / 3`` (m/s)^2 per velocity axis."""
        a, v = self.area_size, self.prior_velocity
        return np.diag([a * a / 12, a * a / 12, v * v / 3, v * v / 3])

    def sample_prior(self, rng: np.random.Generator, count: int) -> NDArray[np.float32]:
        """``(count, 4)`` float32 states from the prior, drawn from ``rng`` (positions first)."""
        out = np.empty((count, 4), dtype=DTYPE)
        out[:, :2] = rng.uniform(0.0, self.area_size, size=(count, 2))
        out[:, 2:] = rng.uniform(-self.prior_velocity, self.prior_velocity, size=(count, 2))
        return out

    # ---------------------------------------------------------------- predict
    def predict(
        self,
        state: NDArray[np.float32],
        noise: NDArray[np.float32],
        dt: float,
        velocity_sigma: NDArray[np.float32] | np.float32,
    ) -> None:
        """One predict step in place on component-major float32 particles ``state (4, ...,
        N)`` with standard-normal ``noise`` of the same shape (consumed: scaled in place).
        ``velocity_sigma`` is a float32 or the ``(N,)`` float32 ``velocity_noise_per_slot``.
        ``noise`` scaled to the step's noise (``position_noise`` and ``velocity_sigma``), then
        ``predict_with_noise``."""
        if self.position_noise != 1.0:
            noise[:2] *= DTYPE(self.position_noise)
        noise[2:] *= velocity_sigma
        self.predict_with_noise(state, noise, dt)

    def predict_with_noise(
        self,
        state: NDArray[np.float32],
        step: NDArray[np.float32],
        dt: float,
        velocity_bound: NDArray[np.float32] | None = None,
    ) -> None:
        """``predict`` with the step's additive noise ``step (4, ..., N)`` float32 already
        drawn and scaled (the regularised filter's correlated jitter plus process noise):
        ``pos += vel dt + step_pos``, ``vel += step_vel``, clipped and reflected. The velocity
        is clipped to ``+-prior_velocity``, or to ``+-velocity_bound`` (float32 m/s, of the
        shape ``(..., N)``: the Rao-Blackwellised filter's box for its means)."""
        pos, vel = state[:2], state[2:]
        if dt == 1.0:
            pos += vel  # vel * 1 is vel exactly
        else:
            pos += vel * DTYPE(dt)
        pos += step[:2]
        vel += step[2:]
        vmax = DTYPE(self.prior_velocity) if velocity_bound is None else velocity_bound
        np.minimum(vel, vmax, out=vel)
        np.maximum(vel, -vmax, out=vel)
        area = DTYPE(self.area_size)
        if np.minimum.reduce(pos, axis=None) < 0 or np.maximum.reduce(pos, axis=None) > area:
            reflect_at_walls(pos, vel, self.area_size)

    def predict_torch(
        self,
        state: torch.Tensor,
        noise: torch.Tensor,
        dt: float,
        velocity_sigma: torch.Tensor | float | None,
        velocity_bound: torch.Tensor | None = None,
    ) -> None:
        """``predict`` on a float32 torch tensor ``state (4, ..., N)`` (the torch backend), in
        place, with ``noise`` of the same shape (consumed); ``velocity_sigma=None``: ``noise``
        is the step's additive noise, already scaled (``predict_with_noise``, whose
        ``velocity_bound`` this takes as a float32 tensor)."""
        import torch

        pos, vel = state[:2], state[2:]
        if dt == 1.0:
            pos.add_(vel)  # vel * 1 is vel exactly
        else:
            pos.add_(vel, alpha=dt)
        if self.position_noise == 1.0 or velocity_sigma is None:
            pos.add_(noise[:2])
        else:
            pos.add_(noise[:2], alpha=self.position_noise)
        step = noise[2:]
        if velocity_sigma is not None:
            step.mul_(velocity_sigma)
        vel.add_(step)
        if velocity_bound is None:  # (torch types clamp_'s float and tensor bounds apart)
            vmax = float(DTYPE(self.prior_velocity))
            vel.clamp_(-vmax, vmax)
        else:
            vel.clamp_(-velocity_bound, velocity_bound)
        area = float(DTYPE(self.area_size))
        low, high = pos.aminmax()
        if bool(low < 0) or bool(high > area):
            # reflect_at_walls in torch
            below, above = pos < 0, pos > area
            pos.copy_(torch.where(below, -pos, torch.where(above, 2 * area - pos, pos)))
            vel.copy_(torch.where(below | above, -vel, vel))
            pos.clamp_(0.0, area)

    def predict_mean(self, particles: Floats, dt: float) -> NDArray[np.float32]:
        """Particles ``(..., 4)`` moved by their own velocity for ``dt`` seconds without noise,
        reflected at the walls (a new float32 array)."""
        out = np.array(particles, dtype=DTYPE)
        pos, vel = out[..., :2], out[..., 2:]
        pos += vel * DTYPE(dt)
        if (pos < 0).any() or (pos > DTYPE(self.area_size)).any():
            reflect_at_walls(pos, vel, self.area_size)
        return out

    def kernel_constants(self) -> dict[str, Any]:
        """The float32 parameters of the compiled predict kernel: ``position_noise``,
        ``prior_velocity`` and ``area_size``."""
        return {
            "position_noise": DTYPE(self.position_noise),
            "prior_velocity": DTYPE(self.prior_velocity),
            "area_size": DTYPE(self.area_size),
        }
