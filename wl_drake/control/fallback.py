"""The command sequence a tracker applies when its step fails (solver failure, bad measurement).

The previous sequence shifted by one step, its free last slot filled with the plan's input at
that time, so that after N failures in a row the plan's inputs are applied feed-forward; the
plan's inputs when there is no previous sequence. The articulation rate is braked when holding
it would carry |gamma| past gamma_max, and the sequence is clipped to the input (and rate)
bounds, so the command is always finite and admissible.
"""

from __future__ import annotations

import math

import numpy as np

from wl_drake.control.preview import NominalWindow
from wl_drake.model import VehicleParams


def fallback_sequence(
    u_last: np.ndarray,
    prev_seq: np.ndarray | None,
    window: NominalWindow,
    gamma_meas: float,
    p: VehicleParams,
    Ts: float,
    *,
    rate_limited: bool,
) -> np.ndarray:
    """The sequence (N, 2) to apply after a failed step.

    ``u_last``: the command in force; ``prev_seq``: the previous step's sequence, or None;
    ``gamma_meas``: the measured articulation angle (rad; NaN when the measurement is bad);
    ``rate_limited``: bound |u(i) - u(i-1)| by [a_max, gddot_max] Ts (the 'physical' formulation).
    """
    seq = np.vstack([prev_seq[1:], window.u[-1:]]) if prev_seq is not None else window.u.copy()
    if math.isfinite(gamma_meas):
        seq[0, 1] = articulation_guard(
            seq[0, 1], gamma_meas, float(u_last[1]), p, Ts, p.gddot_max * Ts if rate_limited else math.inf
        )
    seq = np.clip(seq, -p.input_max, p.input_max)
    if rate_limited:
        step = p.input_rate_max * Ts
        prev = u_last
        for i in range(len(seq)):
            seq[i] = np.clip(seq[i], prev - step, prev + step)
            prev = seq[i]
    return seq


def articulation_guard(gdot: float, gamma: float, gdot_last: float, p: VehicleParams, Ts: float, step: float) -> float:
    """``gdot``, or a braked rate when holding ``gdot`` one period and then braking at ``step``
    per period would carry |gamma| past gamma_max.

    Braking from rate c at ``step`` per period takes n = floor(c / step) periods and travels
    ``Ts (c + n c - step n (n + 1) / 2)``; without a rate bound (``step`` infinite) the rate
    stops at once.
    """
    sign = 1.0 if gdot > 0 else -1.0
    c = abs(gdot)
    if c == 0.0:
        return gdot
    n = math.floor(c / step) if math.isfinite(step) else 0
    travel = Ts * (c + n * c - step * n * (n + 1) / 2)
    if sign * gamma + travel <= p.gamma_max:
        return gdot
    return sign * max(sign * gdot_last - step, 0.0) if math.isfinite(step) else 0.0
