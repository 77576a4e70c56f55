"""A swimming strategy, as a plug-in: the vertical swimming velocity of a swimmer as a Warp
function compiled into the one step kernel, with its largest speed defined once.

The step gives a strategy what it knows of a swimmer at one step: its depth z [sigma], its
phenotype w_down,i [sigma / tau_G] and the light it senses (:class:`~warp_dvm.light.LocalLight`:
I, dI/dt, the isolume, the target depth z_*(t), the time of day). The strategy returns w, the
vertical swimming velocity, **positive upward** (z is depth, positive downward).
"""

from __future__ import annotations

import math

from ..light import LocalLight
from ..param_structs import device_struct
from ..plugin_checks import PARAMS, PluginFunction


class Strategy:
    """A swimming strategy (paper Eq. 3 for the default :class:`~warp_dvm.strategies.paper.Paper`).

    A subclass sets:

    - ``key``: a short name (it names the compiled engine module);
    - ``Params``: a ``wp.struct`` of its device parameters (one per parameter set of a batch),
      usually ``params_struct(Section)`` (:mod:`warp_dvm.param_structs`);
    - ``velocity``: a ``wp.func`` ``(z: float, w_down: float, light: LocalLight, params: Params)
      -> float``, w positive upward;
    - ``top_speed``: a ``wp.func`` ``(w_down: float, params: Params) -> float``, the largest |w| a
      swimmer of phenotype w_down can reach. The engine uses this one function on the device (each
      swimmer's displacement budget) and on the host (the largest budget, the time step's bound),
      so the neighbour lists stay correct; :func:`warp_dvm.testing.check_top_speed` samples
      ``velocity`` and checks the bound;
    - ``Section``: a dataclass of its config parameters (``strategy.params``), each field with its
      default and its checks (``param(1.0, positive)``, :mod:`warp_dvm.rules`), or None;

    and, where ``Params`` is not the section's fields, implements ``device_params(config, section)
    -> Params``.
    :data:`FUNCTIONS` declares the Warp functions as the engine calls them; a plug-in is checked
    against it as it loads.
    """

    #: ``velocity`` and ``top_speed`` as the step and the displacement budgets call them.
    FUNCTIONS = (
        PluginFunction("velocity", (("z", float), ("w_down", float), ("light", LocalLight), ("params", PARAMS)),
                       float),
        PluginFunction("top_speed", (("w_down", float), ("params", PARAMS)), float),
    )

    key: str = "strategy"
    Params: type
    velocity: object
    top_speed: object
    Section: type | None = None

    def device_params(self, config, section):
        """The device parameters: ``Params`` filled from the section's fields of the same names
        (:func:`warp_dvm.param_structs.device_struct`); a plug-in whose device values are computed
        from its section says how."""
        return device_struct(self.Params, section)

    def night_velocity(self, config, params, w_down: float) -> float:
        """w of a swimmer just below the niche H in the dark (no light: I = dI/dt = 0, z_* = H),
        evaluated on the host: what the floating line of the phase diagram balances."""
        light = LocalLight()
        light.intensity = light.rate = 0.0
        light.k_d = config.k_d
        light.isolume = config.light.i_star * config.light.i0
        light.z_iso = -math.inf
        light.z_star = config.strategy.h
        light.time_of_day = 0.75
        return float(self.velocity(float(config.strategy.h) + 1.0, float(w_down), light, params))

    def host_top_speed(self, w_down: float, params) -> float:
        """``top_speed`` evaluated on the host (Warp runs a ``wp.func`` in Python, in float64),
        rounded up a little, so that float32 budgets on the device never exceed it."""
        return math.nextafter(float(self.top_speed(float(w_down), params)), math.inf) * (1.0 + 1e-6)
