"""A plug-in is checked as it loads: each mistake an author can make in what a plug-in sets ends
in one line that names the config key, the plug-in and what is wrong, from Python and from
``python -m warp_dvm`` (exit status 2, no store left behind); what the checks hold a plug-in to
is what the engine passes it; a failure once the store is made marks the store failed with its
line; ``check_top_speed`` catches a top speed that under-reports."""

import hashlib
import os
import subprocess
import sys
import textwrap
import uuid

import pytest
import warp as wp

from warp_dvm import Config, ConfigError, Simulation
from warp_dvm.flows import Flow
from warp_dvm.forces import PairForce
from warp_dvm.resolve import resolve
from warp_dvm.runner import run_experiment
from warp_dvm.store import RunStore
from warp_dvm.strategies import Strategy
from warp_dvm.testing import check_top_speed

#: A user's module of plug-ins, each with one mistake (a Glide is right; each subclass breaks it once).
MISTAKES = '''
from dataclasses import dataclass

import numpy as np
import warp as wp

from warp_dvm.flows import Flow, FlowBounds, FlowSample
from warp_dvm.forces import PairForce
from warp_dvm.light import LocalLight
from warp_dvm.strategies import Strategy


@wp.struct
class GlideParams:
    speed: float


@wp.func
def glide_velocity(z: float, w_down: float, light: LocalLight, p: GlideParams) -> float:
    return p.speed * wp.tanh((z - light.z_star) / 10.0)


@wp.func
def glide_top_speed(w_down: float, p: GlideParams) -> float:
    return p.speed


class Glide(Strategy):
    key = "glide"
    Params = GlideParams
    velocity = glide_velocity
    top_speed = glide_top_speed

    def device_params(self, config, section):
        p = GlideParams()
        p.speed = 1.0
        return p


@wp.func
def velocity_without_w_down(z: float, light: LocalLight, p: GlideParams) -> float:
    return p.speed * wp.tanh((z - light.z_star) / 10.0)


class WrongVelocity(Glide):
    velocity = velocity_without_w_down


@wp.func
def velocity_of_int_phenotype(z: float, w_down: int, light: LocalLight, p: GlideParams) -> float:
    return p.speed


class WrongArgumentType(Glide):
    velocity = velocity_of_int_phenotype


@wp.func
def top_speed_of_a_vector(w_down: float, p: GlideParams) -> wp.vec3:
    return wp.vec3(p.speed)


class WrongReturn(Glide):
    top_speed = top_speed_of_a_vector


def plain_velocity(z: float, w_down: float, light: LocalLight, p: GlideParams) -> float:
    return p.speed


class NotAWarpFunction(Glide):
    velocity = plain_velocity


class NoTopSpeed(Strategy):
    key = "glide"
    Params = GlideParams
    velocity = glide_velocity

    def device_params(self, config, section):
        return GlideParams()


@dataclass
class NotAStruct:
    speed: float = 1.0


class ParamsNotAStruct(Glide):
    Params = NotAStruct


class SectionNotADataclass(Glide):
    Section = dict


@wp.func
def force_without_r2(d: wp.vec3, p: GlideParams) -> wp.vec3:
    return d


class ForceOfTwoArguments(PairForce):
    key = "push"
    Params = GlideParams
    force = force_without_r2

    def cutoff(self, section):
        return 1.0

    def device_params(self, config, section):
        return GlideParams()


@wp.func
def glide_force(d: wp.vec3, r2: float, p: GlideParams) -> wp.vec3:
    return d


class ForceWithoutCutoff(PairForce):
    key = "push"
    Params = GlideParams
    force = glide_force

    def device_params(self, config, section):
        return GlideParams()


@wp.func
def sample_of_a_vector(r: wp.vec3, t: float, p: GlideParams) -> wp.vec3:
    return r


class FlowOfAVector(Flow):
    key = "still"
    Params = GlideParams
    sample = sample_of_a_vector

    def device_params(self, config, section):
        return GlideParams()

    def bounds(self, config, section):
        return FlowBounds(0.0, (0.0, 0.0, 0.0), 0.0, 0.0)
'''

#: (config key, plug-in, the line after "KEY: MODULE:PLUGIN: ").
LINES = [
    ("strategy.kind", "WrongVelocity", "velocity takes (z: float, light: LocalLight, p: GlideParams), but the engine "
                                       "calls it as (z: float, w_down: float, light: LocalLight, params: GlideParams) "
                                       "-> float"),
    ("strategy.kind", "WrongArgumentType", "velocity takes (z: float, w_down: int, light: LocalLight, "
                                           "p: GlideParams), but the engine calls it as (z: float, w_down: float, "
                                           "light: LocalLight, params: GlideParams) -> float"),
    ("strategy.kind", "WrongReturn", "top_speed returns vec3f, but the engine expects float"),
    ("strategy.kind", "NotAWarpFunction", "velocity must be a @wp.func (z: float, w_down: float, light: LocalLight, "
                                          "params: GlideParams) -> float, got <function plain_velocity at "),
    ("strategy.kind", "NoTopSpeed", "sets no top_speed (a @wp.func (w_down: float, params: GlideParams) -> float)"),
    ("strategy.kind", "ParamsNotAStruct", "Params must be a @wp.struct, got <class "),
    ("strategy.kind", "SectionNotADataclass", "Section must be a dataclass of its config parameters, or None, "
                                              "got <class 'dict'>"),
    ("interaction.kind", "ForceOfTwoArguments", "force takes (d: vec3f, p: GlideParams), but the engine calls it as "
                                                "(d: vec3f, r2: float, params: GlideParams) -> vec3f"),
    ("interaction.kind", "ForceWithoutCutoff", "does not define cutoff(section)"),
    ("flow.kind", "FlowOfAVector", "sample returns vec3f, but the engine expects FlowSample"),
]


def module_named_by_its_text(text: str, prefix: str, folder, monkeypatch) -> str:
    """``text`` as an importable module in ``folder``, named by its text, so that Warp's kernel
    cache serves the next session."""
    name = f"{prefix}_{hashlib.sha256(text.encode()).hexdigest()[:10]}"
    (folder / f"{name}.py").write_text(textwrap.dedent(text))
    monkeypatch.syspath_prepend(str(folder))
    return name


@pytest.fixture
def mistakes(tmp_path, monkeypatch):
    """The module of mistakes, importable, and the folder it is in."""
    return module_named_by_its_text(MISTAKES, "user_mistakes", tmp_path, monkeypatch), tmp_path


def mistake_config(key: str, plugin: str) -> dict:
    section = key.split(".")[0]
    return {section: {"kind": plugin}, "run": {"device": "cpu"}}


@pytest.mark.parametrize("key,plugin,line", LINES, ids=[row[1] for row in LINES])
def test_each_mistake_is_one_line_naming_the_plugin(mistakes, key, plugin, line):
    name, _ = mistakes
    with pytest.raises(ConfigError) as caught:
        resolve(Config.from_dict(mistake_config(key, f"{name}:{plugin}")))
    text = str(caught.value)
    assert text.startswith(f"{key}: {name}:{plugin}: {line}") and "\n" not in text


def test_the_right_plugin_loads(mistakes):
    name, _ = mistakes
    resolve(Config.from_dict({"strategy": {"kind": f"{name}:Glide"}}))


# (a missing device_params, the third mistake of issue 42, is none now: the base derives it from
# the Section, warp_dvm.param_structs)
@pytest.mark.parametrize("plugin", ["WrongVelocity", "NoTopSpeed"])
def test_each_mistake_from_the_command_line_is_one_line_with_exit_code_2_and_no_store(tmp_path, mistakes, plugin):
    """The three mistakes of issue 42 through ``python -m warp_dvm``, the module on PYTHONPATH
    as docs/library.md has it: one line, exit status 2, and no run folder (no store, no log)."""
    name, folder = mistakes
    run_dir = tmp_path / "run"
    env = {**os.environ, "PYTHONWARNINGS": "ignore",
           "PYTHONPATH": os.pathsep.join([str(folder), os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run([sys.executable, "-m", "warp_dvm", f"strategy.kind={name}:{plugin}", "run.device=cpu",
                          f"hydra.run.dir={run_dir}"], capture_output=True, text=True, env=env, timeout=600)
    want = dict((row[1], row[2]) for row in LINES)[plugin]
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip().splitlines() == [f"warp_dvm: error: strategy.kind: {name}:{plugin}: {want}"]
    assert not run_dir.exists()


#: Plug-ins of generic Warp functions (typing.Any), each instantiated by Warp at the types the
#: engine passes: what the engine's kernels give them, read back once they have compiled.
PROBES = '''
from typing import Any

import warp as wp

from warp_dvm.flows import Flow, FlowBounds, FlowSample
from warp_dvm.forces import PairForce
from warp_dvm.strategies import Strategy


@wp.struct
class ProbeParams:
    unused: float


@wp.func
def probe_velocity(z: Any, w_down: Any, light: Any, params: Any) -> float:
    return 0.0


@wp.func
def probe_top_speed(w_down: Any, params: Any) -> float:
    return 1.0


@wp.func
def probe_force(d: Any, r2: Any, params: Any) -> wp.vec3:
    return wp.vec3()


@wp.func
def probe_sample(r: Any, t: Any, params: Any) -> FlowSample:
    return FlowSample()


class ProbeStrategy(Strategy):
    key = "probe"
    Params = ProbeParams
    velocity = probe_velocity
    top_speed = probe_top_speed

    def device_params(self, config, section):
        return ProbeParams()


class ProbeForce(PairForce):
    key = "probe"
    Params = ProbeParams
    force = probe_force

    def cutoff(self, section):
        return 1.0

    def device_params(self, config, section):
        return ProbeParams()


class ProbeFlow(Flow):
    key = "probe"
    Params = ProbeParams
    sample = probe_sample

    def device_params(self, config, section):
        return ProbeParams()

    def bounds(self, config, section):
        return FlowBounds(0.0, (0.0, 0.0, 0.0), 0.0, 0.0)
'''


def test_the_declared_functions_are_what_the_engine_passes(tmp_path, monkeypatch):
    """The signatures a plug-in is checked against (each base's ``FUNCTIONS``) are the types the
    engine's kernels pass: plug-ins of generic functions, compiled into the engine (the step, the
    budgets, the samples), are instantiated by Warp at exactly the declared types, once each."""
    import importlib

    # a name of its own each time: Warp instantiates the generic functions as it compiles, which a
    # kernel found in the cache would skip
    name = f"engine_probes_{uuid.uuid4().hex[:10]}"
    (tmp_path / f"{name}.py").write_text(textwrap.dedent(PROBES))
    monkeypatch.syspath_prepend(str(tmp_path))
    cfg = Config.from_dict({"swarm": {"n": 20}, "domain": {"lx": 8.0, "ly": 8.0, "lz": 50.0},
                            "strategy": {"kind": f"{name}:ProbeStrategy", "h": 20.0},
                            "interaction": {"kind": f"{name}:ProbeForce"}, "flow": {"kind": f"{name}:ProbeFlow"},
                            "run": {"device": "cpu"}, "output": {"tracks": 2}})
    sim = Simulation(cfg).advance(2)
    sim.sample_strategy([0], [1.0], [1.0])
    sim.sample_flow([[1.0, 1.0, 1.0]])
    probes = importlib.import_module(name)
    for base, plugin in ((Strategy, probes.ProbeStrategy), (PairForce, probes.ProbeForce), (Flow, probes.ProbeFlow)):
        for declared in base.FUNCTIONS:
            overloads = list(getattr(plugin, declared.name).user_overloads.values())
            assert len(overloads) == 1, declared.name  # every call passes the same types
            passed = list(overloads[0].input_types.values())
            want = declared.argument_types(plugin.Params)
            assert len(passed) == len(want), declared.name
            assert all(wp.types.types_equal(a, b) for a, b in zip(passed, want)), (declared.name, passed, want)


#: A strategy whose velocity compiles nowhere: it passes every check at load, and fails only as
#: the engine's kernels compile, once the store is made.
BODY_MISTAKE = '''
import warp as wp

from warp_dvm.light import LocalLight
from warp_dvm.strategies import Strategy


@wp.struct
class DriftParams:
    speed: float


@wp.func
def drift_velocity(z: float, w_down: float, light: LocalLight, p: DriftParams) -> float:
    return p.speed * no_such_function(z)


@wp.func
def drift_top_speed(w_down: float, p: DriftParams) -> float:
    return p.speed


class Drift(Strategy):
    key = "drift"
    Params = DriftParams
    velocity = drift_velocity
    top_speed = drift_top_speed

    def device_params(self, config, section):
        p = DriftParams()
        p.speed = 1.0
        return p
'''


def test_a_failure_after_the_store_is_made_marks_it_failed_with_its_line(tmp_path, monkeypatch):
    """A kernel that does not compile, met once run.zarr exists: the store's status is failed and
    its ``failure`` the line of why, naming the plug-in's function, its file and line."""
    name = module_named_by_its_text(BODY_MISTAKE, "user_drift", tmp_path, monkeypatch)
    cfg = Config.from_dict({"swarm": {"n": 20}, "domain": {"lx": 8.0, "ly": 8.0, "lz": 50.0},
                            "strategy": {"kind": f"{name}:Drift", "h": 20.0}, "run": {"device": "cpu", "steps": 10},
                            "output": {"every": 5, "tracks": 0, "figures": False}})
    with pytest.raises(Exception, match="no_such_function"):
        run_experiment(cfg, tmp_path / "run", progress=False)
    store = RunStore.open(tmp_path / "run" / "run.zarr")
    assert store.status == "failed"
    assert store.attrs["failure"] == (f"WarpCodegenKeyError: Referencing undefined symbol: no_such_function "
                                      f"(in drift_velocity, {name}.py:15)")


HALF = '''
import warp as wp

from warp_dvm.light import LocalLight
from warp_dvm.strategies import Strategy


@wp.struct
class GlideParams:
    speed: float
    scale: float


@wp.func
def glide_velocity(z: float, w_down: float, light: LocalLight, p: GlideParams) -> float:
    return p.speed * wp.tanh((z - light.z_star) / p.scale)


@wp.func
def glide_top_speed(w_down: float, p: GlideParams) -> float:
    return 0.5 * p.speed  # under-reports by half


class HalfGlide(Strategy):
    key = "half_glide"
    Params = GlideParams
    velocity = glide_velocity
    top_speed = glide_top_speed

    def device_params(self, config, section):
        p = GlideParams()
        p.speed, p.scale = 2.0, 20.0
        return p
'''


def test_check_top_speed_catches_a_bound_that_under_reports_by_half(tmp_path, monkeypatch):
    """A glide whose top_speed says half of its largest |w|: check_top_speed names the strategy and
    a point where |w| exceeds it; the glide of examples/glide.py, whose bound is right, passes
    with its bound reached (tanh saturates a few scales from the target depth)."""
    import importlib

    monkeypatch.syspath_prepend(os.path.join(os.path.dirname(__file__), "..", "examples"))
    found = check_top_speed(importlib.import_module("glide").Glide, {"strategy": {"params": {"speed": 2.0}}})
    assert found.ratio > 0.999 and found.samples == 201 * 97 * 17
    half = importlib.import_module(module_named_by_its_text(HALF, "user_half", tmp_path, monkeypatch)).HalfGlide
    with pytest.raises(AssertionError, match=r"^user_half_\w+:HalfGlide: top_speed\(.*\) = 1 is below \|w\| = "
                                             r"[12][.0-9]* of velocity at z = "):
        check_top_speed(half)
