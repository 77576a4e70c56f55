"""The one module that reads Warp's internal ``wp.HashGrid`` layout.

The neighbour-list build walks the hash grid a row of cells at a time. Warp's own query
(``wp.hash_grid_query_next``) visits the 27 cells around a point one by one, each a round trip
for its range of points. But the cells of one row in x are neighbours in the grid's sorted
order, so their points form one contiguous range: a row costs one round trip, with the ranges
of its cells loaded together. That needs the grid's descriptor (the C++ ``wp::HashGrid`` that a
grid's id points to, on the CPU as on CUDA): its shape, its cell width and the addresses of its
sorted arrays, and the rule by which it files a point in a cell.

Those are Warp internals, so they are checked: :func:`check_warp_version` refuses a Warp
outside the versions this layout was tested with, and :func:`check_layout` files known points
in a small grid and checks that every one is where this module says it is.
"""

from __future__ import annotations

import numpy as np
import warp as wp

#: warp-lang versions (major, minor) whose hash-grid layout this module was tested with.
TESTED_WARP = ((1, 19), (1, 20))


class WarpVersionError(RuntimeError):
    """Warp's hash-grid internals may differ from the layout this module reads."""


def check_warp_version(version: str | None = None) -> None:
    """Raise :class:`WarpVersionError` (one line) unless Warp is a version in ``TESTED_WARP``."""
    version = version or wp.__version__
    major_minor = tuple(int(v) for v in version.split(".")[:2])
    if major_minor not in TESTED_WARP:
        tested = ", ".join(f"{a}.{b}" for a, b in TESTED_WARP)
        raise WarpVersionError(f"warp-lang {version}: warp_dvm reads wp.HashGrid internals tested only with "
                               f"warp-lang {tested}; install one of those (pip install 'warp-lang>=1.19,<1.21')")


@wp.func_native("""
const wp::HashGrid& g = *reinterpret_cast<const wp::HashGrid*>(grid);
return wp::vec3i(g.dim_x, g.dim_y, g.dim_z);
""")
def grid_dims(grid: wp.uint64) -> wp.vec3i:
    """The cells of a hash grid in x, y and z."""
    ...


@wp.func_native("""
return reinterpret_cast<const wp::HashGrid*>(grid)->cell_width_inv;
""")
def grid_cell_width_inv(grid: wp.uint64) -> float:
    """1 / the cell width of a built hash grid (the float the grid itself files points with)."""
    ...


@wp.func_native("""
return uint64_t(reinterpret_cast<const wp::HashGrid*>(grid)->cell_starts);
""")
def grid_cell_starts(grid: wp.uint64) -> wp.uint64:
    """The address of a hash grid's cell starts (read once, then held in a register)."""
    ...


@wp.func_native("""
return uint64_t(reinterpret_cast<const wp::HashGrid*>(grid)->cell_ends);
""")
def grid_cell_ends(grid: wp.uint64) -> wp.uint64:
    """The address of a hash grid's cell ends."""
    ...


@wp.func_native("""
return uint64_t(reinterpret_cast<const wp::HashGrid*>(grid)->point_ids);
""")
def grid_point_ids(grid: wp.uint64) -> wp.uint64:
    """The address of a hash grid's point ids in its sorted order."""
    ...


@wp.func_native("""
const int* s = reinterpret_cast<const int*>(starts);
const int* e = reinterpret_cast<const int*>(ends);
if (last - first <= 2) {  // a row of at most three cells, the common case, without a loop
    const int s0 = s[first];
    const int e0 = e[first];
    const int s1 = last > first ? s[first + 1] : 0;
    const int e1 = last > first ? e[first + 1] : 0;
    const int s2 = last > first + 1 ? s[first + 2] : 0;
    const int e2 = last > first + 1 ? e[first + 2] : 0;
    const int end = e0 > e1 ? (e0 > e2 ? e0 : e2) : (e1 > e2 ? e1 : e2);
    const int start = e0 > s0 ? s0 : (e1 > s1 ? s1 : s2);
    return wp::vec2i(end > 0 ? start : 0, end);
}
int start = 0x7fffffff;
int end = 0;
#pragma unroll 1
for (int c = first; c <= last; ++c) {
    const int cs = s[c];
    const int ce = e[c];
    if (ce > cs) {
        start = start < cs ? start : cs;
        end = end > ce ? end : ce;
    }
}
return wp::vec2i(end > 0 ? start : 0, end);
""")
def cell_run_points(starts: wp.uint64, ends: wp.uint64, first: int, last: int) -> wp.vec2i:
    """[start, end) in the grid's sorted order of the points of cells first..last, consecutive
    cells of one row (an empty cell has start = end = 0). The points are sorted by cell, so the
    first non-empty cell starts the range and the last one ends it."""
    ...


@wp.func_native("""
return reinterpret_cast<const int*>(ids)[k];
""")
def point_id(ids: wp.uint64, k: int) -> int:
    """The point (slot) at place k of the grid's sorted order."""
    ...


@wp.func
def grid_coordinate(v: float) -> int:
    """The cell coordinate of v (in cell widths), as Warp's hash grid computes it."""
    return int(wp.floor(v))


@wp.func
def periodic_cell(c: int, cells: int) -> int:
    """Cell coordinate c folded into [0, cells), as Warp's hash grid folds it."""
    return (c % cells + cells) % cells


@wp.func
def cell_index(cx: int, cy: int, cz: int, dims: wp.vec3i) -> int:
    """The linear index of folded cell (cx, cy, cz), x fastest, as Warp's hash grid orders cells."""
    return (cz * dims[1] + cy) * dims[0] + cx


@wp.kernel
def _where_filed(grid: wp.uint64, points: wp.array(dtype=wp.vec3), out: wp.array(dtype=wp.vec3i)):
    """For point i: (the cell this module computes, the cell range that holds it, dims check)."""
    k = wp.tid()
    ids = grid_point_ids(grid)
    i = point_id(ids, k)
    dims = grid_dims(grid)
    inv = grid_cell_width_inv(grid)
    p = points[i] * inv
    c = cell_index(periodic_cell(grid_coordinate(p[0]), dims[0]), periodic_cell(grid_coordinate(p[1]), dims[1]),
                   periodic_cell(grid_coordinate(p[2]), dims[2]), dims)
    span = cell_run_points(grid_cell_starts(grid), grid_cell_ends(grid), c, c)
    out[i] = wp.vec3i(k, span[0], span[1])


_checked: set = set()


def check_layout(device) -> None:
    """File 200 known points, some outside the grid's extent, in a 3 x 4 x 5 grid and check that
    each lies in the sorted range of the cell this module computes for it (once per device).
    Raises :class:`WarpVersionError` if not: the walk of the grid would miss pairs."""
    key = str(device)
    if key in _checked:
        return
    check_warp_version()
    rng = np.random.default_rng(0)
    pts = rng.uniform(-2.0, 9.0, (200, 3)).astype(np.float32)
    points = wp.array(pts, dtype=wp.vec3, device=device)
    grid = wp.HashGrid(3, 4, 5, device=device)
    grid.build(points, 1.5)
    out = wp.zeros(len(pts), dtype=wp.vec3i, device=device)
    wp.launch(_where_filed, len(pts), inputs=[grid.id, points, out], device=device)
    place, start, end = out.numpy().T
    if not ((start <= place) & (place < end)).all():
        raise WarpVersionError(f"warp-lang {wp.__version__}: wp.HashGrid does not file points as warp_dvm "
                               f"reads them; use warp-lang 1.19 or 1.20")
    _checked.add(key)
