"""Quaternion helpers (wxyz): edge cases q/−q, near 180°, zero rotation, non-unit input, and agreement
with pytransform3d."""

from __future__ import annotations

import math

import numpy as np
import pytest
import pytransform3d.rotations as pr

from takeapart.primitives import (
    PrimitiveInputError,
    check_quaternion,
    check_quaternions,
    quat_conj,
    quat_exp,
    quat_log,
    quat_mul,
    rotation_error,
)
from takeapart.primitives.quaternion import UNIT_NORM_TOLERANCE, make_sign_continuous


def _random_quaternions(n: int, seed: int = 0) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_log_is_half_the_rotation_vector_and_exp_inverts_it() -> None:
    axis = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    for angle in (1e-12, 1e-6, 0.3, 2.0, math.pi - 1e-6):
        q = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])
        np.testing.assert_allclose(quat_log(q), angle / 2 * axis, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(quat_exp(quat_log(q)), q, atol=1e-15)


def test_rotation_error_agrees_with_pytransform3d() -> None:
    qd, q = _random_quaternions(200, 1), _random_quaternions(200, 2)
    ours = rotation_error(qd, q)
    for i in range(200):
        theirs = pr.compact_axis_angle_from_quaternion(pr.concatenate_quaternions(qd[i], pr.q_conj(q[i])))
        np.testing.assert_allclose(ours[i], theirs, atol=1e-12)
    np.testing.assert_allclose(
        quat_mul(qd, quat_conj(q))[5], pr.concatenate_quaternions(qd[5], pr.q_conj(q[5]))
    )


def test_q_and_minus_q() -> None:
    q, r = _random_quaternions(2, 3)
    np.testing.assert_allclose(rotation_error(q, r), rotation_error(-q, r), atol=1e-14)
    np.testing.assert_allclose(rotation_error(q, r), rotation_error(q, -r), atol=1e-14)
    assert np.linalg.norm(rotation_error(q, -q)) == pytest.approx(0.0, abs=1e-12)
    # the logarithm itself makes no hemisphere choice: log(−q) is the long way round
    half = np.linalg.norm(quat_log(q))
    assert np.linalg.norm(quat_log(-q)) == pytest.approx(math.pi - half)
    np.testing.assert_array_equal(check_quaternion(-q), -check_quaternion(q))


def test_near_180_degrees() -> None:
    axis = np.array([0.0, 0.6, 0.8])
    for angle in (math.pi - 1e-9, math.pi, math.pi + 1e-9):
        q = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])
        e = rotation_error(q, [1.0, 0.0, 0.0, 0.0])
        assert np.linalg.norm(e) <= math.pi + 1e-12
        assert np.linalg.norm(e) == pytest.approx(math.pi, abs=2e-9)
        assert abs(abs(float(np.dot(e / np.linalg.norm(e), axis))) - 1.0) < 1e-12
    # just past 180° the error goes the short way, about the opposite axis
    q = np.concatenate([[math.cos((math.pi + 0.1) / 2)], math.sin((math.pi + 0.1) / 2) * axis])
    np.testing.assert_allclose(rotation_error(q, [1.0, 0, 0, 0]), -(math.pi - 0.1) * axis, atol=1e-12)


def test_zero_rotation() -> None:
    ident = np.array([1.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(quat_log(ident), np.zeros(3))
    np.testing.assert_array_equal(quat_exp(np.zeros(3)), ident)
    q = _random_quaternions(1, 4)[0]
    assert np.linalg.norm(rotation_error(q, q)) < 1e-15
    tiny = quat_exp([1e-13, 0.0, 0.0])
    np.testing.assert_allclose(rotation_error(tiny, ident), [2e-13, 0.0, 0.0], rtol=1e-9)


def test_non_unit_input_is_normalised_near_unit_and_refused_otherwise() -> None:
    q = np.array([1.0, 2.0, -1.0, 0.5])
    q /= np.linalg.norm(q)
    near = q * (1.0 + 0.5 * UNIT_NORM_TOLERANCE)
    assert np.linalg.norm(check_quaternion(near)) == pytest.approx(1.0, abs=1e-15)
    for bad in (2.0 * q, 0.5 * q, np.zeros(4)):
        with pytest.raises(PrimitiveInputError, match="goal: not a unit quaternion"):
            check_quaternion(bad, "goal")
    with pytest.raises(PrimitiveInputError, match=r"qs: not a unit quaternion at index \(1,\)"):
        check_quaternions([q, 3 * q], "qs")
    with pytest.raises(PrimitiveInputError, match="non-finite"):
        check_quaternion([np.nan, 0, 0, 1])
    with pytest.raises(PrimitiveInputError, match=r"shape \(4,\)"):
        check_quaternion([0.0, 0.0, 1.0])
    assert issubclass(PrimitiveInputError, ValueError)


def test_sign_continuity() -> None:
    q = quat_exp(0.5 * np.linspace(0, 3.0, 50)[:, None] * np.array([0.0, 0.0, 1.0]))
    flips = np.where(np.arange(50) % 3 == 0, -1.0, 1.0)[:, None]
    fixed = make_sign_continuous(q * flips)
    np.testing.assert_allclose(fixed, q * flips[0], atol=1e-15)
    assert np.all(np.einsum("ij,ij->i", fixed[1:], fixed[:-1]) > 0)


def test_log_of_minus_one_is_zero_as_documented() -> None:
    """w = −1 has half angle π and no axis: 0, as every ε = 0 (the docstring's one exception to π − θ/2);
    next to it the norm is π."""
    np.testing.assert_array_equal(quat_log([-1.0, 0.0, 0.0, 0.0]), np.zeros(3))
    np.testing.assert_allclose(np.linalg.norm(quat_log([-1.0, 1e-9, 0.0, 0.0])), np.pi)
    np.testing.assert_array_equal(quat_log([1.0, 0.0, 0.0, 0.0]), np.zeros(3))
