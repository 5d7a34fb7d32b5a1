"""Hierarchical learning of a disassembly policy: Algorithm 1 of the paper, over a :class:`LowerLevel`.

The upper level decides only at key states; the lower level (a corridor follower on a grid, the
compliant explorer on a robot) moves between them, discovers them and records the edges. The learner
knows nothing of either: it sees places, directions and opaque edges (Table I). A flat learner is the
same code over a lower level for which every cell is a key state.

One episode (Algorithm 1, lines 2-21, with method.md §2):

1. ``reset()`` the lower level to the start state; choose a_0 ε-greedily (Eq. 3).
2. Take a_k: explore it if unexplored (lines 4-8), else execute its edge (line 10); at a penalty state
   the only action is "back", which reverses the edge the state was entered by (line 18).
3. On arrival, find the state among the known ones or add it with its detected directions (lines
   11-13); reward it (lines 14-20); choose a_{k+1} ε-greedily, then update Q(s_k, a_k) by Eq. 2 (line
   21). At the target the episode ends with Q += α (r − Q).

A failed motion (the lower level's ``ok`` False) leaves the part where it was, costs ``reward_failure``
and counts against the action; an action that failed ``max_failures`` times is dropped.

A known edge (or "back") must arrive at the state it is known to lead to, as the lower level's own
``same_place`` judges. If it reports success elsewhere (a slip into another corridor, a drifted pose),
the step counts as a failure of the action (the same cost and strike), nothing of the arrival is merged
into the graph, and the episode ends there: the part is not where the graph says, and only ``reset()``
brings it back to a known state.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any, Generic, TypeVar, cast

import numpy as np

from takeapart.config import plain_fields
from takeapart.errors import InputError, TakeapartError
from takeapart.learning.graph import DisassemblyGraph
from takeapart.learning.protocol import LowerLevel, Observation, StateKind, Transition
from takeapart.learning.sarsa import QTable, epsilon_greedy, sarsa_update

__all__ = ["EpisodeStats", "HierarchicalLearner", "LearningConfig", "greedy_routes"]

P = TypeVar("P")
D = TypeVar("D")
E = TypeVar("E")


MAX_VALUE = 1e6
"""Largest magnitude of a reward or an initial value (the defaults are ±10)."""
MAX_Q = 1e9
"""Largest magnitude a Q value can reach. Each update of Eq. 2 moves Q(s, a) a fraction α ≤ 1 of the way
to r + γ Q′, so by induction no value ever leaves ±max(|Q₀|, max |r| / (1 − γ)); a configuration
whose bound exceeds this is refused, and a skill file holding a larger value is corrupt."""


@dataclass(frozen=True)
class LearningConfig:
    """Parameters of the upper level (method.md §2; defaults are the paper's where it gives them)."""

    alpha: float = 0.5
    """Learning gain α of Eq. 2, in (0, 1]."""
    gamma: float = 0.9
    """Discount factor γ of Eq. 2, in (0, 1) as the paper has it; with the rewards it bounds every value
    (``MAX_Q``)."""
    epsilon: float = 0.05
    """Exploration rate ε of Eq. 3, in [0, 1] (the paper: 5 %)."""
    reward_target: float = 10.0
    """Reward on arriving at the target state (the part is out)."""
    reward_penalty: float = -10.0
    """Reward on arriving at a penalty state (no way on but back)."""
    reward_failure: float = -10.0
    """Reward for a failed motion (stuck, time or force limit); the part stays where it was."""
    max_actions: int = 10_000
    """Upper bound on high-level actions per episode, so that no episode runs forever; an episode cut
    off here ends with ``reached_target`` False."""
    max_failures: int = 2
    """An action that failed this often is dropped from its state's choices."""
    initial_q: float = 0.0
    """Q₀, the value of an action before its first update (the paper: 0). A value above the largest
    return (``reward_target``) is optimism in the face of uncertainty: the greedy choice then tries
    every admissible direction of a state once before it exploits, so a short graph is discovered
    whole (the bulb's dead end) instead of only where ε happens to lead."""
    initial_q_way_back: float | None = None
    """Q₀ of a new decision's way back, where the lower level reports which direction it is
    (``Observation.way_back``); None: ``initial_q`` like every action. With an optimistic ``initial_q``
    the way back would be tried once too, though its outcome (the state the part came from) is known:
    a detour that costs a roll-out its greedy path (the bulb: 19 of 20 runs lost the two-step path for
    one roll-out)."""

    def __post_init__(self) -> None:
        plain_fields(self)  # a numpy number is as good as a Python one

        def bad(name: str, expected: str) -> InputError:
            # The form of every task-file message: the [learning] table names itself in front.
            return InputError(f"{name} = {getattr(self, name)!r}: expected {expected}")

        for name in (
            "alpha",
            "gamma",
            "epsilon",
            "reward_target",
            "reward_penalty",
            "reward_failure",
            "initial_q",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise bad(name, "a finite number")
            if abs(value) > MAX_VALUE:
                raise bad(name, f"a number within ±{MAX_VALUE:g}")
        for name in ("max_actions", "max_failures"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise bad(name, "an integer >= 1")
        if not 0.0 < self.alpha <= 1.0:
            raise bad("alpha", "a number in (0, 1]")
        if not 0.0 < self.gamma < 1.0:
            raise bad("gamma", "a number in (0, 1)")
        if not 0.0 <= self.epsilon <= 1.0:
            raise bad("epsilon", "a number in [0, 1]")
        back = self.initial_q_way_back
        if back is not None and (
            isinstance(back, bool)
            or not isinstance(back, int | float)
            or not math.isfinite(back)
            or abs(back) > MAX_VALUE
        ):
            raise bad("initial_q_way_back", f"a number within ±{MAX_VALUE:g} or none")
        reward = max(abs(self.reward_target), abs(self.reward_penalty), abs(self.reward_failure))
        if reward / (1.0 - self.gamma) > MAX_Q:
            raise bad(
                "gamma",
                f"max |reward| / (1 - gamma) within ±{MAX_Q:.0e}, the bound of every value (with rewards "
                f"up to {reward:g} it is {reward / (1.0 - self.gamma):.3g})",
            )

    def to_dict(self) -> dict[str, Any]:
        """The fields as plain data (the ``[learning]`` table of a task file)."""
        return asdict(self)


@dataclass(frozen=True)
class EpisodeStats:
    """What one episode took and found."""

    actions: int
    """High-level decisions taken (explore, execute or back), failed ones included."""
    moves: int
    """Elementary moves made, the sum of the transitions' ``moves`` (cells on a grid)."""
    duration: float
    """Time taken, the sum of the transitions' ``duration`` (0 on a grid)."""
    reached_target: bool
    """False when the episode was cut off by ``max_actions``, got stuck (every action dropped), ended
    because a known edge arrived elsewhere than at its known end, or stopped with nothing left to explore
    and no target known (:attr:`HierarchicalLearner.exhausted`)."""
    path: tuple[int, ...]
    """Ids of the states passed, from the start; a failed motion adds nothing."""
    new_states: int
    """States discovered during the episode."""
    failures: int
    """Failed motions during the episode."""

    def to_dict(self) -> dict[str, Any]:
        """The fields as plain data (a skill keeps its run's episodes, to resume it)."""
        return {**asdict(self), "path": list(self.path)}

    @classmethod
    def from_dict(cls, data: Any, where: str = "episode") -> EpisodeStats:
        """Inverse of :meth:`to_dict`; InputError naming ``where`` and the field that is wrong."""
        if not isinstance(data, dict):
            raise InputError(f"{where}: {type(data).__name__}, expected a mapping")
        names = [f.name for f in dataclasses.fields(cls)]
        if sorted(data) != sorted(names):
            raise InputError(f"{where}: keys {sorted(data)}, expected {sorted(names)}")

        def count(value: Any) -> bool:
            return isinstance(value, int) and not isinstance(value, bool) and value >= 0

        for name in ("actions", "moves", "new_states", "failures"):
            if not count(data[name]):
                raise InputError(f"{where}.{name}: {data[name]!r}, expected a count >= 0")
        duration = data["duration"]
        number = isinstance(duration, int | float) and not isinstance(duration, bool)
        if not (number and 0 <= duration < math.inf):
            raise InputError(f"{where}.duration: {duration!r}, expected a finite number >= 0")
        if not isinstance(data["reached_target"], bool):
            raise InputError(f"{where}.reached_target: {data['reached_target']!r}, expected true or false")
        path = data["path"]
        if not isinstance(path, list) or not all(count(s) for s in path):
            raise InputError(f"{where}.path: {path!r:.60}, expected a list of state ids")
        return cls(**{**data, "duration": float(duration), "path": tuple(path)})


def _equal(a: object, b: object) -> bool:
    """``a == b`` as a bool, also for numpy arrays (whose ``==`` is an array)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.array_equal(cast(Any, a), cast(Any, b)))
    return bool(a == b)


_LOWER_LEVEL_MEMBERS = ("reset", "explore", "execute", "back", "same_place", "same_direction")
"""What :class:`~takeapart.learning.protocol.LowerLevel` asks of a lower level."""


class HierarchicalLearner(Generic[P, D, E]):
    """Algorithm 1: SARSA over a graph of key states that a :class:`LowerLevel` discovers.

    Pass ``graph`` and ``q`` to resume from saved data (they must describe the same states and action
    lists); otherwise the graph starts with the start state found by the first ``reset()``.
    """

    def __init__(
        self,
        lower: LowerLevel[P, D, E],
        config: LearningConfig,
        rng: np.random.Generator,
        *,
        graph: DisassemblyGraph[P, D, E] | None = None,
        q: QTable | None = None,
    ) -> None:
        if (graph is None) != (q is None):
            raise InputError("HierarchicalLearner: pass both graph and q to resume, or neither")
        if not isinstance(config, LearningConfig):
            raise InputError(
                f"HierarchicalLearner: config is a {type(config).__name__}; expected a LearningConfig"
            )
        if not callable(getattr(rng, "random", None)):  # all the learner draws (a Generator's random())
            raise InputError(
                f"HierarchicalLearner: rng is a {type(rng).__name__}; expected a numpy Generator "
                "(np.random.default_rng(seed))"
            )
        missing = [m for m in _LOWER_LEVEL_MEMBERS if not callable(getattr(lower, m, None))]
        if missing:
            raise InputError(
                f"HierarchicalLearner: the lower level ({type(lower).__name__}) lacks {', '.join(missing)}; "
                "expected the LowerLevel protocol (takeapart.learning.protocol)"
            )
        self.lower = lower
        self.config = config
        self.rng = rng
        self.graph: DisassemblyGraph[P, D, E] = graph if graph is not None else DisassemblyGraph()
        self.q: QTable = q if q is not None else QTable(config.initial_q)
        if len(self.q) != len(self.graph) or any(
            self.q.n_actions(s.id) != len(s.actions) for s in self.graph.states
        ):
            raise InputError("HierarchicalLearner: the Q table does not match the graph's action lists")
        # States with a dropped action, so that choosing elsewhere skips the filtering.
        self._with_dropped = {s.id for s in self.graph.states if any(a.dropped for a in s.actions)}
        # Rewards on arrival (Algorithm 1, lines 14-20); any other kind of state gives 0.
        self._rewards = {StateKind.TARGET: config.reward_target, StateKind.PENALTY: config.reward_penalty}
        # The directions last merged into each state (see _merge).
        self._merged: dict[int, tuple[D, ...]] = {}
        # Whether a target is known, and how many actions are neither explored nor dropped: with no
        # target and nothing left to explore no episode can get out (see run_episode).
        self._target_known = any(st.kind is StateKind.TARGET for st in self.graph.states)
        self._unexplored = sum(
            a.direction is not None and a.destination is None and not a.dropped
            for st in self.graph.states
            for a in st.actions
        )

    # -- one episode ---------------------------------------------------------------------------------

    def run_episode(self) -> EpisodeStats:
        """Run one episode from the start until the target, ``max_actions``, or no action is left; or
        until no target is known and every action of every state is explored or dropped, from where
        no choice can get out (a search that cannot free the part, which would otherwise spend its
        ``max_actions`` shuttling between the dead ends it knows)."""
        cfg = self.config
        states, lower, q = self.graph.states, self.lower, self.q  # the loop below is the hot path
        n_states_before = len(states)
        s = self._start(lower.reset())
        path = [s]
        actions = moves = failures = 0
        duration = 0.0
        reached = False
        # The edge by which the current state was entered and the state it came from: what "back"
        # reverses at a penalty state (a penalty is only ever entered from a state with choices).
        incoming: tuple[E, int] | None = None
        a = self._choose(s)
        while a is not None and actions < cfg.max_actions:
            if not self._target_known and not self._unexplored:  # self.exhausted, without its call
                break
            state = states[s]
            action = state.actions[a]
            if action.direction is None:  # "back", the only action of a penalty state
                if incoming is None:
                    raise TakeapartError(f"state {s}: 'back' chosen but the state was not entered by an edge")
                tr = lower.back(incoming[0])
            elif action.edge is None:
                tr = lower.explore(state.place, action.direction)
            else:
                tr = lower.execute(action.edge)
            actions += 1
            moves += tr.moves
            duration += tr.duration

            # A known edge, or back, must arrive where it is known to lead (the lower level judges).
            lost = False
            if tr.ok:
                if action.direction is None:
                    assert incoming is not None  # checked before the motion
                    expected: int | None = incoming[1]
                else:
                    expected = action.destination  # None for a new edge: its end is found or added below
                if expected is not None:
                    known, arrived = states[expected].place, tr.arrival.place
                    lost = arrived is not known and not lower.same_place(known, arrived)
            if not tr.ok or lost:
                # The lower level has put the part back at s (or, lost, has not arrived where it should:
                # the episode ends below): the same state, a cost, and a strike.
                failures += 1
                action.failures += 1
                if action.failures >= cfg.max_failures and not action.dropped:
                    action.dropped = True
                    self._with_dropped.add(s)
                    if action.direction is not None and action.destination is None:
                        self._unexplored -= 1
                s_next, r = s, cfg.reward_failure
            else:
                if action.direction is None:
                    assert incoming is not None
                    s_next = incoming[1]
                    incoming = None
                else:
                    dest = action.destination
                    s_next = dest if dest is not None else self._explored(s, a, tr)
                    edge = action.edge
                    assert edge is not None  # set when explored
                    incoming = (edge, s)
                self._merge(s_next, tr.arrival)
                path.append(s_next)
                r = self._rewards.get(states[s_next].kind, 0.0)

            q_sa = q.get(s, a)
            if states[s_next].kind is StateKind.TARGET:
                q.set(s, a, sarsa_update(q_sa, r, 0.0, cfg.alpha, cfg.gamma))
                reached = True
                break
            # Choose a_{k+1} before updating Q(s_k, a_k): SARSA is on-policy (method.md §2).
            a_next = self._choose(s_next)
            q_next = 0.0 if a_next is None else q.get(s_next, a_next)
            q.set(s, a, sarsa_update(q_sa, r, q_next, cfg.alpha, cfg.gamma))
            if lost:
                break
            s, a = s_next, a_next

        return EpisodeStats(
            actions=actions,
            moves=moves,
            duration=duration,
            reached_target=reached,
            path=tuple(path),
            new_states=len(states) - n_states_before,
            failures=failures,
        )

    def learn(
        self, episodes: int, callback: Callable[[int, EpisodeStats], None] | None = None
    ) -> list[EpisodeStats]:
        """Run ``episodes`` episodes; call ``callback(index, stats)`` after each (index from 0)."""
        if isinstance(episodes, bool) or not isinstance(episodes, int | np.integer) or episodes < 0:
            raise InputError(f"episodes: {episodes!r}, expected an integer >= 0")
        history = []
        for i in range(episodes):
            stats = self.run_episode()
            history.append(stats)
            if callback is not None:
                callback(i, stats)
        return history

    # -- the learned policy --------------------------------------------------------------------------

    @property
    def exhausted(self) -> bool:
        """No target is known and every action of every state is explored or dropped: no episode can
        get out (:meth:`run_episode` stops there). Only a way the start reports at a later reset opens the
        search again: a lower level that reports a missed way only on arriving elsewhere is not reached."""
        return bool(self.graph.states) and not self._target_known and self._unexplored == 0

    def greedy_routes(self) -> list[list[tuple[int, int]]] | None:
        """Every route the greedy policy (ε = 0) may take from the start to the target: see
        :func:`greedy_routes`."""
        return greedy_routes(self.graph, self.q)

    def greedy_path(self) -> list[tuple[int, int]] | None:
        """The learned disassembly: ``[(state_id, action_index), ...]`` from the start to the target,
        the last action being the one that arrives there; the route a skill executes.

        The shortest (fewest actions) of :meth:`greedy_routes`, the first in action order among equally
        short ones: where the ε = 0 policy would toss a coin between equally valued ways that all
        get out, the skill takes the shortest, deterministically. None when some way of the greedy
        policy does not reach the target (see :func:`greedy_routes`).
        """
        routes = self.greedy_routes()
        return None if routes is None else min(routes, key=len)

    # -- helpers -------------------------------------------------------------------------------------

    def _start(self, obs: Observation[P, D]) -> int:
        """The id of the start state (0), adding it on the first episode."""
        if not self.graph.states:
            sid = self._add_state(obs)
            return sid
        if not self.lower.same_place(self.graph.states[0].place, obs.place):
            raise TakeapartError(
                f"reset() reported start {obs.place!r}, expected the learned start "
                f"{self.graph.states[0].place!r}"
            )
        self._merge(0, obs)
        return 0

    def _explored(self, s: int, a: int, tr: Transition[P, D, E]) -> int:
        """Record a newly explored edge and return the state it ended in, found among the known ones or
        added with its detected directions (Algorithm 1, lines 8 and 11-13)."""
        if tr.edge is None:
            raise TakeapartError(f"state {s}, action {a}: the lower level reported success without an edge")
        obs = tr.arrival
        found = self.graph.find(obs.place, self.lower.same_place)
        if found is None:
            found = self._add_state(obs)
            back = obs.way_back
            ways = obs.kind not in (StateKind.PENALTY, StateKind.TARGET)  # else: back only, or no action
            if back is not None and self.config.initial_q_way_back is not None and ways:
                # the way back is one of the directions, and the actions are those in order: found by
                # its index, not by nearness (a way on may lie within the tolerance of it); by identity
                # first, then by value, so that directions whose == is not a bool (numpy arrays) work
                index = next((i for i, d in enumerate(obs.directions) if d is back), None)
                if index is None:  # an equal copy
                    index = next((i for i, d in enumerate(obs.directions) if _equal(d, back)), None)
                if index is None:
                    raise TakeapartError(
                        f"state {found}: the lower level reported the way back {back!r}, which is not "
                        f"one of its directions {obs.directions!r}"
                    )
                self.q.set(found, index, self.config.initial_q_way_back)
        action = self.graph.states[s].actions[a]
        action.edge = tr.edge
        action.destination = found
        self._unexplored -= 1
        return found

    def _add_state(self, obs: Observation[P, D]) -> int:
        """Add the state ``obs`` reports (the start: kind START) with its action list and Q row."""
        kind = StateKind.START if not self.graph.states else obs.kind
        sid = self.graph.add_state(kind, obs.place, obs.directions)
        actions = self.graph.states[sid].actions
        self.q.add_state(len(actions))
        self._unexplored += sum(a.direction is not None for a in actions)
        self._target_known = self._target_known or kind is StateKind.TARGET
        return sid

    def _merge(self, s: int, obs: Observation[P, D]) -> None:
        """Grow a known state's action list with directions reported there for the first time (on any
        arrival: a probe may find a way on that an earlier one missed)."""
        # A lower level that reports the very same tuple as last time has nothing new to say; skipping
        # the pairwise same_direction comparisons matters to the flat baseline's millions of arrivals.
        if self._merged.get(s) is obs.directions:
            return
        self._merged[s] = obs.directions
        added = self.graph.merge_directions(s, obs.directions, self.lower.same_direction)
        self.q.grow(s, added)
        self._unexplored += added

    def _choose(self, s: int) -> int | None:
        """a_k by ε-greedy (Eq. 3) over the state's listed, not dropped actions; None if none is left."""
        row = self.q.row(s)
        if s not in self._with_dropped:
            return epsilon_greedy(row, self.config.epsilon, self.rng) if row else None
        available = self.graph.states[s].available()
        if not available:
            return None
        return available[epsilon_greedy([row[i] for i in available], self.config.epsilon, self.rng)]


def greedy_routes(graph: DisassemblyGraph[Any, Any, Any], q: QTable) -> list[list[tuple[int, int]]] | None:
    """Every route the greedy policy (ε = 0 in Eq. 3) may take from the start (state 0) to the target,
    one per way it may break exact ties of the best values, in action order: each a list of
    ``(state_id, action_index)``, the last action arriving at the target.

    The best values are those of the actions not dropped, as for the learner's own ε = 0 choice. None
    when some way does not get there: it takes an unexplored action (its end is unknown), meets a state
    whose actions are all dropped or a penalty state (a dead end), or visits a state twice (a loop).
    An empty graph has no route either. Exact ties of positive values do occur, between equally short
    ways (a maze with a loop, two ways up a bayonet's junction).
    """
    if not graph.states:
        return None
    routes: list[list[tuple[int, int]]] = []
    # depth first, in action order, on a stack of its own (a route may pass more states than Python
    # has frames): (state, the steps to it, the states before it)
    stack: list[tuple[int, list[tuple[int, int]], frozenset[int]]] = [(0, [], frozenset())]
    while stack:
        s, steps, seen = stack.pop()
        state = graph.states[s]
        if state.kind is StateKind.TARGET:
            routes.append(steps)
            continue
        available = state.available()
        if s in seen or state.kind is StateKind.PENALTY or not available:
            return None
        row = q.row(s)
        best = max(row[i] for i in available)
        ways = [i for i in available if row[i] == best]
        for i in reversed(ways):  # popped in action order
            destination = state.actions[i].destination
            if destination is None:
                return None
            stack.append((destination, [*steps, (s, i)], seen | {s}))
    return routes
