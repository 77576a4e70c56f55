"""The step plan and the graph runner: how ``advance`` turns a span of steps into groups of
steps launched back to back, each a CUDA graph (Warp's CPU graph on the CPU), with the list
rebuilds between them on the device and one host read per span.

A group's steps stop on the device at the step that used up a swimmer's displacement budget
(``step_kernel``); the lists are rebuilt after the group only when that happened
(``control[REBUILD]``). The host plans enough groups for the steps left, from the last interval
between list builds, then reads how far the device got, and plans again if it fell short.
"""

from __future__ import annotations

import logging

import warp as wp

from . import step_kernel as SK
from .control import Control
from .light import DayState

log = logging.getLogger("warp_dvm")

#: Steps per launch group when graphs are off (``performance.graph_steps`` = 0); a fixed size,
#: not tied to the graph_steps default.
UNCAPTURED_GROUP = 50
#: Steps a group runs beyond its expected list rebuild. A step skipped after the stop costs a
#: launch (the group's last also copies the positions, half the time); a group that ends short
#: of its rebuild costs one group more (a graph launch and a grid build), and a host read when
#: it was the last planned.
GROUP_MARGIN = 1
#: The length of a group once it has outlasted the last interval between list builds.
LATE_GROUP = 4


class Stepper:
    """Runs spans of steps of a :class:`~warp_dvm.device_state.DeviceSwarm` (and rebuilds its
    :class:`~warp_dvm.neighbours.NeighbourList`, if any, between groups)."""

    def __init__(self, device, neighbours, graph_steps: int):
        self.device, self.neighbours = device, neighbours
        self.graph_steps = graph_steps
        self.group_max = graph_steps if graph_steps > 0 else UNCAPTURED_GROUP
        # the day of each step of a group, for each parameter set
        self.days = wp.zeros((self.group_max, device.parameters.n_sets), dtype=DayState)
        self.graphs: dict = {}
        self.graphs_launched: set = set()  # keys of graphs instantiated (launched once)
        self.graphs_off = False
        self.step = 0
        self.build_interval = 0  # steps from a list build to the next stop, as last read (0: none yet)

    @property
    def graphs_on(self) -> bool:
        return self.graph_steps > 0 and not self.graphs_off

    # ------------------------------------------------------------------ spans
    def run_to(self, end: int) -> None:
        """Run the steps up to ``end`` (see the module docstring)."""
        self.device.set_control(Control.END, end)
        while self.step < end:
            for k in self.plan_groups(end - self.step):
                self.run_group(k)
            self.read_control()

    def plan_groups(self, left: int) -> list[int]:
        """The lengths of the groups expected to run the ``left`` steps: each runs to its expected
        list rebuild plus GROUP_MARGIN (a skipped step costs a launch); an interval longer than a
        group takes whole groups and then one to its rebuild. Before an interval between rebuilds
        is known, one group at a time."""
        if self.neighbours is None:
            full, rest = divmod(left, self.group_max)
            return [self.group_max] * full + ([rest] if rest else [])
        interval = self.build_interval
        if interval == 0:
            return [min(self.group_max, left)]
        since = self.step - self.neighbours.built_at
        groups, expected = [], 0
        steps = interval - since if since < interval else LATE_GROUP - GROUP_MARGIN
        while expected < left:
            steps = max(min(steps, left - expected), 1)
            k = min(self.group_max, steps + GROUP_MARGIN, left)
            groups.append(k)
            if k < steps:  # a whole group before the expected rebuild; the rest in the next
                expected += k
                steps -= k
            else:
                expected += steps
                steps = interval
        return groups

    def read_control(self) -> None:
        """Wait for the device and read how far it got: the step, the last list build and the
        interval from the build before it to the stop that called for it."""
        control = self.device.read_control()
        self.step = int(control[Control.STEP])
        if self.neighbours is not None:
            self.neighbours.built_at = int(control[Control.BUILT_AT])
        self.build_interval = int(control[Control.INTERVAL])

    def run_group(self, k: int) -> None:
        """Launch k steps (as one graph where graphs serve), then the list rebuild, which the
        device does only when a step stopped the group."""
        self.launch_group(k)
        if self.neighbours is not None:
            self.neighbours.rebuild(self.device.current, forced=False)

    # ------------------------------------------------------------------ launches and graphs
    def launch_group(self, k: int) -> None:
        """Launch k steps, as one graph where graphs serve. Every launch swaps the position buffers."""
        parity = self.device.current
        graph = self.graph(k, parity)
        if graph is not None:
            if (k, parity) in self.graphs_launched:
                wp.capture_launch(graph)
            else:
                try:  # a graph is instantiated at its first launch, which fails before anything runs
                    wp.capture_launch(graph)
                    self.graphs_launched.add((k, parity))
                except RuntimeError as err:
                    self.graphs_failed(err)
                    graph = None
        if graph is None:
            self.launch_steps(k, parity)
        self.device.current ^= k & 1

    def launch_steps(self, k: int, parity: int) -> None:
        """Launch the day table, k steps starting on position buffer ``parity`` and the group's
        end (also what a graph records)."""
        d = self.device
        grid_id = self.neighbours.grid.id if self.neighbours is not None else 0
        wp.launch(SK.day_states, (k, d.parameters.n_sets), inputs=[d.model, d.environments, d.control, self.days])
        step = d.kernels.step
        for offset in range(k):
            cur = parity ^ (offset & 1)
            wp.launch(step, d.n_slots, inputs=[
                d.model, d.environments_arg, d.strategies_arg, d.force_params, d.flow_params, d.swarm, d.replicas,
                grid_id,
                d.control, offset, k, self.days, d.position_buffers[cur], d.position_buffers[cur ^ 1], d.flags,
                d.fault])
        wp.launch(SK.end_group, 1, inputs=[d.control, k])

    def graph(self, k: int, parity: int):
        """The graph of k steps from buffer ``parity`` (captured on first use, instantiated at its
        first launch), or None where graphs are off or failed (steps are then launched one by one).

        Graphs hold step kernels only: the list rebuilds run between them (Warp's hash-grid build
        copies from pageable host memory, which CUDA allows in no conditional node)."""
        if not self.graphs_on:
            return None
        key = (k, parity)
        graph = self.graphs.get(key)
        if graph is None:
            try:
                with wp.ScopedCapture() as capture:
                    self.launch_steps(k, parity)
            except Exception as err:  # noqa: BLE001 - a device or driver without graph support
                self.graphs_failed(err)
                return None
            graph = self.graphs[key] = capture.graph
        return graph

    def prepare_graphs(self) -> int:
        """Capture and instantiate the graph of every group length (1 to ``group_max`` steps, from
        either position buffer) now, with groups that take no step (the span of steps ends where it
        starts: nothing moves, so the grid and the lists stay as they are). Returns how many it made."""
        made = len(self.graphs_launched)
        todo = {(k, b) for k in range(1, self.group_max + 1) for b in (0, 1)} - self.graphs_launched
        if self.graphs_on and todo:
            self.device.set_control(Control.END, self.step)  # every step launched is skipped
        while todo and self.graphs_on:  # (a failed capture turns graphs off)
            # a length not yet launched from the current buffer, else one step to swap buffers
            k = min((k for k, b in todo if b == self.device.current), default=1)
            todo.discard((k, self.device.current))
            self.launch_group(k)
        return len(self.graphs_launched) - made

    def graphs_failed(self, err: Exception) -> None:
        log.warning("graph capture or instantiation failed (%s): stepping without graphs", err)
        self.graphs_off = True
        self.drop_graphs()

    def drop_graphs(self) -> None:
        """Forget every graph (they hold the engine's arrays and parameters by value)."""
        self.graphs.clear()
        self.graphs_launched.clear()

    def statistics(self) -> dict:
        return {"graphs": self.graphs_on, "graphs_captured": len(self.graphs),
                "graphs_launched": len(self.graphs_launched)}
