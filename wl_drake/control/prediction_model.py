r"""Which actuator model the trackers predict with (``MpcSettings.prediction_model``), per payload state.

* ``lag``: a first-order lag of ``lag_time_constant_s`` on the speed (the kinematic plant's
  speed loop: its design time constant is 1/kp of the speed controller), no articulation lag;
* ``none``: the paper's model, the kinematics driven by the commands;
* ``identified``: the shipped identified model of the high-fidelity plant (:data:`SHIPPED_MODEL`,
  written by ``wl-drake identify``), or a path to another ``model.json``;
* ``auto`` (default): ``identified`` when the plant tracked has an identified model (its
  :class:`~wl_drake.plants.PlantSpec` carries the path, and the loop's builder passes it here as
  data: no plant is named in this layer), ``lag`` otherwise.

The payload state follows the half tracked, as a machine's weighing system would tell the
trackers: loaded from the pile to the truck (half 0), empty back (half 1).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from wl_drake.control.settings import MpcSettings
from wl_drake.model import ActuatorModel, IdentifiedModel
from wl_drake.site import SETTINGS_MAX_MAGNITUDE, ConfigError, load_file

SHIPPED_MODEL = Path(__file__).parent / "data" / "highfidelity_model.json"
"""The identified model of the default high-fidelity plant (seed 0), shipped with the package."""
MULTIBODY_MODEL = Path(__file__).parent / "data" / "multibody_model.json"
"""The identified model of the default multibody plant, shipped with the package."""
HALF_LOADED = (True, False)
"""Payload state per half: loaded from the pile to the truck, empty back."""


def load_model(path) -> IdentifiedModel:
    """An :class:`~wl_drake.model.IdentifiedModel` from a ``model.json`` (the strict loader; a bad file is a
    ConfigError; a file of another kind, a plan or a site, is named as not a model)."""
    try:
        return load_file(IdentifiedModel, path, what="identified model", max_magnitude=SETTINGS_MAX_MAGNITUDE, units="")
    except ConfigError as e:
        own = {f.name for f in dataclasses.fields(IdentifiedModel)}
        if e.path and "." not in e.path and "[" not in e.path and "unknown field" in e.problem:
            try:
                keys = set(json.loads(Path(path).read_text()))
            except (OSError, ValueError, TypeError):
                keys = set()
            if keys and not keys & own:  # none of a model's fields: another kind of file
                raise ConfigError(
                    str(path),
                    "",
                    f"not an identified model (`wl-drake identify`'s model.json): it has none of {sorted(own)}",
                ) from None
        raise


def shipped_model() -> IdentifiedModel:
    """The identified model of the default high-fidelity plant (:data:`SHIPPED_MODEL`)."""
    return load_model(SHIPPED_MODEL)


def resolved_prediction_model(settings: MpcSettings, identified: Path | None = None) -> str:
    """``settings.prediction_model`` with ``auto`` resolved: 'identified' for a plant with an
    identified model (``identified``, the path of its ``model.json``), 'lag' otherwise."""
    if settings.prediction_model != "auto":
        return settings.prediction_model
    return "identified" if identified is not None else "lag"


def actuator_models(
    settings: MpcSettings, Ts: float, identified: Path | None = None
) -> tuple[ActuatorModel, ActuatorModel]:
    """The prediction model of each half (:data:`HALF_LOADED`); ``identified``: the plant's identified
    model, if it has one (the 'identified' setting on a plant without one uses :data:`SHIPPED_MODEL`)."""
    kind = resolved_prediction_model(settings, identified)
    if kind == "none":
        return (ActuatorModel.direct(),) * 2
    if kind == "lag":
        return (ActuatorModel.lag(settings.lag_time_constant_s, Ts),) * 2
    path = (identified or SHIPPED_MODEL) if kind == "identified" else Path(kind)
    model = load_model(path)
    name = "identified" if kind == "identified" else f"identified ({Path(kind).name})"
    return tuple(ActuatorModel.identified(model.state(loaded), Ts, name) for loaded in HALF_LOADED)
