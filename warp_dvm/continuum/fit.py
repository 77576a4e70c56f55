"""``python -m warp_dvm.continuum.fit [--fit KEYS] [key=value ...]``: fit continuous parameters of
the shared set by gradient, so that the twin puts each of the paper's four presets in its regime
and the Deep DVM preset's diel excursion reaches H.

The four presets are the swarm's experiments (``+experiment=surface_accumulation``, ...) composed
with the command line's overrides, which are the set to start from. Each is solved by the twin
in one batch, differentiably (torch autograd through the characteristics scheme, checkpointed
every few frames so that four days fit in memory), and scored by smooth penalties:

- each preset's mu / Lz and alpha inside its regime's bands (:func:`warp_dvm.analysis.classify`
  with the config's ``analysis.*`` thresholds), by a margin;
- the range of the Deep DVM preset's mean daily profile of its mean depth (from day 1 on, 24
  bins a day, as the scorecard's ``deep_periodic`` claim measures it) at least H.

Each penalty is the square of the shortfall beyond the margin, in units of the band's scale, so
that a met target weighs nothing. Adam moves the chosen parameters (``--fit``, by default
strategy.params.l, strategy.params.r and light.i_star), in log space for those that are positive by nature.
During the fit Eq. 3's switch at z_*(t) is a logistic ramp a few sigma wide
(``--branch-width``), so that the target depth's parameters get a gradient; every verdict
printed is the twin's with the sharp switch, Eq. 3 as the swarm runs it. A fitted tau_day keeps
the run's days (``run.days``): a longer day is a longer run. The solve is
in float64: in float32 the cumulative number's differences lose the tails' digits, and the
gradient with them (it is off by orders of magnitude, where float64's equals a finite difference
to 1e-6).

It prints the fitted set as ``key=value`` overrides and writes it, with its history and the
twin's verdicts, as JSON (``--out``). The swarm then verifies it: ``python -m warp_dvm.scorecard
key=value ...``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import torch

from ..command_line import renamed_overrides
from ..config import Config, ConfigError, renamed_key
from ..strategies.paper import paper_section

log = logging.getLogger("warp_dvm")

#: The paper's four presets (their experiments) and the regime each must show.
PRESETS = ("surface_accumulation", "shallow_dvm", "deep_dvm", "sinking")


@dataclass(frozen=True)
class Fittable:
    """A config key the fit may move: its field of :class:`~.model.Coefficients` and whether it is
    fitted in log space (positive by nature)."""

    field: str
    log: bool
    lower: float = -math.inf  # in the key's own units (after the log space is undone)
    upper: float = math.inf


FITTABLE = {
    "strategy.params.l": Fittable("l", True),
    "strategy.params.r": Fittable("r", False, lower=0.0),
    "light.i_star": Fittable("i_star", True, upper=1.0),
    "strategy.h": Fittable("h", True),
    "light.tau_day": Fittable("tau_day", True),
    "light.k_d": Fittable("k_d", True),
    "motility.u0": Fittable("u0", True),
    "motility.tau_g": Fittable("tau_g", True),
}
DEFAULT_FIT = ("strategy.params.l", "strategy.params.r", "light.i_star")
#: Scales of the penalties: mu / Lz, alpha, and the diel range in units of H; and the margins
#: by which a target is to be met, in the same units.
MU_SCALE, ALPHA_SCALE, RANGE_SCALE = 0.05, 3.0, 1.0
MU_MARGIN, ALPHA_MARGIN, RANGE_MARGIN = 0.005, 0.2, 0.05


def start_value(config: Config, key: str) -> float:
    if key == "light.k_d":
        return config.k_d
    section, name = key.split(".", 1)
    if section == "strategy" and name.startswith("params."):
        value = getattr(paper_section(config), name.removeprefix("params."))  # Eq. 3's L and R
    else:
        value = getattr(getattr(config, section), name)
    if value is None:
        raise ConfigError(key, "is null (no gyrotactic torque): there is nothing to fit")
    return float(value)


def preset_configs(overrides: list[str]) -> list[Config]:
    """The four presets under ``overrides``, composed and validated as the swarm's app does."""
    from hydra import compose, initialize_config_dir

    from ..app import CONFIG_DIR, config_from_hydra

    configs = []
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3", job_name="continuum_fit"):
        for name in PRESETS:
            asked = [f"+experiment={name}", *overrides]
            configs.append(config_from_hydra(compose(config_name="config", overrides=asked), asked))
    return configs


def with_values(base, configs: list[Config], values: dict[str, torch.Tensor]):
    """The coefficients ``base`` with the fitted ``values`` (each a 0-d tensor) put in: the light's
    and the strategy's fields directly; u0 and tau_G through the dispersion (u0 also scales w_up
    and every class's w_down, whose Poisson shares do not depend on it)."""
    from .dispersion import dispersion_torch

    co = dataclasses.replace(base)
    batch = base.batch
    for key, value in values.items():
        if key in ("motility.u0", "motility.tau_g"):
            continue
        setattr(co, FITTABLE[key].field, value.to(base.k_d.dtype).expand(batch))
    if "motility.u0" in values or "motility.tau_g" in values:
        u0 = values["motility.u0"].expand(batch) if "motility.u0" in values else base.u0
        tau_g = values["motility.tau_g"].expand(batch) if "motility.tau_g" in values else torch.tensor(
            [c.motility.tau_g for c in configs], dtype=torch.float64)
        scale = (u0 / base.u0).to(base.k_d.dtype)
        co.u0 = u0.to(base.k_d.dtype)
        co.w_up = base.w_up * scale
        co.w_down = base.w_down * scale[:, None]
        pe = torch.tensor([c.motility.pe for c in configs], dtype=torch.float64)
        mean, d_zz = dispersion_torch(pe, tau_g.to(torch.float64), u0.to(torch.float64))
        co.mean_up = mean.to(base.k_d.dtype)
        co.d_zz = (d_zz + torch.tensor([c.motility.d_t for c in configs], dtype=torch.float64)).to(base.k_d.dtype)
    return co


def _short(x: torch.Tensor, bound: float, scale: float) -> torch.Tensor:
    """The squared shortfall of x below ``bound``, in units of ``scale`` (0 when x >= bound)."""
    return torch.relu((bound - x) / scale) ** 2


def regime_penalties(mu_over_lz, alpha, h_over_lz, a) -> dict[str, torch.Tensor]:
    """Each regime's penalty at (mu / Lz, alpha), niche H / Lz, thresholds ``a``: zero inside the
    regime's bands (by the margins), the rules of :func:`warp_dvm.analysis.classify` in order."""
    m, al = mu_over_lz, alpha
    off = (m - h_over_lz).abs()
    tol = a.niche_tolerance * h_over_lz
    thin = _short(-al, -(a.thin_layer_alpha - ALPHA_MARGIN), ALPHA_SCALE)  # alpha below the thin-layer bound
    not_at_niche = _short(off, tol + MU_MARGIN, MU_SCALE)
    not_shallow = torch.minimum(thin, not_at_niche)
    shallow = _short(al, a.thin_layer_alpha + ALPHA_MARGIN, ALPHA_SCALE) + _short(-off, -(tol - MU_MARGIN), MU_SCALE)
    surface = _short(-m, -(a.surface_mu - MU_MARGIN), MU_SCALE) + not_shallow
    below_surface = _short(m, a.surface_mu + MU_MARGIN, MU_SCALE)
    flat = _short(-al, -(a.flat_alpha - ALPHA_MARGIN), ALPHA_SCALE) + _short(m, h_over_lz + MU_MARGIN, MU_SCALE)
    sinking = torch.minimum(_short(m, a.sinking_mu + MU_MARGIN, MU_SCALE), flat) + not_shallow + below_surface
    deep = (below_surface + _short(-m, -(a.deep_mu - MU_MARGIN), MU_SCALE) + thin
            + _short(al, a.flat_alpha + ALPHA_MARGIN, ALPHA_SCALE))
    return {"surface_accumulation": surface, "shallow_dvm": shallow, "deep_dvm": deep, "sinking": sinking}


def diel_range(frames, r: int, tau_day: float, bins_per_day: int = 24, first_day: float = 1.0) -> torch.Tensor:
    """The range of batch member ``r``'s mean daily profile of its mean depth (as the scorecard's
    :func:`~warp_dvm.scorecard.measures.periodicity` takes it), differentiable in the depths."""
    density = frames.density[r].to(torch.float64)
    depth = (density * frames.z.to(torch.float64)).sum(-1) / density.sum(-1)
    t = frames.time.to(torch.float64)
    sel = t / tau_day >= first_day
    if not bool(sel.any()):  # a run shorter than its first day has no daily profile
        return depth.sum() * 0.0
    phase = (t[sel] / tau_day) % 1.0
    b = torch.clamp((phase * bins_per_day).long(), max=bins_per_day - 1)
    sums = torch.zeros(bins_per_day, dtype=torch.float64).index_add(0, b, depth[sel])
    counts = torch.zeros(bins_per_day, dtype=torch.float64).index_add(0, b, torch.ones_like(depth[sel]))
    profile = sums[counts > 0] / counts[counts > 0]
    return profile.max() - profile.min()


@dataclass
class Verdict:
    """The twin's reading of the four presets at one parameter set."""

    mu_over_lz: list
    alpha: list
    regimes: list
    diel_range_over_h: float
    loss: float

    @property
    def met(self) -> bool:
        """Every target: the four presets in their regimes and the diel range at least H."""
        return list(self.regimes) == list(PRESETS) and self.diel_range_over_h >= 1.0

    def to_dict(self) -> dict:
        return {"presets": {name: {"mu_over_lz": m, "alpha": a, "regime": r} for name, m, a, r in
                            zip(PRESETS, self.mu_over_lz, self.alpha, self.regimes)},
                "deep_dvm_diel_range_over_h": self.diel_range_over_h,
                "presets_in_their_regimes": list(self.regimes) == list(PRESETS), "every_target_met": self.met,
                "loss": self.loss}


class Objective:
    """The four presets' twin at given parameter values, and its loss."""

    def __init__(self, configs: list[Config], keys: list[str], dtype=torch.float64, branch_width: float = 5.0,
                 checkpoint: int = 20):
        from .model import coefficients

        self.configs, self.keys = configs, keys
        self.base = coefficients(configs, dtype=dtype)
        self.branch_width, self.checkpoint = branch_width, checkpoint
        self.cfg = configs[0]

    def __call__(self, values: dict[str, torch.Tensor], sharp: bool = False) -> tuple[torch.Tensor, Verdict]:
        from ..analysis import REGIMES, classify
        from .runner import mean_and_kurtosis
        from .solver import solve

        cfg = self.cfg
        co = with_values(self.base, self.configs, values)
        frame_tau = cfg.output.every * cfg.run.dt
        layer = torch.tensor([c.swarm.layer_width for c in self.configs], dtype=self.base.k_d.dtype)
        tau_day = values["light.tau_day"].item() if "light.tau_day" in values else cfg.light.tau_day
        # the run's days are kept (a longer day is a longer run), unless it is given in steps
        duration = cfg.n_steps * cfg.run.dt if cfg.run.steps is not None else cfg.run.days * tau_day
        frames = solve(co, cfg.domain.lz, cfg.output.bins, duration, frame_tau, layer_width=layer,
                       checkpoint=0 if sharp else self.checkpoint, branch_width=0.0 if sharp else self.branch_width)
        configs = self.configs if "light.tau_day" not in values else [
            c.replace(**{"light.tau_day": tau_day}) for c in self.configs]  # each analysis window in its days
        mu, alpha = mean_and_kurtosis(frames, configs)
        lz = cfg.domain.lz
        h = values["strategy.h"].to(torch.float64) if "strategy.h" in values else torch.tensor(cfg.strategy.h,
                                                                                             dtype=torch.float64)
        loss = torch.zeros((), dtype=torch.float64)
        for r, name in enumerate(PRESETS):
            loss = loss + regime_penalties(mu[r] / lz, alpha[r], h / lz, self.configs[r].analysis)[name]
        reach = diel_range(frames, PRESETS.index("deep_dvm"), tau_day) / h
        loss = loss + _short(reach, 1.0 + RANGE_MARGIN, RANGE_SCALE)
        codes = [int(classify(mu[r:r + 1].detach(), alpha[r:r + 1].detach(), lz, float(h),
                              self.configs[r].analysis)[0]) for r in range(len(PRESETS))]
        verdict = Verdict(mu_over_lz=(mu.detach() / lz).tolist(), alpha=alpha.detach().tolist(),
                          regimes=[REGIMES[c] for c in codes], diel_range_over_h=float(reach.detach()),
                          loss=float(loss.detach()))
        return loss, verdict


def fit(overrides: list[str], keys: list[str], iterations: int = 40, lr: float = 0.15, dtype=torch.float64,
        branch_width: float = 5.0, checkpoint: int = 20, budget_seconds: float = 900.0) -> dict:
    """Fit ``keys`` from the set ``overrides`` (see the module's docstring); returns the record
    that :func:`main` writes. Renamed keys (``strategy.l``) are read at their new names."""
    overrides, keys = renamed_overrides(overrides), [renamed_key(k) for k in keys]
    unknown = [k for k in keys if k not in FITTABLE]
    if unknown:
        raise ConfigError(unknown[0], f"cannot be fitted (the fittable keys: {', '.join(FITTABLE)})")
    configs = preset_configs(overrides)
    cfg = configs[0]
    if "motility.u0" in keys and cfg.motility.w_up is not None:
        raise ConfigError("motility.u0", "with motility.w_up set, u0 moves the phenotype classes' shares: fit it "
                                         "with motility.w_up=null")
    objective = Objective(configs, keys, dtype=dtype, branch_width=branch_width, checkpoint=checkpoint)
    start = {k: start_value(cfg, k) for k in keys}
    raw = {k: torch.tensor(math.log(v) if FITTABLE[k].log else v, dtype=torch.float64, requires_grad=True)
           for k, v in start.items()}
    # a linear parameter moves in units of its start (or of k_d for R, which starts at 0)
    units = {k: 1.0 if FITTABLE[k].log else (abs(start[k]) or cfg.k_d) for k in keys}
    optimizer = torch.optim.Adam(list(raw.values()), lr=lr)

    def values_of(raw):
        out = {}
        for k, v in raw.items():
            spec = FITTABLE[k]
            out[k] = (torch.exp(v) if spec.log else v * units[k]).clamp(spec.lower, spec.upper)
        return out

    for k, v in raw.items():  # linear parameters are fitted in their units
        if not FITTABLE[k].log:
            v.data /= units[k]
    history = []
    began = time.perf_counter()
    best, regimes_met, sharp = None, None, None
    for it in range(iterations + 1):
        values = values_of(raw)
        loss, verdict = objective(values)
        plain = {k: v.item() for k, v in values.items()}
        entry = {"iteration": it, "loss": verdict.loss, "values": plain, "regimes": verdict.regimes,
                 "mu_over_lz": verdict.mu_over_lz, "alpha": verdict.alpha,
                 "diel_range_over_h": verdict.diel_range_over_h}
        log.info("fit %d: loss %.4g; %s; %s; diel range %.2f H", it, verdict.loss,
                 ", ".join(f"{k}={v:.4g}" for k, v in plain.items()),
                 " ".join(f"{r}({m:.3f}, {a:.2f})" for r, m, a in zip(verdict.regimes, verdict.mu_over_lz,
                                                                     verdict.alpha)), verdict.diel_range_over_h)
        if best is None or verdict.loss < best[0]:
            best = (verdict.loss, plain)
        if list(verdict.regimes) == list(PRESETS):  # the smooth twin says so: ask Eq. 3's sharp switch
            with torch.no_grad():
                _, check = objective({k: torch.tensor(v, dtype=torch.float64) for k, v in plain.items()}, sharp=True)
            entry["sharp"] = check.to_dict()
            log.info("fit %d, sharp switch: %s; diel range %.2f H", it, " ".join(check.regimes),
                     check.diel_range_over_h)
            if list(check.regimes) == list(PRESETS) and regimes_met is None:
                regimes_met = {"iteration": it, "values": plain, "twin": check.to_dict()}
            if check.met:
                best, sharp = (verdict.loss, plain), check
        entry["seconds"] = time.perf_counter() - began
        history.append(entry)
        if sharp is not None or it == iterations or time.perf_counter() - began > budget_seconds:
            break
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    fitted = best[1]
    if sharp is None:
        with torch.no_grad():
            _, sharp = objective({k: torch.tensor(v, dtype=torch.float64) for k, v in fitted.items()}, sharp=True)
    return {"start": start, "fitted": fitted, "overrides": list(overrides), "fit": list(keys),
            "twin": sharp.to_dict(), "regimes_first_met": regimes_met, "iterations": len(history) - 1,
            "seconds": time.perf_counter() - began, "branch_width": branch_width, "history": history}


def override_line(record: dict) -> str:
    """The fitted set as the command line's ``key=value`` overrides (the start's others kept)."""
    fitted = record["fitted"]
    kept = [o for o in record["overrides"] if o.split("=", 1)[0].lstrip("+") not in fitted]
    return " ".join(kept + [f"{k}={v:.6g}" for k, v in fitted.items()])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m warp_dvm.continuum.fit", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("overrides", nargs="*", help="the set to start from, as the swarm's command line takes it")
    parser.add_argument("--fit", default=",".join(DEFAULT_FIT),
                        help=f"comma-separated keys to fit (default {','.join(DEFAULT_FIT)}; any of "
                             f"{', '.join(FITTABLE)})")
    parser.add_argument("--iterations", type=int, default=40, help="the most gradient steps (default 40)")
    parser.add_argument("--lr", type=float, default=0.15, help="Adam's step, in log units (default 0.15)")
    parser.add_argument("--branch-width", type=float, default=5.0,
                        help="the ramp of Eq. 3's switch during the fit [sigma] (default 5)")
    parser.add_argument("--minutes", type=float, default=15.0, help="stop after this long (default 15)")
    parser.add_argument("--out", type=Path, default=Path("fit.json"), help="the JSON record (default fit.json)")
    args = parser.parse_args(argv)
    from ..warp_settings import configure_warp

    configure_warp()
    from ..exits import end_command

    logging.basicConfig(level=logging.INFO, format="[%(asctime)s][%(name)s][%(levelname)s] - %(message)s")
    torch.set_num_threads(1)  # four presets' columns: too small a tensor to share out
    try:
        record = fit(args.overrides, [k.strip() for k in args.fit.split(",") if k.strip()],
                     iterations=args.iterations, lr=args.lr, branch_width=args.branch_width,
                     budget_seconds=60 * args.minutes)
    except Exception as err:
        code = end_command(err)
        if code is None:
            raise
        return code
    args.out.write_text(json.dumps(record, indent=1) + "\n")
    twin = record["twin"]
    for name, p in twin["presets"].items():
        print(f"{name}: mu/Lz = {p['mu_over_lz']:.4f}, alpha = {p['alpha']:.3f}: {p['regime']}", file=sys.stderr)
    print(f"deep_dvm diel range {twin['deep_dvm_diel_range_over_h']:.2f} H; every target met: "
          f"{twin['every_target_met']}; {record['iterations']} steps in {record['seconds']:.0f} s; "
          f"record {args.out}", file=sys.stderr)
    first = record["regimes_first_met"]
    if first is not None and not twin["every_target_met"]:
        print(f"the four presets were first all in their regimes at step {first['iteration']}: "
              + override_line({**record, "fitted": first["values"]}), file=sys.stderr)
    print(override_line(record))
    return 0 if twin["every_target_met"] else 1


if __name__ == "__main__":
    sys.exit(main())
