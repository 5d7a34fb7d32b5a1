"""The intelligent compliant controller of the lower level (paper Sec. III, method.md §4).

Probes for admissible directions in the searched subspace, follows the constraints with
trajectory-aligned stiffness, tests for branches at equally spaced test positions, classifies the key
states and records every edge as primitives. Implements :class:`takeapart.learning.protocol.LowerLevel`
on any :class:`takeapart.control.robot.Robot`; imports nothing of MuJoCo.

**The searched subspace.** The task names the DOFs to search among ``x y z rx ry rz`` (paper Sec. V: the
maze searches x, y; the bulb z and the rotation about z). Poses are measured as six generalised
coordinates relative to the start pose, ``s = (p − p₀, 2 log(q ∗ q̄₀))``; the searched ones are divided
by their thresholds (δ for translations, δ_r for rotations), so that one unit means "a detectable motion"
in every searched DOF. In these *scaled coordinates* a direction is a unit vector (the
:class:`Observation`'s directions), the spatial filter of Eqs. 5 and 8 runs on the increments, and a
rotational search is exactly a translational one (paper Sec. III: "a similar search procedure has to be
performed also for the rotations"). The DOFs that are not searched are held stiffly at the start pose.

**Frames.** Eqs. 4-9 with the paper's own simplification (only the tangent matters, the robot being
equally compliant across it): the translational part of the scaled tangent gives t_p, the rotational part
t_o; :func:`subspace_frame` completes each into R_p = [t n b] (R_o likewise) so that every column lies
either inside the searched subspace (compliant) or outside it (held), which is what the stiffness per
axis of Eqs. 12-13 needs. The direction filter of :mod:`takeapart.primitives` is not used because it
filters 3-D positions; here the filtered vector mixes metres and radians (the bulb moves in (z, θ_z)).

**Behaviour** (method.md §4):

- *probe* (:meth:`CompliantExplorer._probe`): hold with low stiffness in the searched subspace and pulse
  ``f₀ u`` in M directions u (random offset, uniform spacing); u is admissible if the part moved by more
  than δ within 45° of u. The successes are clustered into directions; the way back is dropped.
- *follow*: the set point leads the part along t (a "carrot" that advances at the follow speed and
  never more than ``follow_force/k_t`` ahead), stiff along t and compliant across.
- *test positions*, equally spaced along the path: hold, pulse ±f₀ across t (n, and b when it lies in
  the subspace). A pulse that moves the part by more than δ found an opening: advance a little into
  it, probe, classify.
- *a 1-DOF search* has no direction across t, and in free space nothing stops the part: after moving
  ``approach_distance`` without contact it pulses the held translations, and when all of them are free
  it stops and probes there (free ahead and quiet: the target); in a channel with play their pulses
  meet its walls and it follows on.
- *classification* of a stop or an opening (the way back excluded): none → penalty; one → a bend, not
  a state: follow on; two or more → decision, each way first followed a little to tell it from a
  pocket (:meth:`CompliantExplorer._confirm_ways`); free in (nearly) every probed direction without
  contact → target (Table I).
- a decision's actions are its ways on *and the way back*, as on the grid (the paper counts admissible
  directions, the way back among them: one is a penalty): without it a learner that entered a subtree of
  dead ends could leave it only by the end of the roll-out. A penalty's only action, back, is implicit.
- an edge that comes back within half the place tolerance of the start, having left it, ends at the
  start (the start's own directions): a start in mid-corridor has no constraint to sense, and the grid's
  corridor follower stops there too, so both lower levels give the learner the same graph.
- every closed edge is fitted with a :class:`~takeapart.primitives.dmp.CartesianDMP` and
  :class:`~takeapart.primitives.rbf.PhaseSignal` s of t_p, t_o, force and torque on its phase (end of
  Sec. III), kept in a :class:`~takeapart.control.edges.RecordedEdge`. A known edge is replayed from
  its DMP under impedance control (:meth:`CompliantExplorer.execute`), and reversed with the reverse
  DMP (:meth:`CompliantExplorer.back`), never explored again.
- an edge that exceeds its time budget, the safety limits of the contact wrench or the number of bends,
  or that cannot be encoded as a primitive (a turn of more than 180° from its end, which the orientation
  DMP cannot represent), fails: the part retraces the recorded path to where it started and the learner
  gets ``ok = False`` with the reason. A probe that reaches the safety limits only finds its way blocked.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from takeapart.control.compliance import AXES, axis_stiffness, search_masks, subspace_frame
from takeapart.control.edges import Direction, EdgeSamples, RecordedEdge, is_direction
from takeapart.control.explorer_config import MAX_SHORT_TIME, ExplorerConfig
from takeapart.control.probing import (
    angle_between,
    cluster_directions,
    describe_direction,
    ends_on,
    filter_tangent,
    probe_directions,
)
from takeapart.control.robot import (
    DEFAULT_PROBE_DURATION,
    ImpedanceCommand,
    Robot,
    RobotState,
    check_safety_limit,
    check_state,
)
from takeapart.errors import InputError, TakeapartError
from takeapart.geometry import Pose, is_real
from takeapart.learning.protocol import Observation, StateKind, Transition
from takeapart.primitives import PrimitiveInputError
from takeapart.primitives.dmp import CartesianDMP, reverse_phase
from takeapart.primitives.rbf import PhaseSignal

__all__ = [
    "AXES",
    "CompliantExplorer",
    "ExplorerConfig",
    "SafetyLimitError",
    "check_run_state",
    "describe_direction",
    "filter_tangent",
    "probe_directions",
    "subspace_frame",
]

FloatArray = NDArray[np.float64]


def _quat_mul(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def _rotvec_from_quat(q: Sequence[float]) -> tuple[float, float, float]:
    """2 log(q) with the hemisphere flip: a rotation vector of norm ≤ π (Eq. 7)."""
    w, x, y, z = q
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    if n < 1e-12:
        return (2.0 * x, 2.0 * y, 2.0 * z)
    s = 2.0 * math.atan2(n, w) / n
    return (s * x, s * y, s * z)


def _quat_from_rotvec(v: Sequence[float]) -> tuple[float, float, float, float]:
    x, y, z = v
    a = math.sqrt(x * x + y * y + z * z)
    if a < 1e-12:
        return (1.0, 0.5 * x, 0.5 * y, 0.5 * z)
    s = math.sin(0.5 * a) / a
    return (math.cos(0.5 * a), s * x, s * y, s * z)


def probe_duration_of(robot: object) -> float:
    """The robot's ``probe_duration`` (:class:`~takeapart.control.robot.Robot`), or
    :data:`~takeapart.control.robot.DEFAULT_PROBE_DURATION`; InputError naming the robot if it is not a
    positive number of seconds, at most :data:`MAX_SHORT_TIME`."""
    value = getattr(robot, "probe_duration", DEFAULT_PROBE_DURATION)
    if not (is_real(value) and 0.0 < value <= MAX_SHORT_TIME):
        raise InputError(
            f"{type(robot).__name__}.probe_duration = {value!r}: expected the length of a probing pulse on "
            f"this arm in seconds, > 0 and at most {MAX_SHORT_TIME:g}"
        )
    return float(value)


class _Abort(Exception):
    """An explored or executed edge must stop (limit, budget, blocked); the message says why."""


class SafetyLimitError(TakeapartError):
    """The contact wrench exceeded the safety limits where no edge can fail: holding the part at the
    start in :meth:`CompliantExplorer.reset` (the message gives the wrench and the limits)."""


@dataclass
class _Recorder:
    """Samples of the motion being explored (only while following)."""

    times: list[float] = field(default_factory=list)
    positions: list[FloatArray] = field(default_factory=list)
    quaternions: list[FloatArray] = field(default_factory=list)
    tangents_p: list[FloatArray] = field(default_factory=list)
    tangents_o: list[FloatArray] = field(default_factory=list)
    forces: list[FloatArray] = field(default_factory=list)
    torques: list[FloatArray] = field(default_factory=list)

    def add(self, dt: float, st: RobotState, t_p: FloatArray, t_o: FloatArray) -> None:
        self.times.append(self.times[-1] + dt if self.times else 0.0)
        self.positions.append(st.position)
        self.quaternions.append(st.quaternion)
        self.tangents_p.append(t_p)
        self.tangents_o.append(t_o)
        self.forces.append(st.force)
        self.torques.append(st.torque)

    def samples(self) -> EdgeSamples:
        return EdgeSamples(
            np.array(self.times),
            np.array(self.positions),
            np.array(self.quaternions),
            np.array(self.tangents_p),
            np.array(self.tangents_o),
            np.array(self.forces),
            np.array(self.torques),
        )


@dataclass(frozen=True)
class _Plan:
    """An edge's primitives rolled out at the control period: set points and frames per step."""

    positions: FloatArray
    quaternions: FloatArray
    frames_p: list[FloatArray]
    frames_o: list[FloatArray]
    stiffness: list[FloatArray]


MAX_RUN_TALLY = 1e12
"""The largest tally a run state may hold (steps, seconds, newtons): a year of steps at 1 kHz is 3e10."""
_RUN_COUNTS = ("resets", "retraced_returns", "steps")
_RUN_NUMBERS = ("peak_force", "peak_torque", "sim_time")
_RUN_VECTORS = ("filtered_force", "filtered_torque")


def check_run_state(state: Any) -> None:
    """Refuse what is not a :meth:`CompliantExplorer.run_state` (InputError naming the key)."""
    if not isinstance(state, Mapping):
        raise InputError(f"explorer run state: {type(state).__name__}, expected a mapping")
    keys = (*_RUN_COUNTS, *_RUN_NUMBERS, *_RUN_VECTORS)
    if set(state) != set(keys):  # not sorted(): keys that are not all strings do not sort
        raise InputError(f"explorer run state: keys {sorted(map(str, state))}, expected {sorted(keys)}")
    for k in _RUN_COUNTS:
        if isinstance(state[k], bool) or not isinstance(state[k], int) or state[k] < 0:
            raise InputError(f"explorer run state: {k} = {state[k]!r}, expected a count >= 0")
        if state[k] > MAX_RUN_TALLY:
            raise InputError(
                f"explorer run state: {k} = {state[k]!r:.40}, expected at most {MAX_RUN_TALLY:g}"
            )
    for k in _RUN_NUMBERS:
        if not (is_real(state[k]) and 0.0 <= state[k] <= MAX_RUN_TALLY):
            raise InputError(
                f"explorer run state: {k} = {state[k]!r:.40}, expected a number from 0 to {MAX_RUN_TALLY:g}"
            )
    for k in _RUN_VECTORS:
        v = state[k]
        finite = isinstance(v, list | tuple) and all(is_real(x) and math.isfinite(x) for x in v)
        if not (finite and len(v) == 3):
            raise InputError(f"explorer run state: {k} = {v!r:.60}, expected 3 finite numbers")


class CompliantExplorer:
    """The lower level on a robot (Table I, right column): implements
    :class:`~takeapart.learning.protocol.LowerLevel` with places :class:`Pose`, directions
    :data:`~takeapart.control.edges.Direction` and edges :class:`~takeapart.control.edges.RecordedEdge`.

    Args:
        robot: any :class:`~takeapart.control.robot.Robot` holding the part.
        search: the searched DOFs among :data:`AXES` (the task's ``search``).
        config: the tunable defaults.
        rng: randomness of the probes (seeded: the same seed gives the same run).
        force_limit, torque_limit: safety limits of the contact wrench [N, N·m]; an edge that exceeds
            them stops and fails. The defaults are a task's (``takeapart.tasks.TaskSection``).

    Attributes ``peak_force``, ``peak_torque`` (largest contact wrench ever measured) and ``sim_time``
    (total simulated time stepped) accumulate over the explorer's life.
    """

    def __init__(
        self,
        robot: Robot,
        search: Sequence[str],
        config: ExplorerConfig | None = None,
        rng: np.random.Generator | None = None,
        *,
        force_limit: float = 40.0,
        torque_limit: float = 5.0,
    ) -> None:
        if isinstance(search, str):  # "rz" is one DOF's name, not the DOFs r and z ("xy" passed for x, y)
            raise InputError(
                f"search = {search!r}: expected a sequence of DOF names among {' '.join(AXES)}, e.g. "
                f"({search!r},), not one string"
            )
        search = tuple(search)
        if not search or len(set(search)) != len(search) or any(a not in AXES for a in search):
            raise InputError(f"search = {list(search)}: expected distinct DOFs among {' '.join(AXES)}")
        for name, value in (("force_limit", force_limit), ("torque_limit", torque_limit)):
            problem = check_safety_limit(name, value)
            if problem is not None:
                raise InputError(problem)
        dt = getattr(robot, "dt", None)
        if not (is_real(dt) and 0.0 < dt < math.inf):  # type: ignore[operator]
            raise InputError(
                f"{type(robot).__name__}.dt = {dt!r}: expected the control period in seconds, > 0"
            )
        self.robot = robot
        self.search = search
        self.config = config if config is not None else ExplorerConfig()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.force_limit = float(force_limit)
        self.torque_limit = float(torque_limit)
        cfg = self.config
        self._axes = np.array([AXES.index(a) for a in search])
        self._rot = self._axes >= 3
        delta_r = math.radians(cfg.turn_threshold_deg)
        self._scale = np.where(self._rot, delta_r, cfg.move_threshold)
        self._mask_p, self._mask_o = search_masks(search)
        self._pulse_magnitude = np.where(self._rot, cfg.probe_torque, cfg.probe_force)
        self._probe_duration = (
            cfg.probe_duration if cfg.probe_duration is not None else probe_duration_of(robot)
        )
        """[s] the longest pulse: the task's, else the robot's own (``Robot.probe_duration``)."""
        self._ref_p = np.zeros(3)
        self._ref_q: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
        self._here: Observation[Pose, Direction] | None = None
        # The start (set by reset): a following edge that comes back within half the place tolerance
        # of it, having left it, ends there, as the grid maze's corridor follower stops at its start
        # cell. A start in mid-corridor has no constraint to sense; the explorer knows where it began.
        self._start: Observation[Pose, Direction] | None = None
        self._start_s = np.zeros(len(search))
        self._place_scale = self._scale / np.where(
            self._rot, math.radians(cfg.place_tolerance_deg), cfg.place_tolerance
        )
        self._left_start = False
        self._opening_at = np.zeros(len(search))
        self._opening_way = np.zeros(len(search))  # the lateral pulse that found the opening
        stiff = (cfg.follow_stiffness, cfg.follow_rot_stiffness)
        self._return_frames = self._frames(np.zeros(len(search)), stiff, stiff)
        self._plans: dict[int, tuple[RecordedEdge, _Plan, _Plan]] = {}
        self._trail: list[tuple[RecordedEdge, bool, Observation[Pose, Direction]]] = []
        """The motions since the part was last at the start: (edge, run forward, the state it ended at)."""
        self.resets = 0
        """Calls of the robot's ``reset()`` (see ``retrace_to_start``)."""
        self.retraced_returns = 0
        """Returns to the start along the path travelled (``retrace_to_start``; one that had no way to
        go, the part being at the start already, is not counted)."""
        self.peak_force = 0.0
        self.peak_torque = 0.0
        self.sim_time = 0.0
        self._steps = 0
        self._lp_gain = (
            1.0 if cfg.wrench_filter_time <= 0 else 1.0 - math.exp(-robot.dt / cfg.wrench_filter_time)
        )
        self._lp_force = 0.0  # |f| and |m| of the low-passed wrench (the raw ones with no filter)
        self._lp_torque = 0.0
        self._lp_f = np.zeros(3)
        self._lp_m = np.zeros(3)
        self._check_limits = True
        self._over_limit = False  # set by every step whose wrench exceeds a limit (checked or not)
        self._limit_stops = self._pulses = 0  # probes, and those the safety limits stopped (from a reset on)
        self.start_limit_stops = (0, 0)
        """``(stopped, probes)`` at the start (the last reset's): how many of its probes reached the
        safety limits, each then a blocked way."""

    # -- LowerLevel --------------------------------------------------------------------------------------

    def reset(self) -> Observation[Pose, Direction]:
        """Bring the part to the start and probe there (Table I: start state, "searching for admissible
        directions"); the start's directions include every way (there is no way back).

        With ``retrace_to_start``, once the start is known the part goes back along the path it
        travelled since (see :meth:`_return_to_start`), and the start keeps the directions probed
        there before; the robot's ``reset()`` (and a new probe) only where that return fails.

        A probe that reaches the safety limits finds its direction blocked (as everywhere); the contact
        wrench exceeding them while the part is merely held at the start raises
        :class:`SafetyLimitError` (no edge to fail: the limits are too low for the start)."""
        if self.config.retrace_to_start and self._start is not None and self._return_to_start():
            self._here = self._start
            return self._start
        self._trail.clear()
        self.resets += 1
        st = self.robot.reset()
        check_state(st, f"{type(self.robot).__name__}.reset()")
        self._ref_p = np.array(st.position, dtype=np.float64)
        q = st.quaternion
        self._ref_q = (float(q[0]), float(q[1]), float(q[2]), float(q[3]))
        try:
            self._settle(self._scaled(st), self.config.settle_time)
        except _Abort as exc:
            raise SafetyLimitError(f"reset: holding the part at the start, the {exc}") from None
        self._start_s = self._scaled(self.robot.state())
        self._limit_stops = self._pulses = 0
        dirs, _, _ = self._probe(None)
        self.start_limit_stops = (self._limit_stops, self._pulses)
        obs: Observation[Pose, Direction] = Observation(self._place(), StateKind.START, dirs)
        self._here = self._start = obs
        return obs

    def explore(self, place: Pose, direction: Direction) -> Transition[Pose, Direction, RecordedEdge]:
        """Follow the constraints from the state at ``place`` in ``direction`` until the next key state
        (Algorithm 1, lines 5-8), and record the edge as primitives."""
        origin = self._here_or(place)
        if not is_direction(direction, len(self.search)):  # numbers only: not strings, not booleans
            raise InputError(
                f"direction {direction!r}: expected a unit vector of {len(self.search)} components"
            )
        u = np.asarray(direction, dtype=np.float64)
        start_steps, start_time = self._steps, self.sim_time
        rec = _Recorder()
        try:
            kind, dirs, bends = self._follow_to_state(u, rec)
            # A decision's last direction is its way back (_follow_to_state).
            back = dirs[-1] if kind is StateKind.DECISION else None
            arrival: Observation[Pose, Direction] = Observation(self._place(), kind, dirs, back)
            try:
                edge = self._encode(origin, arrival, tuple(float(x) for x in u), rec, bends)
            except PrimitiveInputError as exc:  # e.g. a turn of more than 180° to the edge's end
                raise _Abort(f"the edge cannot be encoded as a motion primitive: {exc}") from None
        except _Abort as exc:
            self._retrace(rec)
            self._here = origin
            return Transition(
                False, origin, None, self._steps - start_steps, self.sim_time - start_time, str(exc)
            )
        self._here = arrival
        self._trail.append((edge, True, arrival))
        return Transition(True, arrival, edge, self._steps - start_steps, self.sim_time - start_time)

    def execute(self, edge: RecordedEdge) -> Transition[Pose, Direction, RecordedEdge]:
        """Replay a known edge from its DMP under impedance control (Algorithm 1, line 10)."""
        tr = self._along(edge, forward=True, here=self._here_or(edge.origin))
        if tr.ok:
            self._trail.append((edge, True, tr.arrival))
        return tr

    def back(self, edge: RecordedEdge) -> Transition[Pose, Direction, RecordedEdge]:
        """Return along ``edge`` with its reverse DMP (line 18, "turn back"; ref. [23])."""
        tr = self._along(edge, forward=False, here=self._here_or(edge.arrival))
        if tr.ok:
            self._trail.append((edge, False, tr.arrival))
        return tr

    def _along(
        self, edge: RecordedEdge, *, forward: bool, here: Observation[Pose, Direction]
    ) -> Transition[Pose, Direction, RecordedEdge]:
        """Run a known edge from its primitives, forward (its DMP) or back (its reverse DMP)."""
        plans = self._plans_of(edge)
        if forward:
            arrival = Observation(edge.arrival, edge.arrival_kind, edge.arrival_directions)
            return self._run_plan(plans[0], edge.arrival, arrival, here, edge)
        origin = Observation(edge.origin, edge.origin_kind, edge.origin_directions)
        return self._run_plan(plans[1], edge.origin, origin, here, edge)

    def _return_to_start(self) -> bool:
        """Run the motions since the start back, last first, each edge the other way, with the loops of
        the path cut (an excursion into a dead end and back is not run again); True when the part has
        arrived at the start."""
        assert self._start is not None
        states = [self._start]
        chain: list[tuple[RecordedEdge, bool]] = []
        for edge, forward, end in self._trail:
            again = next((i for i, o in enumerate(states) if self.same_place(o.place, end.place)), None)
            if again is None:
                chain.append((edge, forward))
                states.append(end)
            else:  # back at a state of the path: what lay between is a loop
                del chain[again:]
                del states[again + 1 :]
        self._trail.clear()
        for (edge, forward), here in zip(reversed(chain), reversed(states[1:]), strict=True):
            if not self._along(edge, forward=not forward, here=here).ok:
                return False
        if chain:
            self.retraced_returns += 1
        # Each edge ends within the place tolerance of its recorded end; hold the start's own pose, so
        # that the edges explored from it next begin where the start is.
        try:
            self._settle(self._start_s, self.config.settle_time)
        except _Abort:
            return False
        return self.same_place(self._place(), self._start.place)

    def probe_here(self) -> tuple[Direction, ...] | None:
        """Probe the admissible directions where the part is now, every way (no way back is dropped),
        holding the DOFs that are not searched where they are: the state the part is in, as Table I
        defines a state, by what it allows. For recognising a state without being told its pose (an
        assembly that ended home but away from the pose learned, :func:`takeapart.assembly.executor.
        recognise_home`). None when the contact wrench exceeds the safety limits while merely holding.

        The pose held is the reference of the probe only: the explorer's own (the start's) is the same
        after. Meant outside a learning run (the probe's motion is no part of any edge or return path).
        """
        st = self.robot.state()
        saved = self._ref_p, self._ref_q
        self._ref_p = np.array(st.position, dtype=np.float64)
        q = st.quaternion
        self._ref_q = (float(q[0]), float(q[1]), float(q[2]), float(q[3]))
        try:
            try:
                self._settle(np.zeros(len(self.search)), self.config.settle_time)
            except _Abort:
                return None
            dirs, _, _ = self._probe(None)
        finally:
            self._ref_p, self._ref_q = saved
        return dirs

    def run_state(self) -> dict[str, Any]:
        """What the explorer carries from one roll-out into the next, as plain data: its tallies
        (resets, returns, peaks, time stepped) and the wrench filter's state. With :attr:`rng`'s
        state and the learned graph it is all a run needs to go on later exactly as it would have
        gone on now (``takeapart learn --resume``): a roll-out begins at the start, where
        :meth:`reset` (or the return along the path) sets everything else afresh. The explorer's
        random stream is not in it (the caller keeps every stream of a run the same way)."""
        return {
            "resets": self.resets,
            "retraced_returns": self.retraced_returns,
            "peak_force": self.peak_force,
            "peak_torque": self.peak_torque,
            "sim_time": self.sim_time,
            "steps": self._steps,
            "filtered_force": self._lp_f.tolist(),
            "filtered_torque": self._lp_m.tolist(),
        }

    def restore_run_state(self, state: Mapping[str, Any]) -> None:
        """Go on from a :meth:`run_state` (before the first :meth:`reset` of a resumed run).

        Raises:
            InputError: a key is missing or its value is not what :meth:`run_state` gives
                (:func:`check_run_state`).
        """
        check_run_state(state)
        self.resets, self.retraced_returns, self._steps = (int(state[k]) for k in _RUN_COUNTS)
        self.peak_force, self.peak_torque, self.sim_time = (float(state[k]) for k in _RUN_NUMBERS)
        self._lp_f[:] = state["filtered_force"]
        self._lp_m[:] = state["filtered_torque"]

    def same_place(self, a: Pose, b: Pose) -> bool:
        """Whether two poses are one key state (method.md §2: within the place tolerances)."""
        dp, angle = a.distance(b)
        return dp <= self.config.place_tolerance and angle <= self.config.place_tolerance_deg

    def same_direction(self, a: Direction, b: Direction) -> bool:
        """Whether two directions found at one state are the same action."""
        return angle_between(a, b) <= self.config.direction_tolerance_deg

    # -- measuring and commanding -----------------------------------------------------------------------

    def _generalised(self, st: RobotState) -> FloatArray:
        """(6,) s = (p − p₀, 2 log(q ∗ q̄₀))."""
        return self._generalised_pq(st.position, st.quaternion)

    def _generalised_pq(self, position: FloatArray, quaternion: FloatArray) -> FloatArray:
        """:meth:`_generalised` of a position and a quaternion."""
        q0 = self._ref_q
        rel = _quat_mul(quaternion.tolist(), (q0[0], -q0[1], -q0[2], -q0[3]))
        out = np.empty(6)
        out[:3] = position - self._ref_p
        out[3:] = _rotvec_from_quat(rel)
        return out

    def _scaled(self, st: RobotState) -> FloatArray:
        """(k,) the searched coordinates in units of their thresholds."""
        out: FloatArray = self._generalised(st)[self._axes] / self._scale
        return out

    def _start_distance(self, s: FloatArray) -> float:
        """Squared distance of the scaled coordinates ``s`` from the start, in place tolerances."""
        e = (s - self._start_s) * self._place_scale
        return float(e @ e)

    def _place(self) -> Pose:
        st = self.robot.state()
        return Pose.of(st.position, st.quaternion)

    def _pose_of(self, target: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Set point of the searched coordinates ``target`` (k,), the others held at the start pose."""
        g = np.zeros(6)
        g[self._axes] = target * self._scale
        q = _quat_mul(_quat_from_rotvec(g[3:].tolist()), self._ref_q)
        return self._ref_p + g[:3], np.array(q)

    def _split(self, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The translational and rotational parts of a scaled vector, as (3,) world vectors."""
        g = np.zeros(6)
        g[self._axes] = t
        return g[:3], g[3:]

    def _stiffness(
        self,
        roles_p: FloatArray,
        roles_o: FloatArray,
        t_p: FloatArray,
        t_o: FloatArray,
        along: tuple[float, float],
        across: tuple[float, float],
    ) -> FloatArray:
        """(6,) stiffness per frame column (:func:`~takeapart.control.compliance.axis_stiffness`)."""
        cfg = self.config
        k = np.empty(6)
        k[:3] = axis_stiffness(roles_p, float(t_p @ t_p), along[0], across[0], cfg.hold_stiffness)
        k[3:] = axis_stiffness(roles_o, float(t_o @ t_o), along[1], across[1], cfg.hold_rot_stiffness)
        return k

    def _frames(
        self, t: FloatArray, along: tuple[float, float], across: tuple[float, float]
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """R_p, R_o and the stiffness for a scaled tangent t (zero: no tangent, all searched across)."""
        t_p, t_o = self._split(t)
        r_p, roles_p = subspace_frame(t_p, self._mask_p)
        r_o, roles_o = subspace_frame(t_o, self._mask_o)
        return r_p, r_o, self._stiffness(roles_p, roles_o, t_p, t_o, along, across)

    def _command(
        self,
        target: FloatArray,
        r_p: FloatArray,
        r_o: FloatArray,
        k: FloatArray,
        wrench: FloatArray | None = None,
    ) -> None:
        p, q = self._pose_of(target)
        self._command_pose(p, q, r_p, r_o, k, wrench)

    def _command_pose(
        self,
        p: FloatArray,
        q: FloatArray,
        r_p: FloatArray,
        r_o: FloatArray,
        k: FloatArray,
        wrench: FloatArray | None = None,
    ) -> None:
        self.robot.command(
            ImpedanceCommand(
                position=p,
                quaternion=q,
                stiffness=k,
                frame_position=r_p,
                frame_orientation=r_o,
                wrench=np.zeros(6) if wrench is None else wrench,
                damping_ratio=self.config.damping_ratio,
            )
        )

    def _step(self) -> RobotState:
        """One control period; tracks the peak wrench and enforces the safety limits."""
        st = self.robot.step()
        self._steps += 1
        self.sim_time += self.robot.dt
        f = math.sqrt(float(st.force @ st.force))
        m = math.sqrt(float(st.torque @ st.torque))
        finite = math.isfinite(f) and math.isfinite(m)  # not: a broken sensor, a diverged simulation
        if self._lp_gain < 1.0 and finite:  # a NaN let in would stay in the filter for good
            gain = self._lp_gain if self._steps > 1 else 1.0  # the first reading starts the filter
            self._lp_f += gain * (st.force - self._lp_f)
            self._lp_m += gain * (st.torque - self._lp_m)
            self._lp_force = math.sqrt(float(self._lp_f @ self._lp_f))
            self._lp_torque = math.sqrt(float(self._lp_m @ self._lp_m))
        elif self._lp_gain >= 1.0:
            self._lp_force, self._lp_torque = f, m
        self.peak_force = max(self.peak_force, f)
        self.peak_torque = max(self.peak_torque, m)
        if not (f <= self.force_limit and m <= self.torque_limit):  # a NaN wrench is not within them
            self._over_limit = True
            if self._check_limits:
                raise _Abort(
                    f"contact wrench {f:.1f} N / {m:.2f} N·m "
                    f"{'exceeded' if finite else 'is no finite measurement within'} the safety limit "
                    f"{self.force_limit:g} N / {self.torque_limit:g} N·m"
                )
        return st

    def _quiet(self) -> bool:
        """Near-zero contact wrench at the last step (low-passed by ``wrench_filter_time``)."""
        limit = self.config.target_force
        return self._lp_force < limit and self._lp_torque < 0.1 * limit

    @contextmanager
    def _limits_off(self) -> Iterator[None]:
        """Step without enforcing the safety limits (peaks and ``_over_limit`` are still kept): for
        motions back to where the part just rested (a probe's spring-back, a retrace)."""
        saved = self._check_limits
        self._check_limits = False
        try:
            yield
        finally:
            self._check_limits = saved

    def _wrench(self, u: FloatArray, magnitude: float = 1.0) -> FloatArray:
        """(6,) the pulse f₀ u (forces on searched translations, torques on searched rotations)."""
        w = np.zeros(6)
        w[self._axes] = u * self._pulse_magnitude * magnitude
        return w

    def _settle(self, target: FloatArray, duration: float) -> RobotState:
        """Hold ``target`` with the probe stiffness for ``duration`` seconds (enough to come to rest)."""
        r_p, r_o, k = self._hold_frames()
        self._command(target, r_p, r_o, k)
        st = self.robot.state()
        for _ in range(max(1, round(duration / self.robot.dt))):
            st = self._step()
        return st

    def _hold_frames(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        cfg = self.config
        return self._frames(
            np.zeros(len(self.search)),
            (cfg.probe_stiffness, cfg.probe_rot_stiffness),
            (cfg.probe_stiffness, cfg.probe_rot_stiffness),
        )

    # -- probing and testing ---------------------------------------------------------------------------

    def _pulse(
        self, hold: FloatArray, u: FloatArray, frames: tuple[FloatArray, FloatArray, FloatArray]
    ) -> FloatArray:
        """Hold at ``hold`` (k,) and apply the pulse f₀ u; return the displacement (k,) at its end, after
        which the part is let spring back.

        The pulse ends early once the part moved 1.5 δ (a success is certain) or once it has stalled
        (moved less than δ/20 in the last 50 ms, after ``probe_min_duration``): a blocked probe costs little.

        A probe whose contact wrench reaches the safety limits, pushing or springing back, found that
        way blocked (zero displacement); the spring-back itself always completes (limits not enforced:
        it returns to where the part rested).
        """
        cfg = self.config
        dt = self.robot.dt
        r_p, r_o, k = frames
        self._command(hold, r_p, r_o, k, self._wrench(u))
        disp = np.zeros(len(hold))
        lag, early = self._stall_window()
        past: list[FloatArray] = []
        self._over_limit = False
        try:
            for i in range(max(1, round(self._probe_duration / dt))):
                disp = self._scaled(self._step()) - hold
                if float(disp @ disp) > 2.25:
                    break
                past.append(disp)
                if i >= early:
                    change = disp - past[i - lag]
                    if float(change @ change) < 0.0025:
                        break
        except _Abort:
            pass  # the pulse hit something hard enough to reach the safety limit (below)
        # Back to the hold pose stiffly: with friction a soft spring would leave the part where the
        # pulse pushed it (e.g. half-way into a side channel, from where it would follow the channel).
        self._command(hold, *self._return_frames)
        with self._limits_off():
            for _ in range(max(1, round(cfg.return_duration / dt))):
                back = self._scaled(self._step()) - hold
                if float(back @ back) < 0.04:
                    break
        self._pulses += 1
        if self._over_limit:  # reached the safety limit: that way is blocked
            disp = np.zeros(len(hold))
            self._limit_stops += 1
        return disp

    def _stall_window(self) -> tuple[int, int]:
        """``(lag, early)`` in control periods: a pulse has stalled when the part moved less than δ/20
        over the last ``lag`` (50 ms), judged from step ``early`` on (``probe_min_duration``)."""
        dt = self.robot.dt
        lag = max(1, round(0.05 / dt))
        return lag, max(lag, round(self.config.probe_min_duration / dt))

    def _held_free(self, hold: FloatArray) -> bool:
        """Whether the part is free in every held translation at ``hold`` (scaled, k): pulse ±f₀ along
        each world axis that is not searched, with the probe stiffness on it (the searched DOFs held
        with the follow stiffness, the other held ones with their hold stiffness); free when each pulse
        moves the part by more than δ. The 1-DOF search's test for free space (:meth:`_follow`): there
        is no direction across its tangent inside the searched subspace. Rotations are not tested
        (free space frees them too, and a guide may take them up). Stops at the first blocked pulse.

        A pulse ends once the part moved 1.5 δ, or once it has stalled (less than δ/20 in the last
        50 ms, after ``probe_min_duration``; a wall met), as a probe's does, and at the latest after
        the longer of ``probe_duration`` and ``return_duration``: the arm, not the held part, sets how
        fast a free part starts to move (on the simulated Panda a 3 N pulse at 500 N/m moved it
        1.35 mm in 0.15 s in free space, less than δ, and free space passed for a dead end).
        """
        cfg = self.config
        dt = self.robot.dt
        lag, early = self._stall_window()
        longest = max(1, round(max(self._probe_duration, cfg.return_duration) / dt))
        eye = np.eye(3)
        p, q = self._pose_of(hold)
        base = np.array([cfg.hold_stiffness] * 3 + [cfg.hold_rot_stiffness] * 3)
        base[self._axes] = np.where(self._rot, cfg.follow_rot_stiffness, cfg.follow_stiffness)
        delta = cfg.move_threshold
        for axis in (i for i in range(3) if i not in self._axes):
            k = base.copy()
            k[axis] = cfg.probe_stiffness
            for sign in (1.0, -1.0):
                wrench = np.zeros(6)
                wrench[axis] = sign * cfg.probe_force
                self._command_pose(p, q, eye, eye, k, wrench)
                moved = 0.0
                past: list[float] = []
                self._over_limit = False
                try:
                    for i in range(longest):
                        moved = sign * float(self._step().position[axis] - p[axis])
                        if moved > 1.5 * delta:
                            break
                        past.append(moved)
                        if i >= early and abs(moved - past[i - lag]) < 0.05 * delta:
                            break  # stalled: a wall
                except _Abort:
                    pass  # blocked (below)
                self._command_pose(p, q, eye, eye, base)
                with self._limits_off():
                    for _ in range(max(1, round(cfg.return_duration / dt))):
                        if abs(float(self._step().position[axis] - p[axis])) < 0.2 * delta:
                            break
                if self._over_limit or moved <= delta:
                    return False
        return True

    def _probe(
        self, incoming: FloatArray | None, came_by: FloatArray | None = None
    ) -> tuple[tuple[Direction, ...], bool, int]:
        """Probe the admissible directions at the current pose (method.md §4, "Probe").

        Returns ``(directions, is_target, successes)``: the distinct admissible directions with the way
        back dropped, and whether the motion is unconstrained (Table I, target: "robot stops").

        The way back is a probe opposite ``incoming`` (the scaled tangent of the arrival), or one that
        ends on ``came_by`` (the scaled path just travelled, newest last). The second catches a part that
        turned a bend before it stopped: pushed into a corner, the pin slides a few millimetres into the
        outgoing arm, its tangent then points half along each arm, and the probe back up into the corner
        is no longer opposite it; yet it retraces the path, so it is no way on.
        """
        cfg = self.config
        hold = self._scaled(self.robot.state())
        frames = self._hold_frames()
        k = len(self.search)
        probes = probe_directions(k, cfg.probe_count, self.rng)
        cos_ok = math.cos(math.radians(cfg.probe_angle_deg))
        cos_free = math.cos(math.radians(cfg.target_probe_angle_deg))
        found: list[FloatArray] = []
        pushed: list[FloatArray] = []
        cos_back = math.cos(math.radians(cfg.back_angle_deg))
        cos_target_back = math.cos(math.radians(cfg.target_back_angle_deg))
        ahead = 0  # probes that do not point back (within target_back_angle_deg)
        free_ahead = 0  # ... and that moved the part
        for u in probes:
            d = self._pulse(hold, u, frames)
            n = math.sqrt(float(d @ d))
            back = incoming is not None and float(u @ -incoming) >= cos_target_back
            ahead += not back
            if n > 1.0 and float(d @ u) / n >= cos_ok:
                found.append(d)
                pushed.append(u)
                free_ahead += not back and float(d @ u) / n >= cos_free
        self._over_limit = False
        with self._limits_off():  # holding where the part rested (just after a probe's impact)
            self._settle(hold, 0.05)
        quiet = not self._over_limit and self._quiet()
        # Unconstrained: free in (nearly) every direction but the way back, which may still be walled
        # just behind the part (it has only just left the casing or the maze's exit).
        is_target = quiet and free_ahead >= cfg.target_fraction * max(ahead, 1)
        if incoming is not None:
            # Drop the way back first, probe by probe: a diagonal probe at a junction moves the part
            # partly back and partly on, and must neither count as a way on nor outvote one.
            keep = [
                float(d @ -incoming) / math.sqrt(float(d @ d)) < cos_back
                and not (came_by is not None and ends_on(hold + d, came_by, cfg.retrace_tolerance))
                for d in found
            ]
            found = [d for d, k in zip(found, keep, strict=True) if k]
            pushed = [u for u, k in zip(pushed, keep, strict=True) if k]
        dirs = cluster_directions(found, pushed, cfg.cluster_angle_deg, cfg.separation_angle_deg)
        return tuple(tuple(float(x) for x in d) for d in dirs), is_target, len(found)

    def _way_back(self, path: FloatArray | None, t: FloatArray) -> Direction:
        """The way back along ``path`` (the recent path, oldest first): towards where the part was
        ``retrace_length`` ago (the arrival's tangent reversed if there is no path)."""
        back = -t if path is None else path[0] - path[-1]
        n = math.sqrt(float(back @ back))
        back = -t if n < 1e-9 else back / n
        return tuple(float(x) for x in back)

    def _recent_path(self, rec: _Recorder, span: float | None = None) -> FloatArray | None:
        """The last ``span`` (default ``retrace_length``) scaled units of the recorded path (k-column
        rows, oldest first), thinned to about one sample per tenth of a unit; None before the part has
        moved."""
        cfg = self.config
        span = cfg.retrace_length if span is None else span
        out: list[FloatArray] = []
        length = 0.0
        for position, quaternion in zip(reversed(rec.positions), reversed(rec.quaternions), strict=True):
            s = self._generalised_pq(position, quaternion)[self._axes] / self._scale
            if out:
                step = s - out[-1]
                dist = math.sqrt(float(step @ step))
                if dist < 0.1:
                    continue
                length += dist
            out.append(s)
            if length >= span:
                break
        return np.array(out[::-1]) if len(out) > 1 else None

    def _lateral_basis(self, t: FloatArray) -> list[FloatArray]:
        """Unit vectors of the searched subspace orthogonal to the tangent (n, and b when k ≥ 3)."""
        k = len(t)
        out: list[FloatArray] = []
        for i in range(k):
            v = np.zeros(k)
            v[i] = 1.0
            v -= (v @ t) * t
            for c in out:
                v -= (v @ c) * c
            n = math.sqrt(float(v @ v))
            if n > 1e-6:
                out.append(v / n)
            if len(out) == k - 1:
                break
        return out

    def _mix(self, t: FloatArray, translational: float, rotational: float) -> float:
        """A value per scaled unit along t: the translational and rotational ones weighted by t's parts."""
        w_rot = float(np.sum(t[self._rot] ** 2))
        return (1.0 - w_rot) * translational + w_rot * rotational

    # -- following -------------------------------------------------------------------------------------

    def _follow_to_state(self, u: FloatArray, rec: _Recorder) -> tuple[StateKind, tuple[Direction, ...], int]:
        """Follow from the current state in ``u`` through bends to the next key state (Sec. III)."""
        cfg = self.config
        t0 = self.sim_time
        bends = 0
        t = u.copy()
        sign = 1.0
        origin = self._scaled(self.robot.state())
        origin_place = self._place()
        self._left_start = self._start is None or self._start_distance(origin) > 1.0
        while True:
            outcome, t, sign = self._follow(t, rec, t0, sign)
            if outcome == "start":
                assert self._start is not None
                self._move_stiffly(self._start_s, rec, t)
                self._check_budget(t0)
                return StateKind.START, self._start.directions, bends
            # The path the part came by, before the approach: a test pulse that found an opening may
            # leave it displaced into the opening (slow to spring back against friction), and the move
            # back from there is no part of the way it came.
            came_by = self._recent_path(rec)
            moved = self._scaled(self.robot.state()) - origin
            if outcome == "stop" and bends == 0 and float(moved @ moved) < 1.0:
                raise _Abort(f"direction {describe_direction(u, self.search)} is blocked")
            incoming = t
            if outcome == "opening":
                # Advance into the opening (half its width), then look around.
                if cfg.centre_on_openings:
                    incoming, came_by = self._centre_on_opening(t, rec, came_by)
                else:
                    approach = self._mix(
                        t,
                        cfg.approach_distance / cfg.move_threshold,
                        cfg.approach_deg / cfg.turn_threshold_deg,
                    )
                    # A stiff move to the test position plus the approach, held until at rest: a slow
                    # axis (the Panda's rotation about the tool) would otherwise coast past the opening.
                    self._move_stiffly(self._opening_at + approach * t, rec, t)
            else:
                self._move_stiffly(self._scaled(self.robot.state()), rec, t)
            dirs, is_target, _ = self._probe(incoming, came_by)
            # Still within the place tolerance of the state the edge left (a test pulse that reached
            # back into its openings): the learner would take the arrival for that state, an edge
            # into itself. A way on there is followed further; none is a pocket, no way on.
            near_origin = self.same_place(self._place(), origin_place)
            if is_target:
                self._check_budget(t0)
                return StateKind.TARGET, (), bends
            if not dirs:
                if near_origin:
                    raise _Abort("the way ends within the place tolerance of where it started")
                self._check_budget(t0)
                return StateKind.PENALTY, (), bends
            if len(dirs) >= 2 and near_origin:  # go on the way most along the motion (no need to confirm)
                t = np.asarray(max(dirs, key=lambda d: float(np.asarray(d) @ t)))
                continue
            if len(dirs) >= 2:
                dirs = self._confirm_ways(dirs, t0, came_by)
            if len(dirs) >= 2:
                self._check_budget(t0)
                return StateKind.DECISION, (*dirs, self._way_back(came_by, t)), bends
            # One way on: a bend (or a false alarm on a straight), not a state (method.md §2).
            new = np.asarray(dirs[0])
            if float(new @ t) < math.cos(math.radians(cfg.cluster_angle_deg)):
                bends += 1
                if bends > cfg.max_bends:
                    raise _Abort(f"more than {cfg.max_bends} bends on one edge")
            t = new
            self._check_budget(t0)

    def _check_budget(self, t0: float) -> None:
        """Fail the edge begun at ``t0`` once it has run longer than ``edge_time_limit``: checked while
        following and again before a state is handed up, so that the probes and the confirmation of a
        decision's ways (which run after the last follow) count against the budget too."""
        limit = self.config.edge_time_limit
        if self.sim_time - t0 > limit:
            raise _Abort(f"no key state within the time budget of {limit:g} s")

    def _centre_on_opening(
        self, t: FloatArray, rec: _Recorder, came_by: FloatArray | None
    ) -> tuple[FloatArray, FloatArray | None]:
        """Step on stiffly along the incoming line in half test spacings, pulsing into the opening just
        found, until a pulse fails (then back to the middle of the stretch where it was open) or a wall
        stops the step (a T met from its stem: the end wall stands on the arms' centre line). The probe
        then starts from the middle of the opening, however early a rounded corner let the first pulse
        in. Returns the incoming direction and the path come by (``came_by`` laid onto the incoming
        line), which the probe and the confirmation take for the way back.

        The steps keep to the line the part came along (:meth:`_incoming_line`), not to where the part
        is: passing a rounded corner, the compliant follow drifts into the opening and its filtered
        tangent turns with it, by up to 30°; probed from there, a T beside a maze's exit is free in
        every forward direction (taken for the target) and a way on is skewed towards a wall; and the
        side arm itself, which the path has drifted into, would be taken for the way back."""
        cfg = self.config
        step = 0.5 * self._mix(
            t, cfg.test_spacing / cfg.move_threshold, cfg.test_spacing_deg / cfg.turn_threshold_deg
        )
        reach = 2.0 * self._mix(
            t, cfg.approach_distance / cfg.move_threshold, cfg.approach_deg / cfg.turn_threshold_deg
        )
        frames = self._frames(
            t,
            (cfg.follow_stiffness, cfg.follow_rot_stiffness),
            (cfg.probe_stiffness, cfg.probe_rot_stiffness),
        )
        line = self._incoming_line(rec, t)
        if line is None:  # too short a path to fit: along the chord, from where the part is
            back = np.asarray(self._way_back(came_by, t))
            origin, u = self._opening_at, (-back if float(back @ t) < 0 else t)
        else:
            origin, u = line

        def on_line(x: FloatArray) -> FloatArray:  # a point (k,) or the rows of a path (n, k)
            return origin + ((x - origin) @ u)[..., None] * u

        if line is not None and came_by is not None:
            came_by = on_line(came_by)

        first = last = here = on_line(self._opening_at)
        t_p, t_o = self._split(t)
        dt = self.robot.dt
        while float((last - first) @ u) < reach:
            # A fixed time, not "until at rest": a small stiff step starts too slowly for that test.
            target = here + step * u
            self._command(target, *self._return_frames)
            for _ in range(max(1, round(cfg.settle_time / dt))):
                rec.add(dt, self._step(), t_p, t_o)
            now = self._scaled(self.robot.state())
            if float((now - here) @ u) < 0.5 * step:  # against a wall: this is the middle
                self._move_stiffly(on_line(now), rec, t)
                return u, came_by
            here = target
            d = self._pulse(here, self._opening_way, frames)
            if float(d @ self._opening_way) <= 1.0:
                break
            last = here
        self._move_stiffly(0.5 * (first + last), rec, t)
        return u, came_by

    def _incoming_line(self, rec: _Recorder, t: FloatArray) -> tuple[FloatArray, FloatArray] | None:
        """The line the part came along, ``(point, unit direction along t)``: the principal axis of the
        recorded path from ``line_length`` back to ``retrace_length`` before its end, through the
        median of the lateral offsets. The last stretch is left out: there the follow drifts into the
        opening. None when that leaves less than 2 δ (δ_r) of path."""
        cfg = self.config
        path = self._recent_path(rec, cfg.line_length)
        if path is None:
            return None
        segments = np.linalg.norm(np.diff(path, axis=0), axis=1)
        from_end = np.append(np.cumsum(segments[::-1])[::-1], 0.0)  # path length to the end, per row
        older = path[from_end >= cfg.retrace_length]
        if len(older) < 2 or float(np.linalg.norm(older[-1] - older[0])) < 2.0:
            return None
        centre = older.mean(axis=0)
        u = np.linalg.svd(older - centre, full_matrices=False)[2][0]
        if float(u @ t) < 0:
            u = -u
        lateral = (older - centre) - np.outer((older - centre) @ u, u)
        return centre + np.median(lateral, axis=0), u

    def _confirm_ways(
        self, dirs: tuple[Direction, ...], t0: float, came_by: FloatArray | None
    ) -> tuple[Direction, ...]:
        """The ways of a would-be decision along which the part really goes on: each is followed for
        ``confirm_distance`` (the walls guiding, as along any edge) and retraced; it is kept unless
        the part stopped short, or ended on the path it came by.

        A probe tells a way from a pocket only by δ: where a corridor turns, the pin that cut the
        rounded corner stops a few millimetres into the outgoing arm, and the corner it left behind is
        a pocket about δ deep, open to a probe but to nothing further (or, sliding along its wall,
        only to the way back). A probe's direction may be skewed by a rounded corner; following it,
        the walls put the part into the way all the same. None confirmed (which the probes
        contradict) keeps them all.
        """
        cfg = self.config
        hold = self._scaled(self.robot.state())
        tolerance = max(cfg.retrace_tolerance, 0.5 * cfg.confirm_distance)
        kept = []
        for d in dirs:
            scratch = _Recorder()  # the excursion is no part of the edge
            outcome, _, _ = self._follow(np.asarray(d), scratch, t0, 1.0, limit=cfg.confirm_distance)
            end = self._scaled(self.robot.state())
            self._retrace(scratch)
            self._move_stiffly(hold, scratch, np.asarray(d))
            back = came_by is not None and ends_on(end, came_by, tolerance)
            if outcome == "advanced" and not back:
                kept.append(d)
        return tuple(kept) if kept else dirs

    def _follow(
        self,
        t: FloatArray,
        rec: _Recorder,
        t0: float,
        sign: float,
        limit: float | None = None,
    ) -> tuple[str, FloatArray, float]:
        """Follow along ``t`` until the motion stops, a test pulse finds an opening, or (when ``limit``
        is given) the part has advanced ``limit`` scaled units. Returns ``(outcome, tangent, sign)``,
        outcome ``"stop"``, ``"opening"`` or ``"advanced"``, or ``"start"`` when (``limit`` not given)
        the part comes back near the start after leaving it; ``sign`` is the next test pulse's sign.

        A 1-DOF search has no direction across t to test, and in free space nothing stops the part:
        once it has moved ``approach_distance`` (``approach_deg``) without contact (the wrench below
        the target's thresholds), the held translations are pulsed (:meth:`_held_free`); free in all of
        them, the part is out of its constraint and the outcome is ``"free"`` (probed like a stop). In a
        channel with play the held pulses meet its walls and the follow goes on."""
        cfg = self.config
        dt = self.robot.dt
        along = (cfg.follow_stiffness, cfg.follow_rot_stiffness)
        across = (cfg.lateral_stiffness, cfg.lateral_rot_stiffness)
        speed = self._mix(
            t, cfg.follow_speed / cfg.move_threshold, cfg.follow_speed_deg / cfg.turn_threshold_deg
        )
        lead_max = self._mix(
            t,
            cfg.follow_force / cfg.follow_stiffness / cfg.move_threshold,
            math.degrees(cfg.follow_torque / cfg.follow_rot_stiffness) / cfg.turn_threshold_deg,
        )
        spacing = self._mix(
            t, cfg.test_spacing / cfg.move_threshold, cfg.test_spacing_deg / cfg.turn_threshold_deg
        )
        depart = self._mix(
            t, cfg.depart_distance / cfg.move_threshold, cfg.depart_deg / cfg.turn_threshold_deg
        )
        approach = self._mix(
            t, cfg.approach_distance / cfg.move_threshold, cfg.approach_deg / cfg.turn_threshold_deg
        )
        free_run = 0.0  # 1-DOF search: distance moved on since the last contact (or held test)
        gain = cfg.filter_gain * cfg.move_threshold
        window = max(2, round(cfg.stop_window / dt))
        history = np.empty((window, len(t)))
        s = self._scaled(self.robot.state())
        start = s.copy()
        carrot = 0.0
        travelled = 0.0
        since_test = 0.0
        n = 0
        frames = self._frames(t, along, across)
        frame_t = t.copy()
        limit_steps = round(cfg.edge_time_limit / dt)
        for _ in range(limit_steps):
            self._check_budget(t0)
            target = s + carrot * t
            if float(frame_t @ t) < 0.9998:
                frames = self._frames(t, along, across)
                frame_t = t.copy()
            self._command(target, *frames)
            st = self._step()
            s_new = self._scaled(st)
            ds = s_new - s
            s = s_new
            progress = float(ds @ t)
            travelled += max(progress, 0.0)
            since_test += max(progress, 0.0)
            carrot = min(carrot + speed * dt - progress, lead_max)
            carrot = max(carrot, 0.0)
            # Eq. 5 weighs each increment by its length, so one at the noise level turns t by only
            # λ‖Δs‖; t is not frozen below a noise floor, and this bound only spares the filter a
            # direction of a zero-length increment
            if float(ds @ ds) > 1e-8:
                t = filter_tangent(t, ds, gain)
            t_p, t_o = self._split(t)
            rec.add(dt, st, t_p, t_o)
            history[n % window] = s
            n += 1
            if limit is not None and float((s - start) @ t) >= limit:
                return "advanced", t, sign
            if limit is None and self._start is not None and n % 8 == 0:  # every 8 steps is enough
                home = self._start_distance(s)
                if home > 1.0:
                    self._left_start = True
                elif self._left_start and home <= 0.25:
                    return "start", t, sign
            if n >= window:
                moved = s - history[n % window]
                if float(moved @ moved) < 0.0625:
                    return "stop", t, sign
            if limit is None and len(t) == 1:
                free_run = free_run + max(progress, 0.0) if self._quiet() else 0.0
                if free_run >= approach:
                    free_run = 0.0
                    if self._held_free(s.copy()):
                        return "free", t, sign
                    s = self._scaled(self.robot.state())
                    n = 0
                    carrot = 0.0
            if limit is None and len(t) > 1 and travelled >= depart and since_test >= spacing:
                since_test = 0.0
                hold = s.copy()
                test_frames = self._frames(t, along, (cfg.probe_stiffness, cfg.probe_rot_stiffness))
                for lateral in self._lateral_basis(t):
                    signs = (sign, -sign) if cfg.test_both_signs else (sign,)
                    for sg in signs:
                        d = self._pulse(hold, sg * lateral, test_frames)
                        if float(d @ (sg * lateral)) > 1.0:
                            self._opening_at = hold
                            self._opening_way = sg * lateral
                            return "opening", t, -sign
                sign = -sign
                s = self._scaled(self.robot.state())
                n = 0
                carrot = 0.0
        raise _Abort(f"no key state within the time budget of {cfg.edge_time_limit:g} s")

    def _move_stiffly(self, target: FloatArray, rec: _Recorder, t: FloatArray) -> None:
        """Hold ``target`` (scaled, k) with the follow stiffness in every searched DOF until the part
        rests there (speed below δ/s, or ``settle_time`` × 3); the motion is part of the edge."""
        cfg = self.config
        self._command(target, *self._return_frames)
        dt = self.robot.dt
        prev = self._scaled(self.robot.state())
        lag = max(1, round(0.05 / dt))
        t_p, t_o = self._split(t)
        for i in range(max(1, round(3.0 * cfg.settle_time / dt))):
            st = self._step()
            rec.add(dt, st, t_p, t_o)
            s = self._scaled(st)
            if i % lag == lag - 1:
                moved = s - prev
                prev = s
                if float(moved @ moved) < (0.05 / 1.0) ** 2 and i > lag:
                    break

    def _retrace(self, rec: _Recorder) -> None:
        """After a failure, run the recorded path backwards to where the edge started."""
        cfg = self.config
        with self._limits_off():
            r_p, r_o, k = self._frames(
                np.zeros(len(self.search)),
                (cfg.follow_stiffness, cfg.follow_rot_stiffness),
                (cfg.follow_stiffness, cfg.follow_rot_stiffness),
            )
            for p, q in zip(reversed(rec.positions), reversed(rec.quaternions), strict=True):
                self._command_pose(p, q, r_p, r_o, k)
                self._step()
            for _ in range(max(1, round(cfg.settle_time / self.robot.dt))):
                self._step()

    # -- primitives ------------------------------------------------------------------------------------

    def _encode(
        self,
        origin: Observation[Pose, Direction],
        arrival: Observation[Pose, Direction],
        direction: Direction,
        rec: _Recorder,
        bends: int,
    ) -> RecordedEdge:
        """Fit the DMP and the phase signals of t_p, t_o, force and torque (Sec. III, last paragraph)."""
        cfg = self.config
        raw = rec.samples()
        stride = cfg.sample_stride
        idx = np.arange(0, len(raw.times), stride)
        if idx[-1] != len(raw.times) - 1:
            idx = np.append(idx, len(raw.times) - 1)
        times = raw.times[idx]
        if len(times) < 25:  # a very short edge: fit on every sample
            idx = np.arange(len(raw.times))
            times = raw.times
        dmp = CartesianDMP.fit(times, raw.positions[idx], raw.quaternions[idx])
        phase = np.exp(-dmp.alpha_x * times / dmp.tau)
        values = {
            "t_p": raw.tangents_p[idx],
            "t_o": raw.tangents_o[idx],
            "force": raw.forces[idx],
            "torque": raw.torques[idx],
        }
        signals = {name: PhaseSignal.fit_on(dmp, phase, v) for name, v in values.items()}
        forces = np.linalg.norm(raw.forces, axis=1)
        torques = np.linalg.norm(raw.torques, axis=1)
        return RecordedEdge(
            search=self.search,
            direction=direction,
            origin=origin.place,
            arrival=arrival.place,
            origin_kind=origin.kind,
            arrival_kind=arrival.kind,
            origin_directions=origin.directions,
            arrival_directions=arrival.directions,
            dmp=dmp,
            reverse_dmp=dmp.reversed(),
            signals=signals,
            duration=dmp.tau,
            bends=bends,
            peak_force=float(forces.max()),
            peak_torque=float(torques.max()),
            samples=raw if cfg.keep_samples else None,
        )

    def _plans_of(self, edge: RecordedEdge) -> tuple[_Plan, _Plan]:
        """The forward and reverse set-point plans of an edge (cached)."""
        cached = self._plans.get(id(edge))
        if cached is not None and cached[0] is edge:
            return cached[1], cached[2]
        dt = self.robot.dt
        fwd = edge.dmp.rollout(dt)
        rev = edge.reverse_dmp.rollout(dt)
        forward = self._plan(edge, fwd.positions, fwd.quaternions, fwd.phase)
        backward = self._plan(
            edge, rev.positions, rev.quaternions, reverse_phase(rev.phase, edge.dmp.alpha_x)
        )
        self._plans[id(edge)] = (edge, forward, backward)
        return forward, backward

    def _plan(
        self, edge: RecordedEdge, positions: FloatArray, quaternions: FloatArray, phase: FloatArray
    ) -> _Plan:
        """Set points and frames at every step: R_p, R_o from the tangent signals at the forward phase
        (Sec. IV: "used for on-line calculation of the rotation matrices R_p and R_o")."""
        cfg = self.config
        t_p = edge.signals["t_p"].signal(np.clip(phase, 0.0, 1.0))
        t_o = edge.signals["t_o"].signal(np.clip(phase, 0.0, 1.0))
        n = len(positions)
        frames_p: list[FloatArray] = []
        frames_o: list[FloatArray] = []
        stiffness: list[FloatArray] = []
        along = (cfg.follow_stiffness, cfg.follow_rot_stiffness)
        across = (cfg.lateral_stiffness, cfg.lateral_rot_stiffness)
        every = 10  # frames change slowly; sharing one object lets a robot skip recomputing its gains
        for i in range(0, n, every):
            r_p, roles_p = subspace_frame(t_p[i], self._mask_p)
            r_o, roles_o = subspace_frame(t_o[i], self._mask_o)
            k = self._stiffness(roles_p, roles_o, t_p[i], t_o[i], along, across)
            m = min(every, n - i)
            frames_p += [r_p] * m
            frames_o += [r_o] * m
            stiffness += [k] * m
        return _Plan(positions, quaternions, frames_p, frames_o, stiffness)

    def _run_plan(
        self,
        plan: _Plan,
        goal: Pose,
        arrival: Observation[Pose, Direction],
        origin: Observation[Pose, Direction],
        edge: RecordedEdge,
    ) -> Transition[Pose, Direction, RecordedEdge]:
        """Track a plan's set points, hold at its end, check the arrival; on a limit, retrace."""
        cfg = self.config
        start_steps, start_time = self._steps, self.sim_time
        done = 0
        reason = ""
        try:
            for i in range(len(plan.positions)):
                self._command_pose(
                    plan.positions[i],
                    plan.quaternions[i],
                    plan.frames_p[i],
                    plan.frames_o[i],
                    plan.stiffness[i],
                )
                self._step()
                done = i
            for _ in range(max(1, round(cfg.settle_time / self.robot.dt))):
                self._step()
        except _Abort as exc:
            reason = str(exc)
        if not reason and self.same_place(self._place(), goal):
            self._here = arrival
            return Transition(True, arrival, edge, self._steps - start_steps, self.sim_time - start_time)
        if not reason:
            metres, degrees = self._place().distance(goal)
            reason = (
                f"the motion ended {metres * 1e3:.1f} mm and {degrees:.1f}° from the recorded end of the "
                f"edge (tolerance {cfg.place_tolerance * 1e3:.1f} mm and {cfg.place_tolerance_deg:g}°)"
            )
        rec = _Recorder()
        for i in range(done + 1):
            rec.positions.append(plan.positions[i])
            rec.quaternions.append(plan.quaternions[i])
        self._retrace(rec)
        self._here = origin
        return Transition(False, origin, None, self._steps - start_steps, self.sim_time - start_time, reason)

    def _here_or(self, place: Pose) -> Observation[Pose, Direction]:
        """The observation of the state the part is at (what the last transition reported)."""
        if self._here is None:
            raise InputError("CompliantExplorer: call reset() before moving")
        if not self.same_place(self._here.place, place):
            # The caller's idea of where the part is differs from ours: trust the caller's place.
            return Observation(place, self._here.kind, self._here.directions)
        return self._here
