"""Standalone filters, driven as filterpy's are: ``predict(dt)``, ``update(z, seeker_poses)``.

``ParticleFilter`` is the batched ``ParticleBelief`` at ``B = 1``, ``T = 1`` with its own seeded
generator (no filtering logic of its own); ``BearingEKF`` (in ``multiseek.belief.ekf``) is its
Gaussian counterpart. State ``[n, e, vn, ve]`` (metres in ``[0, area_size]``, m/s); seeker poses
``(S, 3)`` ``[n, e, h]`` (metres, heading radians east of north); bearing readings ``z (S,)``
relative to each seeker's heading, radians.

Seeds: ``ParticleFilter(seed=s)`` draws from ``numpy.random.default_rng(s)`` exactly as the
Simulator's belief of an environment whose ``belief_seeds[b]`` is ``s`` does (initialise, then
per step predict, update, resample), so that a replayed log reproduces an env's estimates.

Speed: ``predict`` is carried out lazily. An ``update`` that follows it runs predict, weight
and resample in one pass (``ParticleBelief.advance``, as the env's step does: the same draws
and the same numbers as the three separate calls); anything that reads the belief before the
update (``estimate``, ``cov``, ``particles``, ...) runs the pending predict first.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from multiseek.belief import grid
from multiseek.belief.gaussian import (
    FilterpyNames,
    check_dt,
    check_measurements,
    config_with_overrides,
)
from multiseek.belief.particle import ParticleBelief
from multiseek.config import ScenarioConfig
from multiseek.rng import check_seed
from multiseek.world.sensors import Sensor, make_sensor


class ParticleFilter(FilterpyNames):
    """The SPEC 3 particle filter for one target, standalone.

    Keyword parameters override the matching ``config`` fields (``n_particles``, ``area_size``
    m, ``bearing_sigma_deg``, ``position_noise`` m and ``velocity_noise`` m/s per step,
    ``prior_velocity`` m/s, ``resampler``, ``entropy_bins``), as the Gaussian filters' do.
    ``seed`` (or ``rng``) fixes every draw.
    """

    def __init__(
        self,
        n_particles: int | None = None,
        area_size: float | None = None,
        bearing_sigma_deg: float | None = None,
        position_noise: float | None = None,
        velocity_noise: float | None = None,
        prior_velocity: float | None = None,
        resampler: str | None = None,
        entropy_bins: int | None = None,
        seed: int | None = None,
        config: ScenarioConfig | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        cfg = config_with_overrides(
            config,
            n_particles=n_particles,
            area_size=area_size,
            bearing_sigma_deg=bearing_sigma_deg,
            position_noise=position_noise,
            velocity_noise=velocity_noise,
            prior_velocity=prior_velocity,
            resampler=resampler,
            entropy_bins=entropy_bins,
        )
        self.config = cfg.replace(n_targets=1) if cfg.n_targets != 1 else cfg
        if rng is not None and seed is not None:
            raise ValueError("give ParticleFilter a seed or an rng, not both")
        if rng is not None and not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self.rng = rng if rng is not None else np.random.default_rng(check_seed(seed))
        self.sensor: Sensor = make_sensor(self.config)
        self._belief = ParticleBelief(self.config, 1)
        self._belief.initialize([self.rng])
        self._pending_dt: float | None = None  # a predict not yet carried out, seconds
        self.resets = 0

    @property
    def belief(self) -> ParticleBelief:
        """The batched belief underneath (``B = 1``, ``T = 1``), any pending predict done."""
        self._settle()
        return self._belief

    def _take_pending(self) -> float | None:
        """The pending ``predict``'s ``dt`` (seconds), now no longer pending, or None."""
        dt, self._pending_dt = self._pending_dt, None
        return dt

    def _settle(self) -> None:
        """Carry out a pending ``predict``."""
        dt = self._take_pending()
        if dt is not None:
            self._belief.predict([self.rng], dt)

    def predict(self, dt: float | None = None) -> None:
        """Propagate the particles by ``dt`` seconds (default ``config.dt``; the belief's
        motion model); carried out with the next ``update``, or when the belief is next read.

        The process noise is per call (SPEC 3: ``position_noise`` m and ``velocity_noise``
        m/s per step), not scaled by ``dt``: at a rate other than one call per ``config.dt``,
        set those fields for that rate (ten calls of ``predict(0.1)`` add ten steps' noise)."""
        dt = check_dt(self.config.dt if dt is None else dt)
        self._settle()
        self._pending_dt = dt

    def update(self, z: Any, seeker_poses: Any, sensor: Sensor | None = None) -> bool:
        """Weight by readings ``z (S,)`` from ``seeker_poses (S, 3)`` and resample. ``sensor``
        defaults to the config's (bearing: radians relative to the heading; fov: 0 or 1).
        Returns True when the filter re-initialised from the prior (an impossible reading)."""
        if sensor is not None and not all(
            callable(getattr(sensor, m, None)) for m in ("check_readings", "log_likelihood")
        ):
            raise ValueError(
                "sensor must be None (the config's) or a sensor object (multiseek.world.sensors:"
                f" BearingSensor, FovSensor, make_sensor(config)), got {sensor!r}"
            )
        zz, poses = check_measurements(z, seeker_poses)
        sensor = self.sensor if sensor is None else sensor
        sensor.check_readings(zz)
        readings, seekers = zz.reshape(1, -1, 1), poses[None]
        dt = self._take_pending()
        if dt is not None:  # predict, weight and resample in one pass
            self._belief.advance(
                [self.rng], dt, readings, seekers, sensor, self.config.safe_distance
            )
            flags = self._belief.reset_flags
        else:
            flags = self._belief.update([self.rng], readings, seekers, sensor)
            self._belief.resample([self.rng])
        reset = bool(flags[0, 0])
        self.resets += int(reset)
        return reset

    @property
    def estimate(self) -> NDArray[np.float64]:
        """Weighted mean ``(4,)`` ``[n, e, vn, ve]``."""
        return cast("NDArray[np.float64]", self.belief.estimate()[0, 0].copy())

    @property
    def cov(self) -> NDArray[np.float64]:
        """Weighted covariance ``(4, 4)`` of ``[n, e, vn, ve]`` (m^2, m^2/s, m^2/s^2)."""
        return cast("NDArray[np.float64]", self.belief.covariance()[0, 0].copy())

    def entropy(self) -> float:
        """Entropy (nats) of the particles binned on the ``entropy_bins`` grid."""
        return float(self.belief.entropy()[0, 0])

    @property
    def particles(self) -> NDArray[np.float32]:
        """Particles ``(N, 4)`` (a copy)."""
        return cast("NDArray[np.float32]", self.belief.particles[0, 0].copy())

    @property
    def weights(self) -> NDArray[np.float64]:
        """Normalised weights ``(N,)`` (a copy)."""
        return np.broadcast_to(self.belief.weights[0, 0], (self.config.n_particles,)).copy()

    def image(self) -> NDArray[np.float32]:
        """The belief image ``(bins, bins)`` in ``[0, 1]``."""
        c = self.config
        w = None if self.belief.uniform_weights else self.belief.weights[0]
        return cast(
            "NDArray[np.float32]",
            grid.belief_image(self.belief.particles[0], w, c.area_size, c.entropy_bins)[0],
        )
