"""Issue 5's other bulb scenes on the simulated Panda, nothing retuned, at small size (2 roll-outs of
one run each; docs/learning.md has them at 4 runs of 6): the mirrored bayonet, no dead end, three pins,
a tighter fit. The states follow the geometry, the greedy policy disassembles, the decision state lies
on the exit channel's centre line wherever the lock angle puts it."""

from __future__ import annotations

import copy
import tomllib

import pytest

from takeapart.experiments.disassembly_learning import learn_task, plane_coordinates
from takeapart.learning.protocol import StateKind
from takeapart.tasks import task_from_dict, task_path

BULB = tomllib.loads(task_path("bulb").read_text(encoding="utf-8"))


@pytest.mark.parametrize(
    ("scene", "kinds", "path_length"),
    [
        ({"lock_angle_deg": -30.0}, {"start": 1, "decision": 1, "penalty": 1, "target": 1}, 2),
        ({"dead_end_angle_deg": 0.0}, {"start": 1, "decision": 0, "penalty": 0, "target": 1}, 1),
        ({"pins": 3}, {"start": 1, "decision": 1, "penalty": 1, "target": 1}, 2),
        ({"clearance": 0.0002}, {"start": 1, "decision": 1, "penalty": 1, "target": 1}, 2),
    ],
    ids=["lock-30", "no-dead-end", "three-pins", "clearance-0.2mm"],
)
def test_another_bulb_scene_is_learned_without_retuning(
    scene: dict[str, float], kinds: dict[str, int], path_length: int
) -> None:
    raw = copy.deepcopy(BULB)
    raw["scene"].update(scene)
    task = task_from_dict(raw, source=f"bulb with {scene}")
    (run,) = learn_task(task, runs=1, episodes=2, seed=0, jobs=1).runs
    assert run.reached == (True, True), run.statement
    assert run.state_kinds == kinds
    assert run.greedy_path_length == path_length
    # issue 5: the shortest way after at most the second roll-out (Q0 = 11 sends roll-out 2 into the
    # dead end, if roll-out 1 went straight out)
    assert run.greedy_optimal_after in (1, 2)
    assert run.peak_force < task.task.force_limit
    if path_length == 2:
        states = run.skill.graph.states
        (decision,) = [s for s in states if s.kind is StateKind.DECISION]
        angle, _ = plane_coordinates("bulb", decision.place, states[0].place)
        lock = raw["scene"]["lock_angle_deg"]
        assert abs(angle - lock) < 1.0, (angle, lock)  # the channel's play is ±1.52° at 0.3 mm
