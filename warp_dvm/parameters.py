"""The kernel parameters of a simulation, built from a config and its replicas by one pure
function, :func:`build_parameters` (no device, no arrays: what the engine then uploads).

A batch holds replicas (each its own Pe, W, seed, and optionally its own light, niche and
strategy parameters: ``Replica.overrides``). A replica of several species (``swarm.species``)
holds a *class* per species, c = replica * n_species + species, with the replica's config and the
species' own keys; with one species a class is a replica. Classes that share the light, the niche
and the strategy parameters share a *parameter set*; most batches (a phase diagram over Pe and W)
hold one, and the step kernel then takes that set by value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import warp as wp

from .config import Config
from .light import Environment
from .neighbour_grid import GridGeometry, grid_geometry
from .resolve import Resolved, resolve
from .rules import I_STAR_REFERENCES, SIGMA, TARGET_RULES, ConfigError, renamed_key
from .species import diameters, species_starts
from .strategies.composite import mixed_strategy

#: Config keys that a replica may set for itself (``Replica.overrides``): those of the light, the
#: niche, the strategy, the swimming speed and the gyrotaxis, and the readings of its analysis.
#: Everything else (the box, N, dt, the force) is shared.
REPLICA_KEYS = frozenset({
    "light.enabled", "light.tau_day", "light.i_star", "light.i_star_relative_to", "light.k_d", "light.phase",
    "light.i0", "light.tau0", "light.b", "strategy.enabled", "strategy.h", "strategy.target",
    "strategy.params", "strategy.params.l", "strategy.params.r", "strategy.params.form", "strategy.params.branch",
    "strategy.params.surface", "motility.tau_g",
    "motility.w_up", "motility.shape_factor", "motility.u0", "swarm.phenotype", "swarm.phenotype_quantum",
    "analysis.profile", "analysis.exits",
})


@dataclass(frozen=True)
class Replica:
    """One member of a batch: its Peclet number, asymmetry W and seed, and optionally its own
    values of :data:`REPLICA_KEYS` (dotted config keys; a renamed one, ``strategy.l``, is kept at
    its new name, with a FutureWarning naming it)."""

    pe: float
    w: float
    seed: int
    overrides: dict = field(default_factory=dict, hash=False, compare=True)

    def __post_init__(self):
        if any(renamed_key(key, warn=False) != key for key in self.overrides):  # strategy.l: warned, renamed
            object.__setattr__(self, "overrides", {renamed_key(k): v for k, v in self.overrides.items()})

    def config(self, base: Config) -> Config:
        """The replica's own config: ``base`` with its Pe, W, seed and overrides."""
        unknown = sorted(set(self.overrides) - REPLICA_KEYS)
        if unknown:
            raise ConfigError(unknown[0], "a replica may set only the light, the niche, the strategy, the speed, "
                                          "the gyrotaxis and the analysis readings (parameters.REPLICA_KEYS)")
        return base.replace(**{"motility.pe": self.pe, "motility.w": self.w, "run.seed": self.seed, **self.overrides})

    def to_dict(self) -> dict:
        return {"pe": self.pe, "w": self.w, "seed": self.seed, **({"overrides": dict(self.overrides)}
                                                                  if self.overrides else {})}


@wp.struct
class ModelParams:
    """The scalars every swimmer shares: the box, the motion and the engine, in simulation units."""

    lx: float
    ly: float
    lz: float
    park_depth: float  # where exited swimmers are parked, below the bottom and beyond any cutoff
    dt: float
    u0: float
    gamma_t: float
    translational_amplitude: float  # sqrt(2 D_T dt)
    interaction_on: int
    cutoff: float  # the pair force's cutoff [sigma]
    cutoff2: float
    budget_per_speed: float  # displacement budget per unit of a swimmer's top speed [tau_G]
    budget_max: float  # the largest budget of any swimmer [sigma]
    budget_cap: float  # no budget is larger [sigma]
    budget_split: float  # a swimmer of a larger budget is fast: it finds its partners, they do not find it [sigma]
    grid_width: float  # cell width in grid coordinates
    replica_offset: float  # z shift in the grid from one replica to the next [sigma]
    grid_rounding: float  # float32 rounding of the grid coordinates, added to every reach [sigma]
    grid_scale_x: float
    grid_scale_y: float
    neighbour_capacity: int
    n_per_replica: int
    n_species: int  # species per replica (classes per replica)
    unit_cutoff2: float  # the pair force's cutoff at unit diameter, squared (mixed diameters scale it)
    fault_distance: float  # a step longer than this is a numerical fault [sigma]
    # a background flow (flows.Flow): the velocity of the frame the neighbour lists move in, and
    # the flow's largest speed in it, which each displacement budget counts (0 without a flow)
    frame_velocity: wp.vec3
    flow_speed: float


@wp.struct
class ClassParams:
    """The parameters of one class (replica * n_species + species: the replica, for a swarm of
    one species) that the kernels read."""

    seed: wp.uint32  # the replica's
    rotational_amplitude: float  # sqrt(2 D_R dt)
    gyrotactic_rate: float  # 1 / tau_G, 0 without gyrotaxis
    parameter_set: int  # the class's light, niche and strategy parameters
    shape_factor: float  # G of Jeffery's equation (the flow's strain turns swimmers)
    u0: float  # self-propulsion [sigma / tau_G]
    diameter: float  # sigma_s [sigma]


@wp.struct
class Replicas:
    """The classes' parameters, one row each, and where each species' local ids start.

    One array of rows rather than an array per parameter: Warp's CPU kernels copy every struct
    argument into each task, so each array field would cost its descriptor's bytes per swimmer
    and step."""

    classes: wp.array(dtype=ClassParams)
    species_start: wp.array(dtype=int)  # (n_species + 1,): species k holds local ids [start_k, start_k+1)


@dataclass
class EngineParameters:
    """Everything :func:`build_parameters` derives: device structs (host copies) and host arrays."""

    model: ModelParams
    plugins: Resolved  # the base config, its plug-ins resolved
    strategy: object  # the strategy the engine compiles: the classes' kind, or their kinds together
    replica_configs: list  # each replica's own config
    class_configs: list  # each class's own config (one species alone, its replica's values)
    environments: list  # Environment of each parameter set
    strategy_params: list  # the strategy's Params of each parameter set
    parameter_set: np.ndarray  # (class,) int32, each class's light, niche and strategy parameters
    seed: np.ndarray  # (class,) uint32, the replica's
    rotational_amplitude: np.ndarray  # (class,) float32
    gyrotactic_rate: np.ndarray  # (class,) float32
    shape_factor: np.ndarray  # (class,) float32, G
    u0: np.ndarray  # (class,) float32
    diameter: np.ndarray  # (class,) float32
    species_start: np.ndarray  # (n_species + 1,) int32
    mean_w_down: np.ndarray  # (class,) float32, W w_up
    phenotype_quantum: np.ndarray  # (class,) float32 [sigma / tau_G]
    poisson: np.ndarray  # (class,) int32, 1 for Poisson phenotypes
    grid: GridGeometry  # the neighbour lists' hash grid
    budget_split: float  # as set [sigma]; model.budget_split is the one in use once phenotypes are drawn
    interacting: bool
    flow: object = None  # flows.ResolvedFlow, None in still water

    @property
    def n_sets(self) -> int:
        return len(self.environments)

    def class_rows(self) -> np.ndarray:
        """The classes' ``ClassParams`` rows, as the structured NumPy array a Warp array is made
        from: each field from the array of its name."""
        rows = np.zeros(len(self.seed), dtype=ClassParams.numpy_dtype())
        for name in rows.dtype.names:
            rows[name] = getattr(self, name)
        return rows

    @property
    def grid_dims(self) -> tuple:
        """The hash grid's cells (nx, ny, nz)."""
        return self.grid.dims

    @property
    def nz_full(self) -> int:
        """Cells of one replica's whole column."""
        return self.grid.nz_full

    @property
    def n_species(self) -> int:
        return len(self.species_start) - 1

    @property
    def per_class(self) -> bool:
        """Whether the step must look up each swimmer's class: several species, or replicas of
        several swimming speeds u0 (else the class is the replica and u0 the config's)."""
        return self.n_species > 1 or bool((self.u0 != self.u0[0]).any())

    @property
    def sized(self) -> bool:
        """Whether a species' diameter differs from sigma = 1 (the pair force then mixes them)."""
        return bool((self.diameter != 1.0).any())

    @property
    def set_of_replica(self) -> np.ndarray:
        """(replica,) the parameter set of each replica's first species."""
        return self.parameter_set[::self.n_species]


def environment(config: Config) -> Environment:
    """The light field and niche of ``config`` (paper Eqs. 1-2)."""
    li, st = config.light, config.strategy
    e = Environment()
    e.light_on = int(li.enabled)
    e.i0, e.k_d, e.tau_day, e.phase, e.tau0, e.b, e.i_star = li.i0, config.k_d, li.tau_day, li.phase, li.tau0, li.b, \
        li.i_star
    e.i_star_relative_to = I_STAR_REFERENCES.index(li.i_star_relative_to)
    e.h = st.h
    e.target_rule = TARGET_RULES.index(st.target)
    e.strategy_on = int(st.enabled)
    return e


def struct_values(s) -> dict:
    """The fields of a wp.struct instance and their values."""
    return {name: getattr(s, name) for name in s._cls.vars}


def _struct_key(s) -> tuple:
    """The values of a wp.struct instance (and of the structs it holds), to tell parameter sets apart."""
    return tuple((name, _struct_key(v) if hasattr(v, "_cls") else v) for name, v in struct_values(s).items())


def build_parameters(config: Config, replicas: Sequence[Replica]) -> EngineParameters:
    """The kernel parameters of ``config`` with ``replicas`` (validated first): the replicas' and
    their species' configs, the strategy the engine compiles, the parameter sets, the budgets, the
    grid and the scalars every swimmer shares."""
    plugins = resolve(config)
    flow = plugins.flow
    resolved = resolved_replicas(plugins, replicas)
    configs = [r.config for r in resolved]
    # the classes: each replica's species, in order (a replica of one species is one class)
    class_plugins = [c for r in resolved for c in r.classes]
    classes = [c.config for c in class_plugins]
    strategy, kinds = compiled_strategy(class_plugins)
    environments, strategy_params, set_of = parameter_sets(classes, class_plugins, strategy, kinds)
    budgets = Budgets.of(config.performance, classes, class_plugins, flow)
    # the lists and the grid reach the largest pair's cutoff, that of the two largest species
    diameter = np.array([d for _ in configs for d in diameters(config)], np.float32)
    cutoff = plugins.cutoff * float(diameter.max())
    grid = grid_geometry(config.domain.lx, config.domain.ly, config.domain.lz,
                         cutoff + budgets.budget + budgets.split, config.swarm.n, len(replicas))
    interacting = plugins.interacting
    model = model_params(config, plugins, flow, grid, budgets, cutoff, interacting, len(classes) // len(replicas))
    return EngineParameters(
        model=model, plugins=plugins, strategy=strategy, replica_configs=configs, class_configs=classes,
        environments=environments, strategy_params=strategy_params, parameter_set=np.asarray(set_of, np.int32),
        **class_arrays(classes, config.run.dt), diameter=diameter, species_start=species_starts(config),
        grid=grid, budget_split=budgets.split, interacting=interacting, flow=flow)


def resolved_replicas(base: Resolved, replicas: Sequence[Replica]) -> list:
    """Each replica's own config, resolved, its errors named by the replica; a replica whose
    config is another's (the base's, for a replica of the config's own Pe, W and seed) shares its
    resolution, so that each distinct config is checked once."""
    config, done = base.config, [base]
    out = []
    for r, rep in enumerate(replicas):
        try:
            own = rep.config(config)
            same = [d for d in done if d.config == own]
            if not same:
                same = [resolve(own)]
                done.append(same[0])
        except ConfigError as err:
            raise ConfigError(f"replicas[{r}].{err.key}", err.message) from None
        if own.strategy.kind != config.strategy.kind:
            raise ConfigError(f"replicas[{r}].strategy.kind", "every replica runs the strategy of the config")
        out.append(same[0])
    return out


def compiled_strategy(class_plugins: list) -> tuple:
    """The strategy the engine compiles, and the classes' strategy kinds in their first order:
    the classes' one kind, or for species of several kinds one strategy of them all, each
    parameter set naming its kind (``strategies.composite``)."""
    kinds = list(dict.fromkeys(type(cp.strategy) for cp in class_plugins))
    if len(kinds) == 1:
        return class_plugins[0].strategy, kinds
    return mixed_strategy(tuple(next(cp.strategy for cp in class_plugins if type(cp.strategy) is k)
                                for k in kinds)), kinds


def parameter_sets(classes: list, class_plugins: list, strategy, kinds: list) -> tuple:
    """The parameter sets, classes of equal light, niche and strategy parameters sharing one:
    each set's ``Environment`` and strategy ``Params``, and each class's set."""
    keys, environments, strategy_params, set_of = [], [], [], []
    for own, cp in zip(classes, class_plugins):
        env = environment(own)
        sp = cp.strategy_params if len(kinds) == 1 else strategy.params_of(kinds.index(type(cp.strategy)),
                                                                            cp.strategy_params)
        key = (_struct_key(env), _struct_key(sp))
        if key not in keys:
            keys.append(key)
            environments.append(env)
            strategy_params.append(sp)
        set_of.append(keys.index(key))
    return environments, strategy_params, set_of


@dataclass(frozen=True)
class Budgets:
    """The displacement budgets as set [sigma], before the phenotypes are drawn (the lists then
    set each slot's, ``neighbours.NeighbourList.set_budgets``)."""

    budget: float  # of a swimmer of the reference speed: half the skin
    cap: float  # no budget is larger
    split: float  # a swimmer of a larger budget is fast (at the cap or above: none is)
    per_speed: float  # a budget per unit of a swimmer's top speed [tau_G]

    @classmethod
    def of(cls, performance, classes: list, class_plugins: list, flow) -> "Budgets":
        """The budgets of ``performance`` for the reference swimmer: w_down = 0, the fastest
        class's u0 and strategy, and a flow's largest speed in the lists' frame, which carries
        every swimmer on top of its swimming."""
        budget = 0.5 * performance.skin
        swim_speed = max(own.motility.u0 + (cp.strategy.host_top_speed(0.0, cp.strategy_params)
                                            if own.strategy.enabled else 0.0)
                         for own, cp in zip(classes, class_plugins))
        flow_speed = flow.bounds.speed_in_frame if flow is not None else 0.0
        return cls(budget=budget, cap=performance.budget_cap * budget,
                   split=min(performance.budget_split, performance.budget_cap) * budget,
                   per_speed=budget / (swim_speed + flow_speed))


def model_params(config: Config, plugins: Resolved, flow, grid: GridGeometry, budgets: Budgets,
                 cutoff: float, interacting: bool, n_species: int) -> ModelParams:
    """The scalars every swimmer shares."""
    p = ModelParams()
    p.lx, p.ly, p.lz = config.domain.lx, config.domain.ly, config.domain.lz
    p.park_depth = grid.park_depth
    p.dt = config.run.dt
    p.u0 = config.motility.u0  # the step reads it where every class shares it (else each class's own)
    p.gamma_t = config.interaction.gamma_t
    p.translational_amplitude = math.sqrt(2.0 * config.motility.d_t * config.run.dt)
    p.interaction_on = int(interacting)
    p.cutoff = cutoff
    p.cutoff2 = cutoff**2
    p.unit_cutoff2 = plugins.cutoff**2
    p.budget_per_speed = budgets.per_speed
    p.budget_cap = budgets.cap
    p.budget_max = p.budget_split = budgets.budget  # set from the phenotypes once they are drawn
    p.grid_width = grid.cell
    p.replica_offset = grid.replica_offset
    p.grid_rounding = grid.rounding
    p.grid_scale_x, p.grid_scale_y = grid.scale_x, grid.scale_y
    p.neighbour_capacity = config.performance.neighbours
    p.n_per_replica = config.swarm.n
    p.n_species = n_species
    p.fault_distance = SIGMA
    p.frame_velocity = wp.vec3(*(flow.bounds.frame_velocity if flow is not None else (0.0, 0.0, 0.0)))
    p.flow_speed = flow.bounds.speed_in_frame if flow is not None else 0.0
    return p


def class_arrays(classes: list, dt: float) -> dict:
    """The classes' own parameters, an array each (``EngineParameters``' fields of those names)."""
    return dict(
        seed=np.array([c.run.seed for c in classes], np.uint32),
        rotational_amplitude=np.array([math.sqrt(2.0 * c.rotational_diffusion * dt) for c in classes], np.float32),
        gyrotactic_rate=np.array([0.0 if c.motility.tau_g is None else 1.0 / c.motility.tau_g for c in classes],
                                 np.float32),
        shape_factor=np.array([c.motility.shape_factor for c in classes], np.float32),
        u0=np.array([c.motility.u0 for c in classes], np.float32),
        mean_w_down=np.array([c.w_down for c in classes], np.float32),
        phenotype_quantum=np.array([c.swarm.phenotype_quantum * c.motility.u0 for c in classes], np.float32),
        poisson=np.array([int(c.swarm.phenotype == "poisson") for c in classes], np.int32))
