"""The Hydra app: ``python -m warp_dvm [+experiment=NAME] [key=value ...]``.

Hydra composes ``conf/config.yaml`` (typed by the :class:`~warp_dvm.config.Config` schema),
an experiment and the command-line overrides; this module turns the result into a validated
:class:`Config`, picks the scale, and hands it to :func:`warp_dvm.runner.run_experiment`.
"""

from __future__ import annotations

import logging
import sys
import textwrap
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
from .exits import KNOWN_ERRORS, RunInterrupted, end_job, exit_code, one_line  # noqa: F401 - re-exported
from .lock import RunLock
from .resolve import resolve
from .simulation import resolve_device
from .store_files import StoreWriteError, write_file

log = logging.getLogger("warp_dvm")


@dataclass
class AppConfig(Config):
    """The Hydra schema: the model's :class:`Config` plus the settings of a sweep."""

    #: ``sweep.mode``: ``jobs`` (one Hydra job per grid point) or ``batched`` (one Simulation
    #: holding every grid point as a replica); see conf/sweep/phase_diagram.yaml.
    sweep: Dict[str, Any] = field(default_factory=dict)


def hydra_schema():
    """The Hydra schema: :class:`AppConfig`, with each plug-in's ``params`` open to new keys, so
    that ``strategy.params.speed=2`` works on the command line as ``+strategy.params.speed=2``
    does (the plug-in's own Section checks the keys once the plug-in is known)."""
    schema = OmegaConf.structured(AppConfig)
    for section in ("strategy", "interaction", "flow"):
        OmegaConf.set_struct(schema[section].params, False)
    return schema


ConfigStore.instance().store(name="warp_dvm_schema", node=hydra_schema())
# a YAML list as the comma-separated values of a Hydra sweep (conf/sweep/phase_diagram.yaml)
OmegaConf.register_new_resolver("sweep_values", lambda values: ",".join(str(v) for v in values), replace=True)
OmegaConf.register_new_resolver("sweep_range", lambda n: f"range(0,{int(n)})", replace=True)


def config_dir() -> str:
    """The folder of ``config.yaml``: ``warp_dvm/conf`` in an installed wheel, the top-level
    ``conf/`` of a source checkout or an editable install."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "conf", here.parent / "conf"):
        if (candidate / "config.yaml").is_file():
            return str(candidate)
    return str(resources.files("warp_dvm.conf"))


CONFIG_DIR = config_dir()


def scale_factors(name: str) -> dict:
    """``conf/scale/NAME.yaml``: the factors on N (``swimmers``) and on lx, ly (``side``)."""
    return OmegaConf.to_container(OmegaConf.load(Path(CONFIG_DIR) / "scale" / f"{name}.yaml"))


def resolve_scale(config: Config, overridden: set[str]) -> Config:
    """Apply ``run.scale`` (``auto``: paper on a GPU, small on a CPU) to N, lx and ly, except
    where the command line set them itself."""
    scale = config.run.scale
    if scale == "auto":
        scale = "paper" if resolve_device(config.run.device).startswith("cuda") else "small"
    f = scale_factors(scale)
    changes = {"run.scale": scale}
    if "swarm.n" not in overridden:
        changes["swarm.n"] = max(1, round(config.swarm.n * f["swimmers"]))
    if config.swarm.species and "swarm.species" not in overridden:
        # the species share the scaled N (or the N of the command line) as they shared the config's
        species = config.to_dict()["swarm"]["species"]
        counts = shares(changes.get("swarm.n", config.swarm.n), [sp["n"] for sp in species])
        changes["swarm.species"] = [{**sp, "n": k} for sp, k in zip(species, counts)]
        changes["swarm.n"] = sum(counts)
    for key, value in (("domain.lx", config.domain.lx), ("domain.ly", config.domain.ly)):
        if key not in overridden:
            changes[key] = value * f["side"]
    n = min(sp["n"] for sp in changes["swarm.species"]) if "swarm.species" in changes else changes.get(
        "swarm.n", config.swarm.n)
    if config.output.tracks > n and "output.tracks" not in overridden:
        changes["output.tracks"] = n
    resolved = config.replace(**changes)
    log.info("scale %s (run.scale=%s): N = %d, lx = %g, ly = %g", scale, config.run.scale, resolved.swarm.n,
             resolved.domain.lx, resolved.domain.ly)
    return resolved


def shares(total: int, weights: list) -> list:
    """``total`` split in proportion to ``weights``, each share at least 1 (largest remainders)."""
    total = max(total, len(weights))
    raw = [total * w / sum(weights) for w in weights]
    out = [max(1, int(r)) for r in raw]
    for k in sorted(range(len(raw)), key=lambda k: raw[k] - int(raw[k]), reverse=True):
        if sum(out) >= total:
            break
        out[k] += 1
    while sum(out) > total:  # (the floor of 1 took more than its share)
        k = max(range(len(out)), key=lambda k: out[k])
        out[k] -= 1
    return out


def device_for_job(device: str, job_num: int, n_gpus: int) -> str:
    """The device of Hydra job ``job_num`` of a multirun: with ``run.device=auto`` and several
    GPUs visible, jobs take them in turn (job k on GPU k mod n_gpus); otherwise ``device``."""
    if device != "auto" or n_gpus <= 1:
        return device
    return f"cuda:{job_num % n_gpus}"


def visible_gpus() -> int:
    """GPUs this process may use (CUDA_VISIBLE_DEVICES is honoured by the driver itself)."""
    import warp as wp

    return wp.get_cuda_device_count() if wp.is_cuda_available() else 0


def config_from_hydra(cfg: DictConfig, overrides: list[str] | None = None) -> Config:
    """Validate a composed Hydra config and resolve its scale."""
    data = OmegaConf.to_container(cfg, resolve=True)
    data.pop("hydra", None)
    data.pop("sweep", None)
    replicate = data.pop("replicate", None)  # the k-th seed of a sweep point
    if replicate is not None:
        data.setdefault("run", {})["seed"] = int(data.get("run", {}).get("seed", 0)) + int(replicate)
    overridden = {o.lstrip("+~").split("=", 1)[0] for o in (overrides or [])}
    config = species_share_n(Config.from_dict(data), overridden)
    config = config.validate()  # the values as given are named in any error
    return resolve(resolve_scale(config, overridden)).config


def species_share_n(config: Config, overridden: set[str]) -> Config:
    """A swarm.n given on the command line to a config of species (and not the species
    themselves): the species share it as they share their own total."""
    sw = config.swarm
    if not sw.species or "swarm.n" not in overridden or "swarm.species" in overridden:
        return config
    species = config.to_dict()["swarm"]["species"]
    counts = shares(sw.n, [sp["n"] for sp in species])
    return config.replace(**{"swarm.species": [{**sp, "n": k} for sp, k in zip(species, counts)],
                             "swarm.n": sum(counts)})


def _empty_files(run_dir: Path) -> list[Path]:
    """Hydra's log files in ``run_dir`` that hold nothing yet: made by this job, or by none that
    wrote anything."""
    try:
        return [p for p in run_dir.glob("*.log") if p.is_file() and p.stat().st_size == 0]
    except OSError:
        return []


def _remove_hydra_leftovers(run_dir: Path, made: list[Path]) -> None:
    """After a failed validation, remove what this job put in the run folder (whose lock it
    holds): the log files that were empty when it started (``made``: they hold its lines only)
    and the folder if nothing else is in it. Another run's files are left as they are."""
    for path in made:
        path.unlink(missing_ok=True)
    try:
        if run_dir.is_dir() and not any(run_dir.iterdir()):
            run_dir.rmdir()
    except OSError:
        pass


def config_record(config: Config, cfg: DictConfig, again: str = "the same command runs it again") -> str:
    """The config a job runs, as YAML: the validated :class:`Config` after :func:`resolve_scale`
    (and, in a multirun, the job's own device), with the composition's ``sweep``. This, not
    Hydra's composition, is what ``.hydra/config.yaml`` and ``--cfg job`` show, so that N, the
    box and the scale they name are those of the run; the header says so, because a composed
    ``run.scale=auto`` with N = 10^4 reads as the paper scale to anyone who has not read the app."""
    data = config.to_dict()
    sweep = OmegaConf.to_container(cfg.sweep, resolve=True) if "sweep" in cfg else {}
    if sweep:
        data["sweep"] = sweep
    asked = OmegaConf.select(cfg, "run.scale", default=config.run.scale)
    how = (f"run.scale={asked} was resolved to {config.run.scale} on this machine"
           if asked != config.run.scale else f"run.scale={config.run.scale}")
    head = textwrap.fill(f"warp_dvm: the config as the run uses it. {how}, and swarm.n, domain.lx and "
                         f"domain.ly are scaled by it (a value set on the command line is kept as it is); "
                         f"{again}.", width=94, initial_indent="# ", subsequent_indent="# ")
    return head + "\n" + OmegaConf.to_yaml(OmegaConf.create(data))


def _save_hydra_files(cfg: DictConfig, hc, run_dir: Path, config: Config) -> None:
    """What Hydra writes into ``.hydra/`` of a run folder, written here once the job holds the
    folder's lock (``hydra.output_subdir`` is null in conf/config.yaml): a run refused because
    another writes into the folder leaves that run's record as it is. ``config.yaml`` is the
    config the run uses (:func:`config_record`), as the store's ``config`` attribute is."""
    out = run_dir / ".hydra"
    try:
        out.mkdir(exist_ok=True)
        again = "overrides.yaml holds the command's overrides: the same command runs it again"
        for name, text in (("config.yaml", config_record(config, cfg, again)),
                           ("hydra.yaml", OmegaConf.to_yaml(HydraConfig.instance().cfg)),
                           ("overrides.yaml", OmegaConf.to_yaml(hc.overrides.task))):
            write_file(out / name, text.encode())
    except OSError as err:  # the store records the config too; a full disk stops the run at its first write
        log.warning("%s: cannot write Hydra's record (%s)", out, err.strerror or err)


def _take_lock(cfg: DictConfig, run_dir: Path) -> RunLock:
    """The run folder's lock, or the one-line error of a folder that another run writes into
    (:class:`LockHeld`) or that cannot be written (a ConfigError naming hydra.run.dir)."""
    from .cluster import job_identity

    try:
        stale = float(cfg.run.lock_stale_minutes)
    except Exception:  # noqa: BLE001 - a bad value is named by the validation that follows
        stale = 5.0
    try:
        return RunLock.acquire(run_dir, stale if stale > 0 else 5.0, job=job_identity())
    except StoreWriteError as err:
        reason = err.os_error.strerror or str(err.os_error)
        raise ConfigError("hydra.run.dir", f"the output folder {run_dir} cannot be written ({reason})") from None


@hydra.main(version_base="1.3", config_path=CONFIG_DIR, config_name="config")
def hydra_main(cfg: DictConfig):
    """One Hydra job. Known failures end in one line (:func:`warp_dvm.exits.end_job`): a single run
    exits with the code of :func:`~warp_dvm.exits.exit_code`; in a multirun the job logs the line
    and returns it, and the sweep goes on.

    The job takes the run folder's lock first, before it logs or writes anything there."""
    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    multirun = hc.mode == RunMode.MULTIRUN
    made = _empty_files(run_dir)
    lock = None
    try:
        lock = _take_lock(cfg, run_dir)
        return _run_job(cfg, hc, run_dir, multirun, lock, made)
    except KNOWN_ERRORS + (RunInterrupted,) as err:
        return end_job(err, multirun, lock)
    finally:
        if lock is not None:
            lock.release()


def _run_job(cfg: DictConfig, hc, run_dir: Path, multirun: bool, lock: RunLock, made: list[Path]):
    from .memory import check_resources

    sweep = OmegaConf.to_container(cfg.sweep, resolve=True) if "sweep" in cfg else {}
    batched = sweep.get("mode") == "batched"
    try:
        config = config_from_hydra(cfg, list(hc.overrides.task))
        if multirun:
            device = device_for_job(config.run.device, int(hc.job.num), visible_gpus())
            if device != config.run.device:
                log.info("job %s on %s", hc.job.num, device)
                config = config.replace(**{"run.device": device})
        replicas = 1
        if batched:
            from .phase_diagram import sweep_replicas

            replicas = len(sweep_replicas(config, sweep))
        check_resources(config, resolve_device(config.run.device), run_dir, replicas)
    except ConfigError:
        logging.shutdown()
        lock.release()
        _remove_hydra_leftovers(run_dir, made)
        raise
    _save_hydra_files(cfg, hc, run_dir, config)
    progress = sys.stderr.isatty() and not multirun
    if batched:
        from .phase_diagram import run_batched_sweep

        return run_batched_sweep(config, sweep, run_dir, progress=progress, lock=lock)
    from .runner import run_experiment

    # the experiment's name goes into the store, so that its figures can say what run they show
    experiment = hc.runtime.choices.get("experiment")
    attrs = {"experiment": experiment} if experiment else None
    result = run_experiment(config, run_dir, progress=progress, lock=lock, attrs=attrs)
    s = result.summary
    from .runner import regime_text

    # the last line of the run: what it found, and where its store and figures went
    days = config.n_steps * config.run.dt / config.light.tau_day
    figures = (f"figures {', '.join(p.name for p in result.figures)} in {run_dir}" if result.figures
               else "no figures (output.figures=false)")
    log.info("mu/Lz = %.4f, alpha = %.3f: %s; store %s; %s", s["mu_over_lz"], s["alpha"],
             regime_text(s["regime"], days), result.store_path, figures)
    return s


#: Hydra's flags after which ``--cfg`` shows Hydra's own composition: another config, a
#: multirun's sweep (one config per job), a package of the config, or no config at all.
_HYDRA_OWN_FLAGS = ("-m", "--multirun", "-cp", "--config-path", "-cn", "--config-name", "-cd", "--config-dir",
                    "-p", "--package", "-i", "--info", "-h", "--help", "--hydra-help", "--shell-completion", "-sc",
                    "--experimental-rerun")


def show_config(argv: list[str]) -> int | None:
    """``--cfg job`` (or ``all``) of a single run: the config as :func:`config_record` gives it,
    after the scale is resolved on this machine, rather than Hydra's composition before it (which
    shows N = 10^4 and lx = 200 where a CPU runs N = 400 in 40 x 40). Returns 0, or None where
    Hydra is to answer itself (``--cfg hydra``, the flags of :data:`_HYDRA_OWN_FLAGS`); a config
    that fails its checks raises its ConfigError, which the command ends with."""
    kind, overrides, k = None, [], 0
    while k < len(argv):
        word = argv[k]
        if word in ("-c", "--cfg") and k + 1 < len(argv):
            kind, k = argv[k + 1], k + 2
            continue
        if word.startswith("--cfg="):
            kind = word.split("=", 1)[1]
        elif word == "--resolve":
            pass  # the record's values are resolved already
        elif word.split("=", 1)[0] in _HYDRA_OWN_FLAGS or word.startswith("-"):
            return None
        else:
            overrides.append(word)
        k += 1
    if kind not in ("job", "all"):
        return None
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3", job_name="app"):
        cfg = compose(config_name="config", overrides=overrides)
        hydra_node = compose(config_name="config", overrides=overrides, return_hydra_config=True).hydra \
            if kind == "all" else None
    config = config_from_hydra(cfg, overrides)
    if hydra_node is not None:  # Hydra's own settings, as Hydra shows them (unresolved)
        sys.stdout.write(OmegaConf.to_yaml(OmegaConf.create({"hydra": hydra_node})))
    sys.stdout.write(config_record(config, cfg))
    return 0
