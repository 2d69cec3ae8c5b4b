"""The registry of trackers and plants: Python entry points, read lazily.

Two entry-point groups (``importlib.metadata``, the packaging convention):

* ``wl_drake.trackers``: name -> a :class:`~wl_drake.control.TrackerCore` subclass;
* ``wl_drake.plants``: name -> a :class:`~wl_drake.plants.PlantSpec` (the plant's factory, its
  identified prediction model if any, its estimator default, how Meshcat draws it).

wl-drake registers its own trackers (lpv, lti, nl) and plants (kinematic, highfidelity,
multibody) the same way, in its ``pyproject.toml``; another distribution installed into the same
environment adds its names by declaring entry points in these groups (docs/extending.md).

Lazy on purpose: importing this module reads nothing; :func:`names` reads the installed
distributions' metadata (names only, once per process), and only :func:`load` imports the module
an entry point names. A name that is not installed is a :class:`UnknownName`, one line naming the
installed ones. This module sits at the bottom of the layers (it imports only ``errors``), so that
every layer may ask it for names.
"""

from __future__ import annotations

import functools
from importlib import import_module, metadata

from wl_drake.errors import UserError

TRACKERS = "wl_drake.trackers"
"""Entry-point group of the tracker cores."""
PLANTS = "wl_drake.plants"
"""Entry-point group of the plant specs."""
GROUP_NOUNS = {TRACKERS: "tracker", PLANTS: "plant"}

BUILTIN: dict[str, dict[str, str]] = {
    TRACKERS: {
        "lpv": "wl_drake.control.lpv:LpvMpc",
        "lti": "wl_drake.control.lti:LtiMpc",
        "nl": "wl_drake.control.nl:NlMpc",
    },
    PLANTS: {
        "kinematic": "wl_drake.plants.builtin:KINEMATIC",
        "highfidelity": "wl_drake.plants.builtin:HIGHFIDELITY",
        "multibody": "wl_drake.plants.builtin:MULTIBODY",
    },
}
"""wl-drake's own entry points, as ``pyproject.toml`` declares them (``tests/plugins/test_plugins.py`` checks
that the two agree). Read only when the installed metadata of wl-drake lacks a group: an editable
install made before the entry points existed, or a source tree on ``sys.path``."""
DISTRIBUTION = "wl-drake"


class UnknownName(UserError, ValueError):
    """A tracker or plant name that no installed distribution provides (exit code 2; a ValueError too,
    for callers in Python that catch the builder's errors)."""


@functools.cache
def _entries(group: str) -> dict[str, str]:
    """name -> ``module:attribute`` of every installed entry point of ``group``: wl-drake's own first
    (in :data:`BUILTIN`'s order), then the others by name. A name that wl-drake provides cannot be
    taken by a plugin; of two plugins with one name, the distribution first by name wins."""
    own: dict[str, str] = {}
    others: dict[str, str] = {}
    found = sorted(metadata.entry_points(group=group), key=lambda ep: (getattr(ep.dist, "name", "") or "", ep.name))
    for ep in found:
        dist = (getattr(ep.dist, "name", "") or "").replace("_", "-").lower()
        target = own if dist == DISTRIBUTION else others
        target.setdefault(ep.name, ep.value)
    builtin = BUILTIN[group]
    own = {name: own.get(name, value) for name, value in builtin.items()} | own
    return own | {name: value for name, value in sorted(others.items()) if name not in own}


def names(group: str) -> tuple[str, ...]:
    """The installed names of ``group`` (:data:`TRACKERS` or :data:`PLANTS`), wl-drake's first."""
    return tuple(_entries(group))


def builtin_names(group: str) -> tuple[str, ...]:
    """The names wl-drake itself provides in ``group``."""
    return tuple(BUILTIN[group])


def check(group: str, name: str, what: str | None = None) -> str:
    """``name`` if it is installed in ``group``, else :class:`UnknownName` naming the installed ones
    (``what``: the option or field that gave it, for the message)."""
    installed = _entries(group)
    if name not in installed:
        noun = GROUP_NOUNS[group]
        where = f"{what}: " if what else ""
        raise UnknownName(f"{where}unknown {noun} {name!r}; installed {noun}s: {', '.join(installed)}")
    return name


@functools.cache
def load(group: str, name: str, what: str | None = None):
    """The object the entry point ``name`` of ``group`` names (its module imported now, once)."""
    value = _entries(group)[check(group, name, what)]
    module, _, attribute = value.partition(":")
    try:
        obj = import_module(module.strip())
        for part in attribute.strip().split(".") if attribute.strip() else ():
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as e:
        raise UserError(f"{GROUP_NOUNS[group]} {name!r}: its entry point {value!r} cannot be loaded ({e})") from None
    return obj


def refresh() -> None:
    """Forget what was read, so that distributions installed since are seen (tests, notebooks)."""
    _entries.cache_clear()
    load.cache_clear()
