"""The settings of a working shift (``wl-drake operate``, issue 14)."""

# No ``from __future__ import annotations``: the configuration loader reads the field types.
from dataclasses import dataclass

from wl_drake.model import checks

SHIFT_EXTRA_KNOTS = (25, 50)
"""Knots a shift's replan may add to a half, in turn (5 s, 10 s at Ts = 0.2 s): a shift's halves are as
short as they plan, so a deviation late in a half leaves too little time to plan the rest in its own knots."""

FREE_STARTS = ("warm", "cold", "relaxed")
"""The starts a shift's free-time half may be solved from (:attr:`ShiftSettings.free_starts`)."""


@dataclass
class ShiftSettings:
    """How a shift plans its cycles and books what they moved."""

    n_max_factor: float = 1.5
    """The longest half tried, as a multiple of the site's ``planner.N`` (-): past it a cycle is skipped."""
    search_iterations: int = 300
    """IPOPT's iteration limit per try of the shortest-half search (-)."""
    confirm_iterations: int = 3000
    """The raised limit of the confirming try from the nominal loading pose, when a cycle does not plan (-)."""
    dump_tolerance_m: float = 0.5
    """The rear axle within this distance of the unloading pose when the half ends: the payload is dumped
    into the truck (m); farther, the cycle moved nothing."""
    settle_speed_m_s: float = 0.05
    """The machine is at rest at a cycle's end below this speed (m/s); the next cycle is planned from rest."""
    speed_margin: float = 0.2
    """Fraction of the machine's top speed ``v_max`` and speed rate ``a_max`` held back when a cycle's
    halves are planned (-): the trackers and the replans keep the full limits, so the margin is speed
    left to catch up with the plan. 0 plans at the limits. A half that does not plan with the margin
    is planned without it before the cycle is skipped. In the 20-cycle LPV-MPC shifts
    (docs/operation.md) 0.2 had no safe stop on either site and within 4 % of the most cycles per
    hour (0.1's on the default site: 114.5 against 109.8; 0.1 stopped five times on the quarry)."""
    plan_ahead: bool = True
    """Plan each cycle while the one before it is driven (issue 26), from where that one's plan ends (the
    pile's loading pose): the machine then need not stand while it is planned, and the tracker takes up
    the few decimetres between where it stopped and that pose. False: plan each cycle from the measured
    pose once the machine has stopped, the machine standing while it is planned. The first cycle, and a
    cycle after a skipped one, are planned from the measured pose either way (the machine is at rest)."""
    free_starts: tuple[str, ...] = ("warm", "relaxed")
    """Where a free-time half's solve starts, each solved and the half of fewest knots kept
    (:func:`~wl_drake.planning.shift_cycle.best_free_half`): ``warm`` the last cycle's half moved with the
    truck, ``cold`` the search's guess, ``relaxed`` the points' solution from the search's guess, then
    solved by the outline. IPOPT is local: in the quarry's 20-cycle shift the warm chain alone planned
    3700 knots, warm and relaxed 3571, all three 3569; on the default site all three settings plan 3244
    (docs/operation.md, eighth stop). Each start costs :attr:`plan_latency_s`."""
    plan_latency_s: float = 2.0
    """Simulated time from a cycle's planning request to its plan (s): the on-board planner's time for the
    cycle's two halves, a stated parameter so that a shift repeats (never the measured wall time; the
    wall times are booked beside, ``planning_wall_s``). A plan later than the cycle is due makes the
    machine wait, and the wait is in the cycle's time. 2.0: twice issue 26's target of 1 s per half
    for the free-time planner. It is taken once per start (:attr:`free_starts`) and once more per retry."""
    plan_latency_spread_s: float = 0.0
    """Half-width of a uniform spread added to :attr:`plan_latency_s` (s), drawn per cycle and try from the
    seeded stream ``[seed, 26, cycle]``; the latency is never below 0."""

    return_distance_m: float = 0.5
    """A cycle whose machine ends farther than this from its plan's end, the loading pose (m; a safe
    stop left it short), is followed by a return to that pose (:mod:`wl_drake.planning.shift_return`)
    before the next cycle, whose plan starts there; nearer, the next cycle's tracker takes the offset up."""
    return_heading_rad: float = 0.5
    """As :attr:`return_distance_m`, for the heading: a machine turned farther than this from the loading
    pose's heading (rad) is returned too, however near it stands."""
    return_ahead_m: float = 3.0
    """A K-turn return's first half: this far straight ahead (m), then reversing first into the pile
    (:mod:`wl_drake.planning.shift_return`)."""
    return_latency_s: float = 1.0
    """Simulated time a return's planning takes per half planned or tried (s; forward, reversing first,
    the K-turn's two halves: 1 to 4 of them), the machine held at rest meanwhile: one half's planning at
    issue 26's target of 1 s; the measured wall time is booked beside."""

    def validate(self) -> None:
        """Raise ``ValueError("<field>: <problem>")`` for the first invalid field."""
        checks.in_range(self, "n_max_factor", 1.0, 10.0)
        checks.integer_in(self, "search_iterations", 10, 100_000)
        checks.integer_in(self, "confirm_iterations", 10, 1_000_000)
        checks.positive(self, "dump_tolerance_m", "settle_speed_m_s")
        checks.in_range(self, "speed_margin", 0.0, 0.5)
        if not isinstance(self.plan_ahead, bool):
            raise ValueError(f"plan_ahead: must be true or false, got {self.plan_ahead!r}")
        starts = tuple(self.free_starts)
        if not starts or any(s not in FREE_STARTS for s in starts) or len(set(starts)) != len(starts):
            raise ValueError(f"free_starts: must be distinct names of {', '.join(FREE_STARTS)}, got {starts!r}")
        checks.in_range(self, "plan_latency_s", 0.0, 600.0)
        checks.in_range(self, "plan_latency_spread_s", 0.0, 600.0)
        checks.positive(self, "return_distance_m", "return_ahead_m", "return_heading_rad")
        checks.in_range(self, "return_latency_s", 0.0, 600.0)
