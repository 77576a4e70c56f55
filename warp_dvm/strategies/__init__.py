"""Swimming strategies: ``strategy.kind`` names one of :data:`BUILTIN` or ``package.module:Name``."""

from ..plugins import load_plugin
from .base import Strategy
from .paper import Paper
from .target_depth import TargetDepth

BUILTIN = {"paper": Paper, "target_depth": TargetDepth}


def resolve_strategy(kind: str) -> Strategy:
    """The strategy ``strategy.kind`` names."""
    return load_plugin("strategy.kind", kind, BUILTIN, Strategy)


__all__ = ["BUILTIN", "Paper", "Strategy", "TargetDepth", "resolve_strategy"]
