"""What a controller may see: ``BeliefView``, a read-only view of one environment's seekers
and belief (never the true targets), built from the batched Simulator.

Shapes are of one environment: seekers ``(S, 3)`` ``[n, e, h]`` (metres, radians east of north),
particles ``(T, N, 4)`` ``[n, e, vn, ve]`` (metres, m/s).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, TypeVar

import numpy as np
from numpy.typing import NDArray

from multiseek.config import ScenarioConfig
from multiseek.sim import Simulator
from multiseek.world.sensors import Sensor

if TYPE_CHECKING:
    _Scalar = TypeVar("_Scalar", bound=np.generic)


@dataclass(frozen=True)
class BeliefView:
    """What a controller may see of one environment: the seekers (fully observable) and the
    belief (read-only arrays), never the true targets. Shapes: ``seekers (S, 3)``,
    ``particles (T, N, 4)``, ``weights (T, N)``, ``estimate (T, 4)``, ``covariance (T, 4, 4)``,
    ``spread (T, 2)`` (position standard deviation, metres), ``entropy (T,)`` (nats),
    ``collision (S, T)`` (belief mass within ``safe_distance`` of each seeker);
    ``seeker_index`` is the index of the asking seeker (or -1)."""

    config: ScenarioConfig
    sensor: Sensor
    seeker_index: int
    seekers: NDArray[np.float64]
    particles: NDArray[np.float32]
    weights: NDArray[np.float64]
    estimate: NDArray[np.float64]
    covariance: NDArray[np.float64]
    spread: NDArray[np.float64]
    entropy: NDArray[np.float64]
    collision: NDArray[np.float64]
    step: int


def read_only(x: NDArray[_Scalar]) -> NDArray[_Scalar]:
    view = x.view()
    view.flags.writeable = False
    return view


def belief_view(sim: Simulator, env: int = 0, seeker_index: int = -1) -> BeliefView:
    """The view of environment ``env`` of ``sim`` for seeker ``seeker_index`` (-1: no seeker)."""
    belief = sim.belief
    return BeliefView(
        config=sim.config,
        sensor=sim.sensor,
        seeker_index=seeker_index,
        seekers=read_only(sim.state.seekers[env]),
        particles=read_only(belief.particles[env]),
        weights=read_only(np.broadcast_to(belief.weights[env], belief.particles.shape[1:3])),
        estimate=read_only(belief.estimate()[env]),
        covariance=read_only(belief.covariance()[env]),
        spread=read_only(belief.spread()[env]),
        entropy=read_only(sim.entropy[env]),
        collision=read_only(sim.collision[env]),
        step=int(sim.state.step[env]),
    )
