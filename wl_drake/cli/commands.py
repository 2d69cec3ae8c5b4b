"""The handlers of the ``wl-drake`` commands, ``cmd_<command>(args) -> int``.

Each handler works in the same order, so that a mistake costs nothing and leaves nothing:

1. the inputs it reads (site, settings, plan, run folder) are loaded and checked;
2. the output targets (``--out``, ``--html``) are checked (:class:`~wl_drake.store.OutputDir`,
   :func:`~wl_drake.store.check_file_target`), creating nothing;
3. only then does it plan, simulate and draw, into the staging folder of its ``OutputDir``,
   which moves the files into place when the work is complete (a failure leaves the folder's
   earlier files as they were, and no folder it created);
4. the results go to stdout, progress to stderr.

Handlers stay thin: they parse arguments and call library functions. Bad input raises
:class:`~wl_drake.errors.UserError`, which :func:`wl_drake.cli.main` prints as one line.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path

from wl_drake.analysis import (
    burden,
    burden_inputs,
    burden_table,
    check_sweep_args,
    check_sweep_folder,
    compare,
    draw_run,
    export_diagram,
    get_plan,
    identification_table,
    load_plan_for,
    plan_summary,
    run_cycle,
    run_identification,
    run_ok,
    run_summary,
    run_sweep,
    save_plan_outputs,
    say,
    seed_settings,
    summary_table,
    table3,
    write_identification,
    write_run,
)
from wl_drake.analysis.sweep import SweepRanges
from wl_drake.cli.messages import PROG, error
from wl_drake.cli.options import scenario_from_args, settings_from_args
from wl_drake.cli.validate import cmd_validate  # noqa: F401  (its home since the CLI imports handlers lazily)
from wl_drake.control import checked_trackers, controller_label, ordered
from wl_drake.errors import UserError
from wl_drake.planning import Plan, PlannerOptions, load_plan
from wl_drake.sim import MAX_OFFSET_M, CycleSettings, plant_replay
from wl_drake.site import load_scenario, shipped_scenarios
from wl_drake.store import OutputDir, check_file_target, check_run_site, load_run, staged_file
from wl_drake.viz import record_body_html, record_cycle_html, serve_body_replay, serve_replay


def _inputs(args: argparse.Namespace):
    """The site, the settings and the ``--plan`` of a closed-loop command (None: plan it), checked."""
    scenario = scenario_from_args(args)
    settings = settings_from_args(args, scenario)
    plan = load_plan(args.plan, scenario) if args.plan else None
    return scenario, settings, plan


def _output(args: argparse.Namespace, scenario, *, path=None, option: str = "--out", add: bool = False) -> OutputDir:
    """The command's output folder, checked now and created on ``with``."""
    return OutputDir(
        args.out if path is None else path,
        option=option,
        command_line=getattr(args, "command_line", None),
        scenario=scenario,
        add=add,
    )


def _html_target(args: argparse.Namespace) -> Path | None:
    return check_file_target(args.html, "--html") if getattr(args, "html", None) else None


def _planner_options(args: argparse.Namespace, **kw) -> PlannerOptions:
    """The planner's options of ``--collision-model`` and ``--timing`` (and ``kw``); a command without
    them plans with the defaults."""
    given = {k: getattr(args, k) for k in ("collision_model", "timing") if getattr(args, k, None) is not None}
    return PlannerOptions(**given, **kw)


def _planned(args: argparse.Namespace, scenario, plan: Plan | None) -> Plan:
    return plan if plan is not None else get_plan(scenario, options=_planner_options(args), quiet=args.quiet)


def _view(args: argparse.Namespace, html: Path | None, scenario, plan, results, settings=None) -> None:
    """``--html`` and ``--meshcat`` of run and compare: replay the logged runs.

    A single run on a plant that draws itself (:func:`~wl_drake.sim.plant_replay`: the multibody plant's
    own bodies through MeshcatVisualizer) is replayed on that geometry; other runs, and several runs
    (compare), are drawn as the kinematic ghosts of every tracker.
    """
    # How Meshcat draws the plant is its spec's (PlantSpec.replay): its own geometry, or the machine from its state.
    plant = getattr(args, "plant", None)
    replay = plant_replay(plant, scenario, plan, settings or CycleSettings()) if plant and len(results) == 1 else None
    ((name, result),) = results.items() if replay else ((None, None),)
    if html is not None:
        try:
            with staged_file(html, "--html") as tmp:
                if replay:
                    record_body_html(scenario, plan, result, tmp, replay, controller=name)
                else:
                    record_cycle_html(scenario, plan, results, tmp)
        except OSError as e:
            raise UserError(f"--html {html}: cannot write there ({e.strerror or e})") from None
        print(f"wrote {html} (Meshcat recording of the cycle; open it in a browser)")
    if args.meshcat:
        if replay:
            serve_body_replay(scenario, plan, result, replay, controller=name)
        else:
            serve_replay(scenario, plan, results)


def _planner_starts(message: str) -> None:
    # The planner reports each half's start ("planning ... ...") and its result; `plan` prints
    # the results on stdout (plan_summary), so only the starts are progress.
    if message.endswith("..."):
        say(message)


def cmd_plan(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)
    options = _planner_options(
        args,
        solver=args.planner_solver,
        max_iterations=args.max_iterations,
        articulation_margin=args.articulation_margin,
        speed_margin=args.speed_margin,
    )
    try:
        options.validate_for(scenario)
    except ValueError as e:
        field, _, problem = str(e).partition(": ")
        flag = {
            "articulation_margin": "--articulation-margin",
            "speed_margin": "--speed-margin",
            "max_iterations": "--max-iterations",
            "solver": "--planner-solver",
        }.get(field, field)
        raise UserError(f"{flag}: {problem}") from None
    out = _output(args, scenario)
    with out:
        plan = get_plan(scenario, options=options, quiet=args.quiet, progress=_planner_starts)
        save_plan_outputs(scenario, plan, out.staging)
    print(plan_summary(plan, scenario))
    print(f"wrote {out.final('plan.json')} and {out.final('plan.png')}")
    return 0


SAFE_STOP_EXIT = 6
"""Exit code of a run that the safety supervisor stopped (4: diverged or collided)."""


def cmd_run(args: argparse.Namespace) -> int:
    scenario, settings, plan = _inputs(args)
    out, html = _output(args, scenario), _html_target(args)
    with out:
        plan = _planned(args, scenario, plan)
        result, metrics = run_cycle(
            scenario, plan, controller=args.controller, plant=args.plant, settings=settings, quiet=args.quiet
        )
        write_run(out.staging, scenario, plan, result, metrics, settings)
    print(run_summary(metrics))
    print(f"wrote {out.path}/metrics.json, log.csv, result.npz, plan.json, figures and manifest.json")
    _view(args, html, scenario, plan, {args.controller: result}, settings)
    if not run_ok(metrics):
        why = "diverged" if metrics["diverged"] else "collided"
        error(
            f"the run {why} (max tracking error {metrics['max_tracking_error_m']:.2f} m, "
            f"{metrics['collisions']} samples in collision); its files are written"
        )
        return 4
    if metrics["status"] == "safe_stopped":
        error("the safety supervisor stopped the machine (see 'safe_stops' in metrics.json); its files are written")
        return SAFE_STOP_EXIT
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    scenario, settings, plan = _inputs(args)
    seed_settings(settings, args.seeds)
    out, html = _output(args, scenario), _html_target(args)
    with out:
        plan = _planned(args, scenario, plan)
        doc, runs = compare(
            scenario,
            plan,
            plant=args.plant,
            settings=settings,
            seeds=args.seeds,
            out=out.staging,
            controllers=ordered(checked_trackers(args.controllers)),
            quiet=args.quiet,
        )
    print(table3(doc))
    fig7 = "fig7_lpv_commands.png, " if "lpv" in runs else ""
    print(f"wrote {out.path}/comparison.json, fig5_tracking.png, fig6_angles.png, {fig7}plan.json and manifest.json")
    _view(args, html, scenario, plan, runs)  # the ghosts: each tracker's run of the first seed
    stopped = [c for c, m in doc["results"].items() if m.get("safe_stop_count", 0)]
    if stopped:
        print(
            f"{PROG}: warning: the safety supervisor stopped {', '.join(controller_label(c) for c in stopped)} "
            f"(see 'safe_stops' in comparison.json; errors are taken up to the stop)",
            file=sys.stderr,
        )
    bad = [c for c, m in doc["results"].items() if not run_ok(m)]
    if bad:
        # A baseline that fails is a result of the comparison, not a failure of the command.
        msg = (
            f"{', '.join(controller_label(c) for c in bad)} diverged or collided "
            f"(see metrics 'diverged' and 'collisions' in comparison.json)"
        )
        if args.strict:
            error(msg)
            return 4
        print(f"{PROG}: warning: {msg}", file=sys.stderr)
    return 0


def cmd_diagram(args: argparse.Namespace) -> int:
    scenario, settings, plan = _inputs(args)
    out = _output(args, scenario, add=True)  # a folder of diagrams: one command adds one
    with out:
        plan = _planned(args, scenario, plan)
        paths = export_diagram(
            scenario, plan, controller=args.controller, plant=args.plant, settings=settings, out=out.staging
        )
    for p in paths:
        print(f"wrote {out.final(p)}")
    return 0


def _site_of_run(args: argparse.Namespace, run):
    if args.scenario is not None:
        return scenario_from_args(args)
    shipped = shipped_scenarios()
    name = run.metrics["scenario"]
    if name not in shipped:
        raise UserError(f"{run.folder}: the run used scenario '{name}', which is not shipped: pass --scenario FILE")
    return load_scenario(shipped[name])


def cmd_plot(args: argparse.Namespace) -> int:
    run = load_run(args.run_dir)
    scenario = _site_of_run(args, run)
    check_run_site(run, scenario)
    out = _output(args, scenario, path=args.run_dir, option="RUN_DIR", add=True)  # the figures join the run's files
    with out:
        paths = draw_run(out.staging, scenario, run.plan, run.result, run.metrics["controller"])
    for p in paths:
        print(f"wrote {out.final(p)}")
    return 0


def cmd_burden(args: argparse.Namespace) -> int:
    if args.horizon is not None:
        raise UserError(
            f"--horizon {args.horizon}: burden runs every horizon of --horizons (now "
            f"{' '.join(map(str, args.horizons))}); pass --horizons {args.horizon} instead"
        )
    scenario, settings, plan = _inputs(args)
    horizons, controllers = burden_inputs(settings, args.horizons, args.controllers, args.repeats)
    out = _output(args, scenario)
    with out:
        plan = _planned(args, scenario, plan)
        doc = burden(
            scenario,
            plan,
            plant=args.plant,
            settings=settings,
            horizons=horizons,
            controllers=controllers,
            out=out.staging,
            quiet=args.quiet,
            repeats=args.repeats,
        )
    print(burden_table(doc))
    print(f"wrote {out.path}/burden.json, burden.png and manifest.json")
    return 0


def sweep_ranges(args: argparse.Namespace) -> SweepRanges:
    """The draws' half-widths: the defaults, with ``--lateral-range`` / ``--heading-range`` on top."""
    given = {
        name: value
        for name, value in (("lateral_offset_m", args.lateral_range), ("heading_offset_rad", args.heading_range))
        if value is not None
    }
    for name, value in given.items():
        limit = MAX_OFFSET_M if name == "lateral_offset_m" else math.pi
        if not 0.0 <= value <= limit:
            option = "--lateral-range" if name == "lateral_offset_m" else "--heading-range"
            raise UserError(f"{option}: must be in [0, {limit:g}], got {value:g}")
    return replace(SweepRanges(), **given)


def cmd_sweep(args: argparse.Namespace) -> int:
    if args.scheduler and args.workers is not None:
        raise UserError("--workers sizes the local cluster; it cannot be combined with --scheduler")
    scenario = scenario_from_args(args)
    settings = settings_from_args(args, scenario)
    ranges = sweep_ranges(args)
    check_sweep_args(args.controllers, args.plant, args.n, args.sweep_seed, args.workers, args.scheduler)
    plan = load_plan_for(scenario, args.plan, args.out, args.resume)
    out = _output(args, scenario)
    check_sweep_folder(out.path, args.resume)
    with out:
        plan = _planned(args, scenario, plan)
        doc = run_sweep(
            scenario,
            plan,
            out=out,
            n=args.n,
            controllers=args.controllers,
            plant=args.plant,
            settings=settings,
            seed=args.sweep_seed,
            ranges=ranges,
            workers=args.workers,
            scheduler=args.scheduler,
            resume=args.resume,
            quiet=args.quiet,
        )
    print(summary_table(doc))
    print(f"wrote {out.path}/sweep.csv, summary.json, sweep.png and manifest.json")
    return 0


def cmd_identify(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)  # the machine's geometry
    settings = settings_from_args(args, scenario)  # the plant's and the speed controller's parameters
    out = _output(args, scenario) if args.out else None
    progress = None if args.quiet else say
    if out is None:
        identification = run_identification(
            args.plant, scenario.vehicle, seed=args.seed, settings=settings, progress=progress
        )
    else:
        with out:
            identification = run_identification(
                args.plant, scenario.vehicle, seed=args.seed, settings=settings, progress=progress
            )
            write_identification(out.staging, identification)
    print(identification_table(identification.model))
    if out is not None:
        print(f"wrote {out.path}/model.json, identification.png and manifest.json")
    return 0
