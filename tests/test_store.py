"""The store's layout read back as a reader of ``run.zarr`` sees it: the depth coordinate against
the swimmers' own depths, and the two checkpoint slots against a write that dies part-way."""

import numpy as np
import pytest
import zarr

from warp_dvm import Config, Simulation
from warp_dvm.store import RunStore


def test_stored_depths_are_the_centres_of_the_histogram_bins(tmp_path, ideal):
    """``z`` holds the bin centres (k + 1/2) lz / bins and ``z_edges`` the edges k lz / bins;
    ``C_h`` of the frames written is the histogram of the swimmers' depths over those edges,
    divided by the bin volume lx ly dz; ``frames_written`` counts the frames.

    4000 swimmers uniform over a 100 sigma column in 50 bins (dz = 2). Each swimmer is then
    within half a bin of its bin's stored centre, so the depth mean that a reader gets from
    ``z`` and ``C_h`` equals the swimmers' own mean to within the spread of a uniform offset in
    a bin, dz / sqrt(12 N) = 0.009 sigma; the tolerance, 0.05 sigma, is five of those. Depths
    stored as the bins' upper or lower edges put it off by dz / 2 = 1 sigma, and a bin index one
    off moves every count to the next bin. No swimmer lies within 1e-4 of a bin width of an
    edge but the surface (checked), so float32 rounding of z / dz cannot put one in another bin
    than NumPy's. The second frame, 100 steps on, has swimmers held at the surface."""
    lz, bins = 100.0, 50
    cfg = ideal(**{"swarm.n": 4000, "swarm.initial": "uniform", "domain.lz": lz, "strategy.h": 50.0,
                   "output.bins": bins, "run.steps": 200})
    sim = Simulation(cfg)
    store = RunStore.create(tmp_path / "run.zarr", cfg)
    depths = [sim.positions()[sim.active(), 2]]
    store.write_frames(sim.frames(), cfg)
    assert store.frames_written == 1
    sim.advance(cfg.output.every)
    depths.append(sim.positions()[sim.active(), 2])
    store.write_frames(sim.frames(), cfg)

    store = RunStore.open(tmp_path / "run.zarr")
    assert store.frames_written == 2
    np.testing.assert_array_equal(store.read("step"), [0, 100])  # the arrays hold the frames written
    dz = lz / bins
    z, edges = store.read("z"), store.read("z_edges")
    np.testing.assert_allclose(edges, np.arange(bins + 1) * dz, rtol=0, atol=1e-12)
    np.testing.assert_allclose(z, (np.arange(bins) + 0.5) * dz, rtol=0, atol=1e-12)
    c_h = store.read("C_h")
    volume = cfg.domain.lx * cfg.domain.ly * dz
    for frame, depth in enumerate(depths):
        depth = depth.astype(np.float64)
        offset = depth / dz - np.floor(depth / dz)
        # none at an edge but the surface, where swimmers are held at z = 0, in bin 0 either way
        assert np.minimum(offset, 1.0 - offset)[depth > 0].min() > 1e-4
        counts, _ = np.histogram(depth, np.arange(bins + 1) * dz)
        np.testing.assert_allclose(c_h[frame] * volume, counts, rtol=1e-6)  # float32 C_h
        mean = (c_h[frame] * z).sum() / c_h[frame].sum()
        assert mean == pytest.approx(depth.mean(), abs=0.05)
    assert c_h.shape[0] == 2  # no frame beyond those written


class Killed(BaseException):
    """The death of a checkpoint write part-way: a BaseException, so that no ``except Exception``
    on the way handles it (a SIGKILL leaves no handler a chance)."""


def checkpoint_state(step, n=40, seed=0):
    rng = np.random.default_rng(seed + step)
    return {"step": step, "position": rng.uniform(0, 8, (n, 3)).astype(np.float32),
            "image": rng.integers(-3, 4, (n, 2)).astype(np.int32),
            "orientation": rng.normal(size=(n, 3)).astype(np.float32),
            "w_down": rng.poisson(2.0, n).astype(np.float32)}


def assert_state_equal(got, want):
    assert got["step"] == want["step"]
    for key in ("position", "image", "orientation", "w_down"):
        np.testing.assert_array_equal(got[key], want[key], err_msg=key)


#: Where the write dies: at the k-th array of the slot (position, image, orientation, w_down,
#: the unwrapped x and y), or with the slot complete but the pointer to it not yet written.
DEATHS = [("array", k) for k in range(5)] + [("pointer", 0)]


@pytest.mark.parametrize("where,k", DEATHS)
def test_checkpoints_alternate_slots_and_a_write_that_dies_keeps_the_last(tmp_path, monkeypatch, where, k):
    """Checkpoints go to slots a, b, a, b, ...: each into the slot the store does not point at,
    so that a write which dies part-way (here: at each array of the slot in turn, and just before
    the pointer) leaves the last complete checkpoint as it was, readable from a fresh open of
    the store, and the write after it completes as usual. A store that always wrote slot a
    would have deleted that one checkpoint before dying."""
    cfg = Config.from_dict({"swarm": {"n": 40}, "domain": {"lx": 8.0, "ly": 8.0}})
    path = tmp_path / "run.zarr"
    store = RunStore.create(path, cfg)
    first, second, third, fourth = (checkpoint_state(step) for step in (1000, 2000, 3000, 4000))
    store.write_checkpoint(first, 2)
    assert store.attrs["checkpoint"] == "a"
    store.write_checkpoint(second, 3)
    assert store.attrs["checkpoint"] == "b"

    calls = []
    if where == "array":
        create_array = zarr.Group.create_array

        def dying_create_array(self, name, *args, **kwargs):
            if len(calls) == k:
                raise Killed
            calls.append(name)
            return create_array(self, name, *args, **kwargs)

        monkeypatch.setattr(zarr.Group, "create_array", dying_create_array)
    else:
        commit = RunStore._commit

        def dying_commit(self, **attrs):
            if "checkpoint" in attrs:  # the one write that points at the new slot
                calls.append("pointer")
                raise Killed
            return commit(self, **attrs)

        monkeypatch.setattr(RunStore, "_commit", dying_commit)
    with pytest.raises(Killed):
        store.write_checkpoint(third, 4)
    assert len(calls) == k or where == "pointer"
    monkeypatch.undo()

    reread = RunStore.open(path)
    assert reread.attrs["checkpoint"] == "b"
    state, frames = reread.read_checkpoint()
    assert_state_equal(state, second)
    assert frames == 3

    store = RunStore.open(path, mode="r+")
    store.write_checkpoint(third, 4)
    assert store.attrs["checkpoint"] == "a"
    store.write_checkpoint(fourth, 5)
    assert store.attrs["checkpoint"] == "b"
    state, frames = RunStore.open(path).read_checkpoint()
    assert_state_equal(state, fourth)
    assert frames == 5


def test_a_failed_store_says_why_until_it_resumes(tmp_path):
    """``mark_failed`` writes ``failure`` beside ``status: failed``, as a reader reopening the store
    sees it; the resume's ``mark_running`` leaves no failure of the run before."""
    path = tmp_path / "run.zarr"
    RunStore.create(path, Config.from_dict({"run": {"device": "cpu"}})).mark_failed("numerical fault at step 3")
    store = RunStore.open(path, mode="r+")
    assert (store.status, store.attrs["failure"]) == ("failed", "numerical fault at step 3")
    store.mark_running()
    again = RunStore.open(path)
    assert again.status == "running" and again.attrs["failure"] is None
