"""The photokinetic swimming strategy of the paper (Eq. 3), in every reading of its ambiguous
branch and surface condition (docs/model.md)."""

from dataclasses import dataclass

import warp as wp

from ..light import LocalLight
from ..plugins import plugin_section
from ..rules import BRANCH_RULES, FORMS, SURFACE_RULES, finite, one_of, param, positive
from .base import Strategy

#: Device codes of the branch and surface rules and of Eq. 3's forms: their places in the
#: config's lists.
BRANCH_LIGHT = wp.constant(BRANCH_RULES.index("light"))
SURFACE_DIRICHLET = wp.constant(SURFACE_RULES.index("dirichlet"))
FORM_RICHARDS = wp.constant(FORMS.index("richards"))


@dataclass
class PaperSection:
    """``strategy.params`` of ``strategy.kind=paper``, the default: Eq. 3's response below the
    target depth and the readings of its branch and surface condition (docs/model.md). The target
    depth's keys (``strategy.h``, ``strategy.target``) stay in ``strategy``: the light field, the
    initial layer and the analysis read them whatever the strategy."""

    #: Light sensitivity L of the tanh response (paper Eq. 3) [1 / tau_G] (calibrated: L = 0.1 k_d
    #: with k_d = ln(20) / 4000, a sharp response that saturates within the day's |dI/dt|,
    #: docs/calibration.md).
    l: float = param(7.489330683884977e-05, positive)  # noqa: E741  (the paper's name)
    #: Rheobase R [1 / tau_G]: the dead band |S| < R of Richards' form, where the strategy does not
    #: swim (calibrated: R = 1.15 k_d, just above the night-time S = k_d, so that the night is nearly
    #: silent, docs/calibration.md).
    r: float = param(0.0008612730286467723, finite)
    #: The form of Eq. 3's second term, below the target depth: ``printed``:
    #: 1/2 w_down,i [2 tanh A2 - 1], as typeset (w spans [-1.5 w_down,i, w_up + w_down,i / 2] and is
    #: never 0 for R >> |S|); ``richards``: 1/2 w_down,i [tanh A2 - 1], the photokinetic model of
    #: Richards et al. (1996) that the paper's Methods say it follows: -w_down,i for S >> R (the
    #: morning dive), +w_up for S << -R (the afternoon ascent) and 0 for |S| < R (a dead band: no
    #: light-guided swimming at night when R > k_d, and w = 0 for R >= 20), docs/model.md
    #: (calibrated: ``richards``; no set of the printed form tried put more than three of the four
    #: presets in their regimes, docs/calibration.md).
    form: str = param("richards", one_of(FORMS))
    #: The branch of Eq. 3: ``target``: dive (w = -w_down,i) above z_*(t), Eq. 3's tanh response
    #: below; ``light``: dive where I(z, t) >= I_*, as Eq. 3 is printed (H then never acts).
    branch: str = param("target", one_of(BRANCH_RULES))
    #: The surface: ``clamp``: no penetration, z <- max(z, 0), the strategy velocity unchanged;
    #: ``dirichlet``: also w = 0 at the surface (the paper's Dirichlet condition w(z = 0) = 0), so
    #: that a swimmer at z = 0 leaves it only by swimming (u0 p).
    surface: str = param("clamp", one_of(SURFACE_RULES))


def paper_section(config) -> PaperSection:
    """The paper strategy's parameters of ``config`` (its ``strategy.params`` over the defaults,
    checked), for the host's readers of L, R and the readings (the continuum twin, the figures, the
    scorecard); the defaults where the config's strategy is another kind."""
    if config.strategy.kind != Paper.key:
        return PaperSection()
    return plugin_section(Paper(), config.strategy.params, "strategy.params")


@wp.func
def too_bright(z: float, z_star: float, z_iso: float, branch: int) -> bool:
    """Whether a swimmer at depth z takes Eq. 3's first branch (dive): above the target depth,
    z < z_*(t) (``target``), or where the light is at least I_*, I(z, t) >= I_*, that is
    z <= z_iso(t) (``light``, Eq. 3 as printed)."""
    if branch == BRANCH_LIGHT:
        return z <= z_iso
    return z < z_star


@wp.func
def vertical_swimming_velocity(
    dive: bool, light_rate: float, k_d: float,
    w_up: float, w_down: float, sensitivity: float, rheobase: float, form: int,
) -> float:
    """Strategy velocity w(z, t), positive upward (paper Eq. 3).

    - too bright (``dive``): w = -w_down;
    - else, with A1 = -(S + R) / L, A2 = -(S - R) / L and S = dI/dt + k_d:
      - ``printed``: w = 1/2 w_up [1 + tanh A1] + 1/2 w_down [2 tanh A2 - 1];
      - ``richards``: w = 1/2 w_up [1 + tanh A1] + 1/2 w_down [tanh A2 - 1] (Richards et al. 1996:
        -w_down for S >> R, +w_up for S << -R, 0 for |S| < R).

    ``light_rate`` is dI/dt at the swimmer, ``sensitivity`` is L, ``rheobase`` is R and ``form``
    the place of the form in ``config.FORMS``. ``paper_top_speed`` bounds |w|.
    """
    if dive:
        return -w_down
    s = light_rate + k_d
    a1 = -(s + rheobase) / sensitivity
    a2 = -(s - rheobase) / sensitivity
    ascent = 0.5 * w_up * (1.0 + wp.tanh(a1))
    if form == FORM_RICHARDS:
        return ascent + 0.5 * w_down * (wp.tanh(a2) - 1.0)
    return ascent + 0.5 * w_down * (2.0 * wp.tanh(a2) - 1.0)


@wp.func
def surface_condition(w: float, z: float, rule: int) -> float:
    """The strategy velocity at the surface: unchanged (``clamp``: the step's z <- max(z, 0) alone
    keeps swimmers in the water), or zero at z = 0 (``dirichlet``: the paper's w(z = 0) = 0)."""
    if rule == SURFACE_DIRICHLET and z <= 0.0:
        return 0.0
    return w


@wp.struct
class PaperParams:
    w_up: float  # upward strategy speed [sigma / tau_G]
    sensitivity: float  # L
    rheobase: float  # R
    form: int  # config.FORMS
    branch_rule: int  # config.BRANCH_RULES
    surface_rule: int  # config.SURFACE_RULES


@wp.func
def paper_velocity(z: float, w_down: float, light: LocalLight, params: PaperParams) -> float:
    """Eq. 3 in the config's reading of its branch and of the surface condition."""
    dive = too_bright(z, light.z_star, light.z_iso, params.branch_rule)
    w = vertical_swimming_velocity(dive, light.rate, light.k_d, params.w_up, w_down, params.sensitivity,
                                   params.rheobase, params.form)
    return surface_condition(w, z, params.surface_rule)


@wp.func
def paper_top_speed(w_down: float, params: PaperParams) -> float:
    """The largest |w| of Eq. 3: ``printed``: max(1.5 w_down, w_up + w_down / 2), its morning dive
    (tanh -> -1) or its afternoon rise (tanh -> 1); ``richards``: max(w_down, w_up), each term
    within [0, w_up] and [-w_down, 0]. The dive above z_*, w_down, is no faster than either."""
    if params.form == FORM_RICHARDS:
        return wp.max(w_down, params.w_up)
    return wp.max(1.5 * w_down, params.w_up + 0.5 * w_down)


class Paper(Strategy):
    """Paper Eq. 3 (``strategy.kind=paper``, the default): dive at w_down,i above the target depth
    (or where I >= I_*), below it the tanh response to S = dI/dt + k_d of sensitivity L and
    rheobase R in the printed form or Richards' (:class:`PaperSection`: ``strategy.params.l``,
    ``strategy.params.r``, ``strategy.params.form``, ``strategy.params.branch``,
    ``strategy.params.surface``)."""

    key = "paper"
    Params = PaperParams
    velocity = paper_velocity
    top_speed = paper_top_speed
    Section = PaperSection

    def device_params(self, config, section: PaperSection) -> PaperParams:
        p = PaperParams()
        p.w_up = config.w_up
        p.sensitivity, p.rheobase = section.l, section.r
        p.form = FORMS.index(section.form)
        p.branch_rule = BRANCH_RULES.index(section.branch)
        p.surface_rule = SURFACE_RULES.index(section.surface)
        return p
