"""The seam between the upper and the lower level (architecture.md, "The seams"; paper Table I).

The upper level (:mod:`takeapart.learning.hierarchical`) knows nothing of grids or physics: it sees
*places* (a cell of a grid maze, a TCP pose of a robot), *directions* (a grid step, a unit vector in the
searched subspace) and opaque *edges* (the cells passed, or the recorded motion and its primitives). A
lower level turns a chosen direction into motion and reports where it arrived and what it found there.

Two lower levels implement :class:`LowerLevel`: the corridor follower of the grid maze
(:mod:`takeapart.worlds.gridmaze`) and the compliant explorer on a robot
(:mod:`takeapart.control.explorer`). That the same learner drives both is the duality of Table I.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Generic, Protocol, TypeVar

P = TypeVar("P")  #: a place: a grid cell, or a TCP pose
D = TypeVar("D")  #: a direction: a grid step, or a unit vector in the searched subspace
E = TypeVar("E")  #: an edge: what the lower level needs to replay or reverse a motion


class StateKind(StrEnum):
    """Kinds of key state (paper Fig. 1, Table I; method.md §2). A bend is not a state."""

    START = "start"  #: where disassembly begins
    DECISION = "decision"  #: two or more ways on
    PENALTY = "penalty"  #: no way on but back (a "pendant node")
    TARGET = "target"  #: unconstrained in every searched DOF: disassembled; terminal


@dataclass(frozen=True)
class Observation(Generic[P, D]):
    """What the lower level reports on arriving at (or starting from) a key state."""

    place: P
    """Where the part is: a cell ``(row, col)`` of a grid, or a TCP pose in the object frame."""
    kind: StateKind
    """Classification by the lower level. ``reset()`` reports ``START``."""
    directions: tuple[D, ...]
    """Admissible directions from here: the state's actions. Every way, the way back included where
    there is more than one (without it a learner in a subtree of dead ends could not leave it); empty
    for a penalty, whose only action, back, is implicit, and for the target."""
    way_back: D | None = None
    """Which of ``directions`` leads back the way the part came, where the lower level knows it (a
    decision just found by exploring); None otherwise. Its outcome is known before it is tried (the
    state the part came from), so the learner need not be optimistic about it
    (``LearningConfig.initial_q_way_back``)."""


@dataclass(frozen=True)
class Transition(Generic[P, D, E]):
    """The outcome of one high-level action: a motion from a key state to the next."""

    ok: bool
    """False when the motion failed (stuck, time budget or force limit exceeded). A failed transition
    is data for the learner, not an exception: the lower level has then returned the part to the
    state it started from, and ``arrival`` reports that state."""
    arrival: Observation[P, D]
    """Where the motion ended (the origin again when ``ok`` is False)."""
    edge: E | None
    """The recorded edge, to be replayed with ``execute`` or reversed with ``back``; None on failure."""
    moves: int
    """Elementary moves made: cells passed on a grid, control periods on a robot."""
    duration: float = 0.0
    """Time taken, in (simulated) seconds; 0 on a grid."""
    reason: str = ""
    """Why the motion failed, for the log; empty on success."""


class LowerLevel(Protocol[P, D, E]):
    """What the hierarchical learner needs of whatever moves the part (Algorithm 1, lines 5-10, 18)."""

    def reset(self) -> Observation[P, D]:
        """Bring the part to the start (assembled) state and report it (kind ``START``)."""
        ...

    def explore(self, place: P, direction: D) -> Transition[P, D, E]:
        """From the key state at ``place`` (where the part is), move in ``direction`` following the
        constraints until the next key state (Algorithm 1, lines 5-8); record the edge."""
        ...

    def execute(self, edge: E) -> Transition[P, D, E]:
        """Replay a known edge from its origin (where the part is) to its end (line 10)."""
        ...

    def back(self, edge: E) -> Transition[P, D, E]:
        """Return along ``edge`` from its end (where the part is) to its origin (line 18, "turn back")."""
        ...

    def same_place(self, a: P, b: P) -> bool:
        """Whether two places are the same key state (method.md §2: within a tolerance)."""
        ...

    def same_direction(self, a: D, b: D) -> bool:
        """Whether two directions found at one state are the same action."""
        ...
