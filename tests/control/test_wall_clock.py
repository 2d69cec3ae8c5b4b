"""No wall clock in the Context or in a success rule (issue 24): NL-MPC's step ends as it does on a fast
machine when the machine is slowed, and the wall time of a step is measured beside the Context."""

import time

import numpy as np
import pytest
from pydrake.common.value import AbstractValue

from wl_drake.control import STEP_INFO_FIELDS, MpcSettings, NlSettings, make_tracker
from wl_drake.optim import EulerDefects

pytestmark = pytest.mark.unit

SLOWDOWN_S = 1.1
"""Sleep (s) planted in the first dynamics evaluation of a solve: past the 1 s wall-time limit NL-MPC had."""


def _update(tracker, plan, t, x_meas, speed=0.5):
    ctx = tracker.CreateDefaultContext()
    ctx.SetTime(t)
    tracker.GetInputPort("state").FixValue(ctx, np.asarray(x_meas, float))
    tracker.GetInputPort("speed").FixValue(ctx, np.array([speed]))
    tracker.GetInputPort("plan").FixValue(ctx, AbstractValue.Make(plan))
    values = tracker.EvalUniquePeriodicDiscreteUpdate(ctx)
    return [values.get_vector(i).get_value().copy() for i in range(values.num_groups())]


@pytest.mark.parametrize("solver", ["snopt", "ipopt"])
def test_nl_step_outcome_does_not_depend_on_the_machine_speed(solver, default_scenario, default_plan, monkeypatch):
    plan, t = default_plan, 20 * default_plan.Ts
    tracker = make_tracker("nl", MpcSettings(nl=NlSettings(solver=solver)), default_scenario.vehicle, plan.Ts)
    x = np.array(plan.halves[0].x[20], float) + [0.3, -0.2, 0.05, 0.0]  # off the plan: the solve has work
    fast = _update(tracker, plan, t, x)
    wall_fast = tracker.step_wall_times([t])[0]
    slept = []
    evaluate = EulerDefects.__call__

    def slow(self, z):
        if not slept:
            slept.append(1)
            time.sleep(SLOWDOWN_S)
        return evaluate(self, z)

    monkeypatch.setattr(EulerDefects, "__call__", slow)
    slow_values = _update(tracker, plan, t, x)
    assert slept, "the sleep was not reached"
    success = STEP_INFO_FIELDS.index("success")
    assert fast[1][success] == 1.0
    for a, b in zip(fast, slow_values, strict=True):
        np.testing.assert_array_equal(a, b)  # the command, the sequence and the step's record, bit for bit
    # The slowdown is seen where wall times are kept, beside the Context.
    assert tracker.step_wall_times([t])[0] >= SLOWDOWN_S > wall_fast


def test_the_step_record_holds_no_wall_time(default_scenario, default_plan):
    assert not any("time_s" in name for name in STEP_INFO_FIELDS)
    tracker = make_tracker("lpv", MpcSettings(), default_scenario.vehicle, default_plan.Ts)
    t = 3 * default_plan.Ts
    first = _update(tracker, default_plan, t, default_plan.halves[0].x[3])
    wall = tracker.step_wall_times([t, t + default_plan.Ts])
    assert wall[0] > 0.0 and np.isnan(wall[1])  # a step not run has none
    again = _update(tracker, default_plan, t, default_plan.halves[0].x[3])
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)
    tracker.drop_wall_times(before=t + default_plan.Ts)
    assert np.isnan(tracker.step_wall_times([t])[0])
