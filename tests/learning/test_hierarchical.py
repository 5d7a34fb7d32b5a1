"""Algorithm 1 over a hand-built lower level: convergence, listed actions only, failures, growth, resume."""

from __future__ import annotations

import copy
import dataclasses
import json
from typing import ClassVar

import numpy as np
import pytest
from toyworld import ToyEdge, ToyWorld, fork_world

from takeapart.errors import InputError, TakeapartError
from takeapart.experiments.disassembly_learning import greedy_length
from takeapart.learning.graph import Codec, DisassemblyGraph
from takeapart.learning.hierarchical import EpisodeStats, HierarchicalLearner, LearningConfig
from takeapart.learning.protocol import Observation, StateKind, Transition
from takeapart.learning.sarsa import QTable


def learner(world: ToyWorld, seed: int = 0, **config: object) -> HierarchicalLearner[str, str, ToyEdge]:
    return HierarchicalLearner(world, LearningConfig(**config), np.random.default_rng(seed))  # type: ignore[arg-type]


def place_of(lrn: HierarchicalLearner[str, str, ToyEdge], s: int) -> str:
    return lrn.graph.states[s].place


def named_path(lrn: HierarchicalLearner[str, str, ToyEdge]) -> list[tuple[str, str]] | None:
    path = lrn.greedy_path()
    if path is None:
        return None
    return [(place_of(lrn, s), str(lrn.graph.states[s].actions[a].direction)) for s, a in path]


@pytest.mark.parametrize("seed", range(10))
def test_converges_to_the_known_optimal_policy(seed: int) -> None:
    # SARSA with Q₀ = 0 may first lock onto the long way B→C→T (its value is positive, the short
    # way's unexplored 0); only ε-exploration finds the short way, so convergence takes a few hundred
    # episodes here, not a few: the test is of the limit, not of the speed.
    lrn = learner(fork_world(), seed)
    history = lrn.learn(1000)
    assert named_path(lrn) == [("A", "right"), ("B", "up")]
    assert all(h.reached_target for h in history)
    assert min(h.actions for h in history[-50:]) == 2


def test_values_reach_the_fixed_point_without_exploration() -> None:
    # With ε = 0 the greedy policy is deterministic once learned, so Eq. 2 converges to
    # Q(B, up) = 10 and Q(A, right) = γ · 10. The dead end is another matter: this seed enters it once,
    # through the first episode's tie at A (both values 0), when Q(P, back) is still 0, so
    # Q(A, left) = 0 + α (−10 + γ · 0 − 0) = −5 and Q(P, back) = α γ Q(A, right) = 0 (A's right not yet
    # valued either). At ε = 0 a negative action is never chosen again, so both stay there: the dead end
    # does not reach its fixed point −10 + γ Q(P, back) = −10 + γ³ · 10 = −2.71 without exploration
    # (see test_dead_end_reaches_its_fixed_point_when_entered_every_episode).
    lrn = learner(fork_world(), 3, epsilon=0.0)
    lrn.learn(200)
    ids = {s.place: s.id for s in lrn.graph.states}
    dirs = {s.place: [a.direction for a in s.actions] for s in lrn.graph.states}
    q = lrn.q
    assert q.get(ids["B"], dirs["B"].index("up")) == pytest.approx(10.0)
    assert q.get(ids["A"], dirs["A"].index("right")) == pytest.approx(9.0)
    assert "P" in ids  # this seed's first tie at A goes left (a fixed seed: deterministic)
    assert q.get(ids["A"], dirs["A"].index("left")) == -5.0
    assert q.get(ids["P"], 0) == 0.0


class DeadEndFirst(HierarchicalLearner[str, str, ToyEdge]):
    """A learner whose first decision of every episode is forced to A's "left" (the dead end); every
    other decision is the learner's own."""

    def run_episode(self) -> EpisodeStats:
        self._forced = False
        return super().run_episode()

    def _choose(self, s: int) -> int | None:
        if not self._forced:
            self._forced = True
            return [a.direction for a in self.graph.states[s].actions].index("left")
        return super()._choose(s)


def test_dead_end_reaches_its_fixed_point_when_entered_every_episode() -> None:
    # A → P → back to A, then the greedy way A → B → T, every episode: Eq. 2 converges to
    # Q(P, back) = γ Q(A, right) = γ² · 10 and Q(A, left) = −10 + γ Q(P, back) = −10 + γ³ · 10 = −2.71.
    lrn = DeadEndFirst(fork_world(), LearningConfig(epsilon=0.0), np.random.default_rng(3))
    lrn.learn(200)
    ids = {s.place: s.id for s in lrn.graph.states}
    dirs = {s.place: [a.direction for a in s.actions] for s in lrn.graph.states}
    q = lrn.q
    assert q.get(ids["B"], dirs["B"].index("up")) == pytest.approx(10.0)
    assert q.get(ids["A"], dirs["A"].index("right")) == pytest.approx(9.0)
    assert q.get(ids["P"], 0) == pytest.approx(8.1)
    assert q.get(ids["A"], dirs["A"].index("left")) == pytest.approx(-10.0 + 0.9**3 * 10.0)
    assert q.get(ids["A"], dirs["A"].index("left")) == pytest.approx(-2.71)


def hand_set(
    world: ToyWorld, states: list[tuple[StateKind, str, list[str], list[float]]]
) -> tuple[DisassemblyGraph[str, str, ToyEdge], QTable]:
    """A graph of the given (kind, place, directions, values) states, none explored, and its Q table."""
    graph: DisassemblyGraph[str, str, ToyEdge] = DisassemblyGraph()
    q = QTable()
    for kind, place, directions, values in states:
        s = graph.add_state(kind, place, directions)
        q.add_state(len(values))
        for a, v in enumerate(values):
            q.set(s, a, v)
    return graph, q


def test_next_action_is_chosen_before_the_update_of_the_last() -> None:
    # Algorithm 1, line 21: choose a_{k+1}, then update Q(s_k, a_k). A's x always fails (the part
    # stays at A), ε = 0, Q(A, ·) = [1, 0.5]. Step 1: x fails; a_1 is chosen from the values before
    # the update, so x again (1 > 0.5), and Q(A, x) = 1 + α (−10 + γ · 1 − 1) = −4.05. Step 2: x fails;
    # now y is best: Q(A, x) = −4.05 + α (−10 + γ · 0.5 + 4.05) = −6.8. Step 3: y reaches T:
    # Q(A, y) = 0.5 + α (10 − 0.5) = 5.25. Updating before choosing would try x once only.
    world = ToyWorld(
        start="A",
        links={"A": {"x": ("T", 1), "y": ("T", 1)}},
        kinds={"A": StateKind.START, "T": StateKind.TARGET},
        failing={("A", "x")},
    )
    graph, q = hand_set(world, [(StateKind.START, "A", ["x", "y"], [1.0, 0.5])])
    lrn = HierarchicalLearner(
        world, LearningConfig(epsilon=0.0, max_failures=5), np.random.default_rng(0), graph=graph, q=q
    )
    stats = lrn.run_episode()
    assert world.log == [("explore", "A", "x"), ("explore", "A", "x"), ("explore", "A", "y")]
    assert lrn.q.row(0) == pytest.approx([-6.8, 5.25], abs=1e-12)
    assert (stats.actions, stats.failures, stats.reached_target) == (3, 2, True)


class ZeroDraws:
    """A stand-in for the learner's random generator whose every draw is 0: with any ε > 0 every
    choice of Eq. 3 explores, and the uniform pick is the first listed action."""

    def random(self) -> float:
        return 0.0


def test_update_bootstraps_from_the_action_taken_next_not_from_the_best() -> None:
    # SARSA, not Q-learning: Q(A, go) is updated with γ Q(B, a_1) for the a_1 actually chosen, here an
    # exploratory one (B's first action, "bad", valued 2, not "good", valued 8), and a_1 is then taken.
    world = ToyWorld(
        start="A",
        links={"A": {"go": ("B", 1)}, "B": {"bad": ("T", 1), "good": ("T", 1)}},
        kinds={"A": StateKind.START, "B": StateKind.DECISION, "T": StateKind.TARGET},
    )
    graph, q = hand_set(
        world, [(StateKind.START, "A", ["go"], [0.0]), (StateKind.DECISION, "B", ["bad", "good"], [2.0, 8.0])]
    )
    go = graph.states[0].actions[0]
    go.edge, go.destination = ToyEdge("A", "go", "B", 1), 1
    lrn = HierarchicalLearner(world, LearningConfig(epsilon=0.5), ZeroDraws(), graph=graph, q=q)  # type: ignore[arg-type]
    lrn.run_episode()
    assert world.log == [("execute", "A", "go"), ("explore", "B", "bad")]
    assert lrn.q.get(0, 0) == pytest.approx(0.5 * 0.9 * 2.0)  # not 0.5 · 0.9 · max(2, 8) = 3.6
    assert lrn.q.row(1) == pytest.approx([2.0 + 0.5 * (10.0 - 2.0), 8.0])


def test_terminal_update_is_alpha_times_reward_error() -> None:
    world = ToyWorld(
        start="A", links={"A": {"go": ("T", 1)}}, kinds={"A": StateKind.START, "T": StateKind.TARGET}
    )
    lrn = learner(world)
    lrn.run_episode()
    assert lrn.q.values(0).tolist() == [5.0]  # 0 + 0.5 (10 − 0)
    lrn.run_episode()
    assert lrn.q.values(0).tolist() == [7.5]


@pytest.mark.parametrize("seed", range(5))
def test_only_listed_actions_are_taken(seed: int) -> None:
    # Every way on is reported late somewhere (a probe that misses it on the first visit) and one
    # fails: each action must be one its place had reported before it was taken, not merely one that
    # was reported at some time; and the late ways, once reported, are taken.
    world = fork_world()
    world.late.update({"A": ("left",), "B": ("up",), "C": ("on",)})
    world.failing.add(("C", "back"))  # on the first visit to C its only way: C is stuck until "on" shows
    lrn = learner(world, seed, epsilon=0.5)
    lrn.learn(30)
    assert len(world.reported_before) == len(world.log)
    for (kind, place, direction), reported in zip(world.log, world.reported_before, strict=True):
        if kind == "back":  # "back" is taken at penalty states only, which report no directions
            assert world.kinds[place] is StateKind.PENALTY, (kind, place, direction)
        else:
            assert direction in reported, (kind, place, direction, reported)
    taken = {entry[1:] for entry in world.log}
    assert {("A", "left"), ("B", "up"), ("C", "on")} <= taken
    assert sum(entry[1:] == ("C", "back") for entry in world.log) == 2  # dropped after max_failures


def test_episode_stats_add_up() -> None:
    world = fork_world()
    lrn = learner(world, 1)
    stats = lrn.run_episode()
    edges = [e for e in world.log]
    assert stats.actions == len(edges)
    assert stats.path[0] == 0
    assert lrn.graph.states[stats.path[-1]].kind is StateKind.TARGET
    assert len(stats.path) == stats.actions + 1
    moves = {("A", "left"): 2, ("A", "right"): 4, ("B", "up"): 3, ("B", "down"): 2, ("B", "back"): 4}
    moves |= {("C", "on"): 2, ("C", "back"): 2, ("P", "left"): 2}
    assert stats.moves == sum(moves[(p, d)] for _, p, d in world.log)
    assert stats.duration == pytest.approx(0.5 * stats.moves)
    assert stats.new_states == len(lrn.graph)
    assert lrn.run_episode().new_states <= len(lrn.graph) - stats.new_states


def test_failing_action_is_dropped_and_the_target_still_reached() -> None:
    world = fork_world()
    world.failing.add(("B", "up"))
    lrn = learner(world, 2, max_failures=2)
    history = lrn.learn(40)
    tries = [entry for entry in world.log if entry[1:] == ("B", "up")]
    assert len(tries) == 2
    b = next(s for s in lrn.graph.states if s.place == "B")
    up = next(a for a in b.actions if a.direction == "up")
    assert up.dropped
    assert up.failures == 2
    assert up.edge is None
    assert sum(h.failures for h in history) == 2
    assert named_path(lrn) == [("A", "right"), ("B", "down"), ("C", "on")]


def test_later_arrival_grows_the_action_list() -> None:
    world = fork_world()
    world.late["B"] = ("up",)  # the first probe at B misses the short way
    lrn = learner(world, 4)
    lrn.learn(1)
    b = next(s for s in lrn.graph.states if s.place == "B")
    assert "up" not in [a.direction for a in b.actions]
    lrn.learn(1000)
    b = next(s for s in lrn.graph.states if s.place == "B")
    assert sorted(str(a.direction) for a in b.actions) == ["back", "down", "up"]
    assert len(lrn.q.values(b.id)) == 3
    assert named_path(lrn) == [("A", "right"), ("B", "up")]


def test_a_known_edge_that_arrives_elsewhere_fails_and_ends_the_episode() -> None:
    # Once A → right → B is known, its replay slips into C: a failure of A's right (cost and strike),
    # nothing of C merged into B (whose list would gain C's "on"), and the episode ends at once, since
    # the part is not where the graph says (the next action would start from the wrong place).
    world = fork_world()
    lrn = learner(world, 3, epsilon=0.0)
    lrn.learn(5)
    assert named_path(lrn) == [("A", "right"), ("B", "up")]
    graph_before, q_before = lrn.graph.to_dict(), lrn.q.to_dict()
    world.slips[("execute", "A", "right")] = "C"
    world.log.clear()
    stats = lrn.run_episode()
    assert world.log == [("execute", "A", "right")]
    assert (stats.actions, stats.failures, stats.reached_target, stats.path) == (1, 1, False, (0,))
    right = [a.direction for a in lrn.graph.states[0].actions].index("right")
    expected = copy.deepcopy(graph_before)
    expected["states"][0]["actions"][right]["failures"] = 1
    assert lrn.graph.to_dict() == expected  # no state, action or edge changed but the strike
    q_right = q_before["values"][0][right]  # a failure's update, bootstrapped from A's next choice
    assert lrn.q.get(0, right) == pytest.approx(q_right + 0.5 * (-10.0 + 0.9 * q_right - q_right))
    del world.slips[("execute", "A", "right")]
    assert lrn.run_episode().reached_target  # reset() puts the part back; learning goes on


def test_a_back_that_arrives_elsewhere_fails_and_ends_the_episode() -> None:
    world = fork_world()
    lrn = DeadEndFirst(world, LearningConfig(epsilon=0.0), np.random.default_rng(3))
    lrn.learn(3)
    world.slips[("back", "P", "left")] = "B"  # back from the dead end slips to B instead of A
    n_actions = [len(s.actions) for s in lrn.graph.states]
    world.log.clear()
    stats = lrn.run_episode()
    assert world.log == [("execute", "A", "left"), ("back", "P", "left")]
    assert (stats.failures, stats.reached_target) == (1, False)
    p = next(s for s in lrn.graph.states if s.place == "P")
    assert stats.path == (0, p.id)
    assert p.actions[0].failures == 1
    assert [len(s.actions) for s in lrn.graph.states] == n_actions  # B's ways not merged into A


class PrimedArrivals(ToyWorld):
    """A toy world whose replays report their end with a prime ("B'"), which its same_place takes for
    the same state: a lower level that matches places within a tolerance."""

    def execute(self, edge: ToyEdge) -> Transition[str, str, ToyEdge]:
        tr = super().execute(edge)
        obs = tr.arrival
        return dataclasses.replace(tr, arrival=Observation(obs.place + "'", obs.kind, obs.directions))

    def same_place(self, a: str, b: str) -> bool:
        return a.rstrip("'") == b.rstrip("'")


def test_arrivals_are_matched_by_the_lower_levels_own_same_place() -> None:
    world = fork_world()
    primed = PrimedArrivals(world.start, world.links, world.kinds)
    lrn = learner(primed, 3)
    history = lrn.learn(60)
    assert any(kind == "execute" for kind, _, _ in primed.log)
    assert sum(h.failures for h in history) == 0
    assert all(h.reached_target for h in history)


def test_max_actions_ends_an_episode_without_a_target() -> None:
    # The way to the target always fails but is never dropped: something is left to try, for ever.
    world = ToyWorld(
        start="A",
        links={"A": {"x": ("B", 1), "t": ("T", 1)}, "B": {"y": ("A", 1)}},
        kinds={"A": StateKind.START, "B": StateKind.DECISION, "T": StateKind.TARGET},
        failing={("A", "t")},
    )
    stats = learner(world, max_actions=25, max_failures=1000).run_episode()
    assert stats.actions == 25
    assert not stats.reached_target


def test_an_episode_ends_once_nothing_is_left_to_explore_and_no_target_is_known() -> None:
    # A search that cannot free the part: two states that lead only to each other. Once both ways are
    # explored no choice can get out; the episode spent its max_actions (10 000 by default: hours on
    # a robot) shuttling between them before.
    world = ToyWorld(
        start="A",
        links={"A": {"x": ("B", 1)}, "B": {"y": ("A", 1), "z": ("P", 1)}},
        kinds={"A": StateKind.START, "B": StateKind.DECISION, "P": StateKind.PENALTY},
    )
    lrn = learner(world, 0)
    first = lrn.run_episode()
    assert not first.reached_target
    assert first.actions < 10  # every way explored (the dead end's back included), then it stops
    assert {entry[1:] for entry in world.log if entry[0] == "explore"} == {("A", "x"), ("B", "y"), ("B", "z")}
    assert lrn.exhausted
    assert lrn.run_episode().actions == 0  # and every later episode stops at once
    # a way found later (a probe that missed it) opens the search again
    world.links["A"]["t"] = ("T", 1)
    world.kinds["T"] = StateKind.TARGET
    assert any(lrn.run_episode().reached_target for _ in range(20))
    assert not lrn.exhausted


def test_an_action_dropped_before_it_was_explored_leaves_nothing_to_explore() -> None:
    # A's "t" always fails, so it is dropped unexplored after max_failures; with A ↔ B explored there is
    # then nothing left to explore and no target known: the search is exhausted, and the episode stops
    # there instead of shuttling between A and B for its max_actions.
    world = ToyWorld(
        start="A",
        links={"A": {"x": ("B", 1), "t": ("T", 1)}, "B": {"y": ("A", 1)}},
        kinds={"A": StateKind.START, "B": StateKind.DECISION, "T": StateKind.TARGET},
        failing={("A", "t")},
    )
    lrn = learner(world, 0, max_failures=2, max_actions=500)
    stats = lrn.learn(10)
    t = next(a for a in lrn.graph.states[0].actions if a.direction == "t")
    assert t.dropped
    assert t.edge is None
    assert lrn.exhausted
    assert sum(h.actions for h in stats) < 30  # a few explorations, two failures, then nothing
    assert lrn.run_episode().actions == 0


def test_greedy_path_is_undetermined_through_an_unexplored_best_action() -> None:
    lrn = learner(fork_world(), 0)
    assert lrn.greedy_path() is None  # nothing learned yet
    lrn.learn(40)
    assert lrn.greedy_path() is not None
    b = next(s for s in lrn.graph.states if s.place == "B")
    best = int(np.argmax(lrn.q.values(b.id)))
    other = next(i for i in range(len(b.actions)) if i != best)
    lrn.q.set(b.id, other, lrn.q.get(b.id, best) + 1.0)  # best is now another action...
    b.actions[other].edge, b.actions[other].destination = None, None  # ...and unexplored
    assert lrn.greedy_path() is None
    assert lrn.greedy_routes() is None


def fork_learner(b_values: list[float]) -> HierarchicalLearner[str, str, ToyEdge]:
    """fork_world with every edge but the dead end's explored, Q(A) = [−5, 9] and Q(C) = [10, 0]:
    A's right leads to B, whose values are ``b_values`` for (up: → T, down: → C, back: → A)."""
    world = fork_world()
    graph, q = hand_set(
        world,
        [
            (StateKind.START, "A", ["left", "right"], [-5.0, 9.0]),
            (StateKind.DECISION, "B", ["up", "down", "back"], b_values),
            (StateKind.DECISION, "C", ["on", "back"], [10.0, 0.0]),
            (StateKind.TARGET, "T", [], []),
        ],
    )
    ids = {"A": 0, "B": 1, "C": 2, "T": 3}
    for state in graph.states:
        for action in state.actions:
            direction = str(action.direction)
            to, cost = world.links[state.place][direction]
            if to in ids:
                action.edge, action.destination = ToyEdge(state.place, direction, to, cost), ids[to]
    return HierarchicalLearner(world, LearningConfig(epsilon=0.0), np.random.default_rng(0), graph=graph, q=q)


def test_greedy_path_takes_the_shortest_way_through_a_tie_whose_ways_all_get_out() -> None:
    # B's up (→ T) and down (→ C → T) tie: the ε = 0 policy tosses a coin, and either way gets out.
    lrn = fork_learner([5.0, 5.0, 0.0])
    assert lrn.greedy_routes() == [[(0, 1), (1, 0)], [(0, 1), (1, 1), (2, 0)]]
    assert lrn.greedy_path() == [(0, 1), (1, 0)]  # the skill takes the short way
    lrn.graph.states[1].actions.reverse()  # B's actions in the order back, down, up...
    for a, v in enumerate([0.0, 5.0, 5.0]):
        lrn.q.set(1, a, v)
    assert lrn.greedy_routes() == [[(0, 1), (1, 1), (2, 0)], [(0, 1), (1, 2)]]
    assert lrn.greedy_path() == [(0, 1), (1, 2)]  # ...the long way first: the short one still
    assert [lrn.graph.states[s].actions[a].direction for s, a in lrn.greedy_path() or []] == ["right", "up"]
    # The learning statistics count the longest way the coin may take: optimal only if every way is.
    assert greedy_length(lrn) == 3
    lrn.q.set(1, 1, 4.0)  # down below up: the policy is determined
    assert greedy_length(lrn) == 2


def test_greedy_path_is_undetermined_through_a_tie_with_a_way_that_does_not_get_out() -> None:
    lrn = fork_learner([5.0, 5.0, 5.0])  # B's back returns to A: that way of the tie loops
    assert lrn.greedy_routes() is None
    assert lrn.greedy_path() is None
    lrn = fork_learner([5.0, 5.0, 0.0])
    lrn.q.set(2, 1, 10.0)  # C's back to B ties with its way on: a loop again
    assert lrn.greedy_path() is None
    lrn = fork_learner([5.0, 5.0, 0.0])
    lrn.graph.states[2].actions[0].edge = lrn.graph.states[2].actions[0].destination = None
    assert lrn.greedy_path() is None  # the long way's last action is unexplored
    lrn = fork_learner([5.0, 5.0, 0.0])
    lrn.graph.states[2].kind = StateKind.PENALTY  # the long way ends in a dead end
    assert lrn.greedy_path() is None


def test_greedy_routes_follow_a_route_longer_than_python_has_frames() -> None:
    """A chain of 3000 states to the target (a long serpentine maze): the route is found, not a
    RecursionError; an unexplored way at its far end still gives None."""
    n = 3000
    places = [f"s{k}" for k in range(n)] + ["T"]
    kinds = {p: StateKind.DECISION for p in places}
    kinds["s0"], kinds["T"] = StateKind.START, StateKind.TARGET
    world = ToyWorld(start="s0", links={places[k]: {"on": (places[k + 1], 1)} for k in range(n)}, kinds=kinds)
    graph, q = hand_set(
        world, [(kinds[p], p, ["on"] if p != "T" else [], [1.0] if p != "T" else []) for p in places]
    )
    for k in range(n):
        action = graph.states[k].actions[0]
        action.edge, action.destination = ToyEdge(places[k], "on", places[k + 1], 1), k + 1
    lrn = HierarchicalLearner(world, LearningConfig(epsilon=0.0), np.random.default_rng(0), graph=graph, q=q)
    assert lrn.greedy_routes() == [[(k, 0) for k in range(n)]]
    graph.states[n - 1].actions[0].edge = graph.states[n - 1].actions[0].destination = None
    assert lrn.greedy_routes() is None


def test_greedy_path_skips_dropped_actions_as_the_greedy_policy_does() -> None:
    # A's y has the best value but is dropped; the ε = 0 policy takes x, and so must greedy_path.
    world = ToyWorld(
        start="A",
        links={"A": {"x": ("T", 1), "y": ("T", 1)}},
        kinds={"A": StateKind.START, "T": StateKind.TARGET},
    )
    graph, q = hand_set(
        world, [(StateKind.START, "A", ["x", "y"], [1.0, 5.0]), (StateKind.TARGET, "T", [], [])]
    )
    x, y = graph.states[0].actions
    x.edge, x.destination = ToyEdge("A", "x", "T", 1), 1
    y.failures, y.dropped = 2, True
    lrn = HierarchicalLearner(world, LearningConfig(epsilon=0.0), np.random.default_rng(0), graph=graph, q=q)
    assert lrn.greedy_path() == [(0, 0)]
    q.set(0, 1, 1.0)  # a tie with a dropped action is no tie for the policy
    assert lrn.greedy_path() == [(0, 0)]
    stats = lrn.run_episode()
    assert world.log == [("execute", "A", "x")]
    assert list(stats.path) == [0, 1]
    x.dropped = True  # nothing left to choose
    assert lrn.greedy_path() is None


def test_resumed_learner_continues_exactly() -> None:
    world = fork_world()
    lrn = learner(world, 5)
    lrn.learn(3)
    codec: Codec[str, str, ToyEdge] = Codec(
        encode_edge=dataclasses.asdict, decode_edge=lambda d: ToyEdge(**d)
    )
    saved = json.loads(json.dumps({"graph": lrn.graph.to_dict(codec), "q": lrn.q.to_dict()}))
    rng_state = copy.deepcopy(lrn.rng.bit_generator.state)

    graph = DisassemblyGraph.from_dict(saved["graph"], codec)
    assert graph.to_dict(codec) == lrn.graph.to_dict(codec)
    rng = np.random.default_rng()
    rng.bit_generator.state = rng_state
    resumed = HierarchicalLearner(fork_world(), lrn.config, rng, graph=graph, q=QTable.from_dict(saved["q"]))
    assert resumed.learn(5) == lrn.learn(5)
    assert resumed.q.to_dict() == lrn.q.to_dict()
    assert resumed.graph.to_dict(codec) == lrn.graph.to_dict(codec)


def test_resume_refuses_a_q_table_of_another_graph() -> None:
    lrn = learner(fork_world(), 0)
    lrn.learn(2)
    q = QTable()
    q.add_state(1)
    with pytest.raises(InputError, match="does not match"):
        HierarchicalLearner(fork_world(), lrn.config, np.random.default_rng(0), graph=lrn.graph, q=q)


def test_reset_to_another_start_is_refused() -> None:
    lrn = learner(fork_world(), 0)
    lrn.learn(1)
    other = fork_world()
    other.start = "B"
    lrn.lower = other
    with pytest.raises(Exception, match="expected the learned start"):
        lrn.run_episode()


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("alpha", 0.0),
        ("alpha", 1.5),
        ("gamma", 0.0),
        ("gamma", 1.0),  # Eq. 2: 0 < γ < 1; with γ = 1 the values have no bound (a failing loop grows them)
        ("gamma", 2.0),
        ("gamma", 1 - 1e-9),  # 10 / (1 − γ) = 1e10: beyond what a skill file may hold
        ("epsilon", -0.1),
        ("epsilon", 1.1),
        ("reward_target", float("nan")),
        ("reward_penalty", "x"),
        ("reward_failure", True),
        ("max_actions", 0),
        ("max_actions", 2.5),
        ("max_failures", 0),
        ("reward_penalty", -1.7e308),  # finite, but Q would overflow to -inf and the skill not be written
        ("initial_q", 1e7),
        ("initial_q_way_back", -1e7),
    ],
)
def test_config_names_the_bad_field(field: str, value: object) -> None:
    with pytest.raises(InputError, match=rf"^{field} = .*: expected "):
        LearningConfig(**{field: value})  # type: ignore[arg-type]


def test_config_defaults_are_the_papers() -> None:
    cfg = LearningConfig()
    assert (cfg.alpha, cfg.gamma, cfg.epsilon) == (0.5, 0.9, 0.05)
    assert (cfg.reward_target, cfg.reward_penalty) == (10.0, -10.0)
    assert LearningConfig(**cfg.to_dict()) == cfg


def bayonet_world() -> ToyWorld:
    """The bulb's graph (paper Fig. 5): start → decision; decision → target or → dead end."""
    return ToyWorld(
        start="start",
        links={"start": {"turn": ("junction", 30)}, "junction": {"up": ("out", 12), "on": ("dead", 20)}},
        kinds={"junction": StateKind.DECISION, "out": StateKind.TARGET, "dead": StateKind.PENALTY},
    )


@pytest.mark.parametrize("seed", range(20))
def test_optimistic_initial_values_discover_the_whole_graph_and_still_converge(seed: int) -> None:
    # Q₀ above the largest return: every way on is tried once before exploiting, so the dead end is
    # found in every run, and the greedy path is the 2-step one after at most the second episode.
    lrn = learner(bayonet_world(), seed, initial_q=11.0)
    paths = []
    for _ in range(6):
        lrn.run_episode()
        paths.append(named_path(lrn))
    assert sorted(s.kind.value for s in lrn.graph.states) == ["decision", "penalty", "start", "target"]
    assert paths[1] == [("start", "turn"), ("junction", "up")]
    assert all(p == paths[1] for p in paths[1:])


def test_zero_initial_values_often_miss_the_dead_end() -> None:
    # The paper's Q₀ = 0: once the exit has paid, the dead end is tried only through ε.
    missed = 0
    for seed in range(40):
        lrn = learner(bayonet_world(), seed)
        lrn.learn(6)
        missed += all(s.kind is not StateKind.PENALTY for s in lrn.graph.states)
    assert 8 <= missed <= 32  # about half of the runs


def test_q_table_keeps_its_initial_value() -> None:
    table = QTable(11.0)
    s = table.add_state(2)
    table.grow(s, 1)
    assert table.row(s) == [11.0, 11.0, 11.0]
    back = QTable.from_dict(json.loads(json.dumps(table.to_dict())))
    assert back.initial == 11.0
    assert back.row(s) == table.row(s)


class _BayonetWithWayBack(ToyWorld):
    """The bulb's graph: start -up-> junction; junction: left (dead end), right (out), down (the way
    back, reported as such)."""

    def observe(self, place: str):  # type: ignore[no-untyped-def]
        obs = super().observe(place)
        return dataclasses.replace(obs, way_back="down") if place == "D" else obs


def _bayonet_graph() -> tuple[dict[str, dict[str, tuple[str, int]]], dict[str, StateKind]]:
    links = {"S": {"up": ("D", 3)}, "D": {"left": ("P", 2), "right": ("T", 4), "down": ("S", 3)}}
    kinds = {"S": StateKind.START, "D": StateKind.DECISION, "P": StateKind.PENALTY, "T": StateKind.TARGET}
    return links, kinds


def _bayonet() -> _BayonetWithWayBack:
    return _BayonetWithWayBack("S", *_bayonet_graph())


@pytest.mark.parametrize("way_back_q", [None, 0.0])
def test_optimism_need_not_try_a_way_back_whose_outcome_is_known(way_back_q: float | None) -> None:
    cfg = LearningConfig(epsilon=0.0, initial_q=11.0, initial_q_way_back=way_back_q)
    world = _bayonet()
    learner = HierarchicalLearner(world, cfg, np.random.default_rng(0))
    lengths = []
    for _ in range(6):
        learner.run_episode()
        path = learner.greedy_path()
        lengths.append(-1 if path is None else len(path))
    tried_back = ("explore", "D", "down") in world.log
    d = next(s for s in learner.graph.states if s.place == "D")
    assert {a.direction for a in d.actions} == {"left", "right", "down"}  # still an action
    dead_end_found = any(s.kind is StateKind.PENALTY for s in learner.graph.states)
    assert dead_end_found  # optimism still tries every way on
    if way_back_q is None:
        assert tried_back  # Q0 = 11 tries it once: a roll-out whose greedy path goes back first
        assert -1 in lengths[lengths.index(2) :], lengths  # the two-step greedy path is lost meanwhile
    else:
        assert not tried_back
        back = next(i for i, a in enumerate(d.actions) if a.direction == "down")
        assert learner.q.row(d.id)[back] == 0.0
        first = lengths.index(2)
        assert all(n == 2 for n in lengths[first:]), lengths  # once two steps, always two steps


class _CoarseBayonet(_BayonetWithWayBack):
    """The bayonet whose directions all count as one for ``same_direction`` (a coarse tolerance): the
    way back must still be told from the ways on by which direction the lower level names."""

    def same_direction(self, a: str, b: str) -> bool:
        return True


def test_the_known_way_back_is_the_direction_reported_not_the_nearest_one() -> None:
    cfg = LearningConfig(epsilon=0.0, initial_q=11.0, initial_q_way_back=0.0)
    learner = HierarchicalLearner(_CoarseBayonet("S", *_bayonet_graph()), cfg, np.random.default_rng(0))
    learner.run_episode()
    d = next(s for s in learner.graph.states if s.place == "D")
    values = {a.direction: learner.q.get(d.id, i) for i, a in enumerate(d.actions)}
    assert values["down"] == 0.0  # the way back, at its own Q0
    assert values["left"] != 0.0 or values["right"] != 0.0  # the ways on started at 11, not 0


class _ArrayBayonet:
    """The bayonet of :class:`_BayonetWithWayBack` with numpy unit vectors for directions (whose ``==``
    is an array, not a bool), the way back being one of the direction objects it reports."""

    VECTORS: ClassVar[dict[str, tuple[float, float]]] = {
        "up": (0.0, 1.0),
        "down": (0.0, -1.0),
        "left": (-1.0, 0.0),
        "right": (1.0, 0.0),
    }

    def __init__(self, copies: bool = False) -> None:
        self.world = _bayonet()
        self.copies = copies

    def _vectors(self, obs: Observation[str, str]) -> Observation[str, np.ndarray]:
        arrays = tuple(np.array(self.VECTORS[d]) for d in obs.directions)
        back = next((a for a, d in zip(arrays, obs.directions, strict=True) if d == obs.way_back), None)
        if back is not None and self.copies:
            back = back.copy()  # an equal array, not the same object
        return Observation(obs.place, obs.kind, arrays, way_back=back)

    def _name(self, direction: np.ndarray) -> str:
        return next(n for n, v in self.VECTORS.items() if np.allclose(v, direction))

    def _tr(self, tr: Transition[str, str, ToyEdge]) -> Transition[str, np.ndarray, ToyEdge]:
        return dataclasses.replace(tr, arrival=self._vectors(tr.arrival))  # type: ignore[arg-type]

    def reset(self) -> Observation[str, np.ndarray]:
        return self._vectors(self.world.reset())

    def explore(self, place: str, direction: np.ndarray) -> Transition[str, np.ndarray, ToyEdge]:
        return self._tr(self.world.explore(place, self._name(direction)))

    def execute(self, edge: ToyEdge) -> Transition[str, np.ndarray, ToyEdge]:
        return self._tr(self.world.execute(edge))

    def back(self, edge: ToyEdge) -> Transition[str, np.ndarray, ToyEdge]:
        return self._tr(self.world.back(edge))

    def same_place(self, a: str, b: str) -> bool:
        return a == b

    def same_direction(self, a: np.ndarray, b: np.ndarray) -> bool:
        return bool(np.allclose(a, b))


@pytest.mark.parametrize("copies", [False, True])
def test_the_way_back_is_found_among_directions_whose_equality_is_an_array(copies: bool) -> None:
    # The learner found the way back with ``d == back``, which for numpy directions is an array:
    # "The truth value of an array ... is ambiguous" (whether the way back is one of the direction
    # objects or an equal copy).
    cfg = LearningConfig(epsilon=0.0, initial_q=11.0, initial_q_way_back=0.0)
    learner = HierarchicalLearner(_ArrayBayonet(copies), cfg, np.random.default_rng(0))
    learner.learn(3)
    d = next(s for s in learner.graph.states if s.place == "D")
    back = next(i for i, a in enumerate(d.actions) if np.allclose(a.direction, (0.0, -1.0)))
    assert learner.q.get(d.id, back) == 0.0
    assert len(learner.greedy_path() or ()) == 2


def test_a_way_back_that_is_not_one_of_the_directions_is_refused() -> None:
    class Stray(ToyWorld):
        def observe(self, place: str):  # type: ignore[no-untyped-def]
            obs = super().observe(place)
            return dataclasses.replace(obs, way_back="sideways") if place == "D" else obs

    cfg = LearningConfig(epsilon=0.0, initial_q=11.0, initial_q_way_back=0.0)
    learner = HierarchicalLearner(Stray("S", *_bayonet_graph()), cfg, np.random.default_rng(0))
    with pytest.raises(TakeapartError, match=r"the way back 'sideways', which is not one of its directions"):
        learner.run_episode()


def test_values_stay_within_the_bound_the_config_promises() -> None:
    # The skill file refuses |Q| > MAX_Q as corrupt, so the learner must never write one: a start whose
    # every way fails, under the largest rewards and γ the config accepts, still keeps within
    # max |r| / (1 − γ). (With γ = 1, once accepted, one episode took Q to −1.25e9.)
    from takeapart.learning.hierarchical import MAX_Q

    gamma = 0.998
    config = dict(reward_failure=-1e6, reward_penalty=-1e6, reward_target=1e6, gamma=gamma, alpha=0.5)
    world = fork_world()
    world.failing.update({("A", "right"), ("A", "left")})
    lrn = learner(world, 0, max_failures=5000, max_actions=10_000, **config)
    lrn.learn(1)
    worst = max(abs(v) for s in range(len(lrn.graph.states)) for v in lrn.q.row(s))
    assert worst > 1e8  # the failures did drive the values far below the rewards
    assert worst <= 1e6 / (1 - gamma) <= MAX_Q


def test_a_skill_is_not_made_from_a_learner_over_another_lower_level() -> None:
    # It was made, and save_skill then failed with "'str' object has no attribute 'to_list'".
    from takeapart.control.explorer_config import ExplorerConfig
    from takeapart.skill import skill_from_learner
    from takeapart.tasks import task_from_dict

    task = task_from_dict({"task": {"scene": "bulb", "search": ["z", "rz"]}})
    learner = HierarchicalLearner(fork_world(), task.learning, np.random.default_rng(0))
    learner.learn(1)
    with pytest.raises(InputError, match="state 0 holds a ToyEdge; expected the compliant explorer's Pose"):
        skill_from_learner(task, learner, explorer=ExplorerConfig())


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (
            (fork_world(), {"alpha": 0.5}, np.random.default_rng(0)),
            "config is a dict; expected a LearningConfig",
        ),
        ((fork_world(), LearningConfig(), 0), "rng is a int; expected a numpy Generator"),
        ((object(), LearningConfig(), np.random.default_rng(0)), "lacks reset, explore, execute, back"),
    ],
)
def test_the_learner_names_a_wrong_argument(args, expected) -> None:
    # These were AttributeErrors deep inside (e.g. "'int' object has no attribute 'random'" at the
    # first ε-greedy draw).
    with pytest.raises(InputError, match=expected):
        HierarchicalLearner(*args)


def test_a_numpy_integer_is_taken_as_an_int() -> None:
    config = LearningConfig(max_actions=np.int64(5), max_failures=np.int32(2))
    assert (config.max_actions, config.max_failures) == (5, 2)
    assert type(config.max_actions) is int  # JSON-ready
    assert type(config.max_failures) is int
    assert len(learner(fork_world()).learn(np.int64(3))) == 3  # type: ignore[arg-type]


def test_a_numpy_float_is_taken_as_a_float() -> None:
    config = LearningConfig(alpha=np.float32(0.5), gamma=np.float64(0.9))
    assert (config.alpha, config.gamma) == (0.5, 0.9)
    assert type(config.alpha) is float  # JSON-ready


@pytest.mark.parametrize("reported", [StateKind.DECISION, StateKind.PENALTY])
def test_the_first_state_is_the_start_whatever_kind_reset_reports(reported: StateKind) -> None:
    """A lower level that cannot tell its start from a decision (the pin in a mid-corridor cell) may
    report it as one: state 0 is still the start, the kind the skill file and the plots rely on, and the
    episode begins from its ways as any start's (forcing the kind survived every test before)."""

    class UnlabelledStart(ToyWorld):
        def reset(self) -> Observation[str, str]:
            return dataclasses.replace(super().reset(), kind=reported)

    world = fork_world()
    lrn = learner(UnlabelledStart(world.start, world.links, world.kinds), 0)
    stats = lrn.run_episode()
    start = lrn.graph.states[0]
    assert (start.place, start.kind) == ("A", StateKind.START)
    assert [a.direction for a in start.actions] == ["left", "right"]
    assert stats.reached_target
    assert [s.kind for s in lrn.graph.states].count(StateKind.START) == 1
