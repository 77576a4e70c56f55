"""The reproduction scorecard: its measures against known answers, and a reduced card on the
CPU in which configs built to break a claim turn that claim's verdict to "fails"."""

import numpy as np
import pytest

from warp_dvm import Config, Replica
from warp_dvm.scorecard import contexts, evaluate, measures, runs
from warp_dvm.strategies.paper import paper_section


def test_measures_on_known_samples():
    """KS distance, two modes and the daily periodicity on samples whose answers are known. The
    tolerances are the sampling errors of 20000 samples (KS: 1.36 / sqrt(n) ~ 0.01 at 95 %)."""
    rng = np.random.default_rng(0)
    assert measures.ks_uniform(rng.random(20000)) < 0.015
    assert measures.ks_uniform(rng.random(20000) ** 2) > 0.2
    two = np.concatenate([rng.normal(0.3, 0.1, 10000), rng.normal(2.5, 0.2, 10000)])
    assert measures.two_modes(np.abs(two))["bimodal"]
    assert not measures.two_modes(np.abs(rng.normal(1.0, 0.3, 20000)))["bimodal"]
    t = np.linspace(0, 4000, 4001)
    daily = 100 * np.sin(2 * np.pi * t / 1000) + rng.normal(0, 10, len(t))
    p = measures.periodicity(t, daily, 1000.0)
    assert p["r2"] > 0.9 and p["range"] == pytest.approx(200, rel=0.1)
    assert abs(p["peak_time_of_day"] - 0.25) < 1 / 24 + 1e-9
    assert measures.periodicity(t, rng.normal(0, 1, len(t)), 1000.0)["r2"] < 0.1


def test_mean_vertical_velocity_from_displacements():
    """A swarm whose swimmers in the column all rise at 0.5 in the selected frames, after a quarter
    of it sank out through the bottom at 2 in the frames before: the mean velocity over the
    selected intervals is +0.5 (up positive) to rounding, the swimmers that left not counted, and a
    selection of no two consecutive frames has none. Depths move by whole bins, so C_h is exact."""
    t = np.arange(0.0, 200.0, 10.0)
    frames = t >= 100
    n, lz = 400, 1000.0
    edges = np.arange(0.0, lz + 1.0, 1.0)
    z = 0.5 * (edges[1:] + edges[:-1])
    start = np.where(np.arange(n) < n // 4, 900.5, 500.5)
    c_h, n_active = [], []
    for time in t:
        depth = np.where(np.arange(n) < n // 4, start + 2.0 * time, start - 0.5 * max(time - 100.0, 0.0))
        inside = depth < lz
        c_h.append(np.histogram(depth[inside], edges)[0].astype(float))
        n_active.append(inside.sum())
    c_h, n_active = np.array(c_h), np.array(n_active)
    assert n_active[-1] == 3 * n // 4
    v = measures.mean_vertical_velocity(t, c_h, z, n_active, n, lz, frames)
    assert v == pytest.approx(0.5, abs=1e-9)
    assert np.isnan(measures.mean_vertical_velocity(t, c_h, z, n_active, n, lz, np.arange(len(t)) % 2 == 0))


TINY = runs.Scale("tiny", preset_n=40, grid_n=20, seeds=1, pe=(0.1, 10.0, 1000.0), w=(0.1, 0.8, 1.35), singles=4,
                  frame_tau=2.0, single_frame_tau=0.5)
#: configs built to break one claim each: no gyrotaxis (Surface Accumulation needs it), no
#: photokinetic strategy (Fig. 1c's dive and rise), and light that barely dims with depth (5 % at
#: the bottom)
BREAKERS = {"sa_regime": {"motility.tau_g": None}, "isolume_dive_rise": {"strategy.enabled": False},
            "bottom_light": {"light.k_d": 1e-4}}


@pytest.fixture(scope="module")
def cards(tmp_path_factory):
    base = Config().replace(**{"run.device": "cpu", "light.tau_day": 40.0, "domain.lz": 400.0, "strategy.h": 40.0,
                               "strategy.params.l": 2e-3, "light.k_d": None, "swarm.n": 400, "domain.lx": 20.0,
                               "domain.ly": 20.0, "run.dt": 0.004})
    candidates = [{}] + list(BREAKERS.values())
    results = runs.run_in_memory(runs.plan(base, TINY, candidates), progress=False)
    configs = [base.replace(**c) for c in candidates]
    return [{r["id"]: r for r in evaluate(ctx)} for ctx in contexts(results, configs)]


def test_every_claim_is_measured(cards):
    reference = cards[0]
    assert len(reference) >= 20
    broken = [k for k, r in reference.items() if r["ours"].startswith("not measured")]
    assert not broken, {k: reference[k]["ours"] for k in broken}
    assert all(r["verdict"] in ("holds", "partly", "fails") for r in reference.values())


@pytest.mark.parametrize("claim", list(BREAKERS))
def test_a_config_built_to_break_a_claim_fails_it(cards, claim):
    reference, broken = cards[0], cards[1 + list(BREAKERS).index(claim)]
    assert reference[claim]["verdict"] == "holds", reference[claim]["ours"]
    assert broken[claim]["verdict"] == "fails", broken[claim]["ours"]


def test_batches_in_worker_processes_equal_their_runs_in_one(tmp_path):
    """``run_batches`` with two worker processes (the CPU scorecard's way of using every core)
    writes stores whose frames equal, bit for bit, those of the same batches run one after
    another in this process: same seed, same device, same numbers, whichever process steps them."""
    base = Config().replace(**{"run.device": "cpu", "light.tau_day": 10.0, "run.days": 1.0, "domain.lz": 200.0,
                               "strategy.h": 40.0, "light.k_d": None, "run.dt": 0.004})
    batches = runs.plan(base, TINY)
    apart = runs.run_batches(batches, tmp_path / "apart", progress=False, workers=2)
    together = runs.run_batches(batches, tmp_path / "together", progress=False, workers=1)
    assert set(apart) == {b.name for b in batches}
    for name in apart:
        for a, b in zip(apart[name], together[name], strict=True):
            assert len(a.time) == a.config.n_frames > 1  # complete stores
            np.testing.assert_array_equal(a.c_h, b.c_h)
            np.testing.assert_array_equal(a.track_position, b.track_position)


def test_size_overrides_of_a_scale_change_only_what_they_name():
    """``--scale paper --seeds 1`` (the search's and preset_claims.py's) is the paper scale with
    one seed a grid point: the same N, Pe and W, a third of the grid points' replicas (the tau_G
    column has one seed at every scale); no override gives the named scale itself."""
    import argparse

    parser = argparse.ArgumentParser()
    runs.add_scale_arguments(parser, "small")
    assert runs.scale_of(parser.parse_args([])) == runs.SCALES["small"]
    one = runs.scale_of(parser.parse_args(["--scale", "paper", "--seeds", "1"]))
    paper = runs.SCALES["paper"]
    assert (one.seeds, one.preset_n, one.grid_n, one.pe, one.w) == (1, paper.preset_n, paper.grid_n, paper.pe, paper.w)
    points = [sum(r.kind == "grid" for r in next(b for b in runs.plan(Config(), s) if b.name == "grid").roles)
              for s in (one, paper)]
    assert 3 * points[0] == points[1] == 3 * len(paper.pe) * len(paper.w)


def test_the_single_swimmer_holds_its_niche_under_the_shared_set():
    """conf/experiment/single_swimmer_dark.yaml's W is the one at which the swimmer floats in the
    dark under the default set: its night-time strategy velocity just below H cancels its upward
    gyrotactic swimming u0 <up.p> at Pe = 0.1 (to the yaml's 4 digits), so that a change of the
    strategy that forgets the swimmer fails here; checked against Eq. 3 in Richards' form written
    out, A1 = -(k_d + R) / L and A2 = -(k_d - R) / L in the dark."""
    cfg = Config()
    w = runs.floating_single_w(cfg)
    assert runs.single_w(cfg) == pytest.approx(w, abs=1e-4)
    st, w_up = paper_section(cfg), cfg.w_up
    a1, a2 = -(cfg.k_d + st.r) / st.l, -(cfg.k_d - st.r) / st.l
    night = 0.5 * w_up * (1 + np.tanh(a1)) + 0.5 * w * w_up * (np.tanh(a2) - 1)
    lam = runs.single_pe(cfg.motility.u0) / (cfg.motility.u0 * cfg.motility.tau_g)
    assert night + cfg.motility.u0 * (1 / np.tanh(lam) - 1 / lam) == pytest.approx(0.0, abs=1e-5)


def test_a_complete_store_of_another_config_is_refused_not_reused(tmp_path, monkeypatch):
    """A card reuses a complete batch only where it holds this card's runs: a store left by a card
    of another shared set is refused with one line, where it was read as this card's; one made on
    another device (how it ran, not what) is reused."""
    from types import SimpleNamespace

    from warp_dvm.config import ConfigError
    from warp_dvm.parameters import Replica
    from warp_dvm.scorecard import runs
    from warp_dvm.store import STORE_NAME

    cfg = Config()
    batch = runs.Batch("presets", cfg, [Replica(10.0, 0.8, 0)], ["deep_dvm"])
    (tmp_path / "presets" / STORE_NAME).mkdir(parents=True)
    store = SimpleNamespace(status="complete", config=cfg.replace(**{"light.i_star": 0.5}), replicas=batch.replicas)
    monkeypatch.setattr(runs.RunStore, "open", lambda path: store)
    with pytest.raises(ConfigError, match="another config") as refused:
        runs.is_complete(batch, tmp_path)
    assert "\n" not in str(refused.value)
    store.replicas = [Replica(10.0, 1.2, 0)]
    store.config = cfg
    with pytest.raises(ConfigError):
        runs.is_complete(batch, tmp_path)
    store.replicas, store.config = batch.replicas, cfg.replace(**{"run.device": "cuda"})
    assert runs.is_complete(batch, tmp_path)
    store.status = "running"
    assert not runs.is_complete(batch, tmp_path)


def test_a_search_space_written_with_the_paper_strategys_old_keys_reads_silently():
    """benchmarks/calibration's spaces (and a search's log) name ``strategy.l``, ``strategy.r``
    and ``strategy.form``, as they were written: they read at the new keys without a warning, so
    that a search resumes past the candidates its log holds."""
    import json
    import warnings
    from pathlib import Path

    from warp_dvm.scorecard import search

    space = json.loads((Path(__file__).parent.parent / "benchmarks" / "calibration" / "space_stage5.json").read_text())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cands = search.candidates(space)
        logged = search.key_of(search.renamed({"strategy.l": 7.4893e-05, "strategy.r": 0.00067404}))
    assert {"strategy.params.l", "strategy.params.r", "strategy.params.form"} <= set(cands[0])
    assert not any(k in c for c in cands for k in ("strategy.l", "strategy.r", "strategy.form"))
    assert logged == search.key_of({"strategy.params.l": 7.4893e-05, "strategy.params.r": 0.00067404})
    Replica(1.0, 0.8, 0, cands[0]).config(Config())  # each a replica's overrides of this version
