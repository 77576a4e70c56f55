"""A first run, and its store read with xarray.

Runs the Deep DVM preset (the paper's Fig. 3c) from the command line, exactly as

    python -m warp_dvm +experiment=deep_dvm run.days=1 hydra.run.dir=outputs/examples/first_run/run

then opens the store with ``warp_dvm.open_run`` (an xarray Dataset with CF attributes) and draws
C_h(z, t), the time-averaged profile n(z) and the depths of the tracked swimmers, each straight
from the Dataset. ``--quick`` runs a few dozen swimmers for a few hundred steps instead (the
test suite's scale); the default, one day at the small scale, takes a minute or two on a laptop.

    python examples/first_run.py [--out DIR] [--quick]
"""

import argparse
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402

import warp_dvm  # noqa: E402
from warp_dvm.figures import days_text, run_size  # noqa: E402
from warp_dvm.runner import regime_text  # noqa: E402
from warp_dvm.store import RunStore  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", type=Path, default=Path("outputs/examples/first_run"))
parser.add_argument("--quick", action="store_true", help="a tiny run (the tests' scale)")
args = parser.parse_args()
run_dir = args.out / "run"

# 1. The run: the preset at the small scale (a CPU) or the paper scale (a GPU), for one day.
size = (["swarm.n=40", "domain.lx=8", "domain.ly=8", "run.steps=1500", "output.every=50"] if args.quick
        else ["run.days=1", "output.every=500"])
subprocess.run([sys.executable, "-m", "warp_dvm", "+experiment=deep_dvm", *size, "run.overwrite=true",
                "output.figures=false", f"hydra.run.dir={run_dir}"], check=True)

# 2. The store as an xarray Dataset: C_h(time, z), the tracks, the config and the analysis.
ds = warp_dvm.open_run(run_dir)
print(ds)
attrs = warp_dvm.decoded_attrs(ds)  # the config and the analysis, JSON text in ds.attrs (netCDF-safe)
config, summary = attrs["config"], attrs["analysis"]
days = ds.time / config["light"]["tau_day"]
print(f"size: {run_size(RunStore.open(run_dir).config)}")
regime = regime_text(summary["regime"], float(days[-1]))  # "too short to classify" under a day
print(f"mu/Lz = {summary['mu_over_lz']:.3f}, alpha = {summary['alpha']:.2f}: {regime}")

# 3. The figure, from the Dataset alone.
fig, axes = plt.subplots(1, 3, figsize=(13, 4.4), constrained_layout=True, gridspec_kw={"width_ratios": [2.2, 1, 1.6]})
c_h = ds.C_h.assign_coords(days=days).where(ds.C_h > 0)  # empty bins blank on the log scale
c_h.plot(ax=axes[0], x="days", y="z", yincrease=False, norm=matplotlib.colors.LogNorm(), cmap="viridis",
         cbar_kwargs={"label": "C$_h$ [$\\sigma^{-3}$]"})
axes[0].set_facecolor(matplotlib.colormaps["viridis"](0.0))  # empty bins in the darkest colour
axes[0].plot(days, ds.z_star, "w--", lw=1, label="target depth z$_*$")
axes[0].set_xlabel("time [days]")
axes[0].xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(5))
axes[0].set_ylabel("depth z [$\\sigma$]")
axes[0].legend(loc="lower right", fontsize=8)
axes[0].set_title("(a) C$_h$(z, t)", fontsize=9)

profile = ds.C_h.mean("time")  # n(z): the profile averaged over the run
axes[1].semilogx(profile.where(profile > 0), ds.z, color="#8e6bbf")
axes[1].axhline(config["strategy"]["h"], color="#e0b000", ls="--", lw=1, label="niche H")
axes[1].set_ylim(ds.z.max(), 0)
axes[1].set_xlabel("n(z) = <C$_h$>$_t$ [$\\sigma^{-3}$]")
axes[1].set_ylabel("depth z [$\\sigma$]")
axes[1].legend(fontsize=8)
axes[1].set_title("(b) depth profile", fontsize=9)

depth = ds.track_position.sel(xyz="z").assign_coords(days=days)
depth.plot.line(ax=axes[2], x="days", hue="track", add_legend=False, lw=0.7, yincrease=False)
axes[2].set_xlabel("time [days]")
axes[2].xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(5))
axes[2].set_ylabel("depth z [$\\sigma$]")
axes[2].set_title(f"(c) the {ds.sizes['track']} tracked swimmers", fontsize=9)

fig.suptitle(f"First run: deep_dvm, {ds.attrs['scale']} scale, N = {config['swarm']['n']}, "
             f"Pe = {config['motility']['pe']:g}, W = {config['motility']['w']:g}, {days_text(float(days[-1]))}; "
             f"mu/Lz = {summary['mu_over_lz']:.3f}, alpha = {summary['alpha']:.2f}: {regime}", fontsize=9)
path = args.out / "first_run.png"
fig.savefig(path, dpi=110)
print(f"figure: {path}")
