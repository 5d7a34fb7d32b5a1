"""Learning and assembly on an arm of your own: everything the method needs goes through ``Robot``.

The learner, the compliant explorer, the skill file and the force-monitored assembly with ILC never see
MuJoCo; they talk to a :class:`takeapart.control.robot.Robot`. A hardware backend (for instance
libfranka on a real Panda, with the Cartesian impedance law in the arm's own 1 kHz loop) takes the
simulator's place by implementing five members:

- ``dt``: the control period [s];
- ``reset()``: go to the start (the part assembled, at rest) and return the state. A real arm cannot
  put the part back by itself: with ``[explorer] retrace_to_start = true`` (set below) the explorer
  calls it once, before the first roll-out, and brings the part back along its own path after every
  other (method.md §2), so ``reset()`` may be "wait until the operator has put the part in";
- ``state()``: the latest :class:`~takeapart.control.robot.RobotState`: time; TCP position and
  quaternion (w, x, y, z); linear and angular velocity; the contact force and torque that the
  environment exerts on the part, about the TCP, with the load's weight and inertia removed. All in
  the object frame (the fixed part's), SI units;
- ``command(cmd)``: take an :class:`~takeapart.control.robot.ImpedanceCommand` (set pose, stiffness
  along the columns of the frames R_p and R_o, damping ratio, feed-forward wrench) from the next period
  on;
- ``step()``: let one period pass under the command and return the new state.

``place(pose)`` (:class:`~takeapart.control.robot.Placeable`) is optional: the assembly experiment uses
it only when a disassembly replay fails and the part must be handed over at the disassembled pose.

Here ``MyArm`` plays the backend. It forwards to the point-mass stand-in of the bulb's slot
(:mod:`takeapart.worlds.pointmass`, no MuJoCo) where a driver would talk to the arm, and it keeps the
largest contact force it has measured, as a safety layer of one's own might. The script then does by
hand what ``takeapart learn`` and ``takeapart assemble`` do: learn the disassembly, save the skill and
load it back, reverse it, and assemble with ILC (the stand-in's slot is where it was when learned, so
the ILC has little to correct; on a real arm the fixed part is never quite where it was).

    python examples/your_own_robot.py [--episodes 3] [--ilc-cycles 2] [--seed 0] [--out DIR]

Prints a table; the last line is one JSON object with the same figures.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
from pathlib import Path

import numpy as np

from takeapart.control.explorer import probe_duration_of
from takeapart.control.robot import ImpedanceCommand, Robot, RobotState
from takeapart.experiments.assembly_ilc import run_experiment
from takeapart.experiments.disassembly_learning import build_explorer, build_robot
from takeapart.learning.hierarchical import HierarchicalLearner
from takeapart.skill import load_skill, save_skill, skill_from_learner
from takeapart.tasks import load_task


class MyArm:
    """A :class:`~takeapart.control.robot.Robot` backend: here it drives a stand-in, not hardware."""

    def __init__(self, driver: Robot) -> None:
        self._driver = driver
        self.peak_force = 0.0
        """Largest contact force [N] measured since construction."""
        self.resets = 0
        """Calls of :meth:`reset`: on hardware, each one is the operator's work."""

    @property
    def dt(self) -> float:
        return self._driver.dt

    @property
    def probe_duration(self) -> float:
        """How long a probe pulses on this arm (optional, ``Robot.probe_duration``): the driver's, as a
        wrapper of a slow arm must say (the simulated Panda's 0.6 s; without it, 0.15 s)."""
        return probe_duration_of(self._driver)

    def reset(self) -> RobotState:
        self.resets += 1
        return self._driver.reset()

    def state(self) -> RobotState:
        return self._driver.state()

    def command(self, cmd: ImpedanceCommand) -> None:
        self._driver.command(cmd)

    def step(self) -> RobotState:
        st = self._driver.step()
        self.peak_force = max(self.peak_force, float(np.linalg.norm(st.force)))
        return st


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3, help="learning roll-outs (default 3)")
    parser.add_argument("--ilc-cycles", type=int, default=2, help="ILC cycles before the trial (default 2)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="where the skill goes (default: a temp dir)")
    args = parser.parse_args()
    for option, value, low in (
        ("--episodes", args.episodes, 1),
        ("--ilc-cycles", args.ilc_cycles, 0),
        ("--seed", args.seed, 0),
    ):
        if value < low:
            parser.error(f"{option} {value}: expected at least {low}")

    task = load_task("bulb")
    # On hardware the part goes back along its path between roll-outs; reset() only to begin.
    task = dataclasses.replace(task, explorer=dataclasses.replace(task.explorer, retrace_to_start=True))
    driver, _ = build_robot(task, "pointmass", start_cell=None, seed=args.seed)
    arm = MyArm(driver)
    robot: Robot = arm  # a type checker holds MyArm to the protocol (mypy examples/your_own_robot.py)

    # Learn the disassembly (what `takeapart learn` does for one run): the compliant explorer is the
    # lower level on the arm, with the task's searched DOFs, [explorer] settings and safety limits.
    rng = np.random.default_rng(args.seed)
    explorer = build_explorer(task, robot, rng)
    learner = HierarchicalLearner(explorer, task.learning, rng)
    stats = learner.learn(args.episodes)
    resets_while_learning = arm.resets
    skill = skill_from_learner(task, learner, explorer=task.explorer)  # with the task's safety limits

    # Save it and read it back, as `takeapart assemble` would.
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.out if args.out is not None else Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        save_skill(skill, folder / "skill.json")
        skill = load_skill(folder / "skill.json")

    # Assemble: the greedy path reversed, force monitoring, ILC on the same arm.
    policy = skill.assembly_policy()
    experiment = run_experiment(policy, lambda trial: robot, trials=1, ilc_cycles=args.ilc_cycles)

    figures = {
        "states": len(learner.graph),
        "actions_per_rollout": [s.actions for s in stats],
        "greedy_path_length": len(skill.greedy_path or ()),
        "ilc_rms_force_error_N": [round(x, 4) for x in experiment.ilc_rms_force_error],
        "assembled": experiment.trials[0].success,
        "peak_force_N": round(arm.peak_force, 2),
        "learning_sim_time_s": round(explorer.sim_time, 2),
        "resets_while_learning": resets_while_learning,
        "returns_along_the_path": explorer.retraced_returns,
    }
    print("the bulb on MyArm (a point-mass stand-in behind the Robot seam)")
    for name, value in figures.items():
        print(f"  {name:<24} {value}")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
