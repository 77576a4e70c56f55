"""The benchmark tooling: results are read back from their files (or from inside a file that
holds several runs), and the scaling plot draws them with its overlays."""

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def scaling():
    spec = importlib.util.spec_from_file_location("scaling", ROOT / "benchmarks" / "scaling.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def row(n, layout="layer", kind="scaling", rate=1e9):
    return {"n": n, "layout": layout, "kind": kind, "particle_steps_per_s": rate, "memory_per_swimmer": 300.0}


def test_results_are_read_from_a_file_or_from_inside_one(scaling, tmp_path):
    meta = {"card": "card", "commit": "abc", "date": "2026-01-01"}
    solo = tmp_path / "scaling.json"
    solo.write_text(json.dumps({"meta": meta, "results": [row(10), {"n": 20, "error": "OOM"}]}))
    nested = tmp_path / "variants.json"
    nested.write_text(json.dumps({"meta": {"card": "outer"}, "runs": {"a/b": {"meta": meta, "results": [row(30)]}},
                                  "bare": [row(40), row(50)]}))
    assert scaling.load_results(solo) == (meta, [row(10)])  # the failed size is left out
    assert scaling.load_results(f"{nested}#runs#a/b") == (meta, [row(30)])
    assert scaling.load_results(f"{nested}#bare") == ({"card": "outer"}, [row(40), row(50)])
    with pytest.raises(KeyError):
        scaling.load_results(f"{nested}#runs#missing")


def test_the_plot_draws_the_sweep_with_its_overlays(scaling, tmp_path):
    meta = {"card": "card", "commit": "abc", "date": "2026-01-01"}
    rows = [row(n, layout) for n in (1000, 10000) for layout in ("layer", "spread")]
    rows.append(row(120000, kind="batch"))
    base = tmp_path / "scaling.json"
    base.write_text(json.dumps({"meta": meta, "results": rows}))
    later = tmp_path / "later.json"
    later.write_text(json.dumps({"meta": meta, "results": [row(10000, rate=2e9)]}))
    png = scaling.plot(base, tmp_path, (f"{later}@def",))
    assert png.exists() and png.stat().st_size > 10000
    # a sweep held in a file of several runs, whose meta names no commit, is drawn too
    runs = tmp_path / "runs.json"
    runs.write_text(json.dumps({"meta": {"card": "card"}, "n1e8_rows": rows}))
    assert scaling.plot(f"{runs}#n1e8_rows", tmp_path / "runs").exists()
