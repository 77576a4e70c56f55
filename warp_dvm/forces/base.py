"""The pair force between swimmers, as a plug-in: a Warp function compiled into the one step
kernel, with its cutoff and its parameters.

Pair forces are summed in 64-bit fixed point: integer addition is associative, so the total
force on a swimmer does not depend on the order its neighbours are visited in. That order
changes with the cell sort, with the neighbour-list rebuild schedule and with the batching of
replicas; the results do not.
"""

from __future__ import annotations

import warp as wp

from ..param_structs import device_struct
from ..plugin_checks import PARAMS, PluginFunction, unimplemented

#: Fixed-point scale of the force sums: 2^32 units per unit force (resolution 2.3e-10,
#: range +-2.1e9, far beyond any force a resolved step can have: a swimmer that moved
#: dt F / gamma_T of more than sigma in one step stops the run as a numerical fault).
FORCE_SCALE = wp.constant(4294967296.0)
FORCE_SCALE_INV = wp.constant(1.0 / 4294967296.0)

vec3l = wp.types.vector(length=3, dtype=wp.int64)


@wp.func
def quantize_force(f: wp.vec3) -> vec3l:
    """A force in fixed point (see the module docstring)."""
    return vec3l(wp.int64(f[0] * FORCE_SCALE), wp.int64(f[1] * FORCE_SCALE), wp.int64(f[2] * FORCE_SCALE))


@wp.func
def dequantize_force(f: vec3l) -> wp.vec3:
    return wp.vec3(wp.float32(f[0]), wp.float32(f[1]), wp.float32(f[2])) * FORCE_SCALE_INV


class PairForce:
    """A pair force between swimmers (paper Eqs. 6-7 for the default WCA).

    A subclass sets:

    - ``key``: a short name (it names the compiled engine module);
    - ``Params``: a ``wp.struct`` of the force's device parameters, usually
      ``params_struct(Section)`` (:mod:`warp_dvm.param_structs`);
    - ``force``: a ``wp.func`` ``(d: wp.vec3, r2: float, params: Params) -> wp.vec3``, the force on
      swimmer i from swimmer j at separation d = r_i - r_j (minimum image), with r2 = |d|^2 below
      the cutoff squared; the step never calls it beyond the cutoff;
    - ``Section``: a dataclass of its config parameters (``interaction.params``), each field with
      its default and its checks (:func:`warp_dvm.rules.param`), or None;

    and implements ``cutoff(section)`` [sigma] (and ``device_params(config, section)`` where
    ``Params`` is not the section's fields). The cutoff sets the hash grid's cell width and the
    neighbour lists' reach.
    :data:`FUNCTIONS` declares the Warp functions as the engine calls them; a plug-in is checked
    against it as it loads.
    """

    #: ``force`` as the pair sum calls it.
    FUNCTIONS = (PluginFunction("force", (("d", wp.vec3), ("r2", float), ("params", PARAMS)), wp.vec3),)

    key: str = "force"
    Params: type
    force: object
    Section: type | None = None

    @unimplemented
    def cutoff(self, section) -> float:
        raise NotImplementedError

    def vanishes(self, section) -> bool:
        """Whether the force is zero at every distance with these parameters (WCA at epsilon = 0):
        the engine then builds no neighbour lists, as for ``interaction.enabled=false``."""
        return False

    def device_params(self, config, section):
        """The device parameters: ``Params`` filled from the section's fields of the same names
        (:func:`warp_dvm.param_structs.device_struct`); a plug-in whose device values are computed
        from its section says how."""
        return device_struct(self.Params, section)
