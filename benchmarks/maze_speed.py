"""How fast is the maze experiment? Times ``takeapart maze --runs 100 --episodes 30`` on the paper layout.

Runs the command in-process (so that interpreter start-up is not counted, but loading the layout,
learning, writing ``summary.json`` and drawing both figures are), then prints a table and, as its last
line, one JSON object with the same figures:

    python benchmarks/maze_speed.py [--runs 100] [--episodes 30] [--layout paper]

"Actions" are the simulated high-level decisions of both methods (a flat SARSA action is one cell move,
a hierarchical one a whole corridor); "moves" are the cell moves.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import tempfile
import time
from pathlib import Path

from takeapart.cli import main


def run(runs: int, episodes: int, layout: str) -> dict[str, object]:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "maze"
        argv = [
            "maze",
            "--layout",
            layout,
            "--runs",
            str(runs),
            "--episodes",
            str(episodes),
            "--out",
            str(out),
        ]
        start = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            status = main(argv)
        wall = time.perf_counter() - start
        if status != 0:
            raise SystemExit(f"takeapart {' '.join(argv)} exited with {status}")
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    per_method = {
        m: {
            "actions": round(sum(v["actions_mean"]) * runs),
            "moves": round(sum(v["moves_mean"]) * runs),
        }
        for m, v in summary["methods"].items()
    }
    actions = sum(p["actions"] for p in per_method.values())
    moves = sum(p["moves"] for p in per_method.values())
    return {
        "command": "takeapart " + " ".join(argv[:-2]),
        "runs": runs,
        "episodes": episodes,
        "wall_s": round(wall, 3),
        "actions": actions,
        "moves": moves,
        "actions_per_s": round(actions / wall),
        "moves_per_s": round(moves / wall),
        "per_method": per_method,
    }


def main_cli() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--layout", default="paper")
    args = parser.parse_args()
    os.environ.setdefault("MPLBACKEND", "Agg")  # figures are written, never shown
    result = run(args.runs, args.episodes, args.layout)
    per = result["per_method"]
    assert isinstance(per, dict)
    print(f"{result['command']}")
    print(f"{'':<22}{'wall time':>12}{'actions':>12}{'moves':>12}{'actions/s':>12}{'moves/s':>12}")
    print(
        f"{'both methods':<22}{result['wall_s']:>11.2f}s{result['actions']:>12}{result['moves']:>12}"
        f"{result['actions_per_s']:>12}{result['moves_per_s']:>12}"
    )
    for method, p in per.items():
        print(f"{'  ' + method:<22}{'':>12}{p['actions']:>12}{p['moves']:>12}")
    print(json.dumps(result, sort_keys=True))


if __name__ == "__main__":
    main_cli()
