"""Start a command that a test will interrupt as a user's Ctrl-C would."""

from __future__ import annotations

import signal
import subprocess
from typing import Any


def _sigint_as_at_a_terminal() -> None:
    # A shell starts a background job with SIGINT ignored, and an ignored signal stays ignored across
    # exec: Python then installs no KeyboardInterrupt handler and the command never sees the Ctrl-C
    # (the suite, launched with '&', once saw both interrupt tests run to completion with status 0).
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def interruptible(command: list[str], **kwargs: Any) -> subprocess.Popen[str]:
    """``subprocess.Popen(command, text=True, **kwargs)`` with SIGINT handled as at a terminal."""
    return subprocess.Popen(command, text=True, preexec_fn=_sigint_as_at_a_terminal, **kwargs)
