"""The public scene-building blocks (worlds/sim/building.py) refuse bad numbers by name, and build
what they say."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from takeapart.worlds.sim import building, panda


@pytest.mark.parametrize("friction", [0.0, -0.1, math.nan, math.inf, True, "0.3"])
def test_contact_settings_refuses_a_bad_friction(friction):
    with pytest.raises(ValueError, match=r"friction = .*expected a finite number > 0"):
        building.contact_settings(friction, part=True)


@pytest.mark.parametrize("bit", [0, 3, -2, 2**31, True, 1.0])
def test_contact_settings_refuses_a_bit_that_is_not_one_power_of_two(bit):
    with pytest.raises(ValueError, match=r"bit = .*expected one collision bit"):
        building.contact_settings(0.3, part=False, bit=bit)


def test_numpy_numbers_are_numbers():
    settings = building.contact_settings(np.float32(0.3), part=True, bit=np.int64(4))
    assert (settings["contype"], type(settings["contype"])) == (4, int)
    assert type(settings["friction"][0]) is float
    assert settings["friction"][0] == pytest.approx(0.3)
    spec, gripper = panda.panda_spec()
    building.add_part(gripper, np.array(0.02))
    building.add_fixed(spec, np.zeros(3), (np.float32(0.0), 0, 0.0, np.array(1.0)))
    building.add_stand(spec, np.float64(0.5), 0, 0.1, 0.05)
    spec.compile()


def test_contact_settings_pairs_part_and_fixed_by_the_bit():
    part = building.contact_settings(0.3, part=True, bit=4)
    fixed = building.contact_settings(0.3, part=False, bit=4)
    assert (part["contype"], part["conaffinity"]) == (4, 0)
    assert (fixed["contype"], fixed["conaffinity"]) == (0, 4)
    assert part["contype"] & fixed["conaffinity"]
    assert not part["conaffinity"] & fixed["contype"]
    assert building.contact_settings(0.3, part=True)["contype"] == panda.PART_CONTYPE


@pytest.mark.parametrize("held", [-0.001, math.nan, math.inf, None])
def test_add_part_refuses_a_bad_length(held):
    _, gripper = panda.panda_spec()
    with pytest.raises(ValueError, match=r"add_part: held = .*expected a finite length"):
        building.add_part(gripper, held)


@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.0), (0.0, 0.0, 0.0, math.nan), (0, 0, 0, "1"), None, 3.0])
def test_add_fixed_refuses_a_bad_offset(offset):
    spec, _ = panda.panda_spec()
    with pytest.raises(ValueError, match=r"add_fixed: offset = .*expected four finite numbers"):
        building.add_fixed(spec, np.zeros(3), offset)


@pytest.mark.parametrize("origin", [(0.0, 0.0), np.array([0.0, math.nan, 0.0]), None])
def test_add_fixed_refuses_a_bad_origin(origin):
    spec, _ = panda.panda_spec()
    with pytest.raises(ValueError, match=r"add_fixed: origin = .*expected three finite numbers"):
        building.add_fixed(spec, origin, (0.0, 0.0, 0.0, 0.0))


@pytest.mark.parametrize(
    ("x", "top", "half_width", "name", "what"),
    [
        (0.5, 0.0, 0.05, "top", "length"),
        (0.5, 0.1, -1.0, "half_width", "length"),
        (math.nan, 0.1, 0.05, "x", "position"),
    ],
)
def test_add_stand_refuses_a_bad_size_or_place(x, top, half_width, name, what):
    spec, _ = panda.panda_spec()
    with pytest.raises(ValueError, match=rf"add_stand: {name} = .*expected a finite {what}"):
        building.add_stand(spec, x, 0.0, top, half_width)


def test_the_part_holds_the_tcp_where_add_part_says_and_the_fixed_part_sits_at_its_offset():
    spec, gripper = panda.panda_spec()
    part, home_tcp = building.add_part(gripper, 0.02)
    part.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.005, 0, 0], mass=0.01)
    origin = home_tcp - np.array([0.0, 0.0, 0.05])
    building.add_fixed(spec, origin, (0.001, -0.002, 0.003, 90.0))
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[:7] = panda.HOME_QPOS
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(data.site_xpos[model.site("tcp").id], home_tcp, atol=1e-12)
    # the part's axes are the world's at the home posture
    np.testing.assert_allclose(data.xmat[model.body("part").id].reshape(3, 3), np.eye(3), atol=1e-9)
    fixed = model.body("fixed").id
    np.testing.assert_allclose(data.xpos[fixed], origin + np.array([0.001, -0.002, 0.003]), atol=1e-12)
    np.testing.assert_allclose(data.xmat[fixed].reshape(3, 3), building.rot_z(math.pi / 2), atol=1e-12)


def test_rotation_helpers_agree():
    a = 0.7
    q = building.quat_z(a)
    np.testing.assert_allclose(building.quat_from_matrix(building.rot_z(a)), q, atol=1e-12)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, q)
    np.testing.assert_allclose(rot.reshape(3, 3), building.rot_z(a), atol=1e-12)
