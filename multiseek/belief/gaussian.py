"""What the EKF and the UKF share: a Gaussian belief of one target from bearing readings.

``GaussianBearingFilter`` holds the state handling of both (``multiseek.belief.ekf`` and
``multiseek.belief.ukf``): the prior and the first-reading initialisation, the conditioned
covariance, the clipped mean, divergence and reset, the grid entropy; a subclass adds only its
filterpy filter (``_filter``, with filterpy's ``x`` and ``P``), its propagation and its fusion of
readings. State ``[n, e, vn, ve]`` (metres north and east in ``[0, area]``, m/s); seeker poses
``[n, e, h]`` (metres, heading in radians east of north); readings ``z`` are bearings relative
to the seeker's heading, radians. Also the input checks of every standalone filter.

* Prior: before any reading the moments of the particle filter's uniform prior (mean at the
  centre, ``area^2 / 12`` per axis, velocity variance ``v^2 / 3``). The first reading
  initialises the filter from what the seeker knows: its bearing and the range prior that a
  uniform target over the area implies along that bearing (density ``~ r`` on ``[0, L]``,
  ``L`` the distance to the wall, the longest over the bearings within 3 sigma of the
  reading: mean ``2 L / 3``, variance ``L^2 / 18``), never the target. Several first readings
  (two or more seekers) initialise it from the moments of their posterior under the uniform
  prior, evaluated on a grid over the area: the same start in any order, and consistent where
  their bearings cross at a small angle.
* Divergence (a non-finite mean or covariance, or one that is not positive definite): the
  filter re-initialises from the reading at hand and reports it (``update`` returns True).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from multiseek.arrays import Floats
from multiseek.belief import grid
from multiseek.config import ScenarioConfig
from multiseek.world.motion import TargetMotionModel
from multiseek.world.sensors import BearingSensor

# smallest eigenvalue kept in a covariance, relative to the largest (and absolute floor)
_EIG_FLOOR_REL = 1e-12
_EIG_FLOOR_ABS = 1e-10
# a covariance whose variance exceeds this (m^2 or (m/s)^2) has diverged
_VAR_LIMIT = 1e12
#: cells per side of the grid on which several first readings' posterior is evaluated
FIRST_READINGS_CELLS = 100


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
    names the argument and the value (a bool is no reading)."""
    if _has_bool(z):
        raise ValueError(f"z must be readings (numbers, not bools), got {z!r}")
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


def _has_bool(value: Any) -> bool:
    """Whether ``value`` is a bool, a bool array or a list/tuple holding one."""
    if isinstance(value, (bool, np.bool_)):
        return True
    if isinstance(value, np.ndarray):
        return cast("bool", value.dtype.kind == "b")
    if isinstance(value, (list, tuple)):
        return any(_has_bool(v) for v in value)
    return False


def check_dt(dt: Any) -> float:
    """``dt`` as a float, or a ValueError unless it is a finite non-negative number (s; not a
    bool or a string)."""
    if isinstance(dt, (bool, np.bool_, str, bytes)):
        raise ValueError(f"dt must be a non-negative number of seconds, got {dt!r}")
    try:
        value = float(dt)
    except (TypeError, ValueError) as err:
        raise ValueError(f"dt must be a non-negative number of seconds, got {dt!r}") from err
    if not math.isfinite(value) or value < 0:
        raise ValueError(f"dt must be a non-negative finite number of seconds, got {dt!r}")
    return value


def distance_to_wall(pose: Floats, bearing: float, area: float) -> float:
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


def range_prior_length(pose: Floats, bearing: float, area: float, sigma: float) -> float:
    """Length (m) of the range prior along a reading of absolute ``bearing`` (radians east of
    north) with noise ``sigma`` (radians): the longest ``distance_to_wall`` over the bearings
    within 3 sigma of it. A reading from a seeker at a wall that points just out of the area
    is then not read as a target within a metre of the seeker (the true bearing, within its
    noise, points in)."""
    return max(distance_to_wall(pose, bearing + k * sigma, area) for k in (-3, -2, -1, 0, 1, 2, 3))


def condition_covariance(p: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """The symmetrised ``p``, its eigenvalues floored if it is not positive definite; None when
    it is not finite or has blown up (divergence)."""
    # the ufuncs' reductions, not np.all / np.max: those wrappers cost more than the 4x4 work
    if not np.logical_and.reduce(np.isfinite(p), axis=None):
        return None
    p = 0.5 * (p + p.T)
    if np.maximum.reduce(p.diagonal()) > _VAR_LIMIT:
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
    return cast("NDArray[np.float64] | None", 0.5 * (p + p.T))


class FilterpyNames:
    """filterpy's names of a standalone filter's moments: ``x`` for ``estimate`` ``(4,)`` and
    ``P`` for ``cov`` ``(4, 4)`` (``[n, e, vn, ve]``; m, m/s)."""

    @property
    @abstractmethod
    def estimate(self) -> NDArray[np.float64]:
        """Mean ``(4,)``."""

    @property
    @abstractmethod
    def cov(self) -> NDArray[np.float64]:
        """Covariance ``(4, 4)``."""

    @property
    def x(self) -> NDArray[np.float64]:
        """Alias of ``estimate``."""
        return self.estimate

    @property
    def P(self) -> NDArray[np.float64]:
        """Alias of ``cov``."""
        return self.cov


class GaussianBearingFilter(FilterpyNames, ABC):
    """A Gaussian belief of one target from bearing readings (filterpy underneath).

    ``predict(dt)`` (seconds), ``update(z, seeker_poses)`` (``z (S,)`` relative bearings in
    radians, poses ``(S, 3)`` ``[n, e, h]``), ``estimate`` ``(4,)`` ``[n, e, vn, ve]``, ``cov``
    ``(4, 4)``, ``entropy()`` nats. Keyword parameters override the matching ``config`` fields
    (``area_size`` m, ``bearing_sigma_deg``, ``position_noise`` m and ``velocity_noise`` m/s per
    step, ``prior_velocity`` m/s, ``entropy_bins``).
    """

    #: shape of filterpy's state vector of the subclass's filter
    _x_shape: tuple[int, ...] = (4,)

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
        if c.sensor != "bearing":
            raise ValueError(
                f"{type(self).__name__} supports only the bearing sensor, got sensor={c.sensor!r}"
            )
        self.area = float(c.area_size)
        #: the measurement model (bearing, residual, Jacobian) and the motion model (F, Q,
        #: prior), shared with the particle filter and the bound
        self.sensor = BearingSensor(c.bearing_sigma)
        self.motion = TargetMotionModel.from_config(c)
        self.sigma = self.sensor.sigma
        self.vmax = float(c.prior_velocity)
        self._filter = self._make_filter()
        self.initialized = False
        self.resets = 0
        self._pending_reset = False
        self.reset()

    @abstractmethod
    def _make_filter(self) -> Any:
        """The filterpy filter (``x`` and ``P`` attributes)."""

    @property
    def filterpy_filter(self) -> Any:
        """The filterpy filter underneath (``x``, ``P``, ``Q``, ...)."""
        return self._filter

    @abstractmethod
    def _propagate(self, dt: float) -> bool:
        """filterpy's predict over ``dt`` seconds; False when it failed."""

    @abstractmethod
    def _fuse(self, z: NDArray[np.float64], poses: NDArray[np.float64]) -> bool:
        """One stacked update with readings ``z (S,)`` from ``poses (S, 3)``; False when it
        diverged."""

    # ----------------------------------------------------------------- state
    def reset(self) -> None:
        """Back to the uninformed prior (no reading yet)."""
        self._filter.x = self.motion.prior_mean().reshape(self._x_shape)
        self._filter.P = self.motion.prior_covariance()
        self.initialized = False
        self._pending_reset = False

    @property
    def estimate(self) -> NDArray[np.float64]:
        """Mean ``(4,)`` ``[n, e, vn, ve]`` (m, m/s)."""
        return np.asarray(self._filter.x, dtype=np.float64).reshape(4).copy()

    @property
    def cov(self) -> NDArray[np.float64]:
        """Covariance ``(4, 4)`` of ``[n, e, vn, ve]`` (m^2, m^2/s, m^2/s^2)."""
        return np.array(self._filter.P, dtype=np.float64)

    def entropy(self) -> float:
        """Entropy (nats) of the Gaussian's position mass on the ``entropy_bins`` grid."""
        c = self.config
        mass = grid.gaussian_bin_mass(
            self.estimate[:2], self.cov[:2, :2], c.area_size, c.entropy_bins
        )
        return float(grid.entropy_of_mass(mass))

    def _set(self, x: Floats, p: Floats) -> bool:
        """Store the mean clipped to the area and the velocity prior and the conditioned
        covariance; False on divergence (non-finite, or a variance over the limit)."""
        cond = condition_covariance(np.asarray(p, dtype=np.float64))
        x = np.asarray(x, dtype=np.float64)
        if cond is None or not np.logical_and.reduce(np.isfinite(x), axis=None):
            return False
        x = x.reshape(4).copy()
        # np.clip's bounds by maximum then minimum (the same numbers for a finite mean)
        x[:2] = np.minimum(np.maximum(x[:2], 0.0), self.area)
        x[2:] = np.minimum(np.maximum(x[2:], -self.vmax), self.vmax)
        self._filter.x = x.reshape(self._x_shape)
        self._filter.P = cond
        return True

    # --------------------------------------------------------------- predict
    def predict(self, dt: float | None = None) -> None:
        """Propagate by ``dt`` seconds (default ``config.dt``; the motion model's ``F`` and
        ``Q``). ``Q`` is per call (SPEC 3: noise per step), not scaled by ``dt``: at another
        rate, set ``position_noise`` and ``velocity_noise`` for it.

        Before the first reading the belief stays the uninformed prior."""
        dt = check_dt(self.config.dt if dt is None else dt)
        if not self.initialized:
            return
        with np.errstate(all="ignore"):
            ok = self._propagate(dt)
        if not (ok and self._set(self._filter.x, self._filter.P)):
            self._diverged()

    # ---------------------------------------------------------------- update
    def update(self, z: Any, seeker_poses: Any) -> bool:
        """Fuse readings ``z (S,)`` (relative bearings, radians) taken from ``seeker_poses (S, 3)``.

        The first readings initialise the filter: one reading by its bearing and the range
        prior along it, several by the moments of their posterior over the area
        (``first_readings_moments``, the same in any order). Returns True when the filter had
        diverged and was re-initialised from these readings."""
        zz, poses = check_measurements(z, seeker_poses)
        reset = False
        rest_z, rest_poses = zz, poses
        if not self.initialized or self._pending_reset:
            reset = self._pending_reset
            rest_z, rest_poses = self._initialize(zz, poses)
        if rest_z.shape[0] and not self._fuse_checked(rest_z, rest_poses):
            self._diverged()
            self._initialize(zz, poses)
            reset = True
        if reset:
            self.resets += 1
        self._pending_reset = False
        return reset

    def _fuse_checked(self, z: NDArray[np.float64], poses: NDArray[np.float64]) -> bool:
        with np.errstate(all="ignore"):
            try:
                if not self._fuse(z, poses):
                    return False
            except (np.linalg.LinAlgError, ValueError):
                return False
        return self._set(self._filter.x, self._filter.P)

    def _initialize(
        self, zz: NDArray[np.float64], poses: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Initialise from the readings ``zz (S,)`` of ``poses (S, 3)``; returns the readings
        still to fuse (none: every reading is in the initial moments)."""
        if zz.shape[0] == 1:
            self._initialize_from(float(zz[0]), poses[0])
            return zz[1:], poses[1:]
        mean, cov = self.first_readings_moments(zz, poses)
        x = np.zeros(4)
        x[:2] = mean
        p = np.zeros((4, 4))
        p[:2, :2] = cov
        p[2:, 2:] = self.motion.prior_covariance()[2:, 2:]
        self._set(x, p)
        self.initialized = True
        return zz[:0], poses[:0]

    def first_readings_moments(
        self, z: Any, seeker_poses: Any
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Mean ``[n, e]`` (m) and covariance ``(2, 2)`` (m^2) of the target's position given
        readings ``z (S,)`` (radians, relative to the headings) from ``seeker_poses (S, 3)``
        and the uniform prior over the area: the posterior on the centres of a
        ``FIRST_READINGS_CELLS``-square grid (the sensor's wrapped residuals, Gaussian), its
        moments plus each cell's own spread. The moments, not a linearisation: crossing
        bearings from any geometry give a consistent start (the EKF's first update from the
        range prior of one of them, linearised there, was not)."""
        zz, poses = check_measurements(z, seeker_poses)
        n = FIRST_READINGS_CELLS
        cell = self.area / n
        centres = (np.arange(n) + 0.5) * cell
        points = np.stack(np.meshgrid(centres, centres, indexing="ij"), axis=-1).reshape(-1, 2)
        res = self.sensor.residual(
            zz[:, None], self.sensor.relative_bearing(poses[:, None, :], points[None])
        )  # (S, cells)
        log_w = -0.5 * np.einsum("sm,sm->m", res, res) / self.sigma**2
        w = np.exp(log_w - log_w.max())
        w /= w.sum()
        mean = w @ points
        offsets = points - mean
        cov = (w[:, None] * offsets).T @ offsets + np.eye(2) * (cell * cell / 12.0)
        return mean, cov

    def _initialize_from(self, z: float, pose: NDArray[np.float64]) -> None:
        """Mean and covariance from one bearing and the range prior along it."""
        bearing = float(pose[2]) + z
        length = range_prior_length(pose, bearing, self.area, self.sigma)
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
