"""How many key states the hierarchical learner finds on the paper maze: the grid model of the physical maze.

The physical maze (`takeapart learn maze`) finds 8-9 states in some runs where the paper reports 4-7. This
runs the same learner (`HierarchicalLearner`, the maze task's learning settings: 10 roll-outs, a cap of 60
actions) over the grid maze's corridor follower, so that the count can be compared with what the
compliant explorer finds: from the 20 start cells of `takeapart learn maze --runs 20` (seed 0), and from
uniformly random start cells. Two variants of a decision's way back are measured beside the default:
offered only after the ways on (a Q0 below theirs) and dropped (method.md section 4); and one of the
start: edges that run on through it instead of ending there (`stop_at_start=False`; the compliant
explorer did so before it ended edges at the pose it began at).

    python examples/maze_state_counts.py [--runs-per-start 200] [--random-runs 1000] [--per-cell]

``--per-cell`` instead prints, over the maze, the fraction of runs from each start cell that find 4-7
states (default variant; ``--runs-per-start`` runs per cell).

Prints a table; the last line is one JSON object with the same figures (docs/learning.md).
"""

from __future__ import annotations

import argparse
import collections
import json
from typing import Any

import numpy as np

from takeapart.experiments.maze_learning import greedy_is_optimal
from takeapart.learning.hierarchical import HierarchicalLearner, LearningConfig
from takeapart.learning.protocol import Observation, StateKind, Transition
from takeapart.worlds.gridmaze import Cell, Corridor, CorridorFollower, Step, paper_layout

EPISODES, CAP = 10, 60


def _arrival_step(edge: Corridor) -> Step:
    """The step back along ``edge`` from its end (the way back at the state it arrives at)."""
    (r0, c0), (r1, c1) = edge.cells[-2], edge.cells[-1]
    return (r0 - r1, c0 - c1)


class WayBackLast(HierarchicalLearner[Cell, Step, Corridor]):
    """A decision found by exploring starts with its way back valued below its ways on (Q0 - 1)."""

    def _explored(self, s: int, a: int, tr: Transition[Cell, Step, Corridor]) -> int:
        n = len(self.graph.states)
        found = super()._explored(s, a, tr)
        state = self.graph.states[found]
        if len(self.graph.states) > n and state.kind is StateKind.DECISION and tr.edge is not None:
            back = _arrival_step(tr.edge)
            for i, action in enumerate(state.actions):
                if action.direction == back:
                    self.q.set(found, i, self.q.initial - 1.0)
        return found


class NoWayBack:
    """A corridor follower whose decisions do not list the way the part arrived by."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def _drop_back(self, tr: Transition[Cell, Step, Corridor]) -> Transition[Cell, Step, Corridor]:
        a = tr.arrival
        if not tr.ok or tr.edge is None or a.kind is not StateKind.DECISION:
            return tr
        back = _arrival_step(tr.edge)
        dirs = tuple(d for d in a.directions if d != back)
        return Transition(tr.ok, Observation(a.place, a.kind, dirs), tr.edge, tr.moves)

    def explore(self, place: Cell, direction: Step) -> Transition[Cell, Step, Corridor]:
        return self._drop_back(self.inner.explore(place, direction))

    def execute(self, edge: Corridor) -> Transition[Cell, Step, Corridor]:
        return self._drop_back(self.inner.execute(edge))

    def back(self, edge: Corridor) -> Transition[Cell, Step, Corridor]:
        return self._drop_back(self.inner.back(edge))


def count_states(variant: str, cells: list[Cell], seed: int) -> dict[str, Any]:
    """States found after EPISODES roll-outs, one run per cell in ``cells``; and roll-outs at the cap."""
    layout = paper_layout()
    cfg = LearningConfig(max_actions=CAP)
    counts: collections.Counter[int] = collections.Counter()
    capped = 0
    first_actions = 0
    optimal_at_5 = 0
    for k, cell in enumerate(cells):
        lower: Any = CorridorFollower(layout, cell, stop_at_start=variant != "start passed")
        rng = np.random.default_rng([seed, k])
        learner: HierarchicalLearner[Cell, Step, Corridor]
        if variant == "no way back":
            learner = HierarchicalLearner(NoWayBack(lower), cfg, rng)
        elif variant == "way back last":
            learner = WayBackLast(lower, cfg, rng)
        else:
            learner = HierarchicalLearner(lower, cfg, rng)
        episodes = []
        for e in range(EPISODES):
            episodes.append(learner.run_episode())
            if e == 4:  # "by episode 5" (issue 2)
                optimal_at_5 += greedy_is_optimal(learner.graph, learner.q, layout.exit_distance[cell])
        capped += sum(not e.reached_target for e in episodes)
        first_actions += episodes[0].actions
        counts[len(learner.graph)] += 1
    n = len(cells)
    return {
        "runs": n,
        "states": {str(k): round(v / n, 3) for k, v in sorted(counts.items())},
        "fraction_4_to_7": round(sum(v for k, v in counts.items() if 4 <= k <= 7) / n, 3),
        "fraction_8_to_9": round(sum(v for k, v in counts.items() if k >= 8) / n, 3),
        "capped_rollouts_per_run": round(capped / n, 3),
        "first_rollout_actions": round(first_actions / n, 2),
        "greedy_optimal_at_5": round(optimal_at_5 / n, 3),
    }


def per_cell(runs: int) -> dict[str, float]:
    """Fraction of runs that find 4-7 states, per start cell (the default variant)."""
    layout = paper_layout()
    cfg = LearningConfig(max_actions=CAP)
    out = {}
    for cell in layout.start_cells:
        hits = 0
        for k in range(runs):
            learner = HierarchicalLearner(CorridorFollower(layout, cell), cfg, np.random.default_rng([7, k]))
            for _ in range(EPISODES):
                learner.run_episode()
            hits += 4 <= len(learner.graph) <= 7
        out[f"{cell[0]},{cell[1]}"] = round(hits / runs, 3)
    rows, cols = layout.shape
    for r in range(rows):
        print(" ".join(f"{out[f'{r},{c}']:4.2f}" if f"{r},{c}" in out else " ## " for c in range(cols)))
    values = sorted(out.values())
    print(f"{len(values)} start cells, median {float(np.median(values)):.2f}")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs-per-start", type=int, default=200)
    parser.add_argument("--random-runs", type=int, default=1000)
    parser.add_argument("--per-cell", action="store_true")
    args = parser.parse_args()
    for option, value, low in (
        ("--runs-per-start", args.runs_per_start, 1),
        ("--random-runs", args.random_runs, 1),
    ):
        if value < low:
            parser.error(f"{option} {value}: expected at least {low}")
    if args.per_cell:
        print(json.dumps({"fraction_4_to_7_per_start_cell": per_cell(args.runs_per_start)}))
        return
    # The start cells `takeapart learn maze --runs 20 --seed 0` draws (disassembly_learning.learn_task).
    candidates = paper_layout().start_cells
    learn_starts = [candidates[int(i)] for i in np.random.default_rng(0).integers(len(candidates), size=20)]
    random_starts = [
        candidates[int(i)] for i in np.random.default_rng(1).integers(len(candidates), size=args.random_runs)
    ]
    rows = []
    for starts_name, cells in (
        ("the 20 starts of learn maze", [c for c in learn_starts for _ in range(args.runs_per_start)]),
        ("uniformly random starts", random_starts),
    ):
        for variant in ("way back (default)", "way back last", "no way back", "start passed"):
            rows.append({"starts": starts_name, "variant": variant, **count_states(variant, cells, seed=2)})
    head = f"{'starts':<28} {'variant':<19} {'runs':>5} {'4-7':>6} {'8-9':>6} {'capped/run':>10}"
    print(f"{head} {'actions 1':>9} {'optimal 5':>9}")
    for r in rows:
        print(
            f"{r['starts']:<28} {r['variant']:<19} {r['runs']:>5} {r['fraction_4_to_7']:>6} "
            f"{r['fraction_8_to_9']:>6} {r['capped_rollouts_per_run']:>10} {r['first_rollout_actions']:>9} "
            f"{r['greedy_optimal_at_5']:>9}"
        )
    print(json.dumps({"maze_state_counts": rows}))


if __name__ == "__main__":
    main()
