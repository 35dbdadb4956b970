"""Actions (SPEC 5): the spaces, the checks that name the agent, and the one converter between
actions and velocities.

``discrete``: ``Discrete(13)``; ``k < 12`` flies at full speed on heading ``k * 30 deg`` east of
north, ``12`` holds. ``continuous``: ``Box(-1, 1, (2,), float32)``, the velocity ``[north, east]``
as a fraction of full speed.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from multiseek.arrays import Floats
from multiseek.world.dynamics import DISCRETE_VELOCITIES, HOLD_ACTION, N_DISCRETE_ACTIONS


def action_space(mode: str) -> spaces.Space[Any]:
    """The action space of an agent in ``mode`` (``discrete`` or ``continuous``)."""
    if mode == "discrete":
        return spaces.Discrete(N_DISCRETE_ACTIONS)
    return spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)


def discrete_action_index(agent: str, action: Any) -> int:
    """The index ``k`` of a discrete action, or a ValueError naming the agent and the value."""
    if type(action) is int:  # the common case, without numpy
        k = action
    else:
        arr = np.asarray(action)
        # an int or an integer scalar (numpy's, or a 0-d array), as Discrete.contains takes it
        if arr.ndim != 0 or arr.dtype.kind not in "iu" or isinstance(action, bool):
            raise ValueError(
                f"action of {agent!r} must be an integer in [0, {N_DISCRETE_ACTIONS}), "
                f"got {action!r}"
            )
        k = int(arr.reshape(()))
    if not 0 <= k < N_DISCRETE_ACTIONS:
        raise ValueError(
            f"action of {agent!r} must be in [0, {N_DISCRETE_ACTIONS}), got {action!r}"
        )
    return k


def parse_action(agent: str, action: Any, mode: str) -> NDArray[np.float64]:
    """The velocity fraction ``(2,)`` [north, east] of one agent's action, or a ValueError
    naming the agent and the value."""
    if mode == "discrete":
        return cast(
            "NDArray[np.float64]", DISCRETE_VELOCITIES[discrete_action_index(agent, action)].copy()
        )
    try:
        raw = np.asarray(action)
    except (TypeError, ValueError) as err:
        raise ValueError(f"action of {agent!r} must be 2 numbers, got {action!r}") from err
    if raw.dtype.kind not in "iuf":  # strings, booleans and objects are not velocities
        raise ValueError(f"action of {agent!r} must be 2 numbers, got {action!r}")
    arr = raw.astype(np.float64)
    if arr.shape != (2,):
        raise ValueError(f"action of {agent!r} must have shape (2,), got {arr.shape}: {action!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"action of {agent!r} must be finite, got {arr.tolist()}")
    if np.any(np.abs(arr) > 1.0):
        raise ValueError(f"action of {agent!r} must lie in [-1, 1], got {arr.tolist()}")
    return arr


def velocity_to_action(u_fraction: Floats, mode: str) -> Any:
    """A velocity ``[north, east]`` (fraction of full speed) as an action of ``mode``: itself
    (norm clipped to 1, float32) or the nearest of the 12 headings (hold when the velocity is
    under half speed)."""
    u = np.asarray(u_fraction, dtype=np.float64)
    norm = float(np.linalg.norm(u))
    if mode == "continuous":
        return (u / max(norm, 1.0)).astype(np.float32)
    if norm < 0.5:
        return HOLD_ACTION
    return int(np.argmax(DISCRETE_VELOCITIES[:12] @ (u / norm)))
