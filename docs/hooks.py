"""MkDocs hooks of the site (mkdocs.yml, ``hooks``): the pages are written to read well as plain
Markdown on a repository's web view too, whose dialect differs from Python-Markdown's in three
places that this hook bridges before the page is converted.

- Averages are written ``<up . p>`` and ``<C_h>``, as the paper does. Python-Markdown passes a
  ``<`` followed by a letter through as the start of an HTML tag, and the browser then hides
  the text as an unknown element; outside code and math such a ``<`` becomes ``&lt;``, unless it
  starts one of the few tags or links the pages really use.
- ``z_*`` and ``I_*`` (the target depth, the isolume intensity): a bare ``*`` after ``_`` would
  open emphasis; it is escaped.
- Lists: Python-Markdown wants a blank line before a list and four spaces before a nested
  item, where the pages have neither; both are added.

The docstrings name code with Sphinx's roles (:class:`~warp_dvm.light.LocalLight`), which read
well in the source and in ``help()``; on the API pages the role is dropped and a ``~`` name
shortened to its last part, as Sphinx shows it.

Two things the pages do not type but take from the code, so that they cannot go stale:

- ``{{ default.run.dt }}``, ``{{ small.swarm.n }}``, ``{{ paper.domain.lx }}``,
  ``{{ default.strategy.params.l }}`` (a plug-in's parameter, its Section's default): a value of the
  config's defaults (the shared set), of the small scale or of the paper scale, as conf/scale
  resolves them; ``{{ small.areal_density }}`` (swimmers per sigma^2), ``{{ small.days }}``,
  ``{{ default.z_star_below_h }}`` (the percentage of a day z_*(t) lies below H) and
  ``{{ default.z_star_deepest }}`` (its deepest value); and
  ``{{ card.small.minutes }}`` (or ``card.paper.holds``, ``.partly``, ``.fails``, ``.device``,
  ``.tier1`` to ``.tier3``, ``.ours.CLAIM`` and ``.verdict.CLAIM``), from
  docs/reproduction_SCALE.json, the scorecard's last card. An unknown name fails the build.
- ``{{ results.NAME[n=1e6,layout=layer].particle_steps_per_s:.3g }}``: a field of the one record
  of a measurement in benchmarks/results/ that has those values (numbers compared as numbers),
  formatted (``e+10`` written ``e10``); ``{{ results.NAME.card }}`` (or ``.commit``, ``.date``,
  ``.file``, any key of its meta, or of the file's top level where it has no meta) without the
  brackets; a dotted FIELD walks a nested record (``printed.deep_dvm.alpha``). The page names
  each file once, where it is used, in a line
  ``<!-- results NAME: FILE -->``. A measurement is a JSON file of ``meta`` and ``results``
  (benchmarks/scaling.py's; a scorecard's card, whose records are its ``claims``), or a text of
  ``## SECTION`` headings and JSON lines, each section's
  first line its meta (benchmarks/gpu_calibration.sh's ``check``). A record that is not there, or
  is there twice, fails the build.
- ``<!-- example: NAME -->`` on an example's page runs ``examples/NAME.py --quick`` while the
  site builds and puts there what that run printed and its figure, with the size it ran at. A
  small hook rather than mkdocs-gallery or mkdocs-jupyter: the examples are command-line scripts
  (argparse, the Hydra app in a subprocess) that those run in-process or as notebooks, and this
  needs no further package. Each runs once a build, into a temporary folder
  (``WARP_DVM_EXAMPLES_OUT`` keeps it, for the tests); one that fails fails the build with its
  last lines.
"""

import functools
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: Tags and autolinks left as they are: ``<br>``, ``<sup>``, ``<https://...>``, ...
TAGS = ("a", "img", "br", "sup", "sub", "div", "span", "details", "summary", "table", "tr", "td", "th", "code",
        "kbd", "em", "strong", "b", "i", "p", "ul", "ol", "li", "small", "figure", "figcaption")
KEPT = r"(?:https?:|mailto:|/?(?:" + "|".join(TAGS) + r")[\s>/])"
BARE = re.compile(r"<(?!" + KEPT + r")(?=[A-Za-z])")
STAR = re.compile(r"(?<=_)\*")
#: Regions left untouched: fenced code, inline code, display and inline math.
PROTECTED = re.compile(r"(^(?P<fence>```|~~~).*?^(?P=fence)[^\n]*$|`[^`\n]+`|\$\$.*?\$\$|\\\(.*?\\\))", re.S | re.M)
ROLE = re.compile(r":(?:py:)?(?:class|meth|func|mod|data|attr|obj|exc):(?=<code>)")
SHORT = re.compile(r"<code>~(?:\w+\.)*(\w+)</code>")
ITEM = re.compile(r"^( *)([-*+]|\d+\.) ")
FENCE = re.compile(r"^ *(```|~~~)")


def escape_text(markdown: str) -> str:
    """``<`` before a letter and ``*`` after ``_``, escaped outside code and math."""
    def fix(text):
        return STAR.sub(r"\\*", BARE.sub("&lt;", text))

    out, last = [], 0
    for match in PROTECTED.finditer(markdown):
        out.append(fix(markdown[last:match.start()]))
        out.append(match.group(0))
        last = match.end()
    out.append(fix(markdown[last:]))
    return "".join(out)


def fix_lists(markdown: str) -> str:
    """A blank line before a list that follows a paragraph line; nested items indented by two
    or three spaces moved to four."""
    out, in_list, in_fence, previous = [], False, False, ""
    for line in markdown.split("\n"):
        if FENCE.match(line):
            in_fence = not in_fence
        item = None if in_fence else ITEM.match(line)
        if item:
            indent = len(item.group(1))
            if not in_list and previous.strip() and indent == 0:
                out.append("")
            if in_list and indent in (2, 3):
                line = "    " + line[indent:]
            in_list = True
        elif not line.strip():
            pass
        elif not line.startswith(" ") and not previous.strip():
            in_list = False  # a paragraph after a blank line ends the list
        if line.startswith("#"):
            in_list = False
        out.append(line)
        previous = line
    return "\n".join(out)


ROOT = Path(__file__).resolve().parent.parent
VALUE = re.compile(r"\{\{\s*([\w.]+)\s*\}\}")
RESULTS = ROOT / "benchmarks" / "results"
SOURCE = re.compile(r"^<!-- results (\w+): (\S+) -->$", re.M)
RESULT = re.compile(r"\{\{\s*results\.(\w+)(?:\[([^\]]*)\])?\.([\w.]+)(?::([^\s}]+))?\s*\}\}")
EXAMPLE = re.compile(r"^<!-- example: (\w+) -->$", re.M)
#: Where a built example's figure goes in the site (beside the pages' committed figures).
BUILT = "examples/figures/built"
#: The runs of this build: name -> what the page shows.
RUNS = {}


@functools.lru_cache(maxsize=None)
def _config(scale: str):
    """The shared set (the config's defaults) as it is (``default``) or at ``scale``, resolved as
    the app resolves it."""
    from warp_dvm import Config

    if scale == "default":
        return Config()
    from warp_dvm.app import resolve_scale

    return resolve_scale(Config().replace(**{"run.scale": scale}), set())


def _number(value) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def config_value(name: str) -> str:
    """The text of ``{{ name }}`` (see the module's docstring)."""
    head, _, rest = name.partition(".")
    if head == "card":
        scale, _, key = rest.partition(".")
        card = json.loads((ROOT / "docs" / f"reproduction_{scale}.json").read_text())
        meta = card["meta"]
        if key == "minutes":
            return f"{meta['seconds'] / 60:.0f}"
        if key in ("holds", "partly", "fails", "total"):
            return str(meta["score"][key])
        if key in ("tier1", "tier2", "tier3"):
            t = meta["score"]["tiers"][key[-1]]
            return f"{t['holds']} hold, {t['partly']} partly, {t['fails']} fail of {t['total']}"
        what, _, claim = key.partition(".")
        if what in ("ours", "verdict"):
            (row,) = [r for r in card["claims"] if r["id"] == claim]
            return row[what]
        return str(meta[key])
    if head not in ("default", "small", "paper"):
        raise KeyError(name)
    config = _config(head)
    if rest == "areal_density":
        return f"{config.swarm.n / (config.domain.lx * config.domain.ly):g}"
    if rest == "days":
        return f"{config.n_steps * config.run.dt / config.light.tau_day:g}"
    if rest in ("z_star_below_h", "z_star_deepest"):
        below, deepest = _target_depth_over_a_day(config)
        return f"{100 * below:.0f}" if rest == "z_star_below_h" else f"{deepest:.0f}"
    section, *parts = rest.split(".")
    if parts[:1] == ["params"]:  # a plug-in's params: its Section, the defaults filled in
        value, parts = _plugin_section(config, section), parts[1:]
    else:
        value = getattr(config, section)
    for part in parts:
        value = getattr(value, part)
    return _number(value)


def _plugin_section(config, section: str):
    """The typed params of the plug-in that ``config``'s ``section`` (``strategy``,
    ``interaction``) names: its ``Section`` with the config's values, as the engine reads them."""
    from warp_dvm.resolve import resolve

    resolved = resolve(config)
    return {"strategy": resolved.strategy_section, "interaction": resolved.force_section}[section]


def _target_depth_over_a_day(config) -> tuple:
    """The share of a day the target depth z_*(t) lies below H, and its deepest value [sigma], on
    a grid of 20001 times (Eq. 2 in the config's readings, through the continuum twin's day)."""
    import torch

    from warp_dvm.continuum.model import coefficients, day_at

    t = torch.linspace(0.0, config.light.tau_day, 20001, dtype=torch.float64)
    z_star = day_at(coefficients([config]), t).z_star
    return float((z_star > config.strategy.h + 1e-6).double().mean()), float(z_star.max())


@functools.lru_cache(maxsize=None)
def measurement(name: str) -> tuple:
    """The meta and the records of benchmarks/results/NAME (see the module's docstring); each
    record of a text carries its section's meta and the section's name (``section``)."""
    path = RESULTS / name
    if path.suffix == ".json":
        data = json.loads(path.read_text())
        if not isinstance(data, dict):
            return {}, data
        # a scorecard's card keeps its records as "claims"
        return data.get("meta", data), data.get("results", data.get("claims", []))
    meta, records, section, section_meta = {}, [], None, None
    for line in path.read_text().splitlines():
        if line.startswith("## "):
            section, section_meta = line[3:].strip(), None
        elif line.startswith("{"):
            record = json.loads(line)
            if section_meta is None:
                section_meta = record
                meta = meta or record
            else:
                records.append({**section_meta, "section": section, **record})
    return meta, records


def _matches(record: dict, selector: str) -> bool:
    for condition in filter(None, (c.strip() for c in selector.split(","))):
        key, _, want = condition.partition("=")
        have = record.get(key.strip())
        try:
            if float(have) != float(want):
                return False
        except (TypeError, ValueError):
            if str(have) != want.strip():
                return False
    return True


def result_value(name: str, selector, field: str, spec) -> str:
    """The text of ``{{ results.NAME[SELECTOR].FIELD:SPEC }}`` for the measurement in file NAME."""
    meta, records = measurement(name)
    if selector is None:
        if field == "file":
            return f"benchmarks/results/{name}"
        value = meta
    else:
        found = [r for r in records if _matches(r, selector)]
        if len(found) != 1:
            raise KeyError(f"{len(found)} records of {name} have {selector}")
        value = found[0]
    for part in field.split("."):  # a field of a nested record: printed.deep_dvm.alpha
        value = value[part]
    text = format(value, spec) if spec else _number(value)
    return re.sub(r"e([+-])0*(\d)", lambda m: "e" + ("-" if m.group(1) == "-" else "") + m.group(2), text)


def fill_results(markdown: str, where: str) -> str:
    """``{{ results.... }}`` filled from the files the page names (see the module's docstring)."""
    sources = dict(SOURCE.findall(markdown))

    def value(match):
        alias, selector, field, spec = match.groups()
        try:
            return result_value(sources[alias], selector, field, spec)
        except (KeyError, ValueError, OSError) as err:
            raise _error(f"{where}: {match.group(0)} names no value of a measurement ({err!r})") from err

    return RESULT.sub(value, markdown)


def fill_values(markdown: str, where: str) -> str:
    def value(match):
        try:
            return config_value(match.group(1))
        except (KeyError, AttributeError, FileNotFoundError) as err:
            raise _error(f"{where}: {{{{ {match.group(1)} }}}} names no value of the config or a card ({err})") from err

    return VALUE.sub(value, markdown)


def _error(message: str):
    from mkdocs.exceptions import PluginError

    return PluginError(message)


def example_names(docs_dir) -> list:
    """The examples named by the pages' markers, in the order of the pages."""
    names = []
    for page in sorted(Path(docs_dir).glob("examples/*.md")):
        names += [n for n in EXAMPLE.findall(page.read_text()) if n not in names]
    return names


def run_example(name: str, out: Path) -> dict:
    """``examples/NAME.py --quick --out OUT/NAME``, run from OUT: what it printed (its log lines'
    stamps and the folder's path taken out), its sizes (its ``size:`` lines), its figure and time."""
    env = {**os.environ, "PYTHONWARNINGS": "ignore", "PYTHONUNBUFFERED": "1"}
    began = time.monotonic()
    res = subprocess.run([sys.executable, str(ROOT / "examples" / f"{name}.py"), "--quick", "--out", name],
                         cwd=out, capture_output=True, text=True, env=env, timeout=900)
    seconds = time.monotonic() - began
    if res.returncode != 0:
        tail = " | ".join((res.stdout + res.stderr).strip().splitlines()[-6:])
        raise _error(f"examples/{name}.py --quick failed (exit {res.returncode}): {tail}")
    text = res.stdout.replace(str(out) + os.sep, "")
    text = re.sub(r"^\[[\d\- :,]+\]\[(\w+)\]\[\w+\] - ", r"\1: ", text, flags=re.M)
    figures = [line.split(": ", 1)[1] for line in text.splitlines() if line.startswith("figure: ")]
    if not figures:
        raise _error(f"examples/{name}.py --quick printed no 'figure: PATH' line")
    sizes = [line.split(": ", 1)[1] for line in text.splitlines() if line.startswith("size: ")]
    return {"output": text.rstrip(), "figure": out / figures[-1], "sizes": sizes, "seconds": seconds}


def on_files(files, config):
    """Run every example a page names, once a build, and add its figure to the site."""
    from mkdocs.structure.files import File

    names = example_names(config["docs_dir"])
    if not names:
        return files
    keep = os.environ.get("WARP_DVM_EXAMPLES_OUT")
    out = Path(keep) if keep else Path(tempfile.mkdtemp(prefix="examples-"))
    out.mkdir(parents=True, exist_ok=True)
    try:
        for name in names:
            run = run_example(name, out)
            uri = f"{BUILT}/{name}.png"
            files.append(File.generated(config, uri, content=run["figure"].read_bytes()))
            RUNS[name] = {**run, "uri": uri}
    finally:
        if not keep:
            shutil.rmtree(out, ignore_errors=True)
    return files


def example_block(name: str, page_uri: str) -> str:
    """What a page's marker becomes: the run's size, its figure and what it printed."""
    run = RUNS.get(name)
    if run is None:
        raise _error(f"{page_uri}: <!-- example: {name} --> names no example of examples/")
    figure = os.path.relpath(run["uri"], os.path.dirname(page_uri))
    sizes = "; ".join(run["sizes"]) or "the script's --quick size"
    fence = "```"
    return (f"!!! note \"Run when this site was built\"\n"
            f"    The figure and the output below are those of `python examples/{name}.py --quick`, run as this "
            f"page was built ({run['seconds']:.0f} s): {sizes}. That is a tiny size, so that the build stays "
            f"quick; the script's default size is what its docstring and the text here describe.\n\n"
            f"![examples/{name}.py --quick, as built]({figure})\n\n"
            f"{fence}text\n{run['output']}\n{fence}\n")


def on_page_markdown(markdown, page, config, files):
    uri = page.file.src_uri
    markdown = EXAMPLE.sub(lambda m: example_block(m.group(1), uri), fill_values(fill_results(markdown, uri), uri))
    return fix_lists(escape_text(markdown))


def on_page_content(html, page, config, files):
    return SHORT.sub(r"<code>\1</code>", ROLE.sub("", html))
