"""``phase.zarr``: the store of a phase diagram, its layout and its one writer.

=====================  ==========  ==============================================================
array                  dims        meaning
=====================  ==========  ==============================================================
``pe``, ``w``, ``seed``  (run)       each run's (or replica's) point and seed
``mu_over_lz``         (run)       mu / Lz of its n(z)
``alpha``              (run)       the kurtosis alpha of its n(z)
``regime``             (run)       its regime, a code into the attribute ``regimes``
``p_up_mean``          (run)       <up . p> over the analysis window (NaN for a recorded point)
``n_z``                (run, z)    its n(z), the time-averaged C_h over the window [sigma^-3]
``z``                  (z)         the depth bins' centres [sigma]
``grid/pe``            (pe)        the grid's Pe values
``grid/w``             (w)         the grid's W values
``grid/mu_over_lz``    (pe, w)     mu / Lz averaged over each point's replicates (NaN: no run)
``grid/alpha``         (pe, w)     alpha, the same
``grid/regime``        (pe, w)     the regime of the averaged mu and alpha
=====================  ==========  ==============================================================

Attributes: ``regimes``, ``runs``, ``config`` (the diagram's), ``sources`` (each run's store,
``path#replica`` in a batch), ``missing_points`` and ``missing_parts``.

The store is written as the run's store is made (:mod:`warp_dvm.store`): beside its place, every
file atomically, and moved there once whole, so that a failed aggregation (a full disk) leaves
the diagram that was there before.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from .store_files import StoreWriteError, _open_group, consolidate

PHASE_NAME = "phase.zarr"
#: The arrays of one row per run, and their dimensions.
RUN_ARRAYS = {"pe": ["run"], "w": ["run"], "seed": ["run"], "mu_over_lz": ["run"], "alpha": ["run"],
              "regime": ["run"], "p_up_mean": ["run"], "n_z": ["run", "z"], "z": ["z"]}
#: The arrays of the (pe, w) grid, under ``grid/``.
GRID_ARRAYS = {"pe": ["pe"], "w": ["w"], "mu_over_lz": ["pe", "w"], "alpha": ["pe", "w"], "regime": ["pe", "w"]}


def write_phase_store(out_dir: str | Path, runs: dict, grid: dict, attrs: dict) -> Path:
    """Write ``out_dir/phase.zarr`` from ``runs`` and ``grid`` (every array of :data:`RUN_ARRAYS`
    and :data:`GRID_ARRAYS`, by name) and the attributes ``attrs``; returns its path."""
    for given, layout, where in ((runs, RUN_ARRAYS, "runs"), (grid, GRID_ARRAYS, "grid")):
        if set(given) != set(layout):
            raise ValueError(f"phase.zarr's {where}: arrays {sorted(layout)}, not {sorted(given)}")
    path = Path(out_dir) / PHASE_NAME
    making = path.with_name(path.name + ".making")
    try:
        if making.exists():
            shutil.rmtree(making)
        g = _open_group(making, mode="w")
        for name, dims in RUN_ARRAYS.items():
            _put(g, name, runs[name], dims)
        grid_group = g.require_group("grid")
        for name, dims in GRID_ARRAYS.items():
            _put(grid_group, name, grid[name], dims)
        g.attrs.update(attrs)
        consolidate(making)
        if path.exists():
            shutil.rmtree(path)
        making.rename(path)
    except OSError as err:
        raise StoreWriteError(PHASE_NAME, "the phase diagram", err) from err
    return path


def _put(group, name: str, values, dims: list) -> None:
    """One array, a single chunk (a diagram is small)."""
    values = np.asarray(values)
    group.create_array(name, shape=values.shape, dtype=values.dtype, dimension_names=dims,
                       chunks=values.shape or None)[...] = values
