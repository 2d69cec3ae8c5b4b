"""Ride metrics and run status (issues 12 and 13): defined once, in wl_drake.analysis.metrics."""

import numpy as np
import pytest

from wl_drake.analysis.metrics import STATUSES, plan_speeds, ride_metrics, run_status
from wl_drake.sim import RunResult

pytestmark = pytest.mark.unit

LOG = 0.05


def _result(t, v_cmd, speed, gdot_cmd=None):
    n = len(t)
    gdot_cmd = np.zeros(n) if gdot_cmd is None else gdot_cmd
    return RunResult(
        t=t,
        x=np.zeros((n, 4)),
        speed=speed,
        u_cmd=np.column_stack([v_cmd, gdot_cmd]),
        x_ref=np.zeros((n, 4)),
        step_times=np.zeros(0),
        step_success=np.zeros(0, bool),
        step_status=[],
        step_injected=np.zeros(0, bool),
        step_t=np.zeros(0),
        step_u=np.zeros((0, 2)),
        wall_time_s=0.0,
        sim_time_s=float(t[-1]),
    )


def test_driving_the_plan_exactly_is_the_plan_s_ride(default_plan):
    """Commanding and driving the plan's own held speeds: variation ratio 1, the plan's direction
    changes (its cusps and the turn between halves: 3 on the default cycle), no overspeed."""
    t = np.arange(0.0, 2 * default_plan.half_duration + 1e-9, LOG)
    v = plan_speeds(default_plan, t)
    m = ride_metrics(_result(t, v, v), default_plan)
    assert m["speed_command_variation_ratio"] == pytest.approx(1.0, rel=1e-12)
    assert m["plan_direction_changes"] == 3
    assert m["speed_sign_changes"] == m["direction_changes"] == 3
    assert m["max_overspeed_m_s"] == 0.0


def test_hunting_counts_and_the_dead_band(default_plan):
    t = np.arange(0.0, 10.0, LOG)
    hunting = 0.3 * np.sign(np.sin(2 * np.pi * 0.5 * t))  # +-0.3 m/s at 0.5 Hz: 9 reversals in 10 s
    within_band = 0.04 * np.sign(np.sin(2 * np.pi * 0.5 * t))  # inside the 0.05 m/s dead band: none
    assert ride_metrics(_result(t, hunting, hunting), default_plan)["speed_sign_changes"] == 9
    assert ride_metrics(_result(t, within_band, within_band), default_plan)["direction_changes"] == 0


def test_jerk_of_a_constant_acceleration_is_zero_and_of_a_step_is_not(default_plan):
    t = np.arange(0.0, 4.0, LOG)
    ramp = 0.5 * t
    assert ride_metrics(_result(t, ramp, ramp), default_plan)["rms_jerk_m_s3"] == pytest.approx(0.0, abs=1e-9)
    step = np.where(t < 2.0, 0.0, 1.0)
    # one unit step at the log rate: second differences of +-1 over dt^2, two of them in K - 2
    expected = np.sqrt(2 / (len(t) - 2)) / LOG**2
    assert ride_metrics(_result(t, step, step), default_plan)["rms_jerk_m_s3"] == pytest.approx(expected)


def test_share_at_the_articulation_rate_bound(default_plan):
    p = default_plan.vehicle_params()
    t = np.arange(0.0, 10.0, LOG)
    gdot = np.where(t < 2.5, p.gdot_max, 0.98 * p.gdot_max)  # a quarter at the bound, the rest below 0.99
    m = ride_metrics(_result(t, np.zeros_like(t), np.zeros_like(t), gdot), default_plan)
    assert m["articulation_rate_limit_share"] == pytest.approx(0.25)


@pytest.mark.parametrize(
    "collisions, diverged, stopped, status",
    [
        (1, True, True, "collided"),
        (0, True, True, "diverged"),
        (0, False, True, "safe_stopped"),
        (0, False, False, "completed"),
        (3, False, False, "collided"),
    ],
)
def test_a_run_has_one_status_in_precedence(collisions, diverged, stopped, status):
    assert run_status(collisions, diverged, stopped) == status
    assert status in STATUSES
