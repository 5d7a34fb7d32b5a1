"""What a fresh interpreter has imported after running a few statements: for tests that keep heavy
libraries out of a path (the command line's start, building a scene)."""

from __future__ import annotations

import subprocess
import sys


def imported_after(statements: str, modules: tuple[str, ...]) -> list[str]:
    """Run ``statements`` in a new Python process; return those of ``modules`` it has imported."""
    code = f"import sys\n{statements}\nprint(' '.join(m for m in {modules!r} if m in sys.modules))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return proc.stdout.split()
