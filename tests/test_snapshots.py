"""Snapshots of the whole swarm (``output.snapshots_every``, warp_dvm/snapshots.py): read back
with GSD's own reader they are the swarm's state at their steps, a resumed run appends after its
last one without a duplicate, and the pre-checks count them. Tiny swarms, a few hundred steps."""

import gsd.hoomd
import numpy as np
import pytest

from warp_dvm import Config, Simulation
from warp_dvm.config import ConfigError
from warp_dvm.memory import check_disk, device_parts, snapshots_bytes, store_bytes
from warp_dvm.runner import run_experiment
from warp_dvm.snapshots import SNAPSHOT_NAME, n_snapshots, read_snapshot, rotate_x, snapshot_bytes


def small(**overrides):
    cfg = {"swarm": {"n": 30}, "domain": {"lx": 8.0, "ly": 8.0, "lz": 200.0},
           "strategy": {"h": 100.0}, "run": {"steps": 300, "device": "cpu"},
           "performance": {"graph_steps": 50},
           "output": {"every": 50, "snapshots_every": 100, "bins": 20, "tracks": 2, "figures": False,
                      "checkpoint_minutes": 0}}
    return Config.from_dict(cfg).replace(**overrides)


def as_model(frame, box):
    """A GSD frame in the model's frame, by the mapping docs/output.md gives: x - lx/2, y - ly/2, lz/2 - z."""
    lx, ly, lz = box
    pos = np.asarray(frame.particles.position, np.float64)
    return np.stack([pos[:, 0] + lx / 2, pos[:, 1] + ly / 2, lz / 2 - pos[:, 2]], axis=1)


def test_a_snapshot_read_with_gsd_is_the_state_of_its_step(tmp_path):
    """Every frame of snapshots.gsd, read with gsd.hoomd, holds the state a Simulation of the same
    config has at that step: positions (to the float32 rounding of the centred box), images,
    orientations (as the quaternion's body axis and as p), phenotypes and species; the box and
    steps are the schema's."""
    cfg = small()
    run_experiment(cfg, tmp_path, progress=False)
    sim = Simulation(cfg)
    with gsd.hoomd.open(str(tmp_path / SNAPSHOT_NAME), "r") as f:
        assert [int(fr.configuration.step) for fr in f] == [0, 100, 200, 300] and n_snapshots(cfg) == 4
        for frame in f:
            sim.advance(int(frame.configuration.step) - sim.step)
            state = sim.state()
            box = tuple(frame.configuration.box[:3])
            assert box == (8.0, 8.0, 200.0) and frame.particles.N == cfg.swarm.n
            np.testing.assert_allclose(as_model(frame, box), state.position, rtol=0, atol=3e-5)
            np.testing.assert_array_equal(frame.log["particles/depth"], state.position[:, 2])
            np.testing.assert_array_equal(frame.particles.image[:, :2], state.image)
            assert not frame.particles.image[:, 2].any()
            np.testing.assert_array_equal(frame.log["particles/w_down"], state.w_down)
            np.testing.assert_array_equal(frame.log["particles/p"], state.orientation)
            # the quaternion turns the body axis x onto p, in the file's frame (z up)
            np.testing.assert_allclose(rotate_x(frame.particles.orientation) * (1, 1, -1), state.orientation,
                                       atol=1e-6)
            assert list(frame.particles.types) == ["swimmer"] and not frame.particles.typeid.any()
            assert frame.log["time"][0] == pytest.approx(state.step * cfg.run.dt)
    back = read_snapshot(tmp_path, -1)  # the package's reader gives the model's frame back
    np.testing.assert_array_equal(back["position"][:, 2], state.position[:, 2])
    assert back["step"] == 300 and back["count"] == 4


def test_a_resumed_run_appends_after_its_last_snapshot_once(tmp_path, monkeypatch):
    """A run that crashed just after its checkpoint at step 200 and its snapshots of steps 0 to
    200 resumes and ends with each snapshot step once, in order, equal to the snapshots of the
    uninterrupted run; so does one that crashed after a snapshot past its checkpoint (step 300,
    the checkpoint at 200), which the resume drops and writes again."""
    cfg = small(**{"run.steps": 400, "output.checkpoint_every": 200})
    run_experiment(cfg, tmp_path / "whole", progress=False)
    advance = Simulation.advance
    for crash_at in (200, 300):  # the first advance from that step on raises
        def crashing(sim, steps, crash_at=crash_at):
            if sim.step >= crash_at:
                raise RuntimeError("crash")
            return advance(sim, steps)

        run_dir = tmp_path / f"crashed_{crash_at}"
        monkeypatch.setattr(Simulation, "advance", crashing)
        with pytest.raises(RuntimeError, match="crash"):
            run_experiment(cfg, run_dir, progress=False)
        monkeypatch.setattr(Simulation, "advance", advance)
        with gsd.hoomd.open(str(run_dir / SNAPSHOT_NAME), "r") as f:
            written = [int(fr.configuration.step) for fr in f]
        assert written == list(range(0, crash_at + 1, 100))
        run_experiment(cfg.replace(**{"run.resume": True}), run_dir, progress=False)
        with gsd.hoomd.open(str(run_dir / SNAPSHOT_NAME), "r") as f, \
                gsd.hoomd.open(str(tmp_path / "whole" / SNAPSHOT_NAME), "r") as w:
            assert [int(fr.configuration.step) for fr in f] == [0, 100, 200, 300, 400]
            for a, b in zip(f, w):
                np.testing.assert_array_equal(a.particles.position, b.particles.position)
                np.testing.assert_array_equal(a.log["particles/w_down"], b.log["particles/w_down"])


def test_the_pre_checks_count_the_snapshots(tmp_path, monkeypatch):
    """The disk check adds bytes per snapshot x snapshots to the store, and names
    output.snapshots_every when they are the larger part; the memory check holds one snapshot on
    the host. A folder holding another run's snapshots and no store is not written over."""
    cfg = small(**{"swarm.n": 2000, "domain.lx": 100.0, "domain.ly": 100.0, "run.steps": 100_000,
                   "output.snapshots_every": 10})
    assert n_snapshots(cfg) == 10_001
    assert snapshots_bytes(cfg) == 10_001 * snapshot_bytes(cfg) and snapshot_bytes(cfg) > 68 * 2000
    parts = {p.name: p for p in device_parts(cfg)}
    assert parts["snapshot"].host >= snapshot_bytes(cfg) and parts["snapshot"].device == 0
    assert "snapshot" not in {p.name for p in device_parts(small(**{"output.snapshots_every": 0}))}
    import shutil
    from collections import namedtuple

    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda _: usage(0, 0, store_bytes(cfg) + snapshots_bytes(cfg) // 2))
    with pytest.raises(ConfigError, match=r"^output\.snapshots_every: the snapshots may need up to 1\.3\d GB"):
        check_disk(cfg, tmp_path)
    check_disk(cfg.replace(**{"output.snapshots_every": 1000}), tmp_path)  # 101 snapshots fit

    (tmp_path / "other").mkdir()
    (tmp_path / "other" / SNAPSHOT_NAME).write_bytes(b"someone's")
    from warp_dvm.store import StoreError

    with pytest.raises(StoreError, match="run.overwrite: .*snapshots.gsd exists"):
        run_experiment(small(), tmp_path / "other", progress=False)
    assert (tmp_path / "other" / SNAPSHOT_NAME).read_bytes() == b"someone's"
