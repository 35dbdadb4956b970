"""Kinematics of seekers and targets, and the scripted target motions (SPEC 1).

All first order: ``pos += vel * dt``. Positions are ``[n, e]`` metres in ``[0, area]``,
velocities ``[vn, ve]`` m/s, headings radians east of north. Arrays are batch-first.
"""

from __future__ import annotations

from typing import cast

import numpy as np
from numpy.typing import NDArray

from multiseek.arrays import Floats
from multiseek.config import ScenarioConfig
from multiseek.world.motion import reflect_at_walls
from multiseek.world.sensors import bearing_of

N_DIRECTIONS = 12
HOLD_ACTION = 12
N_DISCRETE_ACTIONS = 13
_DIRECTION_ANGLES = np.arange(N_DIRECTIONS) * (2 * np.pi / N_DIRECTIONS)
# unit velocity [north, east] of each discrete action; the last row (hold) is zero
DISCRETE_VELOCITIES = np.concatenate(
    [np.stack([np.cos(_DIRECTION_ANGLES), np.sin(_DIRECTION_ANGLES)], axis=1), np.zeros((1, 2))]
)
# wall steering of the `flee` heuristic starts this far from a wall, metres
FLEE_WALL_RANGE = 30.0
# the `zigzag` target turns by ZIGZAG_TURN_DEG, alternately left and right, every ZIGZAG_PERIOD
# steps; its two waypoint slots hold [steps since the last turn, sign of the next turn]
ZIGZAG_PERIOD = 10
ZIGZAG_TURN_DEG = 60.0


def discrete_velocity(actions: NDArray[np.integer]) -> NDArray[np.float64]:
    """Velocity as a fraction of full speed ``(..., 2)`` [north, east] for actions ``k < 12``
    (heading ``k * 30 deg``) and ``12`` (hold)."""
    return DISCRETE_VELOCITIES[np.asarray(actions, dtype=np.int64)]


def clip_norm(u: Floats, limit: float = 1.0) -> NDArray[np.float64]:
    """Scale each last-axis vector down to norm ``limit`` where it is longer."""
    u = np.asarray(u, dtype=np.float64)
    norm = np.sqrt(np.add.reduce(u * u, axis=-1, keepdims=True))
    # limit / max(norm, limit) is exactly 1 where the vector is short enough
    return u * (limit / np.maximum(norm, limit))


def move_seekers(
    seekers: NDArray[np.float64], u_fraction: Floats, config: ScenarioConfig
) -> NDArray[np.float64]:
    """Seekers ``(B, S, 3)`` after flying velocity ``u_fraction * seeker_speed`` for ``dt``.

    The norm of ``u_fraction`` is clipped to 1; the heading turns to the direction of travel and
    is kept while holding; positions are clipped to the area.
    """
    u = clip_norm(u_fraction)
    u *= config.seeker_speed
    out = np.empty_like(seekers)
    pos = out[..., :2]
    np.add(seekers[..., :2], u if config.dt == 1.0 else u * config.dt, out=pos)
    np.maximum(pos, 0.0, out=pos)
    np.minimum(pos, config.area_size, out=pos)
    un, ue = u[..., 0], u[..., 1]
    moving = np.hypot(un, ue) > 1e-9
    out[..., 2] = np.where(moving, heading_of(u), seekers[..., 2])
    return out


def heading_of(velocity: Floats) -> NDArray[np.float64]:
    """Direction of travel ``(...,)`` radians east of north of vectors ``(..., 2)`` ``[north,
    east]``: ``bearing_of`` with ``2 pi`` added where it is negative, so in the closed
    ``[0, 2 pi]``. ``2 pi`` itself comes out where the bearing is negative but smaller in size
    than half the float spacing at ``2 pi`` (about 4.4e-16 rad in float64): just west of
    north, ``[1.0, -1e-18]`` gives exactly ``2 pi``, as ``np.mod`` would (in float32,
    ``float32(2 pi)``, just above). ``[n > 0, -0.0]`` gives ``-0.0``. A zero vector gives 0
    for ``[+0.0, +-0.0]`` (``-0.0`` for ``[+0.0, -0.0]``) and ``pi`` for ``[-0.0, +-0.0]``
    (arctan2's signed zeros)."""
    heading = bearing_of(velocity[..., 0], velocity[..., 1])
    # [0, 2 pi], as np.mod gives
    return cast("NDArray[np.float64]", np.where(heading < 0, heading + 2 * np.pi, heading))


def move_targets(
    targets: NDArray[np.float64], velocity: Floats, config: ScenarioConfig, clip: bool = False
) -> NDArray[np.float64]:
    """Targets ``(B, T, 4)`` after flying ``velocity`` (m/s) for ``dt``.

    A scripted target that would leave the area is reflected off the wall and its velocity
    component flipped: it bounces (SPEC 1; the patrol never reaches a wall within an episode).
    With ``clip`` (a learned target, whose action sets its velocity) the position is clipped
    to the area like a seeker's, and the velocity kept on a clipped axis is the one flown,
    ``(clipped - previous) / dt`` (0 m/s against a wall it is pressed into).
    """
    area = config.area_size
    vel = np.array(velocity, dtype=np.float64)
    pos = targets[..., :2] + (vel if config.dt == 1.0 else vel * config.dt)
    out = np.empty_like(targets)
    if pos.min() < 0.0 or pos.max() > area:
        if clip:
            outside = (pos < 0.0) | (pos > area)
            np.clip(pos, 0.0, area, out=pos)
            flown = (pos - targets[..., :2]) / config.dt
            vel = np.where(outside, flown, vel)
        else:
            reflect_at_walls(pos, vel, area)  # the belief's reflection (world.motion), float64
    out[..., :2] = pos
    out[..., 2:] = vel
    return out


def initial_targets(
    rng: np.random.Generator, config: ScenarioConfig, motion: str | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Initial targets ``(T, 4)`` and waypoints ``(T, 2)`` of one environment (SPEC 1) whose
    scripted motion is ``motion`` (default ``config.target_motion``).

    ``patrol``: a random corner of the inner box (``patrol_margin`` from the walls), flying at
    ``target_speed`` along one of its two edges toward the adjacent corner. The other motions
    start uniformly in the inner box: ``constant_velocity`` and ``flee`` on a random heading,
    ``stationary`` at rest, ``waypoints`` toward a first random waypoint; ``zigzag`` on a
    random heading with waypoint slots ``[0, +-1]`` (step counter, sign of the first turn).

    ``patrol_random``: a point drawn uniformly (continuous) on the perimeter of the inner box,
    flying at ``target_speed`` along that edge in a random sense; waypoint slots ``[s, +-1]``
    (arc length along the perimeter, metres, and the sense, see ``perimeter_point``).
    ``regular_prior``: positions ``low + (high - low) Beta(a, a)`` per axis and velocities
    ``prior_velocity (2 Beta(a, a) - 1)`` per axis (``a = regular_prior_shape``); the waypoint
    slots hold the velocity of the target's linear model (``regular_prior_velocity``).
    """
    t = config.n_targets
    low, high = config.patrol_margin, config.area_size - config.patrol_margin
    speed = config.target_speed
    targets = np.zeros((t, 4))
    waypoints = rng.uniform(low, high, size=(t, 2))
    motion = config.target_motion if motion is None else motion
    if motion == "patrol":
        corners = rng.integers(0, 4, size=t)
        along_north = rng.integers(0, 2, size=t).astype(bool)
        corner_n = np.where(corners // 2 == 0, low, high)
        corner_e = np.where(corners % 2 == 0, low, high)
        sign_n = np.where(corner_n == low, 1.0, -1.0)
        sign_e = np.where(corner_e == low, 1.0, -1.0)
        targets[:, 0], targets[:, 1] = corner_n, corner_e
        targets[:, 2] = np.where(along_north, sign_n * speed, 0.0)
        targets[:, 3] = np.where(along_north, 0.0, sign_e * speed)
    elif motion == "patrol_random":
        side = high - low
        arc = rng.uniform(0.0, 4 * side, size=t)
        sense = rng.choice([-1.0, 1.0], size=t)
        targets[:, :2], tangent = perimeter_point(arc, low, high)
        targets[:, 2:] = (speed * sense)[:, None] * tangent
        waypoints = np.stack([arc, sense], axis=1)
    elif motion == "regular_prior":
        a = config.regular_prior_shape
        targets[:, :2] = low + (high - low) * rng.beta(a, a, size=(t, 2))
        targets[:, 2:] = config.prior_velocity * (2 * rng.beta(a, a, size=(t, 2)) - 1)
        waypoints = targets[:, 2:].copy()
    else:
        targets[:, :2] = rng.uniform(low, high, size=(t, 2))
        if motion in ("constant_velocity", "flee", "zigzag"):
            heading = rng.uniform(0.0, 2 * np.pi, size=t)
            targets[:, 2], targets[:, 3] = speed * np.cos(heading), speed * np.sin(heading)
        elif motion == "waypoints":
            targets[:, 2:] = _toward(targets[:, :2], waypoints, speed)
        if motion == "zigzag":
            waypoints = np.stack([np.zeros(t), rng.choice([-1.0, 1.0], size=t)], axis=1)
    return targets, waypoints


def perimeter_point(
    arc: Floats, low: float, high: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Points ``(..., 2)`` ``[n, e]`` (metres) at arc length ``arc (...)`` (metres, taken modulo
    the perimeter ``4 (high - low)``) along the square ``[low, high]^2``, and the unit tangents
    ``(..., 2)`` of the sense of increasing arc. The arc starts at corner ``(low, low)`` and runs
    east along ``n = low``, north along ``e = high``, west along ``n = high``, south along
    ``e = low``."""
    side = high - low
    s = np.mod(np.asarray(arc, dtype=np.float64), 4 * side)
    edge = np.minimum((s // side).astype(np.int64), 3)
    along = s - edge * side
    start = np.array([[low, low], [low, high], [high, high], [high, low]])
    tangents = np.array([[0.0, 1.0], [1.0, 0.0], [0.0, -1.0], [-1.0, 0.0]])
    tangent = tangents[edge]
    return start[edge] + along[..., None] * tangent, tangent


def _toward(
    pos: NDArray[np.float64], goal: NDArray[np.float64], speed: float
) -> NDArray[np.float64]:
    delta = goal - pos
    dist = np.linalg.norm(delta, axis=-1, keepdims=True)
    return cast("NDArray[np.float64]", speed * delta / np.maximum(dist, 1e-9))


def scripted_target_velocity(
    state_targets: NDArray[np.float64],
    seekers: NDArray[np.float64],
    waypoints: NDArray[np.float64],
    rngs: list[np.random.Generator],
    config: ScenarioConfig,
    motions: NDArray[np.integer] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The scripted velocity ``(B, T, 2)`` of each target for the coming step, and the waypoints
    (``motion_velocity`` of each environment's motion: ``config.episode_motions()[motions[b]]``,
    ``motions (B,)`` the indices ``WorldState.motion``, needed only for a mixture)."""
    names = config.episode_motions()
    if len(names) == 1:
        return motion_velocity(names[0], state_targets, seekers, waypoints, rngs, config)
    if motions is None:
        raise ValueError(
            f"scripted_target_velocity: target_motions={names!r} is a mixture; pass each "
            "environment's motion index (WorldState.motion) as motions"
        )
    velocity = np.empty((*state_targets.shape[:-1], 2))
    waypoints_after = np.empty_like(waypoints)
    for index in np.unique(motions).tolist():
        envs = np.flatnonzero(motions == index)
        vel, wp = motion_velocity(
            names[index],
            state_targets[envs],
            seekers[envs],
            waypoints[envs],
            [rngs[b] for b in envs.tolist()],
            config,
        )
        velocity[envs], waypoints_after[envs] = vel, wp
    return velocity, waypoints_after


def motion_velocity(
    motion: str,
    state_targets: NDArray[np.float64],
    seekers: NDArray[np.float64],
    waypoints: NDArray[np.float64],
    rngs: list[np.random.Generator],
    config: ScenarioConfig,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The velocity ``(B, T, 2)`` (m/s) of targets of scripted ``motion`` for the coming step,
    and their waypoints after it.

    ``patrol``, ``constant_velocity``: keep the current velocity; ``stationary``: zero;
    ``waypoints``: toward the waypoint at full speed, a new random waypoint (drawn from
    ``rngs[b]``) once within one step of it; ``flee``: away from the nearest seeker at full
    speed, steered off the walls; ``zigzag``: keep the velocity, turned by +-60 deg (left and
    right alternately) every 10 steps; ``patrol_random``: along the perimeter of the inner box
    at ``target_speed``, turning at its corners (the velocity is the chord of the step, a little
    shorter across a corner); ``regular_prior``: ``regular_prior_velocity``.
    """
    speed = config.target_speed
    vel = state_targets[..., 2:].copy()
    if motion == "stationary":
        return np.zeros_like(vel), waypoints
    if motion == "waypoints":
        waypoints = waypoints.copy()
        pos = state_targets[..., :2]
        reached = np.linalg.norm(waypoints - pos, axis=-1) <= speed * config.dt
        low, high = config.patrol_margin, config.area_size - config.patrol_margin
        for b, j in zip(*np.nonzero(reached), strict=True):
            waypoints[b, j] = rngs[b].uniform(low, high, size=2)
        return _toward(pos, waypoints, speed), waypoints
    if motion == "flee":
        pos = state_targets[..., :2]  # (B, T, 2)
        away = pos[:, :, None, :] - seekers[:, None, :, :2]  # (B, T, S, 2)
        dist = np.linalg.norm(away, axis=-1)
        nearest = np.argmin(dist, axis=-1)  # (B, T)
        away = np.take_along_axis(away, nearest[..., None, None], axis=2)[:, :, 0]
        away = away / np.maximum(np.linalg.norm(away, axis=-1, keepdims=True), 1e-9)
        area = config.area_size
        push = np.clip((FLEE_WALL_RANGE - pos) / FLEE_WALL_RANGE, 0.0, None)
        push -= np.clip((pos - (area - FLEE_WALL_RANGE)) / FLEE_WALL_RANGE, 0.0, None)
        direction = away + 2.0 * push
        norm = np.linalg.norm(direction, axis=-1, keepdims=True)
        fallback = np.broadcast_to(np.array([1.0, 0.0]), direction.shape)
        direction = np.where(norm > 1e-9, direction / np.maximum(norm, 1e-9), fallback)
        return speed * direction, waypoints
    if motion == "patrol_random":
        low, high = config.patrol_margin, config.area_size - config.patrol_margin
        arc = waypoints[..., 0] + waypoints[..., 1] * speed * config.dt
        point, _ = perimeter_point(arc, low, high)
        waypoints = np.stack([np.mod(arc, 4 * (high - low)), waypoints[..., 1]], axis=-1)
        return (point - state_targets[..., :2]) / config.dt, waypoints
    if motion == "regular_prior":
        return regular_prior_velocity(waypoints, rngs, config)
    if motion == "zigzag":
        count = waypoints[..., 0] + 1.0
        sign = waypoints[..., 1]
        turn = count > ZIGZAG_PERIOD
        angle = np.where(turn, sign * np.radians(ZIGZAG_TURN_DEG), 0.0)  # + turns east of north
        c, s = np.cos(angle), np.sin(angle)
        vel = np.stack([c * vel[..., 0] - s * vel[..., 1], s * vel[..., 0] + c * vel[..., 1]], -1)
        waypoints = np.stack([np.where(turn, 1.0, count), np.where(turn, -sign, sign)], axis=-1)
        return vel, waypoints
    return vel, waypoints


def regular_prior_velocity(
    model_velocity: NDArray[np.float64], rngs: list[np.random.Generator], config: ScenarioConfig
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The ``regular_prior`` target's velocity ``(B, T, 2)`` (m/s) for the coming step, and its
    model velocity after it ``(B, T, 2)``.

    The target obeys the belief's linear model exactly (``TargetMotionModel`` without clipping
    or walls): with ``u_k`` the model velocity (kept in the waypoint slots),

        p_{k+1} = p_k + u_k dt + w_p,   u_{k+1} = u_k + w_v,

    ``w_p ~ N(0, position_noise^2)`` m and ``w_v ~ N(0, velocity_noise^2)`` m/s per axis, drawn
    from ``rngs[b]`` (``(T, 4)`` standard normals per environment). The flown velocity is
    ``u_k + w_p / dt``; ``move_targets`` still reflects a target at a wall, where the truth
    leaves the model (``multiseek.bounds`` counts those episodes)."""
    b, t = model_velocity.shape[:2]
    noise = np.stack([rng.standard_normal((t, 4)) for rng in rngs[:b]])
    flown = model_velocity + noise[..., :2] * (config.position_noise / config.dt)
    return flown, model_velocity + noise[..., 2:] * config.velocity_noise
