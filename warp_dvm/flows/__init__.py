"""Background flows: ``flow.kind`` names one of :data:`BUILTIN` or ``package.module:Name``
(docs/species_and_flow.md). ``none``, the default, compiles no flow into the step at all."""

from dataclasses import dataclass

from ..plugins import load_plugin, plugin_section
from ..rules import ConfigError
from .analytic import LinearShear, ShearLayer, TaylorGreen, Uniform
from .base import Flow, FlowBounds, FlowSample, NoFlowParams, flow_reorientation, sample_from_gradient
from .gridded import Gridded

BUILTIN = {"uniform": Uniform, "linear_shear": LinearShear, "shear_layer": ShearLayer, "taylor_green": TaylorGreen,
           "gridded": Gridded}
#: ``flow.kind`` of still water.
NO_FLOW = "none"


@dataclass(frozen=True)
class ResolvedFlow:
    """The flow a config names, its checked parameter section and its bounds over the column."""

    flow: Flow
    section: object
    bounds: FlowBounds

    def device_params(self, config):
        """The flow's device parameters (made on the current Warp device)."""
        return self.flow.device_params(config, self.section)

    def device_bytes(self, config) -> int:
        """Bytes of the Warp arrays of the flow's device parameters."""
        return self.flow.device_bytes(config, self.section)

    def describe(self, config) -> dict:
        """What a run's store records of the flow: its kind, bounds and the flow's own record."""
        b = self.bounds
        return {"kind": config.flow.kind, "max_speed": b.max_speed, "frame_velocity": list(b.frame_velocity),
                "speed_in_frame": b.speed_in_frame, "max_gradient": b.max_gradient,
                **self.flow.describe(config, self.section)}


def resolve_flow(kind: str) -> Flow:
    """The flow ``flow.kind`` names (not ``none``)."""
    return load_plugin("flow.kind", kind, {NO_FLOW: None, **BUILTIN}, Flow)


def resolved_flow(config) -> ResolvedFlow | None:
    """Resolve and check ``flow.kind`` and ``flow.params`` of ``config``; None for still water."""
    if config.flow.kind == NO_FLOW:
        if config.flow.params:
            raise ConfigError(f"flow.params.{next(iter(config.flow.params))}", "flow.kind=none takes no flow.params")
        return None
    flow = resolve_flow(config.flow.kind)
    section = plugin_section(flow, config.flow.params, "flow.params")
    if hasattr(flow, "check"):
        flow.check(config, section)
    return ResolvedFlow(flow, section, flow.bounds(config, section))


__all__ = ["BUILTIN", "NO_FLOW", "Flow", "FlowBounds", "FlowSample", "Gridded", "LinearShear", "NoFlowParams",
           "ResolvedFlow", "ShearLayer", "TaylorGreen", "Uniform", "flow_reorientation", "resolve_flow",
           "resolved_flow", "sample_from_gradient"]
