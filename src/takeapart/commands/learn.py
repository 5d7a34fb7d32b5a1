"""``takeapart learn TASK``: autonomous disassembly learning (paper Sec. V, Figs. 4 and 5).

Runs ``--runs`` independent learning runs of the task (one process each, ``--jobs`` at a time), then
writes into ``--out``: ``skill.json`` (the first run's skill, for ``takeapart assemble``),
``summary.json`` (keys in :func:`takeapart.experiments.disassembly_learning.summary_from_results`),
``learning.png`` (Fig. 5 bottom) and ``graph.png`` (Fig. 5 top / Fig. 4), with ``--film`` also
``rollouts.gif`` (run 0's roll-outs, animated), and prints a short table.

``--resume SKILL`` goes on with the one run of a skill ``learn`` wrote, for ``--episodes`` more
roll-outs, from the graph, Q table, random streams and tallies the skill keeps: the results are those
the run would have given had it gone on (a real robot's learning, stopped and taken up again). Ctrl-C
during a single run writes the results of its finished roll-outs (those of a run of that many) and
exits with status 130; ``--resume`` goes on from them.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from takeapart.commands import (
    MAX_EPISODES,
    MAX_JOBS,
    MAX_SEED,
    counted,
    default_jobs,
    path_of,
    path_text,
    require_at_least,
    require_at_most,
)

DEFAULT_OUT = Path("runs") / "learn"
MAX_RUNS = 10_000
"""Most --runs (each spawns its seed and, with --jobs, a process): more is a typo, not an experiment."""
OUT_FILES = ("skill.json", "summary.json", "learning.png", "graph.png")


def add_parser(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "learn",
        help="learn to take a task apart (paper Sec. V: maze Fig. 4, bulb Fig. 5)",
        description="Learn the disassembly of TASK with the compliant explorer under hierarchical RL "
        "(Algorithm 1). Writes skill.json, summary.json, learning.png and graph.png to --out.",
    )
    parser.add_argument(
        "task", type=path_text, metavar="TASK", help="a bundled task (bulb, maze) or a task file (TOML)"
    )
    parser.add_argument("--episodes", type=int, default=None, help="roll-outs per run (default: the task's)")
    parser.add_argument("--runs", type=int, default=1, help="independent learning runs (default: 1)")
    parser.add_argument(
        "--seed", type=int, default=None, help="seed of everything random (default: the task's)"
    )
    parser.add_argument(
        "--jobs", type=int, default=None, help="parallel processes, one per run (default: the CPU cores)"
    )
    parser.add_argument(
        "--world",
        choices=("sim", "pointmass"),
        default="sim",
        help="sim: the simulated Panda (MuJoCo); pointmass: the scene's fast point-mass analogue "
        "(default: sim)",
    )
    parser.add_argument(
        "--film",
        action="store_true",
        help="also film run 0's roll-outs offscreen into rollouts.gif (world sim; its run is unchanged)",
    )
    parser.add_argument(
        "--resume",
        type=path_text,
        default=None,
        metavar="SKILL",
        help="go on learning the run of SKILL (a skill file or a learn --out folder) for --episodes more "
        "roll-outs: as if its run had gone on (its seed, start and random streams; TASK must be its task)",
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
    from takeapart.errors import InputError
    from takeapart.experiments.disassembly_learning import (
        FILM_FILE,
        film_pace,
        learn_task,
        summary_from_results,
    )
    from takeapart.experiments.learning_plots import plot_learning_curve, plot_state_graph
    from takeapart.io import check_writable_dir, figure_bytes, json_bytes, write_files_atomic
    from takeapart.progress import Progress
    from takeapart.skill import skill_bytes
    from takeapart.tasks import load_task

    task = load_task(args.task)
    episodes = task.run.episodes if args.episodes is None else args.episodes
    seed = task.run.seed if args.seed is None else args.seed
    jobs = default_jobs(args.runs) if args.jobs is None else args.jobs
    resume, source = None, None
    if args.resume is not None:
        from takeapart.experiments.disassembly_learning import check_resumable
        from takeapart.skill import load_skill, skill_path

        source = str(skill_path(args.resume))
        resume = load_skill(args.resume)
        check_resumable(task, resume, args.world, source)
        if args.runs != 1:
            raise InputError(
                f"--runs {args.runs}: --resume goes on with the skill's one run; expected --runs 1"
            )
        if args.seed is not None and args.seed != resume.learning["seed"]:
            raise InputError(
                f"--seed {args.seed}: --resume goes on with the skill's random streams (seed "
                f"{resume.learning['seed']}); leave --seed out"
            )
        seed, jobs = resume.learning["seed"], 1
        if task.explorer.retrace_to_start:
            print(
                "note: with [explorer] retrace_to_start the run went back along its path between roll-outs; "
                "resumed, it begins with a reset of the robot and probes the start anew, so it goes on as "
                "another stretch of the learning, not exactly as the run that never stopped"
            )
        assert resume.run is not None  # check_resumable
        done = len(resume.run.roll_outs)
        require_at_most({"--episodes (with the skill's roll-outs)": (done + episodes, MAX_EPISODES)})
    require_at_least(1, {"--episodes": episodes, "--runs": args.runs, "--jobs": jobs})
    require_at_most(
        {"--episodes": (episodes, MAX_EPISODES), "--runs": (args.runs, MAX_RUNS), "--jobs": (jobs, MAX_JOBS)}
    )
    require_at_least(0, {"--seed": seed})
    require_at_most({"--seed": (seed, MAX_SEED)})
    if args.film and args.world != "sim":
        raise InputError(
            f"--film: the film is made on the simulated Panda; expected --world sim, not {args.world}"
        )
    check_writable_dir(args.out, files=(*OUT_FILES, FILM_FILE) if args.film else OUT_FILES)
    runs_bar = Progress(args.runs, f"learn {task.name}", "run")
    episodes_bar = Progress(args.runs * episodes, f"learn {task.name}", "roll-out")
    try:
        results = learn_task(
            task,
            runs=args.runs,
            episodes=episodes,
            seed=seed,
            jobs=jobs,
            world=args.world,
            progress=lambda _r: runs_bar.update(1),
            on_episode=lambda _i, _st: episodes_bar.update(1),
            film=args.film,
            resume=resume,
            resume_source=source or "",
            keep_on_interrupt=True,
        )
    finally:
        episodes_bar.close()
        runs_bar.close()
    out: Path = args.out
    summary = summary_from_results(results)
    first = results.runs[0]
    files = {} if first.skill is None else {out / "skill.json": skill_bytes(first.skill)}
    files[out / "learning.png"] = figure_bytes(plot_learning_curve(results), dpi=120)
    files[out / "graph.png"] = figure_bytes(plot_state_graph(results), dpi=120)
    if first.film is not None:
        files[out / FILM_FILE] = first.film
    files[out / "summary.json"] = json_bytes(summary)
    undone = first.skill is not None and not first.skill.greedy_path
    replaced = _disassembling_task(out / "skill.json") if undone else None
    # all or nothing: never a new skill beside an old summary, nor an earlier run's film
    write_files_atomic(files, remove=() if first.film is not None else (out / FILM_FILE,))
    _print_table(summary, out)
    if replaced is not None:
        print(
            f"note: {out / 'skill.json'} held a skill of task {replaced!r} that disassembled; this run's, "
            "which does not, replaced it (learn into another --out to keep a skill)"
        )
    if first.film is not None:
        pace = film_pace(first.film_speeds)
        print(f"wrote {out / FILM_FILE}: run 0's roll-outs at {pace} the robot's speed")
    if first.skill is not None and first.success and not first.skill.greedy_path:
        print(
            f"note: run 0's greedy policy does not reach the target yet, so 'takeapart assemble {out}' "
            "would refuse its skill; use more --episodes"
        )
    tables = [f"[{name}]" for name in ("assembly", "ilc") if name in task.raw]
    if tables and first.skill is not None:  # they change nothing here: say where they take effect
        print(
            f"note: {' and '.join(tables)} of {task.source} are the assembly's; the skill keeps them "
            f"for 'takeapart assemble {out}'"
        )
    if first.interrupted_during is not None:
        import shlex
        import sys

        k = first.interrupted_during
        left = results.resumed_after + episodes - (k - 1)  # of the roll-outs asked for
        world = [] if args.world == "sim" else ["--world", args.world]
        again = ["takeapart", "learn", args.task, *world, "--resume", str(out), "--episodes", str(left)]
        again += ["--out", str(out)]  # into the same folder (without it: runs/learn)
        unfilmed = "; no film" if args.film else ""
        print(
            f"takeapart learn: interrupted during roll-out {k}; wrote the results of roll-outs 1-{k - 1}"
            f"{unfilmed} (go on with '{shlex.join(again)}')",
            file=sys.stderr,
        )
        return 130
    return 0


def _disassembling_task(path: Path) -> str | None:
    """The task of the skill at ``path`` if its greedy policy disassembles, else None (no such file, or
    not a skill)."""
    from takeapart.errors import InputError
    from takeapart.skill import load_skill

    if not path.is_file():
        return None
    try:
        old = load_skill(path)
    except InputError:
        return None
    return old.task if old.greedy_path else None


def _print_table(summary: dict[str, Any], out: Path) -> None:
    runs = summary["runs"]
    resumed = f", went on after roll-out {summary['resumed_after']}" if "resumed_after" in summary else ""
    print(
        f"{summary['task']} ({summary['world']}): {counted(runs, 'run')} x "
        f"{counted(summary['episodes'], 'roll-out')}, "
        f"seed {summary['seed']}{resumed}"
    )
    kinds = [" ".join(f"{k}={v}" for k, v in run_kinds.items() if v) for run_kinds in summary["state_kinds"]]
    width = max(33, *(len(k) for k in kinds))  # the widest run's kinds, so the columns stay aligned
    print(
        f"run  states  {'kinds':<{width}}  success  greedy  optimal-after  peak N"
        "   sim s  wall s"
    )
    for i in range(runs):
        print(
            f"{i:>3}  {summary['states'][i]:>6}  {kinds[i]:<{width}}  {summary['success'][i]!s:<7}  "
            f"{summary['greedy_path_length'][i]:>6}  {summary['greedy_optimal_after'][i]:>13}  "
            f"{summary['peak_force_N'][i]:>6.1f}  {summary['sim_time_s'][i]:>6.1f}  "
            f"{summary['wall_time_s'][i]:>6.1f}"
        )
    mean = " ".join(f"{v:.2f}" for v in summary["actions_mean"])
    print(f"actions per roll-out (mean over runs): {mean}")
    print(f"disassembled in the last roll-out: {sum(summary['success'])}/{runs}")
    if any(summary["retraced_returns"]):  # [explorer] retrace_to_start
        print(
            f"returns to the start along the path: {sum(summary['retraced_returns'])}; "
            f"robot resets: {sum(summary['robot_resets'])} ({runs} to begin the runs)"
        )
    for i, statement in enumerate(summary["statements"]):
        if statement:
            print(f"run {i}: {statement}")
    print(f"wrote {out / 'summary.json'}, learning.png, graph.png, skill.json")
