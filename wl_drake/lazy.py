"""Lazy re-exports for the packages' ``__init__`` modules (PEP 562).

A package's ``__init__.py`` names its public API; importing every implementation module to do so
made ``import wl_drake.model`` load matplotlib, scipy.signal and pydrake's systems (92 modules of
the package, about 2 s of CPU), and every ``wl-drake`` command pay for all of them. With
:func:`lazy_exports` the ``__init__`` maps each name to the submodule that defines it, and the
submodule is imported when the name is first read (``from wl_drake.control import LpvMpc``,
``wl.plan_cycle``): ``from wl_drake.X import Y`` works for every public name as before, and a
command imports only what it uses.

Sits at the bottom of the layers (it imports nothing of the project), so every layer may use it.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping, Sequence
from importlib import import_module
from importlib.util import find_spec


def lazy_exports(
    package: str, exports: Mapping[str, Sequence[str]], computed: Mapping[str, tuple[str, str]] | None = None
) -> tuple[Callable, Callable]:
    """``(__getattr__, __dir__)`` for the package ``package`` that re-export ``exports``.

    ``exports``: module (its full name, ``"wl_drake.model.kinematics"``; usually a submodule of
    ``package``, or a lower layer's module whose names the package passes on) -> the names of it
    that the package re-exports. Reading a name
    imports its submodule and caches the value on the package (the next read is an attribute).
    A name that is not exported but is a submodule (``wl_drake.analysis.sweep``) is imported as
    such, as the eager ``__init__`` made it an attribute; anything else is an AttributeError.

    ``computed``: name -> (module, function): a name whose value is the function's result, computed at
    every read and never cached (``CONTROLLERS``: the installed trackers' names, which a plugin
    installed since changes).

    A name that is also its module's name (``wl_drake.control.error_frame``, the function of the
    module ``error_frame``) is imported now: importing a submodule binds the package's attribute
    of that name to the module, which would hide the function from ``__getattr__``.
    """
    where = {name: module for module, names in exports.items() for name in names}
    own = sys.modules[package]

    computed = dict(computed or {})

    def __getattr__(name: str):
        module = where.get(name)
        if name in computed:
            module, function = computed[name]
            return getattr(import_module(module), function)()
        if module is not None:
            value = getattr(import_module(module), name)
        elif not name.startswith("__") and find_spec(f"{package}.{name}") is not None:
            value = import_module(f"{package}.{name}")
        else:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        setattr(own, name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(own)) | set(where) | set(computed))

    own.__getattr__ = __getattr__  # before the imports below, which may read other names of the package
    for name, module in where.items():
        if module == f"{package}.{name}":
            setattr(own, name, getattr(import_module(module), name))
    return __getattr__, __dir__


__all__ = ["lazy_exports"]
