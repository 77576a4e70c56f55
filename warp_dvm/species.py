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

from .config import SIGMA, Config, ConfigError

#: The motility and strategy keys a species may set for itself; the rest of the config is shared.
SPECIES_MOTILITY = ("u0", "pe", "w", "w_up", "tau_g", "shape_factor")
SPECIES_STRATEGY = ("enabled", "kind", "params", "h", "l", "r", "form", "target", "branch", "surface")
#: Its other keys, as the config's keys they set.
SPECIES_SWARM = {"phenotype": "swarm.phenotype", "phenotype_quantum": "swarm.phenotype_quantum",
                 "layer_width": "swarm.layer_width"}


def species_overrides(species, prefix: str = "") -> dict:
    """The dotted config keys species ``species`` (a :class:`~warp_dvm.config.SpeciesConfig`) sets."""
    out = {}
    for section, allowed in (("motility", SPECIES_MOTILITY), ("strategy", SPECIES_STRATEGY)):
        for key, value in getattr(species, section).items():
            if key not in allowed:
                raise ConfigError(f"{prefix}{section}.{key}", f"a species may set only {section}."
                                                              f"{{{', '.join(allowed)}}}; the rest is shared")
            out[f"{section}.{key}"] = value
    if "kind" in species.strategy and "params" not in species.strategy:
        out["strategy.params"] = {}  # another kind's parameters are not this one's
    for name, key in SPECIES_SWARM.items():
        if getattr(species, name) is not None:
            out[key] = getattr(species, name)
    return out


def species_config(config: Config, k: int) -> Config:
    """Species k's own config: the config with the species' keys, its N, and no species list
    (what a run of that species alone in the column would be)."""
    species = config.swarm.species[k]
    prefix = f"swarm.species[{k}]."
    try:
        return config.replace(**{**species_overrides(species, prefix), "swarm.n": species.n, "swarm.species": []})
    except ConfigError as err:
        if err.key.startswith(prefix):
            raise
        raise ConfigError(f"{prefix}{err.key}", err.message) from None


def species_configs(config: Config) -> list:
    """Each species' own config, in order; ``[config]`` for a swarm of one species."""
    if not config.swarm.species:
        return [config]
    return [species_config(config, k) for k in range(len(config.swarm.species))]


def species_names(config: Config) -> list:
    return [sp.name for sp in config.swarm.species] or ["swimmers"]


def species_counts(config: Config) -> list:
    return [sp.n for sp in config.swarm.species] or [config.swarm.n]


def species_starts(config: Config) -> np.ndarray:
    """The first local id of each species, and N: (n_species + 1,) int32."""
    return np.concatenate([[0], np.cumsum(species_counts(config))]).astype(np.int32)


def diameters(config: Config) -> list:
    return [sp.diameter for sp in config.swarm.species] or [SIGMA]


def validate_species(config: Config) -> None:
    """Check ``swarm.species`` (one-line errors naming the key): names, counts that sum to
    ``swarm.n``, diameters, each species' own config, and that the swarm can be placed."""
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
    own = []
    for k in range(len(species)):
        cfg = species_config(config, k)
        try:
            cfg.validate()
        except ConfigError as err:
            raise ConfigError(f"swarm.species[{k}].{err.key}", err.message) from None
        own.append(cfg)
    _check_density(config, own)


def _check_density(config: Config, own: list) -> None:
    """The initial layers, each Normal(H_s, width_s H_s) or uniform over the column, must leave
    room to place every swimmer: where species k's layer lies, the species whose layers overlap
    it hold sum_s n_s sigma_s^3 / (lx ly spread_s) of volume per sigma^3, which must stay below 1
    (random close packing of unit spheres holds about 1.2 per sigma^3; the single-species check
    in Config.validate is this one with sigma = 1)."""
    it, d = config.interaction, config.domain
    if not it.enabled or it.epsilon <= 0:
        return
    layers = []
    for cfg, sp in zip(own, config.swarm.species):
        if cfg.swarm.initial == "layer":
            spread, centre = math.sqrt(2 * math.pi) * cfg.swarm.layer_width * cfg.strategy.h, cfg.strategy.h
        else:
            spread, centre = d.lz, d.lz / 2
        layers.append((centre, max(spread, SIGMA), sp.n * sp.diameter**3))
    for k, (centre, spread, _) in enumerate(layers):
        density = sum(volume / (d.lx * d.ly * s) for c, s, volume in layers if abs(c - centre) < (s + spread) / 2)
        if density > 1.0:
            raise ConfigError("swarm.n", f"the species are too dense to place: {density:.2f} sigma^3 of swimmers "
                                         f"per sigma^3 at the start in the layer of "
                                         f"{config.swarm.species[k].name!r} (enlarge domain.lx, domain.ly)")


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


def summarize_species(store, written: int) -> list:
    """The analysis of a mixed swarm's store, per replica: the whole column's (every species
    pooled, by the replica's config) and, under ``species``, each species' own mu, mu / Lz, alpha
    and regime (by its own config: its niche H; under ``analysis.profile=organism_mean``, of its
    own organisms' time-averaged depths), as plain dicts."""
    from .analysis import summarize

    names = store.species
    s = len(names)
    time, z = store.time()[:written], store.z()
    c = np.asarray(store.c_h()[..., :written, :], np.float64)
    p = np.asarray(store.p_up_mean()[..., :written], np.float64)
    active = store.n_active()[..., :written]
    if not store.batched:
        c, p, active = c[None], p[None], active[None]
    r = c.shape[0]
    classes = store.class_configs()
    organisms = store.organisms()  # (analysis.profile=organism_mean) ([replica,] swimmer), species after species
    if organisms is None:
        own = summarize(store.config, time, z, c.reshape(r * s, *c.shape[2:]), p.reshape(r * s, -1),
                        active.reshape(r * s, -1), classes)
    else:
        organisms = {key: np.asarray(value).reshape(r, -1) for key, value in organisms.items()}
        starts = np.cumsum([0] + [classes[j].swarm.n for j in range(s)])
        own = [summarize(store.config, time, z, c[k, j][None], p[k, j][None], active[k, j][None], [classes[k * s + j]],
                         {key: value[k, starts[j]:starts[j + 1]][None] for key, value in organisms.items()})[0]
               for k in range(r) for j in range(s)]  # each species of its own organisms, of unequal counts
    total = active.sum(1)
    with np.errstate(invalid="ignore", divide="ignore"):
        p_all = np.where(total > 0, (np.nan_to_num(p) * active).sum(1) / np.maximum(total, 1), np.nan)
    pooled = summarize(store.config, time, z, c.sum(1), p_all, total, store.replica_configs(), organisms)
    out = []
    for k in range(r):
        entry = pooled[k].to_dict()
        entry["species"] = [{"name": names[j], "n": classes[k * s + j].swarm.n, **own[k * s + j].to_dict()}
                            for j in range(s)]
        out.append(entry)
    return out
