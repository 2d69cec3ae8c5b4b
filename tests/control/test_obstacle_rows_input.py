"""The trackers' clearance rows keep from the site in force: a step's window carries the rectangles of
the tracker's ``obstacles`` input (a working shift places the truck anew every cycle), in place of those
the core was built with."""

from dataclasses import replace

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator

from wl_drake.control import LpvMpc, LtiMpc, MpcSettings, MpcTracker, NlMpc, NominalWindow
from wl_drake.errors import UserError
from wl_drake.model import Rectangle, VehicleParams
from wl_drake.planning import Plan, PlanHalf

pytestmark = pytest.mark.loop

TS = 0.2
N = 10
NEAR = [Rectangle((20.0, 2.0), (40.0, 2.0))]  # a wall whose lower face is 1.0 m left of the path
FAR = [Rectangle((20.0, 30.0), (40.0, 2.0))]  # the same wall 29 m away: no row can act


def _straight_window() -> NominalWindow:
    x_nom = np.zeros((N + 1, 4))
    x_nom[:, 0] = TS * np.arange(N + 1)
    return NominalWindow(
        half=0, knot=5, x=x_nom, u=np.tile([1.0, 0.0], (N, 1)), direction=np.ones(N), u_end=np.array([1.0, 0.0])
    )


def _settings(model: str) -> MpcSettings:
    return MpcSettings(
        horizon=N, prediction_model="none", obstacle_rows=True, obstacle_rows_model=model, representation="rear"
    )


@pytest.mark.parametrize("core_class", [LpvMpc, LtiMpc, NlMpc])
@pytest.mark.parametrize("model", ["points", "outline"])
def test_a_windows_obstacles_are_the_ones_the_rows_keep_from(core_class, model):
    """The machine 0.7 m left of a straight plan (0.3 m from the near wall): a core built with the far
    wall and stepped with the near one in its window solves what a core built with the near wall does,
    and differs from its own far-wall solution; the next step without a window's obstacles is its own
    again (nothing of the window's stays on the core)."""
    p, st = VehicleParams(), _settings(model)
    window, x_meas, u_last = _straight_window(), np.array([0.0, 0.7, 0.0, 0.0]), np.array([1.0, 0.0])
    near = core_class(st, p, TS, obstacles=NEAR).step(window, x_meas, u_last, 1.0)
    core = core_class(st, p, TS, obstacles=FAR)
    own = core.step(window, x_meas, u_last, 1.0)
    moved = core.step(replace(window, obstacles=NEAR), x_meas, u_last, 1.0)
    again = core.step(window, x_meas, u_last, 1.0)
    assert near.success and own.success and moved.success and again.success
    np.testing.assert_allclose(moved.u_seq, near.u_seq, atol=1e-6)
    np.testing.assert_allclose(again.u_seq, own.u_seq, atol=1e-6)
    assert np.abs(own.u_seq - near.u_seq).max() > 1e-3  # the near wall's rows act


def test_nl_mpc_refuses_obstacles_its_programs_have_no_rows_for():
    """NL-MPC's programs are built once with rows for the obstacles it was given: another count, or rows on
    and none built, is the caller's mistake (a UserError the tracker does not take for a failed step, which
    it would fall back on at every step), not a silent step without the rows."""
    p, st = VehicleParams(), _settings("outline")
    window, x_meas, u_last = _straight_window(), np.array([0.0, 0.7, 0.0, 0.0]), np.array([1.0, 0.0])
    with pytest.raises(UserError, match="clearance rows a step where the NL-MPC program was built for"):
        NlMpc(st, p, TS, obstacles=FAR).step(replace(window, obstacles=NEAR + FAR), x_meas, u_last, 1.0)
    with pytest.raises(UserError, match="built without obstacles"):
        NlMpc(st, p, TS).step(replace(window, obstacles=NEAR), x_meas, u_last, 1.0)
    assert NlMpc(st, p, TS).step(replace(window, obstacles=[]), x_meas, u_last, 1.0).success  # none to keep


def test_the_trackers_obstacles_input_reaches_the_core():
    """MpcTracker with its ``obstacles`` input fixed to the near wall commands what a tracker built with
    it does; unconnected, what its own (the far wall) gives."""
    p, st = VehicleParams(), _settings("outline")
    K = 40  # a straight half at 1 m/s, Euler-consistent (x(i+1) = x(i) + Ts v(i)), ending at rest
    v = np.ones(K + 1)
    v[-1] = 0.0
    x = np.zeros((K + 1, 4))
    x[1:, 0] = np.cumsum(v[:-1] * TS)
    half = PlanHalf("pile_to_truck", TS * np.arange(K + 1), x, np.column_stack([v, np.zeros(K + 1)]), np.ones(K + 1))
    plan = Plan("straight", "", TS, K, {}, [half])

    def command(core, obstacles=None):
        tracker = MpcTracker(core)
        context = tracker.CreateDefaultContext()
        tracker.GetInputPort("state").FixValue(context, [1.0, 0.7, 0.0, 0.0])
        tracker.GetInputPort("speed").FixValue(context, [1.0])
        tracker.GetInputPort("plan").FixValue(context, AbstractValue.Make(plan))
        if obstacles is not None:
            tracker.GetInputPort("obstacles").FixValue(context, AbstractValue.Make(obstacles))
        Simulator(tracker, context).AdvanceTo(0.5 * TS)  # the update at t = 0
        return tracker.GetOutputPort("u_cmd").Eval(context)

    near = command(LpvMpc(st, p, TS, obstacles=NEAR))
    far = command(LpvMpc(st, p, TS, obstacles=FAR))
    np.testing.assert_allclose(command(LpvMpc(st, p, TS, obstacles=FAR), NEAR), near, atol=1e-8)
    assert np.abs(far - near).max() > 1e-4
