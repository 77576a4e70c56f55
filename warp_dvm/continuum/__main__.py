"""``python -m warp_dvm.continuum [+experiment=NAME] [key=value ...]``: the continuum twin of the
run that ``python -m warp_dvm`` would make with the same arguments.

The same Hydra config, composed and validated by the swarm's app (:mod:`warp_dvm.app`): the same
experiments, keys, scale and run folder (``hydra.run.dir=PATH`` moves it). The twin writes
``run.zarr`` in the run layout (marked ``model: continuum``), ``summary.json`` by the swarm's
analysis and the swarm's figures, so that ``open_run``, ``python -m warp_dvm.analyze`` and the
figures read it as they read a swarm's. A config it cannot represent (another strategy kind, a
flow, species) ends in one line naming the key, exit status 2, and no store.
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

from ..warp_settings import configure_warp

configure_warp()  # before the app's imports start Warp: no banner in the one-line errors

import hydra  # noqa: E402
from hydra.core.hydra_config import HydraConfig  # noqa: E402
from hydra.types import RunMode  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from ..app import (  # noqa: E402
    CONFIG_DIR,
    KNOWN_ERRORS,
    _empty_files,
    _remove_hydra_leftovers,
    _save_hydra_files,
    _take_lock,
    config_from_hydra,
)
from ..config import ConfigError  # noqa: E402
from ..exits import end_command, end_job  # noqa: E402

log = logging.getLogger("warp_dvm")


def _refuse_sweep(cfg: DictConfig) -> None:
    if "sweep" in cfg and cfg.sweep and cfg.sweep.get("mode") == "batched":
        raise ConfigError("sweep.mode", "the twin's batched phase diagram is python -m "
                                        "warp_dvm.continuum.phase_diagram")


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="config")
def twin_main(cfg: DictConfig):
    """One Hydra job of the twin: validate (a refusal leaves no store and none of the job's
    files), take the run folder's lock, solve, write, analyse."""
    from .model import continuum_form_of
    from .runner import run_twin

    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    multirun = hc.mode == RunMode.MULTIRUN
    made = _empty_files(run_dir)
    lock = None
    try:
        lock = _take_lock(cfg, run_dir)
        try:
            _refuse_sweep(cfg)
            config = config_from_hydra(cfg, list(hc.overrides.task))
            continuum_form_of(config)
        except ConfigError:
            logging.shutdown()
            lock.release()
            lock = None
            _remove_hydra_leftovers(run_dir, made)
            raise
        _save_hydra_files(cfg, hc, run_dir, config)
        experiment = hc.runtime.choices.get("experiment")
        result = run_twin(config, run_dir, attrs={"experiment": experiment} if experiment else None)
        s = result.summary
        log.info("twin: mu/Lz = %.4f, alpha = %.3f: %s; store %s", s["mu_over_lz"], s["alpha"], s["regime"],
                 result.store_path)
        return s
    except KNOWN_ERRORS as err:  # the swarm's job ends the same way: one line, its status
        return end_job(err, multirun)
    finally:
        if lock is not None:
            lock.release()


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("HYDRA_FULL_ERROR", "1")  # composition errors reach us as exceptions
    if argv is not None:
        sys.argv = [sys.argv[0], *argv]
    try:
        twin_main()
    except Exception as err:
        code = end_command(err)
        if code is None:
            raise
        return code
    return 0


if __name__ == "__main__":
    sys.exit(main())
