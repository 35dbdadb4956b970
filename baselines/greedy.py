"""``greedy``: the one-step expected-cost seeker (the paper's greedy baseline, SPEC 6).

For each of the 13 discrete actions (12 headings at full speed and hold) the controller scores
the expected cost of the next step, the negative of the SPEC 4 reward:

    cost(a) = E_z[ mean_j H_j(posterior | z, a) ] + collision_weight * sum_j C_j(a),

``H_j`` the entropy (nats) of target ``j``'s binned belief after the reading ``z`` taken from the
pose reached by ``a``, and ``C_j`` the belief mass of target ``j`` within ``safe_distance`` of that
pose. The particles are first predicted one step with their mean motion (``pos += vel dt``,
reflected at the walls). The expectation over readings is a Monte Carlo average over ``K``
readings, each drawn by picking a particle from the belief (the "true" target of that draw) and
adding the sensor's noise, from the controller's own generator. The same ``K`` particle draws
(and, for the bearing sensor, the same noise) serve all 13 actions, so that the actions are
compared on common random numbers.

All ``13 x K`` candidate updates go through the batched core at once: one ``(13 K)``-row batch
of seeker poses against the shared particles, one ``sensor.log_likelihood`` call, one
``grid.entropy`` call. Each seeker plans for its own reading only (the others' coming readings
are not anticipated). Positions are ``[n, e]`` metres, headings radians east of north.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.base import Controller, register
from multiseek.belief import grid
from multiseek.config import ScenarioConfig
from multiseek.views import BeliefView
from multiseek.world import dynamics
from multiseek.world.dynamics import DISCRETE_VELOCITIES, N_DISCRETE_ACTIONS
from multiseek.world.motion import TargetMotionModel
from multiseek.world.sensors import BearingSensor, Sensor


@register("greedy")
class Greedy(Controller):
    """Pick the action of least expected one-step cost (entropy plus collision penalty).

    ``samples`` is ``K``, the readings per action of the Monte Carlo expectation.
    """

    def __init__(self, config: ScenarioConfig, seed: int | None = None, samples: int = 16) -> None:
        super().__init__(config, seed)
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise ValueError(f"greedy samples must be a positive integer, got {samples!r}")
        self.samples = samples
        #: the belief's target motion (the prediction of the particles)
        self.motion = TargetMotionModel.from_config(config)
        #: the expected costs ``(13,)`` of the last decision
        self.last_costs: NDArray[np.float64] = np.zeros(N_DISCRETE_ACTIONS)

    def candidate_poses(self, seeker: NDArray[np.floating]) -> NDArray[np.float64]:
        """The pose ``[n, e, h]`` reached by each discrete action from ``seeker (3,)``:
        ``(13, 3)`` (the env's own kinematics: clipped to the area, heading kept on hold)."""
        start = np.broadcast_to(np.asarray(seeker, dtype=np.float64), (N_DISCRETE_ACTIONS, 1, 3))
        moved = dynamics.move_seekers(start, DISCRETE_VELOCITIES[:, None, :], self.config)
        return moved[:, 0]

    def action_costs(self, view: BeliefView) -> NDArray[np.float64]:
        """Expected cost of the next step for each of the 13 actions: ``(13,)``."""
        c = self.config
        k_samples = self.samples
        n_actions = N_DISCRETE_ACTIONS
        i = max(view.seeker_index, 0)
        poses = self.candidate_poses(view.seekers[i])  # (A, 3)
        predicted = self.motion.predict_mean(view.particles, c.dt)  # (T, N, 4) float32
        n_targets, n_particles = predicted.shape[:2]
        weights = np.asarray(view.weights, dtype=np.float64)
        weights = weights / weights.sum(axis=-1, keepdims=True)

        # K "true" targets per target filter, drawn from the belief (inverse CDF)
        cdf = np.cumsum(weights, axis=-1)
        u = self.rng.random((n_targets, k_samples)) * cdf[:, -1:]
        picks = np.stack([np.searchsorted(cdf[j], u[j]) for j in range(n_targets)])
        picks = np.minimum(picks, n_particles - 1)
        truths = predicted[np.arange(n_targets)[:, None], picks]  # (T, K, 4)

        # one batch row per (action, sample): seekers (A K, 1, 3), readings (A K, 1, T)
        seekers = np.repeat(poses, k_samples, axis=0)[:, None, :]
        truths_b = np.broadcast_to(
            truths.transpose(1, 0, 2)[None], (n_actions, k_samples, n_targets, 4)
        ).reshape(n_actions * k_samples, n_targets, 4)
        z = self._readings(view.sensor, seekers, truths_b, k_samples)

        ll = view.sensor.log_likelihood(z, seekers, predicted[None])  # (A K, T, N)
        with np.errstate(divide="ignore"):
            log_w = ll + np.log(weights).astype(ll.dtype)
        log_w -= log_w.max(axis=-1, keepdims=True)
        post = np.exp(log_w, out=log_w)
        post /= post.sum(axis=-1, keepdims=True)
        entropy = self._binned_entropy(predicted, post)  # (A K, T)
        info = entropy.reshape(n_actions, k_samples, n_targets).mean(axis=(1, 2))

        # collision penalty at each candidate pose: prior mass within safe_distance
        state = predicted.transpose(2, 0, 1)[:, None]  # (4, 1, T, N)
        mass = grid.mass_within(state, weights[None], poses[None], c.safe_distance)  # (1, A, T)
        collision = mass[0].sum(axis=-1)
        return np.asarray(info + c.collision_weight * collision, dtype=np.float64)

    def _binned_entropy(
        self, predicted: NDArray[np.floating], post: NDArray[np.floating]
    ) -> NDArray[np.float64]:
        """Entropy (nats) of the belief binned on the SPEC 3 grid, ``(R, T)``, for weights
        ``post (R, T, N)`` on the shared particles ``predicted (T, N, 4)``.

        The candidates share the particle positions and so their bins: the particles are
        binned once (``grid.bin_index``) and only the occupied bins are kept, so that all
        ``R`` masses come from one ``bincount`` over ``R x occupied`` bins and one
        ``grid.entropy_of_mass`` (the same figure as ``grid.entropy`` on each row: empty bins
        add nothing to ``-sum p log p``)."""
        c = self.config
        flat = grid.bin_index(predicted[..., :2], c.area_size, c.entropy_bins)  # (T, N)
        rows, n_targets, _ = post.shape
        compact = np.empty_like(flat)
        sizes = []
        offset = 0
        for j in range(n_targets):  # over targets, not candidates
            _, inverse = np.unique(flat[j], return_inverse=True)
            compact[j] = inverse.reshape(-1) + offset
            sizes.append(int(inverse.max()) + 1)
            offset += sizes[-1]
        index = (compact.reshape(1, -1) + offset * np.arange(rows)[:, None]).ravel()
        counted = np.bincount(index, weights=post.reshape(-1), minlength=rows * offset)
        mass: NDArray[np.float64] = np.asarray(counted, dtype=np.float64).reshape(rows, offset)
        if n_targets == 1:
            return grid.entropy_of_mass(mass)[:, None]
        bounds = np.cumsum([0, *sizes])
        return np.stack(
            [grid.entropy_of_mass(mass[:, bounds[j] : bounds[j + 1]]) for j in range(n_targets)],
            axis=-1,
        )

    def _readings(
        self,
        sensor: Sensor,
        seekers: NDArray[np.float64],
        truths: NDArray[np.floating],
        k_samples: int,
    ) -> NDArray[np.float64]:
        """Readings ``(A K, 1, T)`` of seekers ``(A K, 1, 3)`` at the drawn targets
        ``(A K, T, 4)``; the bearing sensor's noise is shared by the rows of one sample."""
        rows, n_targets = truths.shape[:2]
        if isinstance(sensor, BearingSensor):
            noise = self.rng.standard_normal((k_samples, n_targets))
            noise = np.tile(noise, (rows // k_samples, 1))[:, None, :]
            return sensor.readings_from_noise(seekers, truths, noise)
        return sensor.sample([self.rng] * rows, seekers, truths)

    def act(self, observation: NDArray[np.float32], view: BeliefView) -> Any:
        costs = self.action_costs(view)
        self.last_costs = costs
        best = int(np.argmin(costs))
        if self.config.action_mode == "discrete":
            return best
        return self.velocity_action(DISCRETE_VELOCITIES[best])
