"""Plug-ins named in a config: a built-in name, or ``package.module:Name`` from the user's own
code (Parcels kernels and HOOMD-blue's custom forces are chosen the same way: by the user,
without editing the library)."""

from __future__ import annotations

import importlib

from .config import _from_mapping
from .plugin_checks import check_plugin
from .rules import ConfigError, check_fields


def load_plugin(key: str, name: str, builtins: dict, base: type):
    """The plug-in ``name`` for config key ``key``: one of ``builtins`` (name -> class) or
    ``package.module:Name``, an instance of a subclass of ``base``, checked against what ``base``
    declares (:mod:`warp_dvm.plugin_checks`). One-line errors name the key."""
    if name in builtins:
        cls = builtins[name]
    elif ":" in name:
        module_name, _, attr = name.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as err:
            raise ConfigError(key, f"cannot import {module_name!r} ({err})") from None
        cls = getattr(module, attr, None)
        if cls is None:
            raise ConfigError(key, f"{module_name!r} has no {attr!r}")
    else:
        raise ConfigError(key, f"unknown {name!r}: use one of {', '.join(builtins)} or package.module:Name")
    plugin = cls() if isinstance(cls, type) else cls
    if not isinstance(plugin, base):
        raise ConfigError(key, f"{name!r} is not a {base.__name__}")
    check_plugin(key, name, plugin, base)
    return plugin


def plugin_section(plugin, params: dict, key: str):
    """The plug-in's typed parameter section from ``params`` (config key ``key``), checked."""
    if plugin.Section is None:
        if params:
            raise ConfigError(f"{key}.{next(iter(params))}", f"{type(plugin).__name__} takes no {key}")
        return None
    section = _from_mapping(plugin.Section, params, f"{key}.")
    check_fields(section, f"{key}.")  # the checks its fields declare (rules.param)
    if hasattr(section, "validate"):
        section.validate(f"{key}.")
    return section
