"""The benchmarks refuse an impossible option with a usage error, and the quick ones print a table whose
figures their last line, one JSON object, repeats."""

from __future__ import annotations

import json

import pytest

from scripts import assert_usage_error, run_script


@pytest.mark.parametrize(
    ("script", "args", "message"),
    [
        ("assembly_speed.py", ["--jobs", "1"], "--jobs 1: expected at least 2"),
        ("film_speed.py", ["--repeats", "0"], "--repeats 0: expected at least 1"),
        ("learning_speed.py", ["--maze-episodes", "0"], "--maze-episodes 0: expected at least 1"),
        ("primitives_speed.py", ["--steps", "0"], "--steps 0: expected at least 1"),
        ("sim_speed.py", ["--seconds", "0"], "--seconds 0.0: expected at least one control period"),
    ],
)
def test_an_impossible_option_is_a_usage_error_not_a_traceback(
    script: str, args: list[str], message: str
) -> None:
    assert_usage_error(f"benchmarks/{script}", args, message)


def test_sim_speed_replays_the_loops_very_motion_with_bare_mj_step() -> None:
    proc = run_script("benchmarks/sim_speed.py", "--seconds", "0.2", "--repeats", "1")
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.strip().splitlines()
    figures = json.loads(lines[-1])
    assert figures["steps"] == 200
    assert figures["same_motion"] is True
    assert "the same motion: True" in proc.stdout
