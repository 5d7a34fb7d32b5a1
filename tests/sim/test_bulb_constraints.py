"""The bayonet's constraints are real contact: scripted waypoints take the bulb out and put it back;
pulling straight out, turning the wrong way or turning past the junction is blocked by the casing.

Run for the defaults and for two other parameter sets (other lock sense, no dead end, three pins, looser
and tighter fits, other friction, one pin with a long exit channel).
"""

from __future__ import annotations

import math

import pytest
from simscript import move, yaw_deg

from takeapart.worlds.sim.bulb_scene import BulbSceneParams, build_bulb_scene
from takeapart.worlds.sim.panda import PandaRobot

PARAMS = {
    "default": BulbSceneParams(),
    "ccw-3pins-nodeadend": BulbSceneParams(
        lock_angle_deg=-40.0, dead_end_angle_deg=0.0, pins=3, clearance=0.0002, friction=0.5
    ),
    "1pin-deep-loose": BulbSceneParams(
        lock_angle_deg=45.0,
        dead_end_angle_deg=30.0,
        pins=1,
        insert_depth=0.020,
        clearance=0.0005,
        friction=0.1,
    ),
}


@pytest.fixture(scope="module", params=list(PARAMS))
def bulb(request: pytest.FixtureRequest) -> tuple[BulbSceneParams, PandaRobot]:
    params = PARAMS[request.param]
    return params, PandaRobot(build_bulb_scene(params))


def test_scripted_waypoints_take_the_bulb_out_and_put_it_back(
    bulb: tuple[BulbSceneParams, PandaRobot],
) -> None:
    p, robot = bulb
    robot.reset()
    lock = p.lock_angle_deg
    # above the target key state: the pins clear the top and the whole capsule has left the bore
    lift = robot.scene.key_states["target"].position[2] + 0.002

    turned = move(robot, (0.0, 0.0), (0.0, lock), hold=2.0)  # soft rz lags (sim-notes)
    assert yaw_deg(turned.final.quaternion) == pytest.approx(lock, abs=1.0)
    out = move(robot, (0.0, lock), (lift, lock), ramp=1.5)
    assert out.final.position[2] == pytest.approx(lift, abs=0.001)  # it came out: nothing holds it back
    assert out.peak_force < 10.0  # free motion along the channel, not a forced one

    back = move(robot, (lift, lock), (0.0, lock), ramp=1.5)
    assert back.final.position[2] == pytest.approx(0.0, abs=0.0005)
    home = move(robot, (0.0, lock), (0.0, 0.0), hold=2.0)
    assert abs(home.final.position[2]) < 0.0005
    assert yaw_deg(home.final.quaternion) == pytest.approx(0.0, abs=1.0)
    # Locked again: a pull is now blocked (the reverse script really put it back into the groove).
    pull = move(robot, (0.0, 0.0), (0.010, 0.0), ramp=0.5, hold=0.5)
    assert pull.final.position[2] < p.clearance + 0.0003


def test_pulling_straight_out_from_the_start_is_blocked(bulb: tuple[BulbSceneParams, PandaRobot]) -> None:
    p, robot = bulb
    robot.reset()
    leg = move(robot, (0.0, 0.0), (0.010, 0.0), ramp=0.5, hold=0.5)
    z = leg.final.position[2]
    # stopped by the groove's ceiling after its axial play, the clearance: to 0.04 µm with two or three
    # pins, 17 µm with one (the bulb tilts in its bore); the bound was clearance + 0.3 mm
    assert abs(z - p.clearance) < 5e-5
    # the contact force rose to what the spring pulls: K_z × remaining error, pointing back down (to 1e-8
    # with two or three pins, 1.3e-4 with one)
    assert leg.final.force[2] == pytest.approx(-1000.0 * (0.010 - z), rel=1e-3)


def test_turning_the_wrong_way_is_blocked(bulb: tuple[BulbSceneParams, PandaRobot]) -> None:
    p, robot = bulb
    robot.reset()
    wrong = -30.0 if p.lock_angle_deg > 0 else 30.0
    leg = move(robot, (0.0, 0.0), (0.0, wrong), ramp=0.7, hold=1.0)
    yaw = yaw_deg(leg.final.quaternion)
    play = robot.scene.free_space.angular_play_deg
    # at the start's end of the groove after its angular play (0.02–0.08° more here, the contact's
    # sink-in under 10 N·m; the bound was play + 1°)
    assert abs(yaw) == pytest.approx(play, abs=0.25)
    # the casing holds what the spring twists: K_rz × remaining error (to 1e-5 here)
    assert abs(leg.final.torque[2]) == pytest.approx(20.0 * math.radians(abs(wrong - yaw)), rel=1e-3)


def test_turning_past_the_junction_stops_at_the_dead_end(bulb: tuple[BulbSceneParams, PandaRobot]) -> None:
    p, robot = bulb
    robot.reset()
    sign = 1.0 if p.lock_angle_deg > 0 else -1.0
    end = p.lock_angle_deg + sign * p.dead_end_angle_deg
    leg = move(robot, (0.0, 0.0), (0.0, end + sign * 15.0), ramp=1.5, hold=1.5)
    yaw = yaw_deg(leg.final.quaternion)
    play = robot.scene.free_space.angular_play_deg
    assert yaw == pytest.approx(end + sign * play, abs=0.25)  # 0.02–0.1° here (the bound was 1°)
    assert abs(leg.final.position[2]) < 0.001  # still in the groove: it did not slip up the channel
