"""The two checkpoint slots of a run's store, ``checkpoint/a`` and ``checkpoint/b``.

A checkpoint is the full state of the swarm at one step (positions, periodic images,
orientations, phenotypes), from which a run resumes bit for bit. The slots are written in turn,
and the root attribute ``checkpoint`` names the last complete one: it moves to the new slot only
in the write of the root ``zarr.json`` after the slot is whole, so a kill or a failed write while
a slot is written leaves the other one, and the pointer to it, intact.

:class:`CheckpointSlots` is a part of :class:`~warp_dvm.store.RunStore` (a mixin), kept apart
from the layout of the frames because a resume needs it and a reader of the results does not.
"""

from __future__ import annotations

import numpy as np

from .store_files import CHUNK_BYTES, StoreError, StoreWriteError

#: Parts of the state that a run keeps only where it needs them (the organisms' depth sums of
#: ``analysis.profile=organism_mean``): checkpointed when present.
OPTIONAL_STATE = ("depth_sum", "frames_in_column")


class CheckpointSlots:
    """The checkpoint methods of :class:`~warp_dvm.store.RunStore`; they use its ``group``,
    ``path``, ``config`` and ``_commit`` (the one atomic write of the root attributes)."""

    def write_checkpoint(self, state: dict, frames_written: int, **attrs) -> None:
        """Write the full state into the slot not holding the last checkpoint, then point at it;
        ``attrs`` (the run's bookkeeping at that step) go into the same write as the pointer."""
        last = self.group.attrs.get("checkpoint")
        slot = "b" if last == "a" else "a"
        name = f"checkpoint/{slot}"
        doing = f"the checkpoint of step {int(state['step'])}"
        try:
            cg = self.group.require_group("checkpoint")
            if slot in cg:
                del cg[slot]
            sg = cg.create_group(slot)
            n = len(state["position"])
            unwrapped = state["position"][:, :2] + state["image"] * np.array(
                [self.config.domain.lx, self.config.domain.ly], np.float64)
            optional = [(key, ["swimmer"], state[key]) for key in OPTIONAL_STATE if state.get(key) is not None]
            for key, dims, value in (("position", ["swimmer", "xyz"], state["position"]),
                                     ("image", ["swimmer", "xy"], state["image"]),
                                     ("orientation", ["swimmer", "xyz"], state["orientation"]),
                                     ("w_down", ["swimmer"], state["w_down"]),
                                     ("unwrapped_xy", ["swimmer", "xy"], unwrapped), *optional):
                name = f"checkpoint/{slot}/{key}"
                value = np.asarray(value)
                chunk = (max(1, min(n, CHUNK_BYTES // max(value[0].nbytes, 1))),) + value.shape[1:]
                sg.create_array(key, shape=value.shape, chunks=chunk, dtype=value.dtype,
                                dimension_names=dims)[...] = value
            name = f"checkpoint/{slot}"
            sg.attrs.update({"step": int(state["step"]), "frames_written": int(frames_written), "complete": True})
        except OSError as err:
            raise StoreWriteError(name, doing, err) from err
        self._commit(checkpoint=slot, **attrs)

    def read_checkpoint(self) -> tuple[dict, int] | None:
        """The last complete checkpoint as (state, frames_written), or None."""
        slot = self.group.attrs.get("checkpoint")
        if slot is None:
            return None
        sg = self.group[f"checkpoint/{slot}"]
        if not sg.attrs.get("complete"):
            raise StoreError(f"{self.path}: checkpoint {slot} is incomplete")
        state = {key: np.asarray(sg[key][...]) for key in ("position", "image", "orientation", "w_down",
                                                           *OPTIONAL_STATE) if key in sg}
        state["step"] = int(sg.attrs["step"])
        return state, int(sg.attrs["frames_written"])

    def checkpoint_step(self) -> int | None:
        """The step of the last complete checkpoint, or None."""
        slot = self.group.attrs.get("checkpoint")
        if slot is None:
            return None
        try:
            return int(self.group[f"checkpoint/{slot}"].attrs["step"])
        except (KeyError, OSError):
            return None
