"""The batched particle filter (SPEC 3): one filter per target, shared by all seekers.

Particles ``(B, T, N, 4)`` are ``[n, e, vn, ve]`` (metres, m/s), float32, stored component-major
(``(4, B, T, N)``, so that every arithmetic pass runs over contiguous memory) and shown as a
``(B, T, N, 4)`` view; weights ``(B, T, N)`` float64, normalised. Each step: ``predict`` (constant velocity plus noise, velocities clipped,
positions reflected at the walls), ``update`` (sensor log-likelihood, normalised in log space,
re-initialised from the prior when every particle finds the reading impossible), ``resample``
(every step, or when the effective sample size falls under ``resample_ess * N``). Randomness
comes only from the per-environment generators passed in.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from multiseek.belief import grid
from multiseek.belief.resampling import RESAMPLERS, effective_sample_size
from multiseek.config import ScenarioConfig
from multiseek.rng import Generators, as_generators, standard_normal
from multiseek.world.sensors import Sensor

DTYPE = np.float32


class ParticleBelief:
    """Particle filters for ``B`` environments x ``T`` targets, ``N`` particles each."""

    def __init__(self, config: ScenarioConfig, batch_size: int) -> None:
        self.config = config
        self.batch_size = batch_size
        b, t, n = batch_size, config.n_targets, config.n_particles
        self.state = np.zeros((4, b, t, n), dtype=DTYPE)  # component-major storage
        self.weights = np.full((b, t, n), 1.0 / n)
        self.uniform_weights = True
        self.reset_flags = np.zeros((b, t), dtype=bool)
        self._resample = RESAMPLERS[config.resampler]
        # slots whose velocity follows manoeuvres (motion_model="manoeuvre"), evenly spread
        k = np.arange(n)
        f = config.manoeuvre_fraction if config.motion_model == "manoeuvre" else 0.0
        manoeuvring = np.floor((k + 1) * f) > np.floor(k * f)
        self._velocity_sigma = np.where(
            manoeuvring, config.manoeuvre_velocity_noise, config.velocity_noise
        )
        self._cached: dict[str, NDArray] = {}

    @property
    def particles(self) -> NDArray[np.float32]:
        """The particles as a ``(B, T, N, 4)`` view of the component-major storage."""
        return self.state.transpose(1, 2, 3, 0)

    # ------------------------------------------------------------------ prior
    def prior(self, rng: np.random.Generator, count: int) -> NDArray[np.float32]:
        """``(count, 4)`` particles from the prior: positions uniform over the area,
        velocities uniform in ``[-prior_velocity, prior_velocity]`` per axis."""
        c = self.config
        out = np.empty((count, 4), dtype=DTYPE)
        out[:, :2] = rng.uniform(0.0, c.area_size, size=(count, 2))
        out[:, 2:] = rng.uniform(-c.prior_velocity, c.prior_velocity, size=(count, 2))
        return out

    def initialize(self, rngs: Generators, env_ids: Sequence[int] | None = None) -> None:
        """Reset the filters of ``env_ids`` (all if None) to the prior; ``rngs[i]`` serves
        ``env_ids[i]``."""
        ids = range(self.batch_size) if env_ids is None else env_ids
        n, t = self.config.n_particles, self.config.n_targets
        for rng, b in zip(rngs, ids, strict=True):
            for j in range(t):
                self.state[:, b, j] = self.prior(rng, n).T
            self.weights[b] = 1.0 / n
            self.reset_flags[b] = False
        self._cached.clear()

    # ---------------------------------------------------------------- predict
    def predict(self, rngs: Generators, dt: float) -> None:
        """Propagate: ``pos += vel dt + N(0, position_noise^2)``, ``vel += N(0, sigma_v^2)``,
        velocities clipped, positions reflected at the walls (velocity flipped there)."""
        c = self.config
        p = self.state
        rngs = as_generators(rngs, self.batch_size)
        noise = standard_normal(rngs, (4, *p.shape[2:]), np.float64)  # (B, 4, T, N)
        noise = noise.transpose(1, 0, 2, 3)
        pos, vel = p[:2], p[2:]
        pos += vel * DTYPE(dt)
        np.multiply(noise[:2], c.position_noise, out=noise[:2])
        pos += noise[:2]
        np.multiply(noise[2:], self._velocity_sigma, out=noise[2:])
        vel += noise[2:]
        vmax = DTYPE(c.prior_velocity)
        np.minimum(vel, vmax, out=vel)
        np.maximum(vel, -vmax, out=vel)
        area = DTYPE(c.area_size)
        if pos.min() < 0 or pos.max() > area:
            out = (pos < 0) | (pos > area)
            np.abs(pos, out=pos)  # reflect at 0 ...
            np.subtract(area, pos, out=pos)
            np.abs(pos, out=pos)
            np.subtract(area, pos, out=pos)  # ... and at the far wall
            np.negative(vel, out=vel, where=out)
            np.clip(pos, 0, area, out=pos)
        self._cached.clear()

    # ----------------------------------------------------------------- update
    def update(
        self,
        rngs: Generators,
        z: NDArray[np.floating],
        seekers: NDArray[np.floating],
        sensor: Sensor,
    ) -> NDArray[np.bool_]:
        """Weight by ``log p(z | particle)`` for readings ``z (B, S, T)`` from seekers
        ``(B, S, 3)``. Returns the ``(B, T)`` flags of filters re-initialised because the
        reading was impossible under every particle (or not finite)."""
        rngs = as_generators(rngs, self.batch_size)
        ll = sensor.log_likelihood(z, seekers, self.particles)
        if not self.uniform_weights:
            with np.errstate(divide="ignore"):
                ll = ll + np.log(self.weights)
        peak = ll.max(axis=-1)
        gate = sensor.gate_log_likelihood * seekers.shape[1]
        bad = ~np.isfinite(peak) | (peak < gate)
        self.reset_flags = bad
        if bad.any():
            for b, j in zip(*np.nonzero(bad), strict=True):
                self.state[:, b, j] = self.prior(rngs[b], self.config.n_particles).T
                row = sensor.log_likelihood(
                    z[b : b + 1, :, j : j + 1],
                    seekers[b : b + 1],
                    self.particles[b : b + 1, j : j + 1],
                )[0, 0]
                ll[b, j] = row if np.isfinite(row).any() else 0.0
            peak = ll.max(axis=-1)
        ll -= peak[..., None]
        w = np.exp(ll, out=ll).astype(np.float64)
        w /= w.sum(axis=-1, keepdims=True)
        self.weights = w
        self.uniform_weights = False
        self._cached.clear()
        return bad

    def resample(self, rngs: Generators) -> None:
        """Resample every filter (``resample_ess >= 1``) or those whose effective sample size
        is under ``resample_ess * N``; weights become equal."""
        rngs = as_generators(rngs, self.batch_size)
        n = self.config.n_particles
        threshold = self.config.resample_ess
        if threshold >= 1.0:
            self.state = self._gather(self._resample(self.weights, rngs))
            self.weights = np.full_like(self.weights, 1.0 / n)
            self.uniform_weights = True
        else:
            low = effective_sample_size(self.weights) < threshold * n
            if low.any():
                moved = self._gather(self._resample(self.weights, rngs))
                self.state = np.where(low[None, ..., None], moved, self.state)
                self.weights = np.where(low[..., None], 1.0 / n, self.weights)
            self.uniform_weights = bool(np.all(low))
        self._cached.clear()

    def _gather(self, idx: NDArray[np.int64]) -> NDArray[np.float32]:
        """Particles ``idx (B, T, N)`` of each filter, component-major."""
        b, t, n = idx.shape
        flat = (idx + (np.arange(b * t, dtype=np.int64) * n).reshape(b, t, 1)).ravel()
        return np.take(self.state.reshape(4, -1), flat, axis=1).reshape(self.state.shape)

    # -------------------------------------------------------------- summaries
    def _w(self) -> NDArray[np.float64] | None:
        return None if self.uniform_weights else self.weights

    def estimate(self) -> NDArray[np.float64]:
        """Weighted mean ``(B, T, 4)`` of ``[n, e, vn, ve]``: the controller's ``theta_hat``."""
        if "mean" not in self._cached:
            w = self._w()
            if w is None:
                mean = self.state.mean(axis=-1, dtype=np.float64).transpose(1, 2, 0)
            else:
                mean = np.einsum("btn,kbtn->btk", w, self.state.astype(np.float64))
            self._cached["mean"] = mean
        return self._cached["mean"]

    def covariance(self) -> NDArray[np.float64]:
        """Weighted covariance ``(B, T, 4, 4)``."""
        if "cov" not in self._cached:
            d = self.particles.astype(np.float64) - self.estimate()[:, :, None, :]
            n = self.config.n_particles
            w = self._w()
            w = np.full(d.shape[:-1], 1.0 / n) if w is None else w
            self._cached["cov"] = np.einsum("btn,btni,btnj->btij", w, d, d)
        return self._cached["cov"]

    def spread(self) -> NDArray[np.float64]:
        """Standard deviation of the position ``(B, T, 2)``, metres."""
        if "spread" not in self._cached:
            w = self._w()
            if w is None:
                var = self.state[:2].var(axis=-1, dtype=np.float64).transpose(1, 2, 0)
            else:
                d = (
                    self.state[:2].astype(np.float64)
                    - self.estimate()[..., :2].transpose(2, 0, 1)[..., None]
                )
                var = np.einsum("btn,kbtn->btk", w, d * d)
            self._cached["spread"] = np.sqrt(var)
        return self._cached["spread"]

    def entropy(self) -> NDArray[np.float64]:
        """Entropy of the binned belief ``(B, T)``, nats (SPEC 3: 50 x 50 bins)."""
        if "entropy" not in self._cached:
            c = self.config
            self._cached["entropy"] = grid.entropy(
                self.particles, self._w(), c.area_size, c.entropy_bins
            )
        return self._cached["entropy"]

    def mass_within(self, points: NDArray[np.floating], radius: float) -> NDArray[np.float64]:
        """Belief mass of each target within ``radius`` of each point ``(B, S, 2+)``:
        ``(B, S, T)`` (the collision penalty ``C_ij`` when the points are the seekers)."""
        p = self.state
        dn = p[0][:, None] - points[:, :, None, None, 0].astype(DTYPE)
        de = p[1][:, None] - points[:, :, None, None, 1].astype(DTYPE)
        inside = dn * dn + de * de < DTYPE(radius * radius)
        w = self._w()
        if w is None:
            return inside.mean(axis=-1, dtype=np.float64)
        return np.einsum("btn,bstn->bst", w, inside.astype(np.float64))

    def image(self) -> NDArray[np.float32]:
        """The belief image ``(B, T, bins, bins)`` in ``[0, 1]``."""
        c = self.config
        return grid.belief_image(self.particles, self._w(), c.area_size, c.entropy_bins)
