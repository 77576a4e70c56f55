"""What a claim's measure returns, the verdicts, and the runs of one candidate that the measures
read (:class:`Context`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..analysis import REGIMES
from .runs import ReplicaResult

HOLDS, PARTLY, FAILS = "holds", "partly", "fails"
#: A frame is night where the day cycle tau(t) is below this (1 % of the midday light).
NIGHT_TAU = 0.01


@dataclass
class Outcome:
    ours: str
    verdict: str
    value: float | None = None
    details: dict = field(default_factory=dict)


def verdict(ok: bool, partly: bool = False) -> str:
    return HOLDS if ok else (PARTLY if partly else FAILS)


# ---------------------------------------------------------------------------- context
@dataclass
class Context:
    """One candidate's runs, and what the claims compute from them."""

    config: object  # the candidate's config (the shared set)
    presets: dict  # name -> ReplicaResult
    no_gyrotaxis: ReplicaResult
    grid: list  # ReplicaResult of the phase diagram
    gyrotaxis: list  # the W column at GYROTAXIS_TAU and GYROTAXIS_PE
    dark: list  # single swimmers
    light: list
    probe: object = None  # a StrategyProbe, made on demand
    gyrotaxis_low_pe: list = field(default_factory=list)  # the W column at GYROTAXIS_TAU and the grid's lowest Pe

    def table(self, results=None) -> dict:
        """(pe, w) -> seed means and spreads of mu/Lz and alpha, the regime of the means, the share lost."""
        import torch

        from ..analysis import classify

        results = self.grid if results is None else results
        groups: dict = {}
        for r in results:
            groups.setdefault((r.pe, r.w), []).append(r)
        table = {}
        cfg = self.config
        for key, rs in groups.items():
            mu = np.array([r.mu_over_lz for r in rs])
            al = np.array([r.alpha for r in rs])
            lost = np.array([1.0 - r.n_active[-1] / r.config.swarm.n for r in rs])
            code = classify(torch.tensor([mu.mean() * cfg.domain.lz]), torch.tensor([al.mean()]), cfg.domain.lz,
                            cfg.strategy.h, cfg.analysis)
            table[key] = {"mu": float(mu.mean()), "alpha": float(al.mean()), "mu_sd": float(mu.std()),
                          "alpha_sd": float(al.std()), "regime": REGIMES[int(code[0])], "lost": float(lost.mean()),
                          "seeds": len(rs)}
        return table

    def boundary(self, results=None) -> dict:
        """Per Pe, the first W (upward) from which every point is Sinking; NaN if none."""
        table = self.table(results)
        out = {}
        for pe in sorted({k[0] for k in table}):
            ws = sorted(k[1] for k in table if k[0] == pe)
            sinking = [table[(pe, w)]["regime"] == "sinking" for w in ws]
            first = math.nan
            for j in range(len(ws)):
                if all(sinking[j:]):
                    first = ws[j]
                    break
            out[pe] = first
        return out


def _preset(ctx, name) -> ReplicaResult:
    return ctx.presets[name]


def _fmt(x, digits=3) -> str:
    return "nan" if x is None or not np.isfinite(x) else f"{x:.{digits}g}"
