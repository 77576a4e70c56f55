"""Running an experiment into a folder: the store, checkpoints, signals, progress, analysis
and figures. This is the edge of the package; the physics never sees any of it. Which store
the run writes into, a new one or the one it resumes, is :mod:`warp_dvm.resume`; what it writes
at which step, its writers on their triggers, :mod:`warp_dvm.writers`.

The run opens its store once (:func:`~warp_dvm.resume.prepare_store` makes it or opens it to
resume) and every part of the run, the stepping, the analysis and the figures, reads and writes
it through that one :class:`~warp_dvm.store.RunStore`.
"""

from __future__ import annotations

import json
import logging
import os
import platform
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .analysis import CLASSIFY_DAYS, regime_text, summarize, summarize_species  # noqa: F401 - regime_text re-exported
from .cluster import job_identity, requeue_signal
from .config import Config
from .exits import SIGNALS, RunInterrupted, RunWriteError, failure_line  # noqa: F401 - re-exported: raised by the run
from .lock import RunLock
from .memory import check_resources
from .parameters import Replica
from .resolve import resolve
from .resume import prepare_store
from .simulation import NumericalFault, Simulation, resolve_device
from .store import STORE_NAME, RunStore, StoreError, StoreWriteError, write_file, writer_record
from .writers import FLUSH_SECONDS, CheckpointWriter, FramesWriter, RunWriters  # noqa: F401 - FLUSH_SECONDS

log = logging.getLogger("warp_dvm")

#: Seconds of simulation between two looks at signals and the progress bar.
BLOCK_SECONDS = 0.5
#: Seconds between two progress lines in the log when there is no progress bar (batch jobs, a
#: stream that is not a terminal, a terminal too narrow for a bar).
LOG_SECONDS = 30.0
#: Fewest columns a terminal needs for the bar; a narrower one (a pseudo-terminal of 0 columns,
#: as some job runners give) gets the log lines instead of a bar squeezed to nothing.
BAR_COLUMNS = 40


@dataclass
class RunResult:
    store_path: Path
    summary: dict
    figures: list


def terminal_columns(stream) -> int:
    """The columns of the terminal ``stream`` writes to: 0 for a stream that is not a terminal;
    a terminal that reports 0 (a pseudo-terminal whose size was never set) has ``COLUMNS``'s."""
    try:
        if not stream.isatty():
            return 0
        columns = os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, ValueError, OSError):
        return 0
    if columns <= 0:
        try:
            columns = int(os.environ.get("COLUMNS", "0"))
        except ValueError:
            columns = 0
    return max(columns, 0)


class _Progress:
    """The run's progress in simulated days: a tqdm bar where ``enabled`` and the stream is a
    terminal of at least :data:`BAR_COLUMNS` columns, otherwise a log line every
    :data:`LOG_SECONDS` (the day, the share done, the rate and the time left)."""

    FORMAT = "{l_bar}{bar}| {n:.3g}/{total:.3g} days [{elapsed}<{remaining}{postfix}]"
    #: At the end: no time left to show (tqdm's would read <00:00, or <-00:00 once rounding
    #: puts the count a hair past the total).
    DONE = "{l_bar}{bar}| {n:.3g}/{total:.3g} days [{elapsed}{postfix}]"

    def __init__(self, config: Config, initial_step: int, enabled: bool, swimmers: int, stream=None):
        from tqdm import tqdm

        stream = sys.stderr if stream is None else stream
        self.swimmers = swimmers
        self.total_steps, self.steps_per_day = config.n_steps, config.light.tau_day / config.run.dt
        self.days = self.total_steps / self.steps_per_day
        self.last_log = time.monotonic()
        self.bar = None
        if enabled and terminal_columns(stream) >= BAR_COLUMNS:
            self.bar = tqdm(total=self.days, initial=initial_step / self.steps_per_day, unit="day", file=stream,
                            dynamic_ncols=True, bar_format=self.FORMAT)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()

    def show(self, step: int, block_rate: float, process_steps: int, process_seconds: float) -> None:
        """After a block: the bar moved to ``step`` with the block's rate or, without a bar and
        short of the end, a log line at most every LOG_SECONDS, its rate and time left from the
        steps and stepping seconds of this process."""
        if self.bar is not None:
            self.bar.set_postfix_str(f"{block_rate:.3g} particle-steps/s", refresh=False)
            self.bar.update(min(step / self.steps_per_day, self.bar.total) - self.bar.n)
            return
        if step >= self.total_steps or process_steps <= 0 or time.monotonic() - self.last_log < LOG_SECONDS:
            return
        from tqdm import tqdm

        self.last_log = time.monotonic()
        left = (self.total_steps - step) * process_seconds / process_steps
        log.info("day %.3g of %.3g, %.1f %% (step %d of %d), %.3g particle-steps/s, about %s left",
                 step / self.steps_per_day, self.days, 100 * step / self.total_steps, step, self.total_steps,
                 self.swimmers * process_steps / max(process_seconds, 1e-9), tqdm.format_interval(left))

    def finish(self, rate: float) -> None:
        """The bar at its end, with the whole run's rate and no time left."""
        if self.bar is not None:
            self.bar.n = self.bar.total
            self.bar.bar_format = self.DONE
            self.bar.set_postfix_str(f"{rate:.3g} particle-steps/s", refresh=True)


def device_kind(device: str) -> str:
    """What decides a run's bits besides its config: the CPU's architecture, or the GPU's model."""
    if device == "cpu":
        return f"cpu ({platform.machine() or 'unknown'})"
    import warp as wp

    return wp.get_device(device).name


def run_experiment(config: Config, run_dir: str | Path, *, replicas=None, progress: bool = True,
                   attrs: dict | None = None, lock: RunLock | None = None) -> RunResult:
    """Run ``config`` into ``run_dir``: ``run.zarr`` (with the further attributes ``attrs``),
    ``summary.json`` and the figures. The run holds the folder's lock throughout (``lock``, if
    the caller took it already, else its own); its memory, disk and array sizes are checked
    before anything is allocated."""
    resolve(config)
    run_dir = Path(run_dir)
    replicas = [Replica(**r) if isinstance(r, dict) else r for r in replicas] if replicas else None
    check_resources(config, resolve_device(config.run.device), run_dir, len(replicas) if replicas else 1)
    own = lock is None
    if own:
        lock = RunLock.acquire(run_dir, config.run.lock_stale_minutes, job=job_identity())
    try:
        return _run_locked(config, run_dir, replicas, progress, attrs, lock)
    finally:
        if own:
            lock.release()


def _run_locked(config: Config, run_dir: Path, replicas, progress: bool, attrs: dict | None,
                lock: RunLock) -> RunResult:
    from .snapshots import SNAPSHOT_NAME

    if (config.output.snapshots_every and (run_dir / SNAPSHOT_NAME).exists() and not (run_dir / STORE_NAME).exists()
            and not config.run.overwrite):  # another run's snapshots, whose store is gone
        raise StoreError(f"run.overwrite: {run_dir / SNAPSHOT_NAME} exists (with no store beside it); set "
                         f"run.overwrite=true to replace it")
    try:
        store, state, written, complete = prepare_store(config, run_dir, replicas, attrs)
    except StoreWriteError as err:
        raise RunWriteError(f"{err}; no step of the run is lost: once there is room, the same command "
                            f"(with run.resume=true, if it had it) goes on") from err
    if not complete:
        _simulate(config, run_dir, replicas, store, state, progress, lock)
    try:
        summary = analyze_run(store)
        for note in summary.get("notes", []):
            log.warning("%s: %s", store.path, note)
        figures = []
        if config.output.figures:
            from .figures import make_run_figures

            figures = make_run_figures(store, run_dir)
    except (OSError, StoreWriteError) as err:
        what = err.what if isinstance(err, StoreWriteError) else Path(err.filename or "a figure").name
        reason = str(err).split(": ", 1)[-1] if isinstance(err, StoreWriteError) else (err.strerror or str(err))
        raise RunWriteError(f"{what}: cannot write the analysis of the complete run ({reason}); once there is "
                            f"room, run.resume=true (or python -m warp_dvm.analyze {run_dir}) redoes it") from err
    return RunResult(store.path, summary, figures)


def _simulate(config: Config, run_dir: Path, replicas, store: RunStore, state, progress: bool,
              lock: RunLock) -> None:
    """Step the run into ``store`` from ``state`` (its checkpoint, or None for step 0) to its end
    and mark it complete; a failed write marks it failed (where the disk still takes that) and
    stops the run in one line, and any other failure marks it failed with its line."""
    import warp as wp

    device = resolve_device(config.run.device)
    first_step = state["step"] if state else 0
    try:
        store.add_writer(writer_record(f"{device} ({wp.get_device(device).name})", device_kind(device), first_step,
                                       job_identity()))
    except StoreWriteError as err:
        raise _stopped_by_write(err, store, first_step) from err
    with _failure_recorded(store):
        sim = Simulation(config, replicas, state=state, keep_last_good=True)  # compiles the kernels
        days = config.n_steps * config.run.dt / config.light.tau_day
        log.info("device %s, %d replica(s) of %d swimmers, %d steps of dt = %g (%g days)", sim.device,
                 sim.n_replicas, sim.n, config.n_steps, config.run.dt, days)
        _step_to_the_end(config, run_dir, sim, store, state, progress, lock)


def _step_to_the_end(config: Config, run_dir: Path, sim: Simulation, store: RunStore, state, progress: bool,
                     lock: RunLock) -> None:
    """Step ``sim`` to the run's end with its writers (and the snapshots') and mark the store
    complete; a failed write stops the run in one line."""
    snapshots = None
    try:
        snapshots = _snapshot_writer(config, run_dir, sim, state)
        _advance_into(sim, store, config, progress, lock, snapshots)
        if snapshots is not None:
            snapshots.close()
        store.set_attrs(status="complete")
    except StoreWriteError as err:
        raise _stopped_by_write(err, store, sim.step) from err
    finally:
        if snapshots is not None:
            try:
                snapshots.close()
            except StoreWriteError:  # the error that stopped the run is the one to tell
                pass


@contextmanager
def _failure_recorded(store: RunStore):
    """Mark ``store`` failed, with the line of what stopped the run (:func:`exits.failure_line`),
    when anything but an interruption or a failed write (each of which sets the status its own
    way) ends the run once the store is made: a kernel that does not compile, a bad value met by
    the engine, a numerical fault, a bug. A reader of the store then sees why it stopped rather
    than a run that seems to be still going."""
    try:
        yield
    except (RunInterrupted, RunWriteError, StoreWriteError):
        raise
    except Exception as err:
        try:
            store.mark_failed(failure_line(err))
        except (StoreError, OSError):  # the disk takes nothing more: the error that stopped the run is the one to tell
            pass
        raise


def _snapshot_writer(config: Config, run_dir: Path, sim: Simulation, state):
    """The writer of ``snapshots.gsd`` (None without ``output.snapshots_every``). A run from step 0
    starts the file afresh (a replaced run's file goes with its store); a resumed one keeps the
    snapshots up to its checkpoint."""
    from .snapshots import SNAPSHOT_NAME, SnapshotWriter

    if not config.output.snapshots_every:
        if state is None and config.run.overwrite and (run_dir / SNAPSHOT_NAME).exists():
            (run_dir / SNAPSHOT_NAME).unlink()  # the replaced run's: it would pass for this one's
        return None
    return SnapshotWriter.open(run_dir, config, sim.species_of(), sim.n_replicas,
                               int(state["step"]) if state is not None else None)


def _stopped_by_write(err: StoreWriteError, store: RunStore, step: int) -> RunWriteError:
    """The one line of a run stopped by a failed write, after marking the store failed where
    the disk still takes that. The store's object holds the root as last written whole (a write
    that failed left the one before), so its checkpoint is the one a resume finds."""
    try:
        checkpoint = store.checkpoint_step()
        store.mark_failed(f"{err} at step {step}")
    except (StoreError, OSError):  # the disk takes nothing more: the status stays running, as resumable
        checkpoint = None
    kept = (f"its last checkpoint (step {checkpoint}) is intact" if checkpoint is not None
            else "it has no checkpoint yet, and resumes from step 0")
    return RunWriteError(f"{err} at step {step}; {store.path} is readable and {kept}: once there is room, "
                         f"run.resume=true finishes the run")


def _advance_into(sim: Simulation, store: RunStore, config: Config, progress: bool,
                  lock: RunLock | None = None, snapshots=None) -> None:
    """Step ``sim`` to the run's end in blocks of about :data:`BLOCK_SECONDS`, each cut short at
    the next step a writer of the state is due; after each, the writers whose trigger fires
    write. Between blocks: the folder's lock (taken over, the run stops), and the signals, which
    stop the run after a checkpoint."""
    total = config.n_steps
    clock = _SteppingClock.from_store(store, sim.step)
    frames = FramesWriter(store, config, sim.frames(), FLUSH_SECONDS)
    checkpoint = CheckpointWriter(store, config, frames, sim.step, clock.attrs)
    writers = RunWriters([snapshots, frames, checkpoint])
    writers.start(sim)
    granule = min(config.output.every, config.performance.graph_steps or config.output.every)
    block = granule
    with SIGNALS.deferred() as signals, _Progress(config, sim.step, progress, sim.n_slots) as bar:
        while sim.step < total:
            if lock is not None:
                lock.check()  # taken over as stale (a stalled writer): another run writes now
            if signals:
                checkpoint.write_state(sim.state())
                store.set_attrs(status="interrupted")
                raise RunInterrupted(signals[0], requeue=signals[0] == requeue_signal())
            steps = writers.block(sim.step, min(block, total - sim.step))
            elapsed = _timed_advance(sim, steps, store, checkpoint)
            clock.seconds += elapsed
            frames.collect(sim.frames())
            writers.after_block(sim)
            # aim each block at BLOCK_SECONDS of work, in whole granules
            block = int(max(granule, min(16 * block, steps * BLOCK_SECONDS / max(elapsed, 1e-9)) // granule * granule))
            bar.show(sim.step, _rate(sim.n_slots, steps, elapsed), sim.step - clock.process_step,
                     clock.seconds - clock.process_seconds)
        bar.finish(_rate(sim.n_slots, total - clock.from_step, clock.seconds))
    checkpoint.write_state(sim.state())  # the run's last step, whatever the trigger
    if sim.recorder.organisms:
        store.write_organisms(**sim.organism_depths())
    timed_steps = total - clock.from_step
    rate = _rate(sim.n_slots, timed_steps, clock.seconds)
    store.set_attrs(timing={"steps": timed_steps, "stepping_seconds": clock.seconds, "particle_steps_per_second": rate,
                            "device": sim.device_name})
    log.info("%d steps of %d swimmers in %.1f s of stepping: %.3g particle-steps/s", timed_steps, sim.n_slots,
             clock.seconds, rate)


def _timed_advance(sim: Simulation, steps: int, store: RunStore, checkpoint: CheckpointWriter) -> float:
    """Advance ``steps`` and return the seconds it took. A numerical fault checkpoints the state
    before the block (the frames recorded after it dropped) and marks the store failed."""
    began = time.perf_counter()
    try:
        sim.advance(steps)
    except NumericalFault:
        sim.frames()  # recorded after the last good state: dropped
        checkpoint.write_state(sim.last_good_state())  # the store is marked failed by _failure_recorded
        raise
    return time.perf_counter() - began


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


def store_notes(store: RunStore) -> list[str]:
    """What a reader of the results should know of how the store was written: by more than one
    kind of device, or more than one version (a resume across them changes bits)."""
    notes = []
    kinds = store.device_kinds()
    if len(kinds) > 1:
        notes.append(f"written on more than one kind of device ({', '.join(kinds)}): the frames after a move "
                     f"differ in their bits from those of a run on one device")
    versions = []
    for w in store.writers:
        v = f"warp_dvm {w.get('warp_dvm_version')} with warp-lang {w.get('warp_version')}"
        if v not in versions:
            versions.append(v)
    if len(versions) > 1:
        notes.append(f"written by more than one version ({'; '.join(versions)})")
    return notes


def read_with(store: RunStore, overrides: dict | None) -> RunStore:
    """``store`` as the analysis and the figures read it with ``overrides`` (dotted keys of
    ``analysis.*`` and the like, :data:`warp_dvm.analyze.ANALYSIS_KEYS`); the store itself and
    its ``config`` attribute stay as the run left them."""
    if not overrides:
        return store
    return store.with_config(store.config.replace(**overrides).validate())


def analyze_run(run: str | Path | RunStore, write: bool = True, overrides: dict | None = None) -> dict:
    """Redo the analysis of a run (its folder, its store's path, or the open store itself):
    ``summary.json`` beside the store and, unless the run is still going (its writer owns the
    attributes), the store's ``analysis`` attribute. With ``write`` off (a run is writing the
    store) nothing is written: the summary is returned.

    ``overrides`` (dotted keys of ``analysis.*``, as ``python -m warp_dvm.analyze`` takes them)
    change how the frames are analysed, not the record of what ran: the store's ``config`` stays
    the run's, and the summary lists them as ``analysed_with``."""
    store = run if isinstance(run, RunStore) else RunStore.open(run)
    running = store.status == "running"
    if write and not running and store.mode == "r":
        store = RunStore.open(store.path, mode="r+")
    result = _analysis(read_with(store, overrides), overrides)
    if not write:
        return result
    if not running:
        store.set_attrs(analysis=result)
    write_file(store.path.parent / "summary.json", (json.dumps(result, indent=2, default=_plain) + "\n").encode())
    return result


def _analysis(store: RunStore, overrides: dict | None) -> dict:
    """The summary of ``store``'s frames: each replica's (and species') mu, alpha and regime, and
    what ran, as ``.hydra/config.yaml`` and the store's config have it (the scale resolved)."""
    config = store.config
    written = store.frames_written
    if store.species:
        replicas = summarize_species(store, written)
    else:
        replicas = summarize(config, store.time(), store.z(), store.c_h(), store.p_up_mean(), store.n_active(),
                             store.replica_configs(), organisms=store.organisms())
        replicas = [s.to_dict() for s in replicas]
    if store.batched:
        result = {"replicas": [{"pe": r.pe, "w": r.w, "seed": r.seed, **s} for r, s in zip(store.replicas, replicas)]}
    else:
        result = {"pe": config.motility.pe, "w": config.motility.w, **replicas[0]}
    result.update({"frames": written, "status": store.status, "scale": store.attrs.get("scale"),
                   "n": config.swarm.n, "lx": config.domain.lx, "ly": config.domain.ly, "lz": config.domain.lz,
                   "dt": config.run.dt, "steps": config.n_steps})
    if overrides:
        result["analysed_with"] = {key: value for key, value in overrides.items()}
    if "timing" in store.attrs:
        result["timing"] = store.attrs["timing"]
    kinds = store.device_kinds()
    if kinds:
        result["devices"] = kinds
    notes = store_notes(store)
    if notes:
        result["notes"] = notes
    return result


def _plain(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(type(value))
