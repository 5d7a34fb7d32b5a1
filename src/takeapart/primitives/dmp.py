"""Cartesian dynamic movement primitives with unit quaternions (Ude et al. 2014; Sec. III–IV, method.md §3).

One canonical phase ``x`` drives position, orientation and every
:class:`~takeapart.primitives.rbf.PhaseSignal` of an edge::

    τ ẋ = −α_x x                                   x(0) = 1, τ = duration of the recorded edge
    τ ż = α_z (β_z (g_p − p) − z) + f_p(x)         τ ṗ = z
    τ η̇ = α_z (β_z · 2 log(g_q ∗ q̄) − η) + f_q(x)  q ← exp(Δt η / (2τ)) ∗ q
    f(x) = x · Σ w_i ψ_i(x) / Σ ψ_i(x)

(method.md §3, after Ude et al., ICRA 2014, whose Eq. 16 is the orientation system; ``log`` is Eq. 7 of
the paper, :func:`~.quaternion.quat_log`.)
Scaling matrices are the identity (method.md §3). ``z = τ ṗ`` and ``η = τ ω`` (ω in the world frame).

**Temporal scaling** (ref. [22] of the paper): every equation reads ``τ d(·)/dt = F(state)``, so running
with ``τ/ν`` is integrating with the step ``ν Δt``. :meth:`CartesianDMP.step` does exactly that, and
integrates the phase exactly (``x ← x exp(−α_x ν Δt / τ)``), so the path as a function of the phase does
not depend on ``ν``: the robot may slow down, stop (``ν = 0``) and resume without distorting it.

**Phase stopping** (optional; Ijspeert et al. 2013): given the measured pose, the step is further divided
by ``1 + α_px ‖p̃ − p‖² + α_pq ‖2 log(q̃ ∗ q̄)‖²``. method.md writes that factor on the phase equation
only; applying it to the phase alone lets the transformation system run on towards the point attractor
``g + f(x)/(α_z β_z)`` while ``x`` is held, i.e. leave the path. We apply it to the whole system, as a
temporal scaling, which satisfies method.md's phase equation *and* keeps the path.

**Integration**: semi-implicit Euler (``z`` then ``p`` with the new ``z``; ``η`` then ``q``), the
quaternion through the exponential map and renormalised each step.

**Reversal** (ref. [23]): a DMP run backwards in time is unstable, so :meth:`CartesianDMP.reversed` fits
a second DMP, with the same kernels and constants, to the time-reversed samples. It refits from this
DMP's own rollout rather than keeping the recorded samples: that rollout is the path a forward execution
actually follows (and is noise-free), and a DMP stays a handful of numbers. Its start is pinned to this
DMP's goal and its goal is this DMP's start. The phases map as ``x_f · x_r = e^{−α_x}``
(:func:`reverse_phase`), and :meth:`CartesianDMP.switch_state` moves a running execution from one to the
other with the pose unchanged and ``z_r = −z_f``, ``η_r = −η_f`` (the commanded velocity reverses).

**Why not movement_primitives' CartesianDMP**: it imitates well, but its ``step`` advances *time* and
recomputes the phase from time, so it has no temporal-scaling factor and no phase stopping (there is a
``# TODO tracking error``), and its phase is not exposed for other signals to share; it has no reversal or
switching; it differentiates the demonstration with ``np.gradient`` unfiltered, so measurement noise goes
straight into the forcing targets; and its canonical system and kernels (final phase 0.01, overlap 0.8)
are not those of method.md. ``benchmarks/dmp_vs_movement_primitives.py`` compares the two on the same
trajectory with the same number of weights.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from takeapart.primitives._errors import PrimitiveInputError
from takeapart.primitives.quaternion import (
    UNIT_NORM_TOLERANCE,
    check_quaternion,
    check_quaternions,
    make_sign_continuous,
    quat_conj,
    quat_log,
    quat_mul,
)
from takeapart.primitives.rbf import (
    _check_dict,
    _check_n_kernels,
    _checked_ridge,
    _Evaluator,
    _least_squares,
    kernel_centers,
    kernel_widths,
    rbf_activations,
)

__all__ = [
    "DEFAULTS",
    "CartesianDMP",
    "DMPDefaults",
    "DMPRollout",
    "DMPState",
    "default_n_kernels",
    "reverse_phase",
    "stable_step_ratio",
]


@dataclass(frozen=True)
class DMPDefaults:
    """Every default of the DMP layer, in one place (method.md §3). :data:`DEFAULTS` is the instance used."""

    alpha_z: float = 48.0
    """Gain of the transformation system; ``β_z = α_z/4`` makes it critically damped."""
    alpha_x: float = 2.0
    """Decay of the canonical system: the phase falls from 1 to ``e^{−α_x}`` over the duration τ."""
    kernels_per_second: float = 10.0
    """Kernels per second of recorded motion (``N = max(min_kernels, ⌈kernels_per_second · τ⌉)``)."""
    min_kernels: int = 20
    """Fewest kernels of a DMP, however short the edge."""
    filter_cutoff: float | None = 10.0
    """Cut-off (Hz) of the zero-phase low-pass (2nd-order Butterworth, forward and backward) applied to the
    resampled recording before differentiation; ``None`` disables it. Raised to the kernel rate ``N/τ``
    for short edges (the filter must not remove what the DMP can represent), skipped where it would
    exceed 0.8 of the Nyquist frequency."""
    ridge: float = 0.0
    """Tikhonov regularisation of the weight regression (0: plain least squares)."""
    alpha_px: float = 4.0e4
    """Phase-stopping gain on the position tracking error (m⁻²): 5 mm of error halves the speed."""
    alpha_pq: float = 100.0
    """Phase-stopping gain on the orientation tracking error (rad⁻²): 0.1 rad of error halves the speed."""
    refit_dt: float = 1.0e-3
    """Sampling period (s) of the rollout :meth:`CartesianDMP.reversed` refits on."""


DEFAULTS = DMPDefaults()


def default_n_kernels(duration: float) -> int:
    """``N = max(20, 10 per second of motion)`` (method.md §3) for an edge of ``duration`` seconds."""
    return max(DEFAULTS.min_kernels, math.ceil(DEFAULTS.kernels_per_second * duration - 1e-9))


def reverse_phase(x: npt.ArrayLike, alpha_x: float = DEFAULTS.alpha_x) -> NDArray[np.float64]:
    """Phase of the reverse DMP at the same place of the path: ``x_r = e^{−α_x} / x_f`` (ref. [23]).

    The map is its own inverse. Shape of ``x`` in and out (a 0-d array for a scalar).
    """
    mapped: NDArray[np.float64] = np.exp(-alpha_x) / np.asarray(x, dtype=np.float64)
    return mapped


class DMPState:
    """The integrator state of a running :class:`CartesianDMP` (mutable; :meth:`CartesianDMP.step`
    updates it in place).

    The four vectors are views of one array of 13 numbers, so that a step reads and writes the state
    with one call each (this is a 1 kHz inner loop); assigning to them copies into that array, and a
    view you hold follows the state as it is stepped (``.copy()`` it to keep a value).

    Attributes:
        x: phase, 1 at the start, ``e^{−α_x}`` after τ of nominal progress.
        position: commanded position ``p`` (m), shape ``(3,)``.
        quaternion: commanded orientation ``q``, wxyz, shape ``(4,)``. The goal term takes no hemisphere
            choice, so if you overwrite it, keep the sign it had (``q · q_old ≥ 0``); ``−q`` would make
            the DMP turn the long way round.
        z: scaled velocity ``τ ṗ``, shape ``(3,)``.
        eta: scaled angular velocity ``τ ω`` (world frame), shape ``(3,)``.
        time: wall-clock time integrated so far (advances by ``dt`` whatever ``ν``).
    """

    __slots__ = ("_buf", "time", "x")

    def __init__(
        self,
        x: float,
        position: npt.ArrayLike,
        quaternion: npt.ArrayLike,
        z: npt.ArrayLike = (0.0, 0.0, 0.0),
        eta: npt.ArrayLike = (0.0, 0.0, 0.0),
        time: float = 0.0,
    ) -> None:
        self.x = float(x)
        self.time = float(time)
        self._buf = np.empty(13)
        self.position = position
        self.quaternion = quaternion
        self.z = z
        self.eta = eta

    @property
    def position(self) -> NDArray[np.float64]:
        """``p``, shape ``(3,)`` (a view)."""
        return self._buf[0:3]

    @position.setter
    def position(self, value: npt.ArrayLike) -> None:
        self._buf[0:3] = value

    @property
    def quaternion(self) -> NDArray[np.float64]:
        """``q``, wxyz, shape ``(4,)`` (a view)."""
        return self._buf[3:7]

    @quaternion.setter
    def quaternion(self, value: npt.ArrayLike) -> None:
        self._buf[3:7] = value

    @property
    def z(self) -> NDArray[np.float64]:
        """``z = τ ṗ``, shape ``(3,)`` (a view)."""
        return self._buf[7:10]

    @z.setter
    def z(self, value: npt.ArrayLike) -> None:
        self._buf[7:10] = value

    @property
    def eta(self) -> NDArray[np.float64]:
        """``η = τ ω``, shape ``(3,)`` (a view)."""
        return self._buf[10:13]

    @eta.setter
    def eta(self, value: npt.ArrayLike) -> None:
        self._buf[10:13] = value

    def copy(self) -> DMPState:
        """An independent copy."""
        return DMPState(self.x, self.position, self.quaternion, self.z, self.eta, self.time)

    def __repr__(self) -> str:
        return (
            f"DMPState(x={self.x!r}, position={self.position.tolist()}, "
            f"quaternion={self.quaternion.tolist()}, z={self.z.tolist()}, eta={self.eta.tolist()}, "
            f"time={self.time!r})"
        )


@dataclass(frozen=True)
class DMPRollout:
    """An open-loop rollout of a :class:`CartesianDMP` at a fixed step.

    Attributes:
        times: shape ``(T,)``, from 0.
        phase: shape ``(T,)``.
        positions: shape ``(T, 3)``.
        quaternions: wxyz, shape ``(T, 4)``.
        velocities: ``ṗ = z/τ``, shape ``(T, 3)``.
        angular_velocities: ``ω = η/τ`` (world frame), shape ``(T, 3)``.
    """

    times: NDArray[np.float64]
    phase: NDArray[np.float64]
    positions: NDArray[np.float64]
    quaternions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    angular_velocities: NDArray[np.float64]


def _numbers(value: object, name: str, order: Literal["K", "C"] = "K") -> NDArray[np.float64]:
    """``value`` as a new float64 array, or a PrimitiveInputError naming it (a str, a dict or a ragged
    list raised numpy's ValueError or TypeError, naming no argument)."""
    try:
        arr: NDArray[np.float64] = np.array(value, dtype=np.float64, order=order)
    except (TypeError, ValueError) as exc:
        raise PrimitiveInputError(f"{name}: expected an array of numbers ({exc!s:.100})") from None
    return arr


def _vector(value: npt.ArrayLike, name: str, size: int) -> NDArray[np.float64]:
    arr = _numbers(value, name)
    if arr.shape != (size,):
        raise PrimitiveInputError(f"{name}: expected shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise PrimitiveInputError(f"{name}: contains NaN or infinite values")
    arr.setflags(write=False)
    return arr


def _measurement_error(value: object, name: str, size: int) -> PrimitiveInputError:
    """The error of :meth:`CartesianDMP.step` for a measurement that is not ``size`` numbers."""
    try:
        shape = np.asarray(value, dtype=np.float64).shape
    except (TypeError, ValueError):
        return PrimitiveInputError(f"{name}: expected {size} numbers, got {value!r}")
    return PrimitiveInputError(f"{name}: expected shape ({size},), got {shape}")


def _step_argument_error(dt: object, nu: object, alpha_px: object, alpha_pq: object) -> PrimitiveInputError:
    """The error of :meth:`CartesianDMP.step` for the first of its scalars that is bad."""

    def bad(value: object, least: float, strict: bool) -> bool:
        if isinstance(value, str | bytes | bool | np.bool_) or not isinstance(value, int | float | np.number):
            return True
        v = float(value)
        return not (math.isfinite(v) and (v > least if strict else v >= least))

    if bad(dt, 0.0, True) or bad(nu, 0.0, False):
        return PrimitiveInputError(f"dt, nu: expected finite dt > 0 and nu ≥ 0, got dt={dt!r}, nu={nu!r}")
    name, value = ("alpha_px", alpha_px) if bad(alpha_px, 0.0, False) else ("alpha_pq", alpha_pq)
    return PrimitiveInputError(f"{name} = {value!r}: expected a finite phase-stopping gain ≥ 0")


def _stored_quaternion(value: npt.ArrayLike, name: str) -> NDArray[np.float64]:
    """Validate; keep the bits of an already-unit quaternion (so that from_dict(to_dict()) is exact)."""
    q = _numbers(value, name)
    unit = check_quaternion(q, name)
    if q.shape == (4,) and abs(float(np.linalg.norm(q)) - 1.0) > 1e-12:
        q = unit
    q.setflags(write=False)
    return q


MAX_ALPHA_Z = 1000.0
"""Largest α_z (and β_z) taken: the usual are tens (the default 48). Whether a DMP can be integrated at a
given step depends on ``α_z h / τ``, not on α_z alone (:func:`stable_step_ratio`)."""
MAX_ALPHA_X = 50.0
"""Largest α_x taken (the default 2): past this the phase is gone within a few percent of τ."""
MIN_ALPHA_X = 0.01
"""Smallest α_x taken: below it the phase hardly decays over τ, and the kernel centres crowd into
numbers a float no longer tells apart."""


def stable_step_ratio(alpha_z: float, beta_z: float) -> float:
    """Largest ``α_z h / τ`` at which :meth:`CartesianDMP.step` is stable: ``4 / (1 + √(1 + 4 β_z/α_z))``,
    4/(1 + √2) ≈ 1.657 for the critically damped ``β_z = α_z/4``.

    Semi-implicit Euler of ``τ ż = α_z (β_z (g − p) − z)``, ``τ ṗ = z`` with ``c = h/τ`` multiplies the
    error ``(p − g, z)`` by a matrix of determinant ``1 − c α_z`` and trace ``2 − c α_z − c² α_z β_z``;
    both of its eigenvalues lie inside the unit circle exactly when ``u = c α_z`` satisfies
    ``(β_z/α_z) u² + 2u − 4 < 0`` (the determinant's own bound, ``u < 2``, is then met as well). The
    orientation system has the same linearisation. At the bound an error oscillates undamped, past it it
    grows (a DMP of τ = 19 ms stepped at 1 ms reached 1e81 m in 0.2 s); from ``u = 1`` on it already
    alternates sign every step. The default α_z = 48 stepped at 1 ms needs τ > 29 ms.
    """
    return 4.0 / (1.0 + math.sqrt(1.0 + 4.0 * beta_z / alpha_z))


def _gain(value: float, name: str, most: float = MAX_ALPHA_Z, least: float = 0.0) -> float:
    v = _positive(value, name)
    if v > most:
        raise PrimitiveInputError(f"{name}: expected at most {most:g}, got {value!r}")
    if v < least:
        raise PrimitiveInputError(f"{name}: expected at least {least:g}, got {value!r}")
    return v


def _positive(value: float, name: str) -> float:
    if isinstance(value, str | bytes | bool | np.bool_):
        raise PrimitiveInputError(f"{name}: expected a number, got {value!r}")
    try:  # None or a list (a skill file's null or [1.0]) raised a TypeError naming no argument
        v = float(value)
    except (TypeError, ValueError):
        raise PrimitiveInputError(f"{name}: expected a number, got {value!r:.60}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise PrimitiveInputError(f"{name}: expected a finite value > 0, got {value!r}")
    return v


class CartesianDMP:
    """A Cartesian DMP of position and unit quaternion (see the module docstring for the equations).

    Build one with :meth:`fit` (or :meth:`from_dict`); the constructor takes the parameters themselves,
    and refuses (:class:`PrimitiveInputError`) a start quaternion in the other hemisphere from the goal
    (``start · goal < 0``), which would turn by up to 360° to the same rotation, as :meth:`fit` refuses a
    motion of more than 180° from its goal.

    Attributes:
        tau: duration τ of the recorded motion (s).
        start_position, goal_position: shape ``(3,)``.
        start_quaternion, goal_quaternion: wxyz, shape ``(4,)``.
        weights: forcing-term weights, shape ``(N, 6)``: columns 0–2 position, 3–5 orientation.
        alpha_z, beta_z, alpha_x: the constants of the equations.
        centers, widths: kernel centres and widths, shape ``(N,)`` (shared with the edge's PhaseSignals).
    """

    def __init__(
        self,
        *,
        tau: float,
        start_position: npt.ArrayLike,
        start_quaternion: npt.ArrayLike,
        goal_position: npt.ArrayLike,
        goal_quaternion: npt.ArrayLike,
        weights: npt.ArrayLike,
        alpha_z: float = DEFAULTS.alpha_z,
        beta_z: float | None = None,
        alpha_x: float = DEFAULTS.alpha_x,
    ) -> None:
        self.tau = _positive(tau, "tau")
        self.alpha_z = _gain(alpha_z, "alpha_z")
        self.beta_z = self.alpha_z / 4.0 if beta_z is None else _gain(beta_z, "beta_z")
        self.alpha_x = _gain(alpha_x, "alpha_x", MAX_ALPHA_X, MIN_ALPHA_X)
        self.start_position = _vector(start_position, "start_position", 3)
        self.goal_position = _vector(goal_position, "goal_position", 3)
        self.start_quaternion = _stored_quaternion(start_quaternion, "start_quaternion")
        self.goal_quaternion = _stored_quaternion(goal_quaternion, "goal_quaternion")
        dot = float(self.start_quaternion @ self.goal_quaternion)
        if dot < 0.0:
            # the goal term takes no hemisphere choice: from −g it turns by 360° (what fit refuses)
            raise PrimitiveInputError(
                f"start_quaternion: start · goal = {dot:.6g}; expected ≥ 0 (within 180° of the goal, the "
                "goal term taking no hemisphere choice would turn the long way round): flip the start's "
                "sign: q and −q are the same rotation"
            )
        # C order always: the BLAS summation order, hence the last bits of every rollout, follow the layout
        w = _numbers(weights, "weights", order="C")
        if w.ndim != 2 or w.shape[1] != 6 or w.shape[0] < 2:
            raise PrimitiveInputError(f"weights: expected shape (N, 6) with N ≥ 2, got {w.shape}")
        if not np.all(np.isfinite(w)):
            raise PrimitiveInputError("weights: contains NaN or infinite values")
        w.setflags(write=False)
        self.weights = w
        self.centers = kernel_centers(len(w), self.alpha_x)
        self.widths = kernel_widths(self.centers)
        self.centers.setflags(write=False)
        self.widths.setflags(write=False)
        self._forcing = _Evaluator(self.centers, self.widths, w.T)
        self._goal = (*self.goal_position.tolist(), *self.goal_quaternion.tolist())
        self._ratio = stable_step_ratio(self.alpha_z, self.beta_z)
        self._max_step = self._ratio * self.tau / self.alpha_z  # of the integrated step ν dt (after stopping)

    # ------------------------------------------------------------------ construction

    @classmethod
    def fit(
        cls,
        times: npt.ArrayLike,
        positions: npt.ArrayLike,
        quaternions: npt.ArrayLike,
        *,
        n_kernels: int | None = None,
        alpha_z: float = DEFAULTS.alpha_z,
        beta_z: float | None = None,
        alpha_x: float = DEFAULTS.alpha_x,
        filter_cutoff: float | None = DEFAULTS.filter_cutoff,
        ridge: float = DEFAULTS.ridge,
    ) -> CartesianDMP:
        """Fit a DMP to a recorded pose trajectory (imitation, as in Ude et al. 2014).

        The samples may be irregular and noisy: they are resampled on a uniform grid at their median
        period (linear interpolation; normalised linear interpolation for quaternions, after making them
        sign-continuous), low-pass filtered forward and backward (``filter_cutoff``), and differentiated by
        central differences (angular velocity ``ω_k = 2 log(q_{k+1} ∗ q̄_{k−1}) / 2Δt``, Eq. 6). The targets
        ``f_p = τ² p̈ − α_z(β_z(g − p) − τ ṗ)`` and ``f_q = τ² ω̇ − α_z(β_z 2 log(g ∗ q̄) − τ ω)`` are
        regressed on ``x ψ_i(x)/Σψ``. Start and goal are the first and last filtered samples; the motion
        is assumed to start at rest.

        Args:
            times: sample times (s), shape ``(T,)``, strictly increasing.
            positions: shape ``(T, 3)`` (m).
            quaternions: wxyz, shape ``(T, 4)`` (signs may flip between samples).
            n_kernels: ``N``; default :func:`default_n_kernels` of the duration.
            alpha_z, beta_z, alpha_x: constants (``β_z`` defaults to ``α_z/4``); see :class:`DMPDefaults`.
            filter_cutoff: low-pass cut-off in Hz, or ``None`` for none.
            ridge: Tikhonov regularisation of the regression.

        Raises:
            PrimitiveInputError: mismatched lengths, fewer samples than kernels, times not strictly
                increasing, NaN, non-unit quaternions, a motion more than 180° from its goal
                orientation; the message names the argument.
        """
        t, p, q = _checked_recording(times, positions, quaternions)
        tau = float(t[-1] - t[0])
        n = default_n_kernels(tau) if n_kernels is None else n_kernels
        _check_n_kernels(n)
        n = int(n)
        if len(t) < n:
            raise PrimitiveInputError(f"times: {len(t)} samples are fewer than the {n} kernels")
        if filter_cutoff is not None:
            _positive(filter_cutoff, "filter_cutoff")
        ridge = _checked_ridge(ridge)
        az = _gain(alpha_z, "alpha_z")
        bz = az / 4.0 if beta_z is None else _gain(beta_z, "beta_z")
        ax = _gain(alpha_x, "alpha_x", MAX_ALPHA_X)

        grid, p_u, q_u = _resample_uniform(t, p, q)
        if len(grid) < n:
            raise PrimitiveInputError(
                f"times: resampled at their median period, {len(t)} samples give {len(grid)}, fewer than "
                f"the {n} kernels (samples bunched in time)"
            )
        dt = float(grid[1] - grid[0])
        # never cut below the kernels' own rate N/τ: what the DMP could represent is not noise
        if filter_cutoff is not None:
            p_u, q_u = _low_pass(p_u, q_u, dt, max(filter_cutoff, n / tau))
        dp = _derivative(p_u, dt)
        ddp = _derivative(dp, dt)
        omega = _angular_velocity(q_u, dt)
        domega = _derivative(omega, dt)

        g_p, g_q = p_u[-1], q_u[-1]
        goal_err_q = 2.0 * quat_log(quat_mul(g_q, quat_conj(q_u)))
        to_go = float(np.max(np.linalg.norm(goal_err_q, axis=1)))
        if to_go > math.pi:
            # Across the rotation axis the goal term's gain is (θ/2)·cot(θ/2): it repels once more than
            # 180° remain to the goal, and a disturbance grows (5.7× over a 200° turn, 670× over 270°).
            raise PrimitiveInputError(
                f"quaternions: the motion is {math.degrees(to_go):.0f}° from its goal orientation; the "
                "orientation DMP (Ude et al. 2014) is stable only within 180° of its goal: split the "
                "recording into parts that each turn by less"
            )
        f_p = tau**2 * ddp - az * (bz * (g_p - p_u) - tau * dp)
        f_q = tau**2 * domega - az * (bz * goal_err_q - tau * omega)

        centers = kernel_centers(n, ax)
        x = np.exp(-ax * (grid - grid[0]) / tau)
        design = x[:, np.newaxis] * rbf_activations(x, centers, kernel_widths(centers))
        weights = _least_squares(design, np.hstack([f_p, f_q]), ridge)
        return cls(
            tau=tau,
            start_position=p_u[0],
            start_quaternion=q_u[0],
            goal_position=g_p,
            goal_quaternion=g_q,
            weights=weights,
            alpha_z=az,
            beta_z=bz,
            alpha_x=ax,
        )

    @property
    def n_kernels(self) -> int:
        """Number of kernels ``N``."""
        return len(self.centers)

    # ------------------------------------------------------------------ execution

    def start_state(self) -> DMPState:
        """The state at the start: ``x = 1``, at the start pose, at rest."""
        return DMPState(1.0, np.array(self.start_position), np.array(self.start_quaternion))

    def step(
        self,
        state: DMPState,
        dt: float,
        nu: float = 1.0,
        actual_position: npt.ArrayLike | None = None,
        actual_quaternion: npt.ArrayLike | None = None,
        alpha_px: float = DEFAULTS.alpha_px,
        alpha_pq: float = DEFAULTS.alpha_pq,
    ) -> DMPState:
        """Advance ``state`` in place by ``dt`` seconds of wall time and return it.

        The motion ends when the phase reaches ``e^{−α_x}`` (after τ at ν = 1): hold the state from
        there. Stepped on, the forcing term, which decays only as fast as ``x``, moves the state past the
        goal for a while (by millimetres on a long fitted edge), before the goal attractor wins.

        Args:
            state: from :meth:`start_state`, :meth:`switch_state` or a previous step.
            dt: step length (s), > 0.
            nu: temporal scaling ``ν ≥ 0`` (1 nominal, ``ν < 1`` slower, 0 stops): the system is
                integrated with the step ``ν dt`` (module docstring).
            actual_position: measured position ``p̃``, shape ``(3,)``; if given, phase stopping divides the
                step by ``1 + alpha_px ‖p̃ − p‖²``.
            actual_quaternion: measured orientation ``q̃`` (wxyz); if given, adds
                ``alpha_pq ‖2 log(q̃ ∗ q̄)‖²`` to that divisor (one divisor for both errors).
            alpha_px, alpha_pq: phase-stopping gains (m⁻², rad⁻²); see :class:`DMPDefaults`.

        Raises:
            PrimitiveInputError: ``dt ≤ 0`` or ``nu < 0``, either infinite, NaN or not a number; a
                phase-stopping gain negative, infinite, NaN or not a number; a measurement of another
                shape than ``(3,)``, ``(4,)``, or with NaN or infinite values; an integrated step
                (``ν dt`` after phase stopping) at which the integration is unstable, ``α_z h / τ`` at or
                above :func:`stable_step_ratio` (1.657 for the default constants): use a smaller step.
        """
        try:  # scalar comparisons only: this runs at the control rate (a str or None raises TypeError)
            good = (
                0.0 < dt < math.inf
                and 0.0 <= nu < math.inf
                and 0.0 <= alpha_px < math.inf
                and 0.0 <= alpha_pq < math.inf
            )
        except (TypeError, ValueError):
            good = False
        if not good:
            raise _step_argument_error(dt, nu, alpha_px, alpha_pq)
        h = nu * dt
        buf = state._buf
        px, py, pz, qw, qx, qy, qz, zx, zy, zz, ex, ey, ez = buf.tolist()
        lag = 1.0  # the phase-stopping divisor 1 + α_px ‖p̃ − p‖² + α_pq ‖2 log(q̃ ∗ q̄)‖²
        if actual_position is not None:
            # no shape test to pay for: only shape (3,) unpacks into 3 floats (tolist nests any other)
            try:
                ax_, ay_, az_ = np.asarray(actual_position, dtype=np.float64).tolist()
                lag += alpha_px * ((ax_ - px) ** 2 + (ay_ - py) ** 2 + (az_ - pz) ** 2)
            except (TypeError, ValueError):
                raise _measurement_error(actual_position, "actual_position", 3) from None
        if actual_quaternion is not None:
            try:
                aw, ax_, ay_, az_ = np.asarray(actual_quaternion, dtype=np.float64).tolist()
                norm = math.sqrt(aw * aw + ax_ * ax_ + ay_ * ay_ + az_ * az_)
                # r = q̃ ∗ q̄: its angle is 2 atan2(‖r_vec‖, |r_w|) (hemisphere-flipped)
                rw = aw * qw + ax_ * qx + ay_ * qy + az_ * qz
                rx = -aw * qx + ax_ * qw - ay_ * qz + az_ * qy
                ry = -aw * qy + ax_ * qz + ay_ * qw - az_ * qx
                rz = -aw * qz - ax_ * qy + ay_ * qx + az_ * qw
                angle = 2.0 * math.atan2(math.sqrt(rx * rx + ry * ry + rz * rz), abs(rw))
            except (TypeError, ValueError):
                raise _measurement_error(actual_quaternion, "actual_quaternion", 4) from None
            if not abs(norm - 1.0) <= UNIT_NORM_TOLERANCE:  # as check_quaternion: 0 or 2 refused
                raise PrimitiveInputError(
                    f"actual_quaternion: not a unit quaternion (norm {norm:.6g}; "
                    f"tolerance {UNIT_NORM_TOLERANCE:g})"
                )
            lag += alpha_pq * angle * angle
        h /= lag
        if not (0.0 <= h <= nu * dt and lag < math.inf):
            raise PrimitiveInputError(
                "actual_position, actual_quaternion, alpha_px, alpha_pq: expected finite measurements "
                f"and gains ≥ 0 (the phase-stopped step is {h!r}, not within [0, ν dt])"
            )
        if h >= self._max_step:
            raise PrimitiveInputError(
                f"dt, nu: the integrated step ν dt = {h!r} s gives α_z h / τ = "
                f"{self.alpha_z * h / self.tau:.4g} (α_z = {self.alpha_z:g}, τ = {self.tau:g} s); expected "
                f"below {self._ratio:.4g}, where semi-implicit Euler is stable (stable_step_ratio): use a "
                f"smaller step than {self._max_step:.4g} s"
            )
        state.time += dt
        if h == 0.0:
            return state
        x = state.x
        f0, f1, f2, f3, f4, f5, norm = self._forcing(x).tolist()
        k = x / norm
        gx, gy, gz, gw, gqx, gqy, gqz = self._goal
        a, b = self.alpha_z, self.beta_z
        c = h / self.tau

        zx += c * (a * (b * (gx - px) - zx) + k * f0)
        zy += c * (a * (b * (gy - py) - zy) + k * f1)
        zz += c * (a * (b * (gz - pz) - zz) + k * f2)
        px += c * zx
        py += c * zy
        pz += c * zz

        # 2 log(g ∗ q̄), no hemisphere flip (see quaternion.quat_log)
        rw = gw * qw + gqx * qx + gqy * qy + gqz * qz
        rx = -gw * qx + gqx * qw - gqy * qz + gqz * qy
        ry = -gw * qy + gqx * qz + gqy * qw - gqz * qx
        rz = -gw * qz - gqx * qy + gqy * qx + gqz * qw
        rn = math.sqrt(rx * rx + ry * ry + rz * rz)
        s = 2.0 * math.atan2(rn, rw) / rn if rn > 1e-12 else 2.0
        ex += c * (a * (b * s * rx - ex) + k * f3)
        ey += c * (a * (b * s * ry - ey) + k * f4)
        ez += c * (a * (b * s * rz - ez) + k * f5)

        # q ← exp(h η / 2τ) ∗ q
        half = 0.5 * c
        vx, vy, vz = half * ex, half * ey, half * ez
        vn = math.sqrt(vx * vx + vy * vy + vz * vz)
        dw = math.cos(vn)
        sv = math.sin(vn) / vn if vn > 1e-12 else 1.0
        vx *= sv
        vy *= sv
        vz *= sv
        nw = dw * qw - vx * qx - vy * qy - vz * qz
        nx = dw * qx + vx * qw + vy * qz - vz * qy
        ny = dw * qy - vx * qz + vy * qw + vz * qx
        nz = dw * qz + vx * qy - vy * qx + vz * qw
        inv = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)

        buf[:] = (px, py, pz, nw * inv, nx * inv, ny * inv, nz * inv, zx, zy, zz, ex, ey, ez)
        state.x = x * math.exp(-self.alpha_x * c)
        return state

    def rollout(self, dt: float, *, duration: float | None = None) -> DMPRollout:
        """Open-loop rollout from :meth:`start_state` with ``ν = 1``, sampled every ``dt``.

        Args:
            dt: step (s).
            duration: how long to run (s); default τ. The rollout has ``round(duration/dt) + 1`` samples.
        """
        dt = _positive(dt, "dt")
        run = self.tau if duration is None else _positive(duration, "duration")
        n = max(1, round(run / dt))
        buf = np.empty((n + 1, 13))
        phase = np.empty(n + 1)
        state = self.start_state()
        for i in range(n + 1):
            if i:
                self.step(state, dt)
            buf[i] = state._buf
            phase[i] = state.x
        times: NDArray[np.float64] = np.arange(n + 1, dtype=np.float64) * dt
        return DMPRollout(
            times,
            phase,
            positions=buf[:, 0:3].copy(),
            quaternions=buf[:, 3:7].copy(),
            velocities=buf[:, 7:10] / self.tau,
            angular_velocities=buf[:, 10:13] / self.tau,
        )

    # ------------------------------------------------------------------ reversal

    def reverse_phase(self, x: npt.ArrayLike) -> NDArray[np.float64]:
        """:func:`reverse_phase` with this DMP's ``α_x``."""
        return reverse_phase(x, self.alpha_x)

    def reversed(self, *, dt: float = DEFAULTS.refit_dt, ridge: float = DEFAULTS.ridge) -> CartesianDMP:
        """The DMP of the time-reversed motion, fitted anew (ref. [23]; module docstring).

        Refits on this DMP's rollout over ``[0, τ]`` (step ≈ ``dt``, adjusted to divide τ) played
        backwards, unfiltered, with the same ``N``, ``α_z``, ``β_z``, ``α_x`` and τ, so that the phases map
        by :func:`reverse_phase`. Its start is this DMP's goal, its goal this DMP's start. The rollout
        takes at least ``α_z · max(2, 2/r)`` steps, ``r`` the :func:`stable_step_ratio` (96 steps for the
        defaults), so that ``α_z h / τ`` is at most half of both 1 and ``r``, well inside the integration's
        stability: a short edge (τ below 96 ms at ``dt`` = 1 ms) is rolled out finer than ``dt``.
        """
        n = max(
            self.n_kernels,
            round(self.tau / _positive(dt, "dt")),
            math.ceil(self.alpha_z * max(2.0, 2.0 / self._ratio)),
        )
        roll = self.rollout(self.tau / n)
        times = np.linspace(0.0, self.tau, len(roll.times))
        rev = CartesianDMP.fit(
            times,
            roll.positions[::-1],
            roll.quaternions[::-1],
            n_kernels=self.n_kernels,
            alpha_z=self.alpha_z,
            beta_z=self.beta_z,
            alpha_x=self.alpha_x,
            filter_cutoff=None,
            ridge=ridge,
        )
        goal_q = np.array(self.start_quaternion)
        if float(np.dot(goal_q, rev.goal_quaternion)) < 0.0:
            goal_q = -goal_q
        start_q = np.array(self.goal_quaternion)
        if float(np.dot(start_q, rev.start_quaternion)) < 0.0:
            start_q = -start_q
        return CartesianDMP(
            tau=self.tau,
            start_position=self.goal_position,
            start_quaternion=start_q,
            goal_position=self.start_position,
            goal_quaternion=goal_q,
            weights=rev.weights,
            alpha_z=self.alpha_z,
            beta_z=self.beta_z,
            alpha_x=self.alpha_x,
        )

    def switch_state(self, state: DMPState, *, to: CartesianDMP) -> DMPState:
        """The state of ``to`` (the reverse of this DMP, or this DMP's forward one) at the same place.

        Phase ``x' = e^{−α_x}/x`` (clamped to 1 if this execution ran past τ), the same pose (so the
        commanded pose is continuous), and ``z' = −z τ'/τ``, ``η' = −η τ'/τ`` (the velocity reverses; with
        equal durations ``z_r = −z_f``). Returns a new state; ``state`` is left as it was.

        The quaternion is taken as ``−q`` (the same orientation) if ``q`` lies in the other hemisphere from
        ``to``'s goal: the goal term takes no hemisphere choice, so from ``q`` it would turn the long way
        round (``to`` fitted to samples of the other sign, as a recording with a sign flip gives a reverse
        fit on its reversed samples).

        Raises:
            PrimitiveInputError: the two DMPs have different ``α_x`` (no common phase map).
        """
        if to.alpha_x != self.alpha_x:
            raise PrimitiveInputError(
                f"to: alpha_x {to.alpha_x!r} differs from this DMP's {self.alpha_x!r}; no phase map"
            )
        ratio = -to.tau / self.tau
        q = state.quaternion.copy()
        if float(q @ to.goal_quaternion) < 0.0:
            q = -q
        return DMPState(
            x=min(1.0, math.exp(-self.alpha_x) / state.x),
            position=state.position.copy(),
            quaternion=q,
            z=state.z * ratio,
            eta=state.eta * ratio,
            time=state.time,
        )

    # ------------------------------------------------------------------ serialisation

    def to_dict(self) -> dict[str, Any]:
        """Plain numbers and arrays; ``CartesianDMP.from_dict(d.to_dict())`` rolls out bit-identically."""
        return {
            "kind": "CartesianDMP",
            "version": 1,
            "tau": self.tau,
            "alpha_z": self.alpha_z,
            "beta_z": self.beta_z,
            "alpha_x": self.alpha_x,
            "n_kernels": self.n_kernels,
            "start_position": np.array(self.start_position),
            "start_quaternion": np.array(self.start_quaternion),
            "goal_position": np.array(self.goal_position),
            "goal_quaternion": np.array(self.goal_quaternion),
            "weights": np.array(self.weights),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> CartesianDMP:
        """Inverse of :meth:`to_dict`; refuses another kind, a missing key or inconsistent shapes."""
        keys: tuple[str, ...] = (
            "tau",
            "alpha_z",
            "beta_z",
            "alpha_x",
            "n_kernels",
            "start_position",
            "start_quaternion",
        )
        keys += ("goal_position", "goal_quaternion", "weights")
        _check_dict(d, "CartesianDMP", keys)
        if d["beta_z"] is None:  # to_dict writes the number; None would silently become α_z / 4
            raise PrimitiveInputError("beta_z: expected a number, got None")
        _check_n_kernels(d["n_kernels"])  # a "26" said: expected 26 rows (n_kernels), got shape (26, 6)
        weights = _numbers(d["weights"], "d['weights']")
        if weights.ndim != 2 or len(weights) != d["n_kernels"]:
            raise PrimitiveInputError(
                f"d['weights']: expected {d['n_kernels']} rows (n_kernels), got shape {weights.shape}"
            )
        return cls(
            tau=d["tau"],
            start_position=d["start_position"],
            start_quaternion=d["start_quaternion"],
            goal_position=d["goal_position"],
            goal_quaternion=d["goal_quaternion"],
            weights=weights,
            alpha_z=d["alpha_z"],
            beta_z=d["beta_z"],
            alpha_x=d["alpha_x"],
        )

    def __repr__(self) -> str:
        return f"CartesianDMP(tau={self.tau:g}, n_kernels={self.n_kernels}, alpha_x={self.alpha_x:g})"


def _checked_recording(
    times: npt.ArrayLike, positions: npt.ArrayLike, quaternions: npt.ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Validate a recorded pose trajectory; quaternions normalised and made sign-continuous."""
    t = _numbers(times, "times")
    if t.ndim != 1 or len(t) < 3:
        raise PrimitiveInputError(f"times: expected shape (T,) with T ≥ 3, got {t.shape}")
    if not np.all(np.isfinite(t)):
        raise PrimitiveInputError("times: contains NaN or infinite values")
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        k = int(np.argmax(steps <= 0.0))
        raise PrimitiveInputError(
            f"times: expected strictly increasing values, but times[{k + 1}] = {t[k + 1]!r} ≤ "
            f"times[{k}] = {t[k]!r}"
        )
    p = _numbers(positions, "positions")
    if p.shape != (len(t), 3):
        raise PrimitiveInputError(f"positions: expected shape ({len(t)}, 3) to match times, got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise PrimitiveInputError("positions: contains NaN or infinite values")
    q = _numbers(quaternions, "quaternions")
    if q.shape != (len(t), 4):
        raise PrimitiveInputError(f"quaternions: expected shape ({len(t)}, 4) to match times, got {q.shape}")
    return t, p, make_sign_continuous(check_quaternions(q, "quaternions"))


def _low_pass(
    p: NDArray[np.float64], q: NDArray[np.float64], dt: float, cutoff: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Zero-phase 2nd-order Butterworth low-pass of positions and quaternions (renormalised).

    Even (mirror) padding over three time constants: the motion starts and ends at rest, and unlike odd
    padding it does not pin the filtered ends to the noisy end samples. Skipped (the input returned) if
    ``cutoff`` exceeds 0.8 of the Nyquist frequency.
    """
    if cutoff >= 0.8 * 0.5 / dt:
        return p, q
    from scipy import signal as sps  # here, not at the top: it costs ~1 s, and --help needs none of it

    sos = sps.butter(2, cutoff, fs=1.0 / dt, output="sos")
    pad = min(len(p) - 1, round(3.0 / (cutoff * dt)))
    p_f = np.asarray(sps.sosfiltfilt(sos, p, axis=0, padtype="even", padlen=pad), dtype=np.float64)
    q_f = np.asarray(sps.sosfiltfilt(sos, q, axis=0, padtype="even", padlen=pad), dtype=np.float64)
    return p_f, q_f / np.linalg.norm(q_f, axis=1, keepdims=True)


def _angular_velocity(q: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
    """World-frame ω from uniformly sampled quaternions, shape ``(T, 4)`` → ``(T, 3)``: central
    differences ``2 log(q_{k+1} ∗ q̄_{k−1}) / 2Δt`` (Eq. 6), one-sided at the ends."""
    omega = np.empty((len(q), 3))
    omega[1:-1] = quat_log(quat_mul(q[2:], quat_conj(q[:-2]))) / dt
    omega[0] = 2.0 * quat_log(quat_mul(q[1], quat_conj(q[0]))) / dt
    omega[-1] = 2.0 * quat_log(quat_mul(q[-1], quat_conj(q[-2]))) / dt
    return omega


def _derivative(y: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
    """Central differences along axis 0 (one-sided at the ends), shape of ``y``."""
    return np.asarray(np.gradient(y, dt, axis=0), dtype=np.float64)


def _resample_uniform(
    t: NDArray[np.float64], p: NDArray[np.float64], q: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Resample on a uniform grid at the median period; unchanged if the samples are uniform already."""
    steps = np.diff(t)
    period = float(np.median(steps))
    if np.max(np.abs(steps - period)) <= 1e-9 * period:
        return t, p, q
    n = max(len(t), 3) if period <= 0 else round((t[-1] - t[0]) / period) + 1
    grid = np.linspace(t[0], t[-1], n)
    p_u = np.column_stack([np.interp(grid, t, p[:, i]) for i in range(3)])
    q_u = np.column_stack([np.interp(grid, t, q[:, i]) for i in range(4)])
    q_u /= np.linalg.norm(q_u, axis=1, keepdims=True)
    return grid, p_u, q_u
