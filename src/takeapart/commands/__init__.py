"""One module per ``takeapart`` subcommand (see :mod:`takeapart.cli`).

A command module defines ``add_parser(subparsers) -> None``, which adds its parser and sets
``run=<function(args) -> int>`` with ``set_defaults``, and keeps imports of heavy modules inside ``run``
so that ``takeapart --help`` stays fast.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from takeapart.config import MAX_SEED as MAX_SEED  # also bounds a task file's seed
from takeapart.tasks import MAX_EPISODES as MAX_EPISODES  # also bounds a task file's [learning] episodes

MAX_TRIALS = 10_000
"""Most assembly --trials of ``assemble`` and ``demo``."""
MAX_ILC_CYCLES = 1_000
"""Most --ilc-cycles (the ILC converges within a handful)."""
MAX_FRAMES = 100
"""Most rendered --frames of each motion in the demo's report."""
MAX_JOBS = 256
"""Most --jobs (parallel processes) of ``learn`` and ``assemble``."""


def counted(n: int, noun: str) -> str:
    """``n`` and ``noun``, plural unless one: "1 run", "4 runs"."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


def path_text(text: str) -> str:
    """argparse ``type`` of an argument that names a file or folder: refuses the empty string, which
    ``Path`` would silently read as the current folder."""
    import argparse

    if not text.strip():
        raise argparse.ArgumentTypeError(f"{text!r}: expected a file or folder name, not an empty string")
    return text


def path_of(text: str) -> Path:
    """argparse ``type`` of a path argument: :func:`path_text` as a ``Path``."""
    return Path(path_text(text))


def default_jobs(tasks: int) -> int:
    """--jobs when not given: one process per independent task (run, trial), at most the CPU cores."""
    import os

    return max(1, min(tasks, os.cpu_count() or 1))


def require_at_least(minimum: int, options: Mapping[str, int | None]) -> None:
    """Refuse an option value below ``minimum`` (None: not given) with one line naming it."""
    from takeapart.errors import InputError

    expected = "a non-negative integer" if minimum == 0 else f"at least {minimum}"
    for option, value in options.items():
        if value is not None and value < minimum:
            raise InputError(f"{option} {value}: expected {expected}")


def require_at_most(options: Mapping[str, tuple[int | None, int]]) -> None:
    """Refuse an option value above its bound (``{option: (value, most)}``; None: not given) with one
    line naming it. The bounds are far beyond any experiment: they catch a typo before hours of work."""
    from takeapart.config import MAX_SEED, shortened
    from takeapart.errors import InputError

    for option, (value, most) in options.items():
        if value is not None and value > most:
            bound = "2**64 - 1" if most == MAX_SEED else str(most)
            raise InputError(f"{option} {shortened(value)}: expected at most {bound}")
