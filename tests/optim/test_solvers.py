"""The solvers' status words in messages (optim/solvers.py)."""

import pytest
from pydrake.solvers import MathematicalProgram, SnoptSolver

from wl_drake.optim import status_text

pytestmark = pytest.mark.unit


def test_snopt_s_exit_code_comes_with_its_own_words():
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(2)
    prog.AddCost((x[0] - 1.0) ** 2 + (x[1] - 2.0) ** 2)
    prog.AddConstraint(x[0] ** 2 + x[1] ** 2 <= 2.0)
    result = SnoptSolver().Solve(prog)
    assert result.is_success()
    assert status_text(result) == "info 1 (optimality conditions satisfied)"
