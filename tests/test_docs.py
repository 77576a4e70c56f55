"""The documentation site builds in strict mode (a broken link, a missing anchor, a missing
included file or an API reference to nothing fails it), and its pages hold what they promise:
the API reference generated from the docstrings, the equations for MathJax, the examples'
code included from examples/ and their figures."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_site_builds_in_strict_mode(tmp_path):
    site = tmp_path / "site"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(ROOT / "mkdocs.yml"),
                          "-d", str(site)], cwd=ROOT, capture_output=True, text=True, env=env, timeout=600)
    assert res.returncode == 0, res.stderr[-4000:]
    api = (site / "api" / "index.html").read_text()
    for name in ("warp_dvm.dataset.open_run", "warp_dvm.simulation.Simulation", "warp_dvm.strategies.base.Strategy"):
        assert f'id="{name}"' in api, name
    assert ":class:<code>" not in api and "<code>~warp_dvm" not in api  # Sphinx roles shown as Sphinx shows them
    model = (site / "model" / "index.html").read_text()
    assert model.count('class="arithmatex"') >= 7  # the equations, left for MathJax
    assert "$$" not in model  # none left as text (a block Markdown did not see as math)
    # averages written <up . p> reach the page as text, not as an unknown HTML tag (docs/hooks.py)
    assert "<up " not in (site / "phase_diagram" / "index.html").read_text() and "&lt;up . p&gt;" in model
    assert "<ol>" in model  # the regimes' nested, numbered list (two-space nesting)
    # each example's page holds its script (names from it, split into tokens by the highlighter)
    for page, names in {"first_run": ["open_run", "track_position"], "custom_sweep": ["concat", "strategy"],
                        "phase_diagram": ["aggregate", "write_phase"],
                        "library_plugin": ["GlideParams", "glide_top_speed", "Replica"]}.items():
        html = (site / "examples" / page / "index.html").read_text()
        for name in names:
            assert name in html, (page, name)
        assert "--8&lt;--" not in html and "--8<--" not in html  # every snippet resolved
        assert f"figures/{page}.png" in html, page
    for png in ("first_run", "custom_sweep", "phase_diagram", "library_plugin"):
        assert (site / "examples" / "figures" / f"{png}.png").exists(), png
