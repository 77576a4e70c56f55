"""The torch analysis: moments of n(z) against scipy.stats on the same samples, the window,
and the regime classifier on profiles of known shape."""

import numpy as np
import pytest
import torch
from scipy import stats

from warp_dvm.analysis import (
    DEEP_DVM,
    REGIMES,
    SHALLOW_DVM,
    SINKING,
    SURFACE_ACCUMULATION,
    classify,
    depth_profile,
    profile_moments,
    window_mask,
)
from warp_dvm.config import AnalysisConfig

LZ, H, BINS = 4000.0, 400.0, 400
EDGES = np.linspace(0, LZ, BINS + 1)
CENTRES = 0.5 * (EDGES[1:] + EDGES[:-1])


def sample_sets():
    rng = np.random.default_rng(0)
    return {
        "thin_layer": np.concatenate([rng.normal(H, 15, 90_000), rng.uniform(0, 2000, 10_000)]),
        "gamma_tail": H + rng.gamma(3.0, 250, 100_000),  # excess kurtosis 6 / 3 = 2
        "uniform_deep": rng.uniform(500, 3900, 100_000),
        "bimodal_surface": np.concatenate([rng.exponential(20, 70_000), rng.normal(H, 30, 30_000)]),
    }


@pytest.mark.parametrize("name", list(sample_sets()))
def test_moments_match_scipy(name):
    z = np.clip(sample_sets()[name], 0, LZ - 1e-6)
    counts, _ = np.histogram(z, EDGES)
    mu, alpha = profile_moments(torch.as_tensor(counts, dtype=torch.float64), torch.as_tensor(CENTRES))
    # binning shifts each sample by up to half a bin (dz = 10): the mean by less than dz/2, the
    # variance by about dz^2/12 (Sheppard) and so alpha by ~ (dz^2/12) 2 (alpha+3) / m2 + the
    # same on m4; the tolerance below is 5x that estimate and at least 0.02
    dz = EDGES[1] - EDGES[0]
    assert float(mu) == pytest.approx(z.mean(), abs=dz / 2)
    m2 = z.var()
    want = stats.kurtosis(z, fisher=True, bias=True)
    tol = max(0.02, 5 * 4 * (dz**2 / 12) / m2 * (abs(want) + 3))
    assert float(alpha) == pytest.approx(want, abs=tol)


def test_moments_in_bulk_equal_one_by_one():
    sets = sample_sets()
    hist = torch.stack([torch.as_tensor(np.histogram(np.clip(z, 0, LZ - 1e-6), EDGES)[0], dtype=torch.float64)
                        for z in sets.values()])
    mu, alpha = profile_moments(hist, torch.as_tensor(CENTRES))
    for k, z in enumerate(hist):
        m1, a1 = profile_moments(z, torch.as_tensor(CENTRES))
        assert float(m1) == pytest.approx(float(mu[k]), rel=1e-12)
        assert float(a1) == pytest.approx(float(alpha[k]), rel=1e-12)


def test_depth_profile_averages_the_window_and_skips_unwritten_frames():
    c = torch.zeros(6, 3, dtype=torch.float64)
    c[:, 0] = torch.arange(6.0)
    c[5] = float("nan")  # not written yet
    t = torch.arange(6.0) * 100.0
    mask = window_mask(t, tau_day=200.0, start_days=1.0, end_days=None)
    assert mask.tolist() == [False, False, True, True, True, True]
    assert depth_profile(c, mask)[0].item() == pytest.approx((2 + 3 + 4) / 3)
    assert window_mask(t, 200.0, None, 1.5).tolist() == [True, True, True, False, False, False]


def test_regimes_of_known_profiles():
    sets = sample_sets()
    hist = torch.stack([torch.as_tensor(np.histogram(np.clip(z, 0, LZ - 1e-6), EDGES)[0], dtype=torch.float64)
                        for z in sets.values()])
    mu, alpha = profile_moments(hist, torch.as_tensor(CENTRES))
    codes = classify(mu, alpha, LZ, H, AnalysisConfig()).tolist()
    assert dict(zip(sets, [REGIMES[c] for c in codes])) == {
        "thin_layer": REGIMES[SHALLOW_DVM], "gamma_tail": REGIMES[DEEP_DVM],
        "uniform_deep": REGIMES[SINKING], "bimodal_surface": REGIMES[SURFACE_ACCUMULATION]}
