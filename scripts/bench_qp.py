"""Benchmark the LPV-MPC per-step QP: the tracker's own path vs the solver library called directly.

Runs the closed loop once (LPV-MPC, kinematic plant, default site) recording every step's
inputs, then replays the steps:
  (a) the tracker's whole update (window, Jacobians, condensing, coefficient and bound updates,
      Drake's Solve, extracting the input) — `LpvMpc.step`;
  (b) the same QP (same H, g, A, bounds, read back from the Drake program) solved by the `osqp`
      package directly, workspace built once, matrices updated in place each step (the
      practical floor), and by the `clarabel` package directly (rebuilt each step: its Python API
      has no in-place update).
Prints medians / p95 and the overhead ratios. Needs the `bench` extra: pip install -e ".[bench]".
"""

import argparse
import sys
import time

import numpy as np
import scipy.sparse as sp

from wl_drake.control import LpvMpc, MpcSettings, nominal_window
from wl_drake.planning import plan_cycle
from wl_drake.sim import CycleSettings, build_loading_cycle, simulate_cycle
from wl_drake.site import load_scenario, resolve_scenario


def qp_data(qp):
    """(P, q, A, l, u) of the program's current coefficients, in OSQP's form."""
    c = qp.cost.evaluator()
    nz = len(c.b())
    rows, lo, hi = [], [], []
    for binding in qp.prog.GetAllConstraints():
        ev = binding.evaluator()
        idx = [qp.prog.FindDecisionVariableIndex(v) for v in binding.variables()]
        if hasattr(ev, "GetDenseA"):
            A_local = ev.GetDenseA()
        else:
            A_local = np.eye(len(idx))
        A = np.zeros((A_local.shape[0], nz))
        A[:, idx] = A_local
        rows.append(A)
        lo.append(ev.lower_bound())
        hi.append(ev.upper_bound())
    A = np.vstack(rows)
    return c.Q(), c.b(), A, np.concatenate(lo), np.concatenate(hi)


def upper(P: np.ndarray) -> sp.csc_matrix:
    """Upper triangle with a fixed, dense pattern (a tiny offset keeps structural zeros), so
    that OSQP's in-place update of P's values applies step after step."""
    return sp.csc_matrix(np.triu(P + 1e-300))


def stats(t):
    t = np.asarray(t) * 1e3
    return f"median {np.median(t):6.3f} ms, p95 {np.percentile(t, 95):6.3f} ms"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=None)
    parser.add_argument("--horizon", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3, help="replays of all steps (default 3)")
    args = parser.parse_args(argv)
    try:
        import clarabel
        import osqp
    except ImportError:
        print("bench_qp needs the bench extra: pip install -e '.[bench]'", file=sys.stderr)
        return 2
    scenario = load_scenario(resolve_scenario(args.scenario))
    plan = plan_cycle(scenario)
    settings = CycleSettings(mpc=MpcSettings(horizon=args.horizon))
    diagram, systems = build_loading_cycle(scenario, plan, controller="lpv", settings=settings)
    result = simulate_cycle(diagram, systems, scenario, plan, settings)
    # Replay inputs: the logged state at each tracker instant and the previous command.
    steps = []
    for k, t in enumerate(result.step_t):
        i = int(np.argmin(np.abs(result.t - t)))
        u_last = result.step_u[k - 1] if k else np.zeros(2)
        steps.append((nominal_window(plan, t, args.horizon), result.x[i], u_last, result.speed[i]))

    core = LpvMpc(settings.mpc, scenario.vehicle, plan.Ts)
    t_tracker, data = [], []
    for _ in range(args.repeats):
        for w, x, ul, v in steps:
            t0 = time.perf_counter()
            core.step(w, x, ul, v)
            t_tracker.append(time.perf_counter() - t0)
    for w, x, ul, v in steps:
        core.step(w, x, ul, v)
        data.append(qp_data(core.qp))

    P0, q0, A0, l0, u0 = data[0]
    Ac = sp.csc_matrix(A0)  # constant across steps: only the bounds change
    solver = osqp.OSQP()
    big = 1e20
    solver.setup(
        P=upper(P0),
        q=q0,
        A=Ac,
        l=np.maximum(l0, -big),
        u=np.minimum(u0, big),
        eps_abs=1e-4,
        eps_rel=1e-4,
        polish=True,
        verbose=False,
        warm_starting=True,
        max_iter=20000,
    )
    t_osqp = []
    for _ in range(args.repeats):
        for P, q, _A, l, u in data:
            Ptri = upper(P)
            t0 = time.perf_counter()
            solver.update(Px=Ptri.data, q=q, l=np.maximum(l, -big), u=np.minimum(u, big))
            solver.solve()
            t_osqp.append(time.perf_counter() - t0)
    t_clar = []
    settings_c = clarabel.DefaultSettings()
    settings_c.verbose = False
    settings_c.iterative_refinement_enable = False
    for P, q, A, l, u in data:
        fin_l, fin_u = np.isfinite(l), np.isfinite(u)
        Ain = sp.vstack([sp.csc_matrix(A[fin_u]), sp.csc_matrix(-A[fin_l])]).tocsc()
        b = np.concatenate([u[fin_u], -l[fin_l]])
        t0 = time.perf_counter()
        s = clarabel.DefaultSolver(
            sp.triu(sp.csc_matrix(P)).tocsc(), q, Ain, b, [clarabel.NonnegativeConeT(len(b))], settings_c
        )
        s.solve()
        t_clar.append(time.perf_counter() - t0)
    print(
        f"LPV-MPC QP, N = {args.horizon}, {len(steps)} steps x {args.repeats} replays, solver {settings.mpc.qp.solver}"
    )
    print(f"(a) tracker update (everything, through Drake): {stats(t_tracker)}")
    print(f"(b) osqp package, in-place update + solve:      {stats(t_osqp)}")
    print(f"    clarabel package, setup + solve:           {stats(t_clar)}")
    print(f"ratio (a)/(b) of medians: {np.median(t_tracker) / np.median(t_osqp):.2f} (target <= 2.5)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
