"""The scorecard's runs made by the continuum twin (:mod:`warp_dvm.continuum`) instead of the
swarm: the same batches (:func:`~warp_dvm.scorecard.runs.plan`), each replica's C_h(z, t), z_*(t)
and swimmers in the column from the twin's densities, so that the claims can be measured on a
candidate set in seconds on a CPU before a GPU run of the swarm.

The twin has no single organisms: the tracked swimmers are empty (the claims that read tracks
are "not measured"), <up.p> is the stationary Langevin mean, and under
``analysis.profile=organism_mean`` the N organisms are shared among the phenotype classes in
proportion to their shares, each at its class's time-averaged depth (the spread within a class
neglected).
"""

from __future__ import annotations

import numpy as np
import torch

from .runs import Batch, ReplicaResult, replica_results

#: The batches the twin can stand in for: the singles' claims all read their tracks.
TWIN_BATCHES = ("presets", "grid")


def _organisms(frames, r: int, n: int, mask: np.ndarray) -> dict:
    """The N pseudo-organisms of replica ``r``: each class's share of N (largest remainders), at the
    class's time-averaged depth over the window's frames while in the column, and its mean share in
    the column."""
    mass = frames.class_mass[r].double().numpy()[mask]  # (frame, class)
    depth = frames.class_depth[r].double().numpy()[mask]
    share = frames.share[r].double().numpy()
    total = mass.sum(0)
    mean_depth = np.where(total > 0, (mass * depth).sum(0) / np.where(total > 0, total, 1.0), np.nan)
    in_column = np.where(share > 0, mass.mean(0) / np.where(share > 0, share, 1.0), 0.0)
    counts = np.floor(share * n).astype(int)
    rest = np.argsort(-(share * n - counts))[: n - counts.sum()]
    counts[rest] += 1
    return {"depth": np.repeat(mean_depth, counts), "in_column": np.repeat(in_column, counts)}


def twin_results(batch: Batch, bins: int | None = None, dtype=torch.float32) -> list[ReplicaResult]:
    """Every replica of ``batch`` solved by the twin, as the swarm's :class:`ReplicaResult`."""
    from ..analysis import window_mask
    from ..continuum.model import coefficients
    from ..continuum.solver import solve

    cfg = batch.config
    configs = [rep.config(cfg) for rep in batch.replicas]
    co = coefficients(configs, dtype=dtype)
    frame_tau = cfg.output.every * cfg.run.dt
    frames = solve(co, cfg.domain.lz, bins or cfg.output.bins, cfg.n_steps * cfg.run.dt, frame_tau,
                   layer_width=cfg.swarm.layer_width)
    n, area = cfg.swarm.n, cfg.domain.lx * cfg.domain.ly
    time = frames.time.double().numpy()
    edges = np.linspace(0.0, cfg.domain.lz, cfg.output.bins + 1)
    density = frames.density.double()
    if density.shape[-1] != cfg.output.bins:  # a coarser solve, spread evenly over the output bins
        density = torch.repeat_interleave(density, cfg.output.bins // density.shape[-1], dim=-1)
    k = len(time)
    empty_tracks = np.zeros((len(configs), k, 0, 3), np.float32)
    arrays = {"C_h": (density * n / area).numpy(), "z_star": frames.z_star.double().numpy(),
              "n_active": (frames.in_column.double() * n).numpy(),
              "p_up_mean": np.repeat(co.mean_up.double().numpy()[:, None], k, axis=1),
              "track_position": empty_tracks, "track_orientation": empty_tracks,
              "track_w": np.zeros((len(configs), k, 0), np.float32)}
    organisms = None
    if any(c.analysis.profile == "organism_mean" for c in configs):
        parts = []
        for r, own in enumerate(configs):
            a = own.analysis
            mask = window_mask(torch.as_tensor(time), own.light.tau_day, a.window_start, a.window_end).numpy()
            parts.append(_organisms(frames, r, n, mask))
        organisms = {key: np.stack([p[key] for p in parts]) for key in ("depth", "in_column")}
    return replica_results(batch.roles, batch.replicas, configs, cfg, time, 0.5 * (edges[1:] + edges[:-1]), arrays,
                           organisms)


def run_twin(batches: list[Batch], bins: int | None = None) -> dict:
    """{batch name: [ReplicaResult]} of the batches the twin can make (:data:`TWIN_BATCHES`)."""
    return {b.name: twin_results(b, bins) for b in batches if b.name in TWIN_BATCHES}
