"""Prototype: progressive correction (likelihood tempering) for multiseek's default filter.

``TemperedParticleBelief`` subclasses ``multiseek.belief.particle.ParticleBelief``. Its
``advance`` runs the default filter's separate ``predict`` and ``update`` (the regularised
filter: Musso's jitter in predict, the outlier floor), then, for every filter whose weights'
effective sample size is under ``TAU * N`` (a sharp reading: the first bearings of an
episode, a seeker close to the target), it replaces the one-shot update by stages (Oudjane
and Musso 2000, "progressive correction"; the tempering of SMC samplers):

    remaining = 1
    while ESS(L^remaining) < TAU N and stages < MAX_STAGES:
        beta  = the exponent in (0, remaining] with ESS(L^beta) = TAU N   (bisection)
        resample by L^beta (systematic), jitter the copies by N(0, h^2 C) (C the resampled
        particles' covariance, h = JITTER musso_bandwidth(N)), velocities clipped and
        positions reflected as predict does; L recomputed; remaining -= beta
    weights = L^remaining

and the default resampling follows. ``L`` is the filter's own bearing likelihood (with the
outlier floor's cap). Filters re-drawn at this step (``reset_flags``) are left alone. Draws
come from the filter's own generators. numpy only; ``install()`` puts the class into
``multiseek.sim``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

import multiseek.sim
from multiseek.belief.particle import DTYPE, ParticleBelief, musso_bandwidth
from multiseek.rng import as_generators
from multiseek.world.motion import reflect_at_walls

TAU = 0.5
MAX_STAGES = 8
JITTER = 0.4
TIMES = {"step_s": 0.0, "steps": 0, "tempered": 0, "stages": 0}


def reset_times() -> None:
    for k in TIMES:
        TIMES[k] = 0 if k != "step_s" else 0.0


def _ess(log_w: np.ndarray) -> float:
    w = np.exp(log_w - log_w.max())
    return float(w.sum() ** 2 / (w * w).sum())


def _beta(ll: np.ndarray, remaining: float, target: float) -> float:
    """The exponent in (0, remaining] whose tempered weights have ESS ``target``."""
    lo, hi = 0.0, remaining
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if _ess(mid * ll) >= target:
            lo = mid
        else:
            hi = mid
    return max(lo, 1e-6 * remaining)


class TemperedParticleBelief(ParticleBelief):
    def __init__(self, config: Any, batch_size: int) -> None:
        super().__init__(config, batch_size)
        self.stage_h = JITTER * musso_bandwidth(config.n_particles)

    def advance(self, rngs: Any, dt: float, z: Any, seekers: Any, sensor: Any, radius: float):
        rngs = as_generators(rngs, self.batch_size)
        t0 = time.perf_counter()
        self.predict(rngs, dt)
        flags = self.update(rngs, z, seekers, sensor)
        n = self.config.n_particles
        w = self.weights
        ess = 1.0 / np.einsum("btn,btn->bt", w, w)
        cap = self._outlier_terms(sensor, seekers.shape[1])[0]
        for b, j in zip(*np.nonzero((ess < TAU * n) & ~flags), strict=True):
            self._temper(rngs[b], b, j, z, seekers, sensor, cap)
        self.resample(rngs)
        TIMES["step_s"] += time.perf_counter() - t0
        TIMES["steps"] += 1
        return self.mass_within(seekers, radius)

    def _temper(self, rng, b, j, z, seekers, sensor, cap) -> None:
        c = self.config
        n = c.n_particles
        zz = z[b : b + 1, :, j : j + 1]
        ss = seekers[b : b + 1]
        x = self.state[:, b, j, :].copy()  # (4, N) float32, before the update's weights

        def loglik(x: np.ndarray) -> np.ndarray:
            ll = self._log_likelihood(sensor, zz, ss, np.ascontiguousarray(x.T)[None, None], cap)
            return ll[0, 0].astype(np.float64)

        ll = loglik(x)
        remaining = 1.0
        stages = 0
        vmax = DTYPE(c.prior_velocity)
        while stages < MAX_STAGES and _ess(remaining * ll) < TAU * n:
            beta = _beta(ll, remaining, TAU * n)
            w = np.exp(beta * (ll - ll.max()))
            cdf = np.cumsum(w)
            cdf /= cdf[-1]
            u = (rng.random() + np.arange(n)) / n
            idx = np.minimum(np.searchsorted(cdf, u), n - 1)
            x = x[:, idx]
            x64 = x.astype(np.float64)
            d = x64 - x64.mean(axis=1, keepdims=True)
            cov = d @ d.T / n + 1e-9 * np.eye(4)
            chol = np.linalg.cholesky(cov)
            x64 += self.stage_h * (chol @ rng.standard_normal((4, n)))
            x = x64.astype(DTYPE)
            np.clip(x[2:], -vmax, vmax, out=x[2:])
            reflect_at_walls(x[:2], x[2:], c.area_size)
            ll = loglik(x)
            remaining -= beta
            stages += 1
        self.state[:, b, j, :] = x
        lw = remaining * ll
        w = np.exp(lw - lw.max())
        self.weights[b, j] = w / w.sum()
        TIMES["tempered"] += 1
        TIMES["stages"] += stages


def install() -> None:
    multiseek.sim.ParticleBelief = TemperedParticleBelief
