"""The maze's walls are real contact: a 20 N push into a wall does not pass it; along a corridor the pin
moves. Run for the defaults and for two other parameter sets (a small maze file with other cell size,
clearance and friction; the paper maze with a start given in the task)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from takeapart.control.robot import ImpedanceCommand
from takeapart.worlds.gridmaze import DIRECTION_NAMES, STEPS
from takeapart.worlds.sim.maze_scene import MazeSceneParams, build_maze_scene
from takeapart.worlds.sim.panda import PandaRobot


def _params(name: str, tmp: Path) -> MazeSceneParams:
    if name == "default":
        return MazeSceneParams()
    if name == "small-file":
        path = tmp / "small.txt"
        path.write_text("#####\n#...#\n#.#.#\n#.#.E\n#.###\n#...#\n#####\n")
        return MazeSceneParams(
            layout=str(path), cell_size=0.025, clearance=0.001, pin_radius=0.004, friction=0.6
        )
    return MazeSceneParams(
        cell_size=0.035, clearance=0.0003, pin_radius=0.006, friction=0.1, start_cell=(2, 6)
    )


@pytest.fixture(scope="module", params=["default", "small-file", "paper-start-given"])
def maze(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> PandaRobot:
    return PandaRobot(build_maze_scene(_params(request.param, tmp_path_factory.mktemp("maze"))))


def _push(robot: PandaRobot, direction: tuple[int, int], force: float = 20.0) -> np.ndarray:
    """Hold the start pose softly in the plane and push ``force`` N toward a grid direction; return the
    TCP displacement after 1 s."""
    start = robot.reset()
    dr, dc = direction
    u = np.array([dc, -dr, 0.0])  # rows grow against +y
    robot.command(
        ImpedanceCommand(
            position=start.position,
            quaternion=start.quaternion,
            stiffness=np.array([200.0, 200.0, 2000.0, 60.0, 60.0, 60.0]),
            wrench=np.concatenate([force * u, np.zeros(3)]),
        )
    )
    for _ in range(1000):
        state = robot.step()
    return state.position - start.position


def test_a_20N_push_does_not_pass_a_wall_but_moves_along_a_corridor(maze: PandaRobot) -> None:
    fmap = maze.scene.free_space
    layout = fmap.layout
    start = fmap.start
    open_dirs = layout.open_directions[start]
    closed = [d for d in STEPS if d not in open_dirs]
    assert closed
    assert open_dirs
    clearance = maze.scene.params.clearance
    for d in closed:
        moved = _push(maze, d)
        along = moved @ np.array([d[1], -d[0], 0.0])
        # the play is the clearance, settled to 1 µm here (the bound was clearance + 0.5 mm: a corridor
        # 1 mm wider than 2 (pin_radius + clearance) passed it)
        assert abs(along - clearance) < 2e-5, (
            f"pushed {DIRECTION_NAMES[d]}: moved {along * 1e3:.3f} mm, clearance {clearance * 1e3:g} mm"
        )
    for d in open_dirs:
        moved = _push(maze, d)
        along = moved @ np.array([d[1], -d[0], 0.0])
        assert along > 0.5 * fmap.cell_size, f"stuck going {DIRECTION_NAMES[d]}: {along * 1e3:.2f} mm"


def test_key_states_lie_in_corridors(maze: PandaRobot) -> None:
    fmap = maze.scene.free_space
    for name, pose in maze.scene.key_states.items():
        cell = fmap.cell_of(pose.position)
        if name.startswith("target"):
            assert not (0 <= cell[0] < fmap.layout.shape[0] and 0 <= cell[1] < fmap.layout.shape[1])
        else:
            assert fmap.layout.is_open(cell), name
