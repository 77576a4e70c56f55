"""The run's writers on their triggers (warp_dvm/triggers.py, warp_dvm/writers.py): when each
fires, where it makes the run end a block, and the order the writers write in at one step; and
the one signal handler (warp_dvm/exits.py). No simulation: a store and a swarm that record what
is asked of them."""

import signal
from types import SimpleNamespace

import numpy as np
import pytest

from warp_dvm import Config, triggers
from warp_dvm.exits import Signals, Stopped, end_command
from warp_dvm.observers import Frames
from warp_dvm.triggers import After, And, Before, Or, Periodic, WallClock
from warp_dvm.writers import CheckpointWriter, FramesWriter, RunWriters, Writer


class Clock:
    """Wall time that moves only when told, for the wall-clock triggers."""

    def __init__(self, monkeypatch):
        self.now = 1000.0
        monkeypatch.setattr(triggers, "time", SimpleNamespace(monotonic=lambda: self.now))


def test_periodic_before_and_after_fire_where_hoomd_s_do():
    assert [s for s in range(0, 25) if Periodic(10)(s)] == [0, 10, 20]
    assert [s for s in range(0, 25) if Periodic(10, phase=3)(s)] == [3, 13, 23]
    assert [Periodic(10).next_step(s) for s in (0, 9, 10, 11)] == [10, 10, 20, 20]
    assert Periodic(10, phase=3).next_step(3) == 13 and Periodic(10, phase=3).next_step(0) == 3
    assert [s for s in range(6) if After(3)(s)] == [4, 5] and After(3).next_step(0) == 4
    assert [s for s in range(6) if Before(3)(s)] == [0, 1, 2]
    assert Before(3).next_step(1) == 2 and Before(3).next_step(2) is None  # step 3 is not before 3
    with pytest.raises(ValueError):
        Periodic(0)


def test_after_moves_on_as_its_writer_writes():
    """And([Periodic, After(last)]) writes each of its steps once: asked twice at one step (the
    run's first step, then after a block that did not move), it fires once."""
    trigger = And([Periodic(100), After(-1)])
    assert trigger(0)
    trigger.wrote(0)
    assert not trigger(0) and trigger(100) and trigger.next_step(0) == 100


def test_a_wall_clock_fires_at_any_step_once_its_time_has_come(monkeypatch):
    clock = Clock(monkeypatch)
    wall = WallClock(60.0)
    assert not wall(7) and wall.next_step(7) is None  # no step will do yet
    clock.now += 60.5
    assert wall(7) and wall.next_step(7) == 8
    wall.wrote(7)
    assert not wall(8)
    assert WallClock(60.0, due=True)(0)  # due at once: a writer that writes at its first chance


def test_the_checkpoint_trigger_stops_at_its_period_or_at_the_next_output_once_due(monkeypatch):
    """Every 1000 steps, or at the first output (every 100) after 10 minutes: until the clock is
    due the run ends blocks only at multiples of 1000; once due, at the next output frame too."""
    clock = Clock(monkeypatch)
    trigger = Or([Periodic(1000), And([WallClock(600.0), Periodic(100)])])
    assert trigger.next_step(250) == 1000 and not trigger(300) and trigger(1000)
    clock.now += 601
    assert trigger.next_step(250) == 300 and trigger(300) and not trigger(301)
    trigger.wrote(300)
    assert trigger.next_step(350) == 1000 and not trigger(400)
    assert Or([]).next_step(5) is None and not Or([])(5)  # no schedule: never
    assert And([Periodic(10), Or([])]).next_step(5) is None


class Store:
    """What the writers ask of a store, recorded in order."""

    def __init__(self, chunk: int = 3):
        self.frames_per_chunk, self.frames_written, self.calls = chunk, 0, []

    def write_frames(self, frames, config):
        self.calls.append(("frames", [int(s) for s in frames.step]))
        self.frames_written = int(frames.step[-1]) // config.output.every + 1

    def write_checkpoint(self, state, frames_written, **attrs):
        self.calls.append(("checkpoint", int(state["step"]), frames_written, attrs))


def frames_at(*steps):
    n = len(steps)
    return Frames(step=np.asarray(steps, np.int64), counts=np.zeros((1, n, 2)), z_star=np.zeros((1, n)),
                  n_active=np.zeros((1, n)), p_up_mean=np.zeros((1, n)), track_position=np.zeros((1, n, 0, 3)),
                  track_orientation=np.zeros((1, n, 0, 3)), track_w=np.zeros((1, n, 0)))


class Snapshots(Writer):
    def __init__(self, every, calls):
        self.trigger, self.calls = And([Periodic(every), After(-1)]), calls

    def write(self, sim):
        self.calls.append(("snapshot", sim.step))
        self.trigger.wrote(sim.step)


def config(**output):
    return Config.from_dict({"run": {"steps": 1000}, "output": {"every": 100, "checkpoint_every": 500,
                                                                "checkpoint_minutes": 0, **output}})


def run_blocks(writers, frames, sim, total, block):
    """The runner's loop, without a swarm: blocks of ``block`` steps cut by the writers, each
    block's output frames collected, the writers asked after it. Returns the blocks' lengths."""
    writers.start(sim)
    blocks = []
    while sim.step < total:
        steps = writers.block(sim.step, min(block, total - sim.step))
        blocks.append(steps)
        outputs = [s for s in range(sim.step + 1, sim.step + steps + 1) if s % 100 == 0]
        sim.step += steps
        frames.collect(frames_at(*outputs))
        writers.after_block(sim)
    return blocks


def test_the_writers_cut_blocks_at_their_steps_and_write_in_order(monkeypatch):
    """1000 steps in blocks of 250: the snapshots (every 300) and the checkpoints (every 500)
    each end a block at their steps, the frames do not. At step 0 only the snapshot writes (the
    checkpoint of the first step is the state the run starts from); the frames go out after the
    first block (the store shows the run started), then a chunk (3 frames) at a time; no
    checkpoint at the last step (the run's end writes that one, whatever the trigger)."""
    Clock(monkeypatch)
    cfg = config()
    store = Store()
    sim = SimpleNamespace(step=0, state=lambda: {"step": sim.step})
    frames = FramesWriter(store, cfg, frames_at(0), flush_seconds=60.0)
    checkpoint = CheckpointWriter(store, cfg, frames, first_step=0, bookkeeping=lambda: {"seconds": 1.0})
    writers = RunWriters([Snapshots(300, store.calls), None, frames, checkpoint])
    assert run_blocks(writers, frames, sim, cfg.n_steps, 250) == [250, 50, 200, 100, 250, 50, 100]
    assert store.calls == [("snapshot", 0), ("frames", [0, 100, 200]), ("snapshot", 300),
                           ("frames", [300, 400, 500]), ("checkpoint", 500, 6, {"seconds": 1.0}), ("snapshot", 600),
                           ("frames", [600, 700, 800]), ("snapshot", 900)]
    assert [len(f) for f in frames.pending] == [1, 1]  # 900 and 1000: for the run's last checkpoint


def test_a_snapshot_and_a_checkpoint_of_one_step_write_snapshot_frames_checkpoint(monkeypatch):
    """Where every writer is due at one step, the snapshot goes first (a resume from that
    checkpoint keeps the snapshots up to its step) and the checkpoint writes the buffered frames
    just before itself, so that its frames_written is what the store holds."""
    Clock(monkeypatch)
    cfg = config(checkpoint_every=300)
    store = Store(chunk=100)
    sim = SimpleNamespace(step=0, state=lambda: {"step": sim.step})
    frames = FramesWriter(store, cfg, frames_at(0), flush_seconds=60.0)
    checkpoint = CheckpointWriter(store, cfg, frames, first_step=0)
    frames.trigger.wrote(0)  # the frames' own clock not due: what goes out at 300 is the checkpoint's
    writers = RunWriters([Snapshots(300, store.calls), frames, checkpoint])
    assert run_blocks(writers, frames, sim, 301, 1000) == [300, 1]
    assert store.calls == [("snapshot", 0), ("snapshot", 300), ("frames", [0, 100, 200, 300]),
                           ("checkpoint", 300, 4, {})]


def test_a_wall_clock_checkpoint_waits_for_the_next_output(monkeypatch):
    """output.checkpoint_minutes: once the minutes have passed the run ends its block at the next
    output frame and checkpoints there, its frames first; the clock counts again from there."""
    clock = Clock(monkeypatch)
    cfg = config(checkpoint_every=0, checkpoint_minutes=1.0)
    store = Store(chunk=100)
    frames = FramesWriter(store, cfg, frames_at(0), flush_seconds=60.0)
    frames.trigger.wrote(0)  # the frames' own clock not due: what goes out is the checkpoint's
    checkpoint = CheckpointWriter(store, cfg, frames, first_step=0)
    writers = RunWriters([frames, checkpoint])
    assert writers.block(0, 250) == 250  # not due: the block runs its length
    clock.now += 59
    assert writers.block(250, 250) == 250
    clock.now += 2
    assert writers.block(250, 250) == 50  # due: to the next output
    writers.after_block(SimpleNamespace(step=300, state=lambda: {"step": 300}))
    assert store.calls == [("frames", [0]), ("checkpoint", 300, 1, {})]
    assert writers.block(300, 250) == 250 and not checkpoint.trigger(400)


def test_the_one_signal_handler_waits_for_the_loop_or_stops_at_once():
    """Outside a stepping loop a signal raises Stopped where it lands (the command ends in one
    line, 128 + signal); inside one it is kept for the loop, which checkpoints first."""
    signals = Signals()
    with pytest.raises(Stopped) as stopped:
        signals.handle(signal.SIGTERM, None)
    assert end_command(stopped.value) == 128 + signal.SIGTERM
    with signals.deferred() as received:
        signals.handle(signal.SIGINT, None)
        assert signal.getsignal(signal.SIGINT) == signals.handle  # installed while the loop runs
    assert received == [signal.SIGINT] and signals.listening == 0
    assert signal.getsignal(signal.SIGINT) != signals.handle  # and the previous handler back after it


def test_an_oserror_is_the_output_folder_s_only_where_hydra_raised_it(capsys):
    """Hydra makes the output folder before the job: an OSError that passed through none of the
    package's code is one line naming hydra.run.dir, exit 2; the same error raised by the
    package's own code (the job) is no such thing, and its traceback is its report."""
    import os

    from warp_dvm.store_files import write_file

    try:
        os.mkdir("/proc/nope")
    except OSError as err:
        assert end_command(err) == 2
    assert capsys.readouterr().err.startswith("warp_dvm: error: hydra.run.dir: the output folder /proc/nope")
    try:
        write_file("/proc/nope/summary.json", b"{}")
    except OSError as err:
        assert end_command(err) is None
