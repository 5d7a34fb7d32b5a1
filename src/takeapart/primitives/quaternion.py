"""Unit quaternions, scalar first ``(w, x, y, z)``: thin helpers over pytransform3d.

Conventions (used by every module of ``primitives``):

- ``quat_log(q)`` is the quaternion logarithm of Eq. 7 of the paper (as in Ude et al. 2014): for
  ``q = (cos θ/2, sin θ/2 · u)`` it returns ``θ/2 · u``, *half* the rotation vector. It is computed with
  ``atan2(‖ε‖, η)`` instead of Eq. 7's ``arccos(η)``, which loses half its digits near the identity, and it
  makes **no** hemisphere choice: ``log(−q) ≠ log(q)`` (it has norm ``π − θ/2``, except at ``−1``, whose
  half angle π has no axis: it returns 0 there, as for every ``ε = 0``). This is what the DMP's
  goal term needs: a DMP integrates its own sign-continuous quaternion, and a flip would send it the
  long way round. (The goal term is stable only within 180° of the goal, so
  :meth:`~takeapart.primitives.dmp.CartesianDMP.fit` refuses longer turns.) (Eq. 7 writes the zero
  case as ``η = 0``; it is ``ε = 0`` that has no axis.)
- ``quat_exp(v)`` is its inverse: ``(cos ‖v‖, sin ‖v‖ · v/‖v‖)``.
- ``rotation_error(q_d, q) = 2 log(q_d ∗ q̄)`` (the ``e_ω`` of method.md §4, Eq. 13) is a rotation
  vector in the world frame, *with* the hemisphere flip: ``q_d`` and ``−q_d`` give the same error and its
  norm is at most π. This is what a controller needs.

Non-unit input: :func:`check_quaternion` *normalises* a quaternion whose norm is within
:data:`UNIT_NORM_TOLERANCE` of 1 (float drift, values printed with few digits) and *refuses* anything
else (zero, NaN, a norm of 0.5 or 2, which is a bug upstream, not a rotation) with
:class:`PrimitiveInputError` naming the argument.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytransform3d.batch_rotations as pbr
import pytransform3d.rotations as pr
from numpy.typing import NDArray

from takeapart.primitives._errors import PrimitiveInputError

__all__ = [
    "UNIT_NORM_TOLERANCE",
    "check_quaternion",
    "check_quaternions",
    "make_sign_continuous",
    "quat_conj",
    "quat_exp",
    "quat_log",
    "quat_mul",
    "rotation_error",
]

UNIT_NORM_TOLERANCE = 1e-3
"""Largest ``|‖q‖ − 1|`` that :func:`check_quaternion` silently normalises; larger deviations are refused."""


def check_quaternions(quaternions: npt.ArrayLike, name: str = "quaternions") -> NDArray[np.float64]:
    """Validate and normalise an array of unit quaternions.

    Args:
        quaternions: shape ``(..., 4)``, wxyz.
        name: the argument's name, used in the error message.

    Returns:
        A new float64 array of the same shape, each row normalised.

    Raises:
        PrimitiveInputError: wrong shape, non-finite entries, or a norm farther than
            :data:`UNIT_NORM_TOLERANCE` from 1.
    """
    q = np.array(quaternions, dtype=np.float64)
    if q.ndim == 0 or q.shape[-1] != 4:
        raise PrimitiveInputError(f"{name}: expected shape (..., 4) of wxyz quaternions, got {q.shape}")
    if not np.all(np.isfinite(q)):
        bad = np.argwhere(~np.isfinite(q))[0]
        raise PrimitiveInputError(f"{name}: non-finite value at index {tuple(int(i) for i in bad)}")
    norms = np.linalg.norm(q, axis=-1)
    off = np.abs(norms - 1.0) > UNIT_NORM_TOLERANCE
    if np.any(off):
        idx = np.argwhere(off)[0] if q.ndim > 1 else ()
        where = f" at index {tuple(int(i) for i in idx)}" if q.ndim > 1 else ""
        norm = float(norms[tuple(idx)]) if q.ndim > 1 else float(norms)
        raise PrimitiveInputError(
            f"{name}: not a unit quaternion{where} (norm {norm:.6g}; tolerance {UNIT_NORM_TOLERANCE:g})"
        )
    out: NDArray[np.float64] = q / norms[..., np.newaxis]
    return out


def check_quaternion(q: npt.ArrayLike, name: str = "q") -> NDArray[np.float64]:
    """Validate and normalise one unit quaternion (shape ``(4,)``, wxyz); see :func:`check_quaternions`."""
    arr = np.asarray(q, dtype=np.float64)
    if arr.shape != (4,):
        raise PrimitiveInputError(f"{name}: expected a wxyz quaternion of shape (4,), got shape {arr.shape}")
    return check_quaternions(arr, name)


def quat_mul(a: npt.ArrayLike, b: npt.ArrayLike) -> NDArray[np.float64]:
    """Hamilton product ``a ∗ b`` (apply ``b`` first, then ``a``); shapes ``(..., 4)`` broadcast."""
    a_arr = np.asarray(a, dtype=np.float64)
    b_arr = np.asarray(b, dtype=np.float64)
    if a_arr.shape == (4,) and b_arr.shape == (4,):
        return np.asarray(pr.concatenate_quaternions(a_arr, b_arr), dtype=np.float64)
    a_arr, b_arr = np.broadcast_arrays(a_arr, b_arr)
    return np.asarray(pbr.batch_concatenate_quaternions(a_arr, b_arr), dtype=np.float64)


def quat_conj(q: npt.ArrayLike) -> NDArray[np.float64]:
    """Conjugate ``q̄ = (w, −x, −y, −z)`` (the inverse of a unit quaternion); shape ``(..., 4)``."""
    return np.asarray(pbr.batch_q_conj(np.asarray(q, dtype=np.float64)), dtype=np.float64)


def quat_log(q: npt.ArrayLike) -> NDArray[np.float64]:
    """Quaternion logarithm of Eq. 7: ``(cos θ/2, sin θ/2 u) ↦ θ/2 u``, no hemisphere flip.

    Args:
        q: unit quaternion(s), shape ``(..., 4)``.

    Returns:
        Half rotation vector(s), shape ``(..., 3)``; zero for ``ε = 0``, for ``w = 1`` and for ``w = −1``
        alike. The latter is no half angle of 0 but of π, whose axis is undefined, so the result jumps
        there: ``(−1, 10⁻⁹, 0, 0)`` gives ``(≈π, 0, 0)``, ``(−1, 0, 0, 0)`` gives 0. A DMP whose start
        is the negated goal is refused (:class:`~.dmp.CartesianDMP`), and :func:`rotation_error` flips to
        ``w ≥ 0`` first; a caller that may meet ``w = −1`` otherwise must check ``w`` itself.
    """
    q_arr = np.asarray(q, dtype=np.float64)
    vec = q_arr[..., 1:]
    vnorm = np.linalg.norm(vec, axis=-1)
    half_angle = np.arctan2(vnorm, q_arr[..., 0])
    # sin(θ/2)/ (θ/2) → 1 as ε → 0; guard the division where the axis is undefined.
    scale = np.divide(half_angle, vnorm, out=np.ones_like(vnorm), where=vnorm > 1e-300)
    out: NDArray[np.float64] = vec * scale[..., np.newaxis]
    return out


def quat_exp(v: npt.ArrayLike) -> NDArray[np.float64]:
    """Inverse of :func:`quat_log`: ``v ↦ (cos ‖v‖, sin ‖v‖ v/‖v‖)``; shape ``(..., 3)`` → ``(..., 4)``."""
    v_arr = np.asarray(v, dtype=np.float64)
    norm = np.linalg.norm(v_arr, axis=-1)
    sinc = np.sinc(norm / np.pi)  # sin(‖v‖)/‖v‖, exact at 0
    out = np.empty((*v_arr.shape[:-1], 4), dtype=np.float64)
    out[..., 0] = np.cos(norm)
    out[..., 1:] = v_arr * sinc[..., np.newaxis]
    return out


def rotation_error(q_d: npt.ArrayLike, q: npt.ArrayLike) -> NDArray[np.float64]:
    """Rotation vector ``2 log(q_d ∗ q̄)`` taking ``q`` to ``q_d``, with hemisphere flip (norm ≤ π).

    Args:
        q_d: desired orientation(s), shape ``(..., 4)``.
        q: actual orientation(s), shape ``(..., 4)``.

    Returns:
        World-frame rotation vector(s), shape ``(..., 3)`` (the ``e_ω`` of Eq. 13).
    """
    r = quat_mul(q_d, quat_conj(q))
    r = np.where(r[..., :1] < 0.0, -r, r)
    return 2.0 * quat_log(r)


def make_sign_continuous(quaternions: npt.ArrayLike) -> NDArray[np.float64]:
    """Flip signs so that successive quaternions lie in the same hemisphere (``q_k · q_{k−1} ≥ 0``).

    The first quaternion keeps its sign. Shape ``(n, 4)`` in and out.
    """
    q = np.array(quaternions, dtype=np.float64)
    if len(q) < 2:
        return q
    dots = np.einsum("ij,ij->i", q[1:], q[:-1])
    signs = np.cumprod(np.where(dots < 0.0, -1.0, 1.0))
    q[1:] *= signs[:, np.newaxis]
    return q
