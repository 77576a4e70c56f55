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
=====================  ==========================  =========================================

Arrays are made at their full length when the run starts, filled with NaN (-1 for ``step`` and
``n_active``),
and written a chunk of about 1 MB at a time; the attribute ``frames_written`` says how many
frames hold data, so the store is valid to read while the run goes on.

Attributes: ``config`` (the resolved config), ``status`` (``running``, ``complete``,
``interrupted``, ``failed``), ``warp_dvm_version``, ``frames_written``, in a background flow
``flow`` (its kind and bounds, and for a gridded field its file, grid and sha256: what the
config's path alone does not pin down) and, after the analysis, ``analysis``.

Checkpoints live in two slots, ``checkpoint/a`` and ``checkpoint/b``, written in turn; the
attribute ``checkpoint`` names the last complete one, so a kill while one is written leaves
the other intact.
"""

from __future__ import annotations

import json
import math
import shutil
import warnings
from pathlib import Path

import numpy as np
import zarr

from . import __version__
from .config import Config

STORE_NAME = "run.zarr"
#: Bytes aimed at per chunk.
CHUNK_BYTES = 1 << 20
#: Store format; a store of another format is not resumed.
FORMAT_VERSION = 1



def consolidate(path) -> None:
    """Consolidated metadata (zarr-python's extension to format 3), so readers open it in one read."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Consolidated metadata is currently not part")
        zarr.consolidate_metadata(str(path))


def _time_chunk(n_frames: int, bytes_per_frame: int) -> int:
    return int(max(1, min(n_frames, CHUNK_BYTES // max(bytes_per_frame, 1))))


class StoreError(RuntimeError):
    """A store that cannot be written, resumed or read as asked."""


class RunStore:
    """A run's Zarr store. Make with :meth:`create`, open with :meth:`open`."""

    def __init__(self, path: Path, group: zarr.Group):
        self.path = Path(path)
        self.group = group

    # ------------------------------------------------------------------ creation
    @classmethod
    def create(cls, path: str | Path, config: Config, replicas=None, attrs: dict | None = None) -> "RunStore":
        """Make a new store for ``config``; ``replicas`` (a batch) adds the replica dimension.

        The store is made beside ``path`` and moved there once whole, so a kill while it is
        made leaves no half-made store (only a ``.making`` folder, cleared by the next create).
        """
        path = Path(path)
        making = path.with_name(path.name + ".making")
        if making.exists():
            shutil.rmtree(making)
        g = zarr.open_group(str(making), mode="w")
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
                for k in range(t):  # one replica per chunk
                    chunks[k] = 1
            return group.create_array(name, shape=shape, chunks=tuple(chunks), dtype=dtype, fill_value=fill,
                                      dimension_names=dims)

        make("time", (n_frames,), ["time"], "float64", np.nan, 8)
        make("step", (n_frames,), ["time"], "int64", -1, 8)
        make("z_star", lead + (n_frames,), lead_dims + ["time"], "float32", np.nan, 4)
        edges = np.linspace(0.0, config.domain.lz, bins + 1)
        make("z_edges", (bins + 1,), ["z_edge"], "float64", np.nan, 0)[:] = edges
        z = make("z", (bins,), ["z"], "float64", np.nan, 0)
        z[:] = 0.5 * (edges[1:] + edges[:-1])
        z.attrs.update({"units": "sigma", "positive": "down", "long_name": "depth"})
        make("C_h", lead + (n_frames, bins), lead_dims + ["time", "z"], "float32", np.nan, 4 * bins).attrs.update(
            {"units": "sigma^-3", "long_name": "horizontally averaged concentration"})
        make("n_active", lead + (n_frames,), lead_dims + ["time"], "int32", -1, 4)
        make("p_up_mean", lead + (n_frames,), lead_dims + ["time"], "float32", np.nan, 4)
        tg = g.require_group("tracks")
        for name in ("position", "orientation"):
            make(name, lead + (n_frames, tracks, 3), lead_dims + ["time", "track", "xyz"], "float32", np.nan,
                 12 * max(tracks, 1), group=tg)
        make("w", lead + (n_frames, tracks), lead_dims + ["time", "track"], "float32", np.nan,
             4 * max(tracks, 1), group=tg).attrs["long_name"] = "strategy velocity w, positive up"
        tg.attrs["featureType"] = "trajectory"
        if replicas:
            for name, dtype in (("pe", "float64"), ("w", "float64"), ("seed", "int64")):
                make(name, (len(replicas),), ["replica"], dtype, 0, 0)[:] = [getattr(r, name) for r in replicas]
        if species:
            make("species", (len(species),), ["species"], str, "", 0)[:] = np.array([sp.name for sp in species])
            make("species_n", (len(species),), ["species"], "int64", 0, 0)[:] = [sp.n for sp in species]
            make("species_diameter", (len(species),), ["species"], "float64", 0, 0)[:] = [
                sp.diameter for sp in species]
        g.attrs.update({
            "config": config.to_dict(),
            "status": "running",
            "warp_dvm_version": __version__,
            "format_version": FORMAT_VERSION,
            "frames_written": 0,
            "n_frames": n_frames,
            "batched": bool(replicas),
            **({"species": [sp.name for sp in species]} if species else {}),
            **({"replica_overrides": [dict(r.overrides) for r in replicas]}
               if replicas and any(r.overrides for r in replicas) else {}),
            **_flow_attrs(config),
            **(attrs or {}),
        })
        consolidate(making)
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
            g = zarr.open_group(str(path), mode=mode, use_consolidated=False)
        except Exception as err:  # corrupted metadata
            raise StoreError(f"{path}: cannot open the store: {err}") from None
        return cls(path, g)

    def consolidate(self) -> None:
        consolidate(self.path)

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
        self.group.attrs.update(_json_attrs(attrs))
        self.consolidate()

    @property
    def replicas(self) -> list:
        """The batch's replicas (Pe, W, seed and overrides), or [] for a solo run."""
        if not self.batched:
            return []
        from .parameters import Replica

        overrides = self.group.attrs.get("replica_overrides") or [{}] * self.group["pe"].shape[0]
        return [Replica(float(pe), float(w), int(seed), dict(o)) for pe, w, seed, o in
                zip(self.read("pe"), self.read("w"), self.read("seed"), overrides)]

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

    # ------------------------------------------------------------------ frames
    def write_frames(self, frames, config: Config) -> None:
        """Write consecutive ``frames`` (:class:`~warp_dvm.simulation.Frames`); frame k is step k * every."""
        n = len(frames)
        if n == 0:
            return
        first = int(frames.step[0]) // config.output.every
        if not np.array_equal(frames.step, (first + np.arange(n)) * config.output.every):
            raise StoreError("frames are not consecutive output frames")
        sl = slice(first, first + n)
        g = self.group
        domain = config.domain
        batched = self.batched
        n_species = len(self.species)

        def put(name, values):  # values lead with the class axis; a solo store has no replica axis, one
            # species no species axis
            lead = ()
            if n_species:
                values = values.reshape(values.shape[0] // n_species, n_species, *values.shape[1:])
                lead = (slice(None),)
            if batched:
                g[name][(slice(None),) + lead + (sl,)] = values
            else:
                g[name][lead + (sl,)] = values[0]

        g["time"][sl] = frames.step * config.run.dt
        g["step"][sl] = frames.step
        put("z_star", frames.z_star.astype(np.float32))
        put("C_h", frames.c_h(domain.lx, domain.ly, domain.lz).astype(np.float32))
        put("n_active", frames.n_active.astype(np.int32))
        put("p_up_mean", frames.p_up_mean.astype(np.float32))
        put("tracks/position", frames.track_position)
        put("tracks/orientation", frames.track_orientation)
        put("tracks/w", frames.track_w)
        g.attrs["frames_written"] = first + n

    # ------------------------------------------------------------------ reading
    def read(self, name: str) -> np.ndarray:
        return np.asarray(self.group[name][...])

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

    def verify(self) -> list[str]:
        """Problems of the written part of the store: missing or unreadable chunks, by array and time.

        Missing chunk files would silently read as the fill value, so each chunk that should hold
        written frames is looked for on disk and read.
        """
        problems = []
        written = self.frames_written
        time_values = None
        try:
            time_values = np.asarray(self.group["time"][:written])
        except Exception:  # noqa: BLE001 - reported below with the rest
            pass
        for name in self.array_names():
            try:
                arr = self.group[name]
                dims = list(arr.metadata.dimension_names or [])
            except Exception as err:  # noqa: BLE001
                problems.append(f"{name}: unreadable metadata ({type(err).__name__})")
                continue
            t_axis = dims.index("time") if "time" in dims else None
            extent = list(arr.shape)
            if t_axis is not None:
                extent[t_axis] = written
            if 0 in extent:  # nothing written yet, or no tracks
                continue
            for index in np.ndindex(*[math.ceil(e / c) for e, c in zip(extent, arr.chunks)]):
                key = self.path / name / "c" / "/".join(str(i) for i in index)
                region = tuple(slice(i * c, min((i + 1) * c, e)) for i, c, e in zip(index, arr.chunks, extent))
                issue = None
                if not key.exists():
                    issue = "missing chunk"
                else:
                    try:
                        arr[region]
                    except Exception as err:  # noqa: BLE001 - any decoding failure is corruption
                        issue = f"unreadable chunk ({type(err).__name__})"
                if issue:
                    where = ""
                    if t_axis is not None:
                        frames = region[t_axis]
                        where = f", frames {frames.start}-{frames.stop - 1}"
                        if time_values is not None and len(time_values) >= frames.stop:
                            where += f" (t = {time_values[frames.start]:g} to {time_values[frames.stop - 1]:g})"
                    problems.append(f"{name}: {issue}{where}")
        return problems

    # ------------------------------------------------------------------ checkpoints
    def write_checkpoint(self, state: dict, frames_written: int, **attrs) -> None:
        """Write the full state into the slot not holding the last checkpoint, then point at it;
        ``attrs`` (the run's bookkeeping at that step) go into the same write as the pointer."""
        last = self.group.attrs.get("checkpoint")
        slot = "b" if last == "a" else "a"
        cg = self.group.require_group("checkpoint")
        if slot in cg:
            del cg[slot]
        sg = cg.create_group(slot)
        n = len(state["position"])
        for key, dims in (("position", ["swimmer", "xyz"]), ("image", ["swimmer", "xy"]),
                          ("orientation", ["swimmer", "xyz"]), ("w_down", ["swimmer"])):
            value = np.asarray(state[key])
            chunk = (max(1, min(n, CHUNK_BYTES // max(value[0].nbytes, 1))),) + value.shape[1:]
            sg.create_array(key, shape=value.shape, chunks=chunk, dtype=value.dtype,
                            dimension_names=dims)[...] = value
        unwrapped = state["position"][:, :2] + state["image"] * np.array(
            [self.config.domain.lx, self.config.domain.ly], np.float64)
        sg.create_array("unwrapped_xy", shape=unwrapped.shape, chunks=(max(1, min(n, CHUNK_BYTES // 16)), 2),
                        dtype="float64", dimension_names=["swimmer", "xy"])[...] = unwrapped
        sg.attrs.update({"step": int(state["step"]), "frames_written": int(frames_written), "complete": True})
        self.group.attrs.update(_json_attrs({"checkpoint": slot, **attrs}))

    def read_checkpoint(self) -> tuple[dict, int] | None:
        """The last complete checkpoint as (state, frames_written), or None."""
        slot = self.group.attrs.get("checkpoint")
        if slot is None:
            return None
        sg = self.group[f"checkpoint/{slot}"]
        if not sg.attrs.get("complete"):
            raise StoreError(f"{self.path}: checkpoint {slot} is incomplete")
        state = {key: np.asarray(sg[key][...]) for key in ("position", "image", "orientation", "w_down")}
        state["step"] = int(sg.attrs["step"])
        return state, int(sg.attrs["frames_written"])


def _flow_attrs(config: Config) -> dict:
    """``{"flow": ...}``, the record of a background flow (none in still water)."""
    from .flows import resolved_flow

    flow = resolved_flow(config)
    return {} if flow is None else {"flow": _json_attrs(flow.describe(config))}


def _json_attrs(attrs: dict) -> dict:
    """``attrs`` as plain JSON values (numpy scalars and arrays included)."""
    return json.loads(json.dumps(attrs, default=_jsonable))


def _jsonable(value):
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return None if not math.isfinite(value) else float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON-serialisable: {type(value)}")
