"""The continuum twin's solver: for each phenotype class k of each batch member, the 1-D
advection-diffusion equation of a dilute swarm,

    d n_k / dt + d/dz [v_k n_k - D_zz d n_k / dz] = 0,   v_k = -(w_k(z, t) + u0 <up.p>),

(z depth, positive down; w_k Eq. 3's velocity, positive up; u0 <up.p> the gyrotactic mean
swimming), with no flux through the surface z = 0 and an open bottom at z = Lz (what reaches it
has left the column; diffusion there sees an absorbing wall).

Every (batch member, class) pair with a share of the swarm is one *column* of a (column, bin)
tensor, so that a batch of points with few classes and points with many pays for no padding.
Two schemes, on the bins of C_h:

- ``characteristics`` (the default): the cumulative number above a depth, M(z, t) = int_0^z n,
  is carried along the characteristics, dM/dt + v dM/dz = 0, so that M_new(z_i) =
  M_old(X_i), X_i the depth from which the swimmers at face z_i at the new time came (traced
  back by Heun's method through the analytic v). M_old between faces is the monotone cubic
  (Fritsch-Carlson) through the faces' values, so n = dM/dz stays >= 0; the faces' departure
  depths are kept in order, so no swimmer overtakes another. The number is conserved to
  rounding, and the step is free of the Courant bound: a step of a few tau_G, against the
  tenths that an explicit upwind step of the fastest class allows. Diffusion is split
  symmetrically about each step (half before, half after: Strang's splitting, whose error is
  second order in the step where the first-order split's is first), explicit, in as many
  sub-steps as its bound asks (one, for every gyrotactic point).
- ``finite_volume``: upwind fluxes with a van Leer-limited linear reconstruction and Heun's
  method (SSP-RK2), at the step the advective (Courant) and the diffusive bound allow. It is the
  reference that the default is checked against (tests/test_continuum.py).

Every operation is a torch tensor operation, so one call runs a phase diagram on the device of
the coefficients and is differentiable in them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import torch

from .model import Coefficients, Day, StrategyRows, day_at, strategy_apply, strategy_rows, top_speed

#: Courant number of the finite-volume scheme's advective step (the van Leer reconstruction is
#: total-variation diminishing up to 0.5) and the share of the diffusive bound dz^2 / (2 D) used.
COURANT = 0.5
DIFFUSIVE = 0.4
#: The longest step of the characteristics scheme [tau_G], the swarm's output interval by default.
#: Each step interpolates M once, so a longer step diffuses less: at 5 and 400 bins the four
#: presets' mu / Lz and alpha lie within 0.6 % of the finite-volume scheme's converged values (800
#: bins), the Shallow DVM layer's alpha (66) within 6 % (docs/continuum.md).
CHARACTERISTIC_STEP = 5.0
SCHEMES = ("characteristics", "finite_volume")
#: Densities below this [per sigma, per swimmer] take no part in a ratio (a slope's harmonic mean,
#: a class's mean depth): far below any that counts (1e-12 of a swimmer in a swarm of a million),
#: and far enough above float32's smallest normal (1e-38) that the square of a density in a
#: ratio's derivative does not vanish, so that no gradient is infinite.
TINY = 1e-18


@dataclass
class TwinFrames:
    """The twin's output frames (torch tensors in the coefficients' dtype)."""

    time: torch.Tensor  # (frame,) [tau_G]
    z: torch.Tensor  # (bin,) bin centres [sigma]
    density: torch.Tensor  # (batch, frame, bin) swimmers per sigma of depth, per swimmer (sum over classes)
    class_density: torch.Tensor | None  # (batch, frame, class, bin), if kept
    class_mass: torch.Tensor  # (batch, frame, class) share of the swarm of each class in the column
    class_depth: torch.Tensor  # (batch, frame, class) mean depth of each class's swimmers in the column
    z_star: torch.Tensor  # (batch, frame)
    share: torch.Tensor  # (batch, class) each class's share of the swarm
    steps: int  # time steps taken
    dt: float
    scheme: str = "characteristics"

    @property
    def in_column(self) -> torch.Tensor:
        """(batch, frame) share of the swarm still in the column."""
        return self.class_mass.sum(-1)


@dataclass
class _Columns:
    """The (batch member, class) pairs with a share of the swarm, and each one's coefficients."""

    batch: torch.Tensor  # (column,) batch index
    klass: torch.Tensor  # (column,) class index
    co: Coefficients  # every (batch,) field taken at the columns' batch members
    w_down: torch.Tensor  # (column, 1)
    share: torch.Tensor  # (column, 1)
    drift: torch.Tensor  # (column, 1) -u0 <up.p>: the gyrotactic mean swimming, positive down


def _columns(co: Coefficients) -> _Columns:
    batch, klass = torch.nonzero(co.share > 0, as_tuple=True)
    taken = co.take(batch)
    return _Columns(batch=batch, klass=klass, co=taken, w_down=co.w_down[batch, klass][:, None],
                    share=co.share[batch, klass][:, None], drift=(taken.u0 * taken.mean_up)[:, None])


def initial_density(co: Coefficients, layer_width: torch.Tensor, lz: float, edges: torch.Tensor) -> torch.Tensor:
    """(batch, bin) the initial layer, Normal(H, layer_width H) clipped to [0, lz] (the tails that
    the clip puts at 0 and lz go to the end bins), per sigma of depth."""
    mu = co.h[:, None]
    sd = (layer_width * co.h)[:, None]
    cdf = 0.5 * (1.0 + torch.erf((edges[None, :] - mu) / (sd * math.sqrt(2.0))))
    mass = cdf[:, 1:] - cdf[:, :-1]
    ends = torch.zeros_like(mass)
    ends[:, 0] = 1.0
    first, last = ends, ends.flip(-1)
    mass = mass + first * cdf[:, :1] + last * (1.0 - cdf[:, -1:])
    return mass / (edges[1:] - edges[:-1])[None, :]


def solve(co: Coefficients, lz: float, bins: int, duration: float, frame_tau: float,
          layer_width: torch.Tensor | float = 0.1, keep_classes: bool = False, max_dt: float | None = None,
          courant: float = COURANT, order: int = 2, compile: bool | None = None,
          scheme: str = "characteristics", checkpoint: int = 0, branch_width: float = 0.0,
          frame_dtype: torch.dtype | None = None) -> TwinFrames:
    """Integrate every class of ``co`` over ``duration`` [tau_G], with a frame every ``frame_tau``
    (frame 0 the initial state) on ``bins`` bins over [0, lz], on the device of ``co``.

    ``scheme``: ``characteristics`` (steps of at most ``max_dt``, default
    :data:`CHARACTERISTIC_STEP`) or ``finite_volume`` (the step its bounds allow, at most
    ``max_dt``; ``order`` 2: the limited reconstruction and Heun's method, 1: upwind and Euler).
    ``compile``: fuse the step with ``torch.compile`` (default: off; torch caches the compiled
    step on disk, but loading the compiler costs seconds that a single point does not win back).
    ``checkpoint`` > 0: keep no autograd graph inside each block of that many frames, and redo it
    in the backward pass (:func:`torch.utils.checkpoint.checkpoint`), so that a gradient over days
    fits in memory. ``branch_width`` > 0 [sigma]: Eq. 3's switch at z_*(t) as a logistic ramp of
    that width instead of a step, so that H and I_* get a gradient (:mod:`.fit`); 0 is Eq. 3.
    ``frame_dtype``: the dtype the frames are kept in (default the coefficients')."""
    if scheme not in SCHEMES:
        raise ValueError(f"scheme must be one of {SCHEMES}, got {scheme!r}")
    dtype, device = co.k_d.dtype, co.k_d.device
    frame_dtype = frame_dtype or dtype
    dz = lz / bins
    edges = torch.linspace(0.0, lz, bins + 1, dtype=dtype, device=device)
    centres = 0.5 * (edges[1:] + edges[:-1])
    cols = _columns(co)
    d_max = float(co.d_zz.max().detach())
    diffusive = DIFFUSIVE * dz * dz / (2.0 * max(d_max, 1e-12))
    if scheme == "finite_volume":
        speed = float(top_speed(co).max().detach())
        dt = min(courant * dz / max(speed, 1e-12), diffusive, max_dt or math.inf, frame_tau)
    else:
        dt = min(max_dt or CHARACTERISTIC_STEP, frame_tau)
    per_frame = max(1, math.ceil(frame_tau / dt - 1e-9))
    dt = frame_tau / per_frame
    n_frames = int(math.floor(duration / frame_tau + 1e-9)) + 1
    layer = torch.as_tensor(layer_width, dtype=dtype, device=device).expand(co.batch)
    n = (initial_density(co, layer, lz, edges)[cols.batch] * cols.share)  # (column, bin)
    if scheme == "finite_volume":
        step = _finite_volume_step(cols, edges, dz, dt, order)
    else:
        step = _characteristics_step(cols, edges, dz, dt, max(1, math.ceil(dt / diffusive - 1e-9)))
    days = _DayTable(co, torch.arange((n_frames - 1) * per_frame + 1, dtype=dtype, device=device) * dt, cols,
                     branch_width)
    start_day = days.batch if scheme == "finite_volume" else days.columns
    if compile:
        step = torch.compile(step, dynamic=False)
    n_batch, n_class = co.share.shape

    def record(n):
        mass = n.sum(-1) * dz  # (column,)
        depth = (n * centres).sum(-1) * dz / torch.where(mass > TINY, mass, torch.ones_like(mass))
        density = torch.zeros(n_batch, bins, dtype=dtype, device=device).index_add(0, cols.batch, n)
        return density.to(frame_dtype), (n.to(frame_dtype) if keep_classes else mass[:0]), mass, depth

    def advance(n, first_step, count):
        """``count`` frames from the state ``n`` at step ``first_step``: the state after, and the
        frames' records stacked."""
        out = []
        for k in range(count):
            for j in range(per_frame):
                s = first_step + k * per_frame + j
                n = step(n, start_day(s), days.batch(s + 1))
            out.append(record(n))
        return (n,) + tuple(torch.stack(parts) for parts in zip(*out))

    first = tuple(part[None] for part in record(n))
    blocks = [first]
    done = 1
    block = checkpoint if checkpoint > 0 else n_frames
    grad = torch.is_grad_enabled() and any(getattr(co, f.name).requires_grad for f in dataclasses.fields(co))
    while done < n_frames:
        count = min(block, n_frames - done)
        if checkpoint > 0 and grad:
            from torch.utils.checkpoint import checkpoint as redo

            n, *parts = redo(advance, n, (done - 1) * per_frame, count, use_reentrant=False)
        else:
            n, *parts = advance(n, (done - 1) * per_frame, count)
        blocks.append(tuple(parts))
        done += count
    density, column_n, mass, depth = (torch.cat(parts) for parts in zip(*blocks))  # frame-major
    times = torch.arange(n_frames, dtype=dtype, device=device) * frame_tau
    z_star = days.z_star[::per_frame].T

    def by_class(values):  # (frame, column, ...) -> (batch, frame, class, ...)
        out = torch.zeros((n_batch, n_class, n_frames) + values.shape[2:], dtype=frame_dtype, device=device)
        out = out.index_put((cols.batch, cols.klass), values.transpose(0, 1).to(frame_dtype))
        return out.transpose(1, 2)

    return TwinFrames(time=times, z=centres, density=density.transpose(0, 1),
                      class_density=by_class(column_n) if keep_classes else None,
                      class_mass=by_class(mass), class_depth=by_class(depth), z_star=z_star.to(frame_dtype),
                      share=co.share, steps=(n_frames - 1) * per_frame, dt=dt, scheme=scheme)


class _DayTable:
    """Eq. 3's per-row factors (:class:`~.model.StrategyRows`) of every batch member and every
    column at every step boundary, computed at once: per step, these few dozen operations on
    (batch,) tensors would cost more than the step's own work over depth at one point.
    ``batch(s)`` and ``columns(s)`` are the factors at step boundary ``s``; ``z_star`` (time,
    batch) the target depth."""

    def __init__(self, co: Coefficients, times: torch.Tensor, cols: _Columns, branch_width: float):
        every = torch.arange(co.batch, device=times.device).repeat(len(times))
        day = day_at(co.take(every), times.repeat_interleave(co.batch))
        shape = (len(times), co.batch)
        self.z_star = day.z_star.reshape(shape)
        self._batch = strategy_rows(co, Day(*(v.reshape(shape) for v in (day.tau, day.tau_rate, day.z_iso,
                                                                           day.z_star))), branch_width,
                                    constant=strategy_rows(co, day_at(co, times[:1].expand(co.batch)), branch_width))
        self._columns = strategy_rows(cols.co, day_at(cols.co, times[:1].expand(len(cols.batch))), branch_width)
        self._column_gain = self._batch.gain[:, cols.batch]
        self._column_edge = self._batch.edge[:, cols.batch]

    def batch(self, s: int) -> StrategyRows:
        return dataclasses.replace(self._batch, gain=self._batch.gain[s], edge=self._batch.edge[s])

    def columns(self, s: int) -> StrategyRows:
        return dataclasses.replace(self._columns, gain=self._column_gain[s], edge=self._column_edge[s])


def _face_velocity(cols: _Columns, rows: StrategyRows, faces: torch.Tensor) -> torch.Tensor:
    """v (column, face), positive down, at the faces: Eq. 3's terms once per batch member (``rows``),
    shared by its classes."""
    a, b = strategy_apply(rows, faces[None, :].expand(len(rows.gain), -1))
    return -(a[cols.batch] + cols.w_down * b[cols.batch] + cols.drift)


def _velocity(cols: _Columns, rows: StrategyRows, z: torch.Tensor) -> torch.Tensor:
    """v (column, point), positive down, at depths ``z`` (column, point), the columns' ``rows``."""
    a, b = strategy_apply(rows, z)
    return -(a + cols.w_down * b + cols.drift)


def _diffusion_flux(n: torch.Tensor, diffusion: torch.Tensor, dz: float) -> torch.Tensor:
    """-D dn/dz at every face (column, face): none through the surface, an absorbing wall at the
    bottom (n = 0 half a bin below the last centre)."""
    inner = -diffusion * (n[..., 1:] - n[..., :-1]) / dz
    bottom = diffusion * n[..., -1:] / (0.5 * dz)
    return torch.nn.functional.pad(torch.cat([inner, bottom], dim=-1), (1, 0))


def _characteristics_step(cols: _Columns, faces: torch.Tensor, dz: float, dt: float, diffusion_steps: int):
    """One step of the characteristics scheme, ``step(n, rows0, rows1) -> n``: ``rows0`` Eq. 3's
    factors of the columns at the step's start, ``rows1`` those of the batch members at its end."""
    diffusion = cols.co.d_zz[:, None]
    lz = float(faces[-1])
    bins = faces.numel() - 1
    at = faces[None, :]

    def diffuse(n, duration):
        """Explicit diffusion over ``duration``, in ``diffusion_steps`` sub-steps within its bound."""
        sub = duration / diffusion_steps
        for _ in range(diffusion_steps):
            flux = _diffusion_flux(n, diffusion, dz)
            n = n - sub * (flux[..., 1:] - flux[..., :-1]) / dz
        return n

    def step(n: torch.Tensor, rows0: StrategyRows, rows1: StrategyRows) -> torch.Tensor:
        n = diffuse(n, 0.5 * dt)
        # the departure depth of each face, traced back from the step's end to its start (Heun)
        k1 = _face_velocity(cols, rows1, faces)
        k2 = _velocity(cols, rows0, at - dt * k1)
        depart = torch.cummax(at - 0.5 * dt * (k1 + k2), dim=-1).values  # in order: none overtakes another
        # M_old at the departure depths: the monotone cubic through M = int_0^z n at the faces
        cum = torch.nn.functional.pad(torch.cumsum(n * dz, dim=-1), (1, 0))
        left, right = n[..., :-1], n[..., 1:]
        both = (left > TINY) & (right > TINY)
        inner = torch.where(both, 2.0 * left * right / torch.where(both, left + right, torch.ones_like(left)),
                            torch.zeros_like(left))
        slope = torch.cat([n[..., :1], inner, n[..., -1:]], dim=-1)  # dM/dz at the faces
        x = depart.clamp(0.0, lz) / dz
        j = x.floor().clamp(max=bins - 1)
        s = x - j
        j = j.long()
        s2 = s * s
        s3 = s2 * s
        # M(x) - M_j from the Hermite basis (h00 + h01 = 1): local terms, no cancellation
        within = dz * (n.gather(-1, j) * (3.0 * s2 - 2.0 * s3) + slope.gather(-1, j) * (s3 - 2.0 * s2 + s)
                       + slope.gather(-1, j + 1) * (s3 - s2))
        m_new = torch.where(depart <= 0.0, torch.zeros_like(within),
                            torch.where(depart >= lz, cum[..., -1:].expand_as(within), cum.gather(-1, j) + within))
        # nothing crosses the surface: M(0) = 0, whatever reached it stays in the first bin
        n = (m_new[..., 1:] - torch.nn.functional.pad(m_new[..., 1:-1], (1, 0))).clamp(min=0.0) / dz
        return diffuse(n, 0.5 * dt)

    return step


def _limited_slopes(n: torch.Tensor) -> torch.Tensor:
    """van Leer's limited slope of each bin (0 at the ends and at extrema)."""
    d = n[..., 1:] - n[..., :-1]
    left, right = d[..., :-1], d[..., 1:]
    prod = left * right
    same = (prod > 0) & (left.abs() > TINY) & (right.abs() > TINY)
    inner = torch.where(same, 2.0 * prod / torch.where(same, left + right, torch.ones_like(prod)),
                        torch.zeros_like(prod))
    return torch.nn.functional.pad(inner, (1, 1))


def _finite_volume_step(cols: _Columns, faces: torch.Tensor, dz: float, dt: float, order: int):
    """One step of the finite-volume scheme, ``step(n, rows0, rows1) -> n`` (``rows0``, ``rows1``:
    Eq. 3's factors of the batch members at the step's start and end)."""
    diffusion = cols.co.d_zz[:, None]

    def rate(n: torch.Tensor, rows: StrategyRows) -> torch.Tensor:
        v = _face_velocity(cols, rows, faces)  # (column, face), positive down
        if order == 2:
            slope = _limited_slopes(n)
            lower = n + 0.5 * slope  # each bin's value at its lower face (the deeper side)
            upper = n - 0.5 * slope  # at its upper face
        else:
            lower = upper = n
        vi = v[..., 1:-1]
        adv = torch.where(vi > 0, vi * lower[..., :-1], vi * upper[..., 1:])
        out = torch.clamp(v[..., -1:], min=0.0) * n[..., -1:]
        flux = _diffusion_flux(n, diffusion, dz) + torch.nn.functional.pad(torch.cat([adv, out], -1), (1, 0))
        return -(flux[..., 1:] - flux[..., :-1]) / dz

    def step(n: torch.Tensor, rows0: StrategyRows, rows1: StrategyRows) -> torch.Tensor:
        k1 = rate(n, rows0)
        if order == 1:
            return n + dt * k1
        k2 = rate(n + dt * k1, rows1)
        return n + 0.5 * dt * (k1 + k2)

    return step
