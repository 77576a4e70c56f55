"""The built-in analytic flows: a uniform current, horizontal currents sheared in depth (linear,
or a localized shear layer) and Taylor-Green cells in the vertical plane. Each is periodic in x
and y with the box; z is depth, positive downward, so u_z > 0 carries a swimmer down."""

import math
from dataclasses import dataclass
from typing import Optional

import warp as wp

from ..param_structs import device_struct, params_struct
from ..rules import ConfigError, at_least, finite, param, positive
from .base import Flow, FlowBounds, FlowSample, sample_from_gradient


def _depth(section, config, prefix: str) -> float:
    """The section's ``depth`` [sigma], mid-column when unset; it must lie in the column."""
    z0 = 0.5 * config.domain.lz if section.depth is None else section.depth
    if not 0.0 <= z0 <= config.domain.lz:
        raise ConfigError(f"{prefix}depth", f"must lie in the column [0, {config.domain.lz}], got {z0}")
    return z0


# ---------------------------------------------------------------------------- uniform
@dataclass
class UniformSection:
    """``flow.params`` of ``flow.kind=uniform``: the current u = (u_x, u_y, u_z) [sigma / tau_G]."""

    u_x: float = param(0.5, finite)
    u_y: float = param(0.0, finite)
    #: positive downward (a downwelling); the surface still stops swimmers at z = 0
    u_z: float = param(0.0, finite)


@wp.struct
class UniformParams:
    velocity: wp.vec3


@wp.func
def uniform_sample(r: wp.vec3, t: float, params: UniformParams) -> FlowSample:
    """u = U everywhere: no vorticity, no strain."""
    return sample_from_gradient(params.velocity, wp.mat33(0.0))


class Uniform(Flow):
    """A uniform current u = (u_x, u_y, u_z): it carries every swimmer alike and turns none. The
    neighbour lists move with its horizontal part, so it costs no list rebuilds."""

    key = "uniform"
    Params = UniformParams
    sample = uniform_sample
    Section = UniformSection

    def device_params(self, config, section: UniformSection) -> UniformParams:
        p = UniformParams()
        p.velocity = wp.vec3(section.u_x, section.u_y, section.u_z)
        return p

    def bounds(self, config, s: UniformSection) -> FlowBounds:
        return FlowBounds(max_speed=math.sqrt(s.u_x**2 + s.u_y**2 + s.u_z**2), frame_velocity=(s.u_x, s.u_y, 0.0),
                          speed_in_frame=abs(s.u_z), max_gradient=0.0)


# ---------------------------------------------------------------------------- linear shear
@dataclass
class LinearShearSection:
    """``flow.params`` of ``flow.kind=linear_shear``: u_x(z) = S (z - z0)."""

    #: S = du_x/dz [1 / tau_G]
    shear: float = param(0.01, finite)
    #: z0, the depth at rest [sigma]; null = mid-column
    depth: Optional[float] = param(None, finite)


LinearShearParams = params_struct(LinearShearSection)


@wp.func
def linear_shear_sample(r: wp.vec3, t: float, params: LinearShearParams) -> FlowSample:
    """u_x = S (z - z0): vorticity (0, S, 0), strain rate S / 2 (e_x e_z + e_z e_x)."""
    grad = wp.mat33(0.0)
    grad[0, 2] = params.shear
    return sample_from_gradient(wp.vec3(params.shear * (r[2] - params.depth), 0.0, 0.0), grad)


class LinearShear(Flow):
    """A horizontal current sheared uniformly in depth, u_x(z) = S (z - z0)."""

    key = "linear_shear"
    Params = LinearShearParams
    sample = linear_shear_sample
    Section = LinearShearSection

    def device_params(self, config, section: LinearShearSection) -> LinearShearParams:
        return device_struct(self.Params, section, depth=_depth(section, config, "flow.params."))

    def bounds(self, config, s: LinearShearSection) -> FlowBounds:
        z0 = _depth(s, config, "flow.params.")
        speed = abs(s.shear) * max(z0, config.domain.lz - z0)
        return FlowBounds(max_speed=speed, frame_velocity=(0.0, 0.0, 0.0), speed_in_frame=speed,
                          max_gradient=abs(s.shear))


# ---------------------------------------------------------------------------- shear layer
@dataclass
class ShearLayerSection:
    """``flow.params`` of ``flow.kind=shear_layer``: u_x(z) = S delta tanh((z - z0) / delta)."""

    #: the peak shear S = du_x/dz at z0 [1 / tau_G]
    shear: float = param(4.0, finite)
    #: z0, the depth of the layer [sigma]; null = mid-column
    depth: Optional[float] = param(None, finite)
    #: delta, its half-thickness [sigma]: the shear is S sech^2((z - z0) / delta)
    thickness: float = param(5.0, positive)


ShearLayerParams = params_struct(ShearLayerSection)


@wp.func
def shear_layer_velocity(z: float, shear: float, depth: float, thickness: float) -> float:
    """u_x(z) = S delta tanh((z - z0) / delta): a current that turns over across a layer."""
    return shear * thickness * wp.tanh((z - depth) / thickness)


@wp.func
def shear_layer_rate(z: float, shear: float, depth: float, thickness: float) -> float:
    """du_x/dz = S sech^2((z - z0) / delta) = S [1 - tanh^2((z - z0) / delta)]."""
    th = wp.tanh((z - depth) / thickness)
    return shear * (1.0 - th * th)


@wp.func
def shear_layer_sample(r: wp.vec3, t: float, params: ShearLayerParams) -> FlowSample:
    """u_x = S delta tanh((z - z0) / delta): vorticity (0, du_x/dz, 0), strain du_x/dz / 2 (e_x e_z + e_z e_x)."""
    grad = wp.mat33(0.0)
    grad[0, 2] = shear_layer_rate(r[2], params.shear, params.depth, params.thickness)
    return sample_from_gradient(wp.vec3(shear_layer_velocity(r[2], params.shear, params.depth, params.thickness),
                                        0.0, 0.0), grad)


class ShearLayer(Flow):
    """A localized shear layer, u_x(z) = S delta tanh((z - z0) / delta): shear S sech^2 peaking at
    z0, the current's two sides moving at -+S delta (Durham, Kessler and Stocker 2009 made one
    in a tank). Above S = 2 / tau_G gyrotactic swimmers tumble there."""

    key = "shear_layer"
    Params = ShearLayerParams
    sample = shear_layer_sample
    Section = ShearLayerSection

    def device_params(self, config, section: ShearLayerSection) -> ShearLayerParams:
        return device_struct(self.Params, section, depth=_depth(section, config, "flow.params."))

    def bounds(self, config, s: ShearLayerSection) -> FlowBounds:
        z0 = _depth(s, config, "flow.params.")
        speed = abs(s.shear) * s.thickness * math.tanh(max(z0, config.domain.lz - z0) / s.thickness)
        return FlowBounds(max_speed=speed, frame_velocity=(0.0, 0.0, 0.0), speed_in_frame=speed,
                          max_gradient=abs(s.shear))


# ---------------------------------------------------------------------------- Taylor-Green cells
@dataclass
class TaylorGreenSection:
    """``flow.params`` of ``flow.kind=taylor_green``: cells in the (x, z) plane,
    u_x = U sin(k_x x) cos(k_z z), u_z = -U (k_x / k_z) cos(k_x x) sin(k_z z)."""

    #: U [sigma / tau_G]
    speed: float = param(1.0, finite)
    #: periods across lx (two counter-rotating cells each): k_x = 2 pi cells_x / lx
    cells_x: int = param(1, at_least(1))
    #: the cells' height [sigma], k_z = pi / height; null = their width, lx / (2 cells_x)
    cell_height: Optional[float] = param(None, positive)


@wp.struct
class TaylorGreenParams:
    speed: float
    k_x: float
    k_z: float


@wp.func
def taylor_green_sample(r: wp.vec3, t: float, params: TaylorGreenParams) -> FlowSample:
    """u = U (sin(k_x x) cos(k_z z), 0, -(k_x / k_z) cos(k_x x) sin(k_z z)): divergence-free, no
    flow through the surface (u_z = 0 at z = 0), and its analytic gradient."""
    u, kx, kz = params.speed, params.k_x, params.k_z
    sx = wp.sin(kx * r[0])
    cx = wp.cos(kx * r[0])
    sz = wp.sin(kz * r[2])
    cz = wp.cos(kz * r[2])
    grad = wp.mat33(0.0)
    grad[0, 0] = u * kx * cx * cz
    grad[0, 2] = -u * kz * sx * sz
    grad[2, 0] = u * (kx * kx / kz) * sx * sz
    grad[2, 2] = -u * kx * cx * cz
    return sample_from_gradient(wp.vec3(u * sx * cz, 0.0, -u * (kx / kz) * cx * sz), grad)


class TaylorGreen(Flow):
    """Cellular (Taylor-Green) vortices in the vertical (x, z) plane, rows of counter-rotating
    cells down the column (a stand-in for Langmuir cells and convection)."""

    key = "taylor_green"
    Params = TaylorGreenParams
    sample = taylor_green_sample
    Section = TaylorGreenSection

    def wavenumbers(self, config, s: TaylorGreenSection) -> tuple:
        kx = 2.0 * math.pi * s.cells_x / config.domain.lx
        height = config.domain.lx / (2.0 * s.cells_x) if s.cell_height is None else s.cell_height
        return kx, math.pi / height

    def device_params(self, config, section: TaylorGreenSection) -> TaylorGreenParams:
        p = TaylorGreenParams()
        p.speed = section.speed
        p.k_x, p.k_z = self.wavenumbers(config, section)
        return p

    def bounds(self, config, s: TaylorGreenSection) -> FlowBounds:
        kx, kz = self.wavenumbers(config, s)
        u = abs(s.speed)
        # |u|^2 = U^2 [sin^2 a cos^2 b + r^2 cos^2 a sin^2 b], r = k_x / k_z; |grad u|^2 =
        # U^2 [2 k_x^2 cos^2 a cos^2 b + (k_z^2 + k_x^4 / k_z^2) sin^2 a sin^2 b]: each the larger of
        # its two coefficients, since the two squared products sum to at most 1 and reach it
        speed = u * max(1.0, kx / kz)
        gradient = u * math.sqrt(max(2.0 * kx**2, kz**2 + kx**4 / kz**2))
        return FlowBounds(max_speed=speed, frame_velocity=(0.0, 0.0, 0.0), speed_in_frame=speed,
                          max_gradient=gradient)
