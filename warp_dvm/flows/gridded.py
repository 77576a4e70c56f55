"""A gridded flow: u, v, w read with xarray from a Zarr store or a NetCDF file (an ocean model's
output, a measured field, a DNS), interpolated trilinearly on the device, periodic in x and y.

The file holds ``u``, ``v`` and ``w`` (names configurable) on ``(z, y, x)`` or
``(time, z, y, x)``, with 1-D coordinates of those names. Its grid and units are checked on load
and anything the engine cannot use is refused with a one-line error naming what is wrong:

- x and y evenly spaced, and periodic with the box: n dx = lx (the point at lx is not repeated);
  a side of one point is a field uniform along it;
- z evenly spaced, with a ``positive`` attribute (``down``: depth, as in the simulation; ``up``:
  height, CF's convention, then depth = -z and the downward velocity is -w), covering the column
  [0, lz];
- time, where present, evenly spaced and increasing; before the first and after the last time
  the field holds still at them;
- units on every coordinate and velocity: ``sigma``, ``tau_G`` and ``sigma/tau_G`` as they are,
  or SI (``m``, ``cm``, ``mm``, ``m/s``, ``cm/s``, ``mm/s``, ``s``, ``hours``, ``days``, also
  ``... since DATE``) with ``flow.params.sigma_m`` (the swimmer diameter in metres) and
  ``flow.params.tau_g_s`` (tau_G in seconds);
- every value finite (a land mask's NaN must be filled first).

Trilinear interpolation is exact for a field linear in each coordinate within a cell, is
continuous, and keeps |u| within its largest node value; its error is at most h^2/8 |u''| for
the velocity and h/2 |u''| for the gradient (h the spacing), which the tests check.
"""

import hashlib
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import warp as wp

from ..rules import ConfigError, param, positive
from .base import Flow, FlowBounds, FlowSample, sample_from_gradient

#: Relative tolerance on the evenness of a grid's spacing and on its periodic span.
GRID_TOLERANCE = 1e-4

_LENGTHS = {"sigma": None, "m": 1.0, "metre": 1.0, "metres": 1.0, "meter": 1.0, "meters": 1.0, "cm": 1e-2,
            "mm": 1e-3, "km": 1e3}
_TIMES = {"tau_g": None, "s": 1.0, "sec": 1.0, "second": 1.0, "seconds": 1.0, "min": 60.0, "minutes": 60.0,
          "h": 3600.0, "hour": 3600.0, "hours": 3600.0, "d": 86400.0, "day": 86400.0, "days": 86400.0}


@dataclass
class GriddedSection:
    """``flow.params`` of ``flow.kind=gridded``."""

    #: A Zarr store (a folder, or a path ending in .zarr) or a NetCDF file.
    path: str = ""
    #: The names of the velocity components in the file (x, y and z, the last along the z
    #: coordinate's ``positive`` direction).
    u: str = "u"
    v: str = "v"
    w: str = "w"
    #: The swimmer diameter sigma in metres, for a file in SI units.
    sigma_m: Optional[float] = param(None, positive)
    #: tau_G in seconds, for a file in SI units.
    tau_g_s: Optional[float] = param(None, positive)

    def validate(self, prefix: str) -> None:
        if not self.path or self.path == "???":  # (Hydra's mark of a value still to give)
            raise ConfigError(f"{prefix}path", "a gridded flow needs the path of a Zarr store or a NetCDF file")


@dataclass
class GriddedField:
    """A checked field in simulation units: velocity (time, z, y, x, 3) float32 on depth levels."""

    velocity: np.ndarray
    origin: tuple  # (x0, y0, z0) [sigma]
    spacing: tuple  # (dx, dy, dz) [sigma]
    t0: float  # [tau_G]
    dt: float  # [tau_G]; 0 for one time
    digest: str  # sha256 of the velocity, for the store's record


def _unit(name: str, attrs: dict, table: dict, section, what: str) -> float:
    """The factor that turns values of ``name`` into simulation units."""
    units = attrs.get("units")
    if units is None:
        raise ConfigError("flow.params.path", f"{name} has no units attribute ({what})")
    text = str(units).strip()
    head = text.split(" since ")[0].strip().lower()
    if head not in table:
        raise ConfigError("flow.params.path", f"{name} has units {text!r}, not {what}")
    factor = table[head]
    if factor is None:
        return 1.0
    key = "sigma_m" if table is _LENGTHS else "tau_g_s"
    scale = getattr(section, key)
    if scale is None:
        what = "the swimmer diameter sigma in metres" if key == "sigma_m" else "tau_G in seconds"
        raise ConfigError(f"flow.params.{key}", f"{name} is in {text!r}: give {what}")
    return factor / scale


def _velocity_unit(name: str, attrs: dict, section) -> float:
    units = attrs.get("units")
    what = "sigma/tau_G, m/s, cm/s or mm/s"
    if units is None:
        raise ConfigError("flow.params.path", f"{name} has no units attribute ({what})")
    text = re.sub(r"\s+", " ", str(units).strip().lower())
    if text in ("sigma/tau_g", "sigma tau_g-1", "sigma tau_g^-1"):
        return 1.0
    match = re.fullmatch(r"(m|cm|mm)(?:/s| s-1| s\^-1)", text)
    if not match:
        raise ConfigError("flow.params.path", f"{name} has units {units!r}, not {what}")
    if section.sigma_m is None or section.tau_g_s is None:
        missing = "sigma_m" if section.sigma_m is None else "tau_g_s"
        raise ConfigError(f"flow.params.{missing}", f"{name} is in {units!r}: give sigma in metres (sigma_m) "
                                                    f"and tau_G in seconds (tau_g_s)")
    return _LENGTHS[match.group(1)] / section.sigma_m * section.tau_g_s


def _even(name: str, values: np.ndarray) -> float:
    """The spacing of an evenly spaced, increasing coordinate."""
    step = np.diff(values)
    if not (step > 0).all():
        raise ConfigError("flow.params.path", f"{name} must increase strictly")
    spacing = (values[-1] - values[0]) / (len(values) - 1)
    if np.abs(step - spacing).max() > GRID_TOLERANCE * spacing:
        raise ConfigError("flow.params.path", f"{name} is not evenly spaced (steps {step.min():.6g} to "
                                              f"{step.max():.6g}): regrid it first")
    return float(spacing)


def _periodic(name: str, values: np.ndarray, side: float, key: str) -> tuple:
    """(origin, spacing) of a coordinate periodic with the box side ``side``."""
    if len(values) == 1:
        return float(values[0]), side  # uniform along it
    spacing = _even(name, values)
    if abs(len(values) * spacing - side) > GRID_TOLERANCE * side:
        raise ConfigError("flow.params.path", f"{name} holds {len(values)} points {spacing:.6g} sigma apart, spanning "
                                              f"{len(values) * spacing:.6g} sigma periodically, not {key} = {side:g}")
    return float(values[0]), spacing


def open_dataset(path: Path):
    """The file as an xarray Dataset, times left as numbers (their units are checked here)."""
    try:
        import xarray as xr
    except ImportError:
        raise ConfigError("flow.kind", "flow.kind=gridded needs xarray (pip install warp_dvm[flow])") from None
    if not path.exists():
        raise ConfigError("flow.params.path", f"{path} does not exist")
    try:
        if path.is_dir() or path.suffix == ".zarr":
            with warnings.catch_warnings():  # a store without consolidated metadata is read as well
                warnings.filterwarnings("ignore", message="Failed to open Zarr store with consolidated")
                return xr.open_zarr(str(path), decode_times=False, consolidated=None)
        return xr.open_dataset(str(path), decode_times=False)
    except Exception as err:  # noqa: BLE001 - any reader's failure is the file's
        raise ConfigError("flow.params.path", f"cannot read {path}: {' '.join(str(err).split())}") from None


def load_field(section: GriddedSection, lx: float, ly: float, lz: float) -> GriddedField:
    """Read and check the file of ``section`` (see the module docstring)."""
    path = Path(section.path).expanduser()
    ds = open_dataset(path)
    names = (section.u, section.v, section.w)
    for name in names:
        if name not in ds.variables:
            raise ConfigError("flow.params.path", f"{path.name} has no variable {name!r} (it has "
                                                  f"{', '.join(sorted(map(str, ds.data_vars))) or 'none'})")
    dims = tuple(ds[names[0]].dims)
    if dims not in (("z", "y", "x"), ("time", "z", "y", "x")):
        raise ConfigError("flow.params.path", f"{names[0]} has dims {dims}, not (z, y, x) or (time, z, y, x)")
    for name in names[1:]:
        if tuple(ds[name].dims) != dims:
            raise ConfigError("flow.params.path", f"{name} has dims {tuple(ds[name].dims)}, {names[0]} {dims}")
    coords = {}
    for axis in dims:
        if axis not in ds.variables or ds[axis].ndim != 1:
            raise ConfigError("flow.params.path", f"{path.name} has no 1-D coordinate {axis!r}")
        coords[axis] = np.asarray(ds[axis].values, np.float64)
    length = {axis: _unit(axis, ds[axis].attrs, _LENGTHS, section, "sigma, m, cm, mm or km") for axis in "xyz"}
    x0, dx = _periodic("x", coords["x"] * length["x"], lx, "lx")
    y0, dy = _periodic("y", coords["y"] * length["y"], ly, "ly")
    positive = str(ds["z"].attrs.get("positive", "")).lower()
    if positive not in ("down", "up"):
        raise ConfigError("flow.params.path", f"z needs a positive attribute, down (depth) or up (height), "
                                              f"got {ds['z'].attrs.get('positive')!r}")
    sign = 1.0 if positive == "down" else -1.0
    depth = sign * coords["z"] * length["z"]
    order = np.argsort(depth)
    depth = depth[order]
    if len(depth) < 2:
        raise ConfigError("flow.params.path", "z needs at least two levels")
    dz = _even("z", depth)
    slack = GRID_TOLERANCE * max(lz, dz)
    if depth[0] > slack or depth[-1] < lz - slack:
        raise ConfigError("flow.params.path", f"z covers depths {depth[0]:.6g} to {depth[-1]:.6g} sigma, not the "
                                              f"column 0 to lz = {lz:g}")
    t0, step = 0.0, 0.0
    if "time" in dims:
        times = coords["time"] * _unit("time", ds["time"].attrs, _TIMES, section, "tau_G, s, hours or days")
        t0 = float(times[0])
        step = _even("time", times) if len(times) > 1 else 0.0
    velocity = []
    for name, axis_sign in zip(names, (1.0, 1.0, sign)):
        values = np.asarray(ds[name].values, np.float64) * _velocity_unit(name, ds[name].attrs, section) * axis_sign
        bad = int((~np.isfinite(values)).sum())
        if bad:
            raise ConfigError("flow.params.path", f"{name} holds {bad} NaN or infinite values (a land mask? fill "
                                                  f"them first)")
        if values.ndim == 3:
            values = values[None]
        velocity.append(values[:, order])
    field = np.ascontiguousarray(np.stack(velocity, axis=-1), np.float32)  # (time, z, y, x, 3)
    return GriddedField(velocity=field, origin=(x0, y0, float(depth[0])), spacing=(dx, dy, dz), t0=t0, dt=step,
                        digest=hashlib.sha256(field.tobytes()).hexdigest())


_cache: dict = {}


def cached_field(section: GriddedSection, config) -> GriddedField:
    """``load_field``, once per file version and box (a config is validated many times)."""
    path = Path(section.path).expanduser()
    stat = path.stat() if path.exists() else None
    files = sorted(path.rglob("*")) if path.is_dir() else []
    stamp = (stat.st_mtime_ns, stat.st_size, max((f.stat().st_mtime_ns for f in files), default=0)) if stat else None
    d = config.domain
    key = (str(path.resolve()) if stat else str(path), stamp, section.u, section.v, section.w, section.sigma_m,
           section.tau_g_s, d.lx, d.ly, d.lz)
    if key not in _cache:
        _cache.clear()
        _cache[key] = load_field(section, d.lx, d.ly, d.lz)
    return _cache[key]


@wp.struct
class GriddedParams:
    velocity: wp.array4d(dtype=wp.vec3)  # [time, z, y, x]
    origin: wp.vec3
    inv_spacing: wp.vec3  # 1 / (dx, dy, dz); 0 along a side of one point
    t0: float
    inv_dt: float  # 0 for one time


@wp.func
def periodic_index(i: int, n: int) -> int:
    """i folded into [0, n)."""
    k = i % n
    return wp.where(k < 0, k + n, k)


@wp.func
def trilinear(field: wp.array4d(dtype=wp.vec3), l: int, i0: int, i1: int, j0: int, j1: int, k0: int, k1: int,
              wx: float, wy: float, wz: float, inv: wp.vec3):
    """The trilinear interpolant of time level l of the field within the cell of corners
    (i0 | i1, j0 | j1, k0 | k1) (x, y, z) at weights (wx, wy, wz), and its gradient
    grad[i, j] = du_i / dx_j (the derivative of the interpolant, piecewise bilinear)."""
    c000 = field[l, k0, j0, i0]
    c100 = field[l, k0, j0, i1]
    c010 = field[l, k0, j1, i0]
    c110 = field[l, k0, j1, i1]
    c001 = field[l, k1, j0, i0]
    c101 = field[l, k1, j0, i1]
    c011 = field[l, k1, j1, i0]
    c111 = field[l, k1, j1, i1]
    # along x first, then y, then z
    c00 = c000 + wx * (c100 - c000)
    c10 = c010 + wx * (c110 - c010)
    c01 = c001 + wx * (c101 - c001)
    c11 = c011 + wx * (c111 - c011)
    c0 = c00 + wy * (c10 - c00)
    c1 = c01 + wy * (c11 - c01)
    u = c0 + wz * (c1 - c0)
    d_dz = (c1 - c0) * inv[2]
    e0 = (c100 - c000) + wy * ((c110 - c010) - (c100 - c000))
    e1 = (c101 - c001) + wy * ((c111 - c011) - (c101 - c001))
    d_dx = (e0 + wz * (e1 - e0)) * inv[0]
    f0 = (c010 - c000) + wx * ((c110 - c100) - (c010 - c000))
    f1 = (c011 - c001) + wx * ((c111 - c101) - (c011 - c001))
    d_dy = (f0 + wz * (f1 - f0)) * inv[1]
    grad = wp.outer(d_dx, wp.vec3(1.0, 0.0, 0.0)) + wp.outer(d_dy, wp.vec3(0.0, 1.0, 0.0)) + wp.outer(
        d_dz, wp.vec3(0.0, 0.0, 1.0))
    return u, grad


@wp.func
def gridded_sample(r: wp.vec3, t: float, params: GriddedParams) -> FlowSample:
    """u(r, t) and its gradient, trilinear in (x, y, z) (periodic in x and y, held at the grid's
    end levels beyond them in z), linear in time between the file's times."""
    field = params.velocity
    nt, nz, ny, nx = field.shape[0], field.shape[1], field.shape[2], field.shape[3]
    g = wp.cw_mul(r - params.origin, params.inv_spacing)
    fx = wp.floor(g[0])
    fy = wp.floor(g[1])
    i0 = periodic_index(int(fx), nx)
    j0 = periodic_index(int(fy), ny)
    i1 = periodic_index(i0 + 1, nx)
    j1 = periodic_index(j0 + 1, ny)
    gz = wp.clamp(g[2], 0.0, float(nz - 1))
    k0 = wp.min(int(gz), nz - 2)
    gt = wp.clamp((t - params.t0) * params.inv_dt, 0.0, float(nt - 1))
    l0 = wp.min(int(gt), wp.max(nt - 2, 0))
    l1 = wp.min(l0 + 1, nt - 1)
    wx = g[0] - fx
    wy = g[1] - fy
    wz = gz - float(k0)
    wt = gt - float(l0)
    u0, grad0 = trilinear(field, l0, i0, i1, j0, j1, k0, k0 + 1, wx, wy, wz, params.inv_spacing)
    u1, grad1 = trilinear(field, l1, i0, i1, j0, j1, k0, k0 + 1, wx, wy, wz, params.inv_spacing)
    return sample_from_gradient(u0 + wt * (u1 - u0), grad0 + wt * (grad1 - grad0))


class Gridded(Flow):
    """A field u, v, w from a Zarr store or a NetCDF file (see the module docstring)."""

    key = "gridded"
    Params = GriddedParams
    sample = gridded_sample
    Section = GriddedSection

    def check(self, config, section: GriddedSection) -> None:
        cached_field(section, config)

    def device_params(self, config, section: GriddedSection) -> GriddedParams:
        f = cached_field(section, config)
        p = GriddedParams()
        p.velocity = wp.array(f.velocity, dtype=wp.vec3)
        p.origin = wp.vec3(*f.origin)
        nt, nz, ny, nx = f.velocity.shape[:4]
        p.inv_spacing = wp.vec3(0.0 if nx == 1 else 1.0 / f.spacing[0], 0.0 if ny == 1 else 1.0 / f.spacing[1],
                                1.0 / f.spacing[2])
        p.t0 = f.t0
        p.inv_dt = 1.0 / f.dt if f.dt > 0 else 0.0
        return p

    def bounds(self, config, section: GriddedSection) -> FlowBounds:
        f = cached_field(section, config)
        u = f.velocity.astype(np.float64)
        # the interpolant is a convex combination of the nodes: |u - c| peaks at a node
        frame = (float(u[..., 0].mean()), float(u[..., 1].mean()), 0.0)
        speed = float(np.sqrt((u**2).sum(-1)).max())
        in_frame = float(np.sqrt(((u - np.array(frame)) ** 2).sum(-1)).max())
        # each entry du_i/dx_j of the interpolant's gradient is a convex combination of the cell's
        # edge differences along j (divided by the spacing): bounded by their largest
        largest = np.zeros((3, 3))
        for j, (axis, periodic) in enumerate(((3, True), (2, True), (1, False))):
            n = u.shape[axis]
            if n == 1:
                continue
            diff = (np.roll(u, -1, axis=axis) - u) if periodic else np.diff(u, axis=axis)
            largest[:, j] = np.abs(diff).reshape(-1, 3).max(0) / f.spacing[j]
        return FlowBounds(max_speed=speed, frame_velocity=frame, speed_in_frame=in_frame,
                          max_gradient=float(np.sqrt((largest**2).sum())))

    def device_bytes(self, config, section: GriddedSection) -> int:
        return cached_field(section, config).velocity.nbytes  # float32 (time, z, y, x, 3): one wp.vec3 array

    def describe(self, config, section: GriddedSection) -> dict:
        f = cached_field(section, config)
        return {"path": str(Path(section.path).expanduser().resolve()), "shape": list(f.velocity.shape[:4]),
                "origin": list(f.origin), "spacing": list(f.spacing), "t0": f.t0, "dt": f.dt,
                "sha256": f.digest}
