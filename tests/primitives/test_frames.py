"""The spatial direction filter and Frenet frames (Eqs. 4–9, method.md §3): noisy straight lines,
reversals, rest, curves, orthonormal right-handed frames, and the rotational counterpart."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from takeapart.primitives import (
    DirectionFilter,
    DirectionFilterSettings,
    PrimitiveInputError,
    RotationDirectionFilter,
    frame_from_tangent,
    spatial_filter_step,
)
from takeapart.primitives.quaternion import quat_exp, quat_mul

DT = 1e-3
NOISE = 1e-4  # 0.1 mm, as in the DMP tests
SPEED = 0.02  # m/s


def _angle_deg(a: tuple[float, float, float] | None, b: NDArray) -> float:
    assert a is not None
    return math.degrees(math.acos(min(1.0, float(np.dot(a, b)))))


def _line(direction: NDArray, travel: NDArray, seed: int) -> NDArray:
    rng = np.random.default_rng(seed)
    return travel[:, None] * direction + rng.normal(0.0, NOISE, (len(travel), 3))


DIRECTION = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])


@pytest.mark.parametrize("seed", range(4))
def test_noisy_straight_line_tangent_within_2_degrees(seed: int) -> None:
    travel = np.arange(10000) * SPEED * DT  # 200 mm
    f = DirectionFilter(DT)
    worst = 0.0
    for s, p in zip(travel, _line(DIRECTION, travel, seed), strict=True):
        t = f.update(p)
        if s > 5e-3:  # after a few mm of travel
            worst = max(worst, _angle_deg(t, DIRECTION))
    assert worst < 2.0


@pytest.mark.parametrize("seed", range(4))
def test_tangent_flips_within_a_few_mm_after_a_reversal(seed: int) -> None:
    out = np.arange(3000) * SPEED * DT
    travel = np.concatenate([out, out[-1] - out])
    f = DirectionFilter(DT)
    flipped_at = None
    worst_after = 0.0
    for i, p in enumerate(_line(DIRECTION, travel, 10 + seed)):
        t = f.update(p)
        if i >= 3000:
            back = (i - 3000) * SPEED * DT
            if flipped_at is None and _angle_deg(t, -DIRECTION) < 10.0:
                flipped_at = back
            if back > 8e-3:
                worst_after = max(worst_after, _angle_deg(t, -DIRECTION))
    assert flipped_at is not None
    assert flipped_at < 3e-3
    assert worst_after < 2.0


def test_no_drift_at_rest() -> None:
    rng = np.random.default_rng(2)
    f = DirectionFilter(DT)
    for p in _line(DIRECTION, np.arange(2000) * SPEED * DT, 3):
        f.update(p)
    rest = 2000 * SPEED * DT * DIRECTION
    for _ in range(500):  # the low-pass settles onto the rest point
        f.update(rest + rng.normal(0.0, NOISE, 3))
    settled = f.tangent
    for _ in range(10000):  # 10 s of sensor noise
        f.update(rest + rng.normal(0.0, NOISE, 3))
    assert f.tangent == settled


def test_follows_a_circle() -> None:
    radius = 0.05
    phi = np.arange(8000) * SPEED * DT / radius
    rng = np.random.default_rng(4)
    p = radius * np.column_stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)])
    p += rng.normal(0.0, NOISE, p.shape)
    f = DirectionFilter(DT)
    errs = []
    for k in range(len(p)):
        t = f.update(p[k])
        if phi[k] * radius > 0.01:
            errs.append(_angle_deg(t, np.array([-math.sin(phi[k]), math.cos(phi[k]), 0.0])))
    # the filter's memory (1/λ ≈ 3 mm) plus the 20 ms low-pass lag: a few degrees on a 5 cm radius
    assert max(errs) < 6.0


def test_antiparallel_is_a_fixed_point_of_eq5_so_the_filter_reinitialises() -> None:
    t = (1.0, 0.0, 0.0)
    assert spatial_filter_step(t, (-1e-4, 0.0, 0.0), 300.0, 2e-4, 1e-3, -0.5) is None  # below rest
    assert spatial_filter_step(t, (-5e-4, 0.0, 0.0), 300.0, 2e-4, 1e-3, -0.5) is None  # wait for 1 mm
    assert spatial_filter_step(t, (-2e-3, 0.0, 0.0), 300.0, 2e-4, 1e-3, -0.5) == (-1.0, 0.0, 0.0)
    # a sideways increment turns the tangent by λ‖Δ‖ (small-angle), renormalised
    u = spatial_filter_step(t, (0.0, 1e-4 * 3, 0.0), 300.0, 2e-4, 1e-3, -0.5)
    assert u is not None
    assert math.hypot(*u) == pytest.approx(1.0)
    assert math.atan2(u[1], u[0]) == pytest.approx(math.atan(0.09))


@pytest.mark.parametrize(
    "tangent",
    [(1, 0, 0), (0, 1, 0), (0, 0, -1), (1, 1, 1), (1e-9, 1, 0), (0.3, -0.2, 0.93), (-5, 2, 0.1)],
)
def test_frame_is_orthonormal_right_handed_with_t_first(tangent: tuple[float, float, float]) -> None:
    r = frame_from_tangent(tangent)
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-14)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-14)
    t = np.asarray(tangent, dtype=float)
    np.testing.assert_allclose(r[:, 0], t / np.linalg.norm(t), atol=1e-15)
    np.testing.assert_allclose(np.cross(r[:, 0], r[:, 1]), r[:, 2], atol=1e-14)


def test_frame_many_random_tangents() -> None:
    for t in np.random.default_rng(5).normal(size=(500, 3)):
        r = frame_from_tangent(t)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-13)
        assert np.linalg.det(r) > 0


def test_frame_refuses_zero_and_nan() -> None:
    for bad in ((0.0, 0.0, 0.0), (np.nan, 1.0, 0.0)):
        with pytest.raises(PrimitiveInputError, match="tangent"):
            frame_from_tangent(bad)


def test_filter_refuses_bad_input() -> None:
    with pytest.raises(PrimitiveInputError, match="position"):
        DirectionFilter(DT).update([0.0, np.nan, 0.0])
    with pytest.raises(PrimitiveInputError, match="dt"):
        DirectionFilter(0.0)
    with pytest.raises(PrimitiveInputError, match="gain"):
        DirectionFilterSettings(gain=-1.0)
    with pytest.raises(PrimitiveInputError, match="reversal_angle"):
        DirectionFilterSettings(reversal_angle=45.0)


def _rotation_path(angles: NDArray, axis: NDArray, seed: int) -> NDArray:
    rng = np.random.default_rng(seed)
    q = quat_exp(0.5 * angles[:, None] * axis)
    noise = quat_exp(0.5 * rng.normal(0.0, math.radians(0.1), (len(angles), 3)))
    return quat_mul(noise, quat_mul(q, quat_exp([0.1, 0.2, 0.3])))


@pytest.mark.parametrize("seed", range(4))
def test_rotation_axis_within_2_degrees_flips_and_rests(seed: int) -> None:
    axis = np.array([0.2, -0.3, 0.9]) / np.linalg.norm([0.2, -0.3, 0.9])
    rate = math.radians(20.0)  # rad/s
    out = np.arange(3000) * rate * DT
    angles = np.concatenate([out, out[-1] - out, np.full(3000, out[-1] - out[-1])])
    f = RotationDirectionFilter(DT)
    worst_fwd = worst_back = 0.0
    flipped_at = None
    for i, q in enumerate(_rotation_path(angles, axis, 20 + seed)):
        t = f.update(q)
        if i < 3000 and angles[i] > math.radians(5.0):
            worst_fwd = max(worst_fwd, _angle_deg(t, axis))
        elif 3000 <= i < 6000:
            back = (i - 3000) * rate * DT
            if flipped_at is None and _angle_deg(t, -axis) < 10.0:
                flipped_at = back
            if back > math.radians(8.0):
                worst_back = max(worst_back, _angle_deg(t, -axis))
        elif i == 6500:
            settled = f.tangent
    assert worst_fwd < 2.0
    assert flipped_at is not None
    assert flipped_at < math.radians(3.0)
    assert worst_back < 2.0
    assert f.tangent == settled  # 2.5 s at rest with 0.1° of noise: no drift


def test_rotation_filter_takes_measured_quaternions_in_either_sign() -> None:
    """q and −q are the same orientation, and a measured stream may switch sign between samples: the axis
    is that of the sign-continuous stream (the increments 2 log(q ∗ q̄_anchor) are hemisphere-flipped)."""
    axis = np.array([0.2, -0.3, 0.9]) / np.linalg.norm([0.2, -0.3, 0.9])
    q = _rotation_path(np.arange(2000) * math.radians(20.0) * DT, axis, 7)
    signs = np.where(np.random.default_rng(8).random(len(q)) < 0.3, -1.0, 1.0)
    steady, flipped = RotationDirectionFilter(DT), RotationDirectionFilter(DT)
    for k in range(len(q)):
        a, b = steady.update(q[k]), flipped.update(signs[k] * q[k])
        if a is None:
            assert b is None
        else:
            assert b is not None
            np.testing.assert_allclose(b, a, atol=1e-12)
    assert _angle_deg(flipped.tangent, axis) < 2.0


def test_frame_of_huge_and_infinite_tangents() -> None:
    """Finite components whose squares overflow give the frame of their direction; infinite ones are
    refused by name (fsum raised OverflowError and ValueError)."""
    np.testing.assert_allclose(frame_from_tangent((1e308, 1e308, 0.0)), frame_from_tangent((1.0, 1.0, 0.0)))
    np.testing.assert_allclose(frame_from_tangent((-1e308, 0.0, 0.0))[:, 0], [-1.0, 0.0, 0.0])
    for bad in ((math.inf, -math.inf, 0.0), (math.inf, 0.0, 0.0), (1.0, 2.0), np.zeros((3, 1))):
        with pytest.raises(PrimitiveInputError, match="tangent"):
            frame_from_tangent(bad)  # type: ignore[arg-type]


def test_filter_step_of_increments_whose_squares_overflow() -> None:
    """An increment of 1e200 (its square overflows) or a gain times increment beyond the floats gives the
    limit of Eq. 5, a unit tangent, not (0, 0, 0) or NaN."""
    cos120 = math.cos(math.radians(120.0))
    step = spatial_filter_step
    assert step(None, (1e200, 0.0, 0.0), 300.0, 2e-4, 1e-3, cos120) == (1.0, 0.0, 0.0)
    t = step((1.0, 0.0, 0.0), (1e200, 1e200, 0.0), 300.0, 2e-4, 1e-3, cos120)
    assert t == (0.0, 1.0, 0.0)  # λ → ∞: the part of Δ normal to the tangent
    assert step((1.0, 0.0, 0.0), (1e200, 0.0, 0.0), 300.0, 2e-4, 1e-3, cos120) == (1.0, 0.0, 0.0)
    assert step((1.0, 0.0, 0.0), (-1e200, 1.0, 0.0), 300.0, 2e-4, 1e-3, cos120) == (-1.0, 1e-200, 0.0)
    t = step((1.0, 0.0, 0.0), (1e150, 1e300, 0.0), 1e10, 2e-4, 1e-3, cos120)  # ‖Δ‖ fine, λ ‖Δ‖ not
    assert t is not None
    assert math.isclose(t[1], 1.0)
    assert all(math.isfinite(c) for c in t)
    f = DirectionFilter(DT, DirectionFilterSettings(smoothing_time=0.0))
    for p in ((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (1e200, 0.0, 1.0)):
        tangent = f.update(p)
    assert tangent == (1.0, 0.0, 0.0)


def test_an_initial_tangent_of_any_finite_non_zero_length_is_normalised() -> None:
    """The squares of (1e200, 0, 0) overflowed: its norm was inf and the tangent (0, 0, 0), no unit
    vector, whose frame() then raised; those of (1e-170, 0, 0) underflowed to a norm of 0, refused as zero."""
    for cls in (DirectionFilter, RotationDirectionFilter):
        for scale in (1e200, 1e-170, 1.0):
            f = cls(DT, initial_tangent=(0.0, -3.0 * scale, 4.0 * scale))
            assert f.tangent == pytest.approx((0.0, -0.6, 0.8), rel=1e-15)
            np.testing.assert_allclose(f.frame()[:, 0], [0.0, -0.6, 0.8], rtol=1e-15)
        with pytest.raises(PrimitiveInputError, match="initial_tangent: expected a non-zero vector"):
            cls(DT, initial_tangent=(0.0, 0.0, 0.0))


def test_rotation_filter_refuses_a_non_unit_quaternion() -> None:
    from takeapart.primitives import frames, quaternion

    assert frames._UNIT_NORM_TOLERANCE == quaternion.UNIT_NORM_TOLERANCE
    for bad in ((0.0, 0.0, 0.0, 0.0), (2.0, 0.0, 0.0, 0.0), (0.5, 0.0, 0.0, 0.0)):
        f = RotationDirectionFilter(DT)
        with pytest.raises(PrimitiveInputError, match="quaternion: not a unit quaternion"):
            f.update(bad)
        f.update((1.0, 0.0, 0.0, 0.0))
        with pytest.raises(PrimitiveInputError, match="quaternion"):
            f.update(bad)  # after the first sample as well
    f = RotationDirectionFilter(DT)
    f.update((1.0 + 5e-4, 0.0, 0.0, 0.0))  # within the tolerance: normalised, as check_quaternion does
    with pytest.raises(PrimitiveInputError, match="quaternion"):
        f.update((1.0, math.inf, 0.0, 0.0))


def test_frame_refuses_a_tangent_of_length_below_its_threshold_saying_so() -> None:
    """1e-13 is not zero: the message said 'expected a finite non-zero vector' and the docstring 'any
    non-zero length'; the threshold (1e-12) is what the code applies."""
    with pytest.raises(PrimitiveInputError, match=r"tangent: expected a finite vector of length > 1e-12"):
        frame_from_tangent((1e-13, 0.0, 0.0))
    np.testing.assert_allclose(frame_from_tangent((1e-11, 0.0, 0.0))[:, 0], [1.0, 0.0, 0.0])


@pytest.mark.parametrize(
    "kwargs",
    [{"gain": "300"}, {"rest_threshold": None}, {"reversal_angle": "120"}, {"smoothing_time": None}],
)
def test_settings_name_a_value_that_is_no_number(kwargs: dict) -> None:
    # a str or None raised TypeError ('must be real number, not str'), naming no setting
    (name,) = kwargs
    with pytest.raises(PrimitiveInputError, match=name):
        DirectionFilterSettings(**kwargs)


@pytest.mark.parametrize("dt", ["0.001", None])
def test_filters_name_a_dt_that_is_no_number(dt: object) -> None:
    for cls in (DirectionFilter, RotationDirectionFilter):
        with pytest.raises(PrimitiveInputError, match="dt: expected a finite value > 0"):
            cls(dt)  # type: ignore[arg-type]
