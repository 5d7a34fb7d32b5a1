"""One module per ``takeapart`` subcommand (see :mod:`takeapart.cli`).

A command module defines ``add_parser(subparsers) -> None``, which adds its parser and sets
``run=<function(args) -> int>`` with ``set_defaults``, and keeps imports of heavy modules inside ``run``
so that ``takeapart --help`` stays fast.
"""

from __future__ import annotations

from collections.abc import Mapping


def require_at_least(minimum: int, options: Mapping[str, int | None]) -> None:
    """Refuse an option value below ``minimum`` (None: not given) with one line naming it."""
    from takeapart.errors import InputError

    expected = "a non-negative integer" if minimum == 0 else f"at least {minimum}"
    for option, value in options.items():
        if value is not None and value < minimum:
            raise InputError(f"{option} {value}: expected {expected}")
