"""Calibration of the shared parameters (docs/calibration.md): the four presets of the paper
as four replicas of one batched Simulation, for a given set of the unknowns.

    python scripts/calibrate.py light.tau_day=2000 strategy.params.l=0.005 run.dt=0.005 [swarm.n=250 ...]

Prints mu/Lz, alpha and the regime of each preset. Any config key may be given.
"""

import json
import sys
import time

import numpy as np

from warp_dvm import Config, Replica, Simulation
from warp_dvm.analysis import summarize

NAMES = ("surface_accumulation", "shallow_dvm", "deep_dvm", "sinking")


def preset(name: str) -> tuple[float, float]:
    """(Pe, W) of an experiment of conf/experiment."""
    from omegaconf import OmegaConf

    from warp_dvm.app import CONFIG_DIR

    m = OmegaConf.load(f"{CONFIG_DIR}/experiment/{name}.yaml").motility
    return float(m.pe), float(m.w)


PRESETS = {name: preset(name) for name in NAMES}


def parse(argv):
    import yaml

    return {key: yaml.safe_load(value) for key, _, value in (arg.partition("=") for arg in argv)}


def main(argv):
    save = None
    if argv and argv[0].startswith("--save="):
        save, argv = argv[0].split("=", 1)[1], argv[1:]
    overrides = {"swarm.n": 250, "run.dt": 0.002, "output.every": 2000, "output.tracks": 0,
                 "interaction.enabled": False, **parse(argv)}
    cfg = Config().replace(**overrides).validate()
    replicas = [Replica(pe, w, seed=int(cfg.run.seed)) for pe, w in PRESETS.values()]
    began = time.perf_counter()
    sim = Simulation(cfg, replicas).advance(cfg.n_steps)
    f = sim.frames()
    z = (0.5 + np.arange(cfg.output.bins)) * cfg.domain.lz / cfg.output.bins
    c_h = f.counts / (cfg.domain.lx * cfg.domain.ly * cfg.domain.lz / cfg.output.bins)
    if save:
        np.savez_compressed(save, c_h=c_h, step=f.step, z=z, n_active=f.n_active,
                                             p_up=f.p_up_mean, dt=cfg.run.dt, tau_day=cfg.light.tau_day)
    out = {}
    for name, s in zip(PRESETS, summarize(cfg, f.step * cfg.run.dt, z, c_h, f.p_up_mean, f.n_active)):
        out[name] = {"mu_over_lz": round(s.mu_over_lz, 4), "alpha": round(s.alpha, 3), "regime": s.regime,
                     "active": round(s.final_active_fraction, 3)}
    print(json.dumps({"overrides": {k: v for k, v in overrides.items()}, "seconds": round(time.perf_counter() - began),
                      "presets": out}))


if __name__ == "__main__":
    main(sys.argv[1:])
