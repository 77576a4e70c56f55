"""Plug-ins named in a config: a built-in name, or ``package.module:Name`` from the user's own
code (Parcels kernels and HOOMD-blue's custom forces are chosen the same way: by the user,
without editing the library)."""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from .config import ConfigError
from .plugin_checks import check_plugin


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


@dataclass(frozen=True)
class ResolvedPlugins:
    """The strategy and the pair force a config names, their checked parameter sections, and the
    values the engine and the checks need from them."""

    strategy: object  # strategies.Strategy
    strategy_section: object
    strategy_params: object  # the strategy's device parameters (its Params struct)
    force: object  # forces.PairForce
    force_section: object
    force_params: object
    cutoff: float  # the pair force's cutoff [sigma]


def plugin_section(plugin, params: dict, key: str):
    """The plug-in's typed parameter section from ``params`` (config key ``key``), checked."""
    from .config import _from_mapping

    if plugin.Section is None:
        if params:
            raise ConfigError(f"{key}.{next(iter(params))}", f"{type(plugin).__name__} takes no {key}")
        return None
    section = _from_mapping(plugin.Section, params, f"{key}.")
    if hasattr(section, "validate"):
        section.validate(f"{key}.")
    return section


def resolved_plugins(config) -> ResolvedPlugins:
    """Resolve and check ``strategy.kind`` and ``interaction.kind`` of ``config``."""
    from .forces import resolve_force
    from .strategies import resolve_strategy
    from .warp_settings import configure_warp

    configure_warp()  # the plug-ins' host evaluations start Warp

    strategy = resolve_strategy(config.strategy.kind)
    strategy_section = plugin_section(strategy, config.strategy.params, "strategy.params")
    force = resolve_force(config.interaction.kind)
    force_section = plugin_section(force, config.interaction.params, "interaction.params")
    return ResolvedPlugins(strategy, strategy_section, strategy.device_params(config, strategy_section),
                           force, force_section, force.device_params(config, force_section),
                           float(force.cutoff(force_section)))
