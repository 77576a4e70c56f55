"""How a run ends: the one line and the exit status of each known failure, and the one handler
of the signals that stop a run.

A known failure (:data:`KNOWN_ERRORS`: bad input, a store that cannot be written or resumed, a
numerical fault, an interruption) ends ``python -m warp_dvm`` with one line on stderr and the
status of :func:`exit_code`, never a traceback. Two places meet them, and both hand them here:
the Hydra job (:func:`end_job`: in a sweep the job logs its line and the sweep goes on) and the
command around it (:func:`end_command`: what fails before or outside a job, Hydra's own errors
of composition and of making the output folder, and a signal outside the stepping loop).

Signals are the process's, so there is one handler (:data:`SIGNALS`). While a stepping loop
listens (:meth:`Signals.deferred`), SIGINT, SIGTERM and a cluster's requeue signal wait for the
loop, which checkpoints at the end of its block and raises :class:`RunInterrupted`; anywhere else
(set-up, the final analysis) the signal raises :class:`Stopped` where it lands.
"""

from __future__ import annotations

import logging
import re
import signal
import sys
from contextlib import contextmanager
from pathlib import Path

from .cluster import hand_over, requeue_signal
from .config import ConfigError
from .lock import LockHeld
from .simulation import NumericalFault
from .store_files import StoreError

log = logging.getLogger("warp_dvm")


class RunInterrupted(Exception):
    """SIGINT, SIGTERM or a cluster's requeue signal stopped the run after a checkpoint; exit
    with 128 + signal, or (``requeue``) hand the signal to the cluster job's own handler."""

    def __init__(self, signum: int, requeue: bool = False):
        self.signum = signum
        self.requeue = requeue
        then = "the job is requeued and resumes" if requeue else "continue with run.resume=true"
        super().__init__(f"interrupted by {signal.Signals(signum).name}: checkpoint written, {then}")

    def hand_over(self) -> None:
        """Let the cluster job's handler requeue the job (it exits the process)."""
        if self.requeue:
            hand_over(self.signum)


class RunWriteError(StoreError):
    """A write failed (a full disk, an I/O error): the run stopped, its store readable and its
    last checkpoint intact."""


class Stopped(BaseException):
    """A signal outside the stepping loop: a BaseException, as KeyboardInterrupt is, so that no
    ``except Exception`` on its way takes it for a failure of what it interrupted."""

    def __init__(self, signum: int):
        self.signum = signum


#: Failures that end a run with a one-line message rather than a traceback.
KNOWN_ERRORS = (ConfigError, StoreError, NumericalFault)


def one_line(err: BaseException) -> str:
    """A one-line message that names the offending key where there is one."""
    from omegaconf.errors import OmegaConfBaseException

    if isinstance(err, OmegaConfBaseException) or type(err).__module__.startswith("hydra"):
        cause = err.__cause__ if isinstance(err.__cause__, OmegaConfBaseException) else err
        text = str(cause).strip()
        first = text.splitlines()[0] if text else type(err).__name__
        key = getattr(cause, "full_key", None)
        if not key:
            match = re.search(r"full_key: (\S+)", text) or re.search(r"override '?([\w.+~/]+)", str(err))
            key = match.group(1) if match else None
        return f"{key}: {first}" if key and not first.startswith(key) else first
    return " ".join(str(err).split())


def failure_line(err: BaseException) -> str:
    """What stopped a run, in the one line its store records beside ``status: failed``: a known
    failure's own line; for any other (a kernel that does not compile, a bug) its type and the
    last line of its message, and for Warp's codegen errors the innermost function that failed
    to compile, with its file and line (a plug-in's own, where the mistake is in its body)."""
    if isinstance(err, KNOWN_ERRORS):
        return one_line(err)
    text = err.args[0] if len(err.args) == 1 and isinstance(err.args[0], str) else str(err)
    lines = [part.strip(" ;") for part in text.splitlines() if part.strip(" ;")]
    line = f"{type(err).__name__}: {lines[-1]}" if lines else type(err).__name__
    compiling = re.findall(r'Error while parsing function "(\w+)" at (.+):(\d+):', text)
    if compiling:
        function, path, number = compiling[-1]
        line += f" (in {function}, {Path(path).name}:{number})"
    return line


def exit_code(err: BaseException) -> int:
    """128 + signal for an interruption, 3 for a numerical fault, 4 for a failed write (a full
    disk, an I/O error: the run resumes once it is fixed), 2 for bad input (and a folder that
    another run writes into)."""
    if isinstance(err, (RunInterrupted, Stopped)):
        return 128 + err.signum
    if isinstance(err, NumericalFault):
        return 3
    if isinstance(err, RunWriteError):
        return 4
    return 2


def line(err: BaseException) -> str:
    """The line a known failure ends the command with."""
    return f"warp_dvm: {'' if isinstance(err, RunInterrupted) else 'error: '}{one_line(err)}"


def end_job(err: BaseException, multirun: bool, lock=None):
    """A known failure of a Hydra job (``lock``: the run folder's, if held). A requeue signal is
    handed to the cluster job's handler, which requeues the job; in a sweep the job logs its line
    and returns it, and the sweep goes on; a single run prints the line and exits with its status."""
    message = one_line(err)
    if isinstance(err, RunInterrupted) and err.requeue:
        log.warning(message)
        if lock is not None:
            lock.release()
        err.hand_over()  # submitit requeues the job and exits
    if multirun and not isinstance(err, RunInterrupted):
        if isinstance(err, LockHeld):  # the log file is the other run's
            print(f"warp_dvm: error: {message}", file=sys.stderr)
        else:
            log.error(message)
        return {"error": message}
    logging.shutdown()
    print(line(err), file=sys.stderr)
    sys.exit(exit_code(err))


def end_command(err: BaseException) -> int | None:
    """Print the line of ``err``, which reached the command (outside a job, or before one began),
    and return its exit status; None for what is no known failure (SystemExit, a bug: the caller
    raises it again)."""
    if isinstance(err, (Stopped, KeyboardInterrupt)):
        signum = err.signum if isinstance(err, Stopped) else signal.SIGINT
        print(f"warp_dvm: interrupted by {signal.Signals(signum).name} outside the stepping loop: a store "
              f"whose status is complete needs only python -m warp_dvm.analyze RUN_DIR; any other resumes "
              f"with run.resume=true", file=sys.stderr)
        return 128 + signum
    if not isinstance(err, Exception):
        return None
    if type(err).__module__.startswith(("hydra", "omegaconf")):
        print(f"warp_dvm: error: {one_line(err)}", file=sys.stderr)
        return 2
    folder = _output_folder_error(err)
    if folder is not None:
        print(f"warp_dvm: error: {folder}", file=sys.stderr)
        return 2
    if isinstance(err, KNOWN_ERRORS):
        print(line(err), file=sys.stderr)
        return exit_code(err)
    return None


def _output_folder_error(err: Exception) -> str | None:
    """The one line of an OSError that Hydra met making the output folder or its log file,
    before the job began; None for any other error. Hydra makes them before it calls the job, so
    such an error passed through no frame of the package's own code (only the command's)."""
    cause = err if isinstance(err, OSError) else err.__cause__ or err.__context__
    if not isinstance(cause, OSError) or not cause.filename or _raised_in_the_package(err):
        return None
    path = Path(str(cause.filename))
    folder = path.parent if path.suffix == ".log" else path
    key = "hydra.sweep.dir" if {"-m", "--multirun"} & set(sys.argv[1:]) else "hydra.run.dir"
    return f"{key}: the output folder {folder} cannot be made or written ({cause.strerror or cause})"


def _raised_in_the_package(err: BaseException) -> bool:
    """Whether ``err`` passed through a frame of the package besides the command's own."""
    tb = err.__traceback__
    while tb is not None:
        module = tb.tb_frame.f_globals.get("__name__", "")
        if module.startswith("warp_dvm.") and module not in ("warp_dvm.__main__", __name__):
            return True
        tb = tb.tb_next
    return False


class Signals:
    """The one handler of the signals that stop a run (the module's docstring)."""

    def __init__(self):
        self.received: list[int] = []
        self.listening = 0

    def handle(self, signum, _frame) -> None:
        if self.listening:
            self.received.append(signum)
        else:
            raise Stopped(signum)

    @contextmanager
    def installed(self, signals=(signal.SIGINT, signal.SIGTERM)):
        """The handler on ``signals`` (the main thread only: elsewhere Python allows none), the
        previous handlers back afterwards."""
        previous = {}
        for sig in signals:
            try:
                previous[sig] = signal.signal(sig, self.handle)
            except ValueError:  # not the main thread: leave signals alone
                pass
        try:
            yield self
        finally:
            for sig, old in previous.items():
                signal.signal(sig, old)

    @contextmanager
    def deferred(self):
        """While a stepping loop runs: the signals it has received so far (SIGINT, SIGTERM and, in
        a submitit job, its requeue signal, whose own handler would exit wherever the signal lands,
        a frame or a checkpoint half written), which it reads between blocks."""
        requeue = requeue_signal()
        self.received = []
        self.listening += 1
        try:
            with self.installed((signal.SIGINT, signal.SIGTERM) + ((requeue,) if requeue else ())):
                yield self.received
        finally:
            self.listening -= 1


#: The process's signal handler.
SIGNALS = Signals()
