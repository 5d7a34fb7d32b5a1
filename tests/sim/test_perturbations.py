"""Deterministic perturbations for the assembly: the fixed part off its nominal pose and the part off its
nominal grasp. The robot is not told; the scene still starts assembled, and the constraints still hold."""

from __future__ import annotations

import numpy as np
import pytest

from takeapart.control.robot import ImpedanceCommand, Placeable
from takeapart.errors import InputError
from takeapart.geometry import Pose
from takeapart.worlds.sim.bulb_scene import BulbSceneParams, build_bulb_scene
from takeapart.worlds.sim.maze_scene import MazeSceneParams, build_maze_scene
from takeapart.worlds.sim.panda import PandaRobot


def test_a_perturbed_bulb_starts_assembled_and_stays_locked() -> None:
    params = BulbSceneParams(offset=(0.0008, -0.0005, 0.001, 2.0), grasp_offset=(0.0003, 0.0002, -0.001))
    scene = build_bulb_scene(params)
    robot = PandaRobot(scene)
    start = robot.reset()
    np.testing.assert_allclose(start.position, scene.key_states["start"].position, atol=1e-6)
    assert np.linalg.norm(start.position) > 1e-3  # seen through the nominal frames, the start moved
    penetration = max((-robot.data.contact[i].dist for i in range(robot.data.ncon)), default=0.0)
    assert penetration < 5e-5
    robot.command(
        ImpedanceCommand(
            position=start.position + np.array([0.0, 0.0, 0.01]),
            quaternion=start.quaternion,
            stiffness=np.array([2000.0, 2000.0, 1000.0, 60.0, 60.0, 20.0]),
        )
    )
    for _ in range(800):
        state = robot.step()
    assert state.position[2] - start.position[2] < params.clearance + 0.0003
    assert state.force[2] < -5.0


def test_reset_to_a_pose_where_the_part_overlaps_is_refused() -> None:
    scene = build_maze_scene(MazeSceneParams())
    robot = PandaRobot(scene)
    wall = scene.free_space.cell_center((3, 0))  # a wall cell next to the start
    with pytest.raises(InputError, match="overlaps"):
        robot.reset(Pose.of(wall, scene.start_tcp.quaternion))
    free = robot.reset(Pose(scene.key_states["target"].position, scene.start_tcp.quaternion))
    np.testing.assert_allclose(free.position, scene.key_states["target"].position, atol=1e-6)
    assert isinstance(robot, Placeable)  # what the assembly experiment hands a part over with
    placed = robot.place(scene.key_states["target"])
    np.testing.assert_allclose(placed.position, scene.key_states["target"].position, atol=1e-6)
