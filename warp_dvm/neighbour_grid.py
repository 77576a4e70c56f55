"""The geometry of the neighbour lists' hash grid: its cells, where each replica of a batch is
filed, the rounding of its coordinates and where exited swimmers are parked.

A plain function of the box, the pair force's cutoff, the displacement budgets and the batch, with
no device and no kernel: ``parameters.build_parameters`` fills the kernels' ``ModelParams`` from
it, and ``neighbours.NeighbourList`` makes the grid of its dimensions. It lives apart from
``neighbours`` so that the parameters, which the lists' kernels take, need not import them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import grid_cells

#: Cell ranges cost 8 bytes a cell: the grid holds at most this many cells a slot (and at least
#: ``MIN_CELLS``) before z aliases, a cell then also holding swimmers of other depths or replicas,
#: which the queries reject.
CELLS_PER_SLOT = 4
MIN_CELLS = 1 << 16
#: Cells between the bottom and the park depth, and below the park depth in a replica's column.
PARK_CELLS = 3


@dataclass(frozen=True)
class GridGeometry:
    """The hash grid of a batch (lengths in sigma)."""

    cell: float  # the cell width: the query radius of a reference swimmer for its partners that are not fast
    dims: tuple  # (nx, ny, nz) cells
    nz_full: int  # cells of one replica's whole column, from the surface to below the park depth
    park_depth: float  # where exited swimmers are parked: below the bottom and beyond any cutoff
    replica_offset: float  # z shift in the grid from one replica to the next
    rounding: float  # float32 rounding of the grid coordinates, added to every reach
    scale_x: float  # x and y are scaled so that a whole number of cells spans lx and ly
    scale_y: float


def grid_geometry(lx: float, ly: float, lz: float, cell: float, n: int, n_replicas: int) -> GridGeometry:
    """The grid of ``n_replicas`` columns of ``n`` swimmers in an lx x ly x lz box, in cells at
    least ``cell`` wide (cutoff + the reference budget + the split: 27 cells hold a reference
    swimmer's reach).

    Replica r is filed r * offset cells deeper: whole columns apart when they fit, else with their
    surfaces spread evenly over the grid's depth (replicas then share cells, at a cost in speed
    only, where one's swimmers lie offset cells below another's)."""
    nx, ny = grid_cells(lx, cell), grid_cells(ly, cell)
    park_depth = lz + PARK_CELLS * cell
    nz_full = int(math.ceil(park_depth / cell)) + PARK_CELLS
    slots = n * n_replicas
    nz = max(3, min(nz_full * n_replicas, max(CELLS_PER_SLOT * slots, MIN_CELLS) // (nx * ny)))
    offset_cells = nz_full if nz >= nz_full * n_replicas else max(1, nz // n_replicas)
    replica_offset = offset_cells * cell
    # float32 grid coordinates reach the deepest replica's park depth in z and lx, ly in x, y
    largest = max((n_replicas - 1) * replica_offset + park_depth + cell, lx, ly)
    return GridGeometry(cell=cell, dims=(nx, ny, nz), nz_full=nz_full, park_depth=park_depth,
                        replica_offset=replica_offset, rounding=float(4.0 * np.spacing(np.float32(largest))),
                        scale_x=cell / (lx / nx), scale_y=cell / (ly / ny))
