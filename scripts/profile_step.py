"""Where one LPV-MPC step's time goes: window, Jacobians, condensing, program updates, solve.

Replays the steps of a closed-loop run of the default cycle and times each stage of
`LpvMpc.step` separately (medians over all steps), then Drake's Solve against the raw
solver time it reports, and the LeafSystem/Simulator overhead (update event time in the
loop minus the core's step time).
"""

import argparse
import sys
import time

import numpy as np
from pydrake.solvers import ClarabelSolver

from wl_drake.control import ErrorDynamics, LpvMpc, MpcSettings, PlanPreview, QpSettings, error_frame
from wl_drake.model import jacobians_front, jacobians_rear
from wl_drake.planning import plan_cycle
from wl_drake.sim import CycleSettings, build_loading_cycle, simulate_cycle
from wl_drake.site import load_scenario


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--horizon", type=int, default=10)
    parser.add_argument("--solver", choices=("clarabel", "osqp"), default="clarabel")
    args = parser.parse_args(argv)
    scenario = load_scenario()
    plan = plan_cycle(scenario)
    settings = CycleSettings(mpc=MpcSettings(horizon=args.horizon, qp=QpSettings(solver=args.solver)))
    diagram, systems = build_loading_cycle(scenario, plan, controller="lpv", settings=settings)
    t0 = time.perf_counter()
    result = simulate_cycle(diagram, systems, scenario, plan, settings)
    loop_wall = time.perf_counter() - t0
    core = LpvMpc(settings.mpc, scenario.vehicle, plan.Ts)
    qp = core.qp
    stages = {
        k: []
        for k in (
            "window",
            "error frame",
            "jacobians + discretisation",
            "condense + H, g",
            "program updates (+ presolve)",
            "Drake Solve",
            "solver time",
            "whole core step",
        )
    }
    N = args.horizon
    # The tracker's own view of the plan (padded windows, precomputed front states and commands).
    preview = PlanPreview(plan, N, scenario.vehicle, core.actuators)
    dynamics = {
        (front, half): ErrorDynamics(N, plan.Ts, core.actuators[half]) for front in (False, True) for half in (0, 1)
    }
    for k, t in enumerate(result.step_t):
        i = int(np.argmin(np.abs(result.t - t)))
        x, v = result.x[i], result.speed[i]
        u_last = result.step_u[k - 1] if k else np.zeros(2)
        c0 = time.perf_counter()
        w = preview.window(t)
        c1 = time.perf_counter()
        fr = error_frame(w, x, settings.mpc, scenario.vehicle, plan.Ts, v, core.actuators[w.half])
        c2 = time.perf_counter()
        jac = jacobians_front if fr.front else jacobians_rear
        A, B = dynamics[(fr.front, w.half)](jac, fr.x_nom[:-1], fr.u_lin, scenario.vehicle)
        c3 = time.perf_counter()
        H, g = qp.condensed_cost(fr.x_e0, A, B)
        c4 = time.perf_counter()
        qp.set_bounds(fr.x_e0, fr.u_nom, w.x[:, 3], u_last)  # chooses the program, so before set_cost
        qp.set_cost(H, g)
        c5 = time.perf_counter()
        qp.solve_current()
        c6 = time.perf_counter()
        d = qp.last_result.get_solver_details()
        own = d.solve_time if isinstance(qp.solver, ClarabelSolver) else d.run_time
        c7 = time.perf_counter()
        core.step(w, x, u_last, v)
        c8 = time.perf_counter()
        for name, dt in zip(stages, (c1 - c0, c2 - c1, c3 - c2, c4 - c3, c5 - c4, c6 - c5, own, c8 - c7)):
            stages[name].append(dt)
    med = {k: float(np.median(v)) * 1e6 for k, v in stages.items()}
    print(f"LPV-MPC step profile, N = {N}, solver {args.solver}, {len(result.step_t)} steps (medians, us)")
    for k, v in med.items():
        print(f"  {k:<20} {v:8.1f}")
    own = med["solver time"]
    print(
        f"  Drake Solve overhead over the solver's own time: {med['Drake Solve'] - own:.1f} us "
        f"({med['Drake Solve'] / max(own, 1e-9):.1f}x)"
    )
    upd = np.median(result.step_times) * 1e6
    print(
        f"  update event in the closed loop (whole tracker update): {upd:.1f} us; "
        f"LeafSystem wrapper = {upd - med['whole core step']:.1f} us over the core step"
    )
    per_period = loop_wall / len(result.step_t) * 1e6
    print(f"  closed loop wall time per tracker period (plant, speed loop, logging, events): {per_period:.0f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
