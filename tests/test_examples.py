"""The example of using the library on an arm of one's own runs, and does what its docstring says."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_your_own_robot_learns_saves_and_assembles_through_the_robot_seam(tmp_path: Path) -> None:
    script = EXAMPLES / "your_own_robot.py"
    args = ["--episodes", "2", "--ilc-cycles", "1", "--out", str(tmp_path)]
    proc = subprocess.run(
        [sys.executable, str(script), *args], capture_output=True, text=True, timeout=900, check=False
    )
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
    script = EXAMPLES / "loop_diagnosis.py"
    proc = subprocess.run(
        [sys.executable, str(script), "--runs", "3"], capture_output=True, text=True, timeout=300, check=False
    )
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
