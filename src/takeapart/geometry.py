"""Poses: the one value type for where the part is (Eq. 1, s = (p, q)), shared by the explorer, the
scenes, the skill file and assembly. Conventions (method.md): SI units, the object frame, unit
quaternions scalar-first ``(w, x, y, z)``. Quaternion arithmetic lives in
:mod:`takeapart.primitives.quaternion`."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from takeapart.errors import InputError
from takeapart.primitives.quaternion import UNIT_NORM_TOLERANCE

MAX_PART_DISPLACEMENT = 0.01
"""[m] the largest displacement of a part the scenes take: an offset of the fixed part, a grasp error."""
MAX_PART_TURN_DEG = 10.0
"""[deg] the largest rotation of the fixed part about its axis the scenes take."""


@dataclass(frozen=True)
class Pose:
    """A TCP pose in the object frame (Eq. 1, s = (p, q)): the place of a key state, a scene's start or a
    pose to reset to. Plain floats, so that it hashes, compares and saves exactly; :meth:`of` takes arrays."""

    position: tuple[float, float, float]
    """p [m]."""
    quaternion: tuple[float, float, float, float]
    """q, unit, wxyz."""

    @classmethod
    def of(cls, position: npt.ArrayLike, quaternion: npt.ArrayLike) -> Pose:
        """From arrays: ``position`` (3,) [m], ``quaternion`` (4,) unit, wxyz.

        A quaternion within :data:`~takeapart.primitives.quaternion.UNIT_NORM_TOLERANCE` of unit norm
        (a measurement's drift) is normalised, as the primitives normalise theirs, so that the pose
        saves and loads back; one within 1e-9 is kept to the bit.

        Raises:
            InputError (a ValueError): another shape, a value that is not finite, or a quaternion whose
                norm is farther from 1.
        """
        pa = np.asarray(position, dtype=np.float64)
        qa = np.asarray(quaternion, dtype=np.float64)
        if pa.shape != (3,) or qa.shape != (4,):
            raise InputError(
                f"Pose: expected a position of shape (3,) and a quaternion of shape (4,), "
                f"got {pa.shape} and {qa.shape}"
            )
        p, q = pa.tolist(), qa.tolist()
        norm = math.hypot(*q) if all(math.isfinite(x) for x in q) else math.nan
        if not all(math.isfinite(x) for x in p) or not abs(norm - 1.0) <= UNIT_NORM_TOLERANCE:
            raise InputError(f"Pose {p} {q}: expected finite numbers and a unit quaternion (qw qx qy qz)")
        if abs(norm - 1.0) > 1e-9:
            q = [x / norm for x in q]
        return cls((p[0], p[1], p[2]), (q[0], q[1], q[2], q[3]))

    def distance(self, other: Pose) -> tuple[float, float]:
        """``(metres, degrees)`` between the two positions and the two orientations (either sign of q)."""
        dot = abs(sum(x * y for x, y in zip(self.quaternion, other.quaternion, strict=True)))
        return math.dist(self.position, other.position), math.degrees(2.0 * math.acos(min(1.0, dot)))

    def to_list(self) -> list[float]:
        """``[x, y, z, qw, qx, qy, qz]`` (plain data)."""
        return [*self.position, *self.quaternion]

    @classmethod
    def from_list(cls, values: Sequence[float]) -> Pose:
        """Inverse of :meth:`to_list`; refuses anything but 7 real numbers (no strings, no booleans)."""
        if isinstance(values, str | bytes) or not all(is_real(x) for x in values):
            raise InputError(f"Pose {values!r}: expected 7 numbers (x y z qw qx qy qz)")
        v = [float(x) for x in values]
        if len(v) != 7:
            raise InputError(f"Pose: expected 7 numbers (x y z qw qx qy qz), got {len(v)}")
        if not all(math.isfinite(x) for x in v) or abs(math.hypot(*v[3:]) - 1.0) > 1e-6:
            raise InputError(f"Pose {v}: expected finite numbers and a unit quaternion (qw qx qy qz)")
        return cls((v[0], v[1], v[2]), (v[3], v[4], v[5], v[6]))


def is_real(value: object) -> bool:
    """A real number (numpy's too), not a boolean (JSON's true would otherwise pass for 1)."""
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    )
