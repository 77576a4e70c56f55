"""The aggregated runs of a phase-diagram sweep, :class:`PhaseData`: what
:mod:`warp_dvm.phase_diagram` gathers from the sweep's stores and :mod:`warp_dvm.phase_figures`
draws (Fig. 5).

Apart from both so that the figures take the data without importing the sweep that makes it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from .analysis import classify
from .config import Config


@dataclass
class PhaseData:
    """Every run of a sweep, one row per run (or replica)."""

    pe: np.ndarray
    w: np.ndarray
    seed: np.ndarray
    n_z: torch.Tensor  # (run, z) time-averaged C_h over the analysis window
    z: np.ndarray
    p_up: np.ndarray  # mean up.p over the window
    mu: np.ndarray
    alpha: np.ndarray
    regime: np.ndarray  # codes into REGIMES
    config: Config
    sources: list
    #: (pe, w) points of the sweep's grid with fewer runs than its replicates (empty when the
    #: grid is unknown: runs without the sweep's record), and the batched parts that hold them
    missing: list
    missing_parts: list
    grid_points: int | None  # (pe, w) points of the sweep's grid, if known

    def grid(self) -> tuple[np.ndarray, np.ndarray]:
        return np.unique(self.pe), np.unique(self.w)

    def regime_grid(self) -> np.ndarray:
        """(pe, w) regime codes of the replicate-averaged mu and alpha."""
        return classify(torch.as_tensor(self.on_grid(self.mu)), torch.as_tensor(self.on_grid(self.alpha)),
                        self.config.domain.lz, self.config.strategy.h, self.config.analysis).numpy()

    def on_grid(self, values: np.ndarray) -> np.ndarray:
        """(pe, w) array of ``values`` averaged over the replicates of each point (NaN if none)."""
        pes, ws = self.grid()
        out = np.full((len(pes), len(ws)), np.nan)
        for i, pe in enumerate(pes):
            for j, w in enumerate(ws):
                sel = (self.pe == pe) & (self.w == w)
                if sel.any():
                    out[i, j] = np.nanmean(values[sel])
        return out
