"""``Simulation``: the swarm on one device, advanced by one fused step kernel per step.

No Hydra, no files, no progress bars here: a plain :class:`~warp_dvm.config.Config` in,
NumPy arrays out.

    sim = Simulation(Config.from_dict({"swarm": {"n": 1000}}))
    sim.advance(10_000)
    z = sim.positions()[0, :, 2]

A Simulation holds one or more independent *replicas* (same box, same N, each with its own Pe,
W and seed, and optionally its own light, niche and strategy parameters). They share every Warp
array and one ``wp.HashGrid`` (each replica filed at its own depth of it), so a whole parameter
sweep advances with one kernel launch per step. Replica r draws the random numbers of its solo
run, and forces are summed in fixed point, so it reproduces that run bit for bit.

The parts, each with one job: :func:`~warp_dvm.parameters.build_parameters` (the kernel
parameters), :class:`~warp_dvm.device_state.DeviceSwarm` (the arrays on the device),
:class:`~warp_dvm.neighbours.NeighbourList`, :class:`~warp_dvm.stepping.Stepper` (the step plan
and the graphs) and :class:`~warp_dvm.observers.FrameRecorder`.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
import warp as wp

from .config import Config, ConfigError
from .control import Control, Flag
from .device_state import DeviceSwarm
from .initial_state import draw_initial_state
from .neighbours import NeighbourList
from .observers import FrameRecorder, Frames, gather_by_swimmer
from .parameters import Replica, build_parameters
from .state import SwarmState
from .stepping import Stepper
from .warp_settings import configure_warp


class NumericalFault(RuntimeError):
    """The state held a NaN or an inf, or a swimmer moved more than the fault distance in a step."""

    def __init__(self, step: int, swimmer: int, replica: int):
        self.step, self.swimmer, self.replica = step, swimmer, replica
        where = f"swimmer {swimmer}" + (f" of replica {replica}" if replica else "")
        super().__init__(f"numerical fault at step {step}, {where}: non-finite state or a step "
                         f"longer than the fault distance (reduce run.dt)")


def resolve_device(device: str) -> str:
    if device == "auto":
        return "cuda" if wp.is_cuda_available() else "cpu"
    if device.startswith("cuda") and not wp.is_cuda_available():
        raise ConfigError("run.device", f"{device!r} requested but no CUDA device is available")
    return device


class Simulation:
    """The swarm, its neighbour lists and its on-device observers.

    Args:
        config: the model and run parameters (validated here).
        replicas: the batch; ``None`` = one replica with the config's Pe, W and seed.
        state: a :class:`SwarmState` (or a mapping of its fields) to start from (resume) instead of
            the initial draw.
        keep_last_good: copy the state on the device at the start of each :meth:`advance`, so
            that after a :class:`NumericalFault` :meth:`last_good_state` returns a good state.

    Arrays by swimmer (:meth:`positions`, :meth:`orientations`, ...) have a leading replica axis,
    as the frames do: ``(replica, n, ...)``, also for a single replica.
    """

    def __init__(self, config: Config, replicas: Sequence[Replica] | None = None, *,
                 state: SwarmState | Mapping | None = None, keep_last_good: bool = False):
        configure_warp()
        self.replicas = tuple(replicas) if replicas else (Replica(config.motility.pe, config.motility.w,
                                                                  config.run.seed),)
        self.parameters = build_parameters(config, self.replicas)  # validates the config and every replica
        self.config = config
        self.device = resolve_device(config.run.device)
        self.n = config.swarm.n
        self.n_replicas = len(self.replicas)
        self.n_slots = self.n * self.n_replicas
        self._keep_last_good = keep_last_good
        self._last_good = None
        with wp.ScopedDevice(self.device):
            # the engine's parts (public, for checks and benchmarks that must see inside)
            d = self.device_state = DeviceSwarm(config, self.parameters, self.n, self.n_replicas)
            self.neighbours = NeighbourList(d, config.performance) if self.parameters.interacting else None
            self.stepper = Stepper(d, self.neighbours, config.performance.graph_steps)
            if state is None:
                draw_initial_state(d, self.neighbours)
            else:
                self._load_state(SwarmState.from_mapping(state))
            o = config.output
            self.recorder = FrameRecorder(d, o.bins, o.tracks, config.performance.frames_on_device, config.domain.lz)
            if self.neighbours is not None:
                self.neighbours.set_budgets()
                if not self.neighbours.sort_if_due(self.step):
                    self.neighbours.rebuild(d.current, step=self.step)
            if self.step % o.every == 0:
                self.recorder.record(self.step)
            if state is not None and self.recorder.organisms:
                # after the frame of the resumed step: the state's sums already hold it
                self._restore_organisms(self._loaded_organisms)

    @property
    def n_species(self) -> int:
        """Species per replica (1 without ``swarm.species``); the frames' leading axis is replica x
        species (``Frames.by_species``)."""
        return self.parameters.n_species

    def species_of(self) -> np.ndarray:
        """(n,) the species of each swimmer of a replica, by its local id."""
        return np.repeat(np.arange(self.n_species), np.diff(self.parameters.species_start))

    # ------------------------------------------------------------------ stepping
    @property
    def step(self) -> int:
        """Steps taken."""
        return self.stepper.step

    @property
    def time(self) -> float:
        """Simulated time t = step dt [tau_G]."""
        return self.step * self.config.run.dt

    def advance(self, steps: int) -> "Simulation":
        """Advance ``steps`` steps, recording an output frame every ``output.every`` steps."""
        if steps < 0:
            raise ValueError("steps must be >= 0")
        every = self.config.output.every
        target = self.step + steps
        with wp.ScopedDevice(self.device):
            if self._keep_last_good:
                self._save_last_good()
            while self.step < target:
                if self.neighbours is not None:
                    self.neighbours.sort_if_due(self.step)
                self.stepper.run_to(min(target, (self.step // every + 1) * every))
                if self.step % every == 0:
                    self.recorder.record(self.step)
            self._check_flags()
        return self

    def prepare_graphs(self) -> int:
        """Capture the graph of every group length now (1 to ``performance.graph_steps`` steps,
        from either position buffer), instead of the first time each length comes up while
        stepping: up to 2 x graph_steps graphs, each captured and instantiated once, which would
        otherwise fall in the first thousands of steps. The groups launched to instantiate them
        take no step, and the results do not change by a bit. Returns how many graphs it made (0
        where steps run without graphs)."""
        with wp.ScopedDevice(self.device):
            return self.stepper.prepare_graphs()

    def frames(self) -> Frames:
        """The output frames recorded since the last call (the initial state is frame 0)."""
        with wp.ScopedDevice(self.device):
            return self.recorder.frames()

    # ------------------------------------------------------------------ the state
    def positions(self, unwrapped: bool = False) -> np.ndarray:
        """Positions, (replica, n, 3); x and y unwrapped on request."""
        return self._by_replica(self._by_swimmer()["unwrapped" if unwrapped else "wrapped"])

    def orientations(self) -> np.ndarray:
        """Orientations p, (replica, n, 3)."""
        return self._by_replica(self._by_swimmer()["orientation"])

    def active(self) -> np.ndarray:
        """(replica, n): True for swimmers still in the column, False for those that left through the bottom."""
        return self._by_replica(self._by_swimmer()["unwrapped"][:, 2] <= self.config.domain.lz)

    def w_down(self) -> np.ndarray:
        """The phenotypes w_down,i, (replica, n)."""
        return self._by_replica(self._by_swimmer()["w_down"])

    def forces(self) -> np.ndarray:
        """The pair force on each swimmer at the current positions, as the step kernel sums it, (replica, n, 3)."""
        d = self.device_state
        with wp.ScopedDevice(self.device):
            if self.neighbours is not None:
                out = wp.zeros(self.n_slots, dtype=wp.vec3)
                wp.launch(d.kernels.forces_by_swimmer, self.n_slots, inputs=[
                    d.model, d.force_params, d.swarm, d.replicas, self.neighbours.grid.id, d.control, d.positions,
                    out])
                return self._by_replica(out.numpy())
        return self._by_replica(np.zeros((self.n_slots, 3), np.float32))

    def state(self) -> SwarmState:
        """The full state by swimmer, enough to continue the run bit for bit."""
        s = self.device_state.swarm
        return self._state_by_swimmer(self.step, s.swimmer, {
            "position": self.device_state.positions, "image": s.image, "orientation": s.orientation},
            self._organism_arrays())

    def last_good_state(self) -> SwarmState:
        """The state at the start of the last :meth:`advance` (needs ``keep_last_good``)."""
        if not self._keep_last_good:
            raise RuntimeError("Simulation was made without keep_last_good=True")
        saved = dict(self._last_good)
        by_swimmer = {key: saved.pop(key) for key in ("depth_sum", "frames_in_column") if key in saved}
        return self._state_by_swimmer(self._last_good_step, saved.pop("swimmer"), saved, by_swimmer)

    def organism_depths(self) -> dict:
        """Each organism's time-averaged depth over the output frames of its analysis window so
        far (``depth``, (replica, n); NaN for one never in the column then) and the share of those
        frames it spent in the column (``in_column``): what n(z) is the histogram of under
        ``analysis.profile=organism_mean``. Raises ValueError where no class reads n(z) so (the
        sums are then not kept)."""
        if not self.recorder.organisms:
            raise ValueError("no class has analysis.profile=organism_mean: the organisms' depths are not recorded")
        with wp.ScopedDevice(self.device):
            total = self.recorder.depth_sum.numpy()
            frames = self.recorder.frames_in_column.numpy()
        per_class = self.recorder.window_frames(self.step)
        classes = (np.arange(self.n_replicas)[:, None] * self.n_species + self.species_of()[None, :]).reshape(-1)
        window = per_class[classes]
        with np.errstate(invalid="ignore", divide="ignore"):
            depth = np.where(frames > 0, total / np.maximum(frames, 1), np.nan)
            share = np.where(window > 0, frames / np.maximum(window, 1), np.nan)
        return {"depth": self._by_replica(depth), "in_column": self._by_replica(share)}

    def _organism_arrays(self) -> dict:
        """The organisms' depth sums (by swimmer id already), where they are kept."""
        if not self.recorder.organisms:
            return {}
        with wp.ScopedDevice(self.device):
            return {"depth_sum": self.recorder.depth_sum.numpy(),
                    "frames_in_column": self.recorder.frames_in_column.numpy()}

    # ------------------------------------------------------------------ engine views
    @property
    def device_name(self) -> str:
        """The device and its name, e.g. ``cuda:0 (NVIDIA H100 80GB HBM3)``."""
        return f"{self.device} ({wp.get_device(self.device).name})"

    @property
    def neighbour_capacity(self) -> int:
        return self.neighbours.capacity if self.neighbours is not None else 0

    def rebuild_count(self) -> int:
        """Neighbour-list builds so far."""
        return int(self.device_state.flags.numpy()[Flag.LIST_BUILDS])

    def engine_statistics(self) -> dict:
        """Whether steps run in captured graphs, the graphs made, list builds so far, the list
        capacity, the longest and mean list at the last build, and how many swimmers that build
        found fast (a displacement budget above ``performance.budget_split``: listed by a pass of
        their own)."""
        lists = (self.neighbours.statistics() if self.neighbours is not None else
                 {"list_builds": 0, "neighbour_capacity": 0, "longest_list": 0, "mean_list": 0.0,
                  "fast_swimmers": 0})
        return {**self.stepper.statistics(), **lists}

    def memory_bytes(self) -> int:
        """Device memory held by the swarm's arrays and its neighbour structures (the output frames'
        buffers, per replica, are not counted)."""
        arrays = self.device_state.arrays()
        if self.neighbours is not None:
            arrays += self.neighbours.arrays()
        total = sum(a.capacity for a in arrays)
        if self.neighbours is not None:
            total += self.neighbours.grid_bytes()
        return total

    def sample_strategy(self, steps, z, w_down, replica: int = 0, species: int = 0) -> dict:
        """The strategy's velocity ``w`` (positive up), its top speed ``top``, the target depth
        ``z_star`` and dI/dt ``rate`` at samples (step, z, w_down), in the parameter set of species
        ``species`` of replica ``replica``, computed by the same device functions as the step's."""
        d = self.device_state
        k = len(steps)
        s = int(self.parameters.parameter_set[replica * self.parameters.n_species + species])
        with wp.ScopedDevice(self.device):
            out = {name: wp.zeros(k, dtype=float) for name in ("w", "top", "z_star", "rate")}
            wp.launch(d.kernels.sample_strategy, k, inputs=[
                self.config.run.dt, self.parameters.environments[s], self.parameters.strategy_params[s],
                wp.array(np.asarray(steps, np.int32), dtype=int), wp.array(np.asarray(z, np.float32), dtype=float),
                wp.array(np.asarray(w_down, np.float32), dtype=float), *out.values()])
            return {name: a.numpy().astype(np.float64) for name, a in out.items()}

    def sample_flow(self, points, t: float = 0.0) -> dict:
        """The background flow at ``points`` (k, 3) [sigma] and time ``t`` [tau_G], computed by the
        same device function as the step's: ``velocity`` (k, 3), ``vorticity`` (k, 3) and
        ``strain_rate`` (k, 3, 3). Raises ValueError in still water (``flow.kind=none``)."""
        d = self.device_state
        if not d.kernels.flowing:
            raise ValueError("flow.kind=none: there is no flow to sample")
        k = len(points)
        with wp.ScopedDevice(self.device):
            out = {"velocity": wp.zeros(k, dtype=wp.vec3), "vorticity": wp.zeros(k, dtype=wp.vec3),
                   "strain_rate": wp.zeros(k, dtype=wp.mat33)}
            wp.launch(d.kernels.sample_flow, k, inputs=[
                d.flow_params, float(t), wp.array(np.asarray(points, np.float32), dtype=wp.vec3), *out.values()])
            return {name: a.numpy().astype(np.float64) for name, a in out.items()}

    # ------------------------------------------------------------------ helpers
    def _load_state(self, state: SwarmState) -> None:
        if state.n_swimmers != self.n_slots:
            raise ValueError(f"the state holds {state.n_swimmers} swimmers, expected {self.n_slots}")
        d = self.device_state
        self.stepper.step = state.step
        d.positions.assign(np.concatenate([state.position, state.w_down[:, None]], axis=1))
        d.swarm.image.assign(state.image)
        d.swarm.orientation.assign(state.orientation)
        d.set_control(Control.STEP, state.step)
        self._loaded_organisms = state

    def _restore_organisms(self, state: SwarmState) -> None:
        """The organisms' depth sums of a state resumed from; a state without them (saved by a
        run that kept none) can resume only before the analysis window opens."""
        if state.depth_sum is None:
            if self.recorder.window_frames(state.step - 1).any():
                raise ValueError("the state holds no organisms' depth sums, and the analysis window "
                                 "(analysis.profile=organism_mean) began before its step")
            return
        self.recorder.depth_sum.assign(state.depth_sum)
        self.recorder.frames_in_column.assign(state.frames_in_column)

    def _state_by_swimmer(self, step: int, swimmer: wp.array, arrays: dict, by_swimmer: dict | None = None
                          ) -> SwarmState:
        """``arrays`` (by slot) copied to the host in swimmer order, with the step, and
        ``by_swimmer`` (already in swimmer order); the slots' (x, y, z, w_down,i) become
        ``position`` and ``w_down``."""
        with wp.ScopedDevice(self.device):
            slots = np.empty(self.n_slots, np.int64)
            slots[swimmer.numpy()] = np.arange(self.n_slots)
            ordered = {key: a.numpy()[slots] for key, a in arrays.items()}
            ordered.update({key: a.numpy() if isinstance(a, wp.array) else a for key, a in (by_swimmer or {}).items()})
        position = ordered.pop("position")
        return SwarmState(step=step, position=position[:, :3].copy(), w_down=position[:, 3].copy(), **ordered)

    def _check_flags(self) -> None:
        d = self.device_state
        flags = d.flags.numpy()
        if flags[Flag.FAULT]:
            key = int(d.fault.numpy()[0])
            step, swimmer = key >> 32, key & 0xFFFFFFFF
            raise NumericalFault(step, swimmer % self.n, swimmer // self.n)
        if self.neighbours is not None and self.neighbours.grow_if_overflowed(flags, self.step):
            self.stepper.drop_graphs()  # they hold the old list arrays

    def _save_last_good(self) -> None:
        d = self.device_state
        if self._last_good is None:
            n = self.n_slots
            self._last_good = {"position": wp.zeros(n, dtype=wp.vec4), "image": wp.zeros(n, dtype=wp.vec2i),
                               "orientation": wp.zeros(n, dtype=wp.vec3), "swimmer": wp.zeros(n, dtype=int)}
            if self.recorder.organisms:
                self._last_good.update(depth_sum=wp.zeros(n, dtype=wp.float64), frames_in_column=wp.zeros(n, dtype=int))
        s = d.swarm
        for key, src in (("position", d.positions), ("image", s.image), ("orientation", s.orientation),
                         ("swimmer", s.swimmer)):
            wp.copy(self._last_good[key], src)
        if self.recorder.organisms:
            wp.copy(self._last_good["depth_sum"], self.recorder.depth_sum)
            wp.copy(self._last_good["frames_in_column"], self.recorder.frames_in_column)
        self._last_good_step = self.step

    def _by_swimmer(self) -> dict:
        d, n = self.device_state, self.n_slots
        with wp.ScopedDevice(self.device):
            out = {"wrapped": wp.zeros(n, dtype=wp.vec3), "unwrapped": wp.zeros(n, dtype=wp.vec3),
                   "orientation": wp.zeros(n, dtype=wp.vec3), "w_down": wp.zeros(n, dtype=float)}
            wp.launch(gather_by_swimmer, n, inputs=[d.swarm, d.positions, self.config.domain.lx,
                                                    self.config.domain.ly, out["wrapped"], out["unwrapped"],
                                                    out["orientation"], out["w_down"]])
            return {k: v.numpy() for k, v in out.items()}

    def _by_replica(self, a: np.ndarray) -> np.ndarray:
        return a.reshape(self.n_replicas, self.n, *a.shape[1:])
