"""The one step kernel, compiled from the configured swimming strategy, pair force and flow.

:func:`engine_kernels` builds, once per (strategy, force, one parameter set or several, flow),
the kernels that call the plug-ins: the step, the force check, the displacement budgets, the
strategy's samples and the observers. They share one Warp module, so that a variant compiles
once. The physics lives in the small functions of ``light``, ``motion``, ``random``, ``flows``
and the plug-ins; the kernels only wire them together.

The flow is a compile-time choice: without one (``flow.kind=none``) every ``wp.static(flowing)``
branch is left out of the generated code, so the step is the one of still water, statement for
statement, in the module of the same name. So are several species or replicas of several speeds
(``several``: each swimmer's class, its u0, its parameter set, looked up from its id) and mixed
diameters (``sized``: the pair force at sigma_ij = (sigma_i + sigma_j) / 2): a swarm of one species
of diameter sigma at one u0 compiles neither.
"""


from types import SimpleNamespace

import warp as wp

from .control import BUILT_AT, END, FAULT, INTERVAL, NO_STOP, REBUILD, STEP, STOP
from .flows.base import NoFlowParams, flow_reorientation, flow_time, frame_offset
from .forces import dequantize_force, quantize_force, vec3l
from .geometry import minimum_image, nearest_image, wrap_into_box
from .light import DayState, Environment, day_state_at, light_at
from .motion import gyrotactic_torque, rotational_diffusion_step, swimming_velocity
from .neighbour_kernels import filed_at
from .parameters import ModelParams, Replicas
from .random import STREAM_MOTION, stream_state, unit_disk_point
from .slots import Swarm, in_replica, load_position, replica_of, store_position, with_w, xyz
from .species import species_of
from .warp_settings import KERNEL_OPTIONS

wp.set_module_options(KERNEL_OPTIONS)


@wp.kernel
def day_states(params: ModelParams, environments: wp.array(dtype=Environment), control: wp.array(dtype=int),
               days: wp.array2d(dtype=DayState)):
    """Before a group of steps: the day of each of its steps and parameter sets, once for all
    swimmers."""
    offset, s = wp.tid()
    days[offset, s] = day_state_at(control[STEP] + offset, params.dt, environments[s])


@wp.kernel
def end_group(control: wp.array(dtype=int), steps: int):
    """After a group of ``steps`` launches: count the steps done (up to the stop, and not past
    the end); when a step stopped the group, mark the lists due for a rebuild and record the
    interval since the last build (the host plans the next groups by it); clear the stop for the
    next group."""
    stopped = control[STOP] < steps
    done = wp.min(wp.where(stopped, control[STOP] + 1, steps), control[END] - control[STEP])
    control[STEP] = control[STEP] + done
    control[REBUILD] = wp.where(stopped, 1, 0)
    if stopped:
        control[INTERVAL] = control[STEP] - control[BUILT_AT]
    control[STOP] = NO_STOP


_variants: dict = {}


def _qualified(plugin) -> str:
    """A plug-in's class by module and name: stable across processes, so that a variant's
    compiled module is found in Warp's kernel cache by the next run."""
    cls = type(plugin)
    return f"{cls.__module__}.{cls.__qualname__}".replace(".", "_")


def engine_kernels(strategy, force, one_set: bool, flow=None, several: bool = False,
                   sized: bool = False) -> SimpleNamespace:
    """The kernels that call ``strategy``, ``force`` and ``flow`` (a :class:`~warp_dvm.flows.Flow`,
    None in still water); ``one_set``: every class shares one parameter set, which the kernels
    then take by value (no per-swimmer load of it); ``several``: a class per swimmer to look up
    (several species per replica, or several u0); ``sized``: species of several diameters."""
    key = (type(strategy), type(force), one_set, None if flow is None else type(flow), several, sized)
    if key not in _variants:
        _variants[key] = _build(strategy, force, one_set, flow, several, sized)
    return _variants[key]


def _build(strategy, force, one_set: bool, flow, several: bool, sized: bool) -> SimpleNamespace:
    module = f"warp_dvm_engine.{_qualified(strategy)}.{_qualified(force)}.{'one_set' if one_set else 'sets'}"
    flowing = flow is not None
    if flowing:
        module += f".{_qualified(flow)}"
    if several:
        module += ".species"
    if sized:
        module += ".sized"
    wp.set_module_options(KERNEL_OPTIONS, module=module)
    velocity, top_speed, pair = strategy.velocity, strategy.top_speed, force.force
    StrategyParams, ForceParams = strategy.Params, force.Params
    FlowParams = flow.Params if flowing else NoFlowParams
    flow_sample = flow.sample if flowing else None
    env_type = Environment if one_set else wp.array(dtype=Environment)
    sp_type = StrategyParams if one_set else wp.array(dtype=StrategyParams)

    if one_set:
        @wp.func
        def set_of(replicas: Replicas, r: int) -> int:
            return 0

        @wp.func
        def env_of(environments: env_type, s: int):
            return environments

        @wp.func
        def strategy_of(strategies: sp_type, s: int):
            return strategies
    else:
        @wp.func
        def set_of(replicas: Replicas, r: int) -> int:
            return replicas.classes[r].parameter_set

        @wp.func
        def env_of(environments: env_type, s: int):
            return environments[s]

        @wp.func
        def strategy_of(strategies: sp_type, s: int):
            return strategies[s]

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

    if sized:
        @wp.func
        def pair_diameter(sigma_i: float, j: int, swarm: Swarm, params: ModelParams, replicas: Replicas) -> float:
            """sigma_ij = (sigma_i + sigma_j) / 2 with slot j's partner (of i's replica)."""
            c = class_of(swarm.swimmer[j], replica_of(j, params.n_per_replica), params, replicas)
            return 0.5 * (sigma_i + replicas.classes[c].diameter)
    else:
        @wp.func
        def pair_diameter(sigma_i: float, j: int, swarm: Swarm, params: ModelParams, replicas: Replicas) -> float:
            return 1.0

    @wp.func
    def strategy_velocity(z: float, w_down: float, day: DayState, env: Environment,
                          sp: StrategyParams) -> float:
        """The strategy's w (positive up) at depth z on the day ``day``; 0 with the strategy off."""
        if env.strategy_on == 0:
            return 0.0
        return velocity(z, w_down, light_at(z, day, env), sp)

    @wp.func
    def pair_force(p: wp.vec3, q: wp.vec3, params: ModelParams, fp: ForceParams, sigma: float) -> vec3l:
        """The pair force on a swimmer at p from one at q, in fixed point (zero beyond the cutoff).
        Of mixed diameter sigma = sigma_ij (``sized``): the force of unit diameter with lengths in
        units of sigma, F(d; sigma) = F(d / sigma; 1) / sigma (for WCA the potential
        4 eps [(sigma/r)^12 - (sigma/r)^6] + eps up to 2^(1/6) sigma)."""
        d = minimum_image(p - q, params.lx, params.ly)
        r2 = wp.dot(d, d)
        if wp.static(sized):
            if r2 < params.unit_cutoff2 * sigma * sigma:
                inv = 1.0 / sigma
                return quantize_force(inv * pair(inv * d, (inv * inv) * r2, fp))
            return vec3l()
        if r2 < params.cutoff2:
            return quantize_force(pair(d, r2, fp))
        return vec3l()

    @wp.func
    def total_force(i: int, p: wp.vec3, count: int, positions: wp.array(dtype=wp.vec4), swarm: Swarm,
                    grid: wp.uint64, params: ModelParams, fp: ForceParams, shift: wp.vec3, replicas: Replicas,
                    sigma_i: float) -> wp.vec3:
        """F_i = sum_j F(r_ij) over i's neighbour list (``count`` long at its last build), or over
        the hash grid when the list overflowed. Both visit every pair within the cutoff. In a flow
        the grid's points are where the swimmers were at the build, and the lists' frame has
        drifted by ``shift`` since: the query looks from where p was in that frame. ``sigma_i``: i's
        diameter (``sized``)."""
        total = vec3l()
        if count <= params.neighbour_capacity:
            # two neighbours at a time: both indices, then both positions, are loaded together, so
            # that a list costs half as many round trips to memory
            k = int(0)
            while k + 1 < count:
                j0 = swarm.neighbours[k, i]
                j1 = swarm.neighbours[k + 1, i]
                q0 = load_position(positions, j0)
                q1 = load_position(positions, j1)
                total += pair_force(p, xyz(q0), params, fp, pair_diameter(sigma_i, j0, swarm, params, replicas))
                total += pair_force(p, xyz(q1), params, fp, pair_diameter(sigma_i, j1, swarm, params, replicas))
                k += 2
            if k < count:
                j = swarm.neighbours[k, i]
                total += pair_force(p, xyz(load_position(positions, j)), params, fp,
                                    pair_diameter(sigma_i, j, swarm, params, replicas))
        else:
            # the grid was built with the lists: a neighbour within the cutoff now was filed within
            # cutoff + its budget of p
            r = replica_of(i, params.n_per_replica)
            if wp.static(flowing):
                query = wp.hash_grid_query(grid, filed_at(wrap_into_box(p - shift, params.lx, params.ly), r, params),
                                           params.cutoff + params.budget_max + params.grid_rounding)
            else:
                query = wp.hash_grid_query(grid, filed_at(p, r, params),
                                           params.cutoff + params.budget_max + params.grid_rounding)
            j = int(0)
            while wp.hash_grid_query_next(query, j):
                if j != i and in_replica(j, r, params.n_per_replica):
                    total += pair_force(p, xyz(load_position(positions, j)), params, fp,
                                        pair_diameter(sigma_i, j, swarm, params, replicas))
        return dequantize_force(total)

    @wp.kernel(module=module)
    def step_kernel(
        params: ModelParams,
        environments: env_type,
        strategies: sp_type,
        fp: ForceParams,
        flow: FlowParams,
        swarm: Swarm,
        replicas: Replicas,
        grid: wp.uint64,
        control: wp.array(dtype=int),
        step_offset: int,
        group_steps: int,
        days: wp.array2d(dtype=DayState),
        positions: wp.array(dtype=wp.vec4),
        new_positions: wp.array(dtype=wp.vec4),
        flags: wp.array(dtype=int),
        fault: wp.array(dtype=wp.int64),
    ):
        """One Euler-Maruyama step of every swimmer (paper Eqs. 4-5): forces, strategy,
        self-propulsion, rotational noise, gyrotaxis, the surface and the open bottom; in a flow
        also the flow's velocity, and its vorticity and strain turning p (``flows.base``).

        Steps are launched in groups of ``group_steps`` (a graph each); ``step_offset`` is this
        step's place in its group, and ``days[step_offset]`` its day (``day_states``). A step in
        which a swimmer used up its displacement budget writes its offset to ``control[STOP]``
        (every writer writes the same value); every later step of the group, and every step from
        ``control[END]`` on, is skipped, and the lists are rebuilt before the next group
        (``end_group``). The host expects the group's result in the buffer its last launch writes:
        a skipped last launch copies the positions over where the last step taken wrote them into
        its input buffer (the buffers alternate), and every other skipped launch does nothing.
        """
        i = wp.tid()
        start = control[STEP]
        step = start + step_offset
        last_taken = wp.min(control[STOP], control[END] - start - 1)
        if last_taken < step_offset:
            # the last step taken wrote buffer parity ^ (last_taken + 1); this launch reads parity ^ step_offset
            result_in_input = (step_offset - last_taken) % 2 == 1
            if step_offset == group_steps - 1 and result_in_input:
                store_position(new_positions, i, load_position(positions, i))
            return
        p_w = load_position(positions, i)
        # Every load that depends on no other is issued here, before any branch but the skip test
        # above (which needs only the control array), so that they are in flight together: a step
        # waits on the latency of its chains of loads more than on their bytes. A parked swimmer
        # (one that left through the open bottom) goes through the arithmetic up to the force too,
        # and is then left where it is.
        p = xyz(p_w)
        w_down = p_w[3]
        r = replica_of(i, params.n_per_replica)
        swimmer = swarm.swimmer[i]
        e = swarm.orientation[i]
        count = swarm.neighbour_count[i]
        at_build = swarm.position_at_build[i]  # and the budget
        c = class_of(swimmer, r, params, replicas)  # the replica, for a swarm of one species
        s = set_of(replicas, c)
        day = days[step_offset, s]
        seed = replicas.classes[c].seed
        rotational_amplitude = replicas.classes[c].rotational_amplitude
        gyrotactic_rate = replicas.classes[c].gyrotactic_rate
        u0 = u0_of(c, params, replicas)
        sigma_i = float(1.0)
        if wp.static(sized):
            sigma_i = replicas.classes[c].diameter
        if wp.static(flowing):
            shape_factor = replicas.classes[c].shape_factor
            built_at = control[BUILT_AT]

        w = strategy_velocity(p[2], w_down, day, env_of(environments, s), strategy_of(strategies, s))
        # Everything that does not need the force comes before the neighbour loop, so that fewer
        # values stay live across it: the step at F = 0 (Eq. 4), the new orientation (Eq. 5,
        # stored), the translational noise; the force's displacement dt F / gamma_T is added last.
        if wp.static(flowing):
            here = flow_sample(p, flow_time(step, params.dt), flow)
            q = p + params.dt * (swimming_velocity(e, u0, wp.vec3(), params.gamma_t, w) + here.velocity)
        else:
            q = p + params.dt * swimming_velocity(e, u0, wp.vec3(), params.gamma_t, w)
        state = stream_state(seed, STREAM_MOTION, step, swimmer - r * params.n_per_replica)
        u, v, s2, state = unit_disk_point(state)
        inv = 1.0 / wp.sqrt(s2)
        turned = rotational_diffusion_step(e, rotational_amplitude, wp.sqrt(-2.0 * wp.log(s2)), u * inv, v * inv)
        if wp.static(flowing):
            e_new = wp.normalize(turned + params.dt * (gyrotactic_torque(e, gyrotactic_rate)
                                                       + flow_reorientation(e, here, shape_factor)))
        else:
            e_new = wp.normalize(turned + params.dt * gyrotactic_torque(e, gyrotactic_rate))
        if params.translational_amplitude > 0.0:
            u1, v1, t1, state = unit_disk_point(state)
            u2, v2, t2, state = unit_disk_point(state)
            f1 = wp.sqrt(-2.0 * wp.log(t1) / t1)
            f2 = wp.sqrt(-2.0 * wp.log(t2) / t2)
            q += params.translational_amplitude * wp.vec3(u1 * f1, v1 * f1, u2 * f2)
        if p[2] > params.lz:  # exited through the bottom: parked, no longer moved
            store_position(new_positions, i, p_w)
            return
        swarm.orientation[i] = e_new
        finite = wp.isfinite(e_new)
        if params.interaction_on != 0:
            if wp.static(flowing):
                shift = frame_offset(params.frame_velocity, params.dt, step - built_at)
                q += (params.dt / params.gamma_t) * total_force(i, p, count, positions, swarm, grid, params, fp, shift,
                                                                replicas, sigma_i)
            else:
                q += (params.dt / params.gamma_t) * total_force(i, p, count, positions, swarm, grid, params, fp,
                                                                wp.vec3(), replicas, sigma_i)

        q = wp.vec3(q[0], q[1], wp.max(q[2], 0.0))  # the surface is not crossed: z <- max(z, 0)
        moved = q - p
        too_far = wp.dot(moved, moved) > params.fault_distance * params.fault_distance
        if too_far or not (wp.isfinite(q) and finite):
            flags[FAULT] = 1
            wp.atomic_min(fault, 0, wp.int64(step) * wp.int64(4294967296) + wp.int64(swimmer))

        exited = q[2] > params.lz
        if exited:  # left the column through the open bottom: parked out of every swimmer's reach
            q = wp.vec3(q[0], q[1], params.park_depth)

        img = wp.vec2i(0, 0)
        wrapped = False
        if q[0] >= params.lx:
            q = wp.vec3(q[0] - params.lx, q[1], q[2])
            img = wp.vec2i(1, 0)
            wrapped = True
        elif q[0] < 0.0:
            q = wp.vec3(q[0] + params.lx, q[1], q[2])
            img = wp.vec2i(-1, 0)
            wrapped = True
        if q[1] >= params.ly:
            q = wp.vec3(q[0], q[1] - params.ly, q[2])
            img = img + wp.vec2i(0, 1)
            wrapped = True
        elif q[1] < 0.0:
            q = wp.vec3(q[0], q[1] + params.ly, q[2])
            img = img + wp.vec2i(0, -1)
            wrapped = True
        if wrapped:
            swarm.image[i] = swarm.image[i] + img

        store_position(new_positions, i, with_w(q, w_down))

        if params.interaction_on != 0 and not exited:  # a parked swimmer needs no list
            if wp.static(flowing):
                # in the lists' frame, which the flow's uniform part has carried along since the build
                drift = frame_offset(params.frame_velocity, params.dt, step + 1 - built_at)
                since_build = nearest_image(q - xyz(at_build) - drift, params.lx, params.ly)
            else:
                since_build = minimum_image(q - xyz(at_build), params.lx, params.ly)
            budget = at_build[3]
            if wp.dot(since_build, since_build) > budget * budget:
                control[STOP] = step_offset

    @wp.kernel(module=module)
    def forces_by_swimmer(params: ModelParams, fp: ForceParams, swarm: Swarm, replicas: Replicas, grid: wp.uint64,
                          control: wp.array(dtype=int), positions: wp.array(dtype=wp.vec4),
                          forces: wp.array(dtype=wp.vec3)):
        """The pair force on every swimmer as the step kernel sums it (for checks)."""
        i = wp.tid()
        f = wp.vec3()
        p = xyz(positions[i])
        shift = frame_offset(params.frame_velocity, params.dt, control[STEP] - control[BUILT_AT])
        c = class_of(swarm.swimmer[i], replica_of(i, params.n_per_replica), params, replicas)
        if p[2] <= params.lz:
            f = total_force(i, p, swarm.neighbour_count[i], positions, swarm, grid, params, fp, shift, replicas,
                            replicas.classes[c].diameter)
        forces[swarm.swimmer[i]] = f

    @wp.kernel(module=module)
    def slot_budgets(params: ModelParams, environments: env_type, strategies: sp_type, replicas: Replicas,
                     swarm: Swarm, positions: wp.array(dtype=wp.vec4), budgets: wp.array(dtype=float)):
        """Each slot's displacement budget: how far its swimmer may move before the lists are
        rebuilt [sigma], proportional to its top speed u0 + the strategy's top speed (so that the
        rare fast phenotypes of a Poisson swarm do not force rebuilds for everyone), up to the cap.
        A pair is listed when closer than cutoff + b_i + b_j, so no pair can come within the
        cutoff before one of the two has used up its budget."""
        i = wp.tid()
        c = class_of(swarm.swimmer[i], replica_of(i, params.n_per_replica), params, replicas)
        s = set_of(replicas, c)
        speed = u0_of(c, params, replicas)
        if env_of(environments, s).strategy_on != 0:
            speed += top_speed(positions[i][3], strategy_of(strategies, s))
        if wp.static(flowing):
            speed += params.flow_speed
        budgets[i] = wp.min(params.budget_per_speed * speed, params.budget_cap)

    @wp.kernel(module=module)
    def sample_strategy(dt: float, environment: Environment, sp: StrategyParams, steps: wp.array(dtype=int),
                        z: wp.array(dtype=float), w_down: wp.array(dtype=float), w: wp.array(dtype=float),
                        top: wp.array(dtype=float), z_star: wp.array(dtype=float), rate: wp.array(dtype=float)):
        """The strategy's w at (step, z, w_down) samples, its top speed, and the target depth and
        dI/dt there: what the strategy does where the step would ask it (Fig. 1c, Fig. 5d, Fig. S1,
        the bound test)."""
        k = wp.tid()
        day = day_state_at(steps[k], dt, environment)
        w[k] = strategy_velocity(z[k], w_down[k], day, environment, sp)
        top[k] = wp.where(environment.strategy_on != 0, top_speed(w_down[k], sp), 0.0)
        z_star[k] = day.z_star
        rate[k] = light_at(z[k], day, environment).rate

    sample_flow = None
    if flowing:
        @wp.kernel(module=module)
        def sample_flow(fl: FlowParams, t: float, points: wp.array(dtype=wp.vec3), velocity: wp.array(dtype=wp.vec3),
                        vorticity: wp.array(dtype=wp.vec3), strain_rate: wp.array(dtype=wp.mat33)):
            """The flow at sample points and time t, by the same function as the step's."""
            k = wp.tid()
            here = flow_sample(points[k], t, fl)
            velocity[k] = here.velocity
            vorticity[k] = here.vorticity
            strain_rate[k] = here.strain_rate

    return SimpleNamespace(module=module, step=step_kernel, forces_by_swimmer=forces_by_swimmer,
                           slot_budgets=slot_budgets, sample_strategy=sample_strategy, sample_flow=sample_flow,
                           strategy_velocity=strategy_velocity, set_of=set_of, env_of=env_of, class_of=class_of,
                           strategy_of=strategy_of, env_type=env_type, strategy_params_type=sp_type,
                           flow_params_type=FlowParams, flowing=flowing)
