"""Building blocks of a MuJoCo scene for the simulated Panda: the part in the gripper, the fixed part,
contact settings, the stand, the floor and the light, and small rotation helpers.

The bundled builders (:mod:`.bulb_scene`, :mod:`.maze_scene`) are made of them, and so is a scene of
one's own (docs/extending.md, "A MuJoCo scene of your own"; ``examples/your_own_scene.py``). Start from
``spec, gripper = panda.panda_spec()``, then::

    part, home_tcp = add_part(gripper, held)         # the grasped part's body, with the tcp site
    fixed = add_fixed(spec, origin, params.offset)   # the fixed part's body where it really is
    fixed.add_geom(..., **contact_settings(friction, part=False))
    add_stand(spec, x, y, top, half_width)
    add_floor_and_light(spec)

Arguments are checked here (ValueError naming the argument): these are called with a user's numbers.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from takeapart.worlds.sim import panda

FloatArray = NDArray[np.float64]


def _finite(value: object) -> bool:
    """A finite real number: a Python or numpy number, or a 0-d array of one (not a boolean)."""
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):
        return False
    return a.ndim == 0 and a.dtype.kind in "iuf" and bool(np.isfinite(a))


def _point(value: object, n: int) -> bool:
    """``n`` finite real numbers."""
    try:
        return len(value) == n and all(_finite(v) for v in value)  # type: ignore[arg-type, attr-defined]
    except TypeError:
        return False


def contact_settings(friction: float, *, part: bool, bit: int | None = None) -> dict[str, Any]:
    """Geom attributes for contact: the part's geoms collide with the fixed part's and nothing else.

    The collision bits make exactly the pairs (part, fixed part) candidates: a part geom has
    contype = ``bit``, conaffinity 0; a fixed geom contype 0, conaffinity = ``bit``; the arm has both 0.
    ``bit`` defaults to PART_CONTYPE; a scene may use other bits to pair only some part geoms with some
    fixed geoms (fewer narrow-phase tests). Solver settings from sim-notes (hold a 0.3 mm fit, margin 0).
    """
    if not (_finite(friction) and friction > 0):
        raise ValueError(f"contact_settings: friction = {friction!r}; expected a finite number > 0")
    b = panda.PART_CONTYPE if bit is None else bit
    kind = np.asarray(b).dtype.kind if np.ndim(b) == 0 else ""
    if kind not in ("i", "u") or not 0 < int(b) < 2**31 or int(b) & (int(b) - 1):
        raise ValueError(f"contact_settings: bit = {bit!r}; expected one collision bit, a power of 2")
    b = int(b)
    return {
        "contype": b if part else 0,
        "conaffinity": 0 if part else b,
        "condim": 3,
        "friction": [float(friction), 0.005, 0.0001],
        "solref": list(panda.CONTACT_SOLREF),
        "solimp": list(panda.CONTACT_SOLIMP),
        "margin": 0.0,
    }


@cache
def _home_gripper_frame_cached() -> tuple[tuple[float, ...], tuple[float, ...]]:
    spec, _ = panda.panda_spec()
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[:7] = panda.HOME_QPOS
    mujoco.mj_kinematics(model, data)
    gid = model.body("gripper").id
    return tuple(data.xpos[gid].tolist()), tuple(data.xmat[gid].tolist())


def home_gripper_frame() -> tuple[FloatArray, FloatArray]:
    """World position and rotation of the gripper frame in the design posture (computed once)."""
    pos, rot = _home_gripper_frame_cached()
    return np.array(pos), np.array(rot).reshape(3, 3)


def add_part(gripper: mujoco.MjsBody, held: float) -> tuple[mujoco.MjsBody, FloatArray]:
    """The grasped part's body and the TCP's world position at the home posture.

    The body ``part`` is a rigid child of ``gripper`` at the TCP, ``held`` [m] of the part between the
    fingertips and the TCP, its axes those of the object frame (the world's, at the home posture); it
    carries the ``tcp`` site. The part's geoms go into it, shifted by the grasp offset (which the robot
    is not told).

    Raises:
        ValueError: ``held`` is not a finite length ≥ 0.
    """
    if not (_finite(held) and held >= 0):
        raise ValueError(f"add_part: held = {held!r}; expected a finite length [m] ≥ 0")
    flange_pos, flange_rot = home_gripper_frame()
    tcp_depth = panda.GRIPPER_LENGTH + held
    part = gripper.add_body(name="part", pos=[0, 0, tcp_depth], quat=quat_from_matrix(flange_rot.T).tolist())
    part.add_site(name="tcp", size=[0.003, 0, 0], rgba=[1, 0, 0, 1], group=4)
    return part, flange_pos + flange_rot[:, 2] * tcp_depth


def add_fixed(
    spec: mujoco.MjSpec, origin: FloatArray, offset: tuple[float, float, float, float]
) -> mujoco.MjsBody:
    """The fixed part's body ``fixed``: at the object frame's ``origin`` (world) moved by ``offset``
    (dx, dy, dz [m], rz [deg]: where it really is, which the robot is not told)."""
    if not _point(origin, 3):
        raise ValueError(f"add_fixed: origin = {origin!r}; expected three finite numbers (x, y, z) [m]")
    if not _point(offset, 4):
        raise ValueError(f"add_fixed: offset = {offset!r}; expected four finite numbers (dx, dy, dz, rz_deg)")
    dx, dy, dz, rz = (float(v) for v in offset)
    return spec.worldbody.add_body(
        name="fixed",
        pos=(np.asarray(origin, dtype=float) + np.array([dx, dy, dz])).tolist(),
        quat=quat_z(math.radians(rz)).tolist(),
    )


def add_stand(spec: mujoco.MjSpec, x: float, y: float, top: float, half_width: float) -> None:
    """A grey box from the floor up to ``top`` [m] under the fixed part, centred at (``x``, ``y``): what
    it stands on in the pictures (it collides with nothing)."""
    for name, value in (("x", x), ("y", y)):
        if not _finite(value):
            raise ValueError(f"add_stand: {name} = {value!r}; expected a finite position [m]")
    for name, value in (("top", top), ("half_width", half_width)):
        if not (_finite(value) and value > 0):
            raise ValueError(f"add_stand: {name} = {value!r}; expected a finite length [m] > 0")
    spec.worldbody.add_geom(
        name="stand",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[x, y, top / 2],
        size=[half_width, half_width, top / 2],
        rgba=[0.6, 0.6, 0.62, 1],
        contype=0,
        conaffinity=0,
    )


def add_floor_and_light(spec: mujoco.MjSpec) -> None:
    """The floor (a plane ``floor`` that collides with nothing) and the key light ``key``."""
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[1.5, 1.5, 0.01],
        rgba=[0.82, 0.82, 0.8, 1],
        contype=0,
        conaffinity=0,
    )
    spec.worldbody.add_light(name="key", pos=[0.6, -0.6, 1.6], dir=[-0.3, 0.3, -1])


def rot_z(a: float) -> FloatArray:
    """(3, 3) the rotation by ``a`` [rad] about z."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def quat_z(a: float) -> FloatArray:
    """(4,) the rotation by ``a`` [rad] about z, wxyz."""
    return np.array([math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)])


def quat_from_matrix(rot: FloatArray) -> FloatArray:
    """(4,) the quaternion, wxyz, of a (3, 3) rotation matrix (MuJoCo's ``mju_mat2Quat``)."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot).ravel())
    return q
