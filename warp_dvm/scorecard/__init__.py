"""The reproduction scorecard: the paper's claims, measured on the runs they rest on
(``python -m warp_dvm.reproduce``).

- :mod:`.runs`: the simulations (three batches), run resumably into a folder and read back;
- :mod:`.claims`: the claims, each with its quantity, the paper's value, a tolerance and a verdict;
- :mod:`.probe`: the strategy asked directly (Figs. 1c, 5d, S1);
- :mod:`.report`: ``reproduction.json``, the figures and the markdown page;
- :mod:`.ceilings`: the claims that cannot hold together, derived;
- :mod:`.twin`: the same runs made by the continuum twin, for a first look at a candidate.
"""

from __future__ import annotations

from .claims import CLAIMS, Context, evaluate, score
from .runs import SCALES, plan, run_batches


def contexts(results: dict, configs: list) -> list:
    """One :class:`Context` per candidate from the batches' results ({name: [ReplicaResult]});
    ``configs``: each candidate's config."""
    from .probe import StrategyProbe

    out = []
    for k, config in enumerate(configs):
        mine = {name: [r for r in rs if r.role.candidate == k] for name, rs in results.items()}
        presets = {r.role.name: r for r in mine["presets"] if r.role.kind == "preset"}
        no_gyro = next(r for r in mine["presets"] if r.role.kind == "no_gyrotaxis")
        out.append(Context(config=config, presets=presets, no_gyrotaxis=no_gyro,
                           grid=[r for r in mine["grid"] if r.role.kind == "grid"],
                           gyrotaxis=[r for r in mine["grid"] if r.role.kind == "gyrotaxis"],
                           gyrotaxis_low_pe=[r for r in mine["grid"] if r.role.kind == "gyrotaxis_low_pe"],
                           dark=[r for r in mine.get("singles", []) if r.role.name == "dark"],
                           light=[r for r in mine.get("singles", []) if r.role.name == "light"],
                           probe=StrategyProbe(config)))
    return out


__all__ = ["CLAIMS", "Context", "SCALES", "contexts", "evaluate", "plan", "run_batches", "score"]
