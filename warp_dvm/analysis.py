"""Analysis in torch, in bulk: n(z), its mean and excess kurtosis, and the regime (paper, Methods).

Every function takes tensors with any leading batch shape (runs, replicas), so one call
analyses a whole phase diagram.

- ``depth_profile``: n(z) = <C_h(z, t)> over the analysis window;
- ``profile_of``: n(z) in the config's reading (``analysis.profile``: the time-averaged
  concentration or the histogram of the organisms' time-averaged depths; ``analysis.exits``:
  swimmers that left through the bottom removed or counted at Lz);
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

#: Days a run must span before its regime means anything: the regimes are patterns of the daily
#: migration, and a run shorter than one day and night has not shown one (the analysis still
#: computes mu, alpha and a class from what there is; the figures and the log say this instead).
CLASSIFY_DAYS = 1.0


def regime_text(regime: str, days: float) -> str:
    """``regime``, or "too short to classify" for a run of fewer than :data:`CLASSIFY_DAYS` days."""
    if days < CLASSIFY_DAYS * (1 - 1e-9):
        return f"too short to classify ({days:.3g} of the {CLASSIFY_DAYS:g} day a regime needs)"
    return regime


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


def with_exits_at_bottom(c_h: torch.Tensor, n_active: torch.Tensor, n: int, lx: float, ly: float,
                         dz: float) -> torch.Tensor:
    """C_h (..., time, z) with the swimmers that left through the bottom, n - n_active (..., time),
    counted in the deepest bin (``analysis.exits=at_bottom``)."""
    gone = (n - n_active.to(c_h.dtype)).clamp(min=0.0) / (lx * ly * dz)
    out = c_h.clone()
    out[..., -1] = torch.nan_to_num(out[..., -1]) + gone
    return out


def organism_histogram(depth: torch.Tensor, in_column: torch.Tensor, config: Config) -> torch.Tensor:
    """n(z) as the histogram of the organisms' own time-averaged depths (``analysis.profile=
    organism_mean``), in C_h's units (organisms per bin / (lx ly dz)), on the run's bins:

    - ``exits=removed``: each organism at its mean depth over the frames it spent in the column,
      weighted by their share of the window (one that left halfway weighs 1/2, as it does in
      <C_h>);
    - ``exits=at_bottom``: each at its mean depth with the frames after it left counted at Lz,
      weight 1.

    ``depth`` and ``in_column`` (n,) are :meth:`Simulation.organism_depths`' (NaN depth for an
    organism never in the column over the window)."""
    d, bins = config.domain, config.output.bins
    dz = d.lz / bins
    depth = depth.to(torch.float64)
    share = torch.nan_to_num(in_column.to(torch.float64))
    if config.analysis.exits == "at_bottom":
        depth = torch.nan_to_num(depth, nan=d.lz) * share + d.lz * (1.0 - share)
        weight = torch.ones_like(depth)
    else:
        weight = torch.where(torch.isfinite(depth), share, torch.zeros_like(share))
        depth = torch.nan_to_num(depth, nan=0.0)
    index = torch.clamp((depth / dz).floor().long(), 0, bins - 1)  # as the observer bins C_h
    counts = torch.zeros(bins, dtype=torch.float64).index_add_(0, index, weight)
    return counts / (d.lx * d.ly * dz)


def profile_of(config: Config, c_h: torch.Tensor, mask: torch.Tensor, n_active: torch.Tensor | None = None,
               organisms: tuple | None = None) -> torch.Tensor:
    """n(z) of one replica (C_h (time, z), its swimmers in the column (time,)) in the reading of
    ``config.analysis``: the time average of C_h over the frames in ``mask``, with the exits
    counted at Lz where ``exits=at_bottom``; or, under ``profile=organism_mean``, the histogram of
    ``organisms`` = (depth, in_column), each (n,)."""
    a, d = config.analysis, config.domain
    if a.profile == "organism_mean":
        if organisms is None:
            raise ConfigError("analysis.profile", "organism_mean needs the organisms' time-averaged depths, "
                                                  "which this run did not record (it ran with another reading)")
        return organism_histogram(torch.as_tensor(organisms[0]), torch.as_tensor(organisms[1]), config)
    if a.exits == "at_bottom":
        if n_active is None:
            raise ConfigError("analysis.exits", "at_bottom needs the swimmers in the column of each frame")
        c_h = with_exits_at_bottom(c_h, torch.as_tensor(n_active), config.swarm.n, d.lx, d.ly, d.lz / c_h.shape[-1])
    return depth_profile(c_h, mask)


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
    profile: str = "concentration"  # the readings of n(z) (analysis.profile, analysis.exits)
    exits: str = "removed"

    def to_dict(self) -> dict:
        return {"mu": self.mu, "mu_over_lz": self.mu_over_lz, "alpha": self.alpha, "regime": self.regime,
                "window_days": list(self.window_days), "mean_p_up": self.mean_p_up,
                "final_active_fraction": self.final_active_fraction, "profile": self.profile, "exits": self.exits}


def summarize(config: Config, time: np.ndarray, z: np.ndarray, c_h: np.ndarray, p_up: np.ndarray,
              n_active: np.ndarray, replica_configs: list | None = None,
              organisms: dict | None = None) -> list[ProfileSummary]:
    """Analyse C_h ([replica,] time, z) of a run: one summary per replica, each by its own config
    (``replica_configs``; the run's by default), whose day length and niche H set its window, its
    reading of n(z) (:func:`profile_of`) and its regime. ``organisms``: the organisms'
    time-averaged depths, ``{"depth", "in_column"}`` each ([replica,] n), where the run kept them."""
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
        own = None
        if organisms is not None:
            own = tuple(np.asarray(organisms[k]).reshape(c.shape[0], -1)[r] for k in ("depth", "in_column"))
        n = profile_of(cfg, c[r], mask, torch.as_tensor(act[r]), own)[None]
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
            final_active_fraction=float(last) / cfg.swarm.n, profile=a.profile, exits=a.exits))
    return out


def summarize_species(store, written: int) -> list:
    """The analysis of a mixed swarm's store, per replica: the whole column's (every species
    pooled, by the replica's config) and, under ``species``, each species' own mu, mu / Lz, alpha
    and regime (by its own config: its niche H; under ``analysis.profile=organism_mean``, of its
    own organisms' time-averaged depths), as plain dicts."""
    names = store.species
    s = len(names)
    time, z = store.time()[:written], store.z()
    c = np.asarray(store.c_h()[..., :written, :], np.float64)
    p = np.asarray(store.p_up_mean()[..., :written], np.float64)
    active = store.n_active()[..., :written]
    if not store.batched:
        c, p, active = c[None], p[None], active[None]
    r = c.shape[0]
    classes = store.class_configs()
    organisms = store.organisms()  # (analysis.profile=organism_mean) ([replica,] swimmer), species after species
    if organisms is None:
        own = summarize(store.config, time, z, c.reshape(r * s, *c.shape[2:]), p.reshape(r * s, -1),
                        active.reshape(r * s, -1), classes)
    else:
        organisms = {key: np.asarray(value).reshape(r, -1) for key, value in organisms.items()}
        starts = np.cumsum([0] + [classes[j].swarm.n for j in range(s)])
        own = [summarize(store.config, time, z, c[k, j][None], p[k, j][None], active[k, j][None], [classes[k * s + j]],
                         {key: value[k, starts[j]:starts[j + 1]][None] for key, value in organisms.items()})[0]
               for k in range(r) for j in range(s)]  # each species of its own organisms, of unequal counts
    total = active.sum(1)
    with np.errstate(invalid="ignore", divide="ignore"):
        p_all = np.where(total > 0, (np.nan_to_num(p) * active).sum(1) / np.maximum(total, 1), np.nan)
    pooled = summarize(store.config, time, z, c.sum(1), p_all, total, store.replica_configs(), organisms)
    out = []
    for k in range(r):
        entry = pooled[k].to_dict()
        entry["species"] = [{"name": names[j], "n": classes[k * s + j].swarm.n, **own[k * s + j].to_dict()}
                            for j in range(s)]
        out.append(entry)
    return out
