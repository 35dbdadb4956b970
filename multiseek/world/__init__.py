"""What is true: the world state, its dynamics and the sensors, batch-first (leading dim B)."""

from multiseek.world.dynamics import (
    clip_norm,
    discrete_velocity,
    initial_targets,
    move_seekers,
    move_targets,
    scripted_target_velocity,
)
from multiseek.world.sensors import BearingSensor, FovSensor, Sensor, make_sensor, wrap_2pi, wrap_pi
from multiseek.world.state import WorldState

__all__ = [
    "BearingSensor",
    "FovSensor",
    "Sensor",
    "WorldState",
    "clip_norm",
    "discrete_velocity",
    "initial_targets",
    "make_sensor",
    "move_seekers",
    "move_targets",
    "scripted_target_velocity",
    "wrap_2pi",
    "wrap_pi",
]
