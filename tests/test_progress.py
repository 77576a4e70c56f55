"""The run's progress where it is read: a bar on a terminal, log lines everywhere else (a pipe,
a file, a pseudo-terminal of 0 columns, where tqdm drew an empty line and nothing more), and a
bar that ends on the elapsed time, not on "<00:00" or "<-00:00"."""

import fcntl
import io
import os
import pty
import struct
import sys
import termios

import pytest

from warp_dvm import Config, runner


def tiny():
    return Config.from_dict({"swarm": {"n": 20}, "domain": {"lx": 8.0, "ly": 8.0, "lz": 200.0},
                             "strategy": {"h": 100.0}, "run": {"steps": 600, "device": "cpu"},
                             "performance": {"graph_steps": 50},
                             "output": {"every": 50, "bins": 20, "tracks": 0, "figures": False}})


def terminal(columns):
    """A pseudo-terminal of ``columns`` columns (0: one whose size was never set): its writing end
    as a text stream, and a function that reads what reached it."""
    master, slave = pty.openpty()
    if columns:
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, columns, 0, 0))
    stream = os.fdopen(slave, "w")
    os.set_blocking(master, False)

    def read():
        stream.flush()
        try:
            return os.read(master, 1 << 20).decode()
        except BlockingIOError:
            return ""

    return stream, read


@pytest.mark.parametrize("where", ["pty of 0 columns", "pipe"])
def test_without_room_for_a_bar_progress_goes_to_the_log(tmp_path, monkeypatch, caplog, where):
    """COLUMNS=0 on a pseudo-terminal of 0 columns, or a stream that is not a terminal: no bar
    (not even the empty line), and log lines with the simulated day, the share done and the
    time left."""
    monkeypatch.setenv("COLUMNS", "0")
    if where == "pipe":
        stream, read = io.StringIO(), None
    else:
        stream, read = terminal(0)
    monkeypatch.setattr(sys, "stderr", stream)
    monkeypatch.setattr(runner, "LOG_SECONDS", 0.0)
    with caplog.at_level("INFO", logger="warp_dvm"):
        runner.run_experiment(tiny(), tmp_path, progress=True)
    written = stream.getvalue() if read is None else read()
    assert written == ""
    lines = [r.getMessage() for r in caplog.records if r.getMessage().endswith(" left")]
    assert lines and all(" % (step " in line and line.startswith("day ") for line in lines), lines
    assert lines[0].startswith("day 0.000") and "of 600)" in lines[0]


def test_the_bar_on_a_terminal_ends_on_its_elapsed_time(tmp_path, monkeypatch):
    """On a terminal of 100 columns the bar is drawn, ends at 100 % and shows the elapsed time and
    the run's rate, with no time left (no "<00:00", no "<-00:00")."""
    monkeypatch.delenv("COLUMNS", raising=False)
    stream, read = terminal(100)
    monkeypatch.setattr(sys, "stderr", stream)
    runner.run_experiment(tiny(), tmp_path, progress=True)
    last = read().replace("\r\n", "\r").split("\r")[-2]
    assert last.startswith("100%|") and "days [00:0" in last and last.endswith(" particle-steps/s]"), last
    assert "<" not in last
    assert runner.terminal_columns(io.StringIO()) == 0
