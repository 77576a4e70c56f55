"""The continuum twin's coefficients: the light field, the target depth and Eq. 3 in torch, for
a batch of configs at once, and each config's phenotype classes.

These are the formulas of :mod:`warp_dvm.light` and :mod:`warp_dvm.strategies.paper` written
again in torch, so that the twin runs batched over grid points and is differentiable in its
continuous parameters (:mod:`warp_dvm.continuum.fit`). tests/test_continuum.py holds them equal
to the engine's Warp functions on a grid of (z, t, w_down), to float32 precision.

Only the paper's strategy and still water have a continuum form here; :func:`coefficients`
refuses any other in one line.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import torch

from ..config import BRANCH_RULES, FORMS, I_STAR_REFERENCES, TARGET_RULES, Config, ConfigError
from ..strategies.paper import paper_section
from .dispersion import dispersion

#: Probability left beyond the last phenotype class kept (it is lumped into that class).
PHENOTYPE_TAIL = 1e-7
#: The most phenotype classes the twin solves per config (finer Poisson spreads are merged).
MOST_CLASSES = 32
#: The continuous parameters of a batch, each a (batch,) tensor: what :mod:`.fit` may vary.
CONTINUOUS = ("i0", "k_d", "tau_day", "phase", "tau0", "b", "i_star", "h", "w_up", "l", "r", "u0",
              "mean_up", "d_zz")


@dataclass
class Coefficients:
    """The model of a batch of configs, as (batch,) tensors (float64) and integer codes."""

    i0: torch.Tensor
    k_d: torch.Tensor
    tau_day: torch.Tensor
    phase: torch.Tensor
    tau0: torch.Tensor
    b: torch.Tensor
    i_star: torch.Tensor
    h: torch.Tensor
    w_up: torch.Tensor
    l: torch.Tensor  # noqa: E741 - the paper's L
    r: torch.Tensor
    u0: torch.Tensor
    mean_up: torch.Tensor  # <up.p> = coth(lambda) - 1 / lambda (0 without gyrotaxis)
    d_zz: torch.Tensor  # the vertical dispersion of swimming, plus D_T [sigma^2 / tau_G]
    light_on: torch.Tensor  # bool
    strategy_on: torch.Tensor  # bool
    relative_to_now: torch.Tensor  # bool: I_* = i_star I0 tau(t)
    target_rule: torch.Tensor  # int codes of TARGET_RULES
    branch_light: torch.Tensor  # bool: dive where I >= I_*
    richards: torch.Tensor  # bool: Eq. 3 in Richards' form
    dirichlet: torch.Tensor  # bool: w = 0 at the surface
    w_down: torch.Tensor  # (batch, class) each class's w_down,i [sigma / tau_G]
    share: torch.Tensor  # (batch, class) its share of the swarm

    @property
    def batch(self) -> int:
        return len(self.k_d)

    def take(self, index: torch.Tensor) -> "Coefficients":
        """The coefficients of the batch members ``index`` (a batch member may come more than once)."""
        return Coefficients(**{f.name: getattr(self, f.name)[index] for f in dataclasses.fields(self)})

    def to(self, device) -> "Coefficients":
        """The same coefficients on ``device``."""
        return Coefficients(**{f.name: getattr(self, f.name).to(device) for f in dataclasses.fields(self)})


def phenotype_classes(config: Config, most: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(w_down of each class, its share): ``poisson``, w_down,i = q u0 k with k ~ Poisson(w_down /
    (q u0)) for k = 0, 1, ... until the tail beyond is below :data:`PHENOTYPE_TAIL` (lumped into the
    last class); ``none``, one class at the mean. A fine quantum q makes hundreds of classes of
    nearly equal speeds: beyond ``most`` (:data:`MOST_CLASSES` by default) neighbouring classes are
    merged into ``most`` groups of about equal share, each at its members' mean w_down (the mean and
    the variance of w_down kept to within the groups' own spread)."""
    mean = config.w_down
    if config.swarm.phenotype == "none" or mean == 0.0:
        return np.array([mean]), np.array([1.0])
    quantum = config.swarm.phenotype_quantum * config.motility.u0
    lam = mean / quantum
    shares, k, cdf = [], 0, 0.0
    log_p = -lam
    while True:
        p = math.exp(log_p)
        shares.append(p)
        cdf += p
        if 1.0 - cdf < PHENOTYPE_TAIL and k >= lam:
            break
        k += 1
        log_p += math.log(lam) - math.log(k)
    shares[-1] += max(1.0 - cdf, 0.0)
    w = quantum * np.arange(len(shares), dtype=np.float64)
    p = np.asarray(shares)
    most = MOST_CLASSES if most is None else most
    if len(p) <= most:
        return w, p
    # groups of about equal share: class k joins group floor(most * (CDF before k + p_k / 2))
    group = np.minimum((most * (np.cumsum(p) - 0.5 * p)).astype(int), most - 1)
    share = np.bincount(group, weights=p, minlength=most)
    keep = share > 0
    mean = np.bincount(group, weights=p * w, minlength=most)[keep] / share[keep]
    return mean, share[keep]


def continuum_form_of(config: Config) -> None:
    """Raise a one-line :class:`ConfigError` for what the twin cannot represent."""
    if config.strategy.enabled and config.strategy.kind != "paper":
        raise ConfigError("strategy.kind", f"the continuum twin knows Eq. 3 (kind paper) only, not "
                                           f"{config.strategy.kind!r}")
    if config.flow.kind != "none":
        raise ConfigError("flow.kind", f"the continuum twin has no form of the flow {config.flow.kind!r} (still "
                                       f"water only)")
    if config.swarm.species:
        raise ConfigError("swarm.species", "the continuum twin runs one species")
    if config.swarm.initial != "layer":
        raise ConfigError("swarm.initial", "the continuum twin starts from the initial layer only")


def coefficients(configs: list[Config], dtype=torch.float64, device=None) -> Coefficients:
    """The :class:`Coefficients` of a batch of configs (each checked by :func:`continuum_form_of`),
    on ``device`` (default torch's)."""
    for c in configs:
        continuum_form_of(c)

    def col(values, kind=dtype):
        return torch.tensor(values, dtype=kind, device=device)

    transport = [dispersion(c.motility.pe, c.motility.tau_g, c.motility.u0) for c in configs]
    classes = [phenotype_classes(c) for c in configs]
    width = max(len(w) for w, _ in classes)
    w_down = np.zeros((len(configs), width))
    share = np.zeros((len(configs), width))
    for i, (w, p) in enumerate(classes):
        w_down[i, :len(w)] = w
        share[i, :len(p)] = p
    paper = [paper_section(c) for c in configs]  # Eq. 3's L, R and readings (strategy.params)
    return Coefficients(
        i0=col([c.light.i0 for c in configs]), k_d=col([c.k_d for c in configs]),
        tau_day=col([c.light.tau_day for c in configs]), phase=col([c.light.phase for c in configs]),
        tau0=col([c.light.tau0 for c in configs]), b=col([c.light.b for c in configs]),
        i_star=col([c.light.i_star for c in configs]), h=col([c.strategy.h for c in configs]),
        w_up=col([c.w_up for c in configs]), l=col([s.l for s in paper]),
        r=col([s.r for s in paper]), u0=col([c.motility.u0 for c in configs]),
        mean_up=col([m for m, _ in transport]),
        d_zz=col([d + c.motility.d_t for (_, d), c in zip(transport, configs)]),
        light_on=col([c.light.enabled for c in configs], torch.bool),
        strategy_on=col([c.strategy.enabled for c in configs], torch.bool),
        relative_to_now=col([c.light.i_star_relative_to == I_STAR_REFERENCES[1] for c in configs], torch.bool),
        target_rule=col([TARGET_RULES.index(c.strategy.target) for c in configs], torch.int64),
        branch_light=col([s.branch == BRANCH_RULES[1] for s in paper], torch.bool),
        richards=col([s.form == FORMS[1] for s in paper], torch.bool),
        dirichlet=col([s.surface == "dirichlet" for s in paper], torch.bool),
        w_down=torch.tensor(w_down, dtype=dtype, device=device),
        share=torch.tensor(share, dtype=dtype, device=device))


@dataclass
class Day:
    """The light field of each batch member at one time: (batch,) tensors."""

    tau: torch.Tensor  # tau(t) (Eq. 1)
    tau_rate: torch.Tensor  # d tau / dt
    z_iso: torch.Tensor  # the isolume's depth (-inf in the dark)
    z_star: torch.Tensor  # the target depth z_*(t) (Eq. 2)


def day_at(co: Coefficients, t: torch.Tensor) -> Day:
    """tau(t), d tau / dt, z_iso(t) and z_*(t) at times ``t`` (batch,) [tau_G] (Eqs. 1-2, in the
    readings of :func:`warp_dvm.light.target_depth`)."""
    days = t / co.tau_day
    theta = 2.0 * math.pi * (days - torch.floor(days)) - co.phase
    base = torch.clamp(1.0 - torch.sin(theta), min=0.0)
    tau = torch.where(co.light_on, co.tau0 * base**co.b, torch.zeros_like(t))
    rate = torch.where(co.light_on, -co.tau0 * co.b * base ** (co.b - 1.0) * torch.cos(theta) * (2.0 * math.pi
                                                                                                   / co.tau_day),
                       torch.zeros_like(t))
    isolume = co.i_star * co.i0 * torch.where(co.relative_to_now, tau, torch.ones_like(tau))
    surface = co.i0 * tau
    lit = (surface > 0.0) & (isolume > 0.0)
    z_iso = torch.where(lit, torch.log(torch.where(lit, surface / torch.where(lit, isolume, 1.0), 1.0)) / co.k_d,
                        torch.full_like(t, -math.inf))
    bright = surface > isolume
    niche = torch.where(bright, torch.maximum(co.h, z_iso), co.h)
    isolume_rule = torch.where(bright, z_iso, co.h)
    printed = torch.where(tau > 0.0, z_iso, co.h)
    z_star = torch.where(co.target_rule == TARGET_RULES.index("printed"), printed,
                         torch.where(co.target_rule == TARGET_RULES.index("isolume"), isolume_rule, niche))
    z_star = torch.where(co.light_on, z_star, co.h)
    z_iso = torch.where(co.light_on, z_iso, torch.full_like(t, -math.inf))
    return Day(tau=tau, tau_rate=rate, z_iso=z_iso, z_star=z_star)


@dataclass
class StrategyRows:
    """Eq. 3's factors that are one value per row (a batch member or a column) at one time, apart
    from the operations over every depth (:func:`strategy_apply`): the twin computes them for
    every step at once, as they cost more per step than the operations over depth at one point."""

    gain: torch.Tensor  # (row,) -I0 d tau / dt / L: -dI/dt / L at the surface
    edge: torch.Tensor  # (row,) the dive branch lies above it (z_*(t), or just below z_iso(t))
    neg_k_d: torch.Tensor  # (row,) -k_d
    c1: torch.Tensor  # (row,) (k_d + R) / L: A1 = -dI/dt / L - c1
    c2: torch.Tensor  # (row,) (k_d - R) / L: A2 = -dI/dt / L - c2
    half_up: torch.Tensor  # (row,) w_up / 2
    b_scale: torch.Tensor  # (row,) 1 (printed) or 1/2 (Richards): b = b_scale tanh A2 - 1/2
    off: torch.Tensor  # (row,) bool: no strategy (w = 0)
    dirichlet: torch.Tensor  # (row,) bool: w = 0 at z <= 0
    sharp: bool = True  # the branches switch at the edge (else over a logistic ramp)
    branch_width: float = 0.0
    any_off: bool = True  # some row has w = 0 somewhere: the mask is needed


def strategy_rows(co: Coefficients, day: Day, branch_width: float = 0.0, constant: StrategyRows | None = None
                  ) -> StrategyRows:
    """The :class:`StrategyRows` of ``co`` on ``day`` (each field (row,), or (time, row) for a day
    of (time, row) tensors); ``constant``: the time-independent fields of an earlier call, reused."""
    rise = 1.0 / co.l
    if branch_width > 0.0:
        edge = torch.where(co.branch_light, day.z_iso, day.z_star)
    else:
        # z <= z_iso is z < the next float above z_iso: one comparison serves both branch rules
        edge = torch.where(co.branch_light, torch.nextafter(day.z_iso, torch.full_like(day.z_iso, math.inf)),
                           day.z_star)
    gain = -co.i0 * day.tau_rate * rise
    if constant is not None:
        return dataclasses.replace(constant, gain=gain, edge=edge)
    off = ~co.strategy_on
    return StrategyRows(gain=gain, edge=edge, neg_k_d=-co.k_d, c1=(co.k_d + co.r) * rise, c2=(co.k_d - co.r) * rise,
                        half_up=0.5 * co.w_up, b_scale=torch.where(co.richards, 0.5, 1.0).to(co.w_up.dtype),
                        off=off, dirichlet=co.dirichlet, sharp=branch_width <= 0.0, branch_width=branch_width,
                        any_off=bool((off | co.dirichlet).any()))


def strategy_apply(rows: StrategyRows, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Eq. 3 as w = a + w_down,i b at depths ``z`` (row, depth), from the rows' factors."""
    def row(x):
        return x[:, None]

    rate = torch.exp(z * row(rows.neg_k_d)) * row(rows.gain)  # -dI/dt / L
    half_up = row(rows.half_up)
    a = torch.addcmul(half_up, half_up, torch.tanh(rate - row(rows.c1)))
    b = torch.addcmul(torch.full_like(half_up, -0.5), row(rows.b_scale), torch.tanh(rate - row(rows.c2)))
    if rows.sharp:
        dive = z < row(rows.edge)
        a = a.masked_fill(dive, 0.0)
        b = b.masked_fill(dive, -1.0)
    else:
        dive = torch.sigmoid((row(rows.edge) - z) / rows.branch_width)
        a = (1.0 - dive) * a
        b = (1.0 - dive) * b - dive
    if rows.any_off:
        off = row(rows.off) | (row(rows.dirichlet) & (z <= 0.0))
        a, b = a.masked_fill(off, 0.0), b.masked_fill(off, 0.0)
    return a, b


def strategy_terms(co: Coefficients, day: Day, z: torch.Tensor,
                   branch_width: float = 0.0) -> tuple[torch.Tensor, torch.Tensor]:
    """Eq. 3 split as w = a + w_down,i b at depths ``z`` (batch, depth): the part every phenotype
    shares and the factor of its own w_down,i. Above the target (or where I >= I_*): a = 0,
    b = -1 (the dive); below it a = 1/2 w_up [1 + tanh A1] and b = 1/2 [2 tanh A2 - 1] (printed) or
    1/2 [tanh A2 - 1] (Richards), A1 = -(S + R) / L, A2 = -(S - R) / L, S = dI/dt + k_d (the sums
    grouped as dI/dt + (k_d +- R), equal to float rounding).

    ``branch_width`` > 0 [sigma] blends the two branches over a logistic ramp of that width about
    z_*(t) (or z_iso(t)), so that the target depth's parameters get a gradient; 0 is Eq. 3."""
    return strategy_apply(strategy_rows(co, day, branch_width), z)


def top_speed(co: Coefficients) -> torch.Tensor:
    """(batch,) the fastest any class moves vertically: u0 plus Eq. 3's top speed for its fastest
    phenotype (``paper_top_speed``)."""
    wd = co.w_down.max(dim=1).values
    strategy = torch.where(co.richards, torch.maximum(wd, co.w_up), torch.maximum(1.5 * wd, co.w_up + 0.5 * wd))
    return co.u0 + torch.where(co.strategy_on, strategy, torch.zeros_like(strategy))
