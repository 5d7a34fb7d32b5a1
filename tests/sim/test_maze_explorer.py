"""The compliant explorer on the simulated Panda in the paper's maze: the corners that fooled it.

From the top row's cell (0, 5) eastwards the pin passes two bends, (0, 6) and (2, 6), before the junction
(2, 8), a T met from its stem. At (0, 6) the pin cuts the rounded corner and stops ~3 mm down the outgoing
arm; the corner behind it answers a probe (a pocket, no way on). At the T the first test pulse answers
~3 mm before the arms' centre line. These explorer seeds took the bend for a decision before the ways were
confirmed and the pin centred on openings.
"""

from __future__ import annotations

import numpy as np
import pytest

from takeapart.experiments.disassembly_learning import build_explorer, build_robot
from takeapart.learning.protocol import StateKind
from takeapart.tasks import load_task

# A perfect maze of 3 × 4 rooms whose exit (1, 8) is east, beside the T (1, 7): its stem comes from the
# west, its side arm goes south.
EAST_EXIT = """\
#########
#.......E
#.#####.#
#.....#.#
#######.#
#.......#
#########
"""

CELL = 0.030  # the bundled maze's cell size [m]
ROWS = 6  # the paper layout's rows


def _cell(position, rows: int = ROWS) -> tuple[float, float]:
    """(row, col) of an object-frame position (maze_scene: cell (r, c) at ((c + ½) s, (rows − r − ½) s))."""
    return rows - position[1] / CELL - 0.5, position[0] / CELL - 0.5


def _east_from(task, start_cell: tuple[int, int], seed: int):
    """Explore eastwards from ``start_cell`` on the simulated Panda; the transition, which succeeded."""
    robot, _ = build_robot(task, "sim", start_cell=start_cell, seed=seed)
    ex = build_explorer(task, robot, np.random.default_rng(seed))
    start = ex.reset()
    east = next(d for d in start.directions if d[0] > 0.9)
    tr = ex.explore(start.place, east)
    assert tr.ok, tr.reason
    return tr


@pytest.mark.parametrize("seed", [5, 6])
def test_the_top_rows_bends_are_passed_and_the_t_is_a_decision(seed: int) -> None:
    tr = _east_from(load_task("maze"), (0, 5), seed)
    assert tr.arrival.kind is StateKind.DECISION
    row, col = _cell(tr.arrival.place.position)
    assert abs(row - 2) < 0.1  # the junction, within 3 mm of its centre
    assert abs(col - 8) < 0.1
    assert tr.edge is not None
    assert tr.edge.bends == 2  # (0, 6) and (2, 6): not states
    ways = tr.arrival.directions
    assert len(ways) == 3
    assert sorted(int(np.sign(d[1])) for d in ways[:2]) == [-1, 1]  # up to the exit, down
    assert all(abs(d[1]) > 0.85 for d in ways[:2])
    assert ways[2][0] < -0.9  # the way back, west


@pytest.mark.parametrize("seed", [3, 8])
def test_a_t_beside_the_exit_is_a_decision_not_the_target(seed: int, maze_task_on) -> None:
    """Passing the side arm's rounded mouth, the compliant follow drifts ~2 mm into it and its tangent
    turns 30°. Probed from there, every forward direction was free (the exit's groove ahead, the arm
    beside) and these seeds took the T for the target, until the centring kept to the incoming line."""
    tr = _east_from(load_task(maze_task_on("east", EAST_EXIT)), (1, 1), seed)
    assert tr.arrival.kind is StateKind.DECISION
    row, col = _cell(tr.arrival.place.position, rows=7)
    assert abs(row - 1) < 0.1
    assert abs(col - 7) < 0.1
    ways = tr.arrival.directions
    assert len(ways) == 3
    assert ways[0][1] < -0.9 or ways[1][1] < -0.9  # the side arm, south
    assert ways[0][0] > 0.9 or ways[1][0] > 0.9  # on east to the exit
    assert ways[2][0] < -0.9  # the way back, west


def test_a_one_dof_search_recognises_free_space_with_the_explorers_defaults() -> None:
    # The pin lifted straight out of its groove (search z alone; no [explorer] table: the defaults).
    # Free space is told by pulsing the held translations; a pulse of 0.15 s moved the Panda's part
    # 1.35 mm, less than δ, so the lift passed for a dead end and the run failed as "not reached".
    from takeapart.tasks import task_from_dict

    task = task_from_dict({"task": {"scene": "maze", "search": ["z"]}, "learning": {"max_actions": 20}})
    robot, _ = build_robot(task, "sim", start_cell=(0, 2), seed=0)
    ex = build_explorer(task, robot, np.random.default_rng(0))
    start = ex.reset()
    up = next(d for d in start.directions if d[0] > 0.9)
    tr = ex.explore(start.place, up)
    assert tr.ok, tr.reason
    assert tr.arrival.kind is StateKind.TARGET
    assert tr.arrival.place.position[2] - start.place.position[2] > 0.005  # out of the groove, above it
