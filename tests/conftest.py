"""Fixtures shared by the test packages."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from takeapart.tasks import task_path


@pytest.fixture
def maze_task_on(tmp_path: Path) -> Callable[[str, str], Path]:
    """``maze_task_on(name, layout)``: the bundled maze task, every setting kept, on another layout.

    Writes ``tmp_path/NAME.txt`` (the layout) and ``tmp_path/NAME.toml`` (the task, its ``layout`` key
    pointing at it) and returns the task file's path.
    """

    def write(name: str, layout: str) -> Path:
        bundled = task_path("maze").read_text()
        assert 'layout = "paper"' in bundled
        (tmp_path / f"{name}.txt").write_text(layout)
        task = tmp_path / f"{name}.toml"
        task.write_text(bundled.replace('layout = "paper"', f'layout = "{name}.txt"'))
        return task

    return write
