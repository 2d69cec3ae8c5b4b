"""The obstacle rows of a half's program (NLP (4)): the axle points' (eq. 4) or the outline's, at the
interior knots (the endpoints are fixed and validated), the outline's rows left out far from a guess."""

from __future__ import annotations

import math

import numpy as np
from pydrake.solvers import MathematicalProgram

from wl_drake.model import Rectangle, VehicleParams
from wl_drake.optim import ClearanceChunk, OutlineChunk, constrained_pairs, outline_rows


def add_clearance_rows(
    prog: MathematicalProgram,
    X: np.ndarray,
    p: VehicleParams,
    obstacles: list[Rectangle],
    safety_distance: float,
    cfg,
    *,
    k: int,
    clearance_floor=None,
    near=None,
) -> bool:
    """Add the rows of ``cfg.collision_model`` for the knots 1..N-1 of ``X`` (N+1, 4) to ``prog``, each
    at least ``safety_distance`` (m) or its knot's ``clearance_floor``; with the outline and a guess
    ``near`` (N+1, 4), or several (m, N+1, 4), a row only where one brings it within ``cfg.outline_pair_radius``
    (:func:`~wl_drake.planning.half_program.build_half_program`). ``k``: knots per binding of the rows
    kept at every knot. True when a row was left out."""
    N = len(X) - 1
    outline = cfg.collision_model == "outline"
    all_pairs = constrained_pairs(obstacles) if outline else []
    reach = None
    if outline and near is not None and math.isfinite(cfg.outline_pair_radius) and all_pairs:
        # Near one path (N+1, 4) or any of several (m, N+1, 4): a row's least value over them.
        paths = np.asarray(near, float).reshape(-1, N + 1, 4)
        rows = np.min([outline_rows(x, p, obstacles, all_pairs, gradient=False)[0] for x in paths], axis=0)
        # Each row's least value at its knot and the two beside it (N+1, pairs, 8): a corner the guess
        # keeps farther than the radius there is left out of that knot (the solution is checked against all).
        reach = rows.copy()
        reach[1:] = np.minimum(reach[1:], rows[:-1])
        reach[:-1] = np.minimum(reach[:-1], rows[1:])
    pruned = False
    if obstacles and reach is not None:
        # One binding over the knots that keep a row, with the pairs that keep one: the rows are a few
        # dozen per knot and the cost of a call is numpy's per-operation overhead, so one call for all is
        # about the cost of one ten-knot chunk (0.75 ms each: 4.5 ms an evaluation in six, 2026-12-24).
        keep = reach[1:N] <= cfg.outline_pair_radius
        pruned = not keep.all()
        knots = 1 + np.flatnonzero(keep.any(axis=(1, 2)))
        used = np.flatnonzero(keep.any(axis=(0, 2)))
        if len(knots):
            chunk = OutlineChunk(len(knots), p, obstacles, [all_pairs[j] for j in used], keep=keep[knots - 1][:, used])
            lower = (
                np.full(chunk.nout, safety_distance)
                if clearance_floor is None
                else np.asarray(clearance_floor, float)[knots[chunk.knot_of_row]]
            )
            b = prog.AddConstraint(
                chunk,
                lower,
                np.full(chunk.nout, np.inf),
                X[knots].ravel(),
                description=f"clearance[{len(knots)} knots]",
            )
            if cfg.declare_sparsity:
                b.evaluator().SetGradientSparsityPattern(chunk.sparsity)
    elif obstacles:
        for i0 in range(1, N, k):
            kk = min(k, N - i0)
            if not outline:
                chunk = ClearanceChunk(kk, p, obstacles)
            else:
                chunk = OutlineChunk(kk, p, obstacles, all_pairs)
            if not chunk.nout:
                continue
            if clearance_floor is None:
                lower = np.full(chunk.nout, safety_distance)
            else:  # each row its knot's floor (an outline chunk keeps its rows knot by knot)
                lower = np.asarray(clearance_floor, float)[i0 + chunk.knot_of_row]
            b = prog.AddConstraint(
                chunk,
                lower,
                np.full(chunk.nout, np.inf),
                X[i0 : i0 + kk].ravel(),
                description=f"clearance[{i0}:{i0 + kk}]",
            )
            if cfg.declare_sparsity:
                b.evaluator().SetGradientSparsityPattern(chunk.sparsity)
    return pruned
