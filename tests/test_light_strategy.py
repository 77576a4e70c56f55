"""The light field, its analytic rate, the target depth and the swimming strategy, against
NumPy versions of the formulas of docs/model.md (tests/reference.py)."""

import numpy as np
import pytest
import reference as ref
import warp as wp

from warp_dvm import Config, Simulation
from warp_dvm.config import BRANCH_RULES, FORMS, I_STAR_REFERENCES, SURFACE_RULES, TARGET_RULES
from warp_dvm.light import (
    day_cycle,
    day_cycle_rate,
    day_phase,
    isolume_depth,
    isolume_intensity,
    light_intensity,
    light_intensity_rate,
    target_depth,
)
from warp_dvm.strategies.paper import surface_condition, too_bright, vertical_swimming_velocity

TAU_DAY, DT, PHASE, K_D, H = 2000.0, 0.002, float(np.pi), float(np.log(20.0) / 4000.0), 400.0


@wp.kernel
def evaluate_light(steps: wp.array(dtype=int), z: wp.array(dtype=float), k_d: float, relative_to: int,
                   rule: int, phase: float, out: wp.array2d(dtype=float)):
    i = wp.tid()
    theta = day_phase(steps[i], DT, TAU_DAY, phase)
    tau_t = day_cycle(theta, 1.0 / 16.0, 4.0)
    rate = day_cycle_rate(theta, 1.0 / 16.0, 4.0, TAU_DAY)
    isolume = isolume_intensity(tau_t, 1.0, 0.85, relative_to)
    out[i, 0] = light_intensity(z[i], tau_t, 1.0, k_d)
    out[i, 1] = light_intensity_rate(z[i], rate, 1.0, k_d)
    out[i, 2] = target_depth(tau_t, 1.0, isolume, k_d, H, rule)
    out[i, 3] = tau_t
    out[i, 4] = isolume_depth(tau_t, 1.0, isolume, k_d)


@wp.kernel
def evaluate_strategy(z: wp.array(dtype=float), z_star: wp.array(dtype=float), z_iso: wp.array(dtype=float),
                      rate: wp.array(dtype=float), w_down: wp.array(dtype=float), k_d: float, w_up: float, L: float,
                      R: float, branch: int, surface: int, form: int, out: wp.array(dtype=float)):
    i = wp.tid()
    dive = too_bright(z[i], z_star[i], z_iso[i], branch)
    w = vertical_swimming_velocity(dive, rate[i], k_d, w_up, w_down[i], L, R, form)
    out[i] = surface_condition(w, z[i], surface)


def run_light(device, steps, z, k_d=K_D, relative_to="i0", rule="niche_floor", phase=PHASE):
    out = wp.zeros((len(steps), 5), dtype=float, device=device)
    wp.launch(evaluate_light, len(steps), inputs=[wp.array(steps, dtype=int, device=device),
                                                  wp.array(z, dtype=float, device=device), k_d,
                                                  I_STAR_REFERENCES.index(relative_to), TARGET_RULES.index(rule),
                                                  phase, out], device=device)
    return out.numpy().astype(np.float64)


@pytest.fixture(scope="module")
def samples():
    rng = np.random.default_rng(1)
    steps = rng.integers(0, int(4 * TAU_DAY / DT), 4000).astype(np.int32)
    z = rng.uniform(0, 4000, 4000).astype(np.float32)
    return steps, z


@pytest.mark.parametrize("phase", [PHASE, 1.0, -2.5])
def test_light_matches_model(device, samples, phase):
    """At the default phase pi and at two others: sin(x + pi) = sin(x - pi), so at pi alone a
    clock that adds the phase instead of subtracting it gives the same light; at 1 and -2.5 rad
    it is off by 2 and 5 rad, far beyond the tolerances."""
    steps, z = samples
    t = steps.astype(np.float64) * DT
    got = run_light(device, steps, z, phase=phase)
    kw = {"phase": phase}
    # float32 arithmetic: relative 1e-5 on O(1) values, plus the phase angle's float32 rounding
    # (2 pi * 2^-24 ~ 4e-7 rad, times a slope of at most b = 4 in tau)
    np.testing.assert_allclose(got[:, 3], ref.day_cycle(t, TAU_DAY, **kw), rtol=2e-5, atol=2e-6)
    np.testing.assert_allclose(got[:, 0], ref.light(z, t, TAU_DAY, K_D, **kw), rtol=2e-5, atol=2e-6)
    # dI/dt: the float32 phase angle is off by up to 2 pi 2^-23 ~ 7.5e-7 rad, and
    # |d(dI/dt)/d theta| <= 1e-2 here, so an absolute 1e-8 on values up to 3e-3
    np.testing.assert_allclose(got[:, 1], ref.light_rate(z, t, TAU_DAY, K_D, **kw), rtol=2e-5, atol=1e-8)
    np.testing.assert_allclose(got[:, 2], ref.target_depth(t, TAU_DAY, K_D, H, **kw), rtol=1e-5)


@pytest.mark.parametrize("relative_to", I_STAR_REFERENCES)
@pytest.mark.parametrize("rule", TARGET_RULES)
def test_target_depth_readings_match_model(device, samples, rule, relative_to):
    """Every reading of Eq. 2 (docs/model.md) against the NumPy twin, at an attenuation (k_d =
    1e-4) under which the 85% isolume reaches z = 1625, below H, for part of each day."""
    steps, z = samples
    t = steps.astype(np.float64) * DT
    k_d = 1e-4
    got = run_light(device, steps, z, k_d=k_d, relative_to=relative_to, rule=rule)
    want_iso = ref.isolume_depth(t, TAU_DAY, k_d, relative_to=relative_to)
    want = ref.target_depth(t, TAU_DAY, k_d, H, rule=rule, relative_to=relative_to)
    # z_iso = ln(tau / I_*) / k_d: float32 tau (relative 2e-5, plus the phase's 2e-6 absolute)
    # moves the logarithm by up to 2e-5 + 2e-6 / tau; over k_d = 1e-4 that is 0.2 sigma + 0.02 / tau.
    # Where tau < 0.05 the isolume lies more than 2.6e4 sigma above the surface: there only its
    # sign matters (no swimmer is above it)
    tau = ref.day_cycle(t, TAU_DAY)
    precise = (tau > 0.05) | (relative_to == "surface_now")  # there I_* is a fraction of tau(t)
    tol = 0.25 + 0.02 / np.maximum(tau, 0.05)
    assert np.all(np.abs(got[precise, 4] - want_iso[precise]) <= tol[precise])
    assert np.all((got[~precise, 4] < -1e4) & (want_iso[~precise] < -1e4))
    near = precise | (want >= 0)
    assert np.all(np.abs(got[near, 2] - want[near]) <= tol[near])
    assert np.all((got[~near, 2] < -1e4) & (want[~near] < -1e4))
    if relative_to == "surface_now":  # the isolume stands still at ln(1 / 0.85) / k_d while tau > 0
        np.testing.assert_allclose(got[:, 4], np.log(1 / 0.85) / k_d, rtol=1e-5)
    elif rule == "niche_floor":
        assert got[:, 2].min() >= H and (got[:, 2] > H).mean() > 0.05
    elif rule == "isolume":  # the isolume by day, above H at dawn and dusk, H by night
        assert (got[:, 2] > H).mean() > 0.05 and (got[:, 2] < H).any() and (got[:, 2] == H).mean() > 0.5
    else:  # printed: above the surface while the surface is dimmer than I_*
        assert (got[:, 2] < 0).mean() > 0.5 and (got[:, 2] > H).mean() > 0.05


def test_light_rate_is_the_time_derivative(device):
    """The analytic dI/dt against a central difference of the Warp I(z, t) itself."""
    z = np.full(2000, 150.0, np.float32)
    steps = np.linspace(1000, int(TAU_DAY / DT) - 1000, 2000).astype(np.int32)
    h = 500  # steps = 1 tau_G: truncation error (h dt)^2 |I'''| / 6 <= 1.5e-7
    plus, minus, mid = (run_light(device, steps + s, z) for s in (h, -h, 0))
    finite = (plus[:, 0] - minus[:, 0]) / (2 * h * DT)
    # plus float32 rounding of I (6e-8 each) and of the phase (|dI/d theta| 7.5e-7 rad ~ 3e-6,
    # mostly common to both ends): 5e-7 in all, 0.05% of the largest |dI/dt| ~ 1e-3
    np.testing.assert_allclose(mid[:, 1], finite, atol=5e-7)
    assert np.abs(mid[:, 1]).max() > 1e-3  # the check covers the morning and the afternoon


def test_target_depth_regimes(device):
    """Night, and a day where the isolume lies below H (shallow attenuation)."""
    t = np.linspace(0, TAU_DAY, 4001)
    zs = ref.target_depth(t, TAU_DAY, K_D, H)
    assert np.all(zs == H)  # the 85% isolume at k_d = ln 20 / 4000 never reaches below H = 400
    zs_deep = ref.target_depth(t, TAU_DAY, K_D / 10, H)
    assert zs_deep.max() > 2 * H and zs_deep[t > 0.6 * TAU_DAY].max() == H


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("branch", BRANCH_RULES)
@pytest.mark.parametrize("surface", SURFACE_RULES)
def test_strategy_matches_model(device, branch, surface, form):
    rng = np.random.default_rng(2)
    n = 5000
    z = rng.uniform(0, 1000, n).astype(np.float32)
    z[:500] = 0.0  # swimmers at the surface, where the Dirichlet reading stops the strategy
    z_star = rng.uniform(300, 600, n).astype(np.float32)
    z_iso = rng.uniform(-200, 600, n).astype(np.float32)
    rate = rng.uniform(-5e-3, 5e-3, n).astype(np.float32)
    w_down = rng.poisson(1.6, n).astype(np.float32)
    for L, R in ((0.005, 0.0), (0.002, 0.001), (0.05, -0.003)):
        out = wp.zeros(n, dtype=float, device=device)
        arrays = [wp.array(a, dtype=float, device=device) for a in (z, z_star, z_iso, rate, w_down)]
        wp.launch(evaluate_strategy, n, inputs=[*arrays, K_D, 2.0, L, R, BRANCH_RULES.index(branch),
                                                SURFACE_RULES.index(surface), FORMS.index(form), out], device=device)
        want = ref.strategy(z.astype(np.float64), z_star, rate.astype(np.float64), K_D, 2.0, w_down, L, R,
                            z_iso=z_iso, branch=branch, surface=surface, form=form)
        # float32 tanh of arguments up to ~3: absolute 1e-5 on speeds of O(1)
        np.testing.assert_allclose(out.numpy(), want, atol=1e-5 * (1 + w_down.max()))
        # the two branches differ on these samples, and the surface rule acts at z = 0
        assert (want[:500] == 0).all() == (surface == "dirichlet")


def test_strategy_limits():
    """Limits of Eq. 3 that docs/model.md relies on (reference itself, as a sanity check of the twin)."""
    w_up, w_down, k_d = 2.0, 1.2, 1e-6
    night = ref.strategy(500.0, 400.0, 0.0, k_d, w_up, w_down, L=1.0, R=0.0)
    assert night == pytest.approx(0.5 * w_up * (1 - w_down / w_up), abs=1e-5)
    assert ref.strategy(300.0, 400.0, 0.0, k_d, w_up, w_down, 1.0, 0.0) == -w_down
    assert ref.strategy(500.0, 400.0, 1.0, k_d, w_up, w_down, 1e-3, 0.0) == pytest.approx(-1.5 * w_down)
    assert ref.strategy(500.0, 400.0, -1.0, k_d, w_up, w_down, 1e-3, 0.0) == pytest.approx(w_up + 0.5 * w_down)


def test_output_frames_follow_the_configured_phase(ideal):
    """The run's own z_*(t), as its output frames record it, follows light.phase = 1 rad: the
    config's phase reaches the step's clock with its sign. A 4 tau_G day, frames every 20 steps
    over a whole day; k_d = 0.01 and H = 5 put the isolume below H for a tenth of it (z_* up to
    16 sigma), so z_* follows the light there. The day peaks at t / tau_day = (phase - pi / 2) /
    (2 pi) mod 1 = 0.909; a clock that adds the phase peaks at 0.591 instead, z_* off by 11 sigma.
    The tolerance, 2e-5 relative, is float32 rounding of the phase and of the powers."""
    phase = 1.0
    cfg = ideal(**{"swarm.n": 50, "light.enabled": True, "strategy.enabled": True, "light.tau_day": 4.0,
                   "light.phase": phase, "strategy.h": 5.0, "light.k_d": 0.01, "output.every": 20})
    frames = Simulation(cfg).advance(2000).frames()
    t = frames.step * cfg.run.dt
    want = ref.target_depth(t, 4.0, 0.01, 5.0, phase=phase)
    np.testing.assert_allclose(frames.z_star[0], want, rtol=2e-5)
    assert len(t) == 101 and np.ptp(want) > 10.0  # the day is in the frames


def run_strategy(device, z, z_star, rate, w_down, L, R, form, k_d=K_D, w_up=2.0):
    """The engine's Eq. 3 (its Warp function) at samples, the branch ``target``, the surface clamp."""
    n = len(z)
    out = wp.zeros(n, dtype=float, device=device)
    arrays = [wp.array(np.asarray(a, np.float32), dtype=float, device=device)
              for a in (z, z_star, np.full(n, -np.inf), rate, w_down)]
    wp.launch(evaluate_strategy, n, inputs=[*arrays, k_d, w_up, L, R, BRANCH_RULES.index("target"),
                                            SURFACE_RULES.index("clamp"), FORMS.index(form), out], device=device)
    return out.numpy().astype(np.float64)


def test_richards_form_limits(device):
    """Richards' form of Eq. 3 as L -> 0 meets the limits the paper's text states (docs/model.md):
    -w_down for S >> R (the morning dive), +w_up for S << -R (the afternoon ascent), 0 for |S| < R
    (the dead band). At L = 1e-6 and S at least 10 L from +-R, every tanh is within 2e-9 of +-1, so
    the limits hold to float32 rounding, 1e-6 on speeds of O(1). The printed form fails all three on
    the same samples (its -1.5 w_down, w_up + w_down / 2 and -w_down / 2), so the check tells the
    forms apart."""
    rng = np.random.default_rng(5)
    n, L, R, w_up = 3000, 1e-6, 1e-3, 2.0
    w_down = rng.uniform(0.1, 4.0, n)
    z = rng.uniform(500, 3000, n)
    z_star = np.full(n, 400.0)  # every sample below the target: the tanh branch
    cases = {"dive": (rng.uniform(R + 1e-5, 5e-3, n), -w_down), "ascent": (rng.uniform(-5e-3, -R - 1e-5, n),
             np.full(n, w_up)), "dead band": (rng.uniform(-R + 1e-5, R - 1e-5, n), np.zeros(n))}
    for name, (s, want) in cases.items():
        rate = s - K_D  # S = dI/dt + k_d
        got = run_strategy(device, z, z_star, rate, w_down, L, R, "richards")
        np.testing.assert_allclose(got, want, atol=1e-6, err_msg=name)
        printed = run_strategy(device, z, z_star, rate, w_down, L, R, "printed")
        assert np.all(np.abs(printed - want) > 0.04), name


def test_richards_form_silent_at_rheobase_20(device):
    """The paper: "for R >= 20, the swimming response is strongly attenuated, resulting in near-zero
    w". Richards' form at R = 20 and the default L, asked through a Simulation (the step's own
    functions, the light of the run), over a whole day and the column below the target depth: |w| <=
    0.05 w_up. |S| <= 4e-3 here, so S - R and S + R differ from -+R by 2e-4 relative: w is 0 to
    float32 rounding, far inside the band; the printed form gives -w_down / 2 there, outside it."""
    cfg = Config().replace(**{"swarm.n": 1, "interaction.enabled": False, "output.tracks": 0, "run.device": device,
                              "run.steps": 0, "strategy.params.form": "richards", "strategy.params.r": 20.0,
                              "swarm.phenotype": "none", "motility.w": 0.8})
    sim = Simulation(cfg)
    day = int(round(cfg.light.tau_day / cfg.run.dt))
    steps = np.repeat(np.linspace(0, day - 1, 200).astype(np.int64), 40)
    w_down = np.full(len(steps), cfg.w_down)
    z_star = sim.sample_strategy(steps, np.zeros(len(steps)), w_down)["z_star"]
    depth = np.tile(np.linspace(0.0, cfg.domain.lz, 40), 200)
    out = sim.sample_strategy(steps, np.maximum(depth, z_star + 1.0), w_down)
    assert np.max(np.abs(out["w"])) <= 0.05 * cfg.w_up
    assert np.abs(out["rate"]).max() > 1e-3  # the day's light changes, so S moves through the samples
    printed = Simulation(cfg.replace(**{"strategy.params.form": "printed"})).sample_strategy(
        steps, np.maximum(depth, z_star + 1.0), w_down)
    assert np.max(np.abs(printed["w"])) > 0.3 * cfg.w_up
