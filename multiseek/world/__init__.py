"""What is true: the world state, its dynamics and the sensors, batch-first (leading dim B)."""

from multiseek.world.dynamics import (
    clip_norm,
    discrete_velocity,
    heading_of,
    initial_targets,
    move_seekers,
    move_targets,
    scripted_target_velocity,
)
from multiseek.world.motion import TargetMotionModel, reflect_at_walls
from multiseek.world.sensors import (
    BearingGeometry,
    BearingSensor,
    FovSensor,
    Sensor,
    bearing_of,
    make_sensor,
    wrap_2pi,
    wrap_pi,
)
from multiseek.world.state import WorldState

__all__ = [
    "BearingGeometry",
    "BearingSensor",
    "FovSensor",
    "Sensor",
    "TargetMotionModel",
    "WorldState",
    "bearing_of",
    "clip_norm",
    "discrete_velocity",
    "heading_of",
    "initial_targets",
    "make_sensor",
    "move_seekers",
    "move_targets",
    "reflect_at_walls",
    "scripted_target_velocity",
    "wrap_2pi",
    "wrap_pi",
]
