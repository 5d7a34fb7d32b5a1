"""What every command test checks of a refused input: exit status 2 and one line on stderr, no traceback."""

from __future__ import annotations

from pathlib import Path

import pytest

from takeapart.cli import main


def one_line_error(capsys: pytest.CaptureFixture[str], *argv: str | Path) -> str:
    """Run ``takeapart ARGV`` in-process; assert exit status 2 and one line on stderr; return the line."""
    status = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert status == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]
