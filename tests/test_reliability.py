"""Checkpoints, resume, interruption, numerical faults, damaged stores and input fuzzing."""

import json
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import zarr
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from warp_dvm import Config, ConfigError, NumericalFault, Simulation
from warp_dvm.lock import LOCK_NAME, read_holder
from warp_dvm.resolve import resolve
from warp_dvm.runner import run_experiment
from warp_dvm.store import RunStore, StoreError

#: A CPU run of ~10 s (some 7 s of stepping): long enough to be interrupted a few seconds after
#: its first frames, checkpointed every 20000 steps.
RUN = ["+experiment=deep_dvm", "swarm.n=120", "domain.lx=8", "domain.ly=8", "run.steps=240000", "output.every=2000",
       "output.checkpoint_every=20000", "run.device=cpu", "output.figures=false", "light.tau_day=50"]
ARRAYS = ["time", "step", "z_star", "C_h", "n_active", "p_up_mean", "tracks/position", "tracks/orientation", "tracks/w"]


def cli(run_dir, *args, wait=True):
    cmd = [sys.executable, "-m", "warp_dvm", *RUN, *args, f"hydra.run.dir={run_dir}"]
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            cwd=Path(run_dir).parent)
    if wait:
        out, err = proc.communicate(timeout=600)
        return proc.returncode, err
    return proc


def wait_for_frames(run_dir, proc, timeout=120, frames=1):
    """Wait until the run has written ``frames`` frames (the run loop is going)."""
    t0 = time.time()
    while time.time() - t0 < timeout:
        try:
            if RunStore.open(Path(run_dir) / "run.zarr").frames_written >= frames:
                return
        except (StoreError, Exception):  # noqa: BLE001 - not there yet
            pass
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.1)
    raise TimeoutError("no frames written")


def read_all(run_dir):
    store = RunStore.open(Path(run_dir) / "run.zarr")
    return {name: store.read(name) for name in ARRAYS}, store


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("ref") / "run"
    rc, err = cli(run_dir)
    assert rc == 0, err
    return read_all(run_dir)


def assert_same_as_reference(run_dir, reference):
    data, store = read_all(run_dir)
    assert store.status == "complete"
    ref_data, ref_store = reference
    for name in ARRAYS:
        np.testing.assert_array_equal(data[name], ref_data[name], err_msg=name)
    assert store.attrs["analysis"]["alpha"] == ref_store.attrs["analysis"]["alpha"]


@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_stops_checkpoints_and_resume_is_bit_identical(tmp_path, reference, sig, code):
    xr = pytest.importorskip("xarray")
    run_dir = tmp_path / "run"
    proc = cli(run_dir, wait=False)
    wait_for_frames(run_dir, proc)
    time.sleep(random.uniform(0.5, 2.5))
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert "Traceback" not in err and "interrupted" in err
    store = RunStore.open(run_dir / "run.zarr")
    assert store.status == "interrupted"
    written = store.frames_written
    ds = xr.open_zarr(run_dir / "run.zarr")
    assert not np.isnan(ds["C_h"].values[:written]).any()  # every frame written is there
    rc, err = cli(run_dir, "run.resume=true")
    assert rc == 0, err
    assert_same_as_reference(run_dir, reference)


def progress(run_dir):
    """(frames written, step of the last complete checkpoint or None) as a reader of the store
    sees them now; None while there is no store to read yet."""
    try:
        store = RunStore.open(Path(run_dir) / "run.zarr")
        checkpoint = store.read_checkpoint()
        return store.frames_written, None if checkpoint is None else int(checkpoint[0]["step"])
    except Exception:  # noqa: BLE001 - not made yet
        return None


def kill_when(run_dir, proc, ready, timeout=120):
    """SIGKILL ``proc`` as soon as ``ready(frames, checkpoint step)`` holds of the store; returns
    the store's progress after the kill."""
    t0 = time.monotonic()
    while not ((seen := progress(run_dir)) is not None and ready(*seen)):
        assert proc.poll() is None, f"the run ended first ({seen}): {proc.stderr.read()[-2000:]}"
        assert time.monotonic() - t0 < timeout, f"the run never got there: {seen}"
        time.sleep(0.01)
    proc.kill()
    proc.communicate()
    # the lock left behind names the killed process (it held it while stepping): a resume must
    # find that process gone and take the lock over
    assert read_holder(Path(run_dir) / LOCK_NAME)["pid"] == proc.pid
    store = RunStore.open(Path(run_dir) / "run.zarr")
    assert store.status == "running"
    pytest.importorskip("xarray").open_zarr(run_dir / "run.zarr")  # still a valid store
    return progress(run_dir)


def test_sigkill_before_and_after_checkpoints_then_resume(tmp_path, reference):
    """SIGKILL, which leaves the run no handler, three times, each when the store shows the run
    at a given point, and each resumed:

    1. a fresh run, once it is stepping (its first frame is written after its first block of
       steps), with no checkpoint: its resume starts over from step 0. This first process runs
       with no checkpoint schedule (``output.checkpoint_every`` changes no result, so the
       resumes may have another), so the kill lands before any checkpoint however fast the
       machine;
    2. that resumed run (which takes over the lock the killed run left), at its first checkpoint
       (step 20000): resumed from it;
    3. that run, once it has stepped from there to a checkpoint of its own, with more frames
       than it resumed with: resumed from that one.

    Each kill waits on the store, not on the clock, so each hits what it says on any machine,
    and the store must say so afterwards. The last resume runs to the end, and its store must
    equal the uninterrupted run's bit for bit: kills 2 and 3 are resumed from checkpoints mid-run,
    so a resume that loses or shifts anything of a checkpoint (one that starts an output frame
    late, say) fails it every time."""
    run_dir = tmp_path / "run"
    every, checkpoint_every, total = 2000, 20000, 240000

    holders = []  # the killed processes, each of which left its lock behind
    proc = cli(run_dir, "output.checkpoint_every=0", wait=False)
    frames, step = kill_when(run_dir, proc, lambda frames, step: frames >= 1)
    holders.append(proc.pid)
    assert step is None and frames >= 1  # stepping, and nothing to resume from

    proc = cli(run_dir, "run.resume=true", wait=False)
    frames, first = kill_when(run_dir, proc, lambda frames, step: step is not None)
    holders.append(proc.pid)
    assert first == checkpoint_every and frames >= first // every + 1

    proc = cli(run_dir, "run.resume=true", wait=False)
    frames, second = kill_when(run_dir, proc, lambda frames, step: step is not None and step > first)
    holders.append(proc.pid)
    assert first < second < total and second % checkpoint_every == 0
    assert frames >= second // every + 1 > first // every + 1  # frames beyond those it resumed with

    rc, err = cli(run_dir, "run.resume=true")
    assert rc == 0, err
    assert_same_as_reference(run_dir, reference)
    log = (run_dir / "app.log").read_text()
    for pid in holders:
        assert f"taking over the lock of pid {pid} on {socket.gethostname()}" in log
        assert f"process {pid} is gone" in log
    assert not (run_dir / LOCK_NAME).exists()


def test_two_runs_started_together_into_one_folder(tmp_path):
    """One takes the folder; the other, a mistaken override away, refuses at once in one line
    naming the folder and the holder, and touches nothing: the first run's store, its Hydra
    record and its log are its own."""
    run_dir = tmp_path / "run"
    procs = [cli(run_dir, "run.steps=40000", *extra, wait=False) for extra in ([], ["run.seed=5"])]
    results = [(p, *p.communicate(timeout=600)) for p in procs]
    winner = [r for r in results if r[0].returncode == 0]
    loser = [r for r in results if r[0].returncode != 0]
    assert len(winner) == 1 and len(loser) == 1, [(p.returncode, err[-500:]) for p, _, err in results]
    (proc, _, _), (lost, _, err) = winner[0], loser[0]
    assert lost.returncode == 2
    lines = [line for line in err.strip().splitlines() if not line.startswith("Warp CUDA warning")]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"warp_dvm: error: {run_dir}: another run is writing here (pid {proc.pid} on "
                               f"{socket.gethostname()}, started 20")
    seed = 5 if proc is procs[1] else 0
    store = RunStore.open(run_dir / "run.zarr")
    assert store.status == "complete" and store.config.run.seed == seed and store.verify() == []
    assert [w["pid"] for w in store.writers] == [proc.pid]
    assert ("run.seed=5" in (run_dir / ".hydra" / "overrides.yaml").read_text()) == (seed == 5)
    assert str(lost.pid) not in (run_dir / "app.log").read_text()


def test_complete_store_is_not_overwritten_and_changed_config_does_not_resume(tmp_path):
    run_dir = tmp_path / "run"
    args = ["run.steps=2000", "output.checkpoint_every=0"]
    assert cli(run_dir, *args)[0] == 0
    before = (run_dir / "run.zarr" / "C_h" / "zarr.json").stat().st_mtime_ns
    rc, err = cli(run_dir, *args)
    assert rc != 0 and "run.overwrite" in err and len(err.strip().splitlines()) == 1
    assert (run_dir / "run.zarr" / "C_h" / "zarr.json").stat().st_mtime_ns == before
    assert cli(run_dir, *args, "run.overwrite=true")[0] == 0
    # an interrupted store with another config, or another format, is not resumed
    store = RunStore.open(run_dir / "run.zarr", mode="r+")
    store.set_attrs(status="interrupted")
    rc, err = cli(run_dir, *args, "run.resume=true", "motility.w=0.9")
    assert rc != 0 and "motility.w" in err and len(err.strip().splitlines()) == 1
    store.set_attrs(format_version=0)
    rc, err = cli(run_dir, *args, "run.resume=true")
    assert rc != 0 and "format" in err


def test_numerical_fault_names_step_and_swimmer_and_checkpoints(tmp_path, device):
    # two swimmers 0.4 sigma apart: the WCA force moves them far more than sigma in one step
    cfg = Config.from_dict({"swarm": {"n": 3}, "domain": {"lx": 10.0, "ly": 10.0},
                            "run": {"dt": 0.002, "device": device},
                            "output": {"every": 10, "tracks": 1, "figures": False}})
    state = {"step": 0, "position": np.float32([[5, 5, 400], [5, 5.4, 400], [1, 1, 300]]),
             "image": np.zeros((3, 2), np.int32), "orientation": np.float32([[1, 0, 0]] * 3),
             "w_down": np.zeros(3, np.float32)}
    sim = Simulation(cfg, state=state, keep_last_good=True)
    with pytest.raises(NumericalFault) as err:
        sim.advance(5)
    assert err.value.step == 0 and err.value.swimmer in (0, 1)
    assert "step 0" in str(err.value) and f"swimmer {err.value.swimmer}" in str(err.value)
    good = sim.last_good_state()
    np.testing.assert_array_equal(good["position"], state["position"])
    # through the runner: a dense layer with a huge epsilon faults, and the store keeps a checkpoint
    bad = Config.from_dict({"swarm": {"n": 400, "layer_width": 0.02}, "domain": {"lx": 8.0, "ly": 8.0},
                            "interaction": {"params": {"epsilon": 3000.0}},
                            "run": {"dt": 0.002, "device": device, "steps": 1000},
                            "output": {"every": 10, "figures": False}})
    with pytest.raises(NumericalFault):
        run_experiment(bad, tmp_path / "fault", progress=False)
    store = RunStore.open(tmp_path / "fault" / "run.zarr")
    assert store.status == "failed" and store.attrs["failure"].startswith("numerical fault at step ")
    state, frames = store.read_checkpoint()
    assert np.isfinite(state["position"]).all() and frames == store.frames_written


def test_analyze_reports_damaged_stores(tmp_path):
    run_dir = tmp_path / "run"
    assert cli(run_dir, "run.steps=2000", "output.every=10", "output.checkpoint_every=0")[0] == 0
    res = subprocess.run([sys.executable, "-m", "warp_dvm.analyze", str(run_dir), "--no-figures"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    chunks = sorted((run_dir / "run.zarr" / "C_h" / "c").rglob("*"))
    chunk = [c for c in chunks if c.is_file()][0]
    damaged = tmp_path / "garbled"
    shutil.copytree(run_dir, damaged)
    target = damaged / chunk.relative_to(run_dir)
    target.write_bytes(b"\x00garbage" * 10)
    res = subprocess.run([sys.executable, "-m", "warp_dvm.analyze", str(damaged)], capture_output=True, text=True)
    assert res.returncode == 1 and "Traceback" not in res.stderr
    assert "C_h: unreadable chunk" in res.stderr and "frames 0-" in res.stderr
    chunk.unlink()  # a deleted chunk
    res = subprocess.run([sys.executable, "-m", "warp_dvm.analyze", str(run_dir)], capture_output=True, text=True)
    assert res.returncode == 1 and "Traceback" not in res.stderr and "C_h: missing chunk" in res.stderr
    shutil.rmtree(run_dir / "run.zarr" / "tracks" / "position")  # a whole array gone
    res = subprocess.run([sys.executable, "-m", "warp_dvm.analyze", str(run_dir)], capture_output=True, text=True)
    assert res.returncode == 1 and "Traceback" not in res.stderr


KEYS = {
    "swarm.n": st.one_of(st.integers(-5, 600), st.just(0)),
    "swarm.phenotype": st.sampled_from(["poisson", "none", "gamma"]),
    "domain.lx": st.one_of(st.floats(-5, 60), st.just(float("nan"))),
    "domain.lz": st.floats(-10, 5000),
    "motility.pe": st.one_of(st.floats(-1, 1e3), st.just(float("inf")), st.just(float("nan"))),
    "motility.w": st.floats(-1, 5),
    "motility.tau_g": st.one_of(st.none(), st.floats(-1, 20)),
    "light.tau_day": st.floats(-10, 3000),
    "light.i_star": st.floats(-0.5, 2),
    "strategy.h": st.floats(-10, 5000),
    "strategy.params.l": st.floats(-0.01, 0.1),
    "interaction.params.epsilon": st.floats(-1, 10),
    "run.dt": st.floats(-0.01, 0.05),
    "run.device": st.sampled_from(["cpu", "tpu", "cuda:x"]),
    "output.bins": st.integers(-3, 500),
    "output.tracks": st.integers(-2, 50),
    "output.every": st.integers(-2, 20),
}


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
@given(st.fixed_dictionaries({}, optional=KEYS))
def test_fuzzed_configs_validate_and_run_or_name_their_key(values):
    base = {"swarm.n": 50, "domain.lx": 10.0, "domain.ly": 10.0, "run.device": "cpu", "output.tracks": 4}
    try:
        cfg = resolve(Config().replace(**{**base, **values})).config
        sim = Simulation(cfg)
    except ConfigError as err:
        assert err.key in {*values, *base} or err.key.split(".")[0] in {k.split(".")[0] for k in values}, err
        assert "\n" not in str(err)
        return
    sim.advance(10)
    state = sim.state()
    assert np.isfinite(state["position"]).all() and np.isfinite(state["orientation"]).all()
    assert json.dumps(cfg.to_dict(), allow_nan=False)


def test_wall_clock_checkpoints_and_resume_without_checkpoint(tmp_path, monkeypatch):
    """output.checkpoint_minutes checkpoints at output frames; a store with frames but no
    checkpoint is started over by run.resume, to the same numbers."""
    cfg = Config.from_dict({"swarm": {"n": 60}, "domain": {"lx": 8.0, "ly": 8.0},
                            "run": {"dt": 0.002, "steps": 3000, "device": "cpu"},
                            "output": {"every": 500, "checkpoint_every": 0, "checkpoint_minutes": 1e-9,
                                       "figures": False}})
    written = []
    original = RunStore.write_checkpoint

    def record(self, state, frames_written, **attrs):
        written.append((int(state["step"]), frames_written))
        original(self, state, frames_written, **attrs)

    monkeypatch.setattr(RunStore, "write_checkpoint", record)
    run_experiment(cfg, tmp_path / "timed", progress=False)
    steps = [s for s, _ in written]
    # due at every block end: a checkpoint at each output frame before the end, and the final one
    assert steps == list(range(500, 3001, 500)), written
    assert all(frames == s // 500 + 1 for s, frames in written)

    # a store whose run died before any checkpoint: resume starts over from step 0, and the
    # frames it held (here a garbled one) are written again as the uninterrupted run wrote them
    run_dir = tmp_path / "nockpt"
    store = RunStore.create(run_dir / "run.zarr", cfg)
    store.group["C_h"][:3] = 7.0
    store.set_attrs(frames_written=3)
    monkeypatch.setattr(RunStore, "write_checkpoint", original)
    run_experiment(cfg.replace(**{"run.resume": True}), run_dir, progress=False)
    resumed, timed = RunStore.open(run_dir / "run.zarr"), RunStore.open(tmp_path / "timed" / "run.zarr")
    assert resumed.status == "complete" and resumed.frames_written == timed.frames_written == 7
    for name in ARRAYS:
        np.testing.assert_array_equal(resumed.read(name), timed.read(name), err_msg=name)

    # a store killed while being made (its group written, not yet its attributes): resume makes it anew
    run_dir = tmp_path / "unmade"
    zarr.open_group(str(run_dir / "run.zarr.making"), mode="w").create_array("time", shape=(3,), dtype="float64")
    run_experiment(cfg.replace(**{"run.resume": True}), run_dir, progress=False)
    assert not (run_dir / "run.zarr.making").exists()
    np.testing.assert_array_equal(RunStore.open(run_dir / "run.zarr").read("C_h"), timed.read("C_h"))


class SteppingClock:
    """A clock that advances 1 s per sim.advance call, and a crash when a run reaches a step:
    the seconds a run must report are then an exact count of the calls whose steps it kept."""

    def __init__(self, monkeypatch):
        from types import SimpleNamespace

        from warp_dvm import runner

        self.now, self.calls, self.crash_at, self.calls_at = 0.0, 0, None, {}
        monkeypatch.setattr(runner, "time", SimpleNamespace(perf_counter=lambda: self.now, monotonic=time.monotonic))
        advance = Simulation.advance

        def timed_advance(sim, steps):
            if self.crash_at is not None and sim.step >= self.crash_at:
                raise RuntimeError("crash")
            advance(sim, steps)
            self.now += 1.0
            self.calls += 1
            self.calls_at[sim.step] = self.calls

        monkeypatch.setattr(Simulation, "advance", timed_advance)

    def run(self, path, crash_at=None, resume=False):
        """3000 steps of 60 swimmers, 50 steps a call (the graph granule; 1 s a call keeps the
        block at one granule), a checkpoint every 1000 steps."""
        self.crash_at = crash_at
        cfg = {"swarm": {"n": 60}, "domain": {"lx": 8.0, "ly": 8.0},
               "run": {"dt": 0.002, "steps": 3000, "device": "cpu", "resume": resume},
               "performance": {"graph_steps": 50},
               "output": {"every": 500, "checkpoint_every": 1000, "checkpoint_minutes": 0, "figures": False}}
        if crash_at is None:
            return run_experiment(Config.from_dict(cfg), path, progress=False)
        with pytest.raises(RuntimeError, match="crash"):
            run_experiment(Config.from_dict(cfg), path, progress=False)


def test_stepping_seconds_count_each_kept_step_once_over_a_crash_and_resume(tmp_path, monkeypatch, caplog):
    """summary.json's timing adds the seconds spent advancing over every process that ran the
    store, counting the steps lost in a crash (after the last checkpoint) not at all. Without a
    progress bar the log has progress lines with the rate and the time left."""
    from warp_dvm import runner

    clock = SteppingClock(monkeypatch)
    clock.run(tmp_path, crash_at=1500)
    lost = clock.calls - clock.calls_at[1000]
    assert lost > 0  # steps past the checkpoint at 1000 were advanced, then lost
    monkeypatch.setattr(runner, "LOG_SECONDS", 0.0)
    with caplog.at_level("INFO", logger="warp_dvm"):
        result = clock.run(tmp_path, resume=True)
    # 60 swimmers x 50 steps per 1-s call, and the last 50 steps left take 1 s
    progress = [r.getMessage() for r in caplog.records if "left" in r.getMessage()]
    assert progress[-1] == "day 0.00393 of 0.004, 98.3 % (step 2950 of 3000), 3e+03 particle-steps/s, about 00:01 left"
    assert caplog.records[-1].getMessage().startswith("3000 steps of 60 swimmers in")
    timing = result.summary["timing"]
    assert timing["steps"] == 3000
    assert timing["stepping_seconds"] == clock.calls - lost
    assert timing["particle_steps_per_second"] == pytest.approx(60 * 3000 / timing["stepping_seconds"], rel=1e-12)
    assert timing["device"].startswith("cpu")
    assert json.loads((tmp_path / "summary.json").read_text())["timing"] == timing


def test_a_store_from_before_the_timing_is_timed_from_its_first_resume(tmp_path, monkeypatch):
    """A store whose checkpoints carry no stepping seconds (written before they existed) is
    timed from the step it was first resumed at, through any further crash and resume."""
    clock = SteppingClock(monkeypatch)
    clock.run(tmp_path, crash_at=1500)
    group = RunStore.open(tmp_path / "run.zarr", mode="r+").group
    for key in ("stepping_seconds", "timed_from_step"):
        del group.attrs[key]
    first_resume = clock.calls
    clock.run(tmp_path, crash_at=2500, resume=True)  # from the checkpoint at 1000; kept up to 2000
    kept = clock.calls_at[2000] - first_resume
    second_resume = clock.calls
    timing = clock.run(tmp_path, resume=True).summary["timing"]
    assert timing["steps"] == 2000
    assert timing["stepping_seconds"] == kept + clock.calls - second_resume


def test_resume_after_a_crash_writes_what_the_uninterrupted_run_wrote(tmp_path, monkeypatch):
    """A run that crashed at step 1500, after its checkpoint at 1000, and was then resumed holds
    every array of the uninterrupted run bit for bit (in process, so in seconds: the subprocess
    kills above take a minute). The resume starts from the checkpoint's full state and step, so
    one that lost a part of it (an orientation not restored, a phenotype, a step one output frame
    late, that is 500 steps on with the state of step 1000) writes other numbers from frame 2 on."""
    clock = SteppingClock(monkeypatch)
    clock.run(tmp_path / "whole")
    clock.run(tmp_path / "crashed", crash_at=1500)
    state, frames = RunStore.open(tmp_path / "crashed" / "run.zarr").read_checkpoint()
    assert state["step"] == 1000 and frames == 3
    clock.run(tmp_path / "crashed", resume=True)
    whole, resumed = (RunStore.open(tmp_path / name / "run.zarr") for name in ("whole", "crashed"))
    assert resumed.status == "complete" and resumed.frames_written == whole.frames_written == 7
    for name in ARRAYS:
        np.testing.assert_array_equal(resumed.read(name), whole.read(name), err_msg=name)
