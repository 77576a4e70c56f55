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
    """The build runs every example at --quick (docs/hooks.py) and puts its figure and output on
    its page; the examples' folders are kept and checked as tests/test_examples.py checks them."""
    from test_examples import CASES, check_example

    site, examples = tmp_path / "site", tmp_path / "examples"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1", "WARP_DVM_EXAMPLES_OUT": str(examples)}
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(ROOT / "mkdocs.yml"),
                          "-d", str(site)], cwd=ROOT, capture_output=True, text=True, env=env, timeout=900)
    assert res.returncode == 0, res.stderr[-4000:]
    for name in CASES:
        check_example(examples / name, name)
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
        # the run of the build: its figure, its size and what it printed
        script = "phase_diagram_from_stores" if page == "phase_diagram" else page
        assert f"figures/built/{script}.png" in html and "Run when this site was built" in html, page
        assert f"python examples/{script}.py --quick" in html and " sigma^3, " in html and "figure: " in html, page
        assert (site / "examples" / "figures" / "built" / f"{script}.png").exists(), script
    for png in ("first_run", "custom_sweep", "phase_diagram", "library_plugin"):
        assert (site / "examples" / "figures" / f"{png}.png").exists(), png
    # numbers of the config and the cards filled in by the build, not typed
    from warp_dvm import Config

    for html in site.rglob("*.html"):
        assert "{{" not in html.read_text(), html
    def text(page):  # the page's words, one space between each
        return " ".join((site / page / "index.html").read_text().split())

    assert "the small scale: N = 400 in 40 x 40 x 4000 sigma^3" in text("examples/first_run")
    shared = Config()
    density = f"{shared.swarm.n / (shared.domain.lx * shared.domain.ly):g} swimmers per sigma^2"
    assert f"dt = {shared.run.dt:g} with {density}" in text("phase_diagram")


def test_the_reproduction_times_quoted_are_the_cards():
    """reproduce's help gives the scorecard's times, and the README its times and counts, as the
    cards of docs/ have them (docs/reproduction_SCALE.json, made by the last run of the scorecard
    at each scale)."""
    import json
    import re

    from warp_dvm import reproduce

    for scale in ("small", "paper"):
        meta = json.loads((ROOT / "docs" / f"reproduction_{scale}.json").read_text())["meta"]
        where = "two CPU cores" if scale == "small" else "one " + re.search(r"NVIDIA (\w+)", meta["device"]).group(1)
        # a card resumed over several calls records their total beside the last call's time
        minutes = round(meta.get("seconds_over_calls", meta["seconds"]) / 60)
        quoted = re.search(rf"--scale {scale}.*# {where}, about (\d+) minutes", reproduce.__doc__)
        assert quoted and int(quoted.group(1)) == minutes, (scale, minutes)
    from warp_dvm.scorecard.report import readme_summary

    cards = {scale: json.loads((ROOT / "docs" / f"reproduction_{scale}.json").read_text())
             for scale in ("small", "paper")}
    readme = " ".join((ROOT / "README.md").read_text().split())
    assert readme_summary(cards) in readme, readme_summary(cards)


def test_the_performance_numbers_are_read_from_their_results_files():
    """docs/performance.md types none of its measured numbers: the build reads each from the file
    of benchmarks/results/ that the page names (docs/hooks.py), and a record that is not there
    fails it."""
    import importlib.util
    import json
    import re

    import pytest

    spec = importlib.util.spec_from_file_location("site_hooks", ROOT / "docs" / "hooks.py")
    hooks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hooks)
    page = (ROOT / "docs" / "performance.md").read_text()
    sources = dict(hooks.SOURCE.findall(page))
    assert sources and all((ROOT / "benchmarks" / "results" / name).exists() for name in sources.values())
    filled = hooks.fill_values(hooks.fill_results(page, "performance.md"), "performance.md")
    assert "{{" not in filled
    sweep = json.loads((ROOT / "benchmarks" / "results" / sources["sweep"]).read_text())
    crowded = next(r for r in sweep["results"] if r["n"] == 100_000_000 and r["layout"] == "layer")
    assert re.sub(r"e\+0*", "e", f"| {crowded['particle_steps_per_s']:.3g} |") in filled
    newest = json.loads((ROOT / "benchmarks" / "results" / sources["new1"]).read_text())
    layer = next(r for r in newest["results"] if r["n"] == 1_000_000 and r["layout"] == "layer")
    assert re.sub(r"e\+0*", "e", f"| {layer['particle_steps_per_s']:.3g}, ") in filled
    # the page's own dated notes went to the results folder, not to the page
    assert not re.search(r"\b20\d\d-\d\d-\d\d\b", re.sub(r"\{\{.*?\}\}|`[^`]*`|<!--.*?-->|\(\d{4}-\d\d-\d\d, ", "",
                                                         page.split("## The current numbers")[0]))
    with pytest.raises(Exception, match="names no value"):
        hooks.fill_results("<!-- results s: " + sources["sweep"] + " -->\n{{ results.s[n=7].steps }}", "page")
