"""What to change when a half is not found: the time (N Ts), the geometry, or the planner's options."""

from __future__ import annotations

import numpy as np

from wl_drake.model import VehicleParams


def failure_hint(start, goal, guess_length_m: float, duration_s: float, p: VehicleParams) -> str:
    """What to change when a half is not found: the time (N Ts) or the geometry.

    The straight line between the poses bounds the path from below; the reverse-then-forward
    guess estimates it (in a cramped site the guess loops wide, so its length alone would
    blame the time for what the geometry does).
    """
    geometry = (
        f"the poses and obstacles may leave no room for a reverse-then-forward path at the "
        f"minimum turning radius {p.min_turning_radius():.2f} m: move the poses apart or the obstacles away"
    )
    straight = float(np.hypot(*(np.asarray(goal[:2]) - np.asarray(start[:2]))))
    if straight / duration_s > 0.5 * p.v_max:
        return (
            f"; N Ts = {duration_s:g} s is too short: even the straight line ({straight:.1f} m) needs a mean "
            f"speed of {straight / duration_s:.2f} m/s: raise planner.N or planner.Ts"
        )
    if guess_length_m / duration_s > 0.5 * p.v_max:
        return (
            f"; the site may be too large for N Ts = {duration_s:g} s (the initial guess, ~{guess_length_m:.1f} m, "
            f"needs a mean speed of {guess_length_m / duration_s:.2f} m/s): raise planner.N or planner.Ts; "
            f"if that does not help, {geometry}"
        )
    return f"; the time is not short, so {geometry}"


def option_hints(free: bool, outline: bool, distance_m: float) -> str:
    """The planner's options that may plan a half that failed: the free-time planner for a fixed half
    (it starts from a search over the site, the fixed one from a local guess), and what the outline
    asks (``distance_m`` of every frame) against the paper's point model (its own site plans only so)."""
    hint = (
        "" if free else "; the free-time planner (`--timing free`) starts from a search over the site and may plan it"
    )
    if outline:
        hint += (
            f"; by the outline every frame keeps {distance_m:g} m from the obstacles (the paper's own site "
            f"plans only by its axle points, `--collision-model points`)"
        )
    return hint
