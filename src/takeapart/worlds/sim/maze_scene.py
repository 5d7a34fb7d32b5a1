"""The physical maze (paper Sec. V, Fig. 4): walls on a plate, a pin held by the gripper in the corridors.

The layout is a grid maze file of method.md §7 (the same files as the grid maze, parsed by
:func:`takeapart.worlds.gridmaze.load_layout`). The corridors are grooves of width
2 (pin_radius + clearance) along the centre lines of the open cells, so the pin has only ``clearance`` of
play across a corridor whatever the cell pitch; everything else up to the wall height is solid (boxes,
merged). A ring of wall one cell thick surrounds the grid; the groove of each exit runs on through it
(in the exit's way out), so that an exit opens straight into free space. The pin is a vertical capsule
(capsules, not cylinders: sim-notes) whose straight part meets the walls, its tip just above the plate;
only the pin meets walls and plate.

Coordinates: the object frame is the plate's nominal frame, axes parallel to the world's; x along the
columns, y against the rows (row 0, the first line of the file, is the far side, +y), origin at the
outer corner of the last row and first column, at half the wall height. A cell (r, c) has its centre at
((c + ½) s, (rows − r − ½) s, 0). The TCP is on the pin axis at half the wall height, its axes those of
the object frame at the start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from takeapart.geometry import Pose
from takeapart.worlds.gridmaze import STEPS, Cell, Layout, load_layout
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
from takeapart.worlds.sim.params import MazeSceneParams
from takeapart.worlds.sim.scene import Scene

FloatArray = NDArray[np.float64]

PIN_LIFT = 0.002
"""Gap [m] between the pin's tip and the plate."""

MAZE_SHIFT_X = 0.04
"""The maze's centre lies this far [m] beyond the design posture's TCP (away from the base), which keeps
every cell of the largest maze ≥ 0.5 rad inside the joint limits."""


@dataclass(frozen=True)
class MazeMap:
    """The maze's free space for pictures and tests: the layout placed in the object frame."""

    layout: Layout
    """The grid (rows of ``#.ES``)."""
    cell_size: float
    """Side [m] of a cell."""
    start: Cell
    """The start cell."""
    pin_radius: float
    """Radius [m] of the pin."""
    corridor_width: float
    """Width [m] of a corridor (the pin's diameter plus twice the clearance), centred on the cells."""

    @property
    def origin(self) -> tuple[float, float]:
        """(x, y) [m] of the grid's outer corner at the last row and first column (object frame)."""
        return (0.0, 0.0)

    def cell_center(self, cell: Cell) -> FloatArray:
        """(3,) object-frame position of a cell's centre at TCP height."""
        rows = self.layout.shape[0]
        r, c = cell
        return np.array([(c + 0.5) * self.cell_size, (rows - r - 0.5) * self.cell_size, 0.0])

    def cell_of(self, position: FloatArray) -> Cell:
        """The cell (row, col) containing an object-frame position (may lie outside the grid)."""
        rows = self.layout.shape[0]
        return (rows - 1 - math.floor(position[1] / self.cell_size), math.floor(position[0] / self.cell_size))


def _default_start(layout: Layout) -> Cell:
    if layout.start is not None:
        return layout.start
    dist = layout.exit_distance
    return max(layout.start_cells, key=lambda cell: (dist[cell], -cell[0], -cell[1]))


def _exit_out(layout: Layout, cell: Cell) -> tuple[int, int]:
    """The step from an exit cell out of the grid (the first border side it lies on)."""
    rows, cols = layout.shape
    r, c = cell
    for dr, dc in STEPS:
        if not (0 <= r + dr < rows and 0 <= c + dc < cols):
            return dr, dc
    raise AssertionError("exit not on the border")  # parse_layout guarantees it


def build_maze_scene(params: MazeSceneParams | None = None) -> Scene:
    """Compile the maze scene: the Panda holding the pin in the start cell.

    Returns:
        The scene; ``free_space`` is a :class:`MazeMap`; ``key_states`` has ``start``, ``target`` (2.5
        cells out from the exit cell's centre, a whole cell beyond the ring wall) and one ``junction r,c`` /
        ``dead end r,c`` per key cell (object frame).
    """
    p = params if params is not None else MazeSceneParams()
    layout = load_layout(p.layout)
    rows, cols = layout.shape
    s = p.cell_size
    start = p.start_cell if p.start_cell is not None else _default_start(layout)
    fmap = MazeMap(layout, s, start, p.pin_radius, 2 * (p.pin_radius + p.clearance))

    spec, gripper = panda.panda_spec()
    # The pin: from the fingertips down to PIN_LIFT above the plate; the TCP at half the wall height.
    pin_length = 0.030 + p.wall_height / 2
    part, home_tcp = add_part(gripper, pin_length)
    centre = np.array([cols * s / 2, rows * s / 2, 0.0])
    origin = home_tcp - centre + np.array([MAZE_SHIFT_X, 0.0, 0.0])
    origin[2] = home_tcp[2]

    g = np.asarray(p.grasp_offset, dtype=float)
    bottom = -p.wall_height / 2 + PIN_LIFT + p.pin_radius
    part.add_geom(
        name="pin",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[g[0], g[1], g[2] + bottom, g[0], g[1], g[2] + pin_length],
        size=[p.pin_radius, 0, 0],
        mass=0.05,
        rgba=[0.8, 0.45, 0.15, 1],
        **contact_settings(p.friction, part=True),
    )

    dx, dy, dz, rz = p.offset
    plate = add_fixed(spec, origin, p.offset)
    fixed = contact_settings(p.friction, part=False)
    half_h = p.wall_height / 2
    for i, (x0, x1, y0, y1) in enumerate(_wall_boxes(layout, s, fmap.corridor_width)):
        plate.add_geom(
            name=f"wall{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[(x0 + x1) / 2, (y0 + y1) / 2, 0.0],
            size=[(x1 - x0) / 2, (y1 - y0) / 2, half_h],
            rgba=[0.30, 0.45, 0.65, 1],
            **fixed,
        )
    plate_half = np.array([(cols + 4) * s / 2, (rows + 4) * s / 2, 0.004])
    plate.add_geom(
        name="plate",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[cols * s / 2, rows * s / 2, -half_h - plate_half[2]],
        size=plate_half.tolist(),
        rgba=[0.85, 0.85, 0.8, 1],
        **fixed,
    )
    stand_top = origin[2] + dz - half_h - 2 * plate_half[2]
    add_stand(spec, origin[0] + dx + centre[0], origin[1] + dy + centre[1], stand_top, 0.08)
    add_floor_and_light(spec)
    model = panda.add_hang_com_site(spec.compile(), spec)

    def pose_at(position: FloatArray) -> Pose:
        """TCP pose (object frame) with the pin at ``position`` of the real plate (grasp offset removed)."""
        rot = rot_z(math.radians(rz))
        return Pose.of(np.array([dx, dy, dz]) + rot @ (position - g), quat_z(math.radians(rz)))

    key = {"start": pose_at(fmap.cell_center(start))}
    for exit_cell in layout.exits:
        dr, dc = _exit_out(layout, exit_cell)
        out = fmap.cell_center(exit_cell) + 2.5 * s * np.array([dc, -dr, 0.0])  # a cell past the ring
        key["target" if len(layout.exits) == 1 else f"target {exit_cell[0]},{exit_cell[1]}"] = pose_at(out)
    for cell, dirs in layout.open_directions.items():
        if cell in layout.exits or cell == start:
            continue
        if len(dirs) >= 3:
            key[f"junction {cell[0]},{cell[1]}"] = pose_at(fmap.cell_center(cell))
        elif len(dirs) == 1:
            key[f"dead end {cell[0]},{cell[1]}"] = pose_at(fmap.cell_center(cell))
    q0 = panda.solve_ik(
        model, "tcp", key["start"].position + origin, key["start"].quaternion, np.array(panda.HOME_QPOS)
    )
    return Scene(
        name="maze",
        model=model,
        params=p,
        object_origin=origin,
        start_tcp=key["start"],
        start_qpos=q0,
        free_space=fmap,
        key_states=key,
        # looking at the middle of the plate from its south side, 45° down: from higher up (65°) the
        # hand above the pin hid it, and the corridor around it, wherever it was on the plate
        camera=(180.0, -45.0, 0.55, (layout.shape[1] * s / 2, layout.shape[0] * s / 2, 0.0)),
    )


def _wall_boxes(layout: Layout, s: float, width: float) -> list[tuple[float, float, float, float]]:
    """Solid boxes (x0, x1, y0, y1) of the plate frame: everything but the corridors.

    Each cell of the grid (and of the ring around it) is split 3 × 3 into a centre square of side
    ``width`` (the corridor width) and margins: corners are always solid; the centre is solid in a wall
    cell; an edge strip is solid unless the cell and its neighbour that way are both open. The ring cell
    beyond an exit (in its way out) counts as open, so the exit's groove crosses the ring; beyond the
    ring there is nothing (the exit opens into free space). Runs of solid sub-cells
    are merged per sub-row, then identical runs of consecutive sub-rows are merged into one box.
    """
    rows, cols = layout.shape
    margin = (s - width) / 2
    # The ring cell just beyond each exit, in the exit's way out (the side of the key state "target"):
    # the exit's groove runs on through it, so the corridor opens straight into free space. (Opening
    # the whole ring cell would make a 1 × 1 cell pocket there, walled on three sides, and an exit on a
    # corner of the grid would open two ways.)
    outside = {(r + dr, c + dc) for r, c in layout.exits for dr, dc in [_exit_out(layout, (r, c))]}

    def is_open(r: int, c: int) -> bool:
        if 0 <= r < rows and 0 <= c < cols:
            return layout.rows[r][c] != "#"
        return (r, c) in outside or not (-1 <= r <= rows and -1 <= c <= cols)

    def free_beyond(r: int, c: int) -> bool:
        """Whether a cell is open space outside the ring (no walls at all there)."""
        return not (-1 <= r <= rows and -1 <= c <= cols)

    def solid(r: int, c: int, i: int, j: int) -> bool:
        """Sub-cell (i, j) ∈ {0, 1, 2}² of cell (r, c); i runs down the rows, j along the columns."""
        if free_beyond(r, c):
            return False
        if i != 1 and j != 1:
            return True
        if not is_open(r, c):
            return True
        if i == 1 and j == 1:
            return False
        dr, dc = (i - 1, j - 1)
        return not is_open(r + dr, c + dc)

    sizes = (margin, width, margin)
    xs: list[float] = []
    x = -s
    for _c in range(-1, cols + 1):
        for w in sizes:
            xs.append(x)
            x += w
    xs.append(x)
    runs_by_row: list[tuple[float, float, list[tuple[float, float]]]] = []
    y_top = (rows + 1) * s
    for r in range(-1, rows + 1):
        for i, h in enumerate(sizes):
            flags = [solid(r, c, i, j) for c in range(-1, cols + 1) for j in range(3)]
            runs = []
            k = 0
            while k < len(flags):
                if flags[k]:
                    k0 = k
                    while k + 1 < len(flags) and flags[k + 1]:
                        k += 1
                    runs.append((xs[k0], xs[k + 1]))
                k += 1
            runs_by_row.append((y_top - h, y_top, runs))
            y_top -= h
    boxes: list[tuple[float, float, float, float]] = []
    open_boxes: dict[tuple[float, float], list[float]] = {}
    for y0, y1, runs in runs_by_row:
        current = set(runs)
        for key in list(open_boxes):
            if key not in current:
                ylo, yhi = open_boxes.pop(key)
                boxes.append((key[0], key[1], ylo, yhi))
        for run in runs:
            if run in open_boxes:
                open_boxes[run][0] = y0
            else:
                open_boxes[run] = [y0, y1]
    for key, (ylo, yhi) in open_boxes.items():
        boxes.append((key[0], key[1], ylo, yhi))
    return boxes
