"""A hand-built lower level over an explicit graph, for testing the learner without any grid."""

from __future__ import annotations

from dataclasses import dataclass, field

from takeapart.learning.protocol import Observation, StateKind, Transition


@dataclass(frozen=True)
class ToyEdge:
    origin: str
    direction: str
    end: str
    moves: int


@dataclass
class ToyWorld:
    """Places are names; ``links[place][direction] = (end, moves)``; ``kinds[place]`` its kind.

    ``failing`` holds ``(place, direction)`` pairs whose motion always fails; ``late`` holds directions
    that a place reports only from its second observation on (a probe that missed a way the first time).
    ``slips`` maps a log entry ``(call, place, direction)`` of ``execute`` or ``back`` to the place the
    motion ends at instead (a lower level that reports success elsewhere than at the edge's end).
    Every call is logged so that tests can check what the learner asked for, and with it (in
    ``reported_before``) the directions its place had reported until then.
    """

    start: str
    links: dict[str, dict[str, tuple[str, int]]]
    kinds: dict[str, StateKind]
    failing: set[tuple[str, str]] = field(default_factory=set)
    late: dict[str, tuple[str, ...]] = field(default_factory=dict)
    slips: dict[tuple[str, str, str], str] = field(default_factory=dict)
    position: str = ""
    log: list[tuple[str, str, str]] = field(default_factory=list)
    reported: dict[str, set[str]] = field(default_factory=dict)
    reported_before: list[frozenset[str]] = field(default_factory=list)
    _seen: set[str] = field(default_factory=set)

    def observe(self, place: str) -> Observation[str, str]:
        kind = StateKind.START if place == self.start else self.kinds[place]
        if kind in (StateKind.PENALTY, StateKind.TARGET):
            directions: tuple[str, ...] = ()
        else:
            directions = tuple(
                d for d in self.links[place] if place in self._seen or d not in self.late.get(place, ())
            )
        self._seen.add(place)
        self.reported.setdefault(place, set()).update(directions)
        return Observation(place, kind, directions)

    def reset(self) -> Observation[str, str]:
        self.position = self.start
        return self.observe(self.start)

    def explore(self, place: str, direction: str) -> Transition[str, str, ToyEdge]:
        assert place == self.position, (place, self.position)
        self._log(("explore", place, direction))
        if (place, direction) in self.failing:
            return Transition(False, self.observe(place), None, 3, reason="stuck")
        end, moves = self.links[place][direction]
        return self._go(ToyEdge(place, direction, end, moves), end)

    def execute(self, edge: ToyEdge) -> Transition[str, str, ToyEdge]:
        assert edge.origin == self.position
        entry = ("execute", edge.origin, edge.direction)
        self._log(entry)
        return self._go(edge, self.slips.get(entry, edge.end))

    def back(self, edge: ToyEdge) -> Transition[str, str, ToyEdge]:
        assert edge.end == self.position
        entry = ("back", edge.end, edge.direction)
        self._log(entry)
        return self._go(edge, self.slips.get(entry, edge.origin))

    def same_place(self, a: str, b: str) -> bool:
        return a == b

    def same_direction(self, a: str, b: str) -> bool:
        return a == b

    def _log(self, entry: tuple[str, str, str]) -> None:
        self.log.append(entry)
        self.reported_before.append(frozenset(self.reported.get(entry[1], ())))

    def _go(self, edge: ToyEdge, to: str) -> Transition[str, str, ToyEdge]:
        self.position = to
        return Transition(True, self.observe(to), edge, edge.moves, duration=0.5 * edge.moves)


def fork_world() -> ToyWorld:
    """A start with a dead end one way and a fork the other; the fork's short way reaches the target
    in one action, its long way in two. Optimal greedy policy: A→right, B→up."""
    return ToyWorld(
        start="A",
        links={
            "A": {"left": ("P", 2), "right": ("B", 4)},
            "B": {"up": ("T", 3), "down": ("C", 2), "back": ("A", 4)},
            "C": {"on": ("T", 2), "back": ("B", 2)},
        },
        kinds={
            "A": StateKind.START,
            "B": StateKind.DECISION,
            "C": StateKind.DECISION,
            "P": StateKind.PENALTY,
            "T": StateKind.TARGET,
        },
    )
