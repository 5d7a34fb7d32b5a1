"""Figures of the experiments: functions that take an experiment's result and return a matplotlib
``Figure`` (rendered by the caller with :func:`takeapart.io.figure_bytes` and written with the other results).

Figures are built with ``matplotlib.figure.Figure``, not ``pyplot``, so no GUI backend or global
state is involved.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from takeapart.experiments.maze_learning import MazeGraph, MazeResult
    from takeapart.worlds.gridmaze import Cell, Layout

__all__ = ["KIND_COLOURS", "plot_maze_learning_curves", "plot_maze_states"]

KIND_COLOURS: dict[str, str] = {
    "start": "#f7d93c",  # yellow
    "decision": "#9fd3f5",  # light blue
    "penalty": "#a6a6a6",  # grey
    "target": "#5cc45c",  # green
}
"""Colours of the key-state kinds, as in the paper's Fig. 3."""

_TITLES = {"sarsa": "flat SARSA (every cell a state)", "hrl": "hierarchical RL (key states)"}


def plot_maze_learning_curves(result: MazeResult) -> Any:
    """Fig. 3, bottom: mean ± std (shaded) over runs of the actions per episode, one panel per method.

    Each panel also gives the fraction of runs whose greedy policy is a shortest path, on a second
    axis, since the action counts alone hide the ε-exploration that goes on after convergence. A
    panel whose method had episodes cut off at ``max_actions`` says so in a second title line: each
    counts with ``max_actions`` actions, and a few of them can make most of the curve.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4), layout="constrained")
    axes = fig.subplots(1, 2)
    episodes = np.arange(1, result.episodes + 1)
    for ax, method in zip(axes, ("sarsa", "hrl"), strict=True):
        runs = result.methods[method]
        mean = runs.actions.mean(axis=0)
        std = runs.actions.std(axis=0)
        marker = "o" if result.episodes == 1 else None  # a single episode is a point, not a line
        ax.plot(episodes, mean, color="C0", marker=marker, label="actions per episode (mean)")
        ax.fill_between(episodes, np.maximum(mean - std, 0), mean + std, color="C0", alpha=0.25, lw=0)
        ax.set_title(_title_with_cuts(method, result), fontsize="medium")
        ax.set_xlabel("episode")
        ax.set_ylabel("high-level actions to reach the exit")
        ax.set_xlim(*((1, result.episodes) if result.episodes > 1 else (0.5, 1.5)))  # no empty range
        ax.set_ylim(bottom=0)
        frac = ax.twinx()
        frac.plot(
            episodes,
            runs.greedy_optimal.mean(axis=0),
            color="C3",
            ls="--",
            marker=marker,
            label="greedy optimal",
        )
        frac.set_ylim(0, 1.05)
        frac.set_ylabel("fraction of runs with a shortest greedy path", color="C3")
        lines = ax.get_lines() + frac.get_lines()
        ax.legend(lines, [str(line.get_label()) for line in lines], loc="center right", fontsize="small")
    fig.suptitle(f"{result.layout.name}: {result.runs} runs, start {result.start} (shaded: ± 1 std)")
    return fig


def _title_with_cuts(method: str, result: MazeResult) -> str:
    """The panel title, with a line on the episodes cut off at ``max_actions`` if there were any."""
    runs = result.methods[method]
    capped = int(runs.capped.sum())
    if not capped:
        return _TITLES[method]
    limit = f"{result.config.max_actions:,}".replace(",", " ")
    return (
        f"{_TITLES[method]}\n{capped} of {runs.capped.size} episodes cut at {limit} actions, "
        f"with {runs.capped_actions_fraction():.0%} of all actions"
    )


def plot_maze_states(result: MazeResult) -> Any:
    """Fig. 3, top: the maze with the states of run 0 coloured by kind and numbered in discovery order
    (1 = the start), flat SARSA left and hierarchical RL right."""
    from matplotlib.figure import Figure

    rows, cols = result.layout.shape
    cell = min(0.55, 8.0 / max(rows, cols))  # inches a cell; a large maze is shrunk to fit ~16 × 9 in
    fig = Figure(
        figsize=(max(2 * (cols * cell + 0.6), 6.0), max(rows * cell + 1.0, 3.0)), layout="constrained"
    )
    axes = fig.subplots(1, 2)
    for ax, method in zip(axes, ("sarsa", "hrl"), strict=True):
        _draw_maze(ax, result.layout, result.example_graphs[method])
        n = len(result.example_graphs[method])
        ax.set_title(f"{_TITLES[method]}: {n} states", fontsize="medium")
    start = result.start_cells[0]
    fig.suptitle(f"{result.layout.name}, run 0, start at row {start[0]}, column {start[1]}")
    return fig


def _draw_maze(ax: Any, layout: Layout, graph: MazeGraph) -> None:
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Rectangle

    rows, cols = layout.shape
    walls = np.array([[ch == "#" for ch in row] for row in layout.rows], dtype=float)
    ax.imshow(walls, cmap=ListedColormap(["white", "#303030"]), vmin=0, vmax=1, origin="upper")
    fontsize = 9 if len(graph) < 100 else 6
    for state in graph.states:
        r, c = _cell(state.place)
        ax.add_patch(
            Rectangle((c - 0.5, r - 0.5), 1, 1, facecolor=KIND_COLOURS[state.kind.value], edgecolor="none")
        )
        ax.text(c, r, str(state.id + 1), ha="center", va="center", fontsize=fontsize)
    if max(rows, cols) <= 60:  # cell lines; beyond, they would be all there is to see
        ax.set_xticks(np.arange(-0.5, cols, 1), minor=True)
        ax.set_yticks(np.arange(-0.5, rows, 1), minor=True)
        ax.grid(which="minor", color="#d0d0d0", lw=0.5)
    ax.tick_params(which="both", length=0, labelbottom=False, labelleft=False)
    handles = [Rectangle((0, 0), 1, 1, facecolor=colour) for colour in KIND_COLOURS.values()]
    ax.legend(
        handles,
        list(KIND_COLOURS),
        loc="upper center",
        bbox_to_anchor=(0.5, 0.0),
        ncol=4,
        fontsize="small",
        frameon=False,
    )


def _cell(place: Cell) -> tuple[int, int]:
    return int(place[0]), int(place[1])
