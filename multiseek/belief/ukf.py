"""The unscented Kalman filter beside the EKF (issue 15): bearing-only, constant velocity.

``BearingUKF`` tracks one target on filterpy's ``UnscentedKalmanFilter`` with the EKF's model,
frames and units (``multiseek.belief.ekf``): state ``[n, e, vn, ve]`` (metres north and east in
``[0, area]``, m/s); seeker poses ``[n, e, h]`` (metres, heading radians east of north);
readings ``z`` relative bearings in radians (``z = wrap(beta - h + noise)``).

* Sigma points: Van der Merwe's scaled set, ``alpha = 1``, ``beta = 2``, ``kappa = 0`` (points
  at ``+-2`` standard deviations, mean weights ``0`` and ``1/8``: none negative, so that the
  circular mean of the readings is well defined).
* Motion: the belief's ``TargetMotionModel`` (``multiseek.world.motion``): ``F(dt)`` through the
  sigma points plus its ``Q`` per predict step (the manoeuvre mixture's variance where
  ``motion_model="manoeuvre"``), as the EKF.
* Measurement: the sigma points' relative bearings (``BearingSensor.relative_bearing``),
  averaged angle-aware (``angle_mean``: atan2 of the weighted sums of sine and cosine),
  residuals wrapped to ``[-pi, pi)`` (``BearingSensor.residual``); the
  readings of several seekers in one step are one stacked update with ``R = sigma^2 I``. The
  sigma points of an update are drawn from the current mean and covariance.
* Prior and first reading: exactly the EKF's (the uniform prior's moments; the first bearing
  plus the range prior along it), taken from a ``BearingEKF`` fed that one reading.
* Divergence (a non-finite or blown-up mean or covariance, a failed Cholesky factor): the
  filter re-initialises from the reading at hand and reports it (``update`` returns True).

``UKFBelief`` is the batched belief of the Simulator (``config.belief == "ukf"``): the
``EKFBelief`` (its shapes, grid entropy, deterministic samples and collision mass) with one
``BearingUKF`` per environment and target. It draws no random numbers.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from multiseek.belief import grid
from multiseek.belief.ekf import BearingEKF, EKFBelief, check_dt, check_measurements
from multiseek.config import ScenarioConfig, check_belief_memory
from multiseek.world.motion import TargetMotionModel
from multiseek.world.sensors import BearingSensor, bearing_of

bearing_residual = BearingSensor.residual

#: Van der Merwe scaled sigma points (alpha, beta, kappa)
SIGMA_POINT_PARAMETERS = (1.0, 2.0, 0.0)
# a covariance whose variance exceeds this (m^2 or (m/s)^2) has diverged (the EKF's limit)
_VAR_LIMIT = 1e12
# smallest eigenvalue kept in a covariance, relative to the largest (and absolute floor)
_EIG_FLOOR_REL = 1e-12
_EIG_FLOOR_ABS = 1e-10
# below this resultant length (of a unit-weight sum) the circular mean has no direction
_RESULTANT_FLOOR = 1e-9


def angle_mean(angles: NDArray[np.floating], weights: NDArray[np.floating]) -> NDArray[np.float64]:
    """Weighted circular mean ``(S,)`` in ``[-pi, pi)`` of angles ``(K, S)`` (radians) with
    weights ``(K,)``: ``atan2(sum w sin, sum w cos)`` per column (359 deg and 1 deg average to
    0, not 180). Where the weighted unit vectors cancel (no mean direction) the column falls
    back to the residual-wrapped mean about its first angle."""
    a = np.asarray(angles, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or w.shape != (a.shape[0],):
        raise ValueError(
            f"angles must have shape (K, S) and weights (K,), got {a.shape} and {w.shape}"
        )
    sin_sum = w @ np.sin(a)
    cos_sum = w @ np.cos(a)
    mean = bearing_of(cos_sum, sin_sum)  # atan2(sin, cos)
    flat = np.hypot(sin_sum, cos_sum) < _RESULTANT_FLOOR * max(float(np.abs(w).sum()), 1.0)
    if np.any(flat):
        ref = a[0]
        mean = np.where(flat, ref + w @ bearing_residual(a, ref[None, :]), mean)
    return bearing_residual(mean, np.zeros_like(mean))


def _unset_measurement(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """The UKF's default ``hx``: every update passes the function of its seekers instead."""
    raise ValueError("BearingUKF readings need their seeker poses: call update(z, seeker_poses)")


class BearingUKF:
    """Constant-velocity UKF of one target from bearing readings (filterpy underneath).

    ``predict(dt)`` (seconds), ``update(z, seeker_poses)`` (``z (S,)`` relative bearings in
    radians, poses ``(S, 3)`` ``[n, e, h]``), ``estimate`` ``(4,)`` ``[n, e, vn, ve]``, ``cov``
    ``(4, 4)``, ``entropy()`` nats. Keyword parameters override the matching ``config`` fields
    (``area_size`` m, ``bearing_sigma_deg``, ``position_noise`` m and ``velocity_noise`` m/s per
    step, ``prior_velocity`` m/s, ``entropy_bins``), as for ``BearingEKF``.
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
        overrides = {
            k: v
            for k, v in (
                ("area_size", area_size),
                ("bearing_sigma_deg", bearing_sigma_deg),
                ("position_noise", position_noise),
                ("velocity_noise", velocity_noise),
                ("prior_velocity", prior_velocity),
                ("entropy_bins", entropy_bins),
            )
            if v is not None
        }
        self.config = ScenarioConfig.from_kwargs(config, **overrides)
        c = self.config
        self.area = float(c.area_size)
        self.sigma = float(c.bearing_sigma)
        self.vmax = float(c.prior_velocity)
        self.sensor = BearingSensor(c.bearing_sigma)
        self.motion = TargetMotionModel.from_config(c)
        # imported here: filterpy pulls in scipy.stats (~0.7 s), which `import multiseek` skips
        from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

        alpha, beta, kappa = SIGMA_POINT_PARAMETERS
        self.points = MerweScaledSigmaPoints(4, alpha=alpha, beta=beta, kappa=kappa)
        self.ukf = UnscentedKalmanFilter(
            dim_x=4,
            dim_z=1,
            dt=float(c.dt),
            hx=_unset_measurement,
            fx=lambda x, dt: self.motion.transition(dt) @ x,
            points=self.points,
            z_mean_fn=angle_mean,
            residual_z=bearing_residual,
        )
        # the EKF's prior and first-reading initialisation, read through its public face
        self._first_reading = BearingEKF(config=c)
        self.initialized = False
        self.resets = 0
        self._pending_reset = False
        self.reset()

    # ----------------------------------------------------------------- state
    def reset(self) -> None:
        """Back to the uninformed prior (no reading yet): the EKF's."""
        prior = self._first_reading
        prior.reset()
        self.ukf.x = prior.estimate
        self.ukf.P = prior.cov
        self.initialized = False
        self._pending_reset = False

    @property
    def estimate(self) -> NDArray[np.float64]:
        """Mean ``(4,)`` ``[n, e, vn, ve]`` (m, m/s)."""
        return np.asarray(self.ukf.x, dtype=np.float64).reshape(4).copy()

    @property
    def x(self) -> NDArray[np.float64]:
        """Alias of ``estimate`` (filterpy's name)."""
        return self.estimate

    @property
    def cov(self) -> NDArray[np.float64]:
        """Covariance ``(4, 4)`` of ``[n, e, vn, ve]`` (m^2, m^2/s, m^2/s^2)."""
        return np.array(self.ukf.P, dtype=np.float64)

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

    def _store(self, x: NDArray[np.floating], p: NDArray[np.floating]) -> bool:
        """Store the mean clipped to the area and the velocity prior and the symmetrised
        covariance (eigenvalues floored when it is not positive definite); False on
        divergence (non-finite, or a variance over the limit)."""
        x = np.asarray(x, dtype=np.float64).reshape(4).copy()
        p = np.asarray(p, dtype=np.float64)
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(p))):
            return False
        p = 0.5 * (p + p.T)
        if np.max(np.diag(p)) > _VAR_LIMIT:
            return False
        try:
            np.linalg.cholesky(p)
        except np.linalg.LinAlgError:
            vals, vecs = np.linalg.eigh(p)
            floor = max(_EIG_FLOOR_ABS, _EIG_FLOOR_REL * float(vals.max()))
            p = (vecs * np.maximum(vals, floor)) @ vecs.T
            p = 0.5 * (p + p.T)
        x[:2] = np.clip(x[:2], 0.0, self.area)
        x[2:] = np.clip(x[2:], -self.vmax, self.vmax)
        self.ukf.x = x
        self.ukf.P = p
        return True

    # --------------------------------------------------------------- predict
    def predict(self, dt: float = 1.0) -> None:
        """Propagate by ``dt`` seconds (constant velocity through the sigma points plus the
        per-step process noise). Before the first reading the belief stays the prior."""
        dt = check_dt(dt)
        if not self.initialized:
            return
        self.ukf.Q = self.motion.process_noise(dt)
        with np.errstate(all="ignore"):
            try:
                self.ukf.predict(dt=dt)
            except (np.linalg.LinAlgError, ValueError):
                self._diverged()
                return
        if not self._store(self.ukf.x, self.ukf.P):
            self._diverged()

    # ---------------------------------------------------------------- update
    def update(self, z: Any, seeker_poses: Any) -> bool:
        """Fuse readings ``z (S,)`` (relative bearings, radians) taken from ``seeker_poses (S, 3)``.

        The first reading ever initialises the filter (the EKF's: bearing of seeker 0 plus the
        range prior) and the others of the step are fused into it. Returns True when the filter
        had diverged and was re-initialised from these readings."""
        zz, poses = check_measurements(z, seeker_poses)
        reset = False
        rest_z, rest_poses = zz, poses
        if not self.initialized or self._pending_reset:
            reset = self._pending_reset
            self._initialize_from(zz[:1], poses[:1])
            rest_z, rest_poses = zz[1:], poses[1:]
        if rest_z.shape[0] and not self._fuse(rest_z, rest_poses):
            self._diverged()
            self._initialize_from(zz[:1], poses[:1])
            reset = True
        if reset:
            self.resets += 1
        self._pending_reset = False
        return reset

    def _fuse(self, z: NDArray[np.float64], poses: NDArray[np.float64]) -> bool:
        """One stacked unscented update; False when it diverged."""
        ukf = self.ukf
        with np.errstate(all="ignore"):
            try:
                ukf.sigmas_f = self.points.sigma_points(ukf.x, ukf.P)
                ukf.update(
                    z,
                    R=np.eye(z.shape[0]) * self.sigma**2,
                    hx=lambda x: self.sensor.relative_bearing(poses, np.asarray(x)[None, :2]),
                )
            except (np.linalg.LinAlgError, ValueError):
                return False
        return self._store(ukf.x, ukf.P)

    def _initialize_from(self, z: NDArray[np.float64], pose: NDArray[np.float64]) -> None:
        """Mean and covariance from one bearing ``z (1,)`` from ``pose (1, 3)``: the EKF's."""
        first = self._first_reading
        first.reset()
        first.update(z, pose)
        self._store(first.estimate, first.cov)
        self.initialized = True

    def _diverged(self) -> None:
        """Forget the diverged state; the next reading re-initialises the filter."""
        self.reset()
        self._pending_reset = True


class UKFBelief(EKFBelief):
    """``B`` environments x ``T`` targets of ``BearingUKF``, with the ``EKFBelief`` shapes and
    summaries (estimates ``(B, T, 4)``, covariances ``(B, T, 4, 4)``, grid entropy ``(B, T)``
    nats, deterministic samples ``particles (B, T, N, 4)``)."""

    def __init__(self, config: ScenarioConfig, batch_size: int) -> None:
        check_belief_memory(config, batch_size)
        super().__init__(config, batch_size)
        b, t = batch_size, config.n_targets
        # EKFBelief drives its filters only through the public face BearingUKF shares
        self.filters = [[BearingUKF(config=config) for _ in range(t)] for _ in range(b)]  # type: ignore[misc]
