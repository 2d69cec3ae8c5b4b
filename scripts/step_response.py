"""Step responses of the high-fidelity wheel-loader plant, empty and loaded, and its simulation speed.

Runs a traction step (drive, brake to a stop and reverse, coast) with and without the 6 t payload
and an articulation-rate step at standstill, plots speed, forces, articulation rate and angle to
docs/figures/step_response.png, and times 40 s of loading-cycle-like driving.
"""

import argparse
import pathlib
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from wl_drake.model import VehicleParams  # noqa: E402
from wl_drake.plants import (  # noqa: E402
    ARTICULATION_STEP,
    TRACTION_STEP,
    HighFidelityParams,
    benchmark_commands,
    simulate_open_loop,
    step_responses,
)

DEFAULT_OUTPUT = pathlib.Path(__file__).resolve().parents[1] / "docs" / "figures" / "step_response.png"


def plot_step_responses(runs, params: HighFidelityParams, vehicle: VehicleParams, *, axes):
    """Draw the three runs of :func:`step_responses` on four axes; returns the artists."""
    artists = []
    ax_v, ax_f, ax_rate, ax_gamma = axes
    styles = {"traction_empty": ("empty", "tab:blue"), "traction_loaded": ("loaded (+6 t)", "tab:red")}
    for key, (label, color) in styles.items():
        r = runs[key]
        artists += ax_v.plot(r.time, r.true_speed, color=color, label=label)
        artists += ax_f.plot(r.time, r.traction_force / 1e3, color=color, label=f"traction, {label}")
        artists += ax_f.plot(r.time, r.brake_force / 1e3, color=color, ls=":", lw=2, label=f"brake, {label}")
    r = runs["traction_empty"]
    artists += ax_f.step(r.time, r.command[:, 0] / 1e3, where="post", color="k", ls="--", lw=1, label="command")
    ax_v.axhline(0.0, color="0.6", lw=0.8)
    ax_v.set(ylabel="speed v (m/s)", title="Traction step: +20 kN, then -30 kN (brakes, then reverses), then 0")
    ax_f.set(ylabel="force at the wheels (kN)", xlabel="time (s)", ylim=(-35, 45))
    ax_v.legend(loc="upper right")
    ax_f.legend(loc="upper right", fontsize="small", ncol=2)

    r = runs["articulation"]
    steer = params.steering
    artists += ax_rate.step(r.time, r.command[:, 1], where="post", color="k", ls="--", lw=1, label="command")
    artists += ax_rate.plot(r.time, r.articulation_rate, color="tab:green", label="actual")
    for sign in (1, -1):
        ax_rate.axhline(sign * steer.max_rate, color="tab:orange", ls="-.", lw=1)
        ax_gamma.axhline(sign * steer.stop_angle, color="tab:orange", ls="-.", lw=1)
        ax_gamma.axhline(sign * vehicle.gamma_max, color="0.5", ls=":", lw=1)
    ax_rate.text(3.6, steer.max_rate + 0.01, "flow limit", color="tab:orange", fontsize="small")
    ax_gamma.text(5.5, steer.stop_angle + 0.01, "mechanical stop", color="tab:orange", fontsize="small")
    ax_gamma.text(5.5, vehicle.gamma_max - 0.035, "planner gamma_max", color="0.4", fontsize="small")
    artists += ax_gamma.plot(r.time, r.true_state[:, 3], color="tab:green")
    ax_rate.set(ylabel="articulation rate (rad/s)", title="Articulation-rate step at standstill (payload-independent)")
    ax_gamma.set(ylabel="articulation angle (rad)", xlabel="time (s)", ylim=(-0.1, 0.55))
    ax_rate.legend(loc="upper right")
    for ax in axes:
        ax.grid(alpha=0.3)
    return artists


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--output", type=pathlib.Path, default=DEFAULT_OUTPUT, help="PNG to write")
    parser.add_argument("--repeats", type=int, default=3, help="timing runs of the 40 s profile (median)")
    args = parser.parse_args(argv)

    vehicle = VehicleParams()
    params = HighFidelityParams()
    runs = step_responses(vehicle, params)
    fig, axes = plt.subplots(2, 2, figsize=(13, 8), sharex="col", constrained_layout=True)
    plot_step_responses(runs, params, vehicle, axes=[axes[0, 0], axes[1, 0], axes[0, 1], axes[1, 1]])
    fig.suptitle("High-fidelity wheel-loader plant: step responses (slip, lags, ground disturbances on)")
    args.output.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.output, dpi=110)
    print(f"wrote {args.output}")
    for key in ("traction_empty", "traction_loaded"):
        r = runs[key]
        print(f"{key}: peak speed {r.true_speed.max():.2f} m/s, final {r.true_speed[-1]:.2f} m/s")
    print(f"traction step {TRACTION_STEP}, articulation step {ARTICULATION_STEP}")

    times, commands = benchmark_commands()
    timings = [
        simulate_open_loop(
            vehicle, params, times=times, commands=commands, duration=40.0, payload_until_s=20.0, command_period=0.2
        )
        for _ in range(max(args.repeats, 1))
    ]
    wall = statistics.median(r.wall_time_s for r in timings)
    r = timings[0]
    print(
        f"40 s of driving (commands held at 5 Hz): median wall time {wall:.3f} s over {len(timings)} runs; "
        f"{r.integrator_steps} steps, {r.step_shrinkages} shrunk, {r.derivative_evaluations} derivative evaluations"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
