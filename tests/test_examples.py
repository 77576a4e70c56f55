"""The worked examples under examples/ run as a user runs them (``--quick``: the tests' tiny
scale) and each ends in its figure, so that the pages that show them cannot show code that no
longer runs. They run once, in the documentation site's build (docs/hooks.py, which puts each
run's figure and printed output on its page): tests/test_docs.py builds the site, keeps the
examples' folders and checks them with :func:`check_example` below."""

import importlib.util
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
#: Each example and what it leaves beside its figure.
CASES = {
    "first_run": ["run/run.zarr"],
    "custom_sweep": ["sweep/0/run.zarr", "sweep/1/run.zarr", "sweep/2/run.zarr"],
    "phase_diagram_from_stores": ["sweep/run.zarr", "sweep/phase.zarr", "sweep/phase_diagram.png",
                                  "sweep/phase_theory.png"],
    "library_plugin": [],
}
FIGURES = {"phase_diagram_from_stores": "phase_diagram.png"}


def docs_hooks():
    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "docs" / "hooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def check_example(out: Path, name: str) -> None:
    """What ``examples/NAME.py --quick --out OUT`` left: its figure, whole and not blank, and
    the stores and files it makes."""
    import matplotlib.image

    figure = out / FIGURES.get(name, f"{name}.png")
    image = matplotlib.image.imread(figure)
    assert image.shape[0] > 300 and image.shape[1] > 600, (name, image.shape)
    assert np.ptp(image[..., :3]) > 0.5, name  # not blank
    for left in CASES[name]:
        assert (out / left).exists(), (name, left)


def test_every_example_is_tested_and_on_a_page():
    """Every script is an example (glide.py is a plug-in module), and each has a page that runs
    it at the site's build."""
    scripts = {p.stem for p in EXAMPLES.glob("*.py")} - {"glide"}
    assert scripts == set(CASES)
    assert set(docs_hooks().example_names(ROOT / "docs")) == scripts
