"""The examples run, do what their docstrings say, and refuse an impossible option with a usage error."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from scripts import assert_usage_error, run_script

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_your_own_robot_learns_saves_and_assembles_through_the_robot_seam(tmp_path: Path) -> None:
    args = ["--episodes", "2", "--ilc-cycles", "1", "--out", str(tmp_path)]
    proc = run_script("examples/your_own_robot.py", *args, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    figures = json.loads(proc.stdout.strip().splitlines()[-1])
    assert figures["greedy_path_length"] == 2  # start -> junction -> out
    assert figures["states"] >= 3  # start, decision, target (the point mass may miss the dead end)
    assert len(figures["actions_per_rollout"]) == 2
    assert len(figures["ilc_rms_force_error_N"]) == 2  # before ILC and after one cycle
    assert figures["assembled"] is True
    assert 0 < figures["peak_force_N"] < 40  # in contact, under the bulb task's safety limit
    assert (tmp_path / "skill.json").is_file()
    # the arm was reset once, to begin; the second roll-out began by running the first one back
    assert (figures["resets_while_learning"], figures["returns_along_the_path"]) == (1, 1)


def test_loop_diagnosis_sorts_every_run_into_one_class() -> None:
    proc = run_script("examples/loop_diagnosis.py", "--runs", "3")
    assert proc.returncode == 0, proc.stderr[-2000:]
    figures = json.loads(proc.stdout.strip().splitlines()[-1])
    assert len(figures["shapes"]) == 4
    for counts in figures["shapes"].values():
        assert sum(counts.values()) == 3 * 8  # runs x maze seeds, each run in exactly one class
    assert sum(figures["total"].values()) == 4 * 3 * 8


def test_the_turned_casing_config_changes_only_the_keys_it_gives() -> None:
    from takeapart.tasks import load_task

    config = load_task(EXAMPLES / "turned_casing.toml")
    assert config.ilc == {"max_rotation_deg": 8.0}
    assert config.assembly == {}


def test_your_own_scene_is_registered_and_the_peg_comes_out_of_its_bore() -> None:
    proc = run_script("examples/your_own_scene.py", "--episodes", "2", "--seed", "0")
    assert proc.returncode == 0, proc.stderr[-2000:]
    figures = json.loads(proc.stdout.strip().splitlines()[-1])
    # a straight bore has two key states: the start (inserted) and the target (out), one edge apart
    assert figures["states"] == 2
    assert figures["state_kinds"] == {"start": 1, "decision": 0, "penalty": 0, "target": 1}
    assert figures["greedy_path_length"] == 1
    assert figures["reached"] == [True, True]
    assert figures["success"] is True
    (_, start), (_, target) = figures["states_xz_mm"]
    assert start == [0.0, 0.0]
    # the target is where the peg is out of the 18 mm bore (its tip left the block at 17.5 mm of lift),
    # straight above the start, not a place inside the bore
    assert 17.5 < target[1] <= figures["true_target_lift_mm"] + 2.0
    assert abs(target[0]) < 1.0
    assert 0 < figures["peak_force_N"] < 40  # under the task's safety limit
    assert figures["sim_time_s"] > 0


def test_your_own_scenes_parameters_refuse_bad_values_by_name(monkeypatch: pytest.MonkeyPatch) -> None:
    spec = importlib.util.spec_from_file_location("your_own_scene", EXAMPLES / "your_own_scene.py")
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)  # the dataclasses look their module up
    spec.loader.exec_module(module)
    params = module.PegSceneParams
    for kwargs, message in (
        ({"depth": 0.002}, "depth = 0.002: expected a bore between"),
        ({"clearance": 0.0}, "clearance = 0.0: expected a positive radial gap"),
        ({"peg_radius": float("nan")}, "peg_radius = nan: expected"),
        ({"offset": (0.0, 0.0, 0.02, 0.0)}, "expected perturbations within 10 mm"),
        ({"depth": "deep"}, "depth = 'deep': expected"),
    ):
        with pytest.raises(ValueError, match=message):
            params(**kwargs)


def test_loop_planning_gives_each_maze_a_fraction_per_method_with_its_settings() -> None:
    proc = run_script("examples/loop_planning.py", "--runs", "2", "--sweeps", "1", "--smdp")
    assert proc.returncode == 0, proc.stderr[-2000:]
    figures = json.loads(proc.stdout.strip().splitlines()[-1])["loop_planning"]
    assert (figures["sweeps"], figures["smdp"], figures["initial_q"], figures["runs"]) == (1, True, 0.0, 2)
    rows = figures["greedy_optimal_fraction_at_episode_5"]
    assert [r["maze"] for r in rows][:2] == ["paper", "4x4-1loops-east"]
    assert len(rows) == 9  # the paper maze, four with loops, four perfect
    for r in rows:
        assert r["hrl"] in (0.0, 0.5, 1.0)
        assert r["sarsa"] in (0.0, 0.5, 1.0)


def test_maze_state_counts_counts_every_run_once_per_variant() -> None:
    proc = run_script("examples/maze_state_counts.py", "--runs-per-start", "1", "--random-runs", "3")
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = json.loads(proc.stdout.strip().splitlines()[-1])["maze_state_counts"]
    assert [r["variant"] for r in rows] == [
        "way back (default)",
        "way back last",
        "no way back",
        "start passed",
    ] * 2
    assert [r["runs"] for r in rows] == [20] * 4 + [3] * 4  # the 20 starts of learn maze, then random ones
    for r in rows:
        assert sum(r["states"].values()) == pytest.approx(1.0, abs=0.01)
        assert r["fraction_4_to_7"] + r["fraction_8_to_9"] <= 1.0 + 1e-9
    proc = run_script("examples/maze_state_counts.py", "--per-cell", "--runs-per-start", "1")
    assert proc.returncode == 0, proc.stderr[-2000:]
    per_cell = json.loads(proc.stdout.strip().splitlines()[-1])["fraction_4_to_7_per_start_cell"]
    assert len(per_cell) == 31  # the paper maze's start cells
    assert set(per_cell.values()) <= {0.0, 1.0}


@pytest.mark.parametrize(
    ("script", "args", "message"),
    [
        ("loop_diagnosis.py", ["--runs", "0"], "--runs 0: expected at least 1"),
        ("loop_diagnosis.py", ["--epsilon", "2"], "epsilon = 2.0: expected a number in [0, 1]"),
        ("loop_planning.py", ["--sweeps", "-1"], "--sweeps -1: expected at least 0"),
        ("maze_state_counts.py", ["--random-runs", "0"], "--random-runs 0: expected at least 1"),
        ("your_own_robot.py", ["--episodes", "0"], "--episodes 0: expected at least 1"),
        ("your_own_scene.py", ["--seed", "-1"], "--seed -1: expected at least 0"),
    ],
)
def test_an_impossible_option_is_a_usage_error_not_a_traceback(
    script: str, args: list[str], message: str
) -> None:
    assert_usage_error(f"examples/{script}", args, message)
