"""What filming costs: one bulb learning run with and without ``--film``, side by side, and one picture.

Runs the bundled bulb task (run 0 of seed 0, 6 roll-outs, on the simulated Panda) unfilmed and filmed,
alternating, ``--repeats`` times each, and keeps the best of each (the machine is shared); then times
the pictures themselves (render and caption at the film's 320 × 240, render at the demo's 480 × 360)
and the GIF encoding of 160 distinct film pictures (the bulb turning in its groove: Pillow writes an
image that repeats the one before as a longer pause of that one, so 160 copies of one picture timed
the encoding of a single image). Checks that the filmed run learned exactly what the unfilmed one did.
Prints a table; the last line is one JSON object with the same figures.

    python benchmarks/film_speed.py [--repeats 1] [--episodes 6]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
from numpy.typing import NDArray

from takeapart.control.robot import ImpedanceCommand
from takeapart.experiments.disassembly_learning import RunResult, learn_task
from takeapart.skill import skill_bytes
from takeapart.tasks import load_task
from takeapart.worlds.sim.bulb_scene import build_bulb_scene
from takeapart.worlds.sim.panda import DEFAULT_STIFFNESS, PandaRobot
from takeapart.worlds.sim.render import LEARNING_FILM, MOTION_FILM, captioned, gif_bytes, scene_renderer


def _learn(episodes: int, film: bool) -> tuple[float, RunResult]:
    task = load_task("bulb")
    t0 = time.perf_counter()
    result = learn_task(task, runs=1, episodes=episodes, seed=0, jobs=1, film=film)
    return time.perf_counter() - t0, result.runs[0]


def _picture_ms(width: int, height: int, caption: bool, n: int = 40) -> float:
    scene = build_bulb_scene()
    robot = PandaRobot(scene)
    renderer = scene_renderer(scene, width, height)
    try:
        renderer.frame(robot.data)  # the first frame sets up the GL buffers
        t0 = time.perf_counter()
        for _ in range(n):
            image = renderer.frame(robot.data)
            if caption:
                captioned(image, "roll-out 1/6   12.0 s")
        return (time.perf_counter() - t0) / n * 1e3
    finally:
        renderer.close()


def _turning_pictures(n: int) -> list[NDArray[np.uint8]]:
    """``n`` distinct captioned film pictures, 20 ms apart: the bulb turning in its groove to the junction."""
    scene = build_bulb_scene()
    robot = PandaRobot(scene)
    renderer = scene_renderer(scene, *LEARNING_FILM.size)
    lock = math.radians(scene.params.lock_angle_deg)
    images = []
    try:
        for i in range(n):
            a = lock * (i + 1) / n
            robot.command(
                ImpedanceCommand(
                    position=np.zeros(3),
                    quaternion=np.array([math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)]),
                    stiffness=np.array(DEFAULT_STIFFNESS),
                )
            )
            for _ in range(20):
                robot.step()
            images.append(captioned(renderer.frame(robot.data), f"roll-out 1/6   {0.02 * (i + 1):.2f} s"))
    finally:
        renderer.close()
    return images


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1, help="runs of each; the best is kept")
    parser.add_argument("--episodes", type=int, default=6, help="roll-outs of the bulb run")
    args = parser.parse_args()
    for option, value, low in (("--repeats", args.repeats, 1), ("--episodes", args.episodes, 1)):
        if value < low:
            parser.error(f"{option} {value}: expected at least {low}")

    plain_s = filmed_s = float("inf")
    plain: RunResult | None = None
    filmed: RunResult | None = None
    for _ in range(args.repeats):  # alternate, so both meet the same load
        wall, plain = _learn(args.episodes, film=False)
        plain_s = min(plain_s, wall)
        wall, filmed = _learn(args.episodes, film=True)
        filmed_s = min(filmed_s, wall)
    assert plain is not None
    assert filmed is not None
    same = skill_bytes(plain.skill) == skill_bytes(filmed.skill)
    film = filmed.film
    sim_s = filmed.sim_time

    film_ms = _picture_ms(*LEARNING_FILM.size, caption=True)
    demo_ms = _picture_ms(*MOTION_FILM.size, caption=False)
    images = _turning_pictures(160)
    t0 = time.perf_counter()
    gif_bytes(images, LEARNING_FILM.frame_period)
    encode_ms = (time.perf_counter() - t0) / len(images) * 1e3

    figures = {
        "task": "bulb",
        "episodes": args.episodes,
        "repeats": args.repeats,
        "sim_s": round(sim_s, 2),
        "unfilmed_wall_s": round(plain_s, 2),
        "filmed_wall_s": round(filmed_s, 2),
        "ratio_filmed_to_unfilmed": round(filmed_s / plain_s, 3),
        "same_skill": same,
        "film_bytes": len(film) if film is not None else 0,
        "film_speed": filmed.film_speed,
        "film_roll_out_speeds": list(filmed.film_speeds),
        "ms_per_film_picture_320x240_captioned": round(film_ms, 1),
        "ms_per_demo_picture_480x360": round(demo_ms, 1),
        "ms_per_gif_image_encoded": round(encode_ms, 2),
    }
    print(f"bulb, {args.episodes} roll-outs, {sim_s:.1f} s simulated (best of {args.repeats})")
    print(f"{'':34s} {'wall s':>8s}")
    print(f"{'learn':34s} {plain_s:8.2f}")
    print(f"{'learn --film':34s} {filmed_s:8.2f}   ratio {filmed_s / plain_s:.2f}")
    print(f"the same skill filmed and unfilmed: {same}")
    paces = " ".join(f"{v:g}x" for v in filmed.film_speeds)
    print(f"film: {figures['film_bytes'] / 1e6:.2f} MB at {filmed.film_speed:g}x (roll-outs: {paces})")
    print(
        f"one picture: {film_ms:.1f} ms at 320x240 with its caption, {demo_ms:.1f} ms at 480x360; "
        f"GIF encoding {encode_ms:.2f} ms an image"
    )
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
