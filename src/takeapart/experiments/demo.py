"""The end-to-end demo (the README's main job): learn to take the part out, then put it back.

1. **Disassembly learning** (Sec. II-III, Algorithm 1): the compliant explorer on the simulated Panda
   discovers the key states and the hierarchical learner learns the greedy disassembly; the skill is
   saved.
2. **Assembly** (Sec. IV): the learned path reversed, ILC cycles on the scene, then trials with the
   learned correction under force monitoring.
3. **Frames**: one disassembly replay and one assembly rendered offscreen, as a few pictures and as
   an animation each.
4. **Report**: ``index.html`` with the figures, a table of results, the animations and the frames, plus a
   ``summary.json`` of the whole run.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from takeapart.experiments.report import Report, Section, Table, checked_html
from takeapart.io import json_bytes, write_files_atomic

MOTIONS = ("disassembly", "assembly")
"""The motions the demo draws: frames ``frames/<motion>_<k>.png``, animations ``frames/<motion>.gif``."""


def animation_file(motion: str) -> str:
    """Where the demo writes a motion's animation, relative to its folder."""
    return f"frames/{motion}.gif"


def state_kinds_text(kinds: dict[str, int]) -> str:
    """States found by kind, as the terminal table and the report show them: ``start 1, decision 1``."""
    return ", ".join(f"{kind} {n}" for kind, n in kinds.items() if n)


@dataclass(frozen=True)
class DemoResult:
    """What the demo wrote and measured."""

    out: Path
    summary: dict[str, Any]

    def table(self) -> str:
        """A short table for the terminal."""
        from takeapart.experiments.assembly_ilc import rms_text

        s = self.summary
        peaks = [v for v in s["assembly"]["peak_force_N"] if v is not None]
        rows = [
            ("task", s["task"]),
            ("states found", state_kinds_text(s["learning"]["state_kinds"])),
            ("greedy disassembly", f"{s['learning']['greedy_path_length']} steps"),
            ("assemblies", f"{sum(s['assembly']['success'])} / {s['assembly']['trials']}"),
            ("peak force (assembly)", f"{max(peaks):.1f} N" if peaks else "-"),
            ("ILC RMS force error", rms_text(s["assembly"]["ilc_rms_force_error_N"])),
            ("wall time", f"{s['wall_time_s']:.0f} s"),
            ("report", str(self.out / "index.html")),
        ]
        width = max(len(r[0]) for r in rows)
        return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def render_run(
    scene_name: str,
    params: Any,
    policy: Any,
    corrections: Any,
    folder: Path,
    *,
    execution: Any = None,
    frames: int = 5,
) -> tuple[dict[str, list[str]], dict[str, dict[str, Any]], dict[str, dict[str, Any]]]:
    """Render one disassembly replay and one assembly of ``policy`` into ``folder``, run as the reported
    trials are (``execution``: their monitoring and safety settings; a failed replay hands the part over
    at the disassembled pose). Each motion is filmed (:data:`~takeapart.worlds.sim.render.MOTION_FILM`:
    twice the robot's speed, a long motion faster; every step the robot takes, an assembly's probing for
    home too), last pose included; of its pictures, ``frames``
    evenly spaced ones become ``frames/<motion>_<k>.png`` and all of them the animation
    :func:`animation_file`.

    Frames of an earlier run that this one did not draw (fewer ``frames``, no assembly after a blocked
    replay) are removed, so that ``frames/`` holds what the report shows. Returns the pictures written,
    the animations written (per motion ``{"file": str, "speed": float}``), and per motion
    ``{"success": bool, "reason": str}``: what they show.
    """
    from takeapart.assembly.executor import ExecutionConfig, assemble
    from takeapart.experiments.assembly_ilc import take_apart
    from takeapart.scenes import build_scene
    from takeapart.worlds.sim.panda import PandaRobot
    from takeapart.worlds.sim.render import MOTION_FILM, FilmCamera, png_bytes

    exe = execution if execution is not None else ExecutionConfig()
    robot = PandaRobot(build_scene(scene_name, params))
    written: dict[str, list[str]] = {}
    animations: dict[str, dict[str, Any]] = {}
    pictures: dict[Path, bytes] = {}
    outcome: dict[str, dict[str, Any]] = {}
    for name in MOTIONS:
        with FilmCamera(robot, MOTION_FILM) as camera:
            if name == "disassembly":
                result, blocked = take_apart(robot, policy, exe)
                reason = result.reason + (f"; {blocked}" if blocked else "")
                outcome[name] = {"success": result.success, "reason": reason}
                if blocked:
                    break
            else:
                result = assemble(robot, policy, exe, corrections)
                outcome[name] = {"success": result.success, "reason": result.reason}
            shots = camera.pictures()
            animation, speed = camera.gif()
        pick = np.unique(np.linspace(0, len(shots) - 1, frames).round().astype(int))
        written[name] = [f"frames/{name}_{k}.png" for k in range(len(pick))]
        pictures.update(
            {folder / rel: png_bytes(shots[int(i)]) for rel, i in zip(written[name], pick, strict=True)}
        )
        animations[name] = {"file": animation_file(name), "speed": speed}
        pictures[folder / animation_file(name)] = animation
    write_files_atomic(pictures)
    remove_stale_frames(folder, pictures)
    return written, animations, outcome


def remove_stale_frames(folder: Path, keep: Iterable[Path]) -> list[Path]:
    """Delete the frames and animations of an earlier run (``frames/disassembly_K.png``,
    ``frames/assembly.gif``, ...) that are not in ``keep``; nothing else in ``frames/`` is touched.
    Returns what was deleted."""
    kept = {p.resolve() for p in keep}
    stale = [
        p
        for p in sorted((folder / "frames").iterdir() if (folder / "frames").is_dir() else ())
        if re.fullmatch(r"(dis)?assembly(_\d+\.png|\.gif)", p.name) and p.resolve() not in kept
    ]
    for p in stale:
        p.unlink()
    return stale


def run_demo(
    task_name: str = "bulb",
    *,
    out: str | Path = "report",
    episodes: int | None = None,
    trials: int = 5,
    ilc_cycles: int = 5,
    seed: int = 0,
    frames: int = 5,
    offset: tuple[float, float, float, float] | None = None,
    progress: bool = True,
    jobs: int = 1,
) -> DemoResult:
    """Learn, assemble, render and report (see the module docstring); the assembly trials run in
    ``jobs`` processes (the results do not depend on it).

    After learning, the fixed part is displaced by ``offset`` (dx, dy, dz [m], rz [deg]; the robot is not
    told): the assembly then meets an error of deterministic origin, which the ILC cycles learn away
    (Sec. IV). With a zero offset the reversed path fits exactly and ILC has nothing to do. The default
    is the scene's (:attr:`takeapart.scenes.SceneKind.demo_offset`).
    """
    import shutil
    import tempfile

    from takeapart.scenes import scene_kind
    from takeapart.tasks import load_task

    task = load_task(task_name)
    if offset is None:
        offset = scene_kind(task.task.scene).demo_offset
    folder = Path(out)
    # Everything is made in a staging folder beside ``folder`` and moved in as one group at the end, so
    # an interrupted or failed demo leaves the previous report whole (not a new skill beside old
    # frames), or no report at all.
    place = folder.absolute()
    place.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{place.name}.partial-", dir=place.parent))
    try:
        result = _run_demo_into(
            task, stage, folder, episodes, trials, ilc_cycles, seed, frames, offset, progress, jobs
        )
        files = {
            folder / p.relative_to(stage): p.read_bytes() for p in sorted(stage.rglob("*")) if p.is_file()
        }
        write_files_atomic(files)
        remove_stale_frames(folder, files)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return DemoResult(folder, result.summary)


def _run_demo_into(
    task: Any,
    folder: Path,
    final: Path,
    episodes: int | None,
    trials: int,
    ilc_cycles: int,
    seed: int,
    frames: int,
    offset: tuple[float, float, float, float],
    progress: bool,
    jobs: int,
) -> DemoResult:
    """:func:`run_demo` into the staging folder ``folder``; paths in the results name ``final``."""
    import time

    from takeapart.errors import InputError
    from takeapart.experiments.assembly_ilc import run_assembly_from_skill, scene_params_of
    from takeapart.experiments.disassembly_learning import (
        FILM_FILE,
        film_entry,
        learn_task,
        summary_from_results,
    )
    from takeapart.experiments.learning_plots import plot_learning_curve, plot_state_graph
    from takeapart.io import figure_bytes
    from takeapart.progress import Progress
    from takeapart.skill import skill_bytes

    start = time.perf_counter()
    n_episodes = episodes if episodes is not None else task.run.episodes
    bar = Progress(n_episodes, "learn", "roll-out", enabled=progress)

    def on_episode(i: int, stats: Any) -> None:
        bar.set_postfix_str(f"{stats.actions} actions, {'out' if stats.reached_target else 'not out'}")
        bar.update(1)

    try:
        results = learn_task(task, runs=1, episodes=n_episodes, seed=seed, on_episode=on_episode, film=True)
    finally:
        bar.close()
    run = results.runs[0]
    if run.skill is None or not run.success:
        raise InputError(f"the disassembly of {task.name!r} was not learned: {run.statement}")
    if not run.skill.greedy_path or run.greedy_path_length < 1:
        raise InputError(
            f"the disassembly of {task.name!r} was not learned in {n_episodes} "
            f"roll-out{'s' if n_episodes != 1 else ''} (the last one reached the target, but the greedy "
            "policy does not reach it); use more --episodes"
        )
    skill = run.skill
    write_files_atomic(  # the learning's results as one: never a new skill beside an old summary
        {
            folder / "learn" / "skill.json": skill_bytes(skill),
            folder / "learn" / "learning.png": figure_bytes(plot_learning_curve(results), dpi=110),
            folder / "learn" / "graph.png": figure_bytes(plot_state_graph(results), dpi=110),
            folder / "learn" / "summary.json": json_bytes(summary_from_results(results)),
            **({folder / "learn" / FILM_FILE: run.film} if run.film is not None else {}),
        }
    )
    learning = {
        "episodes": n_episodes,
        "actions": list(run.actions),
        "reached_target": list(run.reached),
        "states": run.n_states,
        "state_kinds": run.state_kinds,
        "greedy_path_length": run.greedy_path_length,
        "greedy_optimal_after": run.greedy_optimal_after,
        "peak_force_N": round(run.peak_force, 3),
        "sim_time_s": round(run.sim_time, 3),
        "wall_time_s": round(run.wall_time, 3),
        "film": None if run.film is None else film_entry(run, f"learn/{FILM_FILE}"),
    }
    assembly = run_assembly_from_skill(
        str(folder / "learn"),
        out=str(folder / "assemble"),
        trials=trials,
        ilc_cycles=ilc_cycles,
        offset=offset,
        seed=seed,
        config=task,
        progress=progress,
        jobs=jobs,
        reported_skill=str(final / "learn" / "skill.json"),
    )
    samples = assembly.experiment.ilc.config.samples
    policy = skill.assembly_policy(samples=samples)
    params = scene_params_of(skill, str(folder / "learn"))
    shifted = tuple(a + b for a, b in zip(params.offset, offset, strict=True))
    shots, animations, shown = render_run(
        skill.scene,
        dataclasses.replace(params, offset=shifted),
        policy,
        assembly.experiment.ilc.edges,
        folder,
        execution=assembly.execution,
        frames=frames,
    )
    summary = {
        "task": task.name,
        "seed": seed,
        "offset": list(offset),
        "learning": learning,
        "assembly": assembly.summary,
        "frames": shots,
        "animations": animations,
        "frames_show": shown,
        "wall_time_s": round(time.perf_counter() - start, 2),
    }
    write_files_atomic(
        {
            folder / "index.html": _index_html(folder, summary).encode("utf-8"),
            folder / "summary.json": json_bytes(summary),
        }
    )
    return DemoResult(folder, summary)


def _rendered_title(title: str, shown: dict[str, Any] | None) -> str:
    """A frames section's title with what the rendered run did."""
    if shown is None:
        return f"{title} (not run: the part could not be taken out)"
    if shown["success"]:
        return f"{title} (succeeded)"
    return f"{title} (FAILED: {shown['reason']})"


def _motion_section(summary: dict[str, Any], motion: str, title: str) -> Section:
    """A rendered motion's part of the report: its animation, then its frames."""
    title = _rendered_title(title, summary["frames_show"].get(motion))
    animation = summary["animations"].get(motion)
    frames = tuple(summary["frames"].get(motion, ()))
    if animation is None:
        return Section(title, images=frames, image_width=300)
    return Section(
        title,
        text=f"The animation plays at {animation['speed']:g}× the robot's speed; then {len(frames)} frames, "
        "first to last.",
        images=(animation["file"], *frames),
        image_width=300,
    )


def _index_html(folder: Path, summary: dict[str, Any]) -> str:
    from takeapart.experiments.assembly_ilc import rms_text
    from takeapart.experiments.disassembly_learning import film_pace

    a = summary["assembly"]
    lrn = summary["learning"]
    results = Table(
        ("quantity", "value"),
        (
            ("states found", state_kinds_text(lrn["state_kinds"])),
            ("greedy disassembly (steps)", str(lrn["greedy_path_length"])),
            ("actions per roll-out", " ".join(str(v) for v in lrn["actions"])),
            ("peak force, learning [N]", f"{lrn['peak_force_N']:.2f}"),
            ("assemblies", f"{sum(a['success'])} / {a['trials']}"),
            ("peak force, assembly [N]", " ".join(f"{v:.1f}" for v in a["peak_force_N"] if v is not None)),
            ("slow-downs per trial", " ".join(str(v) for v in a["slowdowns"])),
            ("back-offs per trial", " ".join(str(v) for v in a["backoffs"])),
            ("ILC RMS force error [N]", rms_text(a["ilc_rms_force_error_N"], 3)),
            (
                "casing offset after learning",
                "{:.1f} mm, {:.1f} mm, {:.1f} mm, {:.1f}°".format(
                    *(v * 1e3 for v in summary["offset"][:3]), summary["offset"][3]
                ),
            ),
            ("wall time [s]", f"{summary['wall_time_s']:.0f}"),
        ),
    )
    film = lrn.get("film")
    learning_images = tuple(p for p in ("learn/learning.png", "learn/graph.png") if (folder / p).is_file())
    report = Report(
        f"takeapart demo: {summary['task']}",
        "The robot learned to take the part out (disassembly learning over key states found by the "
        "compliant explorer), then put it back by running the learned disassembly backwards, with "
        "force monitoring and ILC (Simonič et al., Humanoids 2019).",
        (
            Section("Results", tables=(results,)),
            Section("Disassembly learning", images=learning_images, image_width=520),
            *(
                ()
                if film is None
                else (
                    Section(
                        "Disassembly learning, filmed",
                        text=f"Every roll-out of the learning, at {film_pace(film['roll_out_speeds'], '×')} "
                        "the robot's speed.",
                        images=(film["file"],),
                        image_width=320,
                    ),
                )
            ),
            Section("Assembly forces (Fig. 6) and ILC", images=("assemble/forces.png",), image_width=900),
            Section("Force monitoring", images=("assemble/exceptions.png",), image_width=700),
            _motion_section(summary, "disassembly", "Disassembly replay"),
            _motion_section(summary, "assembly", "Assembly"),
        ),
    )
    return checked_html(folder, report)
