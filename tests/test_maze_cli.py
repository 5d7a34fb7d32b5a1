"""``takeapart maze`` end to end, in a subprocess, at a small budget (cleanrl-style smoke test)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest


def takeapart(*args: str | Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run(
        [sys.executable, "-m", "takeapart.cli", *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        check=False,
        timeout=300,
    )


def test_maze_command_writes_summary_and_pictures(tmp_path: Path) -> None:
    out = tmp_path / "maze"
    proc = takeapart("maze", "--runs", "4", "--episodes", "5", "--seed", "2", "--out", out)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert (summary["layout"], summary["runs"], summary["episodes"], summary["seed"]) == ("paper", 4, 5, 2)
    assert set(summary["methods"]) == {"sarsa", "hrl"}
    assert len(summary["methods"]["hrl"]["greedy_optimal_fraction"]) == 5
    for name in ("learning_curves.png", "maze.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "hrl" in proc.stdout
    assert "sarsa" in proc.stdout
    assert "cut: episodes stopped at max_actions = 10000" in proc.stdout

    again = takeapart("maze", "--runs", "4", "--episodes", "5", "--seed", "2", "--out", tmp_path / "again")
    assert again.returncode == 0, again.stderr
    assert (tmp_path / "again" / "summary.json").read_bytes() == (out / "summary.json").read_bytes()


def test_maze_command_with_a_layout_file_and_its_start(tmp_path: Path) -> None:
    layout = tmp_path / "small.txt"
    layout.write_text("#E####\n#....#\n##.#.#\n#S...#\n######\n", encoding="utf-8")
    out = tmp_path / "out"
    proc = takeapart(
        "maze", "--layout", layout, "--start", "S", "--runs", "2", "--episodes", "3", "--out", out
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["layout"] == str(layout)
    assert summary["start"] == "S"


@pytest.mark.parametrize(
    ("content", "args", "expected"),
    [
        (b"#E#\n#.\n", (), ":2:3: row of 2 characters"),
        (b"#E#\n#\x00#\n", (), ":2:2: binary data"),
        (b"#E#\n#.#\n", ("--start", "S"), ":1:1: no start 'S'"),
        (b"#E#\n#.#\n", ("--runs", "0"), "--runs 0: expected at least 1"),
        (b"#E#\n#.#\n", ("--episodes", "0"), "--episodes 0: expected at least 1"),
        (b"#E#\n#.#\n", ("--seed", "-1"), "--seed -1: expected a non-negative integer"),
        (b"#E#\n#.#\n", ("--runs", "1000000000"), "--runs 1000000000: expected at most 10000"),
        (b"#E#\n#.#\n", ("--episodes", "100000000000"), "--episodes 100000000000: expected at most 10000"),
    ],
    ids=["ragged", "binary", "no-S", "runs", "episodes", "seed", "huge-runs", "huge-episodes"],
)
def test_bad_input_is_one_line_and_exit_2(
    tmp_path: Path, content: bytes, args: tuple[str, ...], expected: str
) -> None:
    layout = tmp_path / "bad.txt"
    layout.write_bytes(content)
    proc = takeapart("maze", "--layout", layout, "--out", tmp_path / "out", *args)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert expected in lines[0]
    assert not (tmp_path / "out" / "summary.json").exists()


def test_missing_layout_file_is_one_line_and_exit_2(tmp_path: Path) -> None:
    proc = takeapart("maze", "--layout", tmp_path / "none.txt", "--out", tmp_path / "out")
    assert proc.returncode == 2
    expected = f"{tmp_path / 'none.txt'}: no such file; expected a maze layout file or 'paper'"
    assert proc.stderr.strip().splitlines() == [f"takeapart maze: error: {expected}"]


def test_a_file_name_with_a_newline_is_named_on_one_line(tmp_path: Path) -> None:
    layout = tmp_path / "two\nlines.txt"
    layout.write_bytes(b"#E#\n#\xff#\n")
    proc = takeapart("maze", "--layout", layout, "--out", tmp_path / "out")
    assert proc.returncode == 2
    [line] = proc.stderr.strip().splitlines()
    assert line.startswith(f"takeapart maze: error: {tmp_path}/two\\nlines.txt:2:2: ")


@pytest.mark.parametrize("out", ["file", "summary-dir", "/proc/takeapart-maze"])
def test_an_unwritable_out_is_refused_before_the_runs(tmp_path: Path, out: str) -> None:
    if out == "file":
        target = tmp_path / "file"
        target.write_text("keep")
        expected = "exists and is not a folder"
    elif out == "summary-dir":
        target = tmp_path / "out"
        (target / "summary.json").mkdir(parents=True)
        expected = f"{target / 'summary.json'} is a folder"
    else:
        if not Path("/proc/self").is_dir():
            pytest.skip("needs the Linux /proc file system")
        target = Path(out)
        expected = "cannot create files in /proc"
    proc = takeapart("maze", "--runs", "2", "--episodes", "2", "--out", target)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"takeapart maze: error: --out {target}: ")
    assert expected in lines[0]
    if out == "file":
        assert target.read_text() == "keep"


def test_a_single_episode_draws_without_warnings(tmp_path: Path) -> None:
    proc = takeapart("maze", "--runs", "2", "--episodes", "1", "--out", tmp_path)
    assert proc.returncode == 0, proc.stderr
    # stderr is a pipe here: the progress comes as lines, one per run of two, and nothing else (no warning)
    line = re.compile(r"maze: (\d)/2 runs \(\d+ %\), \d+ s")
    progress = [line.fullmatch(x) for x in proc.stderr.splitlines()]
    assert [m.group(1) if m else None for m in progress] == ["1", "2"], proc.stderr
    assert (tmp_path / "learning_curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_full_size_paper_experiment(tmp_path: Path) -> None:
    proc = takeapart("maze", "--out", tmp_path)  # 100 runs x 30 episodes, as in Fig. 3
    assert proc.returncode == 0, proc.stderr
    methods = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))["methods"]
    assert methods["hrl"]["greedy_optimal_fraction"][4] >= 0.95
    assert (
        methods["sarsa"]["greedy_optimal_fraction"][4] <= methods["hrl"]["greedy_optimal_fraction"][4] - 0.4
    )
    assert methods["hrl"]["states_max"] < methods["sarsa"]["states_max"]


def test_the_table_counts_the_episodes_cut_at_max_actions() -> None:
    from takeapart.commands.maze import format_table
    from takeapart.experiments.maze_learning import run_maze_experiment, summary_from_result
    from takeapart.learning.hierarchical import LearningConfig
    from takeapart.worlds.gridmaze import paper_layout

    config = LearningConfig(max_actions=15)
    summary = summary_from_result(
        run_maze_experiment(paper_layout(), runs=4, episodes=3, seed=0, config=config)
    )
    table = format_table(summary)
    assert "cut: episodes stopped at max_actions = 15 before the exit (of 12 per method)" in table
    rows = {line.split()[0]: line for line in table.splitlines() if line.split()[0] in ("sarsa", "hrl")}
    for method, row in rows.items():
        m = summary["methods"][method]
        n = m["capped_episodes"]
        assert f"  {n} ({n / 12:.1%})  " in row, row
        note = f"{method}: the {n} cut episodes ({m['capped_runs']} of 4 runs) hold"
        assert (note in table) == (n > 0)
    assert summary["methods"]["sarsa"]["capped_episodes"] > 0
