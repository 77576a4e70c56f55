"""Species of different strategy kinds in one column: one strategy, compiled once per combination
of kinds, whose parameters hold each kind's own and the index of the kind in use.

A parameter set belongs to one class (a species of a replica), so it names its kind once; the
velocity and the top speed dispatch on that index to the kind's own functions. The kinds'
parameter structs are nested, head and tail, so that one function of the same text serves each
level of the dispatch (the level's kind is a compile-time constant in it).
"""

import warp as wp

from ..light import LocalLight
from .base import Strategy

_mixed: dict = {}


def _name(strategies) -> str:
    return "_".join(f"{type(s).__module__}.{type(s).__qualname__}".replace(".", "_") for s in strategies)


def _levels(strategies, name: str) -> list:
    """The nested structs: level k holds ``head`` (kind k's Params) and ``tail`` (level k + 1)."""
    structs = [None] * len(strategies)
    tail = None
    for k in reversed(range(len(strategies))):
        fields = {"head": strategies[k].Params}
        if tail is not None:
            fields["tail"] = tail
        cls = type(f"MixedKinds{k}_{name}", (), {"__annotations__": fields, "__module__": __name__,
                                                  "__qualname__": f"MixedKinds{k}_{name}"})
        tail = structs[k] = wp.struct(cls)
    return structs


def _dispatch(strategies, structs, k: int, what: str, name: str):
    """Level k's dispatch of ``what`` (``velocity`` or ``top_speed``) on the kind index."""
    own = getattr(strategies[k], what)
    level = structs[k]
    last = k == len(strategies) - 1
    nxt = None if last else _dispatch(strategies, structs, k + 1, what, name)
    if what == "velocity":
        if last:
            def dispatch(kind: int, z: float, w_down: float, light: LocalLight, p: level) -> float:
                return own(z, w_down, light, p.head)
        else:
            def dispatch(kind: int, z: float, w_down: float, light: LocalLight, p: level) -> float:
                if kind == wp.static(k):
                    return own(z, w_down, light, p.head)
                return nxt(kind, z, w_down, light, p.tail)
    else:
        if last:
            def dispatch(kind: int, w_down: float, p: level) -> float:
                return own(w_down, p.head)
        else:
            def dispatch(kind: int, w_down: float, p: level) -> float:
                if kind == wp.static(k):
                    return own(w_down, p.head)
                return nxt(kind, w_down, p.tail)
    dispatch.__name__ = dispatch.__qualname__ = f"mixed_{what}_{k}_{name}"
    return wp.func(dispatch)


def mixed_strategy(strategies: tuple) -> Strategy:
    """The strategy of species of the kinds ``strategies`` (in the order of their indices)."""
    key = tuple(type(s) for s in strategies)
    if key in _mixed:
        return _mixed[key]
    name = _name(strategies)
    structs = _levels(strategies, name)
    params_cls = type(f"MixedParams_{name}", (), {"__annotations__": {"kind": int, "kinds": structs[0]},
                                                   "__module__": __name__, "__qualname__": f"MixedParams_{name}"})
    Params = wp.struct(params_cls)
    velocity0 = _dispatch(strategies, structs, 0, "velocity", name)
    top0 = _dispatch(strategies, structs, 0, "top_speed", name)

    def velocity(z: float, w_down: float, light: LocalLight, p: Params) -> float:
        return velocity0(p.kind, z, w_down, light, p.kinds)

    def top_speed(w_down: float, p: Params) -> float:
        return top0(p.kind, w_down, p.kinds)

    velocity.__name__ = velocity.__qualname__ = f"mixed_velocity_{name}"
    top_speed.__name__ = top_speed.__qualname__ = f"mixed_top_speed_{name}"
    cls = type(f"Mixed_{name}", (MixedStrategy,), {
        "__module__": __name__, "__qualname__": f"Mixed_{name}", "key": "mixed", "Params": Params,
        "velocity": wp.func(velocity), "top_speed": wp.func(top_speed), "kinds": tuple(strategies),
        "levels": tuple(structs)})
    _mixed[key] = cls()
    return _mixed[key]


class MixedStrategy(Strategy):
    """Species of several strategy kinds (made by :func:`mixed_strategy`): ``kinds`` the kinds'
    strategies, ``levels`` their nested parameter structs."""

    kinds: tuple = ()
    levels: tuple = ()

    def params_of(self, kind: int, params):
        """The parameters of a class of kind ``kind`` whose own kind's parameters are ``params``."""
        out = self.Params()
        out.kind = kind
        levels = [level() for level in self.levels]
        levels[kind].head = params
        for k in reversed(range(len(levels) - 1)):
            levels[k].tail = levels[k + 1]
        out.kinds = levels[0]
        return out

    def own(self, params):
        """(the class's kind's strategy, its own parameters)."""
        level = params.kinds
        for _ in range(params.kind):
            level = level.tail
        return self.kinds[params.kind], level.head

    def host_top_speed(self, w_down: float, params) -> float:
        strategy, own = self.own(params)
        return strategy.host_top_speed(w_down, own)

    def night_velocity(self, config, params, w_down: float) -> float:
        strategy, own = self.own(params)
        return strategy.night_velocity(config, own, w_down)
