"""``takeapart maze``: the paper's Fig. 3, flat SARSA against hierarchical RL on a grid maze.

Writes ``DIR/summary.json`` (keys in :func:`takeapart.experiments.maze_learning.summary_from_result`),
``DIR/learning_curves.png`` (Fig. 3, bottom) and ``DIR/maze.png`` (Fig. 3, top), then prints a short
table of the result.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from takeapart.commands import (
    MAX_EPISODES,
    MAX_SEED,
    counted,
    path_of,
    path_text,
    require_at_least,
    require_at_most,
)

DEFAULT_OUT = Path("runs") / "maze"
_REPORTED_EPISODES = (1, 2, 5, 10)
MAX_RUNS = 10_000
"""Most --runs: the results keep every episode of every run (more is a typo, not an experiment)."""
OUT_FILES = ("summary.json", "learning_curves.png", "maze.png")


def add_parser(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "maze",
        help="flat SARSA vs hierarchical RL on a grid maze (paper Fig. 3)",
        description="The paper's Fig. 3: flat SARSA against hierarchical RL on a grid maze. Writes "
        "summary.json, learning_curves.png and maze.png to --out and prints a table.",
    )
    parser.add_argument(
        "--layout",
        type=path_text,
        default="paper",
        metavar="PATH|paper",
        help="layout file, one line per row of '#' wall, '.' corridor, 'E' exit, 'S' start; "
        "or 'paper' for the shipped 6x9 maze (default: paper)",
    )
    parser.add_argument("--runs", type=int, default=100, help="independent runs per method (default: 100)")
    parser.add_argument("--episodes", type=int, default=30, help="episodes per run (default: 30)")
    parser.add_argument("--seed", type=int, default=0, help="seed of everything random (default: 0)")
    parser.add_argument(
        "--start",
        choices=("random", "S"),
        default="random",
        help="each run's start: a random corridor cell, or the layout's S (default: random)",
    )
    parser.add_argument(
        "--out",
        type=path_of,
        default=DEFAULT_OUT,
        metavar="DIR",
        help=f"output folder (default: {DEFAULT_OUT})",
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from takeapart.experiments.maze_learning import (
        check_experiment_arguments,
        run_maze_experiment,
        summary_from_result,
    )
    from takeapart.experiments.plots import plot_maze_learning_curves, plot_maze_states
    from takeapart.io import check_writable_dir, figure_bytes, json_bytes, write_files_atomic
    from takeapart.progress import Progress
    from takeapart.worlds.gridmaze import load_layout

    layout = load_layout(args.layout)
    require_at_least(1, {"--runs": args.runs, "--episodes": args.episodes})
    require_at_least(0, {"--seed": args.seed})
    check_experiment_arguments(
        layout, runs=args.runs, episodes=args.episodes, seed=args.seed, start=args.start
    )
    require_at_most(
        {
            "--runs": (args.runs, MAX_RUNS),
            "--episodes": (args.episodes, MAX_EPISODES),
            "--seed": (args.seed, MAX_SEED),
        }
    )
    check_writable_dir(args.out, files=OUT_FILES)
    with Progress(args.runs, "maze", "run") as bar:
        result = run_maze_experiment(
            layout,
            runs=args.runs,
            episodes=args.episodes,
            seed=args.seed,
            start=args.start,
            progress=lambda: bar.update(1),
        )
    summary = summary_from_result(result)
    out: Path = args.out
    write_files_atomic(
        {
            out / "learning_curves.png": figure_bytes(plot_maze_learning_curves(result), dpi=120),
            out / "maze.png": figure_bytes(plot_maze_states(result), dpi=120),
            out / "summary.json": json_bytes(summary),
        }
    )
    print(format_table(summary))
    print(f"wrote {out / 'summary.json'}, {out / 'learning_curves.png'}, {out / 'maze.png'}")
    return 0


def format_table(summary: dict[str, Any]) -> str:
    """A few numbers of ``summary.json`` as a plain-text table, with the episodes cut off at
    ``max_actions`` counted per method (they weigh in the means with ``max_actions`` actions each)."""
    episodes = [e for e in _REPORTED_EPISODES if e <= summary["episodes"]]
    if summary["episodes"] not in episodes:
        episodes.append(summary["episodes"])
    max_actions = summary["learning"]["max_actions"]
    total = summary["runs"] * summary["episodes"]
    head = f"{'method':<7} {'states':>13}  {'cut':>13}  " + "  ".join(
        f"{'ep ' + str(e):>15}" for e in episodes
    )
    lines = [
        f"{summary['layout']}: {counted(summary['runs'], 'run')} x "
        f"{counted(summary['episodes'], 'episode')}, "
        f"seed {summary['seed']}, start {summary['start']}; "
        f"shortest path {summary['optimal_moves_mean']:.1f} moves on average",
        "each episode column: mean high-level actions / mean cell moves / fraction greedy-optimal",
        f"cut: episodes stopped at max_actions = {max_actions} before the exit (of {total} per method); "
        f"each counts {max_actions} actions in the means",
        head,
    ]
    notes = []
    for method, m in summary["methods"].items():
        states = f"{m['states_mean']:.1f} [{m['states_min']}-{m['states_max']}]"
        capped = m["capped_episodes"]
        cut = f"{capped} ({capped / total:.1%})"
        cells = "  ".join(
            f"{m['actions_mean'][i]:>5.0f}/{m['moves_mean'][i]:>5.0f}/{m['greedy_optimal_fraction'][i]:.2f}"
            for i in (e - 1 for e in episodes)
        )
        lines.append(f"{method:<7} {states:>13}  {cut:>13}  {cells}")
        if capped:
            notes.append(
                f"{method}: the {capped} cut episodes ({m['capped_runs']} of {summary['runs']} runs) hold "
                f"{m['capped_actions_fraction']:.0%} of its actions"
            )
    return "\n".join(lines + notes)
