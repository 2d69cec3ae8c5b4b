r"""Identified low-order models of a plant's speed loop and articulation servo (``model.json``).

Written by ``wl-drake identify`` (:mod:`wl_drake.analysis.identification` fits them), read by the
trackers' prediction model (:mod:`wl_drake.model.actuators`), one per payload state:

- the speed loop ``v_ref -> v``: ``V(s) / V_ref(s) = K w_n^2 exp(-theta s) / (s^2 + 2 zeta w_n s + w_n^2)``;
- the articulation servo ``gdot_cmd -> gdot``: ``tau gdot' = clip(gdot_cmd, -gdot_max, gdot_max) - gdot``.
"""

# No ``from __future__ import annotations``: the configuration loader reads the field types at run time.

import math
from dataclasses import dataclass, field

import wl_drake.model.checks as checks


@dataclass
class SpeedLoopModel:
    """``v_ref -> v``: ``K w_n^2 exp(-theta s) / (s^2 + 2 zeta w_n s + w_n^2)``."""

    gain: float = 1.0
    """Static gain K (m/s per m/s)."""
    natural_frequency: float = 2.0
    """w_n (rad/s)."""
    damping: float = 1.0
    """zeta (-); above 1 the two real poles are :meth:`time_constants`."""
    dead_time: float = 0.0
    """theta (s)."""

    def validate(self) -> None:
        """Raise ``ValueError("<field>: <problem>")`` for the first invalid field."""
        checks.positive(self, "gain", "natural_frequency", "damping")
        checks.nonnegative(self, "dead_time")

    def time_constants(self) -> tuple[float, float] | None:
        """The two time constants (s), slow first, when ``damping >= 1``; None when oscillatory."""
        zeta, wn = self.damping, self.natural_frequency
        if zeta < 1.0:
            return None
        root = math.sqrt(zeta * zeta - 1.0)
        return 1.0 / (wn * (zeta - root)), 1.0 / (wn * (zeta + root))


@dataclass
class ArticulationModel:
    """``gdot_cmd -> gdot``: ``tau gdot' = clip(gdot_cmd, -gdot_max, gdot_max) - gdot``."""

    time_constant: float = 0.2
    """tau (s)."""
    rate_limit: float = 0.3
    """gdot_max (rad/s). When the plant never limited the rate, the largest rate the fit signal commanded."""

    def validate(self) -> None:
        """Raise ``ValueError("<field>: <problem>")`` for the first invalid field."""
        checks.positive(self, "time_constant", "rate_limit")


@dataclass
class FitQuality:
    """How well a model predicts the plant (variance explained: ``1 - var(y - y_hat) / var(y)``)."""

    speed_variance_explained: float = 0.0
    """On the held-out test signal (-)."""
    speed_rms_error: float = 0.0
    """On the held-out test signal (m/s)."""
    speed_max_error: float = 0.0
    """Largest |v_hat - v| on the held-out test signal (m/s)."""
    articulation_variance_explained: float = 0.0
    """On the held-out test signal (-)."""
    articulation_rms_error: float = 0.0
    """On the held-out test signal (rad/s)."""
    articulation_max_error: float = 0.0
    """Largest |gdot_hat - gdot| on the held-out test signal (rad/s)."""
    speed_variance_explained_fit: float = 0.0
    """On the fit signal (-), for comparison with the held-out figure."""
    articulation_variance_explained_fit: float = 0.0
    """On the fit signal (-)."""


@dataclass
class PayloadStateModel:
    """The models of one payload state and their fit."""

    speed: SpeedLoopModel = field(default_factory=SpeedLoopModel)
    articulation: ArticulationModel = field(default_factory=ArticulationModel)
    quality: FitQuality = field(default_factory=FitQuality)


@dataclass
class IdentifiedModel:
    """A plant's identified speed loop and articulation servo, empty and loaded (``model.json``)."""

    plant: str = "highfidelity"
    """The plant identified (an installed plant's name, ``wl_drake.sim.plant_names()``)."""
    seed: int = 0
    """The plant's seed (ground field and noise of the high-fidelity plant)."""
    sample_period: float = 0.01
    """Grid of the signals the model was fitted on (s)."""
    empty: PayloadStateModel = field(default_factory=PayloadStateModel)
    loaded: PayloadStateModel = field(default_factory=PayloadStateModel)

    def validate(self) -> None:
        """Raise ``ValueError("<field>: <problem>")`` for the first invalid field."""
        if not self.plant.strip():
            raise ValueError("plant: must name the plant identified, got an empty name")
        checks.positive(self, "sample_period")

    def state(self, loaded: bool) -> PayloadStateModel:
        """The model of the loaded or of the empty machine."""
        return self.loaded if loaded else self.empty
