"""The ``Robot`` seam (architecture.md): what the controller, explorer and assembly need of an arm.

The simulated Panda (:mod:`takeapart.worlds.sim.panda`) implements it; a hardware backend (libfranka)
could implement it later without touching ``control``, ``assembly`` or ``learning``. Nothing in
``control`` imports MuJoCo.

Conventions (method.md): SI units; quaternions unit, scalar-first ``(w, x, y, z)``; every pose, twist and
wrench is of the tool centre point (TCP) of the grasped part, expressed in the object frame (the frame of
the fixed part).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from takeapart.errors import InputError
from takeapart.geometry import Pose, is_real
from takeapart.primitives.quaternion import UNIT_NORM_TOLERANCE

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


_STATE_SHAPES = {
    "position": (3,),
    "quaternion": (4,),
    "velocity": (3,),
    "angular_velocity": (3,),
    "force": (3,),
    "torque": (3,),
}


def check_state(state: object, source: str) -> None:
    """Check what a robot reported against :class:`RobotState`: each field's shape, finite values, a
    unit quaternion. For the seam's first measurement of a run (a backend of one's own gets one clear
    message instead of a broadcasting error, or a wrong reading of a safety limit, deep in a motion).

    Args:
        state: what ``source`` returned.
        source: who returned it, for the message (e.g. ``"MyArm.reset()"``).

    Raises:
        InputError: naming ``source``, the field and what was expected.
    """
    if not isinstance(state, RobotState):
        raise InputError(f"{source} returned a {type(state).__name__}; expected a RobotState")
    if not (isinstance(state.time, int | float) and math.isfinite(state.time)):
        raise InputError(f"{source}: time = {state.time!r}; expected a finite number of seconds")
    for name, shape in _STATE_SHAPES.items():
        value = getattr(state, name)
        if not isinstance(value, np.ndarray) or value.shape != shape:
            what = value.shape if isinstance(value, np.ndarray) else type(value).__name__
            raise InputError(f"{source}: {name} is {what}; expected a numpy array of shape {shape}")
        if not np.all(np.isfinite(value)):
            raise InputError(f"{source}: {name} = {value.tolist()}; expected finite numbers")
    norm = float(np.linalg.norm(state.quaternion))
    if abs(norm - 1.0) > UNIT_NORM_TOLERANCE:
        raise InputError(
            f"{source}: quaternion = {state.quaternion.tolist()} has norm {norm:.6g}; expected a unit "
            "quaternion, scalar first (w, x, y, z)"
        )


def _eye3() -> FloatArray:
    return np.eye(3)


def _zeros6() -> FloatArray:
    return np.zeros(6)


@dataclass(frozen=True, slots=True)
class ImpedanceCommand:
    """A set point of the Cartesian impedance law (Eqs. 11-13, method.md §4).

    Stiffness is given along the axes of the frames: ``stiffness[:3]`` along the columns of
    ``frame_position`` (R_p = [t_p n_p b_p]), ``stiffness[3:]`` about the columns of
    ``frame_orientation`` (R_o). Damping follows from the stiffness and ``damping_ratio``.

    A value: its fields cannot be rebound (make a new command, e.g. with ``dataclasses.replace``).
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
    """An arm holding the part, under Cartesian impedance control, stepped at its control period.

    Optional: an attribute ``probe_duration`` [s], how long a probing pulse lasts on this arm
    (:data:`DEFAULT_PROBE_DURATION` if it has none): long enough for its part to move about 1.5 δ in
    free space under a probe (f₀ = 3 N at 500 N/m, m₀ = 0.3 N·m at 2 N·m/rad). A slow arm needs longer
    pulses than a light one; a pulse much longer than that lets a light part creep along a wall as far
    as a free one moves, and a blocked way passes for a free one. The compliant explorer uses it where
    a task does not set ``[explorer] probe_duration``.
    """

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


DEFAULT_PROBE_DURATION = 0.15
"""[s] a probing pulse on a robot that does not give its own ``probe_duration`` (method.md §4's value,
the point mass's)."""


MAX_SAFETY_LIMITS = {"force_limit": 1000.0, "torque_limit": 100.0}
"""[N, N·m] the highest safety limits: beyond them a limit protects nothing (the Panda's wrist joints
take 12 N·m; the defaults are 40 N and 5 N·m)."""


def check_safety_limit(name: str, value: object) -> str | None:
    """What is wrong with the safety limit ``name`` = ``value`` (a finite number above 0, at most
    :data:`MAX_SAFETY_LIMITS`), or None."""
    unit = "N" if name == "force_limit" else "N·m"
    most = MAX_SAFETY_LIMITS[name]
    if not (is_real(value) and 0 < value <= most):  # type: ignore[operator]  # NaN fails too
        return f"{name} = {value!r}: expected a finite positive number, at most {most:g} [{unit}]"
    return None


@runtime_checkable
class Placeable(Protocol):
    """A robot that can also be put, at rest, with the TCP at a given pose where the part is free (a
    person handing the part over). The simulated Panda can; a real arm would need a person."""

    def place(self, tcp_pose: Pose) -> RobotState:
        """Reset with the TCP at ``tcp_pose`` (object frame) and report the state."""
        ...
