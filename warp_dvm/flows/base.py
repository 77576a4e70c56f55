"""A background flow, as a plug-in: the velocity u(r, t) of the water, its vorticity and its
strain rate at a point, as a Warp function compiled into the one step kernel, with the bounds on
them that the engine needs, declared once.

In a flow a swimmer moves as (Pedley and Kessler 1992, Jeffery 1922)

    dr/dt = u(r, t) + u0 p + F / gamma_T + w up
    dp/dt = (1/2) omega x p + G [E p - (p . E p) p] + (up - (up . p) p) / tau_G + noise

omega = curl u the vorticity, E = (grad u + grad u^T) / 2 the strain rate and G the shape factor
(0 for spheres). The step evaluates the flow where the swimmer is at the start of the step, as
it does the strategy (Euler-Maruyama).
"""

from dataclasses import dataclass

import warp as wp

from ..param_structs import device_struct
from ..plugin_checks import PARAMS, PluginFunction, unimplemented


@wp.struct
class FlowSample:
    """The flow at one point and time: what a swimmer there is carried and turned by."""

    velocity: wp.vec3  # u(r, t) [sigma / tau_G]
    vorticity: wp.vec3  # omega = curl u [1 / tau_G]
    strain_rate: wp.mat33  # E = (grad u + grad u^T) / 2 [1 / tau_G]


@wp.func
def vorticity_of(grad: wp.mat33) -> wp.vec3:
    """omega = curl u from the velocity gradient grad[i, j] = du_i / dx_j:
    (du_z/dy - du_y/dz, du_x/dz - du_z/dx, du_y/dx - du_x/dy)."""
    return wp.vec3(grad[2, 1] - grad[1, 2], grad[0, 2] - grad[2, 0], grad[1, 0] - grad[0, 1])


@wp.func
def strain_rate_of(grad: wp.mat33) -> wp.mat33:
    """E = (grad u + grad u^T) / 2, the symmetric part of the velocity gradient."""
    return 0.5 * (grad + wp.transpose(grad))


@wp.func
def sample_from_gradient(velocity: wp.vec3, grad: wp.mat33) -> FlowSample:
    """The FlowSample of a velocity and its gradient grad[i, j] = du_i / dx_j."""
    s = FlowSample()
    s.velocity = velocity
    s.vorticity = vorticity_of(grad)
    s.strain_rate = strain_rate_of(grad)
    return s


@wp.func
def vorticity_rotation(p: wp.vec3, vorticity: wp.vec3) -> wp.vec3:
    """dp/dt = (1/2) omega x p: the flow's local rotation turns p at half the vorticity (Jeffery)."""
    return 0.5 * wp.cross(vorticity, p)


@wp.func
def strain_alignment(p: wp.vec3, strain_rate: wp.mat33, shape_factor: float) -> wp.vec3:
    """dp/dt = G [E p - (p . E p) p]: the strain rate turns an elongated swimmer (G > 0) toward
    its stretching axis, a flattened one (G < 0) away from it; nothing for a sphere (G = 0)."""
    ep = strain_rate * p
    return shape_factor * (ep - wp.dot(p, ep) * p)


@wp.func
def flow_reorientation(p: wp.vec3, here: FlowSample, shape_factor: float) -> wp.vec3:
    """The flow's part of dp/dt: (1/2) omega x p + G [E p - (p . E p) p] (Pedley and Kessler)."""
    return vorticity_rotation(p, here.vorticity) + strain_alignment(p, here.strain_rate, shape_factor)


@wp.func
def flow_time(step: int, dt: float) -> float:
    """t = step dt [tau_G], taken in float64 before the float32 the flow gets."""
    return wp.float32(wp.float64(step) * wp.float64(dt))


@wp.func
def frame_offset(frame_velocity: wp.vec3, dt: float, steps: int) -> wp.vec3:
    """How far the neighbour lists' frame has drifted in ``steps`` steps: V steps dt."""
    return frame_velocity * (float(steps) * dt)


@dataclass(frozen=True)
class FlowBounds:
    """What the engine and the config's checks need to know of a flow over the column, on the host.

    The neighbour lists move with ``frame_velocity`` (a constant current shared by every swimmer
    of a pair changes no separation), so a swimmer's displacement budget counts only the flow's
    speed in that frame, ``speed_in_frame``.
    """

    max_speed: float  # max |u| over the column [sigma / tau_G]
    frame_velocity: tuple  # (ux, uy, uz) of the lists' frame [sigma / tau_G]
    speed_in_frame: float  # max |u - frame_velocity| [sigma / tau_G]
    max_gradient: float  # max |grad u| (Frobenius norm) [1 / tau_G]


class Flow:
    """A background flow (``flow.kind``).

    A subclass sets:

    - ``key``: a short name (it names the compiled engine module);
    - ``Params``: a ``wp.struct`` of its device parameters;
    - ``sample``: a ``wp.func`` ``(r: wp.vec3, t: float, params: Params) -> FlowSample``, the
      velocity, vorticity and strain rate at position r (x, y in the box, z depth, positive down)
      and time t [tau_G]. The flow must be periodic in x and y with the box's sides;
    - ``Section``: a dataclass of its config parameters (``flow.params``), each field with its
      default and its checks (:func:`warp_dvm.rules.param`), or None;

    and implements ``bounds(config, section) -> FlowBounds`` (and ``device_params(config, section)
    -> Params`` where ``Params`` is not the section's fields, :mod:`warp_dvm.param_structs`). The
    bounds are declared once and used for the displacement budgets of the neighbour lists, the
    fault check and the checks of the time step; a test samples ``sample`` over the column and
    checks them.
    :data:`FUNCTIONS` declares the Warp functions as the engine calls them; a plug-in is checked
    against it as it loads.
    """

    #: ``sample`` as the step and the flow's samples call it.
    FUNCTIONS = (PluginFunction("sample", (("r", wp.vec3), ("t", float), ("params", PARAMS)), FlowSample),)

    key: str = "flow"
    Params: type
    sample: object
    Section: type | None = None

    def device_params(self, config, section):
        """The device parameters: ``Params`` filled from the section's fields of the same names
        (:func:`warp_dvm.param_structs.device_struct`); a plug-in whose device values are computed
        from its section says how."""
        return device_struct(self.Params, section)

    @unimplemented
    def bounds(self, config, section) -> FlowBounds:
        raise NotImplementedError

    def describe(self, config, section) -> dict:
        """What a run's store records of the flow beyond its config (JSON values)."""
        return {}

    def device_bytes(self, config, section) -> int:
        """Bytes of the Warp arrays ``device_params`` allocates (the memory estimate counts them
        before any is made); an analytic flow holds none."""
        return 0


@wp.struct
class NoFlowParams:
    """The step's flow argument where there is no flow (``flow.kind=none``): never read."""

    unused: int
