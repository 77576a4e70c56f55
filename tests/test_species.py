"""Several species in one water column (docs/species_and_flow.md): one species is the default and
changes nothing, each species moves by its own parameters (against analytic results), mixed
diameters give the O(N^2) reference's forces at sigma_ij = (sigma_i + sigma_j) / 2, batched
replicas of several species equal their solo runs bit for bit, and the store, the analysis and
the figures give each species its own."""

import json

import numpy as np
import pytest
import reference as ref

from warp_dvm import Config, ConfigError, Replica, Simulation
from warp_dvm.resolve import resolve
from warp_dvm.runner import run_experiment
from warp_dvm.store import RunStore
from warp_dvm.strategies.paper import paper_section

MIXED = {"domain": {"lx": 8.0, "ly": 8.0, "lz": 300.0}, "strategy": {"h": 100.0}, "light": {"tau_day": 3.0},
         "output": {"every": 60, "tracks": 4}}


def mixed(device, species, **extra):
    n = sum(sp["n"] for sp in species)
    base = {**MIXED, "swarm": {"n": n, "layer_width": 0.1, "species": species}, "run": {"dt": 0.002, "device": device}}
    for key, value in extra.items():
        base[key] = {**base.get(key, {}), **value}
    return Config.from_dict(base)


def test_one_species_listed_is_the_swarm_without_species(device):
    """A species list of one species that sets nothing is the config itself: the same kernel
    and the same bits as no list (the engine compiles no species lookup for one species)."""
    plain = Config.from_dict({**MIXED, "swarm": {"n": 300}, "run": {"dt": 0.002, "device": device}})
    listed = mixed(device, [{"name": "all", "n": 300}])
    a, b = Simulation(plain).advance(300), Simulation(listed).advance(300)
    assert a.device_state.kernels.module == b.device_state.kernels.module
    assert not b.device_state.kernels.module.endswith((".species", ".sized"))
    fa, fb = a.frames(), b.frames()
    for name in ("counts", "n_active", "p_up_mean", "track_position", "track_w", "z_star"):
        np.testing.assert_array_equal(getattr(fa, name), getattr(fb, name), err_msg=name)
    for key in ("position", "orientation", "w_down"):
        np.testing.assert_array_equal(a.state()[key], b.state()[key], err_msg=key)


def test_each_species_moves_by_its_own_parameters(device):
    """Free swimmers (no light, strategy or pair force) of three species with their own Pe,
    tau_G and u0: the first two align as the Langevin law of their own lambda = 1 / (D_R tau_G)
    says, <up.p> = coth(lambda) - 1 / lambda (lambda = 2 and 20: 0.54 and 0.95; 4 standard errors
    of 1000 swimmers over ~8 independent frames, sd(up.p) <= 0.6: 0.027, plus the Euler bias
    dt / tau_G <= 4e-3: tolerance 0.03), the third, without gyrotaxis, spreads by the active
    Brownian MSD of its own u0 and D_R (relative sd sqrt(2/3) per swimmer over 1000: 2.6 %;
    tolerance 4 of them, 10 %). Their phenotypes are Poisson multiples of the quantum q times their
    own u0 with their own mean W w_up (4 standard errors of the mean, the variance q u0 W w_up)."""
    species = [{"name": "aligned", "n": 1000, "motility": {"pe": 2.0, "tau_g": 1.0, "w": 0.4}},
               {"name": "sharp", "n": 1000, "motility": {"pe": 10.0, "tau_g": 0.5, "w": 1.3}},
               {"name": "free", "n": 1000, "motility": {"pe": 1.0, "tau_g": None, "u0": 0.5, "w": 0.8}}]
    cfg = mixed(device, species, light={"enabled": False}, strategy={"enabled": False},
                interaction={"enabled": False}, output={"every": 250, "tracks": 0}, domain={"lz": 4000.0},
                swarm={"layer_width": 0.02})
    cfg = cfg.replace(**{"strategy.h": 2000.0})
    sim = Simulation(cfg)
    start = sim.positions(unwrapped=True)[0]
    sim.advance(1500)
    sim.frames()
    sim.advance(4000)
    frames = sim.frames()
    up = frames.by_species("p_up_mean", 3)[0].mean(-1)
    assert up[0] == pytest.approx(ref.langevin(2.0), abs=0.03)
    assert up[1] == pytest.approx(ref.langevin(20.0), abs=0.03)  # D_R = u0 / Pe = 0.1, tau_G = 0.5
    assert abs(up[2]) < 0.05  # no gyrotaxis: no alignment
    t = 5500 * cfg.run.dt
    free = slice(2000, 3000)
    msd = ((sim.positions(unwrapped=True)[0][free] - start[free]) ** 2).sum(1).mean()
    assert msd == pytest.approx(ref.abp_msd(t, 0.5, 0.5 / 1.0), rel=0.10)
    w_down = sim.w_down()[0]
    q = cfg.swarm.phenotype_quantum
    for k, sp in enumerate(species):
        mine = w_down[1000 * k:1000 * (k + 1)]
        unit = q * sp["motility"].get("u0", 1.0)
        mean = sp["motility"]["w"] * 2 * sp["motility"].get("u0", 1.0)  # W w_up, w_up = 2 u0
        np.testing.assert_allclose(mine / unit, np.round(mine / unit), atol=1e-5)  # multiples of q u0
        assert mine.mean() == pytest.approx(mean, abs=4 * np.sqrt(mean * unit / 1000))


def mixed_packing(sigma, lx, ly, depth, rng):
    """Random positions of spheres of diameters ``sigma``, no pair closer than 0.85 sigma_ij, a
    third of them within 1.2 sigma of the x and y edges."""
    pos = []
    for k, s in enumerate(sigma):
        while True:
            p = rng.uniform([0, 0, 0], [lx, ly, depth])
            if k % 3 == 0:
                p[k % 2] = rng.choice([rng.uniform(0, 1.2), rng.uniform((lx, ly)[k % 2] - 1.2, (lx, ly)[k % 2])])
            if pos:
                d = np.asarray(pos) - p
                d[:, 0] -= lx * np.round(d[:, 0] / lx)
                d[:, 1] -= ly * np.round(d[:, 1] / ly)
                if (np.sqrt((d**2).sum(1)) < 0.85 * 0.5 * (sigma[:k] + s)).any():
                    continue
            pos.append(p)
            break
    return np.asarray(pos, np.float32)


def mixed_state(pos):
    n = len(pos)
    return {"step": 0, "position": pos, "image": np.zeros((n, 2), np.int32),
            "orientation": np.tile(np.float32([0, 0, 1]), (n, 1)), "w_down": np.zeros(n, np.float32)}


@pytest.mark.parametrize("lx,ly", [(8.0, 8.0), (7.3, 11.9)])
def test_mixed_diameters_give_the_reference_forces(device, lx, ly):
    """Species of diameters 0.7, 1 and 1.6 sigma packed together (no pair closer than 0.85
    sigma_ij): the force on every swimmer is the O(N^2) WCA reference's at sigma_ij = (sigma_i +
    sigma_j) / 2 (tests/reference.py), found by lists that reach the largest pair's cutoff;
    tolerances as in tests/test_forces.py (terms up to 24 x 2 / 0.85^13 / 0.7 ~ 600)."""
    rng = np.random.default_rng(11)
    counts = (150, 150, 100)
    diameters = (0.7, 1.0, 1.6)
    sigma = np.repeat(diameters, counts)
    pos = mixed_packing(sigma, lx, ly, 12.0, rng)
    species = [{"name": f"s{k}", "n": n, "diameter": d} for k, (n, d) in enumerate(zip(counts, diameters))]
    cfg = Config.from_dict({"swarm": {"n": sum(counts), "initial": "uniform", "species": species},
                            "domain": {"lx": lx, "ly": ly, "lz": 100.0}, "strategy": {"h": 50.0},
                            "run": {"device": device, "dt": 0.001}, "output": {"tracks": 0}})
    sim = Simulation(cfg, state=mixed_state(pos))
    assert sim.device_state.kernels.module.endswith(".species.sized")
    got = sim.forces()[0]
    want = ref.wca_forces_mixed(pos, lx, ly, sigma)
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-3)
    # the pairs that only the mixed diameters bring within reach do act: a reference with sigma = 1
    # for everyone differs, by much more than the tolerance
    assert np.abs(ref.wca_forces(pos, lx, ly) - want).max() > 10
    assert (np.abs(want[sigma == 1.6]).sum(1) > 1).sum() > 20


def test_a_crowded_mixed_layer_keeps_its_forces_exact_and_its_swimmers_apart(device):
    """Two species of diameters 1 and 1.5 pushed into one layer by their strategies (w_down = w_up
    for all, L >> k_d: they pack at H): placed no closer than sigma_ij, then at odd moments
    between list builds the forces are the mixed reference's, and no pair comes closer than
    0.8 sigma_ij."""
    species = [{"name": "small", "n": 300, "phenotype": "none"},
               {"name": "large", "n": 150, "diameter": 1.5, "phenotype": "none", "motility": {"u0": 0.7}}]
    cfg = mixed(device, species, light={"enabled": False}, strategy={"params": {"l": 1.0}},
                motility={"pe": 10.0, "w": 1.0},
                swarm={"layer_width": 0.1}, output={"every": 1000, "tracks": 0})
    sim = Simulation(cfg)
    sigma = np.repeat([1.0, 1.5], [300, 150])
    sig = 0.5 * (sigma[:, None] + sigma[None, :])
    d, r2 = ref.pair_separations(sim.positions()[0], 8.0, 8.0)
    assert (np.sqrt(r2) / sig).min() >= 1.0 - 1e-6  # placed apart by their own sigma_ij
    builds = sim.rebuild_count()
    for k in range(8):
        sim.advance(200 + 13 * k)
        pos = sim.positions()[0]
        want = ref.wca_forces_mixed(pos, 8.0, 8.0, sigma)
        np.testing.assert_allclose(sim.forces()[0], want, rtol=1e-4, atol=2e-3)
        d, r2 = ref.pair_separations(pos, 8.0, 8.0)
        assert (np.sqrt(r2) / sig).min() > 0.8
    assert (np.abs(want).sum(1) > 1).sum() > 50  # crowded
    assert sim.rebuild_count() - builds > 8


@pytest.mark.parametrize("graph_steps", [50, 0])
def test_replicas_of_several_species_equal_their_solo_runs(device, graph_steps):
    """A batch of replicas of three species (their own Pe, W, u0, H, phenotypes, diameters), the
    replicas differing in Pe, W, seed and their own light and strategy parameters: each replica's
    frames (every species) and state are its solo run's, bit for bit, with steps in graphs and
    without."""
    species = [{"name": "a", "n": 120, "motility": {"pe": 100.0, "w": 0.1}, "strategy": {"h": 60.0}},
               {"name": "b", "n": 90, "diameter": 1.4, "motility": {"u0": 0.6}, "phenotype_quantum": 0.5},
               {"name": "c", "n": 60, "phenotype": "none", "strategy": {"params": {"l": 0.002}}, "layer_width": 0.3}]
    base = mixed(device, species, performance={"graph_steps": graph_steps}, run={"dt": 0.004})
    replicas = [Replica(10.0, 0.8, 1, {"light.k_d": 1e-3}), Replica(1.0, 1.2, 2, {"light.tau_day": 2.0}),
                Replica(10.0, 0.8, 3)]
    batch = Simulation(base, replicas).advance(500)
    frames, state = batch.frames(), batch.state()
    n, s = base.swarm.n, 3
    for r, rep in enumerate(replicas):
        solo = Simulation(rep.config(base)).advance(500)
        f = solo.frames()
        for name in ("counts", "n_active", "p_up_mean", "track_position", "track_w", "z_star"):
            np.testing.assert_array_equal(getattr(frames, name)[r * s:(r + 1) * s], getattr(f, name),
                                          err_msg=f"{r} {name}")
        for key in ("position", "orientation", "w_down"):
            np.testing.assert_array_equal(state[key][r * n:(r + 1) * n], solo.state()[key], err_msg=f"{r} {key}")
    z = frames.by_species("z_star", 3)
    assert z[0, 0, 0] == 60.0 and z[0, 1, 0] == 100.0  # each species its own niche
    assert batch.rebuild_count() > 5


def target_depth_reference(z, z_star, speed, band):
    return np.where(z < z_star - band, -speed, np.where(z > z_star + band, speed, 0.0))


def test_species_of_different_strategy_kinds_each_swim_by_their_own(device):
    """A paper swimmer (Eq. 3) and a target-depth swimmer (OpenDrift's kind) in one column, in a
    batch of two replicas: the tracked swimmers' w is each kind's own formula at their depth and
    their own species' target depth (tests/reference.py; float32 tanh: 1e-6 absolute), and each
    replica is its solo run bit for bit."""
    species = [{"name": "photokinetic", "n": 150, "strategy": {"h": 80.0}},
               {"name": "tracker", "n": 150, "strategy": {"kind": "target_depth", "h": 150.0,
                                                          "params": {"speed": 0.7, "dead_band": 4.0}}}]
    base = mixed(device, species, light={"tau_day": 3.0, "k_d": 2e-3}, output={"every": 40, "tracks": 10},
                 swarm={"layer_width": 0.2})
    replicas = [Replica(10.0, 0.8, 1), Replica(1.0, 1.2, 2, {"strategy.params.l": 0.002})]
    batch = Simulation(base, replicas).advance(400)
    assert batch.device_state.kernels.module.startswith("warp_dvm_engine.warp_dvm_strategies_composite_Mixed_")
    frames, state = batch.frames(), batch.state()
    z = frames.by_species("track_position", 2)[..., 2]  # (replica, species, frame, track)
    w = frames.by_species("track_w", 2)
    z_star = frames.by_species("z_star", 2)
    np.testing.assert_allclose(w[:, 1], target_depth_reference(z[:, 1], z_star[:, 1, :, None], 0.7, 4.0), atol=1e-6)
    t = frames.step * base.run.dt
    for r, rep in enumerate(replicas):
        own = rep.config(base).replace(**{"swarm.species": [], "swarm.n": 150, "strategy.h": 80.0})
        w_down = batch.w_down()[r][:10]
        rate = ref.light_rate(z[r, 0], t[:, None], 3.0, 2e-3)
        want = ref.strategy(z[r, 0], z_star[r, 0, :, None], rate, 2e-3, own.w_up, w_down[None], paper_section(own).l,
                            paper_section(own).r, form=paper_section(own).form)
        np.testing.assert_allclose(w[r, 0], want, atol=1e-6)
        solo = Simulation(rep.config(base)).advance(400)
        f = solo.frames()
        for name in ("counts", "track_position", "track_w", "z_star"):
            np.testing.assert_array_equal(getattr(frames, name)[2 * r:2 * r + 2], getattr(f, name), err_msg=name)
        n = base.swarm.n
        np.testing.assert_array_equal(state["position"][r * n:(r + 1) * n], solo.state()["position"])
    assert (np.abs(w[:, 1]) > 0.5).any() and (w[:, 1] == 0).any()  # the tracker swam, and held in its band


def test_the_store_and_the_analysis_give_each_species_its_own(tmp_path):
    """A run of two species into a store: C_h, n_active, p_up_mean, z_star and the tracks carry a
    species dimension (xarray reads it, with the species' names), each species' C_h integrates to
    its n_active, and the analysis gives each species the mean and excess kurtosis of its own n(z)
    (recomputed here from the stored C_h) and its regime by its own niche; the figures draw each."""
    import xarray as xr

    species = [{"name": "shallow", "n": 100, "strategy": {"h": 50.0}},
               {"name": "deep", "n": 150, "diameter": 1.3, "motility": {"pe": 1.0}}]
    cfg = mixed("cpu", species, run={"steps": 600}, output={"every": 100, "tracks": 3, "bins": 60})
    result = run_experiment(cfg, tmp_path, progress=False)
    store = RunStore.open(tmp_path)
    assert store.species == ["shallow", "deep"]
    ds = xr.open_zarr(store.path)
    assert ds.C_h.dims == ("species", "time", "z") and list(ds.species.values) == ["shallow", "deep"]
    assert ds.n_active.dims == ("species", "time") and ds.z_star.dims == ("species", "time")
    tracks = xr.open_zarr(store.path, group="tracks")
    assert tracks.position.dims == ("species", "time", "track", "xyz")
    dz = 300.0 / 60
    counts = ds.C_h.values * (8.0 * 8.0 * dz)
    np.testing.assert_allclose(counts.sum(-1), ds.n_active.values, rtol=1e-5)
    np.testing.assert_array_equal(ds.n_active.values[:, 0], [100, 150])
    summary = json.loads((tmp_path / "summary.json").read_text())
    z = ds.z.values
    for k, sp in enumerate(summary["species"]):
        n_z = ds.C_h.values[k].astype(np.float64).mean(0)
        w = n_z / n_z.sum()
        mu = (w * z).sum()
        m2, m4 = (w * (z - mu) ** 2).sum(), (w * (z - mu) ** 4).sum()
        assert sp["name"] == species[k]["name"] and sp["n"] == species[k]["n"]
        assert sp["mu"] == pytest.approx(mu, rel=1e-9) and sp["alpha"] == pytest.approx(m4 / m2**2 - 3, rel=1e-9)
    assert summary["species"][0]["mu"] < 70 < summary["species"][1]["mu"]
    # each species tracks its own first output.tracks swimmers: at the last frame, those of the final state
    state, _ = store.read_checkpoint()
    unwrapped = np.c_[state["position"][:, :2] + state["image"] * 8.0, state["position"][:, 2]]
    for k, start in enumerate((0, 100)):
        np.testing.assert_allclose(tracks.position.values[k, -1], unwrapped[start:start + 3], atol=1e-4)
    assert {p.name for p in result.figures} == {"concentration.png", "depth_profile.png"}
    assert all(p.stat().st_size > 10_000 for p in result.figures)


def test_species_config_errors_name_the_key():
    def check(swarm, match, **extra):
        with pytest.raises(ConfigError, match=match) as err:
            resolve(Config.from_dict({"swarm": swarm, **extra}))
        assert "\n" not in str(err.value)

    two = [{"name": "a", "n": 50}, {"name": "b", "n": 50}]
    check({"n": 120, "species": two}, r"^swarm.n: must equal the species' total N = 100")
    check({"n": 100, "species": [two[0], {"name": "a", "n": 50}]}, r"^swarm.species\[1\].name: must be a unique")
    check({"n": 100, "species": [two[0], {**two[1], "diameter": -1.0}]}, r"^swarm.species\[1\].diameter: must be > 0")
    check({"n": 100, "species": [{**two[0], "motility": {"d_t": 0.1}}, two[1]]},
          r"^swarm.species\[0\].motility.d_t: a species may set only motility")
    check({"n": 100, "species": [two[0], {**two[1], "motility": {"pe": -2}}]},
          r"^swarm.species\[1\].motility.pe: must be > 0")
    check({"n": 100, "species": [two[0], {**two[1], "strategy": {"h": 9000.0}}]},
          r"^swarm.species\[1\].strategy.h: the niche H = 9000.0 lies below the bottom")
    check({"n": 100, "species": [two[0], {**two[1], "strategy": {"kind": "wander"}}]},
          r"^swarm.species\[1\].strategy.kind: unknown 'wander'")
    check({"n": 100, "species": [two[0], {**two[1], "strategy": {"kind": "target_depth", "params": {"sped": 1}}}]},
          r"^swarm.species\[1\].strategy.params.sped: unknown key")
    check({"n": 100, "species": [two[0], {**two[1], "colour": "red"}]}, r"^swarm.species\[1\].colour: unknown key")
    check({"n": 100, "species": two}, r"^output.tracks: cannot track 60 swimmers of each species",
          output={"tracks": 60})
    check({"n": 100, "species": {"a": 1}}, r"^swarm.species: must be a list")
    check({"n": 20000, "species": [{"name": "a", "n": 10000, "diameter": 2.0}, {"name": "b", "n": 10000}]},
          r"^swarm.n: the species are too dense to place", domain={"lx": 10.0, "ly": 10.0})


def test_two_species_runs_from_the_command_line_as_a_batched_sweep(tmp_path):
    """``+experiment=two_species`` in a batched sweep over Pe (a tiny N: the species share it as
    they share the experiment's): every replica's summary has both species, each with its own
    mu / Lz, the phase diagram aggregates the whole column (the species pooled), and the figures
    are drawn per species."""
    import subprocess
    import sys

    from warp_dvm.phase_diagram import aggregate

    run_dir = tmp_path / "sweep"
    res = subprocess.run([sys.executable, "-m", "warp_dvm", "+experiment=two_species", "+sweep=phase_diagram",
                          "sweep.mode=batched", "sweep.pe=[1,10]", "sweep.w=[0.8]", "swarm.n=40", "domain.lx=8",
                          "domain.ly=8", "run.steps=400", "output.every=100", "output.tracks=4", "run.device=cpu",
                          f"hydra.run.dir={run_dir}"], capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert [r["pe"] for r in summary["replicas"]] == [1.0, 10.0]
    for r in summary["replicas"]:
        assert [sp["name"] for sp in r["species"]] == ["deep_migrator", "surface_dweller"]
        assert [sp["n"] for sp in r["species"]] == [20, 20]
    store = RunStore.open(run_dir)
    assert store.group["C_h"].shape[:2] == (2, 2)  # (replica, species, time, z)
    phase = aggregate(run_dir)
    for k, r in enumerate(summary["replicas"]):  # the whole column, as the pooled summary has it
        assert phase.mu[k] / 4000.0 == pytest.approx(r["mu_over_lz"], rel=1e-9)
    assert (run_dir / "concentration_r1.png").exists() and (run_dir / "depth_profile_r0.png").exists()


def test_a_species_strategy_params_go_over_the_configs():
    """A species that keeps the config's strategy kind sets its own ``strategy.params`` key by
    key over the config's (a species of its own R keeps the config's L and form); a species of
    another kind takes only its own parameters."""
    from warp_dvm.species import species_configs

    def two(strategy_b):
        return Config.from_dict({"strategy": {"params": {"l": 0.002, "form": "printed"}}, "output": {"tracks": 0},
                                 "swarm": {
            "n": 20, "species": [{"name": "a", "n": 10}, {"name": "b", "n": 10, "strategy": strategy_b}]}})

    a, b = species_configs(two({"params": {"r": 0.001}}))
    assert a.strategy.params == {"l": 0.002, "form": "printed"}
    assert b.strategy.params == {"l": 0.002, "form": "printed", "r": 0.001}
    assert (paper_section(b).l, paper_section(b).r, paper_section(b).form) == (0.002, 0.001, "printed")
    _, same = species_configs(two({"kind": "paper", "params": {"r": 0.001}}))
    assert same == b  # naming the config's own kind is keeping it
    _, other = species_configs(two({"kind": "target_depth", "params": {"speed": 1.0}}))
    assert other.strategy.params == {"speed": 1.0}
    _, bare = species_configs(two({"kind": "target_depth"}))
    assert bare.strategy.params == {}
    with pytest.raises(ConfigError, match=r"^swarm.species\[1\].strategy.params.r: must be finite"):
        resolve(two({"params": {"r": float("nan")}}))


def test_a_store_written_with_the_paper_strategys_old_keys_opens_and_resumes(tmp_path, device):
    """A store whose config and replica overrides hold the paper strategy's old keys
    (``strategy.l``, ..., as 0.2 wrote them) opens without a warning as the run it was, and the
    same run, asked with the new keys, resumes it."""
    import warnings

    cfg = Config.from_dict({**MIXED, "swarm": {"n": 40}, "strategy": {"h": 100.0, "params": {"l": 0.002}},
                            "run": {"dt": 0.002, "device": device, "steps": 240},
                            "output": {"every": 60, "tracks": 2, "checkpoint_every": 120, "figures": False}})
    replicas = [Replica(10.0, 0.8, 0), Replica(1.0, 1.2, 1, {"strategy.params.r": 0.0})]
    run_dir = tmp_path / "run"
    run_experiment(cfg, run_dir, replicas=replicas, progress=False)
    store = RunStore.open(run_dir / "run.zarr", mode="r+")
    old = store.attrs["config"]
    params = old["strategy"].pop("params")
    old["strategy"].update(l=params["l"], r=0.0008612730286467723, form="richards", branch="target",
                           surface="clamp")
    store.set_attrs(config=old, replica_overrides=[{}, {"strategy.r": 0.0}], status="interrupted")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        reopened = RunStore.open(run_dir / "run.zarr")
        assert reopened.config == cfg
        assert reopened.replicas == replicas
        assert [paper_section(c).r for c in reopened.replica_configs()] == [0.0008612730286467723, 0.0]
    result = run_experiment(cfg.replace(**{"run.resume": True}), run_dir, replicas=replicas, progress=False)
    assert RunStore.open(run_dir / "run.zarr").status == "complete"
    assert result is not None
