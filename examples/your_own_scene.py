"""A MuJoCo scene of your own, added through the registry ``takeapart.scenes``: the package is not edited.

The scene is a straight peg in a straight blind bore: the Panda holds a capsule (the peg, as it holds the
maze's pin or the bulb) fully inserted in a hole ``depth`` deep with ``clearance`` of radial play. The
hole is cut in a block built from primitives only (docs/extending.md, "A MuJoCo scene of your own"): a
polygon of ``BORE_SEGMENTS`` boxes whose inner faces are tangent to the bore's radius, and a floor box
below the peg's tip. No meshes: MuJoCo would collide a mesh by its convex hull and fill the hole.

The script follows the steps of that section literally:

1. ``PegSceneParams``, a frozen dataclass: the perturbation fields every scene shares (``offset``,
   ``grasp_offset``, ``force_noise``, ``torque_noise``, ``noise_seed``: a subclass of
   ``ScenePerturbations``, checked by ``check_perturbations``) and its own ``depth``, ``clearance``,
   ``peg_radius`` and ``friction``, each refused by name when out of range;
2. ``build_peg_scene(params) -> Scene``, in the steps of the bundled builders (``panda_spec``, the part
   a child of the gripper carrying the ``tcp`` site, the block as body ``fixed``, ``contact_settings``
   on every contact geom, ``add_hang_com_site``, ``solve_ik``), with the ground-truth key states
   ``start`` and ``target`` for the report;
3. ``register_scene("peg", ...)``, then one learning run of the task
   ``{"task": {"scene": "peg", "search": ["z"]}}`` on the simulated Panda. Searching z only, the
   explorer recognises the way out by pulsing the held translations once the peg has moved
   ``approach_distance`` (7 mm, less than the bore is deep) without contact: inside the bore the
   pulses meet its wall, out of it they are free, and there it stops: the target.

Both the parameters and the builder are at module level, so the :class:`SceneKind` pickles (what the
parallel runs of ``takeapart learn`` need; this script runs one run in this process).

    python examples/your_own_scene.py [--episodes 2] [--seed 0]

Prints the states found (expected: the start and the target, 2 states, a greedy path of 1 step) next to
the scene's ground truth, and the simulated and wall time; the last line is one JSON object with the
same figures.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from takeapart.config import check_field_types
from takeapart.experiments.disassembly_learning import learn_task
from takeapart.geometry import Pose
from takeapart.scenes import Plane, SceneKind, register_scene
from takeapart.tasks import task_from_dict
from takeapart.worlds.sim import panda
from takeapart.worlds.sim.building import (
    add_fixed,
    add_floor_and_light,
    add_part,
    add_stand,
    contact_settings,
    quat_z,
    rot_z,
)
from takeapart.worlds.sim.scene import Scene, ScenePerturbations, check_perturbations

BORE_SEGMENTS = 12
"""Faces of the bore polygon (the bulb's bore has 12 too: docs/simulation.md)."""

WALL = 0.006
"""Radial thickness [m] of the block's wall around the bore."""

ABOVE_BLOCK = 0.020
"""Length [m] of the peg between the top of the block and the fingertips at the start."""

TIP_GAP = 0.0005
"""Gap [m] between the peg's tip and the floor of the bore at the start (less than the explorer's δ,
2 mm: pushing the peg down is blocked)."""


@dataclass(frozen=True)
class PegSceneParams(ScenePerturbations):
    """The ``[scene]`` table of a peg task (SI units, angles in degrees); the perturbation fields every
    scene shares (offset, grasp_offset, the sensor noise) come from :class:`ScenePerturbations`."""

    depth: float = 0.018
    """Depth [m] of the bore: the length of peg inside it at the start."""
    clearance: float = 0.0005
    """Radial gap [m] between peg and bore."""
    peg_radius: float = 0.005
    """Radius [m] of the peg (a capsule)."""
    friction: float = 0.3
    """Sliding friction coefficient of peg and block."""

    def __post_init__(self) -> None:
        check_field_types(self)
        if not (math.isfinite(self.depth) and 0.010 <= self.depth <= 0.040):
            raise ValueError(f"depth = {self.depth}: expected a bore between 0.010 and 0.040 m deep")
        if not (math.isfinite(self.peg_radius) and 0.002 <= self.peg_radius <= 0.015):
            raise ValueError(f"peg_radius = {self.peg_radius}: expected between 0.002 and 0.015 m")
        if not (math.isfinite(self.clearance) and 0 < self.clearance <= 0.001):
            raise ValueError(
                f"clearance = {self.clearance}: expected a positive radial gap of at most 0.001 m "
                "(a looser bore would not guide the peg: the explorer's δ is 2 mm)"
            )
        if not (math.isfinite(self.friction) and 0 <= self.friction <= 1):
            raise ValueError(f"friction = {self.friction}: expected a coefficient between 0 and 1")
        check_perturbations(self)


@dataclass(frozen=True)
class PegBore:
    """The free space, for pictures and checks: the bore in the block's frame (top face at z = 0)."""

    radius: float
    depth: float


def build_peg_scene(params: PegSceneParams | None = None) -> Scene:
    """Compile the peg scene: the Panda holding the peg fully inserted in the bore.

    The object frame is the block's nominal frame (axes parallel to the world's, z up the bore), its
    origin on the bore axis at the block's top face, where the TCP is at the start.
    """
    p = params if params is not None else PegSceneParams()
    spec, gripper = panda.panda_spec()
    # The peg: a rigid child of the gripper, its axes the object frame's, carrying the TCP; its geom is
    # shifted by the grasp offset (which the robot does not know). The object frame's origin is the
    # TCP at the home posture.
    part, origin = add_part(gripper, ABOVE_BLOCK)
    g = np.asarray(p.grasp_offset, dtype=float)
    tip = -p.depth + TIP_GAP
    part.add_geom(
        name="peg",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[g[0], g[1], g[2] + tip + p.peg_radius, g[0], g[1], g[2] + ABOVE_BLOCK],
        size=[p.peg_radius, 0, 0],
        mass=0.03,
        rgba=[0.8, 0.45, 0.15, 1],
        **contact_settings(p.friction, part=True),
    )

    # The block: BORE_SEGMENTS boxes around the bore, their inner faces tangent to its radius, and a
    # floor under the peg's tip. Only the peg meets them (contact_settings' collision bits).
    dx, dy, dz, rz = p.offset
    block = add_fixed(spec, origin, p.offset)
    fixed = contact_settings(p.friction, part=False)
    r_in = p.peg_radius + p.clearance
    h = math.pi / BORE_SEGMENTS
    half = [WALL / 2, (r_in + WALL) * math.tan(h), p.depth / 2]
    for i in range(BORE_SEGMENTS):
        mu = 2 * h * i
        r = r_in + WALL / 2
        block.add_geom(
            name=f"bore{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[r * math.cos(mu), r * math.sin(mu), -p.depth / 2],
            quat=quat_z(mu).tolist(),
            size=half,
            rgba=[0.30, 0.45, 0.65, 1],
            **fixed,
        )
    outer = r_in + WALL
    block.add_geom(
        name="bore_floor",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[0.0, 0.0, -p.depth - 0.003],
        size=[outer, outer, 0.003],
        rgba=[0.30, 0.45, 0.65, 1],
        **fixed,
    )
    stand_top = origin[2] + dz - p.depth - 0.006
    add_stand(spec, origin[0] + dx, origin[1] + dy, stand_top, 0.04)
    add_floor_and_light(spec)
    model = panda.add_hang_com_site(spec.compile(), spec)

    def pose_at(z: float) -> Pose:
        """The TCP pose (object frame) with the peg lifted by ``z`` in the real block."""
        rot = rot_z(math.radians(rz))
        return Pose.of(np.array([dx, dy, dz]) + rot @ (np.array([0.0, 0.0, z]) - g), quat_z(math.radians(rz)))

    key = {
        "start": pose_at(0.0),
        # out of the bore: the peg's tip 5 mm above the block
        "target": pose_at(p.depth - TIP_GAP + 0.005),
    }
    start = key["start"]
    q0 = panda.solve_ik(model, "tcp", start.position + origin, start.quaternion, np.array(panda.HOME_QPOS))
    return Scene(
        name="peg",
        model=model,
        params=p,
        object_origin=origin,
        start_tcp=start,
        start_qpos=q0,
        free_space=PegBore(r_in, p.depth),
        key_states=key,
        camera=(160.0, -22.0, 0.30, (0.0, 0.0, -p.depth / 2)),
    )


PEG = SceneKind(
    params=PegSceneParams,
    build=build_peg_scene,
    plane=Plane("x", "z", relative=True),  # graph.png: x and z from the start, in mm
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2, help="learning roll-outs (default 2)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    for option, value, low in (("--episodes", args.episodes, 1), ("--seed", args.seed, 0)):
        if value < low:
            parser.error(f"{option} {value}: expected at least {low}")

    register_scene("peg", PEG)
    task = task_from_dict(
        {
            "task": {"scene": "peg", "search": ["z"]},
            "learning": {"episodes": args.episodes, "max_actions": 10},
        }
    )
    t0 = time.perf_counter()
    results = learn_task(task, runs=1, episodes=args.episodes, seed=args.seed, world="sim")
    wall = time.perf_counter() - t0
    run = results.runs[0]

    truth = build_peg_scene(task.scene).key_states
    lift = 1e3 * float(truth["target"].position[2] - truth["start"].position[2])
    states = [(kind, [round(c, 1) + 0.0 for c in xz]) for _, kind, xz in run.states]  # + 0.0: no -0.0
    figures = {
        "states": run.n_states,
        "state_kinds": run.state_kinds,
        "states_xz_mm": states,
        "greedy_path_length": run.greedy_path_length,
        "actions_per_rollout": list(run.actions),
        "reached": list(run.reached),
        "success": run.success,
        "true_target_lift_mm": round(lift, 1),
        "peak_force_N": round(run.peak_force, 2),
        "sim_time_s": round(run.sim_time, 2),
        "wall_time_s": round(wall, 1),
    }
    print(f"a peg {task.scene.depth * 1e3:g} mm deep in its bore, {task.scene.clearance * 1e3:g} mm of play")
    for name, value in figures.items():
        print(f"  {name:<22} {value}")
    if run.statement:
        print(f"  not disassembled: {run.statement}")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
