"""The optimised-path geometry figure: the seeker path that minimises the settled conditional
Cramér-Rao figure along a *known* target path.

Not a floor and not a lower bound on any seeker's error: the optimiser knows the true target
trajectory in advance, the result is a local optimum, and the conditional figure it minimises
is no bound on the patrol (see ``multiseek.bounds``: it ignores the walls and velocity box the
filter knows). ``multiseek compare`` shows it as the row "optimised-path geometry (knows the
true path)" beside the controllers' ``path_information``, the same figure along their flown
paths. The module keeps its historical name (``patrol_floor``, ``cached_patrol_floor``).

An offline trajectory optimisation (CasADi ``Opti`` + Ipopt, ``expand=True``) over the whole
episode with the true target trajectory known in advance. Decision variables: the seekers'
positions ``[n, e]`` (metres) at steps ``1..K``, each seeker starting at ``seeker_start`` (the
centre by default). Constraints at every step: the speed limit ``|p_k - p_{k-1}| <=
seeker_speed * dt``, the stand-off ``|p_k - target_k| >= safe_distance`` (the collision metric's
distance, checked on the states of each step as the metric checks them) and the area bounds.
Objective: the settled bound itself, the mean over steps ``settle_steps + 1 .. K`` of
``sqrt(trace)`` of the position block of the PCRB (``multiseek.bounds``), under its motion
model (``motion``; by default the truth's, ``"deterministic"`` for the patrol: the filter's
noisy model is no lower bound on a noise-free target, see ``multiseek.bounds``).

The recursion inside the optimiser is the covariance (Riccati) form of the same information
recursion: predict ``P = F P F^T + Q``, then one scalar update per seeker ``P -= P h^T h P /
(h P h^T + sigma^2)``; it equals ``J_{k+1}^-1`` of the information form exactly, without a
symbolic 4 x 4 inverse. Nothing is simplified: full horizon, full 4-state model. The value
reported is recomputed from the optimised path with the numpy recursion of ``multiseek.bounds``.

Ipopt runs with a limited-memory (L-BFGS) Hessian: the exact Hessian of the 100-step
recursion is dense in every position, about 30 s per solve against 1-2 s, and it found worse
optima. The problem is non-convex; each start is a pursuit of an orbit around the target
trajectory (radius ``1.2 d`` to ``3 d``, both senses; ``DEFAULT_STARTS``), and the best local
optimum is kept. The value is
therefore that of the best path found, a local optimum of the figure: an upper estimate of its
true minimum over stand-off-keeping paths, for a planner that knows the target's path.

For the patrol scenario the eight initial conditions (four corners, two edges each) are the
images of one another under the symmetries of the square, which fix the centre start, the
isotropic prior and the diagonal process noise: the floor is the same for all eight.
``patrol_floor`` optimises one and checks the value on all eight by mapping the path.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from multiseek.arrays import FloatArray
from multiseek.bounds import (
    bound_settled,
    position_bound,
    prior_information,
    process_noise,
    resolve_motion,
    transition_matrix,
)
from multiseek.config import ScenarioConfig
from multiseek.world.dynamics import heading_of, move_targets
from multiseek.world.sensors import bearing_jacobian_terms, bearing_of

#: the default starts: (orbit radius as a multiple of safe_distance, sense: +1 toward increasing
#: atan2(e, n), i.e. clockwise on a map with north up, -1 the other way)
DEFAULT_STARTS: tuple[tuple[float, int], ...] = tuple(
    (radius, sense) for radius in (1.2, 1.5, 2.0, 3.0) for sense in (1, -1)
)


@dataclass(frozen=True)
class FloorResult:
    """An optimised seeker path and its settled bound (metres)."""

    value: float  # settled bound of the optimised path (numpy recursion), metres
    seekers: FloatArray  # (K, S, 3) poses [n, e, h] at steps 1..K, heading east of north
    start: FloatArray  # (S, 2) positions at step 0
    position_bound: FloatArray  # (K,) sqrt(trace) of the position bound per step, metres
    start_values: tuple[float, ...]  # settled bound reached from each start (nan: failed)
    seconds: float  # wall time of all the solves
    max_speed: float  # largest step length / dt of the path, m/s
    min_distance: float  # smallest seeker-target distance over steps 1..K, metres
    status: str = ""  # Ipopt's return status of the best start
    initial_values: tuple[float, ...] = field(default=())  # settled bound of each initial guess


def _headings(path: FloatArray, start: FloatArray) -> FloatArray:
    """Headings ``(K, S)`` east of north: the direction of travel, kept while holding."""
    steps = np.diff(np.concatenate([start[None], path], axis=0), axis=0)  # (K, S, 2)
    heading = np.zeros(path.shape[:2])
    previous = np.zeros(path.shape[1])
    for k in range(path.shape[0]):
        moving = np.linalg.norm(steps[k], axis=-1) > 1e-9
        current = heading_of(steps[k])
        previous = np.where(moving, current, previous)
        heading[k] = previous
    return heading


def poses_from_path(path: ArrayLike, start: ArrayLike) -> FloatArray:
    """Seeker poses ``(K, S, 3)`` from positions ``(K, S, 2)`` after ``start (S, 2)``."""
    p = np.asarray(path, dtype=np.float64)
    s = np.asarray(start, dtype=np.float64)
    return np.concatenate([p, _headings(p, s)[..., None]], axis=-1)


def orbit_guess(
    config: ScenarioConfig,
    target_trajectory: ArrayLike,
    start: ArrayLike,
    radius: float,
    sense: int,
    phase: float = 0.0,
) -> FloatArray:
    """An initial path ``(K, 2)`` within the speed limit: pursue, at full speed, a point that
    orbits the target at ``radius`` metres (its angular rate within the seeker's speed margin
    over the target's). Where the orbit leaves the area the point is mirrored back in about the
    target (the orbit becomes a weave on the inner side). ``sense`` +1 turns the point toward
    increasing ``atan2(e, n)``."""
    traj = np.asarray(target_trajectory, dtype=np.float64)
    pos = np.asarray(start, dtype=np.float64)[:2].copy()
    area = config.area_size
    v = config.seeker_speed * config.dt
    rate = sense * max(0.8 * (config.seeker_speed - config.target_speed), 0.5) / radius
    offset = pos - traj[0, :2]
    angle0 = bearing_of(float(offset[0]), float(offset[1])) + phase
    out = np.empty((traj.shape[0], 2))
    for k in range(traj.shape[0]):
        angle = angle0 + rate * config.dt * k
        direction = np.array([math.cos(angle), math.sin(angle)])
        aim = traj[k, :2] + radius * direction
        outside = (aim < 0.0) | (aim > area)
        aim = np.clip(traj[k, :2] + radius * np.where(outside, -direction, direction), 0.0, area)
        step = aim - pos
        norm = float(np.linalg.norm(step))
        if norm > v:
            step *= v / norm
        pos = pos + step
        out[k] = pos
    return out


def _settled_objective(
    config: ScenarioConfig, positions: list[ca.MX], targets: FloatArray, motion: str
) -> ca.MX:
    """The settled bound as a CasADi expression of the seekers' positions (covariance form)."""
    f = ca.DM(transition_matrix(config))
    q = ca.DM(process_noise(config) if motion == "filter" else np.zeros((4, 4)))
    cov: ca.MX | ca.DM = ca.DM(np.linalg.inv(prior_information(config)))
    r = config.bearing_sigma**2
    k_steps = targets.shape[0]
    first = config.settle_steps if k_steps > config.settle_steps else k_steps - 1
    terms: list[ca.MX] = []
    for k in range(k_steps):
        cov = f @ cov @ f.T + q
        for p in positions:
            dn = targets[k, 0] - p[k, 0]
            de = targets[k, 1] - p[k, 1]
            h_n, h_e = bearing_jacobian_terms(dn, de, dn**2 + de**2)
            h = ca.horzcat(h_n, h_e, 0, 0)
            ph = cov @ h.T
            cov = cov - (ph @ ph.T) / (h @ ph + r)
        if k >= first:
            terms.append(ca.sqrt(cov[0, 0] + cov[1, 1] + 1e-12))
    return ca.sum1(ca.vertcat(*terms)) / len(terms)


def _solve(
    config: ScenarioConfig,
    targets: FloatArray,
    start: FloatArray,
    guess: FloatArray,
    max_iter: int,
    hessian: str,
    motion: str,
    margin: float,
) -> tuple[FloatArray, str]:
    """One Ipopt solve from ``guess (K, S, 2)``; the path ``(K, S, 2)`` and Ipopt's status."""
    k_steps, n_seekers = guess.shape[:2]
    opti = ca.Opti()
    positions = [opti.variable(k_steps, 2) for _ in range(n_seekers)]
    step_limit = (config.seeker_speed * config.dt) ** 2
    stand_off = (config.safe_distance + margin) ** 2
    for i, p in enumerate(positions):
        previous = ca.vertcat(ca.DM(start[i]).T, p[:-1, :])
        delta = p - previous
        opti.subject_to(delta[:, 0] ** 2 + delta[:, 1] ** 2 <= step_limit)
        rel_n = p[:, 0] - ca.DM(targets[:, 0])
        rel_e = p[:, 1] - ca.DM(targets[:, 1])
        opti.subject_to(rel_n**2 + rel_e**2 >= stand_off)
        opti.subject_to(opti.bounded(0.0, ca.vec(p), config.area_size))
        opti.set_initial(p, guess[:, i])
    opti.minimize(_settled_objective(config, positions, targets, motion))
    options: dict[str, Any] = {
        "print_level": 0,
        "max_iter": max_iter,
        "tol": 1e-7,
        "constr_viol_tol": 1e-9,
        "hessian_approximation": hessian,
        "sb": "yes",
    }
    opti.solver("ipopt", {"expand": True, "print_time": False}, options)
    try:
        sol = opti.solve()
        status = str(sol.stats()["return_status"])
        path = np.stack([np.asarray(sol.value(p)).reshape(k_steps, 2) for p in positions], 1)
    except RuntimeError:  # not converged (iteration limit, restoration failure): keep the last
        status = str(opti.debug.stats().get("return_status", "failed"))
        path = np.stack([np.asarray(opti.debug.value(p)).reshape(k_steps, 2) for p in positions], 1)
    return path, status


def _feasibility(
    config: ScenarioConfig, path: FloatArray, start: FloatArray, targets: FloatArray
) -> tuple[float, float]:
    """Largest speed (m/s) and smallest seeker-target distance (metres) of a path."""
    full = np.concatenate([start[None], path], axis=0)
    speed = float(np.linalg.norm(np.diff(full, axis=0), axis=-1).max() / config.dt)
    distance = float(np.linalg.norm(path - targets[:, None, :2], axis=-1).min())
    return speed, distance


def optimal_floor(
    config: ScenarioConfig,
    target_trajectory: ArrayLike,
    *,
    seeker_start: ArrayLike | None = None,
    starts: tuple[tuple[float, int], ...] = DEFAULT_STARTS,
    max_iter: int = 1000,
    hessian: str = "limited-memory",
    tolerance: float = 1e-6,
    motion: str | None = None,
    margin: float = 1e-3,
) -> FloorResult:
    """The settled bound (metres) of the best seeker path found for a known target trajectory.

    ``target_trajectory (K, 4)`` holds the true target states ``[n, e, vn, ve]`` of steps
    ``1..K`` (see ``target_trajectory``); ``config.n_seekers`` seekers start at ``seeker_start
    (S, 2)`` (the centre by default); ``motion`` is the bound's motion model (``"filter"`` or
    ``"deterministic"``; None: the truth's, ``multiseek.bounds.resolve_motion``). Each entry of
    ``starts`` (orbit radius as a multiple of ``safe_distance``, sense +-1) seeds one Ipopt
    solve (``hessian`` ``"limited-memory"`` or ``"exact"``) with the stand-off raised by
    ``margin`` metres, so that the flown path, which sits on it, never reads as a collision in
    the simulator's strict ``< safe_distance`` test. A solution whose speed or stand-off is
    violated by more than ``tolerance`` (relative) is discarded. The best feasible path is
    returned with its numpy-recomputed value; the initial guesses count as candidates too, so
    the result is never worse than the best feasible orbit.
    """
    motion = resolve_motion(config, motion)
    t0 = time.perf_counter()
    targets = np.asarray(target_trajectory, dtype=np.float64)
    if targets.ndim != 2 or targets.shape[1] != 4 or targets.shape[0] < 1:
        raise ValueError(f"target_trajectory must be (K, 4), got {targets.shape}")
    n_seekers = config.n_seekers
    if seeker_start is None:
        start = np.full((n_seekers, 2), config.area_size / 2)
    else:
        start = np.asarray(seeker_start, dtype=np.float64).reshape(n_seekers, 2)

    def settled(path: FloatArray) -> float:
        return float(bound_settled(poses_from_path(path, start), targets, config, motion=motion))

    def feasible(path: FloatArray) -> bool:
        speed, distance = _feasibility(config, path, start, targets)
        return bool(
            speed <= config.seeker_speed * (1 + tolerance)
            and distance >= config.safe_distance * (1 - tolerance)
            and path.min() >= -tolerance
            and path.max() <= config.area_size * (1 + tolerance)
        )

    best: tuple[float, FloatArray, str] | None = None
    values: list[float] = []
    initial: list[float] = []
    for radius, sense in starts:
        guess = np.stack(
            [
                orbit_guess(
                    config,
                    targets,
                    start[i],
                    radius * config.safe_distance,
                    sense,
                    2 * np.pi * i / n_seekers,
                )
                for i in range(n_seekers)
            ],
            axis=1,
        )
        guess_value = settled(guess)
        initial.append(guess_value)
        if feasible(guess) and (best is None or guess_value < best[0]):
            best = (guess_value, guess, "initial guess")
        path, status = _solve(config, targets, start, guess, max_iter, hessian, motion, margin)
        if not (np.all(np.isfinite(path)) and feasible(path)):
            values.append(math.nan)
            continue
        value = settled(path)
        values.append(value)
        if best is None or value < best[0]:
            best = (value, path, status)
    if best is None:
        raise RuntimeError("no start gave a path that keeps the speed limit and the stand-off")
    value, path, status = best
    poses = poses_from_path(path, start)
    speed, distance = _feasibility(config, path, start, targets)
    return FloorResult(
        value=value,
        seekers=poses,
        start=start,
        position_bound=position_bound(poses, targets, config, motion=motion),
        start_values=tuple(values),
        seconds=time.perf_counter() - t0,
        max_speed=speed,
        min_distance=distance,
        status=status,
        initial_values=tuple(initial),
    )


# --------------------------------------------------------------------------- the patrol scenario
def patrol_initial_conditions(config: ScenarioConfig) -> FloatArray:
    """The eight initial patrol states ``(8, 4)`` of SPEC 1 (``dynamics.initial_targets``): a
    corner of the inner box, flying at ``target_speed`` along one of its two edges."""
    low, high = config.patrol_margin, config.area_size - config.patrol_margin
    speed = config.target_speed
    out = []
    for corner_n in (low, high):
        for corner_e in (low, high):
            sign_n = 1.0 if corner_n == low else -1.0
            sign_e = 1.0 if corner_e == low else -1.0
            out.append([corner_n, corner_e, sign_n * speed, 0.0])
            out.append([corner_n, corner_e, 0.0, sign_e * speed])
    return np.asarray(out)


def target_trajectory(config: ScenarioConfig, initial: ArrayLike) -> FloatArray:
    """States ``(max_steps, 4)`` of a constant-velocity target (the patrol's script) after each
    of the episode's steps, moved by ``dynamics.move_targets``."""
    state = np.asarray(initial, dtype=np.float64).reshape(1, 1, 4)
    out = np.empty((config.max_steps, 4))
    for k in range(config.max_steps):
        state = move_targets(state, state[..., 2:], config)
        out[k] = state[0, 0]
    return out


def _square_symmetry(config: ScenarioConfig, source: FloatArray, image: FloatArray) -> FloatArray:
    """The symmetry ``(n, e) -> A (n, e) + b`` of the area that maps the initial state
    ``source (4,)`` onto ``image (4,)``, as a ``(3, 3)`` affine matrix."""
    c = config.area_size / 2
    for swap in (False, True):
        for sn in (1.0, -1.0):
            for se in (1.0, -1.0):
                a = np.array([[sn, 0.0], [0.0, se]])
                if swap:
                    a = a[::-1]
                pos = a @ (source[:2] - c) + c
                vel = a @ source[2:]
                if np.allclose(pos, image[:2]) and np.allclose(vel, image[2:]):
                    m = np.eye(3)
                    m[:2, :2] = a
                    m[:2, 2] = c - a @ np.array([c, c])
                    return m
    raise ValueError(f"no symmetry of the square maps {source} onto {image}")


@dataclass(frozen=True)
class PatrolFloor:
    """The floor of the patrol scenario: metres, averaged over its eight initial conditions."""

    value: float
    per_condition: FloatArray  # (8,) the settled bound of the mapped optimal path
    solved: FloorResult  # the optimisation of the first initial condition


def patrol_floor(
    config: ScenarioConfig | None = None,
    *,
    motion: str | None = None,
    starts: tuple[tuple[float, int], ...] = DEFAULT_STARTS,
    max_iter: int = 1000,
) -> PatrolFloor:
    """The floor of the patrol scenario (metres) under the bound's ``motion`` model (None: the
    truth's, ``"deterministic"`` for the patrol): optimise the first initial condition and
    evaluate the optimal path, mapped by the square's symmetry, on all eight (the seekers start
    at the centre). Raises if the eight values differ."""
    config = config or ScenarioConfig()
    if config.episode_motions() != ("patrol",):
        config = config.replace(target_motion="patrol", target_motions=())
    motion = resolve_motion(config, motion)
    conditions = patrol_initial_conditions(config)
    first = target_trajectory(config, conditions[0])
    solved = optimal_floor(config, first, motion=motion, starts=starts, max_iter=max_iter)
    start = solved.start
    path = solved.seekers[..., :2]
    values = []
    for cond in conditions:
        m = _square_symmetry(config, conditions[0], cond)
        mapped = path @ m[:2, :2].T + m[:2, 2]
        mapped_start = start @ m[:2, :2].T + m[:2, 2]
        traj = target_trajectory(config, cond)
        poses = poses_from_path(mapped, mapped_start)
        values.append(float(bound_settled(poses, traj, config, motion=motion)))
    per = np.asarray(values)
    if not np.allclose(per, per[0], rtol=1e-9, atol=1e-9):
        raise RuntimeError(f"the patrol floor is not symmetric: {per}")
    return PatrolFloor(value=float(per.mean()), per_condition=per, solved=solved)


@functools.lru_cache(maxsize=8)
def cached_patrol_floor(config: ScenarioConfig, motion: str | None = None) -> PatrolFloor:
    """``patrol_floor(config, motion=motion)`` computed once per process for each (frozen,
    hashable) config: about 10-30 s on two cores for the default scenario."""
    return patrol_floor(config, motion=motion)
