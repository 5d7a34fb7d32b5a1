"""Atomic writes: a failed write leaves the old file untouched and no temporary file behind."""

from __future__ import annotations

from pathlib import Path
from typing import IO

import pytest

from takeapart.io import write_atomic, write_json_atomic


def test_failed_write_keeps_the_old_file(tmp_path: Path) -> None:
    target = tmp_path / "summary.json"
    write_json_atomic(target, {"a": 1})
    before = target.read_bytes()

    def broken(fh: IO[bytes]) -> None:
        fh.write(b'{"half": ')
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        write_atomic(target, broken)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]


def test_nan_is_refused_before_anything_is_written(tmp_path: Path) -> None:
    target = tmp_path / "s.json"
    with pytest.raises(ValueError, match="Out of range float"):
        write_json_atomic(target, {"x": float("nan")})
    assert not target.exists()


def test_written_files_get_the_usual_permissions(tmp_path: Path) -> None:
    import os

    mask = os.umask(0o022)
    try:
        target = write_json_atomic(tmp_path / "s.json", {"x": 1})
    finally:
        os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o644
