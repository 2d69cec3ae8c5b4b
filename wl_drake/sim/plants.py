"""The plants by name: the ``wl_drake.plants`` entry points (:mod:`wl_drake.plugins`) and the one
place that builds a plant from its :class:`~wl_drake.plants.PlantSpec`."""

from __future__ import annotations

import dataclasses

from wl_drake import plugins
from wl_drake.errors import UserError
from wl_drake.plants import PlantRequest, PlantSpec, missing_methods
from wl_drake.site import ConfigError, load_typed


def plant_names() -> tuple[str, ...]:
    """The installed plants: wl-drake's (kinematic, highfidelity, multibody), then the plugins' by name."""
    return plugins.names(plugins.PLANTS)


def plant_spec(name: str, what: str | None = "plant") -> PlantSpec:
    """The :class:`PlantSpec` registered as ``name``; an unknown name is a one-line
    :class:`~wl_drake.plugins.UnknownName` naming the installed plants."""
    spec = plugins.load(plugins.PLANTS, name, what)
    if not isinstance(spec, PlantSpec):
        raise plugins.UnknownName(f"{what or 'plant'}: {name!r} is registered as {spec!r}, not a PlantSpec")
    return spec


def plant_label(name: str) -> str:
    """The printed name of a plant ('highfidelity' -> 'high-fidelity'); unknown names as given."""
    return (plant_spec(name).label or name) if name in plant_names() else name


def plant_options(name: str, data: dict | None, source: str = "settings"):
    """The typed parameters of plant ``name`` from ``plants: {name: {...}}`` of a settings file (its
    spec's ``Params`` through the strict loader), or None for a spec without them."""
    params = plant_spec(name).Params
    where = f"plants.{name}"
    if params is None:
        if data:
            raise ConfigError(source, where, "this plant declares no parameters (its PlantSpec has no Params)")
        return None
    if not dataclasses.is_dataclass(params):
        raise ConfigError(source, where, f"{params!r} is not a dataclass")
    try:
        return load_typed(params, data or {}, source=source)
    except ConfigError as e:
        raise ConfigError(source, ".".join(p for p in (where, e.path) if p), e.problem) from None


def _site_slope(scenario) -> tuple[float, float]:
    """The site's ground gradient; flat for a stand-in without a ``ground`` (the cross-check passes a
    namespace with the vehicle only)."""
    ground = getattr(scenario, "ground", None)
    return (0.0, 0.0) if ground is None else ground.gradient()


def _request(
    name: str, vehicle, settings, *, payload_until_s: float, seed: int | None, site_slope: tuple[float, float]
) -> PlantRequest:
    return PlantRequest(
        vehicle=vehicle,
        payload_until_s=payload_until_s,
        seed=settings.seed if seed is None else seed,
        site_slope=site_slope,
        settings=settings,
        params=plant_options(name, settings.plants.get(name)),
    )


def build_plant(
    name: str,
    vehicle,
    settings,
    *,
    payload_until_s: float,
    seed: int | None = None,
    site_slope: tuple[float, float] = (0.0, 0.0),
):
    """Plant ``name`` from its spec's factory, named 'plant', checked against the plant contract
    (a plant without one of :class:`~wl_drake.plants.Plant`'s methods is refused, naming them)."""
    spec = plant_spec(name)
    system = spec.factory(
        _request(name, vehicle, settings, payload_until_s=payload_until_s, seed=seed, site_slope=site_slope)
    )
    missing = missing_methods(system)
    if missing:
        raise UserError(
            f"plant {name!r}: its factory returned a system without {', '.join(missing)} "
            "(the plant contract: wl_drake.plants.Plant; PlantBase has the defaults)"
        )
    system.set_name("plant")
    return system


def make_plant(plant: str, scenario, plan, settings):
    """The plant of a loading cycle: the payload on board until the end of the plan's first half; the
    site's ground slope (``scenario.ground``) for a plant that reads it."""
    return build_plant(
        plant, scenario.vehicle, settings, payload_until_s=plan.half_end(0), site_slope=_site_slope(scenario)
    )


def plant_replay(plant: str, scenario, plan, settings):
    """The drawing hook of plant ``plant`` for a replay of a run of ``plan``: a factory of its posed
    geometry in a given Meshcat (:attr:`~wl_drake.plants.PlantSpec.replay`, made with the request the
    run's plant was made with: parameters, seed, dump time), for :func:`wl_drake.viz.record_body_replay`;
    None for a plant without geometry of its own, drawn from its logged state. ``settings``: the run's
    :class:`~wl_drake.sim.CycleSettings`."""
    spec = plant_spec(plant)
    if spec.replay is None:
        return None
    request = _request(
        plant, scenario.vehicle, settings, payload_until_s=plan.half_end(0), seed=None, site_slope=_site_slope(scenario)
    )
    return lambda meshcat: spec.replay(request, meshcat)
