"""``Simulation``: the swarm on one device, advanced by one fused step kernel per step.

No Hydra, no files, no progress bars here: a plain :class:`~warp_dvm.config.Config` in,
NumPy arrays out.

    sim = Simulation(Config.from_dict({"swarm": {"n": 1000}}))
    sim.advance(10_000)
    z = sim.positions()[:, 2]

A Simulation holds one or more independent *replicas* (same box, same N, each with its own
Pe, W and seed). They share every Warp array and one ``wp.HashGrid`` (each replica filed at
its own depth of it), so a whole parameter sweep advances with one kernel launch per step.
Replica r draws the random numbers of its solo run, and forces are summed in fixed point, so it
reproduces that run bit for bit.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import warp as wp

from . import kernels as K
from .config import BRANCH_RULES, I_STAR_REFERENCES, SIGMA, SURFACE_RULES, TARGET_RULES, WCA_CUTOFF, Config, ConfigError
from .interaction import grid_cells

log = logging.getLogger("warp_dvm")

#: Rounds of redraws allowed before a swarm is declared too dense to place.
MAX_PLACEMENT_ROUNDS = 200
#: Consecutive slots one observer thread sums before its atomics.
OBSERVE_SLOTS_PER_THREAD = 64

#: Steps per launch group when graphs are off (``performance.graph_steps`` = 0); a fixed size,
#: not tied to the graph_steps default.
UNCAPTURED_GROUP = 50
#: Steps a group runs beyond its expected list rebuild. A step skipped after the stop costs a
#: launch (the group's last also copies the positions, half the time); a group that ends short
#: of its rebuild costs one group more (a graph launch and a grid build), and a host read when
#: it was the last planned. At N = 1e4 in the layer, 1000 steps launch 1070 steps in 64 groups
#: (a margin of 2 launched ~50 more).
GROUP_MARGIN = 1
#: The length of a group once it has outlasted the last interval between list builds.
LATE_GROUP = 4


@dataclass(frozen=True)
class Replica:
    """One member of a batch: its Peclet number, asymmetry W and seed."""

    pe: float
    w: float
    seed: int


class NumericalFault(RuntimeError):
    """The state held a NaN or an inf, or a swimmer moved more than the fault distance in a step."""

    def __init__(self, step: int, swimmer: int, replica: int):
        self.step, self.swimmer, self.replica = step, swimmer, replica
        where = f"swimmer {swimmer}" + (f" of replica {replica}" if replica else "")
        super().__init__(f"numerical fault at step {step}, {where}: non-finite state or a step "
                         f"longer than the fault distance (reduce run.dt)")


@dataclass
class Frames:
    """Output frames recorded on the device, copied to the host. Leading axis: replica."""

    step: np.ndarray  # (frame,)
    z_star: np.ndarray  # (frame,)
    counts: np.ndarray  # (replica, frame, bin) swimmers per depth bin
    n_active: np.ndarray  # (replica, frame)
    p_up_mean: np.ndarray  # (replica, frame)
    track_position: np.ndarray  # (replica, frame, track, 3), x and y unwrapped, NaN once exited
    track_orientation: np.ndarray  # (replica, frame, track, 3)
    track_w: np.ndarray  # (replica, frame, track) strategy velocity w, positive up

    def __len__(self) -> int:
        return len(self.step)

    def c_h(self, lx: float, ly: float, lz: float) -> np.ndarray:
        """C_h(z, t), the horizontally averaged concentration: swimmers per depth bin / (lx ly dz), sigma^-3."""
        return self.counts / (lx * ly * lz / self.counts.shape[-1])

    @staticmethod
    def concatenate(parts: Sequence["Frames"]) -> "Frames":
        fields = [f.name for f in dataclasses.fields(Frames)]
        axis = {"step": 0, "z_star": 0}
        return Frames(**{name: np.concatenate([getattr(p, name) for p in parts], axis=axis.get(name, 1))
                         for name in fields})


def resolve_device(device: str) -> str:
    if device == "auto":
        return "cuda" if wp.is_cuda_available() else "cpu"
    if device.startswith("cuda") and not wp.is_cuda_available():
        raise ConfigError("run.device", f"{device!r} requested but no CUDA device is available")
    return device


class Simulation:
    """The swarm, its neighbour structures and its on-device observers.

    Args:
        config: the model and run parameters (validated here).
        replicas: the batch; ``None`` = one replica with the config's Pe, W and seed.
        state: a state from :meth:`state` to start from (resume) instead of the initial draw.
        keep_last_good: copy the state on the device at the start of each :meth:`advance`, so
            that after a :class:`NumericalFault` :meth:`last_good_state` returns a good state.
    """

    def __init__(self, config: Config, replicas: Sequence[Replica] | None = None, *,
                 state: dict | None = None, keep_last_good: bool = False):
        config.validate()
        self.config = config
        self.replicas = tuple(replicas) if replicas else (Replica(config.motility.pe, config.motility.w,
                                                                  config.run.seed),)
        for r, rep in enumerate(self.replicas):
            try:
                config.replace(**{"motility.pe": rep.pe, "motility.w": rep.w, "run.seed": rep.seed}).validate()
            except ConfigError as err:
                raise ConfigError(f"replicas[{r}].{err.key}", err.message) from None
        self.device = resolve_device(config.run.device)
        self.n = config.swarm.n
        self.n_replicas = len(self.replicas)
        self.n_slots = self.n * self.n_replicas
        self.step = 0
        self._keep_last_good = keep_last_good
        self._graphs: dict = {}
        self._graphs_launched: set = set()  # keys of graphs instantiated (launched once)
        self._graphs_off = False
        with wp.ScopedDevice(self.device):
            self._allocate()
            if state is None:
                self._draw_initial_state()
            else:
                self._load_state(state)
            self._frame_parts: list[Frames] = []
            if self._interacting:
                self._set_budgets()
                if not self._sort_if_due():
                    self._rebuild_lists(self._current)
            if self.step % config.output.every == 0:
                self._observe()

    # ------------------------------------------------------------------ public API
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
                if self._interacting:
                    self._sort_if_due()
                self._run_to(min(target, (self.step // every + 1) * every))
                if self.step % every == 0:
                    self._observe()
            self._check_flags()
        return self

    def prepare_graphs(self) -> int:
        """Capture the graph of every group length now (1 to ``performance.graph_steps`` steps,
        from either position buffer), instead of the first time each length comes up while
        stepping: up to 2 x graph_steps graphs, each captured and instantiated once, which would
        otherwise fall in the first thousands of steps (about half a millisecond each on an H100,
        as much as 30 steps of 10^4 swimmers). The groups launched to instantiate them take no
        step (the span of steps ends where it starts; nothing moves, so the grid and the lists
        stay as they are), and the results do not change by a bit. Returns how many graphs it
        made (0 where steps run without graphs)."""
        made = len(self._graphs_launched)
        todo = {(k, b) for k in range(1, self._group_max + 1) for b in (0, 1)} - self._graphs_launched
        with wp.ScopedDevice(self.device):
            if self._graphs_on and todo:
                self._set_control(K.CONTROL_END, self.step)  # every step launched is skipped
            while todo and self._graphs_on:  # (a failed capture turns graphs off)
                # a length not yet launched from the current buffer, else one step to swap buffers
                k = min((k for k, b in todo if b == self._current), default=1)
                todo.discard((k, self._current))
                self._launch_group(k)
        return len(self._graphs_launched) - made

    def frames(self) -> Frames:
        """The output frames recorded since the last call (the initial state is frame 0)."""
        with wp.ScopedDevice(self.device):
            self._download_frames()
        parts, self._frame_parts = self._frame_parts, []
        if not parts:
            return self._empty_frames()
        return Frames.concatenate(parts)

    def positions(self, unwrapped: bool = False) -> np.ndarray:
        """Positions by swimmer, (n, 3), or (replica, n, 3) for a batch; x, y unwrapped on request."""
        return self._shape(self._by_swimmer()["unwrapped" if unwrapped else "wrapped"])

    def orientations(self) -> np.ndarray:
        """Orientations p by swimmer, (n, 3) or (replica, n, 3)."""
        return self._shape(self._by_swimmer()["orientation"])

    def active(self) -> np.ndarray:
        """True for swimmers still in the column, False for those that left through the bottom."""
        return self._shape(self._by_swimmer()["unwrapped"][:, 2] <= self.config.domain.lz)

    def w_down(self) -> np.ndarray:
        """The phenotypes w_down,i by swimmer."""
        return self._shape(self._by_swimmer()["w_down"])

    def forces(self) -> np.ndarray:
        """The WCA force on each swimmer at the current positions, as the step kernel sums it."""
        with wp.ScopedDevice(self.device):
            if self._interacting:
                out = wp.zeros(self.n_slots, dtype=wp.vec3)
                wp.launch(K.forces_by_swimmer, self.n_slots, inputs=[
                    self._params, self._swarm, self._grid.id, self._positions[self._current], out])
                return self._shape(out.numpy())
        return self._shape(np.zeros((self.n_slots, 3), np.float32))

    def state(self) -> dict:
        """The full state by swimmer, enough to continue the run bit for bit.

        ``position`` is wrapped into the box and ``image`` counts the periodic images crossed,
        so ``position + image * (lx, ly)`` is the unwrapped position.
        """
        s = self._swarm
        return self._state_by_swimmer(self.step, s.swimmer, {
            "position": self._positions[self._current], "image": s.image, "orientation": s.orientation})

    def last_good_state(self) -> dict:
        """The state at the start of the last :meth:`advance` (needs ``keep_last_good``)."""
        if not self._keep_last_good:
            raise RuntimeError("Simulation was made without keep_last_good=True")
        saved = dict(self._last_good)
        return self._state_by_swimmer(self._last_good_step, saved.pop("swimmer"), saved)

    def _state_by_swimmer(self, step: int, swimmer: wp.array, arrays: dict) -> dict:
        """``arrays`` (by slot) copied to the host in swimmer order, with the step; the slots'
        (x, y, z, w_down,i) become ``position`` and ``w_down``."""
        with wp.ScopedDevice(self.device):
            slots = np.empty(self.n_slots, np.int64)
            slots[swimmer.numpy()] = np.arange(self.n_slots)
            state = {"step": step, **{key: a.numpy()[slots] for key, a in arrays.items()}}
        state["w_down"] = state["position"][:, 3].copy()
        state["position"] = state["position"][:, :3].copy()
        return state

    @property
    def device_name(self) -> str:
        """The device and its name, e.g. ``cuda:0 (NVIDIA H100 80GB HBM3)``."""
        return f"{self.device} ({wp.get_device(self.device).name})"

    @property
    def neighbour_capacity(self) -> int:
        return self._capacity

    def rebuild_count(self) -> int:
        """Neighbour-list builds so far."""
        return int(self._flags.numpy()[K.COUNT_LIST_BUILDS])

    def engine_statistics(self) -> dict:
        """The engine's state: whether steps run in captured graphs, list builds so far, the
        list capacity, the longest and mean list at the last build, and how many swimmers that
        build found fast (a displacement budget above ``performance.budget_split``: listed by a
        pass of their own)."""
        counts = self._swarm.neighbour_count.numpy() if self._interacting else np.zeros(1)
        fast = int(self._control.numpy()[K.CONTROL_FAST]) if self._interacting else 0
        return {"graphs": self._graphs_on, "list_builds": self.rebuild_count(), "neighbour_capacity": self._capacity,
                "longest_list": int(counts.max()), "mean_list": float(counts.mean()), "fast_swimmers": fast}

    def memory_bytes(self) -> int:
        """Device memory held by the swarm's arrays and its neighbour structures."""
        total = sum(a.capacity for a in self._arrays())
        if self._interacting:
            cells = self._grid_dims[0] * self._grid_dims[1] * self._grid_dims[2]
            # the grid's cell ranges; its point cells and ids, and their radix-sort double buffers
            total += 8 * cells + 16 * self.n_slots
        return total

    # ------------------------------------------------------------------ set-up
    def _allocate(self) -> None:
        cfg, n = self.config, self.n_slots
        pf = cfg.performance
        self._interacting = cfg.interaction.enabled and cfg.interaction.epsilon > 0
        budget = 0.5 * pf.skin  # of a swimmer of the reference speed
        budget_cap = pf.budget_cap * budget
        budget_split = min(pf.budget_split, pf.budget_cap) * budget  # at the cap or above: none is fast
        # the query radius of a reference swimmer for its partners that are not fast: 27 cells
        cell = WCA_CUTOFF + budget + budget_split
        nx = grid_cells(cfg.domain.lx, cell)
        ny = grid_cells(cfg.domain.ly, cell)
        park_depth = cfg.domain.lz + 3.0 * cell
        # cells of one replica's column, from the surface to below the park depth
        self._nz_full = int(math.ceil(park_depth / cell)) + 3
        # cell ranges cost 8 bytes a cell: beyond ~4 cells a swimmer, let z alias (a cell then
        # also holds swimmers of other depths or replicas, which the queries reject). Replica r
        # is filed r * offset cells deeper: whole columns apart when they fit, else with their
        # surfaces spread evenly over the grid's depth (replicas then share cells, at a cost in
        # speed only, where one's swimmers lie offset cells below another's).
        n_replicas = self.n_replicas
        nz = max(3, min(self._nz_full * n_replicas, max(4 * n, 1 << 16) // (nx * ny)))
        offset_cells = self._nz_full if nz >= self._nz_full * n_replicas else max(1, nz // n_replicas)
        self._grid_dims = (nx, ny, nz)
        self._capacity = pf.neighbours

        p = K.ModelParams()
        p.lx, p.ly, p.lz = cfg.domain.lx, cfg.domain.ly, cfg.domain.lz
        p.park_depth = park_depth
        p.dt = cfg.run.dt
        p.u0 = cfg.motility.u0
        p.w_up = cfg.w_up
        p.gamma_t = cfg.interaction.gamma_t
        p.gyrotactic_rate = 0.0 if cfg.motility.tau_g is None else 1.0 / cfg.motility.tau_g
        p.translational_amplitude = math.sqrt(2.0 * cfg.motility.d_t * cfg.run.dt)
        li = cfg.light
        p.light_on = int(li.enabled)
        p.i0, p.k_d, p.tau_day, p.phase, p.tau0, p.b, p.i_star = (
            li.i0, cfg.k_d, li.tau_day, li.phase, li.tau0, li.b, li.i_star)
        p.i_star_relative_to = I_STAR_REFERENCES.index(li.i_star_relative_to)
        st = cfg.strategy
        p.strategy_on = int(st.enabled)
        p.h, p.sensitivity, p.rheobase = st.h, st.l, st.r
        p.target_rule = TARGET_RULES.index(st.target)
        p.branch_rule = BRANCH_RULES.index(st.branch)
        p.surface_rule = SURFACE_RULES.index(st.surface)
        p.interaction_on = int(self._interacting)
        p.epsilon = cfg.interaction.epsilon
        p.cutoff = WCA_CUTOFF
        p.cutoff2 = WCA_CUTOFF**2
        reference_speed = cfg.motility.u0 + (cfg.w_up if st.enabled else 0.0)  # top speed at w_down = 0
        p.budget_per_speed = budget / reference_speed
        p.budget_cap = budget_cap
        p.budget_max = p.budget_split = budget  # set from the phenotypes once they are drawn
        self._budget_split = budget_split  # as set [sigma]; params.budget_split is the one in use
        self._some_fast = False  # until the phenotypes are drawn (_set_budgets)
        self._fast_slots = wp.zeros(1, dtype=int)  # a place-holder unless some swimmer is fast
        p.grid_width = cell
        p.replica_offset = offset_cells * cell
        # float32 grid coordinates reach the deepest replica's park depth in z and lx, ly in x, y
        largest = max((n_replicas - 1) * p.replica_offset + park_depth + cell, cfg.domain.lx, cfg.domain.ly)
        p.grid_rounding = float(4.0 * np.spacing(np.float32(largest)))
        p.grid_scale_x = cell / (cfg.domain.lx / nx)
        p.grid_scale_y = cell / (cfg.domain.ly / ny)
        p.neighbour_capacity = self._capacity
        p.n_per_replica = self.n
        p.fault_distance = SIGMA
        self._params = p

        # (x, y, z, w_down,i) of each slot (kernels.load_position), double-buffered; a list
        # build files the points of one buffer in the hash grid from the other, viewed as n vec3
        self._positions = [wp.zeros(n, dtype=wp.vec4), wp.zeros(n, dtype=wp.vec4)]
        self._grid_points = [wp.array(ptr=spare.ptr, dtype=wp.vec3, shape=(n,), device=spare.device)
                             for spare in self._positions[::-1]]
        self._current = 0
        self._swarm = self._new_swarm(n, with_neighbours=True)
        self._sorting = self._interacting and pf.sort_every > 0
        self._scratch = self._new_swarm(n, with_neighbours=False) if self._sorting else None
        if self._sorting:
            self._sort_keys = wp.zeros(2 * n, dtype=wp.int64)
            self._sort_order = wp.zeros(2 * n, dtype=int)
        self._sorted_at = None
        reps = K.Replicas()
        reps.seed = wp.array(np.array([r.seed for r in self.replicas], np.uint32), dtype=wp.uint32)
        reps.rotational_amplitude = wp.array(np.array(
            [math.sqrt(2.0 * cfg.motility.u0 / (r.pe * SIGMA) * cfg.run.dt) for r in self.replicas],
            np.float32), dtype=float)
        self._replicas = reps
        self._mean_w_down = wp.array(np.array([r.w * cfg.w_up for r in self.replicas], np.float32), dtype=float)
        self._control = wp.array(np.array([0, K.NO_STOP, K.NO_STOP, 1, 0, 0, 0], np.int32), dtype=int)
        self._control_host = wp.zeros(K.N_CONTROL, dtype=int, device="cpu", pinned=wp.get_device().is_cuda)
        self._flags = wp.zeros(K.N_FLAGS, dtype=int)
        self._fault = wp.array(np.array([np.iinfo(np.int64).max], np.int64), dtype=wp.int64)
        self._grid = wp.HashGrid(nx, ny, nz) if self._interacting else None
        if self._grid is not None:
            self._grid.reserve(n)
        self._group_max = pf.graph_steps if pf.graph_steps > 0 else UNCAPTURED_GROUP
        self._days = wp.zeros(self._group_max, dtype=K.DayState)  # the day of each step of a group
        self._build_interval = 0  # steps from a list build to the next stop, as last read (0: none yet)
        self._built_at = 0  # the step of the last list build, as last read (or forced)

        o = cfg.output
        f, r, t = pf.frames_on_device, self.n_replicas, max(o.tracks, 1)
        self._n_tracks = o.tracks
        self._inv_bin_width = o.bins / cfg.domain.lz
        self._frame_step = np.zeros(f, np.int64)
        self._hist = wp.zeros((f, r, o.bins), dtype=int)
        self._active = wp.zeros((f, r), dtype=int)
        self._up_sum = wp.zeros((f, r), dtype=wp.int64)
        self._track_pos = wp.zeros((f, r, t), dtype=wp.vec3)
        self._track_ori = wp.zeros((f, r, t), dtype=wp.vec3)
        self._track_w = wp.zeros((f, r, t), dtype=float)
        self._z_star = wp.zeros(f, dtype=float)
        self._frame_slot = 0

    def _new_swarm(self, n: int, with_neighbours: bool) -> K.Swarm:
        s = K.Swarm()
        s.orientation = wp.zeros(n, dtype=wp.vec3)
        s.image = wp.zeros(n, dtype=wp.vec2i)
        s.swimmer = wp.array(np.arange(n, dtype=np.int32), dtype=int)
        if with_neighbours:
            s.position_at_build = wp.zeros(n, dtype=wp.vec3)
            s.neighbour_count = wp.zeros(n, dtype=int)
            cap = self._capacity if self._interacting else 1
            s.neighbours = wp.zeros((cap, n) if self._interacting else (1, 1), dtype=int)
        else:
            s.position_at_build = s.neighbour_count = None
            s.neighbours = None
        return s

    def _arrays(self) -> list:
        s = self._swarm
        arrays = [*self._positions, s.orientation, s.image, s.swimmer,
                  s.position_at_build, s.neighbour_count, s.neighbours, self._fast_slots]
        if self._scratch is not None:
            sc = self._scratch
            arrays += [sc.orientation, sc.image, sc.swimmer, self._sort_keys, self._sort_order]
        return arrays

    def _draw_initial_state(self) -> None:
        cfg, n = self.config, self.n_slots
        sw = cfg.swarm
        layer = sw.initial == "layer"
        pos = self._positions[0]
        quantum = sw.phenotype_quantum * cfg.motility.u0
        wp.launch(K.draw_phenotypes, n, inputs=[self._swarm, self._replicas, self._mean_w_down, quantum,
                                                int(sw.phenotype == "poisson"), self.n, pos])
        redraw = wp.full(n, 1, dtype=int)
        count = wp.zeros(1, dtype=int)
        layer_sd = sw.layer_width * cfg.strategy.h
        for attempt in range(MAX_PLACEMENT_ROUNDS):
            wp.launch(K.draw_placements, n, inputs=[self._params, self._swarm, self._replicas, pos, redraw,
                                                    attempt, int(layer), layer_sd])
            if not self._interacting:  # ideal swimmers may overlap
                return
            self._build_grid(0)
            count.zero_()
            wp.launch(K.find_overlaps, n, inputs=[self._params, self._swarm, self._grid.id, pos, redraw, count])
            if int(count.numpy()[0]) == 0:
                return
        raise ConfigError("swarm.n", f"{self.n} swimmers are too dense to place without overlaps "
                                     f"in {MAX_PLACEMENT_ROUNDS} rounds (enlarge domain.lx, domain.ly)")

    def _load_state(self, state: dict) -> None:
        n = self.n_slots
        for key in ("position", "image", "orientation", "w_down"):
            if np.shape(state[key])[0] != n:
                raise ValueError(f"state[{key!r}] holds {np.shape(state[key])[0]} swimmers, expected {n}")
        self.step = int(state["step"])
        self._positions[0].assign(np.concatenate([np.asarray(state["position"], np.float32),
                                                  np.asarray(state["w_down"], np.float32)[:, None]], axis=1))
        self._swarm.image.assign(np.asarray(state["image"], np.int32))
        self._swarm.orientation.assign(np.asarray(state["orientation"], np.float32))
        self._set_control(K.CONTROL_STEP, self.step)

    # ------------------------------------------------------------------ stepping
    def _run_to(self, end: int) -> None:
        """Run the steps up to ``end``, in groups launched one after another with no host read in
        between: a group's steps stop on the device at the step that used up a swimmer's budget,
        and the lists are rebuilt on the device when that happened (``control``). The host plans
        enough groups for the steps left, from the last interval between list builds, then reads
        how far the device got, and plans again if it fell short."""
        self._set_control(K.CONTROL_END, end)
        while self.step < end:
            for k in self._plan_groups(end - self.step):
                self._run_group(k)
            self._read_control()

    def _plan_groups(self, left: int) -> list[int]:
        """The lengths of the groups expected to run the ``left`` steps: each runs to its
        expected list rebuild plus GROUP_MARGIN (a skipped step costs a launch); an interval
        longer than a group (``performance.graph_steps``) takes whole groups and then one to
        its rebuild. Before an interval between rebuilds is known, one group at a time."""
        if not self._interacting:
            full, rest = divmod(left, self._group_max)
            return [self._group_max] * full + ([rest] if rest else [])
        interval = self._build_interval
        if interval == 0:
            return [min(self._group_max, left)]
        since = self.step - self._built_at
        groups, expected = [], 0
        steps = interval - since if since < interval else LATE_GROUP - GROUP_MARGIN
        while expected < left:
            steps = max(min(steps, left - expected), 1)
            k = min(self._group_max, steps + GROUP_MARGIN, left)
            groups.append(k)
            if k < steps:  # a whole group before the expected rebuild; the rest in the next
                expected += k
                steps -= k
            else:
                expected += steps
                steps = interval
        return groups

    def _read_control(self) -> None:
        """Wait for the device and read how far it got: the step, the last list build and the
        interval from the build before it to the stop that called for it."""
        wp.copy(self._control_host, self._control)
        wp.synchronize_stream()
        control = self._control_host.numpy()
        self.step = int(control[K.CONTROL_STEP])
        self._built_at = int(control[K.CONTROL_BUILT_AT])
        self._build_interval = int(control[K.CONTROL_INTERVAL])

    def _set_control(self, index: int, value: int) -> None:
        """control[index] = value on the device, in stream order (between groups of steps)."""
        self._control[index:index + 1].fill_(value)

    def _run_group(self, k: int) -> None:
        """Launch k steps (as one graph where graphs serve), then the list rebuild, which the
        device does only when a step stopped the group."""
        self._launch_group(k)
        if self._interacting:
            self._rebuild_lists(self._current, forced=False)

    def _launch_group(self, k: int) -> None:
        """Launch k steps, as one graph where graphs serve. Every launch swaps the position buffers."""
        parity = self._current
        graph = self._graph(k, parity)
        if graph is not None:
            if (k, parity) in self._graphs_launched:
                wp.capture_launch(graph)
            else:
                try:  # a graph is instantiated at its first launch, which fails before anything runs
                    wp.capture_launch(graph)
                    self._graphs_launched.add((k, parity))
                except RuntimeError as err:
                    self._graphs_failed(err)
                    graph = None
        if graph is None:
            self._launch_steps(k, parity)
        self._current ^= k & 1

    def _launch_steps(self, k: int, parity: int) -> None:
        """Launch the day table, k steps starting on position buffer ``parity`` and the group's
        end (also what a graph records)."""
        p, s, reps, flags = self._params, self._swarm, self._replicas, self._flags
        grid_id = self._grid.id if self._grid is not None else 0
        if self.config.strategy.enabled:
            wp.launch(K.day_states, k, inputs=[p, self._control, self._days])
        for offset in range(k):
            cur = parity ^ (offset & 1)
            wp.launch(K.step_kernel, self.n_slots, inputs=[
                p, s, reps, grid_id, self._control, offset, k, self._days,
                self._positions[cur], self._positions[cur ^ 1], flags, self._fault])
        wp.launch(K.end_group, 1, inputs=[self._control, k])

    def _graph(self, k: int, parity: int):
        """The graph of k steps from buffer ``parity`` (captured on first use, instantiated at
        its first launch), or None where graphs are off or failed (steps are then launched one by
        one).

        Graphs hold step kernels only: the list rebuilds run between them (Warp's hash-grid
        build copies from pageable host memory, which CUDA allows in no conditional node)."""
        if not self._graphs_on:
            return None
        key = (k, parity)
        graph = self._graphs.get(key)
        if graph is None:
            try:
                with wp.ScopedCapture() as capture:
                    self._launch_steps(k, parity)
            except Exception as err:  # noqa: BLE001 - a device or driver without graph support
                self._graphs_failed(err)
                return None
            graph = self._graphs[key] = capture.graph
        return graph

    def _graphs_failed(self, err: Exception) -> None:
        log.warning("graph capture or instantiation failed (%s): stepping without graphs", err)
        self._graphs_off = True
        self._drop_graphs()

    def _drop_graphs(self) -> None:
        """Forget every graph (they hold the engine's arrays and parameters by value)."""
        self._graphs.clear()
        self._graphs_launched.clear()

    @property
    def _graphs_on(self) -> bool:
        return self.config.performance.graph_steps > 0 and not self._graphs_off

    def _rebuild_lists(self, buffer: int, forced: bool = True) -> None:
        """Rebuild the hash grid, then the neighbour lists, from position buffer ``buffer`` (unless
        ``forced`` is off: then only where the device marked them due, ``end_group``). The other
        position buffer, free until the next step, holds first the grid's points, then the
        positions and displacement budgets in the grid's order (for the list build)."""
        if forced:
            self._set_control(K.CONTROL_REBUILD, 1)
            self._built_at = self.step
        self._build_grid(buffer)
        pos, spare = self._positions[buffer], self._positions[buffer ^ 1]
        wp.launch(K.gather_grid_reach, self.n_slots, inputs=[self._params, self._control, self._grid.id, pos, spare])
        wp.launch(K.build_neighbour_list, self.n_slots,
                  inputs=[self._params, self._control, self._swarm, self._grid.id, pos, spare, self._flags,
                          self._fast_slots])
        if self._some_fast:
            wp.launch(K.list_fast_partners, self.n_slots,
                      inputs=[self._params, self._control, self._swarm, self._grid.id, pos, spare, self._flags,
                              self._fast_slots])

    def _build_grid(self, buffer: int) -> None:
        """File the positions of buffer ``buffer`` in the hash grid (each replica at its own depth),
        or those of the last build where the lists are not due; the other position buffer, viewed
        as n vec3, holds the filed points."""
        pos, points, p = self._positions[buffer], self._grid_points[buffer], self._params
        wp.launch(K.write_grid_points, self.n_slots, inputs=[p, self._control, self._swarm, pos, points])
        self._grid.build(points, p.grid_width)

    def _sort_if_due(self) -> bool:
        """Every ``performance.sort_every`` steps, re-sort the slots into cell order (replica, depth,
        then Z order within a slab; then rebuild). Results do not change: only memory locality."""
        due = self._sorting and (self._sorted_at is None or
                                 self.step - self._sorted_at >= self.config.performance.sort_every)
        if due:
            n, cur = self.n_slots, self._current
            pos, spare = self._positions[cur], self._positions[cur ^ 1]
            nx, ny, _ = self._grid_dims
            # the key's fields: the Morton code of x and y, the depth cell, the replica (well within
            # 64 bits for any grid that fits in memory)
            depth_shift = 2 * max(nx - 1, ny - 1, 1).bit_length()
            replica_shift = depth_shift + self._nz_full.bit_length()
            wp.launch(K.cell_order_keys, n, inputs=[self._params, pos, self._swarm, nx, ny, self._nz_full,
                                                    depth_shift, replica_shift, self._sort_keys, self._sort_order])
            end_bit = replica_shift + max(1, int(self.n_replicas).bit_length())
            wp.utils.radix_sort_pairs(self._sort_keys, self._sort_order, n, end_bit=end_bit)
            wp.launch(K.gather_swarm, n, inputs=[self._sort_order, pos, self._swarm, spare, self._scratch])
            wp.launch(K.copy_swarm, n, inputs=[spare, self._scratch, pos, self._swarm])
            self._sorted_at = self.step
            self._rebuild_lists(cur)
        return due

    def _set_budgets(self) -> None:
        """From the phenotypes: the largest displacement budget (the fastest phenotype's: how far
        the fast swimmers look for fast partners), whether any swimmer is fast (a budget above
        the split), and the split in use."""
        pos = self._positions[self._current]
        # w_down,i is the fourth float of each 16-byte position: a strided view copies n floats, not 4 n
        w_down = wp.array(ptr=pos.ptr + 12, dtype=float, shape=(self.n_slots,), strides=(16,), device=pos.device)
        speed = self.config.top_speed(float(w_down.numpy().max()))
        self._params.budget_max = min(self._params.budget_per_speed * speed, self._params.budget_cap)
        self._some_fast = self._budget_split < self._params.budget_max
        # when none is fast, a split just above every budget (their float32 rounding included)
        self._params.budget_split = self._budget_split if self._some_fast else self._params.budget_max * (1.0 + 1e-5)
        if self._some_fast:  # the slots of the fast swimmers at the last list build (kernels.list_fast_partners)
            self._fast_slots = wp.zeros(self.n_slots, dtype=int)

    def _check_flags(self) -> None:
        flags = self._flags.numpy()
        if flags[K.FLAG_FAULT]:
            key = int(self._fault.numpy()[0])
            step, swimmer = key >> 32, key & 0xFFFFFFFF
            raise NumericalFault(step, swimmer % self.n, swimmer // self.n)
        if flags[K.FLAG_OVERFLOW]:
            # forces stayed exact (grid fallback); give the lists room and rebuild them
            counts = self._swarm.neighbour_count.numpy()
            self._capacity = max(2 * self._capacity, int(2 ** math.ceil(math.log2(max(int(counts.max()), 1) * 1.25))))
            self._params.neighbour_capacity = self._capacity
            self._swarm.neighbours = wp.zeros((self._capacity, self.n_slots), dtype=int)
            flags[K.FLAG_OVERFLOW] = 0
            self._flags.assign(flags)
            self._drop_graphs()
            self._rebuild_lists(self._current)

    def _save_last_good(self) -> None:
        if not hasattr(self, "_last_good"):
            n = self.n_slots
            self._last_good = {"position": wp.zeros(n, dtype=wp.vec4), "image": wp.zeros(n, dtype=wp.vec2i),
                               "orientation": wp.zeros(n, dtype=wp.vec3), "swimmer": wp.zeros(n, dtype=int)}
        s = self._swarm
        for key, src in (("position", self._positions[self._current]), ("image", s.image),
                         ("orientation", s.orientation), ("swimmer", s.swimmer)):
            wp.copy(self._last_good[key], src)
        self._last_good_step = self.step

    # ------------------------------------------------------------------ observers
    def _observe(self) -> None:
        slot = self._frame_slot
        self._frame_step[slot] = self.step
        per_thread = OBSERVE_SLOTS_PER_THREAD
        wp.launch(K.observe, (self.n_slots + per_thread - 1) // per_thread, inputs=[
            self._params, self._swarm, self._positions[self._current], slot, self.step,
            self._inv_bin_width, self._n_tracks, per_thread, self._hist, self._active, self._up_sum,
            self._track_pos, self._track_ori, self._track_w, self._z_star])
        self._frame_slot += 1
        if self._frame_slot == self.config.performance.frames_on_device:
            self._download_frames()

    def _download_frames(self) -> None:
        f = self._frame_slot
        if f == 0:
            return
        active = self._active.numpy()[:f]
        up = self._up_sum.numpy()[:f].astype(np.float64) / float(K.UP_SCALE)
        with np.errstate(invalid="ignore", divide="ignore"):
            p_up = np.where(active > 0, up / np.maximum(active, 1), np.nan)
        t = self._n_tracks
        self._frame_parts.append(Frames(
            step=self._frame_step[:f].copy(),
            z_star=self._z_star.numpy()[:f].astype(np.float64),
            counts=np.moveaxis(self._hist.numpy()[:f], 0, 1).copy(),
            n_active=active.T.copy(),
            p_up_mean=p_up.T.copy(),
            track_position=np.moveaxis(self._track_pos.numpy()[:f, :, :t], 0, 1).copy(),
            track_orientation=np.moveaxis(self._track_ori.numpy()[:f, :, :t], 0, 1).copy(),
            track_w=np.moveaxis(self._track_w.numpy()[:f, :, :t], 0, 1).copy(),
        ))
        self._hist.zero_()
        self._active.zero_()
        self._up_sum.zero_()
        self._frame_slot = 0

    def _empty_frames(self) -> Frames:
        r, b, t = self.n_replicas, self.config.output.bins, self._n_tracks
        return Frames(step=np.zeros(0, np.int64), z_star=np.zeros(0), counts=np.zeros((r, 0, b), np.int32),
                      n_active=np.zeros((r, 0), np.int32), p_up_mean=np.zeros((r, 0)),
                      track_position=np.zeros((r, 0, t, 3), np.float32),
                      track_orientation=np.zeros((r, 0, t, 3), np.float32),
                      track_w=np.zeros((r, 0, t), np.float32))

    # ------------------------------------------------------------------ helpers
    def _by_swimmer(self) -> dict:
        n = self.n_slots
        with wp.ScopedDevice(self.device):
            out = {"wrapped": wp.zeros(n, dtype=wp.vec3), "unwrapped": wp.zeros(n, dtype=wp.vec3),
                   "orientation": wp.zeros(n, dtype=wp.vec3), "w_down": wp.zeros(n, dtype=float)}
            wp.launch(K.gather_by_swimmer, n, inputs=[self._swarm, self._positions[self._current],
                                                      self.config.domain.lx, self.config.domain.ly,
                                                      out["wrapped"], out["unwrapped"], out["orientation"],
                                                      out["w_down"]])
            return {k: v.numpy() for k, v in out.items()}

    def _shape(self, a: np.ndarray) -> np.ndarray:
        if self.n_replicas == 1:
            return a
        return a.reshape(self.n_replicas, self.n, *a.shape[1:])
