"""The learning experiment on the point-mass analogue of the bulb (fast, no MuJoCo)."""

from __future__ import annotations

import pytest

from takeapart.errors import InputError
from takeapart.experiments.disassembly_learning import learn_task, summary_from_results
from takeapart.experiments.learning_plots import plot_learning_curve, plot_state_graph
from takeapart.tasks import task_from_dict

BULB = {"task": {"scene": "bulb", "search": ["z", "rz"]}, "learning": {"max_actions": 30}}


@pytest.fixture(scope="module")
def results():
    return learn_task(task_from_dict(BULB), runs=2, episodes=3, seed=4, jobs=1, world="pointmass")


def test_runs_learn_the_two_step_disassembly(results) -> None:
    for r in results.runs:
        assert r.success
        assert r.statement == ""
        assert r.greedy_path_length == 2 == r.shortest_path_length
        assert 1 <= r.greedy_optimal_after <= 3
        assert r.state_kinds["start"] == 1
        assert r.state_kinds["decision"] == 1
        assert r.state_kinds["target"] == 1
        assert r.state_kinds["penalty"] <= 1
        assert r.actions[-1] == 2
        assert 0 < r.peak_force < 40.0
        assert r.sim_time > 0
        assert r.wall_time > 0
    assert results.runs[0].skill is not None
    assert results.runs[1].skill is None


def test_summary_has_the_issue_keys(results) -> None:
    s = summary_from_results(results)
    for key in (
        "task",
        "runs",
        "episodes",
        "seed",
        "actions_mean",
        "actions_std",
        "states",
        "state_kinds",
        "success",
        "greedy_path_length",
        "greedy_optimal_after",
        "peak_force_N",
        "sim_time_s",
        "wall_time_s",
    ):
        assert key in s
    assert len(s["actions_mean"]) == 3
    assert len(s["states"]) == 2
    # and their values are the runs' (issue 5): mean and std over runs of each roll-out's actions
    runs = results.runs
    for e in range(3):
        column = [r.actions[e] for r in runs]
        mean = sum(column) / len(runs)
        assert s["actions_mean"][e] == pytest.approx(mean)
        assert s["actions_std"][e] == pytest.approx((sum((a - mean) ** 2 for a in column) / len(runs)) ** 0.5)
    assert s["actions"] == [list(r.actions) for r in runs]
    assert s["states"] == [sum(r.state_kinds.values()) for r in runs]
    assert s["state_kinds"] == [r.state_kinds for r in runs]
    assert s["success"] == [r.reached[-1] for r in runs]
    assert s["greedy_path_length"] == [r.greedy_path_length for r in runs]
    assert s["greedy_optimal_after"] == [r.greedy_optimal_after for r in runs]
    assert s["peak_force_N"] == pytest.approx([r.peak_force for r in runs], abs=1e-4)
    assert s["sim_time_s"] == pytest.approx([r.sim_time for r in runs], abs=1e-3)
    assert (s["runs"], s["episodes"], s["seed"], s["task"]) == (2, 3, 4, results.task)


def test_same_seed_same_result() -> None:
    task = task_from_dict(BULB)
    a = learn_task(task, runs=1, episodes=2, seed=11, world="pointmass")
    b = learn_task(task, runs=1, episodes=2, seed=11, world="pointmass")
    assert a.runs[0].actions == b.runs[0].actions
    assert a.runs[0].sim_time == b.runs[0].sim_time
    other = learn_task(task, runs=1, episodes=2, seed=12, world="pointmass")  # the seed is used
    assert other.runs[0].sim_time != a.runs[0].sim_time


def test_a_search_that_cannot_free_the_part_says_so() -> None:
    task = task_from_dict({**BULB, "task": {"scene": "bulb", "search": ["x", "y"]}})
    r = learn_task(task, runs=1, episodes=2, seed=0, world="pointmass").runs[0]
    assert not r.success
    assert "no admissible direction at the start" in r.statement
    assert "x y" in r.statement


def test_a_search_whose_every_way_ends_in_a_dead_end_stops_and_says_so() -> None:
    # The bulb turned only about z: the turn reaches the junction's far side, a dead end, and back; the
    # lift out is not searched. With the default max_actions (10 000) each roll-out once shuttled
    # between the start and the dead end to the end (about 14 h on the simulated Panda, for a maze
    # searched in z alone); now a roll-out stops once nothing is left to explore.
    task = task_from_dict({"task": {"scene": "bulb", "search": ["rz"]}})
    assert task.learning.max_actions == 10_000
    r = learn_task(task, runs=1, episodes=3, seed=0, world="pointmass").runs[0]
    assert not r.success
    assert "was not reached: every way found in the searched DOFs was explored" in r.statement
    assert r.actions[0] < 20
    assert r.actions[1:] == (0, 0)


def test_plots_draw(results) -> None:
    assert plot_learning_curve(results).axes
    assert plot_state_graph(results).axes


def test_the_point_mass_free_space_goes_on_where_the_view_grows_to_a_state(results) -> None:
    """The open half-space above the casing is drawn to the view's edge, also where the view grew to
    keep the target in it: the target lies in the drawn free space (it was cut at the view's first
    edge, 15.5 mm up, and the target at 21 mm stood on white)."""
    from matplotlib.patches import Rectangle

    ax = plot_state_graph(results).axes[0]
    boxes = [p for p in ax.patches if isinstance(p, Rectangle)]
    (_, _, (u, v)) = next(s for s in results.runs[0].states if s[1] == "target")
    assert v < ax.get_ylim()[1]
    assert any(
        b.get_x() <= u <= b.get_x() + b.get_width() and b.get_y() <= v <= b.get_y() + b.get_height()
        for b in boxes
    )


def test_the_learning_curve_marks_roll_outs_that_did_not_reach_the_target(results) -> None:
    """A roll-out that stopped with nothing left to explore took 0 actions and did not reach the
    target: drawn as a plain point it read as a run that had learned at once."""
    task = task_from_dict({"task": {"scene": "bulb", "search": ["rz"]}})
    stuck = learn_task(task, runs=2, episodes=3, seed=0, world="pointmass")
    assert [r.actions[1:] for r in stuck.runs] == [(0, 0), (0, 0)]
    texts = [t.get_text() for t in plot_learning_curve(stuck).axes[0].texts]
    assert texts == ["0/2", "0/2", "0/2"]
    assert not plot_learning_curve(results).axes[0].texts  # every roll-out reached it


def test_bad_arguments() -> None:
    with pytest.raises(InputError, match="runs"):
        learn_task(task_from_dict(BULB), runs=0, episodes=1, seed=0, world="pointmass")
    with pytest.raises(InputError, match="world"):
        learn_task(task_from_dict(BULB), runs=1, episodes=1, seed=0, world="moon")


def test_parallel_runs_report_every_roll_out_and_match_serial_ones(results) -> None:
    """With jobs > 1 the workers' roll-outs reach ``on_episode`` here (the progress bar), and the runs
    are those of the serial fixture, seed for seed."""
    seen = []
    parallel = learn_task(
        task_from_dict(BULB),
        runs=2,
        episodes=3,
        seed=4,
        jobs=2,
        world="pointmass",
        on_episode=lambda i, st: seen.append((i, st.actions)),
    )
    assert sorted(i for i, _ in seen) == [0, 0, 1, 1, 2, 2]
    assert sorted(a for _, a in seen) == sorted(a for r in results.runs for a in r.actions)
    assert [r.actions for r in parallel.runs] == [r.actions for r in results.runs]
    assert [r.sim_time for r in parallel.runs] == [r.sim_time for r in results.runs]
    assert parallel.runs[0].sim_time != parallel.runs[1].sim_time  # each run has its own stream


def test_greedy_optimal_after_is_the_first_time_and_stable_after_the_last_stretch(monkeypatch) -> None:
    """``greedy_optimal_after``: the first roll-out after which the greedy path is shortest (issue 5);
    ``greedy_stable_after``: the first from which it stays so; -1 when the final greedy path is lost."""
    import takeapart.experiments.disassembly_learning as dl

    task = task_from_dict(BULB)

    def run_with(lengths: list[int]) -> dl.RunResult:
        calls = []  # after each roll-out, then once more for the final greedy path

        def scripted(learner: object) -> int:
            calls.append(1)
            return lengths[min(len(calls), len(lengths)) - 1]

        monkeypatch.setattr(dl, "greedy_length", scripted)
        monkeypatch.setattr(dl, "shortest_path_length", lambda graph: 2)
        return dl.learn_run(task, index=0, episodes=len(lengths), seed=4, world="pointmass")

    lost = run_with([2, -1, -1])
    assert (lost.greedy_optimal_after, lost.greedy_stable_after) == (1, -1)
    assert lost.greedy_path_lengths == (2, -1, -1)
    regained = run_with([2, 3, 2])
    assert (regained.greedy_optimal_after, regained.greedy_stable_after) == (1, 3)
    late = run_with([-1, 2, 2])
    assert (late.greedy_optimal_after, late.greedy_stable_after) == (2, 2)
    assert dl.optimal_roll_outs([2, 2, 2], [3, 2, 2]) == (2, 2)  # a shortcut found later counts


def test_the_skill_records_the_episodes_and_seed_that_ran(results) -> None:
    learning = results.runs[0].skill.learning
    assert learning["episodes"] == 3  # not the task file's default of 6
    assert learning["seed"] == 4
    assert summary_from_results(results)["greedy_path_lengths"] == [
        list(r.greedy_path_lengths) for r in results.runs
    ]


def test_a_maze_task_s_start_cell_is_every_run_s_start_on_either_world() -> None:
    # The point mass once ignored [scene] start_cell (the layout's first corridor cell instead), while
    # the skill and the summary claimed nothing or the task's cell.
    task = task_from_dict(
        {
            "task": {"scene": "maze", "search": ["x", "y"]},
            "scene": {"start_cell": [4, 4]},
            "learning": {"max_actions": 4},
        }
    )
    results = learn_task(task, runs=2, episodes=1, seed=0, jobs=1, world="pointmass")
    assert [r.start for r in results.runs] == [(4.0, 4.0), (4.0, 4.0)]
    skill = results.runs[0].skill
    assert skill is not None
    pitch = task.scene.cell_size
    x, y = skill.graph.states[0].place.position[:2]
    assert (x, y) == pytest.approx((4 * pitch, -4 * pitch), abs=1e-3)
    assert summary_from_results(results)["start"] == [[4.0, 4.0], [4.0, 4.0]]


def test_a_scene_without_a_point_mass_analogue_is_refused_by_name(monkeypatch: pytest.MonkeyPatch) -> None:
    # A scene added by a user (extending.md) was built as if it were the maze, and failed on the
    # maze's missing layout with an AttributeError.
    import dataclasses

    from takeapart import scenes
    from takeapart.experiments.disassembly_learning import build_robot

    monkeypatch.setattr(scenes, "_REGISTRY", dict(scenes._REGISTRY))
    scenes.register_scene("peg", dataclasses.replace(scenes.scene_kind("bulb"), pointmass=None))
    peg = task_from_dict({"task": {"scene": "peg", "search": ["z"]}})
    with pytest.raises(InputError, match="scene 'peg' has no point-mass analogue"):
        build_robot(peg, "pointmass", start_cell=None, seed=0)


def test_probes_stopped_by_the_safety_limits_are_named_not_called_a_part_that_cannot_move() -> None:
    # With a 0.5 N force limit every probe at the start is stopped by the limit: the part can move,
    # but each way counts as blocked. The statement said "the part cannot move there".
    task = task_from_dict({**BULB, "task": {**BULB["task"], "force_limit": 0.5}})
    r = learn_task(task, runs=1, episodes=1, seed=0, world="pointmass").runs[0]
    assert not r.success
    assert r.statement.startswith(
        "no admissible direction at the start in the searched DOFs (z rz): 8 of its 8 probes reached the "
        "safety limits (0.5 N, 5 N·m) and count as blocked"
    )


def test_a_start_with_only_some_probes_stopped_by_the_limits_says_both() -> None:
    # All probes stopped: the limits are the cause. Some: the part cannot move, and the stops are named.
    from types import SimpleNamespace

    from takeapart.experiments.disassembly_learning import _statement

    task = task_from_dict(BULB)
    graph = SimpleNamespace(states=[SimpleNamespace(actions=[])])
    start = "no admissible direction at the start in the searched DOFs (z rz): "
    cannot = "the part cannot move there, so this search cannot take it apart"
    for stops, expected in (
        ((8, 8), start + "8 of its 8 probes reached the safety limits (40 N, 5 N·m) and count as blocked; "),
        ((1, 8), start + cannot + " (1 of its 8 probes reached the safety limits and count as blocked)"),
        ((0, 8), start + cannot),
    ):
        learner = SimpleNamespace(graph=graph, lower=SimpleNamespace(start_limit_stops=stops))
        text = _statement(task, learner, [])  # type: ignore[arg-type]
        assert text.startswith(expected)
        assert (text == expected) == (stops[0] < stops[1])
