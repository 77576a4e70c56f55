"""``snapshots.gsd``: the whole swarm every ``output.snapshots_every`` steps, in GSD, the format
of HOOMD-blue that OVITO opens as it is (and VMD with the gsd plug-in; Python reads it with the
``gsd`` package). One file per run, beside ``run.zarr``, one frame per snapshot.

The store keeps C_h and a few tracks, which is what the analysis needs; a picture or a video of
the swarm needs every swimmer, and at a rate the store's frames do not pay for. A standard
particle format, rather than more arrays in the store, is what the viewers read.

Each frame follows the HOOMD schema, so that a viewer needs to know nothing of this model:

- ``configuration.box`` = (lx, ly, lz, 0, 0, 0) and ``configuration.step`` the step;
- ``particles.position``: the swimmer's wrapped position in HOOMD's box, centred on the origin
  with z pointing *up* (a viewer shows the surface on top): ``(x - lx/2, y - ly/2, lz/2 - z)``
  for the model's (x, y, depth z); a swimmer that left through the open bottom lies below the box;
- ``particles.image``: the periodic images crossed in x and y (0 in z), so that a viewer's
  unwrapping gives the swimmers' paths;
- ``particles.orientation``: the quaternion that turns the body axis (1, 0, 0) (HOOMD's
  convention for an active force) onto the swimming direction p, in the same up-pointing frame;
- ``particles.typeid`` and ``particles.types``: the species (one type, ``swimmer``, without
  ``swarm.species``); ``particles.diameter``: each species' diameter [sigma];
- ``log/particles/depth``: the depth z [sigma], positive down, in the model's own frame (exact,
  where the centred position rounds it); ``log/particles/w_down``: the phenotype w_down,i
  [sigma / tau_G]; ``log/particles/p``: p in the model's frame (z down); in a batch,
  ``log/particles/replica``: the replica of each swimmer (the replicas share the box);
- ``log/time`` [tau_G] and ``log/days``: OVITO shows them as global attributes.

Swimmers are in global id order (replica r's are r n to (r + 1) n - 1), as in
:meth:`~warp_dvm.simulation.Simulation.state`.

A resumed run goes on from its checkpoint: the frames a killed process wrote after it are
dropped (the file rewritten without them) and written again as the run passes their steps, so
the file holds each snapshot step once, in order.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from .config import Config
from .store_files import PARTIAL_SUFFIX, StoreError, StoreWriteError
from .triggers import After, And, Periodic
from .writers import Writer

log = logging.getLogger("warp_dvm")
# gsd logs each open of a file at INFO ("opening HOOMDTrajectory", "found 0 frames"), lines that a
# run's log has no use for
logging.getLogger("gsd").setLevel(logging.WARNING)

SNAPSHOT_NAME = "snapshots.gsd"
#: Bytes per swimmer of a frame: position 12, orientation 16, image 12, typeid 4, diameter 4,
#: depth 4, w_down 4, p 12 (and 4 for the replica of a batch), written in single precision.
BYTES_PER_SWIMMER = 68
#: Bytes of a frame besides its swimmers: the chunk index entries, the box, the step, the logs.
BYTES_PER_FRAME = 2048


def n_snapshots(config: Config) -> int:
    """The snapshots a whole run writes: steps 0, every, 2 every, ... up to ``config.n_steps``."""
    every = config.output.snapshots_every
    return config.n_steps // every + 1 if every > 0 else 0


def snapshot_bytes(config: Config, n_replicas: int = 1) -> int:
    """Bytes of one snapshot of ``n_replicas`` replicas, on disk and on the host while written."""
    per_swimmer = BYTES_PER_SWIMMER + (4 if n_replicas > 1 else 0)
    return config.swarm.n * n_replicas * per_swimmer + BYTES_PER_FRAME


def quaternion_from_x(p: np.ndarray) -> np.ndarray:
    """(n, 4) unit quaternions (w, x, y, z) that rotate (1, 0, 0) onto the unit vectors ``p`` (n, 3):
    q = (1 + p_x, 0, -p_z, p_y) normalised, the half-way rotation; p = -x takes a half turn about z."""
    p = np.asarray(p, np.float64)
    q = np.stack([1.0 + p[:, 0], np.zeros(len(p)), -p[:, 2], p[:, 1]], axis=1)
    norm = np.linalg.norm(q, axis=1)
    back = norm < 1e-6
    q[back] = (0.0, 0.0, 0.0, 1.0)
    norm[back] = 1.0
    return (q / norm[:, None]).astype(np.float32)


def rotate_x(q: np.ndarray) -> np.ndarray:
    """(n, 3): the body axis (1, 0, 0) rotated by the quaternions ``q`` (n, 4), (w, x, y, z)."""
    w, x, y, z = (np.asarray(q, np.float64)[:, k] for k in range(4))
    return np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)], axis=1)


def make_frame(state, config: Config, species_of: np.ndarray, n_replicas: int):
    """The GSD frame of a :class:`~warp_dvm.state.SwarmState` (the layout of the module's docstring);
    ``species_of`` is the species of each swimmer of one replica, by its local id."""
    import gsd.hoomd

    d = config.domain
    species = config.swarm.species
    n = state.n_swimmers
    position = np.asarray(state.position, np.float64)
    p = np.asarray(state.orientation, np.float64)
    up = p * (1.0, 1.0, -1.0)  # p in the viewer's frame, z up
    typeid = np.tile(np.asarray(species_of, np.uint32), n_replicas)
    diameters = np.array([sp.diameter for sp in species] if species else [1.0], np.float32)
    frame = gsd.hoomd.Frame()
    frame.configuration.step = int(state.step)
    frame.configuration.box = [d.lx, d.ly, d.lz, 0.0, 0.0, 0.0]
    frame.configuration.dimensions = 3
    frame.particles.N = n
    frame.particles.types = [sp.name for sp in species] if species else ["swimmer"]
    frame.particles.typeid = typeid
    frame.particles.diameter = diameters[typeid]
    frame.particles.position = np.stack([position[:, 0] - d.lx / 2, position[:, 1] - d.ly / 2,
                                         d.lz / 2 - position[:, 2]], axis=1).astype(np.float32)
    frame.particles.image = np.concatenate([np.asarray(state.image, np.int32), np.zeros((n, 1), np.int32)], axis=1)
    frame.particles.orientation = quaternion_from_x(up)
    frame.log["particles/depth"] = np.ascontiguousarray(state.position[:, 2], np.float32)
    frame.log["particles/w_down"] = np.asarray(state.w_down, np.float32)
    frame.log["particles/p"] = np.asarray(state.orientation, np.float32)
    if n_replicas > 1:
        frame.log["particles/replica"] = np.repeat(np.arange(n_replicas, dtype=np.int32), n // n_replicas)
    t = state.step * config.run.dt
    frame.log["time"] = np.array([t], np.float64)
    frame.log["days"] = np.array([t / config.light.tau_day], np.float64)
    return frame


def snapshot_steps(path: Path) -> list[int]:
    """The steps of the frames in the file (raises StoreError where it cannot be read)."""
    import gsd.hoomd

    try:
        with gsd.hoomd.open(str(path), "r") as f:
            return [int(frame.configuration.step) for frame in f]
    except Exception as err:  # noqa: BLE001 - gsd raises OSError, RuntimeError or ValueError on a damaged file
        raise StoreError(f"{path}: cannot read the snapshots: {err}") from None


class SnapshotWriter(Writer):
    """Appends a frame at every step that is a multiple of ``output.snapshots_every`` and lies past
    the file's last frame (its trigger). Made by :meth:`open`, which starts the file or trims it
    for a resume."""

    def __init__(self, path: Path, config: Config, species_of: np.ndarray, n_replicas: int, last_step: int):
        import gsd.hoomd

        self.path, self.config = path, config
        self.species_of, self.n_replicas = species_of, n_replicas
        # past the last frame: a resumed run's first step may be one the file holds already
        self.trigger = And([Periodic(config.output.snapshots_every), After(last_step)])
        self._file = self._guard("open the file", lambda: gsd.hoomd.open(str(path), "a"))

    @classmethod
    def open(cls, run_dir: Path, config: Config, species_of, n_replicas: int, resume_step: int | None):
        """The writer of ``run_dir/snapshots.gsd``. A new run (``resume_step`` None) starts the file
        afresh; a resumed one keeps the frames up to its checkpoint's step and drops those after
        it, which a killed process wrote and the run now writes again. A file that cannot be read
        is kept beside as ``snapshots.gsd.unreadable`` (nothing is deleted) and a new one started."""
        path = Path(run_dir) / SNAPSHOT_NAME
        last = -1
        if path.exists() and resume_step is None:
            _guard_os(path, "remove the old file (a new run)", path.unlink)
        elif path.exists():
            try:
                steps = snapshot_steps(path)
            except StoreError as err:
                aside = path.with_name(path.name + ".unreadable")
                log.warning("%s; kept as %s, the snapshots start again from step %d", err, aside.name, resume_step)
                _guard_os(path, "move the unreadable file aside", lambda: os.replace(path, aside))
                steps = []
            kept = [s for s in steps if s <= resume_step]
            if len(kept) < len(steps):
                _guard_os(path, f"drop the frames after step {resume_step}", lambda: _keep_frames(path, len(kept)))
                log.info("%s: %d snapshot(s) after the checkpoint's step %d dropped, written again as the run "
                         "passes them", path, len(steps) - len(kept), resume_step)
            last = kept[-1] if kept else -1
        return cls(path, config, np.asarray(species_of), n_replicas, last)

    def write(self, sim) -> None:
        self.write_state(sim.state())

    def write_state(self, state) -> None:
        """Append the frame of ``state`` and flush it, so that a kill later loses none of it."""
        frame = make_frame(state, self.config, self.species_of, self.n_replicas)

        def append():
            self._file.append(frame)
            self._file.flush()

        self._guard(f"the snapshot of step {state.step}", append)
        self.trigger.wrote(int(state.step))

    def close(self) -> None:
        if self._file is not None:
            self._guard("close the file", self._file.close)
            self._file = None

    def _guard(self, doing: str, call):
        return _guard_os(self.path, doing, call)


def _guard_os(path: Path, doing: str, call):
    """``call()``, its OSError (a full disk, an I/O error) raised as the run's StoreWriteError."""
    try:
        return call()
    except OSError as err:
        raise StoreWriteError(path.name, doing, err) from err


def _keep_frames(path: Path, keep: int) -> None:
    """Rewrite ``path`` with its first ``keep`` frames only: into a file beside it, renamed into
    place once whole, so that a failure leaves the old file as it was."""
    import gsd.hoomd

    tmp = path.with_name(f".{path.name}{PARTIAL_SUFFIX}")
    try:
        with gsd.hoomd.open(str(path), "r") as old, gsd.hoomd.open(str(tmp), "w") as new:
            for k in range(keep):
                new.append(old[k])
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def read_snapshot(path: str | Path, index: int = -1) -> dict:
    """Snapshot ``index`` of a ``snapshots.gsd`` (or of the one in a run folder) in the model's own
    frame: ``step``, ``time`` [tau_G], ``box`` (lx, ly, lz), ``position`` (n, 3: wrapped x, y and
    depth z, positive down), ``image`` (n, 2), ``orientation`` (n, 3: p, z down), ``w_down`` (n,),
    ``species`` (n,), ``species_names``, ``replica`` (n,) and the number of snapshots ``count``.
    Raises StoreError for a run with no snapshots or an index out of range."""
    import gsd.hoomd

    index = int(index)  # gsd takes Python ints only
    path = Path(path)
    if path.is_dir():
        path = path / SNAPSHOT_NAME
    if not path.exists():
        raise StoreError(f"{path}: no snapshots (a run writes them with output.snapshots_every=STEPS)")
    try:
        f = gsd.hoomd.open(str(path), "r")
    except Exception as err:  # noqa: BLE001 - gsd's errors on a damaged file vary
        raise StoreError(f"{path}: cannot read the snapshots: {err}") from None
    with f:
        count = len(f)
        if count == 0:
            raise StoreError(f"{path}: the file holds no snapshot yet")
        if not -count <= index < count:
            raise StoreError(f"snapshot {index}: {path} holds {count} (0 to {count - 1}, or -1 for the last)")
        frame = f[index]
        lx, ly, lz = (float(v) for v in frame.configuration.box[:3])
        n = int(frame.particles.N)
        pos = np.asarray(frame.particles.position, np.float64)
        logged = frame.log
        depth = np.asarray(logged.get("particles/depth", lz / 2 - pos[:, 2]), np.float64)
        replica = logged.get("particles/replica")
        return {
            "step": int(frame.configuration.step), "time": float(np.asarray(logged.get("time", [np.nan]))[0]),
            "box": (lx, ly, lz), "position": np.stack([pos[:, 0] + lx / 2, pos[:, 1] + ly / 2, depth], axis=1),
            "image": np.asarray(frame.particles.image, np.int64)[:, :2],
            "orientation": np.asarray(logged["particles/p"], np.float64) if "particles/p" in logged
            else rotate_x(frame.particles.orientation) * (1.0, 1.0, -1.0),
            "w_down": np.asarray(logged.get("particles/w_down", np.full(n, np.nan)), np.float64),
            "species": np.asarray(frame.particles.typeid, np.int64), "species_names": list(frame.particles.types),
            "replica": np.zeros(n, np.int64) if replica is None else np.asarray(replica, np.int64),
            "count": count,
        }


def count_snapshots(path: str | Path) -> int:
    """Snapshots in a ``snapshots.gsd`` (or the one in a run folder); StoreError as :func:`read_snapshot`."""
    return read_snapshot(path, 0)["count"]
