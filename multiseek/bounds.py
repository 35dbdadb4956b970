"""The posterior Cramér-Rao bound (PCRB) of the target state along a flown seeker path.

Tichavský, Muravchik and Nehorai's recursion for the information matrix ``J_k`` of the target
state ``x = [n, e, vn, ve]`` (metres, m/s), with additive Gaussian process noise and a bearing
sensor:

    J_{k+1} = (Q + F J_k^-1 F^T)^-1 + sum_i H_i^T R^-1 H_i,

``F`` the constant-velocity transition over ``dt``, ``Q`` the process noise per step, ``H_i =
d beta_i / d x`` the Jacobian (per metre) of the bearing ``beta_i = atan2(e - se_i, n - sn_i)``
(radians east of north) of seeker ``i`` at the target, and ``R = sigma^2`` (radians^2).
``J_k^-1`` bounds the mean squared error matrix of any estimator of ``x_k`` from the readings
of steps ``1..k``. Index ``k`` of the inputs is step ``k + 1``: the seekers ``(K, S, 3)`` and
targets ``(K, 4)`` after the motion of that step, when its readings are taken (the simulator's
and the metrics' convention); ``J_0`` is the prior, before step 1.

Two motion models (``motion=``; by default the truth's, ``resolve_motion``):

- ``"filter"`` (default): the particle filter's model, ``pos += vel dt + N(0,
  position_noise^2)``, ``vel += N(0, velocity_noise^2)`` per step. The filter adds its position
  noise independently of the velocity integration, so ``Q = diag(qp, qp, qv, qv)`` per step
  (not the continuous-white-acceleration ``Q``), and it does not scale with ``dt``. This is the
  bound of a target that *obeys the filter's model*; the filter's velocity clipping and wall
  reflection are ignored. With ``motion_model="manoeuvre"`` the velocity noise is the mixture's
  variance (a Gaussian approximation of a non-Gaussian noise: there it is not a strict bound).
- ``"deterministic"``: ``Q = 0``, a constant-velocity target with no process noise, which is
  what the scripted ``patrol`` (and ``stationary``) targets really do. Information then
  accumulates over the whole episode.

Which one is a lower bound on an episode depends on the truth, not on the filter: the bound
along a trajectory is that of the model the trajectory is drawn from. A patrol target is a
realisation of the filter's model with every noise draw zero, which is the most favourable
realisation there is, so the ``"filter"`` figure is *not* a lower bound on the patrol: a
filter tracks it better than its own model predicts (measured: a circling seeker at 25 m,
settled RMS error 2.7 m against a ``"filter"`` bound of 4.1 m and a ``"deterministic"`` bound
of 1.8 m). On the patrol, the physical limit is ``"deterministic"``; ``"filter"`` answers
another question, what the filter's model could achieve if the target obeyed it.

Other assumptions, stated so that the figures can be judged:

- Prior ``J_0`` (SPEC 3): the uniform prior replaced by the Gaussian of the same covariance,
  ``area^2 / 12`` per position axis and ``(2 v_max)^2 / 12`` per velocity axis. A uniform density
  has no regular Fisher information; the Gaussian with its covariance is the usual stand-in, and
  its information (``~4e-3`` per m^2) is soon outweighed where the geometry makes the state
  observable. Where it does not (a seeker hovering: a single static bearing never gives the
  range), the bound stays near the prior's tens of metres while the filter, which knows the
  target lies inside the area, does better: there the figure is no bound at all.
- Sensor: the bearing noise is Gaussian without wrap (its 5 deg are far from ``pi``), one
  reading per seeker per step; the seekers' headings do not matter (known and subtracted).
- Along a flown episode the Jacobians are taken at the true target positions (the bound along
  the true trajectory, conditional on the seekers' path). ``expected_pcrb`` averages the
  information over a batch of trajectories drawn from the model instead: the unconditional
  Bayesian bound, never above the mean of the per-trajectory ones.
- Figures: ``position_bound`` is the root of the trace of the position block (metres), a bound on
  the root mean squared position error. The metrics' tracking error is a mean *norm*, which for
  Gaussian errors is ``0.80 .. 0.89`` of the root mean square (``sqrt(pi / 4)`` for isotropic
  errors), so an efficient filter reads an ``efficiency`` (tracking error / bound) near 0.9, not 1.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multiseek.config import ScenarioConfig
from multiseek.world.motion import TargetMotionModel
from multiseek.world.sensors import BearingSensor

FloatArray = NDArray[np.float64]
#: the motion models of the bound: the filter's noisy constant velocity, or no process noise
MOTIONS = ("filter", "deterministic")


# --------------------------------------------------------------------------- model matrices
def resolve_motion(config: ScenarioConfig, motion: str | None = None) -> str:
    """The bound's motion model: ``motion`` if given, else the truth's: ``"deterministic"`` for
    the scripted ``patrol`` and ``stationary`` targets (constant velocity, no noise),
    ``"filter"`` for the others (turning, bouncing, fleeing or learned targets, for which the
    filter's noise is the allowance for manoeuvres and the figure an approximation)."""
    if motion is None:
        scripted_cv = config.target_motion in ("patrol", "stationary")
        return "deterministic" if scripted_cv and not config.learned_target else "filter"
    if motion not in MOTIONS:
        raise ValueError(f"motion must be one of {MOTIONS}, got {motion!r}")
    return motion


def transition_matrix(config: ScenarioConfig) -> FloatArray:
    """Constant-velocity transition ``F (4, 4)`` over ``dt`` for ``[n, e, vn, ve]`` (the
    belief's ``TargetMotionModel.transition``)."""
    return TargetMotionModel.from_config(config).transition(config.dt)


def process_noise(config: ScenarioConfig) -> FloatArray:
    """The particle filter's process noise ``Q (4, 4)`` per step (``TargetMotionModel
    .process_noise``): ``position_noise^2`` m^2 per position axis and the velocity noise
    variance (m/s)^2 per velocity axis (the manoeuvre mixture's with
    ``motion_model="manoeuvre"``), diagonal."""
    return TargetMotionModel.from_config(config).process_noise(config.dt)


def prior_information(config: ScenarioConfig) -> FloatArray:
    """``J_0 (4, 4)``: the inverse covariance of the uniform prior of SPEC 3 (``TargetMotionModel
    .prior_covariance``: positions over the area, ``area^2 / 12`` m^2; velocities in ``[-v,
    v]``, ``(2 v)^2 / 12`` (m/s)^2)."""
    cov = TargetMotionModel.from_config(config).prior_covariance()
    return np.diag(1.0 / np.diag(cov))


def measurement_information(seekers: ArrayLike, targets: ArrayLike, sigma: float) -> FloatArray:
    """``sum_i H_i^T R^-1 H_i``: ``(..., 4, 4)`` per m^2 for seekers ``(..., S, 3)`` (or
    ``(..., S, 2)``) and targets ``(..., 4)`` (or ``(..., 2)``), bearing noise ``sigma`` radians
    (the sensor's ``fisher_information`` summed over the seekers)."""
    s = np.asarray(seekers, dtype=np.float64)
    t = np.asarray(targets, dtype=np.float64)
    pos = BearingSensor(sigma).fisher_information(s, t[..., None, :], summed=True)
    out = np.zeros((*pos.shape[:-2], 4, 4))
    out[..., :2, :2] = pos
    return out


# --------------------------------------------------------------------------- the recursion
def _batched(
    seeker_poses: ArrayLike, target_states: ArrayLike
) -> tuple[FloatArray, FloatArray, bool]:
    s = np.asarray(seeker_poses, dtype=np.float64)
    t = np.asarray(target_states, dtype=np.float64)
    single = t.ndim == 2
    if single:
        s, t = s[None], t[None]
    if s.ndim != 4 or t.ndim != 3 or s.shape[:2] != t.shape[:2] or s.shape[-1] < 2:
        raise ValueError(
            "pcrb expects seeker_poses (B, K, S, 3) and target_states (B, K, 4) "
            f"(or without B), got {s.shape} and {t.shape}"
        )
    if t.shape[-1] < 2:
        raise ValueError(f"target_states need [n, e, ...], got shape {t.shape}")
    return s, t, single


def _symmetric(m: NDArray[np.floating]) -> FloatArray:
    return np.asarray(0.5 * (m + np.swapaxes(m, -1, -2)), dtype=np.float64)


def _model(
    config: ScenarioConfig,
    q: ArrayLike | None,
    j0: ArrayLike | None,
    sigma: float | None,
    motion: str | None,
) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    f = transition_matrix(config)
    if q is not None:
        qm = np.asarray(q, dtype=np.float64)
    elif resolve_motion(config, motion) == "filter":
        qm = process_noise(config)
    else:
        qm = np.zeros((4, 4))
    jm = prior_information(config) if j0 is None else np.asarray(j0, dtype=np.float64)
    if qm.shape != (4, 4) or jm.shape != (4, 4):
        raise ValueError(f"q and j0 must be (4, 4), got {qm.shape} and {jm.shape}")
    sig = config.bearing_sigma if sigma is None else float(sigma)
    if not (np.isfinite(sig) and sig > 0):
        raise ValueError(f"sigma must be positive and finite, got {sig!r}")
    return f, qm, jm, sig


def _recursion(info: FloatArray, f: FloatArray, q: FloatArray, j0: FloatArray) -> FloatArray:
    """``J_k^-1 (B, K, 4, 4)`` from the measurement information ``(B, K, 4, 4)`` of each step."""
    b, k = info.shape[:2]
    out = np.empty((b, k, 4, 4))
    cov = np.broadcast_to(np.linalg.inv(j0), (b, 4, 4))
    for step in range(k):
        predicted = f @ cov @ f.T + q  # Q + F J_k^-1 F^T
        j = np.linalg.inv(predicted) + info[:, step]
        cov = _symmetric(np.linalg.inv(_symmetric(j)))
        out[:, step] = cov
    return out


def pcrb(
    seeker_poses: ArrayLike,
    target_states: ArrayLike,
    config: ScenarioConfig,
    *,
    q: ArrayLike | None = None,
    j0: ArrayLike | None = None,
    sigma: float | None = None,
    motion: str | None = None,
) -> FloatArray:
    """Bound covariances ``J_k^-1`` along each trajectory: ``(B, K, 4, 4)`` (or ``(K, 4, 4)`` for
    unbatched input; m^2, m^2/s, (m/s)^2).

    ``seeker_poses (B, K, S, 3)`` ``[n, e, h]`` and ``target_states (B, K, 4)`` ``[n, e, vn, ve]``
    are the states of steps ``1..K`` (metres, radians east of north). ``motion`` picks ``Q``
    (``"filter"``: the particle filter's process noise; ``"deterministic"``: none; None: the
    truth's, see ``resolve_motion``); ``q``
    (process noise per step, ``(4, 4)``, may be zero) overrides it. ``j0`` (prior information,
    ``(4, 4)``, invertible) and ``sigma`` (bearing noise, radians) default to the prior of
    SPEC 3 and the config's sensor.
    """
    s, t, single = _batched(seeker_poses, target_states)
    f, qm, jm, sig = _model(config, q, j0, sigma, motion)
    out = _recursion(measurement_information(s[..., :2], t[..., :2], sig), f, qm, jm)
    return out[0] if single else out


def expected_pcrb(
    seeker_poses: ArrayLike,
    target_states: ArrayLike,
    config: ScenarioConfig,
    *,
    q: ArrayLike | None = None,
    j0: ArrayLike | None = None,
    sigma: float | None = None,
    motion: str | None = None,
) -> FloatArray:
    """The unconditional (Bayesian) PCRB ``(K, 4, 4)`` of a batch of trajectories drawn from the
    model: the same recursion with the measurement information averaged over the batch (a
    Monte Carlo estimate of ``E[H^T R^-1 H]``). It bounds the batch-mean squared error matrix;
    the recursion being concave in the information, it is never above the mean of the
    per-trajectory ``pcrb``.
    Arguments as ``pcrb`` (batched)."""
    s, t, _ = _batched(seeker_poses, target_states)
    f, qm, jm, sig = _model(config, q, j0, sigma, motion)
    info = measurement_information(s[..., :2], t[..., :2], sig).mean(axis=0, keepdims=True)
    return _recursion(info, f, qm, jm)[0]


def position_bound(
    seeker_poses: ArrayLike,
    target_states: ArrayLike,
    config: ScenarioConfig,
    *,
    motion: str | None = None,
    q: ArrayLike | None = None,
    j0: ArrayLike | None = None,
) -> FloatArray:
    """``sqrt(trace)`` of the position block of the bound: ``(B, K)`` (or ``(K,)``) metres, a
    lower bound on the root mean squared position error at each step. Arguments as ``pcrb``."""
    cov = pcrb(seeker_poses, target_states, config, motion=motion, q=q, j0=j0)
    return np.sqrt(cov[..., 0, 0] + cov[..., 1, 1])


def settled_mean(per_step: ArrayLike, settle_steps: int) -> FloatArray:
    """Mean over steps ``settle_steps + 1 ..`` of ``(..., K)`` (the last step when ``K`` is not
    longer than ``settle_steps``, as the metrics do)."""
    x = np.asarray(per_step, dtype=np.float64)
    steps = x.shape[-1]
    return x[..., settle_steps:].mean(axis=-1) if steps > settle_steps else x[..., -1]


def bound_settled(
    seeker_poses: ArrayLike,
    target_states: ArrayLike,
    config: ScenarioConfig,
    *,
    motion: str | None = None,
    q: ArrayLike | None = None,
    j0: ArrayLike | None = None,
) -> FloatArray | float:
    """The position bound averaged over steps ``settle_steps + 1 .. K`` (26-100 by default):
    ``(B,)`` metres, or a float for unbatched input. Arguments as ``pcrb``."""
    per_step = position_bound(seeker_poses, target_states, config, motion=motion, q=q, j0=j0)
    out = settled_mean(per_step, config.settle_steps)
    return float(out) if out.ndim == 0 else out


def _episode(seekers: ArrayLike, targets: ArrayLike) -> tuple[FloatArray, FloatArray]:
    s = np.asarray(seekers, dtype=np.float64)
    t = np.asarray(targets, dtype=np.float64)
    if s.ndim != 3 or t.ndim != 3 or s.shape[0] != t.shape[0] or s.shape[0] < 1:
        raise ValueError(
            f"an episode is seekers (K, S, 3) and targets (K, T, 4) of steps 1..K, "
            f"got {s.shape} and {t.shape}"
        )
    # one batch row per target, every row seen by all the seekers
    return np.broadcast_to(s[None], (t.shape[1], *s.shape)), np.moveaxis(t, 1, 0)


def episode_position_bound(
    seekers: ArrayLike, targets: ArrayLike, config: ScenarioConfig, *, motion: str | None = None
) -> FloatArray:
    """Per-step position bound ``(K,)`` metres of one recorded episode, averaged over targets:
    seekers ``(K, S, 3)`` and true targets ``(K, T, 4)`` of steps ``1..K`` (without the initial
    state of step 0)."""
    s, t = _episode(seekers, targets)
    return position_bound(s, t, config, motion=motion).mean(axis=0)


def episode_bound_settled(
    seekers: ArrayLike, targets: ArrayLike, config: ScenarioConfig, *, motion: str | None = None
) -> float:
    """The settled bound of one recorded episode, metres: seekers ``(K, S, 3)`` and true targets
    ``(K, T, 4)`` of steps ``1..K`` (without the initial state of step 0); the per-target
    settled bounds averaged over targets, as ``tracking_error_settled`` averages the error."""
    return float(
        settled_mean(
            episode_position_bound(seekers, targets, config, motion=motion), config.settle_steps
        )
    )


def episode_bound_validity(
    seekers: ArrayLike,
    targets: ArrayLike,
    config: ScenarioConfig,
    *,
    motion: str | None = None,
    sigmas: float = 3.0,
) -> float:
    """Fraction of the settled steps (and targets) at which the bound is local: ``sigmas``
    times the position bound (metres) is under the true target's distance to the nearest wall.

    The filter knows that the target lies inside the area; the Gaussian prior of the bound does
    not. Where the bound is that wide, the walls cut the filter's error and the figure is no
    bound (a seeker hovering at the centre, or wandering at random, tracks a patrol target 10 m
    from a wall better than its ``"bound"``); where it is local, they cannot."""
    s, t = _episode(seekers, targets)
    per_step = position_bound(s, t, config, motion=motion)  # (T, K)
    pos = t[..., :2]
    wall = np.minimum(pos, config.area_size - pos).min(axis=-1)  # (T, K)
    return float(
        settled_mean((sigmas * per_step < wall).astype(np.float64), config.settle_steps).mean()
    )


# --------------------------------------------------------------------------- closed form
def triangulation_covariance(
    seekers: ArrayLike, target: ArrayLike, sigma: float, readings: int = 1
) -> FloatArray:
    """Closed-form triangulation covariance ``(2, 2)`` m^2 of a fixed point ``target [n, e]``
    from ``readings`` bearings per seeker of static seekers ``(S, 2+)`` (noise ``sigma`` rad).

    Each reading constrains the point across its line of sight: information ``u u^T /
    (sigma r)^2`` with ``r`` the range and ``u`` the unit vector normal to the line of sight;
    the covariance is the inverse of their sum. For two seekers at right angles it is
    ``sigma^2 (r_1^2 u_1 u_1^T + r_2^2 u_2 u_2^T) / readings``."""
    s = np.asarray(seekers, dtype=np.float64)[:, :2]
    p = np.asarray(target, dtype=np.float64)[:2]
    info = readings * BearingSensor(sigma).fisher_information(s, p[None], summed=True)
    return np.asarray(np.linalg.inv(info), dtype=np.float64)
