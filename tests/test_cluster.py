"""Runs on shared clusters: requeue under submitit, one writer per store, failed writes,
readers of a store being written, moves between devices and versions, and what a run needs
before it allocates anything (docs/reliability.md)."""

import errno
import json
import os
import sys

import numpy as np
import pytest
import warp as wp

from warp_dvm import Config, Replica, Simulation
from warp_dvm import store as store_module
from warp_dvm.lock import LOCK_NAME
from warp_dvm.memory import device_parts, simulation_memory_bytes, store_bytes
from warp_dvm.runner import RunWriteError, run_experiment
from warp_dvm.store import FRAME_ARRAYS, RunStore

ENV = {**os.environ, "PYTHONWARNINGS": "ignore"}


# ---------------------------------------------------------------------- memory before allocation
def warp_bytes(obj) -> int:
    """Bytes of every Warp array that ``obj`` holds (in its attributes, their lists, dicts and
    Warp structs), each allocation once; views of another array's memory are not counted."""
    seen, total = set(), 0

    def visit(x):
        nonlocal total
        if isinstance(x, wp.array):
            if x.deleter is not None and x.ptr not in seen:
                seen.add(x.ptr)
                total += x.capacity
        elif isinstance(x, (list, tuple)):
            for v in x:
                visit(v)
        elif isinstance(x, dict):
            for v in x.values():
                visit(v)
        elif any(c.__name__ == "StructInstance" for c in type(x).__mro__):  # a Warp struct
            for v in vars(x).values():
                visit(v)

    for v in vars(obj).values():
        visit(v)
    return total


MEMORY_CASES = [
    ({}, 1),
    ({"interaction.enabled": False, "output.tracks": 0}, 1),
    ({"performance.sort_every": 0, "performance.graph_steps": 0}, 1),
    ({"performance.budget_cap": 4.0, "performance.budget_split": 2.0, "output.bins": 900}, 1),
    ({"performance.frames_on_device": 5, "output.tracks": 3}, 3),
]


@pytest.mark.parametrize("overrides,replicas", MEMORY_CASES)
def test_memory_estimate_equals_what_a_simulation_allocates(overrides, replicas):
    """The estimate made from the config alone counts every Warp array a Simulation holds once
    it has stepped (the last good state is made at the first advance), byte for byte, and the
    part that ``Simulation.memory_bytes()`` reports (swimmers, sort, hash grid) is equal to it."""
    cfg = Config.from_dict({"swarm": {"n": 200}, "domain": {"lx": 10.0, "ly": 10.0, "lz": 300.0},
                            "strategy": {"h": 100.0}, "run": {"device": "cpu"},
                            "output": {"every": 10}}).replace(**overrides)
    reps = [Replica(10.0, 0.8 + 0.1 * k, k) for k in range(replicas)] if replicas > 1 else None
    sim = Simulation(cfg, reps, keep_last_good=True)
    sim.advance(20)
    fast = sim._some_fast
    parts = device_parts(cfg, replicas, keep_last_good=True, some_fast=fast)
    assert simulation_memory_bytes(cfg, replicas, some_fast=fast) == sim.memory_bytes()
    assert sum(p.device for p in parts if p.name != "hash grid") == warp_bytes(sim)


def test_memory_estimate_of_the_issue_case():
    """output.bins = 10^8 held 64 frames of 10^8 int32 bins on the device (the allocation of
    25 600 000 000 bytes that failed) before the frames reached the host."""
    parts = {p.name: p for p in device_parts(Config().replace(**{"output.bins": 100_000_000}))}
    assert parts["output frames"].device >= 25_600_000_000
    assert store_bytes(Config().replace(**{"output.bins": 100_000_000})) > 1e12  # 3001 frames of 400 MB


# ---------------------------------------------------------------------- a full disk
#: 3000 steps of 60 swimmers (a few seconds), 31 frames, a checkpoint every 500 steps.
SMALL = {"swarm": {"n": 60}, "domain": {"lx": 8.0, "ly": 8.0}, "run": {"steps": 3000, "device": "cpu"},
         "output": {"every": 100, "checkpoint_every": 500, "checkpoint_minutes": 0, "figures": False}}


def small_config(**dotted):
    return Config.from_dict(SMALL).replace(**dotted) if dotted else Config.from_dict(SMALL)


@pytest.fixture(scope="module")
def small_reference(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("small") / "ref"
    result = run_experiment(small_config(), run_dir, progress=False)
    store = RunStore.open(run_dir)
    return {name: store.read(name) for name in FRAME_ARRAYS}, result.summary


class DiskFull:
    """The write layer fails with ENOSPC, half-way through the ``after``-th write (0-based)
    of a file whose path contains ``where`` (and whose data contains ``holding``, if given)."""

    def __init__(self, monkeypatch, where: str, after: int = 0, holding: bytes | None = None):
        self.where, self.after, self.holding, self.seen, self.fired = where, after, holding, 0, False
        original = store_module._write_all

        def write_all(f, data):
            name = f.name
            if not self.fired and self.where in name and (self.holding is None or self.holding in bytes(data)):
                if self.seen == self.after:
                    self.fired = True
                    f.write(bytes(data)[: len(data) // 2])
                    raise OSError(errno.ENOSPC, "No space left on device")
                self.seen += 1
            original(f, data)

        monkeypatch.setattr(store_module, "_write_all", write_all)
        self.undo = lambda: monkeypatch.setattr(store_module, "_write_all", original)


def assert_readable_with_checkpoint(run_dir, checkpoint_step):
    import xarray as xr

    store = RunStore.open(run_dir)
    assert store.verify() == []
    ds = xr.open_zarr(run_dir / "run.zarr")
    written = store.frames_written
    assert ds.sizes["time"] == written and not np.isnan(ds["C_h"].values).any()
    assert xr.open_zarr(run_dir / "run.zarr", group="tracks").sizes["time"] == written
    state, frames = store.read_checkpoint()
    assert state["step"] == checkpoint_step and frames == checkpoint_step // 100 + 1


@pytest.mark.parametrize("where,after,holding,array,step,checkpoint", [
    ("tracks/w/c/", 2, None, "tracks/w", 1000, 500),  # mid-frame: the frames' other arrays written
    ("checkpoint/b/orientation/c/", 0, None, "checkpoint/b/orientation", 1000, 500),  # mid-checkpoint
    ("run.zarr/.zarr.json", 0, b'"checkpoint": "b"', "zarr.json", 1000, 500),  # the pointer to a whole slot
])
def test_a_full_disk_stops_in_one_line_and_resume_finishes_bit_for_bit(
        tmp_path, monkeypatch, small_reference, where, after, holding, array, step, checkpoint):
    run_dir = tmp_path / "run"
    fault = DiskFull(monkeypatch, where, after, holding)
    with pytest.raises(RunWriteError) as err:
        run_experiment(small_config(), run_dir, progress=False)
    message = str(err.value)
    assert fault.fired and "\n" not in message
    assert message.startswith(f"{array}: cannot write") and f"at step {step};" in message
    assert f"last checkpoint (step {checkpoint}) is intact" in message and "No space left" in message
    assert_readable_with_checkpoint(run_dir, checkpoint)
    assert not (run_dir / LOCK_NAME).exists()
    fault.undo()
    result = run_experiment(small_config(**{"run.resume": True}), run_dir, progress=False)
    reference, summary = small_reference
    store = RunStore.open(run_dir)
    for name in FRAME_ARRAYS:
        np.testing.assert_array_equal(store.read(name), reference[name], err_msg=name)
    assert result.summary["alpha"] == summary["alpha"] and store.status == "complete"


def test_a_full_disk_at_the_final_analysis(tmp_path, monkeypatch, small_reference):
    """The run is complete; the analysis could not be written: run.resume redoes it alone."""
    run_dir = tmp_path / "run"
    fault = DiskFull(monkeypatch, "summary.json")
    with pytest.raises(RunWriteError) as err:
        run_experiment(small_config(), run_dir, progress=False)
    assert fault.fired and str(err.value).startswith("summary.json: cannot write the analysis")
    assert not (run_dir / "summary.json").exists()
    store = RunStore.open(run_dir)
    assert store.status == "complete" and store.verify() == []
    fault.undo()
    result = run_experiment(small_config(**{"run.resume": True}), run_dir, progress=False)
    assert json.loads((run_dir / "summary.json").read_text())["alpha"] == small_reference[1]["alpha"]
    assert result.summary["alpha"] == small_reference[1]["alpha"]
    for name in FRAME_ARRAYS:
        np.testing.assert_array_equal(RunStore.open(run_dir).read(name), small_reference[0][name], err_msg=name)


def test_a_failed_write_through_the_cli_is_one_line_with_exit_code_4(tmp_path, monkeypatch):
    """The app's path: the line on stderr, exit code 4, no traceback (EIO this time)."""
    from warp_dvm.__main__ import main

    original = store_module._write_all

    def failing(f, data):
        if "C_h/c/" in f.name:
            raise OSError(errno.EIO, "Input/output error")
        original(f, data)

    monkeypatch.setattr(store_module, "_write_all", failing)
    monkeypatch.setattr(sys, "stderr", stderr := __import__("io").StringIO())
    with pytest.raises(SystemExit) as exit_:
        main(["swarm.n=40", "domain.lx=8", "domain.ly=8", "run.steps=300", "output.every=100", "run.device=cpu",
              "output.figures=false", f"hydra.run.dir={tmp_path / 'run'}"])
    lines = [line for line in stderr.getvalue().splitlines() if line.startswith("warp_dvm")]
    assert exit_.value.code == 4 and len(lines) == 1, stderr.getvalue()
    assert lines[0].startswith("warp_dvm: error: C_h: cannot write frames 0-0") and "Input/output error" in lines[0]
