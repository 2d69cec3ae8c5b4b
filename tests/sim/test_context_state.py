"""What evolves during a run lives in the Context (issue 11): a Simulator re-initialised on the same
context reproduces the run exactly, and two diagrams side by side share nothing."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from wl_drake.control import ReplanSettings, step_records
from wl_drake.sim import CycleSettings, build_loading_cycle, initial_state

pytestmark = pytest.mark.loop

T_END = 12.0
"""Seconds simulated: past the first cusp of the default plan, so both representations run."""


def _settings(controller):
    # Fault injection and sensor dropouts on: their draws must come from the step index, not from
    # a generator on the system. No wall-time setting: nothing in the Context depends on the clock.
    return CycleSettings(inject_solver_failure_rate=0.2, sensor_dropout_rate=0.1, seed=4)


def _logs(systems, context):
    out = {}
    for name in ("state_log", "command_log", "step_log"):
        log = getattr(systems, name).FindLog(context)
        out[name] = log.data().copy()
    return out


def _start(diagram, systems, scenario, settings):
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    plant_context = systems.plant.GetMyMutableContextFromRoot(root)
    systems.plant.set_initial_state(plant_context, initial_state(scenario, settings), 0.0)
    return simulator


@pytest.mark.parametrize("controller", ["lpv", pytest.param("nl", marks=pytest.mark.slow)])  # NL-MPC: 14 s of CPU
def test_reinitialised_simulator_reproduces_the_run(controller, default_scenario, default_plan):
    settings = _settings(controller)
    diagram, systems = build_loading_cycle(
        default_scenario, default_plan, controller=controller, plant="highfidelity", settings=settings
    )
    simulator = _start(diagram, systems, default_scenario, settings)
    initial = simulator.get_context().Clone()
    simulator.Initialize()
    simulator.AdvanceTo(T_END)
    first = _logs(systems, simulator.get_context())
    # The same system objects, a copy of the same initial context, a new integrator: nothing that
    # the first run changed may leak into the second (the integrator's step-size history is not ours).
    again = Simulator(diagram, initial)
    again.Initialize()
    again.AdvanceTo(T_END)
    second = _logs(systems, again.get_context())
    assert any(not r.success for r in step_records(systems.step_log.FindLog(again.get_context())))
    for name in first:
        np.testing.assert_array_equal(first[name], second[name], err_msg=name)


@pytest.mark.slow  # 6 s: two closed loops simulated
def test_two_diagrams_side_by_side_share_nothing(default_scenario, default_plan):
    """Interleaving two loops of the same trackers gives each the run it has alone."""
    settings = _settings("lpv")
    pairs = [
        build_loading_cycle(default_scenario, default_plan, controller="lpv", plant="highfidelity", settings=settings)
        for _ in range(2)
    ]
    sims = [_start(d, s, default_scenario, settings) for d, s in pairs]
    for sim in sims:
        sim.Initialize()
    for t in np.arange(1.0, T_END + 1e-9, 1.0):
        for sim in sims:
            sim.AdvanceTo(t)
    alone_d, alone_s = build_loading_cycle(
        default_scenario, default_plan, controller="lpv", plant="highfidelity", settings=settings
    )
    alone = _start(alone_d, alone_s, default_scenario, settings)
    alone.Initialize()
    alone.AdvanceTo(T_END)
    reference = _logs(alone_s, alone.get_context())
    for (_, systems), sim in zip(pairs, sims):
        logs = _logs(systems, sim.get_context())
        for name in reference:
            np.testing.assert_array_equal(logs[name], reference[name], err_msg=name)


@pytest.mark.slow  # two 8 s runs with IPOPT replans
def test_a_replanning_run_repeats_with_its_replans(default_scenario, default_plan):
    """The plan source's state, replans included, is the same from a copy of the initial context: no wall
    time is kept in it (the replans' wall times are on the source's side log)."""
    settings = CycleSettings(lateral_offset=1.0, replan=ReplanSettings(policy="deviation", deviation_m=0.3))
    diagram, systems = build_loading_cycle(
        default_scenario, default_plan, controller="lpv", plant="kinematic", settings=settings
    )
    simulator = _start(diagram, systems, default_scenario, settings)
    initial = simulator.get_context().Clone()
    runs = []
    for sim in (simulator, Simulator(diagram, initial)):
        sim.Initialize()
        sim.AdvanceTo(8.0)
        src = systems.source.source_state(systems.source.GetMyContextFromRoot(sim.get_context()))
        runs.append((_logs(systems, sim.get_context()), src))
    reported = systems.source.replans(systems.source.GetMyContextFromRoot(sim.get_context()))
    (first, a), (second, b) = runs
    assert any(r.success for r in a.log), a.log
    assert a.log == b.log and all(r.wall_time_s is None for r in a.log)
    assert [t for t, _ in a.revisions] == [t for t, _ in b.revisions] and a.revision == b.revision
    for (_, p), (_, q) in zip(a.revisions, b.revisions, strict=True):
        for h, g in zip(p.halves, q.halves, strict=True):
            np.testing.assert_array_equal(h.x, g.x)
            np.testing.assert_array_equal(h.u, g.u)
            assert h.solve_time_s == g.solve_time_s
    for name in first:
        np.testing.assert_array_equal(first[name], second[name], err_msg=name)
    assert len(reported) == len(b.log) and all(r.wall_time_s > 0.0 for r in reported)  # reported, from the side log
