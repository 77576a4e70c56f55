"""When a run's writers write: triggers, as HOOMD-blue's ``hoomd.trigger``.

A trigger is asked, after a block of steps, whether its writer writes at the step the run has
reached (``trigger(step)``). The run steps in blocks (groups of steps in CUDA graphs), not one
step at a time as HOOMD does, so a trigger also says where the run must end a block for it
(:meth:`Trigger.next_step`): a writer of the swarm's state at a step (a snapshot, a checkpoint)
needs the run to stop exactly there.

    Periodic(1000)                                     # steps 0, 1000, 2000, ...
    Or([Periodic(20000), And([WallClock(600), Periodic(2000)])])
                                                       # every 20000 steps, or at the first output
                                                       # frame after 10 minutes without a write

:class:`WallClock` is the one trigger of wall time: it fires whatever the step once its seconds
have passed since its writer last wrote (:meth:`Trigger.wrote`).
"""

from __future__ import annotations

import math
import time


class Trigger:
    """Whether a writer writes at a step; combine them with :class:`And` and :class:`Or`."""

    def __call__(self, step: int) -> bool:
        raise NotImplementedError

    def next_step(self, step: int) -> int | None:
        """The first step after ``step`` at which the trigger may fire, as far as the steps alone
        say (a lower bound: the run ends a block there and asks again); None where no step will
        do until something else changes (the wall clock's time has not yet come)."""
        return None

    def wrote(self, step: int) -> None:
        """Its writer has just written at ``step``: a wall clock counts from now, :class:`After`
        from that step."""


class Periodic(Trigger):
    """Steps ``phase``, ``phase + period``, ``phase + 2 period``, ... (HOOMD's ``Periodic``)."""

    def __init__(self, period: int, phase: int = 0):
        if period < 1:
            raise ValueError(f"a period of {period} steps: it must be >= 1")
        self.period, self.phase = int(period), int(phase)

    def __call__(self, step: int) -> bool:
        return (step - self.phase) % self.period == 0

    def next_step(self, step: int) -> int:
        return ((step - self.phase) // self.period + 1) * self.period + self.phase

    def __repr__(self) -> str:
        return f"Periodic({self.period}" + (f", phase={self.phase})" if self.phase else ")")


class After(Trigger):
    """Steps after ``step`` (HOOMD's ``After``). :meth:`wrote` moves it on: a writer on
    ``And([Periodic(k), After(last)])`` writes each of its steps once, however often asked."""

    def __init__(self, step: int):
        self.step = int(step)

    def __call__(self, step: int) -> bool:
        return step > self.step

    def next_step(self, step: int) -> int:
        return max(step, self.step) + 1

    def wrote(self, step: int) -> None:
        self.step = max(self.step, int(step))

    def __repr__(self) -> str:
        return f"After({self.step})"


class Before(Trigger):
    """Steps before ``step`` (HOOMD's ``Before``): the checkpoint of a run's last step is written
    by the run's end, not by its trigger."""

    def __init__(self, step: int):
        self.step = int(step)

    def __call__(self, step: int) -> bool:
        return step < self.step

    def next_step(self, step: int) -> int | None:
        return step + 1 if step + 1 < self.step else None

    def __repr__(self) -> str:
        return f"Before({self.step})"


class WallClock(Trigger):
    """Any step once ``seconds`` of wall time have passed since its writer last wrote (or since
    it was made; ``due=True``: due at once, as a writer that is to write at its first chance)."""

    def __init__(self, seconds: float, due: bool = False):
        self.seconds = float(seconds)
        self.since = -math.inf if due else time.monotonic()

    def __call__(self, step: int) -> bool:
        return time.monotonic() - self.since > self.seconds

    def next_step(self, step: int) -> int | None:
        return step + 1 if self(step) else None

    def wrote(self, step: int) -> None:
        self.since = time.monotonic()

    def __repr__(self) -> str:
        return f"WallClock({self.seconds:g})"


class And(Trigger):
    """Steps at which every one of ``triggers`` fires (HOOMD's ``And``)."""

    def __init__(self, triggers):
        self.triggers = list(triggers)

    def __call__(self, step: int) -> bool:
        return all(t(step) for t in self.triggers)

    def next_step(self, step: int) -> int | None:
        steps = [t.next_step(step) for t in self.triggers]
        return None if None in steps or not steps else max(steps)

    def wrote(self, step: int) -> None:
        for t in self.triggers:
            t.wrote(step)

    def __repr__(self) -> str:
        return f"And({self.triggers!r})"


class Or(Trigger):
    """Steps at which any of ``triggers`` fires (HOOMD's ``Or``); none given: never."""

    def __init__(self, triggers):
        self.triggers = list(triggers)

    def __call__(self, step: int) -> bool:
        return any(t(step) for t in self.triggers)

    def next_step(self, step: int) -> int | None:
        steps = [s for s in (t.next_step(step) for t in self.triggers) if s is not None]
        return min(steps) if steps else None

    def wrote(self, step: int) -> None:
        for t in self.triggers:
            t.wrote(step)

    def __repr__(self) -> str:
        return f"Or({self.triggers!r})"
