"""``takeapart render TASK --out FILE.png``: a picture of a task's scene in its start state (offscreen)."""

from __future__ import annotations

import argparse
from typing import Any

from takeapart.commands import path_text


def add_parser(subparsers: Any) -> None:
    """Register the ``render`` subcommand."""
    parser = subparsers.add_parser(
        "render",
        help="draw a task's scene (the Panda holding the part, assembled) to a PNG",
        description="Draw TASK's scene in its start state (the Panda holding the part, assembled) offscreen "
        "to a PNG.",
    )
    parser.add_argument(
        "task", type=path_text, metavar="TASK", help="a bundled task (bulb, maze) or a task file"
    )
    parser.add_argument("--out", type=path_text, required=True, metavar="FILE.png", help="the PNG to write")
    parser.add_argument("--width", type=int, default=640, help="image width in pixels (default 640)")
    parser.add_argument("--height", type=int, default=480, help="image height in pixels (default 480)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Render and write the picture; prints its path."""
    from pathlib import Path

    from takeapart.errors import InputError
    from takeapart.io import check_writable_file
    from takeapart.scenes import build_scene
    from takeapart.tasks import load_task
    from takeapart.worlds.sim.render import MAX_SIZE, MIN_SIZE, render_scene

    for option, value in (("--width", args.width), ("--height", args.height)):
        if not MIN_SIZE <= value <= MAX_SIZE:
            raise InputError(f"{option} {value}: expected between {MIN_SIZE} and {MAX_SIZE} pixels")
    check_writable_file(args.out)
    if Path(args.out).suffix.lower() != ".png":
        raise InputError(f"--out {args.out}: expected a .png file (the picture is a PNG)")
    task = load_task(args.task)
    scene = build_scene(task.task.scene, task.scene)
    path = render_scene(scene, args.out, width=args.width, height=args.height)
    print(path)
    return 0
