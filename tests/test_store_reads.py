"""The store's typed reads (warp_dvm/store_reads.py) against what was written into it, and
phase.zarr through its writer (warp_dvm/store_phase.py). Frames made by hand: no simulation."""

import numpy as np
import pytest

from warp_dvm import Config, Replica
from warp_dvm.observers import Frames
from warp_dvm.store import RunStore
from warp_dvm.store_phase import GRID_ARRAYS, RUN_ARRAYS, write_phase_store

SPECIES = [{"name": "deep", "n": 4}, {"name": "surf", "n": 4}]
BINS, TRACKS = 5, 2


def frames(steps, classes, bins=BINS, tracks=TRACKS):
    """Frames whose every value names its place: class c, frame k (its step), bin or track j."""
    steps = np.asarray(steps, np.int64)
    c, k = np.arange(classes)[:, None], steps[None, :] // 10
    n = len(steps)
    grid = (1000 * c + k)[..., None] + np.zeros((classes, n, bins))
    track = (1000 * c + k)[..., None] + np.arange(tracks)[None, None, :] / 10
    return Frames(step=steps, counts=grid + np.arange(bins) / 100, z_star=(1000 * c + k).astype(np.float32),
                  n_active=np.broadcast_to(c + k, (classes, n)).copy(), p_up_mean=(c + k / 100).astype(np.float32),
                  track_position=np.stack([track] * 3, -1).astype(np.float32),
                  track_orientation=-np.stack([track] * 3, -1).astype(np.float32), track_w=track.astype(np.float32))


def config(**extra):
    base = {"swarm": {"n": 8}, "domain": {"lx": 1.0, "ly": 1.0, "lz": float(BINS)},
            "run": {"steps": 50, "dt": 0.1}, "output": {"every": 10, "bins": BINS, "tracks": TRACKS}}
    cfg = Config.from_dict(base)
    return cfg.replace(**extra) if extra else cfg


@pytest.fixture
def mixed_batch(tmp_path):
    """Two replicas of two species, frames 0-3 written (steps 0-30)."""
    cfg = config(**{"swarm.species": SPECIES})
    store = RunStore.create(tmp_path / "run.zarr", cfg, replicas=[Replica(1.0, 0.5, 0), Replica(2.0, 0.5, 1)])
    store.write_frames(frames([0, 10], 4), cfg)
    store.write_frames(frames([20, 30], 4), cfg)
    return RunStore.open(tmp_path / "run.zarr")


def test_each_read_is_the_class_it_names(mixed_batch):
    """Class c = replica * 2 + species: c_h(r, s) holds class 2 r + s, frame by frame, bin by bin;
    a read without an index keeps that axis, in the store's order (replica, species, time, ...)."""
    store = mixed_batch
    assert store.n_replicas == 2 and store.frames_written == 4
    np.testing.assert_array_equal(store.time(), [0.0, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(store.z(), np.arange(BINS) + 0.5)
    np.testing.assert_allclose(store.z_edges(), np.arange(BINS + 1))
    assert store.c_h().shape == (2, 2, 4, BINS) and store.c_h(1).shape == (2, 4, BINS)
    for r in range(2):
        for s in range(2):
            c = 2 * r + s
            want = (1000 * c + np.arange(4))[:, None] + np.arange(BINS) / 100  # lx ly dz = 1: C_h = counts
            np.testing.assert_allclose(store.c_h(r, s), want, rtol=1e-6)
            np.testing.assert_allclose(store.c_h(replica=r)[s], want, rtol=1e-6)
            np.testing.assert_array_equal(store.z_star(r, s), 1000 * c + np.arange(4))
            np.testing.assert_array_equal(store.n_active(r, s), c + np.arange(4))
            tracks = store.tracks(r, s)
            assert tracks.position.shape == (4, TRACKS, 3) and tracks.w.shape == (4, TRACKS)
            one = store.tracks(r, s, track=1)
            np.testing.assert_allclose(one.position[:, 0], 1000 * c + np.arange(4) + 0.1, rtol=1e-6)
            np.testing.assert_allclose(one.orientation, -one.position)
    np.testing.assert_allclose(store.p_up_mean(species=1)[:, 0], [1.0, 3.0], rtol=1e-6)  # frame 0, each replica


def test_reads_stop_at_the_frames_written(mixed_batch):
    """A store cut back to a checkpoint (frames past it may be incomplete) reads as that many
    frames, every read alike."""
    store = RunStore.open(mixed_batch.path, mode="r+")
    store.truncate(3)
    store = RunStore.open(mixed_batch.path)
    assert store.time().shape == (3,) and store.c_h().shape[-2] == 3 and store.tracks().w.shape[-2] == 3
    assert store.z_star(0, 0).shape == store.n_active(1, 1).shape == store.p_up_mean(0, 1).shape == (3,)


def test_an_index_along_an_axis_the_store_lacks_is_an_error(tmp_path):
    """A solo run of one species has neither a replica nor a species axis: replica=0 there must
    not read the first frame, nor species=0 the first bin."""
    cfg = config()
    store = RunStore.create(tmp_path / "run.zarr", cfg)
    store.write_frames(frames([0, 10, 20], 1), cfg)
    assert store.n_replicas == 1 and store.c_h().shape == (3, BINS)
    for kwargs in ({"replica": 0}, {"species": 0}):
        with pytest.raises(ValueError, match="has no (replica|species) axis"):
            store.c_h(**kwargs)
    np.testing.assert_array_equal(store.tracks(track=0).w, [0.0, 1.0, 2.0])
    assert store.organisms() is None
    store.write_organisms(np.arange(8.0)[None], np.ones((1, 8)))
    np.testing.assert_array_equal(store.organisms()["depth"], np.arange(8.0))
    assert store.frames_per_chunk >= 3


def test_phase_zarr_through_its_writer_reads_back_and_replaces_the_last(tmp_path):
    """phase.zarr holds each array of its layout with its dims (xarray reads it), its attributes,
    and replaces a phase.zarr already there; arrays not of the layout are refused."""
    xr = pytest.importorskip("xarray")
    runs = {name: np.arange(3.0) for name in RUN_ARRAYS}
    runs.update(n_z=np.ones((3, 4)), z=np.arange(4.0), regime=np.zeros(3, np.int32))
    grid = {"pe": np.arange(2.0), "w": np.arange(3.0), "mu_over_lz": np.zeros((2, 3)), "alpha": np.zeros((2, 3)),
            "regime": np.zeros((2, 3), np.int32)}
    assert set(grid) == set(GRID_ARRAYS)
    write_phase_store(tmp_path, {**runs, "seed": np.zeros(3, int)}, grid, {"runs": 3})
    path = write_phase_store(tmp_path, runs, grid, {"runs": 3, "regimes": ["a"]})
    ds, g = xr.open_zarr(path), xr.open_zarr(path, group="grid")
    assert ds["n_z"].dims == ("run", "z") and g["mu_over_lz"].dims == ("pe", "w")
    np.testing.assert_array_equal(ds["seed"].values, np.arange(3.0))  # the second write's
    assert ds.attrs["regimes"] == ["a"] and not (tmp_path / "phase.zarr.making").exists()
    with pytest.raises(ValueError, match="not"):
        write_phase_store(tmp_path, {"pe": np.zeros(3)}, grid, {})
