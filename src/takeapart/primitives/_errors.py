"""The error the signal layer raises on bad input.

``primitives`` imports nothing of the project but itself (architecture.md), so it cannot raise
``takeapart.errors.InputError``; it raises :class:`PrimitiveInputError`, a :class:`ValueError`, and the
project relates the two in ``takeapart.errors``.
"""

from __future__ import annotations


class PrimitiveInputError(ValueError):
    """An argument of a primitive is malformed; the message names the argument and what was expected."""
