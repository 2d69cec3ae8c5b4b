"""wl-drake's own plants as :class:`~wl_drake.plants.PlantSpec`\\ s, named by its entry points
(``pyproject.toml``: ``kinematic``, ``highfidelity``, ``multibody``)."""

from __future__ import annotations

from pathlib import Path

from wl_drake.model.work_cycle import MATERIALS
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


def heaviest_payload_kg(settings) -> float:
    """The heaviest bucket a cycle can carry (kg): the plant's own payload, or the bucket's rated capacity
    heaped at the top fill factor of the densest material a shift may name."""
    heaped = max(m.loose_density_t_m3 * m.fill_factor[1] for m in MATERIALS.values())
    return max(settings.highfidelity.mass.payload_mass, 1000.0 * settings.work_cycle.bucket_capacity_m3 * heaped)


def _highfidelity_stopping(settings, Ts: float) -> tuple[float, float]:
    """The high-fidelity plant stops as its speed loop and brakes allow: the command in force for one
    tracker period and the brake pressure's build-up ``tau_b`` (eq. H6), then ``vdot = -(m_ff / m) K_p v``:
    the controller scales its gain by its own mass m_ff, and the heaviest machine (operating mass, the
    driveline's rotating mass, the heaviest payload) decelerates slowest. Measured against it
    (tests/control/test_supervisor.py): the plant stops in 0.39-0.59 of the prediction from 0.5-2.5 m/s,
    empty, loaded and as the sweeps' slowest draw; the settings' model (0.4 s, 1 s) predicted 2.3-3.1
    times the distance it stops in. Flat ground only (:func:`~wl_drake.sim.builder.stopping_settings`)."""
    mass = settings.highfidelity.mass
    heaviest = mass.operating_mass + mass.rotating_mass + heaviest_payload_kg(settings)
    ratio = max(1.0, heaviest / settings.speed_controller.mass)
    step = settings.supervisor.prediction_step_s
    reaction = Ts + settings.highfidelity.drivetrain.brake_time_constant
    return reaction, max(ratio / settings.speed_controller.kp, 2.0 * step)


KINEMATIC = PlantSpec(factory=_kinematic, label="kinematic", has_payload=False, stopping=_kinematic_stopping)
"""Eq. 1 driven by a point mass; no disturbance by default, so no estimator."""
HIGHFIDELITY = PlantSpec(
    factory=_highfidelity,
    label="high-fidelity",
    identified_model=_DATA / "highfidelity_model.json",
    estimator="kf",
    stopping=_highfidelity_stopping,
)
MULTIBODY = PlantSpec(
    factory=_multibody,
    label="multibody",
    identified_model=_DATA / "multibody_model.json",
    estimator="kf",
    replay=_multibody_replay,
)
