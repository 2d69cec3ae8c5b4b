"""The work at the tracker period of the default loop against the paper-setting LPV step (issue 12).

Runs the default cycle on the high-fidelity plant twice in one process, LPV-MPC:

* (a) the paper setting at N = 10: ``--horizon 10 --prediction-model lag --estimator none --weights paper``;
* (b) the default settings (the identified prediction model, the disturbance estimator, the smooth
  weights, the default horizon, the safety supervisor), or ``--horizon N``; ``--obstacle-rows`` adds
  the trackers' clearance rows (issue 13).

Per tracker step it reports the tracker update's wall time (from its ``step_info`` record) and, for
(b), the estimator's update (its filter step timed on the same samples, inputs fixed as in the run)
and the supervisor's check (its stopping-manoeuvre clearance on the same samples and commands).
The figure to read: the ratio of the medians of (b)'s whole work to (a)'s step (target <= 2,
issues 12 and 13).
"""

import argparse
import sys
import time

import numpy as np

from wl_drake.analysis import run_cycle
from wl_drake.control import DisturbanceEstimator, actuator_models
from wl_drake.control.supervisor import decide
from wl_drake.planning import plan_cycle
from wl_drake.sim import CycleSettings, plant_spec
from wl_drake.site import load_scenario, load_typed

PAPER = {"mpc": {"prediction_model": "lag", "weights": "paper"}, "estimator": {"kind": "none"}}


def _estimator_times(scenario, plan, settings: CycleSettings, result) -> np.ndarray:
    """Wall time (s) of the estimator's filter step at each tracker step of ``result``."""
    models = actuator_models(settings.mpc, plan.Ts, plant_spec("highfidelity").identified_model)
    est = DisturbanceEstimator(models, scenario.vehicle, plan.Ts, plan.half_end(0), settings.estimator)
    ctx = est.CreateDefaultContext()
    times = []
    for k, t in enumerate(result.step_t):
        i = int(np.argmin(np.abs(result.t - t)))
        ctx.SetTime(float(t))
        est.GetInputPort("state").FixValue(ctx, result.x[i])
        est.GetInputPort("speed").FixValue(ctx, [result.speed[i]])
        est.GetInputPort("u_cmd").FixValue(ctx, result.step_u[k - 1] if k else np.zeros(2))
        t0 = time.perf_counter()
        filt = est.corrected(ctx)
        times.append(time.perf_counter() - t0)
        ctx.SetDiscreteState(filt)  # the periodic update's effect
    return np.array(times)


def _supervisor_times(scenario, settings: CycleSettings, result) -> np.ndarray:
    """Wall time (s) of the supervisor's check (the stopping manoeuvre's clearances and the rule) at each
    tracker step of ``result``, on the sample and the command of that step."""
    obstacles = scenario.rectangles()
    times = []
    for k, t in enumerate(result.step_t):
        i = int(np.argmin(np.abs(result.t - t)))
        t0 = time.perf_counter()
        decide(result.x[i], float(result.speed[i]), result.step_u[k], obstacles, scenario.vehicle, settings.supervisor)
        times.append(time.perf_counter() - t0)
    return np.array(times)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--horizon", type=int, default=None, help="horizon of (b) (default: the default settings')")
    parser.add_argument("--scenario", default="default")
    parser.add_argument("--obstacle-rows", action="store_true", help="(b) with the trackers' clearance rows")
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario)
    plan = plan_cycle(scenario)
    paper = load_typed(CycleSettings, {**PAPER, "mpc": {**PAPER["mpc"], "horizon": 10}})
    mpc = {"horizon": args.horizon} if args.horizon else {}
    if args.obstacle_rows:
        mpc["obstacle_rows"] = True
    default = load_typed(CycleSettings, {"mpc": mpc, "supervisor": {"enabled": True}})
    res_a, _ = run_cycle(scenario, plan, controller="lpv", plant="highfidelity", settings=paper, quiet=True)
    res_b, _ = run_cycle(scenario, plan, controller="lpv", plant="highfidelity", settings=default, quiet=True)
    est = _estimator_times(scenario, plan, default, res_b)
    a, b = res_a.step_times, res_b.step_times
    sup = _supervisor_times(scenario, default, res_b)
    whole = b + est + sup
    print(
        f"work at the tracker period, LPV-MPC, (a) N = 10, (b) N = {default.mpc.horizon}, {args.scenario} site, "
        f"high-fidelity plant{', clearance rows in (b)' if args.obstacle_rows else ''} ({len(a)} steps; medians / p95, ms)"
    )
    print(
        f"  (a) paper setting, tracker update      median {np.median(a) * 1e3:.3f} ms  p95 {np.percentile(a, 95) * 1e3:.3f} ms"
    )
    print(
        f"  (b) default, tracker update            median {np.median(b) * 1e3:.3f} ms  p95 {np.percentile(b, 95) * 1e3:.3f} ms"
    )
    print(
        f"  (b) default, estimator update          median {np.median(est) * 1e3:.3f} ms  p95 {np.percentile(est, 95) * 1e3:.3f} ms"
    )
    print(
        f"  (b) default, supervisor check          median {np.median(sup) * 1e3:.3f} ms  p95 {np.percentile(sup, 95) * 1e3:.3f} ms"
    )
    print(
        f"  (b) default, whole work                median {np.median(whole) * 1e3:.3f} ms  p95 {np.percentile(whole, 95) * 1e3:.3f} ms"
    )
    print(f"ratio (b) whole / (a) of medians: {np.median(whole) / np.median(a):.2f} (target <= 2)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
