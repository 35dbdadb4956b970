"""Prototype: a Rao-Blackwellised (marginalised) particle filter for multiseek's belief.

``RBParticleBelief`` subclasses ``multiseek.belief.particle.ParticleBelief``. The filter's
motion model is constant velocity with additive noise, ``x' = x + v dt + w_x`` and ``v' = v
+ w_v`` per axis (metres north/east; ``w_x ~ N(0, position_noise^2)``, ``w_v ~ N(0,
velocity_noise^2)``), and the readings see only the position. Conditional on a particle's
position path the velocity is linear-Gaussian, so each particle carries its position and the
*mean* ``m`` of a Gaussian over its velocity (the rows 2-3 of the usual state), and every
particle of a filter shares one variance ``p`` per axis (the same recursion for all; the axes
do not couple, so ``p`` is a scalar). One predict step per axis (Schoen, Gustafsson and
Nordlund 2005, the marginalised PF for a linear-Gaussian substate):

    s^2 = p dt^2 + q_x
    x'  = x + m dt + s e                     (e ~ N(0, 1): the velocity marginalised out)
    K   = p dt / s^2,  m' = m + K s e        (the Kalman update on x' - x = v dt + w_x)
    p'  = p q_x / s^2 + q_v                  (then the velocity's own noise)

then the walls (``reflect_at_walls`` flips ``m`` with the position) and the velocity box
(``m`` clipped to +-``prior_velocity``). The weights are the bearing likelihood of ``x'`` (the
proposal is the marginal transition), resampling copies ``(x, m)``. The prior: positions and
velocity means from the usual uniform prior, ``p0`` the variance of the uniform velocity box
(``(2 v_max)^2 / 12``) over ``N^(2 / 4)``, a kernel of the prior's own width (setting
``P0_SCALE``). Optionally (``JITTER``, the factor of ``musso_bandwidth``) Musso's jitter
``N(0, h^2 C)`` of the ``(x, m)`` covariance before predict, as the default filter does.

It runs through ``ParticleBelief``'s separate ``predict``, ``update`` and ``resample`` calls
(numpy; the compiled kernels are used for nothing here). ``install()`` puts the class into
``multiseek.sim``. A re-drawn filter (``reset_flags``) restarts at ``p0``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

import multiseek.sim
from multiseek.belief.particle import DTYPE, ParticleBelief, musso_bandwidth
from multiseek.rng import as_generators, standard_normal_f32
from multiseek.world.motion import reflect_at_walls

#: factor of musso_bandwidth(N) for the (x, m) jitter before predict (0: none)
JITTER = 0.0
#: p0 = P0_SCALE * (2 v_max)^2 / 12 * N^(-1/2)
P0_SCALE = 1.0
#: start every particle's velocity mean at 0 (the prior's mean) instead of a prior draw
ZERO_MEANS = False
#: timing accumulators (seconds, step count) filled by ``advance``
TIMES = {"step_s": 0.0, "steps": 0}


def reset_times() -> None:
    TIMES["step_s"] = 0.0
    TIMES["steps"] = 0


class RBParticleBelief(ParticleBelief):
    def __init__(self, config: Any, batch_size: int) -> None:
        super().__init__(config, batch_size)
        c = config
        n = c.n_particles
        self.p0 = P0_SCALE * (2.0 * c.prior_velocity) ** 2 / 12.0 / np.sqrt(n)
        self.p = np.full((batch_size, c.n_targets), self.p0)  # velocity variance per axis
        self.jitter_h = JITTER * musso_bandwidth(n)

    def initialize(self, rngs: Any, env_ids: Any = None) -> None:
        super().initialize(rngs, env_ids)
        ids = range(self.batch_size) if env_ids is None else env_ids
        for b in ids:
            self.p[b] = self.p0
            if ZERO_MEANS:
                self.state[2:, b] = 0.0

    def _predict_chunk(self, lo: int, hi: int, rngs: Any, dt: float, calls: Any = None) -> None:
        c = self.config
        st = self.state[:, lo:hi]  # (4, b, T, N) float32
        draws = 6 if self.jitter_h > 0 else 2
        noise = standard_normal_f32(rngs, (draws, *st.shape[2:])).transpose(1, 0, 2, 3)
        x64 = st.astype(np.float64)
        if self.jitter_h > 0:  # Musso's jitter of (x, m), equal weights (after resampling)
            d = x64 - x64.mean(axis=-1, keepdims=True)
            cov = np.einsum("ibtn,jbtn->btij", d, d) / st.shape[-1]  # (b, T, 4, 4)
            cov += 1e-9 * np.eye(4)
            chol = np.linalg.cholesky(cov)
            e = noise[2:].astype(np.float64)  # (4, b, T, N)
            x64 += self.jitter_h * np.einsum("btij,jbtn->ibtn", chol, e)
        q_x = float(c.position_noise) ** 2
        q_v = float(c.velocity_noise) ** 2
        p = self.p[lo:hi][None, :, :, None]  # (1, b, T, 1)
        s2 = p * dt * dt + q_x
        s = np.sqrt(s2)
        e = noise[:2].astype(np.float64)
        pos = x64[:2] + x64[2:] * dt + s * e
        vel = x64[2:] + (p * dt / s2) * s * e
        self.p[lo:hi] = self.p[lo:hi] * q_x / s2[0, :, :, 0] + q_v
        vmax = float(c.prior_velocity)
        np.clip(vel, -vmax, vmax, out=vel)
        reflect_at_walls(pos, vel, c.area_size)
        st[:2] = pos.astype(DTYPE)
        st[2:] = vel.astype(DTYPE)

    def covariance(self) -> Any:
        """The mixture's covariance: the particles' plus ``p`` on the velocity diagonal."""
        cov = super().covariance().copy()
        cov[..., 2, 2] += self.p
        cov[..., 3, 3] += self.p
        return cov

    def advance(self, rngs: Any, dt: float, z: Any, seekers: Any, sensor: Any, radius: float):
        rngs = as_generators(rngs, self.batch_size)
        t0 = time.perf_counter()
        self.predict(rngs, dt)
        flags = self.update(rngs, z, seekers, sensor)
        if flags.any():
            self.p[flags] = self.p0
        self.resample(rngs)
        TIMES["step_s"] += time.perf_counter() - t0
        TIMES["steps"] += 1
        return self.mass_within(seekers, radius)


def install() -> None:
    multiseek.sim.ParticleBelief = RBParticleBelief  # make_belief's name
