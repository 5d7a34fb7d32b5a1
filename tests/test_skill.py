"""A skill learned by the compliant explorer survives save/load exactly and still executes."""

from __future__ import annotations

import numpy as np
import pytest

from takeapart.control.edges import iter_edges
from takeapart.control.explorer import CompliantExplorer, ExplorerConfig
from takeapart.errors import SkillFileError
from takeapart.learning.hierarchical import HierarchicalLearner
from takeapart.skill import load_skill, save_skill, skill_from_learner
from takeapart.tasks import task_from_dict
from takeapart.worlds.pointmass import PointMassRobot, bulb_slot


@pytest.fixture(scope="module")
def learned(tmp_path_factory):
    task = task_from_dict({"task": {"scene": "bulb", "search": ["z", "rz"]}, "learning": {"max_actions": 30}})
    robot = PointMassRobot(bulb_slot())
    explorer = CompliantExplorer(robot, task.task.search, ExplorerConfig(), np.random.default_rng(0))
    learner = HierarchicalLearner(explorer, task.learning, np.random.default_rng(0))
    learner.learn(3)
    skill = skill_from_learner(task, learner, explorer=ExplorerConfig())
    path = save_skill(skill, tmp_path_factory.mktemp("skill") / "skill.json")
    return skill, path, explorer


def test_round_trip_is_bit_identical(learned) -> None:
    skill, path, _ = learned
    again = load_skill(path)
    assert again.greedy_path == skill.greedy_path
    assert len(again.greedy_path) == 2
    pairs = list(zip(iter_edges(skill.graph.states), iter_edges(again.graph.states), strict=True))
    assert pairs
    for a, b in pairs:
        np.testing.assert_array_equal(a.dmp.weights, b.dmp.weights)
        np.testing.assert_array_equal(a.reverse_dmp.weights, b.reverse_dmp.weights)
        for name in a.signals:
            np.testing.assert_array_equal(a.signals[name].weights, b.signals[name].weights)
        assert a.origin == b.origin
        assert a.arrival == b.arrival
        assert a.direction == b.direction
        roll_a, roll_b = a.dmp.rollout(0.01), b.dmp.rollout(0.01)
        np.testing.assert_array_equal(roll_a.positions, roll_b.positions)
    for s, t in zip(skill.graph.states, again.graph.states, strict=True):
        np.testing.assert_array_equal(skill.q.values(s.id), again.q.values(t.id))


def test_loaded_edges_execute_on_a_robot(learned) -> None:
    """The greedy path of the loaded skill disassembles again, from the primitives alone."""
    _, path, _ = learned
    skill = load_skill(path)
    explorer = CompliantExplorer(
        PointMassRobot(bulb_slot()), skill.search, skill.explorer, np.random.default_rng(5)
    )
    explorer.reset()
    last = None
    for edge in skill.greedy_edges():
        last = explorer.execute(edge)
        assert last.ok, last.reason
    assert last is not None
    assert last.arrival.kind.value == "target"


def test_damaged_files_are_refused_by_name(learned, tmp_path) -> None:
    _, path, _ = learned
    text = path.read_text()
    cut = tmp_path / "cut.json"
    cut.write_text(text[: len(text) // 2])
    with pytest.raises(SkillFileError, match=r"cut\.json.*truncated"):
        load_skill(cut)
    bad = tmp_path / "bad.json"
    bad.write_text(text.replace('"weights"', '"weightz"', 1))
    with pytest.raises(SkillFileError, match=r"bad\.json"):
        load_skill(bad)
    newer = tmp_path / "newer.json"
    newer.write_text(text.replace('"version": 1', '"version": 99', 1))
    with pytest.raises(SkillFileError, match="newer"):
        load_skill(newer)


def test_a_skill_is_a_snapshot_with_the_tasks_safety_limits() -> None:
    # Learning on after the skill is taken does not change it (it held the learner's live graph and Q
    # table), and the task's safety limits are in it without the caller passing them (assembly reads
    # them there; without them it fell back to the defaults, 40 N and 5 N·m, whatever the task said).
    from takeapart.skill import skill_bytes

    task = task_from_dict(
        {
            "task": {"scene": "bulb", "search": ["z", "rz"], "force_limit": 20.0, "torque_limit": 2.0},
            "learning": {"max_actions": 30},
        }
    )
    robot = PointMassRobot(bulb_slot())
    explorer = CompliantExplorer(robot, task.task.search, ExplorerConfig(), np.random.default_rng(0))
    learner = HierarchicalLearner(explorer, task.learning, np.random.default_rng(0))
    learner.learn(1)
    skill = skill_from_learner(task, learner, explorer=ExplorerConfig())
    assert skill.learning["force_limit"] == 20.0
    assert skill.learning["torque_limit"] == 2.0
    before = skill_bytes(skill)
    values_before = [list(learner.q.row(s.id)) for s in learner.graph.states]
    learner.learn(2)
    assert [list(learner.q.row(s.id)) for s in learner.graph.states] != values_before  # it did learn on
    assert skill_bytes(skill) == before


def test_arrays_of_other_dtypes_are_saved_as_a_skill_file_reads_them(learned, tmp_path) -> None:
    """Arrays a caller adds (``skill_from_learner(extra=...)``) of float32, int32 or uint8 are written as
    float64 and int64, their values kept, so the file loads (it was written as float32 and refused on
    load); one with no such form (complex) is refused before anything is written."""
    import dataclasses

    from takeapart.errors import InputError

    skill, _, _ = learned
    extra = {
        "f32": np.array([0.1, -2.5], dtype=np.float32),
        "i32": np.array([[1, -2], [3, 4]], dtype=np.int32),
        "u8": np.array([255], dtype=np.uint8),
    }
    widened = dataclasses.replace(skill, learning={**skill.learning, **extra})
    again = load_skill(save_skill(widened, tmp_path / "skill.json"))
    for name, value in extra.items():
        got = again.learning[name]
        assert got.dtype == (np.float64 if value.dtype.kind == "f" else np.int64), name
        np.testing.assert_array_equal(got, value.astype(got.dtype))
    bad = dataclasses.replace(skill, learning={**skill.learning, "c": np.array([1j])})
    with pytest.raises(InputError, match=r"an array of dtype complex128 \[1\]: a skill file keeps"):
        save_skill(bad, tmp_path / "bad.json")
    assert not (tmp_path / "bad.json").exists()
