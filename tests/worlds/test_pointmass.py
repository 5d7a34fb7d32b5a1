"""The point-mass robot: impedance law, wall contact as a spring-damper, the two constraint geometries."""

from __future__ import annotations

import math

import numpy as np
import pytest

from takeapart.control.robot import ImpedanceCommand, Placeable, Robot
from takeapart.errors import InputError
from takeapart.worlds.pointmass import (
    Box,
    ConstraintGeometry,
    PointMassParams,
    PointMassRobot,
    bulb_slot,
    grid_maze,
)

FREE = ConstraintGeometry((Box((-1.0, -1.0, -1.0, -1.0), (1.0, 1.0, 1.0, 1.0)),), (0.0, 0.0, 0.0))


def _yaw(q: np.ndarray) -> float:
    return 2.0 * math.atan2(q[3], q[0])


def _hold(
    robot: PointMassRobot, position, angle: float, k, wrench=(0.0,) * 6, r_p=None, seconds: float = 2.0
):
    robot.command(
        ImpedanceCommand(
            position=np.asarray(position, dtype=float),
            quaternion=np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)]),
            stiffness=np.asarray(k, dtype=float),
            frame_position=np.eye(3) if r_p is None else r_p,
            wrench=np.asarray(wrench, dtype=float),
        )
    )
    st = robot.state()
    for _ in range(round(seconds / robot.dt)):
        st = robot.step()
    return st


def test_the_point_mass_is_a_robot_that_cannot_be_placed() -> None:
    """It implements the Robot seam; it has no way to be put at a pose (the assembly experiment then
    says so instead of trying)."""
    robot: Robot = PointMassRobot(FREE)
    assert not isinstance(robot, Placeable)


def test_free_point_settles_at_the_set_point() -> None:
    robot = PointMassRobot(FREE)
    st = _hold(robot, (0.01, -0.02, 0.005), 0.3, (1000, 1000, 1000, 10, 10, 10))
    np.testing.assert_allclose(st.position, (0.01, -0.02, 0.005), atol=1e-6)
    assert _yaw(st.quaternion) == pytest.approx(0.3, abs=1e-6)
    np.testing.assert_allclose(st.force, 0.0)


def test_constant_force_displaces_by_f_over_k_along_the_frame_axes() -> None:
    """Eq. 12 as a wrench: in free space a feed-forward force f along a frame axis of stiffness k
    moves the part by f/k along that axis (and only there)."""
    robot = PointMassRobot(FREE)
    c, s = math.cos(0.4), math.sin(0.4)
    r_p = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    force = 3.0 * r_p[:, 1]  # along the frame's second axis, stiffness 300
    st = _hold(
        robot, (0, 0, 0), 0.0, (2000, 300, 2000, 10, 10, 10), wrench=(*force, 0, 0, 0), r_p=r_p, seconds=3.0
    )
    np.testing.assert_allclose(st.position, 0.01 * r_p[:, 1], atol=2e-5)


def test_wall_stops_the_part_with_a_spring_force() -> None:
    """Pushing up in the bulb's slot: the part stops at the clearance and the wall pushes back with the
    force the controller applies (K × remaining error), not a teleport."""
    robot = PointMassRobot(bulb_slot())
    st = _hold(robot, (0, 0, 0.01), 0.0, (3000, 3000, 500, 20, 20, 20))
    assert 3e-4 < st.position[2] < 3e-4 + 2e-4
    assert st.force[2] == pytest.approx(-500 * (0.01 - st.position[2]), rel=0.02)
    assert st.force[2] < 0


def test_a_push_moves_the_part_and_reads_on_the_sensor_unless_a_wall_takes_it() -> None:
    """The point mass takes a push as the Panda does (a half sine at the TCP): in free space it moves the
    part by F/K at its slow peak and the sensor reads it; pressed into the slot's wall, the wall takes it
    and the sensor reads almost nothing; a reset cancels a push under way."""
    k = (500.0, 500.0, 500.0, 20.0, 20.0, 20.0)
    peak, duration = np.array([0.0, 4.0, -3.0]), 4.0  # slow: the part follows quasi-statically
    robot = PointMassRobot(FREE)
    _hold(robot, (0, 0, 0), 0.0, k, seconds=0.1)
    robot.push(peak, delay=0.5, duration=duration)
    st = _hold(robot, (0, 0, 0), 0.0, k, seconds=0.5 + duration / 2)  # to the push's peak
    np.testing.assert_allclose(st.force, peak, atol=1e-5)  # the last step began 1 ms before the peak
    # F/K, lagging by the critically damped 2 kg on 500 N/m (ω = 16 rad/s against the push's 0.8)
    np.testing.assert_allclose(st.position, peak / 500.0, rtol=0.015, atol=1e-6)
    st = _hold(robot, (0, 0, 0), 0.0, k, seconds=duration / 2 + 0.5)  # over: back at the set point
    np.testing.assert_allclose(st.force, 0.0)
    np.testing.assert_allclose(st.position, 0.0, atol=1e-5)  # of the 8 mm it moved

    slot = PointMassRobot(bulb_slot())  # locked in the slot: the walls above and below take a push up
    slot.push([0.0, 0.0, 20.0], delay=0.0, duration=duration)
    st = _hold(slot, (0, 0, 0), 0.0, (3000, 3000, 500, 20, 20, 20), seconds=duration / 2)
    assert st.position[2] < 3e-4 + 4e-4  # the clearance and the wall spring's give (20 N at 5e4 N/m)
    assert abs(st.force[2]) < 0.5, st.force  # the push minus the wall's answer

    robot.push(peak, delay=0.0, duration=duration)
    _hold(robot, (0, 0, 0), 0.0, k, seconds=0.5)
    robot.reset()
    st = _hold(robot, (0, 0, 0), 0.0, k, seconds=duration)
    np.testing.assert_allclose(st.force, 0.0)
    with pytest.raises(ValueError, match="expected delay ≥ 0"):
        robot.push(peak, delay=-1.0, duration=1.0)


def _press_and_push(normal: float, tangential: float, seconds: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Press the part onto the wall y = 0 with ``normal`` [N] and push it along x with ``tangential``
    (no stiffness along x); the x velocities and contact forces y of the last half second."""
    wall = ConstraintGeometry(
        (Box((-math.inf,) * 4, (math.inf, 0.0, math.inf, math.inf)),), (0.0, -0.001, 0.0)
    )
    robot = PointMassRobot(wall, PointMassParams(friction=0.2))
    robot.command(
        ImpedanceCommand(
            position=np.array([0.0, -0.001, 0.0]),
            quaternion=np.array([1.0, 0, 0, 0]),
            stiffness=np.array([0.0, 2000, 2000, 20, 20, 20]),
            wrench=np.array([tangential, normal + 2000 * 0.001, 0, 0, 0, 0]),
        )
    )
    vx, fy = [], []
    for _ in range(round(seconds / robot.dt)):
        st = robot.step()
        vx.append(st.velocity[0])
        fy.append(st.force[1])
    n = round(0.5 / robot.dt)
    return np.array(vx[-n:]), np.array(fy[-n:])


def test_friction_neither_chatters_nor_creeps_faster_when_pressed_harder() -> None:
    """Below μ f_n the part creeps at v_s f_t / (μ f_n) (the regularised Coulomb law), never reversing
    its velocity (the explicit law flipped it every step above ~20 N and crept the faster the harder
    the part was pressed); above μ f_n it slides against μ f_n."""
    creep = []
    for normal in (5.0, 10.0, 20.0, 40.0, 80.0):
        vx, fy = _press_and_push(normal, 0.5)
        assert fy.mean() == pytest.approx(-normal, rel=0.05)
        assert np.all(vx >= 0.0), f"the velocity reverses at {normal} N"
        expected = 1e-3 * 0.5 / (0.2 * -fy.mean())
        assert vx.mean() == pytest.approx(expected, rel=0.05)
        assert vx.std() < 0.01 * expected
        creep.append(vx.mean())
    assert creep == sorted(creep, reverse=True)
    # Pushed along the wall harder than μ f_n, the part slides with (f_t − μ f_n) / m.
    vx, fy = _press_and_push(20.0, 6.0, seconds=0.5)
    accel = np.diff(vx) / 1e-3
    mu_fn = 0.2 * -fy.mean()
    assert accel.mean() == pytest.approx((6.0 - mu_fn) / 2.0, rel=0.02)


def test_bulb_slot_frees_the_part_only_through_the_channel() -> None:
    robot = PointMassRobot(bulb_slot(lock_angle_deg=30.0))
    st = _hold(robot, (0, 0, 0.0), math.radians(30.0), (3000, 3000, 500, 20, 20, 20))
    assert math.degrees(_yaw(st.quaternion)) == pytest.approx(30.0, abs=0.2)
    st = _hold(robot, (0, 0, 0.03), math.radians(30.0), (3000, 3000, 500, 20, 20, 20))
    assert st.position[2] == pytest.approx(0.03, abs=1e-4)
    robot.reset()
    # Twisting the wrong way with 0.7 N·m: the play (1.5°) plus the wall's give (k_w r² ≈ 31 N·m/rad).
    st = _hold(robot, (0, 0, 0.0), math.radians(-20.0), (3000, 3000, 500, 20, 20, 2))
    assert -4.0 < math.degrees(_yaw(st.quaternion)) < -1.5
    assert st.torque[2] > 0.5


def test_mirrored_slot_and_ground_truth() -> None:
    geo = bulb_slot(lock_angle_deg=-25.0, dead_end_deg=0.0)
    kinds = [k for k, _ in geo.key_states]
    assert kinds == ["start", "decision", "target"]
    assert geo.contains((0, 0, 0.005, geo.radius * math.radians(-25.0)))
    assert not geo.contains((0, 0, 0.005, geo.radius * math.radians(25.0)))


def test_grid_maze_corridors_and_exit() -> None:
    geo = grid_maze(["#E#", "#.#", "#.#"], start_cell=(2, 1), pitch=0.03, corridor=0.004)
    assert geo.start_position == (0.03, -0.06, 0.0)
    assert geo.contains((0.03, -0.03, 0.0, 0.0))  # corridor between the cells
    assert not geo.contains((0.0, -0.03, 0.0, 0.0))  # wall
    assert geo.contains((0.5, 0.2, 0.0, 0.0))  # the open half-plane behind the exit
    with pytest.raises(InputError, match="exit"):
        grid_maze(["#.#", "#.#"])


def test_a_geometry_of_nan_is_refused_naming_the_value() -> None:
    """A NaN passed every comparison of the geometry's checks and made boxes of NaN bounds (the part
    then in contact everywhere, or nowhere); the bulb's message named none of its values."""
    for name in ("exit_height", "clearance", "radius", "play_deg", "dead_end_deg", "lock_angle_deg"):
        with pytest.raises(InputError, match=rf"^bulb_slot: {name} = nan: expected a finite"):
            bulb_slot(**{name: math.nan})
    with pytest.raises(InputError, match=r"^bulb_slot: play_deg = -1\.0: expected a finite number >= 0"):
        bulb_slot(play_deg=-1.0)
    with pytest.raises(InputError, match="a bound is NaN"):
        Box((math.nan, 0.0, 0.0, 0.0), (1.0, 1.0, 1.0, 1.0))
    with pytest.raises(InputError, match=r"radius = nan: expected a finite positive length"):
        ConstraintGeometry(FREE.boxes, (0.0, 0.0, 0.0), radius=math.nan)


def test_bad_parameters_are_refused_by_name() -> None:
    with pytest.raises(InputError, match="mass"):
        PointMassParams(mass=0.0)
    # NaN friction and noise were taken for none (NaN > 0 is false), a NaN wall damping gave NaN
    # positions, an infinite mass no motion; a string was a TypeError
    for name, value in (("friction", math.nan), ("force_noise", math.nan), ("wall_damping_ratio", math.nan)):
        with pytest.raises(InputError, match=rf"^PointMassParams\.{name} = nan: expected a finite number >="):
            PointMassParams(**{name: value})
    for name, value in (("mass", math.inf), ("dt", math.inf), ("friction", "0.2")):
        with pytest.raises(InputError, match=rf"^PointMassParams\.{name} = .*: expected a finite"):
            PointMassParams(**{name: value})
    with pytest.raises(InputError, match="stiffness"):
        PointMassRobot(FREE).command(
            ImpedanceCommand(position=np.zeros(3), quaternion=np.array([1.0, 0, 0, 0]), stiffness=-np.ones(6))
        )


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("position", np.array([0.0, np.nan, 0.0]), "finite"),
        ("wrench", np.array([0.0, 0, np.inf, 0, 0, 0]), "finite"),
        ("quaternion", np.array([1.0, 0, 0, 0.5]), "unit quaternion"),
        ("frame_position", np.diag([1.0, 2.0, 1.0]), "rotation matrix"),
        ("frame_orientation", np.diag([1.0, 1.0, -1.0]), "rotation matrix"),
        ("stiffness", np.ones(5), "shape"),
        ("damping_ratio", np.inf, "finite"),  # was accepted: NaN damping, then an AssertionError
    ],
)
def test_a_malformed_command_is_refused_as_the_panda_refuses_it(
    field: str, value: np.ndarray, message: str
) -> None:
    """The same validation as the simulated Panda's controller (NaN set points, non-unit quaternions and
    non-orthonormal frames were taken as they came); the previous command stays in force."""
    robot = PointMassRobot(FREE)
    good = {"position": np.zeros(3), "quaternion": np.array([1.0, 0, 0, 0]), "stiffness": np.full(6, 100.0)}
    _hold(robot, (0.01, 0.0, 0.0), 0.0, good["stiffness"], seconds=0.01)
    with pytest.raises(InputError, match=field) as exc:
        robot.command(ImpedanceCommand(**{**good, field: value}))  # type: ignore[arg-type]
    assert message in str(exc.value)
    st = robot.state()
    for _ in range(2000):
        st = robot.step()
    np.testing.assert_allclose(st.position, (0.01, 0.0, 0.0), atol=1e-6)


def test_same_seed_same_trajectory() -> None:
    params = PointMassParams(force_noise=0.1)
    a, b = PointMassRobot(bulb_slot(), params, seed=3), PointMassRobot(bulb_slot(), params, seed=3)
    sa = _hold(a, (0, 0, 0.01), 0.1, (3000, 3000, 500, 20, 20, 2), seconds=0.5)
    sb = _hold(b, (0, 0, 0.01), 0.1, (3000, 3000, 500, 20, 20, 2), seconds=0.5)
    np.testing.assert_array_equal(sa.force, sb.force)
    np.testing.assert_array_equal(sa.position, sb.position)
    c = PointMassRobot(bulb_slot(), params, seed=4)  # another seed, other noise
    sc = _hold(c, (0, 0, 0.01), 0.1, (3000, 3000, 500, 20, 20, 2), seconds=0.5)
    assert not np.array_equal(sc.force, sa.force)
