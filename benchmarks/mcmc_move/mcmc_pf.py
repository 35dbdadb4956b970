"""Prototype: a Metropolis-Hastings resample-move step for multiseek's particle filter.

``MCMCParticleBelief`` subclasses ``multiseek.belief.particle.ParticleBelief``. Its ``advance``
runs the separate ``predict`` / ``update`` / ``resample`` calls (the documented equivalent of the
fused path; the compiled kernels are used for predict when enabled), then, when an MCMC setting
is active, one MH move per particle:

    x' = x + h_mcmc * L eps,   L = chol(C),  C the covariance of the resampled [n, e, vn, ve]
    (equal weights), eps ~ N(0, I) from the filter's own generator, velocities clipped to
    +-prior_velocity, positions reflected at the walls (``motion.reflect_at_walls``, as predict),
    accept with probability min(1, exp(log_alpha)):

    accept="lik":  log_alpha = log p(z | x') - log p(z | x)             (likelihood ratio only)
    accept="ss":   + log N(x' - F a; 0, C) - log N(x - F a; 0, C)        (Stone Soup's
                   MCMCRegulariser: a = the particle's ancestor before predict, F a its
                   noise-free transition, C the posterior covariance)
    accept="q":    + the same with Sigma = Q, the model's process noise only (Musso's
                   post-regularised PF with the true transition density)
    accept="tr":   + the same with Sigma = F h_j^2 C_prev F^T + Q (the filter's own predict
                   noise: jitter of the pre-predict covariance C_prev plus process noise)

``p(z | x)`` is the filter's own bearing log-likelihood (with the outlier floor's cap,
``ParticleBelief._log_likelihood`` and ``_outlier_terms``). Filters re-drawn this step
(``reset_flags``) are not moved. The setting lives in the module-level ``SETTING`` (set it
before the environment is made); ``install()`` puts the class into ``multiseek.sim``.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

import multiseek.sim
from multiseek.belief import particle as particle_mod
from multiseek.belief.particle import ParticleBelief, musso_bandwidth
from multiseek.rng import as_generators
from multiseek.world.motion import reflect_at_walls

#: active MCMC setting: None (no move) or {"h": factor of musso_bandwidth, "accept": ...}
SETTING: dict[str, Any] | None = None
#: timing accumulators (seconds, step count) filled by ``advance``
TIMES = {"step_s": 0.0, "mcmc_s": 0.0, "steps": 0, "accepted": 0, "proposed": 0}


def reset_times() -> None:
    for k in TIMES:
        TIMES[k] = 0 if k in ("steps", "accepted", "proposed") else 0.0


class MCMCParticleBelief(ParticleBelief):
    def __init__(self, config, batch_size):
        super().__init__(config, batch_size)
        self.mcmc = None if SETTING is None else dict(SETTING)
        self._last_idx = None
        self._pre = None

    # resampling as ParticleBelief._resample_chunk, keeping the ancestor indices
    def _ancestors(self, lo, hi, rngs):
        idx = super()._ancestors(lo, hi, rngs)
        if lo == 0 and hi == self.batch_size:
            self._last_idx = np.array(idx, copy=True)
        else:  # prototype: one chunk only
            self._last_idx = None
        return idx

    def advance(self, rngs, dt, z, seekers, sensor, radius):
        rngs = as_generators(rngs, self.batch_size)
        t0 = time.perf_counter()
        need_pre = self.mcmc is not None and self.mcmc["accept"] in ("ss", "tr", "q")
        if need_pre:
            self._pre = self.state.astype(np.float64)  # (4, B, T, N) before predict
        self.predict(rngs, dt)
        self.update(rngs, z, seekers, sensor)
        self.resample(rngs)
        t1 = time.perf_counter()
        if self.mcmc is not None:
            self._move(rngs, dt, z, seekers, sensor)
        t2 = time.perf_counter()
        TIMES["step_s"] += t2 - t0
        TIMES["mcmc_s"] += t2 - t1
        TIMES["steps"] += 1
        return self.mass_within(seekers, radius)

    def _move(self, rngs, dt, z, seekers, sensor) -> None:
        cfg = self.config
        n = cfg.n_particles
        h = self.mcmc["h"] * musso_bandwidth(n)
        accept_mode = self.mcmc["accept"]
        cap = self._outlier_terms(sensor, seekers.shape[1])[0]
        vmax = np.float32(cfg.prior_velocity)
        for b in range(self.batch_size):
            rng = rngs[b]
            for j in range(cfg.n_targets):
                if self.reset_flags[b, j]:
                    continue
                x = self.state[:, b, j, :]  # (4, N) float32 view
                x64 = x.astype(np.float64)
                d = x64 - x64.mean(axis=1, keepdims=True)
                cov = d @ d.T / n
                chol = _cholesky(cov)
                eps = rng.standard_normal((4, n))
                prop = (x64 + h * (chol @ eps)).astype(np.float32)
                np.clip(prop[2:], -vmax, vmax, out=prop[2:])
                reflect_at_walls(prop[:2], prop[2:], cfg.area_size)
                zz = z[b : b + 1, :, j : j + 1]
                ss = seekers[b : b + 1]
                ll_old = self._log_likelihood(sensor, zz, ss, x.T[None, None], cap)[0, 0]
                ll_new = self._log_likelihood(
                    sensor, zz, ss, np.ascontiguousarray(prop.T)[None, None], cap
                )[0, 0]
                log_alpha = ll_new.astype(np.float64) - ll_old.astype(np.float64)
                if accept_mode in ("ss", "tr", "q") and self._last_idx is not None:
                    anc = self._pre[:, b, j, :][:, self._last_idx[b, j]]  # (4, N)
                    mean = anc.copy()
                    mean[:2] += anc[2:] * dt
                    if accept_mode == "ss":
                        sig_chol = chol
                    elif accept_mode == "q":
                        sig_chol = _cholesky(self.motion.process_noise(dt))
                    else:
                        pre = self._pre[:, b, j, :]
                        dp = pre - pre.mean(axis=1, keepdims=True)
                        cprev = dp @ dp.T / n
                        f = self.motion.transition(dt)
                        sigma = f @ (self._jitter_h2 * cprev) @ f.T + self.motion.process_noise(dt)
                        sig_chol = _cholesky(sigma)
                    log_alpha += _log_gauss(prop.astype(np.float64) - mean, sig_chol)
                    log_alpha -= _log_gauss(x64 - mean, sig_chol)
                u = rng.random(n)
                acc = np.log(u) < log_alpha
                x[:, acc] = prop[:, acc]
                TIMES["accepted"] += int(acc.sum())
                TIMES["proposed"] += n
        self._cached.clear()


def _cholesky(cov: np.ndarray) -> np.ndarray:
    scale = max(float(np.trace(cov)) / 4, 1e-12)
    for k in range(8):
        try:
            return np.linalg.cholesky(cov + (0 if k == 0 else 10.0 ** (k - 10)) * scale * np.eye(4))
        except np.linalg.LinAlgError:
            continue
    return np.diag(np.sqrt(np.maximum(np.diag(cov), 1e-12)))


def _log_gauss(d: np.ndarray, chol: np.ndarray) -> np.ndarray:
    """-0.5 |L^-1 d|^2 per column (the normalising constant cancels in the ratio)."""
    y = np.linalg.solve(chol, d)  # triangular, 4x4
    return -0.5 * np.einsum("kn,kn->n", y, y)


def install() -> None:
    multiseek.sim.ParticleBelief = MCMCParticleBelief  # make_belief's name
    particle_mod.ParticleBelief  # noqa: B018  (the class itself is untouched)


_ = math
