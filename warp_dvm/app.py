"""The Hydra app: ``python -m warp_dvm [+experiment=NAME] [key=value ...]``.

Hydra composes ``conf/config.yaml`` (typed by the :class:`~warp_dvm.config.Config` schema),
an experiment and the command-line overrides; this module turns the result into a validated
:class:`Config`, picks the scale, and hands it to :func:`warp_dvm.runner.run_experiment`.
"""

from __future__ import annotations

import logging
import shutil
import sys
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Dict

import hydra
from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from .config import Config, ConfigError
from .simulation import resolve_device

log = logging.getLogger("warp_dvm")



@dataclass
class AppConfig(Config):
    """The Hydra schema: the model's :class:`Config` plus the settings of a sweep."""

    #: ``sweep.mode``: ``jobs`` (one Hydra job per grid point) or ``batched`` (one Simulation
    #: holding every grid point as a replica); see conf/sweep/phase_diagram.yaml.
    sweep: Dict[str, Any] = field(default_factory=dict)


ConfigStore.instance().store(name="warp_dvm_schema", node=AppConfig)


def scale_overrides(name: str) -> dict:
    """The dotted-key values of ``conf/scale/NAME.yaml``."""
    text = resources.files("warp_dvm.conf.scale").joinpath(f"{name}.yaml").read_text()
    data = OmegaConf.to_container(OmegaConf.create(text))
    flat = {}
    for section, values in data.items():
        for key, value in values.items():
            flat[f"{section}.{key}"] = value
    return flat


def resolve_scale(config: Config, overridden: set[str]) -> Config:
    """Apply the ``run.scale`` preset (``auto``: paper on a GPU, small on a CPU) to the keys the
    command line did not set itself."""
    scale = config.run.scale
    if scale == "auto":
        scale = "paper" if resolve_device(config.run.device).startswith("cuda") else "small"
    preset = {k: v for k, v in scale_overrides(scale).items() if k not in overridden}
    preset["run.scale"] = scale
    resolved = config.replace(**preset)
    log.info("scale %s (run.scale=%s): %s", scale, config.run.scale,
             ", ".join(f"{k}={v}" for k, v in preset.items() if k != "run.scale") or "nothing changed")
    return resolved


def config_from_hydra(cfg: DictConfig, overrides: list[str] | None = None) -> Config:
    """Validate a composed Hydra config and resolve its scale."""
    data = OmegaConf.to_container(cfg, resolve=True)
    data.pop("hydra", None)
    data.pop("sweep", None)
    config = Config.from_dict(data)
    overridden = {o.lstrip("+~").split("=", 1)[0] for o in (overrides or [])}
    return resolve_scale(config, overridden).validate()


def _remove_hydra_leftovers(run_dir: Path) -> None:
    """After a failed validation, remove what Hydra put in a run folder (its .hydra/ and log)."""
    if not run_dir.is_dir():
        return
    for entry in run_dir.iterdir():
        if entry.name == ".hydra":
            shutil.rmtree(entry, ignore_errors=True)
        elif entry.suffix == ".log":
            entry.unlink(missing_ok=True)
    if not any(run_dir.iterdir()):
        run_dir.rmdir()


@hydra.main(version_base="1.3", config_path="pkg://warp_dvm.conf", config_name="config")
def hydra_main(cfg: DictConfig):
    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    try:
        config = config_from_hydra(cfg, list(hc.overrides.task))
    except ConfigError:
        logging.shutdown()
        _remove_hydra_leftovers(run_dir)
        raise
    multirun = hc.mode == RunMode.MULTIRUN
    progress = sys.stderr.isatty() and not multirun
    sweep = OmegaConf.to_container(cfg.sweep, resolve=True) if "sweep" in cfg else {}
    if sweep.get("mode") == "batched":
        from .phase_diagram import run_batched_sweep

        return run_batched_sweep(config, sweep, run_dir, progress=progress)
    from .runner import run_experiment

    result = run_experiment(config, run_dir, progress=progress)
    s = result.summary
    log.info("mu/Lz = %.4f, alpha = %.3f: %s; store %s", s["mu_over_lz"], s["alpha"], s["regime"], result.store_path)
    return s
