"""SNOPT major iterations of every NL-MPC step of a closed-loop run (issue 24: the iteration cap).

SNOPT is deterministic, so a step's major iterations are the smallest "Major iterations limit" at
which its solve, from the same program and warm start, still succeeds: each step's solve is repeated
under a bisection of that limit (the loop's own solve is the one at the cap in force, so the run is
the uninstrumented run). Cases: ``paper`` (the paper's setting, kinematic plant) or ``default`` (the
default settings, kinematic and high-fidelity plants), at +-0.5 m, seed 0.
"""

import argparse
import sys

import numpy as np
from pydrake.solvers import SnoptSolver, SolverOptions

from wl_drake.analysis import run_cycle
from wl_drake.control import nl
from wl_drake.planning import plan_cycle
from wl_drake.sim import CycleSettings
from wl_drake.site import load_scenario, load_typed

PAPER = {
    "mpc": {"weights": "paper", "prediction_model": "lag"},
    "estimator": {"kind": "none"},
    "supervisor": {"enabled": False},
}
"""The paper's setting (README: ``--weights paper --prediction-model lag --estimator none --supervisor off``)."""

CAP = "Major iterations limit"


class CountingSnopt:
    """SNOPT that records, per solve, the major iterations it took (None: the solve failed)."""

    def __init__(self, counts: list):
        self.solver, self.counts = SnoptSolver(), counts

    def Solve(self, prog, guess, options):
        result = self.solver.Solve(prog, guess, options)
        opts = dict(options.options[SnoptSolver.id().name()])
        if not result.is_success():
            self.counts.append(None)
            return result
        lo, hi = 1, int(opts[CAP])
        while lo < hi:
            mid = (lo + hi) // 2
            trial = SolverOptions()
            for name, value in {**opts, CAP: mid}.items():
                trial.SetOption(SnoptSolver.id(), name, value)
            lo, hi = (lo, mid) if self.solver.Solve(prog, guess, trial).is_success() else (mid + 1, hi)
        self.counts.append(lo)
        return result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", choices=("paper", "default"), default="paper")
    args = ap.parse_args(argv)
    counts: list = []
    build = nl.NlMpc.__init__

    def counting_init(self, *a, **kw):
        build(self, *a, **kw)
        self.solver = CountingSnopt(counts)

    nl.NlMpc.__init__ = counting_init
    scenario = load_scenario()
    plan = plan_cycle(scenario)
    plants = ("kinematic",) if args.cases == "paper" else ("kinematic", "highfidelity")
    for plant in plants:
        for offset in (0.5, -0.5):
            base = PAPER if args.cases == "paper" else {}
            settings = load_typed(CycleSettings, {**base, "lateral_offset": offset})
            counts.clear()
            _, m = run_cycle(scenario, plan, controller="nl", plant=plant, settings=settings, quiet=True)
            solved = np.array([c for c in counts if c is not None])
            print(
                f"{args.cases} {plant} {offset:+g} m: {len(counts)} solves, {len(counts) - len(solved)} failed; "
                f"major iterations median {np.median(solved):g}, p99 {np.percentile(solved, 99):g}, "
                f"max {solved.max()}; mean error {m['mean_abs_tracking_error_m']:.6f} m, "
                f"solver failures {m['solver_failures']}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
