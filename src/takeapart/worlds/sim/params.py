"""The scenes' parameters: the ``[scene]`` table of a bulb or a maze task, validated, without MuJoCo.

The builders (:mod:`.bulb_scene`, :mod:`.maze_scene`) compile a scene from these; the task files, the
point-mass analogues and a real robot read them too, so nothing here imports MuJoCo (a test checks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from takeapart.config import check_field_types
from takeapart.worlds.gridmaze import load_layout
from takeapart.worlds.sim.scene import ScenePerturbations, check_perturbations

MAX_SEGMENT_DEG = 30.0
"""Largest arc [deg] one ring box spans (few segments keep collision cheap; the fillers define the slot)."""

WRIST_RANGE_DEG = 150.0
"""Largest |lock| + dead end [deg]: joint 7 turns ±166° and the start posture has it at 0."""

MIN_DEAD_END_DEG = 10.0
"""Smallest non-zero dead end [deg], so that the penalty state is apart from the junction."""

GRASP_DEPTH = 0.030
"""Fingertips to TCP [m] along the bulb axis (the gripper holds the top of the bulb)."""

FINGER_CLEARANCE = 0.005
"""Least gap [m] between the fingertips and the top of the casing in the locked state."""

MAX_BULB_RADIUS = 0.035
"""Largest bulb radius [m]: the Panda's hand opens 80 mm."""

MAX_WALL_THICKNESS = 0.02
"""Thickest casing wall [m] the scene builds (the casing stands on its plate within the arm's reach)."""


@dataclass(frozen=True)
class BulbSceneParams(ScenePerturbations):
    """Parameters of the bulb scene: the ``[scene]`` table of a bulb task (SI units, angles in degrees)."""

    lock_angle_deg: float = 30.0
    """Signed rotation about z from the locked start to the junction, where the exit channel opens."""
    dead_end_angle_deg: float = 20.0
    """Length of the groove past the junction (same sense as the lock angle); 0 removes the penalty."""
    insert_depth: float = 0.012
    """Axial length [m] of the exit channel, from the pins' centre line to the top of the casing."""
    pins: int = 2
    """Number of radial pins, equally spaced around the bulb (one slot each)."""
    clearance: float = 0.0003
    """Radial gap [m] between bulb and bore, and gap on each side of a pin in its slot (tight fit)."""
    friction: float = 0.3
    """Sliding friction coefficient of bulb and casing."""
    bulb_radius: float = 0.010
    """Radius [m] of the bulb's cylinder."""
    pin_radius: float = 0.002
    """Radius [m] of a pin."""
    wall_thickness: float = 0.006
    """Radial thickness [m] of the casing wall (the pins reach half-way into it)."""

    def __post_init__(self) -> None:
        check_field_types(self)
        _positive(self, "insert_depth", "bulb_radius", "pin_radius", "wall_thickness")
        if self.bulb_radius > MAX_BULB_RADIUS:
            raise ValueError(
                f"bulb_radius = {self.bulb_radius}: expected at most {MAX_BULB_RADIUS} m (the Panda's hand "
                "opens 80 mm)"
            )
        if self.wall_thickness > MAX_WALL_THICKNESS:
            raise ValueError(
                f"wall_thickness = {self.wall_thickness}: expected at most {MAX_WALL_THICKNESS} m"
            )
        for name in ("lock_angle_deg", "dead_end_angle_deg", "clearance", "friction"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} = {getattr(self, name)}: expected a finite number")
        if not self.clearance > 0:
            raise ValueError(f"clearance = {self.clearance}: expected a positive gap in metres (e.g. 0.0003)")
        if self.clearance > self.pin_radius:
            raise ValueError(
                f"clearance = {self.clearance}: expected at most pin_radius = {self.pin_radius} "
                "(a looser fit no longer holds the pins in the groove)"
            )
        _check_friction(self.friction)
        if isinstance(self.pins, bool) or self.pins < 1:
            raise ValueError(f"pins = {self.pins}: expected at least 1 pin")
        if self.pin_radius * 2 >= self.wall_thickness:
            raise ValueError(
                f"pin_radius = {self.pin_radius}: expected less than half the wall thickness "
                f"(wall_thickness = {self.wall_thickness})"
            )
        if self.pin_radius >= self.bulb_radius / 2:  # both named: either may be the one that was set
            raise ValueError(
                f"bulb_radius = {self.bulb_radius:g}: expected more than twice pin_radius = {self.pin_radius}"
            )
        if self.insert_depth < 2 * (self.pin_radius + self.clearance):
            raise ValueError(
                f"insert_depth = {self.insert_depth}: expected at least "
                f"{2 * (self.pin_radius + self.clearance):.4f} m "
                "(the exit channel must be longer than the groove is high)"
            )
        if self.insert_depth > GRASP_DEPTH - FINGER_CLEARANCE:
            raise ValueError(
                f"insert_depth = {self.insert_depth}: expected at most "
                f"{GRASP_DEPTH - FINGER_CLEARANCE:.3f} m "
                f"(the gripper's fingertips are {GRASP_DEPTH * 1e3:.0f} mm above the pins and would reach "
                "into the casing)"
            )
        if self.dead_end_angle_deg < 0 or 0 < self.dead_end_angle_deg < MIN_DEAD_END_DEG:
            raise ValueError(
                f"dead_end_angle_deg = {self.dead_end_angle_deg}: expected 0 (no penalty state) or "
                f"at least {MIN_DEAD_END_DEG}°"
            )
        geo = SlotGeometry.of(self)
        # One pin: the bulb shifts the whole bore gap away from it, and the ring boxes' flat inner faces
        # lie up to r_bore / cos(half a segment) from the axis: the pin's tip must still reach past them.
        flat = geo.r_bore / math.cos(math.radians(MAX_SEGMENT_DEG) / 2)
        if self.pins == 1 and geo.r_pin_tip - self.clearance <= flat:
            raise ValueError(
                f"clearance = {self.clearance} with pins = 1 and wall_thickness = {self.wall_thickness}: "
                f"the bulb shifted by the clearance in its bore pulls its pin out of the casing wall, and "
                f"lifts straight out; expected a clearance below {geo.r_pin_tip - flat:.4f} m, a thicker "
                "wall or more pins"
            )
        min_lock = math.degrees(geo.min_lock)
        if abs(self.lock_angle_deg) < min_lock:
            raise ValueError(
                f"lock_angle_deg = {self.lock_angle_deg}: the exit channel would overlap the pin's start, "
                f"so the start would not be locked; expected |lock_angle_deg| ≥ {min_lock:.1f}°"
            )
        reach = abs(self.lock_angle_deg) + self.dead_end_angle_deg
        if reach > WRIST_RANGE_DEG:
            raise ValueError(
                f"lock_angle_deg = {self.lock_angle_deg} with dead_end_angle_deg = "
                f"{self.dead_end_angle_deg}: "
                f"the pins cannot reach {reach:.0f}° (the wrist turns at most {WRIST_RANGE_DEG:.0f}°)"
            )
        per_slot = reach + math.degrees(geo.slot_gap)
        if per_slot * self.pins > 360.0 + 1e-9:
            raise ValueError(
                f"pins = {self.pins}: {self.pins} slots of {per_slot:.0f}° each (groove {reach:.0f}° "
                f"plus its walls) do not fit around the casing; expected at most "
                f"{int(360 // per_slot)} pins, or shorter grooves"
            )
        check_perturbations(self)
        # a bulb that really sits higher in the gripper (grasp_offset z > 0) puts the fingertips lower
        tips = GRASP_DEPTH - self.grasp_offset[2]
        most = GRASP_DEPTH - FINGER_CLEARANCE - self.insert_depth
        if self.insert_depth > tips - FINGER_CLEARANCE:
            raise ValueError(
                f"grasp_offset = {list(self.grasp_offset)} with insert_depth = {self.insert_depth}: the "
                f"gripper's fingertips would be {tips * 1e3:g} mm above the pins and reach into the casing; "
                f"expected a grasp_offset z of at most {most:.4f} m"
            )


def _check_friction(friction: float) -> None:
    """A part's and its fixed part's sliding friction: above 0, as the scene's contacts take it
    (building.contact_settings), and at most 2."""
    if not 0 < friction <= 2:
        raise ValueError(f"friction = {friction}: expected a coefficient above 0 and at most 2")


def _positive(obj: object, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value}: expected a finite positive number")


@dataclass(frozen=True)
class SlotGeometry:
    """Derived dimensions of the casing (radii, slot half-width, margins), all in m and rad."""

    r_bore: float
    r_out: float
    r_pin_tip: float
    half_width: float
    """t₀: half-width of a slot, the pin's radius plus the clearance."""
    edge_inner: float
    """Angle from a pin's centre line to its slot face at the bore radius."""
    wall_angle: float
    """Angular margin beyond a slot end before a plain ring segment may start."""
    filler_length: float
    """Tangential length of a filler box."""
    min_lock: float
    """Smallest |lock angle| at which the exit channel clears the pin's start."""
    slot_gap: float
    """Least angle from one slot's groove end to the next slot's: room for both walls, and the filler
    box at a groove end clear of the neighbouring pin where its own slot face stops it (the clearance
    past its end of its groove)."""

    @classmethod
    def of(cls, p: BulbSceneParams) -> SlotGeometry:
        r_bore = p.bulb_radius + p.clearance
        r_out = r_bore + p.wall_thickness
        t0 = p.pin_radius + p.clearance
        half_seg = math.radians(MAX_SEGMENT_DEG) / 2
        overreach = math.atan(r_out / r_bore * math.tan(half_seg)) - half_seg
        edge_inner = math.atan(t0 / r_bore)
        wall = edge_inner + overreach + math.radians(2.0)
        filler = r_out * math.tan(wall + math.radians(3.0)) - t0
        min_lock = (t0 + p.pin_radius) / r_bore + math.radians(3.0)
        r_tip = r_bore + p.wall_thickness / 2
        reach = _filler_reach(
            (r_bore, r_out, t0, t0 + filler),
            (p.bulb_radius - p.pin_radius, r_tip - p.pin_radius),
            p.pin_radius + p.clearance,
        )
        gap = max(2 * wall, reach)
        return cls(r_bore, r_out, r_tip, t0, edge_inner, wall, filler, min_lock, gap)


def _filler_reach(box: tuple[float, float, float, float], pin: tuple[float, float], need: float) -> float:
    """Least angle [rad] from a filler box to a neighbouring pin at which the pin's axis is ``need`` [m]
    from the box (plan view; the box in the frame of its slot end, radial x from ``box[0]`` to ``box[1]``,
    tangential y from ``box[2]`` to ``box[3]``; the pin's axis from radius ``pin[0]`` to ``pin[1]``).

    Past the box's polar angle the distance grows with the angle, and is the least of the box corners'
    distances to the axis and the axis ends' distances to the box (bisection)."""
    x0, x1, y0, y1 = box
    r0, r1 = pin

    def distance(g: float) -> float:
        ux, uy = math.cos(g), math.sin(g)
        best = math.inf
        for cx, cy in ((x0, y0), (x0, y1), (x1, y0), (x1, y1)):
            s = min(max(cx * ux + cy * uy, r0), r1)
            best = min(best, math.hypot(cx - s * ux, cy - s * uy))
        for r in (r0, r1):
            px, py = r * ux, r * uy
            dx, dy = max(x0 - px, 0.0, px - x1), max(y0 - py, 0.0, py - y1)
            best = min(best, math.hypot(dx, dy))
        return best

    lo = math.atan2(y1, x0)  # the box's largest polar angle: beyond it the axis cannot cross the box
    hi = lo + math.pi / 2
    if distance(lo) >= need:
        return lo
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if distance(mid) < need else (lo, mid)
    return hi


MAX_EXTENT = 0.40
"""Largest side [m] of the maze with its surrounding wall that the Panda reaches from the start posture."""


@dataclass(frozen=True)
class MazeSceneParams(ScenePerturbations):
    """Parameters of the maze scene: the ``[scene]`` table of a maze task (SI units, angles in degrees)."""

    layout: str = field(default="paper", metadata={"relative_path": True, "names": ("paper",)})
    """The maze: ``"paper"`` (the reconstruction of the paper's 6×9 maze) or a layout file (method.md §7),
    relative to the task file."""
    cell_size: float = 0.030
    """Side [m] of a grid cell, the pitch of corridors and walls (a corridor is 2 (pin_radius +
    clearance) wide, the walls fill the rest)."""
    clearance: float = 0.0005
    """Gap [m] between the pin and a corridor wall on each side (corridor width = 2 (pin_radius +
    clearance), centred on the cells; the walls fill the rest of the cell pitch)."""
    pin_radius: float = 0.005
    """Radius [m] of the pin (a capsule whose straight part spans the upper walls)."""
    friction: float = 0.3
    """Sliding friction coefficient of pin and walls."""
    wall_height: float = 0.015
    """Height [m] of the walls above the plate."""
    start_cell: tuple[int, int] | None = None
    """(row, col) of the start, row 0 the file's first line. None: ``takeapart learn`` draws a random
    corridor cell for each run (and records it in the skill), while a scene built directly (``render``)
    starts at the layout's ``S``, else at the corridor cell farthest from the exit."""

    def __post_init__(self) -> None:
        check_field_types(self)
        if not 0.004 <= self.wall_height <= 0.05:
            raise ValueError(f"wall_height = {self.wall_height}: expected between 0.004 and 0.05 m")
        if not 0.010 <= self.cell_size <= 0.060:
            raise ValueError(f"cell_size = {self.cell_size}: expected between 0.010 and 0.060 m")
        if not 0 < self.clearance <= 0.005:
            raise ValueError(f"clearance = {self.clearance}: expected a positive gap of at most 0.005 m")
        if not 0.002 <= self.pin_radius <= self.wall_height / 2:
            raise ValueError(
                f"pin_radius = {self.pin_radius}: expected between 0.002 m and half the wall height "
                f"({self.wall_height / 2} m), so that the pin's straight side meets the walls"
            )
        if 2 * (self.pin_radius + self.clearance) > self.cell_size - 0.004:
            raise ValueError(
                f"pin_radius = {self.pin_radius}, clearance = {self.clearance}: a corridor "
                f"{2 * (self.pin_radius + self.clearance) * 1e3:.1f} mm wide leaves walls under 4 mm in a "
                f"{self.cell_size * 1e3:.0f} mm cell; expected a smaller pin or a larger cell_size"
            )
        _check_friction(self.friction)
        check_perturbations(self)
        if not self.layout.strip():
            raise ValueError(f"layout = {self.layout!r}: expected 'paper' or a layout file")
        try:
            layout = load_layout(self.layout)
        except ValueError as exc:
            raise ValueError(f"layout = {self.layout!r}: {exc}") from None
        rows, cols = layout.shape
        extent = (max(rows, cols) + 2) * self.cell_size
        if extent > MAX_EXTENT:
            raise ValueError(
                f"cell_size = {self.cell_size}: a {rows}×{cols} maze with its wall is {extent:.2f} m across; "
                f"expected at most {MAX_EXTENT} m (the arm's reach)"
            )
        if self.start_cell is not None and (
            not layout.is_open(self.start_cell) or self.start_cell in layout.exits
        ):
            raise ValueError(
                f"start_cell = {list(self.start_cell)}: expected a corridor cell (not a wall or an "
                f"exit) of the {rows}×{cols} layout"
            )
