"""The run's writers, each on a trigger (HOOMD-blue's ``hoomd.write`` on a ``hoomd.trigger``).

After each block of steps the run asks its writers, in order, whether their trigger fires at
the step it has reached, and each that fires writes:

1. the snapshot (:class:`~warp_dvm.snapshots.SnapshotWriter`): the whole swarm every
   ``output.snapshots_every`` steps, into ``snapshots.gsd``;
2. the frames (:class:`FramesWriter`): the output frames the blocks recorded, into the store,
   once a chunk's worth is buffered or :data:`FLUSH_SECONDS` after its last write;
3. the checkpoint (:class:`CheckpointWriter`): every ``output.checkpoint_every`` steps, or at the
   first output frame after ``output.checkpoint_minutes`` without one.

The snapshot goes first so that a checkpoint of the same step finds it in the file (a resume
keeps the snapshots up to its checkpoint's step); the checkpoint writes the buffered frames
before itself, so that its ``frames_written`` is what the store holds. Writers of the swarm's
state at a step (the snapshot, the checkpoint) end a block at each step their trigger names;
the frames' writer writes what the blocks buffered, at whichever step one ends.

The run's loop (:mod:`warp_dvm.runner`) steps and asks; the writers know nothing of signals,
progress or the clock of the stepping.
"""

from __future__ import annotations

from .observers import Frames
from .triggers import After, And, Before, Or, Periodic, Trigger, WallClock

#: Seconds between two writes of buffered frames (also written when a chunk is full).
FLUSH_SECONDS = 10.0


class Writer:
    """An output written when :attr:`trigger` fires at the step the run has reached."""

    #: When it writes.
    trigger: Trigger
    #: Whether it writes the swarm's state at its step, so that the run must end a block at each
    #: step its trigger names; a writer of what the blocks buffered writes at any block's end.
    of_the_state: bool = True

    def write(self, sim) -> None:
        raise NotImplementedError

    def close(self) -> None:
        """Close its file (nothing, for a writer into the store: the store stays open)."""


class Buffered(Trigger):
    """When ``writer`` holds ``frames`` buffered frames or more: a whole chunk to write."""

    def __init__(self, writer: "FramesWriter", frames: int):
        self.writer, self.frames = writer, int(frames)

    def __call__(self, step: int) -> bool:
        return self.writer.buffered >= self.frames


class FramesWriter(Writer):
    """The output frames into the store: each block's frames are buffered (:meth:`collect`) and
    written when a chunk's worth is buffered (a chunk is one file: a write of less rewrites it
    again at the next) or ``flush_seconds`` after the last write, the first block's at once, so
    that the store shows the run started."""

    of_the_state = False

    def __init__(self, store, config, first: Frames, flush_seconds: float = FLUSH_SECONDS):
        self.store, self.config = store, config
        self.pending: list[Frames] = [first]
        self.trigger = Or([Buffered(self, store.frames_per_chunk), WallClock(flush_seconds, due=True)])

    @property
    def buffered(self) -> int:
        return sum(len(f) for f in self.pending)

    def collect(self, frames: Frames) -> None:
        """The frames of a block (``sim.frames()``: what the device recorded since the last call)."""
        self.pending.append(frames)

    def write(self, sim) -> None:
        self.flush(sim.step)

    def flush(self, step: int) -> None:
        """Write the buffered frames (the run is at ``step``)."""
        if self.pending:
            frames = Frames.concatenate(self.pending)
            if len(frames):
                self.store.write_frames(frames, self.config)
        self.pending = []
        self.trigger.wrote(step)


class CheckpointWriter(Writer):
    """The swarm's full state into the store's checkpoint slots, every ``output.checkpoint_every``
    steps, or at the first output frame after ``output.checkpoint_minutes`` of wall time without
    a checkpoint; never at the run's first step (it starts from that state) nor its last (the
    run's end writes that one, whatever the trigger). ``bookkeeping()`` gives the attributes
    saved with each (the stepping seconds)."""

    def __init__(self, store, config, frames: FramesWriter, first_step: int, bookkeeping=dict):
        self.store, self.frames, self.bookkeeping = store, frames, bookkeeping
        output = config.output
        due = [Periodic(output.checkpoint_every)] if output.checkpoint_every else []
        if output.checkpoint_minutes:
            due.append(And([WallClock(60.0 * output.checkpoint_minutes), Periodic(output.every)]))
        self.trigger = And([Or(due), After(first_step), Before(config.n_steps)])

    def write(self, sim) -> None:
        self.write_state(sim.state())

    def write_state(self, state) -> None:
        """Write ``state`` (the run's now, or the last good one after a numerical fault), the
        frames buffered before it first."""
        self.frames.flush(int(state["step"]))
        self.store.write_checkpoint(state, self.store.frames_written, **self.bookkeeping())
        self.trigger.wrote(int(state["step"]))


class RunWriters:
    """A run's writers, in the order they write at one step (the module's docstring)."""

    def __init__(self, writers: list[Writer]):
        self.writers = [w for w in writers if w is not None]

    def block(self, step: int, steps: int) -> int:
        """``steps`` from ``step``, cut short at the next step a writer of the state may write."""
        for w in self.writers:
            if w.of_the_state:
                due = w.trigger.next_step(step)
                if due is not None:
                    steps = min(steps, due - step)
        return steps

    def start(self, sim) -> None:
        """At the run's first step, the writers of the state that are due there (a snapshot of
        step 0, or of a resumed step the file lacks); the frames wait for the first block."""
        for w in self.writers:
            if w.of_the_state and w.trigger(sim.step):
                w.write(sim)

    def after_block(self, sim) -> None:
        for w in self.writers:
            if w.trigger(sim.step):
                w.write(sim)
