"""The typed reads of a run's store: what the analysis, the figures and the readers take from it.

Each read gives the written frames only (``frames_written``: a store being written, or one of
format 1 made at its full length, holds no more for a reader), as NumPy arrays of the stored
dtype, and picks a replica, a species or a track by its index where asked (that axis is then
dropped) or keeps the whole axis where not:

    store.c_h()                      # ([replica,] [species,] time, z), every class
    store.c_h(replica=2)             # ([species,] time, z) of replica 2 of a batch
    store.tracks(track=0).position   # (time, xyz) of a solo run's first tracked swimmer

A solo store has no replica axis and a swarm of one species no species axis (the layout of
:mod:`warp_dvm.store`): asking for an index along an axis the store does not have is an error,
not a silent read of another axis.

:class:`StoreReads` is a part of :class:`~warp_dvm.store.RunStore` (a mixin), apart from the
layout and the writes so that a reader sees in one page everything it may read.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Tracks(NamedTuple):
    """The tracked swimmers' frames: ``position`` and ``orientation``, ``([replica,] [species,]
    time, track, xyz)`` [sigma, unit vectors; x and y unwrapped, NaN once a swimmer has left
    through the bottom], ``w``, ``([replica,] [species,] time, track)`` [sigma / tau_G, positive up];
    a track picked by its index drops the track axis."""

    position: np.ndarray
    orientation: np.ndarray
    w: np.ndarray


class StoreReads:
    """The reads of :class:`~warp_dvm.store.RunStore`; they use its ``group``, ``path`` and
    ``frames_written``."""

    # ------------------------------------------------------------------ coordinates
    def time(self) -> np.ndarray:
        """(time,) the written frames' times [tau_G]."""
        return self._frames("time")

    def z(self) -> np.ndarray:
        """(z,) the depth bins' centres [sigma, positive down]."""
        return np.asarray(self.group["z"][...])

    def z_edges(self) -> np.ndarray:
        """(z + 1,) the depth bins' edges [sigma]."""
        return np.asarray(self.group["z_edges"][...])

    @property
    def n_replicas(self) -> int:
        """Replicas of the store: those of a batch, 1 for a solo run."""
        return int(self.group["C_h"].shape[0]) if self.batched else 1

    @property
    def frames_per_chunk(self) -> int:
        """Frames in one chunk along time (one file per chunk: a writer fills whole ones)."""
        arr = self.group["C_h"]
        return int(arr.chunks[list(arr.metadata.dimension_names).index("time")])

    # ------------------------------------------------------------------ frames
    def c_h(self, replica: int | None = None, species: int | None = None) -> np.ndarray:
        """C_h, swimmers per bin / (lx ly dz) [sigma^-3], ``([replica,] [species,] time, z)``."""
        return self._frames("C_h", replica, species)

    def z_star(self, replica: int | None = None, species: int | None = None) -> np.ndarray:
        """The target depth z_*(t) [sigma], ``([replica,] [species,] time)``."""
        return self._frames("z_star", replica, species)

    def n_active(self, replica: int | None = None, species: int | None = None) -> np.ndarray:
        """Swimmers still in the column, ``([replica,] [species,] time)``."""
        return self._frames("n_active", replica, species)

    def p_up_mean(self, replica: int | None = None, species: int | None = None) -> np.ndarray:
        """The mean of up . p over the swimmers in the column, ``([replica,] [species,] time)``."""
        return self._frames("p_up_mean", replica, species)

    def tracks(self, replica: int | None = None, species: int | None = None, track: int | None = None) -> Tracks:
        """The tracked swimmers (:class:`Tracks`), or the one of index ``track``."""
        return Tracks(*(self._frames(f"tracks/{name}", replica, species, track)
                        for name in ("position", "orientation", "w")))

    def organisms(self) -> dict | None:
        """``{"depth", "in_column"}``, ``([replica,] swimmer)``: each organism's time-averaged depth
        over the analysis window [sigma] and its share of the window in the column, where the
        run wrote them (``analysis.profile=organism_mean``), else None."""
        if "organism_depth" not in self.group:
            return None
        return {"depth": np.asarray(self.group["organism_depth"][...]),
                "in_column": np.asarray(self.group["organism_in_column"][...])}

    def _frames(self, name: str, replica: int | None = None, species: int | None = None,
                track: int | None = None) -> np.ndarray:
        """Array ``name``'s written frames, with the replica, species and track picked where given."""
        arr = self.group[name]
        dims = list(arr.metadata.dimension_names)
        picks = {"replica": replica, "species": species, "track": track}
        for dim, value in picks.items():
            if value is not None and dim not in dims:
                raise ValueError(f"{self.path}: {name} has no {dim} axis (dims {', '.join(dims)}), "
                                 f"so no {dim} {value}")
        index = tuple(slice(0, self.frames_written) if dim == "time" else
                      int(picks[dim]) if picks.get(dim) is not None else slice(None) for dim in dims)
        return np.asarray(arr[index])

    # ------------------------------------------------------------------ other readers
    def xarray(self, group: str | None = None):
        """The store's root (or ``group``: ``tracks``) as xarray reads it, lazily, for
        :func:`warp_dvm.dataset.open_run`: not through the consolidated metadata, which a
        running store rewrites at each write of frames."""
        import xarray as xr

        return xr.open_zarr(self.path, group=group, consolidated=False)
