"""Force-monitored execution of edges on any :class:`~takeapart.control.robot.Robot` (paper Sec. IV).

Assembly runs each edge's reverse DMP under the compliance it was recorded with, watching the contact
wrench against the reference (the sign-flipped disassembly wrench at the mapped phase):

- **slow down** (refs. [22], [4]): the DMP is integrated with the temporal scaling
  ``ν = 1 / (1 + α_F max(0, ‖e_F‖ − F_tol))`` (torque deviations count through ``F_tol / M_tol``),
  low-pass filtered, so the path as a function of phase is kept while the robot waits for the contact
  to give;
- **back off and retry** (ref. [11]): if the deviation still rises while slowed down (or a safety limit
  is reached), the forward DMP takes over at the mapped phase and runs for a short time, away from the
  contact, then the reverse DMP resumes (ref. [23]: the switch keeps the commanded pose continuous) a
  little slower than before;
- after a bounded number of retries the edge **gives up**: the set point is brought to the measured pose
  so the robot stops pushing, and the failure is reported, never hidden.

Every slow-down, back-off, retry and give-up is an :class:`Event` with its time and phase. The same loop
replays an edge forward (disassembly) without monitoring, to measure the disassembly wrench.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from takeapart.assembly.ilc import EdgeCorrection
from takeapart.assembly.policy import AssemblyEdge, AssemblyPolicy
from takeapart.config import check_field_types
from takeapart.control.explorer import CompliantExplorer, describe_direction
from takeapart.control.robot import ImpedanceCommand, Robot, RobotState, check_safety_limit
from takeapart.errors import InputError
from takeapart.geometry import Pose
from takeapart.primitives.dmp import CartesianDMP, DMPState

FloatArray = NDArray[np.float64]


MAX_RETRIES = 100
"""Most back-offs an edge may be allowed (``ExecutionConfig.max_retries``)."""
MAX_HOLD_TIME = 10.0
"""[s] most any of the exception strategy's durations may be (the defaults: 0.03-0.5 s)."""
MAX_TIME_FACTOR = 100.0
"""Most ``time_factor`` may be: an edge may take at most this × its recorded duration."""
_HOLD_TIMES = ("nu_time_constant", "rise_window", "backoff_time", "settle_time", "correction_blend_time")
_LEAST = {"force_tolerance": 0.01, "torque_tolerance": 0.001, "retry_slowdown": 0.1}
"""The smallest tolerances [N, N·m] and retry speed factor a config may set."""
MAX_SLOWDOWN_GAIN = 100.0
"""[1/N] the largest α_F (the default 0.2: ν halves 5 N past the tolerance)."""


@dataclass(frozen=True)
class ExecutionConfig:
    """Force monitoring and exception strategy (method.md §5). Defaults are the tuned values."""

    force_tolerance: float = 2.0
    """F_tol [N]: force deviations below this do not slow the motion."""
    torque_tolerance: float = 0.15
    """M_tol [N·m]: the torque counterpart."""
    slowdown_gain: float = 0.2
    """α_F [1/N] of ν = 1 / (1 + α_F max(0, ‖e_F‖ − F_tol))."""
    nu_time_constant: float = 0.03
    """[s] low-pass of ν (a step in force does not jerk the DMP)."""
    slowdown_nu: float = 0.8
    """The law's ν below this counts as a slow-down (one event each time it falls below it after it was
    back above ``slowdown_release_nu``; the cap a retry puts on the speed is not a slow-down)."""
    slowdown_release_nu: float = 0.9
    """A slow-down has ended when the law's ν is back above this: the counting's hysteresis (sensor noise
    makes ν dither about ``slowdown_nu``, and counting every downward crossing gave up to 106 slow-downs
    in one trial of the bulb). Only the count and the log depend on it, not the motion."""
    backoff_nu: float = 0.25
    """Back off when the law has slowed below this and the deviation still rises ..."""
    rise_window: float = 0.1
    """... over this window [s]."""
    backoff_time: float = 0.5
    """[s] of forward motion in a back-off."""
    retry_slowdown: float = 0.6
    """Each retry runs at most at this factor of the previous retry's speed."""
    max_retries: int = 3
    """Back-offs allowed per edge; one more gives up (0: give up at the first)."""
    force_limit: float = 40.0
    """[N] safety limit: an immediate back-off (and, after the retries, the give-up); a wrench still past
    a limit when a back-off ends is backed off from further, never retried into, within the edge's time."""
    torque_limit: float = 5.0
    """[N·m] safety limit (the default of a task's ``[task] torque_limit``, which says why)."""
    settle_time: float = 0.3
    """[s] held at the end of each edge."""
    time_factor: float = 8.0
    """An edge fails when it takes longer than this × its recorded duration (plus back-offs); from 1 (an
    edge at full speed takes its recorded duration) to :data:`MAX_TIME_FACTOR`."""
    position_tolerance: float = 0.0015
    """[m] the assembly succeeded when the part ends this close to the assembled pose ..."""
    angle_tolerance_deg: float = 3.0
    """... and this close in orientation."""
    correction_blend_time: float = 0.2
    """[s] at the start of an edge, the ILC offset still applied at the key state (the previous edge's
    last one, or none) fades into the new edge's own over this time: each edge's correction is learned
    and filtered on its own, and a step of millimetres in the set point would hit the part."""
    recognise_home: bool = True
    """An assembly that ends outside the tolerances (or gives up) within the place tolerance of the
    assembled pose is probed there, as the explorer probes a state (:func:`recognise_home`): if the part
    allows exactly the directions the assembled state allowed, it is home, and the assembly succeeded.
    A casing turned a few degrees puts home a few degrees from the pose learned; its end stop, not the
    pose, says the part is there."""

    def __post_init__(self) -> None:
        check_field_types(self)
        for name, value in self.__dict__.items():
            if name == "recognise_home":  # the one switch; every other field is a number
                continue
            if name == "max_retries":
                if not 0 <= value <= MAX_RETRIES:
                    raise ValueError(f"max_retries = {value}: expected from 0 to {MAX_RETRIES}")
            elif not math.isfinite(value) or value <= 0:
                raise ValueError(f"{name} = {value}: expected a positive number")
            elif name in _HOLD_TIMES and value > MAX_HOLD_TIME:  # a typo would stall every edge
                raise ValueError(f"{name} = {value}: expected at most {MAX_HOLD_TIME:g} s")
        for name in ("force_limit", "torque_limit"):
            problem = check_safety_limit(name, getattr(self, name))
            if problem is not None:
                raise ValueError(problem)
        if self.time_factor > MAX_TIME_FACTOR:
            raise ValueError(f"time_factor = {self.time_factor}: expected at most {MAX_TIME_FACTOR:g}")
        if self.time_factor < 1.0:  # an edge takes its recorded duration at full speed
            raise ValueError(
                f"time_factor = {self.time_factor}: expected at least 1 (below, every edge times out, "
                "even one never slowed down)"
            )
        for name, least in _LEAST.items():  # below these the monitoring reads every contact as a jam
            if getattr(self, name) < least:
                raise ValueError(f"{name} = {getattr(self, name)}: expected at least {least:g}")
        if self.slowdown_gain > MAX_SLOWDOWN_GAIN:
            raise ValueError(
                f"slowdown_gain = {self.slowdown_gain}: expected at most {MAX_SLOWDOWN_GAIN:g} 1/N"
            )
        if not self.backoff_nu < self.slowdown_nu < 1.0:  # both named: either may be the one given
            raise ValueError(
                f"backoff_nu = {self.backoff_nu:g}, slowdown_nu = {self.slowdown_nu:g}: expected "
                "0 < backoff_nu < slowdown_nu < 1 (slowdown_release_nu lies between slowdown_nu and 1)"
            )
        if not self.slowdown_nu <= self.slowdown_release_nu < 1.0:
            # ν = 1 only without any deviation, which its low-pass approaches but never reaches
            raise ValueError(
                f"slowdown_release_nu = {self.slowdown_release_nu}: expected at least slowdown_nu "
                f"({self.slowdown_nu:g}) and below 1"
            )
        if self.retry_slowdown > 1.0:
            raise ValueError(f"retry_slowdown = {self.retry_slowdown}: expected at most 1")


@dataclass(frozen=True)
class Event:
    """Something the exception strategy did."""

    kind: str
    """``slowdown``, ``backoff``, ``retry``, ``giveup`` or ``timeout``."""
    time: float
    """[s] since the execution began."""
    edge: int
    """Index of the edge on the disassembly path."""
    progress: float
    """Forward phase progress s ∈ [0, 1] where it happened."""
    force: float
    """[N] contact force magnitude at that moment."""


@dataclass(frozen=True)
class EdgeTrace:
    """What was measured on one edge, on the forward phase of the edge."""

    edge: int
    progress: FloatArray
    """(T,) forward phase progress of every sample on the edge's own motion: back-offs excluded, and of
    a try that backed off, only the part the retry did not pass over again."""
    wrench: FloatArray
    """(T, 6) contact force and torque on the part."""


@dataclass(frozen=True)
class ExecutionResult:
    """The outcome of running a sequence of edges."""

    success: bool
    reason: str
    """Why it failed; empty on success."""
    events: tuple[Event, ...]
    traces: tuple[EdgeTrace, ...]
    peak_force: float
    """[N] the largest contact force measured, the probing for home (``recognised``) included."""
    peak_torque: float
    """[N·m] the largest contact torque, likewise."""
    duration: float
    """[s] of robot time."""
    final: Pose
    final_force: float
    """[N] contact force magnitude when the execution ended."""
    goal_error: tuple[float, float]
    """(m, deg) from ``final`` to the pose the execution was to end at (the assembled pose the robot
    learned, or the disassembled one): what the success check compares with the tolerances."""
    recognised: str
    """Where the pose check failed and probing recognised the assembled state (``recognise_home``):
    what the probes found; empty otherwise. ``duration`` includes the probing's time."""

    def count(self, kind: str) -> int:
        """Number of events of ``kind``."""
        return sum(e.kind == kind for e in self.events)


Observer = Callable[[float, RobotState], None]
"""``observer(time, state)``: called after every control period (e.g. to render frames)."""


@dataclass
class _Run:
    """Mutable bookkeeping of one execution."""

    robot: Robot
    config: ExecutionConfig
    damping_ratio: float
    """ζ of every command: the policy's (the compliance of disassembly)."""
    observer: Observer | None = None
    time: float = 0.0
    peak_force: float = 0.0
    peak_torque: float = 0.0
    events: list[Event] = field(default_factory=list)
    command_p: FloatArray | None = None
    command_q: FloatArray | None = None
    offset_p: FloatArray = field(default_factory=lambda: np.zeros(3))
    """The ILC position offset applied last (carried into the next edge, see ``correction_blend_time``)."""
    offset_phi: FloatArray = field(default_factory=lambda: np.zeros(3))

    def step(self, cmd: ImpedanceCommand) -> RobotState:
        self.robot.command(cmd)
        st = self.robot.step()
        self.time += self.robot.dt
        self.peak_force = max(self.peak_force, math.sqrt(float(st.force @ st.force)))
        self.peak_torque = max(self.peak_torque, math.sqrt(float(st.torque @ st.torque)))
        if self.observer is not None:
            self.observer(self.time, st)
        return st


def _progress(x: float, alpha_x: float) -> float:
    return min(max(-math.log(max(x, 1e-300)) / alpha_x, 0.0), 1.0)


def _command(
    edge: AssemblyEdge,
    i: int,
    state: DMPState,
    offset: tuple[FloatArray, FloatArray] | None,
    damping: float,
) -> ImpedanceCommand:
    p = state.position
    q = state.quaternion
    if offset is not None:
        p = p + offset[0]
        q = _turned(q, offset[1])
    return ImpedanceCommand(
        position=np.array(p),
        quaternion=np.array(q),
        stiffness=edge.stiffness[i],
        frame_position=edge.frames_p[i],
        frame_orientation=edge.frames_o[i],
        damping_ratio=damping,
    )


def _turned(q: FloatArray, rotvec: FloatArray) -> FloatArray:
    """exp(½ δφ) ∗ q for a rotation vector δφ (world frame), in scalars: this runs every control
    period, where the array helpers of ``primitives.quaternion`` cost tens of µs on one quaternion."""
    vx, vy, vz = rotvec.tolist()
    angle = math.sqrt(vx * vx + vy * vy + vz * vz)
    if angle == 0.0:
        return q
    k = math.sin(0.5 * angle) / angle
    aw, ax, ay, az = math.cos(0.5 * angle), k * vx, k * vy, k * vz
    bw, bx, by, bz = q.tolist()
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def _give_up(run: _Run, edge: AssemblyEdge, i: int, reason: str, kind: str, s: float) -> str:
    """Stop pushing: set point to the measured pose, hold, and report."""
    st = run.robot.state()
    run.events.append(Event(kind, run.time, edge.index, s, float(np.linalg.norm(st.force))))
    hold = ImpedanceCommand(
        position=np.array(st.position),
        quaternion=np.array(st.quaternion),
        stiffness=edge.stiffness[i],
        frame_position=edge.frames_p[i],
        frame_orientation=edge.frames_o[i],
        damping_ratio=run.damping_ratio,
    )
    for _ in range(max(1, round(run.config.settle_time / run.robot.dt))):
        run.step(hold)
    return reason


def _run_edge(
    run: _Run, edge: AssemblyEdge, *, reverse: bool, monitor: bool, correction: EdgeCorrection | None
) -> tuple[EdgeTrace, str]:
    """Execute one edge (reverse DMP for assembly, forward for a disassembly replay)."""
    cfg = run.config
    robot = run.robot
    dt = robot.dt
    own: CartesianDMP = edge.reverse if reverse else edge.forward
    other: CartesianDMP = edge.forward if reverse else edge.reverse
    alpha_x = own.alpha_x
    n = edge.samples
    state = own.start_state()
    if run.command_p is not None and run.command_q is not None:
        # Continue from where the previous edge's set point ended (the same key state), no jump.
        state.position[:] = run.command_p
        q = run.command_q if float(run.command_q @ state.quaternion) >= 0 else -run.command_q
        state.quaternion[:] = q
    law = 1.0  # the slow-down law's ν, low-pass filtered: how far the wrench deviates
    zero = np.zeros(3)
    start = correction.at(1.0 if reverse else 0.0) if correction is not None else (zero, zero)
    carry_p, carry_phi = run.offset_p - start[0], run.offset_phi - start[1]
    carrying = bool(carry_p.any() or carry_phi.any())
    offset: tuple[FloatArray, FloatArray] | None = None
    nu = 1.0  # the DMP's temporal scaling: the law, capped by the retries' caution
    nu_cap = 1.0
    blend = min(1.0, dt / cfg.nu_time_constant)
    window = max(1, round(cfg.rise_window / dt))
    # The deviation of the last `window` steps of this try: "rising" compares with the one a window ago,
    # so a try (the edge's first, or a retry) is judged on what it measured itself: a retry into a push
    # that is still rising backs off again a window later, not at its first step on the deviation the
    # back-off measured.
    history = [math.inf] * window
    slowed = False
    retries = 0
    backoff_left = 0.0
    settle_left = cfg.settle_time
    budget = cfg.time_factor * own.tau + cfg.settle_time
    elapsed = 0.0
    progress: list[float] = []
    wrench: list[FloatArray] = []
    tol_ratio = cfg.force_tolerance / cfg.torque_tolerance
    ref = edge.reference
    reason = ""
    k = 0
    while True:
        backing = backoff_left > 0.0
        x = state.x
        s_own = _progress(x, alpha_x)
        s = (1.0 - s_own) if (reverse != backing) else s_own
        i = min(int(s * n), n - 1)
        if correction is not None or carrying:
            dp, dphi = correction.at(s) if correction is not None else (zero, zero)
            if carrying:
                w = 1.0 - elapsed / cfg.correction_blend_time
                if w > 0.0:
                    dp, dphi = dp + w * carry_p, dphi + w * carry_phi
                else:
                    carrying = False
            offset = (dp, dphi) if correction is not None or carrying else None
        st = run.step(_command(edge, i, state, offset, run.damping_ratio))
        elapsed += dt
        f_mag = math.sqrt(float(st.force @ st.force))
        m_mag = math.sqrt(float(st.torque @ st.torque))
        if not (math.isfinite(f_mag) and math.isfinite(m_mag)):  # a broken sensor: nothing to judge by
            why = f"edge {edge.index}: stopped: the measured wrench is no finite number"
            reason = _give_up(run, edge, i, why, "giveup", s)
            break
        if not backing:
            progress.append(s)
            wrench.append(np.concatenate([st.force, st.torque]))
        over = f_mag > cfg.force_limit or m_mag > cfg.torque_limit
        if not monitor and over:
            # A replay is not force-monitored, but the safety limits hold on every motion.
            reason = _give_up(
                run,
                edge,
                i,
                f"edge {edge.index}: stopped at the safety limit ({f_mag:.1f} N, {m_mag:.2f} N·m)",
                "giveup",
                s,
            )
            break
        if monitor:
            e_f = st.force - ref[i, :3]
            e_m = st.torque - ref[i, 3:]
            dev = max(math.sqrt(float(e_f @ e_f)) - cfg.force_tolerance, 0.0) + tol_ratio * max(
                math.sqrt(float(e_m @ e_m)) - cfg.torque_tolerance, 0.0
            )
            law += blend * (1.0 / (1.0 + cfg.slowdown_gain * dev) - law)
            nu = min(law, nu_cap)
            rising = dev > history[k % window] + 1e-9
            history[k % window] = dev
            k += 1
            # Slow-downs and back-offs are judged on the law, not on the capped ν: a retry's cap is
            # caution, not a sign of contact (below backoff_nu it would make any deviation a back-off).
            if law < cfg.slowdown_nu and not slowed and not backing:
                run.events.append(Event("slowdown", run.time, edge.index, s, f_mag))
            slowed = law < (cfg.slowdown_release_nu if slowed else cfg.slowdown_nu)
            if not backing and (over or (law < cfg.backoff_nu and rising and dev > 0.0)):
                retries += 1
                if retries > cfg.max_retries:
                    why = "safety limit" if over else "the force kept rising"
                    reason = _give_up(
                        run,
                        edge,
                        i,
                        f"edge {edge.index}: gave up after {cfg.max_retries} retries at phase progress "
                        f"{s:.2f} ({why}; {f_mag:.1f} N, {m_mag:.2f} N·m)",
                        "giveup",
                        s,
                    )
                    break
                run.events.append(Event("backoff", run.time, edge.index, s, f_mag))
                state = own.switch_state(state, to=other)
                backoff_left = cfg.backoff_time
                budget += cfg.backoff_time
                continue
        if backing:
            if s_own < 1.0:  # here s_own is the backed-along motion's progress: held at its end too
                other.step(state, dt, 1.0)
            backoff_left -= dt
            if backoff_left <= 0.0 and over:
                # Backed off and still past the limit: a retry into it would back off again at its first
                # step (the retries spent on one push in milliseconds). Back off on while it lasts; the
                # edge's time budget bounds that, as it bounds the edge.
                if elapsed > budget:
                    reason = _give_up(
                        run,
                        edge,
                        i,
                        f"edge {edge.index}: did not finish within {budget:.1f} s: still at the safety limit "
                        f"while backing off ({f_mag:.1f} N, {m_mag:.2f} N·m)",
                        "timeout",
                        s,
                    )
                    break
                backoff_left = dt
            elif backoff_left <= 0.0:
                # The retry passes again over what the aborted try measured beyond here: keep only the
                # pass that goes on (the ILC learns from it, not from the jam it backed away from).
                state = other.switch_state(state, to=own)
                s_own = _progress(state.x, alpha_x)
                s = (1.0 - s_own) if reverse else s_own
                ahead = -1.0 if reverse else 1.0
                while progress and (progress[-1] - s) * ahead > 0.0:
                    progress.pop()
                    wrench.pop()
                nu_cap *= cfg.retry_slowdown
                nu = min(law, nu_cap)
                history = [math.inf] * window
                # a back-off from the end's hold: the retry holds it whole, and its time is the edge's
                budget += cfg.settle_time - settle_left
                settle_left = cfg.settle_time
                run.events.append(Event("retry", run.time, edge.index, s, f_mag))
            continue
        if s_own >= 1.0:
            # The motion has ended (x = e^−α_x): hold its end while the robot settles. Integrating on
            # would let the forcing term, which decays only as fast as x, carry the set point past
            # the goal (3.4 mm in 0.3 s at the end of a 15 s maze edge).
            settle_left -= dt
            if settle_left <= 0.0:
                break
        else:
            own.step(state, dt, nu)
        if elapsed > budget:
            reason = _give_up(
                run, edge, i, f"edge {edge.index}: did not finish within {budget:.1f} s", "timeout", s
            )
            break
    run.command_p = state.position.copy()
    run.command_q = state.quaternion.copy()
    run.offset_p, run.offset_phi = offset if offset is not None else (zero, zero)
    trace = EdgeTrace(
        edge.index,
        np.asarray(progress, dtype=np.float64),
        np.asarray(wrench, dtype=np.float64).reshape(-1, 6),
    )
    return trace, reason


def _execute(
    robot: Robot,
    policy: AssemblyPolicy,
    config: ExecutionConfig,
    *,
    reverse: bool,
    corrections: Sequence[EdgeCorrection] | None,
    observer: Observer | None,
) -> ExecutionResult:
    run = _Run(robot, config, policy.damping_ratio, observer)
    edges = policy.edges if reverse else tuple(reversed(policy.edges))
    traces = []
    reason = ""
    for edge in edges:
        corr = None if corrections is None else corrections[edge.index]
        trace, reason = _run_edge(run, edge, reverse=reverse, monitor=reverse, correction=corr)
        traces.append(trace)
        if reason:
            break
    st = robot.state()
    final = Pose.of(st.position, st.quaternion)
    final_force = float(np.linalg.norm(st.force))
    goal = policy.goal if reverse else policy.start
    dp, da = final.distance(goal)
    if not reason and (dp > config.position_tolerance or da > config.angle_tolerance_deg):
        which = "assembled" if reverse else "disassembled"
        reason = (
            f"ended {dp * 1e3:.2f} mm and {da:.2f}° from the {which} "
            f"pose (tolerance {config.position_tolerance * 1e3:.2f} mm, {config.angle_tolerance_deg:g}°)"
        )
    recognised = ""
    probing = 0.0
    if reason and reverse and config.recognise_home and policy.home:
        home, note, probing, peaks = _probe_home(robot, policy, config)
        run.peak_force, run.peak_torque = max(run.peak_force, peaks[0]), max(run.peak_torque, peaks[1])
        if home:
            reason, recognised = "", note
        else:
            reason = f"{reason}; {note}"
    return ExecutionResult(
        success=not reason,
        reason=reason,
        events=tuple(run.events),
        traces=tuple(traces),
        peak_force=run.peak_force,
        peak_torque=run.peak_torque,
        duration=run.time + probing,
        final=final,
        final_force=final_force,
        goal_error=(dp, da),
        recognised=recognised,
    )


def recognise_home(robot: Robot, policy: AssemblyPolicy, config: ExecutionConfig) -> tuple[bool, str, float]:
    """Whether the part is in the assembled state, told by what it allows rather than by its pose.

    The state is what Table I makes it: the set of admissible directions. Within the explorer's place
    tolerance of the assembled pose learned, the explorer's probe runs where the part is (every way,
    the DOFs not searched held where they are); the part is home when the probes find exactly the
    directions the start state had when it was learned (each within the direction tolerance of one).
    A wrench that is no finite number (a broken sensor) is not probed: the safety limits cannot be seen.
    A start with two ways, as every point of a corridor has (a mid-corridor start of the maze: the
    explorer knew it only by where it began), is not told by probing, and is not recognised. Not in
    the paper: its robot's assembly is checked by eye.

    Returns:
        ``(home, note, seconds)``: the note says what was found (for the reason of a failure, or the
        record); the robot time the probing took (0 when it did not probe).
    """
    home, note, seconds, _ = _probe_home(robot, policy, config)
    return home, note, seconds


def _probe_home(
    robot: Robot, policy: AssemblyPolicy, config: ExecutionConfig
) -> tuple[bool, str, float, tuple[float, float]]:
    """:func:`recognise_home`, and the largest contact force and torque its probes met (0 when it did not
    probe), which belong to the assembly's peaks as its time does to the duration."""
    cfg = policy.explorer
    none = (0.0, 0.0)
    if len(policy.home) == 2:
        return False, "not probed: the assembled state has two ways, as any point of a corridor", 0.0, none
    st = robot.state()
    if not (np.isfinite(st.force).all() and np.isfinite(st.torque).all()):  # the probe's limits unseen
        return False, "not probed: the measured wrench is no finite number", 0.0, none
    dp, da = Pose.of(st.position, st.quaternion).distance(policy.goal)
    if dp > cfg.place_tolerance or da > cfg.place_tolerance_deg:
        note = (
            f"not probed: {dp * 1e3:.1f} mm and {da:.1f}° from the assembled state (place tolerance "
            f"{cfg.place_tolerance * 1e3:g} mm, {cfg.place_tolerance_deg:g}°)"
        )
        return False, note, 0.0, none
    explorer = CompliantExplorer(
        robot,
        policy.search,
        cfg,
        np.random.default_rng(0),
        force_limit=config.force_limit,
        torque_limit=config.torque_limit,
    )
    found = explorer.probe_here()
    peaks = (explorer.peak_force, explorer.peak_torque)
    if found is None:
        return False, "probing there exceeded the safety limits", explorer.sim_time, peaks

    def names(directions: Sequence[tuple[float, ...]]) -> str:
        return ", ".join(describe_direction(d, policy.search) for d in directions) or "no way"

    same = explorer.same_direction
    match = all(any(same(f, h) for h in policy.home) for f in found) and all(
        any(same(f, h) for f in found) for h in policy.home
    )
    if match and len(found) == len(policy.home):
        note = f"recognised home by probing: it allows {names(found)}, as the assembled state"
        return True, note, explorer.sim_time, peaks
    note = f"probing found {names(found)} where the assembled state allows {names(policy.home)}"
    return False, note, explorer.sim_time, peaks


def assemble(
    robot: Robot,
    policy: AssemblyPolicy,
    config: ExecutionConfig | None = None,
    corrections: Sequence[EdgeCorrection] | None = None,
    observer: Observer | None = None,
) -> ExecutionResult:
    """Run the assembly policy from the disassembled pose (where the part must be) to the assembled one,
    with force monitoring and the exception strategy; ``corrections`` are the ILC's pose offsets per
    edge (indexed by the edge's position on the disassembly path).

    Raises:
        InputError: ``corrections`` not one per edge of the policy, or one whose offsets are not
            finite ``(samples, 3)`` arrays on that edge's grid; the part farther than the explorer's
            place tolerance from the disassembled pose (the first set point, the reverse DMP's start,
            would then step across the path and slam the part into the fixed one).
    """
    if corrections is not None:
        _check_corrections(policy, corrections)
    st = robot.state()
    dp, da = Pose.of(st.position, st.quaternion).distance(policy.start)
    cfg = policy.explorer
    if not (dp <= cfg.place_tolerance and da <= cfg.place_tolerance_deg):
        raise InputError(
            f"the part is {dp * 1e3:.1f} mm and {da:.1f}° from the disassembled pose where the assembly "
            f"begins (place tolerance {cfg.place_tolerance * 1e3:g} mm, {cfg.place_tolerance_deg:g}°): "
            "expected it there (replay the disassembly first, or place the part there)"
        )
    return _execute(
        robot, policy, config or ExecutionConfig(), reverse=True, corrections=corrections, observer=observer
    )


def _check_corrections(policy: AssemblyPolicy, corrections: Sequence[EdgeCorrection]) -> None:
    if len(corrections) != policy.path_length:
        raise InputError(
            f"corrections: {len(corrections)} given, expected one per edge of the policy "
            f"({policy.path_length})"
        )
    for edge in policy.edges:
        corr = corrections[edge.index]
        if not isinstance(corr, EdgeCorrection):
            raise InputError(
                f"corrections[{edge.index}]: expected an EdgeCorrection, got {type(corr).__name__}"
            )
        for name in ("position", "rotation"):
            a = getattr(corr, name)
            shape = np.shape(a)
            if shape != (edge.samples, 3):
                raise InputError(
                    f"corrections[{edge.index}].{name}: shape {list(shape)}, expected [{edge.samples}, 3] "
                    "(the edge's phase grid)"
                )
            if not np.isfinite(np.asarray(a, dtype=float)).all():
                raise InputError(f"corrections[{edge.index}].{name}: expected finite numbers")


def disassemble(
    robot: Robot,
    policy: AssemblyPolicy,
    config: ExecutionConfig | None = None,
    observer: Observer | None = None,
) -> ExecutionResult:
    """Replay the learned disassembly path forward (no monitoring), measuring its wrench profile."""
    return _execute(
        robot, policy, config or ExecutionConfig(), reverse=False, corrections=None, observer=observer
    )
