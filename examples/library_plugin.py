"""warp_dvm as a library, with a strategy of one's own.

No Hydra and no files: a ``Config`` from a dict, a ``Simulation`` of three replicas that differ
only in a parameter of the plug-in strategy ``glide:Glide`` (examples/glide.py), advanced step
by step, its frames read as NumPy arrays. The three replicas run as one batch: one kernel
launch per step for all of them.

Swimmers start spread over a 200 sigma column and glide toward the niche H = 50 sigma. They
settle a little above it, where the strategy's downward w balances the gyrotactic upswimming
u0 <up . p>: at w = -u0 <up . p>, z - H = scale * artanh(-u0 <up . p> / speed), an offset that
grows with ``scale``. ``--quick`` takes fewer swimmers and steps (the test suite's scale).

    python examples/library_plugin.py [--out DIR] [--quick]
"""

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from warp_dvm import Config, Replica, Simulation  # noqa: E402
from warp_dvm.figures import run_size  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", type=Path, default=Path("outputs/examples/library_plugin"))
parser.add_argument("--quick", action="store_true", help="fewer swimmers and steps (the tests' scale)")
args = parser.parse_args()
args.out.mkdir(parents=True, exist_ok=True)
sys.path.insert(0, str(Path(__file__).resolve().parent))  # where glide.py is

n, steps, every = (100, 4000, 400) if args.quick else (1000, 40000, 1000)
h = 50.0
config = Config.from_dict({
    "swarm": {"n": n, "initial": "uniform"},
    "domain": {"lx": 10.0, "ly": 10.0, "lz": 200.0},
    "motility": {"pe": 10.0, "w": 0.8},
    "strategy": {"kind": "glide:Glide", "h": h, "params": {"speed": 2.0, "scale": 10.0}},
    "output": {"every": every, "bins": 80, "tracks": 0},
    "run": {"device": "auto", "dt": 0.002, "steps": steps},
})
scales = [5.0, 20.0, 60.0]
replicas = [Replica(pe=10.0, w=0.8, seed=k, overrides={"strategy.params": {"speed": 2.0, "scale": s}})
            for k, s in enumerate(scales)]
sim = Simulation(config, replicas)

depths = []  # (frame, replica, swimmer)
while sim.step < steps:
    sim.advance(every)
    depths.append(sim.positions()[..., 2])
frames = sim.frames()  # the recorded frames since the start: C_h counts, n_active, <up.p>, ...
print(f"size: {sim.n_replicas} replicas of {run_size(config)}")
print(f"{sim.step} steps of {sim.n_replicas} x {sim.n} swimmers on {sim.device}")

t = frames.step * config.run.dt
z = (np.arange(config.output.bins) + 0.5) * config.domain.lz / config.output.bins
fig, (ax, ax_p) = plt.subplots(1, 2, figsize=(10, 4.4), constrained_layout=True)
colors = ["#1f77b4", "#2ca02c", "#d62728"]
for r, (scale, color) in enumerate(zip(scales, colors)):
    counts = frames.counts[r]  # (frame, bin)
    mean = (counts * z).sum(1) / counts.sum(1)
    ax.plot(t, mean, color=color, label=f"scale = {scale:g} $\\sigma$")
    up = frames.p_up_mean[r, -1]
    offset = scale * np.arctanh(-up / 2.0)
    ax.axhline(h + offset, color=color, ls=":", lw=1)
    ax_p.hist(depths[-1][r], bins=np.linspace(0, config.domain.lz, 80), histtype="step", color=color, density=True,
              label=f"scale = {scale:g} $\\sigma$")
ax.axhline(h, color="#e0b000", ls="--", lw=1, label="niche H")
ax.set_ylim(config.domain.lz, 0)
ax.set_xlabel("time t [$\\tau_G$]")
ax.set_ylabel("mean depth [$\\sigma$]")
ax.set_title("(a) mean depth (dotted: the balance w = -u$_0$<up.p>)", fontsize=9)
ax.legend(fontsize=8)
ax_p.axvline(h, color="#e0b000", ls="--", lw=1, label="niche H")
ax_p.set_xlabel("depth z [$\\sigma$]")
ax_p.set_ylabel("probability density [$\\sigma^{-1}$]")
ax_p.set_title(f"(b) depths at t = {sim.time:g} $\\tau_G$", fontsize=9)
ax_p.legend(fontsize=8)
fig.suptitle(f"Plug-in strategy glide:Glide, 3 replicas in one Simulation: N = {n} each in 10 x 10 x 200 "
             f"$\\sigma^3$, Pe = 10, speed = 2 $\\sigma / \\tau_G$", fontsize=9)
path = args.out / "library_plugin.png"
fig.savefig(path, dpi=110)
print(f"figure: {path}")
