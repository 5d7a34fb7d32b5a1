"""The project's exceptions: one root, a few subclasses (style.md §5).

Every error meant for a user names the file, key or argument and what was expected. The command line
turns any :class:`TakeapartError` into one line on stderr and exit status 2, without a traceback.
Input errors also derive from :class:`ValueError`, so library users may catch either.
"""

from __future__ import annotations

from takeapart.primitives._errors import PrimitiveInputError


class TakeapartError(Exception):
    """Root of every error the project raises on purpose."""


class InputError(TakeapartError, ValueError):
    """An argument, file or value is not what was expected (the message says which and why)."""


class LayoutError(InputError):
    """A maze layout file is malformed (the message names file, line and column)."""


class ConfigError(InputError):
    """A task file (TOML) has an unknown key or an impossible value (the message names file and key)."""


class SkillFileError(InputError):
    """A skill file is missing, truncated, corrupt, of a newer version or of another task."""


USER_ERRORS: tuple[type[Exception], ...] = (TakeapartError, PrimitiveInputError)
"""What the command line reports as one line and exit status 2. The primitives layer imports nothing of
the project, so its input error (a ``ValueError`` naming the argument) is not a ``TakeapartError``."""

__all__ = [
    "USER_ERRORS",
    "ConfigError",
    "InputError",
    "LayoutError",
    "PrimitiveInputError",
    "SkillFileError",
    "TakeapartError",
]
