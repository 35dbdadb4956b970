"""The public batched core: everything a vector env or another backend builds on.

``Simulator`` steps ``B`` environments at once (arrays with a leading environment dimension);
``WorldState``, the sensors, the beliefs and the metrics are its parts.
"""

from multiseek.belief.particle import ParticleBelief
from multiseek.metrics import EpisodeMetrics, summarize
from multiseek.observations import (
    seeker_observation_space,
    seeker_observations,
    target_observation_space,
    target_observations,
)
from multiseek.sim import Belief, Simulator, StepResult, make_belief
from multiseek.world import BearingSensor, FovSensor, WorldState, make_sensor

__all__ = [
    "BearingSensor",
    "Belief",
    "EpisodeMetrics",
    "FovSensor",
    "ParticleBelief",
    "Simulator",
    "StepResult",
    "WorldState",
    "make_belief",
    "make_sensor",
    "seeker_observation_space",
    "seeker_observations",
    "summarize",
    "target_observation_space",
    "target_observations",
]
