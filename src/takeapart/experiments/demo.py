"""The end-to-end demo (the README's main job): learn to take the part out, then put it back.

1. **Disassembly learning** (Sec. II-III, Algorithm 1): the compliant explorer on the simulated Panda
   discovers the key states and the hierarchical learner learns the greedy disassembly; the skill is
   saved.
2. **Assembly** (Sec. IV): the learned path reversed, ILC cycles on the scene, then trials with the
   learned correction under force monitoring.
3. **Frames**: one disassembly replay and one assembly rendered offscreen.
4. **Report**: ``index.html`` with the figures, a table of results and the frames, plus a
   ``summary.json`` of the whole run.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from takeapart.experiments.report import Report, Section, Table, write_report
from takeapart.io import write_bytes_atomic, write_json_atomic


@dataclass(frozen=True)
class DemoResult:
    """What the demo wrote and measured."""

    out: Path
    summary: dict[str, Any]

    def table(self) -> str:
        """A short table for the terminal."""
        s = self.summary
        rows = [
            ("task", s["task"]),
            ("states found", ", ".join(f"{k} {v}" for k, v in s["learning"]["state_kinds"].items() if v)),
            ("greedy disassembly", f"{s['learning']['greedy_path_length']} steps"),
            ("assemblies", f"{sum(s['assembly']['success'])} / {s['assembly']['trials']}"),
            (
                "peak force (assembly)",
                f"{max(v for v in s['assembly']['peak_force_N'] if v is not None):.1f} N",
            ),
            ("ILC RMS force error", " → ".join(f"{v:.2f}" for v in s["assembly"]["ilc_rms_force_error_N"])),
            ("wall time", f"{s['wall_time_s']:.0f} s"),
            ("report", str(self.out / "index.html")),
        ]
        width = max(len(r[0]) for r in rows)
        return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


class _Snapshots:
    """Pictures every ``every`` seconds of robot time (an executor observer), first and last included."""

    def __init__(self, grab: Callable[[], np.ndarray], every: float) -> None:
        self.grab = grab
        self.every = every
        self.next = every
        self.shots = [grab()]

    def observe(self, time: float, _state: object) -> None:
        if time >= self.next:
            self.shots.append(self.grab())
            self.next += self.every

    def finish(self) -> list[np.ndarray]:
        self.shots.append(self.grab())
        return self.shots


def render_run(
    scene_name: str,
    params: Any,
    policy: Any,
    corrections: Any,
    folder: Path,
    *,
    frames: int = 5,
    every: float = 0.25,
) -> dict[str, list[str]]:
    """Render one disassembly replay and one assembly of ``policy`` into ``folder``: ``frames`` evenly
    spaced pictures of each (from snapshots every ``every`` seconds of robot time)."""
    from takeapart.assembly.executor import assemble, disassemble
    from takeapart.worlds.sim import build_scene
    from takeapart.worlds.sim.panda import PandaRobot
    from takeapart.worlds.sim.render import png_bytes, scene_renderer

    scene = build_scene(scene_name, params)
    robot = PandaRobot(scene)
    renderer = scene_renderer(scene, 480, 360)
    written: dict[str, list[str]] = {}
    try:
        robot.reset()
        for name in ("disassembly", "assembly"):
            snap = _Snapshots(lambda: renderer.frame(robot.data), every)
            observe = snap.observe
            if name == "disassembly":
                disassemble(robot, policy, observer=observe)
            else:
                assemble(robot, policy, corrections=corrections, observer=observe)
            shots = snap.finish()
            pick = np.unique(np.linspace(0, len(shots) - 1, frames).round().astype(int))
            written[name] = []
            for k, i in enumerate(pick):
                rel = f"frames/{name}_{k}.png"
                write_bytes_atomic(folder / rel, png_bytes(shots[int(i)]))
                written[name].append(rel)
    finally:
        renderer.close()
    return written


def learn_once(task: Any, *, episodes: int, seed: int, on_episode: Callable[[int, Any], None] | None) -> Any:
    """One learning run of ``task`` on the simulated Panda; returns ``(skill, stats, explorer)``."""
    from takeapart.control.explorer import CompliantExplorer
    from takeapart.learning.hierarchical import HierarchicalLearner
    from takeapart.skill import skill_from_learner
    from takeapart.worlds.sim import build_scene
    from takeapart.worlds.sim.panda import PandaRobot

    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2)]
    robot = PandaRobot(build_scene(task.task.scene, task.scene))
    explorer = CompliantExplorer(
        robot,
        task.task.search,
        task.explorer,
        rngs[0],
        force_limit=task.task.force_limit,
        torque_limit=task.task.torque_limit,
    )
    learner = HierarchicalLearner(explorer, task.learning, rngs[1])
    stats = learner.learn(episodes, callback=on_episode)
    extra = {"force_limit": task.task.force_limit, "torque_limit": task.task.torque_limit}
    return skill_from_learner(task, learner, explorer=task.explorer, extra=extra), stats, explorer


def run_demo(
    task_name: str = "bulb",
    *,
    out: str | Path = "report",
    episodes: int | None = None,
    trials: int = 5,
    ilc_cycles: int = 5,
    seed: int = 0,
    frames: int = 5,
    progress: bool = True,
) -> DemoResult:
    """Learn, assemble, render and report (see the module docstring)."""
    import time

    from tqdm import tqdm

    from takeapart.assembly.ilc import ForceILC
    from takeapart.assembly.policy import assembly_policy
    from takeapart.experiments.assembly_ilc import run_assembly_from_skill, scene_params_of
    from takeapart.learning.protocol import StateKind
    from takeapart.skill import save_skill
    from takeapart.tasks import load_task
    from takeapart.worlds.sim.render import png_bytes, scene_renderer  # noqa: F401  (fail early on GL)

    start = time.perf_counter()
    task = load_task(task_name)
    folder = Path(out)
    n_episodes = episodes if episodes is not None else task.run.episodes
    bar = tqdm(total=n_episodes, desc="learn", unit="roll-out", disable=not progress)
    actions: list[int] = []

    def on_episode(i: int, stats: Any) -> None:
        actions.append(stats.actions)
        bar.set_postfix_str(f"{stats.actions} actions, {'out' if stats.reached_target else 'not out'}")
        bar.update(1)

    try:
        skill, stats, explorer = learn_once(task, episodes=n_episodes, seed=seed, on_episode=on_episode)
    finally:
        bar.close()
    save_skill(skill, folder / "learn")
    kinds = {k.value: sum(s.kind is k for s in skill.graph.states) for k in StateKind}
    learning = {
        "episodes": n_episodes,
        "actions": actions,
        "reached_target": [s.reached_target for s in stats],
        "states": len(skill.graph.states),
        "state_kinds": kinds,
        "greedy_path_length": len(skill.greedy_path) if skill.greedy_path else None,
        "peak_force_N": round(explorer.peak_force, 3),
        "sim_time_s": round(explorer.sim_time, 3),
    }
    write_json_atomic(folder / "learn" / "summary.json", learning)
    _plot_learning(actions, folder / "learning.png", task.name)
    assembly = run_assembly_from_skill(
        str(folder / "learn"),
        out=str(folder / "assemble"),
        trials=trials,
        ilc_cycles=ilc_cycles,
        seed=seed,
        progress=progress,
    )
    policy = assembly_policy(skill.greedy_edges(), skill.explorer)
    shots = render_run(
        skill.scene,
        scene_params_of(skill, str(folder / "learn")),
        policy,
        ForceILC.from_dict(assembly.experiment.ilc.to_dict()).edges,
        folder,
        frames=frames,
    )
    summary = {
        "task": task.name,
        "seed": seed,
        "learning": learning,
        "assembly": assembly.summary,
        "frames": shots,
        "wall_time_s": round(time.perf_counter() - start, 2),
    }
    write_json_atomic(folder / "summary.json", summary)
    _write_index(folder, summary)
    return DemoResult(folder, summary)


def _plot_learning(actions: list[int], path: Path, name: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from takeapart.io import save_figure_atomic

    fig, ax = plt.subplots(figsize=(5, 3.2), layout="constrained")
    ax.plot(np.arange(1, len(actions) + 1), actions, "o-")
    ax.set_xlabel("roll-out")
    ax.set_ylabel("high-level actions to the target")
    ax.set_title(f"{name}: disassembly learning")
    ax.grid(alpha=0.3)
    save_figure_atomic(fig, path, dpi=110)
    plt.close(fig)


def _write_index(folder: Path, summary: dict[str, Any]) -> None:
    a = summary["assembly"]
    lrn = summary["learning"]
    results = Table(
        ("quantity", "value"),
        (
            ("states found", json.dumps(lrn["state_kinds"])),
            ("greedy disassembly (steps)", str(lrn["greedy_path_length"])),
            ("actions per roll-out", " ".join(str(v) for v in lrn["actions"])),
            ("peak force, learning [N]", f"{lrn['peak_force_N']:.2f}"),
            ("assemblies", f"{sum(a['success'])} / {a['trials']}"),
            ("peak force, assembly [N]", " ".join(f"{v:.1f}" for v in a["peak_force_N"] if v is not None)),
            ("slow-downs per trial", " ".join(str(v) for v in a["slowdowns"])),
            ("back-offs per trial", " ".join(str(v) for v in a["backoffs"])),
            ("ILC RMS force error [N]", " → ".join(f"{v:.3f}" for v in a["ilc_rms_force_error_N"])),
            ("wall time [s]", f"{summary['wall_time_s']:.0f}"),
        ),
    )
    learning_images = tuple(p for p in ("learning.png", "graph.png") if (folder / p).is_file())
    report = Report(
        f"takeapart demo: {summary['task']}",
        "The robot learned to take the part out (disassembly learning over key states found by the "
        "compliant explorer), then put it back by running the learned disassembly backwards, with "
        "force monitoring and ILC (Simonič et al., Humanoids 2019).",
        (
            Section("Results", tables=(results,)),
            Section("Disassembly learning", images=learning_images, image_width=520),
            Section("Assembly forces (Fig. 6) and ILC", images=("assemble/forces.png",), image_width=900),
            Section("Disassembly replay", images=tuple(summary["frames"]["disassembly"]), image_width=300),
            Section("Assembly", images=tuple(summary["frames"]["assembly"]), image_width=300),
        ),
    )
    write_report(folder, report)
