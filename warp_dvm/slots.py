"""How swimmer data lie in memory: *slots*.

Every ``performance.sort_every`` steps the slots are re-sorted into cell order (for memory
locality), so a slot holds any swimmer of its replica; ``Swarm.swimmer`` maps a slot to its global
id ``replica * n + local``. Replica r always holds slots [r n, (r + 1) n), so the slot tells the
replica. Random streams, phenotypes and tracks are keyed by the id, never by the slot.

A slot's position is a ``vec4`` (x, y, z, w_down,i): the phenotype travels with the position,
so that one 16-byte load brings a neighbour's position (HOOMD-blue's ``postype`` does the same).
"""

import warp as wp


@wp.struct
class Swarm:
    """Per-slot swimmer data (the positions, with the phenotypes w_down,i, are double-buffered and
    passed apart)."""

    orientation: wp.array(dtype=wp.vec3)
    image: wp.array(dtype=wp.vec2i)  # periodic images crossed in x and y, for unwrapped positions
    swimmer: wp.array(dtype=int)  # global id of the swimmer in this slot
    budget: wp.array(dtype=float)  # displacement budget b_i (neighbours.slot_budgets)
    # (x, y, z, b_i) at the last neighbour-list build: the step's stop test reads both in one load
    position_at_build: wp.array(dtype=wp.vec4)
    neighbour_count: wp.array(dtype=int)
    neighbours: wp.array2d(dtype=int)  # [capacity, slots], column-major for coalesced reads


@wp.func_native("""
#if defined(__CUDA_ARCH__)
const float4 v = reinterpret_cast<const float4*>(positions.data)[i];
return wp::vec4(v.x, v.y, v.z, v.w);
#else
return positions.data[i];
#endif
""")
def load_position(positions: wp.array(dtype=wp.vec4), i: int) -> wp.vec4:
    """positions[i] in one 16-byte load on CUDA (Warp's own indexing makes four 4-byte loads,
    which cost a gather of neighbours three times the memory transactions). ``positions`` must
    be contiguous, as all the engine's are."""
    ...


@wp.func_native("""
#if defined(__CUDA_ARCH__)
reinterpret_cast<float4*>(positions.data)[i] = make_float4(value[0], value[1], value[2], value[3]);
#else
positions.data[i] = value;
#endif
""")
def store_position(positions: wp.array(dtype=wp.vec4), i: int, value: wp.vec4):
    """positions[i] = value in one 16-byte store on CUDA (see ``load_position``)."""
    ...


@wp.func
def xyz(p: wp.vec4) -> wp.vec3:
    """The position (x, y, z) of a slot's (x, y, z, w)."""
    return wp.vec3(p[0], p[1], p[2])


@wp.func
def with_w(p: wp.vec3, w: float) -> wp.vec4:
    """(x, y, z, w): a slot's position with its phenotype w_down,i, or a position with its budget."""
    return wp.vec4(p[0], p[1], p[2], w)


@wp.func
def replica_of(slot: int, n_per_replica: int) -> int:
    """The replica of a slot: replica r holds slots [r n, (r + 1) n)."""
    return slot / n_per_replica


@wp.func
def in_replica(j: int, replica: int, n_per_replica: int) -> bool:
    """Whether slot j belongs to ``replica`` (slots [replica n, (replica + 1) n))."""
    return j >= replica * n_per_replica and j < (replica + 1) * n_per_replica
