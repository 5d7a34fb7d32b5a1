"""The command line's face: help, version, and one-line errors with exit status 2 (naming the file, key
or option and the value) for bad task files, options and outputs, before any work is done."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from takeapart.cli import main


def test_help_lists_commands(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert "COMMAND" in capsys.readouterr().out


def test_unknown_command_is_one_line_exit_2() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "takeapart.cli", "no-such-command"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def _one_line_error(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    """Run ``takeapart ARGV`` in-process; assert exit status 2 and one line on stderr; return the line."""
    status = main(list(argv))
    err = capsys.readouterr().err
    assert status == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ("learning = 5", "[learning] must be a table, got int"),
        ("[learning]\nepisode = 3", "[learning] unknown key 'episode'; expected one of: alpha, episodes,"),
        ("[task]\nforce_limit = inf", "[task] force_limit = inf: expected a finite number"),
        ("[task]\nforce_limit = nan", "[task] force_limit = nan: expected a finite number"),
        ("[task]\ntorque_limit = -1.0", "[task] torque_limit = -1.0: expected a finite positive number"),
        ("[scene]\nlock_angle_deg = nan", "[scene] lock_angle_deg = nan: expected a finite number"),
        ("[scene]\nbulb_radius = inf", "[scene] bulb_radius = inf: expected a finite number"),
        ("[scene]\ninsert_depth = inf", "[scene] insert_depth = inf: expected a finite number"),
        ("[scene]\ndead_end_angle_deg = nan", "[scene] dead_end_angle_deg = nan: expected a finite number"),
        ("[scene]\nforce_noise = nan", "[scene] force_noise = nan: expected a finite number"),
        ("[scene]\nforce_noise = inf", "[scene] force_noise = inf: expected a finite number"),
        ("[scene]\noffset = [0.001, 0, 0]", "[scene] offset = [0.001, 0, 0]: expected a list of 4 numbers"),
        (
            '[task]\nscene = "maze"\n[scene]\noffset = [nan, 0, 0, 0]',
            "[scene] offset = [nan, 0, 0, 0]: expected finite numbers",
        ),
        (
            '[task]\nscene = "maze"\n[scene]\nstart_cell = [1]',
            "[scene] start_cell = [1]: expected a list of 2 integers",
        ),
        ("[explorer]\nprobe_force = inf", "[explorer] probe_force = inf: expected a finite number"),
        ("[learning]\nalpha = nan", "[learning] alpha = nan: expected a finite number"),
    ],
    ids=lambda v: v.split("\n")[-1] if "\n" in v or "=" in v else None,
)
def test_bad_task_files_are_one_line_naming_file_key_and_value(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, expected: str
) -> None:
    task = tmp_path / "bad.toml"
    task.write_text(content + "\n")
    out = tmp_path / "out"
    line = _one_line_error(capsys, "learn", str(task), "--world", "pointmass", "--out", str(out))
    assert line == f"takeapart learn: error: {task}: " + line.split(f"{task}: ", 1)[1]
    assert expected in line
    assert not out.exists()


def test_a_typo_in_learning_lists_the_run_keys_too(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    task = tmp_path / "typo.toml"
    task.write_text("[learning]\nepisode = 3\n")
    line = _one_line_error(capsys, "learn", str(task), "--world", "pointmass", "--out", str(tmp_path / "o"))
    keys = line.split("expected one of: ", 1)[1].split(", ")
    assert {"episodes", "seed", "alpha", "max_actions"} <= set(keys)


def test_a_folder_given_as_the_task_says_so(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    line = _one_line_error(
        capsys, "learn", str(tmp_path), "--world", "pointmass", "--out", str(tmp_path / "o")
    )
    assert f"{tmp_path}: is a folder; expected a TOML task file" in line
