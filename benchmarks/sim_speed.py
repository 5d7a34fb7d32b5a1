"""Speed of the simulated Panda on the bulb scene: raw ``mj_step`` against the full control loop.

The full loop is :meth:`PandaRobot.step` (impedance law + wrist-sensor wrench + physics + state). The raw
figure replays the very same torques with bare ``mj_step`` on a copy of the data, so both run the same
contacts (checked: both end in the same joint positions and velocities, bit for bit). The motion is the
bulb turning in its groove to the junction and back (pins in contact), with a new command every period,
as the explorer issues them.

    python benchmarks/sim_speed.py [--seconds 5] [--repeats 3]

Times are CPU time of this process (``time.process_time``), best of ``--repeats``: the machine is shared,
and wall time would also count the other jobs' turns on the cores. Prints a table, then as its last line
one JSON object with the same figures.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import mujoco
import numpy as np

from takeapart.control.robot import ImpedanceCommand
from takeapart.worlds.sim.bulb_scene import build_bulb_scene
from takeapart.worlds.sim.panda import PandaRobot

_clock = time.process_time
"""CPU time of this process: on a shared machine, wall time also counts the other jobs' turns."""

STIFFNESS = np.array([2000.0, 2000.0, 1000.0, 60.0, 60.0, 20.0])


def _commands(n: int, lock_deg: float) -> list[ImpedanceCommand]:
    """A set point turning to the junction and back (a triangle in rotation), pressing up a little."""
    out = []
    for i in range(n):
        phase = 1.0 - abs(2.0 * i / n - 1.0)
        a = math.radians(lock_deg) * phase
        out.append(
            ImpedanceCommand(
                position=np.array([0.0, 0.0, 0.002]),
                quaternion=np.array([math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)]),
                stiffness=STIFFNESS,
            )
        )
    return out


def _frame_command(i: int) -> ImpedanceCommand:
    """A hold command whose R_p turns a little every time (the explorer's follow mode)."""
    a = 1e-3 * i
    r = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return ImpedanceCommand(
        position=np.zeros(3), quaternion=np.array([1.0, 0.0, 0.0, 0.0]), stiffness=STIFFNESS, frame_position=r
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per measurement")
    parser.add_argument("--repeats", type=int, default=3, help="measurements of each; the best is kept")
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats {args.repeats}: expected at least 1")

    scene = build_bulb_scene()
    robot = PandaRobot(scene)
    if not (math.isfinite(args.seconds) and round(args.seconds / robot.dt) >= 1):
        parser.error(f"--seconds {args.seconds}: expected at least one control period, {robot.dt:g} s")
    n = round(args.seconds / robot.dt)
    commands = _commands(n, scene.params.lock_angle_deg)

    m = robot.model
    best_loop = best_raw = math.inf
    contacts = 0
    same_motion = True
    for _ in range(args.repeats):  # alternate, keep the best of each: the machine is shared
        robot.reset()
        start_data = mujoco.MjData(m)
        mujoco.mj_copyData(start_data, m, robot.data)
        torques = np.zeros((n, 7))
        contacts = 0
        t0 = _clock()
        for i in range(n):
            robot.command(commands[i])
            robot.step()
            torques[i] = robot.data.ctrl
            contacts += robot.data.ncon
        best_loop = min(best_loop, _clock() - t0)

        d = start_data
        t0 = _clock()
        for i in range(n):
            d.ctrl[:] = torques[i]
            mujoco.mj_step(m, d)
        best_raw = min(best_raw, _clock() - t0)
        same_motion &= np.array_equal(d.qpos, robot.data.qpos) and np.array_equal(d.qvel, robot.data.qvel)

    # a command with new frames R_p, R_o (recomputes the gain matrices) and one that only moves the set point
    frames = [_frame_command(i) for i in range(2000)]
    t0 = _clock()
    for cmd in frames:
        robot.command(cmd)
    new_frame_us = (_clock() - t0) / len(frames) * 1e6
    t0 = _clock()
    for cmd in commands[:2000]:
        robot.command(cmd)
    same_frame_us = (_clock() - t0) / 2000 * 1e6

    raw_rate = n / best_raw
    loop_rate = n / best_loop
    figures = {
        "scene": "bulb",
        "steps": n,
        "repeats": args.repeats,
        "dt": robot.dt,
        "mean_contacts": round(contacts / n, 2),
        "raw_mj_step_steps_per_s": round(raw_rate),
        "loop_steps_per_s": round(loop_rate),
        "ratio_loop_to_raw": round(loop_rate / raw_rate, 3),
        "real_time_factor": round(loop_rate * robot.dt, 2),
        "us_per_step_raw": round(1e6 / raw_rate, 1),
        "us_per_step_loop": round(1e6 / loop_rate, 1),
        "us_per_command_new_frames": round(new_frame_us, 1),
        "us_per_command_same_frames": round(same_frame_us, 1),
        "same_motion": same_motion,
    }
    print(
        f"bulb scene, {n} steps of {robot.dt * 1e3:.0f} ms (best of {args.repeats}), "
        f"{contacts / n:.1f} contacts per step on average"
    )
    print(f"{'':44s} {'steps/s':>10s} {'µs/step':>9s}")
    print(f"{'raw mj_step (the same torques)':44s} {raw_rate:10.0f} {1e6 / raw_rate:9.1f}")
    print(f"{'full loop: command + law + sensor + mj_step':44s} {loop_rate:10.0f} {1e6 / loop_rate:9.1f}")
    print(
        f"ratio loop/raw {loop_rate / raw_rate:.2f}; real-time factor of the loop {loop_rate * robot.dt:.1f}×"
        f"; the same motion: {same_motion}"
    )
    print(f"command(): {same_frame_us:.1f} µs moving the set point, {new_frame_us:.1f} µs with new R_p, R_o")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
