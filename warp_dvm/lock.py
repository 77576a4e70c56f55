"""One writer per run folder: ``run.zarr.lock`` beside the store.

The lock file holds its holder (host, pid, the process's start time, when the run started)
and a heartbeat that a thread of the holder rewrites every :data:`HEARTBEAT_SECONDS`, so that
a lock outlives no writer for long:

- a lock whose process is gone (same host: no such pid, or a pid now used by a later process)
  or whose heartbeat is older than ``run.lock_stale_minutes`` (a writer on another host of a
  shared filesystem, which cannot be asked) is stale, and is taken over with a log line: a run
  killed by SIGKILL, the OOM killer or a lost node resumes as it would without the lock;
- any other lock refuses the run at once, with one line naming the folder and the holder.

The file is made whole beside its place and linked into it (``link`` fails where the name
exists, also on NFS), so two runs started together cannot both hold it, and a reader never
sees half a holder (on a filesystem without hard links it is created exclusively and filled
in place; a lock that cannot be read yet is then held for a minute). A takeover goes through
a second file made the same way, so that of two runs that find one stale lock, one takes it.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import threading
import time
import uuid
from datetime import datetime, timezone
from pathlib import Path

from .store_files import StoreError, StoreWriteError, write_file

log = logging.getLogger("warp_dvm")

LOCK_NAME = "run.zarr.lock"
#: Seconds between two heartbeats of the holder.
HEARTBEAT_SECONDS = 30.0
#: Seconds after which a takeover that did not finish (its process killed) no longer blocks one.
TAKEOVER_SECONDS = 60.0


class LockHeld(StoreError):
    """Another live run writes into this folder."""


def _process_start(pid: int) -> str | None:
    """The start time of process ``pid`` in clock ticks since boot (Linux), None elsewhere: with
    the pid it names one process, so a pid reused by a later process is not taken for the holder."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[1].split()[19]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def _age(path: Path) -> float:
    try:
        return time.time() - path.stat().st_mtime
    except OSError:
        return 0.0


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def read_holder(path: Path) -> dict | None:
    """The holder recorded in lock file ``path``, None if there is none; {} if unreadable."""
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError):
        return {}


def stale_reason(holder: dict, stale_seconds: float, now: float | None = None, job: str | None = None) -> str | None:
    """Why the lock of ``holder`` is stale ("its process is gone", ...), or None if it is held.
    A lock of this process's own cluster job (``job``) is an earlier run of it, requeued since:
    a scheduler runs one job once at a time, wherever its earlier run died."""
    now = time.time() if now is None else now
    if job is not None and holder.get("job") == job:
        return f"it was taken by an earlier run of this job ({job}), requeued since"
    if holder.get("host") == socket.gethostname() and "pid" in holder:  # this host can tell for sure
        pid = int(holder["pid"])
        if not _alive(pid):
            return f"process {pid} is gone"
        started = _process_start(pid)
        if holder.get("process_start") and started and started != holder["process_start"]:
            return f"pid {pid} is now another process"
        return None
    beat = holder.get("heartbeat")
    if not isinstance(beat, (int, float)):
        return "it names no holder"
    if now - beat > stale_seconds:
        return f"its heartbeat is {now - beat:.0f} s old"
    return None


def describe(holder: dict) -> str:
    beat = holder.get("heartbeat")
    age = f", heartbeat {max(time.time() - beat, 0):.0f} s ago" if isinstance(beat, (int, float)) else ""
    job = f", job {holder['job']}" if holder.get("job") else ""
    return f"pid {holder.get('pid', '?')} on {holder.get('host', '?')}, started {holder.get('started', '?')}{job}{age}"


class RunLock:
    """The lock of one run folder, held from :meth:`acquire` to :meth:`release`."""

    def __init__(self, run_dir: Path, record: dict):
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / LOCK_NAME
        self.record = record
        self.lost: str | None = None  # why the lock is no longer ours (taken over as stale)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._beat_failed = False

    # ------------------------------------------------------------------ taking it
    @classmethod
    def acquire(cls, run_dir: str | Path, stale_minutes: float = 5.0, job: str | None = None) -> "RunLock":
        """Take the lock of ``run_dir`` (made if missing), or raise :class:`LockHeld`."""
        run_dir = Path(run_dir)
        try:
            run_dir.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise StoreWriteError(str(run_dir), "the run folder (it cannot be made)", err) from err
        pid = os.getpid()
        record = {"host": socket.gethostname(), "pid": pid, "process_start": _process_start(pid),
                  "started": _now(), "heartbeat": time.time(), "token": uuid.uuid4().hex, "job": job}
        lock = cls(run_dir, record)
        stale_seconds = 60.0 * stale_minutes
        for _ in range(3):  # a lock released or taken over in between: look again
            if lock._create():
                lock._start_heartbeat()
                return lock
            holder = read_holder(lock.path)
            if holder is None:
                continue
            if holder == {} and _age(lock.path) < TAKEOVER_SECONDS:  # being filled in (no hard links)
                raise LockHeld(f"{run_dir}: another run is taking the lock {LOCK_NAME} now; try again")
            reason = stale_reason(holder, stale_seconds, job=job)
            if reason is None:
                raise LockHeld(f"{run_dir}: another run is writing here ({describe(holder)}); "
                               f"wait for it, or give this run another hydra.run.dir")
            if lock._take_over(holder, reason):
                lock._start_heartbeat()
                return lock
        raise LockHeld(f"{run_dir}: the lock {LOCK_NAME} keeps changing hands; try again")

    def _create(self) -> bool:
        try:
            write_file(self.path, json.dumps(self.record).encode(), exclusive=True)
        except FileExistsError:
            return False
        except OSError as err:
            raise StoreWriteError(str(self.run_dir), f"its lock {LOCK_NAME}", err) from err
        return True

    def _take_over(self, holder: dict, reason: str) -> bool:
        """Replace the stale lock of ``holder``; False if another run got there first."""
        guard = self.path.with_name(LOCK_NAME + ".takeover")
        try:
            write_file(guard, self.record["token"].encode(), exclusive=True)
        except FileExistsError:
            try:
                if time.time() - guard.stat().st_mtime > TAKEOVER_SECONDS:  # its taker was killed
                    guard.unlink(missing_ok=True)
            except OSError:
                pass
            time.sleep(0.2)
            return False
        try:
            if read_holder(self.path) != holder:  # released, or taken by another run, meanwhile
                return False
            self.path.unlink(missing_ok=True)
            if not self._create():
                return False
            log.warning("%s: taking over the lock of %s: %s", self.run_dir, describe(holder), reason)
            return True
        finally:
            guard.unlink(missing_ok=True)

    # ------------------------------------------------------------------ holding it
    def _start_heartbeat(self) -> None:
        self._thread = threading.Thread(target=self._beat_loop, name="warp_dvm-lock", daemon=True)
        self._thread.start()

    def _beat_loop(self) -> None:
        while not self._stop.wait(HEARTBEAT_SECONDS):
            self.heartbeat()

    def heartbeat(self) -> None:
        """Rewrite the heartbeat, unless the lock was taken over meanwhile (then :attr:`lost`)."""
        holder = read_holder(self.path)
        self.record["heartbeat"] = time.time()
        try:
            if holder is None:  # removed from outside: ours again only if no other run took it
                if not self._create():
                    holder = read_holder(self.path) or {}
            if holder and holder.get("token") != self.record["token"]:
                self.lost = f"the lock was taken over by {describe(holder)}"
                self._stop.set()
                return
            write_file(self.path, json.dumps(self.record).encode())
            self._beat_failed = False
        except (OSError, StoreWriteError) as err:  # a full disk: the run itself stops at its next write
            err = getattr(err, "os_error", err)
            if not self._beat_failed:
                log.warning("%s: cannot write the lock's heartbeat (%s)", self.path, err.strerror or err)
            self._beat_failed = True

    def check(self) -> None:
        """Raise :class:`LockHeld` if the lock is no longer ours: this run must stop writing."""
        if self.lost:
            raise LockHeld(f"{self.run_dir}: {self.lost}; this run stops without writing more")

    def release(self) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5)
        holder = read_holder(self.path)
        if holder is not None and holder.get("token") == self.record["token"]:
            try:
                self.path.unlink()
            except OSError:
                pass

    def __enter__(self) -> "RunLock":
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def live_holder(run_dir: str | Path, stale_minutes: float = 5.0) -> dict | None:
    """The holder of the lock of ``run_dir`` if it is held (not stale), else None."""
    holder = read_holder(Path(run_dir) / LOCK_NAME)
    if not holder:
        return None
    return holder if stale_reason(holder, 60.0 * stale_minutes) is None else None
