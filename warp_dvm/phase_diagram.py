"""The phase diagram over (Pe, W): the batched sweep, the aggregation in torch and Fig. 5.

    python -m warp_dvm.phase_diagram SWEEP_DIR [--points PHASE_SUMMARY.json ...]

reads every run under SWEEP_DIR (the ``run.zarr`` of each Hydra job of
``-m +sweep=phase_diagram``, or the one store of ``sweep.mode=batched``), stacks their n(z)
into one tensor, computes mu / Lz, alpha and the regime of every point in one pass, and
writes ``phase.zarr``, ``phase_summary.json`` and the panels of the paper's Fig. 5 into
SWEEP_DIR. ``--points`` adds points whose stores are elsewhere, from the
``phase_summary.json`` of their own aggregation: their mu / Lz and alpha join the diagram
(their n(z) and <up.p> are unknown, NaN).

The panels of Fig. 5 and the theory lines drawn on them are :mod:`warp_dvm.phase_figures`.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import torch

from .analysis import REGIMES, classify, profile_moments, profile_of, window_mask
from .config import Config, ConfigError, first_difference
from .parameters import Replica
from .phase_data import PhaseData  # noqa: F401 - re-exported: users import it from here
from .phase_figures import (  # noqa: F401 - re-exported: the package and its users import them from here
    floating_w,
    langevin,
    make_phase_figures,
    phase_label,
    sinking_boundary,
)
from .store import STORE_NAME, RunStore, StoreError
from .store_phase import write_phase_store

log = logging.getLogger("warp_dvm")

#: What may differ between the runs of one phase diagram: the point and its seed.
POINT_KEYS = frozenset({"motility.pe", "motility.w", "run.seed"})


def grid_values(text) -> list[float]:
    """``"0.1,0.2"`` (the sweep's strings) or a list, as floats."""
    if isinstance(text, str):
        return [float(v) for v in text.split(",") if v.strip()]
    return [float(v) for v in text]


def sweep_grid(sweep: dict) -> dict:
    """The grid of ``sweep`` alone: {"pe": [...], "w": [...], "replicates": k}, as floats."""
    try:
        pes, ws = grid_values(sweep["pe"]), grid_values(sweep["w"])
    except (KeyError, ValueError) as err:
        raise ConfigError("sweep", f"needs the lists sweep.pe and sweep.w ({err})") from None
    replicates = int(sweep.get("replicates", 1))
    if replicates < 1:
        raise ConfigError("sweep.replicates", f"must be >= 1, got {replicates}")
    return {"pe": pes, "w": ws, "replicates": replicates}


def sweep_part(sweep: dict) -> tuple[int, int]:
    """(``sweep.parts``, ``sweep.part``): the grid is split into that many interleaved parts,
    and this run keeps the one numbered ``part`` (0-based)."""
    parts, part = int(sweep.get("parts", 1)), int(sweep.get("part", 0))
    if parts < 1:
        raise ConfigError("sweep.parts", f"must be >= 1, got {parts}")
    if not 0 <= part < parts:
        raise ConfigError("sweep.part", f"must lie in [0, sweep.parts = {parts}), got {part}")
    return parts, part


def sweep_replicas(config: Config, sweep: dict) -> list[Replica]:
    """The grid points of ``sweep`` (pe x w x replicates) as replicas, seeds run.seed + k.

    ``sweep.parts`` > 1 splits the grid into that many interleaved parts and keeps part
    ``sweep.part`` (0-based): one part per GPU, each in its own process.
    """
    grid = sweep_grid(sweep)
    pes, ws, replicates = grid["pe"], grid["w"], grid["replicates"]
    parts, part = sweep_part(sweep)
    grid = [Replica(pe, w, config.run.seed + k) for pe in pes for w in ws for k in range(replicates)]
    return grid[part::parts]


def run_batched_sweep(config: Config, sweep: dict, run_dir: Path, progress: bool = True, lock=None) -> dict:
    """Every grid point as a replica of one Simulation: one store with a replica dimension
    (``lock``: the run folder's, if the caller holds it)."""
    from .runner import run_experiment

    replicas = sweep_replicas(config, sweep)
    parts, part = sweep_part(sweep)
    log.info("batched sweep: %d replicas of %d swimmers", len(replicas), config.swarm.n)
    # the whole grid goes into the store, so that the aggregation can tell missing parts
    result = run_experiment(config, run_dir, replicas=replicas, progress=progress, lock=lock,
                            attrs={"sweep": {**sweep_grid(sweep), "parts": parts, "part": part}})
    if parts == 1:  # a part of the grid waits for python -m warp_dvm.phase_diagram
        phase = aggregate(run_dir)
        write_phase(phase, run_dir)
        make_phase_figures(phase, run_dir)
    return {"replicas": len(replicas), "store": str(result.store_path)}


# ---------------------------------------------------------------------------- aggregation
def find_stores(sweep_dir: Path) -> list[Path]:
    sweep_dir = Path(sweep_dir)
    if (sweep_dir / STORE_NAME / "zarr.json").exists():
        return [sweep_dir / STORE_NAME]
    return sorted(p.parent for p in sweep_dir.glob(f"**/{STORE_NAME}/zarr.json"))


def _recorded_grid(sweep_dir: Path, stores: list[RunStore]) -> dict | None:
    """The grid the sweep asked for (with its ``parts``): from the batched stores' record, else
    from Hydra's multirun.yaml of a job sweep; None when neither is there, or several are."""
    records = [s.attrs["sweep"] for s in stores if "sweep" in s.attrs]
    if not records:
        multirun = sweep_dir / "multirun.yaml"
        if not multirun.exists():
            return None
        from omegaconf import OmegaConf

        recorded = OmegaConf.to_container(OmegaConf.load(multirun))
        params = recorded.get("hydra", {}).get("sweeper", {}).get("params") or {}
        # the grid is sweep.pe x sweep.w only where the sweeper's params still say so
        from_sweep = all("sweep." + k in str(params.get("motility." + k)) for k in ("pe", "w"))
        sweep = recorded.get("sweep")
        return sweep_grid(sweep) if from_sweep and isinstance(sweep, dict) else None
    grids = {json.dumps(sweep_grid(r), sort_keys=True) for r in records}
    if len(grids) > 1:  # e.g. a coarse sweep and its refinement side by side: no one grid to check
        log.info("%s: stores of %d sweep grids: their completeness is not checked", sweep_dir, len(grids))
        return None
    return {**sweep_grid(records[0]), "parts": max(int(r.get("parts", 1)) for r in records)}


def _missing(config: Config, grid: dict, pes: list, ws: list) -> tuple[list[tuple[float, float]], list[int]]:
    """The (pe, w) of ``grid`` with fewer runs among (pes, ws) than its replicates, and the
    parts of the grid (as ``sweep_replicas`` deals them out) that hold any of them."""
    def key(pe, w):
        return f"{float(pe):.6g}", f"{float(w):.6g}"

    found = Counter(key(pe, w) for pe, w in zip(pes, ws))
    missing = [(pe, w) for pe in grid["pe"] for w in grid["w"] if found[key(pe, w)] < grid["replicates"]]
    short = {key(pe, w) for pe, w in missing}
    parts = grid.get("parts", 1)
    if parts == 1:
        return missing, []
    holders = [k for k in range(parts) if any(
        key(r.pe, r.w) in short for r in sweep_replicas(config, {**grid, "parts": parts, "part": k}))]
    return missing, holders


def recorded_points(path: str | Path) -> list[dict]:
    """The points of a ``phase_summary.json`` (as :func:`main` writes it: a list of {pe, w, seed,
    mu_over_lz, alpha, regime}), or of a JSON object holding such a list under "points"."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as err:
        raise StoreError(f"{path}: cannot be read as JSON ({err})") from err
    points = data.get("points") if isinstance(data, dict) else data
    keys = {"pe", "w", "seed", "mu_over_lz", "alpha"}
    if not isinstance(points, list) or not all(isinstance(p, dict) and keys <= p.keys() for p in points):
        raise StoreError(f"{path}: not a list of points with {', '.join(sorted(keys))}")
    return points


def aggregate(sweep_dir: str | Path, recorded: list[str | Path] = ()) -> PhaseData:
    """Stack the n(z) of every run under ``sweep_dir`` and analyse them in one pass; add the
    points of the ``recorded`` phase summaries (see :func:`recorded_points`), whose n(z) and
    <up.p> are NaN. They are taken to be of the same model as the runs: nothing records more."""
    stores = find_stores(Path(sweep_dir))
    if not stores:
        raise StoreError(f"{sweep_dir}: no {STORE_NAME} found")
    rows = {"n_z": [], "pe": [], "w": [], "seed": [], "p_up": [], "sources": []}
    config = None
    complete = []
    for path in stores:
        store = RunStore.open(path)
        if store.status != "complete":
            log.warning("%s: status %s, left out", path, store.status)
            continue
        complete.append(store)
        if config is None:
            config, first = store.config, path
        elif (diff := first_difference(config.to_dict(), store.config.to_dict(), POINT_KEYS)) is not None:
            raise StoreError(f"{path}: {diff[0]} = {diff[2]!r}, but {diff[1]!r} in {first}: "
                             f"not one phase diagram")
        for key, values in _store_rows(store, path).items():
            rows[key] += values
    if not rows["n_z"]:
        raise StoreError(f"{sweep_dir}: no complete {STORE_NAME}")
    extra = [(f"{path}#{k}", p) for path in recorded for k, p in enumerate(recorded_points(path))]
    pes = rows["pe"] + [float(p["pe"]) for _, p in extra]
    ws = rows["w"] + [float(p["w"]) for _, p in extra]
    seeds = rows["seed"] + [int(p["seed"]) for _, p in extra]
    points = list(zip(pes, ws, seeds))
    if len(set(points)) < len(points):
        twice = next(p for p in points if points.count(p) > 1)
        raise StoreError(f"{sweep_dir}: the point Pe = {twice[0]:g}, W = {twice[1]:g} with seed {twice[2]} "
                         f"is there twice (runs of two sweeps?)")
    n_z = torch.stack(rows["n_z"])
    z = complete[0].z()
    mu, alpha = profile_moments(n_z, torch.as_tensor(z))
    if extra:
        lz = config.domain.lz
        n_z = torch.cat([n_z, torch.full((len(extra), n_z.shape[1]), math.nan, dtype=n_z.dtype)])
        mu = torch.cat([mu, torch.tensor([p["mu_over_lz"] * lz for _, p in extra], dtype=mu.dtype)])
        alpha = torch.cat([alpha, torch.tensor([p["alpha"] for _, p in extra], dtype=alpha.dtype)])
    codes = classify(mu, alpha, config.domain.lz, config.strategy.h, config.analysis)
    grid = _recorded_grid(Path(sweep_dir), complete)
    missing, missing_parts = _missing(config, grid, pes, ws) if grid else ([], [])
    return PhaseData(pe=np.asarray(pes, float), w=np.asarray(ws, float), seed=np.asarray(seeds, int), n_z=n_z,
                     z=z, p_up=np.asarray(rows["p_up"] + [math.nan] * len(extra), float), mu=mu.numpy(),
                     alpha=alpha.numpy(), regime=codes.numpy(), config=config,
                     sources=rows["sources"] + [source for source, _ in extra], missing=missing,
                     missing_parts=missing_parts, grid_points=len(grid["pe"]) * len(grid["w"]) if grid else None)


def _store_rows(store: RunStore, path: Path) -> dict:
    """One row per run of ``store`` (one, or a batch's replicas): its n(z) over its analysis
    window in the reading of its config (``analysis.profile``, ``analysis.exits``), its point,
    seed, <up.p> over the window and source. A mixed swarm's row is the whole column's, its
    species pooled."""
    cfg = store.config
    a = cfg.analysis
    mask = window_mask(torch.as_tensor(store.time()), cfg.light.tau_day, a.window_start, a.window_end)
    c = torch.as_tensor(np.asarray(store.c_h(), np.float64))
    up = np.asarray(store.p_up_mean(), np.float64)
    active = np.asarray(store.n_active(), np.float64)
    if store.species:
        c = c.sum(-3)
        up = (np.nan_to_num(up) * active).sum(-2) / np.maximum(active.sum(-2), 1)
        active = active.sum(-2)
    runs, actives = (c, active) if store.batched else (c[None], active[None])
    organisms = store.organisms()
    own = [None] * len(runs) if organisms is None else list(zip(
        np.asarray(organisms["depth"]).reshape(len(runs), -1), np.asarray(organisms["in_column"]).reshape(
            len(runs), -1)))
    n_z = [profile_of(cfg, runs[k], mask, torch.as_tensor(actives[k]), own[k]) for k in range(len(runs))]
    if not store.batched:
        return {"n_z": n_z, "pe": [cfg.motility.pe], "w": [cfg.motility.w], "seed": [cfg.run.seed],
                "p_up": [float(np.nanmean(up[mask.numpy()]))], "sources": [str(path)]}
    replicas = store.replicas
    return {"n_z": n_z, "pe": [r.pe for r in replicas], "w": [r.w for r in replicas],
            "seed": [r.seed for r in replicas], "p_up": list(np.nanmean(up[:, mask.numpy()], axis=1)),
            "sources": [f"{path}#{r}" for r in range(len(runs))]}


def missing_note(phase: PhaseData) -> str | None:
    """One line on what of the sweep's grid is not there, or None when all of it is."""
    if not phase.missing:
        return None
    parts = (f" (in part{'s' if len(phase.missing_parts) > 1 else ''} "
             f"{', '.join(map(str, phase.missing_parts))})") if phase.missing_parts else ""
    return (f"{len(phase.missing)} of the sweep's {phase.grid_points} (Pe, W) points have no complete "
            f"run{parts}; the diagram shows the {len(phase.pe)} runs found")


def write_phase(phase: PhaseData, out_dir: str | Path) -> Path:
    """``phase.zarr``: per run (pe, w, seed, mu/Lz, alpha, regime, n(z)) and the (pe, w) grid, in
    the layout of :mod:`warp_dvm.store_phase`."""
    lz = phase.config.domain.lz
    pes, ws = phase.grid()
    runs = {"pe": phase.pe, "w": phase.w, "seed": phase.seed, "mu_over_lz": phase.mu / lz, "alpha": phase.alpha,
            "regime": phase.regime.astype(np.int32), "p_up_mean": phase.p_up, "n_z": phase.n_z.numpy(), "z": phase.z}
    grid = {"pe": pes, "w": ws, "mu_over_lz": phase.on_grid(phase.mu / lz), "alpha": phase.on_grid(phase.alpha),
            "regime": phase.regime_grid().astype(np.int32)}
    return write_phase_store(out_dir, runs, grid, {
        "regimes": list(REGIMES), "runs": len(phase.pe), "config": phase.config.to_dict(), "sources": phase.sources,
        "missing_points": [list(p) for p in phase.missing], "missing_parts": phase.missing_parts})


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m warp_dvm.phase_diagram", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sweep_dir", type=Path)
    parser.add_argument("--points", type=Path, action="append", default=[], metavar="PHASE_SUMMARY",
                        help="add the points of another aggregation's phase_summary.json (repeatable)")
    args = parser.parse_args(argv)
    from .warp_settings import configure_warp

    configure_warp()
    try:
        phase = aggregate(args.sweep_dir, args.points)
    except (StoreError, ConfigError) as err:
        print(f"warp_dvm: error: {err}", file=sys.stderr)
        return 1
    out = write_phase(phase, args.sweep_dir)
    figures = make_phase_figures(phase, args.sweep_dir)
    lz = phase.config.domain.lz
    summary = [{"pe": float(p), "w": float(w), "seed": int(s), "mu_over_lz": float(m / lz), "alpha": float(a),
                "regime": REGIMES[int(r)]} for p, w, s, m, a, r in
               zip(phase.pe, phase.w, phase.seed, phase.mu, phase.alpha, phase.regime)]
    (args.sweep_dir / "phase_summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(f"{len(summary)} runs -> {out}; figures {', '.join(str(f) for f in figures)}")
    if (note := missing_note(phase)) is not None:
        print(f"warp_dvm: warning: {note}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
