"""The paper's claims, each with the quantity that tests it, the paper's value, a tolerance and
its reason, and a measurement on the scorecard's runs that gives our value and a verdict:
``holds``, ``partly`` or ``fails``.

Sources are the paper's Results, Discussion, Methods and figure captions (``../paper``, quoted
briefly). A claim that no reading of the model can meet stays on the card with the numbers that
show it.

The claims come in three tiers (docs/reproduction.md):

1. the headline, Figs. 3 and 4: each of the four presets in its own regime, and the Deep DVM
   preset's periodic deep band. A candidate set with more of these wins, whatever its tier 2;
2. the substantive claims of the text and the other figures, scored after tier 1;
3. input checks and claims true by construction of the model or of the integrator: reported,
   not scored.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from . import checks_phase as phase
from . import checks_presets as presets
from . import checks_single as single
from .runs import GYROTAXIS_PE, GYROTAXIS_TAU
from .verdicts import FAILS, HOLDS, PARTLY, Context, Outcome

__all__ = ["CLAIMS", "Claim", "Context", "FAILS", "HOLDS", "Outcome", "PARTLY", "SCORED_TIERS", "TIERS",
           "UNSCORED_REASONS", "evaluate", "score"]


@dataclass
class Claim:
    id: str
    where: str
    quote: str
    quantity: str
    paper: str
    tolerance: str
    measure: Callable
    figure: str = ""
    tier: int = 2

    def evaluate(self, ctx) -> dict:
        try:
            out = self.measure(ctx)
        except Exception as err:  # noqa: BLE001 - a claim whose runs are missing or broken fails, named
            out = Outcome(f"not measured ({type(err).__name__}: {err})", FAILS)
        return {"id": self.id, "tier": self.tier, "where": self.where, "quote": self.quote,
                "quantity": self.quantity, "paper": self.paper, "tolerance": self.tolerance, "ours": out.ours,
                "verdict": out.verdict, "value": out.value, "details": out.details, "figure": self.figure}


#: The tiers: their names, and whether they are scored.
TIERS = {1: "the headline (Figs. 3-4)", 2: "the substantive claims", 3: "input checks and claims true by construction"}
SCORED_TIERS = (1, 2)

CLAIMS = [
    # ------------------------------------------------------------------ tier 1: the headline
    Claim("sa_regime", "Fig. 3a; Fig. 4a", "Surface Accumulation (Pe = 100, W = 0.1): swarm confined to the upper "
          "10 % of the water column", "regime of the Surface Accumulation preset (Pe = 100, W = 0.1), n(z) over "
          "four days", "Surface Accumulation (mu/Lz < 0.1)", "the paper's thresholds (analysis.*)",
          presets.sa_regime, "fig4_presets.png", tier=1),
    Claim("shallow_thin_layer", "Fig. 3b; Fig. 4b", "thin layer forms at the nocturnal niche (z/H = 1)",
          "regime of the Shallow DVM preset (Pe = 0.1, W = 0.1): alpha >= 3 with |mu - H| <= 0.5 H", "Shallow DVM",
          "the paper's thresholds", presets.shallow_thin_layer, "fig4_presets.png", tier=1),
    Claim("deep_regime", "Fig. 3c; Fig. 4c; Results", "Deep DVM ... 0.1 <= mu/Lz < 0.35; 0 < alpha < 3",
          "regime of the Deep DVM preset (Pe = 10, W = 0.8)", "Deep DVM", "the paper's thresholds",
          presets.deep_regime, "fig4_presets.png", tier=1),
    Claim("sinking_regime", "Fig. 3d; Fig. 4d", "Sinking (Pe = 10, W = 1.2): gradual descent and dispersion below "
          "the niche isolume", "regime of the Sinking preset (Pe = 10, W = 1.2)",
          "Sinking (mu/Lz > 0.5, or alpha <= 0 below H)", "the paper's thresholds", presets.sinking_regime,
          "fig4_presets.png", tier=1),
    Claim("deep_periodic", "Results, Deep DVM; Fig. 3c", "C_h(z, t) exhibits a periodic structure ... in phase "
          "with solar forcing", "share of the variance of the Deep DVM preset's mean depth (days 1-4) explained by "
          "its mean daily profile, and that profile's range", "periodic, deep excursions",
          "R^2 >= 0.5 and a range >= H", presets.deep_periodic, "fig3_presets.png", tier=1),
    # ------------------------------------------------------------------ tier 2: the substantive claims
    Claim("dark_exploration", "Results; Fig. 2a", "in darkness ... an exploration length scale O(10^1 sigma)",
          "median over single swimmers of (max z - min z) over one day, no light", "O(10) sigma",
          "the order of magnitude: 10^0.5 to 10^1.5 sigma (the paper gives only the order)", single.dark_exploration,
          "fig2_single_swimmer.png"),
    Claim("dark_speed_uniform", "Results; Fig. 2a", "a vertical speed uniformly distributed between 0 and 1",
          "|v_z| / u0, v_z = u0 up.p + w of the tracked single swimmers in the dark; KS distance from U(0, 1)",
          "uniform on [0, 1]", "KS <= 0.1 and 95 % within [0, 1] (correlated samples: a few hundred independent "
          "ones, KS error ~0.05)", single.dark_speed_uniform, "fig2_single_swimmer.png"),
    Claim("light_exploration", "Results; Fig. 2b", "a long-range back-and-forth vertical excursion on the order of "
          "O(10^3 sigma)", "median (max z - min z) over one day under the day-night cycle", "O(1000) sigma",
          "the order of magnitude: 10^2.5 to 10^3.5 sigma", single.light_exploration, "fig2_single_swimmer.png"),
    Claim("light_speed_bimodal", "Results; Fig. 2b", "a bi-modal swimming speed distribution",
          "modes of the smoothed histogram of |v_z| / u0 over one day", "two modes",
          "two local maxima, the lower >= 1/5 of the higher, a dip <= 70 % of the lower between them",
          single.light_speed_bimodal, "fig2_single_swimmer.png"),
    Claim("isolume_dive_rise", "Results; Fig. 1c", "from sunrise to midday ... swims downward ... after midday ... "
          "ascends at w_up until sunset", "sign of the configured strategy's w just below z_*(t), mean Deep DVM "
          "phenotype, over one day", "down all morning, up all afternoon",
          ">= 80 % of the daylight morning w < 0 and of the afternoon w > 0", single.isolume_dive_rise,
          "fig1c_strategy.png"),
    Claim("dive_rise_speeds", "Results; Fig. 1c", "organism swims downward at a nondimensional speed w_down/u0. After "
          "midday ... ascends at w_up/u0 until sunset", "the configured strategy's fastest dive and fastest ascent "
          "just below z_*(t) over one day, mean Deep DVM phenotype", "-w_down and +w_up",
          "each within 20 % (the tanh response need not saturate within the day's largest |dI/dt|)",
          single.dive_rise_speeds, "fig1c_strategy.png"),
    Claim("night_w_zero", "Results", "during nighttime, light-guided vertical migration ceases, <w>/u0 ~ 0",
          "Eq. 3's term w averaged over the Deep DVM preset's tracked swimmers in the column through the night "
          "frames (tau < 1 %)", "~ 0", "|<w>| <= 0.1 u0 (a tenth of the swimming speed)", single.night_w_zero,
          "fig3_presets.png"),
    Claim("night_at_niche", "Results", "organisms remain statistically at fixed depth H until the next dawn",
          "median depth of the Deep DVM preset at the end of each night", "H", "within 0.5 H, every night",
          single.night_at_niche, "fig3_presets.png"),
    Claim("isolume_zone", "Results, Swarm's center of mass", "the isolume zone, where light intensity ranges from "
          "50 % to 85 %, corresponds to 0.1 <= mu/Lz < 0.35", "midday depths of I = 0.85 I0 and 0.5 I0, / Lz",
          "0.1 and 0.35", "0.07-0.13 and 0.25-0.45", single.isolume_zone, ""),
    Claim("sa_two_peaks", "Results; Fig. 4a", "a dominant peak near z/H = 1, a secondary peak at the surface (z = 0)",
          "the highest point of the smoothed n(z) (Fig. 4's red curve) and its local maxima above 0.25 H",
          "the highest peak near H, a secondary one at the surface", "the highest within 0.5 H of H, and another "
          "peak above 0.25 H (partly: one of the two)", presets.sa_two_peaks, "fig4_presets.png"),
    Claim("sa_flat_between", "Results; Fig. 4a", "a relatively flat concentration in between", "max / min of the "
          "smoothed n(z) over [0.2 H, 0.8 H]", "flat", "<= 3", presets.sa_flat_between, "fig4_presets.png"),
    Claim("sa_kurtosis", "Results, Swarm's vertical distribution", "intermediate values (0 < alpha < 3) ... "
          "typical of SA and deep DVM", "alpha of the SA preset", "0 to 3", "the paper's band", presets.sa_kurtosis,
          "fig4_presets.png"),
    Claim("sa_async_excursions", "Discussion", "swimmers disperse between the free-surface and the nocturnal niche, "
          "making short, asynchronous excursions during the daytime", "by day: the median daily depth range of the "
          "SA preset's tracked swimmers, and the mean pairwise correlation of their depths", "short and "
          "asynchronous", "range <= H and correlation <= 0.5 (partly: one of the two)", presets.sa_async_excursions,
          "fig3_presets.png"),
    Claim("shallow_dives", "Results", "limited vertical mobility, constrained to shallow dives",
          "depth above which 95 % of the Shallow DVM preset's n(z) lies", "shallow", "<= 2 H",
          presets.shallow_dives, "fig3_presets.png"),
    Claim("deep_tracks_isolume", "Fig. 3c", "synchronized tracking of the diel isolume", "time of day of the swarm's "
          "deepest mean depth against that of the deepest z_*(t)", "in phase", "within 1/8 day, with z_* moving",
          presets.deep_tracks_isolume, "fig3_presets.png"),
    Claim("deep_peak_tail", "Results; Fig. 4c", "a sharp peak at the nocturnal niche and an extended tail reaching "
          "into deeper waters", "mode of the smoothed n(z), and the share of n(z) below 2 H", "peak at H, a tail",
          "mode within 0.5 H of H and >= 20 % below 2 H", presets.deep_peak_tail, "fig4_presets.png"),
    Claim("sinking_descent", "Fig. 3d; Results", "gradual descent ... causing C_h(z, t) to sink progressively over "
          "time", "daily mean depth of the Sinking preset (Pe = 10, W = 1.2), swimmers that left counted at Lz",
          "increases daily", "rises from each day to the next", presets.sinking_descent, "fig3_presets.png"),
    Claim("sinking_broad", "Results; Fig. 4d", "a broad, uniform distribution below the nocturnal niche",
          "alpha and mu of the Sinking preset", "alpha <= 0, mu > H", "the paper's thresholds", presets.sinking_broad,
          "fig4_presets.png"),
    Claim("sinking_mu", "Results, Swarm's center of mass", "values above 0.5 correspond to Sinking",
          "mu/Lz of the Sinking preset", "> 0.5", "the paper's threshold", presets.sinking_mu, "fig4_presets.png"),
    Claim("sinking_irreversible", "Discussion; Results", "Sinking, where populations drift irreversibly into deeper "
          "waters ... out of the illuminated water column", "mean share of the swimmers lost through the open bottom "
          "in four days at the grid's Sinking points", "most leave", ">= 50 % (partly: >= 10 %)",
          phase.sinking_irreversible, "fig5_phase_diagram.png"),
    Claim("shallow_all_pe", "Discussion", "Shallow DVM occurs across all the explored Peclet numbers when "
          "W <~ 0.25", "Pe columns (<= 100) with a Shallow DVM point at W <= 0.25", "all", ">= 80 %",
          phase.shallow_all_pe, "fig5_phase_diagram.png"),
    Claim("sa_corner", "Results, Competition", "the Surface Accumulation regime within a narrow range of low W "
          "(gyrotaxis dominates at Pe > 10)", "where the SA points of the grid lie", "Pe >= 10, low W",
          "every SA point at Pe >= 10, W <= 0.35, and at least one", phase.sa_corner, "fig5_phase_diagram.png"),
    Claim("deep_low_pe", "Results", "the deep DVM regime within the interval 0.3 <= W <= 1.25 at low Peclet "
          "numbers", "share of the grid points at Pe <= 1, 0.3 <= W <= 1.25 classified Deep DVM", "all",
          ">= 70 %", phase.deep_low_pe, "fig5_phase_diagram.png"),
    Claim("sinking_beyond_one", "Discussion", "as W increases beyond unity, organisms exhibit persistent downward "
          "motion ... across all Pe values", "share of the grid points at W >= 1.35 (Pe <= 100) classified "
          "Sinking", "all", ">= 70 %", phase.sinking_beyond_one, "fig5_phase_diagram.png"),
    Claim("low_pe_insensitive", "Results, Competition", "when Pe < 1 ... collective dynamics are largely insensitive "
          "to Pe but strongly shaped by W", "W rows with one regime across every Pe < 1 of the grid", "all",
          ">= 75 %", phase.low_pe_insensitive, "fig5_phase_diagram.png"),
    Claim("boundary_at_low_pe", "Results; Fig. 5e", "the smallest value of W ... is W = 1 ... shifted slightly to "
          "the right in our numerical results", "the W from which every point is Sinking, at the lowest Pe",
          "slightly above 1", "1.0 to 1.35", phase.boundary_at_low_pe, "fig5_theory.png"),
    Claim("boundary_low_pe_tau_g", "Results; Fig. 5e", "the smallest value of W for which this condition is "
          "satisfied is W = 1, which appears independent of the gyrotactic timescale tau_G", "the W from which "
          f"every point is Sinking at the lowest Pe with tau_G = {GYROTAXIS_TAU:g}, against tau_G = 1",
          "W ~ 1 at either tau_G", "1.0 to 1.35 and within 0.2 of the tau_G = 1 boundary", phase.boundary_low_pe_tau_g,
          "fig_gyrotaxis.png"),
    Claim("boundary_follows_floating_line", "Results, Eq. 9; Fig. 5e", "the condition w = 0 defines a region in "
          "which DVM can emerge: W ~ 1 + 2 u0/w_up [coth(lambda) - 1/(2 lambda)]", "the measured Sinking boundary "
          "against W = 1 + <up.p>, per Pe <= 100", "on the line, rising with Pe",
          "within 0.3 at >= 70 % of the Pe, and never falling by more than 0.2", phase.boundary_follows_floating_line,
          "fig5_theory.png"),
    Claim("high_pe_deep", "Results, Competition", "at high Pe (> 100), strong directional persistence ... "
          "sustaining deep DVM", "share of the Pe = 1000 points at 1 < W <= 1.5 classified Deep DVM", "Deep DVM",
          ">= 50 %", phase.high_pe_deep, "fig5_phase_diagram.png"),
    Claim("deep_w_over_wup", "Results", "in this region, the magnitude of the vertical velocity satisfies "
          "|w|/w_up ~ 0.4", "time mean of |w| / w_up of the tracked swimmers of the Deep DVM points at Pe <= 1",
          "~ 0.4", "0.2 to 0.8 (a factor of 2)", phase.deep_w_over_wup, "fig5_phase_diagram.png"),
    Claim("gyrotaxis_sa", "Results, Competition", "we expect this regime [Surface Accumulation] to vanish in the "
          "absence of gyrotaxis", "regime of the SA preset with motility.tau_g = null", "not SA",
          "any other regime", phase.gyrotaxis_sa, "fig_gyrotaxis.png"),
    Claim("tau_g_shrinks_dvm", "Results; Fig. 5e", "large tau_G ... shrinking the DVM region",
          f"Sinking boundary at Pe = {GYROTAXIS_PE:g} with tau_G = 10 against tau_G = 1",
          "a lower boundary", "strictly lower", phase.tau_g_shrinks_dvm, "fig_gyrotaxis.png"),
    Claim("rheobase_20", "Results, Eq. 3", "for R >= 20, the swimming response is strongly attenuated, resulting in "
          "near-zero w", "largest |w| / w_up of the configured strategy at R = 20 over a day and the column "
          "below z_*(t), where the photokinetic response acts",
          "~ 0", "<= 0.05", single.rheobase_20, "figS1_sensitivity.png"),
    # ------------------------------------------------------------------ tier 3: inputs, by construction
    Claim("bottom_light", "Results", "light intensity in the deepest region is approximately 5 % of the surface "
          "value", "exp(-k_d Lz)", "5 %", "3 % to 8 %", single.bottom_light, "", tier=3),
    Claim("isolume_moves", "Fig. 1b; Fig. 3", "the time-dependent depth z_*(t)/H of the target isolume (dashed)",
          "share of each day with z_*(t) below H", "z_* deepens each morning, rises each afternoon",
          "between 5 % and 95 % of every day", single.isolume_moves, "fig3_presets.png", tier=3),
    Claim("initial_gaussian", "Methods; Fig. S2", "the initial distribution of particles followed a Gaussian "
          "profile centered at the nocturnal isolume depth H", "moments of the first frame's n(z)",
          "Gaussian at H", "mean within 5 % of H, sd within 15 % of the layer's, |excess kurtosis| < 1",
          presets.initial_gaussian, "figS2_initial.png", tier=3),
    Claim("langevin_alignment", "Results; Fig. 5c", "<p> = coth(lambda) - 1/lambda", "the grid's mean up.p per Pe "
          "against the Langevin law (lambda = Pe / (u0 tau_G))", "the law", "0.05 (a few standard errors at the "
          "small scale's N)", phase.langevin_alignment, "fig5_theory.png", tier=3),
    Claim("fig5d_w_decreases", "Results, Eq. 8; Fig. 5d", "as W increases, the net vertical velocity decreases, "
          "eventually becoming negative", "the configured strategy's night-time w / w_up just below H, for W from "
          "0.1 to 1.5", "decreasing, from > 0 to < 0", "monotone and changing sign", single.fig5d_w_decreases,
          "fig5_theory.png", tier=3),
    Claim("counter_orientation", "Results; Fig. S4", "they can orient upward while downward swimming or orient "
          "downward while swimming toward the surface", "share of the Deep DVM preset's swimming time with "
          "up.p and w of opposite signs (|up.p| > 0.2, |w| > 0.1 u0)", "it happens", "5 % to 95 %",
          presets.counter_orientation, "figS4_orientation.png", tier=3),
    Claim("deep_keeps_swimmers", "Results, Deep DVM", "synchronized upward and downward migrations that follow the "
          "daily cycle (a periodic structure)", "share of the Deep DVM preset lost through the open bottom in "
          "four days", "a periodic swarm returns", "<= 5 %", presets.deep_keeps_swimmers, "fig5_phase_diagram.png",
          tier=3),
    Claim("night_velocity_zero", "Results; Methods", "during nighttime ... <w>/u0 ~ 0 (with <.> a time- and "
          "horizontally-averaged operator)", "the whole vertical velocity (Eq. 1's z component) of the Deep DVM "
          "preset's swimmers in the column, from the swarm's displacement between night frames (tau < 1 %)",
          "~ 0", "|<w>| <= 0.1 u0", single.night_velocity_zero, "fig3_presets.png", tier=3),
    Claim("sensitivity_sharpens", "Results; Fig. S1", "small values (L << 1) produce sharp responses, while larger "
          "values yield smoother transitions", "width in S of the tanh transition of the configured strategy at "
          "L/2, L and 2L", "grows with L", "strictly", single.sensitivity_sharpens, "figS1_sensitivity.png", tier=3),
]

#: Why each tier-3 claim is not scored: it checks an input, or the model or the integrator gives it
#: by construction.
UNSCORED_REASONS = {
    "bottom_light": "an input: k_d = ln(20) / Lz is set so",
    "isolume_moves": "an input: z_*(t) follows from the light field, I_* and H",
    "initial_gaussian": "an input: the initial layer is drawn so",
    "langevin_alignment": "a test of the integrator: the stationary law of Eq. 5",
    "fig5d_w_decreases": "true by construction: Eq. 3 is linear in w_down",
    "counter_orientation": "true by construction: any dive under gyrotaxis gives it",
    "deep_keeps_swimmers": "inferred, not in the paper",
    "night_velocity_zero": "the whole velocity at night vanishes wherever the swarm stays at H: it repeats "
                           "night_at_niche",
    "sensitivity_sharpens": "true by construction: the width of a tanh response grows with L",
}


def evaluate(ctx, ids=None) -> list[dict]:
    """Every claim (or those of ``ids``) on one candidate's runs."""
    return [c.evaluate(ctx) for c in CLAIMS if ids is None or c.id in ids]


def _counts(rows: list[dict]) -> dict:
    counts = {v: sum(r["verdict"] == v for r in rows) for v in (HOLDS, PARTLY, FAILS)}
    return {**counts, "total": len(rows), "score": counts[HOLDS] + 0.5 * counts[PARTLY]}


def score(rows: list[dict]) -> dict:
    """Per tier, how many claims hold, partly hold and fail, and a score (holds 1, partly 0.5); the
    counts and score of the scored tiers (1 and 2) together; and ``rank``, the scores of tier 1 and
    tier 2 in that order: candidates compare by it, so that more of the headline wins whatever
    tier 2 says."""
    tiers = {t: _counts([r for r in rows if r.get("tier", 2) == t]) for t in TIERS}
    scored = _counts([r for r in rows if r.get("tier", 2) in SCORED_TIERS])
    return {**scored, "tiers": tiers, "rank": [tiers[1]["score"], tiers[2]["score"]]}
