"""The compliant explorer (Sec. III) on the point-mass robot: no MuJoCo, real contact dynamics."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from takeapart.control.compliance import edge_compliance
from takeapart.control.edges import RecordedEdge
from takeapart.control.explorer import (
    CompliantExplorer,
    ExplorerConfig,
    SafetyLimitError,
    describe_direction,
    filter_tangent,
    probe_directions,
    subspace_frame,
)
from takeapart.control.robot import ImpedanceCommand
from takeapart.errors import InputError
from takeapart.geometry import Pose
from takeapart.learning.hierarchical import HierarchicalLearner, LearningConfig
from takeapart.learning.protocol import StateKind, Transition
from takeapart.worlds.pointmass import Box, ConstraintGeometry, PointMassRobot, bulb_slot, grid_maze

MAZE_CONFIG = ExplorerConfig(
    move_threshold=0.004,
    probe_stiffness=250.0,
    test_spacing=0.0015,
    approach_distance=0.0015,
    depart_distance=0.008,
    place_tolerance=0.01,
    follow_speed=0.03,
    edge_time_limit=120.0,
)
"""Corridors 3 mm wider than the pin: δ must exceed the play across a corridor (method.md §4)."""


def _angle(pose) -> float:
    q = pose.quaternion
    return math.degrees(2.0 * math.atan2(q[3], q[0]))


def _dominant(direction, search) -> str:
    """The searched DOF a direction mostly moves in, with its sign (e.g. "+z")."""
    i = int(np.argmax(np.abs(direction)))
    assert abs(direction[i]) > 0.8, direction
    return f"{'+' if direction[i] > 0 else '-'}{search[i]}"


def _bulb(lock: float = 30.0, seed: int = 0, **geometry) -> CompliantExplorer:
    robot = PointMassRobot(bulb_slot(lock_angle_deg=lock, **geometry))
    return CompliantExplorer(robot, ("z", "rz"), ExplorerConfig(), np.random.default_rng(seed))


@pytest.fixture(scope="module")
def bulb_walk():
    """start → decision → penalty → back → decision → target, recorded once for several tests."""
    ex = _bulb()
    start = ex.reset()
    to_decision = ex.explore(start.place, start.directions[0])
    decision = to_decision.arrival
    names = {_dominant(d, ex.search): d for d in decision.directions}
    to_penalty = ex.explore(decision.place, names["+rz"])
    back = ex.back(to_penalty.edge)
    to_target = ex.explore(decision.place, names["+z"])
    return ex, start, to_decision, to_penalty, back, to_target


def test_bulb_start_has_one_way_on(bulb_walk) -> None:
    _, start, *_ = bulb_walk
    assert start.kind is StateKind.START
    assert len(start.directions) == 1
    assert start.directions[0][1] > 0.98  # +rz (the search is (z, rz))


def test_bulb_decision_at_the_junction(bulb_walk) -> None:
    _, _, to_decision, *_ = bulb_walk
    assert to_decision.ok
    obs = to_decision.arrival
    assert obs.kind is StateKind.DECISION
    assert 29.0 < _angle(obs.place) < 32.5  # the channel is 30° ± 1.4°
    # The two ways on, and the way back to the start (an action too, as on the grid).
    assert sorted(_dominant(d, ("z", "rz")) for d in obs.directions) == ["+rz", "+z", "-rz"]
    assert _dominant(obs.directions[-1], ("z", "rz")) == "-rz"
    assert obs.way_back is obs.directions[-1]  # reported as the way back (not optimistic about it)
    assert to_decision.edge is not None
    assert to_decision.edge.bends == 0


def test_bulb_dead_end_is_a_penalty_and_back_returns(bulb_walk) -> None:
    ex, _, to_decision, to_penalty, back, _ = bulb_walk
    assert to_penalty.ok
    assert to_penalty.arrival.kind is StateKind.PENALTY
    assert to_penalty.arrival.directions == ()
    assert 48.0 < _angle(to_penalty.arrival.place) < 52.0
    assert back.ok
    assert ex.same_place(back.arrival.place, to_decision.arrival.place)
    assert back.arrival.kind is StateKind.DECISION


def test_bulb_target_is_out_of_the_casing(bulb_walk) -> None:
    ex, *_, to_target = bulb_walk
    assert to_target.ok
    assert to_target.arrival.kind is StateKind.TARGET
    assert to_target.arrival.place.position[2] > 0.013
    assert ex.peak_force < 40.0
    assert ex.peak_torque < 3.0


def test_edges_carry_primitives_that_reproduce_the_path(bulb_walk) -> None:
    """Sec. III: the edge is a DMP plus RBFs of t_p, t_o, force, torque on the DMP's phase."""
    _, _, to_decision, _, _, to_target = bulb_walk
    for tr in (to_decision, to_target):
        edge = tr.edge
        assert set(edge.signals) == {"t_p", "t_o", "force", "torque"}
        roll = edge.dmp.rollout(0.01)
        np.testing.assert_allclose(roll.positions[-1], edge.arrival.position, atol=1e-3)
        assert edge.signals["force"].dim == 3
    t_o = to_decision.edge.signals["t_o"].signal(0.5)
    assert t_o[2] > 0.8  # the first edge turns about z
    t_p = to_target.edge.signals["t_p"].signal(0.5)
    assert t_p[2] > 0.8  # the last edge lifts along z


def test_execute_replays_the_primitive_not_the_search(bulb_walk) -> None:
    ex, _, to_decision, _, _, to_target = bulb_walk
    ex.reset()
    first = ex.execute(to_decision.edge)
    assert first.ok
    assert first.edge is to_decision.edge
    assert ex.same_place(ex._place(), to_decision.edge.arrival)
    # Replaying is much quicker than exploring (no probes, no test pulses).
    assert first.duration < 0.6 * to_decision.duration
    second = ex.execute(to_target.edge)
    assert second.ok
    assert second.arrival.kind is StateKind.TARGET


def test_an_execution_that_ends_turned_away_says_by_how_many_degrees(bulb_walk) -> None:
    """A replay that ends at the recorded position but not at its orientation fails, and the reason
    gives the angle: it said only "0.1 mm from the recorded end (tolerance 10.5 mm)", which is within."""
    ex, _, to_decision, *_ = bulb_walk
    edge = to_decision.edge
    turned = math.radians(_angle(edge.arrival) + 15.0)
    elsewhere = dataclasses.replace(
        edge, arrival=Pose(edge.arrival.position, (math.cos(turned / 2), 0.0, 0.0, math.sin(turned / 2)))
    )
    ex.reset()
    tr = ex.execute(elsewhere)
    assert not tr.ok
    degrees = float(tr.reason.split(" mm and ")[1].split("°")[0])
    assert 14.0 < degrees < 16.0, tr.reason
    assert "10°" in tr.reason  # the angular tolerance it exceeded
    ex.reset()


def test_learner_over_the_explorer_finds_the_bulb_graph() -> None:
    """Algorithm 1 on the T-slot: at most the four states of Fig. 5, greedy path start → decision → target."""
    ex = _bulb(seed=1)
    learner = HierarchicalLearner(ex, LearningConfig(max_actions=30), np.random.default_rng(1))
    stats = learner.learn(4)
    kinds = [s.kind for s in learner.graph.states]
    assert kinds.count(StateKind.START) == 1
    assert kinds.count(StateKind.DECISION) == 1
    assert kinds.count(StateKind.TARGET) == 1
    assert kinds.count(StateKind.PENALTY) <= 1
    assert len(learner.greedy_path()) == 2
    assert all(st.reached_target for st in stats)
    assert stats[-1].actions == 2
    assert (ex.resets, ex.retraced_returns) == (4, 0)  # the default: the robot's reset every roll-out


def test_mirrored_lock_is_found_turning_the_other_way() -> None:
    """Without a dead end the junction is a bend (the channel up is the only way on, not a decision):
    one edge from the start turns the other way, bends up the channel and ends out of the casing."""
    ex = _bulb(lock=-30.0, dead_end_deg=0.0)
    start = ex.reset()
    assert start.directions[0][1] < -0.98
    tr = ex.explore(start.place, start.directions[0])
    assert tr.ok, tr.reason
    assert tr.arrival.kind is StateKind.TARGET
    assert tr.edge.bends == 1
    assert tr.arrival.place.position[2] > 0.013
    assert -32.5 < _angle(tr.arrival.place) < -28.0


def test_search_that_cannot_free_the_part_finds_no_way() -> None:
    robot = PointMassRobot(bulb_slot())
    ex = CompliantExplorer(robot, ("x", "y"), ExplorerConfig(), np.random.default_rng(0))
    assert ex.reset().directions == ()


def test_exploring_a_blocked_direction_fails_at_once_where_it_started() -> None:
    """At the bulb's start only +rz is free: pushed down onto the casing's floor (−z) or turned against
    the slot's wall (−rz) the part does not move, and the explorer says so (no edge, no state found
    by probing where it stood; each a fraction of the time of a real edge)."""
    ex = _bulb()
    start = ex.reset()
    for direction, name in (((-1.0, 0.0), "-z"), ((0.0, -1.0), "-rz")):
        tr = ex.explore(start.place, direction)
        assert not tr.ok
        assert tr.reason == f"direction {name} is blocked"
        assert tr.edge is None
        assert tr.arrival.kind is StateKind.START
        assert tr.duration < 2.0
        assert ex.same_place(ex._place(), start.place)


def test_time_budget_fails_the_edge_and_returns_to_the_origin() -> None:
    robot = PointMassRobot(bulb_slot())
    cfg = ExplorerConfig(edge_time_limit=0.8)
    ex = CompliantExplorer(robot, ("z", "rz"), cfg, np.random.default_rng(0))
    start = ex.reset()
    tr = ex.explore(start.place, start.directions[0])
    assert not tr.ok
    assert tr.edge is None
    assert "time budget" in tr.reason
    assert tr.arrival.kind is StateKind.START
    assert ex.same_place(ex._place(), start.place)
    assert abs(_angle(ex._place())) < 2.0


def test_a_probe_that_reaches_the_safety_limit_finds_that_way_blocked() -> None:
    """With a 0.35 N·m limit the probes against the slot's walls (0.3 N·m pulses, ~0.7 N·m on impact)
    reach it, pushing or springing back: each is a blocked direction, at the start and at the junction
    alike; neither the reset nor the edge fails (the private abort escaped both)."""
    robot = PointMassRobot(bulb_slot())
    ex = CompliantExplorer(robot, ("z", "rz"), ExplorerConfig(), np.random.default_rng(0), torque_limit=0.35)
    start = ex.reset()
    assert ex.peak_torque > 0.35  # the limit was reached
    assert [_dominant(d, ex.search) for d in start.directions] == ["+rz"]
    ex.peak_torque = 0.0
    tr = ex.explore(start.place, start.directions[0])
    assert ex.peak_torque > 0.35  # reached again, by the probes at the junction
    assert tr.ok, tr.reason
    assert tr.arrival.kind is StateKind.DECISION
    assert sorted(_dominant(d, ex.search) for d in tr.arrival.directions) == ["+rz", "+z", "-rz"]


def test_a_start_beyond_the_safety_limit_fails_the_reset_clearly() -> None:
    """Held at a start 1 mm inside a wall (~50 N of contact): no edge to fail, so reset says so."""
    geometry = dataclasses.replace(bulb_slot(), start_position=(0.0, 0.0, -1.3e-3))
    ex = CompliantExplorer(PointMassRobot(geometry), ("z", "rz"), ExplorerConfig(), np.random.default_rng(0))
    with pytest.raises(SafetyLimitError, match=r"reset: .*at the start.*safety limit 40 N"):
        ex.reset()


def test_an_edge_its_primitive_cannot_encode_fails_and_returns() -> None:
    """A slot that turns +100°, rises, and turns back to a dead end at −90°: the edge's orientation
    passes 190° from its end, which the orientation DMP refuses. The edge fails with that reason and
    the part is retraced to the start (the fit's error escaped explore, the part left at the dead end)."""
    r, c, h = 0.025, 3e-4, 0.013

    def arc(deg: float) -> float:
        return r * math.radians(deg)

    geometry = ConstraintGeometry(
        (
            Box((-c, -c, -c, arc(-1.5)), (c, c, c, arc(101.4))),
            Box((-c, -c, -c, arc(98.6)), (c, c, h + c, arc(101.4))),
            Box((-c, -c, h - c, arc(-90.0)), (c, c, h + c, arc(101.4))),
        ),
        (0.0, 0.0, 0.0),
        0.0,
        r,
    )
    cfg = ExplorerConfig(test_spacing_deg=9.0, edge_time_limit=120.0)
    ex = CompliantExplorer(PointMassRobot(geometry), ("z", "rz"), cfg, np.random.default_rng(0))
    start = ex.reset()
    tr = ex.explore(start.place, start.directions[0])
    assert not tr.ok
    assert tr.edge is None
    assert "cannot be encoded" in tr.reason
    assert "180°" in tr.reason
    assert tr.arrival is start
    assert ex.same_place(ex._place(), start.place)
    assert abs(_angle(ex._place())) < 2.0


def test_the_time_budget_counts_the_probes_at_the_arrival() -> None:
    """An edge that takes T to its decision, probes and confirmation included, fails under a budget
    just short of T (the budget was checked only while following, so it passed up to ~1.5 s late)."""

    def first_edge(budget: float):
        cfg = ExplorerConfig(edge_time_limit=budget)
        ex = CompliantExplorer(PointMassRobot(bulb_slot()), ("z", "rz"), cfg, np.random.default_rng(0))
        start = ex.reset()
        return ex, start, ex.explore(start.place, start.directions[0])

    _, _, full = first_edge(60.0)
    assert full.ok
    assert full.arrival.kind is StateKind.DECISION
    ex, start, short = first_edge(full.duration - 0.05)  # after the last follow, during the probes
    assert not short.ok
    assert "time budget" in short.reason
    assert ex.same_place(ex._place(), start.place)


def _channel(height: float, exit_open: bool) -> ConstraintGeometry:
    """A vertical channel with 0.3 mm of play (the part held centred: no contact in it), open above
    ``height`` into free space or closed there."""
    c = 3e-4
    channel = Box((-c, -c, -c, -math.inf), (c, c, height, math.inf))
    free = Box((-math.inf, -math.inf, height, -math.inf), (math.inf,) * 4)
    return ConstraintGeometry((channel, free) if exit_open else (channel,), (0.0, 0.0, 0.0))


def test_a_one_dof_search_finds_the_target_in_free_space() -> None:
    """Searching z alone: nothing stops the part once out of the channel, and there is no direction
    across z to test, so it used to rise until the time budget ran out. Moving on without contact, the
    explorer pulses the held translations: met by the channel's walls at first, free beyond its exit."""
    cfg = ExplorerConfig(edge_time_limit=10.0)
    ex = CompliantExplorer(PointMassRobot(_channel(0.013, True)), ("z",), cfg, np.random.default_rng(0))
    start = ex.reset()
    assert start.directions == ((1.0,),)  # down is the channel's floor
    out = ex.explore(start.place, start.directions[0])
    assert out.ok, out.reason
    assert out.arrival.kind is StateKind.TARGET
    assert 0.013 < out.arrival.place.position[2] < 0.013 + 2 * cfg.approach_distance
    assert out.edge.bends == 0
    ex.reset()
    again = ex.execute(out.edge)
    assert again.ok
    assert again.arrival.kind is StateKind.TARGET
    # Closed at the top, the same channel ends in a dead end.
    ex = CompliantExplorer(PointMassRobot(_channel(0.013, False)), ("z",), cfg, np.random.default_rng(0))
    start = ex.reset()
    shut = ex.explore(start.place, start.directions[0])
    assert shut.ok
    assert shut.arrival.kind is StateKind.PENALTY
    assert shut.arrival.place.position[2] == pytest.approx(0.013, abs=5e-4)


def test_maze_bend_junction_and_exit() -> None:
    """Corridor following through a bend: the bend is not a state (method.md §2)."""
    layout = ["#E###", "#...#", "##.##"]
    robot = PointMassRobot(grid_maze(layout, start_cell=(2, 2), corridor=0.003))
    ex = CompliantExplorer(robot, ("x", "y"), MAZE_CONFIG, np.random.default_rng(0))
    start = ex.reset()
    assert [_dominant(d, ex.search) for d in start.directions] == ["+y"]
    junction = ex.explore(start.place, start.directions[0])
    assert junction.arrival.kind is StateKind.DECISION
    assert sorted(_dominant(d, ex.search) for d in junction.arrival.directions) == ["+x", "-x", "-y"]
    assert _dominant(junction.arrival.directions[-1], ex.search) == "-y"  # the way back
    way = {_dominant(d, ex.search): d for d in junction.arrival.directions}
    out = ex.explore(junction.arrival.place, way["-x"])
    assert out.ok
    assert out.arrival.kind is StateKind.TARGET
    assert out.edge.bends == 1  # west, then north out of the exit
    assert out.arrival.place.position[1] > 0.015


def test_an_edge_of_more_bends_than_max_bends_fails_and_returns() -> None:
    """A corridor that turns twice (north, west, north out of the exit) is one edge of two bends; with
    max_bends = 1 the same exploration fails at the second bend (the guard against circling) and the
    part is back at the start."""
    layout = ["#E###", "#.###", "#...#", "###.#"]
    for max_bends in (2, 1):
        robot = PointMassRobot(grid_maze(layout, start_cell=(3, 3), corridor=0.003))
        cfg = dataclasses.replace(MAZE_CONFIG, max_bends=max_bends)
        ex = CompliantExplorer(robot, ("x", "y"), cfg, np.random.default_rng(0))
        start = ex.reset()
        tr = ex.explore(start.place, start.directions[0])
        if max_bends == 2:
            assert tr.ok, tr.reason
            assert tr.arrival.kind is StateKind.TARGET
            assert tr.edge.bends == 2
        else:
            assert not tr.ok
            assert tr.edge is None
            assert tr.reason == "more than 1 bends on one edge"
            assert tr.arrival.kind is StateKind.START
            assert ex.same_place(ex._place(), start.place)


def _edge_through_a_bend(cfg: ExplorerConfig) -> tuple[PointMassRobot, CompliantExplorer, RecordedEdge]:
    """The edge from a T-junction west, round the bend up to the exit, explored on the point mass."""
    layout = ["#E###", "#...#", "##.##"]
    robot = PointMassRobot(grid_maze(layout, start_cell=(2, 2), corridor=0.003))
    ex = CompliantExplorer(robot, ("x", "y"), cfg, np.random.default_rng(0))
    start = ex.reset()
    junction = ex.explore(start.place, start.directions[0]).arrival
    west = next(d for d in junction.directions if _dominant(d, ex.search) == "-x")
    edge = ex.explore(junction.place, west).edge
    assert edge is not None
    assert edge.bends == 1
    return robot, ex, edge


def test_an_edges_dmp_reproduces_its_path_through_a_bend() -> None:
    """The primitive is the path, not only its end: rolled out, the DMP of an edge that turns a corner
    stays within a millimetre of every recorded sample (the chord from its start to its end is 10 mm and
    more away from the path: a DMP that had learned no shape would cut the corner through the wall)."""
    robot, _, edge = _edge_through_a_bend(dataclasses.replace(MAZE_CONFIG, keep_samples=True))
    assert edge.samples is not None
    recorded = edge.samples.positions
    roll = edge.dmp.rollout(robot.dt)
    t = np.linspace(0.0, edge.dmp.tau, len(roll.positions))
    rolled = np.stack([np.interp(edge.samples.times, t, roll.positions[:, k]) for k in range(3)], axis=1)
    assert np.linalg.norm(rolled - recorded, axis=1).max() < 1e-3
    a, b = recorded[0], recorded[-1]
    chord = np.linalg.norm(np.cross(recorded - a, b - a), axis=1) / np.linalg.norm(b - a)
    assert chord.max() > 0.01


def test_an_edge_is_replayed_stiff_along_its_motion_both_ways() -> None:
    """Executing an edge (Sec. IV: "used for on-line calculation of the rotation matrices R_p and R_o"),
    the stiff axis of R_p follows the motion through the bend, forward along the DMP and back along the
    reverse DMP, whose phase is mapped onto the forward one to read the tangent signals. Read at the
    reverse DMP's own phase, the way back through the bend was stiff across the corridor on its first leg
    (the tangent of the other leg): 13 % of its steps stiff along the motion, against 86 %."""
    _, ex, edge = _edge_through_a_bend(MAZE_CONFIG)
    for plan in ex._plans_of(edge):
        velocity = np.gradient(plan.positions, axis=0)
        speed = np.linalg.norm(velocity, axis=1)
        moving = speed > 0.2 * speed.max()
        stiff_axis = np.array([r[:, 0] for r in plan.frames_p])[moving]
        along = np.abs(np.einsum("ij,ij->i", stiff_axis, velocity[moving] / speed[moving, None]))
        assert np.mean(along > 0.9) > 0.75
        assert np.all(np.array(plan.stiffness)[moving, 0] == MAZE_CONFIG.follow_stiffness)


def test_an_opening_of_the_state_just_left_is_no_new_state() -> None:
    """Leaving a junction, a test pulse 2 mm out still reaches into the junction's other arm. Taken for
    a decision, that arrival is the junction itself (within the place tolerance): an edge into its own
    origin, which a learner prefers forever once the other ways turned out worse. The explorer goes on."""
    cfg = dataclasses.replace(MAZE_CONFIG, depart_distance=0.002)
    robot = PointMassRobot(grid_maze(["#E###", "#...#", "##.##"], start_cell=(2, 2), corridor=0.003))
    ex = CompliantExplorer(robot, ("x", "y"), cfg, np.random.default_rng(0))
    start = ex.reset()
    junction = ex.explore(start.place, start.directions[0]).arrival
    assert junction.kind is StateKind.DECISION
    west = next(d for d in junction.directions if _dominant(d, ex.search) == "-x")
    out = ex.explore(junction.place, west)
    assert out.ok, out.reason
    assert not ex.same_place(out.arrival.place, junction.place)
    assert out.arrival.kind is StateKind.TARGET
    assert out.edge.bends == 1


def test_a_way_back_through_the_start_ends_there() -> None:
    """A start in mid-corridor has no constraint to sense, but the explorer knows where it began: the
    way back from the junction stops at the start (as the grid's corridor follower stops at its start
    cell), not at the dead end beyond it; leaving the start, an edge runs on past it."""
    layout = ["#E######", "#......#", "##.#####"]
    robot = PointMassRobot(grid_maze(layout, start_cell=(1, 4), corridor=0.003))
    ex = CompliantExplorer(robot, ("x", "y"), MAZE_CONFIG, np.random.default_rng(0))
    start = ex.reset()
    way = {_dominant(d, ex.search): d for d in start.directions}
    assert sorted(way) == ["+x", "-x"]
    junction = ex.explore(start.place, way["-x"]).arrival
    assert junction.kind is StateKind.DECISION
    back = junction.directions[-1]
    assert _dominant(back, ex.search) == "+x"
    out = ex.explore(junction.place, back)
    assert out.ok, out.reason
    assert out.arrival.kind is StateKind.START
    assert ex.same_place(out.arrival.place, start.place)
    assert out.arrival.directions == start.directions
    assert math.dist(out.arrival.place.position, start.place.position) < 0.002
    assert out.edge.arrival_kind is StateKind.START
    dead_end = ex.explore(out.arrival.place, way["+x"])
    assert dead_end.arrival.kind is StateKind.PENALTY
    assert dead_end.arrival.place.position[0] > 0.17  # cell (1, 6), x = 0.18 m


def _bend_with_stub(stub: float) -> CompliantExplorer:
    """West along a corridor to a bend north to the exit, with a blind stub ``stub`` [m] deep going
    south from the corner (when short, the pocket a pin leaves where it cuts a rounded corner)."""
    geometry = grid_maze(["#E###", "#...#", "#####"], start_cell=(1, 3), corridor=0.003)
    x, y, h, c = 0.03, -0.03, 0.0015, 3e-4  # the corner cell (1, 1); the corridor's half width
    pocket = Box((x - h, y - h - stub, -c, -math.inf), (x + h, y, c, math.inf))
    geometry = dataclasses.replace(geometry, boxes=(*geometry.boxes, pocket))
    return CompliantExplorer(PointMassRobot(geometry), ("x", "y"), MAZE_CONFIG, np.random.default_rng(0))


@pytest.mark.parametrize("confirm", [True, False], ids=["confirmed", "unconfirmed"])
def test_a_pocket_at_a_bend_is_no_way_on(confirm: bool) -> None:
    """The part stops ~1.8 mm into the north arm, so a 0.4 δ stub is a pocket ~1.25 δ deep from there:
    a probe into it succeeds, following it does not. Unconfirmed, the bend passes for a decision."""
    ex = _bend_with_stub(0.4 * MAZE_CONFIG.move_threshold)
    if not confirm:
        ex._confirm_ways = lambda dirs, t0, came_by: dirs  # type: ignore[method-assign]
    start = ex.reset()
    west = next(d for d in start.directions if _dominant(d, ex.search) == "-x")
    out = ex.explore(start.place, west)
    assert out.ok
    if not confirm:
        assert out.arrival.kind is StateKind.DECISION
        return
    assert out.arrival.kind is StateKind.TARGET
    assert out.edge.bends == 1


def test_a_short_dead_end_at_a_bend_is_still_a_way() -> None:
    """The same corner with a real (if short) dead end: a decision between north and south."""
    ex = _bend_with_stub(3.0 * MAZE_CONFIG.move_threshold)
    start = ex.reset()
    west = next(d for d in start.directions if _dominant(d, ex.search) == "-x")
    out = ex.explore(start.place, west)
    assert out.arrival.kind is StateKind.DECISION
    assert sorted(_dominant(d, ex.search) for d in out.arrival.directions) == ["+x", "+y", "-y"]


def test_a_search_given_as_one_string_is_refused_naming_it() -> None:
    """ "rz" was read as the DOFs r and z ("search = ['r', 'z']: expected distinct DOFs ..."), and "xy"
    as x and y without a word; a skill file's edge refuses a string search too."""
    for search in ("rz", "xy"):
        with pytest.raises(InputError, match=rf"^search = '{search}': expected a sequence of DOF names"):
            CompliantExplorer(PointMassRobot(bulb_slot()), search)


def test_explore_checks_its_direction() -> None:
    ex = _bulb()
    start = ex.reset()
    with pytest.raises(InputError, match="unit vector"):
        ex.explore(start.place, (1.0, 1.0))
    # booleans were read as 1 and 0 (explored as +z), strings failed in numpy ("could not convert")
    for direction in ((True, False), ("0", "1")):
        with pytest.raises(InputError, match=r"^direction .*: expected a unit vector of 2 components"):
            ex.explore(start.place, direction)


def test_edge_plain_data_round_trip(bulb_walk) -> None:
    edge = bulb_walk[2].edge
    again = RecordedEdge.from_dict(edge.to_dict())
    np.testing.assert_array_equal(again.dmp.weights, edge.dmp.weights)
    np.testing.assert_array_equal(again.signals["force"].weights, edge.signals["force"].weights)
    assert again.arrival == edge.arrival
    assert again.arrival_kind is edge.arrival_kind
    with pytest.raises(InputError, match="missing"):
        RecordedEdge.from_dict({k: v for k, v in edge.to_dict().items() if k != "dmp"})


@pytest.mark.parametrize(
    ("key", "value", "expected"),
    [
        ("search", "abc", "list of distinct DOFs"),
        ("search", 3, "list of distinct DOFs"),
        ("search", ["z", "z"], "distinct DOFs"),
        ("search", ["z", "w"], "among x y z rx ry rz"),
        ("direction", [1.0, 0.0, 0.0], "unit vector of 2"),
        ("direction", 1.0, "unit vector of 2"),
        ("direction", [0.5, 0.5], "unit vector"),
        ("origin", 7, "7 finite numbers"),
        ("arrival", [0.0] * 7, "unit quaternion"),
        ("origin_kind", "bend", "one of start, decision"),
        ("origin_directions", 5, "list of unit vectors"),
        ("arrival_directions", [[1.0, 0.0], ["a", 0.0]], "'arrival_directions'[1]"),
        ("dmp", 2, "'dmp'"),
        ("reverse_dmp", {"kind": "CartesianDMP"}, "'reverse_dmp'"),
        ("signals", {"t_p": None}, "t_p, t_o, force, torque"),
        ("duration", float("nan"), "finite positive number"),
        ("duration", "1.0", "finite positive number"),
        ("duration", 5.0, "expected the recorded motion time, the dmp's tau"),  # was taken (show said 5 s)
        ("bends", -1, "integer ≥ 0"),
        ("bends", True, "integer ≥ 0"),
        ("peak_force", [1.0], "finite number ≥ 0"),
        ("samples", 3, "mapping of arrays"),
        ("colour", "red", "unknown entry 'colour'"),
    ],
)
def test_a_bad_edge_entry_is_refused_naming_it(bulb_walk, key: str, value, expected: str) -> None:
    """A skill file's edge with a bad entry: an InputError naming the entry and what was expected (not
    "'int' object is not iterable", and a search of "abc" is no search of a, b, c)."""
    data = {**bulb_walk[2].edge.to_dict(), key: value}
    with pytest.raises(InputError) as exc:
        RecordedEdge.from_dict(data)
    message = str(exc.value)
    assert key in message
    assert expected in message
    assert "expected" in message


@pytest.mark.parametrize(
    ("changes", "expected"),
    [
        ({"tau": 1e-9}, "'dmp': tau = 1e-09 s; expected an explored edge's duration, 0.01 to 3600 s"),
        ({"tau": 1e7}, "'dmp': tau = 1e+07 s; expected"),  # its execution would run for months
        # 20 ms: semi-implicit Euler at 1 ms diverges (alpha_z h / tau = 2.4 above the bound 1.657)
        ({"tau": 0.02}, "'dmp': tau = 0.02 s with alpha_z = 48: expected a primitive that can be stepped at"),
        ({"alpha_z": 1e300}, "'dmp': alpha_z: expected at most 1000"),
        ({"beta_z": 1e300}, "'dmp': beta_z: expected at most 1000"),
        ({"alpha_x": 1e300}, "'dmp': alpha_x: expected at most 50"),
    ],
)
def test_an_edge_whose_primitive_cannot_be_run_is_refused(bulb_walk, changes: dict, expected: str) -> None:
    """Numbers no explored edge has: a primitive of a nanosecond (its reversal divided by zero), of
    months, or gains its integration diverges with (the set point went NaN)."""
    edge = bulb_walk[2].edge.to_dict()
    with pytest.raises(InputError) as exc:
        RecordedEdge.from_dict({**edge, "dmp": {**edge["dmp"], **changes}})
    assert expected in str(exc.value)


@pytest.mark.parametrize("changes", [{"alpha_x": 3.0}, {"tau": 5.0}])
def test_an_edge_whose_reverse_is_not_of_the_same_motion_is_refused(bulb_walk, changes: dict) -> None:
    """The reverse DMP is fitted with the dmp's τ and α_x, so that their phases map by x_f x_r = e^(−α_x)
    (the reverse execution reads the tangent and force signals at the mapped phase); a stored reverse
    of another α_x or τ was taken, and its replay read the signals at the wrong phases."""
    edge = bulb_walk[2].edge.to_dict()
    with pytest.raises(InputError, match=r"entry 'reverse_dmp': tau = .* expected the dmp's"):
        RecordedEdge.from_dict({**edge, "reverse_dmp": {**edge["reverse_dmp"], **changes}})


def test_an_edge_with_bad_samples_is_refused_naming_the_array(bulb_walk) -> None:
    edge = bulb_walk[2].edge
    times = np.linspace(0.0, 1.0, 5)
    samples = {
        "times": times,
        "positions": np.zeros((5, 3)),
        "quaternions": np.tile([1.0, 0, 0, 0], (5, 1)),
        "tangents_p": np.zeros((5, 3)),
        "tangents_o": np.zeros((5, 3)),
        "forces": np.zeros((5, 3)),
        "torques": np.zeros((4, 3)),
    }
    with pytest.raises(InputError, match=r"'samples'\['torques'\].*\(T, 3\) with T = 5"):
        RecordedEdge.from_dict({**edge.to_dict(), "samples": samples})
    again = RecordedEdge.from_dict({**edge.to_dict(), "samples": {**samples, "torques": np.zeros((5, 3))}})
    assert again.samples is not None
    np.testing.assert_array_equal(again.samples.times, times)


def test_subspace_frame_is_a_rotation_with_roles() -> None:
    for t, mask in (((0.6, 0.8, 0.0), (True, True, False)), ((0.0, 0.0, -1.0), (False, False, True))):
        r, roles = subspace_frame(t, mask)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)
        np.testing.assert_allclose(r[:, 0], t)
        held = r[:, roles == 2]
        assert np.allclose(held[np.asarray(mask)], 0.0)  # held columns lie outside the searched axes
    r, roles = subspace_frame((0.0, 0.0, 0.0), (False, False, True))
    assert list(roles) == [1, 2, 2]


def test_edge_compliance_is_stiff_along_the_tangent_compliant_across_and_holds_the_rest() -> None:
    """Eqs. 12-13 with the frames of Eqs. 4-9 (what a reverse execution for assembly runs with): the
    bulb's search (z, rz) lifting along z is stiff along z (the first column of R_p), holds x and y, and
    is compliant about z (no rotational tangent); turning about z it is the other way round; a motion
    mostly rotational leaves its small translational part compliant; the free-space approach is held
    in every direction."""
    cfg = ExplorerConfig()
    t_p = [(0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.6)]
    t_o = [(0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.8)]
    frames_p, frames_o, k = edge_compliance(("z", "rz"), cfg, t_p, t_o)
    lift, turn, mostly_turn = k
    np.testing.assert_allclose(frames_p[0][:, 0], (0.0, 0.0, 1.0))
    np.testing.assert_array_equal(lift[:3], [cfg.follow_stiffness, cfg.hold_stiffness, cfg.hold_stiffness])
    assert sorted(lift[3:]) == [cfg.lateral_rot_stiffness, cfg.hold_rot_stiffness, cfg.hold_rot_stiffness]
    z_axis = int(np.argmax(np.abs(frames_o[0][2])))  # the column about z
    assert lift[3 + z_axis] == cfg.lateral_rot_stiffness
    np.testing.assert_allclose(frames_o[1][:, 0], (0.0, 0.0, 1.0))
    np.testing.assert_array_equal(
        turn[3:], [cfg.follow_rot_stiffness, cfg.hold_rot_stiffness, cfg.hold_rot_stiffness]
    )
    assert turn[int(np.argmax(np.abs(frames_p[1][2])))] == cfg.lateral_stiffness  # along z: compliant
    assert mostly_turn[0] == cfg.lateral_stiffness  # 0.36 of the tangent: not stiff along it
    assert mostly_turn[3] == cfg.follow_rot_stiffness
    _, _, held = edge_compliance(("z", "rz"), cfg, t_p, t_o, stiff_everywhere=True)
    np.testing.assert_array_equal(held[:, :3], cfg.hold_stiffness)
    np.testing.assert_array_equal(held[:, 3:], cfg.hold_rot_stiffness)


def test_filter_turns_towards_the_motion_and_keeps_unit_norm() -> None:
    """Eq. 5: the projection keeps ‖t‖ = 1; repeated increments along u turn t to u."""
    t = np.array([1.0, 0.0])
    for _ in range(200):
        t = filter_tangent(t, np.array([0.0, 0.05]), 0.6)
        assert np.linalg.norm(t) == pytest.approx(1.0)
    assert t[1] > 0.99


def test_probe_directions_are_unit_and_spread() -> None:
    rng = np.random.default_rng(0)
    d2 = probe_directions(2, 8, rng)
    np.testing.assert_allclose(np.linalg.norm(d2, axis=1), 1.0)
    assert np.linalg.norm(d2.sum(axis=0)) < 1e-9
    d3 = probe_directions(3, 14, rng)
    np.testing.assert_allclose(np.linalg.norm(d3, axis=1), 1.0)
    np.testing.assert_array_equal(probe_directions(1, 8, rng), [[1.0], [-1.0]])
    # Every search of k ≥ 3 DOFs is probed in all k dimensions, with no two probes close together and
    # no direction far from every probe (3-D, 14 probes: within the 45° a probe counts in).
    cases = ((3, 8, 45.0), (3, 14, 45.0), (4, 8, 60.5), (4, 14, 60.5), (5, 8, 64.0), (6, 8, 66.5))
    for k, count, cover_deg in cases:
        d = probe_directions(k, count, rng)
        assert d.shape == (max(count, 14 if k == 3 else 2 * k), k)
        np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
        assert np.linalg.matrix_rank(d, tol=1e-6) == k
        gram = d @ d.T
        np.fill_diagonal(gram, -1.0)
        assert math.degrees(math.acos(gram.max())) > 45.0
        v = rng.normal(size=(20000, k))
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        assert math.degrees(math.acos(np.max(v @ d.T, axis=1).min())) < cover_deg


def test_config_refuses_impossible_values() -> None:
    with pytest.raises(ValueError, match="probe_force"):
        ExplorerConfig(probe_force=0.0)
    with pytest.raises(ValueError, match="target_fraction"):
        ExplorerConfig(target_fraction=1.5)
    with pytest.raises(ValueError, match="probe_count"):
        ExplorerConfig(probe_count=2)
    with pytest.raises(ValueError, match="target_back_angle_deg"):
        ExplorerConfig(target_back_angle_deg=180.0)
    # only a probe that counts (within probe_angle_deg) can be free: a wider free cone would be ignored
    with pytest.raises(ValueError, match=r"target_probe_angle_deg = 60\.0: expected at most probe_angle_deg"):
        ExplorerConfig(target_probe_angle_deg=60.0)
    assert ExplorerConfig(probe_angle_deg=60.0, target_probe_angle_deg=60.0).target_probe_angle_deg == 60.0
    # values that would stall a run on one probe (each took minutes for one roll-out before)
    with pytest.raises(ValueError, match="probe_count = 100000000: expected from 3 to 200"):
        ExplorerConfig(probe_count=100_000_000)
    with pytest.raises(ValueError, match=r"probe_duration = 1000000000\.0: expected at most 10 s"):
        ExplorerConfig(probe_duration=1e9)
    with pytest.raises(ValueError, match=r"edge_time_limit = 10000000\.0: expected at most 3600"):
        ExplorerConfig(edge_time_limit=1e7)
    for name in ("retrace_length", "retrace_tolerance", "line_length", "confirm_distance"):  # counted in δ
        with pytest.raises(ValueError, match=rf"^{name} = 1e\+300: expected at most 100 \(a length in δ"):
            ExplorerConfig(**{name: 1e300})
        assert getattr(ExplorerConfig(**{name: 100.0}), name) == 100.0
    # a pulse shorter than the stall check's delay is no error: it ends before the check (the default
    # probe_min_duration of 0.1 s must not refuse a task that only shortens the pulses)
    assert ExplorerConfig(probe_duration=0.08).probe_duration == 0.08
    assert dataclasses.replace(ExplorerConfig(), keep_samples=True).keep_samples


def test_directions_have_short_names() -> None:
    assert describe_direction((0.0, -1.0), ("z", "rz")) == "-rz"
    assert describe_direction((0.6, 0.8), ("x", "y")) == "(+0.60x, +0.80y)"


class _NoisyStillRobot:
    """A robot at rest in free space whose wrist sensor reads only white noise (1 N, 0.05 N·m an axis)."""

    dt = 1e-3

    def __init__(self) -> None:
        from takeapart.control.robot import RobotState

        self._rng = np.random.default_rng(0)
        self._make = RobotState
        self._state = self._measure()

    def _measure(self):  # type: ignore[no-untyped-def]
        return self._make(
            time=0.0,
            position=np.zeros(3),
            quaternion=np.array([1.0, 0.0, 0.0, 0.0]),
            velocity=np.zeros(3),
            angular_velocity=np.zeros(3),
            force=self._rng.normal(0.0, 1.0, 3),
            torque=self._rng.normal(0.0, 0.05, 3),
        )

    def reset(self):  # type: ignore[no-untyped-def]
        return self._state

    def state(self):  # type: ignore[no-untyped-def]
        return self._state

    def command(self, cmd) -> None:  # type: ignore[no-untyped-def]
        pass

    def step(self):  # type: ignore[no-untyped-def]
        self._state = self._measure()
        return self._state


@pytest.mark.parametrize(
    ("filter_time", "quiet_at_least", "quiet_at_most"), [(0.0, 0.0, 0.4), (0.02, 0.99, 1.0)]
)
def test_a_noisy_sensor_reads_quiet_in_free_space_only_through_the_filter(
    filter_time: float, quiet_at_least: float, quiet_at_most: float
) -> None:
    # Raw, the norm of 1 N of noise an axis is below target_force (1 N) in only ~20 % of the steps, so a
    # probe's single reading rarely says "near-zero contact"; low-passed over 20 ms it always does.
    ex = CompliantExplorer(
        _NoisyStillRobot(),
        ("z", "rz"),
        ExplorerConfig(wrench_filter_time=filter_time),
        np.random.default_rng(0),
    )
    for _ in range(100):  # let the filter settle (5 time constants)
        ex._step()
    quiet = []
    for _ in range(2000):
        ex._step()
        quiet.append(ex._quiet())
    assert quiet_at_least <= float(np.mean(quiet)) <= quiet_at_most
    assert ex.peak_force > 2.0  # the safety limits and peaks still see the raw wrench


def _retracing_bulb(seed: int = 1) -> CompliantExplorer:
    robot = PointMassRobot(bulb_slot())
    config = dataclasses.replace(ExplorerConfig(), retrace_to_start=True)
    return CompliantExplorer(robot, ("z", "rz"), config, np.random.default_rng(seed))


def test_retrace_to_start_runs_the_path_back_instead_of_resetting_the_robot() -> None:
    """As on a real arm (method.md §2): only the first roll-out resets the robot; after every other the
    part goes back along its own path, and it is at the start when the next roll-out begins."""
    ex = _retracing_bulb()
    learner = HierarchicalLearner(ex, LearningConfig(max_actions=30), np.random.default_rng(1))
    stats = learner.learn(4)
    assert (ex.resets, ex.retraced_returns) == (1, 3)
    kinds = [s.kind for s in learner.graph.states]
    assert kinds.count(StateKind.DECISION) == 1
    assert kinds.count(StateKind.TARGET) == 1
    assert all(st.reached_target for st in stats)
    assert len(learner.greedy_path()) == 2
    # the part really is back: at the start's pose, locked, not merely told it is
    start = learner.graph.states[0].place
    ex.reset()
    assert (ex.resets, ex.retraced_returns) == (1, 4)  # by its path, not by the robot's reset
    state = ex.robot.state()
    assert np.linalg.norm(state.position - np.asarray(start.position)) < 0.5e-3
    assert abs(_angle(Pose.of(state.position, state.quaternion)) - _angle(start)) < 1.0
    # at the start already: no way to go back, no return counted, and no reset of the robot either
    ex.reset()
    assert (ex.resets, ex.retraced_returns) == (1, 4)


class _LastCommand(PointMassRobot):
    """The point mass, remembering the last command it was given."""

    def command(self, cmd: ImpedanceCommand) -> None:
        self.last = cmd
        super().command(cmd)


def test_a_return_ends_holding_the_starts_own_pose() -> None:
    """Each retraced edge ends within the place tolerance of its recorded end, not on it: the return then
    holds the pose the reset held the part at, so that the edges explored from the start next begin
    there."""
    robot = _LastCommand(bulb_slot())
    ex = CompliantExplorer(
        robot,
        ("z", "rz"),
        dataclasses.replace(ExplorerConfig(), retrace_to_start=True),
        np.random.default_rng(1),
    )
    start = ex.reset()
    out = ex.explore(start.place, start.directions[0])
    assert out.ok
    assert ex.reset().place == start.place  # the same start, not probed again
    assert (ex.resets, ex.retraced_returns) == (1, 1)
    p, q = ex._pose_of(ex._start_s)  # the start's own pose (where the reset found the part)
    np.testing.assert_allclose(robot.last.position, p, atol=1e-12)
    np.testing.assert_allclose(robot.last.quaternion, q, atol=1e-12)
    assert np.linalg.norm(robot.state().position - p) < 0.1e-3  # and the part is there


def test_the_return_cuts_the_loops_of_the_path() -> None:
    """start → decision → dead end → back → decision → target goes back by two edges, not four."""
    retracing = _retracing_bulb()
    start = retracing.reset()
    first = retracing.explore(start.place, start.directions[0])
    names = {_dominant(d, retracing.search): d for d in first.arrival.directions}
    dead_end = retracing.explore(first.arrival.place, names["+rz"])
    assert dead_end.arrival.kind is StateKind.PENALTY
    assert retracing.back(dead_end.edge).ok
    out = retracing.explore(first.arrival.place, names["+z"])
    assert out.arrival.kind is StateKind.TARGET
    runs: list[tuple[RecordedEdge, bool]] = []
    along = retracing._along

    def spy(edge: RecordedEdge, *, forward: bool, here):  # type: ignore[no-untyped-def]
        runs.append((edge, forward))
        return along(edge, forward=forward, here=here)

    retracing._along = spy  # type: ignore[method-assign]
    retracing.reset()
    assert runs == [(out.edge, False), (first.edge, False)]
    assert (retracing.resets, retracing.retraced_returns) == (1, 1)


def test_a_return_that_fails_falls_back_to_the_robots_reset() -> None:
    ex = _retracing_bulb()
    start = ex.reset()
    first = ex.explore(start.place, start.directions[0])
    assert first.ok

    def fails(edge: RecordedEdge, *, forward: bool, here):  # type: ignore[no-untyped-def]
        return Transition(False, here, None, 0, 0.0, "blocked")

    ex._along = fails  # type: ignore[method-assign]
    again = ex.reset()
    assert (ex.resets, ex.retraced_returns) == (2, 0)
    assert again.kind is StateKind.START
    assert ex.same_place(again.place, start.place)
    assert np.linalg.norm(ex.robot.state().position - np.asarray(start.place.position)) < 0.5e-3


class _Misreporting:
    """A backend of one's own that gets one field of its first measurement wrong."""

    def __init__(self, **wrong: object) -> None:
        self.inner = PointMassRobot(bulb_slot())
        self.wrong = wrong
        self.dt = self.inner.dt

    def reset(self):  # type: ignore[no-untyped-def]
        return dataclasses.replace(self.inner.reset(), **self.wrong)

    def state(self):  # type: ignore[no-untyped-def]
        return self.inner.state()

    def command(self, cmd: ImpedanceCommand) -> None:
        self.inner.command(cmd)

    def step(self):  # type: ignore[no-untyped-def]
        return self.inner.step()


@pytest.mark.parametrize(
    ("wrong", "expected"),
    [
        (
            {"force": np.zeros(6)},
            r"_Misreporting.reset\(\): force is \(6,\); expected a numpy array of shape \(3,\)",
        ),
        ({"torque": [0.0, 0.0, 0.0]}, r"torque is list; expected a numpy array"),
        ({"quaternion": np.array([2.0, 0.0, 0.0, 0.0])}, r"has norm 2; expected a unit quaternion"),
        ({"position": np.array([0.0, math.nan, 0.0])}, r"position = \[0.0, nan, 0.0\]; expected finite"),
    ],
)
def test_a_robots_first_measurement_is_checked_at_the_seam(wrong, expected) -> None:
    # Before, a (6,) force passed, a list force was a TypeError at the first step, and a quaternion
    # of norm 2 was reported as a safety limit exceeded.
    ex = CompliantExplorer(_Misreporting(**wrong), ("z", "rz"), ExplorerConfig(), np.random.default_rng(0))
    with pytest.raises(InputError, match=expected):
        ex.reset()


def test_a_robot_without_a_control_period_is_refused() -> None:
    robot = _Misreporting()
    robot.dt = 0.0
    with pytest.raises(InputError, match=r"_Misreporting.dt = 0.0: expected the control period"):
        CompliantExplorer(robot, ("z", "rz"))


class _SlowArm(PointMassRobot):
    """The point mass under another name, with a probe duration of its own."""

    probe_duration = 0.4


def test_the_pulse_lasts_as_long_as_the_task_says_else_as_the_robot_says() -> None:
    geometry = bulb_slot()
    assert ExplorerConfig().probe_duration is None
    assert CompliantExplorer(PointMassRobot(geometry), ("z", "rz"))._probe_duration == 0.15
    assert CompliantExplorer(_SlowArm(geometry), ("z", "rz"))._probe_duration == 0.4
    given = ExplorerConfig(probe_duration=0.25)
    assert CompliantExplorer(_SlowArm(geometry), ("z", "rz"), given)._probe_duration == 0.25

    class Plain:  # a robot that does not say: method.md's 0.15 s
        dt = 0.001

    assert CompliantExplorer(Plain(), ("z",))._probe_duration == 0.15  # type: ignore[arg-type]
    for wrong in (0.0, -1.0, math.nan, 60.0, "0.6", True):
        arm = _SlowArm(geometry)
        arm.probe_duration = wrong  # type: ignore[assignment]
        with pytest.raises(InputError, match=r"_SlowArm\.probe_duration = .*: expected the length of a"):
            CompliantExplorer(arm, ("z", "rz"))


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("probe_stiffness", 1e12, r"probe_stiffness = 1000000000000\.0: expected at most 10000 N/m \(a"),
        ("hold_stiffness", 10_001.0, "hold_stiffness = 10001.0: expected at most 10000 N/m"),
        ("hold_rot_stiffness", 1e6, "hold_rot_stiffness = 1000000.0: expected at most 200 N·m/rad"),
        ("move_threshold", 1e6, r"move_threshold = 1000000\.0: expected at most 0\.1 m"),
        ("place_tolerance", 0.5, r"place_tolerance = 0\.5: expected at most 0\.1 m"),
        ("depart_deg", 1e5, r"depart_deg = 100000\.0: expected at most 90 deg"),
        # 1e200: the filter's step overflowed, the tangent became zero and every way passed for blocked
        ("filter_gain", 1e200, r"filter_gain = 1e\+200: expected at most 100000 m⁻¹"),
        # 1e-200: the scaled displacements' squares overflowed, and the start found no way
        ("move_threshold", 1e-200, r"move_threshold = 1e-200: expected at least 1e-05 m"),
        ("turn_threshold_deg", 1e-9, r"turn_threshold_deg = 1e-09: expected at least 0\.01 deg"),
    ],
)
def test_a_stiffness_or_a_distance_beyond_reason_is_refused(field: str, value: float, message: str) -> None:
    # An audit (2026-12-18): hold and probe stiffnesses of 1e12 drove the simulated bulb to 163 N
    # against the 40 N limit in one control period, and a δ of 1e6 m the point mass to 203 N.
    with pytest.raises(ValueError, match=message):
        ExplorerConfig(**{field: value})
    ExplorerConfig(hold_stiffness=10_000.0, hold_rot_stiffness=200.0, place_tolerance=0.1)  # the bounds
    ExplorerConfig(filter_gain=1e5)
    ExplorerConfig(move_threshold=1e-5, turn_threshold_deg=0.01)


def test_the_safety_limits_are_bounded_for_python_callers_too() -> None:
    # A task file's limits were bounded (1000 N, 100 N·m); the explorer and the executor took 1e9 N.
    from takeapart.assembly.executor import ExecutionConfig

    robot = PointMassRobot(bulb_slot())
    with pytest.raises(
        InputError, match=r"^force_limit = 1000000000\.0: expected a finite positive number, at"
    ):
        CompliantExplorer(robot, ("z", "rz"), force_limit=1e9)
    with pytest.raises(InputError, match=r"^torque_limit = 0: expected a finite positive number"):
        CompliantExplorer(robot, ("z", "rz"), torque_limit=0)
    with pytest.raises(
        ValueError, match=r"^torque_limit = 101\.0: expected a finite positive number, at most 100"
    ):
        ExecutionConfig(torque_limit=101.0)
    assert CompliantExplorer(robot, ("z",), force_limit=1000.0).force_limit == 1000.0


class _BrokenSensor(PointMassRobot):
    """The point mass whose force sensor reads NaN from ``broken_from`` [s] on."""

    broken_from: float | None = None

    def step(self):  # type: ignore[no-untyped-def]
        st = super().step()
        if self.broken_from is not None and st.time >= self.broken_from:
            st = dataclasses.replace(st, force=np.array([np.nan, 0.0, 0.0]))
        return st


def test_a_wrench_that_is_no_number_stops_the_edge_as_beyond_the_safety_limits() -> None:
    """A NaN reading is not within the safety limits (NaN > limit is False: the edge ran on for 17 s on
    a dead sensor), and it stays out of the wrench filter (which held it for good: never quiet again,
    and a run state that cannot be resumed)."""
    from takeapart.control.explorer import check_run_state

    robot = _BrokenSensor(bulb_slot())
    ex = CompliantExplorer(
        robot, ("z", "rz"), ExplorerConfig(wrench_filter_time=0.02), np.random.default_rng(0)
    )
    start = ex.reset()
    robot.broken_from = robot.state().time + 0.2
    tr = ex.explore(start.place, start.directions[0])
    assert not tr.ok
    assert "safety limit" in tr.reason, tr.reason
    assert "nan N" in tr.reason, tr.reason
    assert tr.duration < 2.0  # stopped at the first NaN, then retraced
    assert ex.same_place(ex._place(), start.place)
    assert np.all(np.isfinite(ex._lp_f))
    check_run_state(ex.run_state())


def test_probing_where_the_part_is_leaves_the_start_s_frame_in_place() -> None:
    """probe_here() holds the part where it is for its probe; the explorer's reference (the start, from
    which the DOFs that are not searched are held) is the same after (it was left at the probe's
    pose, for good)."""
    robot = PointMassRobot(bulb_slot())
    ex = CompliantExplorer(robot, ("z", "rz"), ExplorerConfig(), np.random.default_rng(0))
    start = ex.reset()
    reference = ex._ref_p.copy(), ex._ref_q
    tr = ex.explore(start.place, start.directions[0])
    assert tr.ok
    assert ex.probe_here()
    np.testing.assert_array_equal(ex._ref_p, reference[0])
    assert ex._ref_q == reference[1]
