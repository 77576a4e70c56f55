"""Several species in one water column (``swarm.species``, docs/species_and_flow.md).

A species is a set of the config's own keys (its motility, strategy, phenotypes, initial layer)
and a diameter. Species k of a replica holds the swimmers of local ids [start_k, start_k+1), in
the order the species are listed, so that a swimmer's species follows from its id alone: the
random streams, keyed by the id, are those of a single-species run of the same ids, and replica r
of a batch holds what its solo run holds.

The engine works by *class*, c = replica * n_species + species: each class has its own config
(the replica's, with the species' keys), its parameter set, its motility and its diameter. With
one species (no ``swarm.species``, the default) a class is a replica and every array is what it
was before species existed.
"""

import math

import numpy as np
import warp as wp

from .rules import RENAMED_KEYS, SIGMA, ConfigError, renamed_key

#: The motility and strategy keys a species may set for itself; the rest of the config is shared.
SPECIES_MOTILITY = ("u0", "pe", "w", "w_up", "tau_g", "shape_factor")
SPECIES_STRATEGY = ("enabled", "kind", "params", "h", "target")
#: Its other keys, as the config's keys they set.
SPECIES_SWARM = {"phenotype": "swarm.phenotype", "phenotype_quantum": "swarm.phenotype_quantum",
                 "layer_width": "swarm.layer_width"}


def species_overrides(species, prefix: str = "", kind: str | None = None) -> dict:
    """The dotted config keys species ``species`` (a :class:`~warp_dvm.config.SpeciesConfig`) sets,
    over a config whose strategy is of kind ``kind``. Where the species keeps that kind its
    ``strategy.params`` go over the config's, key by key (a species that changes L alone keeps the
    config's R and readings); a species of another kind takes only its own."""
    strategy = _species_strategy(species)
    out = {}
    for section, values, allowed in (("motility", species.motility, SPECIES_MOTILITY),
                                     ("strategy", strategy, SPECIES_STRATEGY)):
        for key, value in values.items():
            if key not in allowed:
                raise ConfigError(f"{prefix}{section}.{key}", f"a species may set only {section}."
                                                              f"{{{', '.join(allowed)}}}; the rest is shared")
            out[f"{section}.{key}"] = value
    if strategy.get("kind", kind) == kind:
        for key, value in (out.pop("strategy.params", None) or {}).items():
            out[f"strategy.params.{key}"] = value
    elif "params" not in strategy:
        out["strategy.params"] = {}  # another kind's parameters are not this one's
    for name, key in SPECIES_SWARM.items():
        if getattr(species, name) is not None:
            out[key] = getattr(species, name)
    return out


def _species_strategy(species) -> dict:
    """The species' strategy keys, a renamed one (``strategy.l``, :data:`warp_dvm.rules.RENAMED_KEYS`)
    read in its ``params`` with a FutureWarning naming the new key (a species built in Python; one
    read from a dict was upgraded as the config was read)."""
    strategy = dict(species.strategy)
    for key in list(strategy):
        if f"strategy.{key}" in RENAMED_KEYS:
            new = renamed_key(f"strategy.{key}").rsplit(".", 1)[1]
            strategy["params"] = {new: strategy.pop(key), **(strategy.get("params") or {})}
    return strategy


def species_config(config, k: int):
    """Species k's own config: the config with the species' keys, its N, and no species list
    (what a run of that species alone in the column would be)."""
    species = config.swarm.species[k]
    prefix = f"swarm.species[{k}]."
    try:
        own = species_overrides(species, prefix, config.strategy.kind)
        return config.replace(**{**own, "swarm.n": species.n, "swarm.species": []})
    except ConfigError as err:
        if err.key.startswith(prefix):
            raise
        raise ConfigError(f"{prefix}{err.key}", err.message) from None


def species_configs(config) -> list:
    """Each species' own config, in order; ``[config]`` for a swarm of one species."""
    if not config.swarm.species:
        return [config]
    return [species_config(config, k) for k in range(len(config.swarm.species))]


def species_names(config) -> list:
    return [sp.name for sp in config.swarm.species] or ["swimmers"]


def species_counts(config) -> list:
    return [sp.n for sp in config.swarm.species] or [config.swarm.n]


def species_starts(config) -> np.ndarray:
    """The first local id of each species, and N: (n_species + 1,) int32."""
    return np.concatenate([[0], np.cumsum(species_counts(config))]).astype(np.int32)


def diameters(config) -> list:
    return [sp.diameter for sp in config.swarm.species] or [SIGMA]


def validate_species(config) -> None:
    """Check ``swarm.species`` (one-line errors naming the key): names, counts that sum to
    ``swarm.n``, diameters and each species' own config (its plug-ins and the room to place
    the swarm are :func:`warp_dvm.resolve.resolve`'s)."""
    species = config.swarm.species
    names = [sp.name for sp in species]
    for k, sp in enumerate(species):
        key = f"swarm.species[{k}]"
        if not sp.name or names.index(sp.name) != k:
            raise ConfigError(f"{key}.name", f"must be a unique, non-empty name, got {sp.name!r}")
        if sp.n < 1:
            raise ConfigError(f"{key}.n", f"must be >= 1, got {sp.n}")
        if not (math.isfinite(sp.diameter) and sp.diameter > 0):
            raise ConfigError(f"{key}.diameter", f"must be > 0, got {sp.diameter}")
    total = sum(sp.n for sp in species)
    if total != config.swarm.n:
        raise ConfigError("swarm.n", f"must equal the species' total N = {total} (swarm.species[*].n), "
                                     f"got {config.swarm.n}")
    if config.output.tracks > min(sp.n for sp in species):
        raise ConfigError("output.tracks", f"cannot track {config.output.tracks} swimmers of each species: "
                                           f"the smallest has {min(sp.n for sp in species)}")
    for k in range(len(species)):
        cfg = species_config(config, k)
        try:
            cfg.validate()
        except ConfigError as err:
            raise ConfigError(f"swarm.species[{k}].{err.key}", err.message) from None


@wp.func
def species_of(local: int, starts: wp.array(dtype=int), n_species: int) -> int:
    """The species of the swimmer of local id ``local``: species k holds [starts[k], starts[k + 1])."""
    k = int(0)
    while k + 1 < n_species and local >= starts[k + 1]:
        k += 1
    return k


@wp.func
def class_of_swimmer(swimmer: int, n_per_replica: int, n_species: int, starts: wp.array(dtype=int)) -> int:
    """The class replica * n_species + species of the swimmer of global id ``swimmer``."""
    r = swimmer / n_per_replica
    return r * n_species + species_of(swimmer - r * n_per_replica, starts, n_species)
