"""Running the repository's scripts (examples/, benchmarks/) as a user does, for their tests."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_script(script: str, *args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """Run ``script`` (a path from the repository's root, e.g. ``examples/loop_planning.py``) with this
    Python; its exit status and output, for the test to judge."""
    return subprocess.run(
        [sys.executable, str(ROOT / script), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def assert_usage_error(script: str, args: list[str], message: str) -> None:
    """``script`` refuses ``args`` as argparse does: exit status 2, no traceback, ``message`` in the
    last line of stderr."""
    proc = run_script(script, *args, timeout=120)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    assert message in proc.stderr.splitlines()[-1]
