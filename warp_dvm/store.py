"""``run.zarr``: the one place that knows the layout of a run's store.

Arrays (``dimension_names`` set, so ``xarray.open_zarr`` reads them; frame 0 is the
initial state; a batched run puts a leading ``replica`` dimension on the per-replica ones, and a
swarm of several species a ``species`` dimension after it on C_h, z_star, n_active, p_up_mean
and the tracks, with the coordinates ``species`` (names), ``species_n`` and ``species_diameter``;
a swarm of one species has none, as before species existed):

=====================  ==========================  =========================================
array                  dims                        meaning
=====================  ==========================  =========================================
``time``               (time)                      output times [tau_G]
``step``               (time)                      output steps
``z``                  (z)                         depth-bin centres [sigma], positive down
``z_edges``            (z_edge)                    depth-bin edges [sigma]
``C_h``                ([replica,] time, z)        swimmers per bin / (lx ly dz) [sigma^-3]
``z_star``             ([replica,] time)           target depth z_*(t) [sigma]
``n_active``           ([replica,] time)           swimmers still in the column
``p_up_mean``          ([replica,] time)           mean up.p over swimmers in the column
``tracks/position``    ([replica,] time, track,    tracked swimmers, x and y unwrapped, NaN
                       xyz)                        once they have left through the bottom
``tracks/orientation`` ([replica,] time, track,    their p
                       xyz)
``tracks/w``           ([replica,] time, track)    their strategy velocity w, positive up
``pe``, ``w``, ``seed``  (replica)                 batched runs only: each replica's values
``organism_depth``     ([replica,] swimmer)        each organism's time-averaged depth over
                                                   the analysis window, in the column [sigma]
``organism_in_column`` ([replica,] swimmer)        the share of the window's frames it spent
                                                   in the column
=====================  ==========================  =========================================

The two ``organism_*`` arrays (``analysis.profile=organism_mean``: n(z) is their histogram) are
written once the run is complete.

Arrays start with no frames and grow as frames are written, a chunk of about 1 MB at a time.
Every write is atomic (a file is written beside its place and renamed into it), and the root
``zarr.json`` holds the attributes and the consolidated metadata of every array in one file, so
a reader (``xarray.open_zarr``, ``python -m warp_dvm.analyze``) of a store that is being
written sees the store as it was after some write of whole frames: the arrays' time extent
equals ``frames_written``, and every frame in it is complete. (Stores of format 1 were made at
their full length, NaN-filled; they are read the same way, cut at ``frames_written``, and
resume as format 2.)

Every array carries CF-style ``units`` and ``long_name`` (and ``standard_name`` where the CF
table has one that fits: ``time`` and ``depth``), and the root ``Conventions``, so that xarray
and the ocean-modelling tools read the store as they read theirs; :data:`CF_ATTRIBUTES` holds
them. Lengths are in swimmer diameters (``sigma``) and times in gyrotactic times (``tau_G``):
the model's own units, not UDUNITS ones, so a reader that wants metres and seconds scales by
the sigma and tau_G of the organism at hand. :mod:`warp_dvm.dataset` reads the store as an
xarray Dataset and presents the tracks in the CF trajectory layout.

Attributes: ``config`` (the resolved config), ``status`` (``running``, ``complete``,
``interrupted``, ``failed``), beside a failed status ``failure`` (the one line of what stopped
the run, null again once it resumes), ``warp_dvm_version``, ``warp_version``, ``frames_written``,
in a background flow ``flow`` (its kind and bounds, and for a gridded field its file, grid and
sha256: what the config's path alone does not pin down),
``writers`` (one record per process that ran the store: host, pid, device, versions, the
cluster job) and, after the analysis, ``analysis``.

Checkpoints live in two slots, ``checkpoint/a`` and ``checkpoint/b``, written in turn; the
attribute ``checkpoint`` names the last complete one, so a kill or a failed write while one is
written leaves the other intact.
"""

from __future__ import annotations

import os
import shutil
import socket
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import zarr

from .config import Config, renamed_key
from .store_checkpoints import CheckpointSlots
from .store_files import (  # noqa: F401 - PARTIAL_SUFFIX and consolidate re-exported from here
    CHUNK_BYTES,
    PARTIAL_SUFFIX,
    StoreError,
    StoreWriteError,
    _json_attrs,
    _metadata_documents,
    _open_group,
    consolidate,
    consolidated_root,
    write_file,
)
from .store_reads import StoreReads, Tracks  # noqa: F401 - Tracks re-exported: what tracks() gives
from .store_verify import StoreVerification
from .version import __version__

STORE_NAME = "run.zarr"
#: Store format: 2 grows its arrays frame by frame (1 made them at full length).
FORMAT_VERSION = 2
#: Formats a run may resume (a format-1 store is cut to its checkpoint and goes on as format 2).
RESUMABLE_FORMATS = (1, 2)
#: The CF version whose attributes the store follows.
CF_CONVENTIONS = "CF-1.10"
#: CF attributes of each array, by path: units in the model's own (sigma, tau_G; "1" for
#: counts and ratios), a standard_name only where the CF table has one of that meaning.
CF_ATTRIBUTES = {
    "time": {"standard_name": "time", "long_name": "time", "units": "tau_G", "axis": "T"},
    "step": {"long_name": "time step of the frame", "units": "1"},
    "z": {"standard_name": "depth", "long_name": "depth of the bin centre", "units": "sigma", "positive": "down",
          "axis": "Z"},
    "z_edges": {"long_name": "depth of the bin edges", "units": "sigma", "positive": "down"},
    "C_h": {"long_name": "horizontally averaged concentration of swimmers", "units": "sigma-3"},
    "z_star": {"long_name": "target depth z_*(t)", "units": "sigma", "positive": "down"},
    "n_active": {"long_name": "swimmers still in the column", "units": "1"},
    "p_up_mean": {"long_name": "mean of up . p over the swimmers in the column", "units": "1"},
    "tracks/position": {"long_name": "position of the tracked swimmers (x, y unwrapped; z depth, positive down)",
                        "units": "sigma"},
    "tracks/orientation": {"long_name": "swimming direction p of the tracked swimmers (unit vector)", "units": "1"},
    "tracks/w": {"long_name": "strategy velocity w of the tracked swimmers, positive up", "units": "sigma tau_G-1"},
    "pe": {"long_name": "Peclet number Pe = u0 / (D_R sigma)", "units": "1"},
    "w": {"long_name": "asymmetry W = w_down / w_up", "units": "1"},
    "seed": {"long_name": "seed of the random streams", "units": "1"},
    "organism_depth": {"long_name": "time-averaged depth of each organism over the analysis window, while in the "
                                    "column", "units": "sigma", "positive": "down"},
    "organism_in_column": {"long_name": "share of the analysis window's output frames the organism spent in the "
                                        "column", "units": "1"},
    "species": {"long_name": "name of the species"},
    "species_n": {"long_name": "swimmers of the species", "units": "1"},
    "species_diameter": {"long_name": "diameter of the species' swimmers", "units": "sigma"},
}
#: Arrays with a time dimension, in the order a write of frames fills them.
FRAME_ARRAYS = ("time", "step", "z_star", "C_h", "n_active", "p_up_mean", "tracks/position",
                "tracks/orientation", "tracks/w")


def _time_chunk(n_frames: int, bytes_per_frame: int) -> int:
    return int(max(1, min(n_frames, CHUNK_BYTES // max(bytes_per_frame, 1))))


def writer_record(device: str, device_kind: str, step: int, job: str | None) -> dict:
    """What a store keeps of each process that writes it."""
    import warp

    return {"host": socket.gethostname(), "pid": os.getpid(),
            "started": datetime.now(timezone.utc).isoformat(timespec="seconds"), "from_step": int(step),
            "device": device, "device_kind": device_kind, "warp_version": warp.__version__,
            "warp_dvm_version": __version__, "job": job}


def _make_arrays(g: zarr.Group, config: Config, replicas) -> None:
    """The arrays of the table above in the new store's group ``g``: those with a time dimension
    empty (grown as frames are written), chunked at about :data:`CHUNK_BYTES` in time and one
    replica and species a chunk; the others (the depths, the batch's and the species' values)
    filled; each with its CF attributes."""
    n_frames, bins, tracks = config.n_frames, config.output.bins, config.output.tracks
    lead = (len(replicas),) if replicas else ()
    lead_dims = ["replica"] if replicas else []
    species = config.swarm.species
    if species:
        lead += (len(species),)
        lead_dims += ["species"]

    def make(name, shape, dims, dtype, fill, per_frame_bytes, group=g):
        chunks = list(shape)
        t = dims.index("time") if "time" in dims else None
        if t is not None:
            chunks[t] = _time_chunk(n_frames, per_frame_bytes)
            shape = list(shape)
            shape[t] = 0  # grown as frames are written
            for k in range(t):  # one replica per chunk
                chunks[k] = 1
        chunks = [max(c, 1) for c in chunks]
        return group.create_array(name, shape=tuple(shape), chunks=tuple(chunks), dtype=dtype,
                                  fill_value=fill, dimension_names=dims)

    make("time", (n_frames,), ["time"], "float64", np.nan, 8)
    make("step", (n_frames,), ["time"], "int64", -1, 8)
    make("z_star", lead + (n_frames,), lead_dims + ["time"], "float32", np.nan, 4)
    edges = np.linspace(0.0, config.domain.lz, bins + 1)
    make("z_edges", (bins + 1,), ["z_edge"], "float64", np.nan, 0)[:] = edges
    make("z", (bins,), ["z"], "float64", np.nan, 0)[:] = 0.5 * (edges[1:] + edges[:-1])
    make("C_h", lead + (n_frames, bins), lead_dims + ["time", "z"], "float32", np.nan, 4 * bins)
    make("n_active", lead + (n_frames,), lead_dims + ["time"], "int32", -1, 4)
    make("p_up_mean", lead + (n_frames,), lead_dims + ["time"], "float32", np.nan, 4)
    tg = g.require_group("tracks")
    for name in ("position", "orientation"):
        make(name, lead + (n_frames, tracks, 3), lead_dims + ["time", "track", "xyz"], "float32", np.nan,
             12 * max(tracks, 1), group=tg)
    make("w", lead + (n_frames, tracks), lead_dims + ["time", "track"], "float32", np.nan,
         4 * max(tracks, 1), group=tg)
    tg.attrs["featureType"] = "trajectory"
    if replicas:
        for name, dtype in (("pe", "float64"), ("w", "float64"), ("seed", "int64")):
            make(name, (len(replicas),), ["replica"], dtype, 0, 0)[:] = [getattr(r, name) for r in replicas]
    if species:
        make("species", (len(species),), ["species"], str, "", 0)[:] = np.array([sp.name for sp in species])
        make("species_n", (len(species),), ["species"], "int64", 0, 0)[:] = [sp.n for sp in species]
        make("species_diameter", (len(species),), ["species"], "float64", 0, 0)[:] = [
            sp.diameter for sp in species]
    for name, cf in CF_ATTRIBUTES.items():
        if name in g:
            g[name].attrs.update(cf)


class RunStore(StoreReads, CheckpointSlots, StoreVerification):
    """A run's Zarr store, its only reader and writer. Make with :meth:`create`, open with :meth:`open`.

    Here are the layout, the attributes and the writes of the frames; the typed reads (``c_h``,
    ``tracks``, ...) are :class:`~warp_dvm.store_reads.StoreReads`, the checkpoint slots
    :class:`~warp_dvm.store_checkpoints.CheckpointSlots`, the check of the written chunks
    :class:`~warp_dvm.store_verify.StoreVerification`, and every write goes through the atomic
    files of :mod:`warp_dvm.store_files`. ``group``, the Zarr group itself, is the store's own:
    what others read is what the reads give, so that the layout can change here alone."""

    def __init__(self, path: Path, group: zarr.Group, mode: str = "r"):
        self.path = Path(path)
        self.group = group
        self.mode = mode

    # ------------------------------------------------------------------ creation
    @classmethod
    def create(cls, path: str | Path, config: Config, replicas=None, attrs: dict | None = None) -> "RunStore":
        """Make a new store for ``config``; ``replicas`` (a batch) adds the replica dimension.

        The store is made beside ``path`` and moved there once whole, so a kill while it is
        made leaves no half-made store (only a ``.making`` folder, cleared by the next create).
        """
        import warp

        path = Path(path)
        making = path.with_name(path.name + ".making")
        if making.exists():
            shutil.rmtree(making)
        try:
            g = _open_group(making, mode="w")
            _make_arrays(g, config, replicas)
            species = config.swarm.species
            made = cls(making, g, mode="w")
            made._commit(**{
                "Conventions": CF_CONVENTIONS,
                "title": f"warp_dvm run: Pe = {config.motility.pe:g}, W = {config.motility.w:g}, N = {config.swarm.n}"
                         + (f", {len(replicas)} replicas" if replicas else ""),
                "source": f"warp_dvm {__version__}",
                "references": "Morales et al., Emergent collective dynamics from motile photokinetic organisms",
                "config": config.to_dict(),
                "status": "running",
                "warp_dvm_version": __version__,
                "warp_version": warp.__version__,
                "format_version": FORMAT_VERSION,
                "frames_written": 0,
                "n_frames": config.n_frames,
                "batched": bool(replicas),
                **({"species": [sp.name for sp in species]} if species else {}),
                "writers": [],
                **({"replica_overrides": [dict(r.overrides) for r in replicas]}
                   if replicas and any(r.overrides for r in replicas) else {}),
                **_flow_attrs(config),
                **(attrs or {}),
            })
        except OSError as err:
            raise StoreWriteError(making.name, "the new store", err) from err
        if path.exists():
            shutil.rmtree(path)
        making.rename(path)
        return cls.open(path, mode="r+")

    @classmethod
    def open(cls, path: str | Path, mode: str = "r") -> "RunStore":
        path = Path(path)
        if path.is_dir() and not (path / "zarr.json").exists() and (path / STORE_NAME).exists():
            path = path / STORE_NAME
        if not (path / "zarr.json").exists():
            raise StoreError(f"{path}: not a warp_dvm store (no zarr.json)")
        try:
            g = _open_group(path, mode=mode)
        except Exception as err:  # corrupted metadata
            raise StoreError(f"{path}: cannot open the store: {err}") from None
        return cls(path, g, mode=mode)

    def consolidate(self) -> None:
        self._commit()

    def _commit(self, **attrs) -> None:
        """Write ``attrs`` into the root ``zarr.json`` together with the consolidated metadata of
        the arrays as they are now, in one atomic write (and the same for the ``tracks`` group,
        which xarray opens on its own): a reader of the consolidated metadata never sees the
        attributes of one moment with the arrays of another, nor an array grown before its
        frames were written."""
        try:
            docs = _metadata_documents(self.path)
            groups = ("",) + (("tracks",) if "tracks/zarr.json" in docs else ())
            documents = consolidated_root(docs, _json_attrs(attrs), groups)
            for key in sorted(documents, key=lambda k: k == "zarr.json"):  # the root last
                write_file(self.path / key, documents[key])
        except OSError as err:
            raise StoreWriteError("zarr.json", "the attributes " + ", ".join(sorted(attrs)) if attrs
                                  else "the consolidated metadata", err) from err
        self.group = _open_group(self.path, mode="r+" if self.mode == "w" else self.mode)

    # ------------------------------------------------------------------ attributes
    @property
    def attrs(self) -> dict:
        return dict(self.group.attrs)

    @property
    def config(self) -> Config:
        return Config.from_stored(self.group.attrs["config"])

    @property
    def status(self) -> str:
        return self.group.attrs.get("status", "unknown")

    def set_attrs(self, **attrs) -> None:
        self._commit(**attrs)

    def mark_failed(self, failure: str) -> None:
        """Status ``failed``, with ``failure`` the one line of what stopped the run."""
        self._commit(status="failed", failure=failure)

    def mark_running(self) -> None:
        """Status ``running`` again, as a resume begins: a failure before it is no longer the
        store's (``failure`` null)."""
        self._commit(status="running", **({"failure": None} if self.attrs.get("failure") else {}))

    @property
    def replicas(self) -> list:
        """The batch's replicas (Pe, W, seed and overrides), or [] for a solo run."""
        if not self.batched:
            return []
        from .parameters import Replica

        overrides = self.group.attrs.get("replica_overrides") or [{}] * self.group["pe"].shape[0]
        return [Replica(float(pe), float(w), int(seed), {renamed_key(k, warn=False): v for k, v in o.items()})
                for pe, w, seed, o in zip(self.read("pe"), self.read("w"), self.read("seed"), overrides)]  # as stored

    def replica_configs(self) -> list:
        """Each replica's own config (the run's for a solo run)."""
        config = self.config
        return [r.config(config) for r in self.replicas] or [config]

    @property
    def species(self) -> list:
        """The species' names of a swarm of several, [] for one (no ``species`` dimension)."""
        return list(self.group.attrs.get("species", []))

    def class_configs(self) -> list:
        """The config of each (replica, species) in order, each species alone with its replica's
        values (``species.species_configs``): the replica configs for a swarm of one species."""
        from .species import species_configs

        return [c for own in self.replica_configs() for c in species_configs(own)]

    @property
    def frames_written(self) -> int:
        return int(self.group.attrs.get("frames_written", 0))

    @property
    def batched(self) -> bool:
        return bool(self.group.attrs.get("batched", False))

    @property
    def writers(self) -> list[dict]:
        """A record per process that ran the store (empty for stores from before the records)."""
        return list(self.group.attrs.get("writers", []))

    def add_writer(self, record: dict) -> None:
        self._commit(writers=self.writers + [record])

    def device_kinds(self) -> list[str]:
        """The kinds of device the store's processes ran on, in the order they first came."""
        kinds = []
        for w in self.writers:
            if w.get("device_kind") and w["device_kind"] not in kinds:
                kinds.append(w["device_kind"])
        return kinds

    # ------------------------------------------------------------------ frames
    def _frame_arrays(self):
        g = self.group
        for name in FRAME_ARRAYS:
            arr = g[name]
            yield name, arr, list(arr.metadata.dimension_names).index("time")

    def truncate(self, frames: int) -> None:
        """Cut every frame array to ``frames`` frames (a resume from a checkpoint with that many)
        and commit it: frames past a checkpoint, written by a process that was then killed, may be
        incomplete, and readers are not to see them."""
        for name, arr, t in self._frame_arrays():
            if arr.shape[t] > frames:
                shape = list(arr.shape)
                shape[t] = frames
                try:
                    arr.resize(tuple(shape))
                except OSError as err:
                    raise StoreWriteError(name, f"its metadata (cut to {frames} frames)", err) from err
        self._commit(frames_written=frames, format_version=FORMAT_VERSION)

    def write_frames(self, frames, config: Config) -> None:
        """Write consecutive ``frames`` (:class:`~warp_dvm.simulation.Frames`); frame k is step k * every.

        The arrays grow to hold them before their chunks are written, and ``frames_written``
        moves on (with the consolidated metadata) once every array holds them."""
        n = len(frames)
        if n == 0:
            return
        first = int(frames.step[0]) // config.output.every
        if not np.array_equal(frames.step, (first + np.arange(n)) * config.output.every):
            raise StoreError("frames are not consecutive output frames")
        sl = slice(first, first + n)
        domain = config.domain
        batched = self.batched
        n_species = len(self.species)
        values = {
            "time": frames.step * config.run.dt, "step": frames.step, "z_star": frames.z_star.astype(np.float32),
            "C_h": frames.c_h(domain.lx, domain.ly, domain.lz).astype(np.float32),
            "n_active": frames.n_active.astype(np.int32), "p_up_mean": frames.p_up_mean.astype(np.float32),
            "tracks/position": frames.track_position, "tracks/orientation": frames.track_orientation,
            "tracks/w": frames.track_w,
        }
        doing = f"frames {first}-{first + n - 1} (steps {int(frames.step[0])}-{int(frames.step[-1])})"
        for name, arr, t in self._frame_arrays():
            try:
                if arr.shape[t] < sl.stop:
                    shape = list(arr.shape)
                    shape[t] = sl.stop
                    arr.resize(tuple(shape))
                value = values[name]
                if name in ("time", "step"):  # one value per frame, for every replica
                    arr[sl] = value
                    continue
                # the others lead with the class axis (replica x species): a solo store has no
                # replica axis, a swarm of one species no species axis
                lead = ()
                if n_species:
                    value = value.reshape(value.shape[0] // n_species, n_species, *value.shape[1:])
                    lead = (slice(None),)
                if batched:
                    arr[(slice(None),) + lead + (sl,)] = value
                else:
                    arr[lead + (sl,)] = value[0]
            except OSError as err:
                raise StoreWriteError(name, doing, err) from err
        self._commit(frames_written=first + n)

    def write_organisms(self, depth: np.ndarray, in_column: np.ndarray) -> None:
        """The organisms' time-averaged depths and shares in the column ((replica, n), as
        :meth:`Simulation.organism_depths` gives them), as ``organism_depth`` and
        ``organism_in_column`` (a solo run's without the replica axis)."""
        lead, dims = ((), []) if not self.batched else ((depth.shape[0],), ["replica"])
        for name, value in (("organism_depth", depth), ("organism_in_column", in_column)):
            value = np.asarray(value, np.float32).reshape(lead + (depth.shape[-1],))
            try:
                if name in self.group:
                    del self.group[name]
                arr = self.group.create_array(name, shape=value.shape, chunks=value.shape, dtype="float32",
                                              fill_value=np.nan, dimension_names=dims + ["swimmer"])
                arr[...] = value
                arr.attrs.update(CF_ATTRIBUTES[name])
            except OSError as err:
                raise StoreWriteError(name, "the organisms' time-averaged depths", err) from err
        self._commit()

    def read_organisms(self) -> dict | None:
        """:meth:`organisms`, by its former name."""
        return self.organisms()

    # ------------------------------------------------------------------ reading
    def read(self, name: str) -> np.ndarray:
        """The whole array at path ``name`` as stored, not cut at ``frames_written``: for checks of
        the layout itself; the analysis and the figures read through the typed reads."""
        return np.asarray(self.group[name][...])

    def with_config(self, config: Config) -> "RunStore":
        """This store read with ``config`` in place of the run's own (keys that change only how it
        is read: ``analysis.*``, :func:`warp_dvm.runner.read_with`); the store and its ``config``
        attribute stay as the run left them."""
        return _ReadWith(self, config)

    def array_names(self) -> list[str]:
        names = []

        def walk(group, prefix):
            for key, node in group.members():
                if isinstance(node, zarr.Group):
                    if key != "checkpoint":
                        walk(node, f"{prefix}{key}/")
                else:
                    names.append(f"{prefix}{key}")

        walk(self.group, "")
        return sorted(names)


class _ReadWith(RunStore):
    """A store read with a config of its own (:meth:`RunStore.with_config`). Its replicas' and
    species' configs follow, as they derive from it. It shares the store's group, so that what
    is written through either (the analysis) the other reads."""

    def __init__(self, store: RunStore, config: Config):
        # not RunStore.__init__: it would set ``group``, which here is the store's own
        self._store, self._config = store, config
        self.path, self.mode = store.path, store.mode

    @property
    def group(self) -> zarr.Group:
        return self._store.group

    @group.setter
    def group(self, group: zarr.Group) -> None:
        self._store.group = group

    @property
    def config(self) -> Config:
        return self._config


def _flow_attrs(config: Config) -> dict:
    """``{"flow": ...}``, the record of a background flow (none in still water)."""
    from .flows import resolved_flow

    flow = resolved_flow(config)
    return {} if flow is None else {"flow": _json_attrs(flow.describe(config))}
