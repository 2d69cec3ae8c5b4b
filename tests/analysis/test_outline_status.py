"""A run's clearances by the machine's outline (issue 25): a frame inside an obstacle at a logged sample shows
in ``min_frame_clearance_m`` although the three axle points keep clear; the bucket's reach into each
obstacle in ``bucket_penetration_m``. (``status`` and ``collisions`` stay the axle points' until the
planner's default keeps the outline: docs/safety.md.)"""

from dataclasses import dataclass

import numpy as np
import pytest

from wl_drake.analysis.metrics import compute_metrics, penetration_text
from wl_drake.model import Rectangle, VehicleParams, assess_outline
from wl_drake.planning import Plan, PlanHalf, driving_direction
from wl_drake.sim import RunResult

pytestmark = pytest.mark.unit

N, TS, LOG = 10, 0.5, 0.05


def _half(name: str) -> PlanHalf:
    """Standing still at the origin, heading +x (straight): the outline spans x in [-1.4, 5.4], |y| <= 1.4."""
    v = np.zeros(N + 1)
    return PlanHalf(
        name=name,
        t=TS * np.arange(N + 1),
        x=np.zeros((N + 1, 4)),
        u=np.stack([v, v], axis=1),
        direction=driving_direction(v),
    )


PLAN = Plan(
    scenario="synthetic",
    scenario_sha256="0" * 64,
    Ts=TS,
    N=N,
    vehicle=VehicleParams().__dict__.copy(),
    halves=[_half("pile_to_truck"), _half("truck_to_pile")],
)


@dataclass
class _Site:
    obstacles: list[Rectangle]
    loading_pose: tuple = (0.0, 0.0, 0.0, 0.0)
    unloading_pose: tuple = (0.0, 0.0, 0.0, 0.0)

    def rectangles(self) -> list[Rectangle]:
        return self.obstacles


def _result(y: float) -> RunResult:
    """Standing at (0, y) the whole cycle, logged at 20 Hz."""
    t = np.arange(0.0, 2 * N * TS + 1e-9, LOG)
    n = len(t)
    x = np.zeros((n, 4))
    x[:, 1] = y
    return RunResult(
        t=t,
        x=x,
        speed=np.zeros(n),
        u_cmd=np.zeros((n, 2)),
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


WALL = Rectangle(center=(1.0, 2.1), size=(20.0, 2.0), name="wall")  # its face at y = 1.1, beside the machine


def test_a_frame_inside_an_obstacle_shows_though_the_axle_points_keep_clear():
    m = compute_metrics(_result(0.0), PLAN, _Site([WALL]))
    assert m["min_clearance_m"] == pytest.approx(1.1)  # the three points: 1.1 m from the wall
    assert m["min_frame_clearance_m"] == pytest.approx(-0.2)  # the frames are 2.6 m wide: 0.2 m inside
    assert assess_outline(_result(0.0).x, PLAN.vehicle_params(), [WALL]).collided_samples.all()
    assert m["bucket_penetration_m"] == {"wall": pytest.approx(0.3)}  # the bucket is 2.8 m wide
    assert m["end_clearance_m"] == pytest.approx(-0.3)  # where it rests: the bucket may not enter a wall
    # 0.35 m further from the wall: the bucket (1.4 m half width) 0.05 m off it, nothing inside
    clear = compute_metrics(_result(-0.35), PLAN, _Site([WALL]))
    assert not assess_outline(_result(-0.35).x, PLAN.vehicle_params(), [WALL]).collided
    assert clear["min_frame_clearance_m"] == pytest.approx(0.15)
    assert clear["bucket_penetration_m"] == {"wall": 0.0}


@pytest.mark.parametrize("may_enter", [True, False])
def test_the_bucket_may_enter_only_an_obstacle_that_lets_it(may_enter):
    # A pile whose face is at x = 4.4: the bucket (to x = 5.4) 1.0 m into it, the front frame (to 3.5) 0.9 m off.
    pile = Rectangle(center=(6.4, 0.0), size=(4.0, 8.0), name="pile", bucket_may_enter=may_enter)
    m = compute_metrics(_result(0.0), PLAN, _Site([pile]))
    assert assess_outline(_result(0.0).x, PLAN.vehicle_params(), [pile]).collided is not may_enter
    assert m["min_frame_clearance_m"] == pytest.approx(0.9)
    # Where it rests, the kept-out parts: the bucket's 1.0 m inside counts only where it may not enter.
    assert m["end_clearance_m"] == pytest.approx(0.9 if may_enter else -1.0)
    assert m["bucket_penetration_m"] == {"pile": pytest.approx(1.0)}
    assert penetration_text(m["bucket_penetration_m"]) == f"pile={m['bucket_penetration_m']['pile']!r}"
