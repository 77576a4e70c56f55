"""The full state of a swarm, by swimmer: enough to continue a run bit for bit."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Optional

import numpy as np


@dataclass(eq=False)
class SwarmState(Mapping):
    """The state at ``step``, every array by global swimmer id (replica r's swimmers are
    r n to (r + 1) n - 1). It also reads as a mapping of its fields (``state["position"]``), the
    form a checkpoint is stored in.

    ``position`` is wrapped into the box and ``image`` counts the periodic images crossed, so
    ``position + image * (lx, ly)`` is the unwrapped position (:meth:`unwrapped`).
    """

    step: int
    position: np.ndarray  # (swimmer, 3) float32, wrapped into the box
    image: np.ndarray  # (swimmer, 2) int32
    orientation: np.ndarray  # (swimmer, 3) float32, unit p
    w_down: np.ndarray  # (swimmer,) float32, the phenotypes w_down,i
    #: Where the analysis reads n(z) from each organism's time-averaged depth
    #: (``analysis.profile=organism_mean``): each swimmer's summed depth over the output frames
    #: of the window so far in which it was in the column, and how many those were; None otherwise.
    depth_sum: Optional[np.ndarray] = None  # (swimmer,) float64
    frames_in_column: Optional[np.ndarray] = None  # (swimmer,) int32

    @classmethod
    def from_mapping(cls, data: Mapping) -> "SwarmState":
        """A state from a mapping of its fields (a checkpoint read back), checked for shape."""
        if isinstance(data, cls):
            return data
        missing = [name for name in cls.REQUIRED if name not in data]
        if missing:
            raise ValueError(f"a state needs {', '.join(missing)}")
        optional = {name: np.asarray(data[name], kind) for name, kind in (("depth_sum", np.float64),
                                                                          ("frames_in_column", np.int32))
                    if data.get(name) is not None}
        state = cls(step=int(data["step"]), position=np.asarray(data["position"], np.float32),
                    image=np.asarray(data["image"], np.int32), orientation=np.asarray(data["orientation"], np.float32),
                    w_down=np.asarray(data["w_down"], np.float32), **optional)
        n = len(state.position)
        for name in state._names()[2:]:
            if len(getattr(state, name)) != n:
                raise ValueError(f"state[{name!r}] holds {len(getattr(state, name))} swimmers, position {n}")
        return state

    @property
    def n_swimmers(self) -> int:
        return len(self.position)

    def unwrapped(self, lx: float, ly: float) -> np.ndarray:
        """Positions with x and y unwrapped (float64)."""
        out = self.position.astype(np.float64)
        out[:, :2] += self.image * np.array([lx, ly])
        return out

    # the mapping view (equality stays identity: the fields are arrays)
    __eq__ = object.__eq__
    __hash__ = object.__hash__

    def __getitem__(self, key: str):
        if key not in self._names():
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self):
        return iter(self._names())

    def __len__(self) -> int:
        return len(self._names())

    #: The fields every state has (the others are present where recorded).
    REQUIRED = ("step", "position", "image", "orientation", "w_down")

    def _names(self) -> tuple:
        return tuple(f.name for f in fields(self) if f.name in self.REQUIRED or getattr(self, f.name) is not None)
