"""The replanning policy alone, without a Context (issue 24): when it replans, what it hands the replan,
and that deciding changes nothing (the cases of tests/control/test_replanner.py, on the pure functions)."""

import copy
import math

import numpy as np
import pytest

import wl_drake.control.replan_policy as policy_module
from wl_drake.control import Measurement, ReplanPolicy, ReplanSettings, SourceState, replan
from wl_drake.control.preview import locate
from wl_drake.control.replan_policy import after_decision, carried_forward, swap_due
from wl_drake.planning import ReplanResult, cusp_indices

pytestmark = pytest.mark.unit


@pytest.fixture()
def src(default_scenario, default_plan):
    return SourceState(default_plan, [(default_plan.t0, default_plan)], scenario=default_scenario)


def _on_plan(plan, t, offset=0.0, u=(0.5, 0.0), stopped=None):
    """A measurement at the plan's knot of time ``t``, ``offset`` (m) to the left of its heading."""
    half, k = locate(plan, t)
    x = np.array(plan.halves[half].x[k], float)
    x[:2] += offset * np.array([-math.sin(x[2]), math.cos(x[2])])
    return Measurement(x, 0.5, np.asarray(u, float), stopped)


def _decision_time(plan, k):
    """The update half a period after the tracker's step at knot k of the first half."""
    return plan.t0 + (k + 0.5) * plan.Ts


def test_deviation_above_the_threshold_replans_below_it_does_not(src, default_plan, default_scenario):
    policy = ReplanPolicy(ReplanSettings(policy="deviation", deviation_m=0.3))
    t = _decision_time(default_plan, 20)
    assert not policy.decide(src, _on_plan(default_plan, t, 0.2), t).replans
    m = _on_plan(default_plan, t, 0.4)
    d = policy.decide(src, m, t)
    assert d.replans and d.trigger == "deviation" and d.last_deviation_t == t
    # the swap: the first knot at or after t + latency, the measurement carried forward to it
    assert d.t_swap == pytest.approx(default_plan.Ts * 23, abs=1e-12) and (d.half, d.knot) == (0, 23)
    np.testing.assert_allclose(d.x_swap, carried_forward(m.x, m.v, m.u, d.t_swap - t, default_scenario.vehicle))
    np.testing.assert_array_equal(d.u_swap, m.u)
    assert not d.immediate


def test_deciding_changes_nothing(src, default_plan):
    before = copy.deepcopy(src)
    policy = ReplanPolicy(ReplanSettings(policy="deviation"))
    t = _decision_time(default_plan, 20)
    m = _on_plan(default_plan, t, 1.0, stopped=True)
    x = m.x.copy()
    policy.decide(src, m, t)
    assert src.stop_handled == before.stop_handled and src.last_deviation_t == before.last_deviation_t
    assert src.log == [] and src.pending is None and src.revision == 0 and src.plan is default_plan
    np.testing.assert_array_equal(m.x, x)


def test_deviation_replans_are_spaced_by_the_interval(src, default_plan):
    policy = ReplanPolicy(ReplanSettings(policy="deviation", min_interval_s=2.0))
    t = _decision_time(default_plan, 20)
    recent = SourceState(**{**src.__dict__, "last_deviation_t": t - 1.9})
    assert not policy.decide(recent, _on_plan(default_plan, t, 1.0), t).trigger
    earlier = SourceState(**{**src.__dict__, "last_deviation_t": t - 2.1})
    assert policy.decide(earlier, _on_plan(default_plan, t, 1.0), t).replans


def test_no_replan_near_the_end_of_a_half_but_the_trigger_is_remembered(src, default_plan):
    s = ReplanSettings(policy="deviation", min_knots_left=5)
    policy = ReplanPolicy(s)
    N = default_plan.halves[0].N
    t = _decision_time(default_plan, N - 8)  # swap at N - 5: still allowed
    assert policy.decide(src, _on_plan(default_plan, t, 1.0), t).knot == N - 5
    t = _decision_time(default_plan, N - 7)  # swap at N - 4: too close
    d = policy.decide(src, _on_plan(default_plan, t, 1.0), t)
    assert d.trigger == "deviation" and not d.replans and d.last_deviation_t == t


def test_no_deviation_replan_long_past_the_plans_end(src, default_plan):
    """A shift's machine that waits for its next cycle's plan (planned from where a safe stop left it) is
    still under the last plan, long past its end: no trigger there (the window beside the knot was empty
    and the decision raised, 2026-12-24)."""
    policy = ReplanPolicy(ReplanSettings(policy="deviation"))
    t = default_plan.end_time + 3.0
    x = np.array(default_plan.halves[1].x[-1], float) + [4.0, 0.0, 0.0, 0.0]  # 4 m from where it ends
    d = policy.decide(src, Measurement(x, 0.0, np.zeros(2), None), t)
    assert not d.trigger and not d.replans


def test_no_decision_while_a_swap_is_pending_or_from_a_non_finite_measurement(src, default_plan):
    policy = ReplanPolicy(ReplanSettings(policy="deviation"))
    t = _decision_time(default_plan, 20)
    pending = SourceState(**{**src.__dict__, "pending": policy_module.Pending(default_plan, t + 0.5)})
    assert not policy.decide(pending, _on_plan(default_plan, t, 1.0), t).trigger
    m = _on_plan(default_plan, t, 1.0)
    nan = Measurement(np.full(4, np.nan), m.v, m.u)
    assert not policy.decide(src, nan, t).trigger
    assert not policy.decide(src, Measurement(m.x, math.inf, m.u), t).trigger


def test_a_safe_stop_replans_once_from_rest(src, default_plan):
    policy = ReplanPolicy(ReplanSettings(policy="deviation"))
    t = _decision_time(default_plan, 20)
    d = policy.decide(src, _on_plan(default_plan, t, stopped=True), t)
    assert d.trigger == "safe stop" and d.replans and d.stop_handled
    np.testing.assert_array_equal(d.u_swap, [0.0, 0.0])
    handled = after_decision(src, d)
    assert handled.stop_handled and not src.stop_handled
    assert not policy.decide(handled, _on_plan(default_plan, t + 0.2, stopped=True), t + 0.2).trigger
    released = policy.decide(handled, _on_plan(default_plan, t + 0.4, stopped=False), t + 0.4)
    assert not released.trigger and not released.stop_handled


def test_cusp_policy_replans_at_a_cusp_and_at_the_start_of_a_half(src, default_plan):
    policy = ReplanPolicy(ReplanSettings(policy="cusp"))
    cusps = cusp_indices(default_plan.halves[0].u[:, 0])
    assert cusps
    c = cusps[0]
    at_cusp = policy.decide(
        src, _on_plan(default_plan, _decision_time(default_plan, c - 1)), _decision_time(default_plan, c - 1)
    )
    assert at_cusp.trigger == "cusp"
    start = policy.decide(src, _on_plan(default_plan, _decision_time(default_plan, 0)), _decision_time(default_plan, 0))
    assert start.trigger == "half start"
    between = c + 3 if c + 4 not in cusps else c + 6
    t = _decision_time(default_plan, between)
    assert not policy.decide(src, _on_plan(default_plan, t, 2.0), t).trigger  # deviation does not count here


@pytest.mark.parametrize("name", ["never", "start"])
def test_never_and_start_do_not_replan_on_the_way(src, default_plan, name):
    t = _decision_time(default_plan, 20)
    assert not ReplanPolicy(ReplanSettings(policy=name)).decide(src, _on_plan(default_plan, t, 2.0), t).trigger


def test_start_plans_the_first_half_from_the_measured_pose_at_once(src, default_plan):
    m = _on_plan(default_plan, 0.0, 1.0)
    d = ReplanPolicy(ReplanSettings(policy="start")).decide_start(src, m, 0.0)
    assert d.replans and d.immediate and (d.half, d.knot, d.t_swap) == (0, 0, 0.0)
    np.testing.assert_array_equal(d.x_swap, m.x)
    np.testing.assert_array_equal(d.u_swap, [0.0, 0.0])


def test_a_failed_replan_keeps_the_plan_in_force_and_is_logged(src, default_plan, monkeypatch):
    def fail(*args, **kwargs):
        return ReplanResult(False, None, "not solved", 80, 0.5, 90, "planted failure", 1)

    monkeypatch.setattr(policy_module, "replan_rest", fail)
    t = _decision_time(default_plan, 20)
    d = ReplanPolicy(ReplanSettings(policy="deviation")).decide(src, _on_plan(default_plan, t, 1.0), t)
    out = replan(src, d)
    assert out.plan is None and not out.record.success and out.record.status == "planted failure"
    assert out.wall_time_s == 0.5 and out.record.wall_time_s is None  # the wall time is not in the record
    new = after_decision(src, d, out)
    assert new.plan is default_plan and new.pending is None and new.revision == 0 and new.log == [out.record]
    assert src.log == []


def test_a_replan_is_pending_until_the_update_before_its_swap(src, default_plan):
    """A real replan from 0.3 m beside the plan: pending, then put in force one period before t_swap."""
    t = _decision_time(default_plan, 20)
    d = ReplanPolicy(ReplanSettings(policy="deviation", deviation_m=0.2)).decide(src, _on_plan(default_plan, t, 0.3), t)
    out = replan(src, d)
    assert out.plan is not None and out.record.success, out.record.status
    assert out.plan.halves[0].solve_time_s == 0.0  # no wall time in what the Context will hold
    np.testing.assert_allclose(out.plan.halves[0].x[d.knot], d.x_swap, atol=1e-6)
    new = after_decision(src, d, out)
    assert new.pending is not None and new.plan is default_plan and new.revision == 1
    assert swap_due(new, d.t_swap - default_plan.Ts - 1e-6) is new
    swapped = swap_due(new, d.t_swap - default_plan.Ts)
    assert swapped.plan is out.plan and swapped.pending is None and swapped.revisions[-1] == (d.t_swap, out.plan)
    assert new.pending is not None  # swap_due returned a new state


def test_replan_needs_a_decision_to_replan(src, default_plan):
    t = _decision_time(default_plan, 20)
    d = ReplanPolicy(ReplanSettings(policy="deviation")).decide(src, _on_plan(default_plan, t), t)
    with pytest.raises(ValueError, match="decision"):
        replan(src, d)
