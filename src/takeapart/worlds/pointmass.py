"""A fake :class:`~takeapart.control.robot.Robot` without MuJoCo: a point mass in a constraint.

The part is a point (position x, y, z and a rotation about z) with mass and inertia, driven by the same
:class:`~takeapart.control.robot.ImpedanceCommand` as the simulated Panda (Eqs. 12-13 treated as a
wrench, method.md §4) and stopped by walls that are real spring-dampers with Coulomb friction, not
teleports. It exists so that the compliant explorer (and the assembly executor) can be tested quickly
and without a physics engine.

The free space is a union of axis-aligned boxes in the *metric* configuration space
``u = (x, y, z, r·θ_z)``: the rotation enters as the arc length travelled by a pin at radius ``r``, so a
wall in the rotation is a wall for that pin, and its contact force ``k·r·Δθ`` acts with lever ``r`` (the
torque is ``k·r²·Δθ``). Outside the union the nearest point of the union is the contact point; the wall
pushes the part back towards it. Two geometries are provided:

- :func:`bulb_slot`: the bayonet of the paper's car bulb (Fig. 5) unrolled into (θ_z, z): a
  circumferential slot from the locked start to a dead end, with an axial exit channel at the lock angle
  that frees the part once lifted out (the T-shaped free space of sim-notes.md).
- :func:`grid_maze`: corridors of a grid layout (method.md §7) in (x, y), with an open half-plane behind
  the exit (Fig. 4).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from takeapart.control.impedance import damping_from_stiffness, validate_gains, validate_set_point
from takeapart.control.robot import ImpedanceCommand, RobotState
from takeapart.errors import InputError
from takeapart.geometry import is_real
from takeapart.worlds.push import Push

__all__ = [
    "Box",
    "ConstraintGeometry",
    "PointMassParams",
    "PointMassRobot",
    "bulb_slot",
    "grid_maze",
]

FloatArray = NDArray[np.float64]
_INF = math.inf
_SCALAR_BOXES = 12
"""Up to this many boxes the nearest one is found in plain Python, beyond it with numpy."""


@dataclass(frozen=True)
class Box:
    """An axis-aligned box of free space in ``u = (x, y, z, r·θ_z)`` [m]; bounds may be infinite."""

    lower: tuple[float, float, float, float]
    upper: tuple[float, float, float, float]

    def __post_init__(self) -> None:
        if len(self.lower) != 4 or len(self.upper) != 4:
            raise InputError("Box: lower and upper need 4 bounds each (x, y, z, r·θ_z)")
        if any(math.isnan(x) for x in (*self.lower, *self.upper)):
            raise InputError(f"Box: a bound is NaN: {self.lower}, {self.upper} (expected numbers, ±inf too)")
        if any(lo > hi for lo, hi in zip(self.lower, self.upper, strict=True)):
            raise InputError(f"Box: a lower bound exceeds its upper bound: {self.lower} > {self.upper}")


@dataclass(frozen=True)
class ConstraintGeometry:
    """The free space of the point: a union of :class:`Box` es, and where the part starts."""

    boxes: tuple[Box, ...]
    """The free space; the part is in contact wherever it is outside all of them."""
    start_position: tuple[float, float, float]
    """TCP position at reset [m], inside the free space."""
    start_angle: float = 0.0
    """Rotation about z at reset [rad]."""
    radius: float = 0.01
    """Lever of the rotation [m]: a rotation by θ moves the contact point by r·θ."""
    name: str = ""
    """For pictures and logs."""
    key_states: tuple[tuple[str, tuple[float, float, float, float]], ...] = ()
    """Ground truth ``(kind, (x, y, z, θ_z))`` of the geometry's key states, for tests and pictures."""

    def __post_init__(self) -> None:
        if not self.boxes:
            raise InputError("ConstraintGeometry: expected at least one box of free space")
        if not self.radius > 0 or self.radius == _INF:  # NaN too
            raise InputError(f"ConstraintGeometry.radius = {self.radius}: expected a finite positive length")

    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """``(lower, upper)``: (N, 4) arrays of the boxes' bounds."""
        lower = np.array([b.lower for b in self.boxes], dtype=np.float64)
        upper = np.array([b.upper for b in self.boxes], dtype=np.float64)
        return lower, upper

    def contains(self, u: npt.ArrayLike, tolerance: float = 0.0) -> bool:
        """Whether the configuration ``u`` (4,) lies in the free space (up to ``tolerance``)."""
        lower, upper = self.bounds()
        x = np.asarray(u, dtype=np.float64)
        return bool(np.any(np.all((x >= lower - tolerance) & (x <= upper + tolerance), axis=1)))


@dataclass(frozen=True)
class PointMassParams:
    """Physical constants of the point-mass robot."""

    mass: float = 2.0
    """Mass of the part and the hand [kg] (the Panda's task-space inertia is a few kg)."""
    inertia: float = 2e-3
    """Inertia about z [kg·m²]."""
    wall_stiffness: float = 5e4
    """k_w [N/m] of a wall (a contact spring; stable with 1 ms steps for the default mass)."""
    wall_damping_ratio: float = 1.0
    """ζ_w of a wall's damper (on the normal penetration velocity)."""
    friction: float = 0.2
    """Coulomb friction coefficient μ along the wall (smoothed below :attr:`stiction_speed`)."""
    stiction_speed: float = 1e-3
    """Speed [m/s] below which friction fades linearly (avoids chattering at rest)."""
    dt: float = 1e-3
    """Control period = integration step [s]."""
    force_noise: float = 0.0
    """Standard deviation of the measured contact force [N] (and, scaled by r, the torque)."""
    max_force: float = 200.0
    """Saturation of the commanded force per axis [N] (the arm's limit)."""
    max_torque: float = 10.0
    """Saturation of the commanded torque [N·m]."""

    def __post_init__(self) -> None:
        # Finite real numbers: a NaN friction or noise read as none (NaN > 0 is false), a NaN wall
        # damping gave NaN positions, an infinite mass or step no motion at all.
        for name in ("mass", "inertia", "wall_stiffness", "dt", "stiction_speed", "max_force", "max_torque"):
            value = getattr(self, name)
            if not (is_real(value) and 0 < value < _INF):
                raise InputError(f"PointMassParams.{name} = {value!r}: expected a finite positive number")
        for name in ("wall_damping_ratio", "friction", "force_noise"):
            value = getattr(self, name)
            if not (is_real(value) and 0 <= value < _INF):
                raise InputError(f"PointMassParams.{name} = {value!r}: expected a finite number >= 0")


@dataclass
class _Command:
    """The current command, unpacked into the floats the step needs (filled by ``command``)."""

    position: list[float] = field(default_factory=lambda: [0.0] * 3)
    angle: float = 0.0
    k_p: list[list[float]] = field(default_factory=lambda: [[0.0] * 3 for _ in range(3)])
    d_p: list[list[float]] = field(default_factory=lambda: [[0.0] * 3 for _ in range(3)])
    k_z: float = 0.0
    d_z: float = 0.0
    wrench: list[float] = field(default_factory=lambda: [0.0] * 6)


def _yaw_quaternion(theta: float) -> FloatArray:
    return np.array([math.cos(0.5 * theta), 0.0, 0.0, math.sin(0.5 * theta)])


def _yaw_of(q: npt.ArrayLike) -> float:
    """Rotation about z of a quaternion (wxyz); exact for a pure yaw."""
    w, x, y, z = (float(v) for v in np.asarray(q, dtype=np.float64))
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class PointMassRobot:
    """A point mass with a rotation about z under Cartesian impedance control inside a constraint.

    Implements :class:`~takeapart.control.robot.Robot`. The impedance law is Eqs. 12-13 of the paper
    as a wrench (method.md §4): ``F = R_p (K R_pᵀ e_p − D R_pᵀ ṗ) + f_c`` with ``D = 2ζ√(m K)`` per axis,
    and likewise about z with the inertia. Only the rotation about z is a degree of freedom: torques
    about x and y are taken up by the (ideal) guide, so the orientation stays a pure yaw.
    """

    probe_duration = 0.15
    """[s] a probing pulse (``Robot.probe_duration``): the light point mass moves the 1.5 δ of a free
    probe within about 0.11 s; with the Panda's 0.6 s pulses it moves more than δ in every forward
    direction at a junction's mouth too, and junctions pass for the target (7 tests failed so)."""

    def __init__(
        self,
        geometry: ConstraintGeometry,
        params: PointMassParams | None = None,
        *,
        seed: int = 0,
    ) -> None:
        self.geometry = geometry
        self.params = params if params is not None else PointMassParams()
        self._rng = np.random.default_rng(seed)
        self._lower, self._upper = geometry.bounds()
        self._cmd = _Command()
        self._gains_key: tuple[int, int, int, float] | None = None
        self._gains_refs: tuple[object, ...] = ()
        r = geometry.radius
        self._inv_m_eff = [1.0 / m for m in [self.params.mass] * 3 + [self.params.inertia / (r * r)]]
        self._boxes = [(b.lower, b.upper) for b in geometry.boxes]
        self._inside: tuple[tuple[float, ...], tuple[float, ...]] | None = None
        """The box the part was last found inside (checked first: no contact while it stays there)."""
        self._u = [0.0] * 4
        self._v = [0.0] * 4
        self._time = 0.0
        self._push: Push | None = None
        """The push scheduled or under way, see :meth:`push`."""
        self._push_now = [0.0, 0.0, 0.0]
        """The push's force in the step under way (measured with the contact)."""
        self._state = self.reset()

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return self.params.dt

    @property
    def noise_rng(self) -> np.random.Generator:
        """The sensor noise's random stream (its state is saved with a run, to resume it exactly)."""
        return self._rng

    def reset(self) -> RobotState:
        """Put the part at the geometry's start, at rest, holding it there stiffly."""
        g = self.geometry
        self._u = [*(float(x) for x in g.start_position), g.radius * g.start_angle]
        self._v = [0.0] * 4
        self._inside = None
        self._time = 0.0
        self._push = None
        self._push_now = [0.0, 0.0, 0.0]
        self.command(
            ImpedanceCommand(
                position=np.array(g.start_position, dtype=np.float64),
                quaternion=_yaw_quaternion(g.start_angle),
                stiffness=np.array([2000.0, 2000.0, 2000.0, 20.0, 20.0, 20.0]),
            )
        )
        self._state = self._measure([0.0] * 4)
        return self._state

    def state(self) -> RobotState:
        """The latest measurement."""
        return self._state

    def command(self, cmd: ImpedanceCommand) -> None:
        """Take a new set point (Eqs. 12-13): precompute the frame-rotated stiffness and damping.

        The rotated gains are recomputed only when the stiffness, frames or damping ratio are other
        objects than last time (a controller that only moves the set point pays for the set point).

        Validated as the simulated Panda validates (:mod:`takeapart.control.impedance`): the set point
        every time, the gains when they change; :class:`~takeapart.errors.InputError` (a ValueError)
        names the field. A refused command leaves the previous one in force."""
        key = (id(cmd.stiffness), id(cmd.frame_position), id(cmd.frame_orientation), cmd.damping_ratio)
        try:
            validate_set_point(cmd)
            if key != self._gains_key:
                validate_gains(cmd)
        except ValueError as exc:
            raise InputError(str(exc)) from None
        c = self._cmd
        c.position = [float(x) for x in cmd.position]
        c.angle = _yaw_of(cmd.quaternion)
        c.wrench = [float(x) for x in cmd.wrench]
        if key == self._gains_key:
            return
        p = self.params
        k = np.asarray(cmd.stiffness, dtype=np.float64)
        r_p = np.asarray(cmd.frame_position, dtype=np.float64)
        r_o = np.asarray(cmd.frame_orientation, dtype=np.float64)
        zeta = float(cmd.damping_ratio)
        c.k_p = ((r_p * k[:3]) @ r_p.T).tolist()
        c.d_p = ((r_p * damping_from_stiffness(k[:3], zeta, p.mass)) @ r_p.T).tolist()
        # About z: the z-z entry of R_o K_o R_oᵀ (the guide takes the other axes).
        row = r_o[2]
        c.k_z = float(np.dot(row * k[3:], row))
        c.d_z = float(np.dot(row * damping_from_stiffness(k[3:], zeta, p.inertia), row))
        # Keep the arrays alive so that their ids cannot be reused by new objects.
        self._gains_key = key
        self._gains_refs = (cmd.stiffness, cmd.frame_position, cmd.frame_orientation)

    def push(self, force: npt.ArrayLike, *, delay: float, duration: float) -> None:
        """Schedule an external push on the part, as :meth:`takeapart.worlds.sim.panda.PandaRobot.push`
        does: a half sine of force at the part (the TCP: no moment), peak ``force``, over ``duration``
        seconds from ``delay`` seconds after now. It moves the part and the sensor reads it with the
        contact force. One push at a time (a new one replaces the one scheduled, which stops at once);
        :meth:`reset` cancels it.
        """
        self._push = Push.schedule(force, now=self._time, delay=delay, duration=duration)
        self._push_now = [0.0, 0.0, 0.0]

    def _contact(self, applied: list[float]) -> list[float]:
        """The wall's generalised force in u-space (4,): spring-damper along the penetration, friction
        along the wall.

        ``applied`` (4,) is the rest of the generalised force of this step (the command). Friction is
        the regularised Coulomb law ``μ f_n min(s / v_s, 1)`` of the sliding speed s, taken implicitly:
        at the tangential velocity the step ends with (backward Euler), which opposes the velocity the
        step would end with without friction and never exceeds what stops it. The explicit law on the
        current velocity over-corrected once μ f_n dt / (m v_s) > 2 (above ~20 N of normal force with
        the defaults), flipping the velocity's sign every step and creeping the faster the harder the
        part was pressed. The steady creep is the same, v_s f_t / (μ f_n) under a tangential push
        f_t < μ f_n, and sliding (s > v_s) meets μ f_n as before.

        Scalar Python on purpose: on 4-vectors numpy's per-call overhead is most of the cost, and this
        fake robot is stepped hundreds of thousands of times per learning run.
        """
        u = self._u
        box = self._inside
        if box is not None and all(lo <= x <= hi for lo, x, hi in zip(box[0], u, box[1], strict=True)):
            return [0.0, 0.0, 0.0, 0.0]  # still inside the box it was last inside
        g0, g1, g2, g3, d2 = self._nearest_gap(u)
        if d2 == 0.0:
            return [0.0, 0.0, 0.0, 0.0]
        p = self.params
        depth = math.sqrt(d2)
        n0, n1, n2, n3 = g0 / depth, g1 / depth, g2 / depth, g3 / depth
        w0, w1, w2, w3 = self._inv_m_eff
        v0, v1, v2, v3 = self._v
        # The effective mass of u along the normal: m for the translations, I/r² for the arc.
        m_n = 1.0 / (n0 * n0 * w0 + n1 * n1 * w1 + n2 * n2 * w2 + n3 * n3 * w3)
        v_n = v0 * n0 + v1 * n1 + v2 * n2 + v3 * n3
        f_n = p.wall_stiffness * depth - 2.0 * p.wall_damping_ratio * math.sqrt(p.wall_stiffness * m_n) * v_n
        f_n = max(f_n, 0.0)
        f0, f1, f2, f3 = f_n * n0, f_n * n1, f_n * n2, f_n * n3
        if p.friction > 0.0 and f_n > 0.0:
            dt = p.dt
            a0, a1, a2, a3 = applied
            p0 = v0 + dt * w0 * (a0 + f0)
            p1 = v1 + dt * w1 * (a1 + f1)
            p2 = v2 + dt * w2 * (a2 + f2)
            p3 = v3 + dt * w3 * (a3 + f3)
            along = p0 * n0 + p1 * n1 + p2 * n2 + p3 * n3
            t0, t1, t2, t3 = p0 - along * n0, p1 - along * n1, p2 - along * n2, p3 - along * n3
            speed = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2 + t3 * t3)
            if speed > 0.0:
                e0, e1, e2, e3 = t0 / speed, t1 / speed, t2 / speed, t3 / speed
                m_t = 1.0 / (e0 * e0 * w0 + e1 * e1 * w1 + e2 * e2 * w2 + e3 * e3 * w3)  # along the sliding
                coulomb = p.friction * f_n
                viscous = coulomb / p.stiction_speed  # the slope of the law below v_s
                # s_end = speed − dt f / m_t with f = min(viscous s_end, coulomb), solved for f:
                f = min(coulomb, viscous * speed / (1.0 + viscous * dt / m_t))
                f0, f1, f2, f3 = f0 - f * e0, f1 - f * e1, f2 - f * e2, f3 - f * e3
        return [f0, f1, f2, f3]

    def _nearest_gap(self, u: list[float]) -> tuple[float, float, float, float, float]:
        """The step from ``u`` to the nearest point of the free space, and its squared length (0
        inside a box, which is then remembered as :attr:`_inside`). The first nearest box wins a tie."""
        if len(self._boxes) > _SCALAR_BOXES:
            x = np.array(u)
            gaps = np.minimum(np.maximum(x, self._lower), self._upper) - x
            d2s = np.einsum("ij,ij->i", gaps, gaps)
            i = int(np.argmin(d2s))
            self._inside = self._boxes[i] if d2s[i] == 0.0 else None
            g = gaps[i]
            return float(g[0]), float(g[1]), float(g[2]), float(g[3]), float(d2s[i])
        x0, x1, x2, x3 = u
        best = None
        best_d2 = _INF
        for box in self._boxes:
            (l0, l1, l2, l3), (h0, h1, h2, h3) = box
            g0 = min(max(x0, l0), h0) - x0
            g1 = min(max(x1, l1), h1) - x1
            g2 = min(max(x2, l2), h2) - x2
            g3 = min(max(x3, l3), h3) - x3
            d2 = g0 * g0 + g1 * g1 + g2 * g2 + g3 * g3
            if d2 == 0.0:
                self._inside = box
                return 0.0, 0.0, 0.0, 0.0, 0.0
            if d2 < best_d2:
                best, best_d2 = (g0, g1, g2, g3), d2
        self._inside = None
        assert best is not None
        return best[0], best[1], best[2], best[3], best_d2

    def _measure(self, contact: list[float]) -> RobotState:
        r = self.geometry.radius
        u, v = self._u, self._v
        push = self._push_now
        force = np.array([contact[0] + push[0], contact[1] + push[1], contact[2] + push[2]])
        torque = np.array([0.0, 0.0, r * contact[3]])
        noise = self.params.force_noise
        if noise > 0.0:
            force += self._rng.normal(0.0, noise, 3)
            torque[2] += r * self._rng.normal(0.0, noise)
        return RobotState(
            time=self._time,
            position=np.array(u[:3]),
            quaternion=_yaw_quaternion(u[3] / r),
            velocity=np.array(v[:3]),
            angular_velocity=np.array([0.0, 0.0, v[3] / r]),
            force=force,
            torque=torque,
        )

    def step(self) -> RobotState:
        """Advance one control period (semi-implicit Euler) and measure."""
        p = self.params
        c = self._cmd
        r = self.geometry.radius
        u, v = self._u, self._v
        x0, x1, x2, x3 = u
        v0, v1, v2, v3 = v
        e0, e1, e2 = c.position[0] - x0, c.position[1] - x1, c.position[2] - x2
        f_cmd = []
        for (k0, k1, k2), (d0, d1, d2), w in zip(c.k_p, c.d_p, c.wrench[:3], strict=True):
            f = (k0 * e0 + k1 * e1 + k2 * e2) - (d0 * v0 + d1 * v1 + d2 * v2) + w
            f_cmd.append(min(max(f, -p.max_force), p.max_force))
        # Shortest angular error, as 2 log(q_d ∗ q̄) does.
        err = math.remainder(c.angle - x3 / r, 2.0 * math.pi)
        tau = c.k_z * err - c.d_z * (v3 / r) + c.wrench[5]
        tau = min(max(tau, -p.max_torque), p.max_torque)
        if self._push is not None:
            push = self._push.force_at(self._time)
            if push is None:
                self._push = None
                self._push_now = [0.0, 0.0, 0.0]
            else:
                self._push_now = push.tolist()
                f_cmd = [f + fp for f, fp in zip(f_cmd, self._push_now, strict=True)]
        applied = [*f_cmd, tau / r]  # the torque as a force on the arc coordinate (lever r)
        contact = self._contact(applied)
        acc = [(f + fc) / p.mass for f, fc in zip(f_cmd, contact[:3], strict=True)]
        # Arc coordinate: r θ̈ = r (τ + r F_arc) / I.
        acc.append(r * (tau + r * contact[3]) / p.inertia)
        dt = p.dt
        self._v = v = [vk + dt * a for vk, a in zip(v, acc, strict=True)]
        self._u = [uk + dt * vk for uk, vk in zip(u, v, strict=True)]
        self._time += dt
        self._state = self._measure(contact)
        return self._state


# -- geometries --------------------------------------------------------------------------------------


def bulb_slot(
    *,
    lock_angle_deg: float = 30.0,
    dead_end_deg: float = 20.0,
    play_deg: float = 1.5,
    clearance: float = 3e-4,
    channel_half_width_deg: float = 1.4,
    exit_height: float = 0.013,
    radius: float = 0.025,
) -> ConstraintGeometry:
    """The bayonet of the car bulb (paper Fig. 5) unrolled into (θ_z, z), as a point-mass constraint.

    The part starts locked at θ = 0, z = 0, in a circumferential slot of axial play ± ``clearance``
    that runs from ``-play_deg`` to ``lock_angle_deg + dead_end_deg`` (a negative ``lock_angle_deg``
    mirrors the geometry; ``dead_end_deg = 0`` removes the dead end). At the lock angle an axial
    channel of half-width ``channel_half_width_deg`` leads up; above ``exit_height`` the part is free.
    Laterally (x, y) the part is held in the bore with ± ``clearance``.
    The four key states: start (θ = 0), decision (the junction), penalty (the dead end), target (out).
    """
    # Finite numbers (a NaN passed the comparisons and made a free space of NaN bounds).
    for name, value, zero_ok in (
        ("exit_height", exit_height, False),
        ("clearance", clearance, False),
        ("channel_half_width_deg", channel_half_width_deg, False),
        ("radius", radius, False),
        ("play_deg", play_deg, True),
        ("dead_end_deg", dead_end_deg, True),
    ):
        if not (math.isfinite(value) and (value >= 0 if zero_ok else value > 0)):
            least = ">= 0" if zero_ok else "> 0"
            raise InputError(f"bulb_slot: {name} = {value!r}: expected a finite number {least}")
    if not math.isfinite(lock_angle_deg):
        raise InputError(f"bulb_slot: lock_angle_deg = {lock_angle_deg!r}: expected a finite angle")
    if abs(lock_angle_deg) <= channel_half_width_deg:
        raise InputError("bulb_slot: |lock_angle_deg| must exceed the channel's half-width")
    sign = 1.0 if lock_angle_deg > 0 else -1.0
    r = radius
    arc = math.radians
    lock = abs(lock_angle_deg)
    end = lock + max(dead_end_deg, channel_half_width_deg)
    lo_bar, hi_bar = -play_deg, end
    lo_ch, hi_ch = lock - channel_half_width_deg, lock + channel_half_width_deg
    if sign < 0:
        lo_bar, hi_bar = -hi_bar, -lo_bar
        lo_ch, hi_ch = -hi_ch, -lo_ch
    c = clearance
    boxes = (
        Box((-c, -c, -c, r * arc(lo_bar)), (c, c, c, r * arc(hi_bar))),
        Box((-c, -c, -c, r * arc(lo_ch)), (c, c, exit_height, r * arc(hi_ch))),
        Box((-_INF, -_INF, exit_height, -_INF), (_INF, _INF, _INF, _INF)),
    )
    key: tuple[tuple[str, tuple[float, float, float, float]], ...] = (
        ("start", (0.0, 0.0, 0.0, 0.0)),
        ("decision", (0.0, 0.0, 0.0, sign * arc(lock))),
        ("target", (0.0, 0.0, exit_height, sign * arc(lock))),
    )
    if dead_end_deg > channel_half_width_deg:
        key = (*key, ("penalty", (0.0, 0.0, 0.0, sign * arc(end))))
    return ConstraintGeometry(boxes, (0.0, 0.0, 0.0), 0.0, r, "bulb slot", key)


def _read_layout(layout: str | Sequence[str]) -> list[str]:
    """The rows of a layout given as text or as rows, validated by the grid maze's own parser."""
    from takeapart.worlds.gridmaze import parse_layout

    text = layout if isinstance(layout, str) else "\n".join(layout)
    return list(parse_layout(text.strip("\n"), name="grid_maze").rows)


def grid_maze(
    layout: str | Sequence[str],
    *,
    start_cell: tuple[int, int] | None = None,
    pitch: float = 0.03,
    corridor: float = 0.003,
    clearance: float = 3e-4,
) -> ConstraintGeometry:
    """Corridors of a grid layout (method.md §7) in (x, y), with an open half-plane behind the exit.

    Cell (row, col) is centred at ``x = col·pitch``, ``y = −row·pitch``. Each corridor cell is a free
    square of side ``corridor`` (the pin's free space, i.e. the corridor width minus the pin), joined to
    its corridor neighbours by free strips of the same width. The exit cell ``E`` on the border opens
    into the half-plane beyond that border (rows first: an exit in a corner opens upward or downward).
    The pin is held in the maze's depth (z ± ``clearance``). ``start_cell`` defaults to ``S`` or else
    the first corridor cell.
    """
    rows = _read_layout(layout)
    n_rows, n_cols = len(rows), len(rows[0])
    free = {(i, j) for i in range(n_rows) for j in range(n_cols) if rows[i][j] != "#"}
    exits = [(i, j) for (i, j) in free if rows[i][j] == "E"]
    if len(exits) != 1:
        raise InputError(f"grid_maze: expected exactly one exit E, found {len(exits)}")
    if start_cell is None:
        starts = [(i, j) for (i, j) in free if rows[i][j] == "S"]
        start_cell = starts[0] if starts else min(free - set(exits))
    if start_cell not in free:
        raise InputError(f"grid_maze: start cell {start_cell} is not a corridor cell")
    if not 0 < corridor < pitch:
        raise InputError("grid_maze: expected 0 < corridor < pitch")
    h = 0.5 * corridor
    c = clearance

    def centre(i: int, j: int) -> tuple[float, float]:
        return j * pitch, -i * pitch

    boxes: list[Box] = []
    for i, j in sorted(free):
        x, y = centre(i, j)
        boxes.append(Box((x - h, y - h, -c, -_INF), (x + h, y + h, c, _INF)))
        if (i, j + 1) in free:
            boxes.append(Box((x, y - h, -c, -_INF), (x + pitch, y + h, c, _INF)))
        if (i + 1, j) in free:
            boxes.append(Box((x - h, y - pitch, -c, -_INF), (x + h, y, c, _INF)))
    ei, ej = exits[0]
    ex, ey = centre(ei, ej)
    half = 0.5 * pitch
    if ei == 0:
        boxes.append(Box((ex - h, ey, -c, -_INF), (ex + h, ey + half, c, _INF)))
        boxes.append(Box((-_INF, ey + half, -_INF, -_INF), (_INF, _INF, _INF, _INF)))
    elif ei == n_rows - 1:
        boxes.append(Box((ex - h, ey - half, -c, -_INF), (ex + h, ey, c, _INF)))
        boxes.append(Box((-_INF, -_INF, -_INF, -_INF), (_INF, ey - half, _INF, _INF)))
    elif ej == 0:
        boxes.append(Box((ex - half, ey - h, -c, -_INF), (ex, ey + h, c, _INF)))
        boxes.append(Box((-_INF, -_INF, -_INF, -_INF), (ex - half, _INF, _INF, _INF)))
    elif ej == n_cols - 1:
        boxes.append(Box((ex, ey - h, -c, -_INF), (ex + half, ey + h, c, _INF)))
        boxes.append(Box((ex + half, -_INF, -_INF, -_INF), (_INF, _INF, _INF, _INF)))
    else:
        raise InputError(f"grid_maze: the exit {exits[0]} is not on the border")
    sx, sy = centre(*start_cell)
    return ConstraintGeometry(tuple(boxes), (sx, sy, 0.0), 0.0, 0.01, "grid maze", ())
