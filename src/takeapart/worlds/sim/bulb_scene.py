"""The car bulb in its bayonet casing (paper Sec. V, Fig. 5), built from primitives with ``MjSpec``.

The bulb is a capsule with ``pins`` radial capsule pins (capsules, not cylinders: sim-notes). The casing
is a tube of box segments around a bore of radius ``bulb_radius + clearance``, with a slot cut through
its wall for every pin. Unrolled into (rotation about z, z) coordinates of the bulb, each slot is the
paper's Fig. 5 with exactly four key states::

      z ^        exit channel (width of a pin + 2 clearance), open at the casing top → target
        |            | |
        |  [=========+=+=====]      groove (height of a pin + 2 clearance)
        |  start     junction  dead end
        +---0---------L-------L±D----> rotation about z (signed like L)

start (locked: pulling straight out or turning the other way is blocked), decision (the junction),
target (out of the casing) and penalty (the dead end; ``dead_end_angle_deg = 0`` removes it). Ring
segments tile the tube; where a slot face is, a filler box is turned to the pin's angle so that the face
is flat and parallel to the pin. Only the bulb and its pins collide with the casing: the pins with the
slotted wall, the bulb's body with a thin 12-face bore polygon inside it (separate collision bits).

Coordinates: the object frame is the casing's nominal frame, its axes parallel to the world's, z up the
bulb axis, origin on the axis at the height of the pins' centre line in the locked state. The assembled
TCP pose (nominal) is the origin with the identity orientation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from takeapart.geometry import Pose
from takeapart.worlds.sim import panda
from takeapart.worlds.sim.building import (
    add_fixed,
    add_floor_and_light,
    add_part,
    add_stand,
    contact_settings,
    quat_z,
    rot_z,
)
from takeapart.worlds.sim.params import (
    GRASP_DEPTH,
    MAX_SEGMENT_DEG,
    BulbSceneParams,
    SlotGeometry,
)
from takeapart.worlds.sim.scene import Scene

FloatArray = NDArray[np.float64]

BORE_SEGMENTS = 12
"""Faces of the bore polygon the bulb's body is guided by (sim-notes: 12–24 are enough)."""

BORE_BIT = 2
"""Collision bit pairing the bulb's body with the bore only (the pins use PART_CONTYPE with the slotted
wall): the body's bounding box spans the whole casing, and this halves its narrow-phase tests."""

ABOVE_CASING = 0.020
"""Length [m] of the bulb's cylinder above the top of the casing in the locked state (held by the gripper)."""

BELOW_PINS = 0.008
"""Length [m] of the bulb's cylinder below the pins' centre line (guided by the bore)."""


@dataclass(frozen=True)
class BulbSlot:
    """The free space of one pin, unrolled into (rotation about z [deg], z [m]) of the bulb (paper Fig. 5).

    Coordinates are those of the bulb relative to its locked start, in the casing's frame. ``outline`` is
    the gap cut in the casing (groove plus exit channel) as a closed polygon, to draw like Fig. 5 top.
    """

    start: tuple[float, float]
    """The locked start (state 1)."""
    junction: tuple[float, float]
    """Where the exit channel leaves the groove (state 2, decision)."""
    exit: tuple[float, float]
    """Where the pins leave the casing at the top of the exit channel (towards state 3, target)."""
    dead_end: tuple[float, float] | None
    """The end of the groove past the junction (state 4, penalty); None without one."""
    outline: tuple[tuple[float, float], ...]
    """Polygon of the slot in the casing wall (rotation [deg], z [m]) at the pins' mid radius."""
    angular_play_deg: float
    """± rotation the bulb has at a groove end (slot gap over the pin's lever; with a single pin the
    bore's radial gap adds to it)."""
    axial_play: float
    """± axial play [m] of the pin in the groove: the clearance, with the bulb centred in its bore (a
    single pin's bulb may also shift sideways, which lets the pin rise further: 2.5 mm for a 2 mm
    clearance in a 6 mm wall, measured by a review)."""
    casing_top: float
    """z [m] of the casing's top face."""


def build_bulb_scene(params: BulbSceneParams | None = None) -> Scene:
    """Compile the bulb scene: the Panda holding the bulb locked in its casing (start state, Fig. 5 (1)).

    Returns:
        The scene; ``free_space`` is a :class:`BulbSlot`; ``key_states`` has ``start``, ``decision``,
        ``target`` and (with a dead end) ``penalty`` TCP poses in the object frame.
    """
    p = params if params is not None else BulbSceneParams()
    geo = SlotGeometry.of(p)
    spec, gripper = panda.panda_spec()
    # The part body sits at the nominal grasp with its axes = the object frame at the start; the
    # bulb's geoms are shifted by the grasp offset inside it (the robot does not know that shift).
    part, origin = add_part(gripper, GRASP_DEPTH)
    g = np.asarray(p.grasp_offset, dtype=float)
    pin_contact = contact_settings(p.friction, part=True)
    bulb_top = p.insert_depth + ABOVE_CASING
    part.add_geom(
        name="bulb",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[g[0], g[1], g[2] - BELOW_PINS, g[0], g[1], g[2] + bulb_top],
        size=[p.bulb_radius, 0, 0],
        mass=0.030,
        rgba=[0.95, 0.93, 0.75, 1],
        **contact_settings(p.friction, part=True, bit=BORE_BIT),
    )
    for k in range(p.pins):
        a = 2 * math.pi * k / p.pins
        u = np.array([math.cos(a), math.sin(a), 0.0])
        inner = g + u * (p.bulb_radius - p.pin_radius)
        outer = g + u * (geo.r_pin_tip - p.pin_radius)
        part.add_geom(
            name=f"pin{k}",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[*inner, *outer],
            size=[p.pin_radius, 0, 0],
            mass=0.002,
            rgba=[0.55, 0.35, 0.2, 1],
            **pin_contact,
        )

    casing = add_fixed(spec, origin, p.offset)
    casing_pos = np.array(casing.pos, dtype=float)
    wall_contact = contact_settings(p.friction, part=False)
    floor_z = -BELOW_PINS - p.bulb_radius - 0.004
    for i, (pos, quat, half) in enumerate(bore_boxes(p, floor_z)):
        casing.add_geom(
            name=f"bore{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=pos.tolist(),
            quat=quat.tolist(),
            size=half.tolist(),
            group=3,
            rgba=[0.30, 0.45, 0.65, 1],
            **contact_settings(p.friction, part=False, bit=BORE_BIT),
        )
    for i, (pos, quat, half) in enumerate(casing_boxes(p, floor_z)):
        casing.add_geom(
            name=f"casing{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=pos.tolist(),
            quat=quat.tolist(),
            size=half.tolist(),
            rgba=[0.30, 0.45, 0.65, 1],
            **wall_contact,
        )
    casing.add_geom(
        name="casing_floor",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        pos=[0, 0, floor_z - 0.003],
        size=[geo.r_out, 0.003, 0],
        rgba=[0.30, 0.45, 0.65, 1],
        contype=0,
        conaffinity=0,
    )
    stand_top = casing_pos[2] + floor_z - 0.006
    add_stand(spec, casing_pos[0], casing_pos[1], stand_top, 0.05)
    add_floor_and_light(spec)
    model = panda.add_hang_com_site(spec.compile(), spec)

    slot = _slot(p, geo)
    sign = 1.0 if p.lock_angle_deg >= 0 else -1.0
    key = {
        "start": _tcp_pose(p, origin, 0.0, 0.0),
        "decision": _tcp_pose(p, origin, p.lock_angle_deg, 0.0),
        # out of the bore: the capsule's lower cap (bulb_radius below its cylinder) 5 mm above the casing
        "target": _tcp_pose(p, origin, p.lock_angle_deg, p.insert_depth + BELOW_PINS + p.bulb_radius + 0.005),
    }
    if p.dead_end_angle_deg > 0:
        key["penalty"] = _tcp_pose(p, origin, p.lock_angle_deg + sign * p.dead_end_angle_deg, 0.0)
    start = key["start"]
    q0 = np.array(panda.HOME_QPOS)
    if np.linalg.norm(start.position) > 1e-12 or abs(start.quaternion[0] - 1) > 1e-12:
        q0 = panda.solve_ik(model, "tcp", start.position + origin, start.quaternion, q0)
    return Scene(
        name="bulb",
        model=model,
        params=p,
        object_origin=origin,
        start_tcp=start,
        start_qpos=q0,
        free_space=slot,
        key_states=key,
        camera=(160.0, -22.0, 0.38, (0.0, 0.0, 0.03)),
    )


def casing_boxes(p: BulbSceneParams, floor_z: float) -> list[tuple[FloatArray, FloatArray, FloatArray]]:
    """The casing's collision boxes (position, quaternion, half-sizes) in the casing frame."""
    geo = SlotGeometry.of(p)
    t0, lf, s = geo.half_width, geo.filler_length, geo.wall_angle
    z_top = p.insert_depth
    groove_lo, groove_hi = -t0, t0
    lock = math.radians(p.lock_angle_deg)
    sign = 1.0 if lock >= 0 else -1.0
    far = lock + sign * math.radians(p.dead_end_angle_deg)
    a, b = min(0.0, far), max(0.0, far)
    boxes: list[tuple[FloatArray, FloatArray, FloatArray]] = []
    pitch = 2 * math.pi / p.pins
    for k in range(p.pins):
        psi = k * pitch
        # Plain wall (full height) between this slot and the next.
        boxes += _ring(geo, psi + b + s, psi + pitch + a - s, floor_z, z_top)
        # Groove ends: filler boxes turned to the pin's angle there.
        boxes.append(_filler(geo, psi + a, -t0 - lf, -t0, floor_z, z_top))
        boxes.append(_filler(geo, psi + b, t0, t0 + lf, floor_z, z_top))
        # Below the groove: its floor.
        boxes += _ring(geo, psi + a - s, psi + b + s, floor_z, groove_lo)
        # Above the groove: its ceiling, cut by the exit channel.
        boxes.append(_filler(geo, psi + lock, -t0 - lf, -t0, groove_hi, z_top))
        boxes.append(_filler(geo, psi + lock, t0, t0 + lf, groove_hi, z_top))
        boxes += _ring(geo, psi + a - s, psi + lock - s, groove_hi, z_top)
        boxes += _ring(geo, psi + lock + s, psi + b + s, groove_hi, z_top)
    return boxes


def bore_boxes(p: BulbSceneParams, floor_z: float) -> list[tuple[FloatArray, FloatArray, FloatArray]]:
    """The bore the bulb's body slides in: a thin polygon of BORE_SEGMENTS boxes whose inner faces are
    tangent to the bore radius, floor to top (the casing frame). Only the bulb meets them (BORE_BIT);
    the pins meet only the slotted wall of :func:`casing_boxes`."""
    r_in = p.bulb_radius + p.clearance
    thick = 0.001
    h = math.pi / BORE_SEGMENTS
    half = np.array([thick / 2, (r_in + thick) * math.tan(h), (p.insert_depth - floor_z) / 2])
    out = []
    for i in range(BORE_SEGMENTS):
        mu = 2 * h * i
        r = r_in + thick / 2
        pos = np.array([r * math.cos(mu), r * math.sin(mu), (p.insert_depth + floor_z) / 2])
        out.append((pos, quat_z(mu), half))
    return out


def _ring(
    geo: SlotGeometry, start: float, stop: float, z0: float, z1: float
) -> list[tuple[FloatArray, FloatArray, FloatArray]]:
    """Box segments tiling the arc [start, stop] [rad] of the tube between heights z0 and z1."""
    span = stop - start
    if span <= 1e-9:
        return []
    n = max(1, math.ceil(span / math.radians(MAX_SEGMENT_DEG) - 1e-9))
    h = span / n / 2
    r_mid = (geo.r_bore + geo.r_out) / 2
    half = np.array([(geo.r_out - geo.r_bore) / 2, geo.r_out * math.tan(h), (z1 - z0) / 2])
    out = []
    for i in range(n):
        mu = start + (2 * i + 1) * h
        pos = np.array([r_mid * math.cos(mu), r_mid * math.sin(mu), (z0 + z1) / 2])
        out.append((pos, quat_z(mu), half))
    return out


def _filler(
    geo: SlotGeometry, angle: float, t_lo: float, t_hi: float, z0: float, z1: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """A box turned to a pin at ``angle``, covering tangential offsets [t_lo, t_hi] from its centre line."""
    r_mid = (geo.r_bore + geo.r_out) / 2
    radial = np.array([math.cos(angle), math.sin(angle), 0.0])
    tangent = np.array([-math.sin(angle), math.cos(angle), 0.0])
    pos = r_mid * radial + (t_lo + t_hi) / 2 * tangent
    pos[2] = (z0 + z1) / 2
    half = np.array([(geo.r_out - geo.r_bore) / 2, (t_hi - t_lo) / 2, (z1 - z0) / 2])
    return pos, quat_z(angle), half


def _slot(p: BulbSceneParams, geo: SlotGeometry) -> BulbSlot:
    lock = p.lock_angle_deg
    sign = 1.0 if lock >= 0 else -1.0
    far = lock + sign * p.dead_end_angle_deg
    r_mid = (geo.r_bore + geo.r_pin_tip) / 2
    w = math.degrees(geo.half_width / r_mid)
    h = geo.half_width
    a, b = min(0.0, far), max(0.0, far)
    top = p.insert_depth
    outline = (
        (a - w, -h),
        (b + w, -h),
        (b + w, h),
        (lock + w, h),
        (lock + w, top),
        (lock - w, top),
        (lock - w, h),
        (a - w, h),
    )
    lever = geo.r_pin_tip - p.pin_radius
    return BulbSlot(
        start=(0.0, 0.0),
        junction=(lock, 0.0),
        exit=(lock, top + geo.half_width),
        dead_end=(far, 0.0) if p.dead_end_angle_deg > 0 else None,
        outline=outline,
        # one pin: the bulb also shifts sideways in the bore, which adds the radial gap to the play
        angular_play_deg=math.degrees(p.clearance * (2 if p.pins == 1 else 1) / lever),
        axial_play=p.clearance,
        casing_top=top,
    )


def _tcp_pose(p: BulbSceneParams, origin: FloatArray, theta_deg: float, z: float) -> Pose:
    """The TCP pose (object frame) when the bulb is at slot coordinates (θ, z) in the real casing."""
    dx, dy, dz, rz = p.offset
    rot_c = rot_z(math.radians(rz))
    rot_p = rot_z(math.radians(theta_deg))
    g = np.asarray(p.grasp_offset, dtype=float)
    pos = np.array([dx, dy, dz]) + rot_c @ (np.array([0.0, 0.0, z]) - rot_p @ g)
    return Pose.of(pos, quat_z(math.radians(rz + theta_deg)))
