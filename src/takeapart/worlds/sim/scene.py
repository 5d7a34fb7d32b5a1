"""What a scene builder hands to the robot, the renderer and the pictures: a compiled model plus metadata.

Frames (method.md conventions): the *object frame* is the nominal frame of the fixed part (casing or maze
plate); its axes are parallel to the world's, so a pose in it is the world pose shifted by
``object_origin``. The fixed part may be placed off its nominal pose on purpose (a perturbation the
robot is not told about): the object frame stays nominal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from takeapart.config import MAX_SEED
from takeapart.geometry import MAX_PART_DISPLACEMENT, MAX_PART_TURN_DEG, Pose
from takeapart.worlds.sim import MAX_FORCE_NOISE, MAX_TORQUE_NOISE

if TYPE_CHECKING:
    import mujoco

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SceneNames:
    """Names of the model elements the robot needs (MuJoCo names, fixed by the builders)."""

    part_body: str = "part"
    """The grasped part (rigid child of the gripper)."""
    gripper_body: str = "gripper"
    """The rigid gripper at the flange; the wrist sensor measures the wrench link7 exerts on it."""
    tcp_site: str = "tcp"
    """The TCP site, on the part at its nominal grasp, axes aligned with the object frame at the start."""
    wrist_site: str = "wrist_ft"
    """The wrist force/torque sensor site (flange)."""
    hang_com_site: str = "hang_com"
    """A site at the centre of mass of everything below the wrist sensor (gripper + part)."""
    force_sensor: str = "wrist_force"
    """Force sensor at the wrist site [N], site frame."""
    torque_sensor: str = "wrist_torque"
    """Torque sensor at the wrist site [N·m], about the site, site frame."""
    fixed_body: str = "fixed"
    """The fixed part (casing or maze plate)."""


@dataclass(frozen=True)
class Scene:
    """A compiled scene: the Panda holding the part in the assembled start state, and its metadata."""

    name: str
    """Its name in the registry of scenes (:mod:`takeapart.scenes`): "bulb", "maze" or your own."""
    model: mujoco.MjModel = field(repr=False)
    """The compiled model (1 ms timestep, 7 torque motors, nv = 7)."""
    params: Any
    """The parameter dataclass it was built from (BulbSceneParams / MazeSceneParams)."""
    object_origin: FloatArray
    """(3,) world position of the object frame's origin (axes parallel to the world's)."""
    start_tcp: Pose
    """The assembled start pose of the TCP, in the object frame (the part where the fixed part really
    is, seen through the nominal grasp)."""
    start_qpos: FloatArray
    """(7,) joint posture at the start (found by IK, well inside the joint limits)."""
    free_space: Any
    """Description of the free space for pictures (:class:`~.bulb_scene.BulbSlot` or
    :class:`~.maze_scene.MazeMap`)."""
    key_states: dict[str, Pose]
    """Ground-truth key states by name (object frame). For tests, pictures and the reports' ground truth
    (``true_error`` of an assembly) only: the learner and the robot never read them."""
    camera: tuple[float, float, float, tuple[float, float, float]]
    """A good fixed camera: (azimuth [deg], elevation [deg], distance [m], the point it looks at in the
    object frame [m])."""
    names: SceneNames = field(default_factory=SceneNames)
    """Names of the model elements."""


@dataclass(frozen=True)
class ScenePerturbations:
    """The fields every scene's parameters share: where the fixed part and the grasp really are, and the
    wrist sensor's noise, none of which the robot is told. A scene's parameter class subclasses it (a
    frozen dataclass too), adds its own fields, and calls :func:`check_perturbations` in its
    ``__post_init__``."""

    offset: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    """Where the fixed part really is relative to its nominal pose (dx, dy, dz [m], rz [deg]): a
    deterministic perturbation, for the assembly."""
    grasp_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Where the part really sits in the gripper relative to the nominal grasp (x, y, z [m], TCP axes)."""
    force_noise: float = 0.0
    """Std [N] of Gaussian noise on each force axis of the wrist sensor."""
    torque_noise: float = 0.0
    """Std [N·m] of Gaussian noise on each torque axis of the wrist sensor."""
    noise_seed: int = 0
    """Seed of the sensor noise (the same seed gives the same noise)."""


def check_perturbations(params: Any) -> None:
    """Validate the perturbation fields every scene's parameters share (``offset``, ``grasp_offset``,
    ``force_noise``, ``torque_noise``, ``noise_seed``); raises ``ValueError`` naming the field."""
    offset, grasp = params.offset, params.grasp_offset
    if len(offset) != 4 or len(grasp) != 3:
        raise ValueError(
            "offset = (dx, dy, dz, rz_deg) and grasp_offset = (x, y, z): expected 4 and 3 numbers"
        )
    for name, values in (("offset", offset), ("grasp_offset", grasp)):
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"{name} = {list(values)}: expected finite numbers")
    if (
        max(abs(v) for v in (*offset[:3], *grasp)) > MAX_PART_DISPLACEMENT
        or abs(offset[3]) > MAX_PART_TURN_DEG
    ):
        raise ValueError(
            f"offset = {list(offset)}, grasp_offset = {list(grasp)}: expected perturbations within "
            f"{MAX_PART_DISPLACEMENT * 1e3:g} mm and {MAX_PART_TURN_DEG:g}°"
        )
    check_sensor_noise(params.force_noise, params.torque_noise)
    if not 0 <= params.noise_seed <= MAX_SEED:
        raise ValueError(f"noise_seed = {params.noise_seed}: expected an integer from 0 to 2**64 - 1")


def check_sensor_noise(force_noise: float, torque_noise: float) -> None:
    """Validate the wrist sensor's noise (standard deviations per axis, up to :data:`MAX_FORCE_NOISE`
    and :data:`MAX_TORQUE_NOISE`); raises ``ValueError`` naming the field."""
    noise = (
        ("force_noise", force_noise, MAX_FORCE_NOISE, "N"),
        ("torque_noise", torque_noise, MAX_TORQUE_NOISE, "N·m"),
    )
    for name, value, most, unit in noise:
        if not (math.isfinite(value) and 0 <= value <= most):
            raise ValueError(
                f"{name} = {value}: expected a finite standard deviation from 0 to {most:g} {unit}"
            )
