"""The random conditions of a sweep's runs.

Each run ``i`` draws, uniformly and independently,

* the initial lateral offset of the rear axle (``+-1 m``) and heading offset (``+-0.1 rad``),
* the payload mass (nominal ``+-30 %``),
* the actuator lags (nominal ``+-50 %``): the drivetrain's ``traction_time_constant`` and the
  articulation's ``steering.time_constant``,
* the disturbance / noise / fault seed,

from ``numpy.random.default_rng(seed)`` up front, as row ``i`` of one table of uniforms. Row
``i`` of the table does not depend on ``n`` (the generator fills the table row after row),
so run ``i``'s draw is the same for every controller, on resume and when a sweep is extended
to more runs. The payload and the lags act on the high-fidelity plant only; the kinematic
plant has neither (its runs vary the offsets and the fault seed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from wl_drake.plants import HighFidelityParams
from wl_drake.sim import CycleSettings

_SEED_LIMIT = 2**31 - 1
"""Disturbance seeds are drawn in [0, 2^31 - 1) (the plant's noise generator takes any
non-negative int; a 31-bit range keeps them readable)."""


@dataclass(frozen=True)
class SweepRanges:
    """Half-widths of the uniform draws around the nominal values."""

    lateral_offset_m: float = 1.0
    """Initial lateral offset of the rear axle, uniform in [-a, a] (m), + to the left."""
    heading_offset_rad: float = 0.1
    """Initial heading offset, uniform in [-a, a] (rad)."""
    payload_fraction: float = 0.3
    """Payload mass = nominal (1 + a U[-1, 1]) (dimensionless)."""
    lag_fraction: float = 0.5
    """Each actuator time constant = nominal (1 + a U[-1, 1]), drawn independently."""

    def __post_init__(self) -> None:
        for name in ("lateral_offset_m", "heading_offset_rad", "payload_fraction", "lag_fraction"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name}: must be finite and >= 0, got {v!r}")
        for name in ("payload_fraction", "lag_fraction"):
            if getattr(self, name) >= 1.0:
                raise ValueError(f"{name}: must be < 1 (a mass or time constant must stay > 0)")


@dataclass(frozen=True)
class Draw:
    """The random conditions of run ``run`` (the same for every controller)."""

    run: int
    lateral_offset_m: float
    heading_offset_rad: float
    payload_mass_kg: float
    traction_time_constant_s: float
    steering_time_constant_s: float
    seed: int
    """Disturbance, measurement-noise and fault-injection seed."""

    def settings(self, base: CycleSettings) -> CycleSettings:
        """``base`` with this draw's offsets, seed and high-fidelity parameters."""
        hf = base.highfidelity
        hf = replace(
            hf,
            mass=replace(hf.mass, payload_mass=self.payload_mass_kg),
            drivetrain=replace(hf.drivetrain, traction_time_constant=self.traction_time_constant_s),
            steering=replace(hf.steering, time_constant=self.steering_time_constant_s),
        )
        return replace(
            base,
            lateral_offset=self.lateral_offset_m,
            heading_offset=self.heading_offset_rad,
            seed=self.seed,
            highfidelity=hf,
        )


def nominal_params(base: CycleSettings) -> HighFidelityParams:
    """The high-fidelity parameters the draws scale: ``base.highfidelity``."""
    return base.highfidelity


def draw_runs(
    n: int, seed: int, *, ranges: SweepRanges = SweepRanges(), base: CycleSettings | None = None
) -> list[Draw]:
    """The draws of runs ``0 .. n-1``; ``draw_runs(m, seed)[:n] == draw_runs(n, seed)`` for m > n."""
    if n < 0:
        raise ValueError(f"n: must be >= 0, got {n}")
    nominal = nominal_params(base or CycleSettings())
    rng = np.random.default_rng(seed)
    # One row of 6 uniforms per run, filled row after row: row i is independent of n.
    table = rng.random((n, 6))
    u = 2.0 * table[:, :5] - 1.0
    draws = []
    for i in range(n):
        draws.append(
            Draw(
                run=i,
                lateral_offset_m=float(ranges.lateral_offset_m * u[i, 0]),
                heading_offset_rad=float(ranges.heading_offset_rad * u[i, 1]),
                payload_mass_kg=float(nominal.mass.payload_mass * (1.0 + ranges.payload_fraction * u[i, 2])),
                traction_time_constant_s=float(
                    nominal.drivetrain.traction_time_constant * (1.0 + ranges.lag_fraction * u[i, 3])
                ),
                steering_time_constant_s=float(nominal.steering.time_constant * (1.0 + ranges.lag_fraction * u[i, 4])),
                seed=int(table[i, 5] * _SEED_LIMIT),
            )
        )
    return draws
