"""Solver options tuned for this problem family, written once for the planner and NL-MPC.

Drake passes IPOPT no Hessian, so IPOPT runs limited-memory BFGS; both programs scale their cost
to a Hessian near 2 I (the planner by lifting its input rates, NL-MPC by variable scaling), and
L-BFGS starts at that curvature. SPRAL is Drake's IPOPT linear solver. Why each option, with the
measurements: ``../docs/planner.md`` and ``shared/notes/planner-ipopt.md``.
"""

from __future__ import annotations

import contextlib
import logging

from pydrake.solvers import IpoptSolver, MathematicalProgramResult, SnoptSolver, SolverOptions

from wl_drake.errors import raise_if_interrupted
from wl_drake.model.checks import INT32_MAX, MAX_ITERATIONS  # noqa: F401 - MAX_ITERATIONS: exported here too

TUNED_IPOPT = {
    "limited_memory_initialization": "constant",
    "limited_memory_init_val": 2.0,  # the scaled cost's curvature: L-BFGS starts right
    "bound_push": 1e-6,
    "bound_frac": 1e-6,
    "spral_scaling": "none",
    "spral_nemin": 4,
    "print_level": 0,
}
"""IPOPT options both programs use (name -> value)."""


def ipopt_options(**options) -> SolverOptions:
    """:data:`TUNED_IPOPT` with ``options`` added or replacing entries."""
    return solver_options(IpoptSolver.id(), {**TUNED_IPOPT, **options})


def snopt_options(**options) -> SolverOptions:
    """SNOPT options (SNOPT's own option names, e.g. ``"Major iterations limit"``)."""
    return solver_options(SnoptSolver.id(), options)


def solver_options(solver_id, options: dict) -> SolverOptions:
    """A :class:`SolverOptions` holding ``options`` for the solver ``solver_id``.

    An integer option beyond a C ``int`` raises ``ValueError`` naming it (Drake's own error is a
    ``RuntimeError`` that does not say which setting it came from).
    """
    out = SolverOptions()
    for name, value in options.items():
        if isinstance(value, int) and not isinstance(value, bool) and not -INT32_MAX - 1 <= value <= INT32_MAX:
            raise ValueError(f"{name}: an option of {solver_id.name()} must be a 32-bit integer, got {value}")
        out.SetOption(solver_id, name, value)
    return out


def solve(solver, prog, guess, options) -> MathematicalProgramResult:
    """``solver.Solve(prog, guess, options)``, raising an interrupt that arrived during the solve.

    An interrupt raised inside a Python callback of the solver (a constraint evaluator) need not
    come back as itself: Drake's SNOPT wrapper turns it into a RuntimeError ("Exception while
    evaluating SNOPT costs and constraints"; IPOPT's passes it on). Such an error, or a result
    returned while an interrupt is pending, is then the interrupt, not a failed solve
    (:func:`~wl_drake.errors.raise_if_interrupted`). A solver without Python callbacks (the QPs)
    returns before the handler runs, and the interrupt comes with the next Python line.
    """
    try:
        result = solver.Solve(prog, guess, options)
    except RuntimeError:
        raise_if_interrupted()
        raise
    raise_if_interrupted()
    return result


SNOPT_INFO = {
    1: "optimality conditions satisfied",
    3: "requested accuracy could not be achieved",
    13: "nonlinear infeasibilities minimized",
    31: "iteration limit reached",
    32: "major iteration limit reached",
    41: "current point cannot be improved",
}
"""SNOPT's exit codes the planner meets, in SNOPT's own words (its manual, section 8.6)."""


def status_text(result: MathematicalProgramResult) -> str:
    """The solver's own status words (IPOPT's, SNOPT's info code), for messages only.

    Success is read from ``result.is_success()`` (Drake's ``SolutionResult``: IPOPT's
    "acceptable point" counts as found), never from this text.
    """
    name = result.get_solver_id().name()
    details = result.get_solver_details()
    if name == IpoptSolver.id().name():
        return details.ConvertStatusToString()
    if name == SnoptSolver.id().name():
        words = SNOPT_INFO.get(int(details.info))
        return f"info {details.info}" + (f" ({words})" if words else "")
    return result.get_solution_result().name


@contextlib.contextmanager
def drake_warnings_silenced():
    """Drake's warnings (e.g. "IPOPT terminated after exceeding the maximum iteration limit") off
    for the block: the caller reports the outcome itself, in one line."""
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)
