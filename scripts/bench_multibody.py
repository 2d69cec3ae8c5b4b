"""Real-time factors of the multibody plant on the 40 s default cycle's open-loop inputs.

The planned cycle's inputs [v, gdot] go through the speed controller (the machine's own speed loop)
to the plant, open loop (no tracker); also the high-fidelity plant's traction benchmark sequence
(``benchmark_commands``) straight to the plant. For each tyre mode and time step: wall time of
the stepping alone (median of the repeats) and simulated seconds per wall second. The tyre modes
are ``point`` and ``hydroelastic`` contact and the ``tyre`` model on point contact. The issue's
target: >= 5x with the default settings. Results in docs/multibody_plant.md.

``--invariants`` prints the issue's invariants as measured numbers (the runs the tests assert on,
:mod:`wl_drake.plants.multibody.invariants`); ``--steps`` the high-fidelity plant's step responses
(its ground disturbances off: the multibody ground is flat) beside the multibody plant's.
"""

import argparse
import dataclasses
import sys

import numpy as np

from wl_drake.analysis import get_plan
from wl_drake.control import SpeedController
from wl_drake.plants.highfidelity import HighFidelityParams
from wl_drake.plants.highfidelity.harness import benchmark_commands
from wl_drake.plants.highfidelity.harness import step_responses as highfidelity_step_responses
from wl_drake.plants.multibody import MultibodyParams, make_multibody_plant
from wl_drake.plants.multibody.harness import plan_inputs, run_open_loop, step_responses
from wl_drake.plants.multibody.invariants import (
    PARKING_BRAKE,
    articulation_sweep,
    coulomb_articulation,
    creep_at_rest,
    kinematic_gap,
    payload_response,
)
from wl_drake.site import load_scenario, resolve_scenario

LOADED, EMPTY = 1e3, -1e3  # payload_until_s: on board throughout, or never
MODES = {
    "point": {"tyres": "contact", "contact_model": "point"},
    "hydroelastic": {"tyres": "contact", "contact_model": "hydroelastic"},
    "tyre": {"tyres": "tyre", "contact_model": "point"},
}
"""The tyre modes compared: Drake's point or hydroelastic contact, or the tyre model on point contact."""


def print_invariants(plan, modes) -> None:
    vehicle = plan.vehicle_params()
    for mode in modes:
        params = dataclasses.replace(MultibodyParams(), **MODES[mode])
        print(f"-- {mode}, time step {params.time_step} s")

        def plant(until, p=params):
            return make_multibody_plant(vehicle, p, payload_until_s=until)

        gap = kinematic_gap(plant(plan.half_end(0)), plan, SpeedController())
        print(
            f"(a) kinematic replay over the planned cycle: max gap {100 * gap.max_gap_m:.2f} cm "
            f"over {gap.travelled_m:.1f} m"
        )
        for label, until in (("loaded", LOADED), ("empty", EMPTY)):
            for gamma in (0.0, 0.2):
                creep = creep_at_rest(plant(until), pose=(3.0, 4.0, 0.5, gamma))
                print(
                    f"(b) creep at rest, {label}, gamma {gamma}: {1000 * creep.moved_m:.3f} mm in 10 s, "
                    f"heading {creep.heading_rad:.1e} rad, articulation {creep.articulation_rad:.1e} rad"
                )
        for label, until in (("empty", EMPTY), ("loaded", LOADED)):
            for brake, damping in (("held", PARKING_BRAKE), ("free", 0.0)):
                sweep = articulation_sweep(plant(until), parking_brake=damping)
                print(
                    f"(c) -0.4 -> 0.4 rad at standstill, {label}, wheels {brake}: max error "
                    f"{sweep.max_error_rad:.4f} rad, final {sweep.final_articulation_rad:.4f} rad, rear axle moved "
                    f"{sweep.rear_axle_moved_m:.3f} m, heading change {sweep.heading_change_rad:+.3f} rad"
                )
        for label, payload in (("empty", 0.0), ("loaded", params.bodies.payload_mass)):
            moved, heading = coulomb_articulation(params, vehicle, payload)
            print(
                f"(c) the same for a rigid machine on Coulomb point contacts, quasi-static, {label}: rear axle "
                f"moved {moved:.3f} m, heading change {heading:+.3f} rad"
            )
        response = payload_response(plant(2.0))
        print(
            f"(d) dump at 2 s under 25 kN: mass {response.mass_before_kg:.0f} -> {response.mass_after_kg:.0f} kg, "
            f"acceleration {response.acceleration_before:.3f} -> {response.acceleration_after:.3f} m/s^2"
        )


def print_steps(vehicle) -> None:
    # The multibody ground is flat and uniform: the high-fidelity plant without its ground disturbances.
    flat = dataclasses.replace(HighFidelityParams(), disturbances=False)
    high_fidelity, multibody = highfidelity_step_responses(vehicle, flat), step_responses(vehicle)
    print(
        f"{'response':<16} {'t s':>5} {'HF v':>7} {'MB v':>7} {'HF x_r':>7} {'MB x_r':>7} {'HF gamma':>9} "
        f"{'MB gamma':>9} {'HF theta':>9} {'MB theta':>9}"
    )
    traction_instants = (2.0, 5.5, 7.0, 9.5, 12.0)
    for name, instants in (
        ("traction_empty", traction_instants),
        ("traction_loaded", traction_instants),
        ("articulation", (1.0, 2.5, 5.0, 8.0)),
    ):
        hf, mb = high_fidelity[name], multibody[name]
        for t in instants:
            row = [np.interp(t, hf.time, hf.true_speed), np.interp(t, mb.time, mb.signals["true_speed"][:, 0])]
            for column in (0, 3, 2):
                row += [
                    np.interp(t, hf.time, hf.true_state[:, column]),
                    np.interp(t, mb.time, mb.signals["true_state"][:, column]),
                ]
            v_hf, v_mb, x_hf, x_mb, g_hf, g_mb, th_hf, th_mb = row
            print(
                f"{name:<16} {t:5.1f} {v_hf:7.3f} {v_mb:7.3f} {x_hf:7.3f} {x_mb:7.3f} {g_hf:9.4f} {g_mb:9.4f} "
                f"{th_hf:9.4f} {th_mb:9.4f}"
            )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=None)
    parser.add_argument("--plan", default=None, help="saved plan.json (default: plan once)")
    parser.add_argument("--modes", nargs="+", default=list(MODES), choices=MODES)
    parser.add_argument("--time-steps", nargs="+", type=float, default=[MultibodyParams().time_step, 0.01])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--invariants", action="store_true", help="print the invariants instead of timing")
    parser.add_argument("--steps", action="store_true", help="print the step responses beside the HF plant's")
    args = parser.parse_args(argv)
    scenario = load_scenario(resolve_scenario(args.scenario))
    plan = get_plan(scenario, args.plan, quiet=True)
    vehicle = plan.vehicle_params()
    if args.invariants or args.steps:
        if args.invariants:
            print_invariants(plan, args.modes)
        if args.steps:
            print_steps(vehicle)
        return 0
    duration = plan.end_time
    sequences = {
        "planned cycle (v, gdot) + speed loop": (*plan_inputs(plan), True),
        "traction benchmark (F, gdot)": (*benchmark_commands(duration), False),
    }
    default = MultibodyParams()
    print(
        f"defaults: tyres={default.tyres}, contact_model={default.contact_model}, time_step={default.time_step} s; "
        f"{duration:.1f} s simulated"
    )
    print(f"{'sequence':<38} {'mode':<13} {'step s':>7} {'wall s':>8} {'real-time factor':>17}")
    for label, (times, commands, speed_loop) in sequences.items():
        for mode in args.modes:
            for step in args.time_steps:
                params = dataclasses.replace(default, **MODES[mode], time_step=step)
                walls = []
                for _ in range(args.repeats):
                    plant = make_multibody_plant(vehicle, params, payload_until_s=plan.half_end(0))
                    log = run_open_loop(
                        plant,
                        times=times,
                        commands=commands,
                        duration=duration,
                        initial_state=plan.halves[0].x[0],
                        speed_controller=SpeedController() if speed_loop else None,
                    )
                    walls.append(log.wall_time_s)
                wall = float(np.median(walls))
                print(f"{label:<38} {mode:<13} {step:7.3f} {wall:8.2f} {duration / wall:16.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
