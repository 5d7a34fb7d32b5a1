"""How much do parallel assembly trials save? ``takeapart assemble``'s trials with 1 and with N processes.

Learns a bulb skill first (``--episodes`` roll-outs on the simulated Panda, not timed), then runs the same
perturbed trials (no ILC cycles) with ``--jobs 1`` and with ``--jobs N`` side by side, alternating, best of
``--repeats``, and checks that both give the same ``summary.json`` figures. Times are wall time: the point
of the processes is to use the other cores (on a shared machine the other jobs' turns count in it too).
Prints a table, then as its last line one JSON object with the same figures:

    python benchmarks/assembly_speed.py [--trials 6] [--jobs 2] [--repeats 2] [--episodes 3]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
from pathlib import Path

from takeapart.experiments.assembly_ilc import Perturbations, run_assembly_from_skill
from takeapart.experiments.disassembly_learning import learn_task
from takeapart.skill import save_skill
from takeapart.tasks import load_task

PERTURB = Perturbations(grasp=0.0002, casing=0.0002)
"""Small random errors, so that the trials differ from one another."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=6)
    parser.add_argument(
        "--jobs", type=int, default=max(2, os.cpu_count() or 1), help="default: the CPU cores, at least 2"
    )
    parser.add_argument("--repeats", type=int, default=2, help="measurements of each; the best is kept")
    parser.add_argument("--episodes", type=int, default=3, help="roll-outs of the skill's learning run")
    args = parser.parse_args()
    # --jobs 1 would time one process against itself
    for option, value, low in (
        ("--trials", args.trials, 1),
        ("--jobs", args.jobs, 2),
        ("--repeats", args.repeats, 1),
        ("--episodes", args.episodes, 1),
    ):
        if value < low:
            parser.error(f"{option} {value}: expected at least {low}")

    results = learn_task(load_task("bulb"), runs=1, episodes=args.episodes, seed=0)
    skill = results.runs[0].skill
    if skill is None or not results.runs[0].success:
        raise SystemExit(f"the bulb skill was not learned in {args.episodes} roll-outs")
    best = {1: math.inf, args.jobs: math.inf}
    summaries: dict[int, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        skill_file = Path(tmp) / "skill.json"
        save_skill(skill, skill_file)
        for _ in range(args.repeats):
            for jobs in best:
                t0 = time.perf_counter()
                run = run_assembly_from_skill(
                    str(skill_file),
                    out=str(Path(tmp) / f"jobs{jobs}"),
                    trials=args.trials,
                    ilc_cycles=0,
                    perturbations=PERTURB,
                    jobs=jobs,
                )
                best[jobs] = min(best[jobs], time.perf_counter() - t0)
                summaries[jobs] = json.dumps(run.summary, sort_keys=True, default=str)
    same = len(set(summaries.values())) == 1
    assembled = sum(json.loads(summaries[1])["success"])

    print(f"bulb skill ({args.episodes} roll-outs), {args.trials} perturbed trials, best of {args.repeats}")
    print(f"{'processes':>9} {'wall s':>8} {'s/trial':>8}")
    for jobs, wall in best.items():
        print(f"{jobs:>9} {wall:>8.1f} {wall / args.trials:>8.2f}")
    ratio = best[args.jobs] / best[1]
    print(f"wall time, {args.jobs} processes / 1: {ratio:.2f}; same results: {same}; assembled {assembled}")
    figures = {
        "trials": args.trials,
        "jobs": args.jobs,
        "repeats": args.repeats,
        "wall_s_1_job": round(best[1], 2),
        f"wall_s_{args.jobs}_jobs": round(best[args.jobs], 2),
        "ratio": round(ratio, 3),
        "same_results": same,
        "assembled": assembled,
    }
    print(json.dumps({"assembly_speed": figures}))


if __name__ == "__main__":
    main()
