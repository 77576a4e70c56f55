"""The continuum twin (warp_dvm.continuum) against what it stands for, never only against itself:
Eq. 3 and the light against the engine's own Warp functions; the transport coefficients against
their limits, an independent quadrature and a run of free swimmers; the solver against an
exact stationary profile and its second scheme; the command line against the swarm's store
readers."""

import itertools
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
import torch
from scipy.integrate import quad

from warp_dvm import Config, Replica, Simulation
from warp_dvm.config import BRANCH_RULES, FORMS, I_STAR_REFERENCES, SURFACE_RULES, TARGET_RULES, ConfigError
from warp_dvm.continuum import coefficients, dispersion, dispersion_torch, solve
from warp_dvm.continuum.dispersion import langevin
from warp_dvm.continuum.model import continuum_form_of, day_at, phenotype_classes, strategy_terms
from warp_dvm.continuum.runner import MODEL
from warp_dvm.store import RunStore
from warp_dvm.strategies.paper import paper_section

#: float32's unit roundoff: the engine evaluates the light and Eq. 3 in float32, the twin in float64.
EPS32 = 2.0**-24
#: The set these checks were written for (the calibration's stage-4 shared set: L = k_d / 0.15,
#: R = 0, I_* = 0.5, q = 0.5, the printed form), so that the numbers they quote hold whatever the
#: calibrated defaults become.
PINNED = {"light.i_star": 0.5, "strategy.params.l": math.log(20.0) / 4000.0 / 0.15, "strategy.params.r": 0.0,
          "strategy.params.form": "printed", "swarm.phenotype_quantum": 0.5}


def pinned(**overrides) -> Config:
    return Config().replace(**{**PINNED, **overrides})


@pytest.fixture(autouse=True)
def one_thread():
    """These tensors are small: torch's threads would wait on each other longer than they work."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


# ---------------------------------------------------------------------------- Eq. 3 is defined once
READINGS = list(itertools.product(FORMS, TARGET_RULES, BRANCH_RULES, SURFACE_RULES, I_STAR_REFERENCES))


def test_eq3_and_light_equal_the_engines_on_a_grid():
    """The twin's torch Eqs. 1-3 (``day_at``, ``strategy_terms``) against the engine's Warp functions
    as the step calls them (``Simulation.sample_strategy``), in all 48 readings (form x target x
    branch x surface x I_* reference), each at the shared L, R = 0 and at a sharp L = k_d / 5 with
    R = 2 k_d (Richards' dead band), on 301 times over two days x 44 depths x 4 phenotypes.

    Tolerances are float32's (eps = 2^-24): the engine rounds the day's phase, tau, the isolume's
    logarithm and Eq. 3's tanh arguments A = -(S +- R) / L in float32, the twin works in float64.
    The phase comes from a float32 fraction of the day, an error of about 2 pi eps, which the steepest
    slope of dI/dt (about three times its largest value per radian) makes 32 eps of its largest value;
    A then carries a few eps (1 + |A|) plus that error over L, and w (w_up / 2 + 1.5 w_down) times it:
    the bound is (w_up + w_down) [8 eps (1 + |A1| + |A2|) + 32 eps max |dI/dt| / L] (the largest error
    seen is a fifth of it). z_* = ln(I0 tau / I_*) / k_d carries the logarithm's eps and the phase's
    error through d ln tau / dt, and near the darkest moment (printed target) float32's 1 - sin theta
    loses digits: bound 8 eps |z_*| + eps (8 + 2 tau_day |d tau / dt| / tau + 2 b / (1 - sin theta)) / k_d.
    Samples within 0.05 sigma of the branch's edge (z_*, or
    z_iso for the light branch) are left out: there float32 and float64 may take different branches."""
    base = pinned(**{"swarm.n": 1, "interaction.enabled": False, "output.tracks": 0, "run.device": "cpu",
                     "run.steps": 0, "swarm.phenotype": "none"})
    k_d = base.k_d
    sets = [{}, {"strategy.params.l": k_d / 5, "strategy.params.r": 2 * k_d}]
    replicas = [Replica(10.0, 0.8, 0, {"strategy.params.form": f, "strategy.target": t, "strategy.params.branch": b,
                                       "strategy.params.surface": s, "light.i_star_relative_to": i, **extra})
                for (f, t, b, s, i) in READINGS for extra in sets]
    sim = Simulation(base, replicas)
    day = int(round(base.light.tau_day / base.run.dt))
    z = np.concatenate([[0.0, 1e-3], np.linspace(0.0, 1500.0, 40), [3999.0]]).astype(np.float32)
    steps, depth, w_down = (a.ravel() for a in np.meshgrid(
        np.linspace(0, 2 * day, 301).astype(np.int64), z, np.array([0.0, 0.5, 1.6, 7.0], np.float32),
        indexing="ij"))
    t = torch.tensor(steps * base.run.dt, dtype=torch.float64)
    zz = torch.tensor(depth.astype(np.float64))
    left_out = 0
    for r, rep in enumerate(replicas):
        engine = sim.sample_strategy(steps, depth, w_down, replica=r)
        cfg = rep.config(base)
        co = coefficients([cfg]).take(torch.zeros(len(steps), dtype=torch.long))
        light = day_at(co, t)
        a, b = strategy_terms(co, light, zz[:, None])
        w = (a[:, 0] + torch.tensor(w_down.astype(np.float64)) * b[:, 0]).numpy()
        s = (co.i0 * torch.exp(-co.k_d * zz) * light.tau_rate).numpy()
        rate = s.copy()
        a1, a2 = (-(s + k_d + sign * paper_section(cfg).r) / paper_section(cfg).l for sign in (1, -1))
        z_star = light.z_star.numpy()
        edge = light.z_iso.numpy() if paper_section(cfg).branch == "light" else z_star
        keep = np.abs(depth - edge) >= 0.05
        left_out += int((~keep).sum())
        phase = EPS32 * 32 * np.abs(rate).max()  # dI/dt's error from the day's phase
        bound = (cfg.w_up + w_down) * (8 * EPS32 * (1 + np.abs(a1) + np.abs(a2)) + phase / paper_section(cfg).l)
        err = np.abs(engine["w"] - w)
        assert np.all(err[keep] <= bound[keep]), (READINGS[r // 2], rep.overrides, float(err[keep].max()))
        tau = np.maximum(light.tau.numpy(), 1e-300)
        slope = base.light.tau_day * np.abs(light.tau_rate.numpy()) / tau
        cancel = base.light.b / (tau / base.light.tau0) ** (1 / base.light.b)  # b / (1 - sin theta)
        lit = np.isfinite(z_star)
        bound = 8 * EPS32 * np.abs(z_star) + EPS32 * (8 + 2 * slope + 2 * cancel) / k_d
        assert np.all(np.abs(engine["z_star"] - z_star)[lit] <= bound[lit]), READINGS[r // 2]
        assert np.all(np.abs(engine["rate"] - rate) <= EPS32 * 8 * np.abs(rate) + phase)
    assert left_out <= 0.001 * len(steps) * len(replicas)


# ---------------------------------------------------------------------------- the coefficients
def quadrature_dispersion(lam: float, u0: float = 1.0, tau_g: float = 1.0) -> float:
    """D_zz by a route that shares nothing with the Legendre solve: with p = lambda e^(lambda x) /
    (2 sinh lambda) the stationary law of x = up.p, the backward equation -G g = x - <x> is
    -d/dx [(1 - x^2) p g'] = (x - <x>) p / D_R; one integration and one by parts give
    D_zz = u0^2 / D_R int_-1^1 F^2 / ((1 - x^2) p) dx, F(x) = int_-1^x (s - <x>) p(s) ds (closed form)."""
    d_r = 1.0 / (lam * tau_g)
    mean = langevin(lam)
    norm = 2.0 * math.sinh(lam) / lam

    def p(x):
        return math.exp(lam * x) / norm

    def f(x):
        first = (math.exp(lam * x) * (x / lam - 1 / lam**2) + math.exp(-lam) * (1 / lam + 1 / lam**2)) / norm
        return first - mean * (math.exp(lam * x) - math.exp(-lam)) / (lam * norm)

    value, _ = quad(lambda x: f(x) ** 2 / ((1 - x * x) * p(x)), -1, 1, limit=200, epsabs=0, epsrel=1e-12)
    return u0**2 / d_r * value


@pytest.mark.parametrize("lam", [0.01, 0.1, 1.0, 2.0, 10.0, 50.0])
def test_dispersion_equals_an_independent_quadrature(lam):
    assert dispersion(lam, 1.0)[1] == pytest.approx(quadrature_dispersion(lam), rel=1e-9)
    assert dispersion(lam, 1.0)[0] == pytest.approx(1 / math.tanh(lam) - 1 / lam, rel=1e-12)


def test_dispersion_limits():
    """No torque: u0^2 / (6 D_R), D_R = u0 / (Pe sigma); lambda -> 0 (a torque of vanishing strength)
    tends to it as 1 - 0.31 lambda^2; lambda -> infinity to u0^2 tau_G / (2 lambda^2) as 1 + 1 / lambda,
    and the asymptote taken beyond lambda = 1000 meets the Legendre sum there."""
    for pe, u0 in ((0.1, 1.0), (10.0, 2.0), (100.0, 0.5)):
        assert dispersion(pe, None, u0) == (0.0, pytest.approx(u0**2 / (6 * u0 / pe)))
    for lam in (1e-3, 1e-2, 1e-1):
        mean, d = dispersion(1.0, 1.0 / lam)  # Pe = 1: D_R = 1, lambda = 1 / tau_G
        assert mean == pytest.approx(lam / 3, rel=lam**2)
        assert abs(d / (1.0 / 6.0) - 1) <= 0.32 * lam**2
    for lam in (100.0, 300.0, 1000.0):
        _, d = dispersion(lam, 1.0)
        assert 0.5 / lam <= d / (1.0 / (2 * lam**2)) - 1 <= 2 / lam
    below, above = dispersion(1000.0, 1.0)[1], dispersion(1000.0 * (1 + 1e-9), 1.0)[1]
    assert above == pytest.approx(below, rel=2e-6)


def test_dispersion_torch_equals_numpy_and_differentiates():
    pe = torch.tensor([0.1, 1.0, 10.0, 100.0, 3000.0], dtype=torch.float64, requires_grad=True)
    u0 = torch.tensor([1.0, 2.0, 1.0, 0.5, 1.0], dtype=torch.float64, requires_grad=True)
    mean, d = dispersion_torch(pe, 1.0, u0)
    for k in range(len(pe)):
        ref = dispersion(pe[k].item(), 1.0, u0[k].item())
        assert mean[k].item() == pytest.approx(ref[0], rel=1e-12)
        assert d[k].item() == pytest.approx(ref[1], rel=1e-7)
    grad_pe, grad_u0 = torch.autograd.grad(d.sum(), (pe, u0))
    for k in range(3):  # central differences of the numpy version
        p, u = pe[k].item(), u0[k].item()
        h = 1e-5 * p
        fd = dispersion(p + h, 1.0, u)[1] - dispersion(p - h, 1.0, u)[1]
        assert grad_pe[k].item() == pytest.approx(fd / (2 * h), rel=1e-5)
        h = 1e-5 * u
        fd = dispersion(p, 1.0, u + h)[1] - dispersion(p, 1.0, u - h)[1]
        assert grad_u0[k].item() == pytest.approx(fd / (2 * h), rel=1e-5)


@pytest.mark.slow
def test_dispersion_against_free_swimmers():
    """The swarm's own vertical motion gives D_zz and u0 <up.p>: 10^4 free swimmers (no pair force,
    no light, no strategy, a 2000 x 2000 box), Pe = 2 with tau_G = 1 (lambda = 2, where the torque
    cuts D_zz to a third of its no-torque value 1/3), dt = 0.005 for 150 tau_G, depths read every
    0.5 tau_G. The MSD slope between lags 5 and 10 tau_G (the orientation forgets in 0.7 tau_G) is
    2 D_zz; its standard error, from the spread of ten independent groups of 1000 swimmers, is 0.5 %,
    so the 2 % band is four of them, and the no-torque value lies 180 % away. The mean drift is
    u0 <up.p> within 1 % (its standard error 0.1 %; Euler's step biases it by -0.3 % at this dt)."""
    pe, n, dt = 2.0, 10_000, 0.005
    cfg = Config.from_dict({"swarm": {"n": n, "phenotype": "none"}, "domain": {"lx": 2000.0, "ly": 2000.0},
                            "motility": {"pe": pe}, "light": {"enabled": False}, "strategy": {"enabled": False},
                            "interaction": {"enabled": False}, "run": {"dt": dt, "device": "cpu", "seed": 3},
                            "output": {"every": 100_000, "tracks": 0}})
    sim = Simulation(cfg)
    every = int(round(0.5 / dt))
    z = [sim.state().position[:, 2].astype(np.float64)]
    for _ in range(300):
        sim.advance(every)
        z.append(sim.state().position[:, 2].astype(np.float64))
    z = np.array(z)[10:]  # from 5 tau_G: the orientations start uniform, not in their stationary law
    assert z.min() > 0.0  # no swimmer reached the surface
    mean, d_zz = dispersion(pe, 1.0)

    def slope(part):
        msd = [((part[lag:] - part[:-lag]) ** 2).mean() - ((part[lag:] - part[:-lag]).mean()) ** 2
               for lag in (10, 20)]
        return (msd[1] - msd[0]) / (2 * 5.0), -(part[-1] - part[0]).mean() / (0.5 * (len(part) - 1))

    groups = np.array([slope(z[:, g]) for g in np.array_split(np.arange(n), 10)])
    d_abm, drift = groups.mean(0)
    error = groups[:, 0].std(ddof=1) / math.sqrt(len(groups)) / d_zz
    assert error < 0.0075  # the band is at least 2.7 standard errors wide
    assert d_abm / d_zz == pytest.approx(1.0, abs=0.02)
    assert drift / mean == pytest.approx(1.0, abs=0.01)


# ---------------------------------------------------------------------------- the model's readings
def test_phenotype_classes_are_the_poisson_law():
    cfg = pinned(**{"motility.w": 0.8})
    w, p = phenotype_classes(cfg)
    q = cfg.swarm.phenotype_quantum * cfg.motility.u0
    lam = cfg.w_down / q
    assert np.allclose(w, q * np.arange(len(w)))
    assert p.sum() == pytest.approx(1.0, abs=1e-12)
    assert p[:10] == pytest.approx([math.exp(-lam) * lam**k / math.factorial(k) for k in range(10)], rel=1e-12)
    assert (p * w).sum() == pytest.approx(cfg.w_down, rel=1e-6)
    w, p = phenotype_classes(cfg.replace(**{"swarm.phenotype": "none"}))
    assert list(w) == [cfg.w_down] and list(p) == [1.0]


def test_fine_phenotype_classes_merge_keeping_mean_and_spread():
    """A fine quantum (q = 0.02 at W = 1.5: a Poisson mean of 150 classes) makes hundreds of classes;
    the twin merges them into groups of about equal share. The mean w_down is kept to rounding and
    the standard deviation to 1 %: merging drops only the spread within each group, a small part of
    the law's (0.4 % of the sd here)."""
    from warp_dvm.continuum.model import MOST_CLASSES

    cfg = Config().replace(**{"motility.w": 1.5, "swarm.phenotype_quantum": 0.02})
    w, p = phenotype_classes(cfg)
    wf, pf = phenotype_classes(cfg, most=10**6)
    assert len(w) <= MOST_CLASSES < len(wf)
    assert p.sum() == pytest.approx(1.0, abs=1e-12)
    assert (p * w).sum() == pytest.approx((pf * wf).sum(), rel=1e-12)
    sd = np.sqrt((p * w**2).sum() - (p * w).sum() ** 2)
    sd_full = np.sqrt((pf * wf**2).sum() - (pf * wf).sum() ** 2)
    assert sd == pytest.approx(sd_full, rel=0.01) and sd < sd_full
    assert np.all(np.diff(w) > 0)


@pytest.mark.parametrize("key, value, named", [
    ("strategy.kind", "target_depth", "strategy.kind"), ("flow.kind", "uniform", "flow.kind"),
    ("swarm.initial", "uniform", "swarm.initial")])
def test_what_has_no_continuum_form_is_refused_by_name(key, value, named):
    cfg = Config().replace(**{key: value})
    with pytest.raises(ConfigError) as err:
        continuum_form_of(cfg)
    assert err.value.key == named and "\n" not in str(err.value)


# ---------------------------------------------------------------------------- the solver
def test_stationary_surface_layer_is_the_exact_exponential():
    """Free swimmers with translational noise D_T = 40 against the surface: the stationary density
    of drift u0 <up.p> up and diffusion D = D_zz + D_T is n(z) = e^(-z / l) / l, l = D / (u0 <up.p>) =
    128 sigma, reached from a layer at 100 sigma in 5000 tau_G, with no swimmer lost (the bottom lies
    31 l down). Both schemes hold the number to rounding and reach the exponential's binned mean depth
    within 0.5 %: the characteristics scheme on bins of 10 sigma (0.1 % deep, with its diffusion split
    symmetrically about each step), the finite-volume one on bins of 20 sigma (0.4 % deep)."""
    cfg = Config().replace(**{"motility.pe": 1.0, "motility.d_t": 40.0, "light.enabled": False,
                              "strategy.enabled": False, "swarm.phenotype": "none", "strategy.h": 100.0})
    co = coefficients([cfg])
    mean, d_zz = dispersion(1.0, 1.0)
    length = (d_zz + 40.0) / mean
    for scheme, bins in (("characteristics", 400), ("finite_volume", 200)):  # the latter's step is 20x shorter
        edges = np.linspace(0.0, 4000.0, bins + 1)
        mass = np.exp(-edges[:-1] / length) - np.exp(-edges[1:] / length)
        exact = (mass * 0.5 * (edges[1:] + edges[:-1])).sum() / mass.sum()
        frames = solve(co, 4000.0, bins, 5000.0, 500.0, scheme=scheme)
        assert float(frames.in_column[0, -1]) == pytest.approx(1.0, abs=1e-9)
        n = frames.density[0, -1]
        assert float(n.min()) >= 0.0
        depth = float((n * frames.z).sum() / n.sum())
        assert depth == pytest.approx(exact, rel=0.005), scheme


def test_the_two_schemes_agree_on_a_deep_dvm_day():
    """The characteristics scheme (5 tau_G steps) against the finite-volume one (0.8 tau_G, the
    Courant bound) over the first day of the Deep DVM preset on 200 bins of 20 sigma: each frame's
    mean depth within 1.5 % of the column (they differ most where the swarm dives), the share in the
    column within 1e-3, and each class's night-time layer at H in the same bins."""
    cfg = pinned(**{"motility.pe": 10.0, "motility.w": 0.8})
    co = coefficients([cfg])
    one = solve(co, 4000.0, 200, 1500.0, 5.0, scheme="characteristics")
    two = solve(co, 4000.0, 200, 1500.0, 5.0, scheme="finite_volume")
    assert one.steps == 300 and two.steps > 4 * one.steps
    depth = [(f.density[0] * f.z).sum(-1) / f.density[0].sum(-1) for f in (one, two)]
    assert float((depth[0] - depth[1]).abs().max()) <= 0.015 * 4000.0
    assert float((one.in_column - two.in_column).abs().max()) <= 1e-3
    assert torch.equal(one.density[0, -1].argmax(), two.density[0, -1].argmax())
    assert torch.equal(one.z_star, two.z_star)


def test_solve_batches_points_without_changing_them():
    """A point solved in a batch of others equals its solve alone: the batch's classes are columns
    of one tensor, with no padding and nothing shared."""
    configs = [pinned(**{"motility.pe": pe, "motility.w": w}) for pe, w in ((100.0, 0.1), (10.0, 1.2))]
    both = solve(coefficients(configs), 4000.0, 100, 600.0, 10.0)
    for k, cfg in enumerate(configs):
        alone = solve(coefficients([cfg]), 4000.0, 100, 600.0, 10.0)
        assert torch.allclose(both.density[k], alone.density[0], rtol=1e-12, atol=1e-15)
        width = alone.class_mass.shape[-1]
        assert torch.allclose(both.class_mass[k, :, :width], alone.class_mass[0], rtol=1e-12, atol=1e-15)


def test_gradient_through_the_solve_with_checkpoints():
    """The solve is differentiable in a continuous parameter, and checkpointed blocks give the same
    gradient as one graph."""
    cfg = pinned(**{"motility.pe": 10.0, "motility.w": 0.8})

    def mean_depth(checkpoint):
        co = coefficients([cfg])
        l = co.l.clone().requires_grad_(True)  # noqa: E741 - the paper's L
        co.l = l
        frames = solve(co, 4000.0, 100, 400.0, 20.0, checkpoint=checkpoint)
        depth = (frames.density[0] * frames.z).sum(-1).mean()
        (grad,) = torch.autograd.grad(depth, l)
        return float(depth.detach()), float(grad)

    plain, blocked = mean_depth(0), mean_depth(3)
    assert blocked[0] == pytest.approx(plain[0], rel=1e-12)
    assert blocked[1] == pytest.approx(plain[1], rel=1e-9)
    assert plain[1] != 0.0


# ---------------------------------------------------------------------------- the command line
def run_twin_cli(tmp_path, *args):
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    return subprocess.run([sys.executable, "-m", "warp_dvm.continuum", *args, f"hydra.run.dir={tmp_path}"],
                          capture_output=True, text=True, env=env, cwd=tmp_path.parent, timeout=600)


def test_cli_writes_a_store_the_swarms_readers_read(tmp_path):
    """``python -m warp_dvm.continuum`` on half a day of the Deep DVM preset with n(z) read as the
    organisms' histogram: a complete store marked as the twin's, summary.json and the figures by the
    swarm's own code, ``open_run`` and ``python -m warp_dvm.analyze`` reading it unchanged."""
    import warp_dvm

    run_dir = tmp_path / "twin"
    res = run_twin_cli(run_dir, "+experiment=deep_dvm", "run.days=0.5", "run.device=cpu",
                       "analysis.profile=organism_mean")
    assert res.returncode == 0, res.stderr
    store = RunStore.open(run_dir)
    cfg = store.config
    assert store.status == "complete" and store.attrs["model"] == MODEL
    assert cfg.output.tracks == 0 and store.frames_written == cfg.n_frames
    c_h = store.read("C_h")
    dz = cfg.domain.lz / cfg.output.bins
    swimmers = c_h.sum(-1) * cfg.domain.lx * cfg.domain.ly * dz
    n_active = store.read("n_active")
    assert n_active.dtype == np.int32 and n_active[0] == cfg.swarm.n
    assert np.all(np.abs(swimmers - n_active) <= 0.5 + 1e-3 * cfg.swarm.n)
    organisms = store.read_organisms()
    assert organisms["depth"].shape == (cfg.swarm.n,)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["profile"] == "organism_mean" and summary["status"] == "complete"
    assert (run_dir / "concentration.png").exists() and (run_dir / "depth_profile.png").exists()
    ds = warp_dvm.open_run(run_dir)
    assert ds.sizes["track"] == 0 and ds.sizes["time"] == cfg.n_frames
    again = subprocess.run([sys.executable, "-m", "warp_dvm.analyze", str(run_dir), "--no-figures"],
                           capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert json.loads((run_dir / "summary.json").read_text())["mu"] == pytest.approx(summary["mu"], rel=1e-12)


def test_cli_refuses_a_flow_in_one_line_and_leaves_no_store(tmp_path):
    run_dir = tmp_path / "refused"
    res = run_twin_cli(run_dir, "+experiment=deep_dvm", "flow=uniform", "run.device=cpu")
    assert res.returncode == 2
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("warp_dvm: error: flow.kind:"), res.stderr
    assert not (run_dir / "run.zarr").exists()


def test_phase_diagram_cli_writes_the_swarms_aggregation(tmp_path):
    """Two points of the grid solved as one batch: one batched store, then the swarm's own
    aggregation (phase.zarr, phase_summary.json, the panels of Fig. 5) reads it."""
    from warp_dvm.continuum import phase_diagram

    out = tmp_path / "grid"
    assert phase_diagram.main([str(out), "sweep.pe=[1,10]", "sweep.w=[0.8]", "run.days=0.5", "run.device=cpu"]) == 0
    points = json.loads((out / "phase_summary.json").read_text())
    assert [(p["pe"], p["w"]) for p in points] == [(1.0, 0.8), (10.0, 0.8)]
    store = RunStore.open(out)
    assert store.batched and store.attrs["model"] == MODEL and store.read("C_h").shape[0] == 2
    assert (out / "phase.zarr").exists() and (out / "phase_diagram.png").exists()


# ---------------------------------------------------------------------------- the fit
def test_regime_penalties_vanish_exactly_inside_their_regimes():
    """On a grid of (mu / Lz, alpha), a regime's penalty is 0 only where ``classify`` names that
    regime, and wherever it names it at least a margin from every other regime's bands."""
    from warp_dvm.analysis import REGIMES, classify
    from warp_dvm.continuum.fit import ALPHA_MARGIN, MU_MARGIN, regime_penalties

    cfg = Config()
    lz, h = cfg.domain.lz, cfg.strategy.h
    m, a = torch.meshgrid(torch.linspace(0.0, 0.7, 141, dtype=torch.float64),
                          torch.linspace(-1.5, 8.0, 191, dtype=torch.float64), indexing="ij")
    codes = classify(m * lz, a, lz, h, cfg.analysis)
    penalties = regime_penalties(m, a, torch.tensor(h / lz, dtype=torch.float64), cfg.analysis)
    for name, penalty in penalties.items():
        zero = penalty == 0
        assert zero.any(), name
        assert bool((codes[zero] == REGIMES.index(name)).all()), name
        # a point of that regime with every band a margin away (moved by 2 margins) has no penalty
        inside = codes == REGIMES.index(name)
        for dm, da in itertools.product((-2 * MU_MARGIN, 2 * MU_MARGIN), (-2 * ALPHA_MARGIN, 2 * ALPHA_MARGIN)):
            moved = classify((m + dm) * lz, a + da, lz, h, cfg.analysis) == REGIMES.index(name)
            inside &= moved
        assert bool((penalty[inside] == 0).all()), name


def test_a_fitted_u0_scales_the_classes_as_the_config_does():
    """u0 enters through w_up, every class's w_down, <up.p> and D_zz; the fit's differentiable route
    equals the coefficients of a config with that u0."""
    from warp_dvm.continuum.fit import with_values

    configs = [pinned(**{"motility.pe": pe, "motility.w": w}) for pe, w in ((10.0, 0.8), (0.1, 1.2))]
    base = coefficients(configs)
    moved = with_values(base, configs, {"motility.u0": torch.tensor(1.7, dtype=torch.float64),
                                        "strategy.params.l": torch.tensor(0.003, dtype=torch.float64)})
    ref = coefficients([c.replace(**{"motility.u0": 1.7, "strategy.params.l": 0.003}) for c in configs])
    for name in ("u0", "w_up", "w_down", "share", "mean_up", "d_zz", "l"):
        assert torch.allclose(getattr(moved, name), getattr(ref, name), rtol=1e-9), name


def test_fit_command_takes_a_step_and_writes_its_record(tmp_path):
    """One gradient step on half a day of the four presets at 100 bins: the record holds the start,
    the fitted set (moved), the twin's sharp verdicts, and the printed line is key=value overrides."""
    from warp_dvm.continuum import fit

    out = tmp_path / "fit.json"
    code = fit.main(["run.days=1.2", "output.bins=100", "--iterations", "1", "--out", str(out)])
    assert code in (0, 1)
    record = json.loads(out.read_text())
    assert set(record["start"]) == set(fit.DEFAULT_FIT) and record["iterations"] == 1
    assert record["history"][1]["values"] != record["history"][0]["values"]
    assert set(record["twin"]["presets"]) == set(fit.PRESETS)
    line = fit.override_line(record)
    assert all("=" in word for word in line.split()) and "strategy.params.l=" in line
