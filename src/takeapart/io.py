"""Atomic file writing: nothing already written is ever left half-overwritten.

Every file the project writes (skills, summaries, figures, reports) goes through these helpers: the
content is written to a temporary file in the same folder, flushed to disk, then renamed over the
destination (``os.replace`` is atomic on POSIX and Windows). A destination that cannot be written
raises :class:`WriteError` (an ``OSError`` naming the destination, not the temporary file).

A command's results are several files (a summary, its pictures, a skill) that belong together;
:func:`write_files_atomic` writes them as one: every content is on disk in its temporary file before
the first rename, and a rename that fails undoes the ones before it, so a failure while writing (a full
disk, a refused NaN, a picture that cannot be drawn, a destination that cannot be replaced) leaves every
earlier file as it was, not a new summary beside an old skill.

A command checks its output folder with :func:`check_writable_dir` (or its output file with
:func:`check_writable_file`) before it computes anything, so that a bad ``--out`` fails at once.
"""

from __future__ import annotations

import errno
import io
import json
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from takeapart.errors import InputError


class WriteError(OSError):
    """A file could not be written: ``filename`` is the destination, ``strerror`` the reason."""

    def __str__(self) -> str:
        return f"could not write {self.filename}: {self.strerror}"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _mode_of(dest: Path) -> int:
    """The permission bits a new ``dest`` gets: those of the file there now, else 0666 less the umask."""
    try:
        st = dest.stat()
    except OSError:
        return 0o666 & ~_umask()
    return stat.S_IMODE(st.st_mode) if stat.S_ISREG(st.st_mode) else 0o666 & ~_umask()


def _sync_folder(folder: Path) -> None:
    """Flush the folder's entry of the renamed file to disk too (POSIX), so the rename survives a crash."""
    if os.name != "posix":
        return
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _as_write_error(exc: BaseException, dest: Path) -> BaseException:
    """An ``OSError`` as a :class:`WriteError` naming ``dest``; anything else unchanged."""
    if isinstance(exc, OSError) and not isinstance(exc, WriteError):
        return WriteError(exc.errno, exc.strerror or str(exc), str(dest))
    return exc


def _stage(dest: Path, writer: Callable[[IO[bytes]], None]) -> Path:
    """Write a temporary file beside ``dest`` with ``writer`` and flush it to disk; return its path.
    On failure nothing is left behind."""
    try:
        if dest.is_dir():
            raise IsADirectoryError(21, "it is a folder; expected a file", str(dest))
        dest.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    except OSError as exc:
        raise WriteError(exc.errno, exc.strerror or str(exc), str(dest)) from exc
    try:
        with os.fdopen(fd, "wb") as fh:  # owns fd from here: closed on any failure below
            # mkstemp makes 0600: give the file the permissions of the one it replaces (a skill file
            # made group-readable stays so), or the usual ones
            os.chmod(tmp, _mode_of(dest))
            writer(fh)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        raise _as_write_error(exc, dest) from exc
    return Path(tmp)


def _commit(tmp: Path, dest: Path, renamed: list[Path]) -> None:
    """Rename the staged ``tmp`` over ``dest`` (atomic) and flush the folder's entry; ``dest`` joins
    ``renamed`` as soon as it holds the new content (a failed flush after it must still undo it)."""
    try:
        os.replace(tmp, dest)
        renamed.append(dest)
        _sync_folder(dest.parent)
    except OSError as exc:
        raise WriteError(exc.errno, exc.strerror or str(exc), str(dest)) from exc


def _remove(dest: Path, renamed: list[Path]) -> None:
    """Remove ``dest`` (its content kept aside) and flush the folder's entry; it joins ``renamed``, so
    that an undo puts it back."""
    try:
        dest.unlink()
        renamed.append(dest)
        _sync_folder(dest.parent)
    except OSError as exc:
        raise WriteError(
            exc.errno, f"cannot remove its old content ({exc.strerror or exc})", str(dest)
        ) from exc


def write_atomic(path: str | os.PathLike[str], writer: Callable[[IO[bytes]], None]) -> Path:
    """Call ``writer`` on a temporary binary file beside ``path``, then rename it to ``path``; on any
    failure ``path`` keeps its old content (a failed folder sync after the rename undoes it, as in
    :func:`write_files_atomic`)."""
    dest = Path(path)
    _write_group([(dest, writer)])
    return dest


def write_files_atomic(files: Mapping[Path, bytes], *, remove: Iterable[Path] = ()) -> list[Path]:
    """Write several files that belong together, all or none: every content is staged (on disk, in
    temporary files) and every existing destination kept aside (a hard link, or a copy) before the
    first rename; the renames then go in the given order, and if one fails the destinations already
    renamed get their old content back (or are removed, if they are new) before the error is raised.
    ``remove``: files of an earlier result that no longer belong with these (those that are regular
    files; not links), removed after the renames as part of the group: kept aside like the others, and
    put back if any step fails.

    So a failure (a full disk, a destination that refuses to be replaced) leaves every destination as
    it was, not a new skill beside an old summary. Only a crash of the machine between two renames, or an
    undo that fails too, could leave some renamed; each file is whole either way, and an old content
    that could not be put back stays beside it (``.NAME.*.old``), never deleted.
    """
    gone = [
        p
        for p in dict.fromkeys(Path(r) for r in remove)  # each once, in order
        if p not in files and p.is_file() and not p.is_symlink()
    ]
    return _write_group([(dest, _bytes_writer(data)) for dest, data in files.items()], gone)


def _write_group(
    writers: list[tuple[Path, Callable[[IO[bytes]], None]]], remove: Sequence[Path] = ()
) -> list[Path]:
    """The all-or-none write of :func:`write_files_atomic`, each file's content written by its writer,
    and the files ``remove`` removed."""
    staged: list[tuple[Path, Path]] = []
    kept: dict[Path, Path] = {}  # destination -> its old content, kept aside
    renamed: list[Path] = []  # destinations holding new content, or removed (until undone)
    try:
        for dest, writer in writers:
            staged.append((_stage(dest, writer), dest))
        for dest in [d for _, d in staged] + list(remove):
            if dest.exists():
                kept[dest] = _keep_aside(dest)
        try:
            for tmp, dest in staged:
                _commit(tmp, dest, renamed)
            for dest in remove:
                _remove(dest, renamed)
        except BaseException:
            _undo(renamed, kept)
            raise
        renamed.clear()  # all written: the old contents can go
    finally:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
        for dest, old in kept.items():
            if dest not in renamed:  # never the old content of a file left holding the new one
                old.unlink(missing_ok=True)
    return [dest for _, dest in staged]


def _undo(renamed: list[Path], kept: dict[Path, Path]) -> None:
    """Put back the old content of every destination in ``renamed`` (remove the new ones), as far as it
    goes; each one put back leaves ``renamed``, so that only the old contents of the others are kept."""
    for dest in list(renamed):
        try:
            if dest in kept:
                os.replace(kept.pop(dest), dest)
            else:
                dest.unlink(missing_ok=True)
            renamed.remove(dest)
        except OSError:
            continue


def _keep_aside(dest: Path) -> Path:
    """A second name for ``dest``'s current content (a hard link; a copy where links are refused)."""
    fd, name = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".old", dir=dest.parent)
    os.close(fd)
    old = Path(name)
    try:
        old.unlink()
        try:
            os.link(dest, old)
        except OSError:
            shutil.copy2(dest, old)
    except OSError as exc:
        old.unlink(missing_ok=True)
        raise WriteError(exc.errno, exc.strerror or str(exc), str(dest)) from exc
    return old


def _bytes_writer(data: bytes) -> Callable[[IO[bytes]], None]:
    def writer(fh: IO[bytes]) -> None:
        fh.write(data)

    return writer


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    return write_atomic(path, _bytes_writer(data))


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return write_bytes_atomic(path, text.encode("utf-8"))


def json_bytes(obj: Any) -> bytes:
    """``obj`` as the project's results JSON: indented, key-sorted, UTF-8; NaN refused (ValueError)."""
    return (json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n").encode("utf-8")


def write_json_atomic(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as :func:`json_bytes` to ``path`` atomically."""
    return write_bytes_atomic(path, json_bytes(obj))


def figure_bytes(fig: Any, fmt: str = "png", **savefig_kwargs: Any) -> bytes:
    """A matplotlib figure rendered to ``fmt`` (``savefig`` into memory)."""
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, **savefig_kwargs)
    return buf.getvalue()


_TOO_LONG = "a name in it, or the whole path, is longer than the file system takes"


def _problem(check: Callable[[], str | None]) -> str | None:
    """``check()``, or :data:`_TOO_LONG` where a stat() in it meets a name the file system cannot hold."""
    try:
        return check()
    except OSError as exc:
        if exc.errno == errno.ENAMETOOLONG:
            return _TOO_LONG
        raise


def _unwritable(folder: Path) -> str | None:
    """Why no file can be written in ``folder`` (made first if need be), or None if one can."""
    if folder.exists() and not folder.is_dir():
        return f"{folder} exists and is not a folder"
    probe = folder
    while not probe.exists() and probe != probe.parent:
        if probe.is_symlink():  # a loop, or a link to nothing: mkdir would fail with "File exists"
            return f"{probe} is a symbolic link that leads nowhere"
        probe = probe.parent
    if not probe.is_dir():
        return f"{probe} is not a folder"
    try:
        fd, tmp = tempfile.mkstemp(prefix=".takeapart-write-test.", dir=probe)
    except OSError as exc:
        return f"cannot create files in {probe} ({exc.strerror or exc})"
    os.close(fd)
    os.unlink(tmp)
    return None


def check_writable_dir(
    path: str | os.PathLike[str],
    *,
    option: str = "--out",
    files: tuple[str, ...] = (),
    folders: tuple[str, ...] = (),
) -> Path:
    """Refuse, with an :class:`InputError` naming ``option`` and ``path``, an output folder that cannot
    be written: an existing file, a folder below a file, a folder (or the nearest existing ancestor of a
    folder still to be made) where no file can be created, or one where a name of ``files`` (what the
    command will write, relative to ``path``) is a folder or one of ``folders`` (the subfolders it will
    write into) is not. Creates nothing: a temporary file tests the writability and is removed at once.
    """
    folder = Path(path)
    problem = _problem(lambda: _unwritable(folder))
    if problem is None:
        problem = next(
            (f"{folder / n} exists and is not a folder" for n in folders if (folder / n).is_file()), None
        )
    if problem is None:
        problem = next((f"{folder / n} is a folder" for n in files if (folder / n).is_dir()), None)
    if problem is not None:
        raise InputError(f"{option} {folder}: {problem}; expected a folder the results can be written to")
    return folder


def check_writable_file(path: str | os.PathLike[str], *, option: str = "--out") -> Path:
    """Refuse, with an :class:`InputError` naming ``option`` and ``path``, an output file that cannot be
    written: an existing folder, or a file in a folder where none can be created. Creates nothing."""
    dest = Path(path)
    problem = _problem(lambda: "it is a folder" if dest.is_dir() else _unwritable(dest.parent))
    if problem is not None:
        raise InputError(f"{option} {dest}: {problem}; expected a file that can be written")
    return dest
