"""The store as the ocean-modelling tools read it: CF attributes on the arrays as written (read
with plain xarray, decoded with cf_xarray), ``open_run`` and the CF trajectory view of the
tracks, for a solo run and a batch."""

import json

import numpy as np
import pytest

from warp_dvm import Replica, Simulation, decoded_attrs, open_run, trajectories
from warp_dvm.config import ConfigError
from warp_dvm.store import RunStore, writer_record

xr = pytest.importorskip("xarray")


def write_run(path, cfg, replicas=None, frames=2):
    """A store with ``frames`` of its frames written (of cfg's n_frames), as a run writes them."""
    sim = Simulation(cfg, replicas)
    store = RunStore.create(path, cfg, replicas=replicas)
    store.write_frames(sim.frames(), cfg)
    for _ in range(frames - 1):
        sim.advance(cfg.output.every)
        store.write_frames(sim.frames(), cfg)
    return store


@pytest.fixture
def small(ideal):
    """Free swimmers in a 100 sigma column, a few tracked, 5 frames long."""
    return ideal(**{"swarm.n": 60, "domain.lx": 6.0, "domain.ly": 6.0, "domain.lz": 100.0, "strategy.h": 50.0,
                    "output.bins": 20, "output.tracks": 3, "output.every": 20, "run.steps": 80})


def test_the_store_as_written_carries_cf_attributes(tmp_path, small):
    """Read with plain xarray (no warp_dvm in the way): the root says which conventions it
    follows, every array has units and a long_name, time and depth have their CF standard names
    and axes, depth is positive down, and cf_xarray finds the time and vertical axes by them."""
    cf_xarray = pytest.importorskip("cf_xarray")  # noqa: F841 - registers the .cf accessor
    write_run(tmp_path / "run.zarr", small)
    ds = xr.open_zarr(tmp_path / "run.zarr", consolidated=False)
    tracks = xr.open_zarr(tmp_path / "run.zarr", group="tracks", consolidated=False)
    assert ds.attrs["Conventions"].startswith("CF-")
    assert ds.attrs["title"] and ds.attrs["source"].startswith("warp_dvm")
    for name, var in {**ds.variables, **tracks.variables}.items():
        assert var.attrs.get("units"), name
        assert var.attrs.get("long_name"), name
    assert ds["time"].attrs["standard_name"] == "time" and ds["time"].attrs["units"] == "tau_G"
    assert ds["z"].attrs["standard_name"] == "depth"
    for name in ("z", "z_edges", "z_star"):
        assert ds[name].attrs["positive"] == "down", name
    assert ds["C_h"].attrs["units"] == "sigma-3"
    assert ds.cf.axes == {"T": ["time"], "Z": ["z"]}
    assert ds.cf["depth"].name == "z"
    decoded = xr.decode_cf(ds)  # model units: no calendar to decode, nothing refused
    np.testing.assert_array_equal(decoded["time"].values[:2], [0.0, small.output.every * small.run.dt])


def test_open_run_holds_the_frames_written_and_adds_the_tracks(tmp_path, small):
    store = write_run(tmp_path / "run.zarr", small, frames=3)
    assert store.attrs["n_frames"] == 5
    ds = open_run(tmp_path)  # the run folder, as a user has it
    assert ds.sizes["time"] == 3 and not np.isnan(ds["C_h"].values).any()
    assert ds["track_position"].dims == ("time", "track", "xyz")
    assert list(ds["xyz"].values) == ["x", "y", "z"]
    assert ds["track_w"].dims == ("time", "track")
    np.testing.assert_array_equal(ds["track_position"].values, store.read("tracks/position")[:3])
    assert ds["z"].attrs["bounds"] == "z_bounds"
    np.testing.assert_array_equal(ds["z_bounds"].values[:, 0], store.read("z_edges")[:-1])
    np.testing.assert_array_equal(ds["z_bounds"].values[:, 1], store.read("z_edges")[1:])
    assert ds["track_position"].attrs["units"] == "sigma"
    assert decoded_attrs(ds)["config"]["output"]["tracks"] == 3
    whole = open_run(tmp_path / "run.zarr", written_only=False, tracks=False)
    assert whole.sizes["time"] == 3  # the arrays grow with the frames written, none beyond them
    assert "track_position" not in whole


def test_trajectory_view_of_a_batch(tmp_path, small):
    """Two replicas of three tracks: six trajectories, replica-major, each over the frames
    written, with time as a (trajectory, obs) variable and the ids marked ``cf_role``, as
    Parcels' and OpenDrift's files have them; written to netCDF and read back unchanged."""
    cf_xarray = pytest.importorskip("cf_xarray")  # noqa: F841
    replicas = [Replica(pe=1.0, w=0.5, seed=0), Replica(pe=10.0, w=1.2, seed=1)]
    store = write_run(tmp_path / "run.zarr", small, replicas, frames=4)
    traj = trajectories(tmp_path)
    assert dict(traj.sizes) == {"trajectory": 6, "obs": 4}
    for name in ("time", "x", "y", "z", "p_x", "p_y", "p_z", "w"):
        assert traj[name].dims == ("trajectory", "obs"), name
    assert traj.attrs["featureType"] == "trajectory" and traj.attrs["Conventions"].startswith("CF-")
    assert traj["trajectory"].attrs["cf_role"] == "trajectory_id"
    assert traj.cf.cf_roles == {"trajectory_id": ["trajectory"]}
    assert traj["z"].attrs["positive"] == "down" and traj["z"].attrs["standard_name"] == "depth"
    assert traj.cf["time"].dims == ("trajectory", "obs")
    position = store.read("tracks/position")  # (replica, time, track, xyz)
    for k in range(6):
        r, t = divmod(k, 3)
        assert int(traj["replica"][k]) == r and int(traj["track"][k]) == t
        assert float(traj["pe"][k]) == replicas[r].pe and float(traj["W"][k]) == replicas[r].w
        np.testing.assert_array_equal(traj["x"].values[k], position[r, :4, t, 0])
        np.testing.assert_array_equal(traj["z"].values[k], position[r, :4, t, 2])
        np.testing.assert_array_equal(traj["time"].values[k], store.read("time")[:4])
    assert json.loads(traj.attrs["config"])["output"]["tracks"] == 3
    traj.to_netcdf(tmp_path / "tracks.nc", engine="scipy")
    with xr.open_dataset(tmp_path / "tracks.nc", engine="scipy") as back:
        xr.testing.assert_identical(back.load(), traj)


def test_open_run_writes_netcdf_and_its_attributes_come_back(tmp_path, small):
    """The Dataset goes to netCDF as it is (the store's mappings and lists are JSON text there)
    and decoded_attrs gives them back; every variable in sigma or tau_G says so in words."""
    store = write_run(tmp_path / "run.zarr", small, frames=3)
    store.add_writer(writer_record("cpu", "cpu (test)", 0, None))
    ds = open_run(tmp_path)
    ds.to_netcdf(tmp_path / "run.nc", engine="scipy")
    with xr.open_dataset(tmp_path / "run.nc", engine="scipy") as back:
        attrs = decoded_attrs(back)
        assert attrs["config"] == store.attrs["config"] and attrs["writers"] == store.writers
        assert attrs["batched"] is False and attrs["frames_written"] == 3
        np.testing.assert_array_equal(back["C_h"].values, store.read("C_h")[:3])
        for name, var in back.variables.items():
            if any(u in var.attrs.get("units", "").split() for u in ("sigma", "tau_G", "sigma-3", "tau_G-1")):
                assert "sigma" in var.attrs["description"] or "tau_G" in var.attrs["description"], name
    assert "description" in ds["time"].attrs and "tau_G" in ds["time"].attrs["description"]


def test_physical_units_on_request(tmp_path, small):
    """With the organism's sigma in metres and tau_G in seconds (output.sigma_m, output.tau_g_s)
    the Dataset and the trajectories are in UDUNITS metres and seconds, time since the run's
    start; cf_xarray finds X, Y, Z and T, and pint (through cf_xarray) parses every unit."""
    pytest.importorskip("cf_xarray")
    units = pytest.importorskip("cf_xarray.units").units  # pint with the UDUNITS syntax
    sigma_m, tau_g_s = 2e-4, 3.0
    cfg = small.replace(**{"output.sigma_m": sigma_m, "output.tau_g_s": tau_g_s})
    store = write_run(tmp_path / "run.zarr", cfg, frames=3)
    store.add_writer(writer_record("cpu", "cpu (test)", 0, None))
    start = np.datetime64(store.writers[0]["started"][:19])
    ds = open_run(tmp_path)
    traj = trajectories(ds)
    assert ds.cf.axes == {"T": ["time"], "Z": ["z"]}
    assert traj.cf.axes == {"T": ["time"], "X": ["x"], "Y": ["y"], "Z": ["z"]}
    assert traj["x"].attrs["standard_name"] == "projection_x_coordinate"
    assert traj["y"].attrs["standard_name"] == "projection_y_coordinate"
    assert ds["z"].attrs["units"] == "m" and ds["C_h"].attrs["units"] == "m-3"
    assert ds["track_w"].attrs["units"] == "m s-1" and ds["time"].attrs["units"].startswith("seconds since ")
    physical = {"time": "s", "z": "m", "z_edges": "m", "z_bounds": "m", "z_star": "m", "C_h": "m-3",
                "track_position": "m", "track_w": "m s-1", "x": "m", "y": "m", "w": "m s-1"}
    for data in (ds, traj):
        for name, var in data.variables.items():
            if "units" in var.attrs:
                unit = units(var.attrs["units"].split(" since ")[0])
                expected = physical.get(name, "1")  # the counts and ratios stay "1"
                assert unit.dimensionality == units(expected).dimensionality, (name, var.attrs["units"])
    np.testing.assert_allclose(ds["z"].values, store.read("z") * sigma_m)
    np.testing.assert_allclose(ds["time"].values, store.read("time")[:3] * tau_g_s)
    np.testing.assert_allclose(ds["C_h"].values, store.read("C_h")[:3] / sigma_m ** 3, rtol=1e-6)
    np.testing.assert_allclose(ds["track_w"].values, store.read("tracks/w")[:3] * sigma_m / tau_g_s, rtol=1e-6)
    np.testing.assert_allclose(traj["x"].values[1], store.read("tracks/position")[:3, 1, 0] * sigma_m, rtol=1e-6)
    traj.to_netcdf(tmp_path / "tracks.nc", engine="scipy")
    with xr.open_dataset(tmp_path / "tracks.nc", engine="scipy") as back:  # decoded: dates from the start
        seconds = (back["time"].values[0] - start) / np.timedelta64(1, "s")
        np.testing.assert_allclose(seconds, store.read("time")[:3] * tau_g_s)
    model = trajectories(write_run(tmp_path / "model" / "run.zarr", small, frames=2).path)  # the model's units
    assert model["x"].attrs["axis"] == "X" and "standard_name" not in model["x"].attrs  # no CF name for sigma
    assert model["x"].attrs["units"] == "sigma" and "sigma" in model["x"].attrs["description"]
    with pytest.raises(ConfigError, match="output.tau_g_s"):
        open_run(tmp_path, sigma_m=1e-3)


def test_a_swarm_of_species_goes_to_netcdf(tmp_path, small):
    """Two species of three tracks each: six trajectories, species by species, each named by its
    species; the Dataset (its species names Zarr's variable-width strings) and the view both
    written to netCDF."""
    cfg = small.replace(**{"swarm.species": [{"name": "a", "n": 30}, {"name": "b", "n": 30, "diameter": 1.5}]})
    store = write_run(tmp_path / "run.zarr", cfg, frames=2)
    traj = trajectories(tmp_path)
    assert dict(traj.sizes) == {"trajectory": 6, "obs": 2}
    assert list(traj["species"].values) == ["a"] * 3 + ["b"] * 3 and list(traj["track"].values) == [0, 1, 2] * 2
    np.testing.assert_array_equal(traj["z"].values[4], store.read("tracks/position")[1, :2, 1, 2])
    open_run(tmp_path).to_netcdf(tmp_path / "run.nc", engine="scipy")
    traj.to_netcdf(tmp_path / "tracks.nc", engine="scipy")
    with xr.open_dataset(tmp_path / "run.nc", engine="scipy") as back:
        assert list(back["species"].values) == ["a", "b"]
        np.testing.assert_array_equal(back["C_h"].values, store.read("C_h")[:, :2])
