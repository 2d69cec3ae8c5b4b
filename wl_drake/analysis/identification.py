r"""System identification of a plant's speed loop and articulation servo, per payload state.

The experiments (:mod:`wl_drake.analysis.identification_runs`) drive the plant through the ports
the trackers use: ``v_ref`` through the :class:`~wl_drake.control.SpeedController` into
``traction_cmd``, and ``articulation_rate_cmd``. Per payload state (empty, loaded) two low-order
models are fitted by least squares (``scipy.optimize.least_squares``, a runtime dependency) on the
fit signal alone:

- the speed loop ``v_ref -> v``, second order with dead time::

      V(s) / V_ref(s) = K w_n^2 exp(-theta s) / (s^2 + 2 zeta w_n s + w_n^2)

- the articulation servo ``gdot_cmd -> gdot``, a first-order lag behind a rate limit::

      tau gdot' = clip(gdot_cmd, -gdot_max, gdot_max) - gdot

Both are simulated exactly for commands that are linear between the samples (first-order-hold
discretisation, the dead time as a shift of the interpolated command), starting in steady state
with the first command. The fit is reported on the held-out test signal as the variance explained
``1 - var(y - y_hat) / var(y)``, with the RMS and largest error. A gradient fit from a few fixed
starts (the best kept) is deterministic, so a seed gives the same ``model.json`` every time.
"""

# No ``from __future__ import annotations``: the configuration loader reads the field types at run time.

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import lfilter, lfilter_zi

from wl_drake import strict_json
from wl_drake.analysis.identification_runs import (
    PAYLOAD_STATES,
    ExperimentRun,
    fit_signal,
    held_out_signal,
    make_identification_plant,
    residual_figure,
    run_experiment,
)
from wl_drake.model import (
    ArticulationModel,
    FitQuality,
    IdentifiedModel,
    PayloadStateModel,
    SpeedLoopModel,
    VehicleParams,
    expm,
)
from wl_drake.sim import CycleSettings
from wl_drake.store.outputs import write_text_atomic

MODEL_NAME = "model.json"
FIGURE_NAME = "identification.png"

_DECIMALS = 6
"""Decimals of the numbers written to ``model.json`` (far below the fit's own uncertainty)."""


@dataclass(frozen=True)
class Identification:
    """An identified model with the experiments it came from (for the residual figure)."""

    model: IdentifiedModel
    fit_runs: dict[str, ExperimentRun]
    """Per payload state, the response to the fit signal."""
    test_runs: dict[str, ExperimentRun]
    """Per payload state, the response to the held-out test signal."""


# -- simulating the models ---------------------------------------------------------------------


def _uniform_step(time: np.ndarray) -> float:
    time = np.asarray(time, float)
    dt = float(time[1] - time[0]) if len(time) >= 2 else 0.0
    if dt <= 0.0 or not np.allclose(np.diff(time), dt, rtol=1e-6, atol=1e-9):
        raise ValueError("time: must be a uniform increasing grid of at least two samples")
    return dt


def _filter(a_c: np.ndarray, b_c: np.ndarray, c_c: np.ndarray, time: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The single-input, single-output system ``x' = A x + B u, y = C x`` (one or two states) on ``u``,
    linear between the samples (exact first-order-hold discretisation), from steady state at ``u[0]``."""
    n, dt = len(a_c), _uniform_step(time)
    block = np.zeros((n + 2, n + 2))
    block[:n, :n], block[:n, n], block[n, n + 1] = a_c * dt, b_c * dt, 1.0  # the input's slope, per sample
    e = expm(block)
    phi, gamma1, gamma2 = e[:n, :n], e[:n, n], e[:n, n + 1]
    b_d, d_d = gamma1 - gamma2 + phi @ gamma2, float(c_c @ gamma2)  # the state xi = x - gamma2 u
    if n == 1:
        den = np.array([1.0, -phi[0, 0]])
        num = d_d * den + np.array([0.0, c_c[0] * b_d[0]])
    else:  # C adj(zI - phi) b_d / det(zI - phi) + d_d
        den = np.array([1.0, -np.trace(phi), phi[0, 0] * phi[1, 1] - phi[0, 1] * phi[1, 0]])
        constant = c_c[0] * (-phi[1, 1] * b_d[0] + phi[0, 1] * b_d[1]) + c_c[1] * (
            phi[1, 0] * b_d[0] - phi[0, 0] * b_d[1]
        )
        num = d_d * den + np.array([0.0, c_c @ b_d, constant])
    return lfilter(num, den, u, zi=lfilter_zi(num, den) * u[0])[0]


def speed_response(model: SpeedLoopModel, time, v_ref) -> np.ndarray:
    """Speed (m/s) of the speed-loop model on the command ``v_ref`` sampled at ``time`` (uniform)."""
    time, v_ref = np.asarray(time, float), np.asarray(v_ref, float)
    delayed = np.interp(time - model.dead_time, time, v_ref)
    wn = model.natural_frequency
    a_c = np.array([[0.0, 1.0], [-wn * wn, -2.0 * model.damping * wn]])
    return _filter(a_c, np.array([0.0, model.gain * wn * wn]), np.array([1.0, 0.0]), time, delayed)


def articulation_response(model: ArticulationModel, time, rate_cmd) -> np.ndarray:
    """Articulation rate (rad/s) of the servo model on ``rate_cmd`` sampled at ``time`` (uniform)."""
    time = np.asarray(time, float)
    limited = np.clip(np.asarray(rate_cmd, float), -model.rate_limit, model.rate_limit)
    tau = model.time_constant
    return _filter(np.array([[-1.0 / tau]]), np.array([1.0 / tau]), np.array([1.0]), time, limited)


def predict(model: PayloadStateModel, time, v_ref, rate_cmd) -> tuple[np.ndarray, np.ndarray]:
    """(speed, articulation rate) of one payload state's model on the commands sampled at ``time``."""
    return speed_response(model.speed, time, v_ref), articulation_response(model.articulation, time, rate_cmd)


def variance_explained(measured, predicted) -> float:
    """``1 - var(measured - predicted) / var(measured)`` (1: perfect; 0: no better than the mean)."""
    measured = np.asarray(measured, float)
    return float(1.0 - np.var(measured - np.asarray(predicted, float)) / np.var(measured))


def fit_quality(model: PayloadStateModel, test: ExperimentRun, fit: ExperimentRun | None = None) -> FitQuality:
    """The fit of ``model`` on the held-out ``test`` run (and, when given, on the ``fit`` run)."""
    speed, rate = predict(model, test.signal.time, test.signal.v_ref, test.signal.rate_cmd)
    quality = FitQuality(
        speed_variance_explained=variance_explained(test.speed, speed),
        speed_rms_error=float(np.sqrt(np.mean((speed - test.speed) ** 2))),
        speed_max_error=float(np.max(np.abs(speed - test.speed))),
        articulation_variance_explained=variance_explained(test.articulation_rate, rate),
        articulation_rms_error=float(np.sqrt(np.mean((rate - test.articulation_rate) ** 2))),
        articulation_max_error=float(np.max(np.abs(rate - test.articulation_rate))),
    )
    if fit is not None:
        fit_speed, fit_rate = predict(model, fit.signal.time, fit.signal.v_ref, fit.signal.rate_cmd)
        quality.speed_variance_explained_fit = variance_explained(fit.speed, fit_speed)
        quality.articulation_variance_explained_fit = variance_explained(fit.articulation_rate, fit_rate)
    return quality


# -- fitting ------------------------------------------------------------------------------------


def _best_fit(residuals, starts, lower, upper) -> np.ndarray:
    """The least-squares solution of ``residuals`` from the best of ``starts`` (bounded, deterministic)."""
    best = None
    for x0 in starts:
        result = least_squares(
            residuals,
            np.clip(x0, lower, upper),
            bounds=(lower, upper),
            x_scale="jac",
            diff_step=1e-6,
            xtol=1e-10,
            ftol=1e-10,
            gtol=1e-10,
        )
        if best is None or result.cost < best.cost:
            best = result
    return best.x


def fit_speed_loop(run: ExperimentRun) -> SpeedLoopModel:
    """The speed-loop model that best fits ``run`` (gain, w_n, zeta, theta)."""
    t, u = run.signal.time, run.signal.v_ref

    def model_of(x) -> SpeedLoopModel:
        return SpeedLoopModel(gain=x[0], natural_frequency=x[1], damping=x[2], dead_time=x[3])

    def residuals(x):
        return speed_response(model_of(x), t, u) - run.speed

    lower, upper = [0.2, 0.05, 0.05, 0.0], [5.0, 50.0, 5.0, 2.0]
    starts = [[1.0, wn, zeta, 0.1] for wn in (0.5, 2.0, 5.0) for zeta in (0.6, 1.5)]
    return model_of([float(v) for v in _best_fit(residuals, starts, lower, upper)])


def fit_articulation(run: ExperimentRun) -> ArticulationModel:
    """The articulation-servo model that best fits ``run`` (tau, gdot_max)."""
    t, u = run.signal.time, run.signal.rate_cmd
    largest = float(np.max(np.abs(u)))

    def model_of(x) -> ArticulationModel:
        return ArticulationModel(time_constant=x[0], rate_limit=x[1])

    def residuals(x):
        return articulation_response(model_of(x), t, u) - run.articulation_rate

    # The limit has no gradient above the largest command: it starts at the largest rate reached.
    reached = float(np.max(np.abs(run.articulation_rate)))
    lower, upper = [1e-3, 0.01], [5.0, largest]
    starts = [[tau, reached] for tau in (0.05, 0.3)]
    return model_of([float(v) for v in _best_fit(residuals, starts, lower, upper)])


def run_identification(
    plant: str, vehicle: VehicleParams, *, seed: int = 0, settings: CycleSettings | None = None, progress=None
) -> Identification:
    """Run the experiments on ``plant`` (an installed plant, :func:`wl_drake.sim.plant_names`) and fit the models.

    ``settings`` supply the plant's parameters and the speed controller's (default: the defaults);
    ``progress``: a callback taking one line per experiment (None: silent).
    """
    settings = settings or CycleSettings()
    states, fit_runs, test_runs = {}, {}, {}
    for state in PAYLOAD_STATES:
        loaded = state == "loaded"
        runs = []
        for name, signal in (("fit", fit_signal()), ("test", held_out_signal())):
            if progress is not None:
                progress(f"identify {plant}, {state}: {name} signal ({signal.time[-1]:.0f} s) ...")
            machine = make_identification_plant(plant, vehicle, settings, loaded=loaded, seed=seed)
            runs.append(run_experiment(machine, signal, speed_params=settings.speed_controller))
        fit_runs[state], test_runs[state] = runs
        model = PayloadStateModel(speed=fit_speed_loop(runs[0]), articulation=fit_articulation(runs[0]))
        model.quality = fit_quality(model, runs[1], runs[0])
        states[state] = _rounded(model)
    model = IdentifiedModel(plant=plant, seed=seed, sample_period=float(fit_signal().time[1]), **states)
    return Identification(model=model, fit_runs=fit_runs, test_runs=test_runs)


def identify(
    plant: str, vehicle: VehicleParams, *, seed: int = 0, settings: CycleSettings | None = None, progress=None
) -> IdentifiedModel:
    """The identified model of ``plant`` (see :func:`run_identification`)."""
    return run_identification(plant, vehicle, seed=seed, settings=settings, progress=progress).model


# -- saving and loading -------------------------------------------------------------------------


def _round(x: float) -> float:
    return round(float(x), _DECIMALS) + 0.0  # + 0.0: no "-0.0"


def _rounded(obj):
    """A copy of a dataclass tree with every float rounded as ``model.json`` holds it."""
    changes = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            changes[f.name] = _rounded(value)
        elif isinstance(value, float):
            changes[f.name] = _round(value)
    return dataclasses.replace(obj, **changes)


def model_json(model: IdentifiedModel) -> str:
    """The text of ``model.json``."""
    return strict_json.dumps(dataclasses.asdict(_rounded(model)), indent=2) + "\n"


def save_model(model: IdentifiedModel, path) -> Path:
    """Write ``model`` as JSON to ``path`` (atomically); returns the path."""
    path = Path(path)
    write_text_atomic(path, model_json(model))
    return path


def write_identification(folder, identification: Identification) -> list[Path]:
    """Write ``model.json`` and the residual figure ``identification.png`` into ``folder``."""
    folder = Path(folder)
    model = identification.model
    predictions = {
        state: predict(model.state(state == "loaded"), run.signal.time, run.signal.v_ref, run.signal.rate_cmd)
        for state, run in identification.test_runs.items()
    }
    figure = residual_figure(
        identification.test_runs, predictions, title=f"identified model of the {model.plant} plant (seed {model.seed})"
    )
    figure.savefig(folder / FIGURE_NAME, dpi=110)
    return [save_model(model, folder / MODEL_NAME), folder / FIGURE_NAME]
