"""The skill file: exact round trip, and clear refusals of anything that is not a good skill."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from takeapart.control.explorer import CompliantExplorer, ExplorerConfig
from takeapart.errors import InputError, SkillFileError
from takeapart.learning.hierarchical import HierarchicalLearner
from takeapart.skill import Skill, load_skill, save_skill, skill_from_learner
from takeapart.tasks import load_task
from takeapart.worlds.pointmass import PointMassRobot, bulb_slot


@pytest.fixture(scope="module")
def skill() -> Skill:
    task = load_task("bulb")
    config = ExplorerConfig()
    explorer = CompliantExplorer(
        PointMassRobot(bulb_slot()), task.task.search, config, np.random.default_rng(0)
    )
    learner = HierarchicalLearner(explorer, task.learning, np.random.default_rng(1))
    learner.learn(3)
    return skill_from_learner(task, learner, explorer=config, extra={"runs": 1})


def test_round_trip_is_exact(skill: Skill, tmp_path: Path) -> None:
    assert skill.greedy_path is not None
    path = save_skill(skill, tmp_path)
    assert path == tmp_path / "skill.json"
    back = load_skill(tmp_path)
    assert back.to_dict() == skill.to_dict()
    for a, b in zip(skill.greedy_edges(), back.greedy_edges(), strict=True):
        assert np.array_equal(a.dmp.weights, b.dmp.weights)
        assert np.array_equal(a.reverse_dmp.weights, b.reverse_dmp.weights)
        ra, rb = a.dmp.rollout(1e-3), b.dmp.rollout(1e-3)
        assert np.array_equal(ra.positions, rb.positions)
        assert np.array_equal(ra.quaternions, rb.quaternions)
        for name in a.signals:
            assert np.array_equal(a.signals[name].weights, b.signals[name].weights)
    # saving the loaded skill writes the same bytes
    again = save_skill(back, tmp_path / "again.json")
    assert again.read_bytes() == path.read_bytes()


def test_ilc_correction_is_kept(skill: Skill, tmp_path: Path) -> None:
    from takeapart.assembly.ilc import ForceILC

    ilc = ForceILC.zeros(2)
    ilc.edges[0].position[:] = np.random.default_rng(3).normal(size=ilc.edges[0].position.shape) * 1e-4
    ilc.cycles = 5
    save_skill(skill.with_ilc(ilc.to_dict()), tmp_path)
    loaded = load_skill(tmp_path)
    assert loaded.ilc is not None
    back = ForceILC.from_dict(loaded.ilc)
    assert back.cycles == 5
    assert np.array_equal(back.edges[0].position, ilc.edges[0].position)


def test_damaged_files_are_refused(skill: Skill, tmp_path: Path) -> None:
    good = save_skill(skill, tmp_path / "good.json")
    text = good.read_text()
    cases = {
        "truncated.json": (text[: len(text) // 2], "truncated"),
        "other.json": (json.dumps({"hello": 1}), "not a skill file"),
        "empty.json": ("", "truncated"),
    }
    document = json.loads(text)
    document["version"] = 99
    cases["newer.json"] = (json.dumps(document), "newer takeapart")
    document = json.loads(text)
    document["skill"]["task"] = "maze"
    cases["corrupt.json"] = (json.dumps(document), "checksum")
    for name, (content, message) in cases.items():
        (tmp_path / name).write_text(content)
        with pytest.raises(SkillFileError, match=message) as exc:
            load_skill(tmp_path / name)
        assert name in str(exc.value)
    (tmp_path / "binary.json").write_bytes(b"\x89PNG\x00\xff\xfe")
    with pytest.raises(SkillFileError, match="binary"):
        load_skill(tmp_path / "binary.json")
    with pytest.raises(SkillFileError, match="no such skill file"):
        load_skill(tmp_path / "missing.json")


def test_a_skill_that_never_learned_is_refused(skill: Skill) -> None:
    import dataclasses

    never = dataclasses.replace(skill, greedy_path=None)
    with pytest.raises(InputError, match="never learned"):
        never.greedy_edges()
