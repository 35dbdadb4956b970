"""``greedy``: the one-step expected-cost team planner (the paper's greedy baseline, SPEC 6).

The ``S`` seekers' next actions are chosen jointly, once per step for the team (the first
seeker to ask at a step plans for all, the others are served their part). Each seeker has the
13 discrete actions (12 headings at full speed and hold); a joint action ``a = (a_1 .. a_S)``
is scored by the expected cost of the next step, the negative of the team's SPEC 4 reward plus
two safety terms:

    cost(a) = E_z[ mean_j H_j(posterior | z_1 .. z_S, a) ]
              + collision_weight * sum_i sum_j C_ij(a_i)
              + standoff_weight * sum_i sum_j E_j[ max(0, 1 - r_ij(a_i) / R) ]
              + separation_weight * sum_{i < l} max(0, 1 - |x_i(a_i) - x_l(a_l)| / min_separation),

``H_j`` the entropy (nats) of target ``j``'s binned belief after all ``S`` readings ``z_i``
taken from the poses reached by ``a``, ``C_ij`` the belief mass of target ``j`` within
``safe_distance`` of seeker ``i``'s pose, ``r_ij`` the distance (m) of that pose to target
``j``'s particles (the expectation ``E_j`` over its belief) and ``R = safe_distance +
standoff_margin``. The collision mass alone is flat once a seeker is deep inside the safe
distance (every one-step action still ends inside it), so the stand-off term, linear in the
distance, keeps telling the actions apart there and the seeker leaves; the separation term
keeps the seekers apart (they all start at one point). With ``standoff_horizon = H > 1`` the
stand-off term is the mean of that expectation over the steps ``1 .. H`` with each action held
(the seekers moved by the env's kinematics, the particles by their mean motion): in a corner
that a target walks into, every one-step move out passes near it and holding wins the one-step
cost, while a few steps ahead the way out along the wall is the clear one.

The escape rule: where every one of a seeker's 13 actions ends with more than ``escape_mass``
of the belief within the safe distance, the one-step costs no longer tell the ways out apart
(the collision mass is flat, and the entropy term pays for staying near the target, where the
bearings change fastest), so that seeker takes the action of least stand-off term plus
``escape_collision_weight`` times the collision mass (the expected share of the steps spent
inside) over the steps ``1 .. escape_horizon`` (each action held, as above), and the team is
planned around it. The stand-off term alone, averaged over the steps, would trade steps
inside now for distance later (a sideways way out from a target that moves the seeker's way).
A belief still spread over the area (the prior, before the first readings) never triggers it:
there no way is known to be out. ``escape_mass = 1`` turns the rule off. The settings were
chosen on seeds 10,000+ (docs/team.md, "Greedy's escape rule";
``benchmarks/results/greedy_escape/``): of horizons 1, 3 and 5, five steps see past a target
that walks into the seeker's corner.

The particles are first predicted one step with their mean motion (``TargetMotionModel``). The
expectation over readings is a Monte Carlo average over ``K`` readings, each drawn by picking a
particle from the belief (the "true" target of that draw) and adding the sensor's noise, from
the controller's own generator. The same ``K`` particle draws (and, for the bearing sensor,
the same noise per seeker) serve all actions, so that they are compared on common random
numbers. The log-likelihood of each seeker's reading is computed once per (action, sample) in
one batched ``sensor.log_likelihood`` call (``(13 K)`` rows per seeker); a joint action's
posterior adds the seekers' terms. With ``13^S K <= exact_rows`` the joint actions are all
scored (exact: two seekers at the default ``K`` = 16); beyond, by coordinate descent (seeker by
seeker against the choices before it, then rounds of each seeker's 13 actions against all the
others' current choice, until no seeker changes, at most ``sweeps`` rounds). Positions are
``[n, e]`` metres, headings radians east of north.
"""

from __future__ import annotations

import itertools
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from baselines import base
from baselines.base import NON_NEGATIVE, POSITIVE, POSITIVE_INTEGER, Controller, register
from baselines.safety import (
    ESCAPE_COLLISION_WEIGHT,
    ESCAPE_HORIZON,
    STANDOFF_MARGIN,
    Prediction,
    SafetyGeometry,
)
from multiseek.arrays import Floats
from multiseek.belief import grid
from multiseek.config import ScenarioConfig
from multiseek.views import BeliefView
from multiseek.world.dynamics import DISCRETE_VELOCITIES, N_DISCRETE_ACTIONS
from multiseek.world.sensors import BearingSensor, Sensor


@register("greedy")
class Greedy(Controller):
    """Pick the team's joint action of least expected one-step cost (entropy plus collision,
    stand-off and separation penalties).

    ``samples`` is ``K``, the readings per action of the Monte Carlo expectation.
    """

    def __init__(
        self,
        config: ScenarioConfig,
        seed: int | None = None,
        samples: int = 16,
        standoff_weight: float = 1.0,
        standoff_margin: float = STANDOFF_MARGIN,
        separation_weight: float = 1.0,
        min_separation: float = 10.0,
        exact_rows: int = 4096,
        sweeps: int = 2,
        standoff_horizon: int = 1,
        escape_mass: float = 0.5,
        escape_horizon: int = ESCAPE_HORIZON,
        escape_collision_weight: float = ESCAPE_COLLISION_WEIGHT,
    ) -> None:
        super().__init__(config, seed)
        self.check_parameters(
            POSITIVE_INTEGER,
            samples=samples,
            sweeps=sweeps,
            exact_rows=exact_rows,
            standoff_horizon=standoff_horizon,
            escape_horizon=escape_horizon,
        )
        self.check_parameters(base.UNIT_INTERVAL, escape_mass=escape_mass)
        self.check_parameters(
            NON_NEGATIVE,
            standoff_weight=standoff_weight,
            standoff_margin=standoff_margin,
            separation_weight=separation_weight,
            escape_collision_weight=escape_collision_weight,
        )
        self.check_parameters(POSITIVE, min_separation=min_separation)
        self.samples = samples
        self.standoff_weight = float(standoff_weight)
        self.standoff_radius = config.safe_distance + float(standoff_margin)
        self.separation_weight = float(separation_weight)
        self.min_separation = float(min_separation)
        self.exact_rows = exact_rows
        self.sweeps = sweeps
        self.standoff_horizon = standoff_horizon
        self.escape_mass = float(escape_mass)
        self.escape_horizon = escape_horizon
        self.escape_collision_weight = float(escape_collision_weight)
        #: the safety geometry of the stand-off term and the escape rule
        self.safety = SafetyGeometry(config, self.standoff_radius)
        #: the belief's target motion (the prediction of the particles)
        self.motion = self.safety.motion
        #: the expected team costs ``(S, 13)`` of the last decision: row ``i`` over seeker
        #: ``i``'s actions with the others at their chosen actions
        self.team_costs: NDArray[np.float64] = np.zeros((config.n_seekers, N_DISCRETE_ACTIONS))
        #: the chosen joint action ``(S,)`` of the last decision
        self.joint_action: NDArray[np.intp] = np.full(config.n_seekers, -1)
        #: the seekers that the escape rule moved in the last decision ``(S,)``
        self.escaping: NDArray[np.bool_] = np.zeros(config.n_seekers, dtype=bool)
        self._key: tuple[int, bytes, bytes] | None = None

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self._key = None

    def candidate_poses(self, seeker: Floats) -> NDArray[np.float64]:
        """The pose ``[n, e, h]`` reached by each discrete action from ``seeker (3,)``:
        ``(13, 3)`` (``SafetyGeometry.candidate_poses``)."""
        return self.safety.candidate_poses(seeker)

    def action_costs(self, view: BeliefView) -> NDArray[np.float64]:
        """Expected team cost of the next step over the asking seeker's 13 actions, the others
        at their actions of the joint plan: ``(13,)``."""
        self.plan(view)
        return cast("NDArray[np.float64]", self.team_costs[max(view.seeker_index, 0)])

    def plan(self, view: BeliefView) -> NDArray[np.intp]:
        """The team's joint action ``(S,)`` for the state of ``view``, planned once per step."""
        key = (view.step, np.asarray(view.seekers).tobytes(), np.asarray(view.estimate).tobytes())
        if key != self._key:
            self.joint_action, self.team_costs = self._plan_team(view)
            self._key = key
        return self.joint_action

    # ----------------------------------------------------------------- the team's costs
    def _plan_team(self, view: BeliefView) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        """The joint action ``(S,)`` and the team costs ``(S, 13)`` (see ``team_costs``)."""
        c = self.config
        k_samples = self.samples
        n_actions = N_DISCRETE_ACTIONS
        n_seekers = len(view.seekers)
        poses = np.stack([self.candidate_poses(x) for x in view.seekers])  # (S, A, 3)
        one_step = self.safety.predict(view)
        predicted, weights = one_step.particles, one_step.weights  # (T, N, 4) float32, (T, N)
        n_targets, n_particles = predicted.shape[:2]
        # the particles of each target sorted by grid bin (the costs do not depend on their
        # order): every candidate's binned entropy is then one reduceat
        order, bins = self._bins(predicted)
        predicted = np.take_along_axis(predicted, order[..., None], axis=1)
        weights = np.take_along_axis(weights, order, axis=-1)

        # K "true" targets per target filter, drawn from the belief (inverse CDF)
        cdf = np.cumsum(weights, axis=-1)
        u = self.rng.random((n_targets, k_samples)) * cdf[:, -1:]
        picks = np.stack([np.searchsorted(cdf[j], u[j]) for j in range(n_targets)])
        picks = np.minimum(picks, n_particles - 1)
        truths = predicted[np.arange(n_targets)[:, None], picks]  # (T, K, 4)
        truths_b = np.broadcast_to(
            truths.transpose(1, 0, 2)[None], (n_actions, k_samples, n_targets, 4)
        ).reshape(n_actions * k_samples, n_targets, 4)

        # each seeker's reading per (action, sample): log-likelihoods (S, A K, T, N)
        noise = None
        if isinstance(view.sensor, BearingSensor):
            noise = self.rng.standard_normal((n_seekers, k_samples, n_targets))
        own_ll = []
        for i in range(n_seekers):
            rows = np.repeat(poses[i], k_samples, axis=0)[:, None, :]  # (A K, 1, 3)
            z = self._readings(view.sensor, rows, truths_b, None if noise is None else noise[i])
            own_ll.append(view.sensor.log_likelihood(z, rows, predicted[None]))
        with np.errstate(divide="ignore"):
            log_prior = np.log(weights)

        # the seekers' own penalties at each candidate pose (S, A): collision mass, stand-off
        state = predicted.transpose(2, 0, 1)[:, None]  # (4, 1, T, N)
        flat = poses.reshape(1, n_seekers * n_actions, 3)
        mass = grid.mass_within(state, weights[None], flat, c.safe_distance)[0]  # (S A, T)
        belief = Prediction(predicted, weights)
        standoff = self.safety.horizon_score(poses, belief, self.standoff_horizon)  # (S A, T)
        collision = mass.sum(axis=-1)  # (S A,): summed over targets
        own = c.collision_weight * collision + self.standoff_weight * standoff.sum(-1)
        own = own.reshape(n_seekers, n_actions)
        # the escape rule: a trapped seeker keeps only its way out
        self.escaping = self._trapped(collision.reshape(n_seekers, n_actions))
        for seeker in np.nonzero(self.escaping)[0]:
            way_out = self._way_out(poses[seeker], belief)
            own[seeker, np.arange(n_actions) != way_out] = np.inf

        def costs_of(i: int, fixed: dict[int, int]) -> NDArray[np.float64]:
            """Team costs ``(13,)`` over seeker ``i``'s actions, the seekers in ``fixed``
            at their actions (the rest not reading)."""
            ll = own_ll[i]
            if fixed:  # (A K, T, N): add the fixed seekers' terms of each sample
                by_action = ll.reshape(n_actions, k_samples, *ll.shape[1:])
                for other, action in fixed.items():
                    rows = slice(action * k_samples, (action + 1) * k_samples)
                    by_action = by_action + own_ll[other][rows]
                ll = by_action.reshape(ll.shape)
            info = self._expected_entropy(predicted, ll, log_prior, bins, n_actions, k_samples)
            cost = info + own[i]
            for other, action in fixed.items():
                cost = cost + own[other, action]
                gap = np.hypot(*(poses[i, :, :2] - poses[other, action, :2]).T)
                cost = cost + self.separation_weight * np.maximum(
                    0.0, 1.0 - gap / self.min_separation
                )
            return np.asarray(cost, dtype=np.float64)

        if n_seekers == 1:
            costs = costs_of(0, {})
            return np.array([int(np.argmin(costs))]), costs[None]
        if n_actions**n_seekers * k_samples <= self.exact_rows:
            return self._exact(n_seekers, costs_of)
        return self._coordinate_descent(n_seekers, costs_of)

    def _trapped(self, mass: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Which seekers ``(S,)`` the escape rule moves: those whose every candidate pose has
        more than ``escape_mass`` of the belief within the safe distance (``mass (S, A)``,
        summed over targets); none with ``escape_mass = 1``."""
        if self.escape_mass >= 1.0:  # the rule off (a mass summed in floats may pass 1)
            return np.zeros(mass.shape[0], dtype=bool)
        return np.asarray(mass.min(axis=1) > self.escape_mass)

    def _way_out(self, poses: NDArray[np.float64], belief: Prediction) -> int:
        """A trapped seeker's action (``SafetyGeometry.way_out`` over ``escape_horizon`` steps
        with ``escape_collision_weight``) among its candidate poses ``poses (A, 3)``."""
        return self.safety.way_out(poses, belief, self.escape_horizon, self.escape_collision_weight)

    def _exact(self, n_seekers: int, costs_of: Any) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        """Every joint action scored: the best and its team costs ``(S, 13)``."""
        n_actions = N_DISCRETE_ACTIONS
        last = n_seekers - 1
        table = np.empty((n_actions,) * n_seekers)
        for head in itertools.product(range(n_actions), repeat=last):
            table[head] = costs_of(last, dict(enumerate(head)))
        best = np.array(np.unravel_index(int(np.argmin(table)), table.shape), dtype=np.intp)
        rows = []
        for i in range(n_seekers):
            index: list[Any] = list(best)
            index[i] = slice(None)
            rows.append(table[tuple(index)])
        return best, np.stack(rows)

    def _coordinate_descent(
        self, n_seekers: int, costs_of: Any
    ) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        """Seeker by seeker, each best against the choices made before it (the first alone),
        then rounds in which each in turn is best against all the others' choice, until none
        changes (at most ``sweeps`` rounds): the joint action and its team costs."""
        actions = np.zeros(n_seekers, dtype=np.intp)
        for i in range(n_seekers):
            actions[i] = int(np.argmin(costs_of(i, {o: int(actions[o]) for o in range(i)})))
        costs = np.zeros((n_seekers, N_DISCRETE_ACTIONS))
        for _ in range(self.sweeps):
            changed = False
            for i in range(n_seekers):
                others = {o: int(actions[o]) for o in range(n_seekers) if o != i}
                costs[i] = costs_of(i, others)
                best = int(np.argmin(costs[i]))
                changed |= best != actions[i]
                actions[i] = best
            if not changed:
                break
        return actions, costs

    def _expected_entropy(
        self,
        predicted: Floats,
        ll: Floats,
        log_prior: Floats,
        bins: list[NDArray[np.intp]],
        n_actions: int,
        k_samples: int,
    ) -> NDArray[np.float64]:
        """Mean over samples and targets of the posterior entropy for log-likelihoods
        ``ll (A K, T, N)``: ``(A,)`` nats."""
        n_targets = predicted.shape[0]
        log_w = ll + log_prior.astype(ll.dtype)
        log_w -= log_w.max(axis=-1, keepdims=True)
        post = np.exp(log_w, out=log_w)
        post /= post.sum(axis=-1, keepdims=True)
        entropy = self._binned_entropy(predicted, post, bins)  # (A K, T)
        return np.asarray(
            entropy.reshape(n_actions, k_samples, n_targets).mean(axis=(1, 2)), dtype=np.float64
        )

    def _bins(self, predicted: Floats) -> tuple[NDArray[np.intp], list[NDArray[np.intp]]]:
        """The particles ``predicted (T, N, 4)`` of each target sorted by their SPEC 3 grid bin
        (``grid.bin_index``): the order ``(T, N)`` and, per target, the first sorted position
        of each occupied bin ``(U_j,)``."""
        c = self.config
        flat = grid.bin_index(predicted[..., :2], c.area_size, c.entropy_bins)  # (T, N)
        order = np.argsort(flat, axis=-1, kind="stable")
        ordered = np.take_along_axis(flat, order, axis=-1)
        starts = [np.concatenate([[0], np.nonzero(np.diff(row))[0] + 1]) for row in ordered]
        return order, starts

    def _binned_entropy(
        self, predicted: Floats, post: Floats, starts: list[NDArray[np.intp]] | None = None
    ) -> NDArray[np.float64]:
        """Entropy (nats) of the belief binned on the SPEC 3 grid, ``(R, T)``, for weights
        ``post (R, T, N)`` on the shared particles ``predicted (T, N, 4)``.

        The candidates share the particle positions and so their bins. With ``starts`` (from
        ``_bins``) the particles are already sorted by bin and ``starts[j]`` marks target
        ``j``'s bins; with None they are sorted here. Only the occupied bins are summed (one
        ``np.add.reduceat`` in ``post``'s dtype), and ``grid.entropy_of_mass`` of those
        masses is the same figure as ``grid.entropy`` on each row: empty bins add nothing to
        ``-sum p log p``."""
        if starts is None:
            order, starts = self._bins(predicted)
            post = np.take_along_axis(post, order[None], axis=-1)
        columns = [
            grid.entropy_of_mass(np.add.reduceat(post[:, j], first, axis=-1))
            for j, first in enumerate(starts)
        ]
        return np.stack(columns, axis=-1)

    def _readings(
        self,
        sensor: Sensor,
        seekers: NDArray[np.float64],
        truths: Floats,
        noise: NDArray[np.float64] | None,
    ) -> NDArray[np.float64]:
        """Readings ``(A K, 1, T)`` of one seeker's candidate poses ``(A K, 1, 3)`` at the
        drawn targets ``(A K, T, 4)``; the bearing sensor's ``noise (K, T)`` is shared by the
        rows of one sample (None: other sensors draw their own)."""
        rows = truths.shape[0]
        if isinstance(sensor, BearingSensor) and noise is not None:
            tiled = np.tile(noise, (rows // noise.shape[0], 1))[:, None, :]
            return sensor.readings_from_noise(seekers, truths, tiled)
        return sensor.sample([self.rng] * rows, seekers, truths)

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        best = int(self.plan(view)[max(view.seeker_index, 0)])
        if self.config.action_mode == "discrete":
            return best
        return self.velocity_action(DISCRETE_VELOCITIES[best])
