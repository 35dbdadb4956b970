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
* Prior, first reading, conditioning and divergence: the EKF's, from their shared base
  ``multiseek.belief.gaussian.GaussianBearingFilter``.

``UKFBelief`` is the batched belief of the Simulator (``config.belief == "ukf"``): the
``EKFBelief`` (its shapes, grid entropy, deterministic samples and collision mass) with one
``BearingUKF`` per environment and target. It draws no random numbers.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from multiseek.arrays import Floats
from multiseek.belief.ekf import EKFBelief
from multiseek.belief.gaussian import GaussianBearingFilter
from multiseek.config import ScenarioConfig, check_belief_memory
from multiseek.world.sensors import BearingSensor, bearing_of

bearing_residual = BearingSensor.residual

#: Van der Merwe scaled sigma points (alpha, beta, kappa)
SIGMA_POINT_PARAMETERS = (1.0, 2.0, 0.0)
# below this resultant length (of a unit-weight sum) the circular mean has no direction
_RESULTANT_FLOOR = 1e-9


def angle_mean(angles: Floats, weights: Floats) -> NDArray[np.float64]:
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


class BearingUKF(GaussianBearingFilter):
    """Constant-velocity UKF of one target from bearing readings (filterpy's
    ``UnscentedKalmanFilter``, Van der Merwe sigma points); the interface of
    ``GaussianBearingFilter`` (prior, first reading and divergence as the EKF's)."""

    def _make_filter(self) -> Any:
        # imported here: filterpy pulls in scipy.stats (~0.7 s), which `import multiseek` skips
        from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

        alpha, beta, kappa = SIGMA_POINT_PARAMETERS
        self.points = MerweScaledSigmaPoints(4, alpha=alpha, beta=beta, kappa=kappa)
        return UnscentedKalmanFilter(
            dim_x=4,
            dim_z=1,
            dt=float(self.config.dt),
            hx=_unset_measurement,
            fx=lambda x, dt: self.motion.transition(dt) @ x,
            points=self.points,
            z_mean_fn=angle_mean,
            residual_z=bearing_residual,
        )

    @property
    def ukf(self) -> Any:
        """The filterpy ``UnscentedKalmanFilter``."""
        return self._filter

    def _propagate(self, dt: float) -> bool:
        self.ukf.Q = self.motion.process_noise(dt)
        try:
            self.ukf.predict(dt=dt)
        except (np.linalg.LinAlgError, ValueError):
            return False
        return True

    def _fuse(self, z: NDArray[np.float64], poses: NDArray[np.float64]) -> bool:
        """One stacked unscented update, sigma points drawn from the current mean and
        covariance."""
        ukf = self.ukf
        ukf.sigmas_f = self.points.sigma_points(ukf.x, ukf.P)
        ukf.update(
            z,
            R=np.eye(z.shape[0]) * self.sigma**2,
            hx=lambda x: self.sensor.relative_bearing(poses, np.asarray(x)[None, :2]),
        )
        return True


class UKFBelief(EKFBelief):
    """``B`` environments x ``T`` targets of ``BearingUKF``, with the ``EKFBelief`` shapes and
    summaries (estimates ``(B, T, 4)``, covariances ``(B, T, 4, 4)``, grid entropy ``(B, T)``
    nats, deterministic samples ``particles (B, T, N, 4)``)."""

    filter_class = BearingUKF

    def __init__(self, config: ScenarioConfig, batch_size: int) -> None:
        check_belief_memory(config, batch_size)
        super().__init__(config, batch_size)
