"""The ``Robot`` seam (architecture.md): what the controller, explorer and assembly need of an arm.

The simulated Panda (:mod:`takeapart.worlds.sim.panda`) implements it; a hardware backend (libfranka)
could implement it later without touching ``control``, ``assembly`` or ``learning``. Nothing in
``control`` imports MuJoCo.

Conventions (method.md): SI units; quaternions unit, scalar-first ``(w, x, y, z)``; every pose, twist and
wrench is of the tool centre point (TCP) of the grasped part, expressed in the object frame (the frame of
the fixed part).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from takeapart.geometry import Pose

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class RobotState:
    """One measurement of the robot, at the TCP, in the object frame."""

    time: float
    """Seconds since the last reset."""
    position: FloatArray
    """(3,) TCP position p."""
    quaternion: FloatArray
    """(4,) TCP orientation q, wxyz."""
    velocity: FloatArray
    """(3,) linear velocity ṗ."""
    angular_velocity: FloatArray
    """(3,) angular velocity ω."""
    force: FloatArray
    """(3,) contact force the environment exerts on the part, at the TCP (gravity and inertia of what
    hangs below the wrist sensor removed)."""
    torque: FloatArray
    """(3,) contact torque the environment exerts on the part, about the TCP."""


def _eye3() -> FloatArray:
    return np.eye(3)


def _zeros6() -> FloatArray:
    return np.zeros(6)


@dataclass
class ImpedanceCommand:
    """A set point of the Cartesian impedance law (Eqs. 11-13, method.md §4).

    Stiffness is given along the axes of the frames: ``stiffness[:3]`` along the columns of
    ``frame_position`` (R_p = [t_p n_p b_p]), ``stiffness[3:]`` about the columns of
    ``frame_orientation`` (R_o). Damping follows from the stiffness and ``damping_ratio``.
    """

    position: FloatArray
    """(3,) desired TCP position p_d."""
    quaternion: FloatArray
    """(4,) desired TCP orientation q_d, wxyz."""
    stiffness: FloatArray
    """(6,) [N/m]*3 along R_p axes, [N·m/rad]*3 about R_o axes."""
    frame_position: FloatArray = field(default_factory=_eye3)
    """(3, 3) R_p, columns = stiffness axes of translation, in the object frame."""
    frame_orientation: FloatArray = field(default_factory=_eye3)
    """(3, 3) R_o, columns = stiffness axes of rotation, in the object frame."""
    wrench: FloatArray = field(default_factory=_zeros6)
    """(6,) feed-forward wrench f_c = [force, torque] in the object frame, applied by the robot."""
    damping_ratio: float = 1.0
    """ζ of the damping along each stiffness axis: D_i = 2ζ√(k_i λ_i) with the arm's inertia λ_i along
    it, where the robot scales the damping so (the simulated Panda does), else the paper's 2ζ√k_i."""


class Robot(Protocol):
    """An arm holding the part, under Cartesian impedance control, stepped at its control period."""

    @property
    def dt(self) -> float:
        """Control period in seconds (1 ms for the simulated Panda)."""
        ...

    def reset(self) -> RobotState:
        """Return to the start configuration (the part assembled, at rest) and report the state."""
        ...

    def state(self) -> RobotState:
        """The latest measurement."""
        ...

    def command(self, cmd: ImpedanceCommand) -> None:
        """Set the impedance set point used from the next step on."""
        ...

    def step(self) -> RobotState:
        """Advance one control period under the current command; return the new measurement."""
        ...


@runtime_checkable
class Placeable(Protocol):
    """A robot that can also be put, at rest, with the TCP at a given pose where the part is free (a
    person handing the part over). The simulated Panda can; a real arm would need a person."""

    def place(self, tcp_pose: Pose) -> RobotState:
        """Reset with the TCP at ``tcp_pose`` (object frame) and report the state."""
        ...
