"""The one config schema of warp_dvm.

Every number of the model is a field of one of the sections of :class:`Config` (their
dataclasses, each key's default and meaning, are :mod:`warp_dvm.config_sections`). The
sections follow the paper:

- ``swarm``: how many swimmers and how their downward speeds are drawn;
- ``domain``: the water column ``[0, lx) x [0, ly) x [0, lz]``, z positive downward;
- ``motility``: self-propulsion ``u0``, Peclet number ``Pe = u0 / (D_R sigma)``,
  asymmetry ``W = w_down / w_up``, gyrotactic time ``tau_G``;
- ``light``: the day-night light field ``I(z, t) = I0 exp(-k_d z) tau(t)`` (paper Eq. 1);
- ``strategy``: the photokinetic swimming strategy (paper Eqs. 2-3);
- ``interaction``: WCA excluded volume;
- ``flow``: the background flow that carries and turns the swimmers (none by default);
- ``run``: time step, duration, seed, device;
- ``output``: what is recorded and how often;
- ``analysis``: the averaging window of n(z) and the paper's regime thresholds;
- ``performance``: engine knobs that never change results (only speed).

Units: length sigma (swimmer diameter) = 1, time tau_G = 1.

The dataclasses are plain Python so that :class:`warp_dvm.Simulation` runs without Hydra;
the Hydra app registers the same classes as its structured schema.

Here are the root :class:`Config` (built from nested mappings, each key and type checked;
replaced by dotted keys; the values derived from it), :class:`ConfigError`, and the comparison
of a stored config with a new one (:func:`first_difference`). The checks of the values
themselves are :mod:`warp_dvm.config_validation`. Every name of the sections' module is
importable from here too: the package and its users import the schema from ``warp_dvm.config``.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from typing import Any

from .config_sections import (  # noqa: F401 - re-exported: users import the schema from here
    AnalysisConfig,
    DomainConfig,
    FlowConfig,
    InteractionConfig,
    LightConfig,
    MotilityConfig,
    OutputConfig,
    PerformanceConfig,
    RunConfig,
    SpeciesConfig,
    StrategyConfig,
    SwarmConfig,
)
from .config_validation import validate
from .rules import (  # noqa: F401 - re-exported: users import the error and the readings from here
    BRANCH_RULES,
    DEPTH_AXES,
    EXITS,
    FORMS,
    I_STAR_REFERENCES,
    MAX_DISPLACEMENT_STEP,
    MAX_ROTATIONAL_STEP,
    PROFILES,
    RENAMED_KEYS,
    SIGMA,
    SURFACE_RULES,
    TARGET_RULES,
    ConfigError,
    Renamed,
    renamed_key,
)


@dataclass
class Config:
    swarm: SwarmConfig = field(default_factory=SwarmConfig)
    domain: DomainConfig = field(default_factory=DomainConfig)
    motility: MotilityConfig = field(default_factory=MotilityConfig)
    light: LightConfig = field(default_factory=LightConfig)
    strategy: StrategyConfig = field(default_factory=StrategyConfig)
    interaction: InteractionConfig = field(default_factory=InteractionConfig)
    flow: FlowConfig = field(default_factory=FlowConfig)
    run: RunConfig = field(default_factory=RunConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    analysis: AnalysisConfig = field(default_factory=AnalysisConfig)
    performance: PerformanceConfig = field(default_factory=PerformanceConfig)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_dict(cls, data: dict | None = None) -> "Config":
        """Build a config from nested mappings, checking every key and type.

        Unknown keys and wrong types raise :class:`ConfigError` naming the key; a renamed key
        (:data:`RENAMED_KEYS`) is read at its new place, with a FutureWarning naming it.
        """
        return _from_mapping(cls, upgraded(data or {}), "")

    @classmethod
    def from_stored(cls, data: dict) -> "Config":
        """A config saved by this or an older version: renamed keys read at their new places
        (without a warning: the store is as it was written), keys of the result-free sections
        that this version no longer has (retired engine settings) dropped, the rest checked."""
        data = upgraded(data, stored=True)
        for f in dataclasses.fields(cls):
            if f.name in RESULT_FREE_SECTIONS and isinstance(data.get(f.name), dict):
                known = {g.name for g in dataclasses.fields(f.default_factory)}
                data[f.name] = {k: v for k, v in data[f.name].items() if k in known}
        return cls.from_dict(data)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def replace(self, **dotted: Any) -> "Config":
        """A copy with dotted keys replaced: ``cfg.replace(**{"swarm.n": 10})``."""
        data = self.to_dict()
        for key, value in dotted.items():
            key = renamed_key(key)
            node = data
            *parents, leaf = key.split(".")
            for p in parents:
                if p not in node or not isinstance(node[p], dict):
                    raise ConfigError(key, "unknown key")
                node = node[p]
            if leaf not in node and parents[-1:] != ["params"]:  # a plug-in's params take its own keys
                raise ConfigError(key, "unknown key")
            node[leaf] = value
        return Config.from_dict(data)

    # ------------------------------------------------------------------ derived values
    @property
    def rotational_diffusion(self) -> float:
        """D_R = u0 / (Pe sigma) [1 / tau_G]."""
        return self.motility.u0 / (self.motility.pe * SIGMA)

    @property
    def w_up(self) -> float:
        """Upward strategy speed w_up (2 u0 unless set)."""
        m = self.motility
        return 2.0 * m.u0 if m.w_up is None else m.w_up

    @property
    def w_down(self) -> float:
        """Mean downward strategy speed w_down = W w_up."""
        return self.motility.w * self.w_up

    @property
    def k_d(self) -> float:
        """Light attenuation k_d: ln(20) / lz unless set."""
        return math.log(20.0) / self.domain.lz if self.light.k_d is None else self.light.k_d

    @property
    def n_steps(self) -> int:
        """Steps of the run: ``run.steps``, else ``run.days`` day-night cycles."""
        if self.run.steps is not None:
            return int(self.run.steps)
        return int(round(self.run.days * self.light.tau_day / self.run.dt))

    @property
    def n_frames(self) -> int:
        """Output frames, the initial state included (frame k is step k * output.every)."""
        return self.n_steps // self.output.every + 1

    # ------------------------------------------------------------------ validation
    def validate(self) -> "Config":
        """Check every value the config alone decides; raise :class:`ConfigError` naming the
        first bad key (:func:`warp_dvm.config_validation.validate`). What needs the plug-ins (their
        parameters, the time step's bound by the fastest swimmer, the flow's) is checked by
        :func:`warp_dvm.resolve.resolve`, which runs this first."""
        return validate(self)


# ---------------------------------------------------------------------- renamed keys
#: The kind a section names when it names none (its default).
_DEFAULT_KINDS = {"strategy": StrategyConfig().kind, "interaction": InteractionConfig().kind}


def upgraded(data, stored: bool = False):
    """Nested config ``data`` with each renamed key moved into its plug-in's params (a key given
    at both places keeps the new one), also in each species' own strategy (``swarm.species``). For
    another plug-in kind the old key meant nothing and is dropped; a ``stored`` config (every key
    written out, silently upgraded) drops it also at its old default, which is the plug-in's
    default now, so that it reads as a new config does."""
    if dataclasses.is_dataclass(data) or not hasattr(data, "keys"):
        return data
    out = {k: dict(v) if hasattr(v, "keys") else v for k, v in data.items()}
    for section in {old.split(".")[0] for old in RENAMED_KEYS}:
        if isinstance(out.get(section), dict):
            out[section] = _upgraded_section(section, out[section], _DEFAULT_KINDS[section], stored)
    swarm = out.get("swarm")
    if isinstance(swarm, dict) and isinstance(swarm.get("species"), (list, tuple)):
        kind = (out.get("strategy") or {}).get("kind", _DEFAULT_KINDS["strategy"])
        swarm["species"] = [
            {**sp, "strategy": _upgraded_section("strategy", dict(sp["strategy"]), kind, stored)}
            if hasattr(sp, "keys") and hasattr(sp.get("strategy"), "keys") else sp
            for sp in swarm["species"]]
    return out


def _upgraded_section(section: str, values: dict, default_kind: str, stored: bool) -> dict:
    """One section's ``values`` (config key ``section``; its kind ``default_kind`` where it names
    none) with its renamed keys moved into its ``params`` (:func:`upgraded`)."""
    for old, rename in RENAMED_KEYS.items():
        owner_section, key = old.split(".")
        if owner_section != section or key not in values:
            continue
        value = values.pop(key)
        renamed_key(old, warn=not stored)
        owned = values.get("kind", default_kind) == rename.owner
        if owned and not (stored and value == rename.old_default):
            params = dict(values.get("params") or {})
            params.setdefault(rename.new.rsplit(".", 1)[1], value)
            values["params"] = params
    return values


# ---------------------------------------------------------------------- helpers
#: Keys that change no result: a run may resume, or be aggregated with others, across them
#: (a resume on another device continues the run, but not bit for bit).
RESULT_FREE_KEYS = frozenset({"run.resume", "run.overwrite", "run.device", "output.figures", "output.video",
                              "output.checkpoint_every", "output.checkpoint_minutes", "run.lock_stale_minutes",
                              "run.allow_version_change", "output.sigma_m", "output.tau_g_s"})
#: What a run writes beside its store and how its figures look: no result changes with them.
RESULT_FREE_KEYS |= {"output.snapshots_every", "output.depth_axis"}
RESULT_FREE_SECTIONS = frozenset({"performance"})


def first_difference(stored: dict, current: dict, ignore: frozenset = frozenset()) -> tuple | None:
    """The first ``(key, stored value, current value)`` at which two ``Config.to_dict()`` differ,
    leaving out the keys that change no result and those in ``ignore``; None if none. The stored
    one may hold renamed keys (:func:`upgraded`)."""
    stored = upgraded(stored, stored=True)
    for section, values in current.items():
        if section in RESULT_FREE_SECTIONS:
            continue
        for key, value in values.items():
            name = f"{section}.{key}"
            if name in RESULT_FREE_KEYS or name in ignore:
                continue
            if key not in stored.get(section, {}) and value == _DEFAULTS.get(section, {}).get(key, _MISSING):
                continue  # a key added since the store was made, at the default that means what it meant
            old = stored.get(section, {}).get(key)
            if old != value:
                return name, old, value
    return None


_MISSING = object()


def _coerce(key: str, annotation: Any, value: Any) -> Any:
    """Check ``value`` against a field annotation (bool, int, float, str, Optional[...])."""
    origin = typing.get_origin(annotation)
    if origin is typing.Union:
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if value is None:
            return None
        return _coerce(key, args[0], value)
    if value is None:
        raise ConfigError(key, "must not be null")
    if annotation is bool:
        if isinstance(value, bool):
            return value
        raise ConfigError(key, f"must be true or false, got {value!r}")
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (
                isinstance(value, float) and not value.is_integer()):
            raise ConfigError(key, f"must be an integer, got {value!r}")
        return int(value)
    if annotation is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(key, f"must be a number, got {value!r}")
        return float(value)
    if annotation is str:
        if not isinstance(value, str):
            raise ConfigError(key, f"must be a string, got {value!r}")
        return value
    if typing.get_origin(annotation) is dict:
        if not hasattr(value, "keys"):
            raise ConfigError(key, f"must be a mapping, got {value!r}")
        return dict(value)
    if typing.get_origin(annotation) is list:
        (item,) = typing.get_args(annotation)
        if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__") or hasattr(value, "keys"):
            raise ConfigError(key, f"must be a list, got {value!r}")
        if dataclasses.is_dataclass(item):
            return [_from_mapping(item, v, f"{key}[{i}].") for i, v in enumerate(value)]
        return [_coerce(f"{key}[{i}]", item, v) for i, v in enumerate(value)]
    raise TypeError(f"unsupported annotation {annotation} for {key}")


def _from_mapping(cls: type, data: Any, prefix: str) -> Any:
    if dataclasses.is_dataclass(data):
        data = dataclasses.asdict(data)
    if not hasattr(data, "keys"):
        raise ConfigError(prefix.rstrip(".") or "config", f"must be a mapping, got {data!r}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    for key in data.keys():
        if key not in names:
            raise ConfigError(f"{prefix}{key}", "unknown key")
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            continue
        key = f"{prefix}{f.name}"
        hint = hints[f.name]
        if dataclasses.is_dataclass(hint):
            kwargs[f.name] = _from_mapping(hint, data[f.name], key + ".")
        else:
            kwargs[f.name] = _coerce(key, hint, data[f.name])
    return cls(**kwargs)


#: Every key's default, by section (what a key that an older store lacks meant there).
_DEFAULTS = Config().to_dict()
