"""``mpc``: a receding-horizon seeker on CasADi ``Opti`` + Ipopt (SPEC 6).

Each decision plans ``horizon`` velocities ``u_1 .. u_H`` (m/s, ``[north, east]``, norm at
most ``seeker_speed``) for the asking seeker, flies the first and re-plans at the next step.
Positions follow ``x_k = x_0 + dt * (u_1 + ... + u_k)`` and must stay inside the area. Target
``j`` is predicted from the filter's estimate with constant velocity, ``p_jk = n_j + k dt v_j``.

The objective is the D-optimal design of the bearings the plan will take:

    maximise  sum_j log det( J_j + sum_k H_jk^T H_jk / sigma^2 ),
    H_jk = d beta / d [n, e] = [-de, dn] / r^2   at  (dn, de) = p_jk - x_k,  r = |p_jk - x_k|,

with ``H^T H / sigma^2`` the sensor's ``BearingSensor.information_terms``, the one formula
evaluated here on CasADi symbols,

``J_j`` the prior information of target ``j``: the inverse of the filter's position covariance
(m^-2) plus the information the other seekers gather over the horizon if they hold their
positions (so that several seekers spread their lines of sight). A stand-off constraint keeps
``r_jk >= safe_distance + margin + uncertainty_scale * sigma_j`` (``sigma_j`` the largest
position standard deviation of the belief, metres). It is written with a penalised slack (an
exact L1 penalty) so that a start inside the stand-off circle is still feasible and the plan
leaves it as fast as it can; away from such starts the slack is zero and the constraint holds
exactly.

The problem is built once (``Opti`` with parameters for the state, turned into CasADi functions
with ``expand=True``) and re-solved every step, warm-started from the previous plan and its
multipliers shifted by one step. The objective has a local optimum per direction of travel
around the target, so on the first step, every ``restart_every`` steps and whenever the warm
solve fails it is also solved from an orbit in the other direction (both directions on the
first step), and the cheaper plan wins. Ipopt stops at a loose tolerance (``tol`` 1e-3): the
plan is re-made every step, and tighter solves measured no better tracking. When every solve fails
(Ipopt not converging within ``max_iter`` / ``max_cpu_time``, or a solver error) the seeker
flies the shifted previous plan; ``fallbacks`` counts these per episode.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from baselines.base import Controller, register
from multiseek.config import ScenarioConfig
from multiseek.views import BeliefView
from multiseek.world.sensors import BearingSensor

#: added to the squared range (m^2) of the symbolic information (smooth at a zero range)
MIN_RANGE_SQ = 1e-6


@dataclass
class Plan:
    """A solution: velocities ``u (2, H)`` m/s, slacks ``slack (T, H)``, the constraint
    multipliers ``lam_g`` and the cost."""

    u: NDArray[np.float64]
    slack: NDArray[np.float64]
    lam_g: NDArray[np.float64]
    cost: float = float("inf")


@register("mpc")
class MPC(Controller):
    """Receding-horizon bearing-information maximiser with a stand-off constraint."""

    def __init__(
        self,
        config: ScenarioConfig,
        seed: int | None = None,
        horizon: int = 8,
        margin: float = 5.0,
        uncertainty_scale: float = 1.0,
        max_standoff: float = 40.0,
        max_iter: int = 60,
        max_cpu_time: float = 0.1,
        restart_every: int = 3,
        slack_weight: float = 100.0,
        effort_weight: float = 1e-3,
        ipopt_options: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(config, seed)
        for name, value in (("horizon", horizon), ("restart_every", restart_every)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"mpc {name} must be a positive integer, got {value!r}")
        numbers: dict[str, float] = {
            "margin": margin,
            "uncertainty_scale": uncertainty_scale,
            "max_iter": max_iter,
            "slack_weight": slack_weight,
            "effort_weight": effort_weight,
        }
        for name, number in numbers.items():
            if not (np.isfinite(number) and number >= 0):
                raise ValueError(f"mpc {name} must be finite and >= 0, got {number!r}")
        if not max_cpu_time > 0:
            raise ValueError(f"mpc max_cpu_time must be positive, got {max_cpu_time!r}")
        if not max_standoff >= config.safe_distance + margin:
            raise ValueError(
                f"mpc max_standoff must be at least safe_distance + margin, got {max_standoff!r}"
            )
        self.horizon = horizon
        self.margin = float(margin)
        self.uncertainty_scale = float(uncertainty_scale)
        self.max_standoff = float(max_standoff)
        self.max_iter = int(max_iter)
        self.max_cpu_time = float(max_cpu_time)
        self.restart_every = restart_every
        self.slack_weight = float(slack_weight)
        self.effort_weight = float(effort_weight)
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
        self._plans: dict[int, Plan] = {}  # by seeker index
        self._counts: dict[int, int] = {}  # decisions per seeker index in this episode
        #: the bearing sensor whose information the plan maximises
        self.sensor = BearingSensor(config.bearing_sigma)
        self._cold, self._warm = self._build()

    # ----------------------------------------------------------------- the problem
    def _build(self) -> tuple[ca.Function, ca.Function]:
        """The parametric NLP as two functions (cold start, primal-dual warm start)
        ``(x0, p, v, J, R, U, S, lam_g) -> (U, S, cost, lam_g)``: seeker position ``x0 (2,)``,
        target estimates ``p (2, T)`` and velocities ``v (2, T)`` (m, m/s), prior information
        ``J (3, T)`` as ``[J_nn, J_ne, J_ee]`` (m^-2), stand-off radii ``R (1, T)`` (m), and the
        initial guesses of the velocities ``U (2, H)``, slacks ``S (T, H)`` and multipliers."""
        c = self.config
        h, t = self.horizon, c.n_targets
        dt, speed, area = c.dt, c.seeker_speed, c.area_size
        opti = ca.Opti()
        u = opti.variable(2, h)
        slack = opti.variable(t, h)
        x0 = opti.parameter(2)
        p = opti.parameter(2, t)
        v = opti.parameter(2, t)
        prior = opti.parameter(3, t)
        standoff = opti.parameter(1, t)
        info = [[prior[0, j], prior[1, j], prior[2, j]] for j in range(t)]
        pos = x0
        # constraint rows, step by step: speed, 2 area bounds, T stand-offs, T slack signs
        for k in range(h):
            pos = pos + dt * u[:, k]
            opti.subject_to(ca.sumsqr(u[:, k]) <= speed**2)
            opti.subject_to(opti.bounded(0.0, pos, area))
            for j in range(t):
                d = p[:, j] + (k + 1) * dt * v[:, j] - pos
                r2 = ca.sumsqr(d) + MIN_RANGE_SQ
                i_nn, i_ne, i_ee = self.sensor.information_terms(d[0], d[1], r2)
                info[j][0] = info[j][0] + i_nn
                info[j][1] = info[j][1] + i_ne
                info[j][2] = info[j][2] + i_ee
                opti.subject_to(r2 / standoff[0, j] ** 2 >= 1.0 - slack[j, k])
            opti.subject_to(slack[:, k] >= 0.0)
        self._rows_per_step = 3 + 2 * t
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
            "max_cpu_time": self.max_cpu_time,
            "tol": 1e-3,
            "acceptable_tol": 1e-2,
            "acceptable_iter": 1,
        }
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
        self._plans.clear()
        self._counts.clear()
        self.fallbacks = 0
        self.decisions = 0
        self.solves = 0

    def prior_information(self, view: BeliefView) -> NDArray[np.float64]:
        """``J (T, 2, 2)`` m^-2: the inverse position covariance of each target's filter plus
        the bearing information the other seekers collect over the horizon if they hold."""
        c = self.config
        cov = np.asarray(view.covariance[:, :2, :2], dtype=np.float64)
        info = np.asarray(np.linalg.inv(cov + 1e-6 * np.eye(2)), dtype=np.float64)
        others = [s for s in range(len(view.seekers)) if s != max(view.seeker_index, 0)]
        if others:
            steps = np.arange(1, self.horizon + 1)[:, None, None] * c.dt
            targets = view.estimate[None, :, :2] + steps * view.estimate[None, :, 2:]  # (H,T,2)
            seekers = view.seekers[None, None, others]  # (1, 1, O, 3)
            # (T, H O) readings: the sensor's Fisher information summed over them
            points = np.moveaxis(targets, 1, 0)[:, :, None, :]  # (T, H, 1, 2)
            seen = np.broadcast_shapes(points.shape[:-1], seekers.shape[1:-1])  # (T, H, O)
            flat_points = np.broadcast_to(points, (*seen, 2)).reshape(seen[0], -1, 2)
            flat_seekers = np.broadcast_to(seekers[0], (*seen, 3)).reshape(seen[0], -1, 3)
            info += self.sensor.fisher_information(flat_seekers, flat_points, summed=True)
        return info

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
    def plan(self, view: BeliefView) -> NDArray[np.float64]:
        """Solve for the asking seeker and return its plan ``(2, H)`` of velocities (m/s)."""
        c = self.config
        i = max(view.seeker_index, 0)
        x0 = np.asarray(view.seekers[i, :2], dtype=np.float64)
        est = np.asarray(view.estimate, dtype=np.float64)
        info = self.prior_information(view)
        prior = np.stack([info[:, 0, 0], info[:, 0, 1], info[:, 1, 1]])  # (3, T)
        self.standoff = self.standoff_radius(view)
        args = (x0, est[:, :2].T, est[:, 2:].T, prior, self.standoff[None])
        previous = self._plans.get(i)
        shifted = self.shifted(previous) if previous is not None else None
        statuses: list[str] = []
        best: Plan | None = None
        signs: tuple[float, ...] = (1.0, -1.0)
        if shifted is not None:
            best = self._solve(self._warm, args, shifted)
            statuses.append(self.last_status)
            # restart in the other direction around the target than the warm plan's
            signs = (-self.orbit_direction(x0, est, shifted.u[:, 0]),)
        count = self._counts.get(i, 0)
        self._counts[i] = count + 1
        if best is None or shifted is None or count % self.restart_every == 0:
            n_g = self._rows_per_step * self.horizon
            zeros_s, zeros_g = np.zeros((c.n_targets, self.horizon)), np.zeros(n_g)
            for sign in signs:
                guess = Plan(self.cold_start(x0, est, sign), zeros_s, zeros_g)
                result = self._solve(self._cold, args, guess)
                statuses.append(self.last_status)
                if result is not None and (best is None or result.cost < best.cost):
                    best = result
        self.decisions += 1
        if best is None:
            self.fallbacks += 1
            self.last_status = "failed: " + "; ".join(statuses)
            if shifted is None:
                zeros_s = np.zeros((c.n_targets, self.horizon))
                n_g = self._rows_per_step * self.horizon
                shifted = Plan(self.cold_start(x0, est), zeros_s, np.zeros(n_g))
            best = shifted
        self._plans[i] = best
        return best.u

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
            np.concatenate([plan.u[:, 1:], plan.u[:, -1:]], axis=1),
            np.concatenate([plan.slack[:, 1:], plan.slack[:, -1:]], axis=1),
            np.concatenate([lam[1:], lam[-1:]], axis=0).reshape(-1),
        )

    def _solve(self, solver: ca.Function, args: tuple[Any, ...], guess: Plan) -> Plan | None:
        """One Ipopt call from ``guess``: the solution, or None on failure (``last_status``
        says why)."""
        self.solves += 1
        try:
            u, s, cost, lam = solver(*args, guess.u, guess.slack, guess.lam_g)
            stats = solver.stats()
        except RuntimeError as err:
            self.last_status = f"error: {str(err).splitlines()[0][:120]}"
            return None
        self.last_status = str(stats.get("return_status", ""))
        plan = Plan(
            np.asarray(u, dtype=np.float64).reshape(2, self.horizon),
            np.asarray(s, dtype=np.float64).reshape(self.config.n_targets, self.horizon),
            np.asarray(lam, dtype=np.float64).reshape(-1),
            float(cost),
        )
        finite = all(np.all(np.isfinite(a)) for a in (plan.u, plan.slack, plan.lam_g))
        if not (stats.get("success", False) and finite and np.isfinite(plan.cost)):
            return None
        return plan

    def cold_start(
        self, x0: NDArray[np.float64], est: NDArray[np.float64], sign: float = 1.0
    ) -> NDArray[np.float64]:
        """An initial guess ``(2, H)`` of velocities (m/s) at 80 % speed: away from the nearest
        estimate when inside its stand-off circle, else tangential around it (``sign`` +1
        counter-clockwise on the map, -1 clockwise)."""
        c = self.config
        away = x0 - est[:, :2]
        nearest = int(np.argmin(np.linalg.norm(away, axis=-1)))
        radial = away[nearest]
        dist = float(np.linalg.norm(radial))
        radial = radial / dist if dist > 1e-6 else np.array([1.0, 0.0])
        tangent = sign * np.array([-radial[1], radial[0]])
        direction = radial if dist < self.standoff[nearest] else tangent
        return np.tile((0.8 * c.seeker_speed * direction)[:, None], (1, self.horizon))

    def planned_positions(self, seeker_index: int, start: NDArray[np.floating]) -> NDArray:
        """Positions ``(H, 2)`` [n, e] of the last plan of ``seeker_index`` from ``start``."""
        u = self._plans[seeker_index].u
        return np.asarray(start, dtype=np.float64)[:2] + self.config.dt * np.cumsum(u.T, axis=0)

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        u = self.plan(view)
        return self.velocity_action(u[:, 0] / self.config.seeker_speed)
