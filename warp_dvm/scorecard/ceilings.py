"""Claims that cannot hold together: pairs (or sets) of the paper's claims that no one parameter
set can meet at once, each with its derivation, its numbers computed from the card's config and
grid, so that the scorecard's ceiling is explicit."""

from __future__ import annotations

import math

import numpy as np

from ..phase_diagram import langevin
from .runs import PAPER_PE, PAPER_W, PRESETS


def _light_zone(config) -> dict:
    """isolume_zone against bottom_light: the midday depth of a fraction f of the surface light is
    ln(1/f) / k_d, so with the bottom at a fraction b (k_d = ln(1/b) / Lz) I = 0.85 I0 lies at
    ln(1/0.85) / ln(1/b) Lz; the claimed 0.1 Lz needs b = 0.85^10."""
    b = math.exp(-config.k_d * config.domain.lz)
    z85 = math.log(1 / 0.85) / math.log(1 / b)
    z50 = math.log(2.0) / math.log(1 / b)
    needed = 0.85 ** 10
    return {"claims": ["isolume_zone", "bottom_light"],
            "text": f"With {100 * b:.1f} % of the light at the bottom (bottom_light asks 3-8 %), the midday depths "
                    f"of I = 0.85 I0 and 0.5 I0 are ln(1/0.85) / ln(1/b) Lz = {z85:.3f} Lz and ln 2 / ln(1/b) Lz = "
                    f"{z50:.3f} Lz. isolume_zone asks 0.1 Lz for the first, which needs b = 0.85^10 = "
                    f"{100 * needed:.0f} % at the bottom: outside bottom_light's band. One attenuation k_d cannot "
                    "meet both."}


def _floating_line(config, pes, ws) -> dict:
    """boundary_follows_floating_line against sinking_regime: a Sinking preset at (Pe_s, W_s) puts
    the Sinking boundary at or below W_s there; a boundary that rises with Pe is then at or below
    W_s at every smaller Pe, and no measured boundary lies above the grid's largest W. It is within
    0.3 of the line W = 1 + <up.p> only where the line is at most 0.3 above that ceiling."""
    (_, pe_s, w_s), = [p for p in PRESETS if p[0] == "sinking"]
    tau_g = config.motility.tau_g or math.inf
    u0 = config.motility.u0
    pes = np.asarray([p for p in pes if p <= 100.0])
    line = 1.0 + langevin(pes / (u0 * tau_g))
    ceiling = np.where(pes <= pe_s, w_s, max(ws))
    reachable = int(np.sum(line <= ceiling + 0.3))
    line_s = 1.0 + float(langevin(pe_s / (u0 * tau_g)))
    return {"claims": ["boundary_follows_floating_line", "sinking_regime"],
            "text": f"The floating line W = 1 + <up.p> is {line_s:.2f} at the Sinking preset's Pe = {pe_s:g}. If that "
                    f"preset sinks at W = {w_s:g}, the Sinking boundary there is at most {w_s:g}, {line_s - w_s:.2f} "
                    f"below the line; a boundary that rises with Pe is at most {w_s:g} at every smaller Pe too, and "
                    f"none is measured above the grid's largest W, {max(ws):g}. Within 0.3 of the line the boundary "
                    f"can then be at {reachable} of the grid's {len(pes)} Pe <= 100 "
                    f"({100 * reachable / len(pes):.0f} %; the claim asks 70 %)."}


def _night_term(config) -> dict:
    """night_w_zero against night_at_niche: a swarm that holds its depth at night has zero mean
    velocity, so Eq. 3's mean term cancels the gyrotactic mean swimming u0 <up.p>."""
    (_, pe, _), = [p for p in PRESETS if p[0] == "deep_dvm"]
    tau_g = config.motility.tau_g
    m = 0.0 if tau_g is None else float(langevin(pe / (config.motility.u0 * tau_g)))
    return {"claims": ["night_w_zero", "night_at_niche"],
            "text": f"A swarm that stays at H through the night (night_at_niche) moves with zero mean velocity, so "
                    f"the mean of Eq. 3's term balances the upward gyrotactic swimming: <w> = -u0 <up.p> = "
                    f"{-m:.2f} u0 at the Deep DVM preset's Pe = {pe:g}. night_w_zero asks |<w>| <= 0.1 u0, which "
                    f"needs <up.p> <= 0.1 (lambda <= 0.3): not at Pe = {pe:g} with gyrotaxis."}


def ceilings(config, pes=PAPER_PE, ws=PAPER_W) -> list[dict]:
    """Each set of claims that cannot hold together on the grid ``pes`` x ``ws``: ``{"claims": [...],
    "text": derivation}``."""
    return [_light_zone(config), _floating_line(config, pes, ws), _night_term(config)]
