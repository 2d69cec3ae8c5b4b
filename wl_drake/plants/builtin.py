"""wl-drake's own plants as :class:`~wl_drake.plants.PlantSpec`\\ s, named by its entry points
(``pyproject.toml``: ``kinematic``, ``highfidelity``, ``multibody``)."""

from __future__ import annotations

from pathlib import Path

from wl_drake.plants.highfidelity import make_highfidelity_plant
from wl_drake.plants.kinematic import make_kinematic_plant
from wl_drake.plants.multibody import MultibodyReplay, make_multibody_plant
from wl_drake.plants.spec import PlantRequest, PlantSpec

# The identified models are shipped beside the trackers' code that used to name them; here they are
# data only (files, no import of ``control``).
_DATA = Path(__file__).resolve().parents[1] / "control" / "data"


def _kinematic(r: PlantRequest):
    return make_kinematic_plant(r.vehicle, r.settings.longitudinal, r.settings.disturbance)


def _common(r: PlantRequest) -> dict:
    """The keywords both dynamic plants take from a request."""
    return dict(payload_until_s=r.payload_until_s, seed=r.seed, site_slope=r.site_slope, boom=r.settings.boom)


def _highfidelity(r: PlantRequest):
    return make_highfidelity_plant(r.vehicle, r.settings.highfidelity, **_common(r))


def _multibody(r: PlantRequest):
    return make_multibody_plant(r.vehicle, r.settings.multibody, **_common(r))


def _multibody_replay(r: PlantRequest, meshcat):
    # The geometry of the plant the run was made with: its parameters, seed and dump time.
    return MultibodyReplay(meshcat, r.vehicle, r.settings.multibody, r.payload_until_s, seed=r.seed)


def _kinematic_stopping(settings, Ts: float) -> tuple[float, float]:
    """The point mass under the speed controller stops as its loop's design says: the command in force
    for one tracker period, then ``vdot = -K_p v`` (no drivetrain lag, the force far below its limit
    at these speeds). The supervisor's rollout of ``prediction_step_s`` resolves no faster decay."""
    step = settings.supervisor.prediction_step_s
    return Ts, max(1.0 / settings.speed_controller.kp, 2.0 * step)


KINEMATIC = PlantSpec(factory=_kinematic, label="kinematic", has_payload=False, stopping=_kinematic_stopping)
"""Eq. 1 driven by a point mass; no disturbance by default, so no estimator."""
HIGHFIDELITY = PlantSpec(
    factory=_highfidelity, label="high-fidelity", identified_model=_DATA / "highfidelity_model.json", estimator="kf"
)
MULTIBODY = PlantSpec(
    factory=_multibody,
    label="multibody",
    identified_model=_DATA / "multibody_model.json",
    estimator="kf",
    replay=_multibody_replay,
)
