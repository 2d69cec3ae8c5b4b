"""The disturbance estimator and offset-free tracking (issue 12), on the kinematic plant with a known
constant disturbance, along a straight planned segment."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator

from wl_drake.control import DisturbanceEstimator, EstimatorSettings, MpcSettings, SupervisorSettings
from wl_drake.model import ActuatorModel, VehicleParams
from wl_drake.planning import Plan, PlanHalf, driving_direction
from wl_drake.plants import KinematicDisturbance
from wl_drake.sim import CycleSettings, build_loading_cycle
from wl_drake.site import load_scenario

pytestmark = pytest.mark.loop

TS, N, SPEED = 0.2, 100, 1.0
DRIFT = 0.05
"""Lateral drift of the test (m/s): about what the high-fidelity plant's slip gives in a turn."""
YAW_BIAS = 0.01
"""Yaw-rate bias of the test (rad/s)."""


def _straight_plan() -> Plan:
    """Both halves drive straight along +x at SPEED after a 1 m/s^2 ramp, ending with a ramp to rest."""
    halves = []
    for h in range(2):
        v = np.minimum.reduce([np.full(N + 1, SPEED), np.arange(N + 1) * TS, (N - np.arange(N + 1)) * TS])
        v[-1] = 0.0
        x = np.zeros((N + 1, 4))
        x[1:, 0] = np.cumsum(v[:-1] * TS)  # Euler-consistent: x(i+1) = x(i) + Ts v(i)
        x[:, 0] += 100.0 * h
        u = np.column_stack([v, np.zeros(N + 1)])
        halves.append(PlanHalf(f"h{h}", np.arange(N + 1) * TS, x, u, driving_direction(v)))
    return Plan("straight", "", TS, N, {}, halves)


def _run(estimator: str, disturbance: KinematicDisturbance, t_final: float = 18.0):
    """Track the straight half; returns (times, lateral positions of the front axle, estimates, systems)."""
    scenario = load_scenario("default")
    plan = _straight_plan()
    # The straight test path runs through the default site's pile: no supervisor (it would stop there).
    settings = CycleSettings(
        disturbance=disturbance,
        estimator=EstimatorSettings(kind=estimator),
        mpc=MpcSettings(obstacle_rows=False),
        supervisor=SupervisorSettings(enabled=False),
    )
    diagram, systems = build_loading_cycle(scenario, plan, controller="lpv", plant="kinematic", settings=settings)
    sim = Simulator(diagram)
    root = sim.get_mutable_context()
    systems.plant.set_initial_state(systems.plant.GetMyMutableContextFromRoot(root), plan.halves[0].x[0], 0.0)
    sim.Initialize()
    times, ys, estimates = [], [], []
    for t in np.arange(TS, t_final + 1e-9, TS):
        sim.AdvanceTo(t)
        x = systems.plant.GetOutputPort("front_state").Eval(systems.plant.GetMyContextFromRoot(root))
        times.append(t)
        ys.append(x[1])
        if systems.estimator is not None:
            estimates.append(systems.estimator.disturbance(systems.estimator.GetMyContextFromRoot(root)))
    return np.array(times), np.array(ys), np.array(estimates), systems


def test_the_estimator_converges_to_a_constant_disturbance():
    """Lateral drift 0.05 m/s and yaw-rate bias 0.01 rad/s: within 6 s of driving the estimates are
    within 0.005 m/s and 0.002 rad/s of them, and stay there."""
    t, _, est, _ = _run("kf", KinematicDisturbance(lateral_drift=DRIFT, heading_rate_bias=YAW_BIAS))
    late = t >= 8.0  # the ramp ends at 1 s; 6 s after the disturbance is first seen at speed
    assert np.all(np.abs(est[late, 0] - DRIFT) < 0.005), est[late, 0]
    assert np.all(np.abs(est[late, 1] - YAW_BIAS) < 0.002), est[late, 1]
    assert np.all(np.abs(est[late, 2]) < 0.02)  # no speed bias was injected


def test_no_disturbance_estimates_none():
    """Without a disturbance: no lateral drift or yaw bias is estimated. While the speed ramps, the speed
    term takes up the Euler step's error (0.5 a Ts^2 per step, which the trackers' eq. 3 shares);
    at steady speed it is gone."""
    t, y, est, _ = _run("kf", KinematicDisturbance())
    assert np.all(np.abs(est[:, :2]) < 1e-9)
    assert np.all(np.abs(est[t >= 8.0, 2]) < 0.01), est[t >= 8.0, 2]
    assert np.all(np.abs(y) < 1e-6)


def test_constant_drift_leaves_no_steady_error_with_the_estimator_and_does_without():
    """On the straight segment, from 12 s to 18 s (steady driving at 1 m/s): with the filter the
    lateral error of the tracked point is below 5 mm; without it the tracker settles at a steady
    offset above 1 cm.

    Driving forward the trackers track the front axle (paper Sec. 3.2). Under a lateral drift the
    machine must crab (heading -d_lat / v), and a crabbing rigid machine cannot hold both axles on
    one straight line: the rear axle sits (L_r + L_f) d_lat / v beside it."""
    drift = KinematicDisturbance(lateral_drift=DRIFT)
    t, y_kf, _, _ = _run("kf", drift)
    _, y_none, _, systems = _run("none", drift)
    assert systems.estimator is None
    steady = (t >= 12.0) & (t <= 18.0)
    assert np.abs(y_kf[steady]).max() < 0.005, np.abs(y_kf[steady]).max()
    assert np.abs(y_none[steady]).min() > 0.01, np.abs(y_none[steady]).min()


@pytest.mark.parametrize("name", ["lag", "identified"])
def test_estimator_ports_and_no_feedthrough_from_nothing(name):
    """Ports named as the builder connects them; the estimate has the actuator states then the three
    disturbances."""
    from wl_drake.control import shipped_model

    p = VehicleParams()
    model = (
        (ActuatorModel.lag(0.5, TS),) * 2
        if name == "lag"
        else tuple(ActuatorModel.identified(shipped_model().state(loaded), TS) for loaded in (True, False))
    )
    est = DisturbanceEstimator(model, p, TS, 20.0)
    assert [est.get_input_port(i).get_name() for i in range(est.num_input_ports())] == [
        "state",
        "speed",
        "u_cmd",
        "plan",
    ]
    assert est.GetOutputPort("estimate").size() == model[0].m + 3


def test_estimator_settings_are_validated():
    with pytest.raises(ValueError, match="kind"):
        EstimatorSettings(kind="ekf").validate()
    with pytest.raises(ValueError, match="measurement_std"):
        EstimatorSettings(measurement_std=[0.02, 0.02, 0.0, 0.005, 0.05]).validate()


@pytest.mark.parametrize(
    "value,message",
    [
        ("foo", "--prediction-model: must be one of auto, lag, none, identified or a path to a model.json, got 'foo'"),
        ("{tmp}/missing.json", "missing.json: identified model not found"),
        ("{tmp}/bad.json", "empty.speed.damping: must be > 0, got -1.0"),
        ("{plan}", "plan.json: not an identified model (`wl-drake identify`'s model.json): it has none of"),
    ],
)
def test_cli_refuses_a_bad_prediction_model(value, message, tmp_path, default_plan_file, capsys):
    from wl_drake.cli import main

    (tmp_path / "bad.json").write_text('{"empty": {"speed": {"damping": -1}}}')
    code = main(
        [
            "run",
            "--plan",
            default_plan_file,
            "--prediction-model",
            value.format(tmp=tmp_path, plan=default_plan_file),
            "--out",
            str(tmp_path / "out"),
            "--quiet",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and "Traceback" not in err


def test_cli_runs_with_a_model_json_of_identify(tmp_path, default_plan_file, capsys):
    """A model.json written by identify is a prediction model (here the shipped one, copied)."""
    from wl_drake.cli import main
    from wl_drake.control import SHIPPED_MODEL

    model = tmp_path / "model.json"
    model.write_text(SHIPPED_MODEL.read_text())
    out = tmp_path / "out"
    assert (
        main(
            [
                "run",
                "--plan",
                default_plan_file,
                "--prediction-model",
                str(model),
                "--estimator",
                "kf",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    import json

    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["prediction_model"] == str(model)
    assert metrics["estimator"] == "kf" and metrics["weights"] == "smooth"
    assert metrics["mean_abs_tracking_error_m"] < 0.2


def test_the_filter_predicts_a_return_to_the_pile_with_the_empty_model():
    """A return after a cycle is half 0 of its own plan and is driven empty: the filter's model is the
    empty one there, the loaded one on a cycle's haul (the plan in force on the ``plan`` port)."""
    from dataclasses import replace

    from wl_drake.planning import HALF_NAMES, RETURN_NAME

    loaded, empty = ActuatorModel.lag(0.5, TS), ActuatorModel.lag(0.2, TS)
    est = DisturbanceEstimator((loaded, empty), VehicleParams(), TS, 20.0)
    cycle = _straight_plan()
    cycle = replace(cycle, halves=[replace(h, name=n) for h, n in zip(cycle.halves, HALF_NAMES)])
    ctx = est.CreateDefaultContext()
    for plan, t, model in [
        (cycle, 1.0, loaded),
        (cycle, N * TS + 1.0, empty),
        (replace(cycle, halves=[replace(cycle.halves[0], name=RETURN_NAME)]), 1.0, empty),
    ]:
        est.GetInputPort("plan").FixValue(ctx, AbstractValue.Make(plan))
        ctx.SetTime(t)
        assert est._model(ctx) is model
