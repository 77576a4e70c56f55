"""WCA forces of the engine (neighbour lists built from wp.HashGrid, fixed-point sums) against
an O(N^2) NumPy reference with the minimum image."""

import numpy as np
import pytest
import reference as ref
import warp as wp

from warp_dvm import Config, Simulation
from warp_dvm.geometry import minimum_image


def random_packing(n, lx, ly, depth, rng, min_dist=0.85, edge_fraction=0.4):
    """Random non-overlapping-ish swimmers, half of them within a cutoff of the x and y edges
    and a band at the surface z in [0, 1.2]."""
    pos = []
    while len(pos) < n:
        p = rng.uniform([0, 0, 0], [lx, ly, depth])
        u = rng.random()
        if u < edge_fraction / 3:
            p[0] = rng.choice([rng.uniform(0, 1.2), rng.uniform(lx - 1.2, lx)])
        elif u < 2 * edge_fraction / 3:
            p[1] = rng.choice([rng.uniform(0, 1.2), rng.uniform(ly - 1.2, ly)])
        elif u < edge_fraction:
            p[2] = rng.uniform(0, 1.2)
        if pos:
            d = np.asarray(pos) - p
            d[:, 0] -= lx * np.round(d[:, 0] / lx)
            d[:, 1] -= ly * np.round(d[:, 1] / ly)
            if (d**2).sum(1).min() < min_dist**2:
                continue
        pos.append(p)
    return np.asarray(pos, np.float32)


def simulation_at(pos, device, lx, ly, w_down=None, lz=100.0, **perf):
    n = len(pos)
    # (the state is given: ``initial`` only tells the config's density check where swimmers lie;
    # Eq. 3 printed: its top speed, 1.5 w_down, spreads the phenotypes' budgets up to the cap)
    cfg = Config.from_dict({"swarm": {"n": n, "initial": "uniform"}, "domain": {"lx": lx, "ly": ly, "lz": lz},
                            "strategy": {"h": lz / 2, "params": {"form": "printed"}},
                            "run": {"device": device, "dt": 0.001}, "output": {"tracks": 0}, "performance": perf})
    state = {"step": 0, "position": pos, "image": np.zeros((n, 2), np.int32),
             "orientation": np.tile(np.float32([0, 0, 1]), (n, 1)),
             "w_down": np.zeros(n, np.float32) if w_down is None else np.float32(w_down)}
    return Simulation(cfg, state=state)


@pytest.mark.parametrize("n,lx,ly", [(400, 8.0, 8.0), (300, 7.3, 11.9), (100, 3.1, 5.2)])
@pytest.mark.parametrize("cap,split", [(2.5, 2.5), (4.0, 2.0)])
def test_neighbour_lists_hold_exactly_the_pairs_within_reach(device, n, lx, ly, cap, split):
    """Each swimmer's list holds every swimmer closer than cutoff + b_i + b_j and no other
    (all pairs, minimum image), whichever cells the walk of the grid leaves out: on a square
    grid, on one scaled differently in x and y (7.3 x 11.9), and on one a cell wide in x (no cut).
    Poisson phenotypes spread the budgets b_i from the reference swimmer's to the cap; at the
    default cap and split of 2.5 reference budgets none is fast; with a cap of 4 and a split of 2,
    those above 2 are fast, and their pairs are listed by the fast pass
    (fast with fast, and fast in the lists of the others). Pairs within 1e-4 sigma of their reach
    may fall either way (float32 rounding of r)."""
    rng = np.random.default_rng(7)
    pos = random_packing(n, lx, ly, 10.0, rng)
    w_down = Config().motility.u0 * rng.poisson(3.0, n)
    sim = simulation_at(pos, device, lx, ly, w_down=w_down, budget_cap=cap, budget_split=split,
                       neighbours=96)
    lists = sim.neighbours
    assert lists.counts().max() <= 96  # no list overflowed
    # the engine's own lists and parameters; the budgets b_i = min(top speed x budget per speed, cap),
    # the top speed as the strategy defines it, evaluated on the host
    p = sim.parameters.model
    speed = np.array([sim.parameters.plugins.top_speed(float(w)) for w in w_down])
    budget = np.minimum(p.budget_per_speed * speed, p.budget_cap)
    np.testing.assert_allclose(lists.budgets(), budget, rtol=1e-5)  # the device's, from the same function
    budget = lists.budgets().astype(np.float64)
    reference = p.budget_cap / cap
    assert budget.min() <= reference and budget.max() == pytest.approx(p.budget_max)
    fast = budget > p.budget_split
    assert sim.engine_statistics()["fast_swimmers"] == fast.sum()  # the fast pass's own count
    if cap > split:  # fast swimmers, from the split to the cap, and many others
        assert p.budget_split == pytest.approx(split * reference) and 10 < fast.sum() < n / 2
        assert budget.max() > 3 * reference
    else:
        assert not fast.any() and budget.max() > 2 * reference
    d = pos[:, None, :] - pos[None, :, :]
    d[..., 0] -= lx * np.round(d[..., 0] / lx)
    d[..., 1] -= ly * np.round(d[..., 1] / ly)
    r = np.sqrt((d.astype(np.float64) ** 2).sum(-1))
    reach = p.cutoff + budget[:, None] + budget[None, :]
    np.fill_diagonal(r, np.inf)
    counts = lists.counts()
    partners = lists.partners()
    for i in range(n):
        listed = partners[i]
        assert len(listed) == counts[i]  # no one twice
        sure = set(np.flatnonzero(r[i] < reach[i] - 1e-4))
        maybe = set(np.flatnonzero(r[i] < reach[i] + 1e-4))
        assert sure <= listed <= maybe, (i, sorted(sure - listed), sorted(listed - maybe))
    assert counts.mean() > 4  # crowded: many pairs to get right


@pytest.mark.parametrize("lx,ly", [(8.0, 8.0), (7.3, 11.9)])
def test_wca_forces_match_reference(device, lx, ly):
    rng = np.random.default_rng(3)
    pos = random_packing(400, lx, ly, 10.0, rng)
    sim = simulation_at(pos, device, lx, ly)
    got = sim.forces()[0]
    want = ref.wca_forces(pos, lx, ly)
    # float32 pair forces: relative 1e-6 of each term; terms reach 24*2/0.85^13 ~ 400, so an
    # absolute 1e-3 bounds the rounding of a sum of a dozen of them; fixed point adds 2e-10 a pair
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-3)
    # the configurations do exercise the periodic images and the surface band
    edge = (pos[:, 0] < 1.2) | (pos[:, 0] > lx - 1.2) | (pos[:, 1] < 1.2) | (pos[:, 1] > ly - 1.2)
    assert np.abs(want[edge]).sum(1).min() < np.inf and (np.abs(want[edge]).sum(1) > 1).sum() > 30
    assert (np.abs(want[pos[:, 2] < 1.2]).sum(1) > 1).sum() > 10


@wp.kernel
def separations(d: wp.array(dtype=wp.vec3), lx: float, ly: float, out: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    out[i] = minimum_image(d[i], lx, ly)


def test_minimum_image_wraps_x_and_y_and_never_z(device):
    """The separation of two points of the box: x and y to the nearest image, z as it is (the
    column is not periodic). The separations span the whole box, up to +-lz = 60 sigma in z,
    far beyond lx / 2 = 4 and ly / 2 = 5.5: a z wrapped with the period of x, of y or of the
    column moves most of them by a whole period. Separations within 1e-4 of a half period are
    left out (either image is right there). Against NumPy in float64: x and y to float32
    rounding of x - lx (1e-6), z exactly."""
    lx, ly, lz = 8.0, 11.0, 60.0
    rng = np.random.default_rng(12)
    d = rng.uniform([-lx, -ly, -lz], [lx, ly, lz], (4000, 3)).astype(np.float32)
    half = np.array([lx / 2, ly / 2])
    d = d[(np.abs(np.abs(d[:, :2]) - half) > 1e-4).all(1)]
    out = wp.zeros(len(d), dtype=wp.vec3, device=device)
    wp.launch(separations, len(d), inputs=[wp.array(d, dtype=wp.vec3, device=device), lx, ly, out], device=device)
    got = out.numpy()
    want = d.astype(np.float64)
    want[:, 0] -= lx * np.round(want[:, 0] / lx)
    want[:, 1] -= ly * np.round(want[:, 1] / ly)
    np.testing.assert_allclose(got[:, :2], want[:, :2], rtol=0, atol=1e-5)
    np.testing.assert_array_equal(got[:, 2], d[:, 2])
    assert (np.abs(d[:, 2]) > lx).mean() > 0.8 and (np.abs(d[:, :2]) > half).mean() > 0.4


def test_wca_forces_in_a_shallow_column_do_not_wrap_z(device):
    """A column only 2 sigma deep, crowded from the surface to the bottom: pairs listed (closer
    than the reach, ~1.3 sigma) are often more than lz / 2 = 1 apart in z, where a z wrapped with
    the period of the column would bring them within the cutoff of each other. The forces must
    be those of the reference, which has no image in z. Tolerances as in
    test_wca_forces_match_reference."""
    lx = ly = 8.0
    lz = 2.0
    pos = random_packing(100, lx, ly, lz, np.random.default_rng(8), edge_fraction=0.0)
    sim = simulation_at(pos, device, lx, ly, lz=lz)
    np.testing.assert_allclose(sim.forces()[0], ref.wca_forces(pos, lx, ly), rtol=1e-5, atol=1e-3)
    # the configuration does hold pairs that a z wrapped by lz would change
    d, r2 = ref.pair_separations(pos, lx, ly)
    wrapped = d.copy()
    wrapped[..., 2] -= lz * np.round(wrapped[..., 2] / lz)
    changed = ((wrapped**2).sum(-1) < ref.WCA_CUTOFF**2) & (r2 < 1.3**2) & (np.abs(d[..., 2]) > lz / 2)
    assert changed.sum() // 2 > 10


@pytest.mark.parametrize("n,lx,ly", [(400, 8.0, 8.0), (100, 3.1, 5.2)])
def test_wca_forces_when_neighbour_lists_overflow(device, n, lx, ly):
    """With a capacity of 1 every list overflows; the grid fallback (Warp's own hash-grid query)
    must give the same forces as the lists (built by walking the grid a row of cells at a time),
    also on a grid one cell wide in x (a row that wraps onto itself) and three in y (3.1 x 5.2)."""
    pos = random_packing(n, lx, ly, 10.0, np.random.default_rng(4))
    full = simulation_at(pos, device, lx, ly).forces()[0]
    tight = simulation_at(pos, device, lx, ly, neighbours=1)
    assert tight.neighbour_capacity == 1
    np.testing.assert_array_equal(tight.forces()[0], full)  # bit for bit: same pairs, fixed-point sum
    tight.advance(1)  # the overflow is noticed and the lists grow
    assert tight.neighbour_capacity > 1


def test_forces_do_not_depend_on_slot_order(device):
    """Permuting the swimmers permutes the forces exactly (order-free fixed-point sums)."""
    lx = ly = 8.0
    pos = random_packing(400, lx, ly, 10.0, np.random.default_rng(5))
    perm = np.random.default_rng(6).permutation(len(pos))
    a = simulation_at(pos, device, lx, ly, sort_every=0).forces()[0]
    b = simulation_at(pos[perm], device, lx, ly, sort_every=1).forces()[0]
    np.testing.assert_array_equal(a[perm], b)


@pytest.mark.parametrize("graph_steps,cap,split", [(23, 2.5, 2.5), (0, 2.5, 2.5), (23, 4.0, 2.0)])
def test_forces_stay_exact_between_list_builds(device, graph_steps, cap, split):
    """A crowded layer with fast Poisson phenotypes (per-swimmer budgets up to the cap), checked
    at odd moments between list builds, with steps in graphs (groups that stop where a build is
    due) and without; at the default cap and split of 2.5 reference budgets none is fast; with a cap
    of 4 and a split of 2, the swimmers above 2 are fast (listed by the fast pass)."""
    n, lx = 600, 9.0
    cfg = Config.from_dict({
        "swarm": {"n": n, "layer_width": 0.04, "phenotype_quantum": 1.0},  # whole-u0 classes: fast ones
        "domain": {"lx": lx, "ly": lx, "lz": 400.0},
        "motility": {"pe": 10.0, "w": 1.5}, "strategy": {"h": 100.0, "params": {"l": 1.0}}, "light": {"enabled": False},
        "run": {"device": device, "dt": 0.002}, "output": {"every": 1000, "tracks": 0},
        "performance": {"graph_steps": graph_steps, "budget_cap": cap, "budget_split": split}})
    sim = Simulation(cfg)
    builds = sim.rebuild_count()
    for k in range(8):
        sim.advance(37 + 11 * k)
        pos = sim.positions()[0]
        inside = sim.active()[0]
        got = sim.forces()[0][inside]
        want = ref.wca_forces(pos[inside], lx, lx)
        # float32 terms, as above; the sum runs over every pair within the cutoff or it fails by O(1)
        np.testing.assert_allclose(got, want, rtol=1e-4, atol=2e-3)
        assert (np.abs(want).sum(1) > 1).sum() > n // 10  # a crowded layer
    assert sim.rebuild_count() - builds > 16  # many list builds in between


def test_engine_settings_change_no_bit(device):
    """Graphs, the skin, the sort, the budget cap and split and the list capacity only change
    speed. With the split below the cap, fast swimmers list themselves in their partners' lists;
    with a capacity of 4 and a split of 2 fast swimmers' own lists overflow too, so that they
    list themselves from the grid (the fast pass's overflow branch); with a split of 1 nearly
    every swimmer is fast."""
    base = {"swarm": {"n": 400, "layer_width": 0.05}, "domain": {"lx": 8.0, "ly": 8.0, "lz": 300.0},
            "motility": {"pe": 10.0, "w": 1.2}, "strategy": {"h": 100.0}, "light": {"tau_day": 3.0},
            "run": {"dt": 0.002, "device": device}, "output": {"every": 60, "tracks": 5}}
    settings = [{}, {"graph_steps": 0}, {"graph_steps": 7, "sort_every": 0}, {"skin": 0.1, "sort_every": 30},
                {"skin": 0.9, "budget_cap": 1.0}, {"neighbours": 2}, {"budget_cap": 5.0, "budget_split": 2.0},
                {"budget_cap": 5.0, "budget_split": 2.0, "neighbours": 4},
                {"budget_cap": 5.0, "budget_split": 1.0, "neighbours": 3}]
    runs = []
    for perf in settings:
        sim = Simulation(Config.from_dict({**base, "performance": perf})).advance(600)
        runs.append((sim.state(), sim.frames(), sim.rebuild_count()))
    state0, frames0, _ = runs[0]
    for (state, frames, _), perf in zip(runs[1:], settings[1:]):
        for key in ("position", "orientation", "image"):
            np.testing.assert_array_equal(state[key], state0[key], err_msg=f"{perf} {key}")
        np.testing.assert_array_equal(frames.counts, frames0.counts, err_msg=str(perf))
    assert len({r[2] for r in runs}) > 2  # the settings did change how often lists were built


def test_interleaved_simulations_equal_their_runs_alone(device):
    """Two Simulations advanced in turn in one process: each equals its run alone, bit for bit
    (no state of one, such as its graphs or its grid builds, leaks into the other)."""
    def make(n, lx, seed):
        return Simulation(Config.from_dict({
            "swarm": {"n": n, "layer_width": 0.04}, "domain": {"lx": lx, "ly": lx, "lz": 400.0},
            "motility": {"pe": 10.0, "w": 1.5}, "strategy": {"h": 100.0}, "light": {"enabled": False},
            "run": {"dt": 0.002, "device": device, "seed": seed}, "output": {"every": 1000, "tracks": 0},
            "performance": {"graph_steps": 25, "sort_every": 50}}))

    alone = make(300, 8.0, 1).advance(400).state()
    a, b = make(300, 8.0, 1), make(500, 10.0, 2)
    for _ in range(8):
        a.advance(50)
        b.advance(50)
    assert a.rebuild_count() > 10
    for key in ("position", "orientation", "image"):
        np.testing.assert_array_equal(a.state()[key], alone[key], err_msg=key)
