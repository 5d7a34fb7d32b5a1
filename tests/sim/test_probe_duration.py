"""The simulated Panda's own pulse length: a task that sets no [explorer] table works on it."""

from __future__ import annotations

import numpy as np

from takeapart.experiments.disassembly_learning import build_explorer, build_robot
from takeapart.tasks import task_from_dict


def test_a_rotation_searched_with_the_default_explorer_finds_its_way_on_the_panda() -> None:
    # With 0.15 s pulses (method.md's value, until 2026-12-18 the default whatever the arm) the bulb's
    # free turn moved 0.32 δ_r and the start had no admissible direction: "the part cannot move there".
    task = task_from_dict({"task": {"scene": "bulb", "search": ["rz"]}})
    assert task.explorer.probe_duration is None
    robot, _ = build_robot(task, "sim", start_cell=None, seed=0)
    explorer = build_explorer(task, robot, np.random.default_rng(0))
    assert explorer._probe_duration == robot.probe_duration == 0.6
    start = explorer.reset()
    assert start.directions == ((1.0,),)  # the turn to the junction; the other way is the slot's end
