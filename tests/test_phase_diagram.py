"""The phase-diagram sweep: batched replicas equal their solo runs bit for bit, the sweep
composes, a tiny sweep runs through submitit_local and aggregates to the per-run analysis."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

import warp_dvm.app as app  # registers the schema
from warp_dvm import Config, Replica, Simulation
from warp_dvm.phase_diagram import aggregate, main, sweep_replicas
from warp_dvm.store import RunStore, StoreError
from warp_dvm.strategies.paper import paper_section

FIELDS = ("counts", "n_active", "p_up_mean", "track_position", "track_orientation", "track_w", "z_star")


def crowded(device, **extra):
    """Interacting swimmers in a narrow column that reaches the bottom, so that forces, the
    surface and exits all act within a few hundred steps."""
    # Eq. 3 printed with a weak night bias and the wide phenotype spread (q = 0.5): swimmers of many
    # speeds, some of them fast enough for the lists' fast pass
    base = {"swarm": {"n": 300, "layer_width": 0.2, "phenotype_quantum": 0.5},
            "domain": {"lx": 10.0, "ly": 10.0, "lz": 120.0},
            "strategy": {"h": 40.0, "params": {"form": "printed", "l": 0.004992886666666667, "r": 0.0}},
            "light": {"tau_day": 4.0, "i_star": 0.5}, "run": {"device": device, "dt": 0.004},
            "output": {"every": 50, "tracks": 7}}
    cfg = Config.from_dict(base)
    return cfg.replace(**extra) if extra else cfg


@pytest.mark.parametrize("lz,cap,split", [(120.0, 2.5, 2.5), (2000.0, 2.5, 2.5), (2000.0, 4.0, 2.0)])
def test_batched_replicas_equal_their_solo_runs_bit_for_bit(device, lz, cap, split):
    """lz = 120: each replica has its own cells in the hash grid; lz = 2000: the grid is too
    shallow for three whole columns, so replicas are filed less than a column apart and share
    cells (as in the full sweep). With a budget cap of 4 and a split of 2 the fast swimmers of
    every replica list themselves in their partners' lists (the fast pass), never in another
    replica's."""
    cfg = crowded(device, **{"domain.lz": lz, "performance.budget_cap": cap,
                              "performance.budget_split": split})
    replicas = [Replica(0.1, 0.1, 3), Replica(10.0, 0.8, 4), Replica(10.0, 1.5, 5)]
    batch = Simulation(cfg, replicas)
    column = batch.parameters.nz_full * batch.parameters.model.grid_width
    assert (batch.parameters.model.replica_offset < column) == (lz > 1000)
    assert batch.neighbours.some_fast == (cap > split)
    batch.advance(800)
    frames = batch.frames()
    state = batch.state()
    n = cfg.swarm.n
    assert batch.rebuild_count() > 3  # the lists were rebuilt along the way
    for r, rep in enumerate(replicas):
        solo_cfg = cfg.replace(**{"motility.pe": rep.pe, "motility.w": rep.w, "run.seed": rep.seed})
        solo = Simulation(solo_cfg).advance(800)
        f = solo.frames()
        for name in FIELDS:
            got = getattr(frames, name)
            got = got[r:r + 1]
            np.testing.assert_array_equal(got, getattr(f, name), err_msg=name)
        s = solo.state()
        for key in ("position", "orientation", "image", "w_down"):
            np.testing.assert_array_equal(state[key][r * n:(r + 1) * n], s[key], err_msg=key)
    # and the replicas are really different runs
    assert not np.array_equal(frames.counts[0], frames.counts[1])


def test_sweep_config_composes():
    with initialize_config_dir(config_dir=app.CONFIG_DIR, version_base="1.3"):
        cfg = compose(config_name="config", overrides=["+sweep=phase_diagram"], return_hydra_config=True)
    assert cfg.hydra.sweeper.params["motility.pe"].count(",") == 9  # 10 values of Pe
    assert cfg.hydra.sweeper.params["motility.w"].count(",") == 11  # 12 values of W
    pes = [float(v) for v in cfg.hydra.sweeper.params["motility.pe"].split(",")]
    assert pes[0] == 0.1 and pes[-1] == 100.0 and np.allclose(np.diff(np.log10(pes)), 1 / 3, atol=1e-3)
    replicas = sweep_replicas(Config(), dict(cfg.sweep))
    assert len(replicas) == 120
    assert {(0.1, 0.1), (100.0, 0.1), (10.0, 0.8), (10.0, 1.2)} <= {(r.pe, r.w) for r in replicas}


TINY = ["swarm.n=30", "domain.lx=8", "domain.ly=8", "run.steps=300", "output.every=100", "run.device=cpu",
        "output.figures=false"]


def test_tiny_sweep_through_submitit_local_completes_and_aggregates(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    sweep_dir = tmp_path / "sweep"
    res = subprocess.run([sys.executable, "-m", "warp_dvm", "-m", "+sweep=phase_diagram",
                          "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=10",
                          "sweep.pe=[0.1,10]", "sweep.w=[0.8,1.2]", *TINY, f"hydra.sweep.dir={sweep_dir}"],
                         capture_output=True, text=True, timeout=900, env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert res.returncode == 0, res.stderr[-3000:]
    runs = sorted(sweep_dir.glob("*/summary.json"))
    assert len(runs) == 4
    assert any((sweep_dir / ".submitit").rglob("*_result.pkl"))  # the jobs went through submitit
    res = subprocess.run([sys.executable, "-m", "warp_dvm.phase_diagram", str(sweep_dir)], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    assert (sweep_dir / "phase.zarr").exists() and (sweep_dir / "phase_diagram.png").exists()
    assert (sweep_dir / "phase_theory.png").exists()
    phase = {(p["pe"], p["w"]): p for p in json.loads((sweep_dir / "phase_summary.json").read_text())}
    for path in runs:  # the aggregation equals the per-run analysis
        s = json.loads(path.read_text())
        p = phase[(s["pe"], s["w"])]
        assert p["mu_over_lz"] == pytest.approx(s["mu_over_lz"], rel=1e-12)
        assert p["alpha"] == pytest.approx(s["alpha"], rel=1e-9, abs=1e-12)
        assert p["regime"] == s["regime"]
    assert aggregate(sweep_dir).missing == []
    # a job that did not complete is named: its point is missing from the grid of multirun.yaml
    left_out = json.loads(runs[0].read_text())
    shutil.rmtree(runs[0].parent / "run.zarr")
    phase = aggregate(sweep_dir)
    assert phase.missing == [(left_out["pe"], left_out["w"])] and phase.grid_points == 4


def test_batched_sweep_store_aggregates_like_its_summary(tmp_path, capsys):
    run_dir = tmp_path / "batched"
    res = subprocess.run([sys.executable, "-m", "warp_dvm", "+sweep=phase_diagram", "sweep.mode=batched",
                          "sweep.pe=[0.1,10]", "sweep.w=[0.8,1.2]", *TINY, f"hydra.run.dir={run_dir}"],
                         capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert len(summary["replicas"]) == 4
    phase = aggregate(run_dir)
    for k, s in enumerate(summary["replicas"]):
        assert (phase.pe[k], phase.w[k]) == (s["pe"], s["w"])
        assert phase.mu[k] / 4000.0 == pytest.approx(s["mu_over_lz"], rel=1e-12)
        assert phase.alpha[k] == pytest.approx(s["alpha"], rel=1e-9, abs=1e-12)
    assert (run_dir / "phase.zarr").exists()
    assert phase.missing == [] and phase.grid_points == 4

    # one part of two: the store records the whole grid, so the other part's points are named
    parts_dir = tmp_path / "parts"
    res = subprocess.run([sys.executable, "-m", "warp_dvm", "+sweep=phase_diagram", "sweep.mode=batched",
                          "sweep.pe=[0.1,10]", "sweep.w=[0.8,1.2]", "sweep.parts=2", "sweep.part=0", *TINY,
                          f"hydra.run.dir={parts_dir / 'part0'}"], capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    half = aggregate(parts_dir)
    assert half.missing == [(0.1, 1.2), (10.0, 1.2)] and half.missing_parts == [1]  # part 1: every other point
    assert main([str(parts_dir)]) == 0
    note = "warning: 2 of the sweep's 4 (Pe, W) points have no complete run (in part 1)"
    assert note in capsys.readouterr().err
    # the other part, beside one made by a version that kept no record of the grid: all found
    del RunStore.open(parts_dir / "part0" / "run.zarr", mode="r+").group.attrs["sweep"]
    res = subprocess.run([sys.executable, "-m", "warp_dvm", "+sweep=phase_diagram", "sweep.mode=batched",
                          "sweep.pe=[0.1,10]", "sweep.w=[0.8,1.2]", "sweep.parts=2", "sweep.part=1", *TINY,
                          f"hydra.run.dir={parts_dir / 'part1'}"], capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    whole = aggregate(parts_dir)
    assert (whole.missing, whole.missing_parts, len(whole.pe)) == ([], [], 4)

    # part 1's store with part 0's phase summary (written by main above): the whole diagram,
    # as from both stores, but for the n(z) and <up.p> of part 0's points (unknown)
    summary_0 = parts_dir / "phase_summary.json"
    assert len(aggregate(parts_dir / "part1").missing) == 2
    joined = aggregate(parts_dir / "part1", [summary_0])
    assert (joined.missing, len(joined.pe)) == ([], 4)
    where = {(pe, w): k for k, (pe, w) in enumerate(zip(whole.pe, whole.w))}
    for k, point in enumerate(zip(joined.pe, joined.w)):
        assert joined.mu[k] == pytest.approx(whole.mu[where[point]], rel=1e-12)
        assert joined.alpha[k] == pytest.approx(whole.alpha[where[point]], rel=1e-9, abs=1e-12)
        assert joined.regime[k] == whole.regime[where[point]]
    assert np.isnan(joined.p_up).sum() == 2 and int(torch.isnan(joined.n_z).all(dim=1).sum()) == 2
    assert main([str(parts_dir / "part1"), "--points", str(summary_0)]) == 0
    assert "warning" not in capsys.readouterr().err
    (tmp_path / "other.json").write_text('{"points": [{"pe": 1}]}')
    assert main([str(parts_dir / "part1"), "--points", str(tmp_path / "other.json")]) == 1
    assert "not a list of points with alpha, mu_over_lz, pe, seed, w" in capsys.readouterr().err


    # the runs of two sweeps are not mixed: a point twice, or another column, is refused
    mixed = tmp_path / "mixed"
    for part in ("a", "b"):
        shutil.copytree(run_dir / "run.zarr", mixed / part / "run.zarr")
    with pytest.raises(StoreError, match="twice"):
        aggregate(mixed)
    other = RunStore.open(mixed / "b" / "run.zarr", mode="r+")
    config = other.attrs["config"]
    other.set_attrs(config={**config, "domain": {**config["domain"], "lx": config["domain"]["lx"] + 1.0}})
    with pytest.raises(StoreError, match="domain.lx"):
        aggregate(mixed)


@pytest.mark.parametrize("n_gpus,expected", [(0, ["auto"] * 5), (1, ["auto"] * 5),
                                             (2, ["cuda:0", "cuda:1", "cuda:0", "cuda:1", "cuda:0"]),
                                             (4, ["cuda:0", "cuda:1", "cuda:2", "cuda:3", "cuda:0"])])
def test_jobs_take_the_gpus_in_turn(n_gpus, expected):
    from warp_dvm.app import device_for_job

    assert [device_for_job("auto", k, n_gpus) for k in range(5)] == expected
    assert device_for_job("cuda:1", 3, 4) == "cuda:1"  # an explicit device is kept
    assert device_for_job("cpu", 3, 4) == "cpu"


@pytest.mark.parametrize("parts", [1, 2, 3, 8])
def test_sweep_parts_partition_the_grid(parts):
    sweep = {"pe": [0.1, 1.0, 10.0, 100.0], "w": [0.1, 0.8, 1.2], "replicates": 2}
    whole = sweep_replicas(Config(), sweep)
    split = [sweep_replicas(Config(), {**sweep, "parts": parts, "part": k}) for k in range(parts)]
    key = lambda r: (r.pe, r.w, r.seed)  # noqa: E731
    assert sorted((r for part in split for r in part), key=key) == sorted(whole, key=key)  # every point once
    assert max(map(len, split)) - min(map(len, split)) <= 1  # balanced


def test_floating_line_zeroes_the_net_night_velocity():
    """floating_w solves w + u0 <up.p> = 0 with Eq. 3 at night (the NumPy twin of the model),
    and its L >> k_d limit is W = 1 + <up.p> (w_up = 2 u0). floating_w asks the strategy itself,
    in float32 (Warp runs its function on the host): relative 1e-6 of speeds of O(1)."""
    from reference import strategy

    from warp_dvm.phase_diagram import floating_w, langevin

    pe = np.array([0.1, 1.0, 10.0, 100.0])
    # the printed form with a weak night bias, where every Pe floats somewhere in W <= 5, and the
    # shared set (Richards' form, a nearly silent night), where only the lowest Pe does: no W up to
    # 5 sinks fast enough against u0 <up.p> above it (NaN)
    printed = Config().replace(**{"strategy.params.form": "printed", "strategy.params.l": 0.004992886666666667,
                                  "strategy.params.r": 0.0})
    for cfg, floating in ((printed, 4), (Config(), 1)):
        for tau_g in (0.1, 1.0):
            up_p = langevin(pe / (cfg.motility.u0 * tau_g))
            w = floating_w(pe, tau_g, cfg)
            assert np.isfinite(w).sum() >= (floating if tau_g == 1.0 else 1)
            night = np.array([strategy(500.0, 400.0, 0.0, cfg.k_d, cfg.w_up, wi * cfg.w_up, paper_section(cfg).l,
                                       paper_section(cfg).r, form=paper_section(cfg).form) for wi in w])
            ok = np.isfinite(w)
            np.testing.assert_allclose((night + cfg.motility.u0 * up_p)[ok], 0.0, atol=2e-6)
            np.testing.assert_allclose(floating_w(pe, tau_g, cfg, sharp=True), 1.0 + up_p, rtol=2e-6)
