"""Radial basis functions on the DMP phase, and signals encoded with them (Sec. III of the paper).

The kernels are those of the DMP's forcing term (method.md §3, as in Ude et al. 2014), for
``i = 1 … N``::

    ψ_i(x) = exp(−h_i (x − c_i)²),   c_i = exp(−α_x (i−1)/(N−1)),   h_i = (c_{i+1} − c_i)^−2,  h_N = h_{N−1}

so the centres are equally spaced in *time* over the recorded duration. A :class:`PhaseSignal` encodes a
vector signal (force, torque, tangent direction) on the same phase as its DMP, without the DMP's ``x``
factor::

    s(x) = Σ w_i ψ_i(x) / Σ ψ_i(x)

It is never reversed: a reverse execution evaluates it at the mapped forward phase
(:func:`takeapart.primitives.dmp.reverse_phase`).

Outside ``[c_N, c_1]`` the normalised activations are held at their edge values (the phase is clamped),
which is the limit the normalised kernels tend to anyway and keeps ``Σ ψ_i`` away from underflow when a
DMP runs on past its duration and ``x → 0``.

Evaluation at one phase is the inner loop of a 1 kHz controller, so it is engineered: the exponents are
a precomputed quadratic in ``x`` (one small product into a preallocated buffer, one in-place ``exp``), and
the weighted sum and the normaliser come out of one matrix–vector product with a row of ones appended to
the weights.
:class:`PhaseSignalStack` evaluates several signals (force, torque, tangent) with a single product.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from takeapart.primitives._errors import PrimitiveInputError

__all__ = [
    "HasKernels",
    "PhaseSignal",
    "PhaseSignalStack",
    "kernel_centers",
    "kernel_widths",
    "rbf_activations",
]


_MIN_EXPONENT = -300.0
"""Kernels whose exponent is below this are exactly 0 in :func:`rbf_activations`: nothing next to the
nearest kernel's ≳ 0.78, but never a subnormal number, nor a product of two (the Gram matrix of the fit),
which slow every operation they enter; a design matrix with subnormals made the least squares 2–40×
slower here."""


def kernel_centers(n_kernels: int, alpha_x: float) -> NDArray[np.float64]:
    """Centres ``c_i = exp(−α_x (i−1)/(N−1))``, shape ``(N,)``, decreasing from 1 to ``e^{−α_x}``."""
    _check_n_kernels(n_kernels)
    if not (np.isfinite(alpha_x) and alpha_x > 0.0):
        raise PrimitiveInputError(f"alpha_x: expected a finite value > 0, got {alpha_x!r}")
    return np.exp(-alpha_x * np.arange(int(n_kernels), dtype=np.float64) / (int(n_kernels) - 1))


def _check_n_kernels(n_kernels: float) -> None:
    """Refuse anything but an integer ≥ 2 (NaN and inf raised ValueError and OverflowError unnamed)."""
    try:
        good = int(n_kernels) == n_kernels and n_kernels >= 2
    except (TypeError, ValueError, OverflowError):
        good = False
    if not good:
        raise PrimitiveInputError(f"n_kernels: expected an integer ≥ 2, got {n_kernels!r}")


def _checked_ridge(ridge: float) -> float:
    """``ridge`` as a float, or a PrimitiveInputError naming it (a str or None raised a TypeError)."""
    try:
        good = not isinstance(ridge, str | bytes) and math.isfinite(ridge) and ridge >= 0.0
    except TypeError:
        good = False
    if not good:
        raise PrimitiveInputError(f"ridge: expected a finite value ≥ 0, got {ridge!r:.60}")
    return float(ridge)


def kernel_widths(centers: npt.ArrayLike) -> NDArray[np.float64]:
    """Widths ``h_i = (c_{i+1} − c_i)^−2`` with ``h_N = h_{N−1}``; shape ``(N,)``.

    Raises:
        PrimitiveInputError: not a 1-D array of at least 2 finite centres, or two successive centres
            equal (their width would be infinite).
    """
    c = np.asarray(centers, dtype=np.float64)
    # one centre was an IndexError; equal ones gave infinite widths, hence NaN activations
    if c.ndim != 1 or len(c) < 2 or not np.all(np.isfinite(c)) or np.any(np.diff(c) == 0.0):
        raise PrimitiveInputError(
            f"centers: expected shape (N,), N ≥ 2, of finite values, no two successive equal; got {c!r:.80}"
        )
    h = np.empty_like(c)
    h[:-1] = np.diff(c) ** -2
    h[-1] = h[-2]
    return h


def rbf_activations(
    x: npt.ArrayLike, centers: npt.ArrayLike, widths: npt.ArrayLike, *, normalize: bool = True
) -> NDArray[np.float64]:
    """Kernel activations ``ψ_i(x)``, by default normalised to ``ψ_i / Σ_j ψ_j``.

    Args:
        x: phase, a scalar or shape ``(T,)``; clamped to ``[min c, max c]`` (see the module docstring).
        centers: ``c_i``, shape ``(N,)``.
        widths: ``h_i``, shape ``(N,)``.
        normalize: divide by the sum over kernels.

    Returns:
        Shape ``(N,)`` for a scalar ``x``, ``(T, N)`` for an array.

    Raises:
        PrimitiveInputError: kernels of other shapes, a width that is not positive, or a phase that is
            not finite or has more than one dimension.
    """
    c = np.asarray(centers, dtype=np.float64)
    h = np.asarray(widths, dtype=np.float64)
    if c.ndim != 1 or c.shape != h.shape or c.size == 0:
        raise PrimitiveInputError(
            f"centers, widths: expected two arrays of the same shape (N,), N ≥ 1; got {c.shape} and {h.shape}"
        )
    if not np.all(h > 0.0):
        raise PrimitiveInputError("widths: expected positive values")
    if normalize:
        _check_coverage(c, h)
    xs = np.asarray(x, dtype=np.float64)
    if xs.ndim > 1 or not np.all(np.isfinite(xs)):
        raise PrimitiveInputError(f"x: expected a finite phase, a scalar or shape (T,); got shape {xs.shape}")
    xs = np.clip(xs, c.min(), c.max())
    exponent = -h * (xs[..., np.newaxis] - c) ** 2
    psi: NDArray[np.float64] = np.exp(exponent)
    psi[exponent < _MIN_EXPONENT] = 0.0
    if normalize:
        psi /= psi.sum(axis=-1, keepdims=True)
    return psi


class HasKernels(Protocol):
    """Anything carrying the kernels of a phase (a :class:`~takeapart.primitives.dmp.CartesianDMP`)."""

    @property
    def centers(self) -> NDArray[np.float64]: ...

    @property
    def widths(self) -> NDArray[np.float64]: ...


def _as_kernels(centers: npt.ArrayLike, widths: npt.ArrayLike) -> tuple[NDArray[np.float64], ...]:
    c = np.array(centers, dtype=np.float64)
    h = np.array(widths, dtype=np.float64)
    if c.ndim != 1 or c.shape != h.shape or len(c) < 2:
        raise PrimitiveInputError(
            f"centers, widths: expected two arrays of the same shape (N,), N ≥ 2; got {c.shape} and {h.shape}"
        )
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(h)) and np.all(h > 0.0)):
        raise PrimitiveInputError("centers, widths: expected finite values and positive widths")
    with np.errstate(over="ignore"):
        exponent = h * c * c  # the largest coefficient of the exponents −h (x − c)²
    if not np.all(np.isfinite(exponent)):
        raise PrimitiveInputError(
            "centers, widths: the kernels' exponents h c² overflow; expected smaller values"
        )
    _check_coverage(c, h)
    c.setflags(write=False)
    h.setflags(write=False)
    return c, h


def _check_coverage(c: NDArray[np.float64], h: NDArray[np.float64]) -> None:
    """Refuse kernels that leave a phase between two neighbouring centres where every exponent is below
    :data:`_MIN_EXPONENT` (all activations 0, so the normalised ones 0/0: a skill file's widths edited
    to 1e6). Checked where the neighbours' exponents are equal, the lowest point of the two."""
    order = np.argsort(c)
    cs, rs = c[order], np.sqrt(h[order])
    x = (rs[:-1] * cs[:-1] + rs[1:] * cs[1:]) / (rs[:-1] + rs[1:])
    best = np.max(-h * (x[:, np.newaxis] - c) ** 2, axis=1, initial=-math.inf)
    low = np.flatnonzero(best < _MIN_EXPONENT)
    if low.size:
        raise PrimitiveInputError(
            f"centers, widths: at phase {x[low[0]]:.6g} every kernel is 0 (the normalised activations "
            "would be 0/0); expected kernels that overlap between their centres"
        )


def _validate_samples(
    phase: npt.ArrayLike, values: npt.ArrayLike, n_kernels: int
) -> tuple[NDArray[np.float64], ...]:
    x = np.asarray(phase, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if x.ndim != 1:
        raise PrimitiveInputError(f"phase: expected shape (T,), got {x.shape}")
    if v.ndim == 1:
        v = v[:, np.newaxis]
    if v.ndim != 2 or len(v) != len(x):
        raise PrimitiveInputError(
            f"values: expected shape (T, dim) with T = len(phase) = {len(x)}, got {np.shape(values)}"
        )
    if len(x) < n_kernels:
        raise PrimitiveInputError(f"phase: {len(x)} samples are fewer than the {n_kernels} kernels")
    for name, arr in (("phase", x), ("values", v)):
        if not np.all(np.isfinite(arr)):
            raise PrimitiveInputError(f"{name}: contains NaN or infinite values")
    return x, v


class _Evaluator:
    """Fast scalar evaluation of ``[Σ w ψ; Σ ψ]`` for given kernels and stacked weights ``(dim, N)``.

    The exponents ``−h (x − c)² = a x² + b x + c0`` (``a = −h``, ``b = 2 h c``, ``c0 = −h c²``) come out of
    one ``(N, 3) @ (3,)`` product, then one in-place ``exp`` and one ``(dim + 1, N) @ (N,)`` product: three
    numpy calls, whose overhead, not their arithmetic, is the cost at N ≈ 100. Subnormal kernels are
    harmless here (100 numbers); only the fit's large products need :data:`_MIN_EXPONENT`.
    """

    __slots__ = ("_buf", "_hi", "_lo", "_poly", "_quad", "_w_aug")

    def __init__(
        self, centers: NDArray[np.float64], widths: NDArray[np.float64], w_rows: NDArray[np.float64]
    ):
        self._quad = np.ascontiguousarray(
            np.column_stack([-widths, 2.0 * widths * centers, -widths * centers**2])
        )
        self._poly = np.ones(3)
        self._lo = float(centers.min())
        self._hi = float(centers.max())
        self._w_aug = np.ascontiguousarray(np.vstack([w_rows, np.ones((1, len(centers)))]))
        self._buf = np.empty(len(centers))

    def __call__(self, x: float) -> NDArray[np.float64]:
        """Return ``[Σ w_d ψ for each row d] + [Σ ψ]``, shape ``(dim + 1,)``."""
        x = self._hi if x > self._hi else (self._lo if x < self._lo else x)
        poly = self._poly
        poly[0] = x * x
        poly[1] = x
        buf = self._buf
        np.dot(self._quad, poly, out=buf)
        np.exp(buf, out=buf)
        out: NDArray[np.float64] = self._w_aug @ buf
        return out


def _signals_at(evaluate: _Evaluator, x: float) -> NDArray[np.float64]:
    """The normalised signals ``evaluate`` gives at the scalar phase ``x``, which must be finite (NaN
    came out as NaN signals, inf as the values at x = 1)."""
    xf = float(x)
    if not math.isfinite(xf):
        raise PrimitiveInputError(f"x: expected a finite phase, got {xf}")
    out = evaluate(xf)
    value: NDArray[np.float64] = out[:-1] / out[-1]
    return value


class PhaseSignal:
    """A vector signal encoded on the DMP phase: ``s(x) = Σ w_i ψ_i(x) / Σ ψ_i(x)`` (Sec. III).

    Attributes:
        weights: ``w_i``, shape ``(N, dim)`` (read-only).
        centers: ``c_i``, shape ``(N,)`` (read-only).
        widths: ``h_i``, shape ``(N,)`` (read-only).
    """

    __slots__ = ("_eval", "centers", "weights", "widths")

    def __init__(self, weights: npt.ArrayLike, centers: npt.ArrayLike, widths: npt.ArrayLike) -> None:
        self.centers, self.widths = _as_kernels(centers, widths)
        # C order always: the BLAS summation order, hence the last bits of every value, follow the layout
        w = np.array(weights, dtype=np.float64, order="C")
        if w.ndim != 2 or w.shape[0] != len(self.centers):
            raise PrimitiveInputError(
                f"weights: expected shape (N, dim) with N = {len(self.centers)} kernels, got {w.shape}"
            )
        if not np.all(np.isfinite(w)):
            raise PrimitiveInputError("weights: contains NaN or infinite values")
        w.setflags(write=False)
        self.weights = w
        self._eval = _Evaluator(self.centers, self.widths, w.T)

    @classmethod
    def fit(
        cls,
        phase: npt.ArrayLike,
        values: npt.ArrayLike,
        *,
        centers: npt.ArrayLike,
        widths: npt.ArrayLike,
        ridge: float = 0.0,
    ) -> PhaseSignal:
        """Least-squares fit of the weights to samples of the signal.

        Args:
            phase: phase of each sample, shape ``(T,)`` (any order; need not be uniform).
            values: the signal, shape ``(T, dim)`` or ``(T,)`` (then ``dim = 1``).
            centers: kernel centres, shape ``(N,)``.
            widths: kernel widths, shape ``(N,)``.
            ridge: Tikhonov regularisation ``λ ‖w‖²`` added to the squared residual (0: plain
                least squares).

        Raises:
            PrimitiveInputError: mismatched lengths, fewer samples than kernels, NaN.
        """
        c, h = _as_kernels(centers, widths)
        x, v = _validate_samples(phase, values, len(c))
        ridge = _checked_ridge(ridge)
        design = rbf_activations(x, c, h)
        return cls(_least_squares(design, v, ridge), c, h)

    @classmethod
    def fit_on(
        cls, kernels: HasKernels, phase: npt.ArrayLike, values: npt.ArrayLike, *, ridge: float = 0.0
    ) -> PhaseSignal:
        """:meth:`fit` with the kernels of ``kernels`` (typically the edge's ``CartesianDMP``)."""
        return cls.fit(phase, values, centers=kernels.centers, widths=kernels.widths, ridge=ridge)

    @property
    def dim(self) -> int:
        """Dimension of the signal."""
        return int(self.weights.shape[1])

    @property
    def n_kernels(self) -> int:
        """Number of kernels ``N``."""
        return len(self.centers)

    def signal(self, x: npt.ArrayLike) -> NDArray[np.float64]:
        """Evaluate ``s(x)``: shape ``(dim,)`` for a scalar phase, ``(T, dim)`` for an array of phases."""
        if np.ndim(x) == 0:
            return _signals_at(self._eval, x)  # type: ignore[arg-type]
        # einsum, not @: the same values for any number of BLAS threads (see _fixed_order_product)
        values: NDArray[np.float64] = np.einsum(
            "tn,nd->td", rbf_activations(x, self.centers, self.widths), self.weights
        )
        return values

    def to_dict(self) -> dict[str, Any]:
        """Plain arrays and numbers; ``PhaseSignal.from_dict(s.to_dict())`` evaluates bit-identically."""
        return {
            "kind": "PhaseSignal",
            "version": 1,
            "weights": np.array(self.weights),
            "centers": np.array(self.centers),
            "widths": np.array(self.widths),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> PhaseSignal:
        """Inverse of :meth:`to_dict`; refuses a dict of another kind or with a missing key."""
        _check_dict(d, "PhaseSignal", ("weights", "centers", "widths"))
        return cls(d["weights"], d["centers"], d["widths"])

    def __repr__(self) -> str:
        return f"PhaseSignal(dim={self.dim}, n_kernels={self.n_kernels})"


class PhaseSignalStack:
    """Several :class:`PhaseSignal` on the same kernels, evaluated with one matrix–vector product.

    ``stack.signals(x)`` returns one array per signal, in order; ``stack.signal(x)`` the concatenation.
    """

    __slots__ = ("_eval", "_slices", "signals_")

    def __init__(self, signals: Sequence[PhaseSignal]) -> None:
        if len(signals) == 0:
            raise PrimitiveInputError("signals: expected at least one PhaseSignal")
        first = signals[0]
        for i, s in enumerate(signals):
            if not (np.array_equal(s.centers, first.centers) and np.array_equal(s.widths, first.widths)):
                raise PrimitiveInputError(f"signals[{i}]: its kernels differ from those of signals[0]")
        self.signals_ = tuple(signals)
        bounds = np.cumsum([0] + [s.dim for s in signals])
        self._slices = tuple(slice(int(a), int(b)) for a, b in itertools.pairwise(bounds))
        w_rows = np.vstack([s.weights.T for s in signals])
        self._eval = _Evaluator(first.centers, first.widths, w_rows)

    def signal(self, x: float) -> NDArray[np.float64]:
        """All signals at phase ``x``, concatenated: shape ``(Σ dim,)``.

        Raises:
            PrimitiveInputError: ``x`` not finite, as :meth:`PhaseSignal.signal`.
        """
        return _signals_at(self._eval, x)

    def signals(self, x: float) -> tuple[NDArray[np.float64], ...]:
        """Each signal at phase ``x``: a tuple of arrays of shape ``(dim_k,)`` (views of one array)."""
        s = self.signal(x)
        return tuple(s[sl] for sl in self._slices)


def _fixed_order_product(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """``a.T @ b`` summed in one fixed order (numpy's own loops, not BLAS).

    BLAS splits a long product over its threads, and a float sum's last bits depend on how it was split:
    with ``a.T @ b`` the same learning run saved different DMP weights (by ~1e-15) with ``--jobs 1``
    (the main process, one BLAS thread per core) and ``--jobs 2`` (joblib's workers, one thread each).
    A few milliseconds a fit, a few fits an edge.
    """
    out: NDArray[np.float64] = np.einsum("ti,tj->ij", a, b)
    return out


def _least_squares(
    design: NDArray[np.float64], targets: NDArray[np.float64], ridge: float
) -> NDArray[np.float64]:
    """``argmin_W ‖design W − targets‖² + ridge ‖W‖²``; shapes ``(T, N)``, ``(T, D)`` → ``(N, D)``.

    Solved through the normal equations (Cholesky): the normalised kernels make the design matrix very
    well conditioned (condition number ≈ 50 for N = 100 on a 10 s edge, so ≈ 2500 for the Gram matrix,
    far from losing digits that matter), and this is several times faster than an SVD. Falls back to
    ``lstsq`` if the Gram matrix is singular (kernels with no samples under them and no ridge).

    The products are :func:`_fixed_order_product`, so a fit is bit-identical whatever the number of
    BLAS threads (``--jobs``, the machine's cores).
    """
    import scipy.linalg as sla  # here, not at the top: --help needs none of scipy

    gram = _fixed_order_product(design, design)
    if ridge > 0.0:
        gram[np.diag_indices_from(gram)] += ridge
    rhs = _fixed_order_product(design, targets)
    try:
        factor = sla.cho_factor(gram, check_finite=False)
        w = sla.cho_solve(factor, rhs, check_finite=False)
        if np.all(np.isfinite(w)):
            return np.asarray(w, dtype=np.float64)
    except np.linalg.LinAlgError:
        pass
    w, *_ = np.linalg.lstsq(design, targets, rcond=None)
    return np.asarray(w, dtype=np.float64)


def _check_dict(d: Mapping[str, Any], kind: str, keys: Sequence[str]) -> None:
    if not isinstance(d, Mapping):
        raise PrimitiveInputError(f"d: expected a mapping from to_dict(), got {type(d).__name__}")
    if d.get("kind") != kind:
        raise PrimitiveInputError(f"d['kind']: expected {kind!r}, got {d.get('kind')!r}")
    if d.get("version") != 1:
        raise PrimitiveInputError(f"d['version']: expected 1, got {d.get('version')!r}")
    missing = [k for k in keys if k not in d]
    if missing:
        raise PrimitiveInputError(f"d: missing key(s) {', '.join(missing)} for a {kind}")
