"""Atomic writes: a failed write leaves the old file untouched and no temporary file behind."""

from __future__ import annotations

import os
from pathlib import Path
from typing import IO

import pytest

from takeapart.errors import InputError
from takeapart.io import (
    WriteError,
    check_writable_dir,
    check_writable_file,
    json_bytes,
    write_atomic,
    write_files_atomic,
    write_json_atomic,
    write_text_atomic,
)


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


def test_a_rewritten_file_keeps_its_permissions(tmp_path: Path) -> None:
    """Writing over a file keeps the permissions its owner gave it (the new file replaced it with
    0666 less the umask, so a skill made group-writable or private lost that on the next save)."""
    import os

    target = write_json_atomic(tmp_path / "skill.json", {"x": 1})
    for mode in (0o600, 0o664, 0o444):
        target.chmod(mode)
        write_json_atomic(target, {"x": mode})
        assert target.stat().st_mode & 0o777 == mode
    target.chmod(0o640)
    write_files_atomic({target: b"{}", tmp_path / "new.json": b"{}"})
    assert target.stat().st_mode & 0o777 == 0o640
    mask = os.umask(0o022)
    try:
        target.unlink()
        write_json_atomic(target, {"x": 2})  # a new file again: the usual permissions
    finally:
        os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o644


def test_an_unwritable_destination_is_a_write_error_naming_it(tmp_path: Path) -> None:
    (tmp_path / "summary.json").mkdir()
    with pytest.raises(WriteError, match=r"could not write .*summary\.json: ") as exc:
        write_json_atomic(tmp_path / "summary.json", {"a": 1})
    assert exc.value.filename == str(tmp_path / "summary.json")
    assert isinstance(exc.value, OSError)
    (tmp_path / "file").write_text("keep")
    with pytest.raises(WriteError, match=r"could not write .*file/x\.json"):
        write_text_atomic(tmp_path / "file" / "x.json", "{}")
    assert (tmp_path / "file").read_text() == "keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "summary.json"]  # no temporary file left


@pytest.mark.parametrize(
    ("make", "out", "message"),
    [
        ("file", "out", "out exists and is not a folder"),
        ("file", "out/sub", "out is not a folder"),
        ("summary-dir", "out", "out/summary.json is a folder"),
    ],
)
def test_an_unwritable_output_folder_is_refused_naming_the_option(
    tmp_path: Path, make: str, out: str, message: str
) -> None:
    if make == "file":
        (tmp_path / "out").write_text("keep")
    else:
        (tmp_path / "out" / "summary.json").mkdir(parents=True)
    with pytest.raises(InputError, match=r"^--out .*out.*: .*" + message.replace(".", r"\.")):
        check_writable_dir(tmp_path / out, files=("summary.json",))


def test_the_output_folder_check_creates_nothing(tmp_path: Path) -> None:
    assert check_writable_dir(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert check_writable_dir(tmp_path, option="--report") == tmp_path
    assert check_writable_file(tmp_path / "new" / "x.png") == tmp_path / "new" / "x.png"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs the Linux /proc file system")
def test_a_read_only_place_is_refused() -> None:
    with pytest.raises(InputError, match=r"^--out /proc/takeapart-test: cannot create files in /proc"):
        check_writable_dir("/proc/takeapart-test")
    with pytest.raises(InputError, match=r"^--out /proc/x\.png: cannot create files in /proc"):
        check_writable_file("/proc/x.png")


def test_an_output_file_that_is_a_folder_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"^--out .*: it is a folder; expected a file"):
        check_writable_file(tmp_path)


def test_files_written_together_are_all_written(tmp_path: Path) -> None:
    a, b = tmp_path / "skill.json", tmp_path / "sub" / "summary.json"
    assert write_files_atomic({a: b"new skill", b: json_bytes({"x": 1})}) == [a, b]
    assert a.read_bytes() == b"new skill"
    assert b.read_text() == '{\n  "x": 1\n}\n'
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["skill.json", "sub", "summary.json"]


def test_a_file_that_no_longer_belongs_is_removed_with_the_group(tmp_path: Path) -> None:
    skill, film, other = tmp_path / "skill.json", tmp_path / "rollouts.gif", tmp_path / "mine.gif"
    skill.write_bytes(b"old skill")
    film.write_bytes(b"old film")
    other.write_bytes(b"mine")
    missing = tmp_path / "never.gif"
    link = tmp_path / "link.gif"
    link.symlink_to(other)
    assert write_files_atomic({skill: b"new skill"}, remove=(film, missing, film, link)) == [skill]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.gif", "mine.gif", "skill.json"]
    assert skill.read_bytes() == b"new skill"


def test_a_removal_that_fails_undoes_the_whole_group(tmp_path: Path, monkeypatch) -> None:
    """The old film cannot be removed (an immutable file): the new skill is undone too, so the folder
    never holds new results beside another run's film; and the other way round, a write that fails
    puts a removed file back."""
    skill, summary, film = tmp_path / "skill.json", tmp_path / "summary.json", tmp_path / "rollouts.gif"
    skill.write_bytes(b"old skill")
    film.write_bytes(b"old film")
    real_unlink = Path.unlink

    def unlink(self: Path, missing_ok: bool = False) -> None:
        if self == film:
            raise PermissionError(1, "Operation not permitted", str(self))
        real_unlink(self, missing_ok=missing_ok)

    monkeypatch.setattr(Path, "unlink", unlink)
    with pytest.raises(
        WriteError, match=r"rollouts\.gif: cannot remove its old content \(Operation not permitted\)"
    ):
        write_files_atomic({skill: b"new skill", summary: b"new summary"}, remove=(film,))
    monkeypatch.setattr(Path, "unlink", real_unlink)
    assert (skill.read_bytes(), film.read_bytes()) == (b"old skill", b"old film")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rollouts.gif", "skill.json"]
    # the removal done, the folder's flush fails: the film is put back, and the skill's old content
    import takeapart.io as io_module

    real_sync = io_module._sync_folder

    def sync(folder: Path) -> None:
        if not film.exists():
            raise OSError(5, "Input/output error", str(folder))
        real_sync(folder)

    monkeypatch.setattr(io_module, "_sync_folder", sync)
    with pytest.raises(WriteError, match=r"rollouts\.gif"):
        write_files_atomic({skill: b"new skill"}, remove=(film,))
    assert (skill.read_bytes(), film.read_bytes()) == (b"old skill", b"old film")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rollouts.gif", "skill.json"]


def test_a_group_that_cannot_all_be_written_leaves_every_file_as_it_was(tmp_path: Path) -> None:
    skill, summary, folder = tmp_path / "skill.json", tmp_path / "summary.json", tmp_path / "graph.png"
    skill.write_bytes(b"old skill")
    summary.write_bytes(b"old summary")
    folder.mkdir()  # a destination that cannot be written, after two that can
    with pytest.raises(WriteError, match=r"graph\.png"):
        write_files_atomic({skill: b"new skill", summary: b"new summary", folder: b"picture"})
    assert skill.read_bytes() == b"old skill"  # not a new skill beside an old picture
    assert summary.read_bytes() == b"old summary"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["graph.png", "skill.json", "summary.json"]


def _refuse_replacing(monkeypatch, *refused: tuple[Path, str]):  # type: ignore[no-untyped-def]
    """Make ``os.replace`` refuse (EPERM) to put a file whose name ends with SUFFIX over DEST, for each
    ``(DEST, SUFFIX)``; return the real ``os.replace``."""
    real = os.replace

    def replace(src, dst) -> None:  # type: ignore[no-untyped-def]
        if any(Path(dst) == dest and str(src).endswith(suffix) for dest, suffix in refused):
            raise PermissionError(1, "Operation not permitted", str(dst))
        real(src, dst)

    monkeypatch.setattr(os, "replace", replace)
    return real


def test_a_rename_that_fails_undoes_the_renames_before_it(tmp_path: Path, monkeypatch) -> None:
    """Everything staged, then the third destination refuses to be replaced (an immutable file, a
    share that changed under the command): the two already renamed get their old content back, a new
    one is removed, and nothing temporary is left."""
    skill, picture, summary = tmp_path / "skill.json", tmp_path / "new.png", tmp_path / "summary.json"
    skill.write_bytes(b"old skill")
    summary.write_bytes(b"old summary")
    real = _refuse_replacing(monkeypatch, (summary, ".tmp"))
    with pytest.raises(WriteError, match=r"summary\.json: Operation not permitted"):
        write_files_atomic({skill: b"new skill", picture: b"new picture", summary: b"new summary"})
    assert skill.read_bytes() == b"old skill"
    assert summary.read_bytes() == b"old summary"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["skill.json", "summary.json"]
    monkeypatch.setattr(os, "replace", real)
    write_files_atomic({skill: b"new skill", summary: b"new summary"})  # and the next write works
    assert (skill.read_bytes(), summary.read_bytes()) == (b"new skill", b"new summary")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["skill.json", "summary.json"]


def test_a_failed_sync_after_a_rename_undoes_that_rename_too(tmp_path: Path, monkeypatch) -> None:
    import takeapart.io as io_module

    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_bytes(b"old a")
    b.write_bytes(b"old b")
    calls = []

    def sync(folder: Path) -> None:
        calls.append(folder)
        if len(calls) == 2:  # b has been renamed into place when its folder fails to sync
            raise OSError(5, "Input/output error")

    monkeypatch.setattr(io_module, "_sync_folder", sync)
    with pytest.raises(WriteError, match=r"b\.json: Input/output error"):
        write_files_atomic({a: b"new a", b: b"new b"})
    assert (a.read_bytes(), b.read_bytes()) == (b"old a", b"old b")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.json"]


@pytest.mark.parametrize("existed", [True, False])
def test_a_single_file_whose_folder_fails_to_sync_keeps_its_old_content(
    tmp_path: Path, monkeypatch, existed: bool
) -> None:
    # write_atomic once raised "could not write" with the new content already in place
    import takeapart.io as io_module

    target = tmp_path / "skill.json"
    if existed:
        target.write_bytes(b"old")

    def sync(folder: Path) -> None:
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(io_module, "_sync_folder", sync)
    with pytest.raises(WriteError, match=r"skill\.json: Input/output error"):
        write_text_atomic(target, "new")
    assert (target.read_bytes() if existed else target.exists()) == (b"old" if existed else False)
    assert sorted(p.name for p in tmp_path.iterdir()) == (["skill.json"] if existed else [])


def test_an_undo_that_fails_keeps_the_old_content_aside_and_raises_the_first_error(
    tmp_path: Path, monkeypatch
) -> None:
    """The third rename fails, and so does putting back the first file's old content: the second is put
    back, the first keeps the new content but its old one stays beside it (never deleted)."""
    a, b, c = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "c.json"
    for f in (a, b, c):
        f.write_bytes(b"old " + f.stem.encode())
    _refuse_replacing(monkeypatch, (c, ".tmp"), (a, ".old"))  # the new c, then the undo of a
    with pytest.raises(WriteError, match=r"c\.json: Operation not permitted"):
        write_files_atomic({a: b"new a", b: b"new b", c: b"new c"})
    assert (b.read_bytes(), c.read_bytes()) == (b"old b", b"old c")
    assert a.read_bytes() == b"new a"
    (aside,) = tmp_path.glob(".a.json.*.old")
    assert aside.read_bytes() == b"old a"
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith(".")) == [
        "a.json",
        "b.json",
        "c.json",
    ]
    assert len(list(tmp_path.iterdir())) == 4  # nothing else left behind


def test_a_link_to_nowhere_or_a_name_too_long_is_refused_before_any_work(tmp_path: Path) -> None:
    """A symlink loop passed the check and failed after the work ("File exists"); a 300-byte name
    failed with a bare "File name too long", naming neither the option nor what was expected."""
    (tmp_path / "loop1").symlink_to(tmp_path / "loop2")
    (tmp_path / "loop2").symlink_to(tmp_path / "loop1")
    for out in (tmp_path / "loop1", tmp_path / "loop1" / "sub"):
        with pytest.raises(
            InputError, match=r"loop1 is a symbolic link that leads nowhere; expected a folder"
        ):
            check_writable_dir(out)
    too_long = "a name in it, or the whole path, is longer than the file system takes"
    with pytest.raises(InputError, match=rf"--out .*: {too_long}; expected a folder"):
        check_writable_dir(tmp_path / ("a" * 300))
    with pytest.raises(InputError, match=rf"--out .*: {too_long}; expected a folder"):
        check_writable_dir(tmp_path.joinpath(*["b" * 250] * 18))  # each name fits, the path does not
    with pytest.raises(InputError, match=rf"--out .*: {too_long}; expected a file that can be written"):
        check_writable_file(tmp_path / ("a" * 300 + ".png"))
    check_writable_dir(tmp_path / ("é" * 120))  # 240 bytes: a long name the file system takes
    assert sorted(p.name for p in tmp_path.iterdir()) == ["loop1", "loop2"]  # nothing made


def test_every_content_is_on_disk_before_its_rename_and_the_rename_after(tmp_path: Path, monkeypatch) -> None:
    """Each staged file is flushed to disk (fsync) before it is renamed over its destination, and the
    folder after the rename: without the first, a crash after the rename could leave an empty skill."""
    import stat

    import takeapart.io as io_module

    events: list[str] = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd: int) -> None:
        mode = os.fstat(fd).st_mode
        events.append("sync file" if stat.S_ISREG(mode) else "sync folder" if stat.S_ISDIR(mode) else "?")
        real_fsync(fd)

    def replace(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> None:
        events.append("rename")
        real_replace(src, dst)

    monkeypatch.setattr(io_module.os, "fsync", fsync)
    monkeypatch.setattr(io_module.os, "replace", replace)
    write_files_atomic({tmp_path / "a.json": b"a", tmp_path / "b.json": b"b"})
    assert events == ["sync file", "sync file", "rename", "sync folder", "rename", "sync folder"]
