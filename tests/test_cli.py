"""The command line's face: help, version, and one-line errors with exit status 2 (naming the file, key
or option and the value) for bad task files, options and outputs, before any work is done."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from cli_errors import one_line_error
from fresh_imports import imported_after
from takeapart.cli import main


def test_help_lists_commands(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert "COMMAND" in capsys.readouterr().out


def test_python_dash_m_takeapart_is_the_command() -> None:
    from takeapart import __version__

    proc = subprocess.run(
        [sys.executable, "-m", "takeapart", "--version"], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"takeapart {__version__}"


def test_unknown_command_is_one_line_exit_2() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "takeapart", "no-such-command"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ("learning = 5", "[learning] must be a table, got int"),
        ("[learning]\nepisode = 3", "[learning] unknown key 'episode'; expected one of: alpha, episodes,"),
        ("[task]\nforce_limit = inf", "[task] force_limit = inf: expected a finite number"),
        ("[task]\nforce_limit = nan", "[task] force_limit = nan: expected a finite number"),
        ("[task]\ntorque_limit = -1.0", "[task] torque_limit = -1.0: expected a finite positive number"),
        ('seed = 3\n[task]\nscene = "bulb"', "key 'seed' is outside any table; expected it under one of"),
        ('scene = "maze"\n[task]\nsearch = ["x", "y"]', "[scene] must be a table, got str (a key written"),
        ("[[scene]]\nfriction = 0.3", "[scene] must be a table, got list"),
        (
            "[task]\nforce_limit = 2e3",
            "[task] force_limit = 2000.0: expected a finite positive number, at most 1000 [N]",
        ),
        ("[scene]\nlock_angle_deg = nan", "[scene] lock_angle_deg = nan: expected a finite number"),
        ("[scene]\nbulb_radius = inf", "[scene] bulb_radius = inf: expected a finite number"),
        (
            "[scene]\nbulb_radius = 0.5",
            "[scene] bulb_radius = 0.5: expected at most 0.035 m (the Panda's hand",
        ),
        (
            "[scene]\nwall_thickness = 1e300\npins = 1",
            "[scene] wall_thickness = 1e+300: expected at most 0.02 m",
        ),
        (
            '[task]\nscene = "maze"\n[scene]\nlayout = "a\\u0000b"',
            "[scene] layout = 'a\\x00b': expected text without a NUL character",
        ),
        ("[scene]\ninsert_depth = inf", "[scene] insert_depth = inf: expected a finite number"),
        # the key given is named, not pin_radius, which was left at its default
        ("[scene]\nbulb_radius = 1e-300", "[scene] bulb_radius = 1e-300: expected more than twice"),
        # integers beyond the floats: an OverflowError's traceback, or (max_actions) a skill written that
        # its reader refuses
        (
            "[explorer]\nmax_bends = 1" + "0" * 400,
            "[explorer] max_bends = 100000000000... (401 digits): expected an integer within ±(2**64 - 1)",
        ),
        ("[scene]\npins = " + str(2**64), "[scene] pins = 18446744073709551616: expected an integer within"),
        ("[learning]\nmax_actions = 1" + "0" * 400, "[learning] max_actions = 100000000000... (401 digits)"),
        ("[scene]\nfriction = 1" + "0" * 400, "[scene] friction = 100000000000... (401 digits): expected a"),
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
        ("[learning]\nepisodes = 100000000", "[learning] episodes = 100000000: expected from 1 to 10000"),
        ("[learning]\nalpha = 2", "[learning] alpha = 2.0: expected a number in (0, 1]"),
        ("[learning]\nmax_failures = 0", "[learning] max_failures = 0: expected an integer >= 1"),
        (
            "[assembly]\nforce_limit = 10.0",
            "[assembly] force_limit: expected in [task] (the safety limits hold for learning and assembly",
        ),
        ("[assembly]\nsettle = 1.0", "[assembly] unknown key 'settle'; expected one of: angle_tolerance"),
        ("[assembly]\nsettle_time = 1e6", "[assembly] settle_time = 1000000.0: expected at most 10 s"),
        ("[assembly]\ntime_factor = 1e9", "[assembly] time_factor = 1000000000.0: expected at most 100"),
        ("[assembly]\nmax_retries = -1", "[assembly] max_retries = -1: expected from 0 to 100"),
        ("[assembly]\nmax_retries = 1000000", "[assembly] max_retries = 1000000: expected from 0 to 100"),
        ("[assembly]\nforce_tolerance = inf", "[assembly] force_tolerance = inf: expected a finite number"),
        ("[ilc]\ngain = 2.0", "[ilc] gain = 2.0: expected 0 < gain ≤ 1"),
        ("[ilc]\nsamples = 1000000000", "[ilc] samples = 1000000000: expected from 18 to 10000"),
        ("[ilc]\norder = 50", "[ilc] order = 50: expected from 1 to 8"),
        ("[ilc]\nmax_offset = 1.0", "[ilc] max_offset = 1.0: expected at most 0.02 m"),
        ("[ilc]\nmax_rotation_deg = 90", "[ilc] max_rotation_deg = 90.0: expected at most 45"),
        ("[ilc]\nforce_deadband = nan", "[ilc] force_deadband = nan: expected a finite number"),
        ("[ilc]\ncutoff = 1e-10", "[ilc] cutoff = 1e-10: expected 0.001 ≤ cutoff < 1"),
        (
            "[assembly]\ntorque_tolerance = 1e-300",
            "[assembly] torque_tolerance = 1e-300: expected at least 0.001",
        ),
        ("[assembly]\nslowdown_gain = 1e9", "[assembly] slowdown_gain = 1000000000.0: expected at most 100"),
        ("[assembly]\nretry_slowdown = 0.01", "[assembly] retry_slowdown = 0.01: expected at least 0.1"),
        (
            "[assembly]\nslowdown_release_nu = 0.5",
            "[assembly] slowdown_release_nu = 0.5: expected at least slowdown_nu (0.8) and below 1",
        ),
        (
            "[assembly]\nslowdown_release_nu = 1.0",
            "[assembly] slowdown_release_nu = 1.0: expected at least slowdown_nu (0.8) and below 1",
        ),
        # the ν ordering names both values (it said "expected 0 < backoff_nu < slowdown_nu ≤ 1", naming
        # neither, and slowdown_nu = 1 passed it to be told slowdown_release_nu must be ≥ 1 and below 1)
        (
            "[assembly]\nslowdown_nu = 0.2",
            "[assembly] backoff_nu = 0.25, slowdown_nu = 0.2: expected 0 < backoff_nu < slowdown_nu < 1",
        ),
        ("[assembly]\nslowdown_nu = 1", "[assembly] backoff_nu = 0.25, slowdown_nu = 1: expected 0 <"),
        ("[assembly]\nbackoff_nu = 0.9", "[assembly] backoff_nu = 0.9, slowdown_nu = 0.8: expected 0 <"),
        ("ilc = 3", "[ilc] must be a table, got int"),
    ],
    ids=lambda v: v.split("\n")[-1] if "\n" in v or "=" in v else None,
)
def test_bad_task_files_are_one_line_naming_file_key_and_value(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, expected: str
) -> None:
    task = tmp_path / "bad.toml"
    task.write_text(content + "\n")
    out = tmp_path / "out"
    line = one_line_error(capsys, "learn", str(task), "--world", "pointmass", "--out", str(out))
    assert line == f"takeapart learn: error: {task}: " + line.split(f"{task}: ", 1)[1]
    assert expected in line
    assert not out.exists()


def test_a_task_file_nested_too_deeply_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    task = tmp_path / "deep.toml"
    task.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    line = one_line_error(capsys, "learn", str(task), "--world", "pointmass", "--out", str(tmp_path / "o"))
    assert (
        line == f"takeapart learn: error: {task}: not a task file (nested too deeply); expected TOML tables"
    )


def test_a_typo_in_learning_lists_the_run_keys_too(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    task = tmp_path / "typo.toml"
    task.write_text("[learning]\nepisode = 3\n")
    line = one_line_error(capsys, "learn", str(task), "--world", "pointmass", "--out", str(tmp_path / "o"))
    keys = line.split("expected one of: ", 1)[1].split(", ")
    assert {"episodes", "seed", "alpha", "max_actions"} <= set(keys)


def test_a_folder_given_as_the_task_says_so(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    line = one_line_error(
        capsys, "learn", str(tmp_path), "--world", "pointmass", "--out", str(tmp_path / "o")
    )
    assert f"{tmp_path}: is a folder; expected a TOML task file" in line


def test_a_pipe_given_as_the_task_is_not_a_regular_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import os

    pipe = tmp_path / "task.toml"
    os.mkfifo(pipe)
    line = one_line_error(capsys, "learn", str(pipe), "--world", "pointmass", "--out", str(tmp_path / "o"))
    assert f"{pipe}: not a regular file; expected a TOML task file" in line  # it said "no such task file"


def test_a_task_file_whose_name_is_not_utf8_is_refused_before_any_work(tmp_path: Path) -> None:
    import os

    task = tmp_path / os.fsdecode(b"\xff.toml")  # its stem named the task: the figures' titles crashed
    task.write_text("")
    out = tmp_path / "o"
    proc = subprocess.run(
        [sys.executable, "-m", "takeapart", "learn", str(task), "--world", "pointmass", "--out", str(out)],
        capture_output=True,
        check=False,
    )
    err = proc.stderr.decode("utf-8")
    assert proc.returncode == 2, err
    assert err.count("\n") == 1
    assert "Traceback" not in err
    assert f"{tmp_path}/\\xff.toml: its name is not UTF-8 text (it names the task)" in err
    assert not out.exists()


@pytest.mark.parametrize(
    ("command", "out", "expected"),
    [
        ("learn", "file", "exists and is not a folder"),
        ("learn", "summary-dir", "summary.json is a folder"),
        ("learn", "/proc/takeapart-out", "cannot create files in /proc"),
        ("demo", "file", "exists and is not a folder"),
        ("demo", "learn-file", "learn-file/learn exists and is not a folder"),
        ("demo", "skill-dir", "skill-dir/learn/skill.json is a folder"),
        ("demo", "frame-dir", "frame-dir/frames/assembly_0.png is a folder"),  # found after the work
        ("demo", "/proc/takeapart-out", "cannot create files in /proc"),
    ],
)
def test_an_unwritable_out_is_refused_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str, out: str, expected: str
) -> None:
    if out == "file":
        (tmp_path / "file").write_text("keep")
    elif out == "summary-dir":
        (tmp_path / out / "summary.json").mkdir(parents=True)
    elif out == "learn-file":
        (tmp_path / out).mkdir()
        (tmp_path / out / "learn").write_text("keep")
    elif out == "skill-dir":
        (tmp_path / out / "learn" / "skill.json").mkdir(parents=True)
    elif out == "frame-dir":
        (tmp_path / out / "frames" / "assembly_0.png").mkdir(parents=True)
    target = out if out.startswith("/") else str(tmp_path / out)
    if target.startswith("/proc") and not Path("/proc/self").is_dir():
        pytest.skip("needs the Linux /proc file system")
    args = ["bulb", "--world", "pointmass"] if command == "learn" else ["--task", "bulb"]
    line = one_line_error(capsys, command, *args, "--out", target)
    assert f"--out {target}: " in line
    assert expected in line
    if out == "file":
        assert (tmp_path / "file").read_text() == "keep"


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["learn", "bulb", "--runs", "1000000000"], "--runs 1000000000: expected at most 10000"),
        (["learn", "bulb", "--runs", "2", "--jobs", "100000"], "--jobs 100000: expected at most 256"),
        (["learn", "bulb", "--episodes", "100000"], "--episodes 100000: expected at most 10000"),
        (["demo", "--episodes", "10001"], "--episodes 10001: expected at most 10000"),
        (["demo", "--trials", "10001"], "--trials 10001: expected at most 10000"),
        (["demo", "--ilc-cycles", "1001"], "--ilc-cycles 1001: expected at most 1000"),
        (["demo", "--frames", "101"], "--frames 101: expected at most 100"),
        (["demo", "--trials", "-1"], "--trials -1: expected a non-negative integer"),
        (["demo", "--ilc-cycles", "-2"], "--ilc-cycles -2: expected a non-negative integer"),
        (["demo", "--frames", "0"], "--frames 0: expected at least 1"),
        (["demo", "--episodes", "0"], "--episodes 0: expected at least 1"),
        (["demo", "--seed", "-1"], "--seed -1: expected a non-negative integer"),
        (["demo", "--seed", str(2**64)], f"--seed {2**64}: expected at most 2**64 - 1"),
        (["learn", "bulb", "--seed", str(10**310)], "--seed 100000000000... (311 digits): expected at most"),
        (["maze", "--seed", str(2**64)], f"--seed {2**64}: expected at most 2**64 - 1"),
        (["demo", "--offset", "-1,0,0,0"], "--offset '-1,0,0,0': expected DX, DY, DZ within ±0.01 m"),
        (["demo", "--offset", "-.5,0,0,0"], "--offset '-.5,0,0,0': expected DX, DY, DZ within ±0.01 m"),
        (["demo", "--offset", "1,0,0,0"], "--offset '1,0,0,0': expected DX, DY, DZ within ±0.01 m"),
        (["demo", "--offset", "0,0,0,11"], "RZ_DEG within ±10°"),
        (
            ["render", "bulb", "--width", "20000", "--height", "20000"],
            "--width 20000: expected between 16 and 4096",
        ),
        (["render", "bulb", "--height", "8"], "--height 8: expected between 16 and 4096"),
    ],
)
def test_bad_options_name_the_option_and_its_value(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], expected: str
) -> None:
    out = tmp_path / ("x.png" if argv[0] == "render" else "out")
    line = one_line_error(capsys, *argv, "--out", str(out))
    assert expected in line
    assert not out.exists()


@pytest.mark.parametrize("name", ["picture.jpg", "picture.txt", "picture"])
def test_render_refuses_an_out_that_is_not_a_png(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    target = tmp_path / name
    line = one_line_error(capsys, "render", "bulb", "--out", str(target))
    assert line == f"takeapart render: error: --out {target}: expected a .png file (the picture is a PNG)"
    assert not target.exists()


@pytest.mark.parametrize("out", ["folder", "/proc/x.png"])
def test_render_refuses_an_out_it_cannot_write(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], out: str
) -> None:
    if out.startswith("/proc") and not Path("/proc/self").is_dir():
        pytest.skip("needs the Linux /proc file system")
    target = str(tmp_path) if out == "folder" else out
    line = one_line_error(capsys, "render", "bulb", "--out", target)
    assert f"--out {target}: " in line
    assert ("it is a folder" if out == "folder" else "cannot create files in /proc") in line


def test_a_file_system_error_at_writing_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """An output that goes bad after the up-front check (a full disk, a folder made meanwhile)."""
    from takeapart.commands import render
    from takeapart.io import write_text_atomic

    (tmp_path / "x.png").mkdir()

    def run(args: object) -> int:
        write_text_atomic(tmp_path / "x.png", "late")
        return 0

    monkeypatch.setattr(render, "run", run)
    line = one_line_error(capsys, "render", "bulb", "--out", "unused.png")
    assert line.startswith(f"takeapart render: error: could not write {tmp_path / 'x.png'}: ")


def test_other_os_errors_and_memory_errors_are_one_line(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from takeapart.commands import render

    def denied(args: object) -> int:
        raise PermissionError(13, "Permission denied", "/some/file")

    monkeypatch.setattr(render, "run", denied)
    line = one_line_error(capsys, "render", "bulb", "--out", "x.png")
    assert line == "takeapart render: error: /some/file: Permission denied"

    def huge(args: object) -> int:
        raise MemoryError

    monkeypatch.setattr(render, "run", huge)
    assert "out of memory" in one_line_error(capsys, "render", "bulb", "--out", "x.png")


def test_an_unknown_rendering_backend_is_one_line(tmp_path: Path) -> None:
    # MuJoCo raises a RuntimeError as it is imported (a traceback, exit 1, before)
    import os

    env = {**os.environ, "MUJOCO_GL": "foo"}
    command = [sys.executable, "-m", "takeapart", "render", "bulb", "--out", str(tmp_path / "x.png")]
    proc = subprocess.run(command, capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [
        "takeapart render: error: invalid value for environment variable MUJOCO_GL: foo; "
        "expected egl (the default here), osmesa, glx or glfw (on Linux), or disable for the commands "
        "that draw nothing"
    ]
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize(
    ("argv", "argument"),
    [
        (["maze", "--out", ""], "--out"),
        (["maze", "--layout", " "], "--layout"),
        (["learn", ""], "TASK"),
        (["learn", "bulb", "--out", ""], "--out"),
        (["assemble", ""], "SKILL"),
        (["assemble", "runs/learn", "--out", ""], "--out"),
        (["demo", "--out", ""], "--out"),
        (["demo", "--task", ""], "--task"),
        (["render", "bulb", "--out", ""], "--out"),
    ],
)
def test_an_empty_path_is_refused_not_read_as_the_current_folder(
    capsys: pytest.CaptureFixture[str], argv: list[str], argument: str
) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert f"argument {argument}: " in err
    assert "expected a file or folder name, not an empty string" in err


def test_the_command_line_starts_without_the_heavy_libraries() -> None:
    # `takeapart --help` and every usage error must not wait for scipy, MuJoCo or matplotlib (scipy.signal
    # alone took ~1 s when the primitives imported it at the top).
    statements = "from takeapart.cli import build_parser; build_parser()"
    assert imported_after(statements, ("scipy", "mujoco", "matplotlib", "joblib")) == []


def test_the_entry_point_imports_no_numerics_before_it_can_catch_a_ctrl_c() -> None:
    # The console script runs `from takeapart.cli import main` before main's handlers exist: a Ctrl-C in
    # numpy's import (~0.1 s) gave Python's traceback. The import is now light; the rest is in main.
    assert imported_after("import takeapart.cli", ("numpy", "takeapart.commands")) == []


def test_a_ctrl_c_while_the_libraries_import_is_one_line(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import takeapart.cli

    def interrupted() -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(takeapart.cli, "build_parser", interrupted)
    assert main(["--help"]) == 130
    assert capsys.readouterr().err == "takeapart: interrupted\n"
    # A command named (not imported yet) is named, as it is when the interrupt comes while it runs.
    assert main(["learn", "bulb"]) == 130
    assert capsys.readouterr().err == "takeapart learn: interrupted\n"
    assert main(["nosuch"]) == 130
    assert capsys.readouterr().err == "takeapart: interrupted\n"


def test_an_unknown_option_names_the_command_it_was_given_to(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["maze", "--bogus", "1"])
    assert exc.value.code == 2
    assert capsys.readouterr().err == "takeapart maze: error: unrecognized arguments: --bogus 1\n"


def test_a_negative_offset_is_taken_as_the_offsets_value_not_as_an_option() -> None:
    from takeapart.cli import _joined_offsets

    assert _joined_offsets(["demo", "--offset", "-0.5,0,0,0"]) == ["demo", "--offset=-0.5,0,0,0"]
    assert _joined_offsets(["demo", "--offset", "-.5,0,0,0"]) == ["demo", "--offset=-.5,0,0,0"]
    assert _joined_offsets(["demo", "--offset", "--out"]) == ["demo", "--offset", "--out"]  # argparse says
    assert _joined_offsets(["assemble", "--", "--offset", "-1"]) == ["assemble", "--", "--offset", "-1"]


def test_a_list_option_before_the_positional_is_named_as_what_took_it(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """``assemble --perturb grasp=0.001 SKILL``: --perturb takes SKILL too, and the error says so."""

    def usage_error(*argv: str) -> str:
        with pytest.raises(SystemExit) as exc:
            main(list(argv))
        assert exc.value.code == 2
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1, lines
        return lines[0]

    assert usage_error("assemble", "--perturb", "grasp=0.001", "runs/bulb").endswith(
        "the following arguments are required: SKILL (--perturb took 'runs/bulb': give it before --perturb)"
    )
    assert usage_error("assemble").endswith("required: SKILL")  # no --perturb, no hint
    assert usage_error("assemble", "--perturb", "grasp=0.001").endswith("required: SKILL")  # nothing taken


def test_a_skill_file_given_for_a_task_file_is_named_as_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    wrong = tmp_path / "skill.json"
    wrong.write_text('{"format": "takeapart-skill"}\n')
    line = one_line_error(capsys, "learn", str(wrong), "--world", "pointmass", "--out", str(tmp_path / "o"))
    assert line.startswith(
        f"takeapart learn: error: {wrong}: not valid TOML (a skill file? expected a TOML task file): "
    )
