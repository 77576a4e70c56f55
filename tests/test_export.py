"""``python -m warp_dvm.export``: a run's Dataset and its trajectories as netCDF files that plain
xarray reads back equal to the store, in metres and seconds on request; bad input is one line
and a failed export leaves the files that were there."""

import numpy as np
import pytest

from warp_dvm import Config, Simulation, decoded_attrs
from warp_dvm.export import main, trajectories_path
from warp_dvm.store import RunStore, writer_record

xr = pytest.importorskip("xarray")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, device):
    """A complete little run, made once (the exports only read it): 40 free swimmers, 3 of them
    tracked, 4 frames."""
    cfg = Config.from_dict({"swarm": {"n": 40}, "domain": {"lx": 6.0, "ly": 6.0, "lz": 100.0},
                            "light": {"enabled": False}, "strategy": {"enabled": False, "h": 50.0},
                            "interaction": {"enabled": False}, "run": {"dt": 0.002, "steps": 60, "device": device},
                            "output": {"bins": 10, "tracks": 3, "every": 20}})
    sim = Simulation(cfg)
    store = RunStore.create(tmp_path_factory.mktemp("export") / "run" / "run.zarr", cfg)
    store.add_writer(writer_record("cpu", "cpu (test)", 0, None))
    store.write_frames(sim.frames(), cfg)
    for _ in range(3):
        sim.advance(cfg.output.every)
        store.write_frames(sim.frames(), cfg)
    store.set_attrs(status="complete")
    return store.path.parent


def test_export_writes_the_dataset_and_the_trajectories(run_dir, tmp_path, capsys):
    out = tmp_path / "out.nc"
    assert main([str(run_dir), "--to", str(out)]) == 0
    assert capsys.readouterr().out.split() == [str(out), str(trajectories_path(out))]
    store = RunStore.open(run_dir)
    with xr.open_dataset(out) as ds:
        np.testing.assert_array_equal(ds["C_h"].values, store.read("C_h"))
        np.testing.assert_array_equal(ds["z"].values, store.read("z"))
        np.testing.assert_array_equal(ds["time"].values, store.read("time"))
        np.testing.assert_array_equal(ds["track_position"].values, store.read("tracks/position"))
        assert ds["z"].attrs["units"] == "sigma" and "sigma" in ds["z"].attrs["description"]
        assert decoded_attrs(ds)["config"] == store.attrs["config"]
    with xr.open_dataset(tmp_path / "out_trajectories.nc") as traj:
        assert dict(traj.sizes) == {"trajectory": 3, "obs": 4} and traj.attrs["featureType"] == "trajectory"
        np.testing.assert_array_equal(traj["z"].values, store.read("tracks/position")[..., 2].T)
        np.testing.assert_array_equal(traj["w"].values, store.read("tracks/w").T)


def test_export_in_metres_and_seconds(run_dir, tmp_path):
    out = tmp_path / "si.nc"
    assert main([str(run_dir), "output.sigma_m=1e-4", "--to", str(out), "output.tau_g_s=2.5"]) == 0
    store = RunStore.open(run_dir)
    start = np.datetime64(store.writers[0]["started"][:19])
    with xr.open_dataset(out) as ds:
        assert ds["z"].attrs["units"] == "m" and ds["C_h"].attrs["units"] == "m-3"
        np.testing.assert_allclose(ds["z"].values, store.read("z") * 1e-4)
        np.testing.assert_allclose((ds["time"].values - start) / np.timedelta64(1, "s"), store.read("time") * 2.5)
    with xr.open_dataset(trajectories_path(out)) as traj:
        assert traj["x"].attrs["units"] == "m" and traj["x"].attrs["axis"] == "X"
        np.testing.assert_allclose(traj["x"].values, store.read("tracks/position")[..., 0].T * 1e-4, rtol=1e-6)


@pytest.mark.parametrize("args,key", [
    (["swarm.n=3"], "swarm.n"),                                   # a key of what ran
    (["output.sigma_m=1e-4"], "output.tau_g_s"),                  # metres without seconds
    (["output.sigma_m=-1", "output.tau_g_s=1"], "output.sigma_m"),
    (["output.sigma_m=1,2", "output.tau_g_s=1"], "output.sigma_m"),  # a sweep
])
def test_bad_input_is_one_line_and_writes_nothing(run_dir, tmp_path, capsys, args, key):
    out = tmp_path / "out.nc"
    assert main([str(run_dir), "--to", str(out), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"warp_dvm: error: {key}: "), err
    assert list(tmp_path.glob("out*")) == []


def test_a_failed_export_leaves_the_files_that_were_there(run_dir, tmp_path, monkeypatch, capsys):
    """A write that fails (a full disk) on the second file: both files are as they were, and no
    partial file is left beside them."""
    out = tmp_path / "out.nc"
    assert main([str(run_dir), "--to", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in tmp_path.glob("out*")}
    calls = []
    real = xr.Dataset.to_netcdf

    def to_netcdf(self, path=None, *args, **kwargs):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return real(self, path, *args, **kwargs)

    monkeypatch.setattr(xr.Dataset, "to_netcdf", to_netcdf)
    assert main([str(run_dir), "--to", str(out), "output.sigma_m=1e-4", "output.tau_g_s=2"]) == 1
    assert "No space left on device" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in tmp_path.glob("out*")} == before
    assert not list(tmp_path.glob(".out*"))
