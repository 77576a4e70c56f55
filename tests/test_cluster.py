"""Runs on shared clusters: requeue under submitit, one writer per store, failed writes,
readers of a store being written, moves between devices and versions, and what a run needs
before it allocates anything (docs/reliability.md)."""

import errno
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import warp as wp

from warp_dvm import Config, Replica, Simulation
from warp_dvm import store_files as store_module
from warp_dvm.lock import LOCK_NAME, LockHeld, RunLock, read_holder
from warp_dvm.memory import device_parts, simulation_memory_bytes, store_bytes
from warp_dvm.runner import RunWriteError, run_experiment
from warp_dvm.store import FRAME_ARRAYS, RunStore, StoreError

ENV = {**os.environ, "PYTHONWARNINGS": "ignore"}


# ---------------------------------------------------------------------- memory before allocation
def warp_bytes(obj) -> int:
    """Bytes of every Warp array that ``obj`` holds (in its attributes, their lists, dicts and
    Warp structs), each allocation once; views of another array's memory are not counted."""
    seen, visited, total = set(), set(), 0

    def visit(x):
        nonlocal total
        if id(x) in visited:
            return
        visited.add(id(x))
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
        elif type(x).__module__.startswith("warp_dvm") and hasattr(x, "__dict__"):  # one of the engine's parts
            for v in vars(x).values():
                visit(v)

    visit(obj)
    return total


MEMORY_CASES = [
    ({}, 1),
    ({"interaction.enabled": False, "output.tracks": 0}, 1),
    ({"performance.sort_every": 0, "performance.graph_steps": 0}, 1),
    ({"performance.budget_cap": 4.0, "performance.budget_split": 2.0, "output.bins": 900}, 1),
    ({"performance.frames_on_device": 5, "output.tracks": 3}, 3),
    ({"analysis.profile": "organism_mean"}, 2),  # each swimmer's depth sums, and their last good copy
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
    fast = sim.neighbours.some_fast if sim.neighbours is not None else False
    parts = device_parts(cfg, replicas, keep_last_good=True, some_fast=fast)
    assert simulation_memory_bytes(cfg, replicas, some_fast=fast) == sim.memory_bytes()
    assert sum(p.device for p in parts if p.name != "hash grid") == warp_bytes(sim)


def test_memory_estimate_counts_a_gridded_flow(tmp_path):
    """A gridded flow's field is a Warp array of the step's flow parameters: the estimate counts
    it, byte for byte (a field of 2 x 31 x 3 x 4 nodes, 8.9 kB, so that leaving it out fails)."""
    import xarray as xr

    z, y, x = np.linspace(0.0, 300.0, 31), np.arange(3) * 10 / 3, np.arange(4) * 2.5
    shape = (2, 31, 3, 4)
    ds = xr.Dataset({name: (("time", "z", "y", "x"), np.full(shape, 0.1), {"units": "sigma/tau_G"})
                     for name in ("u", "v", "w")},
                    coords={"time": ("time", [0.0, 50.0], {"units": "tau_G"}),
                            "z": ("z", z, {"units": "sigma", "positive": "down"}),
                            "y": ("y", y, {"units": "sigma"}), "x": ("x", x, {"units": "sigma"})})
    ds.to_zarr(tmp_path / "field.zarr", zarr_format=3, consolidated=False)
    cfg = Config.from_dict({"swarm": {"n": 200}, "domain": {"lx": 10.0, "ly": 10.0, "lz": 300.0},
                            "strategy": {"h": 100.0}, "run": {"device": "cpu"}, "output": {"every": 10},
                            "flow": {"kind": "gridded", "params": {"path": str(tmp_path / "field.zarr")}}})
    sim = Simulation(cfg, keep_last_good=True)
    sim.advance(20)
    parts = device_parts(cfg, keep_last_good=True, some_fast=sim.neighbours.some_fast)
    assert {p.name: p.device for p in parts}["flow field"] == 12 * np.prod(shape)
    assert sum(p.device for p in parts if p.name != "hash grid") == warp_bytes(sim)


@pytest.mark.parametrize("overrides,key", [
    ({"output.bins": 2_000_000_000}, "output.bins"),  # beyond Warp's 32-bit byte strides
    ({"swarm.n": 200_000_000, "output.tracks": 200_000_000, "interaction.enabled": False}, "output.tracks"),
    ({"output.every": 1, "run.steps": 1_000_000_000}, "output.every"),  # 10^9 frames: some 2 TB on disk
    ({"output.every": 10, "run.steps": 1_000_000, "output.bins": 4_000_000}, "output.bins"),  # 1.6 TB of 16 MB frames
    ({"output.bins": 100_000_000}, "output.bins"),  # the memory: about 150 GB
])
def test_runs_that_cannot_fit_are_refused_naming_their_key(tmp_path, overrides, key):
    """What the Hydra app checks before it makes a store (the CLI's line is the ConfigError's)."""
    from warp_dvm.config import ConfigError
    from warp_dvm.memory import check_resources

    cfg = Config.from_dict({"run": {"device": "cpu"}}).replace(**overrides)
    with pytest.raises(ConfigError) as refused:
        check_resources(cfg, "cpu", tmp_path / "run")
    assert refused.value.key == key and "\n" not in str(refused.value)
    assert not (tmp_path / "run").exists()


def test_a_swarm_too_large_for_the_memory_is_refused_with_the_largest_n_that_fits(monkeypatch):
    """The refusal names the largest swarm.n whose estimate fits what is free: that N fits and one
    more does not (the estimate is the allocation, test above), so a user can rerun at once."""
    from warp_dvm import memory
    from warp_dvm.config import ConfigError

    cfg = Config.from_dict({"run": {"device": "cpu"}, "swarm": {"n": 1_000_000}})
    estimate = lambda n: sum(p.device + p.host for p in device_parts(cfg.replace(**{"swarm.n": n})))  # noqa: E731
    free = estimate(123_456) + 7
    monkeypatch.setattr(memory, "available_device_bytes", lambda device: free)
    with pytest.raises(ConfigError) as refused:
        memory.check_memory(cfg, "cpu")
    largest = int(str(refused.value).rsplit("swarm.n = ", 1)[1].split()[0])
    assert estimate(largest) <= free < estimate(largest + 1)
    assert largest >= 123_456


def test_memory_estimate_of_the_issue_case():
    """output.bins = 10^8 held 64 frames of 10^8 int32 bins on the device (the allocation of
    25 600 000 000 bytes that failed) before the frames reached the host."""
    issue_case = Config().replace(**{"output.bins": 100_000_000, "run.dt": 0.002})  # the dt of the issue's run
    parts = {p.name: p for p in device_parts(issue_case)}
    assert parts["output frames"].device >= 25_600_000_000
    assert store_bytes(issue_case) > 1e12  # 3001 frames of 400 MB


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


# ---------------------------------------------------------------------- requeue under submitit
#: Each job: 20000 steps of 60 swimmers (a few seconds of stepping), 41 frames, checkpoints
#: every 5 frames (a block of steps ends at each: a signal is seen within one). Pe = 20 and
#: W = 1.2: the plain job and the batched part's one replica are the same run.
REQUEUE_RUN = ["+experiment=deep_dvm", "swarm.n=60", "domain.lx=8", "domain.ly=8", "run.steps=20000",
               "output.every=500", "output.checkpoint_every=2500", "run.device=cpu", "output.figures=false",
               "light.tau_day=50", "motility.pe=20", "motility.w=1.2"]


def test_time_limit_signals_requeue_plain_runs_and_batched_parts_which_finish_bit_for_bit(tmp_path):
    """Two jobs through Hydra's submitit_local launcher, a plain run and part 1 of 2 of a batched
    sweep (Pe = 10, 20 at W = 1.2: the part holds Pe = 20), each sent the scheduler's time-limit
    signal twice while it steps, at a quarter and at half of its frames. Each time the job
    checkpoints, submitit requeues it (the launcher's timeout of 2 minutes makes every signal a
    time-out, counted against max_num_timeout), and the requeued job resumes from its own store.
    Both equal an uninterrupted run bit for bit.

    submitit's local timer counts from each start of a job, in whole minutes through Hydra: one
    that fires twice in one run while every start still steps would tie the test to the speed of
    the machine, so the test sends the signal itself, at set points of progress, and the timer
    is a safety net."""
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    sweep_dir = tmp_path / "sweep"
    proc = subprocess.Popen([sys.executable, "-m", "warp_dvm", "-m", *REQUEUE_RUN, "hydra/launcher=submitit_local",
                             "hydra.launcher.timeout_min=2", "+sweep.mode=jobs,batched", "+sweep.pe=[10,20]",
                             "+sweep.w=[1.2]", "+sweep.parts=2", "+sweep.part=1", f"hydra.sweep.dir={sweep_dir}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    frames = 41
    signalled: dict[str, list[int]] = {"0": [], "1": []}
    t0 = time.time()
    while proc.poll() is None:
        assert time.time() - t0 < 900, "the sweep did not end"
        for job, pids in signalled.items():
            if len(pids) == 2:
                continue
            holder = read_holder(sweep_dir / job / LOCK_NAME)
            try:
                store = RunStore.open(sweep_dir / job / "run.zarr")
            except StoreError:
                continue
            if holder and holder.get("pid") not in pids and store.status == "running" \
                    and store.frames_written >= (len(pids) + 1) * frames // 4:
                os.kill(holder["pid"], signal.SIGUSR2)
                pids.append(holder["pid"])
        time.sleep(0.05)
    out, err = proc.communicate()
    assert proc.returncode == 0, err[-3000:]
    reference_dir = tmp_path / "reference"
    stores = {job: RunStore.open(sweep_dir / job / "run.zarr") for job in signalled}
    plain = next(s for s in stores.values() if not s.batched)
    batched = next(s for s in stores.values() if s.batched)
    assert list(batched.read("pe")) == [20.0] and batched.attrs["sweep"]["part"] == 1
    run_experiment(Config.from_stored(plain.attrs["config"]), reference_dir, progress=False)
    reference = RunStore.open(reference_dir)
    for job, store in stores.items():
        assert store.status == "complete" and len(signalled[job]) == 2
        log = (sweep_dir / job / "app.log").read_text()
        assert log.count("interrupted by SIGUSR2: checkpoint written, the job is requeued") == 2, log
        assert log.count("before it was requeued: resuming it") == 2
        assert len({w["pid"] for w in store.writers}) == 3  # three processes wrote the store
        for name in FRAME_ARRAYS:
            got = store.read(name)
            np.testing.assert_array_equal(got[0] if store.batched and name not in ("time", "step")
                                          else got, reference.read(name), err_msg=f"job {job}: {name}")
    submitit_log = [line for p in (sweep_dir / ".submitit").rglob("*_log.out") for line in p.read_text().splitlines()
                    if line.startswith("submitit ")]  # its own lines (Hydra's handlers log them again)
    assert sum("Caught signal SIGUSR2" in line and "this job is timed-out" in line for line in submitit_log) == 4
    assert sum("Requeued job" in line for line in submitit_log) == 4


# ---------------------------------------------------------------------- one writer per store
def fake_holder(run_dir, **fields):
    record = {"host": "node-elsewhere", "pid": 4242, "started": "2026-01-01T00:00:00+00:00",
              "heartbeat": time.time(), "token": "theirs", "job": None, **fields}
    Path(run_dir).mkdir(parents=True, exist_ok=True)
    (Path(run_dir) / LOCK_NAME).write_text(json.dumps(record))
    return record


def test_a_lock_of_another_host_is_held_until_its_heartbeat_is_old(tmp_path, caplog):
    run_dir = tmp_path / "run"
    fake_holder(run_dir)
    with pytest.raises(LockHeld) as held:
        RunLock.acquire(run_dir, stale_minutes=5)
    message = str(held.value)
    assert "\n" not in message and str(run_dir) in message
    assert "pid 4242 on node-elsewhere, started 2026-01-01T00:00:00+00:00" in message
    fake_holder(run_dir, heartbeat=time.time() - 6 * 60)
    with caplog.at_level("WARNING", logger="warp_dvm"):
        lock = RunLock.acquire(run_dir, stale_minutes=5)
    assert "taking over the lock of pid 4242 on node-elsewhere" in caplog.text and "its heartbeat is 3" in caplog.text
    assert read_holder(run_dir / LOCK_NAME)["pid"] == os.getpid()
    lock.release()
    assert not (run_dir / LOCK_NAME).exists()


def test_a_lock_of_this_host_is_held_while_its_process_lives(tmp_path):
    run_dir = tmp_path / "run"
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        # an old heartbeat does not matter where the process can be asked
        fake_holder(run_dir, host=socket.gethostname(), pid=sleeper.pid, heartbeat=0.0)
        with pytest.raises(LockHeld):
            RunLock.acquire(run_dir)
        fake_holder(run_dir, host=socket.gethostname(), pid=sleeper.pid, process_start="1")  # the pid reused
        RunLock.acquire(run_dir).release()
    finally:
        sleeper.kill()
        sleeper.wait()
    fake_holder(run_dir, host=socket.gethostname(), pid=sleeper.pid)  # the process gone
    RunLock.acquire(run_dir).release()
    # a lock of this very cluster job is an earlier run of it, requeued since
    fake_holder(run_dir, job="slurm:77_1/0")
    RunLock.acquire(run_dir, job="slurm:77_1/0").release()


def test_a_run_whose_lock_is_taken_over_stops_without_writing(tmp_path):
    lock = RunLock.acquire(tmp_path / "run")
    fake_holder(tmp_path / "run")  # as a run that found this one stalled would
    lock.heartbeat()
    with pytest.raises(LockHeld, match="taken over by pid 4242 on node-elsewhere"):
        lock.check()
    lock.release()
    assert read_holder(tmp_path / "run" / LOCK_NAME)["token"] == "theirs"  # the other run's lock stays


# ---------------------------------------------------------------------- devices and versions
def stopped_small_run(run_dir, monkeypatch):
    """SMALL stopped at step 1000 by a failed write, its last checkpoint at step 500."""
    fault = DiskFull(monkeypatch, "tracks/w/c/", after=2)
    with pytest.raises(RunWriteError):
        run_experiment(small_config(), run_dir, progress=False)
    fault.undo()
    return RunStore.open(run_dir, mode="r+")


def test_a_store_records_each_process_and_says_when_devices_differ(tmp_path, monkeypatch, capsys):
    """A checkpoint written on a GPU resumes on the CPU: faked here by the device that the
    store records for its first process. The summary, the log and the analysis say so."""
    from warp_dvm.analyze import main as analyze

    run_dir = tmp_path / "run"
    store = stopped_small_run(run_dir, monkeypatch)
    writers = store.writers
    assert [(w["pid"], w["from_step"]) for w in writers] == [(os.getpid(), 0)]
    assert writers[0]["device_kind"].startswith("cpu (") and writers[0]["device"].startswith("cpu")
    writers[0].update(device="cuda:0 (NVIDIA H100 80GB HBM3)", device_kind="NVIDIA H100 80GB HBM3")
    store.set_attrs(writers=writers)
    result = run_experiment(small_config(**{"run.resume": True}), run_dir, progress=False)
    writers = RunStore.open(run_dir).writers
    assert [w["from_step"] for w in writers] == [0, 500] and writers[1]["device_kind"].startswith("cpu")
    assert result.summary["devices"] == ["NVIDIA H100 80GB HBM3", writers[1]["device_kind"]]
    note = result.summary["notes"][0]
    assert note.startswith("written on more than one kind of device (NVIDIA H100 80GB HBM3, cpu")
    assert analyze([str(run_dir), "--no-figures"]) == 0
    assert f"warp_dvm: note: {note}" in capsys.readouterr().err


def test_resuming_with_another_version_refuses_unless_allowed(tmp_path, monkeypatch):
    import warp

    from warp_dvm import __version__

    run_dir = tmp_path / "run"
    store = stopped_small_run(run_dir, monkeypatch)
    writers = store.writers
    writers[-1]["warp_version"] = "0.9.0"
    store.set_attrs(writers=writers)
    with pytest.raises(StoreError) as refused:
        run_experiment(small_config(**{"run.resume": True}), run_dir, progress=False)
    message = str(refused.value)
    assert message.startswith("run.allow_version_change:") and "\n" not in message
    assert f"warp_dvm {__version__} with warp-lang 0.9.0" in message and f"warp-lang {warp.__version__}" in message
    assert RunStore.open(run_dir).status == "failed"  # nothing touched
    result = run_experiment(small_config(**{"run.resume": True, "run.allow_version_change": True}), run_dir,
                            progress=False)
    assert result.summary["notes"] == [f"written by more than one version (warp_dvm {__version__} with warp-lang "
                                       f"0.9.0; warp_dvm {__version__} with warp-lang {warp.__version__})"]


# ---------------------------------------------------------------------- readers while a run writes
READER = r"""
import contextlib, io, json, sys, warnings
from pathlib import Path
import numpy as np
import xarray as xr
from warp_dvm.analyze import main

warnings.simplefilter("ignore")
run_dir, every = Path(sys.argv[1]), int(sys.argv[2])
sizes, analyses, errors, status = set(), 0, [], "running"
print("ready", flush=True)
while not (run_dir / "run.zarr" / "zarr.json").exists():
    pass
while status != "complete":
    try:
        ds = xr.open_zarr(run_dir / "run.zarr")
        tracks = xr.open_zarr(run_dir / "run.zarr", group="tracks")
        n, status = ds.sizes["time"], ds.attrs["status"]
        if ds.attrs["frames_written"] != n:
            errors.append(f"{n} frames shown, {ds.attrs['frames_written']} written")
        if not np.array_equal(ds["step"].values, np.arange(n) * every):
            errors.append(f"steps {ds['step'].values[-3:]} at {n} frames")
        if np.isnan(ds["C_h"].values).any() or (ds["n_active"].values < 0).any() or np.isnan(ds["z_star"].values).any():
            errors.append(f"an incomplete frame among {n}")
        if {tracks[k].sizes["time"] for k in ("position", "orientation", "w")} != {tracks.sizes["time"]}:
            errors.append("tracks of different lengths")
        if len(sizes) % 4 == 0 or status == "complete":
            out, err = io.StringIO(), io.StringIO()
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                code = main([str(run_dir), "--no-figures"])
            if code != 0 or json.loads(out.getvalue())["frames"] < n:
                errors.append(f"analyze: {code} {err.getvalue()[-500:]}")
            analyses += 1
        sizes.add(n)
    except Exception as exc:  # noqa: BLE001 - every failure of a reader is what the test looks for
        errors.append(f"{type(exc).__name__}: {exc}")
print(json.dumps({"sizes": sorted(sizes), "analyses": analyses, "errors": errors[:20]}))
"""


def test_readers_of_a_store_being_written_see_whole_frames(tmp_path):
    """A reader process polls a running job's store with xarray and with warp_dvm.analyze's
    main, as fast as it can, until the run is complete: every read succeeds, and every frame
    it shows is complete."""
    run_dir = tmp_path / "run"
    reader = subprocess.Popen([sys.executable, "-c", READER, str(run_dir), "400"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=ENV)
    assert reader.stdout.readline().strip() == "ready", reader.communicate()[1]
    writer = subprocess.run([sys.executable, "-m", "warp_dvm", *REQUEUE_RUN, "run.steps=40000", "output.every=400",
                             "output.checkpoint_every=4000", f"hydra.run.dir={run_dir}"], capture_output=True,
                            text=True, env=ENV, timeout=600)
    assert writer.returncode == 0, writer.stderr[-3000:]
    out, err = reader.communicate(timeout=600)
    assert reader.returncode == 0, err[-3000:]
    seen = json.loads(out.strip().splitlines()[-1])
    assert seen["errors"] == [] and seen["analyses"] >= 2
    assert len(seen["sizes"]) >= 3 and seen["sizes"][-1] == 101  # it saw the store grow, up to its end


def test_analyze_of_a_store_being_written_writes_nothing(tmp_path):
    """``python -m warp_dvm.analyze`` of a store whose folder's lock is held (here by this
    process, as by the run that writes it) analyses it and leaves summary.json, the figures and
    the store's attributes to their writer."""
    run_dir = tmp_path / "run"
    run_experiment(small_config(), run_dir, progress=False)
    (run_dir / "summary.json").unlink()
    store = RunStore.open(run_dir, mode="r+")
    store.set_attrs(status="running")
    before = (run_dir / "run.zarr" / "zarr.json").read_bytes()
    with RunLock.acquire(run_dir):
        res = subprocess.run([sys.executable, "-m", "warp_dvm.analyze", str(run_dir)], capture_output=True,
                             text=True, env=ENV, timeout=300)
    assert res.returncode == 0, res.stderr
    assert f"a run is writing {run_dir / 'run.zarr'} (pid {os.getpid()}" in res.stderr
    assert json.loads(res.stdout)["frames"] == 31
    assert not (run_dir / "summary.json").exists() and not list(run_dir.glob("*.png"))
    assert (run_dir / "run.zarr" / "zarr.json").read_bytes() == before


def test_the_slurm_launcher_asks_for_the_signal_and_requeues(tmp_path):
    """conf/hydra/launcher/slurm_gpu.yaml: the time-limit signal early enough to checkpoint,
    requeues after a time limit (submitit_slurm's default allows none) and after a preemption;
    the sbatch script that submitit makes of them (docs/reliability.md)."""
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    from hydra import compose, initialize_config_dir
    from submitit.slurm.slurm import _make_sbatch_string

    import warp_dvm.app as app

    with initialize_config_dir(config_dir=app.CONFIG_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=["hydra/launcher=slurm_gpu", "hydra.launcher.partition=gpu"],
                      return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher.max_num_timeout >= 10 and launcher.signal_delay_s >= 120
    script = _make_sbatch_string(command="python -m submitit.core._submit x", folder=tmp_path,
                                 partition=launcher.partition, signal_delay_s=launcher.signal_delay_s,
                                 additional_parameters=dict(launcher.additional_parameters))
    assert f"#SBATCH --signal=USR2@{launcher.signal_delay_s}" in script
    assert "#SBATCH --requeue" in script and "#SBATCH --partition=gpu" in script
