"""The neighbour lists: the hash grid, the per-swimmer lists and budgets, the cell sort and the
growth of a list that overflowed (HOOMD-blue's cell list plus buffer; JAX-MD's ``NeighborList``
value with its own update).

A list holds every partner closer than cutoff + b_i + b_j, b the displacement budgets
(``Swarm.budget``); the step stops a group where a swimmer has moved more than its budget since
the last build, and the lists are rebuilt before the next group, on the device and only where
due, so that the host reads the device once per output frame.
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from . import neighbour_kernels as NK
from .control import Control, Flag
from .hashgrid_layout import check_layout


class NeighbourList:
    """The lists of one Simulation's swarm (``device``: its :class:`~warp_dvm.device_state.DeviceSwarm`)."""

    def __init__(self, device, performance):
        self.device, self.performance = device, performance
        params = device.parameters
        n = device.n_slots
        self.grid_dims = params.grid.dims
        self.nz_full = params.grid.nz_full
        self.capacity = performance.neighbours
        check_layout(wp.get_device())
        self.grid = wp.HashGrid(*self.grid_dims)
        self.grid.reserve(n)
        device.swarm.neighbours = wp.zeros((self.capacity, n), dtype=int)
        device.model.neighbour_capacity = self.capacity
        # the other position buffer, viewed as n vec3, holds the grid's points of a build
        self.grid_points = [wp.array(ptr=spare.ptr, dtype=wp.vec3, shape=(n,), device=spare.device)
                            for spare in device.position_buffers[::-1]]
        self.fast_slots = wp.zeros(1, dtype=int)  # a place-holder unless some swimmer is fast
        self.some_fast = False
        self.sorting = performance.sort_every > 0
        self.scratch = device.new_swarm(n, with_lists=False) if self.sorting else None
        if self.sorting:
            self.sort_keys = wp.zeros(2 * n, dtype=wp.int64)
            self.sort_order = wp.zeros(2 * n, dtype=int)
        self.sorted_at = None
        self.built_at = 0  # the step of the last list build, as last read (or forced)

    # ------------------------------------------------------------------ budgets
    def set_budgets(self) -> None:
        """Each slot's budget from its phenotype (once the phenotypes are drawn), the largest
        budget (how far the fast swimmers look for fast partners), whether any swimmer is fast (a
        budget above the split) and the split in use."""
        d = self.device
        wp.launch(d.kernels.slot_budgets, d.n_slots, inputs=[d.model, d.environments_arg, d.strategies_arg,
                                                              d.replicas, d.swarm, d.positions, d.swarm.budget])
        p = d.model
        p.budget_max = float(d.swarm.budget.numpy().max())
        split = d.parameters.budget_split
        self.some_fast = split < p.budget_max
        # when none is fast, a split just above every budget
        p.budget_split = split if self.some_fast else p.budget_max * (1.0 + 1e-5)
        if self.some_fast:  # the slots of the fast swimmers at the last list build (list_fast_partners)
            self.fast_slots = wp.zeros(d.n_slots, dtype=int)

    # ------------------------------------------------------------------ builds
    def build_grid(self, buffer: int) -> None:
        """File the positions of buffer ``buffer`` in the hash grid (each replica at its own depth),
        or those of the last build where the lists are not due; the other position buffer, viewed
        as n vec3, holds the filed points."""
        d = self.device
        pos, points = d.position_buffers[buffer], self.grid_points[buffer]
        wp.launch(NK.write_grid_points, d.n_slots, inputs=[d.model, d.control, d.swarm, pos, points])
        self.grid.build(points, d.model.grid_width)

    def rebuild(self, buffer: int, forced: bool = True, step: int | None = None) -> None:
        """Rebuild the hash grid, then the lists, from position buffer ``buffer`` (unless
        ``forced`` is off: then only where the device marked them due, ``step_kernel.end_group``).
        The other position buffer, free until the next step, holds first the grid's points, then
        the positions and budgets in the grid's order (for the list build)."""
        d = self.device
        if forced:
            d.set_control(Control.REBUILD, 1)
            if step is not None:
                self.built_at = step
        self.build_grid(buffer)
        pos, spare = d.position_buffers[buffer], d.position_buffers[buffer ^ 1]
        wp.launch(NK.gather_grid_reach, d.n_slots, inputs=[d.model, d.control, self.grid.id, d.swarm, pos, spare])
        wp.launch(NK.build_neighbour_list, d.n_slots,
                  inputs=[d.model, d.control, d.swarm, self.grid.id, pos, spare, d.flags, self.fast_slots])
        if self.some_fast:
            wp.launch(NK.list_fast_partners, d.n_slots,
                      inputs=[d.model, d.control, d.swarm, self.grid.id, pos, spare, d.flags, self.fast_slots])

    def sort_if_due(self, step: int) -> bool:
        """Every ``performance.sort_every`` steps, re-sort the slots into cell order (replica, depth,
        then Z order within a slab; then rebuild). Results do not change: only memory locality."""
        due = self.sorting and (self.sorted_at is None or step - self.sorted_at >= self.performance.sort_every)
        if due:
            d = self.device
            n, cur = d.n_slots, d.current
            pos, spare = d.positions, d.spare
            nx, ny, _ = self.grid_dims
            # the key's fields: the Morton code of x and y, the depth cell, the replica (well within
            # 64 bits for any grid that fits in memory)
            depth_shift = 2 * max(nx - 1, ny - 1, 1).bit_length()
            replica_shift = depth_shift + self.nz_full.bit_length()
            wp.launch(NK.cell_order_keys, n, inputs=[d.model, pos, d.swarm, nx, ny, self.nz_full, depth_shift,
                                                     replica_shift, self.sort_keys, self.sort_order])
            end_bit = replica_shift + max(1, int(d.n_replicas).bit_length())
            wp.utils.radix_sort_pairs(self.sort_keys, self.sort_order, n, end_bit=end_bit)
            wp.launch(NK.gather_swarm, n, inputs=[self.sort_order, pos, d.swarm, spare, self.scratch])
            wp.launch(NK.copy_swarm, n, inputs=[spare, self.scratch, pos, d.swarm])
            self.sorted_at = step
            self.rebuild(cur, step=step)
        return due

    def grow_if_overflowed(self, flags: np.ndarray, step: int) -> bool:
        """After a build that overflowed a list (forces stayed exact: the grid fallback), give the
        lists room and rebuild them; returns whether it did (the captured graphs then hold the old
        arrays and must be dropped)."""
        if not flags[Flag.OVERFLOW]:
            return False
        d = self.device
        counts = d.swarm.neighbour_count.numpy()
        self.capacity = max(2 * self.capacity, int(2 ** math.ceil(math.log2(max(int(counts.max()), 1) * 1.25))))
        d.model.neighbour_capacity = self.capacity
        d.swarm.neighbours = wp.zeros((self.capacity, d.n_slots), dtype=int)
        flags[Flag.OVERFLOW] = 0
        d.flags.assign(flags)
        self.rebuild(d.current, step=step)
        return True

    # ------------------------------------------------------------------ public views
    def counts(self) -> np.ndarray:
        """The length of each swimmer's list at the last build, by swimmer id."""
        d = self.device
        return d.swarm.neighbour_count.numpy()[np.argsort(d.swarm.swimmer.numpy())]

    def partners(self) -> list[set]:
        """Each swimmer's listed partners (swimmer ids), by swimmer id (a check's view: O(N) sets)."""
        d = self.device
        swimmer = d.swarm.swimmer.numpy()
        counts = d.swarm.neighbour_count.numpy()
        lists = d.swarm.neighbours.numpy()
        out = [set() for _ in range(d.n_slots)]
        for s in range(d.n_slots):
            out[swimmer[s]] = {int(swimmer[j]) for j in lists[:min(counts[s], self.capacity), s]}
        return out

    def budgets(self) -> np.ndarray:
        """Each swimmer's displacement budget b_i [sigma], by swimmer id."""
        d = self.device
        return d.swarm.budget.numpy()[np.argsort(d.swarm.swimmer.numpy())]

    def statistics(self) -> dict:
        """List builds so far, the capacity, the longest and mean list at the last build, and how
        many swimmers that build found fast (listed by a pass of their own)."""
        d = self.device
        counts = d.swarm.neighbour_count.numpy()
        return {"list_builds": int(d.flags.numpy()[Flag.LIST_BUILDS]), "neighbour_capacity": self.capacity,
                "longest_list": int(counts.max()), "mean_list": float(counts.mean()),
                "fast_swimmers": int(d.control.numpy()[Control.FAST])}

    def arrays(self) -> list:
        arrays = [self.fast_slots]
        if self.scratch is not None:
            sc = self.scratch
            arrays += [sc.orientation, sc.image, sc.swimmer, sc.budget, self.sort_keys, self.sort_order]
        return arrays

    def grid_bytes(self) -> int:
        """The hash grid's cell ranges (8 bytes a cell); its point cells and ids, and their radix
        sort's double buffers (16 bytes a point)."""
        nx, ny, nz = self.grid_dims
        return 8 * nx * ny * nz + 16 * self.device.n_slots
