"""Prototype: a safety shield around any seeker controller (issue 16, "safety in every episode").

``Shielded(inner, margin, spread_max)`` asks ``inner`` for the action, except when the belief
puts the asking seeker within ``safe_distance + margin`` metres of the estimated target
(``view.estimate``, predicted one step with its velocity) while the belief is localised (the
position spread ``|view.spread|`` under ``spread_max`` metres): then the seeker flies straight
away from the estimate at full speed (sliding along a wall in the way, as circle's escape
rule). It never needs the true target.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from baselines.base import Controller


class Shielded(Controller):
    name = "shielded"

    def __init__(self, inner: Controller, margin: float = 2.0, spread_max: float = 5.0) -> None:
        super().__init__(inner.config)
        self.inner = inner
        self.margin = float(margin)
        self.spread_max = float(spread_max)
        self.overrides = 0

    def reset(self, seed: int | None = None) -> None:
        self.inner.reset(seed)

    def act(self, observation: Any, view: Any) -> Any:
        c = self.config
        i = max(view.seeker_index, 0)
        me = np.asarray(view.seekers[i, :2], dtype=np.float64)
        best = None
        for j in range(len(view.estimate)):
            if float(np.hypot(*view.spread[j])) > self.spread_max:
                continue
            centre = view.estimate[j, :2] + c.dt * view.estimate[j, 2:]
            d = float(np.hypot(*(me - centre)))
            if d < c.safe_distance + self.margin and (best is None or d < best[0]):
                best = (d, centre)
        if best is None:
            return self.inner.act(observation, view)
        self.inner.act(observation, view)  # keep a team planner's per-step state in step
        self.overrides += 1
        away = me - best[1]
        u = away / best[0] if best[0] > 1e-6 else np.array([1.0, 0.0])
        reach = c.seeker_speed * c.dt
        blocked = ((me + u * reach < 0.0) & (u < 0)) | ((me + u * reach > c.area_size) & (u > 0))
        if not np.all(blocked):
            u = np.where(blocked, 0.0, u)
            return self.velocity_action(u / float(np.linalg.norm(u)))
        ways = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        ends = me + ways * reach
        inside = np.all((ends >= 0.0) & (ends <= c.area_size), axis=1)
        gaps = np.where(inside, np.hypot(*(ends - best[1]).T), -np.inf)
        return self.velocity_action(ways[int(np.argmax(gaps))])
