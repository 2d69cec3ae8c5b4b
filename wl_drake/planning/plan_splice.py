"""Splicing a replanned rest into a plan: the plan in force with half ``h`` made of its knots before the
swap followed by the new rest (:func:`wl_drake.planning.replan.replan_rest`), on the half's own time base.

A spliced half is the record of the plan in force, not a plan to re-verify: between the knots either side
of the swap the state jumps by the deviation the replan corrected.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from wl_drake.planning.plan import Plan, PlanHalf, driving_direction


def _check_knot(k, N: int) -> None:
    if not (isinstance(k, (int, np.integer)) and not isinstance(k, bool) and 0 <= k < N):
        raise ValueError(f"k: must be an int knot index in [0, {N}) (the half's knots), got {k!r}")


def splice(plan: Plan, half: int, k: int, new_half: PlanHalf) -> Plan:
    """``plan`` with half ``half`` made of its knots 0..k-1 followed by ``new_half`` (the swap at
    ``half_start(half) + k Ts``).

    A ``new_half`` of other than ``N_h - k`` intervals changes the half's length: a lengthened half
    ends later, and the halves after it start that much later (the :class:`Plan`'s timeline follows
    its halves' own knot counts).

    Raises:
        ValueError: naming ``half``, ``k`` or ``new_half`` (:func:`splice_half`).
    """
    spliced = splice_half(plan, half, k, new_half)
    return replace(plan, halves=[spliced if i == half else h for i, h in enumerate(plan.halves)])


def splice_half(plan: Plan, half: int, k: int, new_half: PlanHalf) -> PlanHalf:
    """Half ``half`` of ``plan`` as its knots 0..k-1 followed by ``new_half``, on its own time base.

    ``k + new_half.N`` intervals, t = 0, Ts, ... local to the half (s): the swap is at t = k Ts and
    the half ends at (k + new_half.N) Ts, later than N Ts when the replan lengthened it, and the
    next half starts that much later. Solver fields, cost and clearances are ``new_half``'s (what is
    still ahead). Between knots k-1 and k the state jumps by the deviation the replan corrected: the
    result is the record of the plan in force, not a plan to re-verify.

    Raises:
        ValueError: naming ``half``, ``k`` or ``new_half`` (a Ts other than the plan's).
    """
    if half not in (0, 1) or isinstance(half, bool):
        raise ValueError(f"half: must be 0 or 1, got {half!r}")
    old = plan.halves[half]
    _check_knot(k, old.N)
    if abs(new_half.Ts - plan.Ts) > 1e-9 * plan.Ts:
        raise ValueError(f"new_half: its Ts = {new_half.Ts:g} s differs from the plan's {plan.Ts:g} s")
    x, u = np.vstack([old.x[:k], new_half.x]), np.vstack([old.u[:k], new_half.u])
    return replace(
        new_half,
        t=np.arange(len(x)) * plan.Ts,
        x=x,
        u=u,
        direction=driving_direction(u[:, 0]),
        status=f"spliced at knot {k}: {new_half.status}",
    )
