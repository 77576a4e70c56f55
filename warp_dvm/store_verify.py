"""The check of a run's store: is every chunk of the written frames on disk and readable?

A chunk file that is missing reads as the fill value (NaN, -1), silently, so a store that lost
files (a disk fault, a copy cut short) looks whole to a reader; :meth:`StoreVerification.verify`
looks for each chunk that should hold written frames and reads it. ``python -m
warp_dvm.analyze`` runs it; a resume first removes the files of writes that a kill cut short
(:meth:`StoreVerification.remove_partial_files`).

:class:`StoreVerification` is a part of :class:`~warp_dvm.store.RunStore` (a mixin), kept apart
from the layout because it reads the store through zarr's chunk grid and the files on disk,
not through the arrays' meaning.
"""

from __future__ import annotations

import math

import numpy as np

from .store_files import PARTIAL_SUFFIX


class StoreVerification:
    """The checks of :class:`~warp_dvm.store.RunStore`; they use its ``group``, ``path``,
    ``frames_written`` and ``array_names``."""

    def verify(self) -> list[str]:
        """Problems of the written part of the store: missing or unreadable chunks, by array and time.

        Missing chunk files would silently read as the fill value, so each chunk that should hold
        written frames is looked for on disk and read.
        """
        problems = []
        written = self.frames_written
        time_values = None
        try:
            time_values = np.asarray(self.group["time"][:written])
        except Exception:  # noqa: BLE001 - reported below with the rest
            pass
        for name in self.array_names():
            try:
                arr = self.group[name]
                dims = list(arr.metadata.dimension_names or [])
            except Exception as err:  # noqa: BLE001
                problems.append(f"{name}: unreadable metadata ({type(err).__name__})")
                continue
            t_axis = dims.index("time") if "time" in dims else None
            extent = list(arr.shape)
            if t_axis is not None:
                if extent[t_axis] < written:
                    problems.append(f"{name}: {extent[t_axis]} frames, fewer than the {written} written")
                    continue
                extent[t_axis] = written
            if 0 in extent:  # nothing written yet, or no tracks
                continue
            for index in np.ndindex(*[math.ceil(e / c) for e, c in zip(extent, arr.chunks)]):
                key = self.path / name / "c" / "/".join(str(i) for i in index)
                region = tuple(slice(i * c, min((i + 1) * c, e)) for i, c, e in zip(index, arr.chunks, extent))
                issue = None
                if not key.exists():
                    issue = "missing chunk"
                else:
                    try:
                        arr[region]
                    except Exception as err:  # noqa: BLE001 - any decoding failure is corruption
                        issue = f"unreadable chunk ({type(err).__name__})"
                if issue:
                    where = ""
                    if t_axis is not None:
                        frames = region[t_axis]
                        where = f", frames {frames.start}-{frames.stop - 1}"
                        if time_values is not None and len(time_values) >= frames.stop:
                            where += f" (t = {time_values[frames.start]:g} to {time_values[frames.stop - 1]:g})"
                    problems.append(f"{name}: {issue}{where}")
        return problems

    def remove_partial_files(self) -> int:
        """Remove the files of writes that a kill cut short (never renamed into place)."""
        count = 0
        for p in self.path.rglob(f"*{PARTIAL_SUFFIX}"):
            p.unlink(missing_ok=True)
            count += 1
        return count
