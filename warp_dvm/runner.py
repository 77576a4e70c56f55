"""Running an experiment into a folder: the store, checkpoints, signals, progress, analysis
and figures. This is the edge of the package; the physics never sees any of it.
"""

from __future__ import annotations

import json
import logging
import math
import signal
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .analysis import summarize
from .config import Config, ConfigError, first_difference
from .observers import Frames
from .parameters import Replica
from .simulation import NumericalFault, Simulation
from .store import FORMAT_VERSION, STORE_NAME, RunStore, StoreError

log = logging.getLogger("warp_dvm")

#: Seconds of simulation between two looks at signals and the progress bar.
BLOCK_SECONDS = 0.5
#: Seconds between two writes of buffered frames (also written when a chunk is full).
FLUSH_SECONDS = 10.0
#: Seconds between two progress lines in the log when there is no progress bar (batch jobs).
LOG_SECONDS = 60.0


class RunInterrupted(Exception):
    """SIGINT or SIGTERM stopped the run after a checkpoint; exit with 128 + signal."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(f"interrupted by {signal.Signals(signum).name}: checkpoint written, "
                         f"continue with run.resume=true")


@dataclass
class RunResult:
    store_path: Path
    summary: dict
    figures: list


@contextmanager
def _stop_on_signals():
    """Turn SIGINT and SIGTERM into a request to stop at the next step boundary."""
    received: list[int] = []

    def handler(signum, _frame):
        received.append(signum)

    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            previous[sig] = signal.signal(sig, handler)
        except ValueError:  # not the main thread: leave signals alone
            pass
    try:
        yield received
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def _progress_bar(config: Config, initial_step: int, enabled: bool):
    from tqdm import tqdm

    days = config.n_steps * config.run.dt / config.light.tau_day
    return tqdm(total=round(days, 6), initial=round(initial_step * config.run.dt / config.light.tau_day, 6),
                unit="day", disable=not enabled, dynamic_ncols=True, file=sys.stderr,
                bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} days [{elapsed}<{remaining}{postfix}]")


def _check_resumable(store: RunStore, config: Config) -> None:
    attrs = store.attrs
    if attrs.get("format_version") != FORMAT_VERSION:
        raise StoreError(f"{store.path}: store format {attrs.get('format_version')} cannot be resumed by "
                         f"format {FORMAT_VERSION} (warp_dvm {attrs.get('warp_dvm_version')})")
    diff = first_difference(attrs["config"], config.to_dict())
    if diff is not None:
        key, old, new = diff
        raise StoreError(f"{key}: the store was made with {old!r}, not {new!r}; a changed config cannot resume "
                         f"(use run.overwrite=true)")


def prepare_store(config: Config, run_dir: Path, replicas=None,
                  attrs: dict | None = None) -> tuple[RunStore, dict | None, int]:
    """Make the store (with the further attributes ``attrs``), or reopen it to resume. Returns
    (store, checkpoint state or None, frames written)."""
    path = run_dir / STORE_NAME
    if path.exists():
        try:
            old = RunStore.open(path, mode="r+")
            status = old.status
        except StoreError:
            old, status = None, "unreadable"
        if config.run.resume and old is not None and status != "complete":
            _check_resumable(old, config)
            checkpoint = old.read_checkpoint()
            if checkpoint is not None:
                state, written = checkpoint
                log.info("resuming %s from step %d (%d frames kept)", path, state["step"], written)
            else:
                # killed before its first checkpoint: the same config from step 0 writes the same
                # frames again, bit for bit, so starting over loses nothing (a requeued job resumes).
                # The store is kept, not made anew, so a kill now still leaves it resumable.
                state, written = None, 0
                log.info("no checkpoint in %s: starting over from step 0 (%d frames written again)", path,
                         old.frames_written)
            old.set_attrs(status="running", frames_written=written)
            return old, state, written
        elif config.run.resume and status == "complete":
            raise StoreError(f"run.resume: {path} is already complete")
        elif not config.run.overwrite:
            resumable = status not in ("complete", "unreadable") and not config.run.resume
            raise StoreError(f"run.overwrite: {path} exists (status {status}); set run.overwrite=true to "
                             f"replace it" + (" or run.resume=true to continue it" if resumable else ""))
    return RunStore.create(path, config, replicas=replicas, attrs={"scale": config.run.scale, **(attrs or {})}), None, 0


def run_experiment(config: Config, run_dir: str | Path, *, replicas=None, progress: bool = True,
                   attrs: dict | None = None) -> RunResult:
    """Run ``config`` into ``run_dir``: ``run.zarr`` (with the further attributes ``attrs``),
    ``summary.json`` and the figures."""
    config.validate()
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    replicas = [Replica(**r) if isinstance(r, dict) else r for r in replicas] if replicas else None
    store, state, written = prepare_store(config, run_dir, replicas, attrs)
    try:
        sim = Simulation(config, replicas, state=state, keep_last_good=True)
    except ConfigError:
        store.set_attrs(status="failed")
        raise
    days = config.n_steps * config.run.dt / config.light.tau_day
    log.info("device %s, %d replica(s) of %d swimmers, %d steps of dt = %g (%g days)", sim.device,
             sim.n_replicas, sim.n, config.n_steps, config.run.dt, days)
    _advance_into(sim, store, config, progress)
    store.set_attrs(status="complete")
    summary = analyze_run(run_dir)
    figures = []
    if config.output.figures:
        from .figures import make_run_figures

        figures = make_run_figures(RunStore.open(run_dir / STORE_NAME), run_dir)
    return RunResult(store.path, summary, figures)


def _advance_into(sim: Simulation, store: RunStore, config: Config, progress: bool) -> None:
    total = config.n_steps
    every = config.output.every
    ckpt = config.output.checkpoint_every
    ckpt_seconds = 60.0 * config.output.checkpoint_minutes
    granule = min(every, config.performance.graph_steps or every)
    pending: list[Frames] = [sim.frames()]
    last_flush = -math.inf  # the first block's frames go out at once: the store shows the run started
    chunk_frames = store.group["C_h"].chunks[-2]

    def flush():
        nonlocal pending, last_flush
        if pending:
            frames = Frames.concatenate(pending)
            if len(frames):
                store.write_frames(frames, config)
        pending, last_flush = [], time.monotonic()

    last_checkpoint = time.monotonic()
    clock = _SteppingClock.from_store(store, sim.step)
    last_log = time.monotonic()

    def checkpoint(state: dict):
        nonlocal last_checkpoint
        flush()
        store.write_checkpoint(state, store.frames_written, **clock.attrs())
        store.consolidate()
        last_checkpoint = time.monotonic()

    def checkpoint_due() -> bool:
        return bool(ckpt_seconds) and time.monotonic() - last_checkpoint > ckpt_seconds

    bar = _progress_bar(config, sim.step, progress)
    block = granule
    with _stop_on_signals() as signals, bar:
        while sim.step < total:
            if signals:
                checkpoint(sim.state())
                store.set_attrs(status="interrupted")
                raise RunInterrupted(signals[0])
            steps = min(block, total - sim.step)
            if ckpt:
                steps = min(steps, (sim.step // ckpt + 1) * ckpt - sim.step)
            if checkpoint_due():  # stop at the next output, and checkpoint there
                steps = min(steps, (sim.step // every + 1) * every - sim.step)
            began = time.perf_counter()
            try:
                sim.advance(steps)
            except NumericalFault:
                sim.frames()  # recorded after the last good state: dropped
                checkpoint(sim.last_good_state())
                store.set_attrs(status="failed")
                raise
            elapsed = time.perf_counter() - began
            clock.seconds += elapsed
            pending.append(sim.frames())
            # aim each block at BLOCK_SECONDS of work, in whole granules
            block = int(max(granule, min(16 * block, steps * BLOCK_SECONDS / max(elapsed, 1e-9)) // granule * granule))
            if sum(len(f) for f in pending) >= chunk_frames or time.monotonic() - last_flush > FLUSH_SECONDS:
                flush()
            if sim.step < total and ((ckpt and sim.step % ckpt == 0) or (checkpoint_due() and sim.step % every == 0)):
                checkpoint(sim.state())
            bar.set_postfix_str(f"{_rate(sim.n_slots, steps, elapsed):.3g} particle-steps/s", refresh=False)
            bar.update(round(sim.step * config.run.dt / config.light.tau_day - bar.n, 6))
            if bar.disable and sim.step < total and time.monotonic() - last_log >= LOG_SECONDS:
                last_log = time.monotonic()
                done, seconds = sim.step - clock.process_step, clock.seconds - clock.process_seconds
                log.info("day %.3g of %.3g (step %d of %d), %.3g particle-steps/s, about %s left",
                         sim.step * config.run.dt / config.light.tau_day, bar.total, sim.step, total,
                         _rate(sim.n_slots, done, seconds), bar.format_interval((total - sim.step) * seconds / done))
    checkpoint(sim.state())
    timed_steps = total - clock.from_step
    rate = _rate(sim.n_slots, timed_steps, clock.seconds)
    store.set_attrs(timing={"steps": timed_steps, "stepping_seconds": clock.seconds, "particle_steps_per_second": rate,
                            "device": sim.device_name})
    log.info("%d steps of %d swimmers in %.1f s of stepping: %.3g particle-steps/s", timed_steps, sim.n_slots,
             clock.seconds, rate)


def _rate(swimmers: int, steps: int, seconds: float) -> float:
    """Particle-steps per second."""
    return swimmers * steps / max(seconds, 1e-9)


@dataclass
class _SteppingClock:
    """Seconds spent in ``sim.advance`` on the steps kept, over every process that ran a store:
    saved with each checkpoint (``stepping_seconds``), so steps redone after a kill count once.
    A store from before this bookkeeping is timed from the step where it was first resumed
    (``timed_from_step``)."""

    seconds: float
    from_step: int
    process_step: int  # where this process began, and the seconds counted by then
    process_seconds: float

    @classmethod
    def from_store(cls, store: RunStore, step: int) -> "_SteppingClock":
        attrs = store.attrs
        if "stepping_seconds" in attrs:
            seconds, from_step = float(attrs["stepping_seconds"]), int(attrs.get("timed_from_step", 0))
        else:
            seconds, from_step = 0.0, step
        return cls(seconds, from_step, step, seconds)

    def attrs(self) -> dict:
        return {"stepping_seconds": self.seconds, "timed_from_step": self.from_step}


def analyze_run(run_dir: str | Path) -> dict:
    """Redo the analysis of a run: ``summary.json`` beside the store and, unless the run is
    still going (its writer owns the attributes), the store's ``analysis`` attribute."""
    store = RunStore.open(run_dir)
    running = store.status == "running"
    if not running:
        store = RunStore.open(store.path, mode="r+")
    config = store.config
    written = store.frames_written
    if store.species:
        from .species import summarize_species

        replicas = summarize_species(store, written)
    else:
        replicas = summarize(config, store.read("time")[:written], store.read("z"),
                             store.group["C_h"][..., :written, :], store.group["p_up_mean"][..., :written],
                             store.group["n_active"][..., :written], store.replica_configs())
        replicas = [s.to_dict() for s in replicas]
    if store.batched:
        result = {"replicas": [{"pe": float(pe), "w": float(w), "seed": int(seed), **s} for pe, w, seed, s
                               in zip(store.read("pe"), store.read("w"), store.read("seed"), replicas)]}
    else:
        result = {"pe": config.motility.pe, "w": config.motility.w, **replicas[0]}
    result.update({"frames": written, "status": store.status, "scale": store.attrs.get("scale")})
    if "timing" in store.attrs:
        result["timing"] = store.attrs["timing"]
    if not running:
        store.set_attrs(analysis=result)
    out_dir = store.path.parent
    (out_dir / "summary.json").write_text(json.dumps(result, indent=2, default=_plain) + "\n")
    return result


def _plain(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(type(value))
