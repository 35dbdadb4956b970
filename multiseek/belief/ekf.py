"""The extended Kalman filter beside the particle filter (SPEC 3): bearing-only, constant velocity.

``BearingEKF`` tracks one target on filterpy's ``ExtendedKalmanFilter``. State ``[n, e, vn, ve]``
(metres north and east in ``[0, area]``, m/s); seeker poses ``[n, e, h]`` (metres, heading in
radians east of north); readings ``z`` are bearings relative to the seeker's heading, radians
in ``[0, 2 pi)`` (``z = wrap(beta - h + noise)``, ``beta = atan2(te - se, tn - sn)``).

* Motion: the particle filter's model (``world.motion.TargetMotionModel``) linearised exactly:
  ``pos += vel dt + w_p``, ``vel += w_v`` with ``w_p ~ N(0, position_noise^2)`` and ``w_v`` of
  the model's velocity variance per predict step (per axis): ``velocity_noise^2``, or with
  ``motion_model="manoeuvre"`` the variance of the manoeuvre mixture (moment matched).
* Measurement (``world.sensors.BearingSensor``): ``h(x) = atan2(e - se, n - sn) - h_s``,
  residual wrapped to ``[-pi, pi)`` (a target due north reads near 0 and near 2 pi),
  Jacobian ``[-de / r^2, dn / r^2, 0, 0]``; the readings of several seekers in one step are
  stacked into one update with ``R = sigma^2 I``. filterpy updates in Joseph form; the
  covariance is symmetrised after every step and the mean clipped to the area and the
  velocity prior.
* Prior, first reading and divergence: ``multiseek.belief.gaussian.GaussianBearingFilter``
  (shared with the UKF).

``EKFBelief`` is the batched belief of the Simulator (``config.belief == "ekf"``): one
``BearingEKF`` per environment and target, with the shapes of ``ParticleBelief``; entropy is
the Gaussian's mass on the same ``entropy_bins x entropy_bins`` grid (nats), and
``particles`` are deterministic samples of the Gaussian (a fixed standard-normal set mapped
through the mean and the Cholesky factor) so that rendering and sample-based controllers work
on either belief. It draws no random numbers: a seed fixes it through the readings alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from multiseek.arrays import Floats
from multiseek.belief import grid
from multiseek.belief.gaussian import GaussianBearingFilter, check_dt
from multiseek.config import ScenarioConfig
from multiseek.rng import Generators
from multiseek.world.motion import reflect_at_walls
from multiseek.world.sensors import Sensor

# the fixed standard-normal set behind EKFBelief.particles (not an episode's randomness)
_SAMPLE_SEED = 20240917


class BearingEKF(GaussianBearingFilter):
    """Constant-velocity EKF of one target from bearing readings (filterpy's
    ``ExtendedKalmanFilter``); the interface of ``GaussianBearingFilter``."""

    _x_shape = (4, 1)

    def _make_filter(self) -> Any:
        # imported here: filterpy pulls in scipy.stats (~0.7 s), which `import multiseek` skips
        from filterpy.kalman import ExtendedKalmanFilter

        return ExtendedKalmanFilter(dim_x=4, dim_z=1)

    @property
    def kf(self) -> Any:
        """The filterpy ``ExtendedKalmanFilter``."""
        return self._filter

    def _propagate(self, dt: float) -> bool:
        self.kf.F = self.motion.transition(dt)
        self.kf.Q = self.motion.process_noise(dt)
        self.kf.predict()
        return True

    def _fuse(self, z: NDArray[np.float64], poses: NDArray[np.float64]) -> bool:
        """One stacked EKF update (filterpy's Joseph form)."""
        s = z.shape[0]
        self.kf.update(
            z.reshape(s, 1),
            lambda x: self.state_jacobian(np.asarray(x).reshape(4), poses),
            lambda x: self.sensor.relative_bearing(poses, np.asarray(x).reshape(1, 4)).reshape(
                s, 1
            ),
            R=np.eye(s) * self.sigma**2,
            residual=self.sensor.residual,
        )
        return True

    def state_jacobian(self, x: Floats, poses: Floats) -> NDArray[np.float64]:
        """``d h / d x`` ``(S, 4)`` of the relative bearings at state ``x (4,)`` from poses
        ``(S, 3)``: the sensor's Jacobian per metre, zero in the velocities."""
        jac = np.zeros((poses.shape[0], 4))
        jac[:, :2] = self.sensor.jacobian(poses, x[None])
        return jac


class EKFBelief:
    """``B`` environments x ``T`` targets of ``BearingEKF``, with the ``ParticleBelief`` shapes.

    Estimates ``(B, T, 4)``, covariances ``(B, T, 4, 4)``, spreads ``(B, T, 2)`` (m), entropies
    ``(B, T)`` (nats, Gaussian mass on the grid), collision mass ``(B, S, T)``, images
    ``(B, T, bins, bins)``, and ``particles (B, T, N, 4)`` float32 with equal ``weights``.
    """

    #: the filter of one environment and target
    filter_class: type[GaussianBearingFilter] = BearingEKF

    def __init__(self, config: ScenarioConfig, batch_size: int) -> None:
        if config.sensor != "bearing":
            raise ValueError(
                f"EKFBelief supports only the bearing sensor, got sensor={config.sensor!r}"
            )
        if batch_size < 1:
            raise ValueError(f"batch_size must be positive, got {batch_size}")
        self.config = config
        self.batch_size = batch_size
        b, t, n = batch_size, config.n_targets, config.n_particles
        self.filters: list[list[GaussianBearingFilter]] = [
            [self.filter_class(config=config) for _ in range(t)] for _ in range(b)
        ]
        self.reset_flags = np.zeros((b, t), dtype=bool)
        self.weights = np.full((b, t, n), 1.0 / n)
        self.uniform_weights = True
        self._normal = _standard_normal_set(n)
        self._cached: dict[str, NDArray[Any]] = {}

    # ------------------------------------------------------------ lifecycle
    def initialize(self, rngs: Generators, env_ids: Sequence[int] | None = None) -> None:
        """Reset the filters of ``env_ids`` (all if None) to the uninformed prior. ``rngs`` is
        accepted for the Belief protocol; the EKF draws nothing."""
        ids = list(range(self.batch_size)) if env_ids is None else list(env_ids)
        if len(list(rngs)) != len(ids):
            raise ValueError(f"expected {len(ids)} generators, got {len(list(rngs))}")
        for b in ids:
            for f in self.filters[b]:
                f.reset()
            self.reset_flags[b] = False
        self._cached.clear()

    def predict(self, rngs: Generators, dt: float) -> None:
        """Propagate every filter by ``dt`` seconds."""
        dt = check_dt(dt)
        for row in self.filters:
            for f in row:
                f.predict(dt)
        self._cached.clear()

    def update(
        self, rngs: Generators, z: Floats, seekers: Floats, sensor: Sensor
    ) -> NDArray[np.bool_]:
        """Fuse readings ``z (B, S, T)`` from seekers ``(B, S, 3)``; a non-finite reading is
        skipped. Returns the ``(B, T)`` flags of filters re-initialised after a divergence."""
        name = getattr(sensor, "name", sensor)
        if name != "bearing":
            raise ValueError(f"EKFBelief supports only the bearing sensor, got {name!r}")
        z = np.asarray(z, dtype=np.float64)
        seekers = np.asarray(seekers, dtype=np.float64)
        b, t = self.batch_size, self.config.n_targets
        if z.ndim != 3 or z.shape[0] != b or z.shape[2] != t:
            raise ValueError(f"z must have shape ({b}, S, {t}), got {z.shape}")
        if seekers.shape != (b, z.shape[1], 3):
            raise ValueError(f"seekers must have shape ({b}, {z.shape[1]}, 3), got {seekers.shape}")
        flags = np.zeros((b, t), dtype=bool)
        for i in range(b):
            for j in range(t):
                ok = np.isfinite(z[i, :, j])
                if ok.any():
                    flags[i, j] = self.filters[i][j].update(z[i, ok, j], seekers[i, ok])
        self.reset_flags = flags
        self._cached.clear()
        return flags

    def resample(self, rngs: Generators) -> None:
        """Nothing to resample (Belief protocol)."""

    # ------------------------------------------------------------ summaries
    def advance(
        self, rngs: Generators, dt: float, z: Floats, seekers: Floats, sensor: Sensor, radius: float
    ) -> NDArray[np.float64]:
        """One step of the Belief protocol: ``predict``, ``update``, ``resample``; returns the
        mass of each target within ``radius`` of each seeker ``(B, S, T)``."""
        self.predict(rngs, dt)
        self.update(rngs, z, seekers, sensor)
        self.resample(rngs)
        return self.mass_within(seekers, radius)

    def estimate(self) -> NDArray[np.float64]:
        """Means ``(B, T, 4)`` of ``[n, e, vn, ve]``."""
        if "mean" not in self._cached:
            self._cached["mean"] = np.array([[f.estimate for f in row] for row in self.filters])
        return self._cached["mean"]

    def covariance(self) -> NDArray[np.float64]:
        """Covariances ``(B, T, 4, 4)``."""
        if "cov" not in self._cached:
            self._cached["cov"] = np.array([[f.cov for f in row] for row in self.filters])
        return self._cached["cov"]

    def spread(self) -> NDArray[np.float64]:
        """Standard deviation of the position ``(B, T, 2)``, metres."""
        cov = self.covariance()
        return np.sqrt(np.stack([cov[..., 0, 0], cov[..., 1, 1]], axis=-1))

    def _grid_mass(self) -> NDArray[np.float64]:
        if "mass" not in self._cached:
            c = self.config
            self._cached["mass"] = grid.gaussian_bin_mass(
                self.estimate()[..., :2],
                self.covariance()[..., :2, :2],
                c.area_size,
                c.entropy_bins,
            )
        return self._cached["mass"]

    def entropy(self) -> NDArray[np.float64]:
        """Entropy ``(B, T)`` (nats) of the Gaussian's mass on the ``entropy_bins`` grid."""
        if "entropy" not in self._cached:
            self._cached["entropy"] = grid.entropy_of_mass(self._grid_mass())
        return self._cached["entropy"]

    @property
    def particles(self) -> NDArray[np.float32]:
        """Deterministic samples ``(B, T, N, 4)`` of each Gaussian: a fixed standard-normal set
        through ``mean + chol(cov)``, positions reflected into the area, velocities clipped."""
        if "particles" not in self._cached:
            c = self.config
            mean = self.estimate()
            chol = _cholesky(self.covariance())
            pts = mean[:, :, None, :] + np.einsum("btij,nj->btni", chol, self._normal)
            # positions reflected into the area as the filter reflects them (the samples'
            # velocities are kept: this is the Gaussian's sample, not a motion step), clipped
            reflect_at_walls(pts[..., :2], None, c.area_size)
            np.clip(pts[..., 2:], -c.prior_velocity, c.prior_velocity, out=pts[..., 2:])
            self._cached["particles"] = pts.astype(np.float32)
        return self._cached["particles"]

    def mass_within(self, points: Floats, radius: float) -> NDArray[np.float64]:
        """Gaussian mass of each target within ``radius`` (m) of each point ``(B, S, 2+)``:
        ``(B, S, T)``, the fraction of the ``particles`` samples inside (as the particle
        filter counts its particles)."""
        state = self.particles.astype(np.float64).transpose(3, 0, 1, 2)  # (4, B, T, N)
        return grid.mass_within(state, None, np.asarray(points, dtype=np.float64), radius)

    def image(self) -> NDArray[np.float32]:
        """The belief image ``(B, T, bins, bins)`` in ``[0, 1]`` (grid mass over its peak)."""
        mass = self._grid_mass()
        peak = mass.max(axis=-1, keepdims=True)
        image = (mass / np.where(peak > 0, peak, 1.0)).astype(np.float32)
        bins = self.config.entropy_bins
        return image.reshape(*mass.shape[:-1], bins, bins)


def _standard_normal_set(n: int) -> NDArray[np.float64]:
    """``(n, 4)`` fixed standard-normal points, centred and whitened to sample mean 0 and
    sample covariance I when ``n >= 8``."""
    pts = np.random.default_rng(_SAMPLE_SEED).standard_normal((n, 4))
    if n >= 8:
        pts -= pts.mean(axis=0)
        cov = pts.T @ pts / n
        pts = pts @ np.linalg.inv(np.linalg.cholesky(cov)).T
    return pts


def _cholesky(cov: NDArray[np.float64]) -> NDArray[np.float64]:
    """Lower Cholesky factors of ``(..., 4, 4)`` covariances (eigen fallback when one is only
    semi-definite)."""
    try:
        return np.asarray(np.linalg.cholesky(cov), dtype=np.float64)
    except np.linalg.LinAlgError:
        vals, vecs = np.linalg.eigh(0.5 * (cov + np.swapaxes(cov, -1, -2)))
        return np.asarray(vecs * np.sqrt(np.maximum(vals, 0.0))[..., None, :], dtype=np.float64)
