r"""The three plants on the same open-loop inputs: where the kinematic, high-fidelity and multibody plants agree.

Every plant is driven the way the trackers drive it (issue 16's cross-check)::

    commands --[v_ref]--> SpeedController --[traction_cmd]--> plant --[speed]--> SpeedController
        \--------------[articulation_rate_cmd]-----------------> plant

with piecewise-constant commands (held from each instant), from rest, in three cases
(:data:`CASES`):

- ``speed_step``: v_ref 0 -> 1.2 m/s at 0.5 s, held to a steady state, then -> -1.2 m/s at 25 s (a
  reversal) until 50 s, gdot = 0;
- ``articulation_step``: v_ref 0.5 m/s throughout, gdot 0 -> +0.2 rad/s over 3-4.5 s, held,
  then -0.2 rad/s over 6.5-8 s (below the 0.3 rad/s flow limit, gamma 0 -> 0.3 -> 0 rad);
- ``cycle``: the planned cycle's inputs, v* as v_ref and gdot* as the rate command
  (:func:`wl_drake.plants.multibody.harness.plan_inputs`), payload dumped at the end of the first half.

The steps run loaded (payload on board throughout, ``payload_until_s`` = +1e3 s) and empty (-1e3 s) on
the high-fidelity and multibody plants; the kinematic plant has no payload, so its one run stands
for both. The high-fidelity plant runs with its ground disturbances off (:func:`crosscheck_settings`):
the multibody ground is flat and uniform, and the comparison is of the models, not of one rough site.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from wl_drake import plugins
from wl_drake.analysis.metrics import polyline_distance
from wl_drake.control import SpeedController
from wl_drake.model import VehicleParams
from wl_drake.planning import Plan
from wl_drake.plants.multibody.harness import plan_inputs
from wl_drake.sim import CycleSettings, make_plant, plant_spec

LOG_PERIOD = 0.01
"""Log period of every run (s)."""
LOADED_UNTIL_S, EMPTY_UNTIL_S = 1e3, -1e3
"""``payload_until_s`` of a loaded (payload on board throughout) and an empty (dumped long before 0) run."""
PAYLOADS = ("loaded", "empty")
CASES = ("speed_step", "articulation_step", "cycle")

SPEED_STEP = ((0.0, 0.0), (0.5, 1.2), (25.0, -1.2))
"""(time s, v_ref m/s) of the speed step; gdot = 0. The PI loop's slow closed-loop pole (~K_i / K_p =
0.1 1/s) needs ~20 s to settle a load the feed-forward does not expect: hence the long holds."""
SPEED_STEP_DURATION_S = 50.0
TRANSIENT_AFTER_S = 5.0
"""The forward step's error is also given this long after the step (s), before the integrator has removed it."""
ARTICULATION_SPEED = 0.5
"""v_ref of the articulation step (m/s), from t = 0."""
ARTICULATION_STEP = ((0.0, 0.0), (3.0, 0.2), (4.5, 0.0), (6.5, -0.2), (8.0, 0.0))
"""(time s, gdot_cmd rad/s) of the articulation step: below the steering's 0.3 rad/s flow limit."""
ARTICULATION_STEP_DURATION_S = 10.0
STEADY_WINDOW_S = 1.0
"""A step's steady error is the mean over the last this-many seconds before the next step (s)."""


@dataclass(frozen=True)
class Inputs:
    """Open-loop commands [v_ref, gdot_cmd], each held from its instant."""

    times: np.ndarray
    commands: np.ndarray
    """(n, 2)."""
    duration: float
    initial_state: tuple = (0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Response:
    """The logged run of one plant on :class:`Inputs` (rows: log instants)."""

    plant: str
    time: np.ndarray
    x: np.ndarray
    """True rear-axle state [x_r, y_r, theta, gamma], (K, 4)."""
    speed: np.ndarray
    """True speed (m/s), (K,)."""
    command: np.ndarray
    """Held commands [v_ref, gdot_cmd], (K, 2)."""


def speed_step_inputs() -> Inputs:
    """:data:`SPEED_STEP` as :class:`Inputs`."""
    return Inputs(
        np.array([t for t, _ in SPEED_STEP]), np.array([[v, 0.0] for _, v in SPEED_STEP]), SPEED_STEP_DURATION_S
    )


def articulation_step_inputs() -> Inputs:
    """:data:`ARTICULATION_STEP` at :data:`ARTICULATION_SPEED` as :class:`Inputs`."""
    return Inputs(
        np.array([t for t, _ in ARTICULATION_STEP]),
        np.array([[ARTICULATION_SPEED, r] for _, r in ARTICULATION_STEP]),
        ARTICULATION_STEP_DURATION_S,
    )


def cycle_inputs(plan: Plan) -> Inputs:
    """The planned cycle's inputs [v*, gdot*] from its loading pose, for its whole duration."""
    times, commands = plan_inputs(plan)
    return Inputs(times, commands, plan.end_time, tuple(plan.halves[0].x[0]))


def crosscheck_settings(settings: CycleSettings | None = None) -> CycleSettings:
    """``settings`` (default: the defaults) with the high-fidelity ground disturbances off (flat ground)."""
    settings = settings or CycleSettings()
    return dataclasses.replace(settings, highfidelity=dataclasses.replace(settings.highfidelity, disturbances=False))


def _plant(name: str, vehicle: VehicleParams, settings: CycleSettings, payload_until_s: float):
    # make_plant reads the vehicle off a scenario and the payload instant off a plan (its half
    # duration): stand-ins carry just those, so that the cross-check builds the plants the cycle does.
    return make_plant(
        name, SimpleNamespace(vehicle=vehicle), SimpleNamespace(half_end=lambda half: payload_until_s), settings
    )


def simulate(
    name: str, inputs: Inputs, *, vehicle: VehicleParams, settings: CycleSettings, payload_until_s: float
) -> Response:
    """Run plant ``name`` (an installed plant) on ``inputs`` from rest, the speed loop closed."""
    plant = _plant(name, vehicle, settings, payload_until_s)
    times, commands = np.asarray(inputs.times, float), np.asarray(inputs.commands, float)
    if times[-1] < inputs.duration:  # ZeroOrderHold holds the last value only up to its last instant
        times, commands = np.append(times, inputs.duration + 1.0), np.vstack([commands, commands[-1]])
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    source = builder.AddNamedSystem("commands", TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, commands.T)))
    split = builder.AddNamedSystem("split", Demultiplexer(2))
    loop = builder.AddNamedSystem("speed_controller", SpeedController(params=settings.speed_controller))
    builder.Connect(source.get_output_port(), split.get_input_port())
    builder.Connect(split.get_output_port(0), loop.GetInputPort("v_ref"))  # Demultiplexer ports are unnamed
    builder.Connect(plant.GetOutputPort("speed"), loop.GetInputPort("speed"))
    builder.Connect(loop.GetOutputPort("traction_cmd"), plant.GetInputPort("traction_cmd"))
    builder.Connect(split.get_output_port(1), plant.GetInputPort("articulation_rate_cmd"))
    logs = [
        LogVectorOutput(port, builder, LOG_PERIOD)
        for port in (plant.GetOutputPort("true_state"), plant.GetOutputPort("true_speed"), source.get_output_port())
    ]
    simulator = Simulator(builder.Build())
    root = simulator.get_mutable_context()
    plant.set_initial_state(plant.GetMyMutableContextFromRoot(root), inputs.initial_state, 0.0)
    simulator.Initialize()
    # The multibody plant dumps its payload only when stepped through its own advance_to.
    plant.advance_to(simulator, inputs.duration)
    state, speed, command = (log.FindLog(root) for log in logs)
    return Response(name, state.sample_times(), state.data().T, speed.data()[0], command.data().T)


def _runs(name: str, inputs: Inputs, payload_until, **kw) -> dict:
    # A plant without a payload (the kinematic one): one run stands for both payload states.
    if not plant_spec(name).has_payload:
        run = simulate(name, inputs, payload_until_s=0.0, **kw)
        return dict.fromkeys(payload_until, run)
    return {p: simulate(name, inputs, payload_until_s=until, **kw) for p, until in payload_until.items()}


@dataclass
class CrossCheck:
    """Every run of the cross-check and the tables of their differences."""

    responses: dict
    """``responses[case][payload][plant]``: a :class:`Response` (the cycle's payload key is ``"cycle"``)."""
    plan: Plan
    step_rows: list
    """Per plant and payload: the step responses' numbers (:func:`step_rows`)."""
    pair_rows: list
    """Per case, payload and pair of plants (and the plan, in the cycle): their differences (:func:`pair_rows`)."""

    def markdown(self) -> str:
        """Both tables as markdown."""
        return markdown_table(self.step_rows, STEP_COLUMNS) + "\n\n" + markdown_table(self.pair_rows, PAIR_COLUMNS)


def run_crosscheck(plan: Plan, *, settings: CycleSettings | None = None, plants=None) -> CrossCheck:
    """All cases on every plant of ``plants`` (default: wl-drake's three); ``settings`` as
    :func:`crosscheck_settings` makes them."""
    settings = crosscheck_settings(settings)
    plants = plugins.builtin_names(plugins.PLANTS) if plants is None else plants
    kw = dict(vehicle=plan.vehicle_params(), settings=settings)
    steps = {"loaded": LOADED_UNTIL_S, "empty": EMPTY_UNTIL_S}
    responses = {
        "speed_step": {p: {} for p in PAYLOADS},
        "articulation_step": {p: {} for p in PAYLOADS},
        "cycle": {"cycle": {}},
    }
    for name in plants:
        for case, inputs in (("speed_step", speed_step_inputs()), ("articulation_step", articulation_step_inputs())):
            for payload, run in _runs(name, inputs, steps, **kw).items():
                responses[case][payload][name] = run
        # The cycle's payload is on board for the first half (the cycle builder's payload_until_s).
        responses["cycle"]["cycle"][name] = simulate(name, cycle_inputs(plan), payload_until_s=plan.half_end(0), **kw)
    return CrossCheck(responses, plan, step_rows(responses), pair_rows(responses, plan))


# -- the numbers ---------------------------------------------------------------------------------


def step_metrics(time, v, *, start: float, end: float, before: float, after: float) -> dict:
    """The response of ``v`` to a step of the reference ``before`` -> ``after`` at ``start``, up to ``end``:
    10-90 % rise time (s), overshoot (% of the step), the error :data:`TRANSIENT_AFTER_S` after the
    step and the steady error (mean over the last :data:`STEADY_WINDOW_S` s before ``end``), both
    in % of ``|after|``."""
    seg = (time >= start) & (time < end)
    t, frac = time[seg], (v[seg] - before) / (after - before)
    rise = t[np.argmax(frac >= 0.9)] - t[np.argmax(frac >= 0.1)] if frac.max() >= 0.9 else np.nan
    steady = v[seg & (time >= end - STEADY_WINDOW_S)].mean()
    later = np.interp(start + TRANSIENT_AFTER_S, time, v)
    return {
        "rise_s": float(rise),
        "overshoot_pct": float(100.0 * max(0.0, frac.max() - 1.0)),
        "later_error_pct": float(100.0 * (later - after) / abs(after)),
        "steady_error_pct": float(100.0 * (steady - after) / abs(after)),
    }


def articulation_lag(response: Response) -> float:
    """Delay of gamma behind the integral of the rate command, where the first ramp reaches half its angle (s)."""
    t, rate = response.time, response.command[:, 1]
    ideal = response.x[0, 3] + np.concatenate([[0.0], np.cumsum(rate[:-1] * np.diff(t))])
    half = 0.5 * ARTICULATION_STEP[1][1] * (ARTICULATION_STEP[2][0] - ARTICULATION_STEP[1][0])
    gamma = response.x[:, 3]
    return float(
        np.interp(half, gamma[t < ARTICULATION_STEP[2][0] + 1.0], t[t < ARTICULATION_STEP[2][0] + 1.0])
        - np.interp(half, ideal[t < ARTICULATION_STEP[2][0]], t[t < ARTICULATION_STEP[2][0]])
    )


def step_rows(responses: dict) -> list[dict]:
    """One row per plant and payload state: speed step (forward, reversal), articulation step."""
    _, (t1, v1), (t2, v2) = SPEED_STEP
    rows = []
    for payload in PAYLOADS:
        for name, run in responses["speed_step"][payload].items():
            without = not plant_spec(name).has_payload
            if without and payload != PAYLOADS[0]:
                continue
            art = responses["articulation_step"][payload][name]
            forward = step_metrics(run.time, run.speed, start=t1, end=t2, before=0.0, after=v1)
            reverse = step_metrics(run.time, run.speed, start=t2, end=SPEED_STEP_DURATION_S, before=v1, after=v2)
            rows.append(
                {
                    "plant": name,
                    "payload": "none" if without else payload,
                    **{f"fwd_{k}": val for k, val in forward.items()},
                    **{f"rev_{k}": val for k, val in reverse.items()},
                    "art_lag_s": articulation_lag(art),
                    "art_gamma_max": float(art.x[:, 3].max()),
                    "art_heading_change": float(art.x[-1, 2] - art.x[0, 2]),
                    "art_distance_m": float(travelled(art)[-1]),
                }
            )
    return rows


def plan_response(plan: Plan, time: np.ndarray) -> Response:
    """The plan's own states (linear between knots) and held v* at ``time``, as a :class:`Response`."""
    t = np.concatenate([h.t + plan.half_start(k) for k, h in enumerate(plan.halves)])
    x = np.vstack([h.x for h in plan.halves])
    keep = np.concatenate([[True], np.diff(t) > 1e-9])  # the halves share their end knot
    times, inputs = plan_inputs(plan)
    held = np.clip(np.searchsorted(times, time + 1e-9) - 1, 0, len(times) - 1)
    xs = np.column_stack([np.interp(time, t[keep], x[keep, i]) for i in range(4)])
    return Response("plan", time, xs, inputs[held, 0], inputs[held])


def travelled(response: Response) -> np.ndarray:
    """Distance the rear axle has travelled at each log instant (m), forwards and backwards alike."""
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(response.x[:, :2], axis=0).T))])


def path_deviation(a: Response, b: Response) -> float:
    """Largest distance of the rear axle of the run that travelled less from the other run's path (m).

    The paths' shapes, whatever the speeds along them: time and the longer run's extra length left out.
    """
    short, long = sorted((a, b), key=lambda run: travelled(run)[-1])
    return float(polyline_distance(short.x[:, :2], long.x[:, :2]).max())


def differences(a: Response, b: Response) -> dict:
    """Largest differences of two runs at equal times, at equal distance travelled, and at the end."""
    t = a.time[a.time <= min(a.time[-1], b.time[-1]) + 1e-9]
    xb = np.column_stack([np.interp(t, b.time, b.x[:, i]) for i in range(4)])
    xa, va, vb = a.x[: len(t)], a.speed[: len(t)], np.interp(t, b.time, b.speed)
    gap = np.hypot(xa[:, 0] - xb[:, 0], xa[:, 1] - xb[:, 1])
    return {
        "max_dv": float(np.abs(va - vb).max()),
        "max_dgamma": float(np.abs(xa[:, 3] - xb[:, 3]).max()),
        "max_gap_m": float(gap.max()),
        "path_deviation_m": path_deviation(a, b),
        "final_gap_m": float(gap[-1]),
        "final_dtheta": float(np.angle(np.exp(1j * (xa[-1, 2] - xb[-1, 2])))),
        "travelled_diff_m": float(travelled(a)[-1] - travelled(b)[-1]),
    }


def pair_rows(responses: dict, plan: Plan | None = None) -> list[dict]:
    """Every pair of plants in every case and payload state; in the cycle also each plant against the plan."""
    rows = []
    for case, by_payload in responses.items():
        for payload, runs in by_payload.items():
            pairs = list(itertools.combinations(runs, 2))
            candidates = dict(runs)
            if case == "cycle" and plan is not None and runs:
                candidates["plan"] = plan_response(plan, next(iter(runs.values())).time)
                pairs += [(name, "plan") for name in runs]
            for a, b in pairs:
                rows.append(
                    {
                        "case": case,
                        "payload": payload,
                        "pair": f"{a} / {b}",
                        **differences(candidates[a], candidates[b]),
                    }
                )
    return rows


STEP_COLUMNS = (
    ("plant", "plant", "{}"),
    ("payload", "payload", "{}"),
    ("fwd_rise_s", "0->1.2 rise s", "{:.2f}"),
    ("fwd_overshoot_pct", "overshoot %", "{:.1f}"),
    ("fwd_later_error_pct", "err at +5 s %", "{:+.1f}"),
    ("fwd_steady_error_pct", "steady err %", "{:+.2f}"),
    ("rev_rise_s", "1.2->-1.2 rise s", "{:.2f}"),
    ("rev_overshoot_pct", "overshoot %", "{:.1f}"),
    ("rev_steady_error_pct", "steady err %", "{:+.2f}"),
    ("art_lag_s", "gamma lag s", "{:.3f}"),
    ("art_gamma_max", "gamma max rad", "{:.4f}"),
    ("art_heading_change", "d theta rad", "{:+.4f}"),
    ("art_distance_m", "travelled m", "{:.2f}"),
)
"""(key, header, format) of the step-response table."""
PAIR_COLUMNS = (
    ("case", "case", "{}"),
    ("payload", "payload", "{}"),
    ("pair", "pair", "{}"),
    ("max_dv", "max abs dv m/s", "{:.3f}"),
    ("max_dgamma", "max abs dgamma rad", "{:.4f}"),
    ("max_gap_m", "max gap m", "{:.3f}"),
    ("path_deviation_m", "path dev m", "{:.3f}"),
    ("final_gap_m", "final gap m", "{:.3f}"),
    ("final_dtheta", "final dtheta rad", "{:+.4f}"),
    ("travelled_diff_m", "d travelled m", "{:+.2f}"),
)
"""(key, header, format) of the pairwise table: gaps are rear-axle distances at equal times, the path
deviation that of the shorter run from the other's path (:func:`path_deviation`); differences are first minus second."""


def markdown_table(rows: list[dict], columns) -> str:
    """``rows`` as a markdown table of ``columns`` ((key, header, format) each)."""
    lines = ["| " + " | ".join(h for _, h, _ in columns) + " |", "|" + "---|" * len(columns)]
    for row in rows:
        lines.append("| " + " | ".join(fmt.format(row[k]) for k, _, fmt in columns) + " |")
    return "\n".join(lines)
