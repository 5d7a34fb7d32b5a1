"""Scene parameters: bad [scene] values are refused naming file and key; the casing's free space is the
slot it is meant to be (checked by placing the bulb at many poses and testing for overlap)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

from takeapart.errors import ConfigError
from takeapart.tasks import load_task
from takeapart.worlds.sim.bulb_scene import BulbSceneParams, build_bulb_scene
from takeapart.worlds.sim.maze_scene import MazeSceneParams
from takeapart.worlds.sim.params import FINGER_CLEARANCE, SlotGeometry


def _task(tmp_path: Path, scene: str, lines: str) -> Path:
    path = tmp_path / f"{scene}-bad.toml"
    path.write_text(f'[task]\nscene = "{scene}"\n\n[scene]\n{lines}\n')
    return path


@pytest.mark.parametrize(
    ("scene", "line", "key", "what"),
    [
        ("bulb", "clearance = -0.001", "clearance", "positive"),
        ("bulb", "pins = 5", "pins", "do not fit"),
        ("bulb", "lock_angle_deg = 5.0", "lock_angle_deg", "not be locked"),
        ("bulb", "lock_angle_deg = 140.0", "lock_angle_deg", "cannot reach"),
        ("bulb", "dead_end_angle_deg = 3.0", "dead_end_angle_deg", "at least"),
        ("bulb", "insert_depth = 0.001", "insert_depth", "at least"),
        ("bulb", "insert_depth = 0.05", "insert_depth", "fingertips"),
        ("bulb", "lock_angel_deg = 30.0", "lock_angel_deg", "unknown key"),
        ("bulb", 'pins = "two"', "pins", "integer"),
        ("bulb", "offset = [0.0, 0.0, 0.0]", "offset", "expected"),
        ("maze", "clearance = 0.0", "clearance", "positive"),
        ("maze", "cell_size = 0.2", "cell_size", "between"),
        ("maze", 'layout = "missing.txt"', "layout", "no such file"),
        ("maze", "start_cell = [0, 7]", "start_cell", "corridor cell"),
        ("maze", "pin_radius = 0.014", "pin_radius", "expected"),
        ("bulb", "friction = 0.0", "friction", "above 0"),
        ("maze", "friction = 0.0", "friction", "above 0"),
    ],
)
def test_bad_scene_values_are_refused_naming_file_and_key(
    tmp_path: Path, scene: str, line: str, key: str, what: str
) -> None:
    path = _task(tmp_path, scene, line)
    with pytest.raises(ConfigError) as exc:
        load_task(path)
    message = str(exc.value)
    assert str(path) in message
    assert "[scene]" in message
    assert key in message
    assert what in message


def test_bundled_tasks_load_with_their_defaults() -> None:
    assert load_task("bulb").scene == BulbSceneParams()
    assert load_task("maze").scene == MazeSceneParams()


def test_maze_layout_path_is_relative_to_the_task_file(tmp_path: Path) -> None:
    (tmp_path / "tiny.txt").write_text("###E#\n#...#\n#####\n")
    path = _task(tmp_path, "maze", 'layout = "tiny.txt"')
    task = load_task(path)
    assert Path(task.scene.layout) == (tmp_path / "tiny.txt").resolve()
    (tmp_path / "tiny").write_text("###E#\n#...#\n#####\n")  # a bare name: beside the task too
    task = load_task(_task(tmp_path, "maze", 'layout = "tiny"'))
    assert Path(task.scene.layout) == (tmp_path / "tiny").resolve()
    with pytest.raises(ConfigError, match=r"layout = '': expected 'paper' or a layout file"):
        load_task(_task(tmp_path, "maze", 'layout = ""'))


def _casing_at_start(params: BulbSceneParams):  # type: ignore[no-untyped-def]
    """The bulb scene of ``params``, its model, data at the start, the casing's body id and its pose."""
    scene = build_bulb_scene(params)
    model = scene.model
    data = mujoco.MjData(model)
    data.qpos[:7] = scene.start_qpos
    casing = model.body("fixed").id
    return scene, model, data, casing, model.body_pos[casing].copy(), model.body_quat[casing].copy()


def _overlap(
    model: mujoco.MjModel, data: mujoco.MjData, casing: int, pos0, quat0, theta: float, z: float
) -> float:  # type: ignore[no-untyped-def]
    """Deepest penetration [m] with the bulb at slot coordinates (θ, z): the casing is moved by the inverse
    motion about the bulb's axis (a geometry probe, not a dynamic test)."""
    q = np.array([math.cos(-theta / 2), 0.0, 0.0, math.sin(-theta / 2)])
    model.body_quat[casing] = np.zeros(4)
    mujoco.mju_mulQuat(model.body_quat[casing], q, quat0)
    model.body_pos[casing] = pos0 - np.array([0.0, 0.0, z])
    mujoco.mj_fwdPosition(model, data)
    return -min((data.contact[i].dist for i in range(data.ncon)), default=0.0)


@pytest.mark.parametrize(
    "params",
    [
        BulbSceneParams(),
        BulbSceneParams(lock_angle_deg=-40.0, dead_end_angle_deg=0.0, pins=3, clearance=0.0002),
    ],
    ids=["default", "ccw-3pins"],
)
def test_the_casing_free_space_is_the_slot(params: BulbSceneParams) -> None:
    scene, model, data, casing, pos0, quat0 = _casing_at_start(params)
    slot = scene.free_space
    lock = math.radians(params.lock_angle_deg)
    far = math.radians(slot.dead_end[0]) if slot.dead_end else lock
    lo, hi = min(0.0, far), max(0.0, far)
    play = math.radians(slot.angular_play_deg)
    c = params.clearance

    def free(theta: float, z: float) -> bool:
        return _overlap(model, data, casing, pos0, quat0, theta, z) < 2e-5

    # inside: along the groove, up the exit channel, and out above the casing
    for theta in np.linspace(lo, hi, 15):
        assert free(theta, 0.0), f"groove blocked at {math.degrees(theta):.1f}°"
    for z in np.linspace(0.0, params.insert_depth + 0.01, 12):
        assert free(lock, z), f"exit channel blocked at z = {z * 1e3:.1f} mm"
    # the play is the clearance: a bit less is free, a bit more is not
    assert free(lo - 0.7 * play, 0.0)
    assert not free(lo - 1.5 * play, 0.0)
    assert free(hi + 0.7 * play, 0.0)
    assert not free(hi + 1.5 * play, 0.0)
    assert free(0.0, 0.7 * c)
    assert not free(0.0, 1.5 * c + 1e-4)
    assert not free(0.0, -(1.5 * c + 1e-4))
    # and so is the exit channel's side play (a channel 2 mm wider on one side passed all of this)
    mid = params.insert_depth / 2  # the pins in the channel, above the groove's ceiling
    for side in (-1.0, 1.0):
        assert free(lock + side * 0.7 * play, mid)
        assert not free(lock + side * 1.5 * play, mid), f"no channel wall on side {side:+.0f}"
    # outside: under the ceiling away from the channel, and well past the groove's ends
    for theta in np.linspace(lo, hi, 15):
        if abs(theta - lock) > math.radians(15.0):
            assert not free(theta, 0.003), f"no ceiling at {math.degrees(theta):.1f}°"
    model.body_pos[casing], model.body_quat[casing] = pos0, quat0


@pytest.mark.parametrize(
    ("cls", "kwargs", "message"),
    [
        (BulbSceneParams, {"lock_angle_deg": math.nan}, "lock_angle_deg = nan: expected a finite number"),
        (BulbSceneParams, {"dead_end_angle_deg": math.nan}, "dead_end_angle_deg = nan: expected a finite"),
        (BulbSceneParams, {"bulb_radius": math.inf}, "bulb_radius = inf: expected a finite positive number"),
        (
            BulbSceneParams,
            {"insert_depth": math.inf},
            "insert_depth = inf: expected a finite positive number",
        ),
        (
            BulbSceneParams,
            {"force_noise": math.nan},
            "force_noise = nan: expected a finite standard deviation",
        ),
        (
            BulbSceneParams,
            {"torque_noise": math.inf},
            "torque_noise = inf: expected a finite standard deviation",
        ),
        (
            BulbSceneParams,
            {"grasp_offset": (0.0, math.nan, 0.0)},
            "grasp_offset = [0.0, nan, 0.0]: expected finite",
        ),
        (
            MazeSceneParams,
            {"offset": (math.nan, 0.0, 0.0, 0.0)},
            "offset = [nan, 0.0, 0.0, 0.0]: expected finite",
        ),
        (
            MazeSceneParams,
            {"force_noise": math.inf},
            "force_noise = inf: expected a finite standard deviation",
        ),
        (
            MazeSceneParams,
            {"force_noise": 6.0},
            "force_noise = 6.0: expected a finite standard deviation from 0 to 5 N",
        ),
        (
            BulbSceneParams,
            {"torque_noise": 0.3},
            "torque_noise = 0.3: expected a finite standard deviation from 0 to 0.25 N·m",
        ),
    ],
)
def test_non_finite_values_are_refused_by_the_scene_dataclasses(cls, kwargs, message: str) -> None:  # type: ignore[no-untyped-def]
    """The dataclasses check for themselves (a library user, or ``dataclasses.replace`` with a drawn
    perturbation, does not pass through the task file's checks)."""
    with pytest.raises(ValueError, match=re.escape(message)):
        cls(**kwargs)


def test_slots_packed_to_the_limit_leave_every_groove_free() -> None:
    """The filler box at one slot's groove end reaches past its walls towards the next slot: grooves
    packed as tightly as 2 × wall_angle allows put it into the neighbouring pin's start or dead end
    (0.13 mm here), so the pin count is limited by the filler's reach too."""
    tight = {"pins": 3, "pin_radius": 0.001, "lock_angle_deg": 16.3}
    geo = SlotGeometry.of(BulbSceneParams(pin_radius=0.001))
    old_limit = 120.0 - 2 * math.degrees(geo.wall_angle) - 16.3 - 1e-6  # accepted before
    with pytest.raises(ValueError, match=r"pins = 3: .* do not fit around the casing"):
        BulbSceneParams(**tight, dead_end_angle_deg=old_limit)
    params = BulbSceneParams(**tight, dead_end_angle_deg=120.0 - math.degrees(geo.slot_gap) - 16.3 - 0.05)
    scene, model, data, casing, pos0, quat0 = _casing_at_start(params)
    far = math.radians(params.lock_angle_deg + params.dead_end_angle_deg)
    play = math.radians(scene.free_space.angular_play_deg)
    for theta in (-0.7 * play, 0.0, far, far + 0.7 * play):
        depth = _overlap(model, data, casing, pos0, quat0, theta, 0.0)
        assert depth < 2e-5, f"groove blocked at {math.degrees(theta):.1f}° by {depth * 1e3:.3f} mm"


def _fingertips_above_casing(params: BulbSceneParams) -> float:
    """[m] from the top of the casing up to the lowest point of the gripper, at the start."""
    _, model, data, casing, _, _ = _casing_at_start(params)
    mujoco.mj_forward(model, data)
    gripper = model.body("gripper").id
    lowest = math.inf
    for i in np.flatnonzero(model.geom_bodyid == gripper):
        rot = data.geom_xmat[i].reshape(3, 3)
        half = model.geom_size[i]
        if model.geom_type[i] == mujoco.mjtGeom.mjGEOM_BOX:
            lowest = min(lowest, data.geom_xpos[i][2] - np.abs(rot[2]) @ half)
        else:  # the cylinder, upright
            lowest = min(lowest, data.geom_xpos[i][2] - half[1])
    return float(lowest - (data.xpos[casing][2] + params.insert_depth))


def test_a_grasp_offset_up_the_bulb_keeps_the_fingertips_out_of_the_casing() -> None:
    """A bulb sitting higher in the gripper brings the fingertips nearer the pins: 10 mm up with a
    24.9 mm exit channel had them 4.9 mm inside the casing (the arm collides with nothing, so it went
    through), and was accepted."""
    with pytest.raises(ValueError, match=r"grasp_offset = \[0.0, 0.0, 0.01\] with insert_depth = 0.0249"):
        BulbSceneParams(insert_depth=0.0249, grasp_offset=(0.0, 0.0, 0.01))
    for grasp_z in (0.0, 0.005, 0.0099):  # the deepest exit channel each takes
        params = BulbSceneParams(insert_depth=0.0249 - grasp_z, grasp_offset=(0.0, 0.0, grasp_z))
        assert _fingertips_above_casing(params) >= FINGER_CLEARANCE - 1e-9


def test_a_single_pin_stays_in_the_wall_when_the_bulb_shifts_in_its_bore() -> None:
    """One pin, a loose fit and a thin wall: the bulb shifted 2 mm away from its pin lifted straight out
    through the groove's ceiling at 2.7–6.3° (the flat ring faces lie 0.42 mm beyond the bore there),
    and was accepted; a thicker wall holds it."""
    loose = {"pins": 1, "clearance": 0.002, "lock_angle_deg": 60.0}
    with pytest.raises(ValueError, match=r"clearance = 0.002 with pins = 1 .* lifts straight out"):
        BulbSceneParams(**loose, wall_thickness=0.0045)
    params = BulbSceneParams(**loose, wall_thickness=0.006)
    _, model, data, casing, pos0, quat0 = _casing_at_start(params)
    away = -0.999 * params.clearance
    for theta in np.radians(np.linspace(0.0, 45.0, 31)):
        lifts = [
            _overlap(model, data, casing, pos0 - np.array([away, 0.0, 0.0]), quat0, theta, z)
            for z in np.linspace(0.0, params.insert_depth - 0.0005, 20)
        ]
        assert max(lifts) > 2e-5, f"lifted out through the ceiling at {math.degrees(theta):.1f}°"
    model.body_pos[casing], model.body_quat[casing] = pos0, quat0
