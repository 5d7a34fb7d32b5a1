"""The maze experiment (Fig. 3): what it must show, and that it is reproducible."""

from __future__ import annotations

import json

import numpy as np
import pytest

from takeapart.errors import InputError, LayoutError
from takeapart.experiments.maze_learning import (
    METHODS,
    MazeGraph,
    greedy_is_optimal,
    greedy_route_moves,
    run_maze_experiment,
    summary_from_result,
)
from takeapart.experiments.plots import KIND_COLOURS, plot_maze_learning_curves, plot_maze_states
from takeapart.learning.graph import DisassemblyGraph
from takeapart.learning.hierarchical import LearningConfig
from takeapart.learning.protocol import StateKind
from takeapart.learning.sarsa import QTable
from takeapart.worlds.gridmaze import Corridor, Layout, generate_maze, paper_layout, parse_layout

EPISODE = 5  # "by episode 5" (issue 2)


def fractions_at_episode_5(layout: Layout, runs: int = 100) -> tuple[dict[str, float], dict[str, float]]:
    summary = summary_from_result(run_maze_experiment(layout, runs=runs, episodes=EPISODE, seed=0))
    optimal = {m: v["greedy_optimal_fraction"][EPISODE - 1] for m, v in summary["methods"].items()}
    exits = {m: v["greedy_exit_fraction"][EPISODE - 1] for m, v in summary["methods"].items()}
    return optimal, exits


def test_hrl_learns_the_paper_maze_in_a_few_episodes_and_flat_sarsa_does_not() -> None:
    optimal, _ = fractions_at_episode_5(paper_layout())
    assert optimal["hrl"] >= 0.95
    assert optimal["sarsa"] <= optimal["hrl"] - 0.4


# Perfect mazes of other shapes, each exit side once; sizes near the paper's (30-40 corridor cells).
# The same LearningConfig as for the paper maze: nothing is retuned.
PERFECT = [(3, 5, "north"), (4, 4, "east"), (5, 3, "south"), (3, 6, "west")]


@pytest.mark.parametrize(("rows", "cols", "side"), PERFECT, ids=[f"{r}x{c}-{s}" for r, c, s in PERFECT])
def test_the_same_holds_on_generated_perfect_mazes(rows: int, cols: int, side: str) -> None:
    layout = generate_maze(rows, cols, np.random.default_rng(0), exit_side=side)
    optimal, _ = fractions_at_episode_5(layout, runs=60)
    assert optimal["hrl"] >= 0.95
    assert optimal["sarsa"] <= optimal["hrl"] - 0.4


# Mazes with loops: each shape's first eight generated mazes (maze seeds 0-7, none picked by outcome).
LOOPY = [(4, 4, 1, "east"), (4, 5, 2, "south"), (3, 6, 2, "north"), (4, 4, 3, "west")]
LOOPY_IDS = [f"{r}x{c}-{n}loops-{s}" for r, c, n, s in LOOPY]
MAZE_SEEDS = range(8)


def loop_mazes(rows: int, cols: int, loops: int, side: str) -> list[tuple[int, Layout]]:
    """(maze seed, layout) of each maze of the shape."""
    return [
        (seed, generate_maze(rows, cols, np.random.default_rng(seed), loops=loops, exit_side=side))
        for seed in MAZE_SEEDS
    ]


@pytest.mark.parametrize(("rows", "cols", "loops", "side"), LOOPY, ids=LOOPY_IDS)
def test_with_loops_hrl_mostly_gets_out_and_beats_flat_sarsa(
    rows: int, cols: int, loops: int, side: str
) -> None:
    # What holds with loops (measured over these 32 mazes: HRL gets out in 0.72-1.00 of the runs, flat
    # SARSA in 0.05-0.45; the greedy route is a shortest one in 0.35-0.95 against 0.05-0.45).
    for seed, layout in loop_mazes(rows, cols, loops, side):
        optimal, exits = fractions_at_episode_5(layout, runs=60)
        assert exits["hrl"] >= 0.7, (seed, exits)
        assert exits["sarsa"] <= exits["hrl"] - 0.4, (seed, exits)
        assert optimal["sarsa"] < optimal["hrl"], (seed, optimal)


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="known limitation (issue 2, open): with loops, SARSA with Q0 = 0 keeps the first route it found "
    "to the exit: Eq. 2 carries values back one decision per visit, so an alternative keeps the value its "
    "first visit left (0 or below) until the greedy policy takes it again, which at epsilon = 0.05 it rarely "
    "does; in 73 % of the misses a shortest route is already explored (examples/loop_diagnosis.py; "
    "docs/grid-maze.md)",
)
@pytest.mark.parametrize(("rows", "cols", "loops", "side"), LOOPY, ids=LOOPY_IDS)
def test_with_loops_hrl_finds_the_shortest_route_by_episode_5(
    rows: int, cols: int, loops: int, side: str
) -> None:
    for seed, layout in loop_mazes(rows, cols, loops, side):
        optimal, _ = fractions_at_episode_5(layout, runs=60)
        assert optimal["hrl"] >= 0.95, (seed, optimal)


def test_same_seed_same_summary_different_seed_different() -> None:
    def summary(seed: int) -> str:
        result = run_maze_experiment(paper_layout(), runs=6, episodes=4, seed=seed)
        return json.dumps(summary_from_result(result), sort_keys=True)

    assert summary(3) == summary(3)
    assert summary(3) != summary(4)


def test_summary_has_the_issue_keys_and_consistent_values() -> None:
    layout = paper_layout()
    result = run_maze_experiment(layout, runs=8, episodes=6, seed=1)
    s = summary_from_result(result)
    assert {"layout", "runs", "episodes", "seed", "methods", "optimal_moves_mean"} <= set(s)
    assert (s["layout"], s["runs"], s["episodes"], s["seed"]) == ("paper", 8, 6, 1)
    for m in ("sarsa", "hrl"):
        v = s["methods"][m]
        for key in ("actions_mean", "actions_std", "moves_mean", "moves_std", "greedy_optimal_fraction"):
            assert len(v[key]) == 6
        assert v["states_min"] <= v["states_mean"] <= v["states_max"]
        # The values are those of the runs, episode by episode (std over runs, population form).
        runs = result.methods[m]
        for key, per_run in (("actions", runs.actions), ("moves", runs.moves)):
            assert v[f"{key}_mean"] == pytest.approx([np.mean(per_run[:, e]) for e in range(6)])
            assert v[f"{key}_std"] == pytest.approx([np.std(per_run[:, e], ddof=0) for e in range(6)])
        assert v["greedy_optimal_fraction"] == pytest.approx(
            [np.mean(runs.greedy_optimal[:, e]) for e in range(6)]
        )
        assert (v["states_min"], v["states_max"]) == (runs.states.min(), runs.states.max())
        assert v["states_mean"] == pytest.approx(np.mean(runs.states))
    # A flat action is one cell move; a hierarchical one is a whole corridor.
    assert s["methods"]["sarsa"]["actions_mean"] == s["methods"]["sarsa"]["moves_mean"]
    assert s["methods"]["hrl"]["moves_mean"][0] >= s["methods"]["hrl"]["actions_mean"][0]
    # Flat SARSA's states are cells, at most all corridor cells; HRL's are key cells (paper: 3
    # junctions, 4 dead ends, the exit, and the start).
    assert s["methods"]["sarsa"]["states_max"] <= len(layout.corridor_cells)
    assert s["methods"]["hrl"]["states_max"] <= 3 + 4 + 1 + 1
    starts = result.start_cells
    assert s["optimal_moves_mean"] == pytest.approx(np.mean([layout.exit_distance[c] for c in starts]))


def test_start_s_uses_the_layouts_start_and_is_refused_without_one() -> None:
    layout = parse_layout("#E####\n#....#\n##.#.#\n#S...#\n######\n", "small.txt")
    result = run_maze_experiment(layout, runs=3, episodes=3, start="S")
    assert set(result.start_cells) == {(3, 1)}
    with pytest.raises(LayoutError, match=r"^paper:1:1: no start 'S'"):
        run_maze_experiment(paper_layout(), runs=1, episodes=1, start="S")


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"runs": 0}, "runs"),
        ({"episodes": -1}, "episodes"),
        ({"seed": -2}, "seed"),
        ({"start": "x"}, "start"),
    ],
)
def test_bad_arguments_are_named(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(InputError, match=rf"^{name}: "):
        run_maze_experiment(paper_layout(), **kwargs)  # type: ignore[arg-type]


def test_a_layout_that_is_not_a_layout_is_named() -> None:
    # A path or the name 'paper' was an AttributeError ('str' object has no attribute 'start_cells').
    with pytest.raises(InputError, match=r"^layout: 'paper' \(a str\), expected a Layout: load_layout"):
        run_maze_experiment("paper", runs=1, episodes=1)  # type: ignore[arg-type]


def test_numpy_integers_are_taken_as_ints() -> None:
    # A count from numpy (np.arange, a loaded array) is an integer: it gives the Python int's result
    # (and a JSON-able summary), not "np.int64(4), expected an integer >= 1".
    plain = summary_from_result(run_maze_experiment(paper_layout(), runs=3, episodes=2, seed=4))
    result = run_maze_experiment(paper_layout(), runs=np.int64(3), episodes=np.int32(2), seed=np.uint64(4))
    assert json.dumps(summary_from_result(result)) == json.dumps(plain)


def hand_built(west_moves: int, east_moves: int) -> tuple[MazeGraph, QTable]:
    """Start 0 with two routes (west, east) to junction 1, whose north edge reaches target 2."""

    def corridor(n: int) -> Corridor:
        return Corridor(tuple((0, i) for i in range(n + 1)))

    graph: MazeGraph = DisassemblyGraph()
    graph.add_state(StateKind.START, (5, 5), [(0, -1), (0, 1)])
    graph.add_state(StateKind.DECISION, (1, 5), [(-1, 0), (0, 1)])
    graph.add_state(StateKind.TARGET, (0, 5), [])
    for action, n, dest in zip(graph.states[0].actions, (west_moves, east_moves), (1, 1), strict=True):
        action.edge, action.destination = corridor(n), dest
    north = graph.states[1].actions[0]
    north.edge, north.destination = corridor(1), 2
    q = QTable()
    q.add_state(2)
    q.add_state(2)
    q.add_state(0)
    for s, a, v in ((0, 0, 9.0), (0, 1, 9.0), (1, 0, 10.0)):
        q.set(s, a, v)
    return graph, q


def test_greedy_route_check_follows_ties_and_rejects_detours() -> None:
    graph, q = hand_built(4, 4)
    assert greedy_route_moves(graph, q) == {5}  # a tie between two equally short routes
    assert greedy_is_optimal(graph, q, 5)
    assert not greedy_is_optimal(graph, q, 4)

    graph, q = hand_built(4, 6)
    assert greedy_route_moves(graph, q) == {5, 7}  # the tie may take the long way
    assert not greedy_is_optimal(graph, q, 5)
    q.set(0, 0, 9.5)
    assert greedy_is_optimal(graph, q, 5)

    graph, q = hand_built(4, 4)
    graph.states[0].actions[1].edge = graph.states[0].actions[1].destination = None
    assert greedy_route_moves(graph, q) is None  # through a tie with an unexplored action

    graph, q = hand_built(4, 4)
    q.set(0, 1, 8.0)
    q.set(1, 1, 11.0)
    graph.states[1].actions[1].edge, graph.states[1].actions[1].destination = Corridor(((1, 5), (5, 5))), 0
    assert greedy_route_moves(graph, q) is None  # the greedy route loops back to the start


def test_greedy_route_check_skips_dropped_actions_as_the_greedy_policy_does() -> None:
    graph, q = hand_built(4, 6)
    east = graph.states[0].actions[1]
    q.set(0, 1, 9.5)  # the long way east is best...
    assert greedy_route_moves(graph, q) == {7}
    east.failures, east.dropped = 2, True  # ...but dropped: the policy goes west
    assert greedy_route_moves(graph, q) == {5}
    q.set(0, 1, 9.0)  # nor is a tie with a dropped action a tie
    assert greedy_route_moves(graph, q) == {5}
    graph.states[0].actions[0].dropped = True  # nothing left to choose at the start
    assert greedy_route_moves(graph, q) is None


def test_episodes_cut_at_max_actions_are_counted_and_shown() -> None:
    # max_actions = 15 cuts most flat episodes (and few or no hierarchical ones): each is counted, in
    # the summary and in the learning curves' panel title.
    result = run_maze_experiment(
        paper_layout(), runs=4, episodes=3, seed=0, config=LearningConfig(max_actions=15)
    )
    summary = json.loads(json.dumps(summary_from_result(result)))
    for method in METHODS:
        runs, v = result.methods[method], summary["methods"][method]
        cut = ~runs.reached & (runs.actions == 15)
        assert np.array_equal(runs.capped, cut), method
        assert v["capped_episodes"] == int(cut.sum())
        assert v["capped_runs"] == int(cut.any(axis=1).sum())
        assert v["capped_actions_fraction"] == pytest.approx(runs.actions[cut].sum() / runs.actions.sum())
    n = summary["methods"]["sarsa"]["capped_episodes"]
    assert n > 0
    titles = [ax.get_title() for ax in plot_maze_learning_curves(result).axes if ax.get_title()]
    share = summary["methods"]["sarsa"]["capped_actions_fraction"]
    assert f"\n{n} of 12 episodes cut at 15 actions, with {share:.0%} of all actions" in titles[0]

    result = run_maze_experiment(paper_layout(), runs=2, episodes=2, seed=0)
    assert all(v["capped_episodes"] == 0 for v in summary_from_result(result)["methods"].values())
    titles = [ax.get_title() for ax in plot_maze_learning_curves(result).axes if ax.get_title()]
    assert len(titles) == 2  # both panels are titled ...
    assert not any("cut" in title for title in titles)  # ... and say nothing of cut episodes


def test_start_cells_vary_across_runs_and_are_shared_by_both_methods(monkeypatch: pytest.MonkeyPatch) -> None:
    from takeapart.experiments import maze_learning

    starts: dict[str, list[tuple[int, int]]] = {m: [] for m in METHODS}
    make = maze_learning._lower_level

    def recording(method: str, layout: Layout, start: tuple[int, int]) -> object:
        starts[method].append(start)
        return make(method, layout, start)

    monkeypatch.setattr(maze_learning, "_lower_level", recording)
    result = run_maze_experiment(paper_layout(), runs=8, episodes=1, seed=0)
    assert starts["sarsa"] == starts["hrl"] == list(result.start_cells)
    assert len(set(result.start_cells)) >= 4  # drawn per run, from about 30 corridor cells
    assert [g.states[0].place for g in result.example_graphs.values()] == [result.start_cells[0]] * 2


def test_maze_picture_shows_run_0_s_states_by_kind_numbered_from_1() -> None:
    # Fig. 3, top: each state of run 0 a cell coloured by its kind (start yellow, decision light blue,
    # penalty grey, target green) and numbered in discovery order from 1, flat SARSA left, HRL right.
    from matplotlib.colors import to_hex
    from matplotlib.patches import Rectangle

    result = run_maze_experiment(paper_layout(), runs=2, episodes=3, seed=5)
    fig = plot_maze_states(result)
    panels = [ax for ax in fig.axes if ax.get_images()]
    assert len(panels) == 2
    for ax, method in zip(panels, METHODS, strict=True):
        graph = result.example_graphs[method]
        cells = {
            (round(p.get_y() + 0.5), round(p.get_x() + 0.5)): to_hex(p.get_facecolor())
            for p in ax.patches
            if isinstance(p, Rectangle)
        }
        labels = {(round(t.get_position()[1]), round(t.get_position()[0])): t.get_text() for t in ax.texts}
        assert cells == {s.place: KIND_COLOURS[s.kind.value] for s in graph.states}, method
        assert labels == {s.place: str(s.id + 1) for s in graph.states}, method
        assert ax.get_title().endswith(f": {len(graph)} states")
    start = result.start_cells[0]
    assert fig.get_suptitle().endswith(f"run 0, start at row {start[0]}, column {start[1]}")
    yellow, light_blue, grey, green = "#f7d93c", "#9fd3f5", "#a6a6a6", "#5cc45c"
    assert {"start": yellow, "decision": light_blue, "penalty": grey, "target": green} == KIND_COLOURS


def test_learning_curves_plot_the_mean_actions_and_the_greedy_optimal_fraction() -> None:
    # Fig. 3, bottom: per method the mean high-level actions per episode (shaded ± std), and on the
    # twin axis the fraction of runs whose greedy policy is a shortest path (not merely gets out).
    # Two exits, 3 and 4 cells from S: a greedy route that gets out need not be a shortest one.
    layout = parse_layout("E..S...E\n", "two exits")
    result = run_maze_experiment(layout, runs=6, episodes=4, seed=0, start="S")
    assert not np.array_equal(result.methods["hrl"].greedy_optimal, result.methods["hrl"].greedy_exits)
    fig = plot_maze_learning_curves(result)
    panels = [ax for ax in fig.axes if ax.get_ylabel() == "high-level actions to reach the exit"]
    twins = [ax for ax in fig.axes if ax.get_ylabel().startswith("fraction of runs")]
    assert len(panels) == len(twins) == 2
    for ax, twin, method in zip(panels, twins, METHODS, strict=True):
        runs = result.methods[method]
        [mean] = ax.get_lines()
        assert mean.get_ydata().tolist() == pytest.approx(runs.actions.mean(axis=0).tolist())
        [band] = ax.collections
        low, high = band.get_paths()[0].vertices[:, 1].min(), band.get_paths()[0].vertices[:, 1].max()
        std = runs.actions.std(axis=0)
        assert high == pytest.approx(float((runs.actions.mean(axis=0) + std).max()))
        assert low == pytest.approx(float(np.maximum(runs.actions.mean(axis=0) - std, 0).min()))
        [fraction] = twin.get_lines()
        assert fraction.get_ydata().tolist() == pytest.approx(runs.greedy_optimal.mean(axis=0).tolist())
