"""The maze experiment of the paper's Fig. 3: flat SARSA against hierarchical RL on a grid maze.

Both methods are the one :class:`~takeapart.learning.hierarchical.HierarchicalLearner` with the same
:class:`~takeapart.learning.hierarchical.LearningConfig`; only the lower level differs (Table I): the
flat baseline steps one cell at a time (:class:`~takeapart.worlds.gridmaze.CellStepper`, every corridor
cell a state), hierarchical RL follows corridors between key cells
(:class:`~takeapart.worlds.gridmaze.CorridorFollower`). Each run draws its start cell from the seed (or
uses the layout's ``S``) and gives both methods that same start; every episode of the run starts there.

Per episode both the high-level decisions and the cell moves are reported (method.md §7), and, after
each episode, whether the greedy policy goes from the start to an exit by a shortest path. This module
returns data; :mod:`takeapart.experiments.plots` draws it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from takeapart.errors import InputError, LayoutError
from takeapart.learning.graph import DisassemblyGraph
from takeapart.learning.hierarchical import HierarchicalLearner, LearningConfig, greedy_routes
from takeapart.learning.sarsa import QTable
from takeapart.worlds.gridmaze import Cell, CellStepper, Corridor, CorridorFollower, Layout, Step

__all__ = [
    "METHODS",
    "MazeResult",
    "MethodRuns",
    "check_experiment_arguments",
    "greedy_is_optimal",
    "greedy_route_moves",
    "run_maze_experiment",
    "run_seeds",
    "summary_from_result",
]

METHODS: tuple[str, ...] = ("sarsa", "hrl")
"""The two methods, in the order of the paper's Fig. 3 (flat SARSA left, hierarchical RL right)."""
START_MODES: tuple[str, ...] = ("random", "S")

MazeGraph = DisassemblyGraph[Cell, Step, Corridor]


@dataclass(frozen=True)
class MethodRuns:
    """One method's statistics over all runs; arrays are ``(runs, episodes)`` unless said otherwise."""

    actions: NDArray[np.int64]
    """High-level decisions per episode."""
    moves: NDArray[np.int64]
    """Cell moves per episode."""
    greedy_optimal: NDArray[np.bool_]
    """After each episode, whether the greedy policy is a shortest path (:func:`greedy_is_optimal`)."""
    greedy_exits: NDArray[np.bool_]
    """After each episode, whether the greedy policy gets out at all, by any route."""
    reached: NDArray[np.bool_]
    """Whether the episode reached the exit (False only if cut off by ``max_actions``)."""
    capped: NDArray[np.bool_]
    """Whether the episode was cut off at ``max_actions`` without reaching the exit. Such an episode
    counts in ``actions`` (and the means) with ``max_actions`` actions, not the unknown number it
    would have taken: when flat SARSA loops, a few of them hold most of its actions."""
    states: NDArray[np.int64]
    """States known at the end of each run, shape ``(runs,)``."""

    def summary(self) -> dict[str, Any]:
        """The ``M`` object of ``summary.json`` (std over runs, population form)."""
        return {
            "actions_mean": self.actions.mean(axis=0).tolist(),
            "actions_std": self.actions.std(axis=0).tolist(),
            "moves_mean": self.moves.mean(axis=0).tolist(),
            "moves_std": self.moves.std(axis=0).tolist(),
            "greedy_optimal_fraction": self.greedy_optimal.mean(axis=0).tolist(),
            "greedy_exit_fraction": self.greedy_exits.mean(axis=0).tolist(),
            "reached_fraction": self.reached.mean(axis=0).tolist(),
            "capped_episodes": int(self.capped.sum()),
            "capped_runs": int(self.capped.any(axis=1).sum()),
            "capped_actions_fraction": self.capped_actions_fraction(),
            "states_mean": float(self.states.mean()),
            "states_min": int(self.states.min()),
            "states_max": int(self.states.max()),
        }

    def capped_actions_fraction(self) -> float:
        """The share of all actions taken in episodes cut off at ``max_actions``."""
        total = int(self.actions.sum())
        return float(self.actions[self.capped].sum() / total) if total else 0.0


@dataclass(frozen=True)
class MazeResult:
    """Everything one experiment produced."""

    layout: Layout
    runs: int
    episodes: int
    seed: int
    start: str
    """How start cells were chosen: ``random`` or ``S``."""
    config: LearningConfig
    start_cells: tuple[Cell, ...]
    """The start cell of every run."""
    optimal_moves: NDArray[np.int64]
    """Shortest number of cell moves from each run's start to an exit, shape ``(runs,)``."""
    methods: dict[str, MethodRuns]
    example_graphs: dict[str, MazeGraph] = field(repr=False)
    """The graphs learned in run 0, per method (for the picture of Fig. 3, top)."""


def greedy_route_moves(graph: MazeGraph, q: QTable) -> frozenset[int] | None:
    """The cell moves of the greedy policy's (ε = 0 in Eq. 3) route from the start to an exit, over
    every way it may break its ties (:func:`~takeapart.learning.hierarchical.greedy_routes`: explored
    actions only, no penalty state, no state twice); None if some way does not get out. A single
    number in the set means the greedy route's length is determined.
    """
    routes = greedy_routes(graph, q)
    if routes is None:
        return None
    moves = set()
    for route in routes:
        total = 0
        for s, a in route:
            edge = graph.states[s].actions[a].edge
            if edge is None:  # an arrival without its corridor: not a route one can follow
                return None
            total += edge.moves
        moves.add(total)
    return frozenset(moves)


def greedy_is_optimal(graph: MazeGraph, q: QTable, optimal_moves: int) -> bool:
    """Whether the greedy policy goes from the start to an exit by a shortest path (of
    ``optimal_moves`` cell moves), however it breaks its ties (:func:`greedy_route_moves`)."""
    return greedy_route_moves(graph, q) == {optimal_moves}


def _lower_level(method: str, layout: Layout, start: Cell) -> CellStepper | CorridorFollower:
    return CellStepper(layout, start) if method == "sarsa" else CorridorFollower(layout, start)


def check_experiment_arguments(layout: Layout, *, runs: int, episodes: int, seed: int, start: str) -> None:
    """Raise :class:`InputError` (or :class:`LayoutError`) naming the first impossible argument of
    :func:`run_maze_experiment`, so that a command can check before it starts a progress bar."""
    if not isinstance(layout, Layout):
        raise InputError(
            f"layout: {layout!r:.60} (a {type(layout).__name__}), expected a Layout: "
            "load_layout(path or 'paper'), parse_layout(text) or generate_maze(...)"
        )
    for name, value, low in (("runs", runs, 1), ("episodes", episodes, 1), ("seed", seed, 0)):
        if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer) or value < low:
            raise InputError(f"{name}: {value!r}, expected an integer >= {low}")
    if start not in START_MODES:
        raise InputError(f"start: {start!r}, expected one of {', '.join(START_MODES)}")
    if start == "S" and layout.start is None:
        raise LayoutError(f"{layout.name}:1:1: no start 'S' in the layout; expected one with --start S")


def run_seeds(
    layout: Layout, *, runs: int, seed: int, start: str = "random"
) -> Iterator[tuple[Cell, dict[str, np.random.Generator]]]:
    """Each run's start cell and the random generator of each method, as :func:`run_maze_experiment`
    draws them (for scripts that look inside the learners of the same runs).

    ``SeedSequence(seed)`` spawns one child per run, and each child three streams: the start cell (from
    ``layout.start_cells``, or the layout's ``S`` with ``start="S"``), flat SARSA, hierarchical RL.
    """
    check_experiment_arguments(layout, runs=runs, episodes=1, seed=seed, start=start)
    candidates = layout.start_cells
    for child in np.random.SeedSequence(int(seed)).spawn(int(runs)):
        start_seq, *method_seqs = child.spawn(1 + len(METHODS))
        if start == "S":
            assert layout.start is not None  # checked above
            cell = layout.start
        else:
            cell = candidates[int(np.random.default_rng(start_seq).integers(len(candidates)))]
        yield cell, {m: np.random.default_rng(s) for m, s in zip(METHODS, method_seqs, strict=True)}


def run_maze_experiment(
    layout: Layout,
    *,
    runs: int = 100,
    episodes: int = 30,
    seed: int = 0,
    start: str = "random",
    config: LearningConfig | None = None,
    progress: Callable[[], None] | None = None,
) -> MazeResult:
    """Run both methods ``runs`` times for ``episodes`` episodes each (Fig. 3, bottom).

    Seeding (:func:`run_seeds`): ``SeedSequence(seed)`` spawns one child per run, and each child three
    streams (the start cell, flat SARSA, hierarchical RL), so a run's result does not depend on the
    other runs and the same seed gives the same result. ``progress`` is called after every run.
    """
    check_experiment_arguments(layout, runs=runs, episodes=episodes, seed=seed, start=start)
    runs, episodes, seed = int(runs), int(episodes), int(seed)  # a numpy integer as a Python one
    cfg = config if config is not None else LearningConfig()

    shape = (runs, episodes)
    stats = {
        m: {
            "actions": np.zeros(shape, dtype=np.int64),
            "moves": np.zeros(shape, dtype=np.int64),
            "greedy_optimal": np.zeros(shape, dtype=bool),
            "greedy_exits": np.zeros(shape, dtype=bool),
            "reached": np.zeros(shape, dtype=bool),
            "capped": np.zeros(shape, dtype=bool),
            "states": np.zeros(runs, dtype=np.int64),
        }
        for m in METHODS
    }
    starts: list[Cell] = []
    optimal = np.zeros(runs, dtype=np.int64)
    examples: dict[str, MazeGraph] = {}
    for run, (cell, rngs) in enumerate(run_seeds(layout, runs=runs, seed=seed, start=start)):
        starts.append(cell)
        optimal[run] = layout.exit_distance[cell]
        for method, rng in rngs.items():
            learner = HierarchicalLearner(_lower_level(method, layout, cell), cfg, rng)
            s = stats[method]
            for e in range(episodes):
                ep = learner.run_episode()
                s["actions"][run, e] = ep.actions
                s["moves"][run, e] = ep.moves
                s["reached"][run, e] = ep.reached_target
                s["capped"][run, e] = not ep.reached_target and ep.actions >= cfg.max_actions
                route = greedy_route_moves(learner.graph, learner.q)
                s["greedy_exits"][run, e] = route is not None
                s["greedy_optimal"][run, e] = route == {int(optimal[run])}
            s["states"][run] = len(learner.graph)
            if run == 0:
                examples[method] = learner.graph
        if progress is not None:
            progress()

    return MazeResult(
        layout=layout,
        runs=runs,
        episodes=episodes,
        seed=seed,
        start=start,
        config=cfg,
        start_cells=tuple(starts),
        optimal_moves=optimal,
        methods={
            m: MethodRuns(
                actions=stats[m]["actions"],
                moves=stats[m]["moves"],
                greedy_optimal=stats[m]["greedy_optimal"],
                greedy_exits=stats[m]["greedy_exits"],
                reached=stats[m]["reached"],
                capped=stats[m]["capped"],
                states=stats[m]["states"],
            )
            for m in METHODS
        },
        example_graphs=examples,
    )


def summary_from_result(result: MazeResult) -> dict[str, Any]:
    """The content of ``summary.json`` (issue 2): plain data, identical for identical inputs."""
    return {
        "layout": result.layout.name,
        "runs": result.runs,
        "episodes": result.episodes,
        "seed": result.seed,
        "start": result.start,
        "learning": result.config.to_dict(),
        "methods": {m: result.methods[m].summary() for m in METHODS},
        "optimal_moves_mean": float(result.optimal_moves.mean()),
    }
