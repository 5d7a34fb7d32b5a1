"""Smoke test: the speed benchmark runs with a tiny budget and ends with one JSON object."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

BENCHMARK = Path(__file__).resolve().parents[2] / "benchmarks" / "primitives_speed.py"


def test_speed_benchmark_prints_a_table_then_json() -> None:
    out = subprocess.run(
        [sys.executable, str(BENCHMARK), "--steps", "200", "--repeats", "1"],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    ).stdout.strip()
    lines = out.splitlines()
    assert lines[0].startswith("what")
    figures = json.loads(lines[-1])
    assert figures["n_kernels"] == 100
    for key in ("fit_10s_1kHz_ms", "dmp_step_us", "dmp_plus_stack_us", "direction_filter_us"):
        assert figures[key] > 0.0
