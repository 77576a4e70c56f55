"""The Hydra app: experiments compose, short runs write complete stores and figures, bad
input fails in one line naming its key and leaves nothing behind."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import yaml
from hydra import compose, initialize_config_dir

import warp_dvm.app as app
from warp_dvm.config import Config, ConfigError, first_difference
from warp_dvm.store import RunStore
from warp_dvm.strategies.paper import paper_section

#: The paper's experiments; those beyond it (two_species, gyrotactic_trapping) have their own
#: command-line tests in test_species.py and test_flow.py, with their species axis and flow record.
EXPERIMENTS = ["surface_accumulation", "shallow_dvm", "deep_dvm", "sinking", "single_swimmer_dark",
               "single_swimmer_light"]
#: A tiny scale for the CLI runs: a few hundred steps of a few dozen swimmers.
TINY = ["swarm.n=40", "domain.lx=8", "domain.ly=8", "run.steps=600", "output.every=100", "run.device=cpu"]


def compose_config(*overrides):
    with initialize_config_dir(config_dir=app.CONFIG_DIR, version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_experiment_composes_and_validates(name):
    cfg = compose_config(f"+experiment={name}", "run.device=cpu")
    config = app.config_from_hydra(cfg, [f"+experiment={name}", "run.device=cpu"])
    assert config.run.scale == "small"  # auto on a CPU


def test_presets_differ_only_in_pe_and_w():
    configs = {n: app.config_from_hydra(compose_config(f"+experiment={n}", "run.device=cpu"), []).to_dict()
               for n in EXPERIMENTS[:4]}
    base = configs["deep_dvm"]
    for name, cfg in configs.items():
        diff = {f"{s}.{k}" for s in cfg for k in cfg[s] if cfg[s][k] != base[s][k]}
        assert diff <= {"motility.pe", "motility.w"}, (name, diff)


def test_scale_presets_keep_command_line_values():
    paper = app.config_from_hydra(compose_config("+experiment=deep_dvm", "run.scale=paper"), ["run.scale=paper"])
    small = app.config_from_hydra(compose_config("+experiment=deep_dvm", "run.scale=small"), ["run.scale=small"])
    assert small.swarm.n == round(paper.swarm.n * app.scale_factors("small")["swimmers"])
    assert small.swarm.n / (small.domain.lx * small.domain.ly) == pytest.approx(
        paper.swarm.n / (paper.domain.lx * paper.domain.ly))  # same swimmers per area
    overrides = ["+experiment=deep_dvm", "run.scale=small", "swarm.n=123"]
    config = app.config_from_hydra(compose_config(*overrides), overrides)
    assert config.swarm.n == 123 and config.run.scale == "small"


def run_cli(tmp_path, *args, cwd=None):
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    return subprocess.run([sys.executable, "-m", "warp_dvm", *args, f"hydra.run.dir={tmp_path}"],
                          capture_output=True, text=True, env=env, cwd=cwd or tmp_path.parent, timeout=600)


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_short_run_writes_store_and_figures(tmp_path, name):
    xr = pytest.importorskip("xarray")
    run_dir = tmp_path / "run"
    extra = ["output.video=true", "output.tracks=8"] if name == "deep_dvm" else []
    res = run_cli(run_dir, f"+experiment={name}", *(TINY if "single" not in name else TINY[3:]), *extra)
    assert res.returncode == 0, res.stderr[-2000:]
    store = RunStore.open(run_dir / "run.zarr")
    assert store.status == "complete"
    assert store.frames_written == store.attrs["n_frames"] == 7
    assert store.verify() == []
    ds = xr.open_zarr(run_dir / "run.zarr")
    assert ds["C_h"].dims == ("time", "z") and ds["z_star"].dims == ("time",)
    assert ds["n_active"].dims == ("time",) and ds["p_up_mean"].dims == ("time",)
    assert not np.isnan(ds["C_h"].values).any()
    tracks = xr.open_zarr(run_dir / "run.zarr", group="tracks")
    assert tracks["position"].dims == ("time", "track", "xyz")
    assert tracks["orientation"].dims == ("time", "track", "xyz")
    assert ds.attrs["config"]["motility"]["pe"] == store.config.motility.pe
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["regime"] == ds.attrs["analysis"]["regime"]
    expected = {"concentration.png", "depth_profile.png"}
    if "single" in name:
        expected.add("trajectory.png")
    if name == "deep_dvm":
        expected.add("swarm.gif")
    assert expected <= {p.name for p in run_dir.iterdir()}
    # the run's last log line: no regime for a run of minutes, and where the figures went
    last = (run_dir / "app.log").read_text().strip().splitlines()[-1]
    assert "too short to classify" in last and f"store {run_dir / 'run.zarr'}; figures " in last, last
    assert all(name in last for name in expected) and last.endswith(f" in {run_dir}"), last


def test_the_record_of_a_run_on_a_cpu_is_what_ran(tmp_path):
    """On a CPU, run.scale=auto picks the small scale after Hydra composed the paper's N and box:
    .hydra/config.yaml, --cfg job, summary.json and the store's config all give the N, box, dt
    and scale that ran, not those Hydra composed."""
    yaml = pytest.importorskip("yaml")
    run_dir = tmp_path / "run"
    args = ["+experiment=deep_dvm", "run.device=cpu", "run.steps=20", "output.every=10", "output.figures=false"]
    res = run_cli(run_dir, *args)
    assert res.returncode == 0, res.stderr[-2000:]
    factors, paper = app.scale_factors("small"), Config()
    n, lx = round(paper.swarm.n * factors["swimmers"]), paper.domain.lx * factors["side"]
    assert (n, lx) != (paper.swarm.n, paper.domain.lx)
    record_text = (run_dir / ".hydra" / "config.yaml").read_text()
    assert record_text.startswith("# warp_dvm: the config as the run uses it. run.scale=auto was resolved to small")
    record = yaml.safe_load(record_text)
    assert record["run"]["scale"] == "small" and record["swarm"]["n"] == n
    assert record["domain"]["lx"] == record["domain"]["ly"] == lx and record["run"]["dt"] == paper.run.dt
    store = RunStore.open(run_dir)
    assert Config.from_dict(record) == store.config and store.attrs["scale"] == "small"
    summary = json.loads((run_dir / "summary.json").read_text())
    assert (summary["scale"], summary["n"], summary["lx"], summary["ly"], summary["dt"]) == ("small", n, lx, lx,
                                                                                           paper.run.dt)
    shown = subprocess.run([sys.executable, "-m", "warp_dvm", "--cfg", "job", *args], capture_output=True, text=True,
                           env={**os.environ, "PYTHONWARNINGS": "ignore"}, cwd=tmp_path, timeout=600)
    assert shown.returncode == 0, shown.stderr
    assert yaml.safe_load(shown.stdout) == record
    assert not (tmp_path / "outputs").exists()  # showing the config runs nothing


def test_analyze_redoes_the_analysis(tmp_path):
    run_dir = tmp_path / "run"
    assert run_cli(run_dir, "+experiment=sinking", *TINY).returncode == 0
    before = json.loads((run_dir / "summary.json").read_text())
    (run_dir / "summary.json").unlink()
    (run_dir / "concentration.png").unlink()
    res = subprocess.run([sys.executable, "-m", "warp_dvm.analyze", str(run_dir)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert json.loads((run_dir / "summary.json").read_text()) == before
    assert (run_dir / "concentration.png").exists()
    # the main command's key=value: how the run is analysed, not the record of what ran
    config = RunStore.open(run_dir).attrs["config"]
    res = subprocess.run([sys.executable, "-m", "warp_dvm.analyze", str(run_dir), "analysis.surface_mu=0.99",
                          "analysis.thin_layer_alpha=1e9", "output.figures=false"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    after = json.loads((run_dir / "summary.json").read_text())
    assert after["analysed_with"] == {"analysis.surface_mu": 0.99, "analysis.thin_layer_alpha": 1e9,
                                      "output.figures": False}
    assert before["regime"] != "surface_accumulation" and after["regime"] == "surface_accumulation"
    assert after["mu"] == before["mu"]  # the thresholds moved, not n(z)
    assert RunStore.open(run_dir).attrs["config"] == config
    res = subprocess.run([sys.executable, "-m", "warp_dvm.analyze", str(run_dir), "swarm.n=3"], capture_output=True,
                         text=True)
    assert res.returncode == 2 and res.stderr.strip().splitlines() == [
        "warp_dvm: error: swarm.n: analyze takes only analysis.*, output.figures, output.video, output.depth_axis: "
        "keys of how a run is read, not of what it ran with"]


def test_help_says_what_the_app_does():
    """--help is the app's own page: what it does, every experiment of conf/experiment/, the
    groups and examples, not Hydra's stock "powered by Hydra"."""
    res = subprocess.run([sys.executable, "-m", "warp_dvm", "--help"], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    text = res.stdout
    assert text.startswith("warp_dvm: a GPU agent-based simulator of diel vertical migration")
    assert "powered by Hydra" not in text
    experiments = sorted(p.stem for p in (app.Path(app.CONFIG_DIR) / "experiment").glob("*.yaml"))
    assert experiments and all(f"  {name} " in text for name in experiments), experiments
    for group in ("flow=KIND", "+sweep=phase_diagram", "hydra/launcher=slurm_gpu"):
        assert group in text, group
    examples = text.split("== Examples ==")[1].split("\n\n")[0]
    assert len([line for line in examples.splitlines() if line.strip().startswith("python -m warp_dvm")]) == 3


@pytest.mark.parametrize("module", ["warp_dvm.analyze", "warp_dvm.export", "warp_dvm.reproduce"])
def test_the_other_commands_help_is_plain_text(module, capsys):
    import importlib

    with pytest.raises(SystemExit) as stop:
        importlib.import_module(module).main(["--help"])
    assert stop.value.code == 0
    text = capsys.readouterr().out
    assert "key=value" in text and "``" not in text and ":func:" not in text and ":class:" not in text


def test_reproduce_takes_the_main_commands_overrides(capsys):
    """reproduce changes the shared set with key=value (Hydra's syntax: null, lists, numbers);
    --set KEY=VALUE still works, with a one-line warning; a bad key is one line, exit 2, before
    any simulation."""
    from warp_dvm import reproduce

    config = reproduce.base_config("cpu", ["strategy.params.l=0.002", "motility.w_up=null", "swarm.phenotype=none"])
    assert (paper_section(config).l, config.motility.w_up, config.swarm.phenotype) == (0.002, None, "none")
    assert reproduce.main(["--scale", "small", "--device", "cpu", "swarm.nn=1"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == ["warp_dvm: error: swarm.nn: unknown key"]
    assert reproduce.main(["--set", "swarm.n=0", "--device", "cpu"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and err[0].startswith("warp_dvm: warning: --set is deprecated: write swarm.n=0")
    assert err[1].startswith("warp_dvm: error: swarm.n: must be > 0")


BAD = [
    ("swarm.n=0", "swarm.n"),
    ("swarm.n=-5", "swarm.n"),
    ("swarm.n=abc", "swarm.n"),
    ("motility.pe=0", "motility.pe"),
    ("motility.pe=-1", "motility.pe"),
    ("motility.w=-0.1", "motility.w"),
    ("run.dt=0", "run.dt"),
    ("run.dt=-0.001", "run.dt"),
    ("output.bins=0", "output.bins"),
    ("run.device=tpu", "run.device"),
    ("run.dt=0.05", "run.dt"),  # 2 D_R dt = 1 > 0.1 at Pe = 0.1
    ("swarm.phenotype=gamma", "swarm.phenotype"),
    ("swarm.nn=3", "swarm.nn"),
    ("+experiment=no_such_experiment", "experiment"),
    # a run that cannot fit, which passed the checks of the config alone: about 150 GB (64
    # frames of 10^8 bins on the device, and their copies on the host); more of the kind in
    # tests/test_cluster.py::test_runs_that_cannot_fit_are_refused_naming_their_key
    ("output.bins=100000000", "output.bins"),
]


@pytest.mark.parametrize("override,key", BAD)
def test_bad_input_fails_in_one_line_naming_the_key(tmp_path, override, key):
    run_dir = tmp_path / "run"
    base = ["+experiment=shallow_dvm"] if not override.startswith("+experiment") else []
    res = run_cli(run_dir, *base, override)
    assert res.returncode != 0
    lines = [line for line in res.stderr.strip().splitlines() if line.strip()
             and not line.startswith("Warp CUDA warning")]
    assert len(lines) == 1, res.stderr
    assert key in lines[0] and "Traceback" not in res.stderr
    assert not run_dir.exists()  # nothing left behind: no store, no Hydra folder


@pytest.mark.parametrize("plus", ["", "+"])
def test_plugin_params_take_new_keys_with_or_without_a_plus(plus):
    """The documented command line, ``strategy.params.speed=2``, works as printed and with
    Hydra's ``+``: a plug-in's params are open to its own keys, which its Section then checks."""
    args = ["strategy.kind=target_depth", f"{plus}strategy.params.speed=2", f"{plus}interaction.params.epsilon=0.5",
            "run.device=cpu"]
    shown = subprocess.run([sys.executable, "-m", "warp_dvm", "--cfg", "job", *args], capture_output=True,
                           text=True, timeout=600)
    assert shown.returncode == 0, shown.stderr
    assert "speed: 2" in shown.stdout and "epsilon: 0.5" in shown.stdout
    cfg = app.config_from_hydra(compose_config(*args), args)
    assert cfg.strategy.params == {"speed": 2} and cfg.interaction.params == {"epsilon": 0.5}
    res = subprocess.run([sys.executable, "-m", "warp_dvm", "--cfg", "job", "strategy.kind=target_depth",
                          "strategy.params.sped=2"], capture_output=True, text=True, timeout=600)
    assert res.returncode == 2 and "strategy.params.sped: unknown key" in res.stderr  # the Section checks it
    with pytest.raises(ConfigError, match="strategy.params.sped: unknown key"):
        app.config_from_hydra(compose_config("strategy.kind=target_depth", "strategy.params.sped=2"), [])


@pytest.mark.parametrize("folder", ["/proc/nope", "/proc"])  # cannot be made; cannot be written
def test_an_output_folder_that_cannot_be_made_or_written_is_one_line(tmp_path, folder):
    """Hydra makes the folder and its log file before the job starts: their OSError is named
    as the folder's, in one line."""
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    res = subprocess.run([sys.executable, "-m", "warp_dvm", "+experiment=shallow_dvm", *TINY,
                          f"hydra.run.dir={folder}"], capture_output=True, text=True, env=env, cwd=tmp_path,
                         timeout=600)
    lines = [line for line in res.stderr.strip().splitlines() if not line.startswith("Warp CUDA warning")]
    assert res.returncode == 2 and len(lines) == 1, res.stderr
    assert lines[0].startswith(f"warp_dvm: error: hydra.run.dir: the output folder {folder} cannot be")


PAPER_OLD_KEYS = {"l": 0.002, "r": 0.0, "form": "printed", "branch": "light", "surface": "dirichlet"}


@pytest.mark.parametrize("key", sorted(PAPER_OLD_KEYS))
def test_the_paper_strategys_old_keys_warn_and_mean_the_new_ones(key):
    """``strategy.l``, ``.r``, ``.form``, ``.branch`` and ``.surface`` (0.2) are the paper
    strategy's ``strategy.params.*`` now: a dict, a dotted replace, a replica's overrides and a
    species' strategy with the old key warn, name the new key and give the same config."""
    from warp_dvm.parameters import Replica

    value = PAPER_OLD_KEYS[key]
    new = Config().replace(**{f"strategy.params.{key}": value})
    assert getattr(paper_section(new), key) == value
    warning = f"strategy.{key} is deprecated: use strategy.params.{key}"
    with pytest.warns(FutureWarning, match=warning):
        assert Config.from_dict({"strategy": {key: value}}) == new
    with pytest.warns(FutureWarning, match=warning):
        assert Config().replace(**{f"strategy.{key}": value}) == new
    with pytest.warns(FutureWarning, match=warning):
        assert Replica(10.0, 0.8, 0, {f"strategy.{key}": value}).config(Config()) == Replica(
            10.0, 0.8, 0, {f"strategy.params.{key}": value}).config(Config())
    with pytest.warns(FutureWarning, match=warning):  # the old key beside the new keeps the new
        both = Config.from_dict({"strategy": {key: value, "params": {key: getattr(paper_section(Config()), key)}}})
    assert both == Config().replace(**{f"strategy.params.{key}": getattr(paper_section(Config()), key)})
    with pytest.warns(FutureWarning, match=warning):  # for another strategy it meant nothing
        assert Config.from_dict({"strategy": {"kind": "target_depth", key: value}}).strategy.params == {}
    species = {"swarm": {"n": 20, "species": [{"name": "a", "n": 10}, {"name": "b", "n": 10}]}}
    with pytest.warns(FutureWarning, match=warning):
        old = Config.from_dict({**species, "swarm": {**species["swarm"], "species": [
            {"name": "a", "n": 10}, {"name": "b", "n": 10, "strategy": {key: value}}]}})
    assert old.swarm.species[1].strategy == {"params": {key: value}}


def test_the_paper_strategys_old_keys_on_the_command_line():
    """The command line's ``strategy.l=0.002`` (and the other renamed keys) reads as
    ``strategy.params.l=0.002``, with the warning on stderr."""
    shown = subprocess.run([sys.executable, "-m", "warp_dvm", "--cfg", "job", "strategy.l=0.002",
                            "strategy.form=printed", "run.device=cpu"], capture_output=True, text=True, timeout=600)
    assert shown.returncode == 0, shown.stderr
    assert "use strategy.params.l" in shown.stderr and "use strategy.params.form" in shown.stderr
    assert yaml.safe_load(shown.stdout)["strategy"]["params"] == {"l": 0.002, "form": "printed"}
    cfg = app.config_from_hydra(compose_config("strategy.params.l=0.002"), ["strategy.params.l=0.002"])
    assert paper_section(cfg).l == 0.002 and paper_section(cfg).r == paper_section(Config()).r


def test_the_paper_strategys_calibrated_defaults_stay():
    """The move kept the calibrated defaults (docs/calibration.md) and their checks."""
    st = paper_section(Config())
    assert (st.form, st.r, st.l, st.branch, st.surface) == ("richards", 0.0008612730286467723, 7.489330683884977e-05,
                                                            "target", "clamp")
    from warp_dvm.resolve import resolve

    assert resolve(Config()).strategy_section == st
    for key, bad, message in (("l", 0.0, "must be > 0"), ("r", float("nan"), "must be finite"),
                              ("form", "typeset", "must be one of printed, richards"),
                              ("branch", "x", "must be one of target, light"),
                              ("surface", "x", "must be one of clamp, dirichlet")):
        with pytest.raises(ConfigError, match=f"^strategy.params.{key}: {message}"):
            resolve(Config().replace(**{f"strategy.params.{key}": bad}))


def test_a_stored_config_with_the_paper_strategys_old_keys_reads_silently():
    """A store's config written by 0.2 holds every old key (at its default or not): it reads as
    the config it was, without a warning, and a run of the same config resumes it."""
    import warnings

    stored = Config().to_dict()
    stored["strategy"].pop("params")
    stored["strategy"].update(l=7.489330683884977e-05, r=0.0008612730286467723, form="richards", branch="target",
                              surface="clamp")  # as 0.2 wrote every config
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert Config.from_stored(stored) == Config()
        assert first_difference(stored, Config().to_dict()) is None
        stored["strategy"].update(l=0.002, form="printed")
        changed = Config().replace(**{"strategy.params.l": 0.002, "strategy.params.form": "printed"})
        assert Config.from_stored(stored) == changed
        assert first_difference(stored, changed.to_dict()) is None
        assert first_difference(stored, Config().to_dict())[0] == "strategy.params"


def test_renamed_keys_are_read_for_one_version_with_a_warning_naming_the_new_key():
    """``interaction.epsilon`` (0.2) is ``interaction.params.epsilon`` now: a dict, a dotted
    replace and the command line with the old key warn and mean the new one; a store's config
    written with it reads as the config it was (no warning: the store is as it was written)."""
    new = Config().replace(**{"interaction.params.epsilon": 0.5})
    with pytest.warns(FutureWarning, match="interaction.epsilon is deprecated: use interaction.params.epsilon"):
        assert Config.from_dict({"interaction": {"epsilon": 0.5}}) == new
    with pytest.warns(FutureWarning, match="use interaction.params.epsilon"):
        assert Config().replace(**{"interaction.epsilon": 0.5}) == new
    with pytest.warns(FutureWarning):  # for another force it meant nothing
        assert Config.from_dict({"interaction": {"kind": "harmonic", "epsilon": 0.5}}).interaction.params == {}
    shown = subprocess.run([sys.executable, "-m", "warp_dvm", "--cfg", "job", "interaction.epsilon=0.5",
                            "run.device=cpu"], capture_output=True, text=True, timeout=600)
    assert shown.returncode == 0 and "epsilon: 0.5" in shown.stdout
    assert "use interaction.params.epsilon" in shown.stderr
    stored = Config().to_dict()
    stored["interaction"]["epsilon"] = 1.0  # as 0.2 wrote every config
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert Config.from_stored(stored) == Config()
        assert first_difference(stored, Config().to_dict()) is None  # it resumes
        stored["interaction"]["epsilon"] = 0.5
        assert Config.from_stored(stored) == new
        assert first_difference(stored, new.to_dict()) is None


def test_stored_configs_of_older_versions_load():
    """A store's config may hold engine settings this version retired (they change no result):
    they are dropped; anywhere else, and on the command line, an unknown key is an error."""
    stored = Config().to_dict()
    stored["performance"]["drift_tolerance"] = 0.5
    assert Config.from_stored(stored) == Config()
    with pytest.raises(ConfigError, match="performance.drift_tolerance"):
        Config.from_dict(stored)
    stored["swarm"]["colour"] = "red"
    with pytest.raises(ConfigError, match="swarm.colour"):
        Config.from_stored(stored)
