"""The disassembly graph (paper Sec. II, Fig. 1, Table I): key states as nodes, constrained motions as
edges, discovered while learning.

A :class:`KeyState` is a node: its id is its discovery order (0 is the start), its kind comes from the
lower level, its place is a cell or a pose. Its :class:`Action` list holds the admissible directions
found there; an action becomes an edge once explored (Algorithm 1, line 8: "mark a_k as explored"), when
it carries the lower level's opaque edge payload and the id of the state it leads to. A penalty state has
exactly one action, "back" (direction None), realised by reversing the edge it was entered by.

The graph knows nothing of grids or physics: places, directions and edges are opaque, compared only
through the ``same_place`` and ``same_direction`` callbacks of the lower level, and serialised only
through a :class:`Codec`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

from takeapart.errors import InputError
from takeapart.learning.protocol import StateKind

__all__ = ["Action", "Codec", "DisassemblyGraph", "KeyState"]

P = TypeVar("P")
D = TypeVar("D")
E = TypeVar("E")


def _identity(x: Any) -> Any:
    return x


@dataclass
class Action(Generic[D, E]):
    """One action of a key state (mutable: it is filled in as it is explored)."""

    direction: D | None
    """The admissible direction found at the state; None for the "back" action of a penalty state."""
    edge: E | None = None
    """The lower level's record of the motion, once explored (None: unexplored, or a back action)."""
    destination: int | None = None
    """Id of the state the edge leads to, once explored (None for a back action: it returns to
    wherever the penalty state was entered from)."""
    failures: int = 0
    """How often the motion failed (stuck, limit exceeded)."""
    dropped: bool = False
    """Set once ``failures`` reached the learner's ``max_failures``: the action is never chosen again.
    It stays in the list so that action indices (and the Q table, and saved skills) remain stable."""

    @property
    def is_back(self) -> bool:
        """Whether this is the "back" action of a penalty state."""
        return self.direction is None

    @property
    def explored(self) -> bool:
        """Whether the motion is known (a back action counts as known: it reverses a known edge)."""
        return self.direction is None or self.edge is not None


@dataclass
class KeyState(Generic[P, D, E]):
    """A node of the graph: a key state of the disassembly (Table I)."""

    id: int
    """Discovery order; 0 is the start state."""
    kind: StateKind
    """Start, decision, penalty or target, as the lower level classified it on discovery."""
    place: P
    """Where the state is: a grid cell, or a TCP pose."""
    actions: list[Action[D, E]] = field(default_factory=list)
    """The action list A_k of Algorithm 1; grows when a later visit reports new directions."""

    def available(self) -> list[int]:
        """Indices of the actions that may still be chosen (not dropped)."""
        return [i for i, a in enumerate(self.actions) if not a.dropped]


@dataclass(frozen=True)
class Codec(Generic[P, D, E]):
    """How to turn places, directions and edge payloads into plain data (JSON-able) and back.

    The identity by default, which suits payloads that are already plain data. Tuples become lists
    in JSON, so a grid world passes ``decode_place=tuple`` and the like.
    """

    encode_place: Callable[[P], Any] = _identity
    decode_place: Callable[[Any], P] = _identity
    encode_direction: Callable[[D], Any] = _identity
    decode_direction: Callable[[Any], D] = _identity
    encode_edge: Callable[[E], Any] = _identity
    decode_edge: Callable[[Any], E] = _identity


class DisassemblyGraph(Generic[P, D, E]):
    """The graph of key states discovered so far (starts empty; the learner adds the start)."""

    def __init__(self) -> None:
        self.states: list[KeyState[P, D, E]] = []

    def __len__(self) -> int:
        return len(self.states)

    def find(self, place: P, same_place: Callable[[P, P], bool]) -> int | None:
        """The id of the known state at ``place`` (Algorithm 1, line 11: "if in a new state"), or None.

        The first match in discovery order wins, so a place matching two states (possible with a
        tolerance) always maps to the same one.
        """
        for state in self.states:
            if same_place(state.place, place):
                return state.id
        return None

    def add_state(self, kind: StateKind, place: P, directions: Iterable[D]) -> int:
        """Add a state and return its id (lines 12-13: enumerate it, create its action list).

        A penalty state gets the single "back" action whatever directions are given; a target state
        gets none (it is terminal).
        """
        if kind is StateKind.PENALTY:
            actions: list[Action[D, E]] = [Action(direction=None)]
        elif kind is StateKind.TARGET:
            actions = []
        else:
            actions = [Action(direction=d) for d in directions]
        state = KeyState(id=len(self.states), kind=kind, place=place, actions=actions)
        self.states.append(state)
        return state.id

    def merge_directions(
        self, state_id: int, directions: Iterable[D], same_direction: Callable[[D, D], bool]
    ) -> int:
        """Append to a state's action list the ``directions`` not yet known there; return how many.

        A later arrival may detect a way on that the first visit missed (a physical probe is noisy).
        Penalty and target states keep their lists (back only, and none).
        """
        state = self.states[state_id]
        if state.kind in (StateKind.PENALTY, StateKind.TARGET):
            return 0
        added = 0
        for d in directions:
            known = any(a.direction is not None and same_direction(a.direction, d) for a in state.actions)
            if not known:
                state.actions.append(Action(direction=d))
                added += 1
        return added

    def to_dict(self, codec: Codec[P, D, E] | None = None) -> dict[str, Any]:
        """Plain data (with places, directions and edges passed through ``codec``) that
        :meth:`from_dict` restores exactly."""
        c: Codec[P, D, E] = codec if codec is not None else Codec()
        return {
            "states": [
                {
                    "id": s.id,
                    "kind": s.kind.value,
                    "place": c.encode_place(s.place),
                    "actions": [
                        {
                            "direction": None if a.direction is None else c.encode_direction(a.direction),
                            "edge": None if a.edge is None else c.encode_edge(a.edge),
                            "destination": a.destination,
                            "failures": a.failures,
                            "dropped": a.dropped,
                        }
                        for a in s.actions
                    ],
                }
                for s in self.states
            ]
        }

    @classmethod
    def from_dict(cls, data: Any, codec: Codec[P, D, E] | None = None) -> DisassemblyGraph[P, D, E]:
        """Rebuild a graph from :meth:`to_dict` output; raise :class:`InputError` naming the bad entry
        (``graph: states[i].actions[j].key``) and what was expected there.

        Besides the types (a JSON ``"false"`` is not a boolean, ``true`` is not a state id) it checks
        what the learner relies on: state 0 is the start, a target has no actions, a penalty has exactly
        the one "back" action and only a penalty has one, and an action is explored (has an edge) if and
        only if it knows its destination. Errors of the codec's decoders are reported at their entry.
        """
        c: Codec[P, D, E] = codec if codec is not None else Codec()
        if not isinstance(data, dict) or not isinstance(data.get("states"), list):
            raise InputError("graph: expected a mapping with a list 'states'")
        _check_keys(data, _GRAPH_KEYS, "graph")
        graph: DisassemblyGraph[P, D, E] = cls()
        n = len(data["states"])
        for i, s in enumerate(data["states"]):
            where = f"graph: states[{i}]"
            if not isinstance(s, dict):
                raise InputError(f"{where}: {type(s).__name__}, expected a mapping")
            _check_keys(s, _STATE_KEYS, where)
            if not _is_count(s.get("id")) or s["id"] != i:
                raise InputError(f"{where}.id: {s.get('id')!r}, expected {i} (ids are discovery order)")
            kind_value = s.get("kind")
            if not isinstance(kind_value, str) or kind_value not in _KINDS:
                raise InputError(f"{where}.kind: {kind_value!r}, expected one of {', '.join(_KINDS)}")
            kind = StateKind(kind_value)
            if i == 0 and kind is not StateKind.START:
                raise InputError(f"{where}.kind: {kind_value!r}, expected 'start' (state 0 is the start)")
            if "place" not in s:
                raise InputError(f"{where}: no 'place', expected the state's place")
            place = _decode(c.decode_place, s["place"], f"{where}.place")
            if not isinstance(s.get("actions"), list):
                raise InputError(f"{where}.actions: {s.get('actions')!r}, expected a list")
            n_actions = len(s["actions"])
            if kind is StateKind.TARGET and n_actions != 0:
                raise InputError(
                    f"{where}.actions: {n_actions} actions, expected none (a target is terminal)"
                )
            if kind is StateKind.PENALTY and n_actions != 1:
                raise InputError(
                    f"{where}.actions: {n_actions} actions, expected exactly one, the back action "
                    "(direction null) of a penalty state"
                )
            actions: list[Action[D, E]] = []
            for j, a in enumerate(s["actions"]):
                actions.append(_action_from_dict(a, f"{where}.actions[{j}]", kind, n, c))
            graph.states.append(KeyState(id=i, kind=kind, place=place, actions=actions))
        return graph


_GRAPH_KEYS = ("states",)
_STATE_KEYS = ("id", "kind", "place", "actions")
_ACTION_KEYS = ("direction", "edge", "destination", "failures", "dropped")
_KINDS = tuple(k.value for k in StateKind)


def _is_count(value: Any) -> bool:
    """Whether ``value`` is an integer >= 0, and not a boolean (which Python counts as an int)."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def _check_keys(mapping: dict[str, Any], known: tuple[str, ...], where: str) -> None:
    for key in mapping:
        if key not in known:
            raise InputError(f"{where}: unknown key {key!r}, expected among {', '.join(known)}")


def _decode(decoder: Callable[[Any], Any], value: Any, where: str) -> Any:
    """``decoder(value)``, with any error of the decoder reported as an :class:`InputError` at ``where``."""
    try:
        return decoder(value)
    except KeyError as exc:
        raise InputError(f"{where}: missing key {exc.args[0]!r}") from None
    except (TypeError, ValueError, AttributeError, IndexError) as exc:  # InputError is a ValueError
        raise InputError(f"{where}: {exc}") from None


def _action_from_dict(a: Any, where: str, kind: StateKind, n_states: int, c: Codec[P, D, E]) -> Action[D, E]:
    """One action of :meth:`DisassemblyGraph.from_dict`, checked (``where`` names it): each value's
    type first, then how the values fit together and with the state's kind."""
    if not isinstance(a, dict):
        raise InputError(f"{where}: {type(a).__name__}, expected a mapping")
    _check_keys(a, _ACTION_KEYS, where)
    raw_direction, raw_edge, dest = a.get("direction"), a.get("edge"), a.get("destination")
    if dest is not None and (not _is_count(dest) or dest >= n_states):
        raise InputError(f"{where}.destination: {dest!r}, expected a state id in [0, {n_states})")
    failures = a.get("failures", 0)
    if not _is_count(failures):
        raise InputError(f"{where}.failures: {failures!r}, expected a count >= 0")
    dropped = a.get("dropped", False)
    if not isinstance(dropped, bool):
        raise InputError(f"{where}.dropped: {dropped!r}, expected true or false")
    if kind is StateKind.PENALTY:
        for key, value in (("direction", raw_direction), ("edge", raw_edge), ("destination", dest)):
            if value is not None:
                raise InputError(
                    f"{where}.{key}: {value!r}, expected null (a penalty state's only action is back, "
                    "which reverses the edge it was entered by)"
                )
    elif raw_direction is None:
        raise InputError(
            f"{where}.direction: null (a back action), expected a direction: only a penalty state has "
            f"the back action, this is a {kind.value} state"
        )
    if (raw_edge is None) != (dest is None):
        present, missing = ("edge", "destination") if dest is None else ("destination", "edge")
        raise InputError(
            f"{where}: {present} without {missing}, expected both (an explored action) or neither"
        )
    direction = (
        None if raw_direction is None else _decode(c.decode_direction, raw_direction, f"{where}.direction")
    )
    edge = None if raw_edge is None else _decode(c.decode_edge, raw_edge, f"{where}.edge")
    return Action(direction=direction, edge=edge, destination=dest, failures=failures, dropped=dropped)
