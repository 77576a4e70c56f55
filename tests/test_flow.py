"""Background flows (docs/species_and_flow.md) against analytic results: still water changes no
bit, a uniform current translates the swarm exactly, a constant velocity gradient turns p as
Jeffery's equation solved in closed form (solid-body rotation at omega / 2, strain with the
shape factor), a deterministic gyrotactic swimmer in shear settles at sin(theta) = S tau_G / 2 or
tumbles at the analytic period, the gridded path reproduces the flow it was sampled from to the
interpolation error, each flow keeps within the bounds it declares, and the forces stay exact
between list builds while the flow carries the swimmers."""

import hashlib
import platform
import sys
import textwrap

import numpy as np
import pytest
import reference as ref
import warp as wp

from warp_dvm import Config, ConfigError, Replica, Simulation
from warp_dvm.flows import BUILTIN, resolved_flow
from warp_dvm.resolve import resolve


def digest(sim) -> str:
    """A fingerprint of a run: its state and every frame, bit for bit."""
    h = hashlib.sha256()
    state, frames = sim.state(), sim.frames()
    for key in ("position", "orientation", "image", "w_down"):
        h.update(np.ascontiguousarray(state[key]).tobytes())
    for key in ("counts", "n_active", "p_up_mean", "track_position", "track_orientation", "track_w", "z_star"):
        h.update(np.ascontiguousarray(getattr(frames, key)).tobytes())
    return h.hexdigest()[:16]


STILL = {"swarm": {"n": 400, "layer_width": 0.05, "phenotype_quantum": 1.0},
         "domain": {"lx": 8.0, "ly": 8.0, "lz": 300.0},
         "motility": {"pe": 10.0, "w": 1.2},
         "strategy": {"h": 100.0, "params": {"l": 0.00125, "r": 0.0, "form": "printed"}},
         "light": {"tau_day": 3.0, "i_star": 0.85},
         "output": {"every": 60, "tracks": 5}}
#: Fingerprints of three runs of STILL (600 steps: one replica; two replicas of two parameter sets;
#: two replicas of one) made by the engine before flows existed, on the CPU with Warp 1.20.1.
STILL_DIGESTS = {"solo": "ffa544c68ff73160", "sets": "2d4b01eec1057f3a", "one_set": "6ffa95f0975175d1"}
STILL_PLATFORM = ("1.20.1", "x86_64")


def still_runs(device, **extra):
    cfg = Config.from_dict({**STILL, "run": {"dt": 0.002, "device": device}, **extra})
    batches = {"solo": None, "sets": [Replica(10.0, 1.2, 1, {"strategy.params.l": 0.002}),
                                      Replica(1.0, 0.5, 2, {"motility.tau_g": None})],
               "one_set": [Replica(10.0, 1.2, 1), Replica(1.0, 0.5, 2)]}
    return {name: digest(Simulation(cfg, reps).advance(600)) for name, reps in batches.items()}


def test_still_water_changes_no_bit(device):
    """flow.kind=none compiles no flow into the step: its runs are bit for bit those of the engine
    before flows (fingerprints recorded then, on the CPU, for one replica, several parameter sets
    and one), in the engine module of the same name. A zero current through the flow's own step
    gives the same bits too (u = 0 adds exactly nothing), so the flow path perturbs nothing."""
    cfg = Config.from_dict({**STILL, "run": {"dt": 0.002, "device": device}})
    sim = Simulation(cfg)
    assert sim.device_state.kernels.module == "warp_dvm_engine.warp_dvm_strategies_paper_Paper." \
                                             "warp_dvm_forces_wca_WCA.one_set"
    assert not sim.device_state.kernels.flowing
    if device != "cpu" or (wp.__version__, platform.machine()) != STILL_PLATFORM:
        pytest.skip(f"the fingerprints are of the CPU with Warp {STILL_PLATFORM[0]} on {STILL_PLATFORM[1]}")
    assert still_runs(device) == STILL_DIGESTS
    zero = {"flow": {"kind": "uniform", "params": {"u_x": 0.0}}}
    flowing = Simulation(Config.from_dict({**STILL, "run": {"dt": 0.002, "device": device}, **zero}))
    assert flowing.device_state.kernels.flowing
    assert digest(flowing.advance(600)) == STILL_DIGESTS["solo"]


#: A run of every compile-time variant at once: the pair force on, a shear layer, and two species
#: of their own diameter, tau_G and shape factor; solo (one parameter set) and two replicas of
#: their own sets (the second of its own u0).
VARIANTS = {**STILL, "swarm": {"n": 400, "layer_width": 0.1, "phenotype_quantum": 1.0, "species": [
    {"name": "small", "n": 250, "motility": {"shape_factor": 0.8}},
    {"name": "large", "n": 150, "diameter": 1.5, "motility": {"tau_g": 0.5}}]},
    "flow": {"kind": "shear_layer", "params": {"shear": 3.0, "depth": 100.0, "thickness": 2.0}}}
#: Fingerprints of the two runs of VARIANTS (600 steps), recorded on the CPU with Warp 1.20.1
#: before the step kernel was split into a function an equation and a module of its variants.
VARIANT_DIGESTS = {"solo": "3b4d4511c7722a96", "sets": "b10967bb4a5e3942"}


def test_every_variant_changes_no_bit(device):
    """The step of several species, mixed diameters, a flow and several parameter sets, with the
    pair force on, gives the bits it gave before the kernel was reorganised (fingerprints recorded
    then, on the CPU): each compile-time branch is covered, not only still water's."""
    cfg = Config.from_dict({**VARIANTS, "run": {"dt": 0.002, "device": device}})
    solo = Simulation(cfg)
    assert solo.device_state.kernels.module.endswith(".one_set.warp_dvm_flows_analytic_ShearLayer.species.sized")
    if device != "cpu" or (wp.__version__, platform.machine()) != STILL_PLATFORM:
        pytest.skip(f"the fingerprints are of the CPU with Warp {STILL_PLATFORM[0]} on {STILL_PLATFORM[1]}")
    sets = Simulation(cfg, [Replica(10.0, 1.2, 1, {"strategy.h": 80.0}), Replica(1.0, 0.5, 2, {"motility.u0": 0.7})])
    assert {"solo": digest(solo.advance(600)), "sets": digest(sets.advance(600))} == VARIANT_DIGESTS


def test_uniform_current_translates_the_swarm_exactly(ideal):
    """Free swimmers with their strategy, in a uniform horizontal current U and in still water:
    depths and orientations are the same bits (the current adds exactly 0 to u_z and turns
    nothing), and the unwrapped x and y differ by U t to float32 rounding: each of the 1000 steps
    rounds x (|x| < lx = 10) to half a unit in the last place, 5e-7, so at most 1e-3 in all."""
    u = (0.7, -0.45)
    extra = {"swarm.n": 300, "strategy.enabled": True, "light.enabled": True, "light.tau_day": 2.0,
             "domain.lx": 10.0, "domain.ly": 10.0}
    still = Simulation(ideal(**extra))
    moving = Simulation(ideal(**extra, **{"flow.kind": "uniform", "flow.params": {"u_x": u[0], "u_y": u[1]}}))
    r0 = still.positions(unwrapped=True)[0]
    np.testing.assert_array_equal(moving.positions(unwrapped=True)[0], r0)
    steps = 1000
    still.advance(steps)
    moving.advance(steps)
    a, b = still.positions(unwrapped=True)[0], moving.positions(unwrapped=True)[0]
    np.testing.assert_array_equal(b[:, 2], a[:, 2])
    np.testing.assert_array_equal(moving.orientations(), still.orientations())
    t = steps * still.config.run.dt
    np.testing.assert_allclose(b[:, :2] - a[:, :2], np.broadcast_to(np.array(u) * t, a[:, :2].shape), atol=1e-3)
    assert np.ptp(a[:, 2]) > 1.0 and (moving.state().image != 0).any()  # they swam, and crossed the box


LINEAR_FLOW = '''
"""A user's own flow: a constant velocity gradient A about a centre, u = A (r - c)."""
from dataclasses import dataclass

import numpy as np
import warp as wp

from warp_dvm.flows import Flow, FlowBounds, FlowSample, sample_from_gradient


@dataclass
class LinearSection:
    gradient: str = "0 0 0 0 0 0 0 0 0"  # A, row by row: A[i, j] = du_i / dx_j
    depth: float = 50.0


@wp.struct
class LinearParams:
    gradient: wp.mat33
    centre: wp.vec3


@wp.func
def linear_sample(r: wp.vec3, t: float, p: LinearParams) -> FlowSample:
    return sample_from_gradient(p.gradient * (r - p.centre), p.gradient)


class Linear(Flow):
    key = "linear"
    Params = LinearParams
    sample = linear_sample
    Section = LinearSection

    def matrix(self, section):
        return np.array(section.gradient.split(), float).reshape(3, 3)

    def device_params(self, config, section):
        p = LinearParams()
        p.gradient = wp.mat33(*self.matrix(section).ravel())
        p.centre = wp.vec3(config.domain.lx / 2, config.domain.ly / 2, section.depth)
        return p

    def bounds(self, config, section):
        a = self.matrix(section)
        reach = np.linalg.norm([config.domain.lx, config.domain.ly, config.domain.lz])
        return FlowBounds(max_speed=float(np.linalg.norm(a, 2) * reach), frame_velocity=(0.0, 0.0, 0.0),
                          speed_in_frame=float(np.linalg.norm(a, 2) * reach), max_gradient=float(np.linalg.norm(a)))
'''


@pytest.fixture
def linear_flow(tmp_path, monkeypatch):
    """The user flow above, as an importable module named by its text (so that Warp's kernel
    cache serves the next session)."""
    name = "user_flow_" + hashlib.sha256(LINEAR_FLOW.encode()).hexdigest()[:10]
    (tmp_path / f"{name}.py").write_text(textwrap.dedent(LINEAR_FLOW))
    monkeypatch.syspath_prepend(str(tmp_path))
    yield f"{name}:Linear"
    sys.modules.pop(name, None)


ROTATION = np.array([[0.0, -2.0, 2.0], [2.0, 0.0, -1.0], [-2.0, 1.0, 0.0]]) / 3.0  # Omega x r, |Omega| = 1
STRAIN = np.diag([0.5, -0.5, 0.0])
SHEAR = np.array([[0.0, 0.0, 1.2], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])


@pytest.mark.parametrize("gradient,shape_factor", [(ROTATION, 0.0), (ROTATION, 0.7), (STRAIN, 0.8),
                                                    (SHEAR + ROTATION, 1.0), (SHEAR, -0.5)])
def test_orientation_in_a_linear_flow_follows_jeffery(ideal, linear_flow, gradient, shape_factor):
    """A user's flow of constant gradient A (a user plug-in): with no noise and no gyrotaxis, p
    follows Jeffery's equation dp/dt = (1/2) omega x p + G [E p - (p . E p) p], solved in closed
    form by p(t) = q / |q|, q = exp(B t) p0, B = W + G E (tests/reference.py). In solid-body
    rotation (A = Omega x, omega = 2 Omega, E = 0) p turns about Omega at |omega| / 2 = 1 whatever
    G; in pure strain only G turns it; a shear turns it by both. Euler's step normalizes
    p + dt B p, which turns p by atan(dt |B p|) (third order) but also shrinks the part of p that
    B leaves alone by 1 / sqrt(1 + dt^2 |B p|^2) a step: a first-order error of t dt |B|^2 / 2 in
    all (3e-3 |B|^2 at t = 3, dt = 0.002), so the step here is dt = 0.0005, and the tolerance that
    error plus 1e-4 for float32 rounding and the noise (Pe = 1e12: 3e-8 a step)."""
    words = " ".join(f"{v:.17g}" for v in gradient.ravel())
    cfg = ideal(**{"swarm.n": 64, "motility.pe": 1e12, "motility.tau_g": None, "motility.u0": 0.1,
                   "motility.shape_factor": shape_factor, "domain.lz": 100.0, "strategy.h": 50.0,
                   "swarm.layer_width": 0.02, "run.dt": 0.0005, "flow.kind": linear_flow,
                   "flow.params": {"gradient": words, "depth": 50.0}})
    sim = Simulation(cfg)
    p0 = sim.orientations()[0].astype(np.float64)
    steps = 6000
    sim.advance(steps)
    t = steps * cfg.run.dt
    b = 0.5 * (gradient - gradient.T) + shape_factor * 0.5 * (gradient + gradient.T)
    want = ref.jeffery_in_linear_flow(p0, gradient, shape_factor, t)
    got = sim.orientations()[0].astype(np.float64)
    np.testing.assert_allclose(got, want, atol=0.5 * t * cfg.run.dt * np.linalg.norm(b, 2) ** 2 + 1e-4)
    turned = np.arccos(np.clip((want * p0).sum(1), -1, 1))
    assert turned.max() > 0.5  # p did turn, by much more than the tolerance
    if gradient is ROTATION:  # solid-body rotation: about Omega at omega / 2 = |Omega| = 1, so by t = 3 rad
        axis = np.array([1.0, 2.0, 2.0]) / 3.0
        perp0 = p0 - np.outer(p0 @ axis, axis)
        perp = got - np.outer(got @ axis, axis)
        angle = np.arctan2(np.cross(perp0, perp) @ axis, (perp0 * perp).sum(1))
        big = np.linalg.norm(perp0, axis=1) > 0.3  # (the angle of p near the axis is ill-defined)
        # the angle is Euler's third-order part: float32 rounding only (6000 x 6e-8 / 0.3 at worst)
        np.testing.assert_allclose(angle[big], t, atol=1.5e-3)


@pytest.mark.parametrize("s_tau", [0.3, 0.6, 0.9])
def test_gyrotactic_swimmer_in_shear_settles_at_the_pedley_kessler_tilt(ideal, s_tau):
    """A deterministic gyrotactic swimmer (Pe = 1e12) in the shear u_x = S (z - z0): from any
    orientation it settles at p = (sin theta, 0, -cos theta), sin(theta) = -S tau_G / 2, while
    S tau_G / 2 < 1 (Pedley and Kessler). The fixed point of the Euler step is the fixed point of
    the equation (dp/dt = 0 there), and it is approached as exp(-cos(theta) t / tau_G): after
    40 tau_G (cos theta >= 0.43) within e^-17. What is left is float32's: near p* the step
    dt dp/dt ~ dt cos(theta) / tau_G |p - p*| rounds away once it is below half a unit in the last
    place of p (3e-8), so p stops within 1.2e-7 / (dt cos theta / tau_G) of p* (7.5e-5 at S tau_G /
    2 = 0.6); the noise (Pe = 1e12) holds it within 1e-6."""
    shear = 2.0 * s_tau
    cfg = ideal(**{"swarm.n": 32, "motility.pe": 1e12, "motility.tau_g": 1.0, "domain.lz": 100.0,
                   "strategy.h": 50.0, "swarm.layer_width": 0.05, "flow.kind": "linear_shear",
                   "flow.params": {"shear": shear, "depth": 50.0}, "output.every": 1000})
    sim = Simulation(cfg)
    start = sim.orientations()[0]
    sim.advance(20000)
    want = ref.pedley_kessler_tilt(shear, 1.0)
    dead_band = 1.2e-7 / (cfg.run.dt * -want[2])
    np.testing.assert_allclose(sim.orientations()[0], np.broadcast_to(want, start.shape), atol=dead_band)
    assert (start @ want).min() < 0  # some started pointing away from it


def test_gyrotactic_swimmer_tumbles_beyond_the_critical_shear(ideal):
    """Beyond S tau_G / 2 = 1 there is no fixed point: a swimmer in the (x, z) plane turns over
    and over, at the period 2 pi / sqrt(S^2 / 4 - 1 / tau_G^2) of dtheta/dt = -S / 2 - sin(theta)
    / tau_G (5.62 tau_G at S tau_G / 2 = 1.5). Measured from the times its unwrapped angle passes
    whole turns over 6 periods, sampled every 0.01 tau_G (interpolated linearly between samples:
    an error of (0.01 x 2.5)^2 / 8 in angle). Euler's step, first order in dt, shifts the period by
    O(dt |d theta/dt|') ~ 0.2 %: tolerance 0.5 %."""
    shear = 3.0
    n = 8
    cfg = ideal(**{"swarm.n": n, "motility.pe": 1e12, "motility.tau_g": 1.0, "domain.lz": 100.0,
                   "strategy.h": 50.0, "flow.kind": "linear_shear", "flow.params": {"shear": shear, "depth": 50.0},
                   "output.every": 5, "output.tracks": n})
    theta0 = np.linspace(0, 2 * np.pi, n, endpoint=False)
    state = {"step": 0, "position": np.c_[np.linspace(0, 7, n), np.zeros(n), np.full(n, 50.0)].astype(np.float32),
             "image": np.zeros((n, 2), np.int32), "w_down": np.zeros(n, np.float32),
             "orientation": np.c_[np.sin(theta0), np.zeros(n), -np.cos(theta0)].astype(np.float32)}
    sim = Simulation(cfg, state=state)
    period = ref.tumbling_period(shear, 1.0)
    sim.advance(int(6.5 * period / cfg.run.dt))
    frames = sim.frames()
    p = frames.track_orientation[0].astype(np.float64)  # (frame, track, 3)
    t = frames.step * cfg.run.dt
    assert np.abs(p[..., 1]).max() < 1e-4  # it stays in its plane
    angle = np.unwrap(np.arctan2(p[..., 0], -p[..., 2]), axis=0)  # theta, from up toward +x
    for k in range(n):
        turns = np.abs(angle[:, k] - angle[0, k]) / (2 * np.pi)
        whole = np.arange(1, int(turns[-1]) + 1)
        crossing = np.interp(whole, turns, t)  # turns increase monotonically: theta never stalls
        measured = (crossing[-1] - crossing[0]) / (whole[-1] - whole[0])
        assert measured == pytest.approx(period, rel=5e-3), k
        assert len(whole) >= 6


def shear_layer_dataset(nz, lz, shear, depth, thickness, nx=4, ny=3, lx=8.0, ly=8.0):
    """The shear layer sampled on a (z, y, x) grid over [0, lz], as an xarray Dataset in
    simulation units (z positive down)."""
    import xarray as xr

    z = np.linspace(0.0, lz, nz)
    x = np.arange(nx) * lx / nx + 0.3
    y = np.arange(ny) * ly / ny - 1.1
    u, _ = ref.shear_layer(z, shear, depth, thickness)
    shape = (nz, ny, nx)
    data = {"u": (("z", "y", "x"), np.broadcast_to(u[:, None, None], shape).copy(), {"units": "sigma/tau_G"}),
            "v": (("z", "y", "x"), np.zeros(shape), {"units": "sigma/tau_G"}),
            "w": (("z", "y", "x"), np.zeros(shape), {"units": "sigma/tau_G"})}
    coords = {"z": ("z", z, {"units": "sigma", "positive": "down"}), "y": ("y", y, {"units": "sigma"}),
              "x": ("x", x, {"units": "sigma"})}
    return xr.Dataset(data, coords=coords)


def gridded_config(path, **extra):
    base = {"swarm": {"n": 10}, "domain": {"lx": 8.0, "ly": 8.0, "lz": 100.0}, "strategy": {"h": 50.0},
            "run": {"dt": 0.002, "device": "cpu"}, "output": {"tracks": 0},
            "flow": {"kind": "gridded", "params": {"path": str(path), **extra.pop("params", {})}}}
    return Config.from_dict({**base, **extra})


@pytest.mark.parametrize("form", ["zarr", "netcdf", "si_height"])
def test_gridded_flow_reproduces_the_shear_it_was_sampled_from(device, tmp_path, form):
    """The shear layer (S = 2, delta = 6, z0 = 50) sampled every h = 1 sigma in z, written with
    xarray to Zarr, to NetCDF, and to NetCDF in SI units with z as height (positive up, so depth =
    -z and the downward velocity is -w): at random points the gridded flow's u, vorticity and
    strain rate are the analytic ones to the interpolation error, |u - I u| <= h^2 / 8 max |u''|
    and |u' - (I u)'| <= h max |u''| (the interpolant's slope in a cell is u' somewhere in it),
    plus float32 rounding (1e-5). The bounds are tight enough to fail for a grid read half a cell
    off (an error h / 2 |u'| = 1) or with the wrong sign of z."""
    shear, depth, thickness, h = 2.0, 50.0, 6.0, 1.0
    ds = shear_layer_dataset(101, 100.0, shear, depth, thickness)
    params = {}
    if form == "zarr":
        path = tmp_path / "layer.zarr"
        ds.to_zarr(path, zarr_format=3, consolidated=False)
    else:
        path = tmp_path / "layer.nc"
        if form == "si_height":
            sigma_m, tau_g_s = 1e-5, 2.0  # a 10 micron swimmer, tau_G = 2 s
            ds = ds.assign_coords(z=("z", -ds.z.values * sigma_m * 1e3, {"units": "mm", "positive": "up"}),
                                  x=("x", ds.x.values * sigma_m, {"units": "m"}),
                                  y=("y", ds.y.values * sigma_m * 100, {"units": "cm"}))
            for name in ("u", "v", "w"):
                ds[name] = ds[name] * sigma_m / tau_g_s * 1e3
                ds[name].attrs["units"] = "mm/s"
            params = {"sigma_m": sigma_m, "tau_g_s": tau_g_s}
        ds.to_netcdf(path, engine="scipy")
    sim = Simulation(gridded_config(path, params=params, run={"device": device}))
    rng = np.random.default_rng(5)
    points = rng.uniform([0, 0, 0], [8.0, 8.0, 100.0], (4000, 3))
    got = sim.sample_flow(points, t=3.0)
    u, rate = ref.shear_layer(points[:, 2], shear, depth, thickness)
    curvature = ref.shear_layer_curvature_bound(shear, thickness)
    np.testing.assert_allclose(got["velocity"][:, 0], u, atol=h**2 / 8 * curvature + 1e-5)
    np.testing.assert_allclose(got["velocity"][:, 1:], 0.0, atol=1e-6)
    np.testing.assert_allclose(got["vorticity"][:, 1], rate, atol=h * curvature + 1e-5)
    np.testing.assert_allclose(got["strain_rate"][:, 0, 2], rate / 2, atol=h * curvature / 2 + 1e-5)
    np.testing.assert_allclose(got["vorticity"][:, [0, 2]], 0.0, atol=1e-6)
    assert np.abs(got["velocity"][:, 0] - u).max() > 1e-4  # the error is the interpolation's, not zero


def test_gridded_flow_is_periodic_in_x_and_linear_in_time(device, tmp_path):
    """Taylor-Green cells sampled on a grid periodic in x (16 points over lx: the last cell joins
    x = lx - dx to x = 0), at two times with the field doubled at the second: between the times
    the flow is their linear blend exactly, and in space the bilinear interpolant is within
    dx^2 / 8 max |u_xx| + dz^2 / 8 max |u_zz| of the analytic field (each 1-D bound, summed), also
    in the seam cell; before the first time and after the last the field holds still."""
    import xarray as xr

    lx, lz, speed = 8.0, 100.0, 1.5
    kx, kz = 2 * np.pi / lx, np.pi / 4.0
    x = np.arange(16) * lx / 16
    z = np.linspace(0, lz, 401)
    zz, xx = np.meshgrid(z, x, indexing="ij")
    pts = np.c_[xx.ravel(), np.zeros(xx.size), zz.ravel()]
    u, _ = ref.taylor_green(pts, speed, kx, kz)
    field = u.reshape(len(z), 1, len(x), 3).repeat(2, axis=1)  # (z, y, x, 3), uniform in y over 2 points
    times = np.array([0.0, 10.0])
    data = {name: (("time", "z", "y", "x"), np.stack([field[..., c], 2 * field[..., c]]), {"units": "sigma/tau_G"})
            for c, name in enumerate("uvw")}
    coords = {"time": ("time", times, {"units": "tau_G"}), "z": ("z", z, {"units": "sigma", "positive": "down"}),
              "y": ("y", np.array([0.0, 4.0]), {"units": "sigma"}), "x": ("x", x, {"units": "sigma"})}
    path = tmp_path / "cells.zarr"
    xr.Dataset(data, coords=coords).to_zarr(path, zarr_format=3, consolidated=False)
    sim = Simulation(gridded_config(path, run={"device": device}))
    rng = np.random.default_rng(9)
    points = rng.uniform([0, 0, 0], [lx, 8.0, lz], (3000, 3))
    points[:500, 0] = rng.uniform(lx - lx / 16, lx, 500)  # the seam cell
    want, _ = ref.taylor_green(points, speed, kx, kz)
    bound = (lx / 16) ** 2 / 8 * speed * kx**2 + (z[1] - z[0]) ** 2 / 8 * speed * kz**2 * max(1, kx / kz)
    at = {t: sim.sample_flow(points, t=t)["velocity"] for t in (-5.0, 0.0, 2.5, 10.0, 30.0)}
    np.testing.assert_allclose(at[0.0], want, atol=bound + 1e-5)
    np.testing.assert_allclose(at[2.5], 1.25 * at[0.0], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(at[10.0], 2 * at[0.0], rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(at[-5.0], at[0.0])
    np.testing.assert_array_equal(at[30.0], at[10.0])
    assert np.abs(at[0.0] - want)[:500].max() > bound / 20  # the seam cell interpolates, with an error


def test_a_current_that_changes_in_time_carries_swimmers_by_its_integral(ideal, tmp_path):
    """A gridded current uniform in space (one point in x and y: a field uniform along them) that
    grows linearly in time, u_x(t) = a + b t: free swimmers are carried, beside the same swimmers
    in still water, by Euler's sum of u over the steps' start times, a N dt + b dt^2 N (N - 1) / 2
    (the time reaches the step, in tau_G); float32 rounding as in the uniform current, 1e-3."""
    import xarray as xr

    a, b, lz = 0.5, 0.1, 100.0
    times = np.array([0.0, 10.0])
    u = np.array([a, a + b * times[1]])[:, None, None, None] * np.ones((2, 2, 1, 1))
    zero = np.zeros_like(u)
    data = {"u": (("time", "z", "y", "x"), u, {"units": "sigma/tau_G"}),
            "v": (("time", "z", "y", "x"), zero, {"units": "sigma/tau_G"}),
            "w": (("time", "z", "y", "x"), zero, {"units": "sigma/tau_G"})}
    coords = {"time": ("time", times, {"units": "tau_G"}),
              "z": ("z", [0.0, lz], {"units": "sigma", "positive": "down"}),
              "y": ("y", [0.0], {"units": "sigma"}), "x": ("x", [0.0], {"units": "sigma"})}
    path = tmp_path / "tide.nc"
    xr.Dataset(data, coords=coords).to_netcdf(path, engine="scipy")
    extra = {"swarm.n": 100, "domain.lz": lz, "strategy.h": 50.0, "domain.lx": 10.0, "domain.ly": 10.0}
    still = Simulation(ideal(**extra))
    moving = Simulation(ideal(**extra, **{"flow.kind": "gridded", "flow.params": {"path": str(path)}}))
    n, dt = 1000, still.config.run.dt
    still.advance(n)
    moving.advance(n)
    drift = moving.positions(unwrapped=True)[0] - still.positions(unwrapped=True)[0]
    want = a * n * dt + b * dt**2 * n * (n - 1) / 2
    np.testing.assert_allclose(drift[:, 0], want, atol=1e-3)
    np.testing.assert_allclose(drift[:, 1:], 0.0, atol=1e-3)
    assert b * (n * dt) ** 2 / 2 > 0.1  # the growth of the current is well resolved


def test_gridded_file_errors_are_one_line_naming_what_is_wrong(tmp_path):
    ds = shear_layer_dataset(21, 100.0, 1.0, 50.0, 6.0)

    def check(dataset, match, key="flow.params.path", **extra):
        path = tmp_path / f"case{len(list(tmp_path.iterdir()))}.nc"
        dataset.to_netcdf(path, engine="scipy")
        with pytest.raises(ConfigError, match=f"^{key}: {match}") as err:
            resolve(gridded_config(path, **extra))
        assert "\n" not in str(err.value)

    check(ds.drop_vars("w"), r"case\d+.nc has no variable 'w' \(it has u, v\)")
    check(ds.transpose("x", "y", "z"), r"u has dims \('x', 'y', 'z'\)")
    check(ds.assign_coords(x=("x", [0.0, 2.0, 4.0, 7.0], {"units": "sigma"})), "x is not evenly spaced")
    check(ds.assign_coords(x=("x", [0.0, 1.0, 2.0, 3.0], {"units": "sigma"})),
          "x holds 4 points 1 sigma apart, spanning 4 sigma periodically, not lx = 8")
    check(ds.isel(z=slice(0, 15)), "z covers depths 0 to 70 sigma, not the column 0 to lz = 100")
    check(ds.assign_coords(z=("z", ds.z.values, {"units": "sigma"})), "z needs a positive attribute")
    check(ds.assign_coords(y=("y", ds.y.values, {})), "y has no units attribute")
    check(ds.assign_coords(y=("y", ds.y.values, {"units": "furlong"})), "y has units 'furlong'")
    bad = ds.copy(deep=True)
    bad["u"][3, 1, 2] = np.nan
    check(bad, "u holds 1 NaN or infinite values")
    si = ds.copy(deep=True)
    si["v"].attrs["units"] = "m/s"
    check(si, "v is in 'm/s'", key="flow.params.sigma_m")
    with pytest.raises(ConfigError, match="^flow.params.path: .* does not exist"):
        resolve(gridded_config(tmp_path / "nowhere.zarr"))
    with pytest.raises(ConfigError, match="^flow.params.path: a gridded flow needs the path"):
        resolve(Config.from_dict({"flow": {"kind": "gridded"}}))


def test_flow_config_errors_name_the_key():
    with pytest.raises(ConfigError, match="^flow.kind: unknown 'vortex': use one of none, uniform"):
        resolve(Config.from_dict({"flow": {"kind": "vortex"}}))
    with pytest.raises(ConfigError, match="^flow.params.shear: must be a number"):
        resolve(Config.from_dict({"flow": {"kind": "shear_layer", "params": {"shear": "strong"}}}))
    with pytest.raises(ConfigError, match="^flow.params.u_x: flow.kind=none takes no flow.params"):
        resolve(Config.from_dict({"flow": {"params": {"u_x": 1.0}}}))
    with pytest.raises(ConfigError, match="^flow.params.depth: must lie in the column"):
        resolve(Config.from_dict({"flow": {"kind": "shear_layer", "params": {"depth": -5.0}}}))
    with pytest.raises(ConfigError, match="^run.dt: too large for flow.kind=uniform: a swimmer is carried"):
        resolve(Config.from_dict({"flow": {"kind": "uniform", "params": {"u_x": 400.0}}}))
    with pytest.raises(ConfigError, match="^run.dt: too large for stability in flow.kind=shear_layer"):
        resolve(Config.from_dict({"flow": {"kind": "shear_layer", "params": {"shear": 30.0, "thickness": 0.5}}}))
    with pytest.raises(ConfigError, match=r"^motility.shape_factor: must lie in \[-1, 1\]"):
        Config.from_dict({"motility": {"shape_factor": 1.5}}).validate()


FLOW_CASES = {"uniform": {"u_x": 0.6, "u_y": -0.2, "u_z": 0.3}, "linear_shear": {"shear": 0.02, "depth": 30.0},
              "shear_layer": {"shear": -3.0, "depth": 60.0, "thickness": 4.0},
              "taylor_green": {"speed": 1.2, "cells_x": 2, "cell_height": 3.0}}


@pytest.mark.parametrize("kind", sorted(FLOW_CASES))
def test_flows_keep_within_the_bounds_they_declare(device, kind):
    """Each built-in flow, sampled over the column: |u| <= max_speed and |u - frame| <=
    speed_in_frame (the displacement budgets count it) and the Frobenius norm of grad u <=
    max_gradient (the time step's checks use it), each reached within 5 % somewhere (not loose);
    and the gradient, from which the vorticity and the strain rate come, is that of the sampled
    velocity: central differences over +-1e-2 (divided by the float32 points' own separation), whose
    rounding (6e-8 |u| over 2e-2) and truncation (1e-4 |u'''| / 6) stay within 2e-4 max |grad u| +
    1e-4 max |u|."""
    cfg = Config.from_dict({"swarm": {"n": 10}, "domain": {"lx": 8.0, "ly": 6.0, "lz": 120.0},
                            "strategy": {"h": 60.0}, "run": {"dt": 0.002, "device": device}, "output": {"tracks": 0},
                            "flow": {"kind": kind, "params": FLOW_CASES[kind]}})
    bounds = resolved_flow(cfg).bounds
    sim = Simulation(cfg)
    rng = np.random.default_rng(2)
    points = rng.uniform([0, 0, 0], [8.0, 6.0, 120.0], (20000, 3))
    points[:200, 2] = rng.choice([0.0, 120.0], 200)  # the column's ends
    here = sim.sample_flow(points)
    speed = np.linalg.norm(here["velocity"], axis=1)
    in_frame = np.linalg.norm(here["velocity"] - np.array(bounds.frame_velocity), axis=1)
    omega, strain = here["vorticity"], here["strain_rate"]
    # grad u = E + W, W the antisymmetric part from omega: W p = (1/2) omega x p
    w = 0.5 * np.stack([np.cross(omega, e) for e in np.eye(3)], -1)
    grad = strain + w
    norm = np.linalg.norm(grad, axis=(1, 2))
    for value, bound in ((speed, bounds.max_speed), (in_frame, bounds.speed_in_frame), (norm, bounds.max_gradient)):
        assert value.max() <= bound * (1 + 1e-5) + 1e-6
        assert value.max() >= 0.95 * bound
    inner = points[(points[:, 2] > 0.01) & (points[:, 2] < 119.99)][:2000]
    eps = 1e-2
    columns = []
    for j, e in enumerate(np.eye(3)):
        hi, lo = (inner + eps * e).astype(np.float32), (inner - eps * e).astype(np.float32)
        step = (hi[:, j].astype(np.float64) - lo[:, j])[:, None]
        columns.append((sim.sample_flow(hi)["velocity"] - sim.sample_flow(lo)["velocity"]) / step)
    fd = np.stack(columns, -1)
    got = sim.sample_flow(inner)
    grad = got["strain_rate"] + 0.5 * np.stack([np.cross(got["vorticity"], e) for e in np.eye(3)], -1)
    np.testing.assert_allclose(grad, fd, atol=2e-4 * max(bounds.max_gradient, 1.0) + 1e-4 * max(bounds.max_speed, 1))
    np.testing.assert_allclose(np.trace(grad, axis1=1, axis2=2), 0.0, atol=1e-5)  # incompressible


def test_every_builtin_flow_has_a_hydra_group():
    from pathlib import Path

    import warp_dvm.app as app

    groups = {p.stem for p in (Path(app.CONFIG_DIR) / "flow").glob("*.yaml")}
    assert groups == set(BUILTIN) | {"none"}


CROWDED = {"swarm": {"n": 400, "layer_width": 0.04}, "domain": {"lx": 8.0, "ly": 8.0, "lz": 200.0},
           "motility": {"pe": 10.0, "w": 1.5}, "strategy": {"h": 100.0, "params": {"l": 1.0}},
           "light": {"enabled": False},
           "output": {"every": 1000, "tracks": 0}}
CROWDED_FLOWS = {"uniform": {"u_x": 20.0, "u_y": -12.0},
                 "shear_layer": {"shear": 8.0, "depth": 100.0, "thickness": 2.0},
                 "taylor_green": {"speed": 3.0, "cells_x": 1, "cell_height": 4.0}}


@pytest.mark.parametrize("kind", sorted(CROWDED_FLOWS))
def test_forces_stay_exact_between_list_builds_in_a_flow(device, kind):
    """A crowded layer carried by a flow: a current of 23 sigma / tau_G, 4x the fastest swimmer (its
    frame drifts by several budgets between builds), a shear layer of 8 / tau_G across the layer
    (neighbours a sigma apart in depth drift apart by more than their budgets between builds that
    did not count the flow), cells turning the layer over. At odd moments between list builds the
    forces are the O(N^2) reference's (as in tests/test_forces.py: float32 terms; a pair missed
    fails by O(1)), and the run is the same bits whatever the engine settings: lists of capacity 1
    (every force from the hash grid, queried from where each swimmer was in the lists' drifting
    frame), another skin, no graphs, another sort."""
    flow = {"flow": {"kind": kind, "params": CROWDED_FLOWS[kind]}}
    runs = []
    for perf in ({}, {"neighbours": 1}, {"graph_steps": 0, "sort_every": 37, "skin": 0.15}):
        cfg = Config.from_dict({**CROWDED, **flow, "run": {"dt": 0.002, "device": device}, "performance": perf})
        sim = Simulation(cfg)
        if not perf:
            for k in range(6):
                sim.advance(37 + 11 * k)
                pos, inside = sim.positions()[0], sim.active()[0]
                want = ref.wca_forces(pos[inside], 8.0, 8.0)
                np.testing.assert_allclose(sim.forces()[0][inside], want, rtol=1e-4, atol=2e-3)
                assert (np.abs(want).sum(1) > 1).sum() > 40  # crowded
            sim.advance(600 - sim.step)
        else:
            sim.advance(600)  # in one span: capacity 1 holds throughout (it grows only after the span)
        runs.append((sim.state(), sim.rebuild_count()))
    for state, _ in runs[1:]:
        for key in ("position", "orientation", "image"):
            np.testing.assert_array_equal(state[key], runs[0][0][key], err_msg=key)
    assert runs[0][1] > 8


def test_a_uniform_current_costs_no_list_rebuilds(device):
    """The neighbour lists move with the current's horizontal part (a separation does not change
    in it), so a crowded layer rebuilds its lists about as often in a current of 23 sigma / tau_G as
    in still water (within 25 %: their motions differ in rounding only), not several times as often,
    which a budget spent on the drift would cost."""
    counts = []
    for flow in ({}, {"flow": {"kind": "uniform", "params": CROWDED_FLOWS["uniform"]}}):
        sim = Simulation(Config.from_dict({**CROWDED, **flow, "run": {"dt": 0.002, "device": device}}))
        start = sim.rebuild_count()
        sim.advance(600)
        counts.append(sim.rebuild_count() - start)
    assert counts[0] > 10
    assert counts[1] == pytest.approx(counts[0], rel=0.25)


def test_replicas_of_their_own_shape_factor_equal_their_solo_runs(device):
    """Replicas that differ in G (motility.shape_factor) and in Pe, in one batch in a shear layer:
    each is its solo run bit for bit, and G changes the orientations."""
    base = Config.from_dict({**CROWDED, "run": {"dt": 0.002, "device": device}, "swarm": {"n": 200, "layer_width": 0.1},
                             "flow": {"kind": "shear_layer", "params": {"shear": 3.0, "depth": 100.0}}})
    replicas = [Replica(10.0, 1.5, 1, {"motility.shape_factor": 0.9}), Replica(10.0, 1.5, 1),
                Replica(1.0, 0.8, 2, {"motility.shape_factor": -0.6})]
    batch = Simulation(base, replicas).advance(300)
    state, n = batch.state(), base.swarm.n
    for r, rep in enumerate(replicas):
        solo = Simulation(rep.config(base)).advance(300).state()
        for key in ("position", "orientation"):
            np.testing.assert_array_equal(state[key][r * n:(r + 1) * n], solo[key], err_msg=f"{r} {key}")
    assert not np.array_equal(state["orientation"][:n], state["orientation"][n:2 * n])


def test_gyrotactic_trapping_runs_from_the_command_line(tmp_path):
    """``+experiment=gyrotactic_trapping``, shortened: the store records the flow (its kind and
    bounds) beside the config, and the run draws the flow figure beside the others."""
    import json
    import subprocess

    from warp_dvm.store import RunStore

    run_dir = tmp_path / "trap"
    res = subprocess.run([sys.executable, "-m", "warp_dvm", "+experiment=gyrotactic_trapping", "run.steps=2000",
                          "analysis.window_start=null",
                          "output.every=200", "run.device=cpu", f"hydra.run.dir={run_dir}"],
                         capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    store = RunStore.open(run_dir)
    record = store.attrs["flow"]
    assert record["kind"] == "shear_layer" and record["max_gradient"] == 4.0
    assert record["max_speed"] == pytest.approx(4.0 * 6.0 * np.tanh(200.0 / 6.0))
    assert store.config.flow.params["shear"] == 4.0
    assert (run_dir / "flow.png").stat().st_size > 10_000
    assert json.loads((run_dir / "summary.json").read_text())["status"] == "complete"
