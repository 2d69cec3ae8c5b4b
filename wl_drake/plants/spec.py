"""What the registry knows of a plant: :class:`PlantSpec`, the object a ``wl_drake.plants`` entry point names.

A spec is data for the layers that use the plant: ``sim`` builds it with :attr:`PlantSpec.factory`
from a :class:`PlantRequest`; the trackers get its identified prediction model and its estimator
default as values (``control`` names no plant); a recording draws the plant's own geometry through its hook (:attr:`PlantSpec.replay`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wl_drake.model import VehicleParams


@dataclass(frozen=True)
class PlantRequest:
    """Everything a plant factory may read: the machine, the payload event, the site, the settings."""

    vehicle: VehicleParams
    payload_until_s: float
    """The payload is on board until this time (s), then dumped: the end of the plan's first half in a cycle,
    +-inf for an experiment loaded or empty throughout."""
    seed: int = 0
    """Disturbance / noise seed (``CycleSettings.seed``)."""
    site_slope: tuple[float, float] = (0.0, 0.0)
    """(dh/dx, dh/dy) (-) of the site's ground."""
    settings: Any = None
    """The whole :class:`~wl_drake.sim.CycleSettings` (the built-in plants read their own group of it)."""
    params: Any = None
    """The plant's own typed parameters (:attr:`PlantSpec.Params`, from ``plants: {NAME: {...}}`` of a
    settings file), or None for a spec without them."""


@dataclass(frozen=True)
class PlantSpec:
    """A plant as the registry knows it (the value of a ``wl_drake.plants`` entry point)."""

    factory: Callable[[PlantRequest], Any]
    """PlantRequest -> a Drake System with the ports and methods of :class:`~wl_drake.plants.Plant`."""
    label: str = ""
    """Printed name ('high-fidelity'); empty: the registered name."""
    identified_model: Path | None = None
    """Its identified prediction model (a ``model.json`` of ``wl-drake identify``), which
    ``prediction_model: auto`` predicts with; None: the 'lag' model."""
    estimator: str = "none"
    """What ``estimator: auto`` is on this plant: 'kf' (a plant with disturbances) or 'none'."""
    replay: Callable[[PlantRequest, Any], Any] | None = None
    """Its drawing hook, for a plant with geometry of its own: ``(PlantRequest, Meshcat) ->`` a
    :class:`~wl_drake.viz.BodyReplay` that poses and publishes that geometry from a logged run
    (:func:`wl_drake.viz.record_body_replay` records it beside the site). None: a recording draws the
    machine from its logged state (:class:`~wl_drake.viz.LoaderVisualizer`)."""
    has_payload: bool = True
    """Whether its response depends on the payload (the experiments run a plant without one once)."""
    Params: type | None = None
    """Dataclass of its own parameters, read from ``plants: {NAME: {...}}`` through the strict loader."""
    stopping: Callable[[Any, float], tuple[float, float]] | None = None
    """Its own stopping model, ``(CycleSettings, tracker period Ts) -> (reaction_s, brake_time_constant_s)``
    (s), which the safety supervisor predicts with (``supervisor.stopping: plant``, the default) on a flat
    site; None: the supervisor's settings. A plant's model should bound its stopping distance from every
    speed and load it may have (a test as ``tests/control/test_supervisor.py``'s for the built-in ones)."""

    def __post_init__(self):
        if self.estimator not in ("kf", "none"):
            raise ValueError(f"estimator: must be 'kf' or 'none', got {self.estimator!r}")
