"""Cross-check of the kinematic, high-fidelity and multibody plants on the same open-loop inputs (issue 16).

Runs :func:`wl_drake.analysis.crosscheck.run_crosscheck` (speed and articulation step responses, loaded
and empty, and the planned default cycle's inputs), prints its tables (markdown) and writes
``crosscheck_steps.png``, ``crosscheck_cycle.png`` and ``crosscheck_table.md`` to ``--out``. The
numbers and figures are in docs/multibody_plant.md ("Cross-check of the three plants").

    python scripts/crosscheck_plants.py --out docs/figures
"""

import argparse
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from wl_drake.analysis import get_plan, plot_site
from wl_drake.analysis.crosscheck import ARTICULATION_STEP, PAYLOADS, SPEED_STEP, plan_response, run_crosscheck
from wl_drake.site import load_scenario, resolve_scenario

PLANT_COLORS = {"kinematic": "0.2", "highfidelity": "#d95f02", "multibody": "#1f77b4", "plan": "0.6"}
PAYLOAD_STYLES = {"loaded": "-", "empty": (0, (4, 2))}
WIDTHS = {"highfidelity": 2.6, "multibody": 1.2}


def _runs(responses: dict, case: str):
    """(payload, plant, run, label, style) of a step case; the kinematic plant (no payload) once."""
    for payload in PAYLOADS:
        for name, run in responses[case][payload].items():
            if name == "kinematic" and payload != PAYLOADS[0]:
                continue
            label = name if name == "kinematic" else f"{name}, {payload}"
            style = ":" if name == "kinematic" else PAYLOAD_STYLES[payload]
            yield payload, name, run, label, style


def steps_figure(check) -> Figure:
    """Speed step (speed, difference to the multibody plant) and articulation step (gamma, speed, path)."""
    fig = Figure(figsize=(14.0, 8.0), layout="constrained")
    (ax_v, ax_dv, ax_zoom), (ax_g, ax_gv, ax_xy) = fig.subplots(2, 3)
    r = check.responses
    for _payload, name, run, label, style in _runs(r, "speed_step"):
        for ax in (ax_v, ax_zoom):
            # The high-fidelity line wider, so that the multibody line on top of it leaves it visible.
            ax.plot(run.time, run.speed, color=PLANT_COLORS[name], ls=style, lw=WIDTHS.get(name, 1.4), label=label)
    for payload in PAYLOADS:
        mb = r["speed_step"][payload]["multibody"]
        for name in ("kinematic", "highfidelity"):
            run = r["speed_step"][payload][name]
            ax_dv.plot(
                run.time,
                run.speed - mb.speed,
                color=PLANT_COLORS[name],
                ls=PAYLOAD_STYLES[payload],
                lw=1.2,
                label=f"{name} - multibody, {payload}",
            )
    for ax in (ax_v, ax_zoom):
        ax.plot(run.time, run.command[:, 0], color="0.6", ls="--", lw=1.0, drawstyle="steps-post", label="v_ref")
    ax_v.set(title=f"(a) speed step {SPEED_STEP[1][1]:g} -> {SPEED_STEP[2][1]:g} m/s", ylabel="speed (m/s)")
    ax_zoom.set(
        title="(c) the reversal, enlarged", xlim=(SPEED_STEP[2][0] - 1.0, SPEED_STEP[2][0] + 7.0), ylabel="speed (m/s)"
    )
    ax_dv.set(title="(b) speed less the multibody plant's (same payload)", ylabel="difference (m/s)")
    for _payload, name, run, label, style in _runs(r, "articulation_step"):
        color = PLANT_COLORS[name]
        width = WIDTHS.get(name, 1.4)
        ax_g.plot(run.time, run.x[:, 3], color=color, ls=style, lw=width, label=label)
        ax_gv.plot(run.time, run.speed, color=color, ls=style, lw=width, label=label)
        ax_xy.plot(run.x[:, 0], run.x[:, 1], color=color, ls=style, lw=width, label=label)
    ax_g.plot(
        run.time,
        np.cumsum(run.command[:, 1]) * np.median(np.diff(run.time)),
        color="0.6",
        ls="--",
        lw=1.0,
        label="integral of the rate command",
    )
    rate = max(abs(c) for _, c in ARTICULATION_STEP)
    ax_g.set(
        title=f"(d) articulation step +-{rate:g} rad/s at v_ref = {run.command[0, 0]:g} m/s",
        ylabel="articulation gamma (rad)",
    )
    ax_gv.set(title="(e) speed during the articulation step", ylabel="speed (m/s)")
    ax_xy.set(title="(f) rear-axle path (y enlarged)", xlabel="x (m)", ylabel="y (m)")
    for ax in (ax_v, ax_dv, ax_zoom, ax_g, ax_gv):
        ax.set_xlabel("time (s)")
    for ax in (ax_v, ax_dv, ax_zoom, ax_g, ax_gv, ax_xy):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7.5, loc="best")
    fig.suptitle("The three plants on the same open-loop inputs: step responses (speed loop closed by SpeedController)")
    return fig


def cycle_figure(check, scenario) -> Figure:
    """The planned cycle's inputs on every plant: paths on the site, speed, gamma, gaps."""
    fig = Figure(figsize=(14.0, 8.0), layout="constrained")
    grid = fig.add_gridspec(3, 2, width_ratios=(1.0, 1.3))
    ax_xy = fig.add_subplot(grid[:, 0])
    ax_v, ax_g, ax_gap = (fig.add_subplot(grid[k, 1]) for k in range(3))
    runs = check.responses["cycle"]["cycle"]
    plan = plan_response(check.plan, next(iter(runs.values())).time)
    plot_site(scenario, ax=ax_xy, poses=False, alpha=0.45)
    for name, run in {"plan": plan, **runs}.items():
        color, style = PLANT_COLORS[name], "--" if name == "plan" else "-"
        ax_xy.plot(run.x[:, 0], run.x[:, 1], color=color, ls=style, lw=1.4, label=name)
        ax_v.plot(run.time, run.speed, color=color, ls=style, lw=1.2, label=name if name != "plan" else "plan v*")
        ax_g.plot(run.time, run.x[:, 3], color=color, ls=style, lw=1.2, label=name)
    pts = np.vstack([run.x[:, :2] for run in (plan, *runs.values())])
    ax_xy.set(
        xlim=(pts[:, 0].min() - 2.0, pts[:, 0].max() + 2.0),
        ylim=(pts[:, 1].min() - 2.0, pts[:, 1].max() + 2.0),
        title="(a) rear-axle paths, open loop",
        xlabel="x (m)",
        ylabel="y (m)",
    )
    ax_xy.set_aspect("equal", adjustable="box")
    for a, b in (
        ("kinematic", "plan"),
        ("multibody", "plan"),
        ("kinematic", "multibody"),
        ("highfidelity", "multibody"),
    ):
        ra, rb = (plan if n == "plan" else runs[n] for n in (a, b))
        ax_gap.plot(
            ra.time,
            np.hypot(*(ra.x[:, :2] - rb.x[:, :2]).T),
            color=PLANT_COLORS[a],
            ls="--" if b == "plan" else "-",
            lw=1.2,
            label=f"{a} / {b}",
        )
    ax_v.set(title="(b) speed", ylabel="v (m/s)")
    ax_g.set(title="(c) articulation", ylabel="gamma (rad)")
    ax_gap.set(title="(d) rear-axle distance at equal times", ylabel="distance (m)", xlabel="time (s)")
    for ax in (ax_xy, ax_v, ax_g, ax_gap):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7.5, loc="best")
    fig.suptitle(
        f"The planned cycle's inputs (v*, gdot*) on the three plants, open loop, "
        f"payload dumped at {check.plan.half_end(0):g} s"
    )
    return fig


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True, help="folder for the figures and the table")
    parser.add_argument("--scenario", default=None, help="site (default: the default site)")
    parser.add_argument("--plan", default=None, help="saved plan.json (default: plan the cycle)")
    args = parser.parse_args(argv)
    scenario = load_scenario(resolve_scenario(args.scenario))
    check = run_crosscheck(get_plan(scenario, args.plan, quiet=True))
    table = check.markdown()
    print(table)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "crosscheck_table.md").write_text(table + "\n", encoding="utf-8")
    steps_figure(check).savefig(args.out / "crosscheck_steps.png", dpi=110)
    cycle_figure(check, scenario).savefig(args.out / "crosscheck_cycle.png", dpi=110)
    print(f"wrote {args.out}/crosscheck_steps.png, crosscheck_cycle.png and crosscheck_table.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
