"""The site file's ``ground`` section: a constant slope read by the high-fidelity and the multibody plants.

The section loads (flat by default, bad values refused naming the field), leaves the hash of a site
that does not mention it unchanged (so saved plans of the shipped sites still load), and acts in both
plants: grade resistance along the heading, the cross-slope drift, tilted gravity. A flat site runs
exactly as before. Short runs only (4-5 s simulated).
"""

import copy
import hashlib
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from pydrake.systems.analysis import Simulator

from wl_drake.errors import UserError
from wl_drake.model import VehicleParams
from wl_drake.planning import load_plan
from wl_drake.plants.highfidelity import HighFidelityParams, effective_mass, make_highfidelity_plant
from wl_drake.plants.highfidelity.disturbances import GroundField
from wl_drake.plants.highfidelity.physics import HighFidelityState
from wl_drake.plants.multibody import MultibodyParams, make_multibody_plant
from wl_drake.plants.multibody import system as multibody_system
from wl_drake.plants.multibody.harness import run_open_loop
from wl_drake.plants.multibody.model import gravity_on_slope
from wl_drake.sim import CycleSettings
from wl_drake.sim.builder import make_plant
from wl_drake.site import ScenarioError, describe_scenario, load_scenario, scenario_from_dict
from wl_drake.site.scenario import MAX_SLOPE, Ground

pytestmark = pytest.mark.unit

VEHICLE = VehicleParams()
G = 9.81
EMPTY = -1e3
"""``payload_until_s`` with the payload dumped before the start."""
UPHILL, DOWNHILL, FLAT = (0.05, 0.0), (-0.05, 0.0), (0.0, 0.0)
"""Slopes along the site's x axis, the machine's heading at theta = 0."""
PUSH = 20_000.0
"""Constant traction command (N): about twice the rolling resistance of the empty machine, so that it
climbs a 5 % grade slowly."""
_SPEED = HighFidelityState.get_fields().index("speed")


def _site(tmp_path, ground=None, name="site.yaml"):
    data = load_scenario().to_dict()
    del data["ground"]
    if ground is not None:
        data["ground"] = ground
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


# -- the site file ----------------------------------------------------------------------------------


def test_the_shipped_sites_are_flat_and_the_section_is_optional(tmp_path):
    for name in ("default", "quarry"):
        assert load_scenario(name).ground == Ground() and load_scenario(name).ground.is_flat()
    assert load_scenario(_site(tmp_path)).ground == Ground()
    assert "ground:" not in describe_scenario(load_scenario())


def test_the_section_loads_and_is_described(tmp_path):
    scenario = load_scenario(_site(tmp_path, {"slope_x": 0.05, "slope_y": -0.02}))
    assert scenario.ground == Ground(slope_x=0.05, slope_y=-0.02)
    assert scenario.ground.gradient() == (0.05, -0.02)
    line = [row for row in describe_scenario(scenario).splitlines() if row.startswith("ground:")]
    assert line == ["ground:          slope_x 5 %, slope_y -2 % (steepest 5.39 %, 3.08 deg)"]
    assert load_scenario(_site(tmp_path, {"slope_y": 0.1})).ground == Ground(slope_y=0.1)  # each field optional
    edge = load_scenario(_site(tmp_path, {"slope_x": -MAX_SLOPE, "slope_y": MAX_SLOPE}))
    assert edge.ground.gradient() == (-0.3, 0.3)


@pytest.mark.parametrize(
    "ground, where, problem",
    [
        ({"slope_x": 0.31}, "ground.slope_x", "must be in [-0.3, 0.3], got 0.31"),
        ({"slope_y": -1.0}, "ground.slope_y", "must be in [-0.3, 0.3], got -1.0"),
        ({"slope_x": "5 %"}, "ground.slope_x", "expected a number, got string '5 %'"),
        ({"slope_x": True}, "ground.slope_x", "expected a number, got boolean true"),
        ({"slope_x": float("nan")}, "ground.slope_x", "expected a finite number"),
        ({"slope_x": [0.1]}, "ground.slope_x", "expected a number"),
        ({"slope_z": 0.1}, "ground.slope_z", "unknown field; did you mean 'slope_y'?"),
        ({"grade": 0.1}, "ground.grade", "unknown field; allowed: slope_x, slope_y"),
        (0.05, "ground", "expected a mapping, got float 0.05"),
    ],
)
def test_bad_ground_values_are_refused_naming_the_field(tmp_path, ground, where, problem):
    path = _site(tmp_path, ground)
    with pytest.raises(ScenarioError) as e:
        load_scenario(path)
    assert str(e.value).startswith(f"{path}: {where}: ")
    assert problem in str(e.value)


# -- the hash: a flat ground is no content ----------------------------------------------------------


def _hash_without_ground(scenario) -> str:
    """The hash as computed before the ground section existed: the same canonical JSON, no ``ground``
    (nor a default ``outline_safety_distance``, which came later and is left out in the same way, nor
    ``work_cycle`` and ``truck_placement``, which are never in the hash)."""
    content = scenario.to_dict()
    del content["ground"], content["truck_placement"], content["work_cycle"], content["outline_safety_distance"]
    return hashlib.sha256(json.dumps(content, sort_keys=True, separators=(",", ":")).encode("utf-8")).hexdigest()


@pytest.mark.parametrize("name", ["default", "quarry"])
def test_a_site_without_the_section_keeps_its_hash(tmp_path, name):
    scenario = load_scenario(name)
    assert scenario.sha256() == _hash_without_ground(scenario)
    data = scenario.to_dict()
    for flat in ({"slope_x": 0.0, "slope_y": 0.0}, {"slope_x": -0.0}, {}):
        assert scenario_from_dict({**data, "ground": flat}).sha256() == scenario.sha256()
    sloped = scenario_from_dict({**data, "ground": {"slope_x": 0.02}})
    assert sloped.sha256() != scenario.sha256()
    assert scenario_from_dict(sloped.to_dict()) == sloped  # round trip, ground included


def test_a_plan_of_the_shipped_site_loads_on_it_and_on_its_explicitly_flat_twin(default_plan_file, tmp_path):
    assert load_plan(default_plan_file, load_scenario()).scenario == "default"
    data = load_scenario().to_dict()
    explicit = tmp_path / "default_flat.json"
    explicit.write_text(json.dumps({**data, "ground": {"slope_x": 0, "slope_y": 0}}))
    load_plan(default_plan_file, load_scenario(explicit))
    sloped = tmp_path / "default_sloped.json"
    sloped.write_text(json.dumps({**data, "ground": {"slope_x": 0.05}}))
    with pytest.raises(UserError, match="plan again"):  # another site's content: the hash tells
        load_plan(default_plan_file, load_scenario(sloped))


# -- high-fidelity plant -----------------------------------------------------------------------------


def _hf_context(slope, params=None, *, theta=0.0, speed=0.0, command=PUSH):
    plant = make_highfidelity_plant(VEHICLE, params, payload_until_s=EMPTY, site_slope=slope)
    context = plant.CreateDefaultContext()
    plant.GetInputPort("traction_cmd").FixValue(context, [command])
    plant.GetInputPort("articulation_rate_cmd").FixValue(context, [0.0])
    plant.set_initial_state(context, [0.0, 0.0, theta, 0.0], speed)
    return plant, context


def _hf_run(slope, params=None, *, duration=5.0, theta=0.0, command=PUSH) -> np.ndarray:
    """The state after ``duration`` s of a constant ``command`` from rest."""
    plant, context = _hf_context(slope, params, theta=theta, command=command)
    Simulator(plant, context).AdvanceTo(duration)
    return context.get_continuous_state_vector().CopyToVector()


@pytest.mark.parametrize("theta", [0.0, 0.7, -2.5])
@pytest.mark.parametrize("slope", [UPHILL, (0.05, -0.02), (-0.3, 0.3)])
def test_grade_force_is_the_weight_times_the_slope_along_the_heading(slope, theta):
    """Eq. (H8): M v' gains F_g = -m g S . e(theta) for the straight machine (lambda = 1)."""
    params = HighFidelityParams(disturbances=False)
    rates = {}
    for s in (FLAT, slope):
        plant, context = _hf_context(s, params, theta=theta, speed=1.0, command=0.0)
        rates[s] = plant.EvalTimeDerivatives(context).CopyToVector()[_SPEED]
        weight = sum(plant.normal_loads(0.0))
    M = effective_mass(0.0, 0.0, params.mass, VEHICLE)
    along = slope[0] * math.cos(theta) + slope[1] * math.sin(theta)
    assert weight == pytest.approx(G * params.mass.operating_mass)
    assert rates[slope] - rates[FLAT] == pytest.approx(-weight * along / M, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("disturbances", [False, True])
def test_highfidelity_is_slower_uphill_and_faster_downhill(disturbances):
    params = HighFidelityParams(disturbances=disturbances)
    flat, up, down = (_hf_run(s, params) for s in (FLAT, UPHILL, DOWNHILL))
    assert up[0] < 0.2 * flat[0] and down[0] > 1.8 * flat[0]  # distance covered in 5 s
    assert up[_SPEED] < flat[_SPEED] < down[_SPEED]
    # The heading turned by pi: the same slope is downhill now.
    turned = _hf_run(UPHILL, params, theta=math.pi)
    assert -turned[0] == pytest.approx(down[0], rel=0.02 if disturbances else 1e-6)


def test_highfidelity_cross_slope_drifts_downhill_without_disturbances():
    params = HighFidelityParams(disturbances=False)
    flat, cross = _hf_run(FLAT, params), _hf_run((0.0, 0.05), params)
    assert flat[1] == 0.0  # flat and undisturbed: a straight line (eq. 1)
    assert cross[1] < -0.02  # rising towards +y: the machine slips towards -y
    assert cross[0] == pytest.approx(flat[0], rel=1e-3)  # no grade along the heading


def _run_default_without_slope(params) -> np.ndarray:
    plant = make_highfidelity_plant(VEHICLE, params, payload_until_s=EMPTY)
    context = plant.CreateDefaultContext()
    plant.GetInputPort("traction_cmd").FixValue(context, [PUSH])
    plant.GetInputPort("articulation_rate_cmd").FixValue(context, [0.0])
    plant.set_initial_state(context, [0.0, 0.0, 0.0, 0.0])
    Simulator(plant, context).AdvanceTo(4.0)
    return context.get_continuous_state_vector().CopyToVector()


def test_a_flat_site_is_the_plant_of_before_bit_for_bit():
    """``site_slope`` (0, 0), spelled in any way, is the factory's default and takes no branch of its own;
    the seeded gradient is today's sum, term by term, and the site slope adds to it."""
    params = HighFidelityParams(measurement_noise=True)
    default = _run_default_without_slope(params)
    for flat in (FLAT, (-0.0, 0.0), (0, 0)):
        assert _hf_run(flat, params, duration=4.0).tobytes() == default.tobytes()
    seeded = GroundField(params.ground, 7)
    sloped = GroundField(params.ground, 7, (0.05, -0.02))
    for point in ((0.0, 0.0), (13.2, -4.1)):
        gx, gy = seeded.mean_gradient
        for kx, ky, phase, ax, ay in seeded.modes:
            c = math.cos(kx * point[0] + ky * point[1] + phase)
            gx, gy = gx + ax * c, gy + ay * c
        assert seeded.gradient(*point) == (gx, gy)
        assert sloped.gradient(*point) == pytest.approx((gx + 0.05, gy - 0.02), abs=1e-15)
        assert sloped.gradient(*point, seeded=False) == (0.05, -0.02)
    assert sloped.mean_gradient == seeded.mean_gradient  # the seeded drift stays a plant disturbance
    assert not seeded.sloped and sloped.sloped


@pytest.mark.parametrize("slope, field", [((0.31, 0.0), "site_slope.slope_x"), ((0.0, math.inf), "site_slope.slope_y")])
def test_bad_site_slope_is_refused_by_both_factories(slope, field):
    with pytest.raises(ValueError, match=field):
        make_highfidelity_plant(VEHICLE, payload_until_s=0.0, site_slope=slope)
    with pytest.raises(ValueError, match=field):
        make_multibody_plant(VEHICLE, payload_until_s=0.0, site_slope=slope)


# -- multibody plant ---------------------------------------------------------------------------------


@pytest.mark.parametrize("slope", [UPHILL, (0.0, -0.1), (0.05, -0.02), (-0.3, 0.3)])
def test_tilted_gravity_has_magnitude_g_and_the_slope_component(slope):
    plant = make_multibody_plant(VEHICLE, payload_until_s=0.0, site_slope=slope)
    g = plant.model.plant.gravity_field().gravity_vector()
    assert np.linalg.norm(g) == pytest.approx(G, rel=1e-12)
    s_x, s_y = slope
    # The plane's frame built independently: e1 over the site's x axis, e3 the normal.
    n = np.array([-s_x, -s_y, 1.0]) / math.sqrt(1.0 + s_x**2 + s_y**2)
    e1 = np.array([1.0, 0.0, s_x]) / math.sqrt(1.0 + s_x**2)
    e2 = np.cross(n, e1)
    assert np.allclose(g, -G * np.array([e1[2], e2[2], n[2]]), atol=1e-12)
    assert g[0] == pytest.approx(-G * s_x / math.sqrt(1.0 + s_x**2), abs=1e-12)
    if s_x == 0.0:
        assert g[1] == pytest.approx(-G * s_y / math.sqrt(1.0 + s_y**2), abs=1e-12)
    assert g[2] == pytest.approx(-G / math.sqrt(1.0 + s_x**2 + s_y**2))


def test_flat_gravity_is_exactly_the_old_vector():
    assert gravity_on_slope(FLAT).tobytes() == np.array([0.0, 0.0, -G]).tobytes()
    plant = make_multibody_plant(VEHICLE, payload_until_s=0.0)
    assert plant.site_slope == FLAT
    assert plant.model.plant.gravity_field().gravity_vector().tobytes() == np.array([0.0, 0.0, -G]).tobytes()


def _mb_final(slope, **params):
    plant = make_multibody_plant(VEHICLE, MultibodyParams(**params), payload_until_s=EMPTY, site_slope=slope)
    log = run_open_loop(plant, times=[0.0], commands=[[PUSH, 0.0]], duration=4.0, log_period=0.05)
    return log.signals["true_state"][-1], log.signals["true_speed"][-1, 0]


@pytest.mark.parametrize("tyres", ["tyre", "contact"])
def test_multibody_is_slower_uphill_and_faster_downhill_as_the_highfidelity_plant(tyres):
    """4 s of a constant push from rest. The undisturbed high-fidelity plant's speeds agree within 3 %
    (measured 1 %: 1.548 / 0.127 / 3.272 m/s against 1.562 / 0.128 / 3.298 m/s, tyre mode)."""
    finals = {s: _mb_final(s, tyres=tyres) for s in (FLAT, UPHILL, DOWNHILL)}
    (x_flat, v_flat), (x_up, v_up), (x_down, v_down) = (finals[s] for s in (FLAT, UPHILL, DOWNHILL))
    assert x_up[0] < 0.2 * x_flat[0] and x_down[0] > 1.8 * x_flat[0]
    assert v_up < v_flat < v_down
    hf = HighFidelityParams(disturbances=False)
    for s, (_, v) in finals.items():
        assert v == pytest.approx(_hf_run(s, hf, duration=4.0)[_SPEED], rel=0.03), s


def test_multibody_on_a_flat_site_runs_as_the_default_plant():
    assert all(np.array_equal(a, b) for a, b in zip(_mb_final(FLAT), _mb_final((0.0, -0.0))))


def test_hydroelastic_sinks_are_settled_on_flat_ground_whatever_the_slope(monkeypatch):
    """The settling run of a sloped plant is a flat twin's: the same sinks, and the machine then runs."""
    params = dict(tyres="contact", contact_model="hydroelastic")
    flat = make_multibody_plant(VEHICLE, MultibodyParams(**params), payload_until_s=EMPTY)
    sloped = make_multibody_plant(VEHICLE, MultibodyParams(**params), payload_until_s=EMPTY, site_slope=UPHILL)
    monkeypatch.setattr(multibody_system, "_SETTLED_SINKS", {})  # settle afresh, not from another test's cache
    sinks = sloped.rest_sinks(0.0)
    assert all(0.0 < s < 0.1 for s in sinks)
    monkeypatch.setattr(multibody_system, "_SETTLED_SINKS", {})
    assert sinks == flat.rest_sinks(0.0)
    state, speed = _mb_final(UPHILL, **params)
    assert np.all(np.isfinite(state)) and 0.0 < speed < 0.5 * _mb_final(FLAT, **params)[1]


# -- the cycle builder threads the site's ground to the plants --------------------------------------


def test_the_builder_passes_the_site_ground_to_both_plants():
    data = copy.deepcopy(load_scenario().to_dict())
    scenario = scenario_from_dict({**data, "ground": {"slope_x": 0.04, "slope_y": -0.01}})
    plan = SimpleNamespace(half_end=lambda half: 20.0)
    hf = make_plant("highfidelity", scenario, plan, CycleSettings())
    assert hf._ground.site_slope == (0.04, -0.01)
    mb = make_plant("multibody", scenario, plan, CycleSettings())
    assert mb.site_slope == (0.04, -0.01)
    assert mb.model.plant.gravity_field().gravity_vector()[0] == pytest.approx(-G * 0.04 / math.sqrt(1 + 0.04**2))
    # A stand-in without a ground (the cross-check's) is a flat site.
    assert make_plant("highfidelity", SimpleNamespace(vehicle=VEHICLE), plan, CycleSettings())._ground.sloped is False
