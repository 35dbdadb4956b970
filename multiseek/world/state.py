"""WorldState: the true state of a batch of ``B`` environments.

Seekers ``(B, S, 3)`` as ``[n, e, h]`` (metres, metres, radians east of north in ``[0, 2 pi]``,
as ``dynamics.heading_of`` gives);
targets ``(B, T, 4)`` as ``[n, e, vn, ve]`` (metres, m/s); scripted waypoints ``(B, T, 2)``;
the step count ``(B,)``; the index of each environment's scripted target motion in
``ScenarioConfig.episode_motions()`` ``(B,)`` (0 without a mixture).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass
class WorldState:
    """The true state of a batch of ``B`` environments (metres, seconds, radians; ``[north,
    east]`` order, ``n`` and ``e`` in ``[0, area_size]``).

    ``seekers (B, S, 3)``: ``[n, e, h]``, ``h`` the heading in radians east of north in
    ``[0, 2 pi]`` (``dynamics.heading_of``); ``targets (B, T, 4)``: ``[n, e, vn, ve]``
    (metres, m/s); ``waypoints (B, T, 2)``: the scripted motion's two slots per target (a
    waypoint ``[n, e]`` for ``waypoints``; other motions keep their own state there, see
    ``dynamics.initial_targets``);
    ``step (B,)``: the step count; ``motion (B,)``: the index of each environment's scripted
    target motion in ``ScenarioConfig.episode_motions()`` (0 without a mixture).
    """

    seekers: NDArray[np.float64]
    targets: NDArray[np.float64]
    waypoints: NDArray[np.float64]
    step: NDArray[np.int64]
    motion: NDArray[np.int64]

    @classmethod
    def empty(cls, batch: int, n_seekers: int, n_targets: int) -> WorldState:
        return cls(
            seekers=np.zeros((batch, n_seekers, 3)),
            targets=np.zeros((batch, n_targets, 4)),
            waypoints=np.zeros((batch, n_targets, 2)),
            step=np.zeros(batch, dtype=np.int64),
            motion=np.zeros(batch, dtype=np.int64),
        )

    @property
    def batch_size(self) -> int:
        return int(self.seekers.shape[0])

    def copy(self) -> WorldState:
        return WorldState(
            self.seekers.copy(),
            self.targets.copy(),
            self.waypoints.copy(),
            self.step.copy(),
            self.motion.copy(),
        )
