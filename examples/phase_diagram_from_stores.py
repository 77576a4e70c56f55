"""The phase diagram from stored runs.

A small grid of (Pe, W) as one batched Simulation (every point a replica: one kernel launch per
step for the whole grid), written to one store:

    python -m warp_dvm +sweep=phase_diagram sweep.mode=batched "sweep.pe=[0.1,1,10]" \\
        "sweep.w=[0.2,0.8,1.2]" swarm.n=100 domain.lx=4 domain.ly=4 run.days=1 \\
        hydra.run.dir=outputs/examples/phase_diagram/sweep

then the diagram is made again from the stores alone, as ``python -m warp_dvm.phase_diagram
SWEEP_DIR`` does: ``aggregate`` stacks every run's n(z) (a job sweep's many stores or a batch's
one) and classifies all points in one pass, ``write_phase`` writes ``phase.zarr``, which xarray
reads. The figure shows mu / Lz on the grid with each point's regime, and the profiles n(z)
behind it. ``--quick`` runs a few dozen swimmers for a few hundred steps (the tests' scale).

    python examples/phase_diagram_from_stores.py [--out DIR] [--quick]
"""

import argparse
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from warp_dvm.figures import run_size  # noqa: E402
from warp_dvm.phase_diagram import aggregate, make_phase_figures, phase_label, write_phase  # noqa: E402
from warp_dvm.runner import regime_text  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", type=Path, default=Path("outputs/examples/phase_diagram"))
parser.add_argument("--quick", action="store_true", help="a tiny grid (the tests' scale)")
args = parser.parse_args()
sweep_dir = args.out / "sweep"

# 1. The runs: 3 x 3 points at N = 100 in 4 x 4 sigma^2 (the small scale's swimmers per area).
pe, w = ("0.1,10", "0.2,1.2") if args.quick else ("0.1,1,10", "0.2,0.8,1.2")
size = ["swarm.n=40", "domain.lx=8", "domain.ly=8", "run.steps=1500", "output.every=50"] if args.quick else [
    "swarm.n=100", "domain.lx=4", "domain.ly=4", "run.days=1", "output.every=500"]
subprocess.run([sys.executable, "-m", "warp_dvm", "+sweep=phase_diagram", "sweep.mode=batched",
                f"sweep.pe=[{pe}]", f"sweep.w=[{w}]", *size, "output.figures=false",
                "run.overwrite=true", f"hydra.run.dir={sweep_dir}"], check=True)

# 2. From the stores: every run's n(z), mu / Lz, alpha and regime, and the paper's Fig. 5 panels.
phase = aggregate(sweep_dir)
write_phase(phase, sweep_dir)
make_phase_figures(phase, sweep_dir)  # phase_diagram.png, phase_theory.png
grid = xr.open_zarr(sweep_dir / "phase.zarr", group="grid")
runs = xr.open_zarr(sweep_dir / "phase.zarr")
regimes = runs.attrs["regimes"]
days = phase.config.n_steps * phase.config.run.dt / phase.config.light.tau_day
print(f"size: {grid.sizes['pe']} x {grid.sizes['w']} (Pe, W) points of {run_size(phase.config)}")
print(grid.mu_over_lz.to_pandas())

# 3. The figure: the grid from phase.zarr, and the profiles behind it.
fig, (ax, ax_n) = plt.subplots(1, 2, figsize=(11, 4.6), constrained_layout=True)
mesh = ax.pcolormesh(np.log10(grid.pe), grid.w, grid.mu_over_lz.T, cmap="coolwarm", vmin=0, vmax=0.6,
                     shading="nearest")
fig.colorbar(mesh, ax=ax, label="$\\mu / L_z$ [dimensionless]")
for i, pe in enumerate(grid.pe.values):
    for j, w in enumerate(grid.w.values):
        # a run of less than a day has no regime yet: "too short to classify"
        name = regime_text(regimes[int(grid.regime[i, j])], days).split(" (")[0].replace("_", " ")
        ax.text(np.log10(pe), w, f"{name}\n{float(grid.mu_over_lz[i, j]):.2f}", ha="center", va="center", fontsize=7)
ax.set_xlabel("log$_{10}$ Pe [dimensionless]")
ax.set_ylabel("W = w$_{down}$ / w$_{up}$ [dimensionless]")
ax.set_title("(a) mu / Lz and the regime of each point", fontsize=9)
lz = phase.config.domain.lz
for k in range(runs.sizes["run"]):
    n_z = runs.n_z[k]
    ax_n.semilogx(n_z.where(n_z > 0), runs.z / lz, lw=0.9,
                  label=f"Pe = {float(runs.pe[k]):g}, W = {float(runs.w[k]):g}")
ax_n.set_ylim(1, 0)
ax_n.set_xlabel("n(z) [$\\sigma^{-3}$]")
ax_n.set_ylabel("depth z / L$_z$ [dimensionless]")
ax_n.set_title("(b) the profiles n(z) of the runs", fontsize=9)
ax_n.legend(fontsize=6, ncol=2, loc="lower right")
fig.suptitle(phase_label(phase), fontsize=9)
path = args.out / "phase_diagram.png"
fig.savefig(path, dpi=110)
print(f"figure: {path}")
