"""Analysis in torch, in bulk: n(z), its mean and excess kurtosis, and the regime (paper, Methods).

Every function takes tensors with any leading batch shape (runs, replicas), so one call
analyses a whole phase diagram.

- ``depth_profile``: n(z) = <C_h(z, t)> over the analysis window;
- ``profile_moments``: n(z) read as a depth PDF on the bin centres: mean mu and excess
  kurtosis alpha = m4 / m2^2 - 3;
- ``classify``: the paper's four regimes from (mu / Lz, alpha, mu - H).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from .config import AnalysisConfig, Config, ConfigError

#: Regime names, indexed by the integer codes of :func:`classify`.
REGIMES = ("surface_accumulation", "shallow_dvm", "deep_dvm", "sinking", "transitional")
SURFACE_ACCUMULATION, SHALLOW_DVM, DEEP_DVM, SINKING, TRANSITIONAL = range(5)


def window_mask(time: torch.Tensor, tau_day: float, start_days: float | None, end_days: float | None) -> torch.Tensor:
    """Frames with start <= t < end (in days); an open end takes every frame from start on."""
    start = -math.inf if start_days is None else start_days * tau_day
    end = math.inf if end_days is None else end_days * tau_day
    return (time >= start) & (time < end)


def depth_profile(c_h: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """n(z): C_h (..., time, z) averaged over the frames in ``mask`` (NaN frames left out)."""
    sel = c_h[..., mask, :]
    valid = ~torch.isnan(sel)
    total = torch.where(valid, sel, torch.zeros_like(sel)).sum(-2)
    return total / valid.sum(-2).clamp(min=1)


def profile_moments(n: torch.Tensor, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean mu and excess kurtosis alpha of the PDF proportional to n (..., z) on bin centres z."""
    n = n.to(torch.float64)
    z = z.to(torch.float64)
    weight = n / n.sum(-1, keepdim=True)
    mu = (weight * z).sum(-1)
    dev = z - mu[..., None]
    m2 = (weight * dev**2).sum(-1)
    m4 = (weight * dev**4).sum(-1)
    return mu, m4 / m2**2 - 3.0


def classify(mu: torch.Tensor, alpha: torch.Tensor, lz: float, h: float, thresholds: AnalysisConfig) -> torch.Tensor:
    """Regime codes (see :data:`REGIMES`), first match wins:

    1. Shallow DVM: alpha >= thin_layer_alpha with |mu - H| <= niche_tolerance H (a trapped layer);
    2. Surface Accumulation: mu / Lz < surface_mu;
    3. Sinking: mu / Lz > sinking_mu, or alpha <= flat_alpha with mu below H;
    4. Deep DVM: surface_mu <= mu / Lz < deep_mu with alpha < thin_layer_alpha;
    5. otherwise transitional.
    """
    t = thresholds
    m = mu / lz
    codes = torch.full(mu.shape, TRANSITIONAL, dtype=torch.int64)
    rules = [
        (SHALLOW_DVM, (alpha >= t.thin_layer_alpha) & ((mu - h).abs() <= t.niche_tolerance * h)),
        (SURFACE_ACCUMULATION, m < t.surface_mu),
        (SINKING, (m > t.sinking_mu) | ((alpha <= t.flat_alpha) & (mu > h))),
        (DEEP_DVM, (m >= t.surface_mu) & (m < t.deep_mu) & (alpha < t.thin_layer_alpha)),
    ]
    decided = torch.zeros(mu.shape, dtype=torch.bool)
    for code, rule in rules:
        take = rule & ~decided
        codes[take] = code
        decided |= take
    return codes


def smoothed_profile(n: torch.Tensor, bin_width: float, bandwidth: float) -> torch.Tensor:
    """n(z) convolved with a Gaussian of sd ``bandwidth`` [sigma] (Fig. 4's red curve), the
    profile reflected at both ends (replicated when it is shorter than the kernel)."""
    sd = max(bandwidth / bin_width, 1e-6)
    half = int(math.ceil(4 * sd))
    x = torch.arange(-half, half + 1, dtype=torch.float64)
    kernel = torch.exp(-0.5 * (x / sd) ** 2)
    kernel = (kernel / kernel.sum()).view(1, 1, -1)
    flat = n.to(torch.float64).reshape(-1, 1, n.shape[-1])
    # reflect at the surface, zero beyond the bottom
    padded = torch.nn.functional.pad(flat, (half, half), mode="reflect" if n.shape[-1] > half else "replicate")
    return torch.nn.functional.conv1d(padded, kernel).reshape(n.shape)


@dataclass
class ProfileSummary:
    """The analysis of one run or replica (all plain Python values)."""

    mu: float
    mu_over_lz: float
    alpha: float
    regime: str
    window_days: tuple
    mean_p_up: float
    final_active_fraction: float

    def to_dict(self) -> dict:
        return {"mu": self.mu, "mu_over_lz": self.mu_over_lz, "alpha": self.alpha, "regime": self.regime,
                "window_days": list(self.window_days), "mean_p_up": self.mean_p_up,
                "final_active_fraction": self.final_active_fraction}


def summarize(config: Config, time: np.ndarray, z: np.ndarray, c_h: np.ndarray, p_up: np.ndarray,
              n_active: np.ndarray, replica_configs: list | None = None) -> list[ProfileSummary]:
    """Analyse C_h ([replica,] time, z) of a run: one summary per replica, each by its own config
    (``replica_configs``; the run's by default), whose day length and niche H set its window and
    its regime."""
    c = torch.as_tensor(np.asarray(c_h, np.float64))
    if c.ndim == 2:
        c = c[None]
    t = torch.as_tensor(np.asarray(time, np.float64))
    configs = replica_configs or [config] * c.shape[0]
    p_all = torch.as_tensor(np.asarray(p_up, np.float64)).reshape(c.shape[0], -1)
    act = np.asarray(n_active).reshape(c.shape[0], -1)
    out = []
    for r, cfg in enumerate(configs):
        a = cfg.analysis
        mask = window_mask(t, cfg.light.tau_day, a.window_start, a.window_end)
        sel = t[mask]
        if sel.numel() == 0:
            raise ConfigError("analysis.window_start", "the analysis window holds no output frame")
        n = depth_profile(c[r:r + 1], mask)
        mu, alpha = profile_moments(n, torch.as_tensor(z))
        code = classify(mu, alpha, cfg.domain.lz, cfg.strategy.h, a)
        p = p_all[r][mask]
        valid = act[r] >= 0
        last = act[r][valid][-1] if valid.any() else 0
        out.append(ProfileSummary(
            mu=float(mu[0]), mu_over_lz=float(mu[0] / cfg.domain.lz), alpha=float(alpha[0]),
            regime=REGIMES[int(code[0])],
            window_days=(float(sel.min()) / cfg.light.tau_day, float(sel.max()) / cfg.light.tau_day),
            mean_p_up=float(torch.nanmean(p)) if p.numel() else math.nan,
            final_active_fraction=float(last) / cfg.swarm.n))
    return out
