"""The compile-time variants of the engine's kernels: what a step looks up and what it adds,
chosen once per run, so that a swarm that needs none of it compiles none of it.

A variant is four choices, each a pair of Warp functions of one signature, of which the kernels
are compiled with one (the step kernel itself holds no branch on them):

- ``one_set``: every class shares one parameter set (the light, the niche and the strategy's
  parameters), which the kernels then take by value, with no per-swimmer load of it; else each
  class's set is looked up;
- ``several``: a class per swimmer to look up (several species per replica, c = replica *
  n_species + species, or replicas of several u0); else the class is the replica and u0 the
  config's;
- ``sized``: species of several diameters, the pair force at sigma_ij = (sigma_i + sigma_j) / 2;
  else every pair at sigma;
- ``flowing``: a background flow (``flows.Flow``) carries and turns the swimmers, and the lists'
  frame drifts with its uniform part; in still water (``flow.kind=none``) no flow code is compiled,
  and the step is the one of still water, statement for statement, in the module of that name.

:func:`select` gives the functions of a variant, the types its kernels take and the name of the
Warp module they compile into.
"""

from types import SimpleNamespace

import warp as wp

from .control import BUILT_AT
from .flows.base import FlowSample, NoFlowParams, flow_reorientation, flow_time, frame_offset
from .forces import quantize_force, vec3l
from .geometry import minimum_image, nearest_image, wrap_into_box
from .light import Environment
from .motion import gyrotactic_torque
from .neighbour_kernels import filed_at
from .parameters import ModelParams, Replicas
from .slots import Swarm, replica_of, xyz
from .species import species_of
from .warp_settings import KERNEL_OPTIONS


def _qualified(plugin) -> str:
    """A plug-in's class by module and name: stable across processes, so that a variant's
    compiled module is found in Warp's kernel cache by the next run."""
    cls = type(plugin)
    return f"{cls.__module__}.{cls.__qualname__}".replace(".", "_")


def module_name(strategy, force, one_set: bool, flow, several: bool, sized: bool) -> str:
    """The Warp module of a variant: one a (strategy, force, flow, choices), so that each compiles
    once and is found again in the kernel cache."""
    name = f"warp_dvm_engine.{_qualified(strategy)}.{_qualified(force)}.{'one_set' if one_set else 'sets'}"
    if flow is not None:
        name += f".{_qualified(flow)}"
    if several:
        name += ".species"
    if sized:
        name += ".sized"
    return name


def select(strategy, force, one_set: bool, flow, several: bool, sized: bool) -> SimpleNamespace:
    """The functions and types of one variant (see the module's docstring), in the namespace of
    each part: the parameter sets, the classes, the diameters and the pair force, the flow."""
    module = module_name(strategy, force, one_set, flow, several, sized)
    wp.set_module_options(KERNEL_OPTIONS, module=module)
    env_type = Environment if one_set else wp.array(dtype=Environment)
    sp_type = strategy.Params if one_set else wp.array(dtype=strategy.Params)
    sets = _parameter_sets(one_set, env_type, sp_type)
    classes = _classes(several)
    pairs = _pairs(sized, classes.class_of, force)
    flows = _flow(flow)
    return SimpleNamespace(module=module, flowing=flow is not None, env_type=env_type, strategy_params_type=sp_type,
                           force_params_type=force.Params, **vars(sets), **vars(classes), **vars(pairs), **vars(flows))


def _parameter_sets(one_set: bool, env_type, sp_type) -> SimpleNamespace:
    """A class's parameter set, and a set's light and niche (``Environment``) and strategy
    parameters: taken as they are with one set, looked up with several."""
    if one_set:
        @wp.func
        def set_of(replicas: Replicas, c: int) -> int:
            return 0

        @wp.func
        def env_of(environments: env_type, s: int):
            return environments

        @wp.func
        def strategy_of(strategies: sp_type, s: int):
            return strategies
    else:
        @wp.func
        def set_of(replicas: Replicas, c: int) -> int:
            return replicas.classes[c].parameter_set

        @wp.func
        def env_of(environments: env_type, s: int):
            return environments[s]

        @wp.func
        def strategy_of(strategies: sp_type, s: int):
            return strategies[s]
    return SimpleNamespace(set_of=set_of, env_of=env_of, strategy_of=strategy_of)


def _classes(several: bool) -> SimpleNamespace:
    """A swimmer's class and its u0: looked up from its id with several, else its replica's and
    the config's."""
    if several:
        @wp.func
        def class_of(swimmer: int, r: int, params: ModelParams, replicas: Replicas) -> int:
            """The swimmer's class, replica * n_species + its species (from its local id)."""
            return r * params.n_species + species_of(swimmer - r * params.n_per_replica, replicas.species_start,
                                                     params.n_species)

        @wp.func
        def u0_of(c: int, params: ModelParams, replicas: Replicas) -> float:
            return replicas.classes[c].u0
    else:
        @wp.func
        def class_of(swimmer: int, r: int, params: ModelParams, replicas: Replicas) -> int:
            return r

        @wp.func
        def u0_of(c: int, params: ModelParams, replicas: Replicas) -> float:
            return params.u0
    return SimpleNamespace(class_of=class_of, u0_of=u0_of)


def _pairs(sized: bool, class_of, force) -> SimpleNamespace:
    """A class's diameter, a pair's diameter sigma_ij and the pair force of ``force`` at it, in
    fixed point (zero beyond the cutoff). Of mixed diameter: the force of unit diameter with
    lengths in units of sigma_ij, F(d; sigma) = F(d / sigma; 1) / sigma (for WCA the potential
    4 eps [(sigma/r)^12 - (sigma/r)^6] + eps up to 2^(1/6) sigma)."""
    pair, ForceParams = force.force, force.Params
    if sized:
        @wp.func
        def diameter_of(c: int, replicas: Replicas) -> float:
            return replicas.classes[c].diameter

        @wp.func
        def pair_diameter(sigma_i: float, j: int, swarm: Swarm, params: ModelParams, replicas: Replicas) -> float:
            """sigma_ij = (sigma_i + sigma_j) / 2 with slot j's partner (of i's replica)."""
            c = class_of(swarm.swimmer[j], replica_of(j, params.n_per_replica), params, replicas)
            return 0.5 * (sigma_i + replicas.classes[c].diameter)

        @wp.func
        def pair_force(p: wp.vec3, q: wp.vec3, params: ModelParams, fp: ForceParams, sigma: float) -> vec3l:
            d = minimum_image(p - q, params.lx, params.ly)
            r2 = wp.dot(d, d)
            if r2 < params.unit_cutoff2 * sigma * sigma:
                inv = 1.0 / sigma
                return quantize_force(inv * pair(inv * d, (inv * inv) * r2, fp))
            return vec3l()
    else:
        @wp.func
        def diameter_of(c: int, replicas: Replicas) -> float:
            return 1.0

        @wp.func
        def pair_diameter(sigma_i: float, j: int, swarm: Swarm, params: ModelParams, replicas: Replicas) -> float:
            return 1.0

        @wp.func
        def pair_force(p: wp.vec3, q: wp.vec3, params: ModelParams, fp: ForceParams, sigma: float) -> vec3l:
            d = minimum_image(p - q, params.lx, params.ly)
            r2 = wp.dot(d, d)
            if r2 < params.cutoff2:
                return quantize_force(pair(d, r2, fp))
            return vec3l()
    return SimpleNamespace(diameter_of=diameter_of, pair_diameter=pair_diameter, pair_force=pair_force)


def _flow(flow) -> SimpleNamespace:
    """What a flow adds to a step (``flow``: a :class:`~warp_dvm.flows.Flow`, None in still
    water): the flow where a swimmer is, its velocity added to the swimmer's, its vorticity and
    strain added to the gyrotactic turning (Jeffery, with the class's shape factor G), the drift
    of the lists' frame and where a swimmer was in that frame, and the flow's speed in the
    displacement budgets. In still water each is the identity, or nothing."""
    if flow is None:
        return _still_water()
    FlowParams, flow_sample = flow.Params, flow.sample

    @wp.func
    def flow_at(p: wp.vec3, step: int, params: ModelParams, fl: FlowParams) -> FlowSample:
        return flow_sample(p, flow_time(step, params.dt), fl)

    @wp.func
    def carried(velocity: wp.vec3, here: FlowSample) -> wp.vec3:
        return velocity + here.velocity

    @wp.func
    def reorientation(e: wp.vec3, gyrotactic_rate: float, here: FlowSample, shape_factor: float) -> wp.vec3:
        return gyrotactic_torque(e, gyrotactic_rate) + flow_reorientation(e, here, shape_factor)

    @wp.func
    def shape_factor_of(c: int, replicas: Replicas) -> float:
        return replicas.classes[c].shape_factor

    @wp.func
    def built_at_of(control: wp.array(dtype=int)) -> int:
        return control[BUILT_AT]

    @wp.func
    def lists_frame(params: ModelParams, steps: int) -> wp.vec3:
        """How far the lists' frame has drifted in ``steps`` steps."""
        return frame_offset(params.frame_velocity, params.dt, steps)

    @wp.func
    def query_from(p: wp.vec3, shift: wp.vec3, r: int, params: ModelParams) -> wp.vec3:
        """Where the grid is queried for a swimmer at p: where p was in the lists' frame, which has
        drifted by ``shift`` since the build (the grid's points are where the swimmers were then)."""
        return filed_at(wrap_into_box(p - shift, params.lx, params.ly), r, params)

    @wp.func
    def since_build(q: wp.vec3, at_build: wp.vec4, step: int, built_at: int, params: ModelParams) -> wp.vec3:
        """The displacement from the last build to q after ``step``, in the lists' frame, which the
        flow's uniform part has carried along since the build."""
        drift = frame_offset(params.frame_velocity, params.dt, step + 1 - built_at)
        return nearest_image(q - xyz(at_build) - drift, params.lx, params.ly)

    @wp.func
    def with_flow_speed(speed: float, params: ModelParams) -> float:
        return speed + params.flow_speed

    return SimpleNamespace(flow_params_type=FlowParams, flow_sample=flow_sample, flow_at=flow_at, carried=carried,
                           reorientation=reorientation, shape_factor_of=shape_factor_of, built_at_of=built_at_of,
                           lists_frame=lists_frame, query_from=query_from, since_build=since_build,
                           with_flow_speed=with_flow_speed)


def _still_water() -> SimpleNamespace:
    """The flow's functions in still water: nothing sampled, nothing added."""
    @wp.func
    def flow_at(p: wp.vec3, step: int, params: ModelParams, fl: NoFlowParams) -> FlowSample:
        return FlowSample()

    @wp.func
    def carried(velocity: wp.vec3, here: FlowSample) -> wp.vec3:
        return velocity

    @wp.func
    def reorientation(e: wp.vec3, gyrotactic_rate: float, here: FlowSample, shape_factor: float) -> wp.vec3:
        return gyrotactic_torque(e, gyrotactic_rate)

    @wp.func
    def shape_factor_of(c: int, replicas: Replicas) -> float:
        return 0.0

    @wp.func
    def built_at_of(control: wp.array(dtype=int)) -> int:
        return 0

    @wp.func
    def lists_frame(params: ModelParams, steps: int) -> wp.vec3:
        return wp.vec3()

    @wp.func
    def query_from(p: wp.vec3, shift: wp.vec3, r: int, params: ModelParams) -> wp.vec3:
        return filed_at(p, r, params)

    @wp.func
    def since_build(q: wp.vec3, at_build: wp.vec4, step: int, built_at: int, params: ModelParams) -> wp.vec3:
        return minimum_image(q - xyz(at_build), params.lx, params.ly)

    @wp.func
    def with_flow_speed(speed: float, params: ModelParams) -> float:
        return speed

    return SimpleNamespace(flow_params_type=NoFlowParams, flow_sample=None, flow_at=flow_at, carried=carried,
                           reorientation=reorientation, shape_factor_of=shape_factor_of, built_at_of=built_at_of,
                           lists_frame=lists_frame, query_from=query_from, since_build=since_build,
                           with_flow_speed=with_flow_speed)
