"""The plan source and replanning in the running loop (issue 13): swaps, continuity, failures, policies."""

import numpy as np
import pytest

import wl_drake.control.replan_policy as policy_module
from wl_drake.control import ReplanSettings
from wl_drake.planning import ReplanResult
from wl_drake.sim import CycleSettings, build_loading_cycle, simulate_cycle

pytestmark = pytest.mark.loop


def _settings(policy: str, offset: float = 1.0, **kw) -> CycleSettings:
    s = CycleSettings(lateral_offset=offset, replan=ReplanSettings(policy=policy, **kw))
    return s


def _run(scenario, plan, settings, plant="kinematic", t_final=None):
    diagram, systems = build_loading_cycle(scenario, plan, controller="lpv", plant=plant, settings=settings)
    result = simulate_cycle(diagram, systems, scenario, plan, settings, t_final=t_final)
    return result, systems


def test_never_serves_the_plan_it_was_built_with(default_scenario, default_plan):
    result, _ = _run(default_scenario, default_plan, _settings("never"), t_final=4.0)
    assert result.replans == [] and result.plan_revisions == []


def test_start_plans_the_first_half_from_the_measured_pose(default_scenario, default_plan):
    """From 1 m beside the loading pose, 'start' replans before moving: the plan in force starts at the
    machine, and the tracking error against it is small from the first sample."""
    result, _ = _run(default_scenario, default_plan, _settings("start"), t_final=6.0)
    assert len(result.replans) == 1 and result.replans[0].success and result.replans[0].reason == "start"
    t0, first = result.plan_revisions[1]
    assert t0 == 0.0
    np.testing.assert_allclose(first.halves[0].x[0], result.x[0], atol=1e-9)
    np.testing.assert_array_equal(first.halves[0].u[0], [0.0, 0.0])
    np.testing.assert_array_equal(first.halves[1].x, default_plan.halves[1].x)  # the other half is kept


def test_a_deviation_replan_is_continuous_at_the_swap(default_scenario, default_plan):
    """The new plan starts at the state carried forward to the swap with the command in force, and its
    first input is that command: the tracker's reference joins the machine where it is, within the
    prediction's error over the latency (the command held, while the tracker still changes it: 5.7 cm
    measured on the first swap, accelerating from rest) against the old plan's 0.3 m and more."""
    result, _ = _run(default_scenario, default_plan, _settings("deviation", deviation_m=0.3), t_final=8.0)
    swaps = [r for r in result.replans if r.success]
    assert swaps, [r.status for r in result.replans]
    r = swaps[0]
    assert r.t_swap - r.t == pytest.approx(0.4 + 0.1, abs=1e-9)  # latency 0.4 s from a half-period decision
    t_in, plan_in = next((t, p) for t, p in result.plan_revisions if t == r.t_swap)
    k = r.knot
    i = int(np.argmin(np.abs(result.t - t_in)))
    new_gap = np.hypot(*(plan_in.halves[r.half].x[k, :2] - result.x[i, :2]))
    old_gap = np.hypot(*(default_plan.halves[r.half].x[k, :2] - result.x[i, :2]))
    assert new_gap < 0.1 and old_gap > 0.3, (new_gap, old_gap)
    j = int(np.argmin(np.abs(result.step_t - r.t)))
    np.testing.assert_allclose(plan_in.halves[r.half].u[k], result.step_u[j], atol=1e-9)


def test_a_failed_replan_keeps_the_plan_in_force_and_is_counted(default_scenario, default_plan, monkeypatch):
    def fail(*args, **kwargs):
        return ReplanResult(False, None, "not solved", 80, 0.5, 90, "planted failure", 1)

    monkeypatch.setattr(policy_module, "replan_rest", fail)
    result, systems = _run(default_scenario, default_plan, _settings("deviation", deviation_m=0.05), t_final=6.0)
    assert result.replans and not any(r.success for r in result.replans)
    assert all(r.status == "planted failure" for r in result.replans)
    assert result.plan_revisions == []  # only the initial plan was ever in force
    # min_interval_s spaces the retries
    times = [r.t for r in result.replans]
    assert np.all(np.diff(times) >= 2.0 - 1e-9)


def test_replan_settings_are_validated():
    with pytest.raises(ValueError, match="policy"):
        ReplanSettings(policy="always").validate()
    with pytest.raises(ValueError, match="latency_s"):
        ReplanSettings(latency_s=-1.0).validate()


def test_the_tracker_keeps_its_preview_while_the_plan_in_force_is_unchanged(default_scenario, default_plan):
    """A replanning source rewrites its state every period; the tracker rebuilds its plan preview only
    when the plan's content changes (a copy of the plan in force is recognised as the same plan)."""
    import copy
    from dataclasses import replace

    from wl_drake.control.preview import PlanPreview

    preview = PlanPreview(default_plan, 10)
    assert preview.previews(default_plan) and preview.previews(copy.deepcopy(default_plan))
    moved = copy.deepcopy(default_plan)
    moved.halves[1].x[40, 0] += 1e-6
    assert not preview.previews(moved)
    assert not preview.previews(replace(default_plan, t0=default_plan.Ts))
    # In the loop: one build at the start, one per plan put in force (builds counted on the class).
    builds = []
    original = PlanPreview.__init__

    def counting(self, *a, **kw):
        builds.append(1)
        original(self, *a, **kw)

    PlanPreview.__init__ = counting
    try:
        result, _ = _run(default_scenario, default_plan, _settings("deviation", deviation_m=0.3), t_final=6.0)
    finally:
        PlanPreview.__init__ = original
    swaps = sum(r.success for r in result.replans)
    assert swaps >= 1 and len(builds) == 1 + swaps, (len(builds), swaps)
