"""``takeapart demo``: the main job on built-in defaults: learn the disassembly, assemble, report."""

from __future__ import annotations

import argparse
from typing import Any

from takeapart.commands import (
    MAX_EPISODES,
    MAX_FRAMES,
    MAX_ILC_CYCLES,
    MAX_SEED,
    MAX_TRIALS,
    default_jobs,
    path_text,
    require_at_least,
    require_at_most,
)

SUBFOLDERS: dict[str, tuple[str, ...]] = {
    "learn": ("skill.json", "summary.json", "learning.png", "graph.png"),
    "assemble": ("skill.json", "summary.json", "forces.png", "exceptions.png"),
    "frames": (),
}
"""The folders the demo writes into its --out, and their files."""


def add_parser(subparsers: Any) -> None:
    """Register ``demo``."""
    p = subparsers.add_parser(
        "demo",
        help="learn to take the bulb out, then assemble it with ILC; writes report/index.html",
        description=(
            "The end-to-end job: disassembly learning on the simulated Panda, assembly by the reversed "
            "learned disassembly with force monitoring and ILC, rendered frames and animations, and an "
            "HTML report."
        ),
    )
    p.add_argument(
        "--task", type=path_text, default="bulb", help="bundled task name or TOML path (default: bulb)"
    )
    p.add_argument("--out", type=path_text, default="report", help="report folder (default: report)")
    p.add_argument("--episodes", type=int, default=None, help="learning roll-outs (default: the task's)")
    p.add_argument("--trials", type=int, default=5, help="assembly trials after ILC (default 5)")
    p.add_argument("--ilc-cycles", type=int, default=5, help="ILC cycles (default 5)")
    p.add_argument(
        "--frames",
        type=int,
        default=5,
        help="rendered frames of each motion, besides its animation (default 5; at least 1)",
    )
    p.add_argument(
        "--offset",
        default=None,
        metavar="DX,DY,DZ,RZ_DEG",
        help="displace the fixed part after learning, unknown to the robot, for ILC "
        "(default: the scene's demo offset; bulb 0.5 mm and 1°, maze 0.3 mm)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the run (default 0)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the demo and print its table."""
    from takeapart.experiments.assembly_ilc import parse_offset
    from takeapart.experiments.demo import MOTIONS, animation_file, run_demo
    from takeapart.experiments.disassembly_learning import FILM_FILE
    from takeapart.io import check_writable_dir

    require_at_least(0, {"--trials": args.trials, "--ilc-cycles": args.ilc_cycles, "--seed": args.seed})
    require_at_least(1, {"--frames": args.frames, "--episodes": args.episodes})
    require_at_most(
        {
            "--episodes": (args.episodes, MAX_EPISODES),
            "--trials": (args.trials, MAX_TRIALS),
            "--ilc-cycles": (args.ilc_cycles, MAX_ILC_CYCLES),
            "--frames": (args.frames, MAX_FRAMES),
            "--seed": (args.seed, MAX_SEED),
        }
    )
    offset = None if args.offset is None else parse_offset(args.offset)
    files = (
        "summary.json",
        "index.html",
        *(f"{sub}/{f}" for sub, names in SUBFOLDERS.items() for f in names),
        f"learn/{FILM_FILE}",
        # the frames it may draw (a replay that is blocked draws fewer)
        *(f"frames/{motion}_{k}.png" for motion in MOTIONS for k in range(args.frames)),
        *(animation_file(motion) for motion in MOTIONS),
    )
    check_writable_dir(args.out, files=files, folders=tuple(SUBFOLDERS))
    result = run_demo(
        args.task,
        out=args.out,
        episodes=args.episodes,
        trials=args.trials,
        ilc_cycles=args.ilc_cycles,
        seed=args.seed,
        frames=args.frames,
        offset=offset,
        jobs=default_jobs(args.trials),
    )
    print(result.table())
    return 0
