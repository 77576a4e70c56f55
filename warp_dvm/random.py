"""Counter-based random streams.

Every random number is a pure function of (seed, stream, counter, swimmer): no generator
state is stored, so a run is reproducible bit for bit, a resumed run continues the same
streams, and replica r of a batch draws exactly what its solo run draws.
"""

import warp as wp

#: Stream ids: each use of randomness has its own, so that none shares numbers with another.
STREAM_PLACEMENT = 1
STREAM_PHENOTYPE = 2
STREAM_MOTION = 3

PCG_MULTIPLIER = wp.constant(wp.uint32(747796405))
PCG_INCREMENT = wp.constant(wp.uint32(2891336453))
PCG_OUTPUT = wp.constant(wp.uint32(277803737))


@wp.func
def pcg_hash(x: wp.uint32) -> wp.uint32:
    """The PCG-RXS-M-XS 32-bit output permutation, used as an integer hash."""
    state = x * PCG_MULTIPLIER + PCG_INCREMENT
    word = ((state >> ((state >> wp.uint32(28)) + wp.uint32(4))) ^ state) * PCG_OUTPUT
    return (word >> wp.uint32(22)) ^ word


@wp.func
def stream_state(seed: wp.uint32, stream: int, counter: int, swimmer: int) -> wp.uint32:
    """Initial state of the random stream keyed by (seed, stream, counter, swimmer).

    ``counter`` is the step for the motion noise and the attempt for the placement.
    """
    h = pcg_hash(seed ^ pcg_hash(wp.uint32(stream)))
    h = pcg_hash(h ^ wp.uint32(counter))
    return pcg_hash(h ^ wp.uint32(swimmer))


@wp.func
def unit_disk_point(state: wp.uint32):
    """A uniform point (u, v) of the unit disk, by rejection from the square (Marsaglia's polar
    method); returns u, v, s = u^2 + v^2 and the advanced state.

    (u, v) / sqrt(s) is a uniform direction and sqrt(-2 ln s) an independent Rayleigh radius: a
    standard 2-D normal pair without a sine or a cosine. A ``wp.func`` gets a copy of the state,
    so the state is handed back.
    """
    u = 2.0 * wp.randf(state) - 1.0
    v = 2.0 * wp.randf(state) - 1.0
    s = u * u + v * v
    while s >= 1.0 or s == 0.0:
        u = 2.0 * wp.randf(state) - 1.0
        v = 2.0 * wp.randf(state) - 1.0
        s = u * u + v * v
    return u, v, s, state


@wp.func
def rayleigh(u: float) -> float:
    """Radius sqrt(-2 ln(1 - u)) of a standard 2-D normal pair (Box-Muller), u in [0, 1)."""
    return wp.sqrt(-2.0 * wp.log(1.0 - u))
