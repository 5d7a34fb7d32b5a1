"""Going on with a learning run from its skill (``learn --resume``): the same run as one that never
stopped, and clear refusals of what cannot go on (on the point mass: fast, no MuJoCo)."""

from __future__ import annotations

import dataclasses
import functools
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from takeapart.control.explorer import check_run_state
from takeapart.errors import InputError, SkillFileError
from takeapart.experiments.disassembly_learning import check_resumable, learn_task, summary_from_results
from takeapart.skill import (
    Skill,
    load_skill,
    random_stream_data,
    restore_random_stream,
    save_skill,
    scene_params_problem,
    skill_bytes,
)
from takeapart.tasks import task_from_dict
from takeapart.worlds import pointmass

SMALL_MAZE = ".....E\n.#.#..\n......\n"
"""A maze of 3 × 6 cells, for runs of seconds."""

NOISY_BULB = {
    "task": {"scene": "bulb", "search": ["z", "rz"]},
    "learning": {"max_actions": 30},
    # the state a run carries from one roll-out into the next besides graph, Q and tallies: the wrench
    # filter's, and (below) the sensor noise's stream
    "explorer": {"wrench_filter_time": 0.02},
}


def _noisy_point_mass(monkeypatch: pytest.MonkeyPatch) -> None:
    """The point mass of every run with 0.3 N of sensor noise (its own random stream)."""
    monkeypatch.setattr(
        pointmass, "PointMassParams", functools.partial(pointmass.PointMassParams, force_noise=0.3)
    )


def _through_the_file(skill: Skill, folder: Path) -> Skill:
    return load_skill(save_skill(skill, folder / "skill.json"))


def _without_wall_time(results: Any) -> dict[str, Any]:
    summary = summary_from_results(results)
    del summary["wall_time_s"]
    summary.pop("resumed_after", None)
    return summary


@pytest.fixture(scope="module")
def noisy_runs() -> tuple[Any, Any]:
    """(3 roll-outs at once, the first 2 of them) of the noisy bulb, seed 5."""
    with pytest.MonkeyPatch.context() as mp:
        _noisy_point_mass(mp)
        task = task_from_dict(NOISY_BULB)
        whole = learn_task(task, runs=1, episodes=3, seed=5, world="pointmass")
        part = learn_task(task, runs=1, episodes=2, seed=5, world="pointmass")
    return whole, part


def test_a_resumed_run_is_the_run_that_never_stopped(
    noisy_runs: tuple[Any, Any], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    whole, part = noisy_runs
    _noisy_point_mass(monkeypatch)
    skill = _through_the_file(part.runs[0].skill, tmp_path)
    assert skill.run is not None
    assert len(skill.run.roll_outs) == 2
    rest = learn_task(task_from_dict(NOISY_BULB), runs=1, episodes=1, seed=5, world="pointmass", resume=skill)
    assert skill_bytes(rest.runs[0].skill) == skill_bytes(whole.runs[0].skill)
    assert _without_wall_time(rest) == _without_wall_time(whole)
    assert (rest.episodes, rest.resumed_after) == (3, 2)
    assert summary_from_results(rest)["resumed_after"] == 2
    assert "resumed_after" not in summary_from_results(whole)


def test_without_the_noise_stream_restored_the_run_would_differ(
    noisy_runs: tuple[Any, Any], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The test above can fail: a run resumed with the robot's noise stream started afresh instead
    gives another skill."""
    whole, part = noisy_runs
    _noisy_point_mass(monkeypatch)
    run = part.runs[0].skill.run
    fresh = random_stream_data(np.random.default_rng(12345))
    streams = {**run.random_streams, "robot": fresh}
    skill = dataclasses.replace(part.runs[0].skill, run=dataclasses.replace(run, random_streams=streams))
    rest = learn_task(task_from_dict(NOISY_BULB), runs=1, episodes=1, seed=5, world="pointmass", resume=skill)
    assert skill_bytes(rest.runs[0].skill) != skill_bytes(whole.runs[0].skill)


def test_a_run_that_returns_along_its_path_begins_again_with_a_reset(tmp_path: Path) -> None:
    """With ``retrace_to_start`` the part goes back along its path between roll-outs; a resumed run has
    no path to go back along (the part is wherever the robot was left), so it begins with a reset of
    the robot, as an operator would put the part back, and goes on from there: one return fewer, one
    reset more, and the run learns on."""
    task = task_from_dict({**NOISY_BULB, "explorer": {"retrace_to_start": True}})
    whole = learn_task(task, runs=1, episodes=3, seed=5, world="pointmass")
    part = learn_task(task, runs=1, episodes=2, seed=5, world="pointmass")
    skill = _through_the_file(part.runs[0].skill, tmp_path)
    rest = learn_task(task, runs=1, episodes=1, seed=5, world="pointmass", resume=skill)
    w, r = whole.runs[0], rest.runs[0]
    assert (w.robot_resets, w.retraced_returns) == (1, 2)
    assert (r.robot_resets, r.retraced_returns) == (2, 1)
    assert r.actions[:2] == w.actions[:2]
    assert r.success
    assert w.success


def test_a_maze_run_goes_on_from_its_own_start_cell(tmp_path: Path) -> None:
    layout = tmp_path / "small.txt"
    layout.write_text(SMALL_MAZE)
    maze = {
        "task": {"scene": "maze", "search": ["x", "y"]},
        "scene": {"layout": str(layout)},
        "learning": {"max_actions": 4},
    }
    task = task_from_dict(maze)  # no start cell: each run draws one from the seed
    whole = learn_task(task, runs=1, episodes=2, seed=7, world="pointmass")
    part = learn_task(task, runs=1, episodes=1, seed=7, world="pointmass")
    skill = _through_the_file(part.runs[0].skill, tmp_path)
    rest = learn_task(task, runs=1, episodes=1, seed=7, world="pointmass", resume=skill)
    assert (
        rest.runs[0].start == whole.runs[0].start == tuple(float(c) for c in skill.scene_params["start_cell"])
    )
    assert skill_bytes(rest.runs[0].skill) == skill_bytes(whole.runs[0].skill)
    assert _without_wall_time(rest) == _without_wall_time(whole)
    # the skill's start cell is where the run goes on from (the task leaves it open): a bad one is
    # refused naming the skill and the cell, not met as an IndexError or a ValueError of the scene
    for cell, expected in (
        ([2], "start_cell = [2]: expected a list of 2 integers"),
        ("ab", "start_cell = 'ab': expected a list of 2 integers"),
        ([1, 1], "start_cell = [1, 1]: expected a corridor cell"),
    ):
        edited = dataclasses.replace(skill, scene_params={**skill.scene_params, "start_cell": cell})
        with pytest.raises(InputError, match=re.escape(f"s.json: entry 'scene_params': {expected}")):
            learn_task(
                task, runs=1, episodes=1, seed=7, world="pointmass", resume=edited, resume_source="s.json"
            )


def test_what_cannot_go_on_is_refused_by_name(noisy_runs: tuple[Any, Any]) -> None:
    _, part = noisy_runs
    skill = part.runs[0].skill
    task = task_from_dict(NOISY_BULB)
    check_resumable(task, skill, "pointmass", "s.json")  # the task it was learned on: fine
    cases = [
        (task, skill.with_ilc({}), "pointmass", "s.json: the skill holds no run state to go on from"),
        (
            task,
            skill,
            "sim",
            "--world sim: the skill was learned in world 'pointmass'; expected --world pointmass",
        ),
        (
            task_from_dict({**NOISY_BULB, "explorer": {"retrace_to_start": True}}),
            skill,
            "pointmass",
            "s.json: learned with other settings than <task> gives: [explorer] wrench_filter_time = 0.0, "
            "the skill's 0.02 (and 1 more); expected the task the skill was learned on",
        ),
        (
            task_from_dict({**NOISY_BULB, "learning": {"max_actions": 30, "epsilon": 0.1}}),
            skill,
            "pointmass",
            "[learning] epsilon = 0.1, the skill's 0.05",
        ),
        (
            task_from_dict({**NOISY_BULB, "scene": {"lock_angle_deg": -30.0}}),
            skill,
            "pointmass",
            "[scene] lock_angle_deg = -30.0, the skill's 30.0",
        ),
        (
            task_from_dict(
                {**NOISY_BULB, "task": {"scene": "bulb", "search": ["z", "rz"], "force_limit": 20}}
            ),
            skill,
            "pointmass",
            "[task] force_limit = 20.0, the skill's 40.0",
        ),
    ]
    for given, resumed, world, message in cases:
        with pytest.raises(InputError) as exc:
            check_resumable(given, resumed, world, "s.json")
        assert message in str(exc.value)
    with pytest.raises(InputError, match=r"runs = 2, seed = 5; expected the one run of the skill, runs = 1"):
        learn_task(task, runs=2, episodes=1, seed=5, world="pointmass", resume=skill)
    with pytest.raises(InputError, match=r"runs = 1, seed = 6; expected .* and its seed, 5"):
        learn_task(task, runs=1, episodes=1, seed=6, world="pointmass", resume=skill)


def _edited_run(skill: Skill, folder: Path, edit: Any) -> Path:
    """The skill saved with its ``run`` entry edited in place by ``edit`` and a checksum that matches."""
    from takeapart.skill import _checksum

    path = save_skill(skill, folder / "edited.json")
    document = json.loads(path.read_text())
    edit(document["skill"]["run"])
    document["sha256"] = _checksum(document["skill"])
    path.write_text(json.dumps(document))
    return path


BAD_RUNS = [
    (lambda r: r.pop("explorer"), "entry 'run': ['greedy_path_lengths', 'random_streams', 'roll_outs', "),
    (lambda r: r.update(roll_outs=[]), "entry 'run'.roll_outs: expected a list of the run's roll-outs"),
    (
        lambda r: r["roll_outs"][0].update(actions=-1),
        "entry 'run'.roll_outs[0].actions: -1, expected a count",
    ),
    (
        lambda r: r["roll_outs"][1].update(reached_target="yes"),
        "roll_outs[1].reached_target: 'yes', expected",
    ),
    (lambda r: r["roll_outs"][0].update(path="0 1"), "entry 'run'.roll_outs[0].path: '0 1', expected a list"),
    (lambda r: r["greedy_path_lengths"].pop(), "greedy_path_lengths: expected 2 integers >= -1, one per"),
    (lambda r: r["explorer"].update(sim_time=-1.0), "explorer run state: sim_time = -1.0, expected a number"),
    (lambda r: r["explorer"].update(sim_time=1e308), "sim_time = 1e+308, expected a number from 0 to 1e+12"),
    (lambda r: r["explorer"].update(steps=10**13), "steps = 10000000000000, expected at most 1e+12"),
    (
        lambda r: r["roll_outs"][0].update(path=[0, 99]),
        "roll_outs[0].path: state 99, expected ids of the graph",
    ),
    (
        lambda r: (r["roll_outs"].pop(), r["greedy_path_lengths"].pop(), r["shortest_path_lengths"].pop()),
        "entry 'run': 1 roll-outs, but entry 'learning' says episodes = 2",
    ),
    (
        lambda r: r["random_streams"]["learner"].update(has_uint32=True),
        "learner: expected state, inc, uinteger as strings of decimal digits and has_uint32 0 or 1",
    ),
    (lambda r: r["random_streams"]["learner"].update(state=" 12 "), "strings of decimal digits"),
    (lambda r: r["random_streams"]["learner"].update(state="1_000"), "strings of decimal digits"),
    (
        lambda r: r["explorer"].update(filtered_force=[0.0]),
        "filtered_force = [0.0], expected 3 finite numbers",
    ),
    (
        lambda r: r["random_streams"].pop("learner"),
        "random_streams: expected the keys learner, explorer, robot",
    ),
    (
        lambda r: r["random_streams"]["learner"].update(inc="2"),
        "learner: expected 128-bit numbers, a 32-bit uinteger and an odd",
    ),
    (  # numpy's OverflowError: "value too large to convert to uint32_t"
        lambda r: r["random_streams"]["learner"].update(uinteger=str(2**32)),
        "learner: expected 128-bit numbers, a 32-bit uinteger and an odd",
    ),
    (  # int()'s ValueError: "Exceeds the limit (4300 digits) for integer string conversion"
        lambda r: r["random_streams"]["explorer"].update(inc="1" * 5001),
        "explorer: expected 128-bit numbers, a 32-bit uinteger and an odd",
    ),
    (lambda r: r["random_streams"]["explorer"].update(state=5), "explorer: expected state, inc, uinteger as"),
    (lambda r: r["random_streams"].update(robot={"bit_generator": "MT19937"}), "robot: {'bit_generator': "),
]


@pytest.mark.parametrize(("edit", "message"), BAD_RUNS, ids=[m[:40] for _, m in BAD_RUNS])
def test_a_bad_run_state_is_refused_at_load_naming_the_entry(
    noisy_runs: tuple[Any, Any], tmp_path: Path, edit: Any, message: str
) -> None:
    path = _edited_run(noisy_runs[1].runs[0].skill, tmp_path, edit)
    with pytest.raises(SkillFileError) as exc:
        load_skill(path)
    assert str(exc.value).startswith(f"{path}: ")
    assert message in str(exc.value)


def test_a_run_state_without_the_noise_stream_of_a_robot_that_has_one_is_refused(
    noisy_runs: tuple[Any, Any],
) -> None:
    """Resumed without it the run would go on with other noise, silently."""
    skill = noisy_runs[1].runs[0].skill
    run = dataclasses.replace(skill.run, random_streams={**skill.run.random_streams, "robot": None})
    with pytest.MonkeyPatch.context() as mp:
        _noisy_point_mass(mp)
        with pytest.raises(
            InputError, match="no state of the robot's noise stream, though the robot has one"
        ):
            learn_task(
                task_from_dict(NOISY_BULB),
                runs=1,
                episodes=1,
                seed=5,
                world="pointmass",
                resume=dataclasses.replace(skill, run=run),
            )


def test_a_skill_without_a_world_is_the_simulated_panda_s_when_resumed_too(
    noisy_runs: tuple[Any, Any],
) -> None:
    skill = noisy_runs[1].runs[0].skill
    learning = {k: v for k, v in skill.learning.items() if k != "world"}
    with pytest.raises(InputError, match="learned in world 'sim'; expected --world sim"):
        check_resumable(
            task_from_dict(NOISY_BULB), dataclasses.replace(skill, learning=learning), "pointmass", "s"
        )


def test_a_skill_of_format_2_loads_without_a_run_state_and_is_not_resumed(
    noisy_runs: tuple[Any, Any], tmp_path: Path
) -> None:
    """A skill file of format 2 (no ``run`` entry) is read as before: it can be assembled, and going on
    with it is refused in one line."""
    from takeapart.skill import _checksum

    path = save_skill(noisy_runs[1].runs[0].skill, tmp_path / "old.json")
    document = json.loads(path.read_text())
    del document["skill"]["run"]
    document["version"] = 2
    document["sha256"] = _checksum(document["skill"])
    path.write_text(json.dumps(document))
    back = load_skill(path)
    assert back.run is None
    assert back.greedy_path == noisy_runs[1].runs[0].skill.greedy_path
    back.assembly_policy()  # what assembly takes from it
    with pytest.raises(InputError, match="holds no run state to go on from"):
        check_resumable(task_from_dict(NOISY_BULB), back, "pointmass", str(path))


def test_random_streams_go_on_where_they_stood() -> None:
    rng = np.random.default_rng(3)
    rng.random(5)
    rng.integers(10)  # leaves PCG64's spare 32-bit half (has_uint32) set
    data = random_stream_data(rng)
    assert json.loads(json.dumps(data)) == data  # plain data, 128-bit numbers as strings
    other = np.random.default_rng(99)
    restore_random_stream(other, data)
    assert other.random(4).tolist() == rng.random(4).tolist()
    with pytest.raises(InputError, match="expected numpy's default PCG64"):
        random_stream_data(np.random.Generator(np.random.MT19937(0)))


def test_the_explorer_run_state_is_checked_by_name() -> None:
    good = {
        "resets": 2,
        "retraced_returns": 0,
        "peak_force": 3.5,
        "peak_torque": 0.1,
        "sim_time": 12.0,
        "steps": 12000,
        "filtered_force": [0.0, 0.0, 0.0],
        "filtered_torque": [0.0, 0.0, 0.0],
    }
    check_run_state(good)
    for key, value, message in (
        ("resets", True, "resets = True, expected a count >= 0"),
        ("steps", 1.5, "steps = 1.5, expected a count >= 0"),
        ("peak_force", float("nan"), "peak_force = nan, expected a number from 0 to 1e+12"),
        ("filtered_torque", [0.0, 0.0, float("inf")], "expected 3 finite numbers"),
    ):
        with pytest.raises(InputError, match=re.escape(message)):
            check_run_state({**good, key: value})
    with pytest.raises(InputError, match="keys"):
        check_run_state({k: v for k, v in good.items() if k != "steps"})
    with pytest.raises(InputError, match="keys"):  # keys that do not sort (was TypeError)
        check_run_state({**good, 1: 0})


def test_ctrl_c_keeps_the_finished_roll_outs_only_when_asked(noisy_runs: tuple[Any, Any]) -> None:
    """A KeyboardInterrupt just after roll-out 2 (raised by the progress callback, where Ctrl-C may
    land): with keep_on_interrupt the run of 2 roll-outs, its skill byte for byte; without, the
    exception (the demo's Ctrl-C stops the demo)."""
    _, part = noisy_runs

    def ctrl_c_after_two(i: int, _stats: object) -> None:
        if i == 1:
            raise KeyboardInterrupt

    with pytest.MonkeyPatch.context() as mp:
        _noisy_point_mass(mp)
        task = task_from_dict(NOISY_BULB)
        kept = learn_task(
            task,
            runs=1,
            episodes=5,
            seed=5,
            world="pointmass",
            on_episode=ctrl_c_after_two,
            keep_on_interrupt=True,
        )
        with pytest.raises(KeyboardInterrupt):
            learn_task(task, runs=1, episodes=5, seed=5, world="pointmass", on_episode=ctrl_c_after_two)
        # one run with more jobs (learn --runs 1 --jobs 2) goes in this process too, and keeps them
        kept_too = learn_task(
            task,
            runs=1,
            episodes=5,
            seed=5,
            jobs=2,
            world="pointmass",
            on_episode=ctrl_c_after_two,
            keep_on_interrupt=True,
        )
    run = kept.runs[0]
    assert (kept.episodes, run.interrupted_during) == (2, 3)
    assert skill_bytes(run.skill) == skill_bytes(part.runs[0].skill)
    assert (kept_too.episodes, kept_too.runs[0].interrupted_during) == (2, 3)
    assert skill_bytes(kept_too.runs[0].skill) == skill_bytes(run.skill)
    summary = summary_from_results(kept)
    assert summary.pop("interrupted_during") == 3
    assert _without_wall_time(part) == {k: v for k, v in summary.items() if k != "wall_time_s"}


def test_a_maze_layout_is_compared_by_content_not_by_path(tmp_path: Path) -> None:
    """The task and its layout copied elsewhere is the same task; the same path holding another maze
    is not (the run would go on, and the assembly replay, in a maze the skill never learned)."""
    from takeapart.experiments.assembly_ilc import check_scene_files, scene_params_of
    from takeapart.tasks import load_task

    first, copy = tmp_path / "first", tmp_path / "copy"
    for folder in (first, copy):
        folder.mkdir()
        (folder / "small.txt").write_text(SMALL_MAZE)
        (folder / "maze.toml").write_text(
            '[task]\nscene = "maze"\nsearch = ["x", "y"]\n[scene]\nlayout = "small.txt"\n'
            "start_cell = [2, 0]\n[learning]\nmax_actions = 4\n"
        )
    task = load_task(first / "maze.toml")
    skill = learn_task(task, runs=1, episodes=1, seed=0, world="pointmass").runs[0].skill
    assert set(skill.learning["scene_files"]) == {"layout"}
    check_resumable(load_task(copy / "maze.toml"), skill, "pointmass", "s.json")  # moved: the same maze
    check_scene_files(skill, scene_params_of(skill, "s.json"), "s.json")
    (first / "small.txt").write_text(SMALL_MAZE.replace(".#.#..", ".###.."))  # a wall more, same path
    with pytest.raises(InputError, match=r"\[scene\] layout = .*: not the content the skill was learned on"):
        check_resumable(load_task(first / "maze.toml"), skill, "pointmass", "s.json")
    with pytest.raises(InputError, match=r"s.json: \[scene_params\] layout = .*: the file is not the one"):
        check_scene_files(skill, scene_params_of(skill, "s.json"), "s.json")
    problem = scene_params_problem(skill, "s.json")  # what show notes
    assert problem is not None
    assert "the file is not the one the skill was learned on" in problem


def test_the_two_calls_for_a_robot_of_ones_own_go_on_as_learn_does(tmp_path: Path) -> None:
    """docs/learning.md: run_state_of makes the state to keep, skill_from_learner(run=) stores it, and
    learner_from_run_state goes on: two roll-outs, a save and a load, and one more give the skill of
    three at once."""
    import copy

    from takeapart.control.explorer import CompliantExplorer, ExplorerConfig
    from takeapart.experiments.disassembly_learning import (
        greedy_length,
        learner_from_run_state,
        run_state_of,
        shortest_path_length,
    )
    from takeapart.learning.hierarchical import HierarchicalLearner
    from takeapart.skill import skill_from_learner
    from takeapart.tasks import load_task
    from takeapart.worlds.pointmass import PointMassRobot, bulb_slot

    task = load_task("bulb")

    def robot_and_explorer() -> tuple[PointMassRobot, CompliantExplorer]:
        robot = PointMassRobot(bulb_slot())
        return robot, CompliantExplorer(robot, task.task.search, ExplorerConfig(), np.random.default_rng(0))

    def learn(learner: Any, episodes: int, before: Any = None) -> tuple[list[Any], list[int], list[int]]:
        stats = [] if before is None else list(before.roll_outs)
        lengths = [] if before is None else list(before.greedy_path_lengths)
        shortest = [] if before is None else list(before.shortest_path_lengths)
        for st in learner.learn(episodes):
            stats.append(st)
            lengths.append(greedy_length(learner))
            shortest.append(shortest_path_length(learner.graph))
        return stats, lengths, shortest

    def skill_of(
        learner: Any, explorer: Any, robot: Any, made: tuple[list[Any], list[int], list[int]]
    ) -> Skill:
        state = run_state_of(learner, explorer, robot.noise_rng, *made)
        return skill_from_learner(task, learner, explorer=ExplorerConfig(), run=state)

    robot, explorer = robot_and_explorer()
    learner = HierarchicalLearner(explorer, task.learning, np.random.default_rng(1))
    whole = skill_of(learner, explorer, robot, learn(learner, 3))
    robot, explorer = robot_and_explorer()
    learner = HierarchicalLearner(explorer, task.learning, np.random.default_rng(1))
    saved = load_skill(save_skill(skill_of(learner, explorer, robot, learn(learner, 2)), tmp_path))
    assert saved.learning["episodes"] == 2  # the roll-outs that ran, not the task's default of 6
    robot, explorer = robot_and_explorer()
    graph, q = copy.deepcopy(saved.graph), copy.deepcopy(saved.q)
    learner = learner_from_run_state(explorer, task.learning, graph, q, saved.run, noise_rng=robot.noise_rng)
    gone_on = skill_of(learner, explorer, robot, learn(learner, 1, saved.run))
    assert skill_bytes(gone_on) == skill_bytes(whole)
