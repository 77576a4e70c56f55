"""The observers (warp_dvm/observers.py) and the store (docs/output.md) against what they promise,
each computed anew from the swarm's state: the depth histogram of the swimmers in the column,
how many are in it, their mean up . p, z_*(t), the tracked swimmers' places, orientations and
strategy velocities, frame by frame; and a run's store holding every one of its frames, at
its times, normalised, named and in the units the output page says."""

import re
from pathlib import Path

import numpy as np
import pytest
import reference as ref

from warp_dvm import Config, Replica, Simulation
from warp_dvm.strategies.paper import paper_section

#: Two replicas of their own niche depth H (two parameter sets), each of two species, in a short
#: column with the light off (z_* = H all day) and a strong downward swim below H (Eq. 3 with
#: dI/dt = 0: w = w_up (1 + tanh(-k_d / L)) / 2 + w_down (2 tanh(-k_d / L) - 1) / 2 = -1.25 for
#: w_up = 2, w_down = 4), so that swimmers leave through the bottom within the frames; the pair
#: force on, so that the slots are sorted by cell and a slot's index is not its swimmer's; a
#: narrow box, so that swimmers cross its periodic sides; four frames kept on the device, so that
#: a run's frames come to the host in several blocks of several; the organisms' depths summed
#: over an analysis window that opens a quarter of a 16 tau_G day in (t = 4 tau_G, half way
#: through the runs below).
OBSERVED = {"swarm": {"n": 60, "layer_width": 0.25, "species": [{"name": "a", "n": 36}, {"name": "b", "n": 24}]},
            "domain": {"lx": 6.0, "ly": 6.0, "lz": 16.0},
            "motility": {"pe": 10.0, "w": 2.0, "tau_g": None},
            "light": {"enabled": False, "k_d": 0.05, "tau_day": 16.0},
            "strategy": {"h": 6.0, "params": {"l": 1.0, "r": 0.0, "form": "printed"}},
            "interaction": {"enabled": True},
            "run": {"dt": 0.004},
            "output": {"every": 100, "tracks": 8, "bins": 8},
            "performance": {"frames_on_device": 4},
            "analysis": {"profile": "organism_mean", "window_start": 0.25}}
NICHES = (6.0, 10.0)  # each replica's H


def observed(device, **extra):
    cfg = Config.from_dict({**OBSERVED, "run": {**OBSERVED["run"], "device": device}}).replace(**extra)
    return cfg, [Replica(10.0, 2.0, 1), Replica(10.0, 2.0, 2, {"strategy.h": NICHES[1]})]


def expected_frame(sim, cfg):
    """What the frame of the swarm as it is now must hold, per class (replica x species), from
    the state by swimmer and the docs' definitions alone."""
    state = sim.state()
    paper = paper_section(cfg)
    n, bins, lz = cfg.swarm.n, cfg.output.bins, cfg.domain.lz
    position = np.asarray(state["position"], np.float32).reshape(-1, n, 3)
    image = np.asarray(state["image"]).reshape(-1, n, 2)
    orientation = np.asarray(state["orientation"], np.float32).reshape(-1, n, 3)
    w_down = np.asarray(state["w_down"], np.float32).reshape(-1, n)
    species = sim.species_of()
    start = sim.parameters.species_start
    z = position[..., 2]
    inside = z <= lz
    # bin k holds k dz <= z < (k + 1) dz, dz = lz / bins, in the observer's float32 (z = lz in
    # the last bin): so no swimmer near an edge can land in another bin than the kernel's
    b = np.minimum((z * np.float32(bins / lz)).astype(np.int64), bins - 1)
    unwrapped = position.copy()
    unwrapped[..., :2] += image.astype(np.float32) * np.array([cfg.domain.lx, cfg.domain.ly], np.float32)
    out = {k: [] for k in ("counts", "n_active", "p_up_mean", "z_star", "position", "orientation", "w")}
    for r, h in enumerate(NICHES):
        for s in range(sim.n_species):
            mine = (species == s) & inside[r]
            out["counts"].append(np.bincount(b[r][mine], minlength=bins))
            out["n_active"].append(mine.sum())
            out["p_up_mean"].append(np.mean(-orientation[r][mine, 2].astype(np.float64)) if mine.any() else np.nan)
            out["z_star"].append(h)  # the light off: z_* = H of the replica's parameter set
            tracked = start[s] + np.arange(cfg.output.tracks)
            out["position"].append(np.where(inside[r, tracked, None], unwrapped[r, tracked], np.nan))
            out["orientation"].append(orientation[r, tracked])
            w = ref.strategy(z[r, tracked], np.float32(h), 0.0, cfg.light.k_d, cfg.w_up, w_down[r, tracked],
                             paper.l, paper.r, form=paper.form)
            out["w"].append(np.where(inside[r, tracked], w, 0.0))
    out = {k: np.array(v) for k, v in out.items()}
    out["depth"], out["inside"] = z.astype(np.float64), inside  # (replica, n), for the organisms' sums
    return out


def test_frames_hold_the_histogram_counts_and_means_of_the_swimmers(device):
    """Every frame of a batch of two parameter sets of two species each, against the state read
    at its step: per class, C_h's counts are NumPy's count per depth bin of the swimmers in
    the column, n_active their number, p_up_mean their mean -p_z (up is -z), z_* the class's H,
    and track j of a species its swimmer of local id j: the position (x and y unwrapped across
    the periodic sides, NaN once it has left through the bottom), its p, and its Eq. 3 w (0 once
    out of the column). 21 frames, in blocks of 4 from the device.

    Counts and n_active are exact. up . p is summed in fixed point of 2^-30 (UP_SCALE), so the
    mean is within 1e-9 of the float64 mean of the same float32 p: 1e-8. The positions are the
    state's float32 and a float32 sum of the image's lx, as the kernel's: 1e-5 sigma is float32
    rounding of x + k lx for |x| < 100. w is Eq. 3 in float32 (a tanh and three products of
    speeds of at most 4): 1e-5.

    The organisms' time-averaged depths, over the frames of the analysis window (t >= 1/4 day),
    are the mean of their depths in the column at those frames, and their shares of the window
    the frames they spent in it: the same float32 depths summed in float64, 1e-9 relative."""
    cfg, replicas = observed(device)
    sim = Simulation(cfg, replicas)
    frames, want = 21, [expected_frame(sim, cfg)]
    for _ in range(frames - 1):
        sim.advance(cfg.output.every)
        want.append(expected_frame(sim, cfg))
    got = sim.frames()
    assert len(got) == frames
    np.testing.assert_array_equal(got.step, np.arange(frames) * cfg.output.every)
    organisms = sim.organism_depths()
    window = [w for k, w in enumerate(want) if k * cfg.output.every * cfg.run.dt >= 0.25 * cfg.light.tau_day]
    assert 0 < len(window) < frames
    in_column = sum(w["inside"].astype(np.float64) for w in window)
    depth = sum(np.where(w["inside"], w["depth"], 0.0) for w in window)
    with np.errstate(invalid="ignore", divide="ignore"):
        np.testing.assert_allclose(organisms["depth"], np.where(in_column > 0, depth / in_column, np.nan), rtol=1e-9)
    np.testing.assert_allclose(organisms["in_column"], in_column / len(window), rtol=0, atol=1e-12)
    want = {k: np.stack([w[k] for w in want], axis=1) for k in want[0] if k not in ("depth", "inside")}
    np.testing.assert_array_equal(got.counts, want["counts"])
    np.testing.assert_array_equal(got.n_active, want["n_active"])
    np.testing.assert_allclose(got.p_up_mean, want["p_up_mean"], rtol=0, atol=1e-8)
    np.testing.assert_array_equal(got.z_star, want["z_star"])
    np.testing.assert_allclose(got.track_position, want["position"], rtol=0, atol=1e-5)
    np.testing.assert_array_equal(got.track_orientation, want["orientation"])
    np.testing.assert_allclose(got.track_w, want["w"], rtol=0, atol=1e-5)
    # what the check needs the run to show: swimmers of every class leave, tracked ones among
    # them, tracked swimmers in the column on either side of H, and crossings of the sides
    lost = want["n_active"][:, 0] - want["n_active"][:, -1]
    assert (lost > 0).all(), lost
    gone = np.isnan(want["position"][..., 0])
    assert gone.any() and (~gone).any()
    tracked_z = want["position"][..., 2]
    h = np.array(NICHES).repeat(2)[:, None, None]
    assert (tracked_z < h).any() and (tracked_z > h).any()
    xy = want["position"][..., :2][~gone]
    assert ((xy < 0.0) | (xy >= cfg.domain.lx)).any()  # lx = ly


def organisms_mu(depth, share, cfg):
    """The mean depth of n(z) read as the organisms' histogram: each organism at the centre of the
    bin of its time-averaged depth, weighted by its share of the window in the column."""
    dz = cfg.domain.lz / cfg.output.bins
    weight = np.where(np.isfinite(depth), np.nan_to_num(share.astype(np.float64)), 0.0)
    centre = (np.clip(np.floor(np.nan_to_num(depth.astype(np.float64)) / dz), 0, cfg.output.bins - 1) + 0.5) * dz
    return (weight * centre).sum() / weight.sum()


def promised_arrays():
    """docs/output.md's table of run.zarr: {array: (dims, units)}, as its reader is told."""
    page = (Path(__file__).resolve().parents[1] / "docs" / "output.md").read_text()
    table = page.split("## The store", 1)[1].split("\n\n")[2]
    promised = {}
    for row in table.splitlines()[2:]:
        names, dims, units, _ = (cell.strip() for cell in row.strip("|").split("|"))
        dims = [tuple(d.strip() for d in group.split(",")) for group in re.findall(r"\(([^)]*)\)", dims)]
        for k, name in enumerate(re.findall(r"`([^`]+)`", names)):
            promised[name] = (dims[min(k, len(dims) - 1)], units)
    return promised


@pytest.mark.parametrize("batch", [False, True], ids=["solo", "batch"])
def test_a_run_stores_its_frames_as_the_output_page_says(tmp_path, monkeypatch, device, batch):
    """A run through the runner, in chunks of 3 frames (11 frames: the last chunk holds 2), holds
    what docs/output.md says, against a Simulation of the same config stepped in one go (the same
    seed gives the same bits, and its frames are the state's: the test above): frames_written =
    steps / every + 1; time = step dt at steps 0, every, ...; z and z_edges the bins' centres and
    edges; C_h the counts / (lx ly dz); n_active, p_up_mean, z_star and the tracks the frames'
    values, each class (replica, species) in its place; the organisms' depths and shares those of
    the Simulation, and the analysis' mu of their histogram, each species' of its own; every
    array's dims (after a batch's replica and the species) and units those of the page's table,
    the depths positive down.
    C_h is float32 of a float64 quotient: 1e-6 relative."""
    from warp_dvm import store as store_module
    from warp_dvm.runner import run_experiment
    from warp_dvm.store import RunStore

    cfg, replicas = observed(device, **{"run.steps": 2000, "output.every": 200, "output.figures": False})
    replicas = replicas if batch else None
    bins = cfg.output.bins
    monkeypatch.setattr(store_module, "CHUNK_BYTES", 3 * 4 * bins)  # C_h: 3 frames a chunk
    summary = run_experiment(cfg, tmp_path, replicas=replicas, progress=False).summary
    store = RunStore.open(tmp_path)
    assert store.status == "complete" and store.frames_per_chunk == 3
    sim = Simulation(cfg, replicas).advance(cfg.n_steps)
    frames, organisms = sim.frames(), sim.organism_depths()
    n_frames = cfg.n_steps // cfg.output.every + 1
    assert store.frames_written == len(frames) == n_frames == 11

    np.testing.assert_array_equal(store.read("step"), np.arange(n_frames) * cfg.output.every)
    np.testing.assert_allclose(store.time(), np.arange(n_frames) * cfg.output.every * cfg.run.dt, rtol=1e-12)
    dz = cfg.domain.lz / bins
    np.testing.assert_allclose(store.z_edges(), np.arange(bins + 1) * dz, rtol=0, atol=1e-12)
    np.testing.assert_allclose(store.z(), (np.arange(bins) + 0.5) * dz, rtol=0, atol=1e-12)

    n_replicas = len(replicas) if batch else 1
    for r in range(n_replicas):
        for s in range(sim.n_species):
            c = r * sim.n_species + s
            pick = {"replica": r} if batch else {}
            np.testing.assert_allclose(store.c_h(**pick, species=s), frames.counts[c] / (cfg.domain.lx * cfg.domain.ly
                                                                                      * dz), rtol=1e-6)
            np.testing.assert_array_equal(store.n_active(**pick, species=s), frames.n_active[c])
            np.testing.assert_array_equal(store.p_up_mean(**pick, species=s), frames.p_up_mean[c].astype(np.float32))
            np.testing.assert_array_equal(store.z_star(**pick, species=s), frames.z_star[c].astype(np.float32))
            tracks = store.tracks(**pick, species=s)
            np.testing.assert_array_equal(tracks.position, frames.track_position[c])
            np.testing.assert_array_equal(tracks.orientation, frames.track_orientation[c])
            np.testing.assert_array_equal(tracks.w, frames.track_w[c])
    assert np.isnan(frames.track_position).any()  # tracked swimmers left, their NaN stored as NaN
    stored = store.organisms()
    for key in ("depth", "in_column"):  # (replica, n) from the Simulation; a solo store has no replica
        np.testing.assert_array_equal(stored[key], organisms[key].astype(np.float32).reshape(stored[key].shape))
        assert stored[key].shape == ((n_replicas,) if batch else ()) + (cfg.swarm.n,)
    share = stored["in_column"]
    assert ((0.0 < share) & (share < 1.0)).any() and (share == 1.0).any()  # some left in the window, some stayed
    # the analysis reads n(z) as the histogram of those depths: each species' of its own organisms
    # (local ids species_start[s] on), the replica's of them all; mu by bin centres, weighted by
    # the share of the window in the column (analysis.exits=removed); sums in float64: 1e-9
    start = sim.parameters.species_start
    for r in range(n_replicas):
        depth, share = (stored[key][r] if batch else stored[key] for key in ("depth", "in_column"))
        got = summary["replicas"][r] if batch else summary
        assert got["mu"] == pytest.approx(organisms_mu(depth, share, cfg), rel=1e-9)
        for s in range(sim.n_species):
            mine = slice(start[s], start[s + 1])
            assert got["species"][s]["mu"] == pytest.approx(organisms_mu(depth[mine], share[mine], cfg), rel=1e-9)

    for name, (dims, units) in promised_arrays().items():
        if name.startswith("checkpoint/"):
            continue  # written at the checkpoints, its layout the checkpoint tests'
        arr = store.group[name]
        named = list(arr.metadata.dimension_names)
        while named[0] in ("replica", "species"):  # what a batch and several species add
            named.pop(0)
        assert tuple(named) == dims, name
        assert arr.attrs["units"] == units, name
    for name in ("z", "z_edges", "z_star"):
        assert store.group[name].attrs["positive"] == "down", name
