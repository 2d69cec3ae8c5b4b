"""A shift's free-time half solved from several starts (``ShiftSettings.free_starts``), the fewest knots
kept: which starts apply, what each is solved from, ties, failures, interrupts and the starts' count that
the stated latency is taken for. The solves are replaced by a recording stand-in (the solver's own
behaviour is tested in test_free_time.py); one slow test solves the relaxed start on a reduced problem."""

import dataclasses
import math
import signal
from types import SimpleNamespace

import numpy as np
import pytest

from wl_drake import errors
from wl_drake.errors import PlanningError
from wl_drake.planning import PlannerOptions, ShiftSettings, plan_shift_cycle
from wl_drake.planning import shift_ahead as ahead
from wl_drake.planning import shift_cycle as sc
from wl_drake.planning.plan import min_frame_clearance
from wl_drake.site import load_scenario
from wl_drake.site.truck import TruckPose, place_truck

pytestmark = pytest.mark.unit

OUTLINE = PlannerOptions(timing="free", collision_model="outline")
WARM = SimpleNamespace(N=0, source="last cycle")


def _stand_in(monkeypatch, knots: dict, fail=()):
    """free_half replaced: the half's N by (collision model, guess's source); records every call."""
    calls = []

    def free_half(name, a, b, Ts, limits, rects, placed, cfg, warm, **kw):
        source = "cold" if warm is None else warm.source
        calls.append((cfg.collision_model, source))
        if (cfg.collision_model, source) in fail:
            raise PlanningError(f"{name}: {cfg.collision_model} from {source} failed")
        return sc._Found(SimpleNamespace(N=knots[(cfg.collision_model, source)], source=f"{cfg.collision_model}"))

    monkeypatch.setattr(sc, "free_half", free_half)
    return calls


def _best(starts, warm=WARM, cfg=OUTLINE):
    return sc.best_free_half("half", None, None, 0.2, [], [], None, cfg, warm, starts, regain=False)


KNOTS = {("outline", "last cycle"): 90, ("outline", "cold"): 95, ("points", "cold"): 80, ("outline", "points"): 82}


def test_the_fewest_knots_over_the_starts_are_kept(monkeypatch):
    calls = _stand_in(monkeypatch, KNOTS)
    found = _best(("warm", "cold", "relaxed"))
    assert found.half.N == 82 and found.starts == 3
    # The relaxed start: the points' solve from the search's guess, then the outline's from its solution.
    assert calls == [("outline", "last cycle"), ("outline", "cold"), ("points", "cold"), ("outline", "points")]


def test_a_tie_keeps_the_earlier_start(monkeypatch):
    _stand_in(monkeypatch, {**KNOTS, ("outline", "points"): 90})
    assert _best(("warm", "relaxed")).half.source == "outline"
    assert _best(("warm", "relaxed")).half.N == 90
    _stand_in(monkeypatch, {**KNOTS, ("outline", "points"): 90, ("outline", "last cycle"): 91})
    assert _best(("warm", "relaxed")).half.N == 90


def test_warm_needs_a_last_half_and_relaxed_the_outline(monkeypatch):
    calls = _stand_in(monkeypatch, KNOTS)
    assert sc.starts_applying(("warm", "relaxed"), None, OUTLINE) == ["relaxed"]
    assert sc.starts_applying(("warm", "relaxed"), WARM, OUTLINE) == ["warm", "relaxed"]
    points = dataclasses.replace(OUTLINE, collision_model="points")
    assert sc.starts_applying(("relaxed",), None, points) == ["cold"]  # nothing applies: the search's guess
    found = _best(("warm", "relaxed"), warm=None, cfg=points)
    assert found.starts == 1 and calls == [("points", "cold")]


def test_a_failed_start_is_passed_over_and_all_failing_raises_the_first(monkeypatch):
    _stand_in(monkeypatch, KNOTS, fail={("outline", "last cycle")})
    found = _best(("warm", "relaxed"))
    assert found.half.N == 82 and found.starts == 2  # a failed start counts: it took its solve
    _stand_in(monkeypatch, KNOTS, fail={("outline", "last cycle"), ("outline", "points")})
    with pytest.raises(PlanningError, match="from last cycle failed"):  # the first start's reason
        _best(("warm", "relaxed"))


def test_a_relaxed_start_whose_points_fail_is_the_outlines_from_the_search(monkeypatch):
    calls = _stand_in(monkeypatch, KNOTS, fail={("points", "cold")})
    found = _best(("warm", "relaxed"))
    assert found.half.N == 90 and found.starts == 2  # the warm half (90) beats the search's (95)
    assert calls == [("outline", "last cycle"), ("points", "cold"), ("outline", "cold")]
    calls = _stand_in(monkeypatch, KNOTS, fail={("points", "cold")})
    _best(("warm", "cold", "relaxed"))
    assert calls.count(("outline", "cold")) == 1  # cold is a start of its own: not solved twice


def test_an_interrupt_is_not_passed_over(monkeypatch):
    # An interrupt inside a solver's callback may come back as a failure (Drake's SNOPT wrapper turns it
    # into a RuntimeError, booked as a PlanningError): the pending interrupt, not the next start.
    calls = _stand_in(monkeypatch, KNOTS, fail={("outline", "last cycle"), ("points", "cold")})
    monkeypatch.setattr(errors, "_pending", [int(signal.SIGINT)])
    with pytest.raises(errors.Interrupted):
        _best(("warm", "relaxed"))
    assert calls == [("outline", "last cycle")]


def test_a_cycle_whose_halves_do_not_plan_counts_every_start_it_solved(monkeypatch):
    _stand_in(monkeypatch, KNOTS, fail=set(KNOTS))
    monkeypatch.setattr(sc, "_plans_from_nominal", lambda *a: True)
    site = load_scenario("default")
    truck, start = TruckPose(2.7, 12.2, math.pi), np.asarray(site.loading_pose, float)
    settings = ShiftSettings(free_starts=("warm", "cold", "relaxed"))
    last = SimpleNamespace(halves=[WARM, WARM])
    for warm, starts in ((last, 3), (None, 2)):
        cp = plan_shift_cycle(site, truck, start, 0.0, cfg=OUTLINE, settings=settings, warm=warm)
        assert cp.plan is None and not cp.confirmed_unreachable and cp.starts == starts


@pytest.mark.parametrize(
    "starts, message", [((), "free_starts"), (("warm", "hot"), "free_starts"), (("cold", "cold"), "free_starts")]
)
def test_bad_starts_are_named(starts, message):
    with pytest.raises(ValueError, match=message):
        ShiftSettings(free_starts=starts).validate()


@pytest.mark.loop
@pytest.mark.slow
def test_the_relaxed_start_keeps_the_outline():
    # The points' solution goes through where the frames may not (eq. 4 keeps only the axle points); the
    # outline's solve from it must leave every frame at >= D at Ts, as any shift's half.
    site = load_scenario("default")
    truck = TruckPose(2.7, 12.2, math.pi)
    cfg = dataclasses.replace(OUTLINE, free_knots=30)
    settings = ShiftSettings(free_starts=("relaxed",))
    cp = plan_shift_cycle(site, truck, np.asarray(site.loading_pose, float), 0.0, cfg=cfg, settings=settings)
    assert cp.plan is not None, cp.reason
    assert cp.starts == 1
    placed = place_truck(site, truck)
    for half in cp.plan.halves:
        clearance = min_frame_clearance(np.asarray(half.x), placed.vehicle, placed.rectangles())
        assert clearance >= placed.outline_safety_distance - 1e-3


def _requested(monkeypatch, results: list, starts):
    """plan_requested_cycle with plan_shift_cycle answering ``results`` in turn; the calls' warm starts."""
    warms = []

    def plan_shift_cycle(scenario, truck, start, t0, **kw):
        warms.append(kw.get("warm"))
        return results[len(warms) - 1]

    monkeypatch.setattr(ahead, "plan_shift_cycle", plan_shift_cycle)
    monkeypatch.setattr(ahead, "_longest_cycle", lambda *a: (_ for _ in ()).throw(PlanningError("longest: failed")))
    request = ahead.CycleRequest(1, TruckPose(0.0, 0.0, 0.0), (0.0,) * 4, 0.0, None, False, warm="last plan")
    settings = ShiftSettings(free_starts=starts)
    return ahead.plan_requested_cycle(None, request, cfg=OUTLINE, settings=settings), warms


def test_the_latency_is_taken_once_per_start(monkeypatch):
    planned = sc.CyclePlan("a plan", "site", attempts=2, starts=2)
    done, warms = _requested(monkeypatch, [planned], ("warm", "relaxed"))
    assert done.tries == 2 and warms == ["last plan"]


def test_a_cycle_whose_starts_failed_is_retried_at_the_longest_halves_once(monkeypatch):
    failed = sc.CyclePlan(None, "site", "no plan", attempts=3, starts=3)
    done, warms = _requested(monkeypatch, [failed], ("warm", "relaxed"))
    assert warms == ["last plan"] and done.planning.plan is None  # not cold again: each half fell back to it
    assert done.tries == 4 and done.planning.retried and "longest: failed" in done.planning.reason
