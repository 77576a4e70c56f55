"""The sections of :class:`warp_dvm.config.Config`: one dataclass each, every key with its
default and, in the ``#:`` comment above it, its meaning and units (docs/parameters.md is
rendered from these comments). :mod:`warp_dvm.config` says what each section is for, and holds
the root that puts them together; the checks of the values are :mod:`warp_dvm.config_validation`.

The sections are apart from the root because they are what a reader looks up (a key, its
default, its unit), while the root is how a config is built, compared and derived from.

Units: length sigma (swimmer diameter) = 1, time tau_G = 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional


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
    #: Its own strategy keys (enabled, kind, params, h, target); its ``params`` go over the
    #: config's where it keeps the config's kind.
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
    #: so that a preset's swimmers dive and return as one band (calibrated: 0.02, the stage-5 search
    #: of docs/calibration.md, where every candidate with all four presets in their regimes had it).
    phenotype_quantum: float = 0.02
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
    #: Periodic horizontal sizes [sigma]: 0.25 swimmers per sigma^2 of area at N = 10^4.
    lx: float = 200.0
    ly: float = 200.0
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
    #: Isolume intensity I_* that the swimmers seek, as a fraction of ``i_star_relative_to``
    #: (calibrated: at 0.2 the isolume lies below H = 400 for 36 % of each day, down to z = 2150 at
    #: midday, so that the Deep DVM preset's morning dive spans more than H; at the paper's 0.85 it
    #: never passes below z = 217, docs/calibration.md).
    i_star: float = 0.2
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
    #: The swimming strategy: ``paper`` (Eq. 3), ``target_depth`` (swim toward
    #: z_*(t) at a fixed speed, with a dead band), or ``package.module:Name``, a
    #: :class:`warp_dvm.strategies.Strategy` of the user's own.
    kind: str = "paper"
    #: The strategy's own typed parameters (its ``Section``: for ``paper``, Eq. 3's ``l``, ``r``,
    #: ``form``, ``branch`` and ``surface``, warp_dvm/strategies/paper.py).
    params: Dict[str, Any] = field(default_factory=dict)
    #: Nocturnal niche depth H [sigma].
    h: float = 400.0
    #: The target depth z_*(t) (paper Eq. 2), where z_iso(t) = ln(I0 tau(t) / I_*) / k_d:
    #: ``niche_floor``: max(H, z_iso) while the surface is brighter than I_*, else H (the niche is
    #: the shallowest target); ``isolume``: z_iso while the surface is brighter than I_*, else H
    #: (Eq. 2 with "daytime" read as "the isolume lies in the water"); ``printed``: z_iso whenever
    #: tau(t) > 0, H when tau(t) = 0 (Eq. 2 as printed: z_* lies above the surface while the
    #: surface is dimmer than I_*).
    target: str = "niche_floor"


@dataclass
class InteractionConfig:
    #: ``false`` = ideal swimmers (no pair force).
    enabled: bool = True
    #: The pair force: ``wca`` (the paper's, of strength ``epsilon``), ``harmonic`` (a soft
    #: repulsion), or ``package.module:Name``, a :class:`warp_dvm.forces.PairForce` of the user's own.
    kind: str = "wca"
    #: The force's own typed parameters (its ``Section``: for ``wca``, ``epsilon``, the strength
    #: [energy], 1 by default, warp_dvm/forces/wca.py).
    params: Dict[str, Any] = field(default_factory=dict)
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
    #: Time step [tau_G]. At 0.25 swimmers per sigma^2 of area the swarm pressed against the
    #: surface is one sparse layer, which dt = 0.005 steps without a fault (a stack of several
    #: layers, as at 1 or 6.25 per sigma^2, needs 0.002 or less); 2 D_R dt = 0.1 at Pe = 0.1.
    dt: float = 0.005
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
    #: Steps between snapshots of the whole swarm (every swimmer's position, orientation, species
    #: and phenotype w_down,i) in ``snapshots.gsd`` beside the store, a GSD file that OVITO opens
    #: (docs/output.md) and ``python -m warp_dvm.render RUN`` draws; 0 = none. About 68 bytes a
    #: swimmer a snapshot.
    snapshots_every: int = 0
    #: The depth axis of the figures: ``swarm``, zoomed to the depths the swarm reached (above
    #: which 99.5 % of the swimmers in the column were at every output, H included, with a
    #: margin); ``full``, the whole column [0, lz]; ``log``, the whole column on a log depth.
    depth_axis: str = "swarm"
    #: The body size sigma of the organism modelled [m], its diameter: given with
    #: ``output.tau_g_s``, the Dataset of ``warp_dvm.open_run`` and the files of
    #: ``python -m warp_dvm.export`` are in metres and seconds (UDUNITS "m", "s", time in seconds
    #: since the run's start); null = the model's own units, sigma and tau_G. The run is the same.
    sigma_m: Optional[float] = None
    #: The organism's gyrotactic reorientation time tau_G [s]; given with ``output.sigma_m``.
    tau_g_s: Optional[float] = None


@dataclass
class AnalysisConfig:
    """n(z) = <C_h> over a window, its moments and the paper's regime thresholds."""

    #: Analysis window [start, end) in days; null = from the start / to the end of the run.
    window_start: Optional[float] = None
    window_end: Optional[float] = None
    #: What n(z) is (the Methods: "a histogram from the time-averaged vertical position of the
    #: organisms"): ``concentration``, the time-averaged concentration <C_h(z, t)> over the window;
    #: ``organism_mean``, the histogram of each organism's own time-averaged depth over the window
    #: (one value per swimmer, recorded on the device at every output frame of the window).
    profile: str = "concentration"
    #: Swimmers that left through the open bottom: ``removed``, left out of n(z) once they are
    #: gone (an organism's time average then covers its frames in the column, and it weighs by
    #: their share); ``at_bottom``, counted at z = Lz from then on (in the deepest bin).
    exits: str = "removed"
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
