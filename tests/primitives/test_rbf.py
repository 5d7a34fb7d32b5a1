"""Properties of the RBF phase signals (Sec. III; method.md §3): fit accuracy, evaluation at the mapped
phase of a reverse execution, fast paths equal to the plain formula, exact serialisation, bad input."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from numpy.typing import NDArray

from takeapart.primitives import (
    CartesianDMP,
    PhaseSignal,
    PhaseSignalStack,
    PrimitiveInputError,
    kernel_centers,
    kernel_widths,
    rbf_activations,
    reverse_phase,
)
from takeapart.primitives.quaternion import quat_exp

RATE = 1000.0
DURATION = 3.0


def _edge() -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """A recorded edge: times, positions, quaternions and a contact force profile along it."""
    t = np.arange(round(DURATION * RATE) + 1) / RATE
    s = t / DURATION
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    p = np.column_stack([0.08 * s, 0.04 * np.sin(np.pi * s), 0.01 * s])
    q = quat_exp(0.5 * math.radians(60.0) * s[:, None] * np.array([0.0, 0.0, 1.0]))
    # friction against the motion, a bump where the part passes a ridge, a preload
    force = np.column_stack(
        [
            -4.0 * np.tanh(50 * np.gradient(p[:, 0], t)),
            6.0 * np.exp(-(((s - 0.55) / 0.08) ** 2)),
            -2.0 + 1.5 * s,
        ]
    )
    rng = np.random.default_rng(5)
    return t, p, q, force + rng.normal(0.0, 0.2, force.shape)


@pytest.fixture(scope="module")
def edge() -> tuple[NDArray, NDArray, NDArray, NDArray]:
    return _edge()


@pytest.fixture(scope="module")
def dmp(edge: tuple) -> CartesianDMP:
    t, p, q, _ = edge
    return CartesianDMP.fit(t, p, q)


def _phase(dmp: CartesianDMP, t: NDArray) -> NDArray:
    return np.exp(-dmp.alpha_x * t / dmp.tau)


def test_force_profile_within_5_percent_of_its_range(edge: tuple, dmp: CartesianDMP) -> None:
    t, _, _, force = edge
    x = _phase(dmp, t)
    sig = PhaseSignal.fit_on(dmp, x, force)
    assert sig.dim == 3
    np.testing.assert_array_equal(sig.centers, dmp.centers)
    clean = _edge_clean_force()
    err = sig.signal(x) - clean
    rms = np.sqrt(np.mean(err**2, axis=0))
    ranges = clean.max(axis=0) - clean.min(axis=0)
    assert np.all(rms <= 0.05 * ranges), (rms, ranges)


def _edge_clean_force() -> NDArray:
    t = np.arange(round(DURATION * RATE) + 1) / RATE
    s = t / DURATION
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    px = 0.08 * s
    return np.column_stack(
        [
            -4.0 * np.tanh(50 * np.gradient(px, t)),
            6.0 * np.exp(-(((s - 0.55) / 0.08) ** 2)),
            -2.0 + 1.5 * s,
        ]
    )


def test_reverse_execution_reads_the_force_recorded_at_the_same_place(edge: tuple, dmp: CartesianDMP) -> None:
    t, p, _, force = edge
    sig = PhaseSignal.fit_on(dmp, _phase(dmp, t), force)
    rev = dmp.reversed()
    back = rev.rollout(1e-3)
    mapped = reverse_phase(back.phase, dmp.alpha_x)
    at_mapped = sig.signal(mapped)
    # the force recorded where the reverse execution is (nearest recorded sample of the path)
    nearest = np.argmin(np.linalg.norm(back.positions[:, None, :] - p[None, ::5, :], axis=2), axis=1) * 5
    clean = _edge_clean_force()
    recorded_here = clean[nearest]
    moving = np.linalg.norm(back.velocities, axis=1) > 2e-3  # where "the same place" is well defined
    err = (at_mapped - recorded_here)[moving]
    rms = np.sqrt(np.mean(err**2, axis=0))
    ranges = clean.max(axis=0) - clean.min(axis=0)
    assert np.all(rms <= 0.05 * ranges), (rms, ranges)
    # and the mapping is what makes it so: reading at the unmapped reverse phase is wrong
    wrong = np.sqrt(np.mean(((sig.signal(back.phase) - recorded_here)[moving]) ** 2, axis=0))
    assert wrong[1] > 0.2 * ranges[1]


def test_scalar_and_vector_evaluation_agree(edge: tuple, dmp: CartesianDMP) -> None:
    t, _, _, force = edge
    sig = PhaseSignal.fit_on(dmp, _phase(dmp, t), force)
    xs = np.concatenate([np.linspace(0.0, 1.2, 301), [1e-300, math.exp(-2.0)]])
    vec = sig.signal(xs)
    assert vec.shape == (len(xs), 3)
    for x, v in zip(xs, vec, strict=True):
        np.testing.assert_allclose(sig.signal(float(x)), v, rtol=1e-10, atol=1e-10)
    assert np.all(np.isfinite(vec))


def test_stack_equals_the_signals_one_by_one(edge: tuple, dmp: CartesianDMP) -> None:
    t, _, _, force = edge
    x = _phase(dmp, t)
    rng = np.random.default_rng(9)
    sigs = [PhaseSignal.fit_on(dmp, x, force), PhaseSignal.fit_on(dmp, x, rng.normal(size=(len(t), 3)))]
    sigs.append(PhaseSignal.fit_on(dmp, x, np.sin(3 * t)))
    stack = PhaseSignalStack(sigs)
    for xv in (1.0, 0.7, 0.3, 0.14, 0.01):
        parts = stack.signals(xv)
        assert [len(pv) for pv in parts] == [3, 3, 1]
        for s, pv in zip(sigs, parts, strict=True):
            np.testing.assert_allclose(pv, s.signal(xv), rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(stack.signal(xv), np.concatenate(parts))


def test_stack_refuses_different_kernels(edge: tuple, dmp: CartesianDMP) -> None:
    t, _, _, force = edge
    x = _phase(dmp, t)
    c = kernel_centers(25, 2.0)
    a = PhaseSignal.fit_on(dmp, x, force)
    b = PhaseSignal.fit(x, force, centers=c, widths=kernel_widths(c))
    with pytest.raises(PrimitiveInputError, match=r"signals\[1\]"):
        PhaseSignalStack([a, b])


def test_activations_are_a_partition_of_unity_and_match_the_formula() -> None:
    c = kernel_centers(20, 2.0)
    h = kernel_widths(c)
    assert np.all(np.diff(c) < 0)
    assert h[-1] == h[-2]
    assert h[0] == pytest.approx((c[1] - c[0]) ** -2)
    x = np.linspace(math.exp(-2.0), 1.0, 50)
    a = rbf_activations(x, c, h)
    np.testing.assert_allclose(a.sum(axis=1), 1.0, rtol=1e-14)
    raw = rbf_activations(x, c, h, normalize=False)
    np.testing.assert_allclose(raw[7], np.exp(-h * (x[7] - c) ** 2), rtol=1e-14)
    # beyond the centres: held at the edge, never NaN
    np.testing.assert_array_equal(rbf_activations(0.0, c, h), rbf_activations(c[-1], c, h))


def test_a_ridge_fit_is_the_regularised_least_squares() -> None:
    """``ridge`` adds λ‖w‖² to the squared residual: the weights solve (AᵀA + λI) w = Aᵀy. Over samples
    that cover only part of the phase (kernels with nothing under them) the plain fit's weights run to
    10⁵; the ridge keeps them of the signal's size."""
    c = kernel_centers(30, 2.0)
    h = kernel_widths(c)
    x = np.linspace(1.0, 0.6, 200)
    y = np.sin(5.0 * x)
    a = rbf_activations(x, c, h)
    ridge = 1e-3
    expected = np.linalg.solve(a.T @ a + ridge * np.eye(30), a.T @ y[:, None])
    sig = PhaseSignal.fit(x, y, centers=c, widths=h, ridge=ridge)
    np.testing.assert_allclose(sig.weights, expected, rtol=1e-9, atol=1e-12)
    assert np.abs(sig.weights).max() < 10.0
    plain = PhaseSignal.fit(x, y, centers=c, widths=h)
    assert np.abs(plain.signal(x)[:, 0] - y).max() < 0.05  # the plain fit still fits the samples
    assert np.abs(plain.weights).max() > 1e3


def test_round_trip_is_exact(edge: tuple, dmp: CartesianDMP) -> None:
    t, _, _, force = edge
    sig = PhaseSignal.fit_on(dmp, _phase(dmp, t), force)
    again = PhaseSignal.from_dict(sig.to_dict())
    xs = np.linspace(0.1, 1.0, 97)
    np.testing.assert_array_equal(sig.signal(xs), again.signal(xs))
    assert all(np.array_equal(sig.signal(v), again.signal(v)) for v in xs)
    listed = {k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in sig.to_dict().items()}
    np.testing.assert_array_equal(PhaseSignal.from_dict(listed).signal(xs), sig.signal(xs))


@pytest.mark.parametrize(
    ("phase", "values", "argument"),
    [
        (np.linspace(1, 0.2, 100), np.zeros((99, 3)), "values"),
        (np.linspace(1, 0.2, 10), np.zeros((10, 3)), "phase: 10 samples are fewer than the 30 kernels"),
        (np.where(np.arange(100) == 3, np.nan, np.linspace(1, 0.2, 100)), np.zeros((100, 3)), "phase"),
        (np.linspace(1, 0.2, 100), np.full((100, 3), np.nan), "values"),
        (np.zeros((100, 2)), np.zeros((100, 3)), "phase"),
    ],
)
def test_fit_refuses_bad_input_by_name(
    dmp: CartesianDMP, phase: NDArray, values: NDArray, argument: str
) -> None:
    with pytest.raises(PrimitiveInputError, match=argument):
        PhaseSignal.fit_on(dmp, phase, values)


def test_from_dict_refuses_another_kind(dmp: CartesianDMP) -> None:
    with pytest.raises(PrimitiveInputError, match="kind"):
        PhaseSignal.from_dict(dmp.to_dict())


_FIT_SCRIPT = """
import hashlib
import numpy as np
from takeapart.primitives.rbf import PhaseSignal
rng = np.random.default_rng(0)
x = np.exp(-2.0 * np.linspace(0.0, 1.0, 6832))  # the size of a bulb edge's fit that differed
values = np.cumsum(rng.standard_normal((6832, 6)), axis=0)
c = np.exp(-2.0 * np.linspace(0.0, 1.0, 69))
h = np.r_[np.diff(c) ** -2.0, np.diff(c)[-1] ** -2.0]
s = PhaseSignal.fit(x, values, centers=c, widths=h)
print(hashlib.sha256(s.weights.tobytes() + s.signal(x).tobytes()).hexdigest())
"""


def test_a_fit_is_bit_identical_for_any_number_of_blas_threads() -> None:
    # joblib's workers run one BLAS thread each, the main process one a core: a skill learned with
    # --jobs 1 and --jobs 2 must be the same file (with ``a.T @ b`` these hashes differed).
    def digest(threads: int) -> str:
        env = {**os.environ, "OPENBLAS_NUM_THREADS": str(threads), "OMP_NUM_THREADS": str(threads)}
        proc = subprocess.run(
            [sys.executable, "-c", _FIT_SCRIPT],
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
            check=True,
        )
        return proc.stdout.strip()

    assert digest(1) == digest(2) == digest(4)


@pytest.mark.parametrize(
    ("x", "centers", "widths", "expected"),
    [
        (0.5, [1.0, 0.5], [1.0, 1.0, 1.0], "same shape"),  # was a broadcasting error
        (0.5, [], [], "same shape"),  # was "zero-size array to reduction operation"
        (0.5, [1.0, 0.5], [1.0, -1.0], "positive"),  # was accepted
        (float("nan"), [1.0, 0.5], [1.0, 1.0], "finite phase"),
        ([[0.5]], [1.0, 0.5], [1.0, 1.0], "finite phase"),
    ],
)
def test_rbf_activations_refuse_what_they_cannot_evaluate(x, centers, widths, expected) -> None:
    with pytest.raises(PrimitiveInputError, match=expected):
        rbf_activations(x, centers, widths)


def test_a_phase_signal_refuses_a_phase_that_is_not_finite() -> None:
    x = np.linspace(1.0, 0.05, 50)
    c = kernel_centers(10, 3.0)
    sig = PhaseSignal.fit(x, np.sin(x), centers=c, widths=kernel_widths(c))
    with pytest.raises(PrimitiveInputError, match="finite phase"):
        sig.signal(float("nan"))
    with pytest.raises(PrimitiveInputError, match="finite phase"):
        sig.signal(np.full((3, 1), 0.5))


@pytest.mark.parametrize("n", [math.nan, math.inf, None, "20"])
def test_kernel_centers_refuse_a_count_that_is_no_integer_by_name(n: object) -> None:
    # NaN raised "cannot convert float NaN to integer", inf an OverflowError (no ValueError at all)
    with pytest.raises(PrimitiveInputError, match="n_kernels: expected an integer ≥ 2"):
        kernel_centers(n, 2.0)  # type: ignore[arg-type]


@pytest.mark.parametrize("ridge", [None, "0.1", -1.0, math.nan])
def test_phase_signal_fit_refuses_a_bad_ridge_by_name(ridge: object) -> None:
    x = np.linspace(1.0, 0.05, 50)
    c = kernel_centers(10, 3.0)
    with pytest.raises(PrimitiveInputError, match="ridge: expected a finite value ≥ 0"):
        PhaseSignal.fit(x, np.sin(x), centers=c, widths=kernel_widths(c), ridge=ridge)  # type: ignore[arg-type]


def test_a_stack_refuses_a_phase_that_is_not_finite_as_its_signals_do() -> None:
    x = np.linspace(1.0, 0.05, 50)
    c = kernel_centers(10, 3.0)
    stack = PhaseSignalStack([PhaseSignal.fit(x, np.sin(x), centers=c, widths=kernel_widths(c))])
    for bad in (math.nan, math.inf, -math.inf):  # were NaN signals, and the values at x = 1 or e^{−α_x}
        with pytest.raises(PrimitiveInputError, match="finite phase"):
            stack.signal(bad)
        with pytest.raises(PrimitiveInputError, match="finite phase"):
            stack.signals(bad)


@pytest.mark.parametrize("centers", [[1.0], [1.0, 1.0, 0.5], [1.0, np.nan], [[1.0, 0.5]]])
def test_kernel_widths_refuse_centres_that_give_no_finite_widths(centers: list) -> None:
    # one centre was an IndexError; two equal gave an infinite width and NaN activations at the centre
    with pytest.raises(PrimitiveInputError, match="centers: expected shape"):
        kernel_widths(centers)


@pytest.mark.parametrize(
    ("centers", "widths", "gap"),
    [
        ([1.0, 0.0], [1e6, 1e6], 0.5),  # far apart for their widths: nothing between them
        ([0.2, 1.0, 0.6], [1e5, 1e3, 1e5], 0.4),  # unsorted; the narrow pair 0.2, 0.6 leaves 0.4 bare
    ],
)
def test_kernels_that_leave_a_gap_between_their_centres_are_refused(
    centers: list[float], widths: list[float], gap: float
) -> None:
    """A skill file's widths edited to make the kernels not overlap: at phases between them every
    activation was 0, and the signal NaN (0/0) in the middle of an assembly."""
    n = len(centers)
    with pytest.raises(PrimitiveInputError, match=f"at phase {gap:g} every kernel is 0"):
        PhaseSignal(np.zeros((n, 1)), centers, widths)
    with pytest.raises(PrimitiveInputError, match="every kernel is 0"):
        rbf_activations(0.5, centers, widths)
    # a broad kernel covers what narrow neighbours leave bare; overlapping kernels pass, the defaults too
    PhaseSignal(np.zeros((3, 1)), [0.2, 1.0, 0.6], [10.0, 1e5, 1e5])
    for n_kernels, alpha_x in ((2, 1.0), (3, 8.0), (30, 1.0), (200, 6.0)):
        c = kernel_centers(n_kernels, alpha_x)
        PhaseSignal(np.zeros((n_kernels, 1)), c, kernel_widths(c))
