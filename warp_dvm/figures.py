"""Figures of a run (matplotlib, PNG): the paper's Figs. 2-4 and a side-view video."""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

from .analysis import depth_profile, regime_text, smoothed_profile, window_mask  # noqa: E402
from .store import RunStore  # noqa: E402

REGIME_TITLES = {"surface_accumulation": "Surface Accumulation", "shallow_dvm": "Shallow DVM",
                 "deep_dvm": "Deep DVM", "sinking": "Sinking", "transitional": "transitional"}
#: Share of the swimmers in the column that the zoomed depth axis keeps above its bottom, at
#: every output frame: the few deepest divers of a frame do not stretch the axis to the column's
#: 4000 sigma, where the swarm fills a tenth of it.
ZOOM_SHARE = 0.995
#: The zoomed axis reaches this much further down than the swarm (and H), and two bins more.
ZOOM_MARGIN = 0.15
#: Decades of the depth PDF drawn below its peak: the tail that sets alpha lies 2-3 below it,
#: and the bins below a floor this deep are noise of one swimmer in one frame.
PDF_DECADES = 4
#: Points of a figure's title: readable on a slide.
TITLE_SIZE = 10


def save_figure(fig, path: Path) -> Path:
    """Write ``fig`` as a PNG and free it."""
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def days_text(days: float) -> str:
    """``1 day``, ``0.5 days``, ``4 days``."""
    return f"{days:.3g} day" + ("" if f"{days:.3g}" == "1" else "s")


def run_size(config) -> str:
    """The size a run ran at, in one line: N, the box, the steps, dt and the days."""
    d = config.domain
    days = config.n_steps * config.run.dt / config.light.tau_day
    return (f"N = {config.swarm.n} in {d.lx:g} x {d.ly:g} x {d.lz:g} sigma^3, {config.n_steps} steps of "
            f"dt = {config.run.dt:g} ({days_text(days)})")


def run_label(config, store: RunStore | None = None, replica: int | None = None) -> str:
    """What run a figure shows, in one line: the experiment (where the store names it), the
    scale, the replica of a batch, N, the box, the seed and the days simulated, so that a figure
    read apart from its folder still says where it came from."""
    attrs = store.attrs if store is not None else {}
    head = [attrs["experiment"]] if attrs.get("experiment") else []
    scale = attrs.get("scale") or config.run.scale
    if scale in ("paper", "small"):
        head.append(f"{scale} scale")
    if replica is not None:
        head.append(f"replica {replica}")
    body = (f"N = {config.swarm.n} in {config.domain.lx:g} x {config.domain.ly:g} x {config.domain.lz:g} "
            f"$\\sigma^3$, seed {config.run.seed}, {days_text(config.n_steps * config.run.dt / config.light.tau_day)}")
    return (", ".join(head) + ": " if head else "") + body


def stored_days(store: RunStore) -> float:
    """The days the store's written frames span."""
    time = store.time()
    return float(time[-1]) / store.config.light.tau_day if len(time) else 0.0


def regime_title(regime: str, days: float) -> str:
    """The regime as a title names it, or "too short to classify" for a run shorter than
    :data:`~warp_dvm.analysis.CLASSIFY_DAYS` (the analysis still names one, from too little)."""
    text = regime_text(regime, days)
    return REGIME_TITLES.get(text, text)


def _wrapped(text: str, width: int) -> str:
    """``text`` in lines of about ``width`` characters as drawn ($\\sigma^3$ counts as two),
    broken first after the run's name (at its ": ")."""
    extra = len(text) - len(text.replace("$\\sigma^3$", "s3"))
    if len(text) - extra <= width:
        return text
    head, sep, body = text.partition(": ")
    lines = [head + ":"] if sep else []
    return "\n".join(lines + textwrap.wrap(body if sep else text, width + extra))


def _title(config, summary=None, store: RunStore | None = None, replica: int | None = None, width: int = 64) -> str:
    """Two or three lines: the run (wrapped at ``width``, so that a narrow figure keeps it whole),
    then Pe, W and the analysis."""
    pe = summary["pe"] if summary and "pe" in summary else config.motility.pe  # a replica's own
    w = summary["w"] if summary and "w" in summary else config.motility.w
    head = _wrapped(run_label(config, store, replica), width) + f"\nPe = {pe:g}, W = {w:g}"
    if summary:
        days = stored_days(store) if store is not None else config.n_steps * config.run.dt / config.light.tau_day
        head += (f"; mu/Lz = {summary['mu_over_lz']:.3f}, alpha = {summary['alpha']:.2f}: "
                 f"{regime_title(summary['regime'], days)}")
    return head


def depth_extent(c: np.ndarray, edges: np.ndarray, h: float, lz: float, share: float = ZOOM_SHARE) -> float:
    """The bottom of the zoomed depth axis [sigma]: the deepest edge above which ``share`` of the
    swimmers in the column lay, over every frame of ``c`` (frames, bins, any counts), at least H,
    with :data:`ZOOM_MARGIN` and two bins below; lz where the swarm reaches that far (or is empty)."""
    c = np.nan_to_num(np.asarray(c, np.float64)).reshape(-1, c.shape[-1])
    totals = c.sum(axis=1)
    c = c[totals > 0]
    if not len(c):
        return float(lz)
    below = np.cumsum(c, axis=1) >= share * c.sum(axis=1, keepdims=True) * (1 - 1e-12)
    deepest = edges[1:][below.argmax(axis=1)].max()
    dz = edges[1] - edges[0]
    return float(min(lz, max(deepest, h) * (1 + ZOOM_MARGIN) + 2 * dz))


def set_depth_axis(ax, axis: str, bottom: float, lz: float, dz: float, scale: float = 1.0) -> str:
    """Depth downward on ``ax`` (in units of ``scale``): to ``bottom`` for ``swarm``, the whole
    column for ``full``, a log depth below the top bin for ``log``. Returns the note that says
    which, for the figure's foot."""
    if axis == "log":
        # linear over the top bin (the surface layer, z = 0, has no logarithm), log below it
        ax.set_yscale("symlog", linthresh=dz / scale, linscale=0.15)
        ax.set_ylim(lz / scale, 0)
        decades = 10.0 ** np.arange(np.ceil(np.log10(dz / scale)), np.floor(np.log10(lz / scale)) + 1)
        ax.set_yticks(np.concatenate([[0.0], decades]))
        ax.yaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        return f"log depth (linear over the top bin, 0-{dz:g} $\\sigma$; output.depth_axis=full for a linear one)"
    if axis == "full" or bottom >= lz:
        ax.set_ylim(lz / scale, 0)
        return "the whole column" + (", where the swarm reached" if axis == "swarm" else "")
    ax.set_ylim(bottom / scale, 0)
    return (f"depth zoomed to the swarm: {100 * ZOOM_SHARE:g} % of it above z = {bottom:.0f} $\\sigma$ at "
            f"every output (of Lz = {lz:g}; output.depth_axis=full for the whole column)")


def _time_edges(t: np.ndarray) -> np.ndarray:
    """Edges between the frames' times (mid-points), half a step beyond the first and the last."""
    if len(t) == 1:
        return np.array([t[0] - 0.5, t[0] + 0.5])
    mid = 0.5 * (t[1:] + t[:-1])
    return np.concatenate([[t[0] - (mid[0] - t[0])], mid, [t[-1] + (t[-1] - mid[-1])]])


def _note(fig, text: str) -> None:
    """A grey line at the figure's foot (a supxlabel: the layout makes room for it)."""
    fig.supxlabel(text, x=0.01, ha="left", fontsize=7, color="#555555")


def _config(store: RunStore, replica: int | None):
    """The config of a run, or of one replica of a batch (its own niche, light and strategy)."""
    return store.config if replica is None else store.replica_configs()[replica]


def _depth_axis(store: RunStore, depth_axis: str | None) -> str:
    return depth_axis or getattr(store.config.output, "depth_axis", "swarm")


def concentration_map(store: RunStore, out: Path, replica: int | None = None, depth_axis: str | None = None) -> Path:
    """C_h(z, t) over the whole run with z_*(t)/H dashed (paper Fig. 3), its depth axis zoomed to
    where the swarm was (``depth_axis``, by default ``output.depth_axis``: ``swarm``, ``full``, ``log``)."""
    cfg = _config(store, replica)
    written = store.frames_written
    t_days = store.time() / cfg.light.tau_day
    c = store.c_h(replica)
    h = cfg.strategy.h
    edges = store.z_edges()
    fig, ax = plt.subplots(figsize=(8, 4.6), constrained_layout=True)
    c = np.asarray(c, np.float64)
    positive = c[c > 0]
    vmin = positive.min() if positive.size else 1e-9
    viridis = matplotlib.colormaps["viridis"]
    cmap = viridis.with_extremes(bad=viridis(0.0))  # empty bins (zero on the log scale) in the darkest colour
    mesh = ax.pcolormesh(_time_edges(t_days), edges / h, c.T, shading="flat", cmap=cmap,
                         norm=matplotlib.colors.LogNorm(vmin=vmin, vmax=max(c.max(), vmin * 10)))
    z_star = store.z_star(replica)
    ax.plot(t_days, z_star / h, "w--", lw=1.2, label="z$_*$(t)/H")
    ax.axhline(1.0, color="#e0b000", ls=":", lw=1.0, label="H")
    if written > 1:
        ax.set_xlim(t_days[0], t_days[-1])
    note = set_depth_axis(ax, _depth_axis(store, depth_axis), depth_extent(c, edges, h, cfg.domain.lz),
                          cfg.domain.lz, edges[1] - edges[0], h)
    ax.set_xlabel("time t / $\\tau_{day}$ [days]")
    ax.set_ylabel(f"depth z / H [H = {h:g} $\\sigma$]")
    fig.colorbar(mesh, ax=ax, label="C$_h$(z, t) [$\\sigma^{-3}$]")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(_title(cfg, _summary(store, replica), store, replica, width=90), fontsize=TITLE_SIZE)
    _note(fig, note)
    path = out / (f"concentration_r{replica}.png" if replica is not None else "concentration.png")
    return save_figure(fig, path)


def depth_profile_figure(store: RunStore, out: Path, replica: int | None = None,
                         depth_axis: str | None = None) -> Path:
    """n(z) as a histogram with its smoothed PDF, H marked (paper Fig. 4), on the depth axis of
    :func:`concentration_map`, drawn down to :data:`PDF_DECADES` below its peak."""
    cfg = _config(store, replica)
    c_all = np.asarray(store.c_h(replica), np.float64)
    t = torch.as_tensor(store.time())
    a = cfg.analysis
    n = depth_profile(torch.as_tensor(c_all), window_mask(t, cfg.light.tau_day, a.window_start, a.window_end))
    z = store.z()
    edges = store.z_edges()
    dz = cfg.domain.lz / cfg.output.bins
    pdf = (n / (n.sum() * dz)).numpy()
    smooth = smoothed_profile(torch.as_tensor(pdf), dz, bandwidth=max(2 * dz, 0.01 * cfg.domain.lz)).numpy()
    h = cfg.strategy.h
    fig, ax = plt.subplots(figsize=(5.6, 6.2), constrained_layout=True)
    positive = pdf[pdf > 0]
    peak = positive.max() if positive.size else 1e-8
    # a few decades below the peak, or just below the rarest bin where that lies higher
    floor = max(peak * 10.0**-PDF_DECADES, positive.min() / 3 if positive.size else 0.0)
    # a log scale: the peaks at H and at the surface are 10^2-10^3 above the tail that makes alpha
    ax.stairs(np.maximum(pdf, floor), edges / h, orientation="horizontal", baseline=floor,
              fill=True, color="#8e6bbf", alpha=0.75, label="n(z), histogram")
    ax.plot(np.maximum(smooth, floor), z / h, color="#d62728", lw=1.5, label="smoothed PDF")
    ax.axhline(1.0, color="#e0b000", ls="--", lw=1.2, label="H")
    ax.set_xscale("log")
    ax.set_xlim(floor, max(pdf.max(), floor) * 3)
    note = set_depth_axis(ax, _depth_axis(store, depth_axis), depth_extent(c_all, edges, h, cfg.domain.lz),
                          cfg.domain.lz, dz, h)
    ax.set_xlabel("PDF of depth [$\\sigma^{-1}$]")
    ax.set_ylabel(f"depth z / H [H = {h:g} $\\sigma$]")
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(_title(cfg, _summary(store, replica), store, replica), fontsize=TITLE_SIZE - 1)
    _note(fig, "\n".join(textwrap.wrap(note, 80)))
    path = out / (f"depth_profile_r{replica}.png" if replica is not None else "depth_profile.png")
    return save_figure(fig, path)


def trajectory_figure(store: RunStore, out: Path, track: int = 0) -> Path:
    """3-D trajectory of one swimmer, start and end marked, and its |vertical speed| / u0 (Fig. 2)."""
    cfg = store.config
    tracks = store.tracks(species=0 if store.species else None, track=track)
    pos, ori, w = (np.asarray(a, np.float64) for a in tracks)
    keep = ~np.isnan(pos).any(1)
    pos, ori, w = pos[keep], ori[keep], w[keep]
    vertical = np.abs(cfg.motility.u0 * -ori[:, 2] + w) / cfg.motility.u0  # |(u0 p + w up) . up| / u0
    fig = plt.figure(figsize=(10, 4.6))
    # no layout engine: constrained layout does not see a 3-D axes' z label, and put it over the
    # histogram's y label; the gap between the panels is set by hand instead
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.13, top=0.82, wspace=0.38)
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot(pos[:, 0], pos[:, 1], pos[:, 2], lw=0.6, color="#444444")
    ax.scatter(*pos[0], color="#2ca02c", s=40, label="start")
    ax.scatter(*pos[-1], color="#e377c2", s=40, label="end")
    ax.invert_zaxis()
    ax.set_xlabel("x [$\\sigma$]")
    ax.set_ylabel("y [$\\sigma$]")
    ax.set_zlabel("depth z [$\\sigma$]")
    extent = np.ptp(pos, axis=0)
    ax.set_title(f"(a) trajectory, vertical excursion {extent[2]:.3g} $\\sigma$", fontsize=9)
    ax.legend(fontsize=8, loc="upper left")
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.hist(vertical, bins=40, density=True, color="#1f77b4", alpha=0.8)
    ax2.set_xlabel("|vertical swimming speed| / u$_0$ [dimensionless]")
    ax2.set_ylabel("probability density [dimensionless]")
    ax2.set_title("(b) distribution of the vertical speed", fontsize=9)
    light = "day-night light" if cfg.light.enabled else "constant darkness"
    fig.suptitle(f"One swimmer, Pe = {cfg.motility.pe:g}, W = {cfg.motility.w:g}, {light}\n"
                 f"{run_label(cfg, store)}", fontsize=9)
    path = out / "trajectory.png"
    return save_figure(fig, path)


def side_view_video(store: RunStore, out: Path, max_frames: int = 240) -> Path:
    """Side view (x, z) of the tracked swimmers over the days, over C_h (like Videos S1-S4), as a GIF."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    cfg = store.config
    written = store.frames_written
    frames = np.unique(np.linspace(0, written - 1, min(written, max_frames)).astype(int))
    pos = np.asarray(store.tracks().position, np.float64)
    c = np.asarray(store.c_h(), np.float64)
    z_star = store.z_star()
    if store.species:  # the species together: their tracks side by side, C_h summed, the first's z_*
        pos, c, z_star = np.concatenate(list(pos), axis=1), c.sum(0), z_star[0]
    z = store.z()
    t_days = store.time() / cfg.light.tau_day
    fig, (ax, ax_c) = plt.subplots(1, 2, figsize=(7, 5), gridspec_kw={"width_ratios": [3, 1]}, sharey=True,
                                   constrained_layout=True)
    dots = ax.scatter([], [], s=4, color="#1f4e79")
    line = ax.axhline(z_star[0], color="#d62728", ls="--", lw=1, label="z$_*$")
    ax.axhline(cfg.strategy.h, color="#e0b000", ls=":", lw=1, label="H")
    ax.set_xlim(0, cfg.domain.lx)
    ax.set_ylim(cfg.domain.lz, 0)
    ax.set_xlabel("x [$\\sigma$]")
    ax.set_ylabel("depth z [$\\sigma$]")
    ax.legend(loc="lower right", fontsize=8)
    (profile,) = ax_c.plot(c[0], z, color="#8e6bbf")
    ax_c.set_xlim(0, max(np.nanmax(c), 1e-12))
    ax_c.set_xlabel("C$_h$ [$\\sigma^{-3}$]")
    label = run_label(cfg, store)
    fig.suptitle(f"Pe = {cfg.motility.pe:g}, W = {cfg.motility.w:g}; {label}", fontsize=8)
    title = ax.set_title("")

    def draw(k):
        p = pos[k]
        ok = ~np.isnan(p).any(1)
        dots.set_offsets(np.c_[p[ok, 0] % cfg.domain.lx, p[ok, 2]])
        line.set_ydata([z_star[k], z_star[k]])
        profile.set_xdata(c[k])
        title.set_text(f"tracked swimmers at t = {t_days[k]:.2f} days")
        return dots, line, profile, title

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    path = out / "swarm.gif"
    anim.save(path, writer=PillowWriter(fps=12))
    plt.close(fig)
    return path


#: One colour per species, in order (the figures' legends name them).
SPECIES_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")


def _species_c_h(store: RunStore, replica: int | None, species: int) -> np.ndarray:
    return np.asarray(store.c_h(replica, species), np.float64)


def species_concentration_map(store: RunStore, out: Path, replica: int | None = None,
                              depth_axis: str | None = None) -> Path:
    """A mixed swarm's C_h(z, t), one panel per species side by side on one colour scale, each
    with its own z_*(t) dashed and its niche H dotted (paper Fig. 3, per species)."""
    names = store.species
    configs = store.class_configs()
    base = 0 if replica is None else replica * len(names)
    cfg = configs[base]
    t_days = store.time() / cfg.light.tau_day
    maps = [_species_c_h(store, replica, k) for k in range(len(names))]
    positive = np.concatenate([m[m > 0] for m in maps]) if any((m > 0).any() for m in maps) else np.array([1e-9])
    norm = matplotlib.colors.LogNorm(vmin=positive.min(), vmax=max(max(m.max() for m in maps), positive.min() * 10))
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names) + 1, 4.2), sharey=True, constrained_layout=True,
                             squeeze=False)
    cmap = matplotlib.colormaps["viridis"]
    cmap = cmap.with_extremes(bad=cmap(0.0))  # empty bins (zero on the log scale) in the darkest colour
    summary = _summary(store, replica)
    for k, (ax, name, c) in enumerate(zip(axes[0], names, maps)):
        own = configs[base + k]
        mesh = ax.pcolormesh(t_days, store.z(), c.T, shading="nearest", cmap=cmap, norm=norm)
        z_star = store.z_star(replica, k)
        ax.plot(t_days, z_star, "w--", lw=1.1, label="z$_*$(t)")
        ax.axhline(own.strategy.h, color="#e0b000", ls=":", lw=1.0, label="H")
        ax.set_xlabel("t / $\\tau_{day}$ [days]")
        head = f"{name}: Pe = {own.motility.pe:g}, W = {own.motility.w:g}, N = {own.swarm.n}"
        if summary and "species" in summary:
            sp = summary["species"][k]
            head += "\n" + "\n".join(textwrap.wrap(f"mu/Lz = {sp['mu_over_lz']:.3f}, alpha = {sp['alpha']:.2f}: "
                                                   f"{regime_title(sp['regime'], stored_days(store))}", 48))
        ax.set_title(head, fontsize=8, color=SPECIES_COLOURS[k % len(SPECIES_COLOURS)])
        ax.legend(loc="lower right", fontsize=7)
    edges = store.z_edges()
    bottom = depth_extent(sum(maps), edges, max(configs[base + k].strategy.h for k in range(len(names))),
                          cfg.domain.lz)
    note = set_depth_axis(axes[0][0], _depth_axis(store, depth_axis), bottom, cfg.domain.lz, edges[1] - edges[0])
    axes[0][0].set_ylabel("z [$\\sigma$] (depth)")
    fig.colorbar(mesh, ax=axes[0].tolist(), label="C$_h$(z, t) [$\\sigma^{-3}$]")
    _note(fig, note)
    path = out / (f"concentration_r{replica}.png" if replica is not None else "concentration.png")
    return save_figure(fig, path)


def species_depth_profiles(store: RunStore, out: Path, replica: int | None = None,
                           depth_axis: str | None = None) -> Path:
    """A mixed swarm's n(z), each species' depth PDF in its own colour with its niche H, and the
    whole column's in grey (paper Fig. 4, per species)."""
    names = store.species
    configs = store.class_configs()
    base = 0 if replica is None else replica * len(names)
    t = torch.as_tensor(store.time())
    edges = store.z_edges()
    fig, ax = plt.subplots(figsize=(4.8, 5.6), constrained_layout=True)
    floor = np.inf
    total = 0.0
    pdfs = []
    for k in range(len(names)):
        own = configs[base + k]
        a = own.analysis
        n = depth_profile(torch.as_tensor(_species_c_h(store, replica, k)),
                          window_mask(t, own.light.tau_day, a.window_start, a.window_end)).numpy()
        total = total + n
        dz = own.domain.lz / own.output.bins
        pdf = n / (n.sum() * dz)
        pdfs.append(pdf)
        if (pdf > 0).any():
            floor = min(floor, max(pdf.max() * 10.0**-PDF_DECADES, pdf[pdf > 0].min() / 3))
    floor = floor if np.isfinite(floor) else 1e-8
    cfg = configs[base]
    dz = cfg.domain.lz / cfg.output.bins
    whole = total / (total.sum() * dz)
    ax.stairs(np.maximum(whole, floor), edges, orientation="horizontal", baseline=floor, fill=True, color="#bbbbbb",
              alpha=0.6, label="all species")
    summary = _summary(store, replica)
    for k, (name, pdf) in enumerate(zip(names, pdfs)):
        colour = SPECIES_COLOURS[k % len(SPECIES_COLOURS)]
        label = name
        if summary and "species" in summary:
            sp = summary["species"][k]
            label += f" (mu/Lz {sp['mu_over_lz']:.2f}, alpha {sp['alpha']:.1f})"
        ax.stairs(np.maximum(pdf, floor), edges, orientation="horizontal", baseline=floor, color=colour, lw=1.3,
                  label=label)
        ax.axhline(configs[base + k].strategy.h, color=colour, ls="--", lw=0.9)
    ax.set_xscale("log")
    ax.set_xlim(floor, max(max(p.max() for p in pdfs), floor) * 3)
    maps = sum(_species_c_h(store, replica, k) for k in range(len(names)))
    set_depth_axis(ax, _depth_axis(store, depth_axis), depth_extent(maps, edges, max(
        configs[base + k].strategy.h for k in range(len(names))), cfg.domain.lz), cfg.domain.lz, edges[1] - edges[0])
    ax.set_xlabel("PDF of depth [$\\sigma^{-1}$]")
    ax.set_ylabel("z [$\\sigma$] (depth); dashed: each species' H")
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(f"{len(names)} species, N = {store.config.swarm.n}", fontsize=TITLE_SIZE)
    path = out / (f"depth_profile_r{replica}.png" if replica is not None else "depth_profile.png")
    return save_figure(fig, path)


def flow_figure(store: RunStore, out: Path, replica: int | None = None) -> Path:
    """In a background flow: C_h(z, t) over the run, the window's n(z), and the flow's shear
    profile |omega|(z) (horizontal mean) with the critical 2 / tau_G of gyrotactic tumbling, all on
    one depth axis in sigma (docs/species_and_flow.md)."""
    from .flows.profile import depth_profile as flow_depth_profile

    cfg = _config(store, replica)
    t = store.time()
    z = store.z()
    c = np.asarray(store.c_h(replica), np.float64)
    if store.species:  # every species together
        c = c.sum(0)
        cfg = store.replica_configs()[replica or 0]
    a = cfg.analysis
    n = depth_profile(torch.as_tensor(c), window_mask(torch.as_tensor(t), cfg.light.tau_day, a.window_start,
                                                      a.window_end)).numpy()
    fine = np.linspace(0.0, cfg.domain.lz, 2001)
    flow = flow_depth_profile(cfg, fine)
    fig, (ax, ax_n, ax_s) = plt.subplots(1, 3, figsize=(10, 4.4), sharey=True, constrained_layout=True,
                                         gridspec_kw={"width_ratios": [3.2, 1, 1]})
    positive = c[c > 0]
    vmin = positive.min() if positive.size else 1e-9
    cmap = matplotlib.colormaps["viridis"]
    cmap = cmap.with_extremes(bad=cmap(0.0))
    mesh = ax.pcolormesh(t, z, c.T, shading="nearest", cmap=cmap,
                         norm=matplotlib.colors.LogNorm(vmin=vmin, vmax=max(c.max(), vmin * 10)))
    fig.colorbar(mesh, ax=ax, label="C$_h$(z, t) [$\\sigma^{-3}$]", location="left", pad=0.02)
    ax.set_ylim(cfg.domain.lz, 0)
    ax.set_xlabel("t [$\\tau_G$]")
    ax.set_ylabel("z [$\\sigma$] (depth)")
    summary = _summary(store, replica)
    head = f"{cfg.flow.kind} flow, Pe = {cfg.motility.pe:g}, N = {cfg.swarm.n}"
    if summary:
        head += f": mu = {summary['mu']:.1f} $\\sigma$, alpha = {summary['alpha']:.1f}"
    ax.set_title(head, fontsize=9)
    ax_n.plot(n, z, color="#8e6bbf", lw=1.2)
    ax_n.set_xscale("log")
    ax_n.xaxis.set_major_locator(matplotlib.ticker.LogLocator(numticks=3))
    if (n > 0).any():
        ax_n.set_xlim(n[n > 0].min() / 2, n.max() * 2)
    ax_n.set_xlabel("n(z) = <C$_h$> [$\\sigma^{-3}$]")
    window = summary["window_days"] if summary else None
    ax_n.set_title("window" if window is None else
                   f"t = {window[0] * cfg.light.tau_day:.0f}-{window[1] * cfg.light.tau_day:.0f} $\\tau_G$", fontsize=9)
    shear = flow["vorticity"]
    ax_s.plot(shear, fine, color="#1f77b4", lw=1.4, label="|$\\omega$|, shear")
    if cfg.motility.tau_g is not None:
        critical = 2.0 / cfg.motility.tau_g
        ax_s.axvline(critical, color="#d62728", ls="--", lw=1.1, label="2 / $\\tau_G$")
        over = shear > critical
        if over.any():  # where gyrotactic swimmers tumble: the edges on the map, shaded beside it
            top, bottom = fine[over].min(), fine[over].max()
            for edge in (top, bottom):
                ax.axhline(edge, color="#ff7f7f", ls=":", lw=0.9)
            for axis in (ax_n, ax_s):
                axis.axhspan(top, bottom, color="#d62728", alpha=0.12, lw=0)
    ax_s.set_xlabel("|$\\omega$| [$\\tau_G^{-1}$]")
    ax_s.legend(fontsize=7, loc="lower right")
    ax_s.set_title("flow", fontsize=9)
    path = out / (f"flow_r{replica}.png" if replica is not None else "flow.png")
    return save_figure(fig, path)


def make_run_figures(store: RunStore, out: str | Path, depth_axis: str | None = None) -> list[Path]:
    """Every figure a run makes: Figs. 3 and 4 (per replica in a batch), Fig. 2 for single
    swimmers, the video when ``output.video`` is set; ``depth_axis`` (``swarm``, ``full``,
    ``log``) in place of the run's ``output.depth_axis``."""
    out = Path(out)
    cfg = store.config
    paths = []
    replicas = range(store.n_replicas) if store.batched else [None]
    mixed = bool(store.species)
    for r in replicas:
        if mixed:
            paths.append(species_concentration_map(store, out, r, depth_axis))
            paths.append(species_depth_profiles(store, out, r, depth_axis))
        else:
            paths.append(concentration_map(store, out, r, depth_axis))
            paths.append(depth_profile_figure(store, out, r, depth_axis))
        if cfg.flow.kind != "none":
            paths.append(flow_figure(store, out, r))
    if cfg.swarm.n == 1 and cfg.output.tracks >= 1 and not store.batched:
        paths.append(trajectory_figure(store, out))
    if cfg.output.video and cfg.output.tracks >= 1 and not store.batched:
        paths.append(side_view_video(store, out))
    return paths


def _summary(store: RunStore, replica: int | None):
    analysis = store.attrs.get("analysis")
    if not analysis:
        return None
    if replica is None:
        return analysis
    return analysis["replicas"][replica]
