"""The strategy asked directly (not through a run): what Eq. 3 does at a given depth, time and
phenotype, from the engine's own device function (``Simulation.sample_strategy``)."""

from __future__ import annotations

import numpy as np

from ..parameters import Replica
from ..resolve import resolve
from ..strategies.paper import paper_section
from . import measures as M

#: The sensitivity factors of Fig. S1's strategies (L / 2, L, 2 L), and the rheobase the paper
#: says silences the response.
L_FACTORS = (0.5, 1.0, 2.0)
RHEOBASE_SILENT = 20.0
#: The phenotype of the curves: the Deep DVM preset's mean (W = 0.8).
PROBE_W = 0.8


class StrategyProbe:
    """One tiny Simulation whose replicas hold the candidate's strategy and its variants."""

    def __init__(self, config):
        from ..simulation import Simulation

        self.config = config
        base = config.replace(**{"swarm.n": 1, "interaction.enabled": False, "output.tracks": 0,
                                 "swarm.phenotype": "none", "run.steps": 0})
        st = paper_section(config)
        self.variants = {"base": {}, "rheobase": {"strategy.params.r": RHEOBASE_SILENT},
                         **{f"l{f:g}": {"strategy.params.l": st.l * f} for f in L_FACTORS}}
        if config.strategy.kind != "paper":
            self.variants = {"base": {}}
        self.index = {name: k for k, name in enumerate(self.variants)}
        self.sim = Simulation(base, [Replica(1.0, PROBE_W, 0, o) for o in self.variants.values()])
        self.steps_per_day = int(round(config.light.tau_day / config.run.dt))
        self.w_down = PROBE_W * config.w_up  # the probe phenotype's w_down [sigma / tau_G]

    def sample(self, variant: str, steps, z, w_down) -> dict:
        return self.sim.sample_strategy(steps, z, w_down, replica=self.index[variant])

    def day(self, k: int = 1000) -> np.ndarray:
        return np.linspace(0, self.steps_per_day - 1, k).astype(np.int64)

    def day_at_target(self, variant: str = "base", below: float = 1.0) -> dict:
        """w over one day just below the target depth (z_* + ``below``) and deeper (z_* + Lz / 4),
        for the probe phenotype; the share of the daylight morning with w < 0 and of the afternoon
        with w > 0."""
        cfg = self.config
        steps = self.day()
        wd = np.full(len(steps), self.w_down)
        z_star = self.sample(variant, steps, np.zeros(len(steps)), wd)["z_star"]
        at = self.sample(variant, steps, z_star + below, wd)
        deep = self.sample(variant, steps, z_star + 0.25 * cfg.domain.lz, wd)
        t = steps * cfg.run.dt
        tau = M.day_cycle(t, cfg.light)
        tod = (t / cfg.light.tau_day) % 1.0
        noon = M.midday(cfg.light)
        daylight = tau >= 0.01
        after = ((tod - noon) % 1.0) < 0.5
        morning, afternoon = daylight & ~after, daylight & after
        return {"time_of_day": tod.tolist(), "z_star": z_star.tolist(), "w_at_target": at["w"].tolist(),
                "w_deep": deep["w"].tolist(),
                "morning_down": float(np.mean(at["w"][morning] < 0)) if morning.any() else float("nan"),
                "afternoon_up": float(np.mean(at["w"][afternoon] > 0)) if afternoon.any() else float("nan")}

    def profile(self, time_of_day: float, depths: np.ndarray, variant: str = "base") -> np.ndarray:
        """w against depth at one time of day (Fig. 1c's inset)."""
        step = int(round(time_of_day * self.steps_per_day))
        k = len(depths)
        return self.sample(variant, np.full(k, step), depths, np.full(k, self.w_down))["w"]

    def night_velocity_vs_w(self) -> tuple[np.ndarray, np.ndarray]:
        """The strategy's w / w_up just below H in the dark (Fig. 5d), against W in [0.1, 1.5]."""
        ws = np.linspace(0.1, 1.5, 15)
        cfg = self.config
        pl = resolve(cfg)
        return ws, np.array([pl.strategy.night_velocity(cfg, pl.strategy_params, w * cfg.w_up) for w in ws]) / cfg.w_up

    def largest_speed_at_rheobase(self, r: float) -> float:
        """max |w| / w_up at rheobase ``r`` (the probe phenotype) over a day and the column below the
        target depth z_*(t): where the photokinetic response acts, that R attenuates (above z_* the
        dive at -w_down is Eq. 3's other branch, which R does not enter)."""
        if "rheobase" not in self.index:
            return float("nan")
        cfg = self.config
        day = self.day(200)
        wd = np.full(len(day), self.w_down)
        z_star = self.sample("rheobase", day, np.zeros(len(day)), wd)["z_star"]
        steps = np.repeat(day, 50)
        frac = np.tile(np.linspace(0.0, 1.0, 50), len(day))
        below = np.repeat(np.minimum(z_star + 1.0, cfg.domain.lz), 50)
        z = below + frac * (cfg.domain.lz - below)
        out = self.sample("rheobase", steps, z, np.full(len(steps), self.w_down))
        return float(np.max(np.abs(out["w"])) / cfg.w_up)

    def transition_widths(self) -> list:
        """For L / 2, L, 2 L: the width in S = dI/dt + k_d over which w just below the niche goes
        from 10 % to 90 % of its range over a day (Fig. S1)."""
        cfg = self.config
        widths = []
        for f in L_FACTORS:
            name = f"l{f:g}"
            if name not in self.index:
                return []
            steps = self.day(4000)
            wd = np.full(len(steps), self.w_down)
            z_star = self.sample(name, steps, np.zeros(len(steps)), wd)["z_star"]
            out = self.sample(name, steps, z_star + 1.0, wd)
            s = out["rate"] + cfg.k_d
            order = np.argsort(s)
            w = out["w"][order]
            lo, hi = w.min(), w.max()
            frac = (w - lo) / (hi - lo) if hi > lo else np.zeros_like(w)
            s_sorted = s[order]
            # w falls as S grows (brightening: dive): where it crosses 90 % and 10 % of its range
            s90 = s_sorted[np.argmax(frac <= 0.9)]
            s10 = s_sorted[np.argmax(frac <= 0.1)]
            widths.append(float(abs(s10 - s90)))
        return widths
