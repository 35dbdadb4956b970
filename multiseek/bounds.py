"""The posterior Cramér-Rao bound (PCRB) of the target state: along a flown seeker path (a
geometry figure), and the Bayesian bound that holds by construction (``bound_check``).

Three uses, kept apart:

- ``pcrb``, ``position_bound``, ``episode_bound_settled`` (``multiseek compare``'s
  ``path_information``): the recursion along one episode's true target path with a Gaussian
  stand-in for the uniform prior. **Not a lower bound**: a conditional bound holds only for
  unbiased estimators, the filter knows the walls and velocity box the Gaussian prior ignores
  (hover 0.36, random 0.44 of it were measured), and the metrics' mean error norm is not a root
  mean square. It describes the information a path's geometry gives.
- ``regular_prior_information``, ``bayesian_covariance``, ``bound_check``, ``oracle_errors``
  (``multiseek bound-check``): the ``regular_prior`` scenario, whose target is drawn from a
  regular prior and obeys the linear model, so that Van Trees' inequality holds for every
  estimator; the readings' information averaged over closed-loop episodes (one recursion), set
  against the per-step RMS error. See the section "a bound that holds" below.
- ``held_geometry_limit`` (``benchmarks/team_limit.py``, docs/team.md): the steady state of
  the belief's motion model while a team holds one geometry around the target, the error a
  filter with that model keeps even when nothing is left to search for.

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

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, TypedDict, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multiseek.arrays import FloatArray, Floats
from multiseek.config import ScenarioConfig
from multiseek.world.motion import TargetMotionModel
from multiseek.world.sensors import BearingSensor

if TYPE_CHECKING:
    from typing_extensions import Unpack

#: the motion models of the bound: the filter's noisy constant velocity, or no process noise
MOTIONS = ("filter", "deterministic")


# --------------------------------------------------------------------------- model matrices
def resolve_motion(config: ScenarioConfig, motion: str | None = None) -> str:
    """The bound's motion model: ``motion`` if given, else the truth's: ``"deterministic"`` for
    the scripted ``patrol`` and ``stationary`` targets (constant velocity, no noise),
    ``"filter"`` for the others (turning, bouncing, fleeing or learned targets, for which the
    filter's noise is the allowance for manoeuvres and the figure an approximation)."""
    if motion is None:
        scripted_cv = all(m in ("patrol", "stationary") for m in config.episode_motions())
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


def _symmetric(m: Floats) -> FloatArray:
    return np.asarray(0.5 * (m + np.swapaxes(m, -1, -2)), dtype=np.float64)


class Model(TypedDict, total=False):
    """The bound's model, the keyword options of ``pcrb`` and the bounds built on it (each
    optional). ``motion`` picks ``Q`` (``"filter"``: the particle filter's process noise;
    ``"deterministic"``: none; None: the truth's, see ``resolve_motion``); ``q`` (process noise
    per step, ``(4, 4)``, may be zero) overrides it. ``j0`` (prior information, ``(4, 4)``,
    invertible) and ``sigma`` (bearing noise, radians) default to the prior of SPEC 3 and the
    config's sensor."""

    q: ArrayLike | None
    j0: ArrayLike | None
    sigma: float | None
    motion: str | None


def _model(
    config: ScenarioConfig,
    q: ArrayLike | None = None,
    j0: ArrayLike | None = None,
    sigma: float | None = None,
    motion: str | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    """``F``, ``Q``, ``J_0`` and ``sigma`` of the options of a ``Model``."""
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


def _bound(
    seeker_poses: ArrayLike,
    target_states: ArrayLike,
    config: ScenarioConfig,
    opts: Model,
    *,
    expected: bool,
) -> FloatArray:
    """The recursion along each trajectory (``pcrb``), or with ``expected`` once on the
    measurement information averaged over the batch (``expected_pcrb``)."""
    s, t, single = _batched(seeker_poses, target_states)
    f, qm, jm, sig = _model(config, **opts)
    info = measurement_information(s[..., :2], t[..., :2], sig)
    if expected:
        return cast("FloatArray", _recursion(info.mean(axis=0, keepdims=True), f, qm, jm)[0])
    out = _recursion(info, f, qm, jm)
    return out[0] if single else out


def pcrb(
    seeker_poses: ArrayLike, target_states: ArrayLike, config: ScenarioConfig, **opts: Unpack[Model]
) -> FloatArray:
    """Bound covariances ``J_k^-1`` along each trajectory: ``(B, K, 4, 4)`` (or ``(K, 4, 4)`` for
    unbatched input; m^2, m^2/s, (m/s)^2).

    ``seeker_poses (B, K, S, 3)`` ``[n, e, h]`` and ``target_states (B, K, 4)`` ``[n, e, vn, ve]``
    are the states of steps ``1..K`` (metres, radians east of north); ``opts`` the bound's
    ``Model`` (``motion``, ``q``, ``j0``, ``sigma``; by default the truth's motion, the prior of
    SPEC 3 and the config's sensor).
    """
    return _bound(seeker_poses, target_states, config, opts, expected=False)


def expected_pcrb(
    seeker_poses: ArrayLike, target_states: ArrayLike, config: ScenarioConfig, **opts: Unpack[Model]
) -> FloatArray:
    """The unconditional (Bayesian) PCRB ``(K, 4, 4)`` of a batch of trajectories drawn from the
    model: the same recursion with the measurement information averaged over the batch (a
    Monte Carlo estimate of ``E[H^T R^-1 H]``). It bounds the batch-mean squared error matrix;
    the recursion being concave in the information, it is never above the mean of the
    per-trajectory ``pcrb``.
    Arguments as ``pcrb`` (batched)."""
    return _bound(seeker_poses, target_states, config, opts, expected=True)


def position_bound(
    seeker_poses: ArrayLike, target_states: ArrayLike, config: ScenarioConfig, **opts: Unpack[Model]
) -> FloatArray:
    """``sqrt(trace)`` of the position block of the bound: ``(B, K)`` (or ``(K,)``) metres, a
    lower bound on the root mean squared position error at each step. Arguments as ``pcrb``."""
    return position_rms(pcrb(seeker_poses, target_states, config, **opts))


def settled_mean(per_step: ArrayLike, settle_steps: int) -> FloatArray:
    """Mean over steps ``settle_steps + 1 ..`` of ``(..., K)`` (the last step when ``K`` is not
    longer than ``settle_steps``, as the metrics do)."""
    x = np.asarray(per_step, dtype=np.float64)
    steps = x.shape[-1]
    return x[..., settle_steps:].mean(axis=-1) if steps > settle_steps else x[..., -1]


def bound_settled(
    seeker_poses: ArrayLike, target_states: ArrayLike, config: ScenarioConfig, **opts: Unpack[Model]
) -> FloatArray | float:
    """The position bound averaged over steps ``settle_steps + 1 .. K`` (26-100 by default):
    ``(B,)`` metres, or a float for unbatched input. Arguments as ``pcrb``."""
    per_step = position_bound(seeker_poses, target_states, config, **opts)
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
    return cast("FloatArray", position_bound(s, t, config, motion=motion).mean(axis=0))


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


# --------------------------------------------------------------------------- a bound that holds
# The scenario of ``target_motion="regular_prior"`` (``multiseek.world.dynamics``): the target
# is drawn from a regular prior and obeys the linear model ``x' = F x + w``, ``w ~ N(0, Q)``
# with the filter's ``Q`` (``process_noise``), so that Van Trees' inequality holds for every
# estimator of the position from the readings, whatever the seekers' (closed-loop) path:
#
#     E[(x_hat_k - x_k)(x_hat_k - x_k)^T] >= J_k^-1,
#     J_{k+1} = (Q + F J_k^-1 F^T)^-1 + E[sum_i H_i^T R^-1 H_i],   J_0 = the prior's information,
#
# the expectation over the joint distribution of target and seeker paths (the seekers move on
# the readings only, so their positions add no term), estimated by the mean over closed-loop
# episodes. The Gaussian bearing information bounds that of the wrapped reading (a function of
# it), so the wrap only loosens the bound. A target that reaches a wall is reflected by the env
# and leaves the model: ``wall_contacts`` counts those episodes (the bound-check scenario keeps
# them near zero: positions start in the inner box, the velocities are small).


def beta_prior_information(shape: float, width: float) -> float:
    """Fisher information ``E[(d log p / dx)^2]`` (per unit^2) of ``Beta(a, a)`` scaled to an
    interval of ``width``: ``4 (a - 1)(2a - 1) / ((a - 2) width^2)``, finite for ``a > 2``.

    From ``d log p / du = (a - 1)(1 / u - 1 / (1 - u))`` on ``[0, 1]`` and the Beta moments
    ``E[u^-2] = (2a - 1)(2a - 2) / ((a - 1)(a - 2))``, ``E[1 / (u (1 - u))] = (2a - 1)(2a - 2) /
    (a - 1)^2``. The density vanishes at both ends (``a > 1``), as Van Trees' inequality needs."""
    if not (math.isfinite(shape) and shape > 2):
        raise ValueError(f"shape must be a finite number above 2, got {shape!r}")
    if not (math.isfinite(width) and width > 0):
        raise ValueError(f"width must be positive and finite, got {width!r}")
    return 4.0 * (shape - 1) * (2 * shape - 1) / ((shape - 2) * width**2)


def regular_prior_information(config: ScenarioConfig) -> FloatArray:
    """``J_0 (4, 4)`` of the ``regular_prior`` target: ``Beta(a, a)`` per axis, independent, on
    the inner box ``[patrol_margin, area - patrol_margin]`` (metres) for the positions and on
    ``[-prior_velocity, prior_velocity]`` (m/s) for the velocities; ``a =
    regular_prior_shape``. Per m^2 and per (m/s)^2, diagonal."""
    a = config.regular_prior_shape
    box = config.area_size - 2 * config.patrol_margin
    pos = beta_prior_information(a, box)
    vel = beta_prior_information(a, 2 * config.prior_velocity)
    return np.diag([pos, pos, vel, vel])


def _check_regular(config: ScenarioConfig) -> None:
    if config.episode_motions() != ("regular_prior",) or config.learned_target:
        raise ValueError(
            "the Bayesian bound holds for target_motion='regular_prior' (a scripted target), "
            f"got target_motion={config.target_motion!r}, target_motions="
            f"{config.target_motions!r}, learned_target={config.learned_target}"
        )
    if config.sensor != "bearing":
        raise ValueError(f"the bound needs sensor='bearing', got {config.sensor!r}")
    if config.position_noise <= 0 or config.velocity_noise <= 0:
        raise ValueError(
            "the bound needs a regular process noise: position_noise and velocity_noise must be "
            f"positive, got {config.position_noise!r} and {config.velocity_noise!r}"
        )


def episode_information(
    seekers: ArrayLike, targets: ArrayLike, config: ScenarioConfig
) -> FloatArray:
    """The readings' information ``sum_i H_i^T R^-1 H_i`` ``(E, K, 4, 4)`` per m^2 of ``E``
    episodes: seekers ``(E, K, S, 3)`` and true targets ``(E, K, 2+)`` of steps ``1..K``."""
    s, t, _ = _batched(seekers, targets)
    return measurement_information(s[..., :2], t[..., :2], config.bearing_sigma)


def bayesian_covariance(
    information: ArrayLike, config: ScenarioConfig, weights: ArrayLike | None = None
) -> FloatArray:
    """Bayesian bound ``J_k^-1`` ``(K, 4, 4)`` (or ``(R, K, 4, 4)`` for ``weights (R, E)``) of the
    ``regular_prior`` scenario: one recursion on the episodes' information ``(E, K, 4, 4)``
    averaged over episodes (with ``weights``, rows summing to 1: a weighted mean per row, e.g.
    bootstrap resamples), ``Q = process_noise``, ``J_0 = regular_prior_information``."""
    _check_regular(config)
    info = np.asarray(information, dtype=np.float64)
    if info.ndim != 4 or info.shape[-2:] != (4, 4):
        raise ValueError(f"information must be (E, K, 4, 4), got {info.shape}")
    if weights is None:
        mean = info.mean(axis=0, keepdims=True)
    else:
        w = np.asarray(weights, dtype=np.float64)
        if w.ndim != 2 or w.shape[1] != info.shape[0]:
            raise ValueError(f"weights must be (R, {info.shape[0]}), got {w.shape}")
        mean = np.einsum("re,ekij->rkij", w, info)
    out = _recursion(
        mean, transition_matrix(config), process_noise(config), regular_prior_information(config)
    )
    return out[0] if weights is None else out


def position_rms(cov: ArrayLike) -> FloatArray:
    """``sqrt(trace)`` of the position block of covariances ``(..., 4, 4)``: metres."""
    c = np.asarray(cov, dtype=np.float64)
    return np.asarray(np.sqrt(c[..., 0, 0] + c[..., 1, 1]))


def wall_contacts(targets: ArrayLike, config: ScenarioConfig) -> NDArray[np.bool_]:
    """``(E,)``: episodes whose target left the linear model, reflected at a wall by the env
    (a flown step ``p_{k+1} - p_k`` that differs from the recorded velocity ``v_{k+1} dt`` by
    more than 1e-6 m): true targets ``(E, K + 1, 4)`` of steps ``0..K``."""
    t = np.asarray(targets, dtype=np.float64)
    if t.ndim != 3 or t.shape[-1] != 4:
        raise ValueError(f"targets must be (E, K + 1, 4), got {t.shape}")
    flown = np.diff(t[..., :2], axis=1)
    return np.asarray((np.abs(flown - t[:, 1:, 2:] * config.dt) > 1e-6).any(axis=(1, 2)))


@dataclass(frozen=True)
class BoundCheck:
    """One controller's errors against the Bayesian bound (metres): ``rms_error`` and
    ``bound_rms`` are the means over the settled steps ``settle_steps + 1 .. K`` of the
    per-step RMS position error over episodes and of ``sqrt(trace J_k^-1)``; ``efficiency =
    rms_error / bound_rms`` (at least 1 up to sampling error) and its 95 % bootstrap interval;
    ``per_step_rms`` and ``per_step_bound`` ``(K,)``."""

    rms_error: float
    bound_rms: float
    efficiency: float
    efficiency_ci95: tuple[float, float]
    per_step_rms: FloatArray
    per_step_bound: FloatArray


def bound_check(
    errors: ArrayLike,
    information: ArrayLike,
    config: ScenarioConfig,
    *,
    resamples: int = 1000,
    seed: int = 0,
) -> BoundCheck:
    """Per-step position errors ``(E, K)`` (metres, norm of true minus estimated position) of
    ``E`` episodes against the Bayesian bound of their readings' information ``(E, K, 4,
    4)`` (``episode_information``). The interval resamples the episodes ``resamples`` times
    (a generator seeded with ``seed``): each resample recomputes the per-step RMS, the bound
    from its averaged information, and the ratio of their settled means; the 2.5 and 97.5 %
    percentiles."""
    err = np.asarray(errors, dtype=np.float64)
    info = np.asarray(information, dtype=np.float64)
    if err.ndim != 2 or info.shape[:2] != err.shape:
        raise ValueError(
            f"errors (E, K) and information (E, K, 4, 4) differ: {err.shape}, {info.shape}"
        )
    if isinstance(resamples, bool) or not isinstance(resamples, int) or resamples < 1:
        raise ValueError(f"resamples must be a positive integer, got {resamples!r}")
    episodes = err.shape[0]
    squared = err**2
    per_step_rms = np.sqrt(squared.mean(axis=0))
    per_step_bound = position_rms(bayesian_covariance(info, config))
    rms = float(settled_mean(per_step_rms, config.settle_steps))
    bound = float(settled_mean(per_step_bound, config.settle_steps))
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, episodes, size=(resamples, episodes))
    weights = np.zeros((resamples, episodes))
    np.add.at(weights, (np.arange(resamples)[:, None], picks), 1.0 / episodes)
    boot_rms = settled_mean(np.sqrt(weights @ squared), config.settle_steps)
    boot_bound = settled_mean(
        position_rms(bayesian_covariance(info, config, weights)), config.settle_steps
    )
    ratio = boot_rms / boot_bound
    low, high = np.percentile(ratio, [2.5, 97.5])
    return BoundCheck(
        rms, bound, rms / bound, (float(low), float(high)), per_step_rms, per_step_bound
    )


def oracle_errors(
    seekers: ArrayLike,
    readings: ArrayLike,
    truth: ArrayLike,
    config: ScenarioConfig,
    *,
    particles: int = 20_000,
    seed: int = 0,
) -> FloatArray:
    """Per-step position errors ``(E, K)`` (metres) of a reference particle filter that knows
    the ``regular_prior`` scenario exactly: its prior (``Beta(a, a)`` on the inner box and the
    velocity box), its linear motion (no clipping, no walls) and its Gaussian bearing noise,
    run on the recorded readings ``(E, K, S)`` (relative bearings, radians) of seekers ``(E, K,
    S, 3)`` against true targets ``(E, K, 2+)`` of steps ``1..K``. All episodes at once,
    float64, ``particles`` per episode, systematic resampling when the effective sample size
    falls under half; the estimate is the weighted mean. 'The best a filter could do on these
    readings', up to its Monte Carlo error."""
    _check_regular(config)
    s = np.asarray(seekers, dtype=np.float64)
    z = np.asarray(readings, dtype=np.float64)
    t = np.asarray(truth, dtype=np.float64)
    if s.ndim != 4 or z.shape != s.shape[:3] or t.shape[:2] != s.shape[:2]:
        raise ValueError(
            f"oracle_errors needs seekers (E, K, S, 3), readings (E, K, S), truth (E, K, 2+), "
            f"got {s.shape}, {z.shape}, {t.shape}"
        )
    if isinstance(particles, bool) or not isinstance(particles, int) or particles < 1:
        raise ValueError(f"particles must be a positive integer, got {particles!r}")
    episodes, steps = s.shape[:2]
    rng = np.random.default_rng(seed)
    a = config.regular_prior_shape
    low, high = config.patrol_margin, config.area_size - config.patrol_margin
    x = np.empty((episodes, particles, 4))
    x[..., :2] = low + (high - low) * rng.beta(a, a, size=(episodes, particles, 2))
    x[..., 2:] = config.prior_velocity * (2 * rng.beta(a, a, size=(episodes, particles, 2)) - 1)
    log_w = np.zeros((episodes, particles))
    qp, qv, sigma = config.position_noise, config.velocity_noise, config.bearing_sigma
    sensor = BearingSensor(sigma)
    errors = np.empty((episodes, steps))
    rows = np.arange(episodes)[:, None]
    for k in range(steps):
        noise = rng.standard_normal((episodes, particles, 4))
        x[..., :2] += x[..., 2:] * config.dt + qp * noise[..., :2]
        x[..., 2:] += qv * noise[..., 2:]
        seeker = s[:, k, None, :, :]  # (E, 1, S, 3)
        predicted = sensor.relative_bearing(seeker, x[:, :, None, :])  # (E, N, S)
        residual = sensor.residual(z[:, k, None, :], predicted)
        log_w += -0.5 * (residual**2).sum(axis=-1) / sigma**2
        log_w -= log_w.max(axis=1, keepdims=True)
        w = np.exp(log_w)
        w /= w.sum(axis=1, keepdims=True)
        estimate = np.einsum("en,enj->ej", w, x[..., :2])
        errors[:, k] = np.hypot(*(t[:, k, :2] - estimate).T)
        ess = 1.0 / (w**2).sum(axis=1)
        low_ess = ess < 0.5 * particles
        if low_ess.any():
            cdf = np.cumsum(w, axis=1)
            cdf[:, -1] = 1.0
            u = (rng.uniform(size=(episodes, 1)) + np.arange(particles)) / particles
            picks = np.array([np.searchsorted(cdf[e], u[e]) for e in range(episodes)])
            x = np.where(low_ess[:, None, None], x[rows, picks], x)
            log_w = np.where(low_ess[:, None], 0.0, log_w)
    return errors


# --------------------------------------------------------------- a geometry held for ever
@dataclass(frozen=True)
class HeldGeometryLimit:
    """The steady state of a linear filter with the belief's motion model while ``S`` seekers
    hold one geometry around the target (``held_geometry_limit``). Covariances ``(4, 4)`` of
    ``[n, e, vn, ve]`` (m^2, m^2/s, (m/s)^2); errors in metres."""

    #: the filter's own posterior covariance: its error if the target obeyed its model
    model_covariance: FloatArray
    #: the filter's actual error covariance on a target that flies at constant velocity
    #: with no process noise (the patrol between its turns, the constant-velocity target)
    error_covariance: FloatArray
    #: ``E |position error|`` under ``model_covariance`` (the metrics' mean norm)
    model_mean_error: float
    #: ``E |position error|`` under ``error_covariance``
    mean_error: float


def ring_bearings(n_seekers: int) -> FloatArray:
    """Bearings (radians east of north, from the seekers to the target) of ``S >= 2`` seekers
    spread over half a turn, ``i pi / S``: their lines of sight split the half turn evenly,
    which makes the readings' information isotropic (90 degrees apart for two, 60 for three)."""
    if isinstance(n_seekers, bool) or not isinstance(n_seekers, int) or n_seekers < 2:
        raise ValueError(
            f"n_seekers must be an integer >= 2 (one seeker held still never sees the range),"
            f" got {n_seekers!r}"
        )
    return np.arange(n_seekers, dtype=np.float64) * (math.pi / n_seekers)


def bearing_offsets(bearings: ArrayLike, distance: ArrayLike) -> FloatArray:
    """Seeker places ``(..., S, 2)`` ``[n, e]`` (metres, relative to the target) that see the
    target at ``bearings (..., S)`` (radians east of north) from ``distance`` metres (a
    positive number, or one per seeker, broadcast)."""
    d = np.asarray(distance, dtype=np.float64)
    if not (np.all(np.isfinite(d)) and np.all(d > 0)):
        raise ValueError(f"distance must be a positive number of metres, got {distance!r}")
    angles = np.asarray(bearings, dtype=np.float64)
    return cast("FloatArray", -d[..., None] * np.stack([np.cos(angles), np.sin(angles)], axis=-1))


def ring_offsets(n_seekers: int, distance: float, turn: ArrayLike = 0.0) -> FloatArray:
    """``bearing_offsets`` of the even spread: seeker places ``(..., S, 2)`` ``distance`` from
    the target, seeing it at ``turn + ring_bearings(S)`` (``turn`` radians, a float or an
    array ``(...)``)."""
    angles = np.asarray(turn, dtype=np.float64)[..., None] + ring_bearings(n_seekers)
    return bearing_offsets(angles, distance)


def mean_norm(covariance: ArrayLike) -> float:
    """``E |x|`` (metres) of ``x ~ N(0, C)`` for a 2-D covariance ``C (2, 2)`` (m^2): the
    angular integral ``(2 pi sqrt(det C))^-1 int sqrt(pi / 2) q(t)^-3/2 dt``, ``q(t) = u^T
    C^-1 u``, by the trapezoidal rule (exact to rounding for a periodic integrand);
    ``sigma sqrt(pi / 2)`` for ``C = sigma^2 I``."""
    c = np.asarray(covariance, dtype=np.float64)
    if c.shape != (2, 2) or not np.all(np.isfinite(c)):
        raise ValueError(f"covariance must be a finite (2, 2) array, got {c!r}")
    det = float(np.linalg.det(c))
    if not det > 0:
        raise ValueError(f"covariance must be positive definite, got {c.tolist()}")
    theta = np.linspace(0.0, 2 * math.pi, 720, endpoint=False)
    u = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    q = np.einsum("ki,ij,kj->k", u, np.linalg.inv(c), u)
    return float(math.sqrt(math.pi / 2) * np.mean(q**-1.5) / math.sqrt(det))


def _fixed_point(
    step: Callable[[FloatArray], FloatArray], start: FloatArray, max_steps: int, what: str
) -> FloatArray:
    """``step`` iterated (and symmetrised) from ``start`` until no entry moves by more than
    ``1e-12`` of the largest, or a ValueError naming ``what`` after ``max_steps``."""
    current = start
    for _ in range(max_steps):
        new = _symmetric(step(current))
        if np.max(np.abs(new - current)) <= 1e-12 * np.max(np.abs(new)):
            return new
        current = new
    raise ValueError(f"{what} did not settle in {max_steps} steps")


def held_geometry_limit(
    config: ScenarioConfig, offsets: ArrayLike, *, max_steps: int = 100_000
) -> HeldGeometryLimit:
    """What a filter with the belief's motion model (``TargetMotionModel``: ``F`` and ``Q`` per
    step ``dt``) reaches in the steady state while seekers hold the places ``offsets (S, 2)``
    ``[n, e]`` (metres, relative to the target; ``ring_offsets`` for the even spread), one
    reading each per step (the config's bearing noise): the Kalman filter of the model
    linearised at that geometry, iterated to its fixed point.

    ``model_covariance`` is its Riccati fixed point, the covariance the filter believes. The
    same gain on a target with no process noise leaves the error covariance of the fixed point
    of ``P = A P A^T + K R K^T``, ``A = (I - K H) F``: the filter still forgets ``Q`` a step, so
    its error stays above zero even though the target is perfectly predictable. Neither is a
    bound on another filter; both are what this model allows at this geometry, with no
    particles, no linearisation error and no search (the geometry held exactly). A geometry
    that never sees along some direction (one seeker, or all on one line of sight) does not
    settle: a ValueError."""
    places = np.asarray(offsets, dtype=np.float64)
    if places.ndim != 2 or places.shape[1] != 2 or len(places) < 1:
        raise ValueError(f"offsets must be (S, 2) [n, e] metres, got shape {places.shape}")
    ranges = np.hypot(places[:, 0], places[:, 1])
    if not (np.all(np.isfinite(ranges)) and np.all(ranges > 0)):
        raise ValueError(f"offsets must be finite and away from the target, got {places.tolist()}")
    n_seekers = len(places)
    model = TargetMotionModel.from_config(config)
    f, q = model.transition(config.dt), model.process_noise(config.dt)
    sensor = BearingSensor(config.bearing_sigma)
    seekers = np.zeros((n_seekers, 3))
    seekers[:, :2] = places
    h = np.zeros((n_seekers, 4))
    h[:, :2] = sensor.jacobian(seekers, np.zeros(2))
    r = np.eye(n_seekers) * sensor.sigma**2

    def predicted(cov: FloatArray) -> FloatArray:
        return f @ cov @ f.T + q

    def gain_of(prediction: FloatArray) -> FloatArray:  # the Kalman gain of a predicted cov
        return prediction @ h.T @ np.linalg.inv(h @ prediction @ h.T + r)

    def posterior(cov: FloatArray) -> FloatArray:
        prediction = predicted(cov)
        return (np.eye(4) - gain_of(prediction) @ h) @ prediction

    prior = np.diag(np.diag(model.prior_covariance()))
    cov = _fixed_point(posterior, prior, max_steps, "the filter's covariance")
    gain = gain_of(predicted(cov))
    a = (np.eye(4) - gain @ h) @ f
    noise = gain @ r @ gain.T
    error = _fixed_point(lambda p: a @ p @ a.T + noise, noise, max_steps, "the error covariance")
    return HeldGeometryLimit(cov, error, mean_norm(cov[:2, :2]), mean_norm(error[:2, :2]))
