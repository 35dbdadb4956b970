"""What the seekers believe about the targets: particle filters, the EKF and the UKF,
resamplers, grid entropy; and the standalone filters (``ParticleFilter``, ``BearingEKF``,
``BearingUKF``)."""

from multiseek.belief.ekf import BearingEKF, EKFBelief
from multiseek.belief.filters import ParticleFilter
from multiseek.belief.particle import ParticleBelief
from multiseek.belief.ukf import BearingUKF, UKFBelief

__all__ = [
    "BearingEKF",
    "BearingUKF",
    "EKFBelief",
    "ParticleBelief",
    "ParticleFilter",
    "UKFBelief",
]
