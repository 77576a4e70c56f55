"""The readings of n(z) (``analysis.profile``, ``analysis.exits``): the organisms' time-averaged
depths recorded on the device against a naive average of the positions read frame by frame, and
the profiles built from them and from C_h against NumPy histograms."""

import numpy as np
import pytest
import torch

from warp_dvm import Config, Simulation
from warp_dvm.analysis import organism_histogram, profile_of, summarize, window_mask


@pytest.fixture
def leaking(device):
    """A short column (lz = 60, the niche at 50) with a strong downward swim at night (Eq. 3's
    w_up / 2 - w_down / 2 = -u0 for L >> k_d), so that swimmers leave through the bottom during
    the analysis window, and frames every 40 steps."""
    def make(**overrides):
        base = {"swarm": {"n": 60, "phenotype": "none"}, "domain": {"lx": 12.0, "ly": 12.0, "lz": 60.0},
                "motility": {"pe": 10.0, "w": 2.0, "tau_g": None}, "light": {"enabled": False},
                "strategy": {"h": 50.0, "params": {"l": 1.0}}, "interaction": {"enabled": False},
                "run": {"dt": 0.004, "device": device, "steps": 2400},
                "output": {"every": 40, "tracks": 0, "bins": 30},
                "analysis": {"profile": "organism_mean", "window_start": 0.1 / 1500}}
        return Config.from_dict(base).replace(**overrides)
    return make


def naive_organism_depths(cfg):
    """Each swimmer's depth read at every output frame of the window (t >= window_start), averaged
    over the frames it was in the column: what the device's sums must equal."""
    sim = Simulation(cfg.replace(**{"analysis.profile": "concentration"}))
    start = cfg.analysis.window_start * cfg.light.tau_day
    total = np.zeros(cfg.swarm.n)
    frames = np.zeros(cfg.swarm.n)
    window = 0
    for step in range(0, cfg.n_steps + 1, cfg.output.every):
        if step:
            sim.advance(cfg.output.every)
        if step * cfg.run.dt < start:
            continue
        z = sim.positions(unwrapped=True)[0, :, 2].astype(np.float64)
        inside = sim.active()[0]
        total += np.where(inside, z, 0.0)
        frames += inside
        window += 1
    return np.where(frames > 0, total / np.maximum(frames, 1), np.nan), frames / window


def test_organism_depths_match_the_positions_frame_by_frame(leaking):
    """The device's per-swimmer sums against the positions read frame by frame: the same float32
    depths summed in float64, so equal to 1e-9 relative; the swimmers that leave (a third or more
    here) have a share of the window below 1, the others 1."""
    cfg = leaking()
    got = Simulation(cfg).advance(cfg.n_steps).organism_depths()
    depth, share = naive_organism_depths(cfg)
    np.testing.assert_allclose(got["in_column"][0], share, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got["depth"][0], depth, rtol=1e-9)
    assert 0.3 <= np.mean(share < 1) < 1.0  # exits in the window, and swimmers that stay


def test_organism_sums_resume_bit_for_bit(leaking):
    """A run resumed from its state halfway (the sums travel in the state, as in a checkpoint)
    ends with the sums of the run that never stopped."""
    cfg = leaking()
    whole = Simulation(cfg).advance(cfg.n_steps).organism_depths()
    first = Simulation(cfg).advance(1200)
    resumed = Simulation(cfg, state=first.state()).advance(cfg.n_steps - 1200).organism_depths()
    for key in ("depth", "in_column"):
        np.testing.assert_array_equal(resumed[key], whole[key])


def test_organism_histogram_readings():
    """``removed``: organisms at their in-column mean, weighted by their share; ``at_bottom``: the
    time after leaving counted at Lz, weight 1. Checked on hand-made values."""
    cfg = Config.from_dict({"domain": {"lx": 2.0, "ly": 5.0, "lz": 100.0}, "output": {"bins": 10}})
    depth = torch.tensor([5.0, 15.0, 95.0, float("nan")])
    share = torch.tensor([1.0, 0.5, 0.25, 0.0])
    per_bin = 1.0 / (2.0 * 5.0 * 10.0)
    removed = organism_histogram(depth, share, cfg) / per_bin
    np.testing.assert_allclose(removed.numpy(), [1, 0.5, 0, 0, 0, 0, 0, 0, 0, 0.25])
    bottom = organism_histogram(depth, share, cfg.replace(**{"analysis.exits": "at_bottom"})) / per_bin
    # 15 * 0.5 + 100 * 0.5 = 57.5 (bin 5); 95 * 0.25 + 75 = 98.75 (bin 9); never in: at 100 (bin 9)
    np.testing.assert_allclose(bottom.numpy(), [1, 0, 0, 0, 0, 1, 0, 0, 0, 2])


def test_exits_at_bottom_add_the_swimmers_that_left(leaking):
    """``exits=at_bottom`` on the concentration: n(z) is the removed reading plus (N - n_active) /
    (lx ly dz) averaged over the window, in the deepest bin only; mu moves deeper."""
    cfg = leaking(**{"analysis.profile": "concentration"})
    sim = Simulation(cfg).advance(cfg.n_steps)
    f = sim.frames()
    c = torch.as_tensor(f.c_h(cfg.domain.lx, cfg.domain.ly, cfg.domain.lz)[0], dtype=torch.float64)
    t = torch.as_tensor(f.step * cfg.run.dt)
    mask = window_mask(t, cfg.light.tau_day, cfg.analysis.window_start, None)
    active = torch.as_tensor(f.n_active[0])
    removed = profile_of(cfg, c, mask, active)
    bottom = profile_of(cfg.replace(**{"analysis.exits": "at_bottom"}), c, mask, active)
    dz = cfg.domain.lz / cfg.output.bins
    gone = ((cfg.swarm.n - f.n_active[0][mask.numpy()]) / (cfg.domain.lx * cfg.domain.ly * dz)).mean()
    np.testing.assert_allclose((bottom - removed).numpy()[:-1], 0.0)
    np.testing.assert_allclose(float(bottom[-1] - removed[-1]), gone, rtol=1e-12)
    assert gone > 0
    z = 0.5 * (np.arange(cfg.output.bins) + 0.5) * 2 * dz
    s = summarize(cfg, t.numpy(), z, c[None].numpy(), f.p_up_mean, f.n_active)[0]
    s_bottom = summarize(cfg.replace(**{"analysis.exits": "at_bottom"}), t.numpy(), z, c[None].numpy(), f.p_up_mean,
                         f.n_active)[0]
    assert s_bottom.mu > s.mu and (s.profile, s_bottom.exits) == ("concentration", "at_bottom")


def test_run_records_the_organisms_and_summarises_by_them(leaking, tmp_path):
    """A run under ``organism_mean`` writes the organisms' depths into its store, and summary.json
    reads n(z) from them: its mu is the mean of the histogram the device's sums give."""
    from warp_dvm.runner import run_experiment
    from warp_dvm.store import RunStore

    cfg = leaking(**{"output.figures": False})
    result = run_experiment(cfg, tmp_path, progress=False)
    store = RunStore.open(tmp_path)
    organisms = store.read_organisms()
    want = Simulation(cfg).advance(cfg.n_steps).organism_depths()
    np.testing.assert_allclose(organisms["depth"], want["depth"][0], rtol=1e-6)
    n = organism_histogram(torch.as_tensor(organisms["depth"]), torch.as_tensor(organisms["in_column"]), cfg)
    z = store.read("z")
    assert result.summary["mu"] == pytest.approx(float((n.numpy() * z).sum() / n.numpy().sum()), rel=1e-9)
    assert result.summary["profile"] == "organism_mean"
