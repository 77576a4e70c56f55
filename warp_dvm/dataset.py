"""A run as an xarray Dataset, and its tracks in the CF trajectory layout.

    import warp_dvm
    ds = warp_dvm.open_run("outputs/2026-12-13/12-00-00")   # the run folder or its run.zarr
    ds.C_h.sel(time=slice(1500, None)).mean("time").plot()
    ds.track_position.sel(xyz="z").plot.line(x="time")
    traj = warp_dvm.trajectories(ds)                        # dims (trajectory, obs)
    traj.to_netcdf("tracks.nc")                             # what Parcels and OpenDrift write

:func:`open_run` is the store as :mod:`warp_dvm.store` lays it out, cut to the frames written
(a store can be read while its run goes on), with the tracks beside the profiles and CF bounds
on the depth bins. :func:`trajectories` is a view of the same tracks in the layout of CF's
discrete sampling geometries for trajectories (CF-1.10, chapter 9, the multidimensional array
representation), the one the Lagrangian ocean tools write: a ``trajectory`` dimension (one per
tracked swimmer, and per replica of a batch), an ``obs`` dimension (the output frames) and
time as a variable ``time(trajectory, obs)``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import xarray as xr

from .store import CF_ATTRIBUTES, CF_CONVENTIONS, RunStore

#: The store's per-track arrays and their names in :func:`open_run`'s Dataset (the prefix keeps
#: ``tracks/w``, a velocity, apart from a batch's ``w``, the replicas' asymmetry W).
TRACK_NAMES = {"position": "track_position", "orientation": "track_orientation", "w": "track_w"}

#: Global attributes copied into the trajectory view.
GLOBAL_KEYS = ("title", "source", "references", "warp_dvm_version", "status", "scale", "frames_written")


def _open_group(path: Path, group: str | None = None) -> xr.Dataset:
    # not the consolidated metadata: a running store updates its attributes without it
    return xr.open_zarr(path, group=group, consolidated=False)


def _with_cf(ds: xr.Dataset, prefix: str = "", rename: dict | None = None) -> None:
    """Add :data:`~warp_dvm.store.CF_ATTRIBUTES` to the variables that lack them (stores
    written before the store carried them)."""
    for name, attrs in CF_ATTRIBUTES.items():
        if not name.startswith(prefix):
            continue
        local = name[len(prefix):]
        local = (rename or {}).get(local, local)
        if local in ds.variables and "/" not in local:
            for key, value in attrs.items():
                ds[local].attrs.setdefault(key, value)


def open_run(path: str | Path, *, tracks: bool = True, written_only: bool = True) -> xr.Dataset:
    """The run at ``path`` (a run folder or its ``run.zarr``) as an xarray Dataset.

    Args:
        path: the run folder or the store.
        tracks: include the tracked swimmers as ``track_position`` ([replica,] time, track, xyz),
            ``track_orientation`` (the same) and ``track_w`` ([replica,] time, track).
        written_only: keep the frames written so far (``frames_written``); False gives the whole
            preallocated length, NaN-filled beyond them.

    Coordinates: ``time`` [tau_G], ``z`` [sigma, positive down] with CF bounds ``z_bounds``,
    ``xyz`` (the labels x, y, z), ``track`` and, for a batch, ``replica`` with each replica's
    ``pe``, ``w`` and ``seed``. Attributes: the store's (``Conventions``, ``config``, ``status``,
    ``analysis``, ...). The arrays are lazy (dask where it is installed).
    """
    store = RunStore.open(path)
    ds = _open_group(store.path)
    edges = ds["z_edges"].values
    ds = ds.assign_coords(z_bounds=(("z", "nv"), np.stack([edges[:-1], edges[1:]], axis=1)))
    ds["z_bounds"].attrs.update({"long_name": "depth of the bin's top and bottom edges", "units": "sigma"})
    if store.batched:
        ds = ds.assign_coords(replica=np.arange(ds.sizes["replica"]), pe=ds["pe"], w=ds["w"], seed=ds["seed"])
    for name in ("time", "step"):
        if name in ds.data_vars:
            ds = ds.set_coords(name)
    if tracks:
        tg = _open_group(store.path, "tracks")
        tg = tg.rename({k: v for k, v in TRACK_NAMES.items() if k in tg.variables})
        _with_cf(tg, "tracks/", TRACK_NAMES)
        tg = tg.assign_coords(xyz=["x", "y", "z"], track=np.arange(tg.sizes.get("track", 0)))
        ds = ds.merge(tg, combine_attrs="override")
    _with_cf(ds)
    ds["z"].attrs["bounds"] = "z_bounds"
    ds.attrs.setdefault("Conventions", CF_CONVENTIONS)
    if written_only:
        ds = ds.isel(time=slice(0, store.frames_written))
    return ds


def trajectories(source) -> xr.Dataset:
    """The tracks of a run in the CF trajectory layout: dims (``trajectory``, ``obs``).

    ``source`` is a run folder, a store, or a Dataset from :func:`open_run`. Variables, each
    (trajectory, obs): ``time`` [tau_G], ``x`` and ``y`` [sigma] (unwrapped: a swimmer that
    crosses the periodic side keeps going), ``z`` [sigma, depth, positive down], ``p_x``,
    ``p_y``, ``p_z`` (the swimming direction) and ``w`` [sigma / tau_G, positive up]; NaN from
    the frame a swimmer has left the column through the bottom. Per trajectory:
    ``trajectory`` (its id, ``cf_role: trajectory_id``), ``track`` and, for a batch,
    ``replica``, ``pe``, ``W`` and ``seed``. The run's config is the attribute ``config``, as
    JSON text, so that the view can be written to netCDF as it is.
    """
    ds = source if isinstance(source, xr.Dataset) else open_run(source)
    if "track_position" not in ds:
        raise ValueError("trajectories: the Dataset holds no tracks (open_run(..., tracks=True))")
    batched = "replica" in ds["track_position"].dims
    order = (["replica"] if batched else []) + ["track", "time"]
    pos = ds["track_position"].transpose(*order, "xyz").values
    ori = ds["track_orientation"].transpose(*order, "xyz").values
    w = ds["track_w"].transpose(*order).values
    n_obs = ds.sizes["time"]
    n_track = ds.sizes["track"]
    n_rep = ds.sizes["replica"] if batched else 1
    n_traj = n_rep * n_track
    pos, ori, w = pos.reshape(n_traj, n_obs, 3), ori.reshape(n_traj, n_obs, 3), w.reshape(n_traj, n_obs)
    time = np.broadcast_to(ds["time"].values, (n_traj, n_obs)).copy()
    dims = ("trajectory", "obs")
    out = xr.Dataset(
        {
            "p_x": (dims, ori[..., 0], {"long_name": "x component of the swimming direction p", "units": "1"}),
            "p_y": (dims, ori[..., 1], {"long_name": "y component of the swimming direction p", "units": "1"}),
            "p_z": (dims, ori[..., 2], {"long_name": "z component of the swimming direction p (positive down)",
                                        "units": "1"}),
            "w": (dims, w, dict(CF_ATTRIBUTES["tracks/w"], long_name="strategy velocity w, positive up")),
        },
        coords={
            "trajectory": ("trajectory", np.arange(n_traj, dtype=np.int32),
                           {"cf_role": "trajectory_id", "long_name": "tracked swimmer"}),
            "time": (dims, time, dict(CF_ATTRIBUTES["time"])),
            "x": (dims, pos[..., 0], {"long_name": "x position, unwrapped across the periodic side", "units": "sigma"}),
            "y": (dims, pos[..., 1], {"long_name": "y position, unwrapped across the periodic side", "units": "sigma"}),
            "z": (dims, pos[..., 2], {"standard_name": "depth", "long_name": "depth", "units": "sigma",
                                      "positive": "down", "axis": "Z"}),
            "track": ("trajectory", np.tile(np.arange(n_track, dtype=np.int32), n_rep),
                      {"long_name": "index of the track in its replica", "units": "1"}),
        },
    )
    if batched:
        rep = np.repeat(np.arange(n_rep, dtype=np.int32), n_track)
        out = out.assign_coords(
            replica=("trajectory", rep, {"long_name": "replica of the batch", "units": "1"}),
            pe=("trajectory", ds["pe"].values[rep], dict(CF_ATTRIBUTES["pe"])),
            W=("trajectory", ds["w"].values[rep], dict(CF_ATTRIBUTES["w"])),
            seed=("trajectory", ds["seed"].values[rep].astype(np.int32), dict(CF_ATTRIBUTES["seed"])))
    out.attrs.update({key: ds.attrs[key] for key in GLOBAL_KEYS if key in ds.attrs})
    out.attrs.update({"Conventions": CF_CONVENTIONS, "featureType": "trajectory"})
    if "config" in ds.attrs:
        out.attrs["config"] = json.dumps(ds.attrs["config"])
    return out
