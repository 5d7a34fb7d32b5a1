"""Assembly from the learned disassembly, with ILC and the exception strategy (paper Sec. IV, Fig. 6).

One *trial* starts, like the paper's experiments, with the part assembled: the robot replays the learned
disassembly (measuring its wrench: the dotted lines of Fig. 6), then assembles with the reversed policy
under force monitoring. ILC cycles run on the deterministic scene first (the offset of ``--offset``, no
random perturbation), each cycle one assembly whose wrench error against the sign-flipped disassembly
wrench updates the commanded pose offsets; then the trials run with the learned correction and the
per-trial random perturbations of ``--perturb`` (errors of stochastic origin, left to the exception
strategy). The experiment knows robots only through a factory, so the same code runs the simulated
Panda and the point-mass robot of the tests.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from takeapart.assembly.executor import ExecutionConfig, ExecutionResult, Observer, assemble, disassemble
from takeapart.assembly.ilc import EdgeCorrection, ForceILC, ILCConfig, bin_by_progress
from takeapart.assembly.policy import AssemblyPolicy
from takeapart.config import check_field_types
from takeapart.control.robot import Placeable, Robot, RobotState, check_state
from takeapart.errors import InputError
from takeapart.geometry import MAX_PART_DISPLACEMENT, MAX_PART_TURN_DEG, Pose
from takeapart.tasks import SAFETY_LIMITS, Task, TaskSection
from takeapart.worlds.sim import MAX_FORCE_NOISE

FloatArray = NDArray[np.float64]

RobotFactory = Callable[[int], Robot]
"""``factory(trial) -> Robot``: trials 0, 1, … are the trials; −1 − c is ILC cycle c's scene, the
deterministic one (its noise, if the sensor has any, a fresh draw of its own: noise the same in every
cycle would be a repeating disturbance the ILC could learn)."""

Disturbance = Callable[[Robot, int, float], dict[str, Any]]
"""``disturbance(robot, trial, duration) -> description``: called as trial ``trial``'s assembly starts
(after the replay), with the assembly's nominal duration [s]; what the world does to the robot during
that assembly, such as a push (:func:`sim_disturbance`), described for ``summary.json`` (times from
the start of the assembly). Like the factory, it must depend on the trial alone."""


FILM_FILE = "assembly.gif"
"""The filmed assembly (trial 0) in an ``assemble`` output folder."""


class StartError(InputError):
    """The deterministic scene of the ILC cycles cannot even begin an assembly (the part can be neither
    taken out nor placed at the disassembled pose)."""


@dataclass(frozen=True)
class TrialResult:
    """One trial: disassembly replay, then assembly."""

    disassembly: ExecutionResult
    """The replay of the learned disassembly; when it failed, the part was placed at the disassembled
    pose before the assembly."""
    assembly: ExecutionResult | None
    disassembly_wrench: FloatArray
    """(E·n, 6) binned on the path grid (see :func:`path_profile`)."""
    assembly_wrench: FloatArray | None
    blocked: str = ""
    """Why the assembly could not even start (the part could not be placed), or empty."""
    disturbance: dict[str, Any] | None = None
    """What the disturbance did to this trial's assembly (see :data:`Disturbance`), or None."""
    force_trace: FloatArray = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))
    """(T, 2) [time since the assembly began [s], contact force [N]] of the assembly, the force the
    largest of each :data:`TRACE_PERIOD` (peak-preserving; see :class:`_ForceTrace`)."""
    end_error: tuple[float, float] | None = None
    """(m, deg) from where the assembly ended to the assembled pose the robot learned (what its own
    check compares with the tolerances), or None without an assembly."""
    truth: tuple[float, float | None] | None = None
    """(m, deg) from where the assembly ended to the truly assembled pose, where the world knows it
    (:func:`true_error`), or None."""
    film: bytes | None = dataclasses.field(default=None, repr=False, compare=False)
    """The assembly filmed (a GIF at the pace of :data:`~takeapart.worlds.sim.render.MOTION_FILM`, 320 ×
    240), when asked for."""
    film_speed: float | None = dataclasses.field(default=None, compare=False)
    """How many times faster than the robot :attr:`film` plays."""

    @property
    def success(self) -> bool:
        """Whether the part ended assembled."""
        return self.assembly is not None and self.assembly.success


@dataclass(frozen=True)
class AssemblyExperiment:
    """All the figures of the assembly experiment."""

    ilc_rms_force_error: tuple[float, ...]
    """RMS force error [N] against the reference on the path grid, per ILC cycle (0 = before ILC), over
    the samples the cycle reached (see ``ilc_coverage``)."""
    ilc_rms_torque_error: tuple[float, ...]
    ilc_coverage: tuple[float, ...]
    """Fraction of the path grid each ILC cycle reached (1 unless it gave up part-way)."""
    ilc_prior_cycles: int
    """Cycles the correction had learned before (a skill's stored ILC): cycle 0 is "before ILC" only
    when this is 0."""
    cycle_results: tuple[ExecutionResult, ...]
    before_ilc_wrench: FloatArray
    """(E·n, 6) assembly wrench of cycle 0."""
    last_cycle_wrench: FloatArray
    trials: tuple[TrialResult, ...]
    ilc: ForceILC
    reference: FloatArray
    """(E·n, 6) the reference wrench (minus the recorded disassembly wrench) on the path grid."""
    path_progress: FloatArray
    """(E·n,) position on the disassembly path: edge e covers [e, e+1), from the assembled state out."""
    cycle_end_error: tuple[tuple[float, float], ...] = ()
    """Per ILC cycle, (m, deg) from where its assembly ended to the assembled pose the robot learned."""
    cycle_truth: tuple[tuple[float, float | None] | None, ...] = ()
    """Per ILC cycle, :func:`true_error` of where its assembly ended."""


def true_error(
    robot: Robot, result: ExecutionResult, search: Sequence[str]
) -> tuple[float, float | None] | None:
    """(m, deg) from the pose an execution ended at to the truly assembled pose of the robot's world,
    where it knows one (a simulated scene's ground truth, ``scene.key_states["start"]``: the fixed part
    where it really is, a turned casing turned); None for a world that does not (a real arm).

    The angle is None when ``search`` has no rotation: a part that is not turned (the maze's round pin)
    has no orientation to assemble, and the truth's would only be the fixed part's. For the bulb the
    truth is the lock's centre, with the pins' play (±1.52° in the default casing) around it.

    The robot's own check compares the end with the assembled pose it learned, all it can know; this is
    for the report: it tells a part locked in a displaced casing from one that is not.
    """
    scene = getattr(robot, "scene", None)
    goal = getattr(scene, "key_states", {}).get("start")
    if not isinstance(goal, Pose):
        return None
    metres, degrees = result.final.distance(goal)
    return metres, (degrees if any(axis.startswith("r") for axis in search) else None)


def path_profile(result: ExecutionResult, policy: AssemblyPolicy, samples: int) -> FloatArray:
    """The wrench of an execution binned on each edge's phase grid, edges in disassembly order.

    Edges the execution did not reach are NaN.
    """
    out = np.full((policy.path_length * samples, 6), np.nan)
    for trace in result.traces:
        if trace.progress.size:
            i = trace.edge
            out[i * samples : (i + 1) * samples] = bin_by_progress(trace.progress, trace.wrench, samples)
    return out


def reference_profile(policy: AssemblyPolicy) -> FloatArray:
    """(E·n, 6) the reference wrench of every edge on its grid, in disassembly order."""
    by_index = sorted(policy.edges, key=lambda e: e.index)
    return np.vstack([e.reference for e in by_index])


def _rms(error: FloatArray) -> float:
    """RMS over the phase bins measured (NaN, without numpy's warning, when none was: a dead sensor)."""
    squares = np.sum(error**2, axis=1)
    return float(np.sqrt(np.nanmean(squares))) if np.isfinite(squares).any() else math.nan


def rms_text(values: Sequence[float | None], digits: int = 2) -> str:
    """A summary's RMS errors per cycle for a table: ``0.52 → 0.35``, ``-`` for a cycle that measured
    nothing (null in ``summary.json``)."""
    return " → ".join("-" if v is None else f"{v:.{digits}f}" for v in values)


def take_apart(
    robot: Robot, policy: AssemblyPolicy, exe: ExecutionConfig, observer: Observer | None = None
) -> tuple[ExecutionResult, str]:
    """Reset to the assembled state and replay the learned disassembly.

    Where the replay cannot take the part out (a fixed part displaced far beyond the clearance), the
    part is placed at the disassembled pose instead, as a person would hand it over, so the assembly
    is still tried and reported. Returns the replay and, if the part could not be placed either, why.
    """
    check_state(robot.reset(), f"{type(robot).__name__}.reset()")
    replay = disassemble(robot, policy, exe, observer)
    if replay.success:
        return replay, ""
    if not isinstance(robot, Placeable):
        return replay, f"the disassembly replay failed ({replay.reason}); the robot cannot be placed"
    try:
        robot.place(policy.start)
    except InputError as exc:
        return replay, f"the disassembly replay failed ({replay.reason}) and {exc}"
    return replay, ""


def _learn_cycle(ilc: ForceILC, policy: AssemblyPolicy, measured: FloatArray) -> None:
    n = ilc.config.samples
    for edge in policy.edges:
        block = measured[edge.index * n : (edge.index + 1) * n]
        reached = np.asarray(np.isfinite(block).all(axis=1))
        if not reached.any():
            continue  # an edge the assembly never reached teaches nothing
        # An edge left part-way (a give-up) teaches on the bins it measured, as ILC over trials of varying
        # length does; beyond, the error is taken as zero (the Q-filter only smooths the offset there).
        error = np.where(reached[:, None], edge.reference - block, 0.0)
        ilc.update(edge.index, error[:, :3], error[:, 3:], edge.frames_p, edge.frames_o, edge.stiffness)
    ilc.cycles += 1


def run_experiment(
    policy: AssemblyPolicy,
    factory: RobotFactory,
    *,
    trials: int,
    ilc_cycles: int,
    ilc: ForceILC | None = None,
    ilc_config: ILCConfig | None = None,
    execution: ExecutionConfig | None = None,
    progress: Callable[[str], None] | None = None,
    jobs: int = 1,
    disturbance: Disturbance | None = None,
    film: bool = False,
) -> AssemblyExperiment:
    """ILC cycles on the deterministic scene, then ``trials`` perturbed trials with the correction.

    Args:
        policy: the reversed disassembly path; its grids must have ``ilc_config.samples`` samples.
        factory: makes the robot of each trial (0, 1, …) and of each ILC cycle c (−1 − c: the
            deterministic scene; see :data:`RobotFactory`).
        disturbance: acts on each trial's assembly (not on the ILC cycles, nor on the replays).
        ilc: a correction learned before (from the skill file): the cycles continue from a copy of
            it (:attr:`AssemblyExperiment.ilc`), ``ilc`` itself left as it was.
        progress: called with a short label after every cycle and trial (trials in order).
        film: film trial 0's assembly (:attr:`TrialResult.film`; the factory's robots must be the
            simulated Panda). The pictures read the simulation only: the trial is the same.
        jobs: processes for the trials (joblib; the ILC cycles, each learning from the last, run here).
            With ``jobs > 1`` the factory is sent to the workers, so it must make trial i's robot from
            i alone (as :func:`sim_factory` does), not from a state it changes: then the results do not
            depend on ``jobs``.

    Raises:
        InputError: ``trials`` or ``ilc_cycles`` not an integer ≥ 0, or ``jobs`` not one ≥ 1 (before any
            robot is made).
    """
    for name, value, least in (("trials", trials, 0), ("ilc_cycles", ilc_cycles, 0), ("jobs", jobs, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            raise InputError(f"{name} = {value!r}: expected an integer >= {least}")
    if ilc is not None:
        # a copy, learned on under the new settings if given: the cycles learn on it, and the caller's
        # correction (an earlier experiment's, a skill's) stays as it was
        ilc = ilc.with_config(ilc_config if ilc_config is not None else ilc.config)
    cfg = ilc.config if ilc is not None else (ilc_config or ILCConfig())
    if any(e.samples != cfg.samples for e in policy.edges):
        raise ValueError(f"policy grids have {policy.edges[0].samples} samples, the ILC {cfg.samples}")
    learner = ilc if ilc is not None else ForceILC.zeros(policy.path_length, cfg)
    prior_cycles = learner.cycles
    exe = execution or ExecutionConfig()
    n = cfg.samples
    reference = reference_profile(policy)
    rms_f: list[float] = []
    rms_m: list[float] = []
    coverage: list[float] = []
    cycles: list[ExecutionResult] = []
    cycle_end: list[tuple[float, float]] = []
    cycle_truth: list[tuple[float, float | None] | None] = []
    profiles: list[FloatArray] = []
    for cycle in range(ilc_cycles + 1):
        robot = factory(-1 - (prior_cycles + cycle))  # a continued ILC draws on, not again
        _, blocked = take_apart(robot, policy, exe)
        if blocked:
            raise StartError(f"ILC cycle {cycle}: cannot start an assembly: {blocked}")
        result = assemble(robot, policy, exe, learner.edges)
        cycle_end.append(result.goal_error)
        cycle_truth.append(true_error(robot, result, policy.search))
        measured = path_profile(result, policy, n)
        error = reference - measured
        rms_f.append(_rms(error[:, :3]))
        rms_m.append(_rms(error[:, 3:]))
        coverage.append(float(np.isfinite(measured[:, 0]).mean()))
        cycles.append(result)
        profiles.append(measured)
        if cycle < ilc_cycles:
            _learn_cycle(learner, policy, measured)
        if progress:
            progress(f"ILC cycle {cycle}: RMS force error {rms_f[-1]:.3f} N")
    results: list[TrialResult] = []
    corrections = learner.edges
    if jobs == 1 or trials < 2:
        done: Iterable[TrialResult] = (
            _trial(factory, t, policy, exe, corrections, n, disturbance, film and t == 0)
            for t in range(trials)
        )
    else:
        from joblib import Parallel, delayed

        parallel = Parallel(n_jobs=min(jobs, trials), return_as="generator")
        done = parallel(
            delayed(_trial)(factory, t, policy, exe, corrections, n, disturbance, film and t == 0)
            for t in range(trials)
        )
    for trial, outcome in enumerate(done):
        results.append(outcome)
        if progress:
            progress(f"trial {trial}: {'assembled' if outcome.success else 'FAILED'}")
    grid = np.concatenate([e + (np.arange(n) + 0.5) / n for e in range(policy.path_length)])
    return AssemblyExperiment(
        tuple(rms_f),
        tuple(rms_m),
        tuple(coverage),
        prior_cycles,
        tuple(cycles),
        profiles[0],
        profiles[-1],
        tuple(results),
        learner,
        reference,
        grid,
        tuple(cycle_end),
        tuple(cycle_truth),
    )


def _trial(
    factory: RobotFactory,
    trial: int,
    policy: AssemblyPolicy,
    exe: ExecutionConfig,
    corrections: Sequence[EdgeCorrection],
    samples: int,
    disturbance: Disturbance | None = None,
    film: bool = False,
) -> TrialResult:
    """One trial of :func:`run_experiment`: replay the disassembly on ``factory(trial)``, then assemble
    (filmed, with ``film``)."""
    robot = factory(trial)
    replay, blocked = take_apart(robot, policy, exe)
    replayed = path_profile(replay, policy, samples)
    if blocked:
        return TrialResult(replay, None, replayed, None, blocked)
    disturbed = disturbance(robot, trial, policy.duration) if disturbance is not None else None
    trace = _ForceTrace(max(1, round(TRACE_PERIOD / robot.dt)))
    camera = _trial_camera(robot, trial) if film else None
    try:
        result = assemble(robot, policy, exe, corrections, observer=trace.observe)
        gif, speed = camera.gif() if camera is not None else (None, None)
    finally:
        if camera is not None:
            camera.close()
    profile = path_profile(result, policy, samples)
    return TrialResult(
        replay,
        result,
        replayed,
        profile,
        disturbance=disturbed,
        force_trace=trace.array(),
        end_error=result.goal_error,
        truth=true_error(robot, result, policy.search),
        film=gif,
        film_speed=speed,
    )


def _trial_camera(robot: Robot, trial: int) -> Any:
    """A :class:`~takeapart.worlds.sim.render.FilmCamera` on a trial's robot, its pictures captioned with
    the time and the contact force; InputError if the robot is not the simulated Panda."""
    from takeapart.worlds.sim.render import MOTION_FILM, FilmCamera

    def caption(clock: float) -> str:
        force = float(np.linalg.norm(robot.state().force))
        return f"assembly, trial {trial}   {clock:5.1f} s   |F| {force:5.1f} N"

    # pictures at the GIF's own size, not scaled down from the demo's frames: the caption stays legible
    settings = dataclasses.replace(MOTION_FILM, size=(320, 240), width=None)
    return FilmCamera(robot, settings, caption)  # type: ignore[arg-type]  # checked there


TRACE_PERIOD = 0.02
"""[s] between the samples of a trial's force trace (50 Hz: a 15 s assembly is 750 rows)."""

TRACED_TRIALS = 8
"""``summary.json`` keeps the force traces of this many trials (the first), for ``exceptions.png``."""


class _ForceTrace:
    """An executor observer keeping the largest contact force of every ``every`` control periods: a
    1–2 ms contact spike or a push's peak stays in the trace, as a slow-down or back-off saw it."""

    def __init__(self, every: int) -> None:
        self.every = every
        self.rows: list[tuple[float, float]] = []
        self._n = 0
        self._peak = 0.0
        self._time = 0.0

    def observe(self, time: float, state: RobotState) -> None:
        f = state.force
        self._peak = max(self._peak, math.sqrt(float(f @ f)))
        self._time = time
        self._n += 1
        if self._n == self.every:
            self.rows.append((time, self._peak))
            self._n, self._peak = 0, 0.0

    def array(self) -> FloatArray:
        """(T, 2) the rows so far, the last one of a window not yet full included."""
        rows = self.rows + ([(self._time, self._peak)] if self._n else [])
        return np.array(rows, dtype=float).reshape(-1, 2)


def _measured(value: float, digits: int) -> float | None:
    """A measured figure for ``summary.json``, rounded; None for one that is no number (a broken sensor
    reads NaN: JSON has no NaN)."""
    return round(value, digits) if math.isfinite(value) else None


def summary_of(experiment: AssemblyExperiment) -> dict[str, object]:
    """The ``summary.json`` figures (issue 6): per-trial success, forces, exception counts, ILC curve."""
    trials = experiment.trials
    assembled = [t.assembly for t in trials]

    def mean_profile(profiles: list[FloatArray]) -> list[list[float | None]]:
        if not profiles:
            return []
        stack = np.stack(profiles)
        # Samples a trial never reached are NaN and left out of the mean; a sample no trial reached
        # is null (no force was measured there, which is not 0 N).
        reached = np.isfinite(stack)
        count = reached.sum(axis=0)
        mean = np.where(reached, stack, 0.0).sum(axis=0) / np.maximum(count, 1)
        # + 0.0: a tiny negative mean rounds to -0.0, which JSON would print as such
        return [
            [round(float(v), 5) + 0.0 if n else None for v, n in zip(row, counts, strict=True)]
            for row, counts in zip(mean, count, strict=True)
        ]

    ok_dis = [t.disassembly_wrench for t in trials if t.disassembly.success]
    ok_asm = [t.assembly_wrench for t in trials if t.success and t.assembly_wrench is not None]
    return {
        "trials": len(trials),
        "success": [t.success for t in trials],
        "success_rate": sum(t.success for t in trials) / len(trials) if trials else None,  # none tried
        "disassembly_success": [t.disassembly.success for t in trials],
        "failure_reasons": [
            "" if t.success else (t.assembly.reason if t.assembly else t.blocked) for t in trials
        ],
        "peak_force_N": [_measured(a.peak_force, 4) if a else None for a in assembled],
        "peak_torque_Nm": [_measured(a.peak_torque, 5) if a else None for a in assembled],
        "final_force_N": [_measured(a.final_force, 4) if a else None for a in assembled],
        "slowdowns": [a.count("slowdown") if a else 0 for a in assembled],
        "backoffs": [a.count("backoff") if a else 0 for a in assembled],
        "retries": [a.count("retry") if a else 0 for a in assembled],
        "recognised_home": [a.recognised if a else "" for a in assembled],
        "events": [
            [
                {
                    "kind": e.kind,
                    "time_s": round(e.time, 4),
                    "edge": e.edge,
                    "phase": round(e.progress, 4),
                    "force_N": _measured(e.force, 3),
                }
                for e in a.events
            ]
            if a
            else []
            for a in assembled
        ],
        "assembly_time_s": [round(a.duration, 4) if a else None for a in assembled],
        "end_error": [_error_entry(t.end_error) for t in trials],
        "true_error": [_error_entry(t.truth) for t in trials],
        "disturbances": [t.disturbance for t in trials],
        "force_trace_period_s": TRACE_PERIOD,
        "force_traces": [
            [[round(float(t), 3), round(float(f), 3)] for t, f in trial.force_trace]
            for trial in trials[:TRACED_TRIALS]
        ],
        "ilc_cycles": len(experiment.ilc_rms_force_error) - 1,
        "ilc_rms_force_error_N": [_measured(v, 5) for v in experiment.ilc_rms_force_error],
        "ilc_rms_torque_error_Nm": [_measured(v, 6) for v in experiment.ilc_rms_torque_error],
        "ilc_cycle_success": [c.success for c in experiment.cycle_results],
        "ilc_cycle_reasons": [c.reason for c in experiment.cycle_results],
        "ilc_cycle_recognised_home": [c.recognised for c in experiment.cycle_results],
        "ilc_cycle_backoffs": [c.count("backoff") for c in experiment.cycle_results],
        "ilc_cycle_coverage": [round(v, 4) for v in experiment.ilc_coverage],
        "ilc_prior_cycles": experiment.ilc_prior_cycles,
        "ilc_cycle_end_error": [_error_entry(t) for t in experiment.cycle_end_error],
        "ilc_cycle_true_error": [_error_entry(t) for t in experiment.cycle_truth],
        "path_progress": [round(float(v), 5) for v in experiment.path_progress],
        "wrench_columns": ["fx", "fy", "fz", "mx", "my", "mz"],
        "reference_wrench": mean_profile([experiment.reference]),
        "disassembly_force_mean": mean_profile(ok_dis),
        "assembly_force_mean_before_ilc": mean_profile([experiment.before_ilc_wrench]),
        "assembly_force_mean_after_ilc": mean_profile(ok_asm) or mean_profile([experiment.last_cycle_wrench]),
    }


def _error_entry(error: tuple[float, float | None] | None) -> dict[str, float | None] | None:
    """An end error (m, deg) for ``summary.json``: ``{"position_mm", "angle_deg"}``, or None."""
    if error is None:
        return None
    metres, degrees = error
    angle = None if degrees is None else round(degrees, 4)
    return {"position_mm": round(metres * 1e3, 4), "angle_deg": angle}


# -- perturbations and the simulated robot ----------------------------------------------------------------


@dataclass(frozen=True)
class Perturbations:
    """Per-trial random errors (errors of stochastic origin, for the exception strategy; Sec. IV).

    Each is drawn anew for every trial from the experiment's seed; zero disables it. The command line
    gives them as ``--perturb NAME=VALUE`` with the names of the fields (``friction`` as ``LO:HI``).
    """

    grasp: float = 0.0
    """[m] the part sits up to ± this off its grasp (the scene's ``grasp_offset``), along x and y
    (uniform)."""
    casing: float = 0.0
    """[m] the fixed part sits up to ± this off its pose, along x and y (uniform), on top of ``--offset``."""
    casing_deg: float = 0.0
    """[deg] and up to ± this about z."""
    friction: tuple[float, float] | None = None
    """Friction coefficient drawn uniformly from this range (None: the scene's)."""
    sensor: float = 0.0
    """[N] std of the force sensor noise per axis; the torque noise is this × :data:`TORQUE_LEVER`
    (0: the scene's own noise, the skill's ``[scene] force_noise``)."""
    push: float = 0.0
    """[N] peak of a push on the part during the assembly: a half sine of :data:`PUSH_DURATION`, in a
    random direction, starting at a random moment of the assembly's nominal duration (someone bumping
    the part; see :func:`sim_disturbance`)."""

    MAX_M: ClassVar[float] = MAX_PART_DISPLACEMENT
    """[m] the largest displacement of a part the scenes take (their ``check_perturbations``)."""
    MAX_DEG: ClassVar[float] = MAX_PART_TURN_DEG
    """[deg] the largest rotation of the fixed part the scenes take."""
    MAX_PUSH: ClassVar[float] = 100.0
    """[N] the strongest push (2.5 × the default safety limit)."""

    def __post_init__(self) -> None:
        check_field_types(self)  # a string or a lone number for friction: ValueError naming it
        scenes = f"the scenes take displacements within {self.MAX_M * 1e3:g} mm and {self.MAX_DEG:g}°"
        limits = {
            "grasp": (self.MAX_M, " m", scenes),
            "casing": (self.MAX_M, " m", scenes),
            "casing_deg": (self.MAX_DEG, "°", scenes),
            "sensor": (MAX_FORCE_NOISE, " N", "a real wrist sensor's noise is below 1 N"),
            "push": (self.MAX_PUSH, " N", "2.5 × the default safety limit"),
        }
        for name, (limit, unit, why) in limits.items():
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} = {value}: expected a finite non-negative number")
            if value > limit:
                raise ValueError(f"{name} = {value:g}: expected at most {limit:g}{unit} ({why})")
        if self.friction is not None:
            lo, hi = self.friction
            if not 0 < lo <= hi <= 2:  # as the scenes' friction: a coefficient above 0
                raise ValueError(f"friction = {lo}:{hi}: expected 0 < LO ≤ HI ≤ 2")

    @property
    def any_in_scene(self) -> bool:
        """Whether the scene of a trial is perturbed (all but the push, which acts during the assembly)."""
        return bool(self.grasp or self.casing or self.casing_deg or self.friction or self.sensor)

    def as_dict(self) -> dict[str, object]:
        """For ``summary.json``."""
        return {
            "grasp_m": self.grasp,
            "casing_m": self.casing,
            "casing_deg": self.casing_deg,
            "friction": list(self.friction) if self.friction else None,
            "sensor_noise_N": self.sensor,
            "push_N": self.push,
            "push_duration_s": PUSH_DURATION,
        }


TORQUE_LEVER = 0.02
"""[m] torque noise per force noise of the wrist sensor (a lever of the order of the sensor's size)."""


def parse_perturbations(items: list[str]) -> Perturbations:
    """``["grasp=0.0005", "friction=0.3:0.9", ...]`` → :class:`Perturbations`; InputError naming the item."""
    names = {f.name for f in dataclasses.fields(Perturbations)}
    values: dict[str, object] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or name not in names:
            raise InputError(
                f"--perturb {item!r}: expected NAME=VALUE with NAME one of {', '.join(sorted(names))}"
            )
        if name in values:
            raise InputError(f"--perturb {item!r}: {name} is given twice; expected each NAME once")
        friction = name == "friction"
        parts = text.split(":") if friction else [text]
        # float() would take "1_0" for 10, as Python code; a command line's number has no underscore
        if len(parts) > (2 if friction else 1) or any("_" in t for t in parts):
            parts = []
        try:
            numbers = [float(t) for t in parts]
        except ValueError:
            numbers = []
        if not numbers:
            expected = "LO:HI (two numbers) or one number" if friction else "a number"
            raise InputError(f"--perturb {item!r}: {text!r}; expected {expected}")
        values[name] = (numbers[0], numbers[-1]) if friction else numbers[0]
        try:
            Perturbations(**{name: values[name]})  # type: ignore[arg-type]
        except ValueError as exc:
            raise InputError(f"--perturb {item!r}: {exc}") from None
    try:
        return Perturbations(**values)  # type: ignore[arg-type]
    except ValueError as exc:
        raise InputError(f"--perturb: {exc}") from None


def parse_offset(text: str) -> tuple[float, float, float, float]:
    """``"DX,DY,DZ,RZ_DEG"`` (metres, degrees) → a tuple; InputError on anything else."""
    parts = text.split(",")
    try:  # no underscore: float() takes "0_5" for 5, as Python code (as --perturb refuses it)
        values = () if "_" in text else tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise InputError(f"--offset {text!r}: expected four finite numbers DX,DY,DZ,RZ_DEG (metres, degrees)")
    if max(abs(v) for v in values[:3]) > Perturbations.MAX_M or abs(values[3]) > Perturbations.MAX_DEG:
        raise InputError(
            f"--offset {text!r}: expected DX, DY, DZ within ±{Perturbations.MAX_M:g} m "
            f"({Perturbations.MAX_M * 1e3:g} mm) and RZ_DEG within ±{Perturbations.MAX_DEG:g}°"
        )
    return values


def sim_factory(
    scene: str,
    params: Any,
    *,
    offset: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
    perturbations: Perturbations | None = None,
    seed: int = 0,
) -> RobotFactory:
    """Robots in the MuJoCo scene ``scene`` (a name of :mod:`takeapart.scenes`): the deterministic
    ``offset`` always, and for trials ≥ 0 the random ``perturbations`` drawn from ``(seed, trial)``."""
    from takeapart.scenes import scene_kind
    from takeapart.worlds.sim.panda import PandaRobot

    # Resolved here: the trials' worker processes get the builder itself, not a name they may not know.
    build_scene = scene_kind(scene).resolve("build")

    perturb = perturbations or Perturbations()
    total = tuple(a + b for a, b in zip(params.offset, offset, strict=True))
    # The most a trial can draw, checked now rather than when that trial's scene is built.
    reach = (
        abs(total[0]) + perturb.casing,
        abs(total[1]) + perturb.casing,
        total[2],
        abs(total[3]) + perturb.casing_deg,
    )
    # the scene's own grasp offset (a skill's [scene]) plus the random one
    gx, gy, gz = params.grasp_offset
    grasp_reach = (abs(gx) + perturb.grasp, abs(gy) + perturb.grasp, gz)
    try:
        base = dataclasses.replace(params, offset=total)
        dataclasses.replace(base, offset=reach, grasp_offset=grasp_reach)
    except ValueError as exc:
        raise InputError(
            f"the scene's offset {list(params.offset)} plus the offset {list(offset)}, the random casing "
            f"displacement (±{perturb.casing:g} m, ±{perturb.casing_deg:g}°) and the scene's grasp offset "
            f"{list(params.grasp_offset)} plus the random one (±{perturb.grasp:g} m) leave what the scene "
            f"takes: {exc}"
        ) from None

    def make(trial: int) -> Robot:
        p = base
        if trial >= 0 and perturb.any_in_scene:
            rng = np.random.default_rng([seed, trial])
            u = rng.uniform(-1.0, 1.0, size=5)
            dx, dy, dz, drz = p.offset
            gx, gy, gz = p.grasp_offset
            changes: dict[str, Any] = {
                "offset": (
                    dx + perturb.casing * u[0],
                    dy + perturb.casing * u[1],
                    dz,
                    drz + perturb.casing_deg * u[2],
                ),
                "grasp_offset": (gx + perturb.grasp * u[3], gy + perturb.grasp * u[4], gz),
                "noise_seed": int(rng.integers(2**31)),
            }
            if perturb.sensor:  # else the scene's own noise (a skill learned with a noisy sensor keeps it)
                changes["force_noise"] = perturb.sensor
                changes["torque_noise"] = perturb.sensor * TORQUE_LEVER
            if perturb.friction is not None:
                changes["friction"] = float(rng.uniform(*perturb.friction))
            p = dataclasses.replace(p, **changes)
        elif p.force_noise or p.torque_noise:
            # The scene's own sensor noise, drawn afresh for each trial and each ILC cycle (its seed
            # once the scene's, the same noise every time): streams (seed, trial, 2) and (seed, cycle, 3).
            stream = [seed, trial, 2] if trial >= 0 else [seed, -1 - trial, 3]
            p = dataclasses.replace(p, noise_seed=int(np.random.default_rng(stream).integers(2**31)))
        return PandaRobot(build_scene(p))

    return make


PUSH_DURATION = 0.4
"""[s] of a push (:attr:`Perturbations.push`): a bump by hand, rising for 0.2 s, longer than the
executor's ``rise_window``, so that a strong one is met by a back-off, not a slow-down alone."""


@runtime_checkable
class Pushable(Protocol):
    """A robot whose part can be pushed (:meth:`takeapart.worlds.sim.panda.PandaRobot.push`)."""

    def push(self, force: FloatArray, *, delay: float, duration: float) -> None: ...


def sim_disturbance(perturbations: Perturbations, seed: int = 0) -> Disturbance | None:
    """The push of :attr:`Perturbations.push` on each trial's assembly, or None without one.

    Trial ``t``'s push has its own random stream, ``(seed, t, 1)``: a direction uniform on the sphere
    and a start uniform over the assembly's nominal duration. (The other perturbations draw from
    ``(seed, t)``, which a push leaves as it was.)
    """
    peak = perturbations.push
    if not peak:
        return None

    def push(robot: Robot, trial: int, duration: float) -> dict[str, Any]:
        if not isinstance(robot, Pushable):
            raise InputError(f"--perturb push={peak:g}: this robot cannot be pushed")
        rng = np.random.default_rng([seed, trial, 1])
        direction = rng.normal(size=3)
        force = peak * direction / np.linalg.norm(direction)
        start = float(rng.uniform(0.0, duration))
        robot.push(force, delay=start, duration=PUSH_DURATION)
        return {
            "kind": "push",
            "start_s": round(start, 4),
            "duration_s": PUSH_DURATION,
            "force_N": [round(float(v), 4) for v in force],
        }

    return push


# -- the whole experiment from a skill file ---------------------------------------------------------------


@dataclass(frozen=True)
class AssemblyRun:
    """What ``takeapart assemble`` produced: the summary and where it was written."""

    summary: dict[str, Any]
    out: str
    experiment: AssemblyExperiment = dataclasses.field(repr=False)
    execution: ExecutionConfig = dataclasses.field(default_factory=ExecutionConfig)
    """The monitoring and safety settings the trials ran with (the skill's limits)."""

    def table(self) -> str:
        """A short table of the result, for the terminal."""
        s = self.summary
        ok = sum(bool(v) for v in s["success"])
        peaks = [v for v in s["peak_force_N"] if v is not None]
        rms = s["ilc_rms_force_error_N"]
        # cycle 0 is the first run on the deterministic scene, against the disassembly's wrench: uncorrected,
        # unless the skill stored a correction (learned over `prior` cycles), which it then runs with
        cycles = len(rms) - 1
        prior = s["ilc_prior_cycles"]
        if cycles:
            stored = f" (cycle 0: the stored correction of {prior})" if prior else ""
            rms_label = f"ILC RMS force error, cycles 0 → {cycles}{stored}"
        elif prior:
            rms_label = f"RMS force error, the stored correction of {prior} cycles"
        else:
            rms_label = "RMS force error, no ILC"
        # a push is measured as it is: its peak can pass the limit before the back-off it causes
        push = s["perturbations"]["push_N"]
        limit = f"limit {s['force_limit_N']:g} N" + (f"; a {push:g} N push included" if push else "")
        rows = [
            ("trials assembled", f"{ok} / {s['trials']}"),
            ("peak contact force", f"{max(peaks):.1f} N ({limit})" if peaks else "-"),
            ("slow-downs / back-offs (trials)", f"{sum(s['slowdowns'])} / {sum(s['backoffs'])}"),
            (f"back-offs, cycles 0 → {cycles}", " ".join(str(n) for n in s["ilc_cycle_backoffs"])),
            *_recognised_rows(s),
            (rms_label, rms_text(rms) + " N"),
            *_end_rows(s),
            ("results", self.out),
            *(
                [("film of trial 0", f"{s['film']['file']} ({s['film']['speed']:g}x the robot's speed)")]
                if "film" in s
                else []
            ),
        ]
        width = max(len(r[0]) for r in rows)
        return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def _recognised_rows(s: dict[str, Any]) -> list[tuple[str, str]]:
    """A row for the assemblies told home by probing, the pose check having failed (none: no row)."""
    trials = sum(bool(r) for r in s["recognised_home"])
    cycles = [str(i) for i, r in enumerate(s["ilc_cycle_recognised_home"]) if r]
    if not trials and not cycles:
        return []
    where = [f"{trials} of {s['trials']} trials"] if s["trials"] else []
    if cycles:
        where.append(f"ILC cycles {' '.join(cycles)}")
    return [("recognised home by probing", "; ".join(where))]


def _end_rows(s: dict[str, Any]) -> list[tuple[str, str]]:
    """The table's rows on where the assemblies ended (the trials, or the last ILC cycle without trials):
    the largest distance and the largest angle from the assembled pose the robot learned, and from the
    true one where the world knows it."""
    which = "trials" if s["trials"] else "last ILC cycle"
    own = [e for e in (s["end_error"] if s["trials"] else s["ilc_cycle_end_error"][-1:]) if e]
    true = [e for e in (s["true_error"] if s["trials"] else s["ilc_cycle_true_error"][-1:]) if e]

    def largest(errors: list[dict[str, float | None]]) -> str:
        mm = max(float(e["position_mm"] or 0.0) for e in errors)
        angles = [float(e["angle_deg"]) for e in errors if e["angle_deg"] is not None]
        return f"{mm:.2f} mm" + (f", {max(angles):.2f}°" if angles else "")

    rows = []
    if own:
        rows.append((f"end from the learned pose ({which})", largest(own)))
    if true:
        rows.append((f"end from the true pose ({which})", largest(true) + " (the scene's ground truth)"))
    return rows


def scene_params_of(skill: Any, source: str) -> Any:
    """The skill's scene parameters as their validated dataclass."""
    from takeapart.config import dataclass_from_table
    from takeapart.tasks import scene_params_class

    cls = scene_params_class(skill.scene)
    # named as the skill's entry, not as a task file's [scene] table
    return dataclass_from_table(cls, skill.scene_params, source=source, section="scene_params")


def check_scene_files(skill: Any, params: Any, source: str) -> None:
    """Refuse (InputError naming ``source``) a skill whose scene files (a maze's layout) no longer hold
    what it was learned on: its edges would be replayed in another maze."""
    from takeapart.skill import scene_files_problem

    problem = scene_files_problem(skill, params, source)
    if problem is not None:
        raise InputError(problem)


def check_start_in_scene(skill: Any, params: Any, source: str) -> None:
    """Refuse (InputError naming ``source``) a skill whose start state is not where the part starts in
    its MuJoCo scene (``params``), within the skill's place tolerances: its poses are then in another
    frame (a maze learned on the point-mass analogue, ``--world pointmass``, whose cells are laid out
    from the maze's corner) and its motions would be replayed against walls."""
    from takeapart.scenes import scene_kind

    scene = scene_kind(skill.scene).resolve("build")(params)
    start = skill.graph.states[0].place
    metres, degrees = start.distance(scene.start_tcp)
    cfg = skill.explorer
    if metres <= cfg.place_tolerance and degrees <= cfg.place_tolerance_deg:
        return
    world = skill.learning.get("world")
    learned = f" (learned in world {world!r}, whose frame is its own)" if world not in (None, "sim") else ""
    at = ", ".join(f"{1e3 * x:.1f}" for x in start.position)
    there = ", ".join(f"{1e3 * x:.1f}" for x in scene.start_tcp.position)
    raise InputError(
        f"{source}: the skill's start is at ({at}) mm, {1e3 * metres:.1f} mm and {degrees:.1f}° from where "
        f"the part starts in the {skill.scene} scene ({there}) mm{learned}; expected a skill learned in "
        "this scene on the simulated Panda (takeapart learn --world sim)"
    )


def run_assembly_from_skill(
    skill_file: str,
    *,
    out: str,
    trials: int,
    ilc_cycles: int,
    offset: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
    perturbations: Perturbations | None = None,
    seed: int = 0,
    task: str | None = None,
    config: Task | None = None,
    progress: bool = False,
    jobs: int = 1,
    reported_skill: str | None = None,
    film: bool = False,
) -> AssemblyRun:
    """Load a skill, run ILC cycles and trials in its MuJoCo scene, write the results into ``out``:
    ``summary.json``, ``forces.png`` and ``skill.json`` (the skill with its ILC correction). The trials
    run in ``jobs`` processes; the results do not depend on it.

    Args:
        config: a task whose ``[assembly]`` and ``[ilc]`` keys (and ``[task]`` safety limits, where it
            gives them) change the skill's settings: force monitoring from :class:`ExecutionConfig`'s
            defaults with the skill's safety limits and ``[assembly]`` keys, the ILC from a stored
            correction's settings (which it keeps, :meth:`ForceILC.with_config`) or else from
            :class:`ILCConfig`'s defaults with the skill's ``[ilc]`` keys. A ``[task] scene`` it names
            must be the skill's.
        reported_skill: the skill's path as the summary and the messages name it (default: the file
            read; the demo reads it from its staging folder).
        film: also write ``assembly.gif`` (:data:`FILM_FILE`), trial 0's assembly filmed.
    """
    from pathlib import Path

    from takeapart.experiments.assembly_plots import plot_assembly_forces, plot_exceptions
    from takeapart.io import check_writable_dir, figure_bytes, json_bytes, write_files_atomic
    from takeapart.progress import Progress
    from takeapart.skill import load_skill, skill_bytes, skill_path
    from takeapart.tasks import load_task

    source = str(skill_path(skill_file))
    overwritten = [name for name in ("summary.json", "skill.json") if (Path(out).resolve() / name).exists()]
    if Path(out).resolve() == Path(source).resolve().parent and overwritten:
        raise InputError(
            f"--out {out}: is the folder of the skill {source}, whose {' and '.join(overwritten)} the "
            f"results would overwrite; give another folder (e.g. {Path(out) / 'assemble'})"
        )
    files = ("summary.json", "forces.png", "exceptions.png", "skill.json")
    check_writable_dir(out, files=(*files, FILM_FILE) if film else files)
    skill = load_skill(skill_file)
    source = reported_skill if reported_skill is not None else source
    if task is not None:
        wanted = load_task(task)
        if wanted.name != skill.task or wanted.task.scene != skill.scene:
            raise InputError(
                f"{source}: the skill was learned on task {skill.task!r} (scene {skill.scene!r}), "
                f"not on {wanted.name!r} (scene {wanted.task.scene!r})"
            )
    given = config or Task.defaults()
    scene = given.raw.get("task", {}).get("scene", skill.scene)
    if scene != skill.scene:
        raise InputError(
            f"{given.source}: [task] scene = {scene!r}: expected the skill's, {skill.scene!r} ({source})"
        )
    ilc = ForceILC.from_dict(skill.ilc) if skill.ilc is not None else None
    # settings, each layer over the one before: the defaults, the skill's task file (its first ILC
    # correction's, where none is stored yet: a stored one keeps its own), then the config
    base = ilc.config if ilc is not None else dataclasses.replace(ILCConfig(), **skill.ilc_config)
    try:
        cfg = dataclasses.replace(base, **given.ilc)
    except ValueError as exc:  # a key given with the stored ones, as with the defaults on load
        raise InputError(f"{given.source}: [ilc] {exc}") from None
    if ilc is not None:
        try:
            ilc = ilc.with_config(cfg)
        except InputError as exc:
            table = f"{given.source}: [ilc]"
            raise InputError(f"{table} {exc}; the skill with the correction: {source}") from None
    try:
        policy = skill.assembly_policy(samples=cfg.samples)
    except InputError as exc:
        raise InputError(f"{source}: {exc}") from None
    params = scene_params_of(skill, source)
    check_scene_files(skill, params, source)
    check_start_in_scene(skill, params, source)
    perturb = perturbations or Perturbations()
    if ilc is not None and len(ilc.edges) != policy.path_length:
        raise InputError(f"{source}: the stored ILC correction does not match the skill's path")
    # the skill's safety limits and [assembly] keys (its task file's), unless the config gives its own
    limits = {k: float(skill.learning.get(k, getattr(TaskSection(), k))) for k in SAFETY_LIMITS}
    try:
        exe = ExecutionConfig(**{**limits, **skill.assembly_config, **given.assembly})
    except ValueError as exc:  # keys valid over the defaults, not with the skill's (backoff_nu < slowdown_nu)
        raise InputError(
            f"{given.source}: [assembly] {exc}; with the skill's assembly_config "
            f"{skill.assembly_config} ({source})"
        ) from None
    factory = sim_factory(skill.scene, params, offset=offset, perturbations=perturb, seed=seed)
    bar = Progress(ilc_cycles + 1 + trials, "assemble", "run", enabled=progress)

    def tick(label: str) -> None:
        bar.set_postfix_str(label)
        bar.update(1)

    try:
        experiment = run_experiment(
            policy,
            factory,
            trials=trials,
            ilc_cycles=ilc_cycles,
            ilc=ilc,
            ilc_config=cfg,
            execution=exe,
            progress=tick,
            jobs=jobs,
            disturbance=sim_disturbance(perturb, seed),
            film=film and trials > 0,
        )
    except StartError as exc:  # the part cannot be placed: say which skill and which casing
        where = [round(a + b, 6) for a, b in zip(params.offset, offset, strict=True)]
        raise InputError(f"{source}, the fixed part at offset {where}: {exc}") from None
    finally:
        bar.close()
    summary = {
        "skill": source,
        "task": skill.task,
        "scene": skill.scene,
        "seed": seed,
        "offset": list(offset),
        "perturbations": perturb.as_dict(),
        "force_limit_N": exe.force_limit,
        "torque_limit_Nm": exe.torque_limit,
        "assembly_config": dataclasses.asdict(exe),
        "ilc_config": dataclasses.asdict(cfg),
        "path_length": policy.path_length,
        **summary_of(experiment),
    }
    filmed = next((t for t in experiment.trials[:1] if t.film is not None), None)
    if filmed is not None:
        summary["film"] = {"file": FILM_FILE, "trial": 0, "speed": filmed.film_speed}
    folder = Path(out)
    forces = plot_assembly_forces(summary, title=f"{skill.task}: assembly after ILC")
    exceptions = plot_exceptions(summary, title=f"{skill.task}: force monitoring during the assembly trials")
    write_files_atomic(  # all or nothing: never a new summary beside an old skill, or an old film
        {
            folder / "skill.json": skill_bytes(skill.with_ilc(experiment.ilc.to_dict())),
            folder / "forces.png": figure_bytes(forces, dpi=110),
            folder / "exceptions.png": figure_bytes(exceptions, dpi=110),
            folder / "summary.json": json_bytes(summary),
            **({folder / FILM_FILE: filmed.film} if filmed is not None and filmed.film else {}),
        },
        remove=() if filmed is not None else (folder / FILM_FILE,),
    )
    return AssemblyRun(summary, str(folder), experiment, exe)
