"""The twin's runs in the run layout: solve a config (or a batch of replicas), write ``run.zarr``
as the swarm's store has it, and run the swarm's own analysis and figures on it.

What the store holds, against the swarm's:

- ``C_h``: the twin's density times N / (lx ly), swimmers per bin / (lx ly dz), for the config's N;
- ``n_active``: the expected swimmers still in the column, N times the share in the column,
  rounded to the nearest swimmer (the store's array is an integer count, as the swarm's is);
- ``p_up_mean``: the stationary Langevin mean coth(lambda) - 1 / lambda, the same at every frame;
- ``z_star``: the target depth, as the engine's;
- no tracks (``output.tracks`` is 0 in the stored config) and no snapshots: the twin has no
  single swimmers;
- under ``analysis.profile=organism_mean``, ``organism_depth`` and ``organism_in_column``: the N
  organisms shared among the phenotype classes in proportion to their shares (largest
  remainders), each at its class's time-averaged depth over the window, weighted by the class's
  share in the column at each frame, and the class's mean share in the column. This neglects the
  spread within a class (an organism of the swarm has its own noise history), so its histogram
  is narrower than the swarm's.

The store's attribute ``model`` is ``continuum``, and ``continuum`` records the scheme, its step
and the phenotype classes.
"""

from __future__ import annotations

import logging
import os
import platform
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ..config import Config, ConfigError
from .model import PHENOTYPE_TAIL, Coefficients, coefficients, continuum_form_of
from .solver import TwinFrames, solve

log = logging.getLogger("warp_dvm")

#: The store attribute ``model`` of a twin's run.
MODEL = "continuum"


def torch_device(device: str) -> str:
    """The torch device of ``run.device``: ``auto`` takes CUDA where torch sees a GPU."""
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError("run.device", f"{device}: torch sees no CUDA device here")
    return device


#: Points (class columns x faces) below which the solve runs on one thread: its tensors are too
#: small to share out, and torch's threads then wait on each other longer than they work (on a
#: busy machine, a hundred times longer).
THREADED_POINTS = 200_000


def set_threads(points: int) -> int:
    """Give torch one thread for a small solve, else as many as this process may run on (its
    affinity, not the machine's cores: a process pinned to two cores runs two)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        cores = os.cpu_count() or 1
    threads = 1 if points < THREADED_POINTS else max(1, cores)
    torch.set_num_threads(threads)
    return threads


def check_batch(configs: list[Config]) -> None:
    """The configs of one solve share the column, its bins and the output times."""
    first = configs[0]
    for c in configs[1:]:
        for key, a, b in (("domain.lz", c.domain.lz, first.domain.lz), ("output.bins", c.output.bins,
                                                                         first.output.bins),
                          ("run.dt", c.run.dt, first.run.dt), ("output.every", c.output.every, first.output.every),
                          ("run.steps", c.n_steps, first.n_steps)):
            if a != b:
                raise ConfigError(key, f"the twin solves a batch on one grid and one clock: {a!r} against {b!r}")


def solve_configs(configs: list[Config], device: str = "cpu", dtype=torch.float32,
                  co: Coefficients | None = None, **options) -> tuple[Coefficients, TwinFrames]:
    """The twin of each config (one batch member each): their coefficients and frames, at the
    swarm's output times (every ``output.every`` steps of ``run.dt``) on its bins."""
    check_batch(configs)
    first = configs[0]
    co = co if co is not None else coefficients(configs, dtype=dtype, device=device)
    frame_tau = first.output.every * first.run.dt
    layer = torch.tensor([c.swarm.layer_width for c in configs], dtype=dtype, device=device)
    with torch.no_grad():
        frames = solve(co, first.domain.lz, first.output.bins, first.n_steps * first.run.dt, frame_tau,
                       layer_width=layer, **options)
    return co, frames


def organism_depths(frames: TwinFrames, r: int, n: int, mask: np.ndarray) -> dict:
    """The N organisms of batch member ``r`` (see the module's docstring): ``{"depth", "in_column"}``,
    each (n,), over the frames in ``mask``."""
    mass = frames.class_mass[r].double().cpu().numpy()[mask]  # (frame, class)
    depth = frames.class_depth[r].double().cpu().numpy()[mask]
    share = frames.share[r].double().cpu().numpy()
    total = mass.sum(0)
    mean_depth = np.where(total > 0, (mass * depth).sum(0) / np.where(total > 0, total, 1.0), np.nan)
    in_column = np.where(share > 0, mass.mean(0) / np.where(share > 0, share, 1.0), 0.0)
    counts = np.floor(share * n).astype(int)
    rest = np.argsort(-(share * n - counts), kind="stable")[: n - counts.sum()]
    counts[rest] += 1
    return {"depth": np.repeat(mean_depth, counts), "in_column": np.repeat(np.clip(in_column, 0.0, 1.0), counts)}


def stored_config(config: Config) -> Config:
    """The config as the twin's store records it: no tracks, snapshots or video (it has no single
    swimmers), everything else as given."""
    return config.replace(**{"output.tracks": 0, "output.snapshots_every": 0, "output.video": False})


def store_frames(config: Config, co: Coefficients, frames: TwinFrames):
    """The twin's frames as the swarm's :class:`~warp_dvm.observers.Frames` of N swimmers."""
    from ..observers import Frames

    n, lz, bins = config.swarm.n, config.domain.lz, frames.density.shape[-1]
    k = len(frames.time)
    batch = frames.density.shape[0]
    counts = frames.density.double().cpu().numpy() * (n * lz / bins)
    empty = np.zeros((batch, k, 0, 3), np.float32)
    return Frames(step=np.arange(k, dtype=np.int64) * config.output.every,
                  z_star=frames.z_star.double().cpu().numpy(), counts=counts,
                  n_active=np.rint(frames.in_column.double().cpu().numpy() * n).astype(np.int64),
                  p_up_mean=np.repeat(co.mean_up.double().cpu().numpy()[:, None], k, axis=1),
                  track_position=empty, track_orientation=empty, track_w=np.zeros((batch, k, 0), np.float32))


@dataclass
class TwinResult:
    store_path: Path
    summary: dict
    figures: list
    seconds: float  # the solve's


def run_twin(config: Config, run_dir: str | Path, *, replicas=None, attrs: dict | None = None,
             device: str | None = None, dtype=torch.float32, figures: bool | None = None,
             **options) -> TwinResult:
    """The twin of ``config`` (or of its ``replicas``, a batch) into ``run_dir``: ``run.zarr`` in the
    run layout, ``summary.json`` by the swarm's analysis and, unless ``figures`` is off (default
    ``output.figures``), the swarm's figures. ``options`` go to :func:`~.solver.solve`."""
    from ..analysis import window_mask
    from ..cluster import job_identity
    from ..parameters import Replica
    from ..runner import analyze_run
    from ..store import STORE_NAME, RunStore, StoreError, writer_record

    config = config.validate()
    continuum_form_of(config)
    replicas = [Replica(**r) if isinstance(r, dict) else r for r in replicas] if replicas else None
    configs = [r.config(config) for r in replicas] if replicas else [config]
    for c in configs:
        continuum_form_of(c)
    run_dir = Path(run_dir)
    path = run_dir / STORE_NAME
    if path.exists() and not config.run.overwrite:
        status = RunStore.open(path).status if (path / "zarr.json").exists() else "unreadable"
        raise StoreError(f"run.overwrite: {path} exists (status {status}); set run.overwrite=true to replace it")
    device = torch_device(device or config.run.device)
    check_batch(configs)
    co = coefficients(configs, dtype=dtype, device=device)
    if device == "cpu":
        set_threads(int((co.share > 0).sum()) * (config.output.bins + 1))
    began = time.perf_counter()
    co, frames = solve_configs(configs, co=co, **options)
    seconds = time.perf_counter() - began
    log.info("twin: %d point(s), %d class column(s), %d steps of %g tau_G (%s) on %s in %.2f s", len(configs),
             int((co.share > 0).sum()), frames.steps, frames.dt, frames.scheme, device, seconds)
    record = stored_config(config)
    classes = [int(k) for k in (co.share > 0).sum(1).tolist()]
    twin = {"scheme": frames.scheme, "dt": frames.dt, "steps": frames.steps, "bins": int(frames.density.shape[-1]),
            "dtype": str(dtype).replace("torch.", ""), "device": device, "phenotype_classes": classes,
            "phenotype_tail": PHENOTYPE_TAIL, "p_up_mean": "stationary Langevin mean",
            "n_active": "expected swimmers in the column, rounded to the nearest swimmer",
            "organisms": "each phenotype class at its time-averaged depth (no spread within a class)"}
    store = RunStore.create(path, record, replicas=replicas, attrs={
        "scale": config.run.scale, "job": job_identity(), "model": MODEL, "continuum": twin,
        "title": f"warp_dvm continuum twin: Pe = {config.motility.pe:g}, W = {config.motility.w:g}, "
                 f"N = {config.swarm.n}" + (f", {len(replicas)} replicas" if replicas else ""),
        **(attrs or {})})
    kind = f"cpu ({platform.machine() or 'unknown'})" if device == "cpu" else torch.cuda.get_device_name(device)
    store.add_writer(writer_record(f"{device} (torch {torch.__version__})", kind, 0, job_identity()))
    store.write_frames(store_frames(record, co, frames), record)
    if any(c.analysis.profile == "organism_mean" for c in configs):
        time_axis = torch.as_tensor(frames.time.double().cpu())
        parts = []
        for r, own in enumerate(configs):
            a = own.analysis
            mask = window_mask(time_axis, own.light.tau_day, a.window_start, a.window_end).numpy()
            parts.append(organism_depths(frames, r, config.swarm.n, mask))
        depth = np.stack([p["depth"] for p in parts])
        in_column = np.stack([p["in_column"] for p in parts])
        store.write_organisms(depth, in_column)
    store.set_attrs(status="complete", timing={"steps": frames.steps, "stepping_seconds": seconds,
                                               "device": f"{device} (torch)"})
    summary = analyze_run(store)
    made = []
    if config.output.figures if figures is None else figures:
        from ..figures import make_run_figures

        made = make_run_figures(store, run_dir)
    return TwinResult(path, summary, made, seconds)


def mean_and_kurtosis(frames: TwinFrames, configs: list[Config]) -> tuple[torch.Tensor, torch.Tensor]:
    """(batch,) mu and alpha of each batch member's n(z), the time-averaged density over its
    analysis window (``analysis.profile=concentration``, exits removed), from the frames as they
    are (differentiable: :mod:`.fit`)."""
    from ..analysis import profile_moments, window_mask

    mus, alphas = [], []
    for r, c in enumerate(configs):
        a = c.analysis
        mask = window_mask(frames.time, c.light.tau_day, a.window_start, a.window_end)
        n = frames.density[r][mask].mean(0)
        mu, alpha = profile_moments(n[None], frames.z)
        mus.append(mu[0])
        alphas.append(alpha[0])
    return torch.stack(mus), torch.stack(alphas)
