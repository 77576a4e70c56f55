"""The light field, its analytic rate, the target depth and the swimming strategy, against
NumPy versions of the formulas of docs/model.md (tests/reference.py)."""

import numpy as np
import pytest
import reference as ref
import warp as wp

from warp_dvm import Simulation
from warp_dvm.config import BRANCH_RULES, I_STAR_REFERENCES, SURFACE_RULES, TARGET_RULES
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
                      R: float, branch: int, surface: int, out: wp.array(dtype=float)):
    i = wp.tid()
    dive = too_bright(z[i], z_star[i], z_iso[i], branch)
    w = vertical_swimming_velocity(dive, rate[i], k_d, w_up, w_down[i], L, R)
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


@pytest.mark.parametrize("branch", BRANCH_RULES)
@pytest.mark.parametrize("surface", SURFACE_RULES)
def test_strategy_matches_model(device, branch, surface):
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
                                                SURFACE_RULES.index(surface), out], device=device)
        want = ref.strategy(z.astype(np.float64), z_star, rate.astype(np.float64), K_D, 2.0, w_down, L, R,
                            z_iso=z_iso, branch=branch, surface=surface)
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
