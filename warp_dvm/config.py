"""The one config schema of warp_dvm.

Every number of the model is a field here. The sections follow the paper:

- ``swarm``: how many swimmers and how their downward speeds are drawn;
- ``domain``: the water column ``[0, lx) x [0, ly) x [0, lz]``, z positive downward;
- ``motility``: self-propulsion ``u0``, Peclet number ``Pe = u0 / (D_R sigma)``,
  asymmetry ``W = w_down / w_up``, gyrotactic time ``tau_G``;
- ``light``: the day-night light field ``I(z, t) = I0 exp(-k_d z) tau(t)`` (paper Eq. 1);
- ``strategy``: the photokinetic swimming strategy (paper Eqs. 2-3);
- ``interaction``: WCA excluded volume;
- ``flow``: the background flow that carries and turns the swimmers (none by default);
- ``run``: time step, duration, seed, device;
- ``output``: what is recorded and how often;
- ``analysis``: the averaging window of n(z) and the paper's regime thresholds;
- ``performance``: engine knobs that never change results (only speed).

Units: length sigma (swimmer diameter) = 1, time tau_G = 1.

The dataclasses are plain Python so that :class:`warp_dvm.Simulation` runs without Hydra;
the Hydra app registers the same classes as its structured schema.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

#: Bound on the rotational-noise increment per step, ``2 D_R dt``. Above it the
#: Euler-Maruyama orientation update is no longer a small rotation (docs/model.md).
MAX_ROTATIONAL_STEP = 0.1
#: Bound on the deterministic displacement per step, in sigma: the WCA force is stiff and an
#: explicit step that moves a swimmer a good part of its cutoff is not resolved.
MAX_DISPLACEMENT_STEP = 0.05
#: Diameter of the swimmers: the unit of length.
SIGMA = 1.0


#: The readings of the paper's ambiguous formulas (docs/model.md), in the order of their codes
#: on the device.
TARGET_RULES = ("niche_floor", "isolume", "printed")
BRANCH_RULES = ("target", "light")
SURFACE_RULES = ("clamp", "dirichlet")
I_STAR_REFERENCES = ("i0", "surface_now")


class ConfigError(ValueError):
    """A config value that cannot run. ``str()`` is one line that starts with the key."""

    def __init__(self, key: str, message: str):
        self.key = key
        self.message = message
        super().__init__(f"{key}: {message}")


@dataclass
class SpeciesConfig:
    """One species of a mixed swarm (``swarm.species``, docs/species_and_flow.md). A species
    takes every value of the config except those it sets here: its own motility, strategy,
    phenotypes, initial layer and diameter. The box, the light, the time step, the pair force
    and the flow are shared."""

    #: Its name, unique (the store's ``species`` coordinate, the figures' legends).
    name: str = "swimmers"
    #: Its swimmers per replica; the species' counts sum to ``swarm.n``.
    n: int = 1
    #: Its diameter sigma_s [sigma]: a pair of species i and j interacts at the mixed diameter
    #: sigma_ij = (sigma_i + sigma_j) / 2, the pair force's length scaled by it.
    diameter: float = 1.0
    #: Its own motility keys (u0, pe, w, w_up, tau_g, shape_factor).
    motility: Dict[str, Any] = field(default_factory=dict)
    #: Its own strategy keys (enabled, kind, params, h, l, r, target, branch, surface).
    strategy: Dict[str, Any] = field(default_factory=dict)
    #: Its phenotype distribution (as ``swarm.phenotype``, ``swarm.phenotype_quantum``) and its
    #: initial layer's width (as ``swarm.layer_width``); null = the config's.
    phenotype: Optional[str] = None
    phenotype_quantum: Optional[float] = None
    layer_width: Optional[float] = None


@dataclass
class SwarmConfig:
    #: Number of swimmers N (per replica in a batched run); with species, their total.
    n: int = 10_000
    #: ``poisson``: w_down,i = u0 k_i with k_i ~ Poisson(w_down / u0), drawn once per swimmer
    #: (paper, Methods); ``none``: every swimmer swims down at the mean w_down.
    phenotype: str = "poisson"
    #: The quantum q of the Poisson phenotypes, in units of u0: w_down,i = q u0 k_i with
    #: k_i ~ Poisson(w_down / (q u0)). The paper's Methods give Lambda = w_down, read as q = 1
    #: (k_i counts whole u0); a finer q keeps the mean and narrows the spread (sd sqrt(q u0 w_down)),
    #: so that fewer swimmers of a small W draw k = 0 and never dive.
    phenotype_quantum: float = 1.0
    #: Initial depths: ``layer`` = Normal(H, layer_width * H) clipped to [0, lz] (docs/model.md);
    #: ``uniform`` = uniform over the column (used by the scaling benchmark).
    initial: str = "layer"
    #: Standard deviation of the initial layer, as a fraction of H.
    layer_width: float = 0.1
    #: Several species sharing the column (:class:`SpeciesConfig`); empty = one species, the
    #: config itself.
    species: List[SpeciesConfig] = field(default_factory=list)


@dataclass
class DomainConfig:
    #: Periodic horizontal sizes [sigma].
    lx: float = 40.0
    ly: float = 40.0
    #: Column depth [sigma]: surface at z = 0, open bottom at z = lz.
    lz: float = 4000.0


@dataclass
class MotilityConfig:
    #: Self-propulsion speed u0 [sigma / tau_G].
    u0: float = 1.0
    #: Peclet number Pe = u0 / (D_R sigma); sets the rotational diffusion D_R.
    pe: float = 10.0
    #: Vertical swimming asymmetry W = w_down / w_up (mean over phenotypes).
    w: float = 0.8
    #: Upward strategy speed w_up [sigma / tau_G]; ``null`` = 2 u0 (paper).
    w_up: Optional[float] = None
    #: Gyrotactic reorientation time tau_G, in units of itself (1 = the paper's tau_G, the unit
    #: of time; 0.1 = a ten times faster torque); ``null`` = no gyrotactic torque.
    tau_g: Optional[float] = 1.0
    #: Translational diffusion D_T [sigma^2 / tau_G]; the paper has none.
    d_t: float = 0.0
    #: Shape factor G of Jeffery's equation, (a^2 - 1) / (a^2 + 1) for a spheroid of aspect
    #: ratio a: how the strain rate of a background flow turns a swimmer (0 = spheres, the paper's).
    shape_factor: float = 0.0


@dataclass
class LightConfig:
    #: ``false`` = permanent night: z_* = H and dI/dt = 0.
    enabled: bool = True
    #: Length of one day-night cycle [tau_G] (calibrated, docs/calibration.md).
    tau_day: float = 1500.0
    #: Isolume intensity I_* that the swimmers seek, as a fraction of ``i_star_relative_to``.
    i_star: float = 0.85
    #: ``i0``: I_* = i_star I0, a fixed intensity (the paper's "I_* = 0.85 I0"); ``surface_now``:
    #: I_* = i_star I0 tau(t), a fraction of the light at the surface at that moment (the isolume
    #: then lies at the fixed depth ln(1 / i_star) / k_d whenever the sun is up).
    i_star_relative_to: str = "i0"
    #: Attenuation coefficient k_d [1 / sigma]; ``null`` = ln(20) / lz (5% reaches the bottom).
    k_d: Optional[float] = None
    #: Phase phi of tau(t) = tau0 [1 - sin(2 pi t / tau_day - phi)]^b; pi = midday at tau_day / 4.
    phase: float = math.pi
    #: Surface intensity I0.
    i0: float = 1.0
    #: tau0 and exponent b of the day cycle (paper: 1/16 and 4, so that max tau = 1).
    tau0: float = 1.0 / 16.0
    b: float = 4.0


@dataclass
class StrategyConfig:
    #: ``false`` = no photokinetic velocity (w = 0).
    enabled: bool = True
    #: The swimming strategy: ``paper`` (Eq. 3, with the keys below), ``target_depth`` (swim toward
    #: z_*(t) at a fixed speed, with a dead band), or ``package.module:Name``, a
    #: :class:`warp_dvm.strategies.Strategy` of the user's own.
    kind: str = "paper"
    #: The parameters of a strategy other than ``paper`` (its own typed section).
    params: Dict[str, Any] = field(default_factory=dict)
    #: Nocturnal niche depth H [sigma].
    h: float = 400.0
    #: Light sensitivity L of the tanh response (paper Eq. 3) [1 / tau_G] (calibrated).
    l: float = 0.00125  # noqa: E741  (the paper's name)
    #: Rheobase R [1 / tau_G].
    r: float = 0.0
    #: The target depth z_*(t) (paper Eq. 2), where z_iso(t) = ln(I0 tau(t) / I_*) / k_d:
    #: ``niche_floor``: max(H, z_iso) while the surface is brighter than I_*, else H (the niche is
    #: the shallowest target); ``isolume``: z_iso while the surface is brighter than I_*, else H
    #: (Eq. 2 with "daytime" read as "the isolume lies in the water"); ``printed``: z_iso whenever
    #: tau(t) > 0, H when tau(t) = 0 (Eq. 2 as printed: z_* lies above the surface while the
    #: surface is dimmer than I_*).
    target: str = "niche_floor"
    #: The branch of Eq. 3: ``target``: dive (w = -w_down,i) above z_*(t), Eq. 3's tanh response
    #: below; ``light``: dive where I(z, t) >= I_*, as Eq. 3 is printed (H then never acts).
    branch: str = "target"
    #: The surface: ``clamp``: no penetration, z <- max(z, 0), the strategy velocity unchanged;
    #: ``dirichlet``: also w = 0 at the surface (the paper's Dirichlet condition w(z = 0) = 0), so
    #: that a swimmer at z = 0 leaves it only by swimming (u0 p).
    surface: str = "clamp"


@dataclass
class InteractionConfig:
    #: ``false`` = ideal swimmers (no pair force).
    enabled: bool = True
    #: The pair force: ``wca`` (the paper's, of strength ``epsilon``), ``harmonic`` (a soft
    #: repulsion), or ``package.module:Name``, a :class:`warp_dvm.forces.PairForce` of the user's own.
    kind: str = "wca"
    #: The parameters of a force other than ``wca`` (its own typed section).
    params: Dict[str, Any] = field(default_factory=dict)
    #: WCA strength epsilon [energy].
    epsilon: float = 1.0
    #: Translational friction gamma_T.
    gamma_t: float = 1.0


@dataclass
class FlowConfig:
    """The background flow u(r, t) (docs/species_and_flow.md): it carries the swimmers, and its
    vorticity and strain rate turn them (the Pedley-Kessler form of Jeffery's equation)."""

    #: ``none`` (still water, the paper's), ``uniform``, ``linear_shear``, ``shear_layer``,
    #: ``taylor_green``, ``gridded`` (a field read from a Zarr or NetCDF file), or
    #: ``package.module:Name``, a :class:`warp_dvm.flows.Flow` of the user's own. The Hydra group
    #: ``flow=KIND`` sets this key and the defaults of the flow's parameters.
    kind: str = "none"
    #: The flow's own typed parameters (conf/flow/KIND.yaml lists them with their defaults).
    params: Dict[str, Any] = field(default_factory=dict)


@dataclass
class RunConfig:
    #: Time step [tau_G]: stable for the WCA stack pressed against the surface in Surface
    #: Accumulation (dt = 0.005 is not), and 2 D_R dt = 0.04 at Pe = 0.1.
    dt: float = 0.002
    #: Number of steps; overrides ``days`` when set.
    steps: Optional[int] = None
    #: Duration in day-night cycles (used when ``steps`` is null).
    days: float = 4.0
    #: Seed of the counter-based random streams (seed, step, swimmer).
    seed: int = 0
    #: ``auto`` (CUDA when there is one), ``cpu``, ``cuda`` or ``cuda:K``.
    device: str = "auto"
    #: Size preset chosen by the app: ``auto``, ``paper`` or ``small`` (see conf/scale).
    scale: str = "auto"
    #: Continue from the last checkpoint of the store in the run folder.
    resume: bool = False
    #: Replace an existing store (complete or not).
    overwrite: bool = False
    #: Minutes without a heartbeat after which the lock of a run on another host is stale (on
    #: this host a lock is stale as soon as its process is gone); see warp_dvm/lock.py.
    lock_stale_minutes: float = 5.0
    #: Resume a store last written by another warp_dvm or Warp version (then not bit for bit).
    allow_version_change: bool = False


@dataclass
class OutputConfig:
    #: Steps between outputs (C_h, z_*, n_active, p_up_mean, tracks).
    every: int = 1000
    #: Number of depth bins of C_h over [0, lz].
    bins: int = 400
    #: Number of tracked swimmers (per replica).
    tracks: int = 16
    #: Steps between checkpoints of the full state; 0 = none on a step schedule.
    checkpoint_every: int = 0
    #: Also checkpoint at the first output after this many minutes of wall time since the last
    #: checkpoint (0 = never): a killed run loses about this much work (plus one output interval).
    checkpoint_minutes: float = 10.0
    #: Make the figures at the end of the run.
    figures: bool = True
    #: Also make a side-view video of the swarm (tracked swimmers and C_h).
    video: bool = False


@dataclass
class AnalysisConfig:
    """n(z) = <C_h> over a window, its moments and the paper's regime thresholds."""

    #: Analysis window [start, end) in days; null = from the start / to the end of the run.
    window_start: Optional[float] = None
    window_end: Optional[float] = None
    #: mu / Lz below this: Surface Accumulation.
    surface_mu: float = 0.1
    #: Deep DVM: surface_mu <= mu / Lz < deep_mu with alpha < thin_layer_alpha.
    deep_mu: float = 0.35
    #: mu / Lz above this: Sinking.
    sinking_mu: float = 0.5
    #: Excess kurtosis alpha at or above this with mu near H: a trapped thin layer (Shallow DVM).
    thin_layer_alpha: float = 3.0
    #: alpha at or below this with mu below H (deeper): Sinking (a broad, flat n(z)).
    flat_alpha: float = 0.0
    #: "mu near H" means |mu - H| <= niche_tolerance * H.
    niche_tolerance: float = 0.5


@dataclass
class PerformanceConfig:
    """Engine settings. None of them changes a single bit of the results."""

    #: Verlet skin [sigma] of a swimmer with top speed u0 + w_up: the lists hold pairs within
    #: cutoff + b_i + b_j, with budgets b_i = skin / 2 scaled by each swimmer's top speed, and are
    #: rebuilt when a swimmer has moved more than its budget since the last build.
    skin: float = 0.4
    #: Largest displacement budget, in units of the reference swimmer's (skin / 2).
    budget_cap: float = 2.5
    #: Budgets above this one (in the same units) are those of fast swimmers: each of them finds
    #: its partners and lists itself in their lists, and every other swimmer looks for partners
    #: only as far as cutoff + its budget + this one. It sets the hash grid's cell width. At
    #: budget_cap or above (as by default) no swimmer is fast.
    budget_split: float = 2.5
    #: Initial neighbour-list capacity per swimmer (grows when a build overflows it).
    neighbours: int = 32
    #: Steps between re-sorts of the swimmer data into cell order (memory locality); 0 = never.
    sort_every: int = 1000
    #: Most steps per captured graph (CUDA graph on GPU, Warp's CPU graph on CPU); 0 = no capture.
    #: A graph's steps stop at the one that calls for a list rebuild, which runs between graphs.
    graph_steps: int = 50
    #: Output frames kept on the device before they are copied to the host.
    frames_on_device: int = 64


@dataclass
class Config:
    swarm: SwarmConfig = field(default_factory=SwarmConfig)
    domain: DomainConfig = field(default_factory=DomainConfig)
    motility: MotilityConfig = field(default_factory=MotilityConfig)
    light: LightConfig = field(default_factory=LightConfig)
    strategy: StrategyConfig = field(default_factory=StrategyConfig)
    interaction: InteractionConfig = field(default_factory=InteractionConfig)
    flow: FlowConfig = field(default_factory=FlowConfig)
    run: RunConfig = field(default_factory=RunConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    analysis: AnalysisConfig = field(default_factory=AnalysisConfig)
    performance: PerformanceConfig = field(default_factory=PerformanceConfig)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_dict(cls, data: dict | None = None) -> "Config":
        """Build a config from nested mappings, checking every key and type.

        Unknown keys and wrong types raise :class:`ConfigError` naming the key.
        """
        return _from_mapping(cls, data or {}, "")

    @classmethod
    def from_stored(cls, data: dict) -> "Config":
        """A config saved by this or an older version: keys of the result-free sections that
        this version no longer has (retired engine settings) are dropped, the rest checked."""
        data = dict(data)
        for f in dataclasses.fields(cls):
            if f.name in RESULT_FREE_SECTIONS and isinstance(data.get(f.name), dict):
                known = {g.name for g in dataclasses.fields(f.default_factory)}
                data[f.name] = {k: v for k, v in data[f.name].items() if k in known}
        return cls.from_dict(data)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def replace(self, **dotted: Any) -> "Config":
        """A copy with dotted keys replaced: ``cfg.replace(**{"swarm.n": 10})``."""
        data = self.to_dict()
        for key, value in dotted.items():
            node = data
            *parents, leaf = key.split(".")
            for p in parents:
                if p not in node or not isinstance(node[p], dict):
                    raise ConfigError(key, "unknown key")
                node = node[p]
            if leaf not in node:
                raise ConfigError(key, "unknown key")
            node[leaf] = value
        return Config.from_dict(data)

    # ------------------------------------------------------------------ derived values
    @property
    def rotational_diffusion(self) -> float:
        """D_R = u0 / (Pe sigma) [1 / tau_G]."""
        return self.motility.u0 / (self.motility.pe * SIGMA)

    @property
    def w_up(self) -> float:
        """Upward strategy speed w_up (2 u0 unless set)."""
        m = self.motility
        return 2.0 * m.u0 if m.w_up is None else m.w_up

    @property
    def w_down(self) -> float:
        """Mean downward strategy speed w_down = W w_up."""
        return self.motility.w * self.w_up

    def top_speed(self, w_down: float) -> float:
        """Fastest a swimmer of phenotype w_down swims: u0 plus its strategy's top speed (for Eq. 3
        max(1.5 w_down, w_up + w_down / 2)), as the strategy defines it."""
        if not self.strategy.enabled:
            return self.motility.u0
        from .plugins import resolved_plugins

        plugins = resolved_plugins(self)
        return self.motility.u0 + plugins.strategy.host_top_speed(w_down, plugins.strategy_params)

    @property
    def cutoff(self) -> float:
        """The pair force's cutoff [sigma] (2^(1/6) for WCA)."""
        from .plugins import resolved_plugins

        return resolved_plugins(self).cutoff

    @property
    def k_d(self) -> float:
        """Light attenuation k_d: ln(20) / lz unless set."""
        return math.log(20.0) / self.domain.lz if self.light.k_d is None else self.light.k_d

    @property
    def n_steps(self) -> int:
        """Steps of the run: ``run.steps``, else ``run.days`` day-night cycles."""
        if self.run.steps is not None:
            return int(self.run.steps)
        return int(round(self.run.days * self.light.tau_day / self.run.dt))

    @property
    def n_frames(self) -> int:
        """Output frames, the initial state included (frame k is step k * output.every)."""
        return self.n_steps // self.output.every + 1

    # ------------------------------------------------------------------ validation
    def validate(self) -> "Config":
        """Check every value; raise :class:`ConfigError` naming the first bad key."""
        s, d, m, li, st, it, r, o, a, pf = (
            self.swarm, self.domain, self.motility, self.light, self.strategy,
            self.interaction, self.run, self.output, self.analysis, self.performance,
        )
        _positive("swarm.n", s.n)
        _choice("swarm.phenotype", s.phenotype, ("poisson", "none"))
        _positive("swarm.phenotype_quantum", s.phenotype_quantum)
        _choice("swarm.initial", s.initial, ("layer", "uniform"))
        _positive("swarm.layer_width", s.layer_width)
        from .plugins import resolved_plugins

        plugins = resolved_plugins(self)  # the strategy and force named, their parameter sections checked
        cutoff = plugins.cutoff * max((sp.diameter for sp in s.species), default=1.0)  # the largest pair's
        for key, value in (("domain.lx", d.lx), ("domain.ly", d.ly)):
            _finite(key, value)
            if value < 2.0 * (cutoff + pf.skin):
                raise ConfigError(key, f"must be at least 2 (cutoff + skin) = "
                                       f"{2 * (cutoff + pf.skin):.3g} sigma, got {value}")
        _positive("domain.lz", d.lz)
        _positive("motility.u0", m.u0)
        _positive("motility.pe", m.pe)
        _non_negative("motility.w", m.w)
        if m.w_up is not None:
            _positive("motility.w_up", m.w_up)
        if m.tau_g is not None:
            _positive("motility.tau_g", m.tau_g)
        _non_negative("motility.d_t", m.d_t)
        _finite("motility.shape_factor", m.shape_factor)
        if not -1.0 <= m.shape_factor <= 1.0:
            raise ConfigError("motility.shape_factor", f"must lie in [-1, 1] (a spheroid's (a^2 - 1) / (a^2 + 1)), "
                                                       f"got {m.shape_factor}")
        _positive("light.tau_day", li.tau_day)
        _positive("light.i_star", li.i_star)
        _choice("light.i_star_relative_to", li.i_star_relative_to, I_STAR_REFERENCES)
        if li.k_d is not None:
            _positive("light.k_d", li.k_d)
        _finite("light.phase", li.phase)
        _positive("light.i0", li.i0)
        _positive("light.tau0", li.tau0)
        _positive("light.b", li.b)
        _non_negative("strategy.h", st.h)
        if st.h > d.lz:
            raise ConfigError("strategy.h", f"the niche H = {st.h} lies below the bottom lz = {d.lz}")
        _positive("strategy.l", st.l)
        _finite("strategy.r", st.r)
        _choice("strategy.target", st.target, TARGET_RULES)
        _choice("strategy.branch", st.branch, BRANCH_RULES)
        _choice("strategy.surface", st.surface, SURFACE_RULES)
        _non_negative("interaction.epsilon", it.epsilon)
        _positive("interaction.gamma_t", it.gamma_t)
        _positive("run.dt", r.dt)
        rot = 2.0 * self.rotational_diffusion * r.dt
        if rot > MAX_ROTATIONAL_STEP:
            raise ConfigError("run.dt", f"too large for stability: 2 D_R dt = {rot:.3g} > "
                                        f"{MAX_ROTATIONAL_STEP} (D_R = {self.rotational_diffusion:.3g}); "
                                        f"use run.dt <= {MAX_ROTATIONAL_STEP / (2 * self.rotational_diffusion):.3g}")
        speed = self.top_speed(self.w_down)
        if speed * r.dt > MAX_DISPLACEMENT_STEP:
            raise ConfigError("run.dt", f"too large for stability: a swimmer moves up to "
                                        f"{speed * r.dt:.3g} sigma per step (> {MAX_DISPLACEMENT_STEP})")
        self._validate_flow(speed, plugins.cutoff)
        if r.steps is not None:
            _non_negative("run.steps", r.steps)
        _positive("run.days", r.days)
        if not 0 <= r.seed < 2**32:
            raise ConfigError("run.seed", f"must lie in [0, 2^32), got {r.seed}")
        if not (r.device in ("auto", "cpu", "cuda") or _is_cuda_ordinal(r.device)):
            raise ConfigError("run.device", f"unknown device {r.device!r}: use auto, cpu, cuda or cuda:K")
        _choice("run.scale", r.scale, ("auto", "paper", "small"))
        _positive("run.lock_stale_minutes", r.lock_stale_minutes)
        _positive("output.every", o.every)
        _positive("output.bins", o.bins)
        _non_negative("output.tracks", o.tracks)
        if o.tracks > s.n:
            raise ConfigError("output.tracks", f"cannot track {o.tracks} of {s.n} swimmers")
        if s.species:
            from .species import validate_species

            validate_species(self)
        _non_negative("output.checkpoint_every", o.checkpoint_every)
        _non_negative("output.checkpoint_minutes", o.checkpoint_minutes)
        if o.checkpoint_every and o.checkpoint_every % o.every:
            raise ConfigError("output.checkpoint_every", f"must be a multiple of output.every = {o.every}")
        for key, value in (("analysis.window_start", a.window_start), ("analysis.window_end", a.window_end)):
            if value is not None:
                _non_negative(key, value)
        if a.window_start is not None and a.window_end is not None and a.window_end <= a.window_start:
            raise ConfigError("analysis.window_end", "must be later than analysis.window_start")
        run_days = self.n_steps * r.dt / li.tau_day
        if a.window_start is not None and a.window_start > run_days:
            raise ConfigError("analysis.window_start", f"starts after the end of the run ({run_days:.3g} days)")
        if it.enabled and it.epsilon > 0 and not s.species:  # (species: species.validate_species)
            layer = s.initial == "layer"
            spread = math.sqrt(2 * math.pi) * s.layer_width * st.h if layer else d.lz
            density = s.n / (d.lx * d.ly * max(spread, SIGMA))
            if density > 1.0:  # beyond random close packing of unit spheres (~1.2 per sigma^3)
                raise ConfigError("swarm.n", f"{s.n} swimmers are too dense to place: {density:.2f} "
                                             f"per sigma^3 at the start (enlarge domain.lx, domain.ly)")
        for key in ("surface_mu", "deep_mu", "sinking_mu", "niche_tolerance"):
            _positive(f"analysis.{key}", getattr(a, key))
        _finite("analysis.thin_layer_alpha", a.thin_layer_alpha)
        _finite("analysis.flat_alpha", a.flat_alpha)
        _non_negative("performance.skin", pf.skin)
        _positive("performance.neighbours", pf.neighbours)
        _non_negative("performance.sort_every", pf.sort_every)
        for key in ("budget_cap", "budget_split"):
            if not getattr(pf, key) >= 1.0 or not math.isfinite(getattr(pf, key)):
                raise ConfigError(f"performance.{key}", f"must be >= 1, got {getattr(pf, key)}")
        _non_negative("performance.graph_steps", pf.graph_steps)
        _positive("performance.frames_on_device", pf.frames_on_device)
        if self.n_steps >= 2**31 - 1:
            raise ConfigError("run.steps", f"{self.n_steps} steps exceed the 32-bit step counter")
        return self


    def _validate_flow(self, speed: float, cutoff: float) -> None:
        """The flow named and its parameters (one-line errors under ``flow.``), and the time step
        in it: neighbours drift apart by up to |grad u| cutoff dt a step, which adds to the swimming
        displacement that the stiff pair force must resolve; the whole drift u dt must stay well
        within the fault distance (sigma); and the flow turns a swimmer by up to |grad u| dt a step,
        which must stay a small rotation like the noise's."""
        from .flows import resolved_flow

        flow = resolved_flow(self)
        if flow is None:
            return
        b, dt = flow.bounds, self.run.dt
        relative = (speed + b.max_gradient * cutoff) * dt
        if relative > MAX_DISPLACEMENT_STEP:
            raise ConfigError("run.dt", f"too large for stability in flow.kind={self.flow.kind}: neighbours move up to "
                                        f"{relative:.3g} sigma apart per step (> {MAX_DISPLACEMENT_STEP})")
        if (speed + b.max_speed) * dt > 0.5 * SIGMA:
            raise ConfigError("run.dt", f"too large for flow.kind={self.flow.kind}: a swimmer is carried up to "
                                        f"{(speed + b.max_speed) * dt:.3g} sigma per step (> {0.5 * SIGMA})")
        if b.max_gradient * dt > MAX_ROTATIONAL_STEP:
            raise ConfigError("run.dt", f"too large for flow.kind={self.flow.kind}: the flow turns a swimmer by up to "
                                        f"{b.max_gradient * dt:.3g} rad per step (> {MAX_ROTATIONAL_STEP})")


# ---------------------------------------------------------------------- helpers
#: Keys that change no result: a run may resume, or be aggregated with others, across them
#: (a resume on another device continues the run, but not bit for bit).
RESULT_FREE_KEYS = frozenset({"run.resume", "run.overwrite", "run.device", "output.figures", "output.video",
                              "output.checkpoint_every", "output.checkpoint_minutes", "run.lock_stale_minutes",
                              "run.allow_version_change"})
RESULT_FREE_SECTIONS = frozenset({"performance"})


def first_difference(stored: dict, current: dict, ignore: frozenset = frozenset()) -> tuple | None:
    """The first ``(key, stored value, current value)`` at which two ``Config.to_dict()`` differ,
    leaving out the keys that change no result and those in ``ignore``; None if none."""
    for section, values in current.items():
        if section in RESULT_FREE_SECTIONS:
            continue
        for key, value in values.items():
            name = f"{section}.{key}"
            if name in RESULT_FREE_KEYS or name in ignore:
                continue
            if key not in stored.get(section, {}) and value == _DEFAULTS.get(section, {}).get(key, _MISSING):
                continue  # a key added since the store was made, at the default that means what it meant
            old = stored.get(section, {}).get(key)
            if old != value:
                return name, old, value
    return None


_MISSING = object()


def _is_cuda_ordinal(device: str) -> bool:
    head, _, tail = device.partition(":")
    return head == "cuda" and tail.isdigit()


def _finite(key: str, value: float) -> None:
    if not math.isfinite(value):
        raise ConfigError(key, f"must be finite, got {value}")


def _positive(key: str, value: float) -> None:
    _finite(key, value)
    if value <= 0:
        raise ConfigError(key, f"must be > 0, got {value}")


def _non_negative(key: str, value: float) -> None:
    _finite(key, value)
    if value < 0:
        raise ConfigError(key, f"must be >= 0, got {value}")


def _choice(key: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ConfigError(key, f"must be one of {', '.join(allowed)}, got {value!r}")


def _coerce(key: str, annotation: Any, value: Any) -> Any:
    """Check ``value`` against a field annotation (bool, int, float, str, Optional[...])."""
    origin = typing.get_origin(annotation)
    if origin is typing.Union:
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if value is None:
            return None
        return _coerce(key, args[0], value)
    if value is None:
        raise ConfigError(key, "must not be null")
    if annotation is bool:
        if isinstance(value, bool):
            return value
        raise ConfigError(key, f"must be true or false, got {value!r}")
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (
                isinstance(value, float) and not value.is_integer()):
            raise ConfigError(key, f"must be an integer, got {value!r}")
        return int(value)
    if annotation is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(key, f"must be a number, got {value!r}")
        return float(value)
    if annotation is str:
        if not isinstance(value, str):
            raise ConfigError(key, f"must be a string, got {value!r}")
        return value
    if typing.get_origin(annotation) is dict:
        if not hasattr(value, "keys"):
            raise ConfigError(key, f"must be a mapping, got {value!r}")
        return dict(value)
    if typing.get_origin(annotation) is list:
        (item,) = typing.get_args(annotation)
        if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__") or hasattr(value, "keys"):
            raise ConfigError(key, f"must be a list, got {value!r}")
        if dataclasses.is_dataclass(item):
            return [_from_mapping(item, v, f"{key}[{i}].") for i, v in enumerate(value)]
        return [_coerce(f"{key}[{i}]", item, v) for i, v in enumerate(value)]
    raise TypeError(f"unsupported annotation {annotation} for {key}")


def _from_mapping(cls: type, data: Any, prefix: str) -> Any:
    if dataclasses.is_dataclass(data):
        data = dataclasses.asdict(data)
    if not hasattr(data, "keys"):
        raise ConfigError(prefix.rstrip(".") or "config", f"must be a mapping, got {data!r}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    for key in data.keys():
        if key not in names:
            raise ConfigError(f"{prefix}{key}", "unknown key")
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            continue
        key = f"{prefix}{f.name}"
        hint = hints[f.name]
        if dataclasses.is_dataclass(hint):
            kwargs[f.name] = _from_mapping(hint, data[f.name], key + ".")
        else:
            kwargs[f.name] = _coerce(key, hint, data[f.name])
    return cls(**kwargs)


#: Every key's default, by section (what a key that an older store lacks meant there).
_DEFAULTS = Config().to_dict()
