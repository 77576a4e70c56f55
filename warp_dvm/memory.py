"""What a run will need before it allocates anything: memory on its device and on the host,
room on disk for its store and its snapshots, and Warp's limits on array sizes.

:func:`device_parts` is the bytes of every Warp array that ``Simulation`` allocates, derived
from the config the way the engine's parts size them (a test holds it equal to the
arrays a Simulation really holds, and to ``Simulation.memory_bytes()``); :func:`check_resources`
refuses, with one line naming the keys that drive it, a run that cannot fit. The host side
(frames on their way to the store, checkpoints, a snapshot) is an upper bound, not an exact count.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from .config import Config, ConfigError
from .resolve import resolve

#: Warp indexes arrays with 32-bit byte strides and dimensions.
WARP_LIMIT = 2**31 - 1
#: The host bytes per swimmer of a checkpoint on its way to the store (the state copied in
#: swimmer order, its unwrapped positions, the slot index).
HOST_BYTES_PER_SWIMMER = 100


@dataclass(frozen=True)
class Part:
    """Bytes of one part of a run, and the config keys that size it."""

    name: str
    keys: tuple[str, ...]
    device: int
    host: int = 0


def _struct_bytes(struct) -> int:
    import ctypes

    return ctypes.sizeof(struct.ctype)


def interacting(config: Config) -> bool:
    """Whether the swimmers feel a pair force (the lists then exist)."""
    return resolve(config).interacting


def some_fast_possible(config: Config) -> bool:
    """Whether a swimmer may be fast (its list pass then needs a slot list of n)."""
    pf = config.performance
    return interacting(config) and min(pf.budget_split, pf.budget_cap) < pf.budget_cap


def device_parts(config: Config, n_replicas: int = 1, keep_last_good: bool = True,
                 some_fast: bool | None = None, replicas=None) -> list[Part]:
    """The Warp arrays of a Simulation of ``config`` with ``n_replicas`` replicas (or ``replicas``),
    by part: the arrays of ``DeviceSwarm``, ``NeighbourList``, ``Stepper`` and ``FrameRecorder``,
    sized as they size them (from ``build_parameters``, which allocates nothing).

    ``some_fast``: whether some swimmer is fast, which the phenotypes decide once drawn; None
    counts the slot list of the fast swimmers wherever one may be needed.
    """
    from .control import N_CONTROL, N_FLAGS
    from .light import DayState, Environment
    from .parameters import Replica, build_parameters
    from .stepping import UNCAPTURED_GROUP

    if replicas is None:
        replicas = [Replica(config.motility.pe, config.motility.w, config.run.seed)] * n_replicas
    params = build_parameters(config, replicas)
    r = len(replicas)
    n = config.swarm.n * r
    pf, o = config.performance, config.output
    inter = params.interacting
    fast = some_fast_possible(config) if some_fast is None else some_fast
    # positions (two buffers of vec4), orientation, image, slot, budget, (x, y, z, b) at the last
    # build, list length; the lists themselves, or a place-holder of one int
    swarm = 2 * 16 * n + (12 + 8 + 4 + 4 + 16 + 4) * n + 4 * (pf.neighbours * n if inter else 1)
    if inter:
        swarm += 4 * n if fast else 4  # the slots of the fast swimmers, or a place-holder
    parts = [Part("swimmers and neighbour lists", ("swarm.n", "performance.neighbours"), swarm)]
    if inter and pf.sort_every > 0:
        parts.append(Part("cell sort", ("swarm.n", "performance.sort_every"), (12 + 8 + 4 + 4) * n + 2 * n * (8 + 4)))
    if inter:
        nx, ny, nz = params.grid_dims
        parts.append(Part("hash grid", ("swarm.n", "domain.lx", "domain.ly"), 8 * nx * ny * nz + 16 * n))
    # each swimmer's summed depth (float64) and frames in the column (int32) where a class reads
    # n(z) as the organisms' histogram (analysis.profile=organism_mean); the last good state keeps a copy
    organisms = 12 * n if any(c.analysis.profile == "organism_mean" for c in params.class_configs) else 0
    if organisms:
        parts.append(Part("organisms' depth sums", ("analysis.profile", "swarm.n"), organisms))
    if keep_last_good:
        parts.append(Part("last good state", ("swarm.n",), (16 + 8 + 12 + 4) * n + organisms))
    f, t = pf.frames_on_device, max(o.tracks, 1)
    frames = f * r * (4 * o.bins + 4 + 8 + t * (12 + 12 + 4) + 4)
    parts.append(Part("output frames", ("output.bins", "performance.frames_on_device", "output.tracks"), frames,
                      host=f * r * (20 * o.bins + 56 * t)))
    # the arrays by replica and class (seeds, noise, gyrotaxis, parameter sets, the species' sizes),
    # the sets themselves, the control
    # (and its copy on the host, on the CPU device itself), the flags, the fault and the day table
    # of a group of steps for each parameter set
    group_max = pf.graph_steps if pf.graph_steps > 0 else UNCAPTURED_GROUP
    strategy = params.plugins.strategy
    sets = params.n_sets * (_struct_bytes(Environment) + _struct_bytes(strategy.Params))
    by_class = params.class_rows().nbytes + params.species_start.nbytes
    small = (by_class + sets + 2 * 4 * N_CONTROL + 4 * N_FLAGS + 8
             + group_max * params.n_sets * _struct_bytes(DayState))
    parts.append(Part("engine state", ("performance.graph_steps",), small, host=HOST_BYTES_PER_SWIMMER * n))
    if o.snapshots_every:  # one snapshot at a time on its way to snapshots.gsd: the state and its frame
        from .snapshots import snapshot_bytes

        parts.append(Part("snapshot", ("output.snapshots_every", "swarm.n"), 0,
                          host=snapshot_bytes(config, r) + HOST_BYTES_PER_SWIMMER * n))
    field = params.flow.device_bytes(config) if params.flow is not None else 0
    if field:  # one copy of a gridded field on the device, shared by every replica
        parts.append(Part("flow field", ("flow.params.path",), field))
    return parts


def simulation_memory_bytes(config: Config, n_replicas: int = 1, some_fast: bool | None = None) -> int:
    """What ``Simulation.memory_bytes()`` reports: the swimmers' arrays, the sort and the grid."""
    keep = ("swimmers and neighbour lists", "cell sort", "hash grid")
    return sum(p.device for p in device_parts(config, n_replicas, some_fast=some_fast) if p.name in keep)


def store_bytes(config: Config, n_replicas: int = 1) -> int:
    """The store's size at most (chunks uncompressed): every frame, two checkpoint slots, z."""
    r, o = n_replicas, config.output
    per_frame = 8 + 8 + 4 + r * (4 * o.bins + 4 + 4 + o.tracks * (12 + 12 + 4))
    checkpoints = 2 * config.swarm.n * r * (12 + 8 + 12 + 4 + 16)
    return config.n_frames * per_frame + checkpoints + 16 * (o.bins + 1)


def snapshots_bytes(config: Config, n_replicas: int = 1) -> int:
    """The size of ``snapshots.gsd`` at the end of the run: bytes per snapshot x snapshots."""
    from .snapshots import n_snapshots, snapshot_bytes

    return n_snapshots(config) * snapshot_bytes(config, n_replicas)


# ---------------------------------------------------------------------- what there is
def available_host_bytes() -> int | None:
    """Memory this process may still take: MemAvailable, or less under a cgroup limit (a Slurm
    job's ``mem_gb``); None where neither can be read."""
    available = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                available = int(line.split()[1]) * 1024
    except OSError:
        pass
    if available is None:
        try:
            available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            pass
    try:  # cgroup v2: the limit of this process's group, less what it uses
        group = Path("/proc/self/cgroup").read_text().strip().split("\n")[0].split("::", 1)[1]
        base = Path("/sys/fs/cgroup") / group.lstrip("/")
        limit = (base / "memory.max").read_text().strip()
        if limit != "max":
            room = int(limit) - int((base / "memory.current").read_text())
            available = room if available is None else min(available, room)
    except (OSError, IndexError, ValueError):
        pass
    return available


def available_device_bytes(device: str) -> int | None:
    if not device.startswith("cuda"):
        return available_host_bytes()
    import warp as wp

    try:
        return int(wp.get_device(device).free_memory)
    except Exception:  # noqa: BLE001 - a driver that cannot tell
        return None


def _existing(path: Path) -> Path:
    path = Path(path).absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _folder_bytes(path: Path) -> int:
    total = 0
    for root, _, files in os.walk(path):
        for name in files:
            try:
                total += os.stat(os.path.join(root, name)).st_size
            except OSError:
                pass
    return total


def size_text(n: float) -> str:
    """``n`` bytes in the unit that reads best: 512 B, 3.2 kB, 25.6 GB, 2.08 TB."""
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} B"


# ---------------------------------------------------------------------- checks
def check_limits(config: Config, n_replicas: int = 1) -> None:
    """Sizes that Warp's 32-bit byte strides cannot index (a kernel would write out of bounds)."""
    r, o = n_replicas, config.output
    n = config.swarm.n * r
    if 4 * r * o.bins > WARP_LIMIT:
        raise ConfigError("output.bins", f"{o.bins} bins x {r} replica(s) exceed Warp's 32-bit array strides "
                                         f"(at most {WARP_LIMIT // (4 * r)} bins)")
    if 12 * r * max(o.tracks, 1) > WARP_LIMIT:
        raise ConfigError("output.tracks", f"{o.tracks} tracks x {r} replica(s) exceed Warp's 32-bit array "
                                           f"strides (at most {WARP_LIMIT // (12 * r)} tracks)")
    if (4 * n if interacting(config) else 2 * n) > WARP_LIMIT:
        raise ConfigError("swarm.n", f"{config.swarm.n} swimmers x {r} replica(s) exceed Warp's 32-bit "
                                     f"array sizes (at most {WARP_LIMIT // (4 if interacting(config) else 2)} "
                                     f"swimmers in all)")


def check_memory(config: Config, device: str, n_replicas: int = 1) -> None:
    """Refuse a run whose arrays cannot fit on ``device`` (and the host), before any is made."""
    parts = device_parts(config, n_replicas)
    on_host = device == "cpu"
    needs = [(sum(p.device + (p.host if on_host else 0) for p in parts), available_device_bytes(device),
              device, lambda p: p.device + (p.host if on_host else 0))]
    if not on_host:
        needs.append((sum(p.host for p in parts), available_host_bytes(), "the host", lambda p: p.host))
    for need, have, where, size in needs:
        if have is None or need <= have:
            continue
        big = max(parts, key=size)
        largest = largest_fitting_n(config, have, size, n_replicas)
        raise ConfigError(big.keys[0], f"the run needs about {size_text(need)} of memory on {where}, more than "
                                       f"the {size_text(have)} available; the largest part, the {big.name} "
                                       f"({size_text(size(big))}), grows with {', '.join(big.keys)}"
                                       + (f" x {n_replicas} replicas" if n_replicas > 1 else "")
                                       + (f"; at most swarm.n = {largest} fits" if largest else ""))


def largest_fitting_n(config: Config, have: int, size, n_replicas: int = 1) -> int | None:
    """The largest ``swarm.n`` whose parts (each measured by ``size``) fit in ``have`` bytes, the rest
    of the config as it is; None for a swarm of species (whose sizes are their own keys) or where
    not even one swimmer fits (the other keys' parts alone are too large).

    A bisection over the estimate itself, not a division by bytes a swimmer, so that the parts
    that do not grow with N (frames, the grid's cells) are counted as the run would allocate them."""
    if config.swarm.species:
        return None

    def fits(n: int) -> bool:
        try:  # fewer swimmers than tracks is not a config; nor may others be at small N
            smaller = config.replace(**{"swarm.n": n, "output.tracks": min(config.output.tracks, n)})
        except ConfigError:
            return False
        return sum(size(p) for p in device_parts(smaller, n_replicas)) <= have

    low, high = 0, max(config.swarm.n, 1)
    while low + 1 < high:
        mid = (low + high) // 2
        low, high = (mid, high) if fits(mid) else (low, mid)
    return low or None


def check_disk(config: Config, run_dir: str | Path, n_replicas: int = 1) -> None:
    """Refuse a run whose store and snapshots may not fit in the free space of its folder's
    filesystem (a store or snapshot file already there, resumed or replaced, counts as free); the
    key named is that of the larger of the two."""
    run_dir = Path(run_dir)
    store_need, snapshots_need = store_bytes(config, n_replicas), snapshots_bytes(config, n_replicas)
    need = store_need + snapshots_need
    try:
        free = shutil.disk_usage(_existing(run_dir)).free
    except OSError:
        return
    from .snapshots import SNAPSHOT_NAME, n_snapshots, snapshot_bytes
    from .store import CHUNK_BYTES, STORE_NAME

    if (run_dir / STORE_NAME).is_dir() and need > free:
        free += _folder_bytes(run_dir / STORE_NAME)
    if (run_dir / SNAPSHOT_NAME).is_file() and need > free:
        free += (run_dir / SNAPSHOT_NAME).stat().st_size
    if need > free and snapshots_need > store_need:
        raise ConfigError("output.snapshots_every", f"the snapshots may need up to {size_text(snapshots_need)} "
                          f"({n_snapshots(config)} of {size_text(snapshot_bytes(config, n_replicas))}) and the "
                          f"store {size_text(store_need)}, more than the {size_text(free)} free in "
                          f"{_existing(run_dir)}; fewer snapshots (a larger output.snapshots_every, 0 for none)")
    if need > free:
        frame = store_need // max(config.n_frames, 1)
        # the key of the larger factor: many frames, or large ones (their bins or their tracks)
        per_replica = {"output.bins": 4 * config.output.bins, "output.tracks": 28 * config.output.tracks}
        big = max(per_replica, key=per_replica.get)
        key = big if n_replicas * per_replica[big] >= CHUNK_BYTES else "output.every"
        snapshots = f" and the snapshots {size_text(snapshots_need)}" if snapshots_need else ""
        raise ConfigError(key, f"the store may need up to {size_text(store_need)} ({config.n_frames} frames of "
                               f"{size_text(frame)}, uncompressed){snapshots}, more than the {size_text(free)} free in "
                               f"{_existing(run_dir)}; fewer frames (output.every, run.steps, run.days) or smaller "
                               f"ones (output.bins, output.tracks)")


def check_resources(config: Config, device: str, run_dir: str | Path | None = None, n_replicas: int = 1) -> None:
    """Every check of this module: Warp's limits, the memory, the disk."""
    check_limits(config, n_replicas)
    check_memory(config, device, n_replicas)
    if run_dir is not None:
        check_disk(config, run_dir, n_replicas)
