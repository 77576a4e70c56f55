"""The figures a reader trusts: labels that do not cover each other, axes with units, titles
that say what run they show. The figures are drawn (Agg) and their text laid out as in the
PNG, then read back from matplotlib."""

import numpy as np
import pytest

from warp_dvm import Replica, Simulation, figures
from warp_dvm.store import RunStore


@pytest.fixture
def drawn(monkeypatch):
    """The figures the code makes, kept open instead of written."""
    kept = []

    def keep(fig, path):
        fig.canvas.draw()
        kept.append(fig)
        return path

    monkeypatch.setattr(figures, "save_figure", keep)
    return kept


def written_store(path, cfg, replicas=None, frames=6):
    sim = Simulation(cfg, replicas)
    store = RunStore.create(path, cfg, replicas=replicas, attrs={"scale": "small", "experiment": "a_test"})
    store.write_frames(sim.frames(), cfg)
    for _ in range(frames - 1):
        sim.advance(cfg.output.every)
        store.write_frames(sim.frames(), cfg)
    return store


def labelled_with_units(ax) -> bool:
    """Both axis labels name a unit: [sigma], [days], [dimensionless], ..."""
    return all("[" in label and "]" in label for label in (ax.get_xlabel(), ax.get_ylabel()))


def test_single_swimmer_figure_keeps_its_labels_apart(tmp_path, ideal, drawn):
    """The 3-D panel's depth label and the histogram's density label lie side by side in the
    figure; a layout engine that ignores the 3-D axes' z label (constrained layout) drew one
    over the other. Both labels also lie whole inside the figure."""
    cfg = ideal(**{"swarm.n": 1, "output.tracks": 1, "output.every": 20, "run.steps": 200, "domain.lz": 200.0,
                   "strategy.h": 100.0})
    store = written_store(tmp_path / "run.zarr", cfg, frames=11)
    # a path as wide as the single swimmer's under the light (Fig. 2b): 200 sigma deep, tick
    # labels of three digits, which is where the labels met
    t = np.linspace(0.0, 1.0, 11)
    store.group["tracks/position"][:, 0] = np.stack([8 * t, -20 * t, 400 + 200 * np.sin(3 * t) ** 2], 1)
    figures.trajectory_figure(store, tmp_path)
    (fig,) = drawn
    renderer = fig.canvas.get_renderer()
    ax3d, hist = fig.axes
    z_label = ax3d.zaxis.label.get_window_extent(renderer)
    y_label = hist.yaxis.label.get_window_extent(renderer)
    assert z_label.width > 0 and y_label.width > 0
    assert not z_label.overlaps(y_label)
    for box in (z_label, y_label):
        assert box.x0 >= 0 and box.x1 <= fig.bbox.width and box.y0 >= 0 and box.y1 <= fig.bbox.height
    assert labelled_with_units(hist)
    assert all("[" in label for label in (ax3d.get_xlabel(), ax3d.get_ylabel(), ax3d.get_zlabel()))
    title = fig._suptitle.get_text()
    assert "a_test" in title and "small scale" in title and "N = 1 " in title and "seed 0" in title


def test_run_figures_name_their_run_and_units(tmp_path, ideal, drawn):
    """C_h(z, t) and n(z), solo and per replica of a batch: units on every axis and the
    colour bar, a title naming the experiment, the scale, N, the seed and the replica."""
    cfg = ideal(**{"swarm.n": 50, "output.tracks": 2, "output.every": 20, "run.steps": 100, "domain.lz": 200.0,
                   "strategy.h": 100.0, "output.bins": 40})
    solo = written_store(tmp_path / "solo.zarr", cfg)
    batch = written_store(tmp_path / "batch.zarr", cfg, [Replica(1.0, 0.5, 0), Replica(10.0, 1.2, 7)])
    figures.concentration_map(solo, tmp_path)
    figures.depth_profile_figure(solo, tmp_path)
    figures.concentration_map(batch, tmp_path, replica=1)
    figures.depth_profile_figure(batch, tmp_path, replica=1)
    assert len(drawn) == 4
    for k, fig in enumerate(drawn):
        main = fig.axes[0]
        assert labelled_with_units(main), (k, main.get_xlabel(), main.get_ylabel())
        title = main.get_title()
        assert "a_test" in title and "small scale" in title and "N = 50 " in title, title
        if k >= 2:
            assert "replica 1" in title and "seed 7" in title and "Pe = 10" in title, title
    colour_bar = drawn[0].axes[1]
    assert "[" in colour_bar.get_ylabel()


def test_phase_figures_name_their_sweep_and_units(tmp_path, ideal, drawn):
    from warp_dvm.phase_diagram import aggregate, make_phase_figures

    cfg = ideal(**{"swarm.n": 30, "output.tracks": 0, "output.every": 20, "run.steps": 60, "domain.lz": 200.0,
                   "strategy.h": 100.0, "output.bins": 40})
    replicas = [Replica(pe, w, 0) for pe in (1.0, 10.0) for w in (0.5, 1.2)]
    store = written_store(tmp_path / "run.zarr", cfg, replicas, frames=4)
    store.set_attrs(status="complete")
    make_phase_figures(aggregate(tmp_path), tmp_path)
    assert len(drawn) == 2
    for fig in drawn:
        title = fig._suptitle.get_text()
        assert "4 runs on 2 Pe x 2 W" in title and "N = 30" in title, title
        panels = [ax for ax in fig.axes if ax.get_title()]
        assert len(panels) == 2
        for ax in panels:
            assert labelled_with_units(ax), (ax.get_title(), ax.get_xlabel(), ax.get_ylabel())
    # the regimes' legend sits outside both panels of Fig. 5 (a, b), where it hides no point
    fig = drawn[0]
    renderer = fig.canvas.get_renderer()
    legend = fig.legends[0].get_window_extent(renderer)
    for ax in fig.axes[:1] + fig.axes[2:3]:
        assert not legend.overlaps(ax.get_window_extent(renderer))
    assert np.isfinite(legend.x0)


def synthetic_store(path, cfg, depths_of_frame, frames=40):
    """A store whose C_h is made from given depths per frame (no stepping): the figures' depth
    axis and floor are judged on a swarm whose extent is known."""
    store = RunStore.create(path, cfg, attrs={"scale": "paper", "experiment": "synthetic"})
    edges = store.read("z_edges")
    g = store.group
    for name in ("time", "step", "z_star", "C_h", "n_active", "p_up_mean"):
        shape = list(g[name].shape)
        shape[list(g[name].metadata.dimension_names).index("time")] = frames
        g[name].resize(tuple(shape))
    counts = np.stack([np.histogram(depths_of_frame(k), edges)[0] for k in range(frames)])
    dz = edges[1] - edges[0]
    g["C_h"][:] = (counts / (cfg.domain.lx * cfg.domain.ly * dz)).astype(np.float32)
    g["time"][:] = np.arange(frames) * cfg.output.every * cfg.run.dt
    g["step"][:] = np.arange(frames) * cfg.output.every
    g["z_star"][:] = cfg.strategy.h
    store.set_attrs(frames_written=frames, status="complete")
    return store


def test_the_depth_axis_shows_where_the_swarm_was(tmp_path, ideal, drawn):
    """A swarm that never goes below 2.5 H in a column of 10 H: C_h(z, t) and n(z) zoom to it
    (the depth above which 99.5 % were at every frame, with the margin), not to the empty 90 %
    below; output.depth_axis=full gives the column back, log a log depth; n(z) is drawn down to a
    few decades below its peak (not to the emptiest bin's 1e-6 of it)."""
    cfg = ideal(**{"swarm.n": 10_000, "domain.lx": 200.0, "domain.ly": 200.0, "domain.lz": 4000.0,
                   "strategy.h": 400.0, "output.bins": 400, "output.every": 1000})
    rng = np.random.default_rng(1)

    def depths(k):  # a layer at H, a migrating class down to 2.5 H, and 0.2 % deeper still
        dive = 400.0 + 600.0 * np.sin(np.pi * k / 39)
        return np.concatenate([rng.normal(400.0, 10.0, 7000), rng.normal(dive, 20.0, 2980),
                               rng.uniform(1200.0, 3900.0, 20)])

    store = synthetic_store(tmp_path / "run.zarr", cfg, depths)
    figures.concentration_map(store, tmp_path)
    figures.depth_profile_figure(store, tmp_path)
    figures.concentration_map(store, tmp_path, depth_axis="full")
    figures.concentration_map(store, tmp_path, depth_axis="log")
    zoomed, profile, full, log = (fig.axes[0] for fig in drawn)
    bottom = zoomed.get_ylim()[0] * 400.0  # the axes are in units of H
    assert 1000.0 < bottom / (1 + figures.ZOOM_MARGIN) < 1100.0, bottom  # the dive's deepest edge, less the margin
    assert profile.get_ylim()[0] == zoomed.get_ylim()[0]
    assert full.get_ylim() == (10.0, 0.0) and log.get_yscale() == "symlog"
    assert "depth zoomed to the swarm" in drawn[0]._supxlabel.get_text()
    peak = profile.get_xlim()[1] / 3
    assert profile.get_xlim()[0] >= peak * 10.0 ** -(figures.PDF_DECADES + 0.01)
    for fig in drawn:
        assert fig.axes[0].title.get_fontsize() >= 9


def test_a_run_shorter_than_a_day_is_too_short_to_classify(tmp_path, ideal, drawn):
    """The regime of a run of less than a day is named nowhere: the titles of both figures (and
    the run's last log line, warp_dvm.runner.regime_text) say "too short to classify"."""
    from warp_dvm.runner import analyze_run, regime_text

    cfg = ideal(**{"swarm.n": 50, "output.tracks": 0, "output.every": 20, "run.steps": 100, "domain.lz": 200.0,
                   "strategy.h": 100.0, "output.bins": 40})
    written_store(tmp_path / "run.zarr", cfg).set_attrs(status="complete")
    analyze_run(tmp_path)
    store = RunStore.open(tmp_path / "run.zarr")
    figures.concentration_map(store, tmp_path)
    figures.depth_profile_figure(store, tmp_path)
    for fig in drawn:
        title = fig.axes[0].get_title()
        assert "too short to classify" in title and not any(t in title for t in figures.REGIME_TITLES.values())
    assert regime_text("deep_dvm", 0.5).startswith("too short to classify (0.5 of the 1 day")
    assert regime_text("deep_dvm", 1.0) == "deep_dvm"
