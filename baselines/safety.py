"""Safety geometry shared by the planners and the shield: where each discrete action takes a
seeker, and how much of the belief lies within the safe distance along the way.

Positions are ``[n, e]`` metres, headings radians east of north; the particles are
``[n, e, vn, ve]`` (m, m/s), moved by their mean motion (``TargetMotionModel.predict_mean``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from multiseek.arrays import FloatArray, Floats
from multiseek.belief import grid
from multiseek.config import ScenarioConfig
from multiseek.views import BeliefView
from multiseek.world import dynamics
from multiseek.world.dynamics import DISCRETE_VELOCITIES, N_DISCRETE_ACTIONS
from multiseek.world.motion import TargetMotionModel

#: the way out's look-ahead (steps, each action held) and collision weight: greedy's escape
#: rule defaults, tuned on seeds 10,000+ (docs/team.md), and the shield's way out
ESCAPE_HORIZON = 5
ESCAPE_COLLISION_WEIGHT = 1.0
#: how far beyond the safe distance the stand-off term reaches (m): greedy's default
#: ``standoff_margin``, and the margin of the shield's way out
STANDOFF_MARGIN = 5.0


@dataclass(frozen=True)
class Prediction:
    """The belief predicted one step: particles ``(T, N, 4)`` (float32) and their weights
    normalised per target ``(T, N)``."""

    particles: NDArray[np.float32]
    weights: FloatArray


@dataclass(frozen=True)
class SafetyGeometry:
    """The scenario's kinematics and belief motion, with a stand-off radius (m): the radius
    of the stand-off term ``E_j[max(0, 1 - r / standoff_radius)]``."""

    config: ScenarioConfig
    standoff_radius: float
    #: the belief's target motion (the prediction of the particles)
    motion: TargetMotionModel = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "motion", TargetMotionModel.from_config(self.config))

    def candidate_poses(self, seeker: Floats) -> NDArray[np.float64]:
        """The pose ``[n, e, h]`` reached by each discrete action from ``seeker (3,)``:
        ``(13, 3)`` (the env's own kinematics: clipped to the area, heading kept on hold)."""
        start = np.broadcast_to(np.asarray(seeker, dtype=np.float64), (N_DISCRETE_ACTIONS, 1, 3))
        moved = dynamics.move_seekers(start, DISCRETE_VELOCITIES[:, None, :], self.config)
        return moved[:, 0]

    def predict(self, view: BeliefView) -> Prediction:
        """The view's belief predicted one step by its mean motion."""
        weights = np.asarray(view.weights, dtype=np.float64)
        return Prediction(
            self.motion.predict_mean(view.particles, self.config.dt),
            weights / weights.sum(axis=-1, keepdims=True),
        )

    def horizon_score(
        self, poses: FloatArray, belief: Prediction, horizon: int, collision_weight: float = 0.0
    ) -> FloatArray:
        """The stand-off term ``(S A, T)`` of each seeker's candidate poses ``(S, A, 3)`` (``A``
        the discrete actions, in order) against the ``belief`` predicted one step: ``E_j[max(0,
        1 - r / standoff_radius)]`` after one step, averaged over the steps ``1 .. horizon``
        when each action is held that long
        (the seekers move by the env's kinematics, the particles by their mean motion). A
        ``collision_weight`` adds that weight times the belief mass within the safe distance,
        ``E_j[r < safe_distance]``, at each step: the expected share of the steps inside."""
        c = self.config
        predicted, weights = belief.particles, belief.weights
        n_seekers, n_actions = poses.shape[:2]
        velocities = np.broadcast_to(DISCRETE_VELOCITIES[None, :, :], (n_seekers, n_actions, 2))
        velocities = velocities.reshape(n_seekers * n_actions, 1, 2)
        flat = poses.reshape(n_seekers * n_actions, 1, 3)
        total = np.zeros((n_seekers * n_actions, predicted.shape[0]))
        for step in range(horizon):
            if step > 0:
                flat = dynamics.move_seekers(flat, velocities, c)
                predicted = self.motion.predict_mean(predicted, c.dt)
            dist = np.hypot(
                predicted[None, :, :, 0] - flat[:, :, None, 0],
                predicted[None, :, :, 1] - flat[:, :, None, 1],
            )  # (S A, T, N)
            inside = np.maximum(0.0, 1.0 - dist / self.standoff_radius)
            if collision_weight:
                inside = inside + collision_weight * (dist < c.safe_distance)
            total = total + np.einsum("atn,tn->at", inside, weights)
        return total if horizon == 1 else total / horizon

    def way_out(
        self,
        poses: FloatArray,
        belief: Prediction,
        horizon: int = ESCAPE_HORIZON,
        collision_weight: float = ESCAPE_COLLISION_WEIGHT,
    ) -> int:
        """A trapped seeker's action: the index of its candidate pose of ``poses (13, 3)`` with
        the least ``horizon_score`` (stand-off term plus ``collision_weight`` times the
        collision mass over ``horizon`` steps, each action held), summed over targets."""
        score = self.horizon_score(poses[None], belief, horizon, collision_weight)
        return int(np.argmin(score.sum(axis=-1)))

    def mass_inside_along(
        self, seeker: FloatArray, velocities: FloatArray, belief: Prediction, horizon: int
    ) -> FloatArray:
        """The most belief mass within the safe distance (summed over targets) at any of the
        steps ``1 .. horizon`` for the seeker at ``seeker (3,)`` holding each velocity
        ``velocities (A, 2)`` (fractions of full speed; the env's kinematics), against the
        ``belief`` predicted one step (moved on by its mean motion): ``(A,)``."""
        c = self.config
        predicted, weights = belief.particles, belief.weights
        velocities = np.asarray(velocities, dtype=np.float64)[None]  # (1, A, 2)
        poses = np.broadcast_to(np.asarray(seeker, dtype=np.float64), (1, velocities.shape[1], 3))
        worst = np.zeros(velocities.shape[1])
        for step in range(horizon):
            if step > 0:
                predicted = self.motion.predict_mean(predicted, c.dt)
            poses = dynamics.move_seekers(poses, velocities, c)
            state = predicted.transpose(2, 0, 1)[:, None]  # (4, 1, T, N)
            mass = grid.mass_within(state, weights[None], poses, c.safe_distance)[0]
            worst = np.maximum(worst, mass.sum(axis=-1))
        return worst
