"""Why the hierarchical greedy route misses the shortest one with loops (issue 2's known limit).

Runs hierarchical RL (the package's defaults, nothing changed) on the 32 loop mazes of
tests/experiments/test_maze_learning.py (four shapes, maze seeds 0-7), the runs seeded as
``run_maze_experiment`` seeds them (``run_seeds``, seed 0), and sorts every run after episode 5 into:

- ``shortest``: the greedy route is a shortest path (what the issue asks for in >= 0.95 of the runs);
- ``longer, shortest explored``: it gets out by a longer route, although every edge of a shortest
  route is already explored (its values are stale: Eq. 2 has not carried the exit's value back along
  it, because the greedy policy does not take it again);
- ``longer, shortest unexplored``: it gets out by a longer route, and the learned graph has no shortest
  route yet (exploration);
- ``undetermined``: the greedy policy does not get out (a tie with an unexplored action, a loop, ...).

"Explored" is judged on the learned graph: a Dijkstra search by cells moved over the explored actions
from the start to the exit.

    python examples/loop_diagnosis.py [--runs 60] [--epsilon 0.05]

Prints one row per maze shape and the total; the last line is one JSON object with the same counts.
"""

from __future__ import annotations

import argparse
import heapq
import json
from collections import Counter
from typing import Any

import numpy as np

from takeapart.errors import InputError
from takeapart.experiments.maze_learning import MazeGraph, greedy_route_moves, run_seeds
from takeapart.learning.hierarchical import HierarchicalLearner, LearningConfig
from takeapart.learning.protocol import StateKind
from takeapart.worlds.gridmaze import CorridorFollower, generate_maze

LOOPY = [(4, 4, 1, "east"), (4, 5, 2, "south"), (3, 6, 2, "north"), (4, 4, 3, "west")]
MAZE_SEEDS = range(8)
EPISODES = 5
CLASSES = ("shortest", "longer, shortest explored", "longer, shortest unexplored", "undetermined")


def explored_shortest(graph: MazeGraph) -> int | None:
    """Cell moves of the shortest route from the start to the exit over explored actions, or None."""
    dist = {0: 0}
    heap = [(0, 0)]
    while heap:
        d, s = heapq.heappop(heap)
        if d > dist[s]:
            continue
        state = graph.states[s]
        if state.kind is StateKind.TARGET:
            return d
        for action in state.actions:
            if action.destination is None or action.edge is None:
                continue
            nd = d + action.edge.moves
            if nd < dist.get(action.destination, nd + 1):
                dist[action.destination] = nd
                heapq.heappush(heap, (nd, action.destination))
    return None


def classify(graph: MazeGraph, q: Any, optimal: int) -> str:
    route = greedy_route_moves(graph, q)
    if route == {optimal}:
        return CLASSES[0]
    if route is None:
        return CLASSES[3]
    return CLASSES[1] if explored_shortest(graph) == optimal else CLASSES[2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=60, help="runs per maze")
    parser.add_argument("--epsilon", type=float, default=LearningConfig().epsilon, help="ε of Eq. 3")
    args = parser.parse_args()
    if args.runs < 1:
        parser.error(f"--runs {args.runs}: expected at least 1")
    try:
        cfg = LearningConfig(epsilon=args.epsilon)
    except InputError as exc:
        parser.error(f"--epsilon: {exc}")

    rows: dict[str, Counter[str]] = {}
    for r, c, loops, side in LOOPY:
        counts: Counter[str] = Counter()
        for maze_seed in MAZE_SEEDS:
            layout = generate_maze(r, c, np.random.default_rng(maze_seed), loops=loops, exit_side=side)
            for start, rngs in run_seeds(layout, runs=args.runs, seed=0):
                learner = HierarchicalLearner(CorridorFollower(layout, start), cfg, rngs["hrl"])
                for _ in range(EPISODES):
                    learner.run_episode()
                counts[classify(learner.graph, learner.q, layout.exit_distance[start])] += 1
        rows[f"{r}x{c}, {loops} loop(s), exit {side}"] = counts
    total: Counter[str] = sum(rows.values(), Counter())

    print(f"hierarchical RL after episode {EPISODES}, {args.runs} runs × 8 mazes a shape, ε = {args.epsilon}")
    print(f"{'maze shape':28s}" + "".join(f"{name:>30s}" for name in CLASSES))
    for name, counts in [*rows.items(), ("all 32 mazes", total)]:
        n = sum(counts.values())
        print(f"{name:28s}" + "".join(f"{counts[k]:>22d} ({counts[k] / n:4.2f})" for k in CLASSES))
    failures = sum(total[k] for k in CLASSES[1:])
    print(f"of the {failures} runs not on a shortest route, {total[CLASSES[1]]} had one explored")
    print(
        json.dumps(
            {
                "runs_per_maze": args.runs,
                "epsilon": args.epsilon,
                "episode": EPISODES,
                "shapes": {name: {k: counts[k] for k in CLASSES} for name, counts in rows.items()},
                "total": {k: total[k] for k in CLASSES},
            }
        )
    )


if __name__ == "__main__":
    main()
