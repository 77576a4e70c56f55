"""A custom sweep: the nocturnal niche depth H, a parameter outside the phase diagram.

Hydra's multirun sweeps any config key; one job per value, each a run folder of its own:

    python -m warp_dvm -m +experiment=deep_dvm strategy.h=200,400,800 run.days=1 \\
        hydra.sweep.dir=outputs/examples/custom_sweep/sweep

Then the runs are opened with ``warp_dvm.open_run``, stacked along a new ``H`` dimension with
xarray, and compared: the depth profile n(z) of each H and the swarm's mean depth against H.
``--quick`` runs a few dozen swimmers for a few hundred steps instead (the test suite's scale).

    python examples/custom_sweep.py [--out DIR] [--quick]
"""

import argparse
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import xarray as xr  # noqa: E402

import warp_dvm  # noqa: E402
from warp_dvm.figures import days_text, run_size  # noqa: E402
from warp_dvm.runner import regime_text  # noqa: E402
from warp_dvm.store import RunStore  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", type=Path, default=Path("outputs/examples/custom_sweep"))
parser.add_argument("--quick", action="store_true", help="a tiny sweep (the tests' scale)")
args = parser.parse_args()
sweep_dir = args.out / "sweep"
niches = [200, 400, 800]

# 1. The sweep: one Hydra job per H (Hydra's basic launcher runs them one after the other; a
# launcher plug-in such as hydra/launcher=joblib or slurm_gpu runs them side by side).
size = (["swarm.n=40", "domain.lx=8", "domain.ly=8", "run.steps=1500", "output.every=50"] if args.quick
        else ["run.days=1", "output.every=500"])
subprocess.run([sys.executable, "-m", "warp_dvm", "-m", "+experiment=deep_dvm",
                f"strategy.h={','.join(map(str, niches))}", *size, "output.figures=false", "run.overwrite=true",
                f"hydra.sweep.dir={sweep_dir}"], check=True)

# 2. The runs, one Dataset along H. Each job's folder is its number; the config says its H.
runs = [warp_dvm.open_run(path.parent) for path in sorted(sweep_dir.glob("*/run.zarr"))]
attrs = [warp_dvm.decoded_attrs(ds) for ds in runs]  # the config and analysis, JSON text in ds.attrs
h = [a["config"]["strategy"]["h"] for a in attrs]
sweep = xr.concat([ds[["C_h", "z_star"]] for ds in runs], dim=xr.DataArray(h, dims="H", name="H"))
n_z = sweep.C_h.mean("time")  # n(z) of each H
mu = (n_z * sweep.z).sum("z") / n_z.sum("z")  # mean depth of the swarm
lz = attrs[0]["config"]["domain"]["lz"]
print(f"size: {len(runs)} runs (H = {', '.join(f'{v:g}' for v in h)}) of "
      f"{run_size(RunStore.open(sorted(sweep_dir.glob('*/run.zarr'))[0]).config)}")
days = float(runs[0].time[-1]) / attrs[0]["config"]["light"]["tau_day"]
for value, a, m in zip(h, attrs, mu.values):  # a run of less than a day has no regime yet
    print(f"H = {value:g}: mu/Lz = {m / lz:.3f}; {regime_text(a['analysis']['regime'], days)}")

# 3. The figure.
fig, (ax, ax_mu) = plt.subplots(1, 2, figsize=(10, 4.4), constrained_layout=True)
for value, color in zip(h, ["#1f77b4", "#2ca02c", "#d62728"]):
    profile = n_z.sel(H=value)
    ax.semilogx(profile.where(profile > 0), sweep.z, color=color, label=f"H = {value:g} $\\sigma$")
    ax.axhline(value, color=color, ls=":", lw=1)
ax.set_ylim(lz, 0)
ax.set_xlabel("n(z) = <C$_h$>$_t$ [$\\sigma^{-3}$]")
ax.set_ylabel("depth z [$\\sigma$]")
ax.set_title("(a) depth profile per niche depth H (dotted: H)", fontsize=9)
ax.legend(fontsize=8, loc="lower right")
ax_mu.plot(h, mu, "o-", color="k", label="mean depth $\\mu$")
ax_mu.plot(h, h, ":", color="#888888", label="$\\mu$ = H")
ax_mu.set_xlabel("niche depth H [$\\sigma$]")
ax_mu.set_ylabel("mean depth of the swarm $\\mu$ [$\\sigma$]")
ax_mu.set_title("(b) where the swarm sits", fontsize=9)
ax_mu.legend(fontsize=8)
cfg = attrs[0]["config"]
days = float(runs[0].time[-1]) / cfg["light"]["tau_day"]
fig.suptitle(f"Sweep of strategy.h: deep_dvm, {runs[0].attrs['scale']} scale, N = {cfg['swarm']['n']}, "
             f"Pe = {cfg['motility']['pe']:g}, W = {cfg['motility']['w']:g}, {days_text(days)} per run", fontsize=9)
path = args.out / "custom_sweep.png"
fig.savefig(path, dpi=110)
print(f"figure: {path}")
