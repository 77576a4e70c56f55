"""A run as an xarray Dataset, and its tracks in the CF trajectory layout.

    import warp_dvm
    ds = warp_dvm.open_run("outputs/2026-12-13/12-00-00")   # the run folder or its run.zarr
    ds.C_h.sel(time=slice(1500, None)).mean("time").plot()
    ds.track_position.sel(xyz="z").plot.line(x="time")
    warp_dvm.decoded_attrs(ds)["config"]["motility"]["pe"]  # the attributes held as JSON text
    ds.to_netcdf("run.nc")
    traj = warp_dvm.trajectories(ds)                        # dims (trajectory, obs)
    traj.to_netcdf("tracks.nc")                             # what Parcels and OpenDrift write

:func:`open_run` is the store as :mod:`warp_dvm.store` lays it out, cut to the frames written
(a store can be read while its run goes on), with the tracks beside the profiles and CF bounds
on the depth bins. :func:`trajectories` is a view of the same tracks in the layout of CF's
discrete sampling geometries for trajectories (CF-1.10, chapter 9, the multidimensional array
representation), the one the Lagrangian ocean tools write: a ``trajectory`` dimension (one per
tracked swimmer, and per replica of a batch), an ``obs`` dimension (the output frames) and
time as a variable ``time(trajectory, obs)``.

Both are netCDF-ready as they are: netCDF attributes hold text and numbers only, so the store's
mappings and lists (``config``, ``analysis``, ``writers``, ...) are JSON text there, named by
the attribute ``warp_dvm_json_attributes``, and :func:`decoded_attrs` gives them back.

Units: the model's own (sigma, tau_G), each variable saying so in words in its
``description``; or, given the organism's body size sigma in metres and its tau_G in seconds
(``output.sigma_m`` and ``output.tau_g_s``, in the run's config or as arguments), metres and
seconds in UDUNITS form, time in seconds since the run's start.
"""

from __future__ import annotations

import json
import math
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import xarray as xr

from .config import ConfigError
from .store import CF_ATTRIBUTES, CF_CONVENTIONS, RunStore

#: The store's per-track arrays and their names in :func:`open_run`'s Dataset (the prefix keeps
#: ``tracks/w``, a velocity, apart from a batch's ``w``, the replicas' asymmetry W).
TRACK_NAMES = {"position": "track_position", "orientation": "track_orientation", "w": "track_w"}

#: Global attributes copied into the trajectory view.
GLOBAL_KEYS = ("title", "source", "references", "warp_dvm_version", "status", "scale", "frames_written",
               "sigma_m", "tau_G_s", "comment")

#: The global attribute that names the attributes held as JSON text.
JSON_ATTRIBUTES = "warp_dvm_json_attributes"

#: What each variable's quantity is made of, in lengths (sigma) and times (tau_G): the powers
#: by which metres and seconds replace them.
DIMENSIONS = {"time": (0, 1), "z": (1, 0), "z_edges": (1, 0), "z_bounds": (1, 0), "z_star": (1, 0),
              "C_h": (-3, 0), "track_position": (1, 0), "track_w": (1, -1), "species_diameter": (1, 0)}

#: The model's units in words, by the units' text: what a reader of a file without the model's
#: paper needs to make sense of "sigma" and "tau_G" (neither is a UDUNITS unit: UDUNITS reads
#: "sigma" as the Stefan-Boltzmann constant).
_MODEL_WORDS = {
    "sigma": "in swimmer diameters sigma, the model's unit of length",
    "tau_G": "in gyrotactic reorientation times tau_G, the model's unit of time",
    "sigma-3": "swimmers per sigma^3, sigma the swimmer diameter (the model's unit of length)",
    "sigma tau_G-1": "in sigma per tau_G: swimmer diameters per gyrotactic reorientation time, the model's "
                     "units of length and time",
}
_MODEL_HINT = "; output.sigma_m and output.tau_g_s (the organism's sigma in m and tau_G in s) give metres and seconds"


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


def _units_of(store: RunStore, sigma_m, tau_g_s) -> tuple[float | None, float | None]:
    """The organism's sigma [m] and tau_G [s]: the arguments where given, else the run's
    ``output.sigma_m`` and ``output.tau_g_s``; both or neither."""
    if sigma_m is None and tau_g_s is None:
        output = store.attrs.get("config", {}).get("output", {})
        sigma_m, tau_g_s = output.get("sigma_m"), output.get("tau_g_s")
    for key, value in (("output.sigma_m", sigma_m), ("output.tau_g_s", tau_g_s)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                                  or not math.isfinite(value) or value <= 0):
            raise ConfigError(key, f"must be a number > 0, got {value!r}")
    if (sigma_m is None) != (tau_g_s is None):
        missing = "output.tau_g_s" if tau_g_s is None else "output.sigma_m"
        raise ConfigError(missing, "must be given with the other: lengths in metres go with times in seconds")
    return (None, None) if sigma_m is None else (float(sigma_m), float(tau_g_s))


def run_start(store: RunStore) -> str | None:
    """When the run began, in UTC as CF writes a reference time (``2026-12-13 12:00:00``): the
    start of the store's first writer; None for a store with no writer record."""
    writers = store.writers
    started = writers[0].get("started") if writers else None
    if not started:
        return None
    when = datetime.fromisoformat(started)
    if when.tzinfo is not None:
        when = when.astimezone(timezone.utc).replace(tzinfo=None)
    return when.isoformat(sep=" ", timespec="seconds")


def _in_words(ds: xr.Dataset) -> None:
    """A ``description`` for each variable in the model's units, naming sigma and tau_G."""
    for var in ds.variables.values():
        words = _MODEL_WORDS.get(var.attrs.get("units"))
        if words:
            var.attrs.setdefault("description", words + _MODEL_HINT)


def _to_physical(ds: xr.Dataset, sigma_m: float, tau_g_s: float, start: str | None) -> xr.Dataset:
    """``ds`` in metres and seconds: each variable of :data:`DIMENSIONS` scaled by
    sigma_m^a tau_g_s^b, with UDUNITS units; time in seconds since the run's start."""
    units = {(0, 1): "s", (1, 0): "m", (-3, 0): "m-3", (1, -1): "m s-1"}
    words = {(0, 1): "seconds", (1, 0): "metres", (-3, 0): "swimmers per cubic metre", (1, -1): "metres per second"}
    out = ds.copy()
    for name, (a, b) in DIMENSIONS.items():
        if name not in out.variables:
            continue
        var = out.variables[name]
        factor = sigma_m ** a * tau_g_s ** b
        attrs = dict(var.attrs)
        attrs["units"] = units[(a, b)]
        attrs["description"] = (f"in {words[(a, b)]}: the model's value scaled by the organism's sigma = "
                                f"{sigma_m:g} m and tau_G = {tau_g_s:g} s")
        if name == "time":
            if start:
                attrs["units"] = f"seconds since {start}"
                attrs["description"] += f"; seconds since the run's start, {start} UTC"
        scaled = var.copy(data=var.data * factor)
        scaled.attrs = attrs
        out = out.assign_coords({name: scaled}) if name in out.coords else out.assign({name: scaled})
    out.attrs.update({"sigma_m": sigma_m, "tau_G_s": tau_g_s,
                      "comment": f"lengths in metres and times in seconds: the model's sigma = {sigma_m:g} m "
                                 f"(the organism's body size) and tau_G = {tau_g_s:g} s"})
    return out


def netcdf_attrs(attrs: dict) -> dict:
    """``attrs`` as netCDF holds them: text and numbers as they are, anything else (a mapping, a
    list, true or false, null) as JSON text, named in ``warp_dvm_json_attributes``."""
    out, encoded = {}, []
    for key, value in attrs.items():
        if key == JSON_ATTRIBUTES:
            continue
        if isinstance(value, (str, np.number)) or (isinstance(value, (int, float)) and not isinstance(value, bool)):
            out[key] = value
        else:
            out[key] = json.dumps(value, default=_plain)
            encoded.append(key)
    if encoded:
        out[JSON_ATTRIBUTES] = " ".join(encoded)
    return out


def decoded_attrs(ds: xr.Dataset) -> dict:
    """The attributes of a Dataset of :func:`open_run` or :func:`trajectories` (or of a netCDF file
    written from one), those held as JSON text decoded: ``decoded_attrs(ds)["config"]`` is the
    run's config as a mapping again."""
    attrs = dict(ds.attrs)
    for key in str(attrs.pop(JSON_ATTRIBUTES, "")).split():
        if isinstance(attrs.get(key), str):
            attrs[key] = json.loads(attrs[key])
    return attrs


def _plain(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON")


def open_run(path: str | Path | RunStore, *, tracks: bool = True, written_only: bool = True,
             sigma_m: float | None = None, tau_g_s: float | None = None) -> xr.Dataset:
    """The run at ``path`` (a run folder or its ``run.zarr``) as an xarray Dataset.

    Args:
        path: the run folder or the store (its path, or the open :class:`~warp_dvm.store.RunStore`).
        tracks: include the tracked swimmers as ``track_position`` ([replica,] time, track, xyz),
            ``track_orientation`` (the same) and ``track_w`` ([replica,] time, track).
        written_only: keep the frames written so far (``frames_written``); False gives the arrays
            as they are (the same in a store of growing arrays; a format-1 store was made at its
            full length, NaN-filled beyond them).
        sigma_m: the organism's body size sigma [m], given with ``tau_g_s``; by default the
            run's ``output.sigma_m``. Given, the lengths are in metres (``m``), C_h in ``m-3``, w
            in ``m s-1`` and time in seconds since the run's start; not given, in the model's
            sigma and tau_G.
        tau_g_s: the organism's gyrotactic reorientation time tau_G [s], given with
            ``sigma_m``; by default the run's ``output.tau_g_s``.

    Coordinates: ``time`` [tau_G], ``z`` [sigma, positive down] with CF bounds ``z_bounds``,
    ``xyz`` (the labels x, y, z), ``track`` and, for a batch, ``replica`` with each replica's
    ``pe``, ``w`` and ``seed``. Attributes: the store's (``Conventions``, ``config``, ``status``,
    ``analysis``, ...), those that are mappings or lists as JSON text, so that
    ``ds.to_netcdf`` writes them (:func:`decoded_attrs` gives them back). The arrays are lazy
    (dask where it is installed).
    """
    store = path if isinstance(path, RunStore) else RunStore.open(path)
    sigma_m, tau_g_s = _units_of(store, sigma_m, tau_g_s)
    ds = store.xarray()
    edges = ds["z_edges"].values
    ds = ds.assign_coords(z_bounds=(("z", "nv"), np.stack([edges[:-1], edges[1:]], axis=1)))
    ds["z_bounds"].attrs.update({"long_name": "depth of the bin's top and bottom edges", "units": "sigma"})
    if store.batched:
        ds = ds.assign_coords(replica=np.arange(ds.sizes["replica"]), pe=ds["pe"], w=ds["w"], seed=ds["seed"])
    for name in ("time", "step"):
        if name in ds.data_vars:
            ds = ds.set_coords(name)
    if tracks:
        tg = store.xarray("tracks")
        tg = tg.rename({k: v for k, v in TRACK_NAMES.items() if k in tg.variables})
        _with_cf(tg, "tracks/", TRACK_NAMES)
        tg = tg.assign_coords(xyz=["x", "y", "z"], track=np.arange(tg.sizes.get("track", 0)))
        tg["xyz"].attrs["long_name"] = "component: x and y across the column, z depth (positive down)"
        tg["track"].attrs.update({"long_name": "index of the tracked swimmer", "units": "1"})
        ds = ds.merge(tg, combine_attrs="override")
    _with_cf(ds)
    for name, var in list(ds.variables.items()):  # Zarr's variable-width strings: netCDF takes fixed ones
        if var.dtype.kind == "T":
            fixed = np.array([str(v) for v in var.values.ravel()]).reshape(var.shape)
            ds = ds.assign_coords({name: var.copy(data=fixed)}) if name in ds.coords else ds.assign(
                {name: var.copy(data=fixed)})
    ds["z"].attrs["bounds"] = "z_bounds"
    ds.attrs.setdefault("Conventions", CF_CONVENTIONS)
    if written_only:
        ds = ds.isel(time=slice(0, store.frames_written))
    if sigma_m is not None:
        ds = _to_physical(ds, sigma_m, tau_g_s, run_start(store))
    else:
        _in_words(ds)
    ds.attrs = netcdf_attrs(ds.attrs)
    return ds


def trajectories(source, *, sigma_m: float | None = None, tau_g_s: float | None = None) -> xr.Dataset:
    """The tracks of a run in the CF trajectory layout: dims (``trajectory``, ``obs``).

    ``source`` is a run folder, a store, or a Dataset from :func:`open_run` (whose units it
    keeps; ``sigma_m`` and ``tau_g_s`` are for a folder or a store, as in :func:`open_run`).
    Variables, each (trajectory, obs): ``time`` [tau_G], ``x`` and ``y`` [sigma] (unwrapped: a
    swimmer that crosses the periodic side keeps going; ``axis`` X and Y), ``z`` [sigma, depth,
    positive down], ``p_x``, ``p_y``, ``p_z`` (the swimming direction) and ``w`` [sigma / tau_G,
    positive up]; NaN from the frame a swimmer has left the column through the bottom. In metres
    and seconds, x and y also carry the standard names ``projection_x_coordinate`` and
    ``projection_y_coordinate``. Per trajectory: ``trajectory`` (its id, ``cf_role:
    trajectory_id``), ``track``, for a batch ``replica``, ``pe``, ``W`` and ``seed``, and for a
    swarm of several species ``species`` (its name); trajectories run replica by replica, then
    species by species. The run's config is the attribute ``config``, as JSON text, so that the
    view can be written to netCDF as it is.
    """
    if isinstance(source, xr.Dataset):
        if sigma_m is not None or tau_g_s is not None:
            raise ValueError("trajectories: a Dataset keeps the units open_run gave it; pass sigma_m and tau_g_s "
                             "to open_run, or a run folder here")
        ds = source
    else:
        ds = open_run(source, sigma_m=sigma_m, tau_g_s=tau_g_s)
    if "track_position" not in ds:
        raise ValueError("trajectories: the Dataset holds no tracks (open_run(..., tracks=True))")
    # one trajectory per (replica, species, track), in that order, of the dims the run has
    lead = [d for d in ("replica", "species") if d in ds["track_position"].dims]
    order = lead + ["track", "time"]
    pos = ds["track_position"].transpose(*order, "xyz").values
    ori = ds["track_orientation"].transpose(*order, "xyz").values
    w = ds["track_w"].transpose(*order).values
    n_obs = ds.sizes["time"]
    n_track = ds.sizes["track"]
    index = np.indices([ds.sizes[d] for d in lead] + [n_track]).reshape(len(lead) + 1, -1).astype(np.int32)
    n_traj = index.shape[1]
    pos, ori, w = pos.reshape(n_traj, n_obs, 3), ori.reshape(n_traj, n_obs, 3), w.reshape(n_traj, n_obs)
    time = np.broadcast_to(ds["time"].values, (n_traj, n_obs)).copy()
    dims = ("trajectory", "obs")
    length = {k: v for k, v in ds["track_position"].attrs.items() if k in ("units", "description")}
    physical = length.get("units") == "m"

    def horizontal(axis: str) -> dict:
        attrs = {"long_name": f"{axis} position, unwrapped across the periodic side", "axis": axis.upper(), **length}
        if physical:  # the CF standard name wants a length in metres
            attrs["standard_name"] = f"projection_{axis}_coordinate"
        return attrs

    out = xr.Dataset(
        {
            "p_x": (dims, ori[..., 0], {"long_name": "x component of the swimming direction p", "units": "1"}),
            "p_y": (dims, ori[..., 1], {"long_name": "y component of the swimming direction p", "units": "1"}),
            "p_z": (dims, ori[..., 2], {"long_name": "z component of the swimming direction p (positive down)",
                                        "units": "1"}),
            "w": (dims, w, {**CF_ATTRIBUTES["tracks/w"], **_kept(ds["track_w"]),
                            "long_name": "strategy velocity w, positive up"}),
        },
        coords={
            "trajectory": ("trajectory", np.arange(n_traj, dtype=np.int32),
                           {"cf_role": "trajectory_id", "long_name": "tracked swimmer"}),
            "time": (dims, time, {**CF_ATTRIBUTES["time"], **_kept(ds["time"])}),
            "x": (dims, pos[..., 0], horizontal("x")),
            "y": (dims, pos[..., 1], horizontal("y")),
            "z": (dims, pos[..., 2], {"standard_name": "depth", "long_name": "depth", "units": "sigma",
                                      "positive": "down", "axis": "Z", **length}),
            "track": ("trajectory", index[-1],
                      {"long_name": "index of the track in its replica (and species)", "units": "1"}),
        },
    )
    if "replica" in lead:
        rep = index[lead.index("replica")]
        out = out.assign_coords(
            replica=("trajectory", rep, {"long_name": "replica of the batch", "units": "1"}),
            pe=("trajectory", ds["pe"].values[rep], dict(CF_ATTRIBUTES["pe"])),
            W=("trajectory", ds["w"].values[rep], dict(CF_ATTRIBUTES["w"])),
            seed=("trajectory", ds["seed"].values[rep].astype(np.int32), dict(CF_ATTRIBUTES["seed"])))
    if "species" in lead:
        sp = index[lead.index("species")]
        names = np.array([str(name) for name in ds["species"].values])
        out = out.assign_coords(species=("trajectory", names[sp], dict(CF_ATTRIBUTES["species"])))
    attrs = decoded_attrs(ds)
    out.attrs.update({key: attrs[key] for key in GLOBAL_KEYS if key in attrs})
    out.attrs.update({"Conventions": CF_CONVENTIONS, "featureType": "trajectory"})
    if "config" in attrs:
        out.attrs["config"] = attrs["config"]
    out.attrs = netcdf_attrs(out.attrs)
    return out


def _kept(var: xr.DataArray) -> dict:
    """The units of ``var`` and their words, which a derived variable keeps."""
    return {k: v for k, v in var.attrs.items() if k in ("units", "description")}
