"""The initial state (docs/model.md, "Boundaries and start"): phenotypes w_down,i, positions in a
layer around the niche H (or uniform over the column) without overlaps, orientations uniform on
the sphere. Every draw is keyed by (seed, stream, attempt, swimmer), so replica r draws what its
solo run draws. Each draw takes the swimmer's class (its replica, and its species in a mixed swarm):
its phenotypes, its initial layer and its diameter."""

from __future__ import annotations

import numpy as np
import warp as wp

from .config import ConfigError
from .geometry import minimum_image
from .neighbour_kernels import filed_at
from .parameters import ModelParams, Replicas
from .random import STREAM_PHENOTYPE, STREAM_PLACEMENT, rayleigh, stream_state
from .slots import Swarm, in_replica, replica_of, with_w, xyz
from .species import class_of_swimmer
from .warp_settings import KERNEL_OPTIONS

wp.set_module_options(KERNEL_OPTIONS)

#: Rounds of redraws allowed before a swarm is declared too dense to place.
MAX_PLACEMENT_ROUNDS = 200


@wp.kernel
def draw_phenotypes(swarm: Swarm, replicas: Replicas, mean_w_down: wp.array(dtype=float),
                    quantum: wp.array(dtype=float), poisson: wp.array(dtype=int), n_per_replica: int,
                    n_species: int, positions: wp.array(dtype=wp.vec4)):
    """w_down,i = q k_i, k_i ~ Poisson(w_down / q) with the class's mean and quantum q
    [sigma / tau_G], or the mean for every swimmer (into the fourth component of the positions,
    before the placements)."""
    i = wp.tid()
    r = replica_of(i, n_per_replica)
    c = class_of_swimmer(swarm.swimmer[i], n_per_replica, n_species, replicas.species_start)
    w_down = mean_w_down[c]
    if poisson[c] != 0:
        state = stream_state(replicas.classes[c].seed, STREAM_PHENOTYPE, 0, swarm.swimmer[i] - r * n_per_replica)
        w_down = quantum[c] * float(wp.poisson(state, mean_w_down[c] / quantum[c]))
    positions[i] = with_w(wp.vec3(), w_down)


@wp.kernel
def draw_placements(params: ModelParams, swarm: Swarm, replicas: Replicas, positions: wp.array(dtype=wp.vec4),
                    redraw: wp.array(dtype=int), attempt: int, layer: int, centre: wp.array(dtype=float),
                    layer_sd: wp.array(dtype=float)):
    """Initial position and orientation of every swimmer marked in ``redraw``.

    x, y uniform; z ~ Normal(H, layer_sd) of the class, clipped to [0, lz] (``layer``), or
    uniform; p uniform on the sphere.
    """
    i = wp.tid()
    if redraw[i] == 0:
        return
    r = replica_of(i, params.n_per_replica)
    c = class_of_swimmer(swarm.swimmer[i], params.n_per_replica, params.n_species, replicas.species_start)
    state = stream_state(replicas.classes[c].seed, STREAM_PLACEMENT, attempt,
                         swarm.swimmer[i] - r * params.n_per_replica)
    x = params.lx * wp.randf(state)
    y = params.ly * wp.randf(state)
    z = params.lz * wp.randf(state)
    if layer != 0:
        rad = rayleigh(wp.randf(state))
        z = wp.clamp(centre[c] + layer_sd[c] * rad * wp.cos(2.0 * wp.pi * wp.randf(state)), 0.0, params.lz)
    positions[i] = with_w(wp.vec3(wp.min(x, params.lx * 0.99999994), wp.min(y, params.ly * 0.99999994), z),
                          positions[i][3])
    cz = 2.0 * wp.randf(state) - 1.0
    phi = 2.0 * wp.pi * wp.randf(state)
    sz = wp.sqrt(wp.max(1.0 - cz * cz, 0.0))
    swarm.orientation[i] = wp.vec3(sz * wp.cos(phi), sz * wp.sin(phi), cz)
    swarm.image[i] = wp.vec2i(0, 0)


@wp.kernel
def find_overlaps(params: ModelParams, swarm: Swarm, replicas: Replicas, grid: wp.uint64,
                  positions: wp.array(dtype=wp.vec4),
                  redraw: wp.array(dtype=int), n_redraw: wp.array(dtype=int)):
    """Mark a swimmer for redraw when it lies closer than sigma_ij = (sigma_i + sigma_j) / 2 (sigma
    for a swarm of one diameter) to a lower-id one of its replica."""
    i = wp.tid()
    p = xyz(positions[i])
    me = swarm.swimmer[i]
    r = replica_of(i, params.n_per_replica)
    sigma_i = replicas.classes[class_of_swimmer(me, params.n_per_replica, params.n_species,
                                                replicas.species_start)].diameter
    query = wp.hash_grid_query(grid, filed_at(p, r, params), params.grid_width)
    j = int(0)
    hit = int(0)
    while wp.hash_grid_query_next(query, j):
        if in_replica(j, r, params.n_per_replica) and swarm.swimmer[j] < me:
            d = minimum_image(p - xyz(positions[j]), params.lx, params.ly)
            sigma_j = replicas.classes[class_of_swimmer(swarm.swimmer[j], params.n_per_replica, params.n_species,
                                                        replicas.species_start)].diameter
            sigma = 0.5 * (sigma_i + sigma_j)
            if wp.dot(d, d) < sigma * sigma:
                hit = 1
    redraw[i] = hit
    if hit != 0:
        wp.atomic_add(n_redraw, 0, 1)


def draw_initial_state(engine, neighbours) -> None:
    """Draw the phenotypes, then place every swimmer, redrawing those that overlap one of lower
    id (in rounds) until none does; a swarm too dense to place is refused, naming ``swarm.n``."""
    e, params = engine, engine.parameters
    cfg, n = e.config, e.n_slots
    sw = cfg.swarm
    pos = e.positions
    device_array = lambda values, dtype: wp.array(values, dtype=dtype)  # noqa: E731
    wp.launch(draw_phenotypes, n, inputs=[e.swarm, e.replicas, device_array(params.mean_w_down, float),
                                          device_array(params.phenotype_quantum, float),
                                          device_array(params.poisson, int), e.n, params.n_species, pos])
    configs = params.class_configs
    centre = device_array(np.array([c.strategy.h for c in configs], np.float32), float)
    layer_sd = device_array(np.array([c.swarm.layer_width * c.strategy.h for c in configs], np.float32), float)
    redraw = wp.full(n, 1, dtype=int)
    count = wp.zeros(1, dtype=int)
    layer = int(sw.initial == "layer")
    for attempt in range(MAX_PLACEMENT_ROUNDS):
        wp.launch(draw_placements, n, inputs=[e.model, e.swarm, e.replicas, pos, redraw, attempt, layer, centre,
                                              layer_sd])
        if neighbours is None:  # ideal swimmers may overlap
            return
        neighbours.build_grid(e.current)
        count.zero_()
        wp.launch(find_overlaps, n, inputs=[e.model, e.swarm, e.replicas, neighbours.grid.id, pos, redraw, count])
        if int(count.numpy()[0]) == 0:
            return
    raise ConfigError("swarm.n", f"{e.n} swimmers are too dense to place without overlaps "
                                 f"in {MAX_PLACEMENT_ROUNDS} rounds (enlarge domain.lx, domain.ly)")
