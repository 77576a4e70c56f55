"""The worked examples under examples/ run as a user runs them (``--quick``: the tests' tiny
scale) and each ends in its figure, so that the pages that show them cannot show code that no
longer runs."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
#: Each example and what it leaves beside its figure.
CASES = {
    "first_run": ["run/run.zarr"],
    "custom_sweep": ["sweep/0/run.zarr", "sweep/1/run.zarr", "sweep/2/run.zarr"],
    "phase_diagram_from_stores": ["sweep/run.zarr", "sweep/phase.zarr", "sweep/phase_diagram.png",
                                  "sweep/phase_theory.png"],
    "library_plugin": [],
}
FIGURES = {"phase_diagram_from_stores": "phase_diagram.png"}


def test_every_example_is_tested():
    assert {p.stem for p in EXAMPLES.glob("*.py")} - {"glide"} == set(CASES)  # glide.py: a plug-in module


@pytest.mark.parametrize("name", list(CASES))
def test_example_runs_and_draws_its_figure(tmp_path, name):
    import matplotlib.image

    out = tmp_path / name
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    res = subprocess.run([sys.executable, str(EXAMPLES / f"{name}.py"), "--quick", "--out", str(out)],
                         capture_output=True, text=True, cwd=tmp_path, env=env, timeout=600)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-3000:]
    figure = out / FIGURES.get(name, f"{name}.png")
    assert f"figure: {figure}" in res.stdout
    image = matplotlib.image.imread(figure)
    assert image.shape[0] > 300 and image.shape[1] > 600
    assert np.ptp(image[..., :3]) > 0.5  # not blank
    for left in CASES[name]:
        assert (out / left).exists(), left
