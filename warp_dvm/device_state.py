"""The swarm's state on its device, which every part of the engine reads: the kernel parameters
uploaded, the per-slot swimmer data, the double-buffered positions, and the control and flag
arrays that the device and the host share."""

from __future__ import annotations

import numpy as np
import warp as wp

from .control import N_CONTROL, N_FLAGS, NO_STOP, Control
from .flows.base import NoFlowParams
from .light import Environment
from .parameters import ClassParams, EngineParameters, Replicas
from .slots import Swarm
from .step_kernel import engine_kernels


class DeviceSwarm:
    """The arrays of one Simulation on its device (made inside its ``wp.ScopedDevice``)."""

    def __init__(self, config, parameters: EngineParameters, n: int, n_replicas: int):
        self.config, self.parameters = config, parameters
        self.n, self.n_replicas, self.n_slots = n, n_replicas, n * n_replicas
        self.n_species = parameters.n_species
        self.n_classes = n_replicas * self.n_species
        plugins = parameters.plugins
        self.strategy, self.force = parameters.strategy, plugins.force
        one_set = parameters.n_sets == 1
        flow = parameters.flow
        self.kernels = engine_kernels(self.strategy, self.force, one_set, None if flow is None else flow.flow,
                                      several=parameters.per_class, sized=parameters.sized)
        self.model = parameters.model
        self.force_params = plugins.force_params
        self.flow_params = NoFlowParams() if flow is None else flow.device_params(config)
        # the parameter sets: an array always (the static kernels), by value where there is one
        self.environments = wp.array(parameters.environments, dtype=Environment)
        self.strategies = wp.array(parameters.strategy_params, dtype=self.strategy.Params)
        self.environments_arg = parameters.environments[0] if one_set else self.environments
        self.strategies_arg = parameters.strategy_params[0] if one_set else self.strategies
        reps = Replicas()
        reps.classes = wp.array(parameters.class_rows(), dtype=ClassParams)
        reps.species_start = wp.array(parameters.species_start, dtype=int)
        self.replicas = reps
        n_slots = self.n_slots
        # (x, y, z, w_down,i) of each slot (slots.load_position), double-buffered; a list build files
        # the points of one buffer in the hash grid from the other, viewed as n vec3
        self.position_buffers = [wp.zeros(n_slots, dtype=wp.vec4), wp.zeros(n_slots, dtype=wp.vec4)]
        self.current = 0
        self.swarm = self.new_swarm(n_slots, with_lists=True)  # lists of capacity 1 until NeighbourList sizes them
        self.control = wp.array(np.array([0, NO_STOP, NO_STOP, 1, 0, 0, 0], np.int32), dtype=int)
        assert len(Control) == N_CONTROL
        self.control_host = wp.zeros(N_CONTROL, dtype=int, device="cpu", pinned=wp.get_device().is_cuda)
        self.flags = wp.zeros(N_FLAGS, dtype=int)
        self.fault = wp.array(np.array([np.iinfo(np.int64).max], np.int64), dtype=wp.int64)

    def new_swarm(self, n: int, with_lists: bool) -> Swarm:
        """Per-slot arrays; ``with_lists``: also the positions at the last list build and the list
        lengths (which the step reads, interacting or not) and a place-holder list array."""
        s = Swarm()
        s.orientation = wp.zeros(n, dtype=wp.vec3)
        s.image = wp.zeros(n, dtype=wp.vec2i)
        s.swimmer = wp.array(np.arange(n, dtype=np.int32), dtype=int)
        s.budget = wp.zeros(n, dtype=float)
        if with_lists:
            s.position_at_build = wp.zeros(n, dtype=wp.vec4)
            s.neighbour_count = wp.zeros(n, dtype=int)
            s.neighbours = wp.zeros((1, 1), dtype=int)
        else:
            s.position_at_build = s.neighbour_count = s.neighbours = None
        return s

    @property
    def positions(self) -> wp.array:
        """The position buffer that holds the current positions."""
        return self.position_buffers[self.current]

    @property
    def spare(self) -> wp.array:
        """The other position buffer (free between steps)."""
        return self.position_buffers[self.current ^ 1]

    def set_control(self, index: int, value: int) -> None:
        """control[index] = value on the device, in stream order (between groups of steps)."""
        self.control[index:index + 1].fill_(value)

    def read_control(self) -> np.ndarray:
        """Wait for the device and read the control array."""
        wp.copy(self.control_host, self.control)
        wp.synchronize_stream()
        return self.control_host.numpy()

    def arrays(self) -> list:
        s = self.swarm
        return [*self.position_buffers, s.orientation, s.image, s.swimmer, s.budget, s.position_at_build,
                s.neighbour_count, s.neighbours]
