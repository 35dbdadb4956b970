"""Prototype: the Rao-Blackwellised filter with its velocity box honoured by moment matching
(docs/belief.md, "The velocity box"; issue 15).

The bootstrap filter clips every particle's velocity to ``+-prior_velocity`` per axis after
each step (``TargetMotionModel.predict_with_noise``). The Rao-Blackwellised filter carries a
particle's velocity as a Gaussian ``N(m, p)`` and clips only the mean ``m``, so its velocity
mass beyond the box is kept: a model that is not the bootstrap filter's, which the replays of
``benchmarks/belief_gap.py`` measure at 50,000 particles (1-3 % above the bootstrap filter).
Here the mean becomes the mean of the clipped velocity instead, per axis

    E[clip(v, -V, V)] = m - E[(v - V)+] + E[(-V - v)+],   v ~ N(m, p)
    E[(v - V)+] = (m - V) Phi((m - V) / s) + s phi((m - V) / s),   s = sqrt(p)

(the variance ``p`` stays shared and unchanged: only the first moment is matched). That is
worse than the default (docs/belief.md): applied every step, it pulls the same uncertainty
inward again and again, where the exact model's clip of a point velocity is idempotent.
Clipping the means at ``prior_velocity - k sqrt(p)`` instead, prototyped here first, is now
the library's ``rao_blackwellised_box_margin``. ``HardClipParticleBelief`` is the library's
step, a check of this code (the default's figures exactly). Numpy only:
``BoxParticleBelief`` turns the compiled kernels off for its own calls, so that its predict
is this one. Use it through ``benchmarks/belief_gap.py --variants '{"box": {"belief_class":
"box_pf:BoxParticleBelief"}}'``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtr

from multiseek.belief import kernels
from multiseek.belief.particle import ParticleBelief
from multiseek.rng import standard_normal_f32
from multiseek.world.motion import reflect_at_walls

_INV_SQRT_2PI = 1.0 / np.sqrt(2.0 * np.pi)


def expected_clip(m: NDArray[np.float64], s: NDArray[np.float64], v: float) -> NDArray[Any]:
    """``E[clip(x, -v, v)]`` for ``x ~ N(m, s^2)`` elementwise (``s > 0``)."""
    hi = (m - v) / s
    lo = (-v - m) / s
    phi_hi = _INV_SQRT_2PI * np.exp(-0.5 * hi * hi)
    phi_lo = _INV_SQRT_2PI * np.exp(-0.5 * lo * lo)
    above = (m - v) * ndtr(hi) + s * phi_hi
    below = (-v - m) * ndtr(lo) + s * phi_lo
    return np.clip(m - above + below, -v, v)


class BoxParticleBelief(ParticleBelief):
    """``ParticleBelief`` (Rao-Blackwellised) whose velocity means are the clipped velocity's."""

    #: clip the means as the library does (``HardClipParticleBelief``)
    hard_clip = False

    def __init__(self, config: Any, batch_size: int) -> None:
        if config.particle_filter != "rao_blackwellised" or config.motion_model != "cv":
            raise ValueError("the box prototype is for the Rao-Blackwellised cv filter")
        super().__init__(config, batch_size)

    def advance(self, *args: Any, **kwargs: Any) -> Any:
        was = kernels.enabled()
        kernels.set_enabled(False)
        try:
            return super().advance(*args, **kwargs)
        finally:
            kernels.set_enabled(was)

    def predict(self, *args: Any, **kwargs: Any) -> None:
        was = kernels.enabled()
        kernels.set_enabled(False)
        try:
            super().predict(*args, **kwargs)
        finally:
            kernels.set_enabled(was)

    def _predict_chunk(self, lo: int, hi: int, rngs: Any, dt: float, calls: Any = None) -> None:
        p = self.state[:, lo:hi]
        noise = standard_normal_f32(rngs, (4, *p.shape[2:])).transpose(1, 0, 2, 3)
        weights = None if self.uniform_weights else self.weights[lo:hi]
        variance = self.velocity_variance[lo:hi]  # (c, T, 1), advanced by _jittered_noise
        step = self._jittered_noise(p, noise, dt, weights, variance)
        pos, vel = p[:2], p[2:]
        if dt == 1.0:
            pos += vel
        else:
            pos += vel * np.float32(dt)
        pos += step[:2]
        vel += step[2:]
        vmax = self.motion.prior_velocity
        if self.hard_clip:  # the library's step (a check of this class: the default's numbers)
            np.minimum(vel, np.float32(vmax), out=vel)
            np.maximum(vel, -np.float32(vmax), out=vel)
        else:
            s = np.broadcast_to(np.sqrt(variance[..., :1])[None], vel.shape)
            vel[...] = expected_clip(vel.astype(np.float64), s, vmax)
        area = np.float32(self.config.area_size)
        if pos.min() < 0 or pos.max() > area:
            reflect_at_walls(pos, vel, self.config.area_size)


class HardClipParticleBelief(BoxParticleBelief):
    """The library's step through this numpy code: the default filter's numbers exactly."""

    hard_clip = True
