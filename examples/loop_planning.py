"""Planning over the learned graph as a remedy for loops in the grid maze (issue 2's known limit).

With loops, SARSA with Q0 = 0 keeps the first route it found, so by episode 5 the hierarchical greedy route
is often not a shortest one. This measures a remedy that is not in the package: after every episode,
``--sweeps`` sweeps of model-based backups Q(s, a) <- r + g max Q(s', .) over the explored edges, where g
is gamma per decision or, with ``--smdp``, gamma to the power of the cells moved (the semi-Markov option
discount; flat SARSA moves one cell per decision, so it is unchanged). Both methods get the same remedy,
on the paper maze, four generated mazes with loops (one of each shape of
tests/experiments/test_maze_learning.py, the maze seeds 6, 7, 9 and 10 it used until 2026-12-14; it now
uses seeds 0-7 of each shape) and its four perfect ones.

    python examples/loop_planning.py [--sweeps 30] [--smdp] [--initial-q 0] [--runs 60]

Prints the fraction of runs whose greedy route is a shortest path after episode 5, per maze and method;
the last line is one JSON object with the same figures (docs/grid-maze.md).
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from takeapart.errors import InputError
from takeapart.experiments.maze_learning import greedy_route_moves
from takeapart.learning.hierarchical import HierarchicalLearner, LearningConfig
from takeapart.learning.protocol import StateKind
from takeapart.worlds.gridmaze import CellStepper, CorridorFollower, Layout, generate_maze, paper_layout

LOOPY = [(4, 4, 1, "east", 6), (4, 5, 2, "south", 7), (3, 6, 2, "north", 9), (4, 4, 3, "west", 10)]
PERFECT = [(3, 5, "north"), (4, 4, "east"), (5, 3, "south"), (3, 6, "west")]
EPISODES = 5


class Planning(HierarchicalLearner[Any, Any, Any]):
    """Algorithm 1, plus value iteration over the explored edges after every episode."""

    sweeps = 30
    smdp = False

    def run_episode(self) -> Any:
        stats = super().run_episode()
        self._plan()
        return stats

    def _plan(self) -> None:
        states, q, cfg = self.graph.states, self.q, self.config
        # A penalty's "back" returns to the state it was entered from (a tree edge).
        entered_from: dict[int, tuple[int, Any]] = {}
        for s in states:
            for a in s.actions:
                if a.destination is not None:
                    entered_from.setdefault(a.destination, (s.id, a.edge))
        for _ in range(self.sweeps):
            for s in states:
                if s.kind is StateKind.TARGET:
                    continue
                for i, a in enumerate(s.actions):
                    if a.dropped:
                        continue
                    if a.direction is None:
                        if s.id not in entered_from:
                            continue
                        dest, edge = entered_from[s.id]
                    elif a.destination is None:
                        continue
                    else:
                        dest, edge = a.destination, a.edge
                    r = self._rewards.get(states[dest].kind, 0.0)
                    g = cfg.gamma ** (edge.moves if self.smdp and edge is not None else 1)
                    future = 0.0 if states[dest].kind is StateKind.TARGET else g * max(q.row(dest))
                    q.set(s.id, i, r + future)


def greedy_optimal_fraction(layout: Layout, method: str, runs: int, cfg: LearningConfig) -> float:
    """Fraction of ``runs`` (random start cells) whose greedy route is a shortest path after EPISODES."""
    cells = layout.start_cells
    hits = 0
    for child in np.random.SeedSequence(0).spawn(runs):
        start_seq, learner_seq = child.spawn(2)
        cell = cells[int(np.random.default_rng(start_seq).integers(len(cells)))]
        lower = CorridorFollower(layout, cell) if method == "hrl" else CellStepper(layout, cell)
        learner = Planning(lower, cfg, np.random.default_rng(learner_seq))
        for _ in range(EPISODES):
            learner.run_episode()
        hits += greedy_route_moves(learner.graph, learner.q) == {int(layout.exit_distance[cell])}
    return hits / runs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweeps", type=int, default=30)
    parser.add_argument("--smdp", action="store_true")
    parser.add_argument("--initial-q", type=float, default=0.0)
    parser.add_argument("--runs", type=int, default=60)
    args = parser.parse_args()
    for option, value, low in (("--sweeps", args.sweeps, 0), ("--runs", args.runs, 1)):
        if value < low:
            parser.error(f"{option} {value}: expected at least {low}")
    try:
        cfg = LearningConfig(initial_q=args.initial_q)
    except InputError as exc:
        parser.error(f"--initial-q: {exc}")
    Planning.sweeps, Planning.smdp = args.sweeps, args.smdp
    mazes = [("paper", paper_layout())]
    mazes += [
        (f"{r}x{c}-{n}loops-{s}", generate_maze(r, c, np.random.default_rng(seed), loops=n, exit_side=s))
        for r, c, n, s, seed in LOOPY
    ]
    mazes += [
        (f"{r}x{c}-{s}", generate_maze(r, c, np.random.default_rng(0), exit_side=s)) for r, c, s in PERFECT
    ]
    rows = [
        {
            "maze": name,
            "hrl": round(greedy_optimal_fraction(layout, "hrl", args.runs, cfg), 3),
            "sarsa": round(greedy_optimal_fraction(layout, "sarsa", args.runs, cfg), 3),
        }
        for name, layout in mazes
    ]
    print(
        f"sweeps {args.sweeps}, smdp {args.smdp}, Q0 {args.initial_q}, {args.runs} runs, episode {EPISODES}"
    )
    print(f"{'maze':<20} {'hierarchical':>12} {'flat SARSA':>10}")
    for r in rows:
        print(f"{r['maze']:<20} {r['hrl']:>12} {r['sarsa']:>10}")
    settings = {"sweeps": args.sweeps, "smdp": args.smdp, "initial_q": args.initial_q, "runs": args.runs}
    print(json.dumps({"loop_planning": {**settings, "greedy_optimal_fraction_at_episode_5": rows}}))


if __name__ == "__main__":
    main()
