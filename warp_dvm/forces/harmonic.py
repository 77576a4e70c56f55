"""A soft harmonic repulsion: swimmers that may overlap at a finite energy cost (soft, deformable
organisms, or a cheaper stand-in for hard cores at a larger time step)."""

from dataclasses import dataclass

import warp as wp

from ..param_structs import params_struct
from ..rules import param, positive
from .base import PairForce


@dataclass
class HarmonicSection:
    """``interaction.params`` of ``interaction.kind=harmonic``."""

    #: Spring constant k [energy / sigma^2].
    stiffness: float = param(100.0, positive)
    #: Contact distance d [sigma]: the force acts for r < d.
    diameter: float = param(1.0, positive)


HarmonicParams = params_struct(HarmonicSection)


@wp.func
def harmonic_force(d: wp.vec3, r2: float, params: HarmonicParams) -> wp.vec3:
    """U = k / 2 (d_c - r)^2 for r < d_c, so F = k (d_c - r) d / r (zero at contact, finite at r = 0
    where the direction is taken as zero)."""
    r = wp.sqrt(r2)
    if r <= 0.0:
        return wp.vec3()
    return (params.stiffness * (params.diameter - r) / r) * d


class Harmonic(PairForce):
    """U = k / 2 (d - r)^2 for r < d (``interaction.params``: stiffness k, diameter d)."""

    key = "harmonic"
    Params = HarmonicParams
    force = harmonic_force
    Section = HarmonicSection

    def cutoff(self, section: HarmonicSection) -> float:
        return section.diameter
