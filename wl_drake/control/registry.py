"""The trackers by name: the ``wl_drake.trackers`` entry points (:mod:`wl_drake.plugins`), their
labels, the order of tables and figures, and the one dispatch point :func:`make_tracker`.

The cores share :class:`~wl_drake.control.tracker.MpcTracker`'s ports, so a diagram swaps them by
name (paper Sec. 4: LPV-MPC against its baselines LTI-MPC and NL-MPC). wl-drake's three are
registered in its ``pyproject.toml`` like any other distribution's (docs/extending.md); a core's
class is imported only when its name is resolved.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Iterator, Mapping
from pathlib import Path

from wl_drake import plugins
from wl_drake.control.core import TrackerCore
from wl_drake.control.prediction_model import actuator_models
from wl_drake.control.settings import MpcSettings
from wl_drake.control.tracker import FaultInjection, MpcTracker
from wl_drake.model import Rectangle, VehicleParams
from wl_drake.site import ConfigError, load_typed

PAPER_ORDER = ("nl", "lpv", "lti")
"""The order of the paper's Table 3, used by every table and figure (other trackers after them)."""
LABELS = {"nl": "NL-MPC", "lpv": "LPV-MPC", "lti": "LTI-MPC"}
"""The paper's trackers as the paper prints them (without loading their classes); another tracker
prints its class's ``label``."""


def tracker_names() -> tuple[str, ...]:
    """The installed trackers: wl-drake's (lpv, lti, nl), then the plugins' by name."""
    return plugins.names(plugins.TRACKERS)


def tracker_class(name: str, what: str | None = "controller") -> type[TrackerCore]:
    """The core class registered as ``name`` (its module imported now); an unknown name is a
    one-line :class:`~wl_drake.plugins.UnknownName` naming the installed trackers."""
    core = plugins.load(plugins.TRACKERS, name, what)
    if not (isinstance(core, type) and issubclass(core, TrackerCore)):
        raise plugins.UnknownName(
            f"{what or 'controller'}: {name!r} is registered as {core!r}, not a TrackerCore subclass"
        )
    return core


class _Cores(Mapping):
    """name -> core class over the installed entry points, loaded on access."""

    def __getitem__(self, name: str) -> type[TrackerCore]:
        if name not in tracker_names():
            raise KeyError(name)
        return tracker_class(name)

    def __iter__(self) -> Iterator[str]:
        return iter(tracker_names())

    def __len__(self) -> int:
        return len(tracker_names())


CORES: Mapping[str, type[TrackerCore]] = _Cores()
"""Tracker cores by controller name (read-only; a tracker is added by an entry point)."""


def __getattr__(name: str):
    # CONTROLLERS was a constant; it is the installed names now, read when first asked for.
    if name == "CONTROLLERS":
        return tracker_names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def checked_trackers(names, what: str = "--controllers") -> list[str]:
    """``names`` without repeats, each an installed tracker; else one line naming the installed ones."""
    names = list(dict.fromkeys(names))
    if not names:
        raise plugins.UnknownName(
            f"{what}: give at least one tracker; installed trackers: {', '.join(tracker_names())}"
        )
    for name in names:
        plugins.check(plugins.TRACKERS, name, what)
    return names


def controller_label(name: str) -> str:
    """The printed name of a tracker ('lpv' -> 'LPV-MPC'; a plugin's ``label``); unknown names as given."""
    if name in LABELS:
        return LABELS[name]
    if name in tracker_names():
        # The class's own label: a subclass of LpvMpc registered under another name is not 'LPV-MPC'.
        return vars(tracker_class(name)).get("label") or name
    return name


def ordered(names) -> list[str]:
    """``names`` in the paper's order (NL, LPV, LTI), the others after them in the order given."""
    names = list(names)
    return [c for c in PAPER_ORDER if c in names] + [c for c in names if c not in PAPER_ORDER]


def default_comparison() -> tuple[str, ...]:
    """What ``compare`` runs by default: the paper's three, in the paper's order."""
    return PAPER_ORDER


def tracker_options(name: str, data: dict | None, source: str = "settings"):
    """The typed options of tracker ``name`` from ``trackers: {name: {...}}`` of a settings file: an
    instance of its class's ``Options`` dataclass through the strict loader (defaults where ``data``
    leaves them out), or None for a core without one. A core without ``Options`` takes no data."""
    options_class = getattr(tracker_class(name), "Options", None)
    where = f"trackers.{name}"
    if options_class is None:
        if data:
            raise ConfigError(source, where, "this tracker declares no options (no Options dataclass)")
        return None
    if not dataclasses.is_dataclass(options_class):
        raise ConfigError(source, where, f"{options_class!r} is not a dataclass")
    try:
        return load_typed(options_class, data or {}, source=source)
    except ConfigError as e:
        raise ConfigError(source, ".".join(p for p in (where, e.path) if p), e.problem) from None


def _accepted(core: type, extras: dict) -> dict:
    """The keyword arguments of ``extras`` that ``core``'s constructor accepts (all of them with a
    ``**kwargs``): a core written before an extra existed is built unchanged."""
    params = inspect.signature(core.__init__).parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
        return extras
    names = {p.name for p in params}
    return {k: v for k, v in extras.items() if k in names}


def make_tracker(
    controller: str,
    settings: MpcSettings,
    vehicle: VehicleParams,
    Ts: float,
    *,
    faults: FaultInjection | None = None,
    obstacles: list[Rectangle] = (),
    identified_model: Path | None = None,
    options=None,
) -> MpcTracker:
    """The one dispatch point: an installed tracker's name -> an :class:`MpcTracker` named 'tracker'.

    The core is built as ``Core(settings, vehicle, Ts, **extras)``, the extras being those of
    ``obstacles`` (the site's rectangles, for clearance rows), ``actuators`` (the prediction model)
    and ``options`` (its typed options, :func:`tracker_options`) that its constructor accepts; options
    that it does not accept are set as its attribute ``options`` after construction.
    ``identified_model``: the identified prediction model of the plant tracked (its
    :class:`~wl_drake.plants.PlantSpec` carries it), which the ``auto`` prediction model predicts with.
    """
    core = tracker_class(controller)
    actuators = actuator_models(settings, Ts, identified_model)
    extras = _accepted(core, {"obstacles": obstacles, "actuators": actuators, "options": options})
    instance = core(settings, vehicle, Ts, **extras)
    if options is not None and "options" not in extras:
        # A core with Options but a constructor of its base (LpvMpc's, TrackerCore's) reads them as an attribute.
        instance.options = options
    tracker = MpcTracker(instance, faults=faults)
    tracker.set_name("tracker")
    return tracker
