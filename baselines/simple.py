"""Reference controllers: ``hover`` (hold at the start), ``random`` (uniform actions) and
``circle`` (fly tangentially around the estimate at a set radius, as FEBOL's circle policy)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from baselines.base import (
    FRACTION,
    NON_NEGATIVE,
    POSITIVE,
    POSITIVE_INTEGER,
    UNIT_INTERVAL,
    Controller,
    register,
)
from multiseek.arrays import Floats
from multiseek.config import NumberRule, ScenarioConfig
from multiseek.views import BeliefView
from multiseek.world.dynamics import HOLD_ACTION, N_DISCRETE_ACTIONS
from multiseek.world.sensors import bearing_of

#: an angle in ``(0, 180]`` degrees (the two-seeker phase spacing)
HALF_TURN_DEGREES = NumberRule(above=0, maximum=180)


@register("hover")
class Hover(Controller):
    """Hold position (the action ``12``, or a zero velocity)."""

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        if self.config.action_mode == "discrete":
            return HOLD_ACTION
        return np.zeros(2, dtype=np.float32)


@register("random")
class RandomController(Controller):
    """Uniformly random actions from the controller's own generator."""

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        if self.config.action_mode == "discrete":
            return int(self.rng.integers(0, N_DISCRETE_ACTIONS))
        return self.rng.uniform(-1.0, 1.0, size=2).astype(np.float32)


@dataclass(frozen=True)
class _OrbitTeam:
    """The seekers orbiting one target: the seeker poses ``seekers`` ``(S, 3)`` (``[n, e]``
    metres, heading), the team's seeker indices ``members`` (leader first) and the orbit
    centre ``[n, e]`` (m)."""

    seekers: Floats
    members: list[int]
    centre: Floats

    @property
    def size(self) -> int:
        return len(self.members)

    def offset(self, rank: int) -> NDArray[np.float64]:
        """Seeker ``rank``'s ``[n, e]`` offset (m) from the centre."""
        return np.asarray(self.seekers[self.members[rank], :2] - self.centre, np.float64)

    def distance(self, rank: int) -> np.floating[Any]:
        """Seeker ``rank``'s distance (m) from the centre, in the poses' precision."""
        return cast(
            "np.floating[Any]", np.hypot(*(self.seekers[self.members[rank], :2] - self.centre))
        )


@register("circle")
class Circle(Controller):
    """Orbit the estimated target position at ``radius`` metres, flying tangentially with a
    radial correction ``gain * (distance - radius) / radius`` toward the orbit. The defaults
    were tuned on seeds 10,000+ (``benchmarks/tune_controllers.py``, docs/tuning.md).

    The orbit centre is the estimate ``[n, e]`` predicted ``lead`` steps ahead with the
    estimated velocity. Where the orbit would leave the area (a target patrolling near a wall)
    the seeker reverses its direction of orbit on reaching ``wall_margin`` metres from the
    wall, sweeping the arc that lies inside the area instead of sliding along the wall past
    the target. Seeker ``i`` orbits target ``i mod T``; ``clockwise`` picks the initial
    direction.

    A team spreads in phase: the ``m`` seekers orbiting one target keep ``pair_spacing_deg``
    degrees apart for two (75 by default: crossing lines of sight; 90 collided more often on
    the tuning seeds) and ``360 / m`` degrees for more (120 for three). The
    first of them leads at ``team_speed`` (a fraction of full speed, slower while a follower
    is too far behind) and each other seeker
    ``r`` trails it by ``r`` spacings in its direction of travel, flying faster or slower by
    ``phase_gain`` per radian of phase error (between 0.2 and full speed; with discrete
    actions, where a move is at full speed or a hold, one too close behind holds). A
    follower inside ``exit_fraction`` of the radius flies out to its slot on the orbit (they
    all start at the centre), never across the centre. A lone seeker flies at full speed.

    Team rules (teams of ``escape_team_size`` or more, three by default), before any phase
    keeping, which would otherwise hold a follower that is ahead of its slot next to the
    target: a seeker within ``safe_distance + escape_margin`` metres of the predicted target
    flies straight out at full speed (sliding along a wall in the way: the escape rule), and
    every seeker is pushed away from any other within ``TEAM_SEPARATION`` metres (issue 16;
    tuned on seeds 10,000+, ``benchmarks/tune_circle_escape.py``, docs/team.md: at S = 3 on
    the patrol, collision steps from 5.9 to 0.3 % and two seekers under 5 m apart on 2.3 % of
    the steps instead of 11 %). Pairs and lone seekers keep the orbit without them: there the
    rules are no consistent gain (S = 2: more collision steps on the patrol, fewer on constant
    velocity) or trade settled error for safety (S = 1 patrol: +0.05 m for 0.1 points fewer),
    and the project's one-seeker studies use that orbit.
    """

    #: metres: in a team of ``escape_team_size`` or more, seekers closer than this to each
    #: other are pushed apart
    TEAM_SEPARATION = 10.0

    def __init__(
        self,
        config: ScenarioConfig,
        seed: int | None = None,
        radius: float = 25.0,
        gain: float = 2.0,
        clockwise: bool = True,
        lead: float = 1.0,
        wall_margin: float = 5.0,
        team_speed: float = 0.9,
        phase_gain: float = 3.0,
        exit_fraction: float = 0.8,
        pair_spacing_deg: float = 75.0,
        escape_margin: float = 5.0,
        escape_team_size: int = 3,
    ) -> None:
        super().__init__(config, seed)
        self.check_parameters(POSITIVE, radius=radius)
        self.check_parameters(
            NON_NEGATIVE, gain=gain, lead=lead, wall_margin=wall_margin, phase_gain=phase_gain
        )
        self.check_parameters(FRACTION, team_speed=team_speed)
        self.check_parameters(UNIT_INTERVAL, exit_fraction=exit_fraction)
        self.radius = float(radius)
        self.gain = float(gain)
        self.lead = float(lead)
        self.wall_margin = float(wall_margin)
        self.team_speed = float(team_speed)
        self.phase_gain = float(phase_gain)
        self.check_parameters(HALF_TURN_DEGREES, pair_spacing_deg=pair_spacing_deg)
        self.exit_fraction = float(exit_fraction)
        self.check_parameters(NON_NEGATIVE, escape_margin=escape_margin)
        self.check_parameters(POSITIVE_INTEGER, escape_team_size=escape_team_size)
        self.escape_margin = float(escape_margin)
        self.escape_team_size = int(escape_team_size)
        self.pair_spacing = float(np.radians(pair_spacing_deg))
        if not isinstance(clockwise, (bool, np.bool_)):
            raise ValueError(f"circle clockwise must be True or False, got {clockwise!r}")
        self.initial_sign = -1.0 if clockwise else 1.0
        self.signs = np.full(config.n_seekers, self.initial_sign)

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.signs = np.full(self.config.n_seekers, self.initial_sign)

    @staticmethod
    def phase_spacing(team_size: int, pair_spacing: float = 0.5 * np.pi) -> float:
        """The phase (radians) between neighbouring seekers of a team of ``team_size`` on one
        orbit: ``pair_spacing`` (radians, 90 degrees by default) for two, ``360 / m`` degrees
        for ``m >= 3`` (0 for one)."""
        if team_size < 2:
            return 0.0
        return pair_spacing if team_size == 2 else 2.0 * np.pi / team_size

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        i = max(view.seeker_index, 0)
        c = self.config
        n_targets = len(view.estimate)
        target = i % n_targets
        team = [s for s in range(len(view.seekers)) if s % n_targets == target]
        rank = team.index(i) if i in team else 0
        est = view.estimate[target]
        centre = est[:2] + self.lead * c.dt * est[2:]
        orbit_team = _OrbitTeam(view.seekers, team, centre)
        me = view.seekers[i, :2]
        spread = 2.0 * np.pi * rank / len(team)  # the exit direction from the centre itself
        team_rules = len(team) >= self.escape_team_size
        escape = self._escape(me, centre, spread) if team_rules else None
        if escape is not None:
            u = escape
        elif rank > 0 and np.linalg.norm(me - centre) < self.exit_fraction * self.radius:
            # inside the orbit: straight out to this seeker's slot behind the leader
            u = self._to_slot(orbit_team, rank)
        else:
            speed = self._speed(orbit_team, rank)
            u = self._orbit(me, centre, self.signs[i], spread) * speed
            step = me + u * c.seeker_speed * c.dt
            low, high = self.wall_margin, c.area_size - self.wall_margin
            if np.any(((step < low) & (u < 0)) | ((step > high) & (u > 0))):
                self.signs[i] = -self.signs[i]
                speed = self._speed(orbit_team, rank)
                u = self._orbit(me, centre, self.signs[i], spread) * speed
        if team_rules:
            u = self._apart(me, u, view.seekers, i)
        if escape is not None:
            u = u / max(float(np.linalg.norm(u)), 1e-9)  # an escape stays at full speed
        return self.velocity_action(u)

    def _apart(
        self, me: Floats, u: NDArray[np.float64], seekers: Floats, index: int
    ) -> NDArray[np.float64]:
        """The velocity ``u`` ``[north, east]`` (fraction of full speed) of seeker ``index``
        at ``me`` pushed away from every other seeker of ``seekers (S, 3)`` within
        ``TEAM_SEPARATION`` metres, by ``1 - distance / TEAM_SEPARATION`` each (from a seeker
        at the same point: to one side of ``u`` if it comes later in the seekers' order, to
        the other side if not)."""
        pushed = np.asarray(u, dtype=np.float64)
        side = np.array([u[1], -u[0]]) / max(float(np.linalg.norm(u)), 1e-9)
        for k in range(len(seekers)):
            gap = np.asarray(me - seekers[k, :2], dtype=np.float64)
            distance = float(np.hypot(gap[0], gap[1]))
            if k == index or distance >= self.TEAM_SEPARATION:
                continue
            push = gap / distance if distance > 1e-6 else (side if k > index else -side)
            pushed = pushed + push * (1.0 - distance / self.TEAM_SEPARATION)
        return pushed

    def _escape(self, me: Floats, centre: Floats, spread: float) -> NDArray[np.float64] | None:
        """Unit velocity ``[north, east]`` straight away from the predicted target ``centre``
        (m) when the seeker ``me`` is within ``safe_distance + escape_margin`` of it (None
        otherwise): full speed out (from the centre itself: north turned by ``spread``
        radians), sliding along a wall the way out runs into."""
        c = self.config
        away = np.asarray(me - centre, dtype=np.float64)
        dist = float(np.linalg.norm(away))
        if dist >= c.safe_distance + self.escape_margin:
            return None
        u = away / dist if dist > 1e-6 else np.array([np.cos(spread), np.sin(spread)])
        reach = c.seeker_speed * c.dt
        blocked = ((me + u * reach < 0.0) & (u < 0)) | ((me + u * reach > c.area_size) & (u > 0))
        if not np.all(blocked):
            u = np.where(blocked, 0.0, u)
            return u / float(np.linalg.norm(u))
        # cornered: along the wall whose way ends farthest from the target
        ways = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        ends = me + ways * reach
        inside = np.all((ends >= 0.0) & (ends <= c.area_size), axis=1)
        gaps = np.where(inside, np.hypot(*(ends - centre).T), -np.inf)
        return cast("NDArray[np.float64] | None", ways[int(np.argmax(gaps))])

    def _to_slot(self, team: _OrbitTeam, rank: int) -> NDArray[np.float64]:
        """Unit velocity ``[north, east]`` of the team's seeker ``rank`` toward its slot (the
        point of the orbit ``rank`` spacings behind the leader's phase), averaged with the
        direction straight away from the centre so that the way out never crosses it."""
        leader = team.offset(0)
        phase = float(bearing_of(leader[0], leader[1])) if np.hypot(*leader) > 1e-6 else 0.0
        spacing = self.phase_spacing(team.size, self.pair_spacing)
        slot_phase = phase - self.signs[team.members[rank]] * rank * spacing
        slot = team.centre + self.radius * np.array([np.cos(slot_phase), np.sin(slot_phase)])
        me = np.asarray(team.seekers[team.members[rank], :2], np.float64)
        way = slot - me
        way = way / max(float(np.linalg.norm(way)), 1e-9)
        away = me - team.centre  # never through the target on the way: plus the way straight out
        dist = float(np.linalg.norm(away))
        if dist > 1e-6:
            way = way + away / dist
        return cast("NDArray[np.float64]", way / max(float(np.linalg.norm(way)), 1e-9))

    def _speed(self, team: _OrbitTeam, rank: int) -> float:
        """The speed (fraction of full) of the team's seeker ``rank``: full alone, else
        ``team_speed`` for the leader and a phase-keeping speed behind it for the others."""
        if team.size < 2:
            return 1.0
        if rank == 0:  # slows down for a follower too far behind (it cannot be caught up
            # with discrete actions, all at full speed), once it and the follower are out
            reach = self.exit_fraction * self.radius
            out = [r for r in range(team.size) if team.distance(r) >= reach]
            if 0 not in out:
                return self.team_speed
            behind = [self._phase_error(team, r) for r in out if r > 0]
            slower = self.phase_gain * max([0.0, *behind])
            return float(np.clip(self.team_speed - slower, 0.2, 1.0))
        error = self._phase_error(team, rank)
        return float(np.clip(self.team_speed + self.phase_gain * error, 0.2, 1.0))

    def _phase_error(self, team: _OrbitTeam, rank: int) -> float:
        """How much further (rad) the team's seeker ``rank`` trails the leader in its
        direction of travel than its ``rank`` spacings: + too far behind, - too close."""
        me, leader = team.offset(rank), team.offset(0)
        sign = self.signs[team.members[rank]]
        # the trailing phase in [0, 2 pi): a seeker too close behind slows down (holds, with
        # discrete actions, where every move is at full speed), one too far behind speeds up
        phase_gap = bearing_of(leader[0], leader[1]) - bearing_of(me[0], me[1])
        lag = float(np.mod(sign * phase_gap, 2.0 * np.pi))
        return lag - rank * self.phase_spacing(team.size, self.pair_spacing)

    def _orbit(
        self, me: Floats, centre: Floats, sign: float, spread: float = 0.0
    ) -> NDArray[np.float64]:
        """Unit velocity ``[north, east]``: tangent (``sign`` -1 clockwise on the map) plus
        the radial correction toward the orbit (from the centre itself: north turned by
        ``spread`` radians)."""
        away = np.asarray(me - centre, dtype=np.float64)
        dist = float(np.linalg.norm(away))
        if dist < 1e-6:
            away, dist = np.array([np.cos(spread), np.sin(spread)]), 1e-6
        radial = away / dist
        tangent = sign * np.array([-radial[1], radial[0]])
        u = tangent - self.gain * (dist - self.radius) / self.radius * radial
        return cast("NDArray[np.float64]", u / max(float(np.linalg.norm(u)), 1e-9))
