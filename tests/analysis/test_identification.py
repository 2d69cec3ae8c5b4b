"""System identification (wl_drake.analysis.identification): fit, held-out prediction, repeatability,
the shipped model, and the physics of the kinematic plant's speed loop.

Two identifications (one per plant, ~5 s and ~3 s) are shared by the module; the repeatability test
runs a second high-fidelity one and the command-line test a second kinematic one.
"""

import json
import math

import numpy as np
import pytest
from scipy.signal import lti, step

from wl_drake.analysis import (
    PAYLOAD_STATES,
    ArticulationModel,
    IdentifiedModel,
    SpeedLoopModel,
    articulation_response,
    fit_quality,
    load_model,
    model_json,
    predict,
    run_identification,
    save_model,
    shipped_model,
    speed_response,
    variance_explained,
)
from wl_drake.cli import main
from wl_drake.control import SpeedControllerParams
from wl_drake.plants import HighFidelityParams
from wl_drake.site import ConfigError, default_scenario_path, load_scenario

pytestmark = pytest.mark.unit

VEHICLE = load_scenario(default_scenario_path()).vehicle


@pytest.fixture(scope="module")
def highfidelity():
    return run_identification("highfidelity", VEHICLE, seed=0)


@pytest.fixture(scope="module")
def kinematic():
    return run_identification("kinematic", VEHICLE, seed=0)


def test_model_simulation_is_exact_for_a_step():
    """The first-order-hold discretisation is exact: a step (from steady state at 0) against the
    closed-form responses of the second-order loop with dead time and of the first-order servo."""
    t = np.arange(0.0, 10.0 + 1e-9, 0.01)
    u = np.where(t >= 1.0, 1.5, 0.0)
    u[100] = 0.0  # the command ramps over the sample after t = 1.0 s (first-order hold): start at t = 1.01
    speed = SpeedLoopModel(gain=1.2, natural_frequency=2.0, damping=0.5, dead_time=0.3)
    # The ramp over one sample from t0 = 1.0 is the average of steps over [1.0, 1.01]; its mid-point
    # step at 1.005 is exact to O(dt^2) = 1e-4 of the step.
    tau = np.clip(t - 1.0 - 0.005 - speed.dead_time, 0.0, None)
    wd = speed.natural_frequency * math.sqrt(1 - speed.damping**2)
    phase = math.acos(speed.damping)
    closed = (
        1.2
        * 1.5
        * (
            1
            - np.exp(-speed.damping * speed.natural_frequency * tau)
            * np.sin(wd * tau + phase)
            / math.sqrt(1 - speed.damping**2)
        )
    )
    assert np.max(np.abs(speed_response(speed, t, u) - closed)) < 1e-3
    servo = ArticulationModel(time_constant=0.2, rate_limit=1.0)  # the limit clips 1.5 to 1.0
    tau = np.clip(t - 1.005, 0.0, None)
    assert np.max(np.abs(articulation_response(servo, t, u) - (1 - np.exp(-tau / 0.2)))) < 1e-3


@pytest.mark.parametrize("state", PAYLOAD_STATES)
def test_model_predicts_a_held_out_step_response(highfidelity, state):
    """The fitted model predicts the plant's response to the held-out steps (0 -> 1.2 -> 2.0 -> 0.5 -> 1.4 m/s;
    articulation-rate pulses of +-0.35 and +-0.1 rad/s), which the fit never saw.

    Tolerances (measured on seed 0: variance explained 0.990 / 0.990, RMS 0.063 / 0.065 m/s, largest error
    0.30 / 0.27 m/s, error at the end of each step <= 0.09 m/s): a linear model cannot follow the plant's brake, which
    is faster than its drive (brake lag 0.15 s against 0.5 s), so the largest miss, on the 2.0 -> 0.5 m/s
    step, is allowed 0.4 m/s (20 % of that step); the RMS error 0.1 m/s (5 % of the 2 m/s range) and the
    variance explained 0.97 leave a margin of ~1.5x over the measured values. At the end of each step
    (what the trackers' steady state sees) within 0.12 m/s (6 % of 2 m/s): the plant itself is still
    0.09 m/s above 2.0 m/s at the end of that step, the rolling-resistance field of the ground varying
    along the path faster than the PI's slow pole (~0.1 1/s) removes it, which no model of ``v_ref``
    alone can predict. The articulation servo is a first-order lag behind
    a flow limit in the plant too, so its error is allowed only 0.01 rad/s RMS (3 % of the 0.3 rad/s limit).
    """
    model = highfidelity.model.state(state == "loaded")
    run = highfidelity.test_runs[state]
    speed, rate = predict(model, run.signal.time, run.signal.v_ref, run.signal.rate_cmd)
    assert variance_explained(run.speed, speed) >= 0.97
    assert np.sqrt(np.mean((speed - run.speed) ** 2)) <= 0.1
    assert np.max(np.abs(speed - run.speed)) <= 0.4
    settled = [round(t / 0.01) - 1 for t in (7.0, 13.0, 19.0, 24.0 + 0.01)]
    assert np.max(np.abs(speed[settled] - run.speed[settled])) <= 0.12
    assert np.sqrt(np.mean((rate - run.articulation_rate) ** 2)) <= 0.01
    # The stored quality is this measurement.
    quality = fit_quality(model, run)
    assert quality.speed_variance_explained == pytest.approx(model.quality.speed_variance_explained, abs=1e-5)


def test_highfidelity_fit_recovers_the_servo_and_the_payload(highfidelity):
    """Physics: the plant's articulation is a first-order lag (0.2 s) behind a flow limit (0.3 rad/s), which
    the fit recovers within 5 % (measured: 0.2 %); the payload (6 t on ~21.5 t) slows the speed loop, whose
    gains do not know it: a lower natural frequency loaded than empty."""
    steering = HighFidelityParams().steering
    for state in (highfidelity.model.empty, highfidelity.model.loaded):
        assert state.articulation.time_constant == pytest.approx(steering.time_constant, rel=0.05)
        assert state.articulation.rate_limit == pytest.approx(steering.max_rate, rel=0.05)
        assert state.speed.gain == pytest.approx(1.0, abs=0.03)  # the PI integrator: no steady error
    assert highfidelity.model.loaded.speed.natural_frequency < 0.95 * highfidelity.model.empty.speed.natural_frequency


def test_kinematic_speed_loop_is_its_design(kinematic):
    """Physics: the kinematic plant's speed loop is the PI controller (K_p = 2 1/s, K_i = 0.2 1/s^2) on a
    point mass whose mass and resistance the feed-forward matches, so V/V_ref = (K_p s + K_i) / (s^2 + K_p s
    + K_i): poles -1.89 and -0.11, a first-order-like response (time constant ~1/K_p = 0.5 s) and a slow
    6 % overshoot from the zero at -0.1. The fit has no zero: it must find the 0.5 s time constant within
    20 % (the slow mode it cannot represent pulls it; measured 0.48 s), no dead time (< 0.02 s, two
    samples), and its step response must stay within 0.08 of the design's per unit step (the slow mode's
    6 % plus its fit; measured ~0.05). The articulation is ideal (eq. 1): the servo's time constant below
    0.02 s (the rate is a finite difference of the angle) and no limit below the largest command (0.45 rad/s).
    """
    params = SpeedControllerParams()
    for state in (kinematic.model.empty, kinematic.model.loaded):
        slow, fast = state.speed.time_constants()
        assert slow == pytest.approx(1.0 / params.kp, rel=0.2)
        assert fast < 0.1 * slow
        assert state.speed.dead_time < 0.02
        t = np.arange(0.0, 20.0 + 1e-9, 0.01)
        _, design = step(lti([params.kp, params.ki], [1.0, params.kp, params.ki]), T=t)
        fitted = speed_response(state.speed, t, np.where(t > 0.0, 1.0, 0.0))
        assert np.max(np.abs(fitted - design)) <= 0.08
        assert state.articulation.time_constant < 0.02
        assert state.articulation.rate_limit >= 0.44


def test_identification_is_repeatable_for_a_seed(highfidelity, tmp_path):
    """Two identifications with one seed write the same model.json, byte for byte."""
    again = run_identification("highfidelity", VEHICLE, seed=0).model
    assert model_json(again) == model_json(highfidelity.model)
    first, second = save_model(highfidelity.model, tmp_path / "a.json"), save_model(again, tmp_path / "b.json")
    assert first.read_bytes() == second.read_bytes()


def test_shipped_model_matches_a_reidentification(highfidelity):
    """The shipped model (wl_drake/control/data/highfidelity_model.json) is the default plant's.

    On one machine a re-identification is bit-identical; the tolerances allow other platforms, BLAS and
    Drake integrator releases: 2 % on every fitted number (a 2 % change of w_n or zeta moves the
    predicted step response by ~1 cm/s, below the fit's own error; a larger change means the plant or the
    speed controller changed, and the file is to be regenerated on purpose with
    `wl-drake identify --plant highfidelity --out DIR`), 0.01 s on the dead time (a sample) and 0.005
    on the variance explained.
    """
    shipped = shipped_model()
    assert (shipped.plant, shipped.seed) == ("highfidelity", 0)
    for name in PAYLOAD_STATES:
        ours, theirs = getattr(highfidelity.model, name), getattr(shipped, name)
        for field in ("gain", "natural_frequency", "damping"):
            assert getattr(ours.speed, field) == pytest.approx(getattr(theirs.speed, field), rel=0.02), field
        assert ours.speed.dead_time == pytest.approx(theirs.speed.dead_time, abs=0.01)
        assert ours.articulation.time_constant == pytest.approx(theirs.articulation.time_constant, rel=0.02)
        assert ours.articulation.rate_limit == pytest.approx(theirs.articulation.rate_limit, rel=0.02)
        assert ours.quality.speed_variance_explained == pytest.approx(
            theirs.quality.speed_variance_explained, abs=0.005
        )


def test_model_json_round_trips_through_the_strict_loader(highfidelity, tmp_path):
    path = save_model(highfidelity.model, tmp_path / "model.json")
    assert model_json(load_model(path)) == model_json(highfidelity.model)
    doc = json.loads(path.read_text())
    doc["empty"]["speed"]["damping"] = -0.5
    path.write_text(json.dumps(doc))
    with pytest.raises(ConfigError, match=r"empty\.speed\.damping"):
        load_model(path)
    doc["empty"]["speed"]["dampng"] = doc["empty"]["speed"].pop("damping")
    path.write_text(json.dumps(doc))
    with pytest.raises(ConfigError, match="did you mean 'damping'"):
        load_model(path)
    empty = tmp_path / "empty.json"
    empty.write_text("{}")
    assert isinstance(load_model(empty), IdentifiedModel)  # every field has a default


def test_cli_identify_writes_the_model_and_the_figure(tmp_path, capsys):
    out = tmp_path / "ident"
    assert main(["identify", "--plant", "kinematic", "--out", str(out), "--quiet"]) == 0
    captured = capsys.readouterr()
    assert "identified model of the kinematic plant (seed 0)" in captured.out
    assert "variance explained" in captured.out
    assert captured.err == ""
    assert {p.name for p in out.iterdir()} == {"model.json", "identification.png", "manifest.json"}
    assert load_model(out / "model.json").plant == "kinematic"


def test_cli_identify_refuses_a_bad_settings_file(tmp_path, capsys):
    bad = tmp_path / "settings.yaml"
    bad.write_text("speed_controller:\n  kp: -1\n")
    assert main(["identify", "--plant", "kinematic", "--settings", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("wl-drake: error:") and "speed_controller.kp" in err and "\n" not in err


@pytest.mark.slow  # 20-40 s: four experiments on the multibody plant
def test_shipped_multibody_model_matches_a_reidentification():
    """The multibody plant's shipped prediction model (control/data/multibody_model.json), with the
    tolerances of the high-fidelity test above."""
    from wl_drake.control import load_model
    from wl_drake.control.prediction_model import MULTIBODY_MODEL

    fresh = run_identification("multibody", VEHICLE, seed=0).model
    shipped = load_model(MULTIBODY_MODEL)
    assert (shipped.plant, shipped.seed) == ("multibody", 0)
    for name in PAYLOAD_STATES:
        ours, theirs = getattr(fresh, name), getattr(shipped, name)
        for field in ("gain", "natural_frequency", "damping"):
            assert getattr(ours.speed, field) == pytest.approx(getattr(theirs.speed, field), rel=0.02), field
        assert ours.articulation.time_constant == pytest.approx(theirs.articulation.time_constant, rel=0.02)
        assert ours.quality.speed_variance_explained > 0.98
