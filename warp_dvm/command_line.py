"""What the commands beside the Hydra app share: ``key=value`` overrides in Hydra's own syntax,
and help text without reStructuredText markup.

``python -m warp_dvm.analyze``, ``warp_dvm.export`` and ``warp_dvm.reproduce`` are argparse
commands (a run folder is their argument, not a config to compose), yet a user who has written
``strategy.params.l=0.002`` after ``python -m warp_dvm`` writes it after them too: the values are
parsed by Hydra's override grammar, so ``null``, ``true``, ``0.5`` and ``[1,2]`` mean there what
they mean on the app's command line.
"""

from __future__ import annotations

import re
from typing import Any, Iterable

from .config import ConfigError, renamed_key


def parse_overrides(items: Iterable[str], allowed: tuple[str, ...] | None = None,
                    what: str = "this command") -> dict[str, Any]:
    """``["strategy.params.l=0.002", ...]`` as ``{"strategy.params.l": 0.002}``, the values typed by Hydra's
    grammar. ``allowed`` (key prefixes) limits the keys; a key outside them, a sweep (``a=1,2``),
    an addition (``+key=``) or a deletion (``~key``) is a :class:`ConfigError` naming the key."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import OverrideType
    from hydra.errors import HydraException

    parser = OverridesParser.create()
    changes: dict[str, Any] = {}
    for item in items:
        key = item.lstrip("+~").split("=", 1)[0] or item
        try:
            override = parser.parse_override(item)
        except HydraException as err:
            raise ConfigError(key, f"not a key=value override ({str(err).splitlines()[0]})") from None
        if override.type != OverrideType.CHANGE:
            raise ConfigError(key, f"{what} takes key=value; +key=value and ~key compose a config, which {what} "
                                   f"does not")
        if override.is_sweep_override():
            raise ConfigError(key, f"{what} takes one value per key, not a sweep")
        if allowed is not None and not any(key == a or (a.endswith(".") and key.startswith(a)) for a in allowed):
            names = ", ".join(a + "*" if a.endswith(".") else a for a in allowed)
            raise ConfigError(key, f"{what} takes only {names}: keys of how a run is read, not of what it ran with")
        changes[key] = override.value()
    return changes


def renamed_overrides(argv: list[str]) -> list[str]:
    """The command line ``argv`` with each renamed key (:data:`warp_dvm.config.RENAMED_KEYS`) of an
    override at its new name, with a FutureWarning naming it, so that Hydra composes it against
    the schema of this version (``interaction.epsilon=0.5`` reads as
    ``interaction.params.epsilon=0.5``)."""
    out = []
    for word in argv:
        prefix = word[:len(word) - len(word.lstrip("+~"))]
        key, eq, value = word[len(prefix):].partition("=")
        out.append(f"{prefix}{renamed_key(key)}{eq}{value}" if eq and not word.startswith("-") else word)
    return out


def plain_text(doc: str) -> str:
    """A docstring as a command's help shows it: ``code`` and :role:`name` as plain words."""
    doc = re.sub(r":\w+:`~?([^`]+)`", r"\1", doc)
    return doc.replace("``", "")
