"""The Cartesian impedance law of the compliant controller (paper Eqs. 11–13, method.md §4).

For a rigid-joint arm (Eq. 10 reduces to ρ_c = u), with the task command of Eqs. 12–13 treated as a
wrench, as the authors' Franka controller does::

    F = [ R_p (K_p R_pᵀ e_p − D_p R_pᵀ ṗ) ;  R_o (K_o R_oᵀ e_ω − D_o R_oᵀ ω) ] + f_c        (Eqs. 12–13)
    τ = Jᵀ F + c(q, q̇) + g(q) + N (K_n (q_n − q) − D_n q̇),   N = I − Jᵀ Λ J M⁻¹          (Eq. 11)

with e_p = p_d − p, e_ω = 2 log(q_d ∗ q̄), Λ = (J M⁻¹ Jᵀ)⁻¹ (dynamically consistent null space) and the
damping D_i = 2ζ√(k_i λ_i) along each frame axis r_i, with λ_i = r_iᵀ Λ r_i the arm's inertia along that
axis (method.md §4: "2ζ√(Λ K) with the task-space inertia"). The paper's D = 2√K is the same for unit
inertia; on the Panda the inertia about the tool axis is ~0.1 kg·m² (the wrist's reflected armature),
where 2√K would be three times critical and turn a 0.3 N·m probe into a 1.4 s crawl. The torque is then
limited in rate and magnitude (the Panda's limits).

The maths are pure functions on numpy arrays (most accept an ``out`` buffer so that a 1 kHz loop
allocates nothing); :class:`ImpedanceController` holds the buffers and the precomputed gain matrices of
the current command. Nothing here imports MuJoCo: the arm supplies J, J M⁻¹ and c + g, whichever way
it computes them (:func:`jminv_from_mass_matrix` for a backend that has M).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from takeapart.control.robot import ImpedanceCommand
from takeapart.geometry import is_real

FloatArray = NDArray[np.float64]

PANDA_TORQUE_LIMITS: tuple[float, ...] = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
"""τ_max [N·m] of the Franka Emika Panda's joints 1–7."""

PANDA_TORQUE_RATE_LIMIT = 1000.0
"""dτ/dt max [N·m/s] of the Franka Emika Panda (libfranka's documented limit)."""


@dataclass(frozen=True)
class ControllerConfig:
    """Gains of the impedance law that are not part of a command (method.md §4)."""

    posture_stiffness: float = 10.0
    """K_n [N·m/rad]: the null-space pull toward the posture q_n (Eq. 11), the same on every joint."""
    posture_damping: float = 2.0
    """D_n [N·m·s/rad]: null-space joint damping (Eq. 11)."""
    torque_limits: tuple[float, ...] = PANDA_TORQUE_LIMITS
    """τ_max [N·m] per joint; commanded torques are clipped to ±τ_max."""
    torque_rate_limit: float = PANDA_TORQUE_RATE_LIMIT
    """dτ/dt max [N·m/s]; the torque changes by at most this × dt per control period."""
    inertia_scaled_damping: bool = True
    """D_i = 2ζ√(k_i λ_i) with the task-space inertia λ_i along each axis (False: the paper's 2ζ√k_i)."""
    inertia_refresh: float = 0.05
    """[s] how often the task-space inertia used for the damping is re-read from the posture."""

    def __post_init__(self) -> None:
        # Finite where an infinity breaks the law: K_n = ∞ gives ∞ · 0 = NaN torques, a refresh of ∞ s
        # has no number of periods, and a NaN limit clips nothing (torque_rate_limit = ∞: no rate limit).
        if not 0 <= self.posture_stiffness < math.inf:
            raise ValueError(f"posture_stiffness = {self.posture_stiffness}: expected a finite number ≥ 0")
        if not 0 <= self.posture_damping < math.inf:
            raise ValueError(f"posture_damping = {self.posture_damping}: expected a finite number ≥ 0")
        limits = self.torque_limits
        if not limits or not all(is_real(x) and 0 < x < math.inf for x in limits):
            raise ValueError(f"torque_limits = {limits}: expected finite positive numbers")
        if not self.torque_rate_limit > 0:
            raise ValueError(f"torque_rate_limit = {self.torque_rate_limit}: expected > 0")
        if not 0 < self.inertia_refresh < math.inf:
            raise ValueError(f"inertia_refresh = {self.inertia_refresh}: expected a finite number > 0")


def quaternion_error(q_d: npt.ArrayLike, q: npt.ArrayLike) -> FloatArray:
    """e_ω = 2 log(q_d ∗ q̄) [rad] (Eq. 13 as resolved in method.md §4), the rotation vector from q to q_d.

    Args:
        q_d: (4,) desired orientation, wxyz (flipped to the hemisphere of ``q``, so the short way round).
        q: (4,) current orientation, wxyz.

    Returns:
        (3,) rotation vector in the frame both are expressed in.
    """
    a = np.asarray(q_d, dtype=float)
    b = np.asarray(q, dtype=float)
    return np.array(_quaternion_error(*a.tolist(), *b.tolist()))


def _quaternion_error(
    dw: float, dx: float, dy: float, dz: float, w: float, x: float, y: float, z: float
) -> tuple[float, float, float]:
    """Scalar core of :func:`quaternion_error` (small maths in floats: no array overhead at 1 kHz)."""
    if dw * w + dx * x + dy * y + dz * z < 0.0:
        dw, dx, dy, dz = -dw, -dx, -dy, -dz
    # e = q_d ∗ conj(q)
    ew = dw * w + dx * x + dy * y + dz * z
    ex = -dw * x + dx * w - dy * z + dz * y
    ey = -dw * y + dx * z + dy * w - dz * x
    ez = -dw * z - dx * y + dy * x + dz * w
    s = math.sqrt(ex * ex + ey * ey + ez * ez)
    if s < 1e-12:
        return (2.0 * ex, 2.0 * ey, 2.0 * ez)
    k = 2.0 * math.atan2(s, ew) / s
    return (k * ex, k * ey, k * ez)


def axis_gain_matrix(frame: npt.ArrayLike, gains: npt.ArrayLike) -> FloatArray:
    """R diag(k) Rᵀ: a gain k_i along (or about) the i-th column of the frame R (Eqs. 12–13).

    Args:
        frame: (3, 3) rotation matrix R, columns = axes, in the object frame.
        gains: (3,) gains along those axes.
    """
    r = np.asarray(frame, dtype=float)
    return (r * np.asarray(gains, dtype=float)) @ r.T


def damping_from_stiffness(
    stiffness: npt.ArrayLike, damping_ratio: float = 1.0, inertia: npt.ArrayLike | None = None
) -> FloatArray:
    """D = 2ζ√(K λ) per axis: critically damped (ζ = 1) for the inertia λ along each axis (paper Sec.
    III writes D = 2√K, which is this for unit inertia, the default)."""
    k = np.asarray(stiffness, dtype=float)
    lam = np.ones_like(k) if inertia is None else np.asarray(inertia, dtype=float)
    return 2.0 * damping_ratio * np.sqrt(k * lam)


def axis_inertia(frame: npt.ArrayLike, inertia: npt.ArrayLike) -> FloatArray:
    """λ_i = r_iᵀ Λ r_i: the (3, 3) inertia block ``inertia`` seen along each column r_i of ``frame``."""
    r = np.asarray(frame, dtype=float)
    lam = np.einsum("ji,jk,ki->i", r, np.asarray(inertia, dtype=float), r)
    out: FloatArray = np.maximum(lam, 1e-9)
    return out


def impedance_wrench(
    e_p: npt.ArrayLike,
    velocity: npt.ArrayLike,
    e_w: npt.ArrayLike,
    angular_velocity: npt.ArrayLike,
    stiffness: npt.ArrayLike,
    damping: npt.ArrayLike,
    feedforward: npt.ArrayLike,
    out: FloatArray | None = None,
) -> FloatArray:
    """F = K e − D ẋ + f_c (Eqs. 12–13 as a wrench, method.md §4).

    Args:
        e_p: (3,) position error p_d − p.
        velocity: (3,) ṗ.
        e_w: (3,) orientation error 2 log(q_d ∗ q̄).
        angular_velocity: (3,) ω.
        stiffness: (6, 6) block-diagonal [R_p K_p R_pᵀ, 0; 0, R_o K_o R_oᵀ] (see :func:`axis_gain_matrix`).
        damping: (6, 6) the same for D.
        feedforward: (6,) f_c = [force, torque].
        out: optional (6,) buffer for the result.

    Returns:
        (6,) the wrench [force, torque] the robot applies at the TCP, in the object frame.
    """
    k = np.asarray(stiffness, dtype=float)
    d = np.asarray(damping, dtype=float)
    e = np.concatenate([np.asarray(e_p, dtype=float), np.asarray(e_w, dtype=float)])
    xd = np.concatenate([np.asarray(velocity, dtype=float), np.asarray(angular_velocity, dtype=float)])
    result = np.dot(k, e, out=out)
    result -= d @ xd
    result += np.asarray(feedforward, dtype=float)
    return result


def jminv_from_mass_matrix(mass_matrix: npt.ArrayLike, jacobian: npt.ArrayLike) -> FloatArray:
    """J M⁻¹ (6 × n) by a solve, for a backend that has the joint-space mass matrix M (n × n)."""
    m = np.asarray(mass_matrix, dtype=float)
    j = np.asarray(jacobian, dtype=float)
    return np.linalg.solve(m, j.T).T


def nullspace_torque(
    jacobian: npt.ArrayLike, jminv: npt.ArrayLike, tau0: npt.ArrayLike, out: FloatArray | None = None
) -> FloatArray:
    """N τ₀ with the dynamically consistent projector N = I − Jᵀ Λ J M⁻¹, Λ = (J M⁻¹ Jᵀ)⁻¹ (Eq. 11).

    Uses one 6 × 6 solve and no inverse: N τ₀ = τ₀ − Jᵀ Λ (J M⁻¹ τ₀). The result produces no
    acceleration of the TCP (J M⁻¹ N τ₀ = 0).

    Args:
        jacobian: (6, n) J.
        jminv: (6, n) J M⁻¹.
        tau0: (n,) the joint torque to project.
        out: optional (n,) buffer for the result.
    """
    j = np.asarray(jacobian, dtype=float)
    jm = np.asarray(jminv, dtype=float)
    t0 = np.asarray(tau0, dtype=float)
    y = np.linalg.solve(jm @ j.T, jm @ t0)
    if out is None:
        out = np.empty_like(t0)
    np.dot(j.T, y, out=out)
    np.subtract(t0, out, out=out)
    return out


def posture_torque(
    q: npt.ArrayLike, qd: npt.ArrayLike, q_n: npt.ArrayLike, stiffness: float, damping: float
) -> FloatArray:
    """τ₀ = K_n (q_n − q) − D_n q̇, the posture term of Eq. 11 before projection."""
    return stiffness * (np.asarray(q_n, dtype=float) - np.asarray(q, dtype=float)) - damping * np.asarray(
        qd, dtype=float
    )


def limit_torque(
    tau: npt.ArrayLike,
    tau_prev: npt.ArrayLike,
    max_torque: npt.ArrayLike,
    max_step: float,
    out: FloatArray | None = None,
) -> FloatArray:
    """Clip τ to τ_prev ± max_step (rate limit over one period), then to ±max_torque (magnitude)."""
    t = np.asarray(tau, dtype=float)
    prev = np.asarray(tau_prev, dtype=float)
    lim = np.asarray(max_torque, dtype=float)
    if out is None:
        out = np.empty_like(t)
    np.subtract(t, prev, out=out)
    np.minimum(out, max_step, out=out)
    np.maximum(out, -max_step, out=out)
    out += prev
    np.minimum(out, lim, out=out)
    np.maximum(out, -lim, out=out)
    return out


_SHAPES = {
    "position": (3,),
    "quaternion": (4,),
    "stiffness": (6,),
    "frame_position": (3, 3),
    "frame_orientation": (3, 3),
    "wrench": (6,),
}


_SET_POINT = ("position", "quaternion", "wrench")
_GAINS = ("stiffness", "frame_position", "frame_orientation")


def _flatten(
    cmd: ImpedanceCommand, names: tuple[str, ...] = (*_SET_POINT, *_GAINS)
) -> dict[str, list[float]]:
    """The array fields ``names`` of a command as flat lists of floats, shapes checked."""
    flat: dict[str, list[float]] = {}
    for name in names:
        shape = _SHAPES[name]
        value = np.asarray(getattr(cmd, name), dtype=float)
        if value.shape != shape:
            raise ValueError(f"ImpedanceCommand.{name}: expected shape {shape}, got {value.shape}")
        flat[name] = value.ravel().tolist()
    return flat


def _check_set_point(flat: dict[str, list[float]]) -> None:
    for name in ("position", "quaternion", "wrench"):
        if not math.isfinite(sum(flat[name])):  # NaN and ±inf propagate through a sum
            raise ValueError(f"ImpedanceCommand.{name}: expected finite numbers, got {flat[name]}")
    w, x, y, z = flat["quaternion"]
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if abs(norm - 1.0) > 1e-3:
        raise ValueError(f"ImpedanceCommand.quaternion: expected a unit quaternion, norm is {norm:.6f}")


def _check_gains(flat: dict[str, list[float]], damping_ratio: float) -> None:
    for name in ("stiffness", "frame_position", "frame_orientation"):
        if not math.isfinite(sum(flat[name])):
            raise ValueError(f"ImpedanceCommand.{name}: expected finite numbers, got {flat[name]}")
    if min(flat["stiffness"]) < 0:
        raise ValueError(f"ImpedanceCommand.stiffness = {flat['stiffness']}: expected ≥ 0")
    for name in ("frame_position", "frame_orientation"):
        a, b, c, d, e, f, g, h, i = flat[name]
        det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
        gram = max(
            abs(a * a + d * d + g * g - 1.0),
            abs(b * b + e * e + h * h - 1.0),
            abs(c * c + f * f + i * i - 1.0),
            abs(a * b + d * e + g * h),
            abs(a * c + d * f + g * i),
            abs(b * c + e * f + h * i),
        )
        if abs(det - 1.0) > 1e-5 or gram > 1e-6:
            raise ValueError(
                f"ImpedanceCommand.{name}: expected a rotation matrix (orthonormal, det +1), "
                f"got {np.reshape(flat[name], (3, 3)).tolist()}"
            )
    if not (is_real(damping_ratio) and 0 <= damping_ratio < math.inf):  # ∞ · 0 velocity is a NaN wrench
        raise ValueError(f"ImpedanceCommand.damping_ratio = {damping_ratio!r}: expected a finite number ≥ 0")


def validate_command(cmd: ImpedanceCommand) -> None:
    """Raise ValueError naming the field when a command is malformed.

    Checks shapes, finiteness, K ≥ 0, ζ ≥ 0, a unit quaternion and rotation matrices (orthonormal,
    det +1), in floats after one ``tolist`` per field: cheap enough for every period of a 1 kHz loop.
    """
    validate_set_point(cmd)
    validate_gains(cmd)


def validate_set_point(cmd: ImpedanceCommand) -> None:
    """The set-point half of :func:`validate_command`: position, quaternion and wrench (shapes, finite
    numbers, a unit quaternion). For a robot that checks the gains only when they change."""
    _check_set_point(_flatten(cmd, _SET_POINT))


def validate_gains(cmd: ImpedanceCommand) -> None:
    """The gain half of :func:`validate_command`: stiffness, frames and damping ratio (shapes, finite
    numbers, K ≥ 0, rotation matrices, ζ ≥ 0)."""
    _check_gains(_flatten(cmd, _GAINS), cmd.damping_ratio)


Solve6 = Callable[[FloatArray, FloatArray, FloatArray], None]
"""``solve(a, b, out)``: write the solution x of a x = b (a symmetric positive definite, 6 × 6) to ``out``."""


def numpy_solve6(a: FloatArray, b: FloatArray, out: FloatArray) -> None:
    """The default :data:`Solve6`: ``numpy.linalg.solve``."""
    out[:] = np.linalg.solve(a, b)


class ImpedanceController:
    """The impedance law with its buffers: set a command, then call :meth:`torque` every period.

    The gain matrices R K Rᵀ and R D Rᵀ are computed once per command, so a step costs a few small
    products and one 6 × 6 solve (pluggable, so a backend may bring a faster one; no inverse anywhere).

    Args:
        n_joints: number of joints n.
        dt: control period [s] (sets the torque step the rate limit allows).
        config: posture gains and limits.
        solve: the 6 × 6 SPD solver used for Λ (default :func:`numpy_solve6`).
    """

    def __init__(
        self, n_joints: int, dt: float, config: ControllerConfig | None = None, solve: Solve6 | None = None
    ) -> None:
        self.config = config if config is not None else ControllerConfig()
        if not (is_real(dt) and 0 < dt < math.inf):  # a negative period made the rate limit drive τ
            raise ValueError(f"dt = {dt!r}: expected the control period in seconds, a finite number > 0")
        if len(self.config.torque_limits) != n_joints:
            raise ValueError(
                f"torque_limits has {len(self.config.torque_limits)} entries: "
                f"expected {n_joints} (one a joint)"
            )
        self.n = n_joints
        self._solve = solve if solve is not None else numpy_solve6
        self._max_torque = [float(x) for x in self.config.torque_limits]
        """± the per-joint torque limits [N·m], as floats for the limiter in :meth:`torque`."""
        self.max_step = self.config.torque_rate_limit * dt
        self._kn = float(self.config.posture_stiffness)
        self._dn = float(self.config.posture_damping)
        self.posture = np.zeros(n_joints)
        self.tau_prev = np.zeros(n_joints)
        self._ff = np.zeros(6)
        self._pd = np.zeros(3)
        self._qd: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
        self._e = np.zeros(12)
        """[e_p, e_ω, ṗ, ω]: errors and twist, so that F = [K | −D] e + f_c is one product."""
        self._e_p, self._e_v = self._e[0:3], self._e[6:12]
        self._neg_kn, self._neg_dn = -self._kn, -self._dn
        self._posture_bias = [0.0] * n_joints
        """K_n q_n per joint, as floats for :meth:`torque`."""
        self._kd = np.zeros((6, 12))
        """[K | −D]: the block-diagonal gains, so that F = [K | −D] [e; ẋ] + f_c is one product."""
        self._gains = np.zeros((2, 3))
        self._lam = np.eye(6)
        """Λ used for the damping (refreshed every ``inertia_refresh``)."""
        self._refresh_every = max(1, round(self.config.inertia_refresh / dt))
        self._since_refresh = self._refresh_every
        self._blocks: list[tuple[FloatArray, list[float], float] | None] = [None, None]
        self._key_p: tuple[list[float], list[float], float] | None = None
        self._key_o: tuple[list[float], list[float], float] | None = None
        self._wrench = np.zeros(6)
        self._tmp6 = np.zeros(6)
        self._y6 = np.zeros(6)
        self._f_task = np.zeros(6)
        """F − Λ J M⁻¹ τ₀: the task term the joint torque is built from (``_wrench`` stays F)."""
        self._lam_inv = np.zeros((6, 6))
        self._tau0 = np.zeros(n_joints)
        self._tau = np.zeros(n_joints)
        self._tmpn = np.zeros(n_joints)

    @property
    def wrench(self) -> FloatArray:
        """(6,) the task wrench F of the last :meth:`torque` call (before torque limiting)."""
        return self._wrench

    def set_command(self, cmd: ImpedanceCommand) -> None:
        """Take a new set point (validated); precompute its gain matrices R K Rᵀ, R D Rᵀ (Eqs. 12–13).

        The translational and rotational blocks are each kept while their stiffness, frame and damping
        ratio equal the previous command's: moving the set point under fixed compliance costs a few
        microseconds, turning R_p alone (the follow mode) recomputes only its block.
        """
        flat = _flatten(cmd)
        _check_set_point(flat)
        zeta = cmd.damping_ratio  # checked (by _check_gains) before float() could read a string
        stiffness = flat["stiffness"]
        key_p = (stiffness[:3], flat["frame_position"], zeta)
        key_o = (stiffness[3:], flat["frame_orientation"], zeta)
        if key_p != self._key_p or key_o != self._key_o:
            _check_gains(flat, zeta)
            zeta = float(zeta)
            if key_p != self._key_p:
                self._set_block(0, np.asarray(cmd.frame_position, dtype=float), stiffness[:3], zeta)
                self._key_p = key_p
            if key_o != self._key_o:
                self._set_block(3, np.asarray(cmd.frame_orientation, dtype=float), stiffness[3:], zeta)
                self._key_o = key_o
        self._ff[:] = cmd.wrench
        self._pd[:] = cmd.position
        w, x, y, z = flat["quaternion"]
        n = math.sqrt(w * w + x * x + y * y + z * z)
        self._qd = (w / n, x / n, y / n, z / n)

    def _set_block(self, i: int, frame: FloatArray, k: list[float], zeta: float) -> None:
        """Write R K Rᵀ and −R D Rᵀ (D_j = 2ζ√(k_j λ_j)) into the rows i..i+3 of [K | −D]."""
        self._blocks[i // 3] = (frame, k, zeta)
        g = self._gains
        g[0] = k
        scaled = self.config.inertia_scaled_damping
        g[1] = damping_from_stiffness(
            k, zeta, axis_inertia(frame, self._lam[i : i + 3, i : i + 3]) if scaled else None
        )
        g[1] *= -1.0
        blocks = np.matmul(frame * g[:, None, :], frame.T)
        self._kd[i : i + 3, i : i + 3] = blocks[0]
        self._kd[i : i + 3, 6 + i : 9 + i] = blocks[1]

    def _refresh_damping(self) -> None:
        """Re-read Λ = (J M⁻¹ Jᵀ)⁻¹ from the current posture and recompute both damping blocks."""
        self._since_refresh = 0
        self._lam[:] = np.linalg.inv(self._lam_inv)
        for part, block in enumerate(self._blocks):
            if block is not None:
                self._set_block(3 * part, *block)

    def set_posture(self, q_n: npt.ArrayLike) -> None:
        """Set q_n, the null-space posture (Eq. 11)."""
        self.posture[:] = q_n
        self._posture_bias = (self._kn * self.posture).tolist()

    def reset(self, tau: npt.ArrayLike) -> None:
        """Start the rate limiter from the torque ``tau`` (e.g. g(q) at rest); re-read Λ next step."""
        self.tau_prev[:] = tau
        self._since_refresh = self._refresh_every

    def torque(
        self,
        position: FloatArray,
        quaternion: FloatArray,
        twist: FloatArray,
        q: FloatArray,
        qd: FloatArray,
        jacobian: FloatArray,
        jminv: FloatArray,
        bias: FloatArray,
    ) -> FloatArray:
        """τ of Eq. 11, rate- and magnitude-limited; returns an internal buffer (copy to keep it).

        The same sums as :func:`impedance_wrench`, :func:`posture_torque`, :func:`nullspace_torque` and
        :func:`limit_torque`, fused into preallocated buffers (a test checks they agree).

        Args:
            position: (3,) TCP position p.
            quaternion: (4,) TCP orientation q, wxyz.
            twist: (6,) [ṗ, ω] = J q̇.
            q: (n,) joint positions.
            qd: (n,) joint velocities.
            jacobian: (6, n) J of the TCP (object frame).
            jminv: (6, n) J M⁻¹.
            bias: (n,) c(q, q̇) + g(q).
        """
        np.dot(jminv, jacobian.T, out=self._lam_inv)
        self._since_refresh += 1
        if self.config.inertia_scaled_damping and self._since_refresh >= self._refresh_every:
            self._refresh_damping()
        e = self._e
        np.subtract(self._pd, position, out=self._e_p)
        w, x, y, z = quaternion.tolist()
        e[3:6] = _quaternion_error(*self._qd, w, x, y, z)
        self._e_v[:] = twist
        f = self._wrench
        np.dot(self._kd, e, out=f)
        f += self._ff
        # τ₀ = K_n (q_n − q) − D_n q̇. The per-joint sums and limits run in floats: for seven joints a
        # handful of scalar operations costs less than one array call each (the same roundings).
        kn, dn = self._neg_kn, self._neg_dn
        tau0 = [
            (kn * qi + dn * vi) + bi
            for qi, vi, bi in zip(q.tolist(), qd.tolist(), self._posture_bias, strict=False)
        ]
        self._tau0[:] = tau0
        # N τ₀ = τ₀ − Jᵀ Λ J M⁻¹ τ₀ folded into the task term: τ = Jᵀ (F − Λ J M⁻¹ τ₀) + τ₀ + c + g
        self._solve(self._lam_inv, np.dot(jminv, self._tau0, out=self._tmp6), self._y6)
        np.subtract(f, self._y6, out=self._f_task)  # not in place: ``wrench`` reports F itself
        np.dot(jacobian.T, self._f_task, out=self._tau)
        # rate limit, then magnitude limit (a NaN passes both, as through np.minimum / np.maximum)
        step, most = self.max_step, self._max_torque
        out = []
        for task, t0, b, prev, m in zip(
            self._tau.tolist(), tau0, bias.tolist(), self.tau_prev.tolist(), most, strict=False
        ):
            d = (task + t0 + b) - prev
            d = step if d > step else (-step if d < -step else d)
            p = prev + d
            out.append(m if p > m else (-m if p < -m else p))
        self.tau_prev[:] = out
        return self.tau_prev
