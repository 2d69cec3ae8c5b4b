"""The contract of a tracker core: a pure receding-horizon problem, no Context.

:class:`~wl_drake.control.tracker.MpcTracker` feeds a core the plan's window, the measured
state and speed and the input in force, and holds the first input of the sequence it returns.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from wl_drake.control.disturbance import ND
from wl_drake.control.prediction_model import actuator_models
from wl_drake.control.preview import NominalWindow
from wl_drake.control.settings import MpcSettings
from wl_drake.model import ActuatorModel, Rectangle, VehicleParams


@dataclass
class StepOutcome:
    """What a tracker core returns for one update."""

    u_seq: np.ndarray
    """Absolute input sequence u*(i) + u_e(i), (N, 2), or NaN on failure."""
    success: bool
    status: str
    """A name of :data:`~wl_drake.control.tracker.STEP_STATUSES` (Drake's ``SolutionResult`` names)."""
    front: bool
    """The front-axle representation was used."""


class TrackerCore(ABC):
    """A pure tracking problem: no Context, unit-testable alone.

    The registry (:mod:`wl_drake.control.registry`) builds a core as
    ``Core(settings, vehicle, Ts, **extras)``, passing the extras its constructor accepts
    (``obstacles``, ``actuators``, ``options``); a subclass that keeps this constructor gets
    ``obstacles`` and ``actuators``. Class attributes a subclass may set: ``label`` (its printed
    name in tables and figures), ``color`` (a matplotlib colour for its figures; without one it
    gets one from a fallback cycle), ``Options`` (a dataclass of its own settings, read from
    ``trackers: {NAME: {...}}`` of a settings file through the strict loader and passed as
    ``options``), ``solver_name(settings)`` (the solver the metrics name).
    """

    name = "tracker"
    label: str | None = None
    """Printed name ('LPV-MPC'); None: the registered name."""
    color: str | None = None
    """Colour of its runs in figures and recordings; None: the built-in colour or the fallback cycle."""
    Options: type | None = None
    """Dataclass of the tracker's own settings (``trackers: {NAME: {...}}``), or None."""

    @classmethod
    def solver_name(cls, settings: MpcSettings) -> str:
        """The solver the metrics name for this tracker (the QP solver of LPV-/LTI-MPC)."""
        return settings.qp.solver

    @classmethod
    def metrics(cls, settings: MpcSettings) -> dict:
        """Settings of this tracker that its metrics record beside the shared ones (none by default)."""
        return {}

    def __init__(
        self,
        settings: MpcSettings,
        vehicle: VehicleParams,
        Ts: float,
        *,
        obstacles: list[Rectangle] = (),
        actuators: tuple[ActuatorModel, ActuatorModel] | None = None,
    ):
        self.settings, self.vehicle, self.Ts = settings, vehicle, Ts
        self.obstacles = list(obstacles)
        """The site's obstacle rectangles, for the clearance rows (``MpcSettings.obstacle_rows``)."""
        if actuators is None:
            actuators = actuator_models(settings, Ts)
        if actuators[0].m != actuators[1].m:
            raise ValueError("actuators: the prediction models of the two halves must have the same state dimension")
        self.actuators = tuple(actuators)
        """The prediction model of each half (:func:`~wl_drake.control.prediction_model.actuator_models`)."""

    def obstacles_of(self, window: NominalWindow) -> list[Rectangle]:
        """The rectangles a step's clearance rows keep from: the window's (the site in force), else
        :attr:`obstacles`."""
        return self.obstacles if window.obstacles is None else window.obstacles

    @property
    def estimate_dim(self) -> int:
        """Length of the ``estimate`` a :class:`~wl_drake.control.estimator.DisturbanceEstimator` gives:
        the actuator states, then the disturbances."""
        return self.actuators[0].m + ND

    def split_estimate(
        self, estimate: np.ndarray | None, actuator: ActuatorModel
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """(actuator states, disturbances) of an estimate, or (None, None) without one."""
        if estimate is None:
            return None, None
        m = actuator.m
        return estimate[:m], estimate[m : m + ND]

    @abstractmethod
    def step(
        self,
        window: NominalWindow,
        x_meas: np.ndarray,
        u_last: np.ndarray,
        v_meas: float | None = None,
        *,
        warm_start: np.ndarray | None = None,
        estimate: np.ndarray | None = None,
    ) -> StepOutcome:
        """One receding-horizon step from the measured rear-axle state (and speed).

        ``u_last``: the command in force; ``warm_start``: the input sequence (N, 2) of the
        previous step when that step solved (cores that iterate start from it shifted);
        ``estimate``: an estimator's actuator states and disturbances (:attr:`estimate_dim`), or None.
        """
