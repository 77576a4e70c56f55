"""The observers: what a run records every ``output.every`` steps, on the device (paper, Methods).

Each frame holds, per class (per replica, and per species of a mixed swarm: class = replica *
n_species + species), the depth histogram of the swimmers in the column (C_h(z, t) once divided
by lx ly dz), how many are still in the column, the summed up.p, the target depth z_*(t), and the
tracked swimmers' (the first ``output.tracks`` of each species) positions (x and y unwrapped),
orientations and strategy velocities. Frames stay on the device (``performance.frames_on_device`` of them) until
:meth:`FrameRecorder.frames` or a full buffer copies them to the host.
"""


import dataclasses
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import warp as wp

from .light import DayState, Environment, day_state_at
from .motion import UP
from .parameters import ModelParams, Replicas
from .slots import Swarm, replica_of, xyz
from .species import class_of_swimmer
from .warp_settings import KERNEL_OPTIONS

wp.set_module_options(KERNEL_OPTIONS)

#: Fixed-point scale of the summed up.p (per swimmer in [-1, 1]).
UP_SCALE = wp.constant(1073741824.0)
#: Consecutive slots one observer thread sums before its atomics.
OBSERVE_SLOTS_PER_THREAD = 64


@dataclass
class Frames:
    """Output frames recorded on the device, copied to the host. Leading axis: class, replica *
    n_species + species (the replica for a swarm of one species); :meth:`by_species` splits it."""

    step: np.ndarray  # (frame,)
    z_star: np.ndarray  # (replica, frame) target depth z_*(t)
    counts: np.ndarray  # (replica, frame, bin) swimmers per depth bin
    n_active: np.ndarray  # (replica, frame)
    p_up_mean: np.ndarray  # (replica, frame)
    track_position: np.ndarray  # (replica, frame, track, 3), x and y unwrapped, NaN once exited
    track_orientation: np.ndarray  # (replica, frame, track, 3)
    track_w: np.ndarray  # (replica, frame, track) strategy velocity w, positive up

    def __len__(self) -> int:
        return len(self.step)

    def by_species(self, name: str, n_species: int) -> np.ndarray:
        """Field ``name`` with its class axis split into (replica, species)."""
        a = getattr(self, name)
        return a.reshape(a.shape[0] // n_species, n_species, *a.shape[1:])

    def c_h(self, lx: float, ly: float, lz: float) -> np.ndarray:
        """C_h(z, t), the horizontally averaged concentration: swimmers per depth bin / (lx ly dz), sigma^-3."""
        return self.counts / (lx * ly * lz / self.counts.shape[-1])

    @staticmethod
    def concatenate(parts: Sequence["Frames"]) -> "Frames":
        fields = [f.name for f in dataclasses.fields(Frames)]
        return Frames(**{name: np.concatenate([getattr(p, name) for p in parts], axis=0 if name == "step" else 1)
                         for name in fields})


@wp.kernel
def record_targets(params: ModelParams, environments: wp.array(dtype=Environment), replicas: Replicas, step: int,
                   frame: int, z_star: wp.array2d(dtype=float)):
    """z_*(t) of each class at this frame (its parameter set's)."""
    c = wp.tid()
    z_star[frame, c] = day_state_at(step, params.dt, environments[replicas.classes[c].parameter_set]).z_star


@wp.kernel
def gather_by_swimmer(swarm: Swarm, positions: wp.array(dtype=wp.vec4), lx: float, ly: float,
                      wrapped: wp.array(dtype=wp.vec3), unwrapped: wp.array(dtype=wp.vec3),
                      orientation: wp.array(dtype=wp.vec3), w_down: wp.array(dtype=float)):
    """Swimmer-ordered copies of the state, for the host."""
    i = wp.tid()
    s = swarm.swimmer[i]
    p_w = positions[i]
    p = xyz(p_w)
    img = swarm.image[i]
    wrapped[s] = p
    unwrapped[s] = wp.vec3(p[0] + float(img[0]) * lx, p[1] + float(img[1]) * ly, p[2])
    orientation[s] = swarm.orientation[i]
    w_down[s] = p_w[3]


@wp.kernel
def accumulate_depths(params: ModelParams, swarm: Swarm, replicas: Replicas, positions: wp.array(dtype=wp.vec4),
                      in_window: wp.array(dtype=int), depth_sum: wp.array(dtype=wp.float64),
                      frames_in_column: wp.array(dtype=int)):
    """At an output frame, each swimmer of a class whose analysis window holds the frame
    (``in_window``) adds its depth to its own sum, while it is in the column: what its
    time-averaged depth (``analysis.profile=organism_mean``) is made of. By swimmer id, so that
    the sums follow the swimmers through the re-sorts of the slots."""
    i = wp.tid()
    swimmer = swarm.swimmer[i]
    c = class_of_swimmer(swimmer, params.n_per_replica, params.n_species, replicas.species_start)
    z = positions[i][2]
    if in_window[c] != 0 and z <= params.lz:
        depth_sum[swimmer] = depth_sum[swimmer] + wp.float64(z)
        frames_in_column[swimmer] = frames_in_column[swimmer] + 1


@wp.func
def add_to_run(histogram: wp.array3d(dtype=int), frame: int, c: int, b: int, run_class: int, run_bin: int,
               run_count: int):
    """Counts a swimmer of class c in depth bin b into the run of equal (class, bin) being summed:
    a swimmer of another class or bin first adds the run so far to the histogram, in one atomic,
    and starts a run of its own. Returns the run's class, bin and count."""
    if c != run_class or b != run_bin:
        if run_count > 0:
            wp.atomic_add(histogram, frame, run_class, run_bin, run_count)
        run_class = c
        run_bin = b
        run_count = 0
    return run_class, run_bin, run_count + 1


@wp.func
def add_to_sums(active: wp.array2d(dtype=int), up_sum: wp.array2d(dtype=wp.int64), frame: int, c: int,
                e: wp.vec3, sum_class: int, sum_count: int, sum_up: wp.int64):
    """Counts a swimmer of class c and orientation e into the run of its class being summed (the
    active count and up.p, in fixed point), as :func:`add_to_run` does. Returns the run's class,
    count and summed up.p."""
    if c != sum_class:
        if sum_count > 0:
            wp.atomic_add(active, frame, sum_class, sum_count)
            wp.atomic_add(up_sum, frame, sum_class, sum_up)
        sum_class = c
        sum_count = 0
        sum_up = wp.int64(0)
    return sum_class, sum_count + 1, sum_up + wp.int64(wp.dot(UP, e) * UP_SCALE)


_observers: dict = {}


def _track_recorder(kernels):
    """The function that writes a tracked swimmer's place in a frame, with the variant's strategy."""
    strategy_velocity, set_of, env_of, strategy_of = (kernels.strategy_velocity, kernels.set_of, kernels.env_of,
                                                      kernels.strategy_of)
    env_type, sp_type = kernels.env_type, kernels.strategy_params_type

    @wp.func
    def record_track(params: ModelParams, environments: env_type, strategies: sp_type, swarm: Swarm,
                     replicas: Replicas, i: int, c: int, local: int, p_w: wp.vec4, inside: bool, e: wp.vec3,
                     frame: int, step: int, day: DayState, day_class: int, track_position: wp.array3d(dtype=wp.vec3),
                     track_orientation: wp.array3d(dtype=wp.vec3), track_w: wp.array3d(dtype=float)):
        """Track ``local`` of class c in the frame: the position of slot i (x and y unwrapped; NaN
        once it has left the column, ``inside`` false), its orientation e and its strategy's w, on
        the day ``day`` of class ``day_class`` (computed anew for another class). Returns the day
        and its class."""
        p = xyz(p_w)
        s = set_of(replicas, c)
        env = env_of(environments, s)
        if c != day_class:
            day = day_state_at(step, params.dt, env)
            day_class = c
        if inside:
            img = swarm.image[i]
            track_position[frame, c, local] = wp.vec3(p[0] + float(img[0]) * params.lx,
                                                      p[1] + float(img[1]) * params.ly, p[2])
        else:
            track_position[frame, c, local] = wp.vec3(wp.nan, wp.nan, wp.nan)
        track_orientation[frame, c, local] = e
        w = float(0.0)
        if inside:
            w = strategy_velocity(p[2], p_w[3], day, env, strategy_of(strategies, s))
        track_w[frame, c, local] = w
        return day, day_class

    return record_track


def observe_kernel(kernels):
    """The observer kernel of an engine variant (``step_kernel.engine_kernels``): it asks the
    variant's strategy for the tracked swimmers' w."""
    if kernels.module in _observers:
        return _observers[kernels.module]
    class_of, record_track = kernels.class_of, _track_recorder(kernels)
    env_type, sp_type = kernels.env_type, kernels.strategy_params_type

    @wp.kernel(module=kernels.module)
    def observe(
        params: ModelParams,
        environments: env_type,
        strategies: sp_type,
        swarm: Swarm,
        replicas: Replicas,
        positions: wp.array(dtype=wp.vec4),
        frame: int,
        step: int,
        inv_bin_width: float,
        n_tracks: int,
        slots_per_thread: int,
        histogram: wp.array3d(dtype=int),  # [frame, class, bin]
        active: wp.array2d(dtype=int),  # [frame, class]
        up_sum: wp.array2d(dtype=wp.int64),  # [frame, class], fixed point
        track_position: wp.array3d(dtype=wp.vec3),  # [frame, class, track]
        track_orientation: wp.array3d(dtype=wp.vec3),
        track_w: wp.array3d(dtype=float),  # strategy velocity w of the tracked swimmers
    ):
        """Depth histogram, active count, summed up.p and tracks of one output frame.

        Each thread takes a run of consecutive slots and adds up runs of equal (class, bin)
        before one atomic: slots are in cell order, one slab of depth after another, so a crowded
        layer costs few atomics.
        """
        t = wp.tid()
        bins = histogram.shape[2]
        n = positions.shape[0]
        run_class, run_bin, run_count = int(-1), int(-1), int(0)
        sum_class, sum_count, sum_up = int(-1), int(0), wp.int64(0)
        day_class = int(-1)
        day = DayState()
        for i in range(t * slots_per_thread, wp.min((t + 1) * slots_per_thread, n)):
            p_w = positions[i]
            p = xyz(p_w)
            r = replica_of(i, params.n_per_replica)
            swimmer = swarm.swimmer[i]
            c = class_of(swimmer, r, params, replicas)  # the replica, for a swarm of one species
            e = swarm.orientation[i]
            inside = p[2] <= params.lz
            if inside:
                b = wp.min(int(p[2] * inv_bin_width), bins - 1)
                run_class, run_bin, run_count = add_to_run(histogram, frame, c, b, run_class, run_bin, run_count)
                sum_class, sum_count, sum_up = add_to_sums(active, up_sum, frame, c, e, sum_class, sum_count, sum_up)
            # the track's place: the swimmer's local id within its species
            local = swimmer - r * params.n_per_replica - replicas.species_start[c - r * params.n_species]
            if local < n_tracks:
                day, day_class = record_track(params, environments, strategies, swarm, replicas, i, c, local, p_w,
                                              inside, e, frame, step, day, day_class, track_position,
                                              track_orientation, track_w)
        if run_count > 0:
            wp.atomic_add(histogram, frame, run_class, run_bin, run_count)
        if sum_count > 0:
            wp.atomic_add(active, frame, sum_class, sum_count)
            wp.atomic_add(up_sum, frame, sum_class, sum_up)

    _observers[kernels.module] = observe
    return observe


def _window_times(config) -> tuple[float, float]:
    """The analysis window [start, end) of ``config`` in tau_G (``analysis.window_mask``'s)."""
    a, tau_day = config.analysis, config.light.tau_day
    return (-np.inf if a.window_start is None else a.window_start * tau_day,
            np.inf if a.window_end is None else a.window_end * tau_day)


class FrameRecorder:
    """The device buffers of the output frames, filled by the observer kernel and copied to the
    host in blocks (``performance.frames_on_device`` frames at a time)."""

    def __init__(self, engine, bins: int, tracks: int, frames_on_device: int, lz: float):
        self.engine = engine  # the Simulation's parts: params, kernels, swarm, positions (simulation.Engine)
        r, f, t = engine.n_classes, frames_on_device, max(tracks, 1)
        self.n_tracks, self.bins, self.capacity = tracks, bins, frames_on_device
        self.inv_bin_width = bins / lz
        self.frame_step = np.zeros(f, np.int64)
        self.histogram = wp.zeros((f, r, bins), dtype=int)
        self.active = wp.zeros((f, r), dtype=int)
        self.up_sum = wp.zeros((f, r), dtype=wp.int64)
        self.track_position = wp.zeros((f, r, t), dtype=wp.vec3)
        self.track_orientation = wp.zeros((f, r, t), dtype=wp.vec3)
        self.track_w = wp.zeros((f, r, t), dtype=float)
        self.z_star = wp.zeros((f, r), dtype=float)
        self.slot = 0
        self.parts: list[Frames] = []
        self.observe = observe_kernel(engine.kernels)
        # each swimmer's summed depth over the window's frames, where a class reads n(z) as the
        # histogram of the organisms' time-averaged depths (analysis.profile=organism_mean)
        configs = engine.parameters.class_configs
        self.windows = [_window_times(c) for c in configs]
        self.dt = engine.config.run.dt
        self.organisms = any(c.analysis.profile == "organism_mean" for c in configs)
        self.depth_sum = wp.zeros(engine.n_slots, dtype=wp.float64) if self.organisms else None
        self.frames_in_column = wp.zeros(engine.n_slots, dtype=int) if self.organisms else None

    def arrays(self) -> list:
        return [self.histogram, self.active, self.up_sum, self.track_position, self.track_orientation,
                self.track_w, self.z_star]

    def record(self, step: int) -> None:
        """Record the frame of ``step`` from the engine's current positions."""
        e, slot = self.engine, self.slot
        self.frame_step[slot] = step
        per_thread = OBSERVE_SLOTS_PER_THREAD
        wp.launch(self.observe, (e.n_slots + per_thread - 1) // per_thread, inputs=[
            e.model, e.environments_arg, e.strategies_arg, e.swarm, e.replicas, e.positions, slot, step,
            self.inv_bin_width, self.n_tracks, per_thread, self.histogram, self.active, self.up_sum,
            self.track_position, self.track_orientation, self.track_w])
        wp.launch(record_targets, e.n_classes, inputs=[e.model, e.environments, e.replicas, step, slot, self.z_star])
        if self.organisms:
            t = step * self.dt
            in_window = np.array([start <= t < end for start, end in self.windows], np.int32)
            if in_window.any():
                wp.launch(accumulate_depths, e.n_slots, inputs=[e.model, e.swarm, e.replicas, e.positions,
                                                                wp.array(in_window, dtype=int), self.depth_sum,
                                                                self.frames_in_column])
        self.slot += 1
        if self.slot == self.capacity:
            self.download()

    def download(self) -> None:
        """Copy the frames on the device to the host and clear the buffers."""
        f = self.slot
        if f == 0:
            return
        active = self.active.numpy()[:f]
        up = self.up_sum.numpy()[:f].astype(np.float64) / float(UP_SCALE)
        with np.errstate(invalid="ignore", divide="ignore"):
            p_up = np.where(active > 0, up / np.maximum(active, 1), np.nan)
        t = self.n_tracks
        self.parts.append(Frames(
            step=self.frame_step[:f].copy(),
            z_star=self.z_star.numpy()[:f].T.astype(np.float64),
            counts=np.moveaxis(self.histogram.numpy()[:f], 0, 1).copy(),
            n_active=active.T.copy(),
            p_up_mean=p_up.T.copy(),
            track_position=np.moveaxis(self.track_position.numpy()[:f, :, :t], 0, 1).copy(),
            track_orientation=np.moveaxis(self.track_orientation.numpy()[:f, :, :t], 0, 1).copy(),
            track_w=np.moveaxis(self.track_w.numpy()[:f, :, :t], 0, 1).copy(),
        ))
        self.histogram.zero_()
        self.active.zero_()
        self.up_sum.zero_()
        self.slot = 0

    def frames(self) -> Frames:
        """The frames recorded since the last call."""
        self.download()
        parts, self.parts = self.parts, []
        if not parts:
            return self.empty()
        return Frames.concatenate(parts)

    def window_frames(self, step: int) -> np.ndarray:
        """(class,) the output frames of each class's analysis window up to ``step``."""
        every = self.engine.config.output.every
        t = np.arange(0, step + 1, every) * self.dt
        return np.array([int(((t >= start) & (t < end)).sum()) for start, end in self.windows])

    def empty(self) -> Frames:
        r, b, t = self.engine.n_classes, self.bins, self.n_tracks
        return Frames(step=np.zeros(0, np.int64), z_star=np.zeros((r, 0)), counts=np.zeros((r, 0, b), np.int32),
                      n_active=np.zeros((r, 0), np.int32), p_up_mean=np.zeros((r, 0)),
                      track_position=np.zeros((r, 0, t, 3), np.float32),
                      track_orientation=np.zeros((r, 0, t, 3), np.float32),
                      track_w=np.zeros((r, 0, t), np.float32))
