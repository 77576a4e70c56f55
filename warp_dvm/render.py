"""``python -m warp_dvm.render RUN``: the swarm of a run's snapshots (``snapshots.gsd``, written
with ``output.snapshots_every``), drawn.

    python -m warp_dvm.render RUN                        # the last snapshot: RUN/snapshot_STEP.png
    python -m warp_dvm.render RUN --snapshot 0 --colour phenotype
    python -m warp_dvm.render RUN --video                # every snapshot: RUN/snapshots.mp4 (or .gif)

A picture is the column in 3-D beside its side view (x against depth): every swimmer a dot,
coloured by its depth, its phenotype w_down,i or its species. The column is tall and thin (40 x
40 x 4000 sigma at the small scale), so the 3-D box is drawn four times taller than wide, not
to scale, and both panels show the depths the swarm reaches (``--full-column`` for all of it).
The video holds every snapshot (at most ``--max-frames``), on axes that stay put: an MP4 where
ffmpeg is installed, else a GIF (pillow); the last line says which it made.

Nothing is written until a picture or a video is whole: each goes to a file beside its place and
is renamed into it, so a render that fails leaves the files of an earlier one as they were, and
the snapshots are only read.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
from pathlib import Path

import numpy as np

from .figures import SPECIES_COLOURS
from .snapshots import SNAPSHOT_NAME, read_snapshot
from .store_files import PARTIAL_SUFFIX, StoreError

COLOURINGS = ("depth", "phenotype", "species")
#: Height of the 3-D box over its width: tall enough to read as a column, short enough that the
#: swimmers at one depth do not fall on one line.
COLUMN_ASPECT = 4.0
#: The depths drawn reach this far below the deepest swimmer (and H).
MARGIN = 0.1


class RenderError(Exception):
    """Bad input to the renderer: one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, as every other command of the package
        raise RenderError(message)


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m warp_dvm.render", description=__doc__.split("\n\n")[0],
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", type=Path, help="a run folder holding snapshots.gsd, or the file itself")
    parser.add_argument("--snapshot", type=int, default=-1, help="which snapshot: 0 the first, -1 the last (default)")
    parser.add_argument("--colour", "--color", dest="colour", default="depth",
                        help=f"colour the swimmers by {', '.join(COLOURINGS)} (default depth)")
    parser.add_argument("--video", action="store_true", help="also a video over every snapshot")
    parser.add_argument("--replica", type=int, default=0, help="the replica of a batched run (default 0)")
    parser.add_argument("--full-column", action="store_true", help="draw the whole column, not only the swarm's depths")
    parser.add_argument("--fps", type=int, default=10, help="frames per second of the video (default 10)")
    parser.add_argument("--max-frames", type=int, default=300, help="at most this many snapshots in the video")
    parser.add_argument("--out", type=Path, default=None, help="the folder to write into (default: the run's)")
    return parser


def snapshot_file(run: Path) -> Path:
    return run / SNAPSHOT_NAME if run.is_dir() else run


def _store_config(path: Path):
    """The run's config and store where ``run.zarr`` lies beside the snapshots (for the niche H,
    the titles); (None, None) without one."""
    from .store import STORE_NAME, RunStore

    try:
        store = RunStore.open(path.parent / STORE_NAME)
        return store.config, store
    except (StoreError, OSError, KeyError):
        return None, None


def _select(snap: dict, replica: int) -> dict:
    """The swimmers of ``replica`` still in the column (those that left through the bottom are not drawn)."""
    keep = (snap["replica"] == replica) & (snap["position"][:, 2] <= snap["box"][2])
    out = {key: value[keep] for key, value in snap.items() if isinstance(value, np.ndarray)}
    out["left"] = int(((snap["replica"] == replica) & ~keep).sum())
    return {**snap, **out}


def colour_values(snap: dict, colour: str, u0: float):
    """The values the dots are coloured by, their colour map, the colour bar's label and range."""
    if colour == "depth":
        return snap["position"][:, 2], "viridis", "depth z [$\\sigma$]"
    if colour == "phenotype":
        return snap["w_down"] / u0, "plasma", "phenotype w$_{down,i}$ / u$_0$ [dimensionless]"
    return snap["species"].astype(float), "tab10", "species"


class Picture:
    """The two panels of a snapshot, made once and updated frame by frame for the video."""

    def __init__(self, box, bottom: float, h: float | None, colour: str, vrange, species_names, title: str):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        self.plt = plt
        lx, ly, lz = box
        self.fig = fig = plt.figure(figsize=(10.5, 6.4))
        fig.subplots_adjust(left=0.0, right=0.9, bottom=0.09, top=0.88, wspace=0.1)
        grid = fig.add_gridspec(1, 2, width_ratios=[0.8, 1.25])
        self.ax3 = ax3 = fig.add_subplot(grid[0], projection="3d")
        self.ax2 = ax2 = fig.add_subplot(grid[1])
        if colour == "species":  # one colour a species, named in the legend rather than on a colour bar
            k = len(species_names)
            cmap = matplotlib.colors.ListedColormap(SPECIES_COLOURS[:k] if k <= len(SPECIES_COLOURS)
                                                    else matplotlib.colormaps["tab20"].colors[:k])
            norm = matplotlib.colors.BoundaryNorm(np.arange(k + 1) - 0.5, k)
        else:
            cmap = matplotlib.colormaps["viridis" if colour == "depth" else "plasma"]
            norm = matplotlib.colors.Normalize(*vrange)
        kw = dict(cmap=cmap, norm=norm, s=4, linewidths=0, alpha=0.85)
        self.dots3 = ax3.scatter([], [], [], c=np.empty(0), depthshade=False, **kw)
        self.dots2 = ax2.scatter([], [], c=np.empty(0), **kw)
        ax3.set_box_aspect((1.0, ly / lx, COLUMN_ASPECT), zoom=1.1)
        ax3.set_xlim(0, lx)
        ax3.set_ylim(0, ly)
        ax3.set_xticks([0, lx])  # two ticks: more crowd the narrow box's sides
        ax3.set_yticks([ly])  # its 0 would sit on x's lx at the corner
        ax3.set_zlim(bottom, 0)  # depth downward
        ax3.view_init(elev=14, azim=-55)
        ax3.set_xlabel("x [$\\sigma$]", labelpad=-2)
        ax3.set_ylabel("y [$\\sigma$]", labelpad=-2)
        ax3.set_zlabel("depth z [$\\sigma$]", labelpad=6)
        ax3.tick_params(labelsize=7, pad=0)
        box = ax3.get_position()  # over the 3-D box, which draws past its axes' top
        fig.text((box.x0 + box.x1) / 2, 0.925, "the column in 3-D (height not to scale)", ha="center", fontsize=9)
        ax2.set_xlim(0, lx)
        ax2.set_ylim(bottom, 0)
        ax2.set_xlabel("x [$\\sigma$]")
        ax2.set_ylabel("depth z [$\\sigma$]")
        ax2.set_title("side view", fontsize=9)
        if h is not None and h <= bottom:
            ax2.axhline(h, color="#e0b000", ls="--", lw=1, label="niche depth H")
        if colour == "species":
            for k, name in enumerate(species_names):
                ax2.scatter([], [], color=cmap(k), s=12, label=name)
        if ax2.get_legend_handles_labels()[0]:
            ax2.legend(loc="lower right", fontsize=8)
        label = colour_values({"position": np.zeros((0, 3)), "w_down": np.zeros(0), "species": np.zeros(0)},
                              colour, 1.0)[2]
        if colour != "species":
            fig.colorbar(self.dots2, ax=[ax3, ax2], fraction=0.03, pad=0.02, label=label)
        self.title = fig.suptitle(title, fontsize=10)

    def draw(self, snap: dict, values, heading: str) -> None:
        pos = snap["position"]
        self.dots3._offsets3d = (pos[:, 0], pos[:, 1], pos[:, 2])
        self.dots3.set_array(values)
        self.dots2.set_offsets(np.c_[pos[:, 0], pos[:, 2]])
        self.dots2.set_array(values)
        self.ax2.set_title(heading, fontsize=9)

    def save(self, path: Path) -> Path:
        return _atomic(path, lambda tmp: self.fig.savefig(tmp, dpi=120, format="png"))

    def close(self) -> None:
        self.plt.close(self.fig)


def _atomic(path: Path, write) -> Path:
    """``write(tmp)`` into a file beside ``path``, renamed into place once whole."""
    tmp = path.with_name(f".{path.stem}{PARTIAL_SUFFIX}{path.suffix}")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _heading(snap: dict, tau_day: float | None, count: int, index: int) -> str:
    t = snap["time"]
    when = f"t = {t / tau_day:.3g} days" if tau_day and np.isfinite(t) else f"t = {t:.4g} $\\tau_G$"
    left = f"; {snap['left']} left through the bottom" if snap.get("left") else ""
    index %= count
    return (f"snapshot {index + 1} of {count} (--snapshot {index}), step {snap['step']}, {when}: "
            f"{len(snap['position'])} swimmers{left}")


def render(run: Path, snapshot: int = -1, colour: str = "depth", video: bool = False, replica: int = 0,
           full_column: bool = False, fps: int = 10, max_frames: int = 300, out: Path | None = None) -> list[tuple]:
    """Draw snapshot ``snapshot`` of ``run`` (and, with ``video``, every snapshot): returns
    [(path, what)], what naming the picture or the video's kind. Raises RenderError for bad input."""
    if colour not in COLOURINGS:
        raise RenderError(f"--colour: unknown colouring {colour!r}: use {', '.join(COLOURINGS)}")
    for name, value in (("--fps", fps), ("--max-frames", max_frames)):
        if value < 1:
            raise RenderError(f"{name}: must be at least 1, got {value}")
    path = snapshot_file(Path(run))
    if not Path(run).exists():
        raise RenderError(f"{run}: no such run folder or file")
    try:
        snap = read_snapshot(path, snapshot)
    except StoreError as err:
        raise RenderError(str(err)) from None
    count = snap["count"]
    if not 0 <= replica <= int(snap["replica"].max()):
        raise RenderError(f"--replica: the snapshots hold replicas 0 to {int(snap['replica'].max())}, not {replica}")
    config, store = _store_config(path)
    u0 = config.motility.u0 if config is not None else 1.0
    h = config.strategy.h if config is not None else None
    tau_day = config.light.tau_day if config is not None else None
    indices = np.unique(np.linspace(0, count - 1, min(count, max_frames)).astype(int)) if video else [snapshot]
    frames = [read_snapshot(path, k) for k in indices] if video else [snap]
    chosen = [_select(s, replica) for s in frames]
    shown = _select(snap, replica)
    lz = snap["box"][2]
    deepest = max((float(s["position"][:, 2].max()) for s in chosen if len(s["position"])), default=lz)
    bottom = lz if full_column else min(lz, max(deepest, h or 0.0) * (1 + MARGIN))
    values = [colour_values(s, colour, u0)[0] for s in chosen]
    if colour == "species":
        vrange = None  # each species its own colour (Picture), no range
    else:
        everything = np.concatenate([v for v in values if len(v)] or [np.zeros(1)])
        vrange = (float(everything.min()), float(max(everything.max(), everything.min() + 1e-9)))
    if colour == "depth":
        vrange = (0.0, bottom)
    from .figures import run_label

    title = (run_label(config, store, replica if snap["replica"].max() > 0 else None) if config is not None
             else f"{path}") + f"; colour: {colour}"
    picture = Picture(snap["box"], bottom, h, colour, vrange, snap["species_names"], title)
    out = Path(out) if out is not None else path.parent
    made = []
    try:
        out.mkdir(parents=True, exist_ok=True)
        picture.draw(shown, colour_values(shown, colour, u0)[0], _heading(shown, tau_day, count, snapshot))
        made.append((picture.save(out / f"snapshot_{snap['step']}.png"), "picture"))
        if video:
            made.append(_video(picture, chosen, values, tau_day, count, indices, fps, out))
    finally:
        picture.close()
    return made


def _video(picture: Picture, chosen, values, tau_day, count, indices, fps, out: Path) -> tuple:
    """Every chosen snapshot (``indices`` in the file) on the picture's axes, as a video."""
    from matplotlib import animation

    def draw(k):
        picture.draw(chosen[k], values[k], _heading(chosen[k], tau_day, count, int(indices[k])))
        return picture.dots2, picture.dots3

    anim = animation.FuncAnimation(picture.fig, draw, frames=len(chosen), blit=False)
    if animation.writers.is_available("ffmpeg") and shutil.which("ffmpeg"):
        path, writer, what = out / "snapshots.mp4", animation.FFMpegWriter(fps=fps), "MP4 (ffmpeg)"
    else:
        path, writer, what = out / "snapshots.gif", animation.PillowWriter(fps=fps), "GIF (pillow: no ffmpeg found)"
    _atomic(path, lambda tmp: anim.save(tmp, writer=writer, dpi=100))
    return path, f"video, {what}, {len(chosen)} frames"


def main(argv: list[str] | None = None) -> int:
    try:
        args = _parser().parse_args(argv)
        made = render(args.run, args.snapshot, args.colour, args.video, args.replica, args.full_column, args.fps,
                      args.max_frames, args.out)
    except RenderError as err:
        print(f"warp_dvm.render: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # the picture or the video cannot be written (a full disk): nothing else was
        print(f"warp_dvm.render: error: {err.filename or 'a file'}: cannot write ({err.strerror or err})",
              file=sys.stderr)
        return 1
    for path, what in made:
        print(f"{what}: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
