"""Scripted motions for the simulation tests: hand-written waypoints in z and rotation about z."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from takeapart.control.robot import ImpedanceCommand, RobotState
from takeapart.worlds.sim.panda import PandaRobot

SCRIPT_STIFFNESS = np.array([2000.0, 2000.0, 1000.0, 60.0, 60.0, 20.0])
"""Stiff in x, y, rx, ry; softer in the searched DOFs z and rz (so the casing, not the set point, decides)."""


def quat_z(angle: float) -> np.ndarray:
    return np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])


def yaw_deg(q: np.ndarray) -> float:
    """Rotation about z [deg] of a quaternion that is (nearly) a pure z rotation."""
    return math.degrees(2 * math.atan2(q[3], q[0]))


@dataclass
class Leg:
    """Result of one scripted leg."""

    final: RobotState
    peak_force: float
    peak_torque: float


def move(
    robot: PandaRobot,
    start: tuple[float, float],
    goal: tuple[float, float],
    *,
    ramp: float = 1.0,
    hold: float = 1.0,
    stiffness: np.ndarray = SCRIPT_STIFFNESS,
    xy: tuple[float, float] = (0.0, 0.0),
) -> Leg:
    """Ramp the set point from (z, yaw_deg) ``start`` to ``goal`` in ``ramp`` s, then hold it ``hold`` s."""
    n_ramp = round(ramp / robot.dt)
    n = n_ramp + round(hold / robot.dt)
    peak_f = peak_t = 0.0
    state = robot.state()
    for i in range(n):
        s = min(1.0, (i + 1) / n_ramp)
        z = start[0] + (goal[0] - start[0]) * s
        a = math.radians(start[1] + (goal[1] - start[1]) * s)
        robot.command(
            ImpedanceCommand(position=np.array([xy[0], xy[1], z]), quaternion=quat_z(a), stiffness=stiffness)
        )
        state = robot.step()
        peak_f = max(peak_f, float(np.linalg.norm(state.force)))
        peak_t = max(peak_t, float(np.linalg.norm(state.torque)))
    return Leg(state, peak_f, peak_t)
