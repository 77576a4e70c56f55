"""The checks of a plug-in as it loads, before anything is made or compiled.

A plug-in is the user's own code, compiled into the engine's kernels. Its mistakes would
otherwise surface late and loud: a Warp function of the wrong signature as a hundred-line
codegen traceback once the run's store exists, a missing function as an ``AttributeError``, a
method left to the base class as a bare ``NotImplementedError``. Checked here, when the config
names the plug-in (:func:`warp_dvm.plugins.load_plugin`), each is one :class:`ConfigError` that
names the config key, the plug-in and what is wrong, so that the command ends in one line with
exit status 2 and leaves no store.

What a plug-in must set is declared once, on its base class (``Strategy``, ``PairForce``,
``Flow``): ``FUNCTIONS``, the Warp functions the engine calls, each a :class:`PluginFunction`
holding the arguments the engine passes it, in order, and what it expects back; and the base's
methods marked :func:`unimplemented`, which every plug-in must define. A test compiles the
engine with a plug-in of generic functions and reads back the types the engine gave them, so
that the declarations stay what the engine passes.
"""

from __future__ import annotations

import dataclasses
import inspect
import typing
from dataclasses import dataclass

import warp as wp

from .rules import ConfigError

#: In a :class:`PluginFunction`'s arguments: the plug-in's own ``Params`` struct.
PARAMS = "Params"


@dataclass(frozen=True)
class PluginFunction:
    """A Warp function a plug-in sets (``name``), as the engine calls it: ``arguments``, the
    (name, type) of each argument the engine passes, in order (:data:`PARAMS` for the plug-in's
    ``Params``), and ``returns``, the type the engine expects back."""

    name: str
    arguments: tuple
    returns: object

    def argument_types(self, params) -> list:
        """The types the engine passes, with the plug-in's ``params`` struct for :data:`PARAMS`."""
        return [params if t is PARAMS else t for _, t in self.arguments]

    def signature(self, params) -> str:
        """How the engine calls it: ``(z: float, ..., params: GlideParams) -> float``."""
        types = self.argument_types(params)
        listed = ", ".join(f"{name}: {type_name(t)}" for (name, _), t in zip(self.arguments, types))
        return f"({listed}) -> {type_name(self.returns)}"


def unimplemented(method):
    """Mark a method of a plug-in's base class that every plug-in must define (the base's body
    raises NotImplementedError): a plug-in that leaves it is refused as it loads."""
    method.unimplemented = True
    return method


def type_name(t) -> str:
    """A Warp type as a plug-in's author writes it: ``float``, ``vec3f``, a struct's name."""
    if t is float or t is wp.float32:
        return "float"
    if wp.types.type_is_struct(t):
        return t.key
    return wp.types.type_repr(t)


def check_plugin(key: str, name: str, plugin, base: type) -> None:
    """Check ``plugin``, named ``name`` at config key ``key``, against what ``base`` declares;
    raise a one-line :class:`ConfigError` naming both and the first thing wrong."""
    problem = next((p for p in plugin_problems(type(plugin), base) if p is not None), None)
    if problem is not None:
        raise ConfigError(key, f"{name}: {problem}")


def plugin_problems(cls: type, base: type):
    """What may be wrong with plug-in class ``cls`` against ``base``, one check at a time (None
    where a check passes), in the order an author would fix them."""
    params = getattr(cls, "Params", None)
    yield _params_problem(params)
    for expected in base.FUNCTIONS:
        yield _function_problem(cls, expected, params)
    yield _methods_problem(cls, base)
    yield _section_problem(cls)


def _params_problem(params) -> str | None:
    """``Params``, the device parameters, must be a ``wp.struct``: the kernels take it."""
    if params is None:
        return "sets no Params (a @wp.struct of its device parameters)"
    if not wp.types.type_is_struct(params):
        return f"Params must be a @wp.struct, got {params!r}"
    return None


def _function_problem(cls: type, expected: PluginFunction, params) -> str | None:
    """``cls``'s function ``expected.name`` must be a ``wp.func`` that takes what the engine passes
    it and returns what the engine expects."""
    func = getattr(cls, expected.name, None)
    wanted = f"a @wp.func {expected.signature(params)}"
    if func is None:
        return f"sets no {expected.name} ({wanted})"
    if not isinstance(func, wp.Function) or func.is_builtin():
        return f"{expected.name} must be {wanted}, got {func!r}"
    declared = list(func.input_types.items())
    passed = expected.argument_types(params)
    if len(declared) != len(passed) or not all(_accepts(t, p) for (_, t), p in zip(declared, passed)):
        takes = ", ".join(f"{arg}: {type_name(t)}" for arg, t in declared)
        return f"{expected.name} takes ({takes}), but the engine calls it as {expected.signature(params)}"
    returns = inspect.signature(func.func).return_annotation
    if returns is not inspect.Signature.empty and not _accepts(returns, expected.returns):
        return f"{expected.name} returns {type_name(returns)}, but the engine expects {type_name(expected.returns)}"
    return None


def _accepts(declared, passed) -> bool:
    """Whether an argument declared ``declared`` takes a value of type ``passed`` (a generic
    argument, ``typing.Any``, takes any)."""
    return declared is typing.Any or wp.types.types_equal(declared, passed)


def _methods_problem(cls: type, base: type) -> str | None:
    """Every method ``base`` marks :func:`unimplemented` must be defined by ``cls``."""
    for attr, method in vars(base).items():
        if getattr(method, "unimplemented", False) and getattr(cls, attr) is method:
            arguments = ", ".join(list(inspect.signature(method).parameters)[1:])  # after self
            return f"does not define {attr}({arguments})"
    return None


def _section_problem(cls: type) -> str | None:
    """``Section``, the config side of the parameters, must be a dataclass (or None)."""
    section = getattr(cls, "Section", None)
    if section is not None and not (isinstance(section, type) and dataclasses.is_dataclass(section)):
        return f"Section must be a dataclass of its config parameters, or None, got {section!r}"
    return None
