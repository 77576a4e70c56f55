"""The ground floor: what a config may hold, and the error of a value that breaks it.

Here are :class:`ConfigError`, the choices of the model's readings (their places in these lists
are their codes on the device), the bounds of one time step, and the checks a parameter declares
once, beside its default (HOOMD-blue's ``TypeParameterDict(sigma=positive_real)``)::

    @dataclass
    class MySection:
        #: speed [sigma / tau_G]
        speed: float = param(1.0, positive)

:func:`check_fields` then checks every field of a section by what it declares.

This module imports nothing of the package, so that the schema, the light field and every
plug-in can take these names without reaching up the import graph.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Any, Callable

#: The readings of the paper's ambiguous formulas (docs/model.md), in the order of their codes
#: on the device.
TARGET_RULES = ("niche_floor", "isolume", "printed")
BRANCH_RULES = ("target", "light")
SURFACE_RULES = ("clamp", "dirichlet")
FORMS = ("printed", "richards")
PROFILES = ("concentration", "organism_mean")
EXITS = ("removed", "at_bottom")
I_STAR_REFERENCES = ("i0", "surface_now")
#: The choices of ``output.depth_axis``.
DEPTH_AXES = ("swarm", "full", "log")

#: Bound on the rotational-noise increment per step, ``2 D_R dt``. Above it the
#: Euler-Maruyama orientation update is no longer a small rotation (docs/model.md).
MAX_ROTATIONAL_STEP = 0.1
#: Bound on the deterministic displacement per step, in sigma: the WCA force is stiff and an
#: explicit step that moves a swimmer a good part of its cutoff is not resolved.
MAX_DISPLACEMENT_STEP = 0.05
#: Diameter of the swimmers: the unit of length.
SIGMA = 1.0


class ConfigError(ValueError):
    """A config value that cannot run. ``str()`` is one line that starts with the key."""

    def __init__(self, key: str, message: str):
        self.key = key
        self.message = message
        super().__init__(f"{key}: {message}")


@dataclasses.dataclass(frozen=True)
class Check:
    """A rule a value must meet: ``holds(value)``, else the error says ``must {wording}``; the
    rules ``first`` are checked before it (a bound on a number first wants the number finite)."""

    wording: str
    holds: Callable[[Any], bool]
    first: tuple = ()

    def __call__(self, key: str, value: Any) -> None:
        """Raise a :class:`ConfigError` for ``key`` unless ``value`` meets the rule."""
        for rule in self.first:
            rule(key, value)
        if not self.holds(value):
            raise ConfigError(key, f"must {self.wording}, got {value!r}")


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


finite = Check("be finite", lambda v: _is_number(v) and math.isfinite(v))
positive = Check("be > 0", lambda v: v > 0, (finite,))
non_negative = Check("be >= 0", lambda v: v >= 0, (finite,))


def at_least(bound: float) -> Check:
    """The value is finite and at least ``bound``."""
    return Check(f"be >= {bound:g}", lambda v: v >= bound, (finite,))


def within(low: float, high: float) -> Check:
    """The value lies in the closed interval [low, high]."""
    return Check(f"lie in [{low:g}, {high:g}]", lambda v: low <= v <= high, (finite,))


def one_of(choices: tuple) -> Check:
    """The value is one of ``choices``."""
    return Check(f"be one of {', '.join(map(str, choices))}", lambda v: v in choices)


def param(default: Any, *checks: Check) -> Any:
    """A section's field of default ``default`` that meets ``checks`` (a null value, where the
    field may be null, meets them all): ``speed: float = param(1.0, positive)``."""
    return dataclasses.field(default=default, metadata={"checks": checks})


def check_fields(section, prefix: str) -> None:
    """Check every field of the dataclass instance ``section`` by the checks it declares
    (:func:`param`); errors name the key ``prefix + field``."""
    for f in dataclasses.fields(section):
        value = getattr(section, f.name)
        if value is None:
            continue
        for check in f.metadata.get("checks", ()):
            check(f"{prefix}{f.name}", value)


@dataclasses.dataclass(frozen=True)
class Renamed:
    """A key that moved into its plug-in's ``params``: read at its old place for one version."""

    new: str  # its dotted key now
    owner: str  # the plug-in kind it belongs to: for another kind it meant nothing
    old_default: Any  # its default then (the plug-in's Section holds the same now)


#: The keys renamed in 0.3, by their old dotted names (docs/changelog.md); a config reads them
#: at their new places (:func:`warp_dvm.config.upgraded`).
RENAMED_KEYS = {
    "interaction.epsilon": Renamed("interaction.params.epsilon", "wca", 1.0),
    "strategy.l": Renamed("strategy.params.l", "paper", 7.489330683884977e-05),
    "strategy.r": Renamed("strategy.params.r", "paper", 0.0008612730286467723),
    "strategy.form": Renamed("strategy.params.form", "paper", "richards"),
    "strategy.branch": Renamed("strategy.params.branch", "paper", "target"),
    "strategy.surface": Renamed("strategy.params.surface", "paper", "clamp"),
}


def renamed_key(key: str, warn: bool = True) -> str:
    """The dotted key ``key`` names now: itself, or its new name (with a FutureWarning)."""
    if key not in RENAMED_KEYS:
        return key
    new = RENAMED_KEYS[key].new
    if warn:
        warnings.warn(f"config key {key} is deprecated: use {new} (the old key is read until the next version)",
                      FutureWarning, stacklevel=3)
    return new
