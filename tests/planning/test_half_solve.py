"""How a pruned outline program's solution is checked against the pairs it left out
(wl_drake.planning.half_solve.pairs_kept)."""

import numpy as np
import pytest

from wl_drake.model import Rectangle, VehicleParams
from wl_drake.optim import constrained_pairs, outline_rows
from wl_drake.planning.half_solve import PAIR_MET_TOLERANCE, pairs_kept

pytestmark = pytest.mark.unit

P = VehicleParams()
ROCK = [Rectangle(center=(6.0, 4.0), size=(2.0, 2.0), name="rock")]


def _states():
    """A straight drive past the rock: 11 knots along x at y = 0, theta = gamma = 0."""
    x = np.zeros((11, 4))
    x[:, 0] = np.linspace(0.0, 12.0, 11)
    return x


def _interior_rows(x):
    rows, _ = outline_rows(x[1:-1], P, ROCK, constrained_pairs(ROCK), gradient=False)
    return rows


def test_a_row_within_the_tolerance_of_its_distance_counts_as_kept():
    x = _states()
    nearest = float(_interior_rows(x).min())
    assert pairs_kept(x, P, ROCK, nearest + 0.5 * PAIR_MET_TOLERANCE)
    assert not pairs_kept(x, P, ROCK, nearest + 2.0 * PAIR_MET_TOLERANCE)


def test_a_lower_bound_per_knot_is_checked_at_its_own_knot():
    x = _states()
    rows = _interior_rows(x)
    knot = int(np.argmin(rows.reshape(len(rows), -1).min(axis=1)))
    lower = np.full((len(rows), 1, 1), -np.inf)
    lower[knot] = rows[knot].min() + 2.0 * PAIR_MET_TOLERANCE
    assert not pairs_kept(x, P, ROCK, lower)
    lower[knot] = -np.inf
    other = (knot + 3) % len(rows)  # another knot, farther from the rock, held to its own nearest row
    lower[other] = rows[other].min()
    assert pairs_kept(x, P, ROCK, lower)


def test_the_end_knots_are_not_checked():
    x = _states()
    x[0, :2] = ROCK[0].center  # the fixed start inside the rock: not the program's to keep
    nearest = float(_interior_rows(x).min())
    assert pairs_kept(x, P, ROCK, nearest)
