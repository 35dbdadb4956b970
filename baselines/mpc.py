"""``mpc``: a receding-horizon team planner on CasADi ``Opti`` + Ipopt (SPEC 6).

Each decision plans ``horizon`` velocities ``u_i1 .. u_iH`` (m/s, ``[north, east]``, norm at
most ``seeker_speed``) for every seeker ``i`` in one joint problem, flies the first and
re-plans at the next step: the first seeker to ask at a step solves for the team and the
others are served their part of that plan. Positions follow
``x_ik = x_i0 + dt * (u_i1 + ... + u_ik)`` and must stay inside the area. Target ``j`` is
predicted from the filter's estimate with constant velocity, ``p_jk = n_j + k dt v_j``.

The objective is the D-optimal design of the bearings the team will take:

    maximise  sum_j log det( J_j + sum_i sum_k H_ijk^T H_ijk / sigma^2 ),
    H_ijk = d beta / d [n, e] = [-de, dn] / r^2   at  (dn, de) = p_jk - x_ik,  r = |p_jk - x_ik|,

with ``H^T H / sigma^2`` the sensor's ``BearingSensor.information_terms``, the one formula
evaluated here on CasADi symbols, and ``J_j`` the filter's information of target ``j`` (the
inverse of its position covariance, m^-2). A stand-off constraint keeps
``r_ijk >= safe_distance + margin + uncertainty_scale * sigma_j`` (``sigma_j`` the largest
position standard deviation of the belief, metres), and a separation constraint keeps every
pair of seekers ``min_separation`` metres apart. Both are written with penalised slacks (an
exact L1 penalty) so that a start inside the stand-off circle (or seekers starting at one
point) is still feasible and the plan leaves it as fast as it can; away from such starts the
slacks are zero and the constraints hold exactly.

The problem is built once (``Opti`` with parameters for the state, turned into CasADi functions
with ``expand=True``) and re-solved every step, warm-started from the previous plan and its
multipliers shifted by one step. The objective has a local optimum per direction of travel
around the target, so on the first step, every ``restart_every`` steps and whenever the warm
solve fails it is also solved from an orbit in the other direction (both directions on the
first step), and the cheaper plan wins. Ipopt stops at a loose tolerance (``tol`` 1e-3) or at
``max_iter`` iterations; no CPU-time cap by default (``max_cpu_time`` None), so that the
decisions do not depend on how busy the machine is: the same state gives the same plan. When
every solve fails (Ipopt not converging within ``max_iter``, or a solver error) the team flies
the shifted previous plan; ``fallbacks`` counts these decisions per episode.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from baselines.base import NON_NEGATIVE, POSITIVE, POSITIVE_INTEGER, Controller, register
from multiseek.arrays import Floats
from multiseek.config import NumberRule, ScenarioConfig
from multiseek.views import BeliefView
from multiseek.world.sensors import BearingSensor

#: added to the squared range (m^2) of the symbolic information (smooth at a zero range)
MIN_RANGE_SQ = 1e-6


@dataclass
class Plan:
    """A joint solution: velocities ``u (S, 2, H)`` m/s, slacks ``slack (S T + P, H)``, the
    constraint multipliers ``lam_g`` and the cost."""

    u: NDArray[np.float64]
    slack: NDArray[np.float64]
    lam_g: NDArray[np.float64]
    cost: float = float("inf")


@register("mpc")
class MPC(Controller):
    """Receding-horizon bearing-information maximiser with a stand-off constraint. The
    defaults of ``horizon``, ``margin``, ``uncertainty_scale`` and ``min_separation`` were
    tuned on seeds 10,000+ (``benchmarks/tune_controllers.py``, docs/tuning.md)."""

    def __init__(
        self,
        config: ScenarioConfig,
        seed: int | None = None,
        horizon: int = 6,
        margin: float = 5.0,
        uncertainty_scale: float = 1.0,
        max_standoff: float = 40.0,
        max_iter: int = 60,
        max_cpu_time: float | None = None,
        min_separation: float = 10.0,
        restart_every: int = 3,
        slack_weight: float = 100.0,
        effort_weight: float = 1e-3,
        ipopt_options: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(config, seed)
        self.check_parameters(POSITIVE_INTEGER, horizon=horizon, restart_every=restart_every)
        self.check_parameters(NumberRule(integer=True, minimum=0), max_iter=max_iter)
        self.check_parameters(
            NON_NEGATIVE,
            margin=margin,
            uncertainty_scale=uncertainty_scale,
            slack_weight=slack_weight,
            effort_weight=effort_weight,
        )
        self.check_parameters(NumberRule(above=0, optional=True), max_cpu_time=max_cpu_time)
        self.check_parameters(POSITIVE, min_separation=min_separation, max_standoff=max_standoff)
        if not max_standoff >= config.safe_distance + margin:
            raise ValueError(
                f"mpc max_standoff must be at least safe_distance + margin, got {max_standoff!r}"
            )
        self.horizon = horizon
        self.margin = float(margin)
        self.uncertainty_scale = float(uncertainty_scale)
        self.max_standoff = float(max_standoff)
        self.max_iter = int(max_iter)
        self.max_cpu_time = None if max_cpu_time is None else float(max_cpu_time)
        self.min_separation = float(min_separation)
        self.restart_every = restart_every
        self.slack_weight = float(slack_weight)
        self.effort_weight = float(effort_weight)
        if ipopt_options is not None and not (
            isinstance(ipopt_options, dict) and all(isinstance(k, str) for k in ipopt_options)
        ):
            raise ValueError(
                f"mpc ipopt_options must be a dict of Ipopt option names, got {ipopt_options!r}"
            )
        self.ipopt_options = dict(ipopt_options or {})
        #: the stand-off radius (m) of each target in the last plan
        self.standoff = np.full(config.n_targets, config.safe_distance + self.margin)
        #: decisions whose every solve failed (the shifted previous plan was flown), per episode
        self.fallbacks = 0
        #: decisions taken and Ipopt calls made in this episode
        self.decisions = 0
        self.solves = 0
        #: the return status of the last Ipopt call (or why it failed)
        self.last_status = ""
        #: the team's last joint plan, the state it was solved for, and decisions this episode
        self._plan: Plan | None = None
        self._key: tuple[int, bytes, bytes] | None = None
        self._count = 0
        #: the bearing sensor whose information the plan maximises
        self.sensor = BearingSensor(config.bearing_sigma)
        try:
            self._cold, self._warm = self._build()
        except RuntimeError as error:  # CasADi/Ipopt refused an option: say which, in one line
            if not self.ipopt_options:
                raise
            reason = str(error).strip().splitlines()[-1][:200]
            raise ValueError(
                f"mpc ipopt_options {self.ipopt_options!r} rejected by Ipopt: {reason}"
            ) from error

    # ----------------------------------------------------------------- the problem
    def _build(self) -> tuple[ca.Function, ca.Function]:
        """The parametric joint NLP of the ``S`` seekers as two functions (cold start,
        primal-dual warm start) ``(x0, p, v, J, R, U, S, lam_g) -> (U, S, cost, lam_g)``:
        seeker positions ``x0 (2, S)``, target estimates ``p (2, T)`` and velocities
        ``v (2, T)`` (m, m/s), prior information ``J (3, T)`` as ``[J_nn, J_ne, J_ee]``
        (m^-2), stand-off radii ``R (1, T)`` (m), and the initial guesses of the velocities
        ``U (2, S H)`` (seeker by seeker, step by step), slacks ``S (S T + P, H)`` (the
        stand-off slack of seeker ``i`` and target ``j`` in row ``i T + j``, then one row per
        pair of seekers) and multipliers."""
        c = self.config
        h, t, n_s = self.horizon, c.n_targets, c.n_seekers
        pairs = [(a, b) for a in range(n_s) for b in range(a + 1, n_s)]
        dt, speed, area = c.dt, c.seeker_speed, c.area_size
        opti = ca.Opti()
        u = opti.variable(2, n_s * h)
        slack = opti.variable(n_s * t + len(pairs), h)
        x0 = opti.parameter(2, n_s)
        p = opti.parameter(2, t)
        v = opti.parameter(2, t)
        prior = opti.parameter(3, t)
        standoff = opti.parameter(1, t)
        info = [[prior[0, j], prior[1, j], prior[2, j]] for j in range(t)]
        pos = [x0[:, i] for i in range(n_s)]
        # constraint rows, step by step: per seeker speed and 2 area bounds; S T stand-offs;
        # S T slack signs; per pair of seekers a separation and its slack sign
        for k in range(h):
            for i in range(n_s):
                step_u = u[:, i * h + k]
                pos[i] = pos[i] + dt * step_u
                opti.subject_to(ca.sumsqr(step_u) <= speed**2)
                opti.subject_to(opti.bounded(0.0, pos[i], area))
            for i in range(n_s):
                for j in range(t):
                    d = p[:, j] + (k + 1) * dt * v[:, j] - pos[i]
                    r2 = ca.sumsqr(d) + MIN_RANGE_SQ
                    i_nn, i_ne, i_ee = self.sensor.information_terms(d[0], d[1], r2)
                    info[j][0] = info[j][0] + i_nn
                    info[j][1] = info[j][1] + i_ne
                    info[j][2] = info[j][2] + i_ee
                    opti.subject_to(r2 / standoff[0, j] ** 2 >= 1.0 - slack[i * t + j, k])
            opti.subject_to(slack[: n_s * t, k] >= 0.0)
            for row, (a, b) in enumerate(pairs):
                gap_sq = ca.sumsqr(pos[a] - pos[b])
                pair_slack = slack[n_s * t + row, k]
                opti.subject_to(gap_sq / self.min_separation**2 >= 1.0 - pair_slack)
                opti.subject_to(pair_slack >= 0.0)
        self._rows_per_step = 3 * n_s + 2 * n_s * t + 2 * len(pairs)
        logdet = sum(ca.log(a * e - b**2) for a, b, e in info)
        cost = (
            -logdet
            + self.slack_weight * ca.sum1(ca.vec(slack))
            + self.effort_weight * ca.sumsqr(u) / speed**2
        )
        opti.minimize(cost)
        options: dict[str, Any] = {
            "print_level": 0,
            "sb": "yes",
            "max_iter": self.max_iter,
            "tol": 1e-3,
            "acceptable_tol": 1e-2,
            "acceptable_iter": 1,
        }
        if self.max_cpu_time is not None:
            options["max_cpu_time"] = self.max_cpu_time
        warm_options: dict[str, Any] = {
            "warm_start_init_point": "yes",
            "warm_start_bound_push": 1e-6,
            "warm_start_mult_bound_push": 1e-6,
            "mu_init": 1e-4,
        }
        plugin = {"expand": True, "print_time": False, "error_on_fail": False}
        inputs = [x0, p, v, prior, standoff, u, slack, opti.lam_g]
        outputs = [u, slack, cost, opti.lam_g]
        functions = []
        no_options: dict[str, Any] = {}
        for extra in (no_options, warm_options):
            opti.solver("ipopt", plugin, {**options, **extra, **self.ipopt_options})
            functions.append(opti.to_function("mpc_plan", inputs, outputs))
        return functions[0], functions[1]

    # ----------------------------------------------------------------- episodes
    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self._plan = None
        self._key = None
        self._count = 0
        self._failed_in_a_row = 0
        self.fallbacks = 0
        self.decisions = 0
        self.solves = 0

    @staticmethod
    def prior_information(view: BeliefView) -> NDArray[np.float64]:
        """``J (T, 2, 2)`` m^-2: the inverse position covariance of each target's filter (the
        seekers' coming readings are the plan's own, all in one problem)."""
        cov = np.asarray(view.covariance[:, :2, :2], dtype=np.float64)
        return np.asarray(np.linalg.inv(cov + 1e-6 * np.eye(2)), dtype=np.float64)

    def standoff_radius(self, view: BeliefView) -> NDArray[np.float64]:
        """Stand-off radius ``(T,)`` metres: ``safe_distance + margin`` plus
        ``uncertainty_scale`` times the belief's largest position standard deviation (a
        tightening for the estimate's error, largest along the line of sight), at most
        ``max_standoff``."""
        cov = np.asarray(view.covariance[:, :2, :2], dtype=np.float64)
        sigma_max = np.sqrt(np.maximum(np.linalg.eigvalsh(cov)[:, -1], 0.0))
        radius = self.config.safe_distance + self.margin + self.uncertainty_scale * sigma_max
        return np.asarray(np.minimum(radius, self.max_standoff), dtype=np.float64)

    # ----------------------------------------------------------------- planning
    def _zeros(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Zero slacks ``(S T + P, H)`` and multipliers ``(rows,)`` of a cold start."""
        n_slack = self._n_slack_rows
        return np.zeros((n_slack, self.horizon)), np.zeros(self._rows_per_step * self.horizon)

    @property
    def _n_slack_rows(self) -> int:
        s = self.config.n_seekers
        return s * self.config.n_targets + s * (s - 1) // 2

    def plan(self, view: BeliefView) -> NDArray[np.float64]:
        """The asking seeker's plan ``(2, H)`` of velocities (m/s) from the team's joint plan,
        solved once per step (the first seeker to ask at a step solves for all)."""
        i = max(view.seeker_index, 0)
        seekers = np.asarray(view.seekers[:, :2], dtype=np.float64)
        est = np.asarray(view.estimate, dtype=np.float64)
        key = (view.step, seekers.tobytes(), est.tobytes())
        if self._plan is None or key != self._key:
            self._plan = self._plan_team(seekers, est, view)
            self._key = key
        return cast("NDArray[np.float64]", self._plan.u[i])

    def _plan_team(
        self, seekers: NDArray[np.float64], est: NDArray[np.float64], view: BeliefView
    ) -> Plan:
        """Solve the joint problem for the seekers at ``seekers (S, 2)``: the chosen plan."""
        info = self.prior_information(view)
        prior = np.stack([info[:, 0, 0], info[:, 0, 1], info[:, 1, 1]])  # (3, T)
        self.standoff = self.standoff_radius(view)
        args = (seekers.T, est[:, :2].T, est[:, 2:].T, prior, self.standoff[None])
        previous = self._plan
        shifted = self.shifted(previous) if previous is not None else None
        statuses: list[str] = []
        best: Plan | None = None
        signs: tuple[float, ...] = (1.0, -1.0)
        if shifted is not None:
            best = self._solve(self._warm, args, shifted)
            statuses.append(self.last_status)
            # restart in the other direction around the target than the warm plan's (seeker 0)
            signs = (-self.orbit_direction(seekers[0], est, shifted.u[0, :, 0]),)
        count = self._count
        self._count += 1
        if best is None or shifted is None or count % self.restart_every == 0:
            zeros_s, zeros_g = self._zeros()
            for sign in signs:
                guess = Plan(self.cold_start(seekers, est, sign), zeros_s, zeros_g)
                result = self._solve(self._cold, args, guess)
                statuses.append(self.last_status)
                if result is not None and (best is None or result.cost < best.cost):
                    best = result
        self.decisions += 1
        if best is None:
            self.fallbacks += 1
            self._failed_in_a_row += 1
            self.last_status = "failed: " + "; ".join(statuses)
            # the last plan, shifted, until a horizon of failures has used it up (after that
            # it would repeat its last velocity into a wall): then the cold start around the
            # estimate of now
            if shifted is None or self._failed_in_a_row >= self.horizon:
                zeros_s, zeros_g = self._zeros()
                shifted = Plan(self.cold_start(seekers, est), zeros_s, zeros_g)
            best = shifted
        else:
            self._failed_in_a_row = 0
        return best

    @staticmethod
    def orbit_direction(
        x0: NDArray[np.float64], est: NDArray[np.float64], velocity: NDArray[np.float64]
    ) -> float:
        """+1 when ``velocity`` turns counter-clockwise (on the map) around the nearest
        estimate seen from ``x0``, -1 when clockwise."""
        away = x0 - est[:, :2]
        radial = away[int(np.argmin(np.linalg.norm(away, axis=-1)))]
        cross = radial[0] * velocity[1] - radial[1] * velocity[0]
        return 1.0 if cross >= 0 else -1.0

    def shifted(self, plan: Plan) -> Plan:
        """``plan`` advanced by one step: every per-step column (velocities, slacks, the
        multipliers of each step's constraint rows) moved one earlier, the last repeated."""
        rows = self._rows_per_step
        lam = plan.lam_g.reshape(self.horizon, rows)
        return Plan(
            np.concatenate([plan.u[..., 1:], plan.u[..., -1:]], axis=-1),
            np.concatenate([plan.slack[:, 1:], plan.slack[:, -1:]], axis=1),
            np.concatenate([lam[1:], lam[-1:]], axis=0).reshape(-1),
        )

    def _solve(self, solver: ca.Function, args: tuple[Any, ...], guess: Plan) -> Plan | None:
        """One Ipopt call from ``guess``: the solution, or None on failure (``last_status``
        says why)."""
        self.solves += 1
        n_s, h = self.config.n_seekers, self.horizon
        u_guess = guess.u.transpose(1, 0, 2).reshape(2, n_s * h)
        try:
            u, s, cost, lam = solver(*args, u_guess, guess.slack, guess.lam_g)
            stats = solver.stats()
        except RuntimeError as err:
            self.last_status = f"error: {str(err).splitlines()[0][:120]}"
            return None
        self.last_status = str(stats.get("return_status", ""))
        plan = Plan(
            np.asarray(u, dtype=np.float64).reshape(2, n_s, h).transpose(1, 0, 2),
            np.asarray(s, dtype=np.float64).reshape(self._n_slack_rows, h),
            np.asarray(lam, dtype=np.float64).reshape(-1),
            float(cost),
        )
        finite = all(np.all(np.isfinite(a)) for a in (plan.u, plan.slack, plan.lam_g))
        if not (stats.get("success", False) and finite and np.isfinite(plan.cost)):
            return None
        return plan

    def cold_start(
        self, seekers: NDArray[np.float64], est: NDArray[np.float64], sign: float = 1.0
    ) -> NDArray[np.float64]:
        """An initial guess ``(S, 2, H)`` of velocities (m/s) at 80 % speed for the seekers at
        ``seekers (S, 2)`` (or one seeker ``(2,)``: ``(1, 2, H)``): away from the nearest
        estimate when inside its stand-off circle (seeker ``i`` turned by ``2 pi i / S``, so
        that seekers at one point leave in different directions), else tangential around it
        (``sign`` +1 counter-clockwise on the map, -1 clockwise; seeker ``i`` at
        ``1 - 0.5 i / (S - 1)`` of that speed, so that seekers at one point draw apart)."""
        c = self.config
        points = np.atleast_2d(np.asarray(seekers, dtype=np.float64))
        n_s = len(points)
        guess = np.empty((n_s, 2, self.horizon))
        for i, x0 in enumerate(points):
            away = x0 - est[:, :2]
            nearest = int(np.argmin(np.linalg.norm(away, axis=-1)))
            radial = away[nearest]
            dist = float(np.linalg.norm(radial))
            radial = radial / dist if dist > 1e-6 else np.array([1.0, 0.0])
            if dist < self.standoff[nearest]:
                turn = 2.0 * np.pi * i / n_s
                cos, sin = np.cos(turn), np.sin(turn)
                direction = np.array(
                    [cos * radial[0] - sin * radial[1], sin * radial[0] + cos * radial[1]]
                )
                speed = 0.8 * c.seeker_speed
            else:  # slower down the team, so that seekers at one point draw apart
                direction = sign * np.array([-radial[1], radial[0]])
                speed = 0.8 * c.seeker_speed * (1.0 - 0.5 * i / max(n_s - 1, 1))
            guess[i] = (speed * direction)[:, None]
        return guess

    def planned_positions(self, seeker_index: int, start: Floats) -> NDArray[np.float64]:
        """Positions ``(H, 2)`` [n, e] of the last plan of ``seeker_index`` from ``start``."""
        if self._plan is None:
            raise ValueError("mpc planned_positions needs a plan: call plan(view) first")
        u = self._plan.u[seeker_index]
        return cast(
            "NDArray[np.float64]",
            np.asarray(start, dtype=np.float64)[:2] + self.config.dt * np.cumsum(u.T, axis=0),
        )

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        u = self.plan(view)
        return self.velocity_action(u[:, 0] / self.config.seeker_speed)
