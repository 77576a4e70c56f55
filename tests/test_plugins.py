"""Plug-in strategies and pair forces: each built-in strategy keeps within the top speed it
declares, a user's strategy and force from their own module run through ``Simulation`` and
``python -m warp_dvm`` and match NumPy, and replicas of their own light, niche and strategy
parameters (several parameter sets in one batch) equal their solo runs bit for bit."""

import itertools
import os
import subprocess
import sys
import textwrap
import uuid

import numpy as np
import pytest
import reference as ref

from warp_dvm import Config, ConfigError, Replica, Simulation
from warp_dvm.resolve import resolve
from warp_dvm.store import RunStore
from warp_dvm.strategies import BUILTIN
from warp_dvm.testing import check_top_speed

USER_MODULE = '''
"""A user's own behaviour: a strategy and a pair force, outside warp_dvm."""
from dataclasses import dataclass

import warp as wp

from warp_dvm.forces import PairForce
from warp_dvm.light import LocalLight
from warp_dvm.strategies import Strategy


@dataclass
class GlideSection:
    speed: float = 0.5
    scale: float = 20.0


@wp.struct
class GlideParams:
    speed: float
    scale: float


@wp.func
def glide_velocity(z: float, w_down: float, light: LocalLight, p: GlideParams) -> float:
    """w = speed tanh((z - z_*) / scale): up below the target depth, down above it."""
    return p.speed * wp.tanh((z - light.z_star) / p.scale)


@wp.func
def glide_top_speed(w_down: float, p: GlideParams) -> float:
    return p.speed


class Glide(Strategy):
    key = "glide"
    Params = GlideParams
    velocity = glide_velocity
    top_speed = glide_top_speed
    Section = GlideSection

    def device_params(self, config, section):
        p = GlideParams()
        p.speed, p.scale = section.speed, section.scale
        return p


@wp.struct
class SoftParams:
    k: float


@wp.func
def soft_force(d: wp.vec3, r2: float, p: SoftParams) -> wp.vec3:
    """A linear repulsion of range 1.2: F = k (1.2 - r) d / r."""
    r = wp.sqrt(r2)
    return (p.k * (1.2 - r) / r) * d


class Soft(PairForce):
    key = "soft"
    Params = SoftParams
    force = soft_force

    def cutoff(self, section):
        return 1.2

    def device_params(self, config, section):
        p = SoftParams()
        p.k = 30.0
        return p
'''


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    """The module above, importable under a fresh name (Warp caches kernels by module)."""
    name = f"user_behaviour_{uuid.uuid4().hex[:8]}"
    (tmp_path / f"{name}.py").write_text(textwrap.dedent(USER_MODULE))
    monkeypatch.syspath_prepend(str(tmp_path))
    return name, tmp_path


def glide_reference(z, z_star, speed, scale):
    return speed * np.tanh((z - z_star) / scale)


def soft_forces(pos, lx, ly, k=30.0, cutoff=1.2):
    d, r2 = ref.pair_separations(pos, lx, ly)
    r = np.sqrt(r2)
    mag = np.where(r < cutoff, k * (cutoff - r) / np.where(r < cutoff, r, 1.0), 0.0)
    return (mag[..., None] * d).sum(1)


def user_config(name, device, **extra):
    base = {"swarm": {"n": 300, "layer_width": 0.3}, "domain": {"lx": 8.0, "ly": 8.0, "lz": 300.0},
            "strategy": {"h": 100.0, "kind": f"{name}:Glide", "params": {"speed": 0.7, "scale": 15.0}},
            "interaction": {"kind": f"{name}:Soft"}, "light": {"tau_day": 3.0, "k_d": 1e-3},
            "run": {"device": device, "dt": 0.002}, "output": {"every": 50, "tracks": 20}}
    cfg = Config.from_dict(base)
    return cfg.replace(**extra) if extra else cfg


def test_user_strategy_and_force_run_in_a_simulation(device, user_module):
    """The user's Glide and Soft from their own module: the tracked swimmers' w is Glide's formula
    at their depth and the target depth of the frame, and the forces are Soft's, summed over every
    pair (O(N^2) NumPy reference). The tolerance on w, 2e-5 on speeds of 0.7: z_* = ln(I0 tau /
    I_*) / k_d in float32 carries ~1e-4 sigma at k_d = 1e-3 (an ulp or two of the logarithm, more
    on CUDA than on the CPU), which tanh(dz / 15) turns into 5e-6 of w; a wrong formula is off by
    0.01 or more."""
    name, _ = user_module
    cfg = user_config(name, device)
    sim = Simulation(cfg).advance(400)
    frames = sim.frames()
    z = frames.track_position[0, :, :, 2]
    want = glide_reference(z, frames.z_star[0][:, None], 0.7, 15.0)
    np.testing.assert_allclose(frames.track_w[0], want, atol=2e-5)
    assert np.ptp(frames.z_star[0]) > 10 and np.abs(want).max() > 0.5  # the target moved, w took both signs
    assert (want > 0.1).any() and (want < -0.1).any()
    pos = sim.positions()[0]
    want_f = soft_forces(pos, 8.0, 8.0)
    np.testing.assert_allclose(sim.forces()[0], want_f, rtol=1e-5, atol=1e-4)
    assert (np.abs(want_f).sum(1) > 0.5).sum() > 20  # swimmers do overlap the soft range


def test_user_strategy_and_force_run_from_the_command_line(tmp_path, user_module):
    """``python -m warp_dvm strategy.kind=MODULE:Glide interaction.kind=MODULE:Soft``: the stored
    tracks/w is Glide's formula at the stored depths and target depths."""
    name, module_dir = user_module
    run_dir = tmp_path / "run"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(module_dir), os.environ.get("PYTHONPATH", "")])}
    cmd = [sys.executable, "-m", "warp_dvm", f"strategy.kind={name}:Glide", f"interaction.kind={name}:Soft",
           "+strategy.params.speed=0.6", "+strategy.params.scale=25", "swarm.n=200", "domain.lx=8",
           "domain.ly=8", "domain.lz=300", "strategy.h=100", "light.tau_day=3", "light.k_d=0.001",
           "run.steps=400", "output.every=50", "output.tracks=10", "run.device=cpu", "output.figures=false",
           f"hydra.run.dir={run_dir}"]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr
    store = RunStore.open(run_dir / "run.zarr")
    z = store.read("tracks/position")[..., 2]
    np.testing.assert_allclose(store.read("tracks/w"), glide_reference(z, store.read("z_star")[:, None], 0.6, 25.0),
                               atol=2e-6)
    assert store.config.strategy.params == {"speed": 0.6, "scale": 25.0}


def test_plugin_errors_are_one_line_naming_the_key(user_module):
    name, _ = user_module
    with pytest.raises(ConfigError, match="^strategy.kind: cannot import"):
        resolve(Config.from_dict({"strategy": {"kind": "no_such_module_xyz:Nope"}}))
    with pytest.raises(ConfigError, match="^strategy.kind: .* has no 'Nope'"):
        resolve(Config.from_dict({"strategy": {"kind": f"{name}:Nope"}}))
    with pytest.raises(ConfigError, match="^strategy.params.speed: must be a number"):
        resolve(Config.from_dict({"strategy": {"kind": f"{name}:Glide", "params": {"speed": "fast"}}}))
    with pytest.raises(ConfigError, match="^strategy.params.sped: unknown key"):
        resolve(Config.from_dict({"strategy": {"kind": f"{name}:Glide", "params": {"sped": 1.0}}}))
    with pytest.raises(ConfigError, match="^strategy.params.speed: unknown key"):
        resolve(Config.from_dict({"strategy": {"params": {"speed": 1.0}}}))
    with pytest.raises(ConfigError, match="^interaction.kind: unknown 'lj'"):
        resolve(Config.from_dict({"interaction": {"kind": "lj"}}))


PAPER_READINGS = [dict(zip(("strategy.target", "strategy.params.branch", "strategy.params.surface",
                            "light.i_star_relative_to", "strategy.params.form"), v))
                  for v in itertools.product(("niche_floor", "isolume", "printed"), ("target", "light"),
                                             ("clamp", "dirichlet"), ("i0", "surface_now"), ("printed", "richards"))]


@pytest.mark.parametrize("kind", ["paper", "target_depth"])
def test_strategies_keep_within_their_top_speed(device, kind):
    """Each built-in strategy, over depth (the surface included), four days of time and the
    phenotypes, in every reading: |w| never exceeds the top speed it declares, which the
    displacement budgets use (``check_top_speed``, as a plug-in's author would check theirs), and
    comes within 5 % of it somewhere (the bound is not loose)."""
    strategy = BUILTIN[kind]
    readings = PAPER_READINGS if kind == "paper" else [{"strategy.params": {"speed": 1.3, "dead_band": 5.0}}]
    # I_* = 0.5 keeps the isolume in the column (at k_d = 2e-4 it reaches z = 3466 at midday), so that
    # the tanh branch below it sees the morning's brightening
    extra = ({"strategy.params.l": 2e-4, "strategy.params.r": 1e-4, "light.k_d": 2e-4, "light.i_star": 0.5}
             if kind == "paper" else {})
    base = Config.from_dict({"strategy": {"kind": kind}, "light": {"tau_day": 1500.0}})
    for reading in readings:
        found = check_top_speed(strategy, base.replace(**reading, **extra), depths=np.linspace(0.0, 4000.0, 201),
                                times=np.linspace(0.0, 4 * 1500.0, 97), phenotypes=np.arange(11.0), device=device)
        assert found.ratio >= 0.95, reading


def test_harmonic_force_matches_reference(device):
    """interaction.kind=harmonic: F = k (d - r) d / r for r < d, against O(N^2) NumPy."""
    rng = np.random.default_rng(8)
    n, lx = 300, 8.0
    pos = rng.uniform([0, 0, 0], [lx, lx, 6.0], (n, 3)).astype(np.float32)
    cfg = Config.from_dict({"swarm": {"n": n}, "domain": {"lx": lx, "ly": lx, "lz": 100.0}, "strategy": {"h": 50.0},
                            "interaction": {"kind": "harmonic", "params": {"stiffness": 40.0, "diameter": 1.1}},
                            "run": {"device": device, "dt": 0.001}, "output": {"tracks": 0}})
    state = {"step": 0, "position": pos, "image": np.zeros((n, 2), np.int32),
             "orientation": np.tile(np.float32([0, 0, 1]), (n, 1)), "w_down": np.zeros(n, np.float32)}
    got = Simulation(cfg, state=state).forces()[0]
    want = soft_forces(pos, lx, lx, k=40.0, cutoff=1.1)
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-4)
    assert (np.abs(want).sum(1) > 1).sum() > 50


@pytest.mark.parametrize("graph_steps", [50, 0])
def test_replicas_of_their_own_parameters_equal_their_solo_runs(device, graph_steps):
    """Replicas that differ in L, k_d, the target rule, the day, the phenotype quantum and the
    gyrotaxis: several parameter sets in one batch, each replica its own run bit for bit (frames and
    state), with steps in graphs and without."""
    base = Config.from_dict({"swarm": {"n": 250, "layer_width": 0.2}, "domain": {"lx": 8.0, "ly": 8.0, "lz": 200.0},
                             "strategy": {"h": 60.0}, "light": {"tau_day": 4.0, "k_d": 2e-3},
                             "run": {"device": device, "dt": 0.004}, "output": {"every": 50, "tracks": 6},
                             "performance": {"graph_steps": graph_steps}})
    replicas = [Replica(10.0, 0.8, 1, {"strategy.params.l": 0.002, "light.k_d": 1e-3}),
                Replica(1.0, 1.2, 2, {"motility.tau_g": None, "strategy.target": "isolume", "light.tau_day": 3.0}),
                Replica(10.0, 0.8, 3),
                Replica(0.5, 0.3, 4, {"swarm.phenotype_quantum": 0.25, "strategy.h": 40.0})]
    batch = Simulation(base, replicas)
    assert batch.parameters.n_sets == 4
    batch.advance(600)
    frames, state = batch.frames(), batch.state()
    n = base.swarm.n
    for r, rep in enumerate(replicas):
        solo = Simulation(rep.config(base)).advance(600)
        f = solo.frames()
        for name in ("counts", "n_active", "p_up_mean", "track_position", "track_w", "z_star"):
            np.testing.assert_array_equal(getattr(frames, name)[r:r + 1], getattr(f, name), err_msg=f"{r} {name}")
        s = solo.state()
        for key in ("position", "orientation", "w_down"):
            np.testing.assert_array_equal(state[key][r * n:(r + 1) * n], s[key], err_msg=f"{r} {key}")
    assert not np.array_equal(frames.z_star[0], frames.z_star[1])  # their days differ
    assert batch.rebuild_count() > 5


def test_a_simulation_resolves_and_validates_its_config_once(monkeypatch):
    """One replica of the config's own Pe, W and seed: its plug-ins are resolved once and its
    values validated once (each replica of its own values would be resolved once more)."""
    import warp_dvm.config as config_module
    import warp_dvm.resolve as resolve_module
    from warp_dvm.parameters import build_parameters

    calls = {"resolve": 0, "validate": 0}

    def counted(name, real):
        def call(*args, **kwargs):
            calls[name] += 1
            return real(*args, **kwargs)
        return call

    monkeypatch.setattr(resolve_module, "_plugins", counted("resolve", resolve_module._plugins))
    monkeypatch.setattr(config_module, "validate", counted("validate", config_module.validate))
    cfg = Config().replace(**{"swarm.n": 20, "domain.lx": 20.0, "domain.ly": 20.0, "run.device": "cpu"})
    params = build_parameters(cfg, [Replica(cfg.motility.pe, cfg.motility.w, cfg.run.seed)])
    assert calls == {"resolve": 1, "validate": 1}
    assert params.plugins.top_speed(0.0) == params.plugins.config.motility.u0 + params.plugins.strategy.host_top_speed(
        0.0, params.plugins.strategy_params)
    build_parameters(cfg, [Replica(cfg.motility.pe, w, cfg.run.seed) for w in (0.5, 0.5, 0.9)])
    assert calls == {"resolve": 1 + 3, "validate": 1 + 3}  # the base, then each distinct replica once

