"""Force-monitored assembly on the point-mass bayonet (no MuJoCo): the learned disassembly, reversed."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import re

import numpy as np
import pytest

from takeapart.assembly.executor import (
    ExecutionConfig,
    ExecutionResult,
    assemble,
    disassemble,
    recognise_home,
)
from takeapart.assembly.ilc import EdgeCorrection, progress_grid
from takeapart.assembly.policy import AssemblyPolicy, assembly_policy
from takeapart.control.edges import RecordedEdge
from takeapart.control.explorer import CompliantExplorer, ExplorerConfig, describe_direction
from takeapart.control.robot import RobotState
from takeapart.errors import InputError
from takeapart.experiments.assembly_ilc import TRACE_PERIOD, rms_text, run_experiment, summary_of
from takeapart.experiments.assembly_plots import plot_assembly_forces, plot_exceptions
from takeapart.geometry import Pose
from takeapart.learning.hierarchical import HierarchicalLearner, LearningConfig
from takeapart.learning.protocol import StateKind
from takeapart.primitives.rbf import PhaseSignal
from takeapart.worlds.pointmass import Box, ConstraintGeometry, PointMassParams, PointMassRobot, bulb_slot

GEOMETRY = bulb_slot()


def shifted(geometry: ConstraintGeometry, dx: float = 0.0, drz_deg: float = 0.0) -> ConstraintGeometry:
    """The same constraint displaced by ``dx`` along x and turned by ``drz_deg`` about z (a casing that is
    not where the skill was learned)."""
    d = (dx, 0.0, 0.0, geometry.radius * math.radians(drz_deg))

    def move(t: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        return (t[0] + d[0], t[1] + d[1], t[2] + d[2], t[3] + d[3])

    p = geometry.start_position
    return dataclasses.replace(
        geometry,
        boxes=tuple(Box(move(b.lower), move(b.upper)) for b in geometry.boxes),
        start_position=(p[0] + dx, p[1], p[2]),
        start_angle=geometry.start_angle + math.radians(drz_deg),
    )


@pytest.fixture(scope="module")
def learner() -> HierarchicalLearner:  # type: ignore[type-arg]
    config = ExplorerConfig()
    explorer = CompliantExplorer(PointMassRobot(GEOMETRY), ("z", "rz"), config, np.random.default_rng(0))
    learner = HierarchicalLearner(explorer, LearningConfig(), np.random.default_rng(1))
    learner.learn(4)
    return learner


@pytest.fixture(scope="module")
def learned(learner: HierarchicalLearner) -> tuple[list[RecordedEdge], ExplorerConfig]:  # type: ignore[type-arg]
    path = learner.greedy_path()
    assert path is not None
    return [learner.graph.states[s].actions[a].edge for s, a in path], learner.lower.config


@pytest.fixture(scope="module")
def policy(learned: tuple[list[RecordedEdge], ExplorerConfig]) -> AssemblyPolicy:
    edges, config = learned
    return assembly_policy(edges, config)


def test_policy_reverses_the_path(
    learned: tuple[list[RecordedEdge], ExplorerConfig], policy: AssemblyPolicy
) -> None:
    edges, _ = learned
    assert [e.index for e in policy.edges] == list(range(len(edges)))[::-1]
    assert policy.goal == edges[0].origin
    assert policy.start == edges[-1].arrival
    grid = progress_grid(policy.edges[0].samples)
    largest = 0.0
    for a in policy.edges:
        # reference = minus the recorded disassembly wrench at the same phase, on every grid point
        x = np.exp(-a.forward.alpha_x * grid)
        recorded = np.hstack([edges[a.index].signals[k].signal(x) for k in ("force", "torque")])
        np.testing.assert_allclose(a.reference, -recorded, rtol=0, atol=1e-12)
        largest = max(largest, float(np.abs(recorded).max()))
    assert largest > 0.01  # the clearance fit's light contact, not zeros on both sides
    # the free-space approach is held stiffly in every direction; before it, the recorded compliance
    cfg = ExplorerConfig()
    last = policy.edges[0]
    held = np.array([cfg.hold_stiffness] * 3 + [cfg.hold_rot_stiffness] * 3)
    np.testing.assert_array_equal(last.stiffness[-1], held)
    assert (last.stiffness[: last.samples // 2] < held).any(axis=1).all()  # compliant somewhere, everywhere


def test_nominal_assembly_locks_the_part(policy: AssemblyPolicy) -> None:
    robot = PointMassRobot(GEOMETRY, seed=3)
    robot.reset()
    replay = disassemble(robot, policy)
    assert replay.success, replay.reason
    result = assemble(robot, policy)
    assert result.success, result.reason
    assert math.dist(result.final.position, policy.goal.position) < ExecutionConfig().position_tolerance
    assert result.peak_force < ExecutionConfig().force_limit
    assert result.count("giveup") == 0
    assert [t.edge for t in result.traces] == [e.index for e in policy.edges]


class _CommandLog:
    """A robot that records every commanded set point."""

    def __init__(self, robot: PointMassRobot) -> None:
        self.robot = robot
        self.positions: list[np.ndarray] = []

    def __getattr__(self, name: str):  # type: ignore[no-untyped-def]
        return getattr(self.robot, name)

    def command(self, cmd) -> None:  # type: ignore[no-untyped-def]
        self.positions.append(np.array(cmd.position))
        self.robot.command(cmd)


@pytest.mark.parametrize("direction", ["disassembly", "assembly"])
def test_the_set_point_holds_once_an_edge_has_ended(policy: AssemblyPolicy, direction: str) -> None:
    """While the robot settles at the end of an edge the set point stays at the DMP's end: integrated on
    past x = e^-alpha_x, the forcing term (which decays only as fast as x) carries it beyond the goal."""
    robot = _CommandLog(PointMassRobot(GEOMETRY, seed=3))
    robot.reset()
    replay = disassemble(robot, policy)  # type: ignore[arg-type]
    assert replay.success
    last = policy.edges[0].forward  # the disassembly's last edge
    if direction == "assembly":
        robot.positions.clear()
        assert assemble(robot, policy).success  # type: ignore[arg-type]
        last = policy.edges[-1].reverse  # the assembly's last edge
    hold = round(ExecutionConfig().settle_time / robot.dt)
    tail = np.array(robot.positions[-hold:])
    np.testing.assert_array_equal(tail, np.broadcast_to(tail[0], tail.shape))
    assert np.linalg.norm(tail[0] - np.asarray(last.goal_position)) < 5e-5


class _PeakRecorder(PointMassRobot):
    """The point mass, keeping the largest contact force and torque of every step it was stepped."""

    most_force = 0.0
    most_torque = 0.0

    def step(self) -> RobotState:
        st = super().step()
        self.most_force = max(self.most_force, float(np.linalg.norm(st.force)))
        self.most_torque = max(self.most_torque, float(np.linalg.norm(st.torque)))
        return st


def _at_the_disassembled_pose(
    geometry: ConstraintGeometry, policy: AssemblyPolicy, seed: int = 0
) -> _PeakRecorder:
    """The point mass in ``geometry`` with the part where assembly begins, at the disassembled pose."""
    q = policy.start.quaternion
    placed = dataclasses.replace(
        geometry, start_position=policy.start.position, start_angle=2.0 * math.atan2(q[3], q[0])
    )
    robot = _PeakRecorder(placed, seed=seed)
    robot.reset()
    return robot


def _blocked_robot(policy: AssemblyPolicy) -> PointMassRobot:
    # The casing turned by 6°: its exit channel (±1.4°) is nowhere near where the skill expects it.
    # The part starts where assembly begins, at the disassembled pose, in free space above it.
    return _at_the_disassembled_pose(shifted(GEOMETRY, drz_deg=6.0), policy, seed=4)


def test_an_assembly_refuses_a_part_that_is_not_at_the_disassembled_pose(policy: AssemblyPolicy) -> None:
    """The first set point is the reverse DMP's start: with the part still assembled it stepped across
    the whole path, 93 N into the casing (past the 40 N limit) before the back-off."""
    robot = PointMassRobot(GEOMETRY)
    message = (
        r"^the part is \d+\.\d mm and 3\d\.\d° from the disassembled pose where the assembly begins "
        r"\(place tolerance 10\.5 mm, 10°\): expected it there \(replay the disassembly first, or place"
    )
    with pytest.raises(InputError, match=message):
        assemble(robot, policy)
    assert robot.state().time == 0.0  # refused before any command


def test_the_reference_is_the_recorded_wrench_sign_flipped_at_the_same_phase(
    learned: tuple[list[RecordedEdge], ExplorerConfig],
) -> None:
    # The point mass's recorded forces are small; give each edge a large wrench that changes along its
    # phase (so a sign error or a reversed phase map shows) and check away from s = 0.5.
    edges, config = learned
    loud = []
    for edge in edges:
        s = np.linspace(0.0, 1.0, 400)
        x = np.exp(-edge.dmp.alpha_x * s)
        force = np.stack([10.0 * s, 4.0 - 8.0 * s**2, 20.0 * s * (1.0 - s)], axis=1)
        torque = np.stack([0.0 * s, 0.3 * s, -0.5 * s], axis=1)
        signals = dict(edge.signals)
        signals["force"] = PhaseSignal.fit_on(edge.dmp, x, force)
        signals["torque"] = PhaseSignal.fit_on(edge.dmp, x, torque)
        loud.append(dataclasses.replace(edge, signals=signals))
    policy = assembly_policy(loud, config)
    for a in policy.edges:
        for k in (a.samples // 10, a.samples * 3 // 4):
            s_k = (k + 0.5) / a.samples
            expected = -np.array([10.0 * s_k, 4.0 - 8.0 * s_k**2, 20.0 * s_k * (1.0 - s_k)])
            np.testing.assert_allclose(a.reference[k, :3], expected, atol=0.15)
            np.testing.assert_allclose(a.reference[k, 3:], [0.0, -0.3 * s_k, 0.5 * s_k], atol=0.02)


def test_assembly_replays_the_damping_the_edges_were_recorded_with(
    learned: tuple[list[RecordedEdge], ExplorerConfig],
) -> None:
    """The compliance of disassembly is its stiffness, frames and damping: a task that explores at
    ζ = 0.7 assembles at ζ = 0.7, every command of it (the give-up's hold too)."""
    edges, config = learned
    policy = assembly_policy(edges, dataclasses.replace(config, damping_ratio=0.7))
    assert policy.damping_ratio == 0.7
    zetas: list[float] = []

    class Log(_CommandLog):
        def command(self, cmd) -> None:  # type: ignore[no-untyped-def]
            zetas.append(cmd.damping_ratio)
            self.robot.command(cmd)

    robot = PointMassRobot(GEOMETRY, seed=3)
    robot.reset()
    assert disassemble(Log(robot), policy).success  # type: ignore[arg-type]
    assert assemble(Log(robot), policy).success  # type: ignore[arg-type]
    failed = assemble(Log(_blocked_robot(policy)), policy, ExecutionConfig(max_retries=0))  # type: ignore[arg-type]
    assert not failed.success
    assert len(zetas) > 1000
    assert set(zetas) == {0.7}


def test_a_path_whose_edges_do_not_meet_is_refused(
    learned: tuple[list[RecordedEdge], ExplorerConfig],
) -> None:
    edges, config = learned
    assert len(edges) == 2  # start → decision → target
    moved = dataclasses.replace(
        edges[1],
        origin=Pose(
            (edges[1].origin.position[0] + 0.05, *edges[1].origin.position[1:]), edges[1].origin.quaternion
        ),
    )
    with pytest.raises(InputError, match=r"edge 0 ends 50\.0 mm .* from where edge 1 begins"):
        assembly_policy([edges[0], moved, *edges[2:]], config)


def test_impossible_assembly_gives_up_below_the_force_limit(policy: AssemblyPolicy) -> None:
    robot = _blocked_robot(policy)
    config = ExecutionConfig(max_retries=2)
    result = assemble(robot, policy, config)
    assert not result.success
    assert "gave up after 2 retries" in result.reason
    assert result.reason.endswith(" N·m)")  # the torque beside the force: a jam in a turn shows as torque
    assert result.count("backoff") == config.max_retries
    assert result.count("retry") == config.max_retries
    assert result.final_force < config.force_limit
    kinds = [e.kind for e in result.events]
    assert kinds[-1] == "giveup"
    assert kinds.index("slowdown") < kinds.index("backoff")
    times = [e.time for e in result.events]
    assert times == sorted(times)
    assert all(0.0 <= e.progress <= 1.0 for e in result.events)
    # bounded: it gives up within the time budget of the edges plus the back-offs
    budget = sum(config.time_factor * e.reverse.tau + config.settle_time for e in policy.edges)
    assert result.duration <= budget + (config.max_retries + 1) * config.backoff_time
    # every back-off takes the part away from the jam (forward phase rises: assembly runs it from 1 to
    # 0) and relieves the force before the retry
    for backoff, retry in zip(result.events[:-1], result.events[1:], strict=True):
        if backoff.kind == "backoff":
            assert retry.kind == "retry"
            assert retry.progress > backoff.progress + 0.02
            assert retry.force < 0.5 * backoff.force


def test_a_back_off_that_reaches_the_disassembly_end_holds_there(policy: AssemblyPolicy) -> None:
    """A back-off long enough to run the forward DMP to its end holds the set point there (the same
    drift past x = e^-alpha_x as at the end of an edge)."""
    edge = policy.edges[0]  # the first edge assembly runs: the jam is on it
    config = ExecutionConfig(max_retries=1, backoff_time=edge.forward.tau + 0.5)
    robot = _CommandLog(_blocked_robot(policy))
    result = assemble(robot, policy, config)  # type: ignore[arg-type]
    backoff = next(e for e in result.events if e.kind == "backoff")
    retry = next(e for e in result.events if e.kind == "retry")
    assert retry.progress == pytest.approx(1.0)  # backed all the way out
    # the last 0.4 s of the back-off: the set point held at the forward DMP's end
    end = round((retry.time - 0.002) / robot.dt)
    held = np.array(robot.positions[end - round(0.4 / robot.dt) : end])
    np.testing.assert_array_equal(held, np.broadcast_to(held[0], held.shape))
    assert np.linalg.norm(held[0] - np.asarray(edge.forward.goal_position)) < 1e-4
    assert backoff.time < retry.time


def test_the_ilc_offset_fades_across_a_key_state_without_a_step(policy: AssemblyPolicy) -> None:
    """Each edge's correction is learned on its own: where one edge hands over to the next (and at the
    start, from no offset) the set point must not jump by their difference."""
    n = policy.edges[0].samples
    lateral = np.array([0.00015, 0.0, 0.0])  # within the clearance: the assembly still goes in
    corrections = [
        EdgeCorrection(np.tile(-lateral, (n, 1)), np.zeros((n, 3))),  # the edge out of the start
        EdgeCorrection(np.tile(lateral, (n, 1)), np.zeros((n, 3))),  # the edge into the target
    ]

    def largest_step(corrections: list[EdgeCorrection] | None) -> float:
        robot = _CommandLog(PointMassRobot(GEOMETRY, seed=3))
        robot.reset()
        assert disassemble(robot, policy).success  # type: ignore[arg-type]
        robot.positions.clear()
        assert assemble(robot, policy, corrections=corrections).success  # type: ignore[arg-type]
        return float(np.linalg.norm(np.diff(np.array(robot.positions), axis=0), axis=1).max())

    # without the fade the set point would step by 0.15 mm at the start and 0.3 mm at the key state
    assert largest_step(corrections) < largest_step(None) + 0.01e-3


def test_no_retries_gives_up_at_the_first_back_off(policy: AssemblyPolicy) -> None:
    result = assemble(_blocked_robot(policy), policy, ExecutionConfig(max_retries=0))
    assert not result.success
    assert "gave up after 0 retries" in result.reason
    assert result.count("backoff") == result.count("retry") == 0


def test_every_retry_meets_the_jam_before_it_gives_up(policy: AssemblyPolicy) -> None:
    # A retry runs slower than the one before (its speed capped), but the cap is caution, not contact:
    # the last retry must still be judged by the force, not give up on the first newton of deviation.
    config = ExecutionConfig()
    result = assemble(_blocked_robot(policy), policy, config)
    assert not result.success
    first = next(e for e in result.events if e.kind == "backoff")
    last = result.events[-1]
    assert last.kind == "giveup"
    assert result.count("backoff") == config.max_retries
    assert abs(last.progress - first.progress) < 0.05, (first, last)
    assert last.force > 0.5 * first.force, (first, last)
    # the slow-downs counted are approaches to the jam, at most one per try, none during a back-off
    assert result.count("slowdown") <= config.max_retries + 1
    # the trace keeps one pass over each phase (a retry's, not the aborted try's): phase only falls
    for trace in result.traces:
        d = np.diff(trace.progress)
        assert np.all(d <= 1e-12), (trace.edge, d.max(), np.argmax(d), len(d))


def _pushed_up(policy: AssemblyPolicy, peak: float, *, delay: float, duration: float) -> ExecutionResult:
    """Assemble while someone pushes the part up (+z, out of the casing) with a half sine of ``peak`` N:
    the exit channel lets it move, so the wrist sensor reads the push (a wall would take it)."""
    robot = PointMassRobot(GEOMETRY, seed=3)
    robot.reset()
    assert disassemble(robot, policy).success
    robot.push([0.0, 0.0, peak], delay=delay, duration=duration)
    return assemble(robot, policy)


def test_a_slow_push_backs_off_on_the_rising_force_below_the_limit(policy: AssemblyPolicy) -> None:
    """The rule of ref. [11] on its own: a deviation that keeps rising while the motion is slowed is met by
    a back-off, long before the safety limit (here the push never reaches it)."""
    config = ExecutionConfig()
    delay, duration, peak = 1.0, 2.0, 0.5 * config.force_limit
    assert _pushed_up(policy, 0.0, delay=delay, duration=duration).events == ()  # nothing without it
    result = _pushed_up(policy, peak, delay=delay, duration=duration)
    assert result.success, result.reason
    kinds = [e.kind for e in result.events]
    first = kinds.index("backoff")
    assert "slowdown" in kinds[:first]
    assert kinds[first + 1] == "retry"
    backoff = result.events[first]
    assert delay < backoff.time < delay + duration / 2  # while the push still rises ...
    assert config.force_tolerance < backoff.force < peak  # ... below its peak, far below the limit


def test_a_retry_is_judged_on_its_own_measurements(policy: AssemblyPolicy) -> None:
    """Someone leans on the part for 4 s (25 N, rising for 2 s). A retry into the still-rising push backs
    off again only once its own window shows the rise, not at its first step on the deviation the back-off
    measured (which spent the retries in milliseconds and gave up); once the push falls, a slowed motion
    waits it out: no back-off below the limit while the deviation falls."""
    config = ExecutionConfig()
    delay, duration = 1.0, 4.0
    result = _pushed_up(policy, 25.0, delay=delay, duration=duration)
    assert result.success, result.reason
    events = result.events
    again = [(a, b) for a, b in itertools.pairwise(events) if a.kind == "retry" and b.kind == "backoff"]
    assert again  # a retry into the rising push is met by another back-off ...
    for retry, backoff in again:
        assert backoff.time - retry.time >= config.rise_window - 1e-9, (retry, backoff)  # ... a window on
    below = [e for e in events if e.kind == "backoff" and e.force < config.force_limit]
    assert len(below) >= 2
    for e in below:
        assert e.time < delay + duration / 2 + config.rise_window, e  # the push was rising
    assert any(e.kind == "retry" and e.time > delay + duration / 2 for e in events)  # retried as it fell


def test_an_edge_left_part_way_teaches_the_ilc_what_it_measured(policy: AssemblyPolicy) -> None:
    """The bore 0.8 mm aside (beyond the 0.3 mm clearance, no chamfer): the descent meets the rim and gives
    up part-way along its edge. The ILC learns from the bins that edge measured (not nothing, as when a
    partly measured edge was skipped whole), the next cycle gets further, and the unmeasured far end of
    the edge keeps no offset."""
    world = shifted(GEOMETRY, dx=0.0008)
    experiment = run_experiment(
        policy, lambda trial: PointMassRobot(world, seed=10 + trial), trials=0, ilc_cycles=2
    )
    first = experiment.cycle_results[0]
    assert not first.success
    assert "gave up" in first.reason
    coverage = experiment.ilc_coverage
    assert coverage[0] < 0.5
    assert coverage[1] > coverage[0]
    assert coverage[2] > coverage[1]
    jammed = policy.edges[0].index  # the edge assembly runs first, the descent, left part-way
    corr = experiment.ilc.edges[jammed]
    n = corr.position.shape[0]
    measured = experiment.before_ilc_wrench[jammed * n : (jammed + 1) * n]
    reached = ~np.isnan(measured).any(axis=1)
    assert 0 < reached.sum() < n
    assert np.abs(corr.position[reached]).max() > 1e-4  # learned where it measured
    far = ~reached & (np.abs(np.arange(n) - np.flatnonzero(reached).min()) > 40)
    assert far.any()
    assert np.abs(corr.position[far]).max() < 1e-5  # nothing where it never was


def test_lateral_offset_ilc_reduces_force_error(policy: AssemblyPolicy) -> None:
    world = shifted(GEOMETRY, dx=0.0005)
    experiment = run_experiment(
        policy, lambda trial: PointMassRobot(world, seed=10 + trial), trials=2, ilc_cycles=3
    )
    rms = experiment.ilc_rms_force_error
    assert rms[-1] < 0.8 * rms[0], rms
    summary = summary_of(experiment)
    assert summary["success"] == [True, True]
    assert len(summary["ilc_rms_force_error_N"]) == 4  # type: ignore[arg-type]
    assert summary["ilc_prior_cycles"] == 0
    assert summary["ilc_cycle_coverage"] == [1.0, 1.0, 1.0, 1.0]
    assert summary["ilc_cycle_reasons"] == ["", "", "", ""]
    assert summary["ilc_cycle_backoffs"] == [c.count("backoff") for c in experiment.cycle_results]
    assert not re.search(r"-0\.0[,\]]", json.dumps(summary))  # a tiny negative mean is reported as 0.0
    # continuing from the learned correction: cycle 0 is no longer "before ILC", and the summary says so
    again = run_experiment(
        policy,
        lambda trial: PointMassRobot(world, seed=20 + trial),
        trials=0,
        ilc_cycles=0,
        ilc=experiment.ilc,
    )
    assert summary_of(again)["ilc_prior_cycles"] == 3
    assert len(summary["disassembly_force_mean"]) == policy.path_length * 200  # type: ignore[arg-type]


def test_noisy_sensor_and_friction_still_assemble(policy: AssemblyPolicy) -> None:
    rng = np.random.default_rng(7)

    def factory(trial: int) -> PointMassRobot:
        params = PointMassParams(force_noise=0.5, friction=float(rng.uniform(0.1, 0.5)))
        return PointMassRobot(GEOMETRY, params, seed=100 + trial)

    experiment = run_experiment(policy, factory, trials=4, ilc_cycles=0)
    assert sum(t.success for t in experiment.trials) >= 4


def test_trials_in_parallel_give_the_same_results(policy: AssemblyPolicy) -> None:
    world = shifted(GEOMETRY, dx=0.0003)

    def factory(trial: int) -> PointMassRobot:  # trial i's robot from i alone, as run_experiment asks
        # (trials 0, 1, ...; ILC cycle c is trial -1 - c)
        stream = [trial + 1] if trial >= -1 else [0, -trial]
        friction = float(np.random.default_rng(stream).uniform(0.1, 0.4))
        return PointMassRobot(world, PointMassParams(force_noise=0.3, friction=friction), seed=50 + trial)

    def figures(jobs: int) -> tuple[str, list[str]]:
        labels: list[str] = []
        experiment = run_experiment(
            policy, factory, trials=3, ilc_cycles=1, progress=labels.append, jobs=jobs
        )
        return json.dumps(summary_of(experiment), sort_keys=True), labels

    alone, labels_alone = figures(1)
    together, labels_together = figures(2)
    assert together == alone
    assert labels_together == labels_alone  # the trials are reported in order
    assert [label.split(":")[0] for label in labels_alone][-3:] == ["trial 0", "trial 1", "trial 2"]
    # the trials differ (friction, noise): the comparison is not of three copies of one run
    peaks = json.loads(alone)["peak_force_N"]
    assert len(set(peaks)) == 3, peaks


class _DeadSensorAfter(PointMassRobot):
    """The point mass whose force sensor reads NaN once ``dead_from`` [s] of its time have passed."""

    dead_from = math.inf

    def state(self):  # type: ignore[no-untyped-def]
        st = super().state()
        if st.time < self.dead_from:
            return st
        return dataclasses.replace(st, force=np.full(3, np.nan))

    def step(self):  # type: ignore[no-untyped-def]
        super().step()
        return self.state()


def test_a_trial_whose_sensor_dies_is_reported_not_lost(policy: AssemblyPolicy) -> None:
    """A sensor that reads NaN during a trial's assembly (a real arm's cable): the edge stops, and the
    summary is still JSON, the figures no number was measured for null (JSON has no NaN: the whole
    summary.json failed to write)."""

    def factory(trial: int) -> PointMassRobot:
        robot = _DeadSensorAfter(GEOMETRY, seed=trial + 10)
        if trial == 1:
            robot.dead_from = 6.0  # the replay takes 4.2 s, the assembly as long: half-way into it
        return robot

    summary = summary_of(run_experiment(policy, factory, trials=2, ilc_cycles=0))
    text = json.dumps(summary, allow_nan=False)  # as io.json_bytes writes it
    assert summary["success"][0] is True
    assert summary["success"][1] is False
    assert "the measured wrench is no finite number" in summary["failure_reasons"][1]
    assert summary["final_force_N"][1] is None
    assert [e["force_N"] for e in summary["events"][1] if e["kind"] == "giveup"] == [None]
    plot_exceptions({**json.loads(text), "force_limit_N": 40.0})  # the give-up drawn without a force


class _DeadSensorPlaceable(_DeadSensorAfter):
    """A robot whose sensor is dead from its first step, and that can be put at a pose (a person hands
    the part over when the replay fails, as the simulated Panda is placed)."""

    dead_from = 0.0

    def place(self, tcp_pose: Pose) -> RobotState:
        q = tcp_pose.quaternion
        angle = 2.0 * math.atan2(q[3], q[0])
        g = dataclasses.replace(self.geometry, start_position=tcp_pose.position, start_angle=angle)
        self.geometry = g
        return self.reset()


def test_an_ilc_cycle_that_measured_nothing_is_null_not_a_failed_summary(policy: AssemblyPolicy) -> None:
    """A sensor dead from the start: the replay stops, the part is placed, and the assembly measures no
    phase bin. Its RMS error is no number: null in the summary (its NaN made summary.json fail to write,
    after the whole experiment), '-' in the table, and numpy's 'mean of empty slice' warning not given."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning from the RMS of nothing
        dead = lambda trial: _DeadSensorPlaceable(GEOMETRY)  # noqa: E731
        experiment = run_experiment(policy, dead, trials=0, ilc_cycles=0)
    assert experiment.ilc_coverage == (0.0,)
    summary = summary_of(experiment)
    json.dumps(summary, allow_nan=False)  # as io.json_bytes writes it
    assert summary["ilc_rms_force_error_N"] == [None]
    assert summary["ilc_rms_torque_error_Nm"] == [None]
    assert rms_text(summary["ilc_rms_force_error_N"]) == "-"  # type: ignore[arg-type]
    assert rms_text([0.524, None, 0.187], 3) == "0.524 → - → 0.187"
    plot_assembly_forces(summary)


def test_a_mean_profile_is_null_where_no_assembly_measured(policy: AssemblyPolicy) -> None:
    """The summary's mean wrench profiles leave out the phase bins a run never reached, and give null
    where none reached them: no force was measured there, which is not 0 N (they read 0.0 before)."""

    def factory(trial: int) -> PointMassRobot:
        robot = _DeadSensorAfter(GEOMETRY, seed=3)
        if trial == -1:  # ILC cycle 0, the only assembly run here: its sensor dies half-way into it
            robot.dead_from = 6.0
        return robot

    summary = summary_of(run_experiment(policy, factory, trials=0, ilc_cycles=0))
    json.dumps(summary, allow_nan=False)
    for key in ("assembly_force_mean_before_ilc", "assembly_force_mean_after_ilc"):
        rows = summary[key]
        assert len(rows) == policy.path_length * 200  # type: ignore[arg-type]
        unmeasured = [all(v is None for v in row) for row in rows]  # type: ignore[union-attr]
        # the grid runs from the assembled state out, the assembly from the other end: it stopped once,
        # so the bins it measured are the last ones, those nearest the assembled state the unmeasured
        assert all(v is not None for v in rows[-1])  # type: ignore[index]
        assert unmeasured[0], key
        assert unmeasured == sorted(unmeasured, reverse=True), key
        assert 0 < sum(unmeasured) < len(rows)  # type: ignore[arg-type]
    figure = plot_assembly_forces(summary)
    assert figure.axes


def test_continuing_an_ilc_leaves_the_given_correction_as_it_was(policy: AssemblyPolicy) -> None:
    """The cycles learn on a copy: the correction given (an earlier experiment's, or a skill's) kept its
    offsets and its count of cycles; learned on in place, an earlier experiment's record changed."""
    from takeapart.assembly.ilc import ForceILC

    given = ForceILC.zeros(policy.path_length)
    world = shifted(GEOMETRY, dx=0.0005)
    factory = lambda trial: PointMassRobot(world, seed=10)  # noqa: E731
    experiment = run_experiment(policy, factory, trials=0, ilc_cycles=1, ilc=given)
    assert experiment.ilc is not given
    assert experiment.ilc.cycles == 1
    assert any(e.position.any() for e in experiment.ilc.edges)  # it learned
    assert given.cycles == 0
    assert not any(e.position.any() or e.rotation.any() for e in given.edges)


@pytest.mark.parametrize("jobs", [0, -1, 1.5, True])
def test_run_experiment_refuses_bad_jobs(policy: AssemblyPolicy, jobs: object) -> None:
    with pytest.raises(InputError, match=r"^jobs = .*: expected an integer >= 1$"):
        run_experiment(policy, lambda t: PointMassRobot(GEOMETRY), trials=1, ilc_cycles=0, jobs=jobs)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("counts", "message"),
    [
        ({"trials": 1, "ilc_cycles": -1}, "ilc_cycles = -1: expected an integer >= 0"),  # an IndexError
        ({"trials": 1, "ilc_cycles": 1.5}, "ilc_cycles = 1.5: expected an integer >= 0"),
        ({"trials": -2, "ilc_cycles": 0}, "trials = -2: expected an integer >= 0"),  # ran as 0 trials
        ({"trials": 2.0, "ilc_cycles": 0}, "trials = 2.0: expected an integer >= 0"),
        ({"trials": True, "ilc_cycles": 0}, "trials = True: expected an integer >= 0"),
    ],
)
def test_run_experiment_refuses_bad_counts(policy: AssemblyPolicy, counts: dict, message: str) -> None:  # type: ignore[type-arg]
    made: list[int] = []

    def factory(trial: int) -> PointMassRobot:
        made.append(trial)
        return PointMassRobot(GEOMETRY)

    with pytest.raises(InputError, match=f"^{re.escape(message)}$"):
        run_experiment(policy, factory, **counts)
    assert made == []  # refused before any robot moved


def test_policy_refuses_a_path_that_is_not_a_disassembly(
    learned: tuple[list[RecordedEdge], ExplorerConfig],
) -> None:
    edges, config = learned
    with pytest.raises(InputError, match="empty"):
        assembly_policy([], config)
    first = edges[0]
    assert first.arrival_kind is not StateKind.TARGET
    with pytest.raises(InputError, match="not the target"):
        assembly_policy([first], config)


def test_scalar_ilc_rotation_equals_the_quaternion_helpers() -> None:
    from takeapart.assembly.executor import _turned
    from takeapart.primitives.quaternion import quat_exp, quat_mul

    rng = np.random.default_rng(0)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        d = rng.normal(size=3) * 0.05
        assert np.allclose(_turned(q, d), quat_mul(quat_exp(0.5 * d), q), atol=1e-12)
    q = np.array([1.0, 0.0, 0.0, 0.0])
    assert _turned(q, np.zeros(3)) is q


def test_each_trial_keeps_its_force_trace_and_the_disturbance_it_met(policy: AssemblyPolicy) -> None:
    """The trace behind ``exceptions.png``: every 20 ms the largest force since the last row, so the
    trial's peak is in it; the disturbance is called as each trial's assembly starts, with the nominal
    duration, and what it returns is in the summary."""
    world = shifted(GEOMETRY, dx=0.0005)  # pressed against the channel: real contact forces
    calls: list[tuple[int, float]] = []

    def disturbance(robot: object, trial: int, duration: float) -> dict[str, object]:
        calls.append((trial, duration))
        return {"kind": "push", "start_s": 0.5 * trial, "duration_s": 0.4, "force_N": [0.0, 0.0, 0.0]}

    experiment = run_experiment(
        policy,
        lambda trial: PointMassRobot(world, seed=30 + trial),
        trials=3,
        ilc_cycles=0,
        disturbance=disturbance,  # type: ignore[arg-type]
    )
    nominal = sum(e.reverse.tau for e in policy.edges)
    assert policy.duration == pytest.approx(nominal)
    assert calls == [(0, nominal), (1, nominal), (2, nominal)]  # trials only, not the ILC cycle
    summary = summary_of(experiment)
    assert [d["start_s"] for d in summary["disturbances"]] == [0.0, 0.5, 1.0]  # type: ignore[index,union-attr]
    assert summary["force_trace_period_s"] == TRACE_PERIOD
    traces = summary["force_traces"]
    assert len(traces) == 3  # type: ignore[arg-type]
    for trial, trace in zip(experiment.trials, traces, strict=True):  # type: ignore[call-overload]
        assert trial.assembly is not None
        rows = np.array(trace)
        steps = np.diff(rows[:, 0])
        np.testing.assert_allclose(steps[:-1], TRACE_PERIOD, atol=2e-6)
        assert 0.0 < steps[-1] <= TRACE_PERIOD + 1e-6  # the last, partial window is kept too
        assert rows[-1, 0] == pytest.approx(trial.assembly.duration, abs=1e-6)
        assert rows[:, 1].max() == pytest.approx(trial.assembly.peak_force, abs=1e-3)
        assert rows[:, 1].max() > 0.5  # a trace of real contact, not of zeros
    figure = plot_exceptions({**summary, "force_limit_N": ExecutionConfig().force_limit})  # as assemble adds
    assert len(figure.axes) == 3
    assert [ax.get_title(loc="left") for ax in figure.axes] == [
        f"trial {i}: assembled" if ok else f"trial {i}: FAILED"
        for i, ok in enumerate(summary["success"])  # type: ignore[arg-type]
    ]


@pytest.fixture(scope="module")
def home_policy(learner: HierarchicalLearner) -> AssemblyPolicy:  # type: ignore[type-arg]
    """The policy with the start state's directions, as a skill gives it (:meth:`Skill.assembly_policy`)."""
    path = learner.greedy_path()
    assert path is not None
    edges = [learner.graph.states[s].actions[a].edge for s, a in path]
    home = [a.direction for a in learner.graph.states[0].actions if a.direction is not None]
    return assembly_policy(edges, learner.lower.config, home=home)


def test_a_part_home_in_a_turned_casing_is_recognised_by_probing(home_policy: AssemblyPolicy) -> None:
    """A casing turned 3° (as far as the point mass's narrow channel lets the part in): the part locks
    home against the turned end stop, 1.25° beyond the pose learned (the rest is the slot's play), so a
    pose check of 0.5° fails; probed there it allows what the assembled state allowed, and the assembly
    succeeds. Without the probe (or without the directions) the pose check decides. (Every assembly
    here starts at the disassembled pose: they began with the part home, slammed 93 N by the first set
    point, until assemble refused that.)"""
    (only,) = home_policy.home  # the bayonet's start: only the turn towards the junction
    assert describe_direction(only, home_policy.search) == "+rz"
    turned = shifted(GEOMETRY, drz_deg=3.0)
    tight = ExecutionConfig(angle_tolerance_deg=0.5)
    robot = _at_the_disassembled_pose(turned, home_policy)
    result = assemble(robot, home_policy, tight)
    assert result.goal_error[1] > 1.0
    assert result.success, result.reason
    assert result.recognised == "recognised home by probing: it allows +rz, as the assembled state"
    # The probing is part of the assembly: its wrench counts in the peaks, as its time in the duration
    # (the probes' torque, 0.28 N·m, passes the motion's 0.21).
    assert (result.peak_force, result.peak_torque) == (robot.most_force, robot.most_torque)
    unchecked = dataclasses.replace(tight, recognise_home=False)
    for policy, config in ((home_policy, unchecked), (dataclasses.replace(home_policy, home=()), tight)):
        judged = assemble(_at_the_disassembled_pose(turned, policy), policy, config)
        assert not judged.success
        assert judged.reason.startswith("ended ")
        assert judged.recognised == ""
        assert result.duration > judged.duration + 0.5  # the probing's time is counted
    nominal = assemble(_at_the_disassembled_pose(GEOMETRY, home_policy), home_policy, tight)
    assert nominal.success
    assert nominal.recognised == ""  # the pose check passed: nothing probed


def test_a_part_that_is_not_home_is_not_recognised(home_policy: AssemblyPolicy) -> None:
    """Turned 8° into the lock's groove the part can turn both ways: not the assembled state, though
    within its place tolerance (10°). At the junction, 30° on, it is not probed at all."""
    config = ExecutionConfig()
    mid = PointMassRobot(dataclasses.replace(GEOMETRY, start_angle=math.radians(8.0)))
    home, note, seconds = recognise_home(mid, home_policy, config)
    assert seconds > 0.5  # eight probes and their returns
    assert not home
    found, allowed = note.removeprefix("probing found ").split(" where the assembled state allows ")
    assert (sorted(found.split(", ")), allowed) == (["+rz", "-rz"], "+rz")
    far = PointMassRobot(dataclasses.replace(GEOMETRY, start_angle=math.radians(30.0)))
    home, note, seconds = recognise_home(far, home_policy, config)
    assert seconds == 0.0
    assert not home
    assert note.startswith(
        "not probed: 0.2 mm and 30.1° from the assembled state (place tolerance 10.5 mm, 10°)"
    )
    home, note, _ = recognise_home(PointMassRobot(GEOMETRY), home_policy, config)
    assert home, note
    corridor = dataclasses.replace(home_policy, home=((0.0, 1.0), (0.0, -1.0)))
    outcome = recognise_home(mid, corridor, config)  # it allows both ways: it would "match"
    assert outcome == (False, "not probed: the assembled state has two ways, as any point of a corridor", 0.0)


def test_a_part_whose_sensor_reads_no_number_is_not_probed(home_policy: AssemblyPolicy) -> None:
    """Home, but the force sensor reads NaN (a broken cable): the probe cannot see its safety limits, so
    it does not push, and the note says why (it said the probing exceeded the safety limits)."""
    robot = _DeadSensorAfter(GEOMETRY)
    robot.dead_from = 0.0
    outcome = recognise_home(robot, home_policy, ExecutionConfig())
    assert outcome == (False, "not probed: the measured wrench is no finite number", 0.0)


class _ScriptedRobot:
    """A robot that is where its set point is and feels a wrench scripted in time: the executor's rules
    alone, without contact dynamics."""

    dt = 1e-3

    def __init__(self, force_at: object) -> None:
        self.force_at = force_at
        self.time = 0.0
        self.position = np.zeros(3)
        self.quaternion = np.array([1.0, 0.0, 0.0, 0.0])
        self.force = np.zeros(3)
        self.held: list[bool] = []  # per step: the set point as the step before (a hold)

    def reset(self, tcp_pose: Pose | None = None):  # type: ignore[no-untyped-def]
        self.time = 0.0
        return self.state()

    def state(self):  # type: ignore[no-untyped-def]
        from takeapart.control.robot import RobotState

        zero = np.zeros(3)
        p, q = self.position.copy(), self.quaternion.copy()
        return RobotState(self.time, p, q, zero, zero, self.force, zero)

    def command(self, cmd) -> None:  # type: ignore[no-untyped-def]
        self.held.append(bool(np.array_equal(cmd.position, self.position)))
        self.position, self.quaternion = np.array(cmd.position), np.array(cmd.quaternion)

    def step(self):  # type: ignore[no-untyped-def]
        self.time += self.dt
        self.force = np.array([self.force_at(self.time), 0.0, 0.0])  # type: ignore[operator]
        return self.state()


def _line_policy(duration: float = 2.0, samples: int = 200) -> AssemblyPolicy:
    """One edge: 50 mm straight up over ``duration`` s (disassembly), zero reference wrench."""
    from takeapart.assembly.policy import AssemblyEdge
    from takeapart.primitives.dmp import CartesianDMP

    t = np.linspace(0.0, duration, 2001)
    p = np.zeros((t.size, 3))
    p[:, 2] = 0.05 * (0.5 - 0.5 * np.cos(np.pi * t / duration))
    forward = CartesianDMP.fit(t, p, np.tile([1.0, 0.0, 0.0, 0.0], (t.size, 1)))
    frames = np.tile(np.eye(3), (samples, 1, 1))
    edge = AssemblyEdge(
        0,
        forward,
        forward.reversed(),
        frames,
        frames.copy(),
        np.tile([2000.0, 200.0, 200.0, 10.0, 1.0, 1.0], (samples, 1)),
        np.zeros((samples, 6)),
        Pose.of(forward.start_position, forward.start_quaternion),
        Pose.of(forward.goal_position, forward.goal_quaternion),
    )
    return AssemblyPolicy((edge,), edge.arrival, edge.origin, ("z",), ExplorerConfig())


def test_a_wrench_still_at_the_limit_after_a_back_off_is_never_retried_into() -> None:
    # Someone leans 60 N on the part from t = 1 s on: the back-off at the limit cannot move away from
    # it. A retry into it once backed off again at its first step, three times in 1.5 s. Now the robot
    # backs off on while the wrench stays past the limit, and the edge's time budget ends it.
    config = ExecutionConfig(recognise_home=False)
    robot = _ScriptedRobot(lambda t: 0.0 if t < 1.0 else min(60.0, 200.0 * (t - 1.0)))
    robot.position = np.asarray(_line_policy().start.position, dtype=float)
    result = assemble(robot, _line_policy(), config)  # type: ignore[arg-type]
    assert not result.success
    assert "still at the safety limit while backing off" in result.reason
    assert [e.kind for e in result.events if e.kind != "slowdown"] == ["backoff", "timeout"]


def test_a_slow_down_is_counted_once_while_noise_dithers_about_its_threshold() -> None:
    # A deviation that puts the law's ν about slowdown_nu (0.8) with ±0.6 N of 20 Hz chatter, twice,
    # apart: two slow-downs. Counted at every downward crossing (no hysteresis, as before 2026-12-18,
    # and as slowdown_release_nu = slowdown_nu still gives), the chatter made 18 of them.
    def force(t: float) -> float:
        if not (0.3 <= t < 0.9 or 1.4 <= t < 1.8):
            return 0.0
        return 3.25 + (0.6 if math.sin(2.0 * math.pi * 20.0 * t) > 0.0 else -0.6)

    counts = []
    for release in (None, 0.8):
        config = ExecutionConfig(recognise_home=False)
        if release is not None:
            config = dataclasses.replace(config, slowdown_release_nu=release)
        robot = _ScriptedRobot(force)
        robot.position = np.asarray(_line_policy().start.position, dtype=float)
        result = assemble(robot, _line_policy(), config)  # type: ignore[arg-type]
        assert result.success, result.reason
        assert {e.kind for e in result.events} == {"slowdown"}
        counts.append([round(e.time, 1) for e in result.events])
    once, chatter = counts
    assert once == [0.4, 1.5]  # each as the deviation set in (+ the law's low-pass)
    assert len(chatter) > 10


class _ScriptedTorque(_ScriptedRobot):
    """The scripted robot feeling its scripted wrench as a torque about x (and no force)."""

    def state(self):  # type: ignore[no-untyped-def]
        st = super().state()
        return dataclasses.replace(st, force=np.zeros(3), torque=self.force)


def test_a_torque_deviation_slows_the_motion_down_as_a_force_does() -> None:
    # The law counts a torque deviation through F_tol / M_tol (2 N / 0.15 N·m): 0.45 N·m for 0.5 s, 0.3
    # past M_tol, weighs as 4 N past F_tol, and ν falls to 1 / (1 + 0.2 · 4) = 0.56: one slow-down, and
    # the edge takes longer. No force is measured, so without the torque term nothing would slow it.
    config = ExecutionConfig(recognise_home=False)
    policy = _line_policy()
    robot = _ScriptedTorque(lambda t: 0.45 if 0.5 <= t < 1.0 else 0.0)
    robot.position = np.asarray(policy.start.position, dtype=float)
    result = assemble(robot, policy, config)  # type: ignore[arg-type]
    assert result.success, result.reason
    assert result.peak_force == 0.0
    assert [e.kind for e in result.events] == ["slowdown"]
    nominal = policy.edges[0].reverse.tau + config.settle_time
    assert result.duration > nominal + 0.15  # half a second at ν ≈ 0.56


@pytest.mark.parametrize("monitor", [True, False])
def test_a_wrench_that_is_no_number_stops_the_edge(monitor: bool) -> None:
    # A force sensor that reads NaN from 0.5 s on (a broken cable, on a real arm): NaN > limit is False,
    # so it passed the safety limit, and the slow-down law turned it into ν = NaN, which the DMP
    # refused with a message about dt and nu. Now the edge stops at once and says why.
    from takeapart.assembly.executor import disassemble

    robot = _ScriptedRobot(lambda t: 0.0 if t < 0.5 else math.nan)
    robot.position = np.asarray(_line_policy().start.position, dtype=float)
    config = ExecutionConfig(recognise_home=False)
    if monitor:
        result = assemble(robot, _line_policy(), config)  # type: ignore[arg-type]
    else:
        robot.position = np.asarray(_line_policy().edges[0].origin.position, dtype=float)
        result = disassemble(robot, _line_policy(), config)  # type: ignore[arg-type]
    assert not result.success
    assert result.reason == "edge 0: stopped: the measured wrench is no finite number"
    assert [e.kind for e in result.events] == ["giveup"]
    assert robot.time == pytest.approx(0.501 + config.settle_time, abs=2e-3)  # the first NaN step, a hold


def test_a_replay_is_not_monitored_but_stops_at_the_safety_limit() -> None:
    # A disassembly replay has no slow-down, back-off or retry, but the safety limits hold on it too: a
    # push of 60 N (limit 40 N) from 0.5 s on stops the edge at once, the first step past the limit.
    from takeapart.assembly.executor import disassemble

    robot = _ScriptedRobot(lambda t: 0.0 if t < 0.5 else 60.0)
    robot.position = np.asarray(_line_policy().edges[0].origin.position, dtype=float)
    config = ExecutionConfig(recognise_home=False)
    result = disassemble(robot, _line_policy(), config)  # type: ignore[arg-type]
    assert not result.success
    assert result.reason == "edge 0: stopped at the safety limit (60.0 N, 0.00 N·m)"
    assert [e.kind for e in result.events] == ["giveup"]
    assert robot.time == pytest.approx(0.501 + config.settle_time, abs=2e-3)  # the first step past, a hold


@pytest.mark.parametrize("length", [0.4, 0.6, 0.8])
def test_a_push_that_outlasts_the_back_off_is_waited_out(length: float) -> None:
    # 60 N for `length` s from t = 1 s: past the limit when the 0.5 s back-off ends (0.6, 0.8 s). A
    # review found that giving up there failed pushes the old retries had outlasted; backing off on
    # until the push is gone, the retry assembles.
    config = ExecutionConfig(recognise_home=False)
    robot = _ScriptedRobot(lambda t: 60.0 if 1.0 <= t < 1.0 + length else 0.0)
    robot.position = np.asarray(_line_policy().start.position, dtype=float)
    result = assemble(robot, _line_policy(), config)  # type: ignore[arg-type]
    assert result.success, result.reason
    retries = [e for e in result.events if e.kind == "retry"]
    assert retries
    assert all(e.force <= config.force_limit for e in retries)  # none into the limit


def test_a_back_off_adds_its_time_to_the_edge_s_budget() -> None:
    # A push that rises while the motion is slowed backs the edge off for 0.5 s; the retry, slower, ends
    # at 4.3 s, past the budget of 1.9 x the 2 s edge + the 0.3 s hold (4.1 s) but within it + the
    # back-off's 0.5 s: the edge is given the time its back-off took, not failed as a timeout.
    config = ExecutionConfig(recognise_home=False, time_factor=1.9)
    policy = _line_policy()
    robot = _ScriptedRobot(lambda t: 150.0 * (t - 1.0) if 1.0 <= t < 1.2 else 0.0)
    robot.position = np.asarray(policy.start.position, dtype=float)
    result = assemble(robot, policy, config)  # type: ignore[arg-type]
    assert result.success, result.reason
    assert [e.kind for e in result.events] == ["slowdown", "backoff", "retry"]
    budget = config.time_factor * policy.edges[0].reverse.tau + config.settle_time
    assert budget < result.duration < budget + config.backoff_time


def test_a_time_factor_below_1_is_refused() -> None:
    # Below 1 the budget (time_factor × the recorded duration + the hold) is shorter than the edge at
    # full speed: 0.99 timed out the nominal assembly of the line ("did not finish within 2.3 s").
    for factor in (0.99, 0.5, 1e-9):
        with pytest.raises(ValueError, match=rf"^time_factor = {factor}: expected at least 1 \(below, every"):
            ExecutionConfig(time_factor=factor)
    policy = _line_policy()
    robot = _ScriptedRobot(lambda t: 0.0)
    robot.position = np.asarray(policy.start.position, dtype=float)
    result = assemble(robot, policy, ExecutionConfig(recognise_home=False, time_factor=1.0))  # type: ignore[arg-type]
    assert result.success, result.reason  # at 1, an unslowed edge finishes


def test_a_retry_holds_the_edge_s_end_for_the_whole_settle_time() -> None:
    # A push that rises below the limit while the robot holds the edge's end backs it off; the retry
    # reaches the end again and must hold it for settle_time, not what was left of it (0.14 s of 0.3).
    config = ExecutionConfig(recognise_home=False)
    policy = _line_policy()
    robot = _ScriptedRobot(lambda t: 38.0 * (t - 2.02) / 0.23 if 2.02 <= t < 2.25 else 0.0)
    robot.position = np.asarray(policy.start.position, dtype=float)
    result = assemble(robot, policy, config)  # type: ignore[arg-type]
    assert result.success, result.reason
    kinds = [e.kind for e in result.events]
    assert "backoff" in kinds
    assert "retry" in kinds
    hold = list(itertools.takewhile(bool, reversed(robot.held)))
    assert len(hold) >= round(config.settle_time / robot.dt) - 1, len(hold)


def test_policy_refuses_a_phase_grid_of_fewer_than_two_samples_or_not_whole(
    learned: tuple[list[RecordedEdge], ExplorerConfig],
) -> None:
    edges, config = learned
    for samples in (0, 1, -5, 2.5, True, "200", 10_001):
        with pytest.raises(InputError, match=f"samples = {samples!r}: expected an integer from 2 to 10000"):
            assembly_policy(edges, config, samples=samples)  # type: ignore[arg-type]
    assert assembly_policy(edges, config, samples=2).edges[0].samples == 2


def test_policy_refuses_a_free_space_stretch_that_is_no_length_or_angle(
    learned: tuple[list[RecordedEdge], ExplorerConfig],
) -> None:
    # negative or NaN, no grid point was within it: the approach stayed compliant, silently
    edges, config = learned
    for name, bad in (("free_length", -0.01), ("free_length", math.nan), ("free_angle_deg", -2.0)):
        with pytest.raises(InputError, match=rf"^{name} = {bad!r}: expected a finite number ≥ 0$"):
            assembly_policy(edges, config, **{name: bad})  # type: ignore[arg-type]
    assert assembly_policy(edges, config, free_length=0.01, free_angle_deg=0).path_length == len(edges)


def test_assemble_refuses_corrections_that_do_not_fit_the_policy(policy: AssemblyPolicy) -> None:
    """Checked before the robot moves: an empty list was an IndexError, a wrong shape a broadcast error."""
    n = policy.edges[0].samples
    good = [EdgeCorrection(np.zeros((n, 3)), np.zeros((n, 3))) for _ in range(policy.path_length)]
    short = EdgeCorrection(np.zeros((n - 1, 3)), np.zeros((n - 1, 3)))
    flat = EdgeCorrection(np.zeros((n, 3)), np.zeros(3))
    nan = EdgeCorrection(np.full((n, 3), np.nan), np.zeros((n, 3)))
    for corrections, message in (
        ([], rf"corrections: 0 given, expected one per edge of the policy \({policy.path_length}\)"),
        ([*good, good[0]], f"corrections: {policy.path_length + 1} given"),
        ([short, *good[1:]], rf"corrections\[0\].position: shape \[{n - 1}, 3\], expected \[{n}, 3\]"),
        ([*good[:-1], flat], rf"corrections\[{policy.path_length - 1}\].rotation: shape \[3\]"),
        ([nan, *good[1:]], r"corrections\[0\].position: expected finite numbers"),
        ([np.zeros((n, 3)), *good[1:]], r"corrections\[0\]: expected an EdgeCorrection"),
    ):
        robot = PointMassRobot(GEOMETRY, seed=3)
        with pytest.raises(InputError, match=message):
            assemble(robot, policy, corrections=corrections)  # type: ignore[arg-type]
