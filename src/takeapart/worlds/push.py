"""An external push on the part, the same on every simulated robot: a half sine of force at the TCP.

:meth:`takeapart.worlds.sim.panda.PandaRobot.push` and :meth:`takeapart.worlds.pointmass.PointMassRobot.push`
schedule one; each robot applies :meth:`Push.force_at` on its own dynamics, and its wrist sensor reads it
as it reads contact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Push:
    """A push scheduled on a robot's clock: ``peak · sin(π s)``, ``s = (t − start) / duration`` in [0, 1)."""

    start: float
    """[s] robot time at which the push begins."""
    duration: float
    """[s] of the push."""
    peak: FloatArray
    """(3,) the peak force [N], object-frame axes."""

    @classmethod
    def schedule(cls, force: npt.ArrayLike, *, now: float, delay: float, duration: float) -> Push:
        """The push of peak ``force`` from ``delay`` seconds after ``now``, lasting ``duration`` seconds.

        Raises:
            ValueError: the force is not three finite numbers, ``delay`` < 0 or ``duration`` ≤ 0.
        """
        peak = np.array(force, dtype=float)
        if peak.shape != (3,) or not np.isfinite(peak).all():
            raise ValueError(f"push force = {force!r}: expected three finite numbers [N]")
        if not (math.isfinite(delay) and delay >= 0.0) or not (math.isfinite(duration) and duration > 0.0):
            raise ValueError(
                f"push delay = {delay}, duration = {duration}: expected delay ≥ 0 and duration > 0 [s]"
            )
        return cls(now + delay, duration, peak)

    def force_at(self, time: float) -> FloatArray | None:
        """The force at robot time ``time``: zeros before the start, None once the push is over."""
        s = (time - self.start) / self.duration
        if s >= 1.0:
            return None
        if s < 0.0:
            return np.zeros(3)
        return self.peak * math.sin(math.pi * s)
