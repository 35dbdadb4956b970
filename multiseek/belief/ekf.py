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
* Prior: before any reading the moments of the particle filter's uniform prior (mean at the
  centre, ``area^2 / 12`` per axis, velocity variance ``v^2 / 3``). The first reading
  initialises the filter from what the seeker knows: its bearing and the range prior that a
  uniform target over the area implies along that bearing (density ``~ r`` on ``[0, L]``,
  ``L`` the distance to the wall: mean ``2 L / 3``, variance ``L^2 / 18``), never the target.
* Divergence (a non-finite mean or covariance, or one that is not positive definite): the
  filter re-initialises from the reading at hand and reports it (``update`` returns True).

``EKFBelief`` is the batched belief of the Simulator (``config.belief == "ekf"``): one
``BearingEKF`` per environment and target, with the shapes of ``ParticleBelief``; entropy is
the Gaussian's mass on the same ``entropy_bins x entropy_bins`` grid (nats), and
``particles`` are deterministic samples of the Gaussian (a fixed standard-normal set mapped
through the mean and the Cholesky factor) so that rendering and sample-based controllers work
on either belief. It draws no random numbers: a seed fixes it through the readings alone.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from multiseek.belief import grid
from multiseek.config import ScenarioConfig
from multiseek.rng import Generators
from multiseek.world.motion import TargetMotionModel, reflect_at_walls
from multiseek.world.sensors import BearingSensor, Sensor

# the fixed standard-normal set behind EKFBelief.particles (not an episode's randomness)
_SAMPLE_SEED = 20240917
# smallest eigenvalue kept in a covariance, relative to the largest (and absolute floor)
_EIG_FLOOR_REL = 1e-12
_EIG_FLOOR_ABS = 1e-10
# a covariance whose variance exceeds this (m^2 or (m/s)^2) has diverged
_VAR_LIMIT = 1e12


def config_with_overrides(config: ScenarioConfig | None, **overrides: Any) -> ScenarioConfig:
    """``config`` (default ScenarioConfig()) with the keywords that are not None replaced."""
    base = ScenarioConfig() if config is None else config
    if not isinstance(base, ScenarioConfig):
        raise ValueError(f"config must be a ScenarioConfig, got {type(base).__name__}")
    changes = {k: v for k, v in overrides.items() if v is not None}
    return base.replace(**changes) if changes else base


def check_measurements(
    z: Any, seeker_poses: Any, *, allow_nan: bool = False
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Readings ``z (S,)`` (radians) and poses ``(S, 3)`` as float arrays, or a ValueError that
    names the argument and the value."""
    try:
        zz = np.asarray(z, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"z must be an array of bearings in radians, got {z!r}") from err
    try:
        poses = np.asarray(seeker_poses, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(
            f"seeker_poses must be an (S, 3) array of [n, e, h], got {seeker_poses!r}"
        ) from err
    if zz.ndim == 0:
        zz = zz.reshape(1)
    if poses.ndim == 1 and poses.shape == (3,):
        poses = poses.reshape(1, 3)
    if zz.ndim != 1 or zz.shape[0] < 1:
        raise ValueError(f"z must have shape (S,) with S >= 1, got shape {zz.shape}: {z!r}")
    if poses.shape != (zz.shape[0], 3):
        raise ValueError(
            f"seeker_poses must have shape ({zz.shape[0]}, 3) to match z, got {poses.shape}"
        )
    if not allow_nan and not np.all(np.isfinite(zz)):
        raise ValueError(f"z must be finite, got {zz.tolist()}")
    if not np.all(np.isfinite(poses)):
        raise ValueError(f"seeker_poses must be finite, got {poses.tolist()}")
    return zz, poses


def check_dt(dt: Any) -> float:
    """``dt`` as a float, or a ValueError unless it is a finite non-negative number (s)."""
    try:
        value = float(dt)
    except (TypeError, ValueError) as err:
        raise ValueError(f"dt must be a non-negative number of seconds, got {dt!r}") from err
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"dt must be a non-negative finite number of seconds, got {dt!r}")
    return value


def distance_to_wall(pose: NDArray[np.floating], bearing: float, area: float) -> float:
    """Distance (m) from ``pose[:2]`` along the absolute ``bearing`` (radians east of north) to
    the edge of the ``[0, area]^2`` box."""
    un, ue = math.cos(bearing), math.sin(bearing)
    best = math.inf
    for pos, u in ((float(pose[0]), un), (float(pose[1]), ue)):
        if u > 1e-12:
            best = min(best, (area - pos) / u)
        elif u < -1e-12:
            best = min(best, -pos / u)
    return max(best, 1.0) if math.isfinite(best) else area


def _condition(p: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """The symmetrised ``p``, its eigenvalues floored if it is not positive definite; None when
    it is not finite or has blown up (divergence)."""
    if not np.all(np.isfinite(p)):
        return None
    p = 0.5 * (p + p.T)
    if np.max(np.diag(p)) > _VAR_LIMIT:
        return None
    try:
        np.linalg.cholesky(p)
        return p
    except np.linalg.LinAlgError:
        pass
    vals, vecs = np.linalg.eigh(p)
    if not np.all(np.isfinite(vals)):
        return None
    floor = max(_EIG_FLOOR_ABS, _EIG_FLOOR_REL * float(vals.max()))
    p = (vecs * np.maximum(vals, floor)) @ vecs.T
    return 0.5 * (p + p.T)


class BearingEKF:
    """Constant-velocity EKF of one target from bearing readings (filterpy underneath).

    ``predict(dt)`` (seconds), ``update(z, seeker_poses)`` (``z (S,)`` relative bearings in
    radians, poses ``(S, 3)`` ``[n, e, h]``), ``estimate`` ``(4,)`` ``[n, e, vn, ve]``, ``cov``
    ``(4, 4)``, ``entropy()`` nats. Keyword parameters override the matching ``config`` fields
    (``area_size`` m, ``bearing_sigma_deg``, ``position_noise`` m and ``velocity_noise`` m/s per
    step, ``prior_velocity`` m/s).
    """

    def __init__(
        self,
        area_size: float | None = None,
        bearing_sigma_deg: float | None = None,
        position_noise: float | None = None,
        velocity_noise: float | None = None,
        prior_velocity: float | None = None,
        entropy_bins: int | None = None,
        config: ScenarioConfig | None = None,
    ) -> None:
        self.config = config_with_overrides(
            config,
            area_size=area_size,
            bearing_sigma_deg=bearing_sigma_deg,
            position_noise=position_noise,
            velocity_noise=velocity_noise,
            prior_velocity=prior_velocity,
            entropy_bins=entropy_bins,
        )
        c = self.config
        self.area = float(c.area_size)
        #: the measurement model (bearing, residual, Jacobian) and the motion model (F, Q,
        #: prior), shared with the particle filter and the bound
        self.sensor = BearingSensor(c.bearing_sigma)
        self.motion = TargetMotionModel.from_config(c)
        self.sigma = self.sensor.sigma
        self.vmax = float(c.prior_velocity)
        # imported here: filterpy pulls in scipy.stats (~0.7 s), which `import multiseek` skips
        from filterpy.kalman import ExtendedKalmanFilter

        self.kf = ExtendedKalmanFilter(dim_x=4, dim_z=1)
        self.initialized = False
        self.resets = 0
        self._pending_reset = False
        self.reset()

    # ----------------------------------------------------------------- state
    def reset(self) -> None:
        """Back to the uninformed prior (no reading yet)."""
        self.kf.x = self.motion.prior_mean().reshape(4, 1)
        self.kf.P = self.motion.prior_covariance()
        self.initialized = False
        self._pending_reset = False

    @property
    def estimate(self) -> NDArray[np.float64]:
        """Mean ``(4,)`` ``[n, e, vn, ve]`` (m, m/s)."""
        return np.asarray(self.kf.x, dtype=np.float64).reshape(4).copy()

    @property
    def x(self) -> NDArray[np.float64]:
        """Alias of ``estimate`` (filterpy's name)."""
        return self.estimate

    @property
    def cov(self) -> NDArray[np.float64]:
        """Covariance ``(4, 4)`` of ``[n, e, vn, ve]`` (m^2, m^2/s, m^2/s^2)."""
        return np.array(self.kf.P, dtype=np.float64)

    @property
    def P(self) -> NDArray[np.float64]:
        """Alias of ``cov`` (filterpy's name)."""
        return self.cov

    def entropy(self) -> float:
        """Entropy (nats) of the Gaussian's position mass on the ``entropy_bins`` grid."""
        c = self.config
        mass = grid.gaussian_bin_mass(
            self.estimate[:2], self.cov[:2, :2], c.area_size, c.entropy_bins
        )
        return float(grid.entropy_of_mass(mass))

    def _set(self, x: NDArray[np.float64], p: NDArray[np.float64]) -> bool:
        """Store a clipped mean and a conditioned covariance; False on divergence."""
        cond = _condition(p)
        if cond is None or not np.all(np.isfinite(x)):
            return False
        x = x.reshape(4).copy()
        x[:2] = np.clip(x[:2], 0.0, self.area)
        x[2:] = np.clip(x[2:], -self.vmax, self.vmax)
        self.kf.x = x.reshape(4, 1)
        self.kf.P = cond
        return True

    # --------------------------------------------------------------- predict
    def predict(self, dt: float = 1.0) -> None:
        """Propagate by ``dt`` seconds (constant velocity plus the per-step process noise).

        Before the first reading the belief stays the uninformed prior."""
        dt = check_dt(dt)
        if not self.initialized:
            return
        self.kf.F = self.motion.transition(dt)
        self.kf.Q = self.motion.process_noise(dt)
        with np.errstate(all="ignore"):
            self.kf.predict()
        if not self._set(np.asarray(self.kf.x), np.asarray(self.kf.P)):
            self._diverged()

    # ---------------------------------------------------------------- update
    def update(self, z: Any, seeker_poses: Any) -> bool:
        """Fuse readings ``z (S,)`` (relative bearings, radians) taken from ``seeker_poses (S, 3)``.

        The first reading ever initialises the filter (bearing of seeker 0 plus the range prior)
        and the others of the step are fused into it. Returns True when the filter had diverged
        and was re-initialised from these readings."""
        zz, poses = check_measurements(z, seeker_poses)
        reset = False
        rest_z, rest_poses = zz, poses
        if not self.initialized or self._pending_reset:
            reset = self._pending_reset
            self._initialize_from(float(zz[0]), poses[0])
            rest_z, rest_poses = zz[1:], poses[1:]
        if rest_z.shape[0] and not self._fuse(rest_z, rest_poses):
            self._diverged()
            self._initialize_from(float(zz[0]), poses[0])
            reset = True
        if reset:
            self.resets += 1
        self._pending_reset = False
        return reset

    def _fuse(self, z: NDArray[np.float64], poses: NDArray[np.float64]) -> bool:
        """One stacked EKF update; False when it diverged."""
        s = z.shape[0]
        r = np.eye(s) * self.sigma**2
        with np.errstate(all="ignore"):
            try:
                self.kf.update(
                    z.reshape(s, 1),
                    lambda x: self.state_jacobian(np.asarray(x).reshape(4), poses),
                    lambda x: self.sensor.relative_bearing(
                        poses, np.asarray(x).reshape(1, 4)
                    ).reshape(s, 1),
                    R=r,
                    residual=self.sensor.residual,
                )
            except (np.linalg.LinAlgError, ValueError):
                return False
        return self._set(np.asarray(self.kf.x), np.asarray(self.kf.P))

    def state_jacobian(
        self, x: NDArray[np.floating], poses: NDArray[np.floating]
    ) -> NDArray[np.float64]:
        """``d h / d x`` ``(S, 4)`` of the relative bearings at state ``x (4,)`` from poses
        ``(S, 3)``: the sensor's Jacobian per metre, zero in the velocities."""
        jac = np.zeros((poses.shape[0], 4))
        jac[:, :2] = self.sensor.jacobian(poses, x[None])
        return jac

    def _initialize_from(self, z: float, pose: NDArray[np.float64]) -> None:
        """Mean and covariance from one bearing and the range prior along it."""
        bearing = float(pose[2]) + z
        length = distance_to_wall(pose, bearing, self.area)
        mean_r = 2.0 * length / 3.0
        var_r = length * length / 18.0
        var_cross = self.sigma**2 * (length * length / 2.0)
        u = np.array([math.cos(bearing), math.sin(bearing)])
        w = np.array([-u[1], u[0]])
        pos_cov = var_r * np.outer(u, u) + var_cross * np.outer(w, w)
        x = np.zeros(4)
        x[:2] = np.asarray(pose[:2], dtype=np.float64) + mean_r * u
        p = np.zeros((4, 4))
        p[:2, :2] = pos_cov
        p[2:, 2:] = self.motion.prior_covariance()[2:, 2:]
        self._set(x, p)
        self.initialized = True

    def _diverged(self) -> None:
        """Forget the diverged state; the next reading re-initialises the filter."""
        self.reset()
        self._pending_reset = True


class EKFBelief:
    """``B`` environments x ``T`` targets of ``BearingEKF``, with the ``ParticleBelief`` shapes.

    Estimates ``(B, T, 4)``, covariances ``(B, T, 4, 4)``, spreads ``(B, T, 2)`` (m), entropies
    ``(B, T)`` (nats, Gaussian mass on the grid), collision mass ``(B, S, T)``, images
    ``(B, T, bins, bins)``, and ``particles (B, T, N, 4)`` float32 with equal ``weights``.
    """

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
        self.filters = [[BearingEKF(config=config) for _ in range(t)] for _ in range(b)]
        self.reset_flags = np.zeros((b, t), dtype=bool)
        self.weights = np.full((b, t, n), 1.0 / n)
        self.uniform_weights = True
        self._normal = _standard_normal_set(n)
        self._cached: dict[str, NDArray] = {}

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
        self,
        rngs: Generators,
        z: NDArray[np.floating],
        seekers: NDArray[np.floating],
        sensor: Sensor,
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
        self,
        rngs: Generators,
        dt: float,
        z: NDArray[np.floating],
        seekers: NDArray[np.floating],
        sensor: Sensor,
        radius: float,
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

    def mass_within(self, points: NDArray[np.floating], radius: float) -> NDArray[np.float64]:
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
