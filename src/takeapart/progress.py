"""Progress of long runs on stderr: a tqdm bar on a terminal, plain lines anywhere else.

A bar redrawn with carriage returns is unreadable in a log file or a CI log, and tqdm draws nothing when
stderr is not a terminal; so there a run reports one line per tenth of its work instead, e.g.
``learn: 3/6 roll-outs (50 %), 41 s: 2 actions, out``.
"""

from __future__ import annotations

import sys
import time
from types import TracebackType
from typing import Any

__all__ = ["Progress"]


class Progress:
    """Progress of ``total`` units of work on stderr, with tqdm's ``update``, ``set_postfix_str`` and
    ``close``; a context manager.

    On a terminal a tqdm bar; elsewhere one line each time another ``1/lines`` of the work is done and at
    the end; nothing if not ``enabled``.

    Args:
        total: units of work.
        desc: what is being done (the first word of the bar or line).
        unit: the unit, singular (``"run"``; lines say ``runs``).
        enabled: False shows nothing.
        lines: lines over a whole run, at most, when stderr is not a terminal.
    """

    def __init__(self, total: int, desc: str, unit: str, *, enabled: bool = True, lines: int = 10) -> None:
        self.total, self.desc, self.unit, self.lines = total, desc, unit, lines
        self.n = 0
        self._bar: Any = None
        self._as_lines = enabled and not sys.stderr.isatty()
        if enabled and not self._as_lines:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=desc, unit=unit, file=sys.stderr)
        self._postfix = ""
        self._shown = 0  # how many of the ``lines`` milestones were reported
        self._t0 = time.perf_counter()

    def update(self, n: int = 1) -> None:
        """``n`` more units done."""
        self.n += n
        if self._bar is not None:
            self._bar.update(n)
        if not self._as_lines:
            return
        milestone = self.lines if self.n >= self.total else self.n * self.lines // max(self.total, 1)
        if milestone > self._shown:
            self._shown = milestone
            self._write()

    def set_postfix_str(self, s: str = "") -> None:
        """A note on the latest unit, shown after the count (e.g. ``2 actions, out``)."""
        self._postfix = s
        if self._bar is not None:
            self._bar.set_postfix_str(s)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def _write(self) -> None:
        percent = 100 * self.n // max(self.total, 1)
        elapsed = time.perf_counter() - self._t0
        line = f"{self.desc}: {self.n}/{self.total} {self.unit}s ({percent} %), {elapsed:.0f} s"
        if self._postfix:
            line += f": {self._postfix}"
        print(line, file=sys.stderr, flush=True)
