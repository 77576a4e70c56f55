"""``python -m warp_dvm.continuum.phase_diagram OUT_DIR [key=value ...]``: the twin's phase
diagram over (Pe, W), every point of the grid a batch member of one solve.

The grid and the config are the swarm's: the Hydra config composed with ``+sweep=phase_diagram``
(conf/sweep/phase_diagram.yaml: the paper's 10 Peclet numbers x 12 asymmetries) and the
overrides, ``sweep.pe=[...]`` and ``sweep.w=[...]`` among them. The twin writes one batched
``run.zarr`` into OUT_DIR, as ``sweep.mode=batched`` does, and then the swarm's own aggregation
(:func:`warp_dvm.phase_diagram.main`) reads it: ``phase.zarr``, ``phase_summary.json`` and the
panels of Fig. 5, so that a twin's diagram and a swarm's are read and compared the same way.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

import torch

log = logging.getLogger("warp_dvm")


def compose(overrides: list[str]):
    """The config and the sweep of ``+sweep=phase_diagram`` with ``overrides``, validated as the
    swarm's app validates them."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from omegaconf import OmegaConf

    from ..app import CONFIG_DIR, config_from_hydra

    asked = ["+sweep=phase_diagram", *overrides] if not any(o.lstrip("+").startswith("sweep=") for o in overrides) \
        else list(overrides)
    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3", job_name="continuum_phase_diagram"):
        cfg = hydra_compose(config_name="config", overrides=asked)
    sweep = OmegaConf.to_container(cfg.sweep, resolve=True) if "sweep" in cfg else {}
    return config_from_hydra(cfg, asked), sweep


def run_phase_diagram(out_dir: Path, overrides: list[str], device: str | None = None, compile: bool | None = None,
                      **options) -> dict:
    """The twin of the sweep's grid into ``out_dir`` (see the module's docstring); returns the
    phase_summary.json points and the solve's seconds."""
    from ..phase_diagram import main as aggregate_main
    from ..phase_diagram import sweep_grid, sweep_replicas
    from .runner import THREADED_POINTS, run_twin, torch_device

    config, sweep = compose(overrides)
    replicas = sweep_replicas(config, {**sweep, "parts": 1, "part": 0})
    device = torch_device(device or config.run.device)
    if compile is None:  # a fused step pays back its compilation on a large batch on a CPU
        compile = device == "cpu" and len(replicas) * (config.output.bins + 1) * 10 >= THREADED_POINTS
    began = time.perf_counter()
    result = run_twin(config, out_dir, replicas=replicas, device=device, figures=False, compile=compile,
                      attrs={"sweep": {**sweep_grid(sweep), "parts": 1, "part": 0}}, **options)
    if aggregate_main([str(out_dir)]) != 0:
        raise RuntimeError(f"{out_dir}: the aggregation of the twin's store failed")
    import json

    points = json.loads((Path(out_dir) / "phase_summary.json").read_text())
    log.info("twin phase diagram: %d points, solve %.1f s, all %.1f s", len(points), result.seconds,
             time.perf_counter() - began)
    return {"points": points, "solve_seconds": result.seconds}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m warp_dvm.continuum.phase_diagram", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out_dir", type=Path, help="the folder of the store, phase.zarr and the figures")
    parser.add_argument("overrides", nargs="*", help="config overrides, as the swarm's command line takes them")
    parser.add_argument("--device", default=None, help="torch's device (default: run.device, auto = CUDA if any)")
    parser.add_argument("--compile", dest="compile", action="store_true", default=None,
                        help="fuse the step with torch.compile (default: on a CPU for the whole grid)")
    parser.add_argument("--no-compile", dest="compile", action="store_false")
    parser.add_argument("--scheme", default="characteristics", choices=("characteristics", "finite_volume"))
    parser.add_argument("--max-dt", type=float, default=None, help="the longest step [tau_G]")
    parser.add_argument("--float64", action="store_true", help="solve in float64 (default float32)")
    args = parser.parse_args(argv)
    from ..warp_settings import configure_warp

    configure_warp()
    from ..exits import end_command

    logging.basicConfig(level=logging.INFO, format="[%(asctime)s][%(name)s][%(levelname)s] - %(message)s")
    try:
        args.out_dir.mkdir(parents=True, exist_ok=True)
        run_phase_diagram(args.out_dir, args.overrides, device=args.device, compile=args.compile,
                          scheme=args.scheme, max_dt=args.max_dt,
                          dtype=torch.float64 if args.float64 else torch.float32)
    except Exception as err:
        code = end_command(err)
        if code is None:
            raise
        return code
    return 0


if __name__ == "__main__":
    sys.exit(main())
