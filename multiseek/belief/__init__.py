"""What the seekers believe about the targets: particle filters, the EKF, resamplers, grid
entropy; and the standalone filters (``ParticleFilter``, ``BearingEKF``)."""

from multiseek.belief.ekf import BearingEKF, EKFBelief
from multiseek.belief.filters import ParticleFilter
from multiseek.belief.particle import ParticleBelief

__all__ = ["BearingEKF", "EKFBelief", "ParticleBelief", "ParticleFilter"]
