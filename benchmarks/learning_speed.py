"""Speed of disassembly learning: wall time and simulated time of one learning run.

Runs one bulb learning run of 6 roll-outs and one maze run of the maze task's roll-outs (the bundled
tasks, run 0 of seed 0: the same start cell as run 0 of `takeapart learn maze`), both on the simulated
Panda by default, one after the other in this process, and prints a table; the last line is one JSON
object with the same figures, for machines.

    python benchmarks/learning_speed.py [--world sim|pointmass] [--maze-world sim|pointmass]
                                        [--maze-episodes N] [--seed S]
"""

from __future__ import annotations

import argparse
import json
import time

from takeapart.experiments.disassembly_learning import learn_task
from takeapart.tasks import load_task


def measure(name: str, episodes: int, world: str, seed: int) -> dict[str, object]:
    task = load_task(name)
    t0 = time.perf_counter()
    result = learn_task(task, runs=1, episodes=episodes, seed=seed, jobs=1, world=world)
    wall = time.perf_counter() - t0
    run = result.runs[0]
    return {
        "task": name,
        "world": world,
        "episodes": episodes,
        "wall_s": round(wall, 2),
        "sim_s": round(run.sim_time, 2),
        "real_time_factor": round(run.sim_time / wall, 2),
        "states": run.n_states,
        "success": run.success,
        "actions": list(run.actions),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", choices=("sim", "pointmass"), default="sim")
    parser.add_argument("--maze-world", choices=("sim", "pointmass"), default="sim")
    parser.add_argument("--maze-episodes", type=int, default=None, help="default: the maze task's")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    maze_episodes = load_task("maze").run.episodes if args.maze_episodes is None else args.maze_episodes
    for option, value, low in (("--maze-episodes", maze_episodes, 1), ("--seed", args.seed, 0)):
        if value < low:
            parser.error(f"{option} {value}: expected at least {low}")
    rows = [
        measure("bulb", 6, args.world, args.seed),
        measure("maze", maze_episodes, args.maze_world, args.seed),
    ]
    head = f"{'task':<6} {'world':<10} {'roll-outs':>9} {'wall s':>8} {'sim s':>8} {'sim/wall':>8}"
    print(f"{head} {'states':>6} {'success':>7}  actions per roll-out")
    for r in rows:
        print(
            f"{r['task']:<6} {r['world']:<10} {r['episodes']:>9} {r['wall_s']:>8} {r['sim_s']:>8} "
            f"{r['real_time_factor']:>8} {r['states']:>6} {r['success']!s:>7}  {r['actions']}"
        )
    print(json.dumps({"learning_speed": rows}))


if __name__ == "__main__":
    main()
