"""The simulations the scorecard's claims rest on, batched into as few ``Simulation``s as
possible, run (resumably) into a folder, and read back.

Three batches, since a batch shares N: the presets (the paper's four (Pe, W) points and the
preset without gyrotaxis) at the preset N; the phase diagram (Pe x W x seeds, Pe = 1000 added,
and W columns at a larger tau_G) at the grid N; and independent single swimmers in the dark and
under the day-night cycle. Each replica can carry a *candidate*'s overrides (the search puts
hundreds of candidate parameter sets into one batch).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..analysis import summarize
from ..config import Config, ConfigError
from ..parameters import Replica
from ..resolve import resolve
from ..store import STORE_NAME, RunStore, StoreError

#: The four presets of the paper (Figs. 3-4): name, Pe, W.
PRESETS = (("surface_accumulation", 100.0, 0.1), ("shallow_dvm", 0.1, 0.1), ("deep_dvm", 10.0, 0.8),
           ("sinking", 10.0, 1.2))
#: The paper's grid (Fig. 5; conf/sweep/phase_diagram.yaml), with Pe = 1000 added (the paper's
#: claim that Pe > 100 sustains Deep DVM).
PAPER_PE = (0.1, 0.2154, 0.4642, 1.0, 2.154, 4.642, 10.0, 21.54, 46.42, 100.0, 1000.0)
PAPER_W = (0.1, 0.2, 0.35, 0.5, 0.65, 0.8, 0.9, 1.0, 1.1, 1.2, 1.35, 1.5)
#: The W columns at another gyrotactic time: at Pe = 10 (the paper: a larger tau_G shrinks the
#: DVM region) and at the grid's lowest Pe (Fig. 5e: the floating line's smallest W, 1, "appears
#: independent of the gyrotactic timescale").
GYROTAXIS_PE, GYROTAXIS_TAU = 10.0, 10.0
GYROTAXIS_W = (0.5, 0.65, 0.8, 0.9, 1.0, 1.1, 1.2, 1.35, 1.5)
#: The single swimmer of Fig. 2: rotational diffusion D_R = 10 / tau_G (the paper's), so Pe =
#: u0 / (D_R sigma) = 0.1 at u0 = 1; the mean phenotype.
SINGLE_ROTATIONAL_DIFFUSION = 10.0


def single_pe(u0: float) -> float:
    """Pe of Fig. 2's single swimmer at speed u0: D_R = 10 / tau_G whatever u0."""
    return u0 / SINGLE_ROTATIONAL_DIFFUSION


@dataclass(frozen=True)
class Scale:
    """How big the scorecard's runs are."""

    name: str
    preset_n: int
    grid_n: int
    seeds: int
    pe: tuple
    w: tuple
    singles: int  # independent single swimmers, in the dark and in the light each
    frame_tau: float  # tau_G between output frames of the swarms
    single_frame_tau: float  # of the single swimmers
    gyrotaxis_w: tuple = GYROTAXIS_W  # the W column at GYROTAXIS_TAU


SCALES = {
    # two CPU cores in about a quarter of an hour: the batches run side by side, one per core
    "small": Scale("small", preset_n=200, grid_n=40, seeds=1, pe=(0.1, 1.0, 10.0, 100.0, 1000.0),
                   w=(0.1, 0.2, 0.35, 0.65, 0.9, 1.1, 1.35, 1.5), singles=32, frame_tau=10.0, single_frame_tau=1.0),
    "paper": Scale("paper", preset_n=10_000, grid_n=10_000, seeds=3, pe=PAPER_PE, w=PAPER_W, singles=64,
                   frame_tau=10.0, single_frame_tau=0.5),
    # the calibration search: hundreds of candidate sets in one batch each (docs/calibration.md)
    "search": Scale("search", preset_n=200, grid_n=100, seeds=1, pe=(0.1, 1.0, 10.0, 100.0, 1000.0),
                    w=(0.1, 0.2, 0.35, 0.65, 0.9, 1.1, 1.35, 1.5), singles=8, frame_tau=20.0, single_frame_tau=2.0),
    # the same on two CPU cores: a coarse grid, for a first look at a few dozen candidates
    "cpu_search": Scale("cpu_search", preset_n=100, grid_n=40, seeds=1, pe=(0.1, 10.0, 1000.0),
                        w=(0.1, 0.35, 0.8, 1.1, 1.35), singles=4, frame_tau=20.0, single_frame_tau=2.0,
                        gyrotaxis_w=(0.8, 1.1, 1.35)),
}


#: The sizes of a scale a command line may change: ``--preset-n``, ``--grid-n``, ``--seeds``
#: (e.g. the paper's N and grid with one seed, a third of its time: ``--scale paper --seeds 1``).
SIZE_OVERRIDES = ("preset_n", "grid_n", "seeds")


def add_scale_arguments(parser, default: str, choices=None) -> None:
    """``--scale NAME`` (one of ``choices``, default every scale) and the size overrides of
    :data:`SIZE_OVERRIDES`."""
    parser.add_argument("--scale", default=default, choices=sorted(choices or SCALES))
    for name in SIZE_OVERRIDES:
        parser.add_argument("--" + name.replace("_", "-"), type=int, default=None, dest=name,
                            help=f"the scale's {name} changed")


def scale_of(args) -> Scale:
    """The scale a command line names, with its size overrides."""
    changes = {k: getattr(args, k) for k in SIZE_OVERRIDES if getattr(args, k) is not None}
    return dataclasses.replace(SCALES[args.scale], **changes)


@dataclass(frozen=True)
class Role:
    """What a replica is for: its batch, kind (preset, grid, gyrotaxis, single), name, candidate."""

    batch: str
    kind: str
    name: str
    candidate: int = 0


def box_for(base: Config, n: int) -> tuple[float, float]:
    """lx = ly keeping the base config's swimmers per unit area (so that a layer packs alike), and
    never narrower than the neighbour lists allow (a single swimmer meets no one anyway)."""
    density = base.swarm.n / (base.domain.lx * base.domain.ly)
    side = max(math.sqrt(n / density), 2.0 * (resolve(base).cutoff + base.performance.skin) + 1.0)
    return side, side


@dataclass
class Batch:
    name: str
    config: Config
    replicas: list
    roles: list


def plan(base: Config, scale: Scale, candidates: list[dict] | None = None, days: float | None = None) -> list[Batch]:
    """The batches of the scorecard for ``base`` at ``scale``; each candidate (a dict of
    ``parameters.REPLICA_KEYS``) gets every replica of its own. ``days``: the run's length (each
    replica is analysed over its own first ``base.run.days`` days; with candidates of several day
    lengths the batch runs as long as the longest needs)."""
    candidates = candidates or [{}]
    longest = max(float(c.get("light.tau_day", base.light.tau_day)) for c in candidates)
    steps = int(round((days or base.run.days) * longest / base.run.dt))
    window = {"analysis.window_start": None, "analysis.window_end": base.run.days}

    def batch_config(n: int, frame_tau: float, tracks: int) -> Config:
        lx, ly = box_for(base, n)
        every = max(1, int(round(frame_tau / base.run.dt)))
        return base.replace(**{"swarm.n": n, "domain.lx": lx, "domain.ly": ly, "run.steps": steps // every * every,
                               "output.every": every, "output.tracks": min(tracks, n), "output.figures": False,
                               **window})

    batches = []
    presets = Batch("presets", batch_config(scale.preset_n, scale.frame_tau, 16), [], [])
    grid = Batch("grid", batch_config(scale.grid_n, scale.frame_tau, 8), [], [])
    # the single swimmers' claims read their tracks only: a coarse C_h keeps the frames small
    singles = Batch("singles", batch_config(1, scale.single_frame_tau, 1).replace(
        **{"swarm.phenotype": "none", "output.bins": 20}), [], [])
    default_single_w = single_w(base)
    for k, cand in enumerate(candidates):
        cand = dict(cand)
        w_single = float(cand.pop("single_w", default_single_w))  # the search may choose Fig. 2's W too
        for name, pe, w in PRESETS:
            presets.replicas.append(Replica(pe, w, base.run.seed, dict(cand)))
            presets.roles.append(Role("presets", "preset", name, k))
        presets.replicas.append(Replica(100.0, 0.1, base.run.seed, {**cand, "motility.tau_g": None}))
        presets.roles.append(Role("presets", "no_gyrotaxis", "surface_accumulation", k))
        for pe in scale.pe:
            for w in scale.w:
                for s in range(scale.seeds):
                    grid.replicas.append(Replica(pe, w, base.run.seed + s, dict(cand)))
                    grid.roles.append(Role("grid", "grid", f"pe={pe:g},w={w:g},seed={s}", k))
        for kind, pe in (("gyrotaxis", GYROTAXIS_PE), ("gyrotaxis_low_pe", min(scale.pe))):
            for w in scale.gyrotaxis_w:
                grid.replicas.append(Replica(pe, w, base.run.seed, {**cand, "motility.tau_g": GYROTAXIS_TAU}))
                grid.roles.append(Role("grid", kind, f"tau_g={GYROTAXIS_TAU:g},pe={pe:g},w={w:g}", k))
        pe_single = single_pe(float(cand.get("motility.u0", base.motility.u0)))
        for light in (False, True):
            for s in range(scale.singles):
                # Fig. 2's swimmer has the mean phenotype, whatever the candidate's phenotype reading
                singles.replicas.append(Replica(pe_single, w_single, base.run.seed + s,
                                                {**cand, "light.enabled": light, "swarm.phenotype": "none"}))
                singles.roles.append(Role("singles", "single", "light" if light else "dark", k))
    for b in (presets, grid, singles):
        batches.append(b)
    return batches


def night_neutral_w(night_bias: float) -> float:
    """The W at which the printed form's night-time strategy velocity vanishes below H, for the
    night-time bias c = k_d / L: 1/2 w_up (1 + T) + w_down (T - 1/2) = 0 at W = (1 + T) / (1 - 2 T),
    T = tanh(-c) (the single swimmer of the stage-1 to stage-4 searches, ``night_bias`` axis)."""
    t = math.tanh(-night_bias)
    return (1.0 + t) / (1.0 - 2.0 * t)


def floating_single_w(config: Config) -> float:
    """The W at which the single swimmer of Fig. 2 floats in the dark: its night-time strategy
    velocity just below H (the configured strategy's own) cancels its gyrotactic up-swimming
    u0 <up.p> at its Pe (the floating line at that Pe, ``phase_figures.floating_w``), so that it
    holds its niche rather than drifting away from it."""
    from ..phase_figures import floating_w

    pe = single_pe(config.motility.u0)
    return float(floating_w(np.array([pe]), config.motility.tau_g or math.inf, config)[0])


def single_w(base: Config) -> float:
    """W of the single swimmer of Fig. 2 (the paper leaves it open): the one of
    conf/experiment/single_swimmer_dark.yaml (the shared set's :func:`floating_single_w`)."""
    import yaml

    from ..app import CONFIG_DIR

    data = yaml.safe_load((Path(CONFIG_DIR) / "experiment" / "single_swimmer_dark.yaml").read_text())
    return float(data["motility"]["w"])


@dataclass
class ReplicaResult:
    """One replica's output, read back."""

    role: Role
    replica: Replica
    config: Config  # its own
    time: np.ndarray
    z: np.ndarray
    c_h: np.ndarray  # (time, z)
    z_star: np.ndarray
    n_active: np.ndarray
    p_up_mean: np.ndarray
    track_position: np.ndarray  # (time, track, 3)
    track_orientation: np.ndarray
    track_w: np.ndarray  # (time, track)
    mu_over_lz: float = math.nan
    alpha: float = math.nan
    regime: str = ""
    extra: dict = field(default_factory=dict)
    organisms: tuple | None = None  # (depth, in_column) (n,): the organisms' time averages, where kept

    @property
    def pe(self) -> float:
        return self.replica.pe

    @property
    def w(self) -> float:
        return self.replica.w

    @property
    def days(self) -> np.ndarray:
        return self.time / self.config.light.tau_day

    def window(self) -> np.ndarray:
        """Frames of the analysis window (the first run.days days of this replica)."""
        a = self.config.analysis
        end = math.inf if a.window_end is None else a.window_end
        start = 0.0 if a.window_start is None else a.window_start
        return (self.days >= start) & (self.days < end + 1e-9)

    def n_z(self) -> np.ndarray:
        """n(z) over the analysis window, in the replica's reading (``analysis.profile``,
        ``analysis.exits``): the n(z) its mu and alpha are of."""
        import torch

        from ..analysis import profile_of, window_mask

        a = self.config.analysis
        mask = window_mask(torch.as_tensor(self.time), self.config.light.tau_day, a.window_start, a.window_end)
        n = profile_of(self.config, torch.as_tensor(self.c_h), mask, torch.as_tensor(self.n_active), self.organisms)
        return n.numpy()


def replica_results(roles, replicas, configs, base: Config, time, z, arrays: dict,
                    organisms: dict | None = None) -> list[ReplicaResult]:
    """ReplicaResults from a batch's frame arrays (``arrays``: C_h, z_star, n_active, p_up_mean and
    the tracks, each leading with the replica axis), with each replica's analysis; ``organisms``:
    the organisms' time-averaged depths ``{"depth", "in_column"}`` (replica, n), where kept."""
    summaries = summarize(base, time, z, arrays["C_h"], arrays["p_up_mean"], arrays["n_active"], configs,
                          organisms=organisms)
    return [ReplicaResult(role=role, replica=rep, config=own, time=time, z=z,
                          c_h=np.asarray(arrays["C_h"][r], np.float64),
                          z_star=np.asarray(arrays["z_star"][r], np.float64),
                          n_active=np.asarray(arrays["n_active"][r]),
                          p_up_mean=np.asarray(arrays["p_up_mean"][r], np.float64),
                          track_position=np.asarray(arrays["track_position"][r]),
                          track_orientation=np.asarray(arrays["track_orientation"][r]),
                          track_w=np.asarray(arrays["track_w"][r]), mu_over_lz=s.mu_over_lz, alpha=s.alpha,
                          regime=s.regime, organisms=None if organisms is None else (
                              np.asarray(organisms["depth"]).reshape(len(replicas), -1)[r],
                              np.asarray(organisms["in_column"]).reshape(len(replicas), -1)[r]))
            for r, (role, rep, own, s) in enumerate(zip(roles, replicas, configs, summaries))]


def read_batch(store: RunStore, roles: list) -> list[ReplicaResult]:
    """Every replica of a batched store, with its analysis."""
    written = store.frames_written
    g = store.group
    arrays = {name: np.asarray(g[key][:, :written]) for name, key in (
        ("C_h", "C_h"), ("z_star", "z_star"), ("n_active", "n_active"), ("p_up_mean", "p_up_mean"),
        ("track_position", "tracks/position"), ("track_orientation", "tracks/orientation"), ("track_w", "tracks/w"))}
    return replica_results(roles, store.replicas, store.replica_configs(), store.config, store.read("time")[:written],
                           store.read("z"), arrays, store.read_organisms())


def _run_batch(batch: Batch, run_dir: Path, progress: bool) -> None:
    """Run one batch into ``run_dir`` (resumed from its last checkpoint if a store is there)."""
    from ..runner import run_experiment

    path = run_dir / STORE_NAME
    config = batch.config.replace(**{"run.resume": path.exists(), "output.checkpoint_minutes": 2.0})
    run_experiment(config, run_dir, replicas=batch.replicas, progress=progress)


#: Keys that say how a batch ran, not what: a store made on another device, resumed, or
#: checkpointed on another clock holds the same runs.
_HOW_IT_RAN = {"run": ("device", "resume", "overwrite", "lock_stale_minutes", "allow_version_change"),
               "output": ("checkpoint_minutes",)}


def _what_ran(config: Config) -> dict:
    data = config.to_dict()
    for section, keys in _HOW_IT_RAN.items():
        data[section] = {k: v for k, v in data[section].items() if k not in keys}
    return data


def is_complete(batch: Batch, out_dir: Path) -> bool:
    """Whether ``batch`` has a complete store in ``out_dir`` (run_batches reuses it). A complete
    store of another config or other replicas (an earlier card's, before the shared set changed)
    is refused with a line naming it, rather than read as this card's runs."""
    path = Path(out_dir) / batch.name / STORE_NAME
    if not (path.exists() and (store := RunStore.open(path)).status == "complete"):
        return False
    if _what_ran(store.config) != _what_ran(batch.config) or list(store.replicas) != list(batch.replicas):
        raise ConfigError("--out", f"{path} holds the runs of another config or other replicas than this "
                                   "card's; remove it, or give the card another --out")
    return True


def stepping_seconds(batches: list[Batch], out_dir: Path) -> dict:
    """{batch name: the seconds its store spent stepping}, over every process that ran it."""
    return {b.name: float(RunStore.open(Path(out_dir) / b.name / STORE_NAME).attrs.get("timing", {})
                          .get("stepping_seconds", math.nan)) for b in batches}


#: Seconds between two looks at the stores of batches running in other processes.
_POLL_SECONDS = 5.0
_BAR = "{l_bar}{bar}| {n:.2f}/{total} simulations [{elapsed}<{remaining}{postfix}]"


def _share_written(batch: Batch, out_dir: Path, done: bool) -> float:
    """The share of ``batch``'s frames in its store so far (1 once its process returned). The
    store's attributes are replaced in one atomic write, so a read never sees half of them; a
    store not yet made reads as 0."""
    if done:
        return 1.0
    try:
        written = RunStore.open(out_dir / batch.name / STORE_NAME).frames_written
    except (StoreError, OSError, ValueError):
        return 0.0
    return min(written / max(batch.config.n_frames, 1), 1.0)


def run_batches(batches: list[Batch], out_dir: Path, progress: bool = True, workers: int = 1) -> dict:
    """Run every batch into ``out_dir/NAME`` (a complete store is reused, an unfinished one
    resumed from its last checkpoint), and read them back: {batch name: [ReplicaResult]}.

    ``workers`` > 1 runs that many batches at once, each in a process of its own: Warp's CPU
    kernels use one core, so on a CPU the batches would otherwise leave the other cores idle."""
    from tqdm import tqdm

    todo = [b for b in batches if not is_complete(b, out_dir)]
    parallel = workers > 1 and len(todo) > 1
    with tqdm(total=len(batches), initial=len(batches) - len(todo), unit="simulation", disable=not progress,
              desc="scorecard", bar_format=_BAR if parallel else None) as bar:
        if parallel:
            import multiprocessing
            from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait

            # the largest first, so that the small ones fill in beside it
            todo.sort(key=lambda b: -len(b.replicas) * b.config.swarm.n)
            with ProcessPoolExecutor(min(workers, len(todo)), mp_context=multiprocessing.get_context("spawn")) as pool:
                running = [pool.submit(_run_batch, b, Path(out_dir) / b.name, False) for b in todo]
                while True:
                    done, pending = wait(running, timeout=_POLL_SECONDS, return_when=FIRST_EXCEPTION)
                    for f in done:
                        f.result()  # a batch that raised stops the scorecard with its error
                    # each running batch counts by the share of its frames in its store, so the
                    # bar's rate and ETA move while the workers step
                    shares = {b.name: _share_written(b, Path(out_dir), f.done()) for b, f in zip(todo, running)}
                    bar.n = len(batches) - len(todo) + sum(shares.values())
                    bar.set_postfix_str(", ".join(f"{name} {share:.0%}" for name, share in shares.items()))
                    if not pending:
                        break
        else:
            for b in todo:
                bar.set_postfix_str(f"{b.name}: {len(b.replicas)} x {b.config.swarm.n} swimmers")
                _run_batch(b, Path(out_dir) / b.name, progress)
                bar.update()
    return {b.name: read_batch(RunStore.open(Path(out_dir) / b.name / STORE_NAME), b.roles) for b in batches}


def run_in_memory(batches: list[Batch], progress: bool = True) -> dict:
    """Run every batch without a store (the search: hundreds of candidates, results kept in
    memory), and return {batch name: [ReplicaResult]}."""
    from tqdm import tqdm

    from ..simulation import Simulation

    results = {}
    for b in batches:
        sim = Simulation(b.config, b.replicas)
        steps = b.config.n_steps
        chunk = b.config.output.every * 64
        parts = [sim.frames()]
        with tqdm(total=steps, unit="step", disable=not progress, desc=f"{b.name} ({len(b.replicas)} replicas)") as bar:
            while sim.step < steps:
                k = min(chunk, steps - sim.step)
                sim.advance(k)
                parts.append(sim.frames())
                bar.update(k)
        from ..observers import Frames

        frames = Frames.concatenate(parts)
        organisms = sim.organism_depths() if sim.recorder.organisms else None
        results[b.name] = results_from_frames(b, sim.parameters.replica_configs, frames, organisms)
    return results


def results_from_frames(batch: Batch, configs: list, frames, organisms: dict | None = None) -> list[ReplicaResult]:
    """ReplicaResults of a batch from its frames (as a store would hold them), and the organisms'
    time-averaged depths where kept."""
    cfg = batch.config
    edges = np.linspace(0.0, cfg.domain.lz, cfg.output.bins + 1)
    arrays = {"C_h": frames.c_h(cfg.domain.lx, cfg.domain.ly, cfg.domain.lz), "z_star": frames.z_star,
              "n_active": frames.n_active, "p_up_mean": frames.p_up_mean, "track_position": frames.track_position,
              "track_orientation": frames.track_orientation, "track_w": frames.track_w}
    return replica_results(batch.roles, batch.replicas, configs, cfg, frames.step * cfg.run.dt,
                           0.5 * (edges[1:] + edges[:-1]), arrays, organisms)
