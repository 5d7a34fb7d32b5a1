"""Direction of motion and Frenet–Serret frames along a measured path (Eqs. 4–9, method.md §3).

The compliant controller needs ``R_p = [t_p n_p b_p]`` (Eq. 4) and ``R_o = [t_o n_o b_o]`` (Eq. 9)
at every control step. With the paper's own simplification only the tangent matters (the robot is
equally compliant along ``n`` and ``b``), so :func:`frame_from_tangent` completes any tangent to a frame:
``b = normalize(t × e_m)``, ``e_m`` the world axis least aligned with ``t``, ``n = b × t``. (The frame
jumps about ``t`` when ``e_m`` changes; harmless for a stiffness that is isotropic in ``n``, ``b``.)

The tangent comes from the spatial filter of Eq. 5, on increments and renormalised (method.md)::

    t ← normalize(t + λ (I − t tᵀ) Δ)

where ``Δ`` is the displacement since the last *accepted* sample (the anchor):

- **freeze at rest**: while ``‖Δ‖`` is below ``rest_threshold`` the tangent and the anchor stay, so
  sensor noise at rest accumulates nowhere and the tangent does not drift;
- **re-initialise on reversal**: ``−t`` is a fixed point of the filter (``(I − t tᵀ)(−t) = 0``), so when
  the motion turns back (angle between ``Δ`` and ``t`` above ``reversal_angle``) the tangent is reset to
  ``Δ/‖Δ‖``;
- the gain is per unit of *travel*: ``λ`` (1/m) gives a memory of ``1/λ`` of path whatever the speed
  or sampling rate (λ = 300 m⁻¹: about 3 mm).

Measured at 1 kHz, the latest sample's noise enters the tangent with weight ``λ σ`` (0.1 mm of noise
would tilt it by about 2°), so the samples first pass a first-order low-pass of time constant
``smoothing_time`` (20 ms by default: 0.1 mm of noise becomes about 0.016 mm, for a lag of
``speed × 20 ms`` along the path, which does not tilt the tangent of a straight path at all).

The rotational counterpart (Eqs. 6–8) is the same filter on the rotation increments
``2 log(q_k ∗ q̄_anchor)`` (world-frame rotation vectors; Eq. 8's ``dT λ ω`` is ``λ`` times such an
increment), giving the instantaneous rotation axis ``t_o``.

The update runs inside a 1 kHz Python control loop, so it works on plain floats (3-tuples): numpy's call
overhead on 3-vectors would cost more than the arithmetic. :func:`spatial_filter_step` is the pure
update; :class:`DirectionFilter` and :class:`RotationDirectionFilter` hold the state.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from takeapart.primitives._errors import PrimitiveInputError

__all__ = [
    "ROTATION_FILTER_DEFAULTS",
    "TRANSLATION_FILTER_DEFAULTS",
    "DirectionFilter",
    "DirectionFilterSettings",
    "RotationDirectionFilter",
    "Vec3",
    "frame_from_tangent",
    "spatial_filter_step",
]

_UNIT_NORM_TOLERANCE = 1e-3
""":data:`~.quaternion.UNIT_NORM_TOLERANCE`, not imported: that module loads pytransform3d."""

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Vec3Like = NDArray[np.float64] | Sequence[float]
"""A short vector: a numpy array or any sequence of floats (3 for a vector, 4 for a quaternion)."""


def _is_number(value: object) -> bool:
    """A real number (a str or None made the range checks raise TypeError, naming nothing)."""
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)


@dataclass(frozen=True)
class DirectionFilterSettings:
    """Parameters of the spatial direction filter (the defaults of method.md §3)."""

    gain: float = 300.0
    """λ of Eq. 5, per unit of travel (1/m for translation, 1/rad for rotation); memory ≈ 1/λ of path."""
    rest_threshold: float = 2.0e-4
    """Smallest displacement from the anchor that updates the tangent (m or rad); below it, frozen."""
    initial_distance: float = 1.0e-3
    """Displacement from the anchor (m or rad) needed to initialise the tangent, or to re-initialise it
    after a reversal: a single longer increment, so that the fresh tangent is not mostly noise."""
    reversal_angle: float = 120.0
    """Angle (degrees) between a displacement and the tangent above which the motion counts as reversed
    and the tangent is re-initialised to the displacement."""
    smoothing_time: float = 0.02
    """Time constant (s) of the first-order low-pass on the samples; 0 disables it."""

    def __post_init__(self) -> None:
        for name in ("gain", "rest_threshold", "initial_distance"):
            value = getattr(self, name)
            if not (_is_number(value) and math.isfinite(value) and value > 0.0):
                raise PrimitiveInputError(f"{name}: expected a finite value > 0, got {value!r}")
        if not (_is_number(self.reversal_angle) and 90.0 <= self.reversal_angle <= 180.0):
            raise PrimitiveInputError(f"reversal_angle: expected 90…180 degrees, got {self.reversal_angle!r}")
        if not (
            _is_number(self.smoothing_time)
            and math.isfinite(self.smoothing_time)
            and self.smoothing_time >= 0.0
        ):
            raise PrimitiveInputError(
                f"smoothing_time: expected a finite value ≥ 0, got {self.smoothing_time!r}"
            )


TRANSLATION_FILTER_DEFAULTS = DirectionFilterSettings()
"""For positions: λ = 300 m⁻¹, frozen below 0.2 mm."""

ROTATION_FILTER_DEFAULTS = DirectionFilterSettings(gain=20.0, rest_threshold=3.0e-3, initial_distance=1.5e-2)
"""For orientations: λ = 20 rad⁻¹ (a memory of about 3°), frozen below 3 mrad (0.17°), (re-)initialised
after 15 mrad (0.9°)."""


def spatial_filter_step(
    tangent: Vec3 | None,
    increment: Vec3,
    gain: float,
    rest_threshold: float,
    initial_distance: float,
    reversal_cos: float,
) -> Vec3 | None:
    """One step of the spatial direction filter (Eq. 5 as resolved in method.md §3).

    Args:
        tangent: current unit tangent, or ``None`` before the first motion.
        increment: displacement ``Δ`` since the anchor (m, or a rotation vector in rad).
        gain: λ (per unit of travel).
        rest_threshold: ``‖Δ‖`` below which nothing changes.
        initial_distance: ``‖Δ‖`` needed to (re-)initialise the tangent to ``Δ/‖Δ‖``.
        reversal_cos: cosine of the reversal angle (negative).

    Returns:
        The new unit tangent, or ``None`` if the increment is not accepted yet (below ``rest_threshold``,
        or a first or reversed motion shorter than ``initial_distance``): then the caller keeps its
        tangent *and* its anchor.
    """
    dx, dy, dz = increment
    norm = math.sqrt(dx * dx + dy * dy + dz * dz)
    if norm == math.inf:  # finite components whose squares overflow: hypot scales them
        norm = math.hypot(dx, dy, dz)
        return _huge_step_tangent(tangent, (dx / norm, dy / norm, dz / norm), reversal_cos)
    if norm < rest_threshold:
        return None
    if tangent is None:
        return None if norm < initial_distance else (dx / norm, dy / norm, dz / norm)
    tx, ty, tz = tangent
    along = tx * dx + ty * dy + tz * dz
    if along < reversal_cos * norm:
        return None if norm < initial_distance else (dx / norm, dy / norm, dz / norm)
    ux = tx + gain * (dx - along * tx)
    uy = ty + gain * (dy - along * ty)
    uz = tz + gain * (dz - along * tz)
    squared = ux * ux + uy * uy + uz * uz
    if not squared < math.inf:  # λ Δ beyond the floats
        return _huge_step_tangent(tangent, (dx / norm, dy / norm, dz / norm), reversal_cos)
    inv = 1.0 / math.sqrt(squared)
    return (ux * inv, uy * inv, uz * inv)


def _huge_step_tangent(tangent: Vec3 | None, unit_increment: Vec3, reversal_cos: float) -> Vec3:
    """:func:`spatial_filter_step` when ``‖Δ‖`` or ``λ ‖Δ‖`` overflows, worked on Δ's direction: a first or
    reversed motion initialises the tangent to it; otherwise Eq. 5's limit of λ → ∞, the direction of Δ's
    part normal to the tangent (the tangent's own term vanishes beside it), or the tangent when Δ lies
    along it."""
    if tangent is None:
        return unit_increment
    tx, ty, tz = tangent
    ex, ey, ez = unit_increment
    along = tx * ex + ty * ey + tz * ez
    if along < reversal_cos:
        return unit_increment
    nx, ny, nz = ex - along * tx, ey - along * ty, ez - along * tz
    norm = math.hypot(nx, ny, nz)
    if not norm > 0.0:
        return tangent
    return (nx / norm, ny / norm, nz / norm)


def frame_from_tangent(tangent: Vec3Like) -> NDArray[np.float64]:
    """``R = [t n b]`` with ``b = normalize(t × e_m)``, ``e_m`` the world axis least aligned with ``t``,
    and ``n = b × t`` (Eq. 4 with the paper's arbitrary binormal): orthonormal and right-handed.

    Args:
        tangent: direction ``t``, shape ``(3,)``, of any finite length above 1e-12 (it is normalised).

    Returns:
        Rotation matrix, shape ``(3, 3)``, columns ``t, n, b``.

    Raises:
        PrimitiveInputError: not 3 finite numbers, or a length of at most 1e-12 (no direction to trust).
    """
    tx, ty, tz = _unpack(tangent, 3, "tangent")
    norm = math.sqrt(tx * tx + ty * ty + tz * tz)
    if norm == math.inf:  # finite components whose squares overflow (1e308): scale them down first
        big = max(abs(tx), abs(ty), abs(tz))
        tx, ty, tz = tx / big, ty / big, tz / big
        norm = math.sqrt(tx * tx + ty * ty + tz * tz)
    if not norm > 1e-12:  # also catches NaN
        raise PrimitiveInputError(
            f"tangent: expected a finite vector of length > 1e-12, got {(tx, ty, tz)!r} (length {norm:.3g})"
        )
    tx, ty, tz = tx / norm, ty / norm, tz / norm
    ax, ay, az = abs(tx), abs(ty), abs(tz)
    # t × e_m for e_m = e_x, e_y, e_z respectively
    if ax <= ay and ax <= az:
        bx, by, bz = 0.0, tz, -ty
    elif ay <= az:
        bx, by, bz = -tz, 0.0, tx
    else:
        bx, by, bz = ty, -tx, 0.0
    inv = 1.0 / math.sqrt(bx * bx + by * by + bz * bz)
    bx, by, bz = bx * inv, by * inv, bz * inv
    nx, ny, nz = by * tz - bz * ty, bz * tx - bx * tz, bx * ty - by * tx
    return np.array(((tx, nx, bx), (ty, ny, by), (tz, nz, bz)))


def _unpack(value: NDArray[np.float64] | Sequence[float], size: int, name: str) -> list[float]:
    """The floats of a short vector, cheaply (``tolist`` for arrays: numpy scalars are slow in math)."""
    try:
        out = value.tolist() if isinstance(value, np.ndarray) else [float(v) for v in value]
        # each one (a sum overflows for 1e308s, and is NaN, not inf, for inf and -inf)
        good = len(out) == size and all(map(math.isfinite, out))
    except (TypeError, ValueError):  # not numbers, or an array of another rank
        good = False
    if not good:
        raise PrimitiveInputError(f"{name}: expected {size} finite numbers, got {value!r}")
    return out


def _as_vec3(value: npt.ArrayLike, name: str) -> Vec3:
    try:
        x, y, z = np.asarray(value, dtype=np.float64).tolist()
    except (TypeError, ValueError):
        raise PrimitiveInputError(f"{name}: expected 3 numbers, got {value!r}") from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise PrimitiveInputError(f"{name}: contains NaN or infinite values")
    return (x, y, z)


class _AnchoredFilter:
    """State and settings shared by the two filters: the tangent, the anchor and the low-pass warm-up.

    The low-pass starts as a running mean (gain ``max(β, 1/k)`` at the ``k``-th sample) and the anchor
    follows it until the mean has settled (``1/β`` samples), so the first noisy sample does not tilt the
    first tangent.
    """

    __slots__ = ("_beta", "_cos", "_count", "_gain", "_init", "_rest", "_warmup", "dt", "settings", "tangent")

    def __init__(
        self, dt: float, settings: DirectionFilterSettings, initial_tangent: npt.ArrayLike | None
    ) -> None:
        if not (_is_number(dt) and math.isfinite(dt) and dt > 0.0):
            raise PrimitiveInputError(f"dt: expected a finite value > 0, got {dt!r}")
        self.dt = float(dt)
        self.settings = settings
        self._beta = dt / (settings.smoothing_time + dt)
        self._warmup = round(1.0 / self._beta)
        self._gain = settings.gain
        self._rest = settings.rest_threshold
        self._init = settings.initial_distance
        self._cos = math.cos(math.radians(settings.reversal_angle))
        self.reset(initial_tangent)

    def reset(self, initial_tangent: npt.ArrayLike | None = None) -> None:
        """Forget the path (the next samples start a new anchor); optionally set the tangent."""
        self._count = 0
        self.tangent: Vec3 | None = None
        """The current unit tangent (a 3-tuple), ``None`` until the first motion."""
        if initial_tangent is not None:
            tx, ty, tz = _as_vec3(initial_tangent, "initial_tangent")
            n = math.hypot(tx, ty, tz)  # not √(Σ squares): (1e200, 0, 0) overflowed to a tangent of (0, 0, 0)
            if n == 0.0:
                raise PrimitiveInputError("initial_tangent: expected a non-zero vector")
            self.tangent = (tx / n, ty / n, tz / n)

    def _gain_now(self) -> float:
        """Low-pass gain for this sample; counts the sample."""
        self._count += 1
        k = self._count
        return 1.0 / k if k * self._beta < 1.0 else self._beta

    def _step(self, increment: Vec3) -> bool:
        """Apply the filter to ``increment``; True if accepted (the caller then moves its anchor)."""
        if self._count <= self._warmup:
            return True
        t = spatial_filter_step(self.tangent, increment, self._gain, self._rest, self._init, self._cos)
        if t is None:
            return False
        self.tangent = t
        return True

    def frame(self) -> NDArray[np.float64]:
        """The frame ``[t n b]`` of the current tangent (:func:`frame_from_tangent`); identity before any
        motion."""
        return np.eye(3) if self.tangent is None else frame_from_tangent(self.tangent)


class DirectionFilter(_AnchoredFilter):
    """Tangent ``t_p`` of a measured position path (Eq. 5); call :meth:`update` once per sample.

    :meth:`frame` gives ``R_p``.

    Args:
        dt: sampling period (s) of the updates (for the low-pass).
        settings: see :class:`DirectionFilterSettings`.
        initial_tangent: tangent before any motion (e.g. the probed direction), or ``None``.
    """

    __slots__ = ("_anchor", "_smooth")

    def __init__(
        self,
        dt: float,
        settings: DirectionFilterSettings = TRANSLATION_FILTER_DEFAULTS,
        initial_tangent: npt.ArrayLike | None = None,
    ) -> None:
        self._smooth: Vec3 = (0.0, 0.0, 0.0)
        self._anchor: Vec3 = (0.0, 0.0, 0.0)
        super().__init__(dt, settings, initial_tangent)

    def update(self, position: Vec3Like) -> Vec3 | None:
        """Feed one measured position (m, 3 numbers); return the current tangent (or ``None``)."""
        px, py, pz = _unpack(position, 3, "position")
        b = self._gain_now()
        s = self._smooth
        s = (s[0] + b * (px - s[0]), s[1] + b * (py - s[1]), s[2] + b * (pz - s[2]))
        self._smooth = s
        a = self._anchor
        if self._step((s[0] - a[0], s[1] - a[1], s[2] - a[2])):
            self._anchor = s
        return self.tangent


class RotationDirectionFilter(_AnchoredFilter):
    """Rotation axis ``t_o`` of a measured orientation path (Eqs. 6–8); one :meth:`update` per sample.

    The same filter as :class:`DirectionFilter` on the rotation increments ``2 log(q ∗ q̄_anchor)``
    (world frame, hemisphere-flipped), the low-pass being a slerp towards each new sample. :meth:`frame`
    gives ``R_o``.

    Args:
        dt: sampling period (s).
        settings: see :class:`DirectionFilterSettings` (default :data:`ROTATION_FILTER_DEFAULTS`).
        initial_tangent: axis before any motion, or ``None``.
    """

    __slots__ = ("_anchor", "_smooth")

    def __init__(
        self,
        dt: float,
        settings: DirectionFilterSettings = ROTATION_FILTER_DEFAULTS,
        initial_tangent: npt.ArrayLike | None = None,
    ) -> None:
        self._smooth: Quat = (1.0, 0.0, 0.0, 0.0)
        self._anchor: Quat = (1.0, 0.0, 0.0, 0.0)
        super().__init__(dt, settings, initial_tangent)

    def update(self, quaternion: Vec3Like) -> Vec3 | None:
        """Feed one measured orientation (wxyz, 4 numbers); return the current axis (or ``None``).

        Raises:
            PrimitiveInputError: not 4 finite numbers, or a norm farther than ``UNIT_NORM_TOLERANCE`` from 1
                (normalised within it), as :func:`~.quaternion.check_quaternion`.
        """
        qw, qx, qy, qz = _unpack(quaternion, 4, "quaternion")
        n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if not abs(n - 1.0) <= _UNIT_NORM_TOLERANCE:  # as quaternion.check_quaternion: zero, 2 refused
            raise PrimitiveInputError(
                f"quaternion: not a unit quaternion (norm {n:.6g}; tolerance {_UNIT_NORM_TOLERANCE:g})"
            )
        b = self._gain_now()
        if b == 1.0:
            s = (qw / n, qx / n, qy / n, qz / n)
        else:
            # slerp from s towards q by b: s ← exp(b · log(q ∗ s̄)) ∗ s
            vx, vy, vz = _rotation_vector(qw, qx, qy, qz, self._smooth)
            s = _apply_rotation_vector(b * vx, b * vy, b * vz, self._smooth)
        self._smooth = s
        if self._step(_rotation_vector(s[0], s[1], s[2], s[3], self._anchor)):
            self._anchor = s
        return self.tangent


def _rotation_vector(qw: float, qx: float, qy: float, qz: float, ref: Quat) -> Vec3:
    """``2 log(q ∗ r̄)`` with hemisphere flip, on floats."""
    rw_, rx_, ry_, rz_ = ref
    w = qw * rw_ + qx * rx_ + qy * ry_ + qz * rz_
    x = -qw * rx_ + qx * rw_ - qy * rz_ + qz * ry_
    y = -qw * ry_ + qx * rz_ + qy * rw_ - qz * rx_
    z = -qw * rz_ - qx * ry_ + qy * rx_ + qz * rw_
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    k = 2.0 * math.atan2(n, w) / n if n > 1e-15 else 2.0
    return (k * x, k * y, k * z)


def _apply_rotation_vector(
    vx: float, vy: float, vz: float, q: tuple[float, ...]
) -> tuple[float, float, float, float]:
    """``exp(v/2) ∗ q`` on floats, renormalised."""
    n = math.sqrt(vx * vx + vy * vy + vz * vz)
    half = 0.5 * n
    c = math.cos(half)
    k = math.sin(half) / n if n > 1e-15 else 0.5
    ax, ay, az = k * vx, k * vy, k * vz
    qw, qx, qy, qz = q
    w = c * qw - ax * qx - ay * qy - az * qz
    x = c * qx + ax * qw + ay * qz - az * qy
    y = c * qy - ax * qz + ay * qw + az * qx
    z = c * qz + ax * qy - ay * qx + az * qw
    inv = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    return (w * inv, x * inv, y * inv, z * inv)
