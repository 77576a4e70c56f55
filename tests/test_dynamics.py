"""Statistical physics of the step kernel against analytic results (tests/reference.py)."""

import numpy as np
import pytest
import reference as ref

from warp_dvm import Config, Simulation
from warp_dvm.forces import WCA_CUTOFF
from warp_dvm.stepping import Stepper


@pytest.mark.parametrize("lam", [2.0, 10.0])
def test_gyrotaxis_reaches_langevin_alignment(ideal, lam):
    """No light, strategy or interaction: <up.p> -> coth(lambda) - 1/lambda, lambda = 1/(D_R tau_G)."""
    cfg = ideal(**{"swarm.n": 4000, "motility.pe": lam, "motility.tau_g": 1.0, "output.every": 250})
    sim = Simulation(cfg).advance(2500)  # 5 tau_G: relaxation time <= 1 tau_G
    sim.frames()
    sim.advance(5000)  # average over 10 tau_G, ~10 independent samples of 4000 swimmers
    measured = sim.frames().p_up_mean[0].mean()
    # statistical error: sd(up.p) <= 0.6, over ~4e4 independent values: 0.003; the Euler bias
    # of the drift is O(dt / tau_G) = 2e-3. Tolerance 0.012 = 4 standard errors plus bias.
    assert measured == pytest.approx(ref.langevin(lam), abs=0.012)


def test_free_rotation_decorrelates_as_exp_minus_2_dr_t(ideal):
    cfg = ideal(**{"swarm.n": 10000, "motility.pe": 2.0, "motility.tau_g": None})
    sim = Simulation(cfg)
    p0 = sim.orientations()[0]
    d_r = cfg.rotational_diffusion
    for t in (0.1, 0.25, 0.5, 1.0):
        sim.advance(int(round(t / cfg.run.dt)) - sim.step)
        corr = (sim.orientations()[0] * p0).sum(1).mean()
        # sd of p(t).p(0) <= 0.6 over 1e4 swimmers: 0.006; the exact-rotation scheme's bias in
        # the decay rate is (2 D_R dt) / 6 ~ 1e-4 relative. Tolerance 0.025 = 4 sd.
        assert corr == pytest.approx(np.exp(-2 * d_r * t), abs=0.025), t


def test_free_swimmers_follow_active_brownian_msd(ideal):
    cfg = ideal(**{"swarm.n": 8000, "motility.pe": 1.0, "motility.tau_g": None, "motility.d_t": 0.05})
    sim = Simulation(cfg)
    r0 = sim.positions(unwrapped=True)[0]
    d_r = cfg.rotational_diffusion
    for t in (0.2, 1.0, 3.0, 8.0):
        sim.advance(int(round(t / cfg.run.dt)) - sim.step)
        msd = ((sim.positions(unwrapped=True)[0] - r0) ** 2).sum(1).mean()
        want = ref.abp_msd(t, cfg.motility.u0, d_r, cfg.motility.d_t)
        # the squared displacement has a relative sd of about sqrt(2/3) per swimmer, so the mean
        # over 8000 has ~1%; tolerance 4% (the swimmers start at H = 400: no surface contact)
        assert msd == pytest.approx(want, rel=0.04), t


def test_surface_is_never_crossed_and_counts_add_up(device):
    """A shallow column where the strategy drives swimmers to the surface and others out of the
    bottom. A swimmer that left lies below the column beyond the reach of any swimmer in it
    (cutoff + the largest two displacement budgets, cutoff + budget_cap skin): a list that
    overflowed falls back on the hash grid, which pairs swimmers by distance alone, so one left
    just below the bottom would still push those above it."""
    cfg = Config.from_dict({
        "swarm": {"n": 1500, "layer_width": 0.5, "phenotype_quantum": 0.5}, "domain": {"lx": 20.0, "ly": 20.0,
                                                                                        "lz": 60.0},
        "motility": {"pe": 10.0, "w": 1.5},
        # Eq. 3 printed, with a weak bias (L = 6.7 k_d): its wide phenotype spread sends the slow
        # divers to the surface and the fast ones out of the bottom
        "strategy": {"h": 20.0, "params": {"form": "printed", "l": 0.004992886666666667, "r": 0.0}},
        "light": {"tau_day": 20.0, "i_star": 0.5},
        "run": {"dt": 0.004, "device": device}, "output": {"every": 50, "tracks": 10, "bins": 30}})
    sim = Simulation(cfg)
    exited_before = 0
    n_active = []
    pressed = 0
    for _ in range(30):
        sim.advance(100)
        pos = sim.positions()[0]
        inside = sim.active()[0]
        assert pos[inside, 2].min() >= 0.0
        exited = int((~inside).sum())
        assert (pos[~inside, 2] > cfg.domain.lz + WCA_CUTOFF + cfg.performance.budget_cap * cfg.performance.skin).all()
        assert exited >= exited_before  # exited swimmers never come back
        exited_before = exited
        n_active.append(int(inside.sum()))
        pressed += int((pos[inside, 2] < 0.5).sum())
    frames = sim.frames()
    assert np.array_equal(frames.n_active[0, 2::2], n_active)  # observer count = direct count
    assert np.array_equal(frames.counts[0].sum(1), frames.n_active[0])  # C_h holds only the active
    assert 0 < exited_before < cfg.swarm.n  # the check did see both populations
    assert pressed > 30  # and swimmers pressed at the surface
    tracks = frames.track_position[0]
    assert np.all(np.isnan(tracks[-1]).all(1) | (tracks[-1][:, 2] >= 0))


def test_crowded_layer_keeps_swimmers_apart(device):
    """Strategy without light pushes everyone into the niche: no pair closer than 0.8 sigma.

    Every swimmer has w_down = 2 (no phenotypes): above H it dives at w_down - u0 <up.p> = 1.1,
    below H it rises at 1/2 (w_up - w_down) + u0 <up.p> = 0.9 (L >> k_d), so the layer packs.
    """
    lx = ly = 12.0
    cfg = Config.from_dict({
        "swarm": {"n": 1200, "layer_width": 0.05, "phenotype": "none"}, "domain": {"lx": lx, "ly": ly, "lz": 200.0},
        "motility": {"pe": 10.0, "w": 1.0}, "strategy": {"h": 100.0, "params": {"l": 1.0}}, "light": {"enabled": False},
        "run": {"dt": 0.002, "device": device}, "output": {"every": 100, "tracks": 0}})
    sim = Simulation(cfg)
    thickness = []
    for _ in range(10):
        sim.advance(500)
        pos = sim.positions()[0]
        assert ref.min_pair_distance(pos, lx, ly) > 0.8
        thickness.append(pos[:, 2].std())
    # the layer is really crowded: 1200 swimmers over 144 sigma^2 packed into a few sigma
    assert thickness[-1] < 4.0 and 1200 / (lx * ly * 4 * thickness[-1]) > 0.4


def test_same_seed_same_numbers_other_seed_not(device):
    def run(seed):
        cfg = Config.from_dict({"swarm": {"n": 800}, "domain": {"lx": 10.0, "ly": 10.0},
                                "light": {"tau_day": 10.0}, "strategy": {"h": 400.0},
                                "run": {"dt": 0.002, "seed": seed, "device": device},
                                "output": {"every": 50, "tracks": 5}})
        sim = Simulation(cfg).advance(600)
        return sim.frames(), sim.state()

    (fa, sa), (fb, sb), (fc, sc) = run(7), run(7), run(8)
    for name in ("counts", "n_active", "p_up_mean", "track_position", "track_orientation"):
        np.testing.assert_array_equal(getattr(fa, name), getattr(fb, name))
    for key in ("position", "orientation", "image", "w_down"):
        np.testing.assert_array_equal(sa[key], sb[key])
    assert not np.array_equal(sa["position"], sc["position"])
    assert not np.array_equal(fa.p_up_mean, fc.p_up_mean)


def test_day_of_each_step_is_the_light_field_then(ideal):
    """Before each group of steps one small kernel computes z_*(t) and d tau / dt of each of its
    steps, which every swimmer of that step reads. Against the formulas of docs/model.md
    (tests/reference.py) at t = (step + offset) dt. With a 4 tau_G day d tau / dt changes by about
    0.3 % a step, so a day one step off fails by ~1e-2 relative; the tolerance, 2e-5 relative,
    is float32 rounding of the phase and of the powers."""
    cfg = ideal(**{"light.enabled": True, "strategy.enabled": True, "light.tau_day": 4.0,
                   "strategy.h": 5.0, "light.k_d": 0.01, "output.every": 1000})
    # ideal swimmers: no rebuild stops a group, so the last advance is one group of 30 steps
    # (t = 0.8 to 0.86, late morning: z_* rises from 6 to 12)
    sim = Simulation(cfg).advance(400).advance(30)
    days = sim.stepper.days.numpy()[:30, 0]  # the day table of the last group, of the one parameter set
    t = (400 + np.arange(30)) * cfg.run.dt
    np.testing.assert_allclose(days["tau_rate"], ref.day_cycle_rate(t, 4.0), rtol=2e-5)
    np.testing.assert_allclose(days["z_star"], ref.target_depth(t, 4.0, 0.01, 5.0), rtol=2e-5)
    assert np.ptp(days["z_star"]) > 4.0  # the target depth does move over these steps


def test_groups_of_any_length_change_no_bit(device):
    """The same run advanced in one call (groups of up to 50 steps) and one step at a time (groups
    of one step): the same bits. With a 4 tau_G day and dim light (I0 = 1e-3, so that the tanh
    response of Eq. 3 stays off its plateaus) every swimmer below z_* feels each step's own day."""

    def config():
        # whole-u0 phenotypes and L = 0.0025 (not the calibrated defaults): divers fast enough
        # that the list is rebuilt along the way
        return Config.from_dict({"swarm": {"n": 400, "phenotype_quantum": 1.0},
                                 "domain": {"lx": 10.0, "ly": 10.0, "lz": 60.0},
                                 "light": {"tau_day": 4.0, "i0": 1e-3, "k_d": 1e-4},
                                 "strategy": {"h": 20.0, "params": {"l": 0.0025}},
                                 "run": {"dt": 0.002, "device": device}, "output": {"every": 100, "tracks": 0}})

    first = Simulation(config()).advance(300)
    whole = first.state()
    assert first.rebuild_count() > 8  # groups did stop at rebuilds along the way
    sim = Simulation(config())
    for _ in range(300):
        sim.advance(1)
    for key in ("position", "orientation", "image"):
        np.testing.assert_array_equal(whole[key], sim.state()[key])


def test_prepared_graphs_change_no_bit_and_leave_none_to_capture(device):
    """prepare_graphs() makes the graph of every group length from either position buffer with
    groups that take no step. A run prepared at step 137 (where the spare position buffer holds
    the grid's points, not a copy of the positions) equals the same run unprepared bit for bit
    (state, frames, list builds); a second call has nothing left to make, and the run captures
    no graph while stepping on, where the unprepared run still captures some. So does a run
    prepared before its first step. Graphs of at most 7 steps: 14 of them, and a short run meets
    most lengths."""
    # Eq. 3 printed with a weak night bias and the wide phenotype spread: divers fast enough to keep
    # the lists rebuilding, whatever the calibrated defaults
    cfg = Config.from_dict({"swarm": {"n": 400, "layer_width": 0.05, "phenotype_quantum": 0.5},
                            "domain": {"lx": 8.0, "ly": 8.0, "lz": 300.0}, "motility": {"pe": 10.0, "w": 1.2},
                            "strategy": {"h": 100.0,
                                         "params": {"form": "printed", "l": 0.004992886666666667, "r": 0.0}},
                            "light": {"tau_day": 3.0, "i_star": 0.5},
                            "run": {"dt": 0.002, "device": device}, "output": {"every": 60, "tracks": 5},
                            "performance": {"graph_steps": 7}})
    runs = []
    for prepare in (False, True):
        sim = Simulation(cfg).advance(137)
        made = [sim.engine_statistics()["graphs_launched"]] + (
            [sim.prepare_graphs(), sim.prepare_graphs()] if prepare else [])
        graphs = sim.engine_statistics()["graphs_captured"]
        sim.advance(463)
        runs.append((sim.state(), sim.frames(), sim.rebuild_count(), made,
                     sim.engine_statistics()["graphs_captured"] - graphs))
    (plain, plain_frames, plain_builds, _, captured), (state, frames, builds, made, captured_prepared) = runs
    assert made[1:] == [14 - made[0], 0] and made[1] > 0  # the lengths met by step 137, then all the others
    assert captured_prepared == 0 and captured > 0
    assert plain_builds > 20 and builds == plain_builds and state["step"] == 600
    for key in ("position", "orientation", "image"):
        np.testing.assert_array_equal(state[key], plain[key], err_msg=key)
    np.testing.assert_array_equal(frames.counts, plain_frames.counts)
    # prepared before its first step too (before any span of steps has ended)
    sim = Simulation(cfg)
    before = sim.state()
    assert sim.prepare_graphs() == 14
    for key in ("position", "orientation", "image"):  # not a step taken
        np.testing.assert_array_equal(sim.state()[key], before[key], err_msg=key)
    early = sim.advance(600).state()
    for key in ("position", "orientation", "image"):
        np.testing.assert_array_equal(early[key], plain[key], err_msg=key)


def advance_counted(sim: Simulation, steps: int, monkeypatch) -> tuple[dict, int]:
    """Advance ``steps`` steps, counting the host's reads of the device and the step launches
    (skipped or not); returns the counts and the list builds done."""
    counts = {"reads": 0, "launched": 0}
    read, run_group = Stepper.read_control, Stepper.run_group

    def counted_read(self):
        counts["reads"] += 1
        read(self)

    def counted_group(self, k):
        counts["launched"] += k
        run_group(self, k)

    monkeypatch.setattr(Stepper, "read_control", counted_read)
    monkeypatch.setattr(Stepper, "run_group", counted_group)
    builds = sim.rebuild_count()
    sim.advance(steps)
    return counts, sim.rebuild_count() - builds


def test_groups_run_back_to_back_with_one_device_read_per_output_frame(device, monkeypatch):
    """The host plans the groups of each span between output frames from the last interval
    between list builds and reads the device once per span, not once per group; a step skipped
    after a group's stop costs a launch. Over 1000 steps of a crowded layer (frames every 100
    steps, a build every ~20 steps): at most 15 reads (10 spans, and a span whose plan fell
    short reads once more) and at most 15 % more launches than steps (one margin step a group).
    Without the plan (a read per group) there would be ~60 reads."""
    # whole-u0 phenotypes and L = 0.0025: fast divers that keep the list rebuilding, whatever
    # the calibrated defaults
    cfg = Config.from_dict({"swarm": {"n": 2000, "initial": "layer", "layer_width": 0.0125, "phenotype_quantum": 1.0},
                            "domain": {"lx": 18.0, "ly": 18.0}, "motility": {"pe": 10.0, "w": 0.8},
                            "strategy": {"params": {"l": 0.0025, "r": 0.0, "form": "printed"}},
                            "light": {"i_star": 0.5},
                            "run": {"dt": 0.002, "device": device}, "output": {"every": 100, "tracks": 0}})
    sim = Simulation(cfg).advance(300)
    counts, builds = advance_counted(sim, 1000, monkeypatch)
    assert sim.step == 1300
    assert builds >= 30  # the groups did stop at rebuilds
    assert counts["reads"] <= 15
    assert counts["launched"] <= 1150


def test_intervals_longer_than_a_group_skip_few_steps(device, monkeypatch):
    """Where lists outlast a group (dilute swimmers, no light: a build every ~75 steps, groups
    of at most 50), the plan takes a whole group and then one to the expected rebuild, not a
    whole group again: at most 12.5 % more launches than steps over 2000 steps (8 % on the CPU;
    a plan of whole groups launched 19 % more, and ~35 % more at the density of the LAMMPS
    side by side)."""
    cfg = Config.from_dict({"swarm": {"n": 1000, "initial": "uniform"},
                            "domain": {"lx": 10.0, "ly": 10.0, "lz": 83.3},
                            "motility": {"pe": 10.0, "tau_g": None}, "light": {"enabled": False},
                            "strategy": {"enabled": False, "h": 1.0},
                            "run": {"dt": 0.002, "device": device}, "output": {"every": 2000, "tracks": 0}})
    sim = Simulation(cfg).advance(500)
    counts, builds = advance_counted(sim, 2000, monkeypatch)
    assert sim.step == 2500
    assert 2000 / 100 < builds < 2000 / 50  # intervals between 50 and 100
    assert counts["launched"] <= 2250


@pytest.mark.parametrize("quantum", [1.0, 0.5])
def test_phenotypes_are_poisson_multiples_of_their_quantum_with_mean_w_w_up(ideal, quantum):
    """w_down,i = q u0 k_i, k_i ~ Poisson(W w_up / (q u0)) (docs/model.md; the quantum q is
    ``swarm.phenotype_quantum``, 1 by default), against the Poisson law. u0 = 0.5, w_up = 1.5
    and W = 0.6 keep the three apart (mean k = 1.8 at q = 1), so a mean of W u0 or of W instead
    of W w_up is off by a factor of 3 or 1.5. Over N = 20000 swimmers the sample mean of k has an
    sd of sqrt(mu / N) (0.0095 at q = 1), its sample variance one of sqrt((mu + 2 mu^2) / N)
    (0.020) and the fraction of k = 0 one of sqrt(p0 (1 - p0) / N) (0.0028): the tolerances are
    four of each. With ``phenotype: none`` every swimmer has the mean."""
    u0, w_up, w, n = 0.5, 1.5, 0.6, 20000
    cfg = ideal(**{"swarm.n": n, "motility.u0": u0, "motility.w_up": w_up, "motility.w": w,
                   "swarm.phenotype_quantum": quantum})
    w_down = Simulation(cfg).w_down().astype(np.float64)
    k = w_down / (quantum * u0)
    np.testing.assert_allclose(k, np.round(k), rtol=0, atol=1e-5)  # float32 q u0 k
    k = np.round(k)
    mean = w * w_up / (quantum * u0)
    p0 = np.exp(-mean)
    assert k.mean() == pytest.approx(mean, abs=4 * np.sqrt(mean / n))
    assert k.var() == pytest.approx(mean, abs=4 * np.sqrt((mean + 2 * mean**2) / n))
    assert (k == 0).mean() == pytest.approx(p0, abs=4 * np.sqrt(p0 * (1 - p0) / n))
    same = Simulation(cfg.replace(**{"swarm.phenotype": "none"})).w_down()
    np.testing.assert_allclose(same, w * w_up, rtol=1e-6)
