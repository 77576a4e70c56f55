"""Pair forces: ``interaction.kind`` names one of :data:`BUILTIN` or ``package.module:Name``."""

from ..plugins import load_plugin
from .base import PairForce, dequantize_force, quantize_force, vec3l
from .harmonic import Harmonic
from .wca import WCA, WCA_CUTOFF

BUILTIN = {"wca": WCA, "harmonic": Harmonic}


def resolve_force(kind: str) -> PairForce:
    """The pair force ``interaction.kind`` names."""
    return load_plugin("interaction.kind", kind, BUILTIN, PairForce)


__all__ = ["BUILTIN", "WCA", "WCA_CUTOFF", "Harmonic", "PairForce", "dequantize_force", "quantize_force",
           "resolve_force", "vec3l"]
