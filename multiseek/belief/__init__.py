"""What the seekers believe about the targets: particle filters, resamplers, grid entropy."""

from multiseek.belief.particle import ParticleBelief

__all__ = ["ParticleBelief"]
