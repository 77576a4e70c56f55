"""A plug-in's device parameters derived from its config section, so that each parameter is
declared once: in the Section's dataclass, with its default, its meaning and its checks
(:func:`warp_dvm.rules.param`).

::

    @dataclass
    class GlideSection:
        speed: float = param(2.0, positive)
        scale: float = param(10.0, positive)

    GlideParams = params_struct(GlideSection)        # a wp.struct: speed, scale

and the base classes' ``device_params`` fill it (:func:`device_struct`). A plug-in whose device
values are computed from its section (a depth resolved against the column, a wavenumber) writes
its own ``Params`` and ``device_params``, or passes those values to :func:`device_struct`.
"""

from __future__ import annotations

import dataclasses
import typing

import warp as wp

#: The Warp type of each scalar field type of a section (``Optional[X]`` is X: the section
#: leaves null for ``device_params`` to resolve).
_WARP_TYPES = {float: float, int: int, bool: int}


def _warp_type(section: type, name: str, hint) -> type:
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    if typing.get_origin(hint) is typing.Union and len(args) == 1:
        hint = args[0]
    if hint not in _WARP_TYPES:
        raise TypeError(f"{section.__name__}.{name}: a {hint} has no device type; write the plug-in's own "
                        f"Params and device_params")
    return _WARP_TYPES[hint]


def params_struct(section: type, name: str | None = None) -> type:
    """A ``wp.struct`` of the section's fields (float, int, bool, or Optional of one), of the same
    names in the same order, named ``name`` (the section's name with Params for Section)."""
    name = name or section.__name__.removesuffix("Section") + "Params"
    hints = typing.get_type_hints(section)
    fields = {f.name: _warp_type(section, f.name, hints[f.name]) for f in dataclasses.fields(section)}
    cls = type(name, (), {"__annotations__": fields, "__module__": section.__module__, "__qualname__": name,
                          "__doc__": f"The device side of :class:`{section.__name__}`."})
    return wp.struct(cls)


def device_struct(params: type, section, **values):
    """An instance of the ``wp.struct`` ``params``: each field from ``values`` if given there,
    else from the section's field of its name."""
    p = params()
    for name in params.vars:
        value = values[name] if name in values else getattr(section, name)
        setattr(p, name, int(value) if isinstance(value, bool) else value)
    return p
