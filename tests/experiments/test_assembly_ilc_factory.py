"""The MuJoCo robot factory of the assembly experiment refuses displacements the scene cannot take
before any trial's scene is built."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from takeapart.errors import InputError
from takeapart.experiments.assembly_ilc import PUSH_DURATION, Perturbations, sim_disturbance, sim_factory
from takeapart.worlds.sim.bulb_scene import BulbSceneParams


def test_a_stored_offset_plus_the_given_one_beyond_the_scene_is_refused_up_front() -> None:
    stored = dataclasses.replace(BulbSceneParams(), offset=(0.006, 0.0, 0.0, 0.0))  # from the skill
    with pytest.raises(InputError, match=r"scene's offset \[0.006, 0.0, 0.0, 0.0\] plus the offset"):
        sim_factory("bulb", stored, offset=(0.005, 0.0, 0.0, 0.0))


def test_the_worst_random_casing_displacement_is_checked_too() -> None:
    stored = dataclasses.replace(BulbSceneParams(), offset=(0.0, 0.0, 0.0, 6.0))
    with pytest.raises(InputError, match="±5°"):
        sim_factory("bulb", stored, perturbations=Perturbations(casing_deg=5.0))
    sim_factory("bulb", stored, perturbations=Perturbations(casing_deg=3.0))  # within: no robot built yet


def test_the_scene_s_grasp_offset_plus_the_random_grasp_is_checked_up_front() -> None:
    """A skill's [scene] grasp offset adds to the random one: 8 mm + ±5 mm drew 12.6 mm in trial 1,
    which the factory had accepted (it checked ±5 mm alone) and the trial's scene then refused."""
    stored = dataclasses.replace(BulbSceneParams(), grasp_offset=(0.008, 0.0, 0.0))
    with pytest.raises(InputError, match=r"grasp offset \[0.008, 0.0, 0.0\] plus the random one"):
        sim_factory("bulb", stored, perturbations=Perturbations(grasp=0.005))
    sim_factory("bulb", stored, perturbations=Perturbations(grasp=0.002))  # within: no robot built yet


def test_each_trial_draws_its_own_perturbations_from_the_seed() -> None:
    """Trials ≥ 0 draw from (seed, trial): the same pair the same scene, another trial or seed
    another one; trials -1, -2, ... (the ILC cycles) are the deterministic scene with only the offset."""
    perturb = Perturbations(grasp=0.0005, casing=0.0005, casing_deg=1.0, friction=(0.3, 0.9), sensor=0.5)

    def drawn(seed: int, trial: int) -> tuple[object, ...]:
        p = sim_factory("bulb", BulbSceneParams(), perturbations=perturb, seed=seed)(trial).scene.params
        return (p.offset, p.grasp_offset, p.friction, p.force_noise, p.noise_seed)

    first = drawn(5, 0)
    assert drawn(5, 0) == first
    assert drawn(5, 1) != first
    assert drawn(6, 0) != first
    nominal = sim_factory("bulb", BulbSceneParams(), offset=(0.0005, 0.0, 0.0, 1.0), perturbations=perturb)
    p = nominal(-1).scene.params
    assert p.offset == (0.0005, 0.0, 0.0, 1.0)
    assert p.grasp_offset == BulbSceneParams().grasp_offset
    assert p.force_noise == BulbSceneParams().force_noise


def test_a_noisy_sensor_gives_every_ilc_cycle_and_every_trial_noise_of_its_own() -> None:
    # The scene's noise seed was used as it was: the same noise in every ILC cycle (a repeating
    # disturbance the ILC learns as if it were the casing's) and, without perturbations, in every trial.
    noisy = BulbSceneParams(force_noise=0.5, torque_noise=0.01)

    def noise_seed(factory: object, trial: int) -> int:
        return int(factory(trial).scene.params.noise_seed)  # type: ignore[operator]

    factory = sim_factory("bulb", noisy, seed=5)
    seeds = [noise_seed(factory, t) for t in (-1, -2, -3, 0, 1)]
    assert len(set(seeds)) == len(seeds)
    assert seeds == [noise_seed(sim_factory("bulb", noisy, seed=5), t) for t in (-1, -2, -3, 0, 1)]
    assert noise_seed(sim_factory("bulb", noisy, seed=6), -1) != seeds[0]
    quiet = sim_factory("bulb", BulbSceneParams(), seed=5)  # no noise: the scene exactly as given
    assert noise_seed(quiet, -2) == noise_seed(quiet, 3) == BulbSceneParams().noise_seed


class _Recorder:
    """A robot stand-in that records the pushes it is given."""

    def __init__(self) -> None:
        self.pushes: list[tuple[np.ndarray, float, float]] = []

    def push(self, force: np.ndarray, *, delay: float, duration: float) -> None:
        self.pushes.append((np.array(force), delay, duration))


def test_a_trials_push_comes_from_its_own_stream_in_the_assembly_and_at_full_strength() -> None:
    assert sim_disturbance(Perturbations(sensor=0.5), seed=3) is None
    push = sim_disturbance(Perturbations(push=45.0), seed=3)
    assert push is not None

    def drawn(trial: int, duration: float = 8.0) -> tuple[np.ndarray, float, float]:
        robot = _Recorder()
        push(robot, trial, duration)  # type: ignore[arg-type]
        (one,) = robot.pushes
        return one

    force, delay, duration = drawn(0)
    assert np.linalg.norm(force) == pytest.approx(45.0)
    assert 0.0 <= delay < 8.0
    assert duration == PUSH_DURATION
    again = drawn(0)
    np.testing.assert_array_equal(again[0], force)
    assert again[1] == delay
    others = [drawn(t) for t in range(1, 40)]
    assert all(not np.array_equal(o[0], force) for o in others)
    # directions cover the sphere (up and down, every side), starts the whole assembly
    directions = np.array([o[0] for o in others]) / 45.0
    assert (directions.min(axis=0) < -0.5).all()
    assert (directions.max(axis=0) > 0.5).all()
    starts = [o[1] for o in others]
    assert min(starts) < 2.0
    assert max(starts) > 6.0
    # the other perturbations of a trial do not change when a push is added
    base = Perturbations(grasp=0.0005, casing_deg=1.0)
    pushed = dataclasses.replace(base, push=45.0)
    a = sim_factory("bulb", BulbSceneParams(), perturbations=base, seed=3)(2).scene.params
    b = sim_factory("bulb", BulbSceneParams(), perturbations=pushed, seed=3)(2).scene.params
    assert (a.offset, a.grasp_offset, a.noise_seed) == (b.offset, b.grasp_offset, b.noise_seed)


def test_a_push_on_a_robot_that_cannot_be_pushed_is_refused() -> None:
    push = sim_disturbance(Perturbations(push=10.0))
    assert push is not None
    with pytest.raises(InputError, match="push=10: this robot cannot be pushed"):
        push(object(), 0, 5.0)  # type: ignore[arg-type]


def test_a_push_leaves_the_scene_alone_and_the_others_keep_what_the_skill_had() -> None:
    """A push acts during the assembly only; the scene perturbations add to the skill's own scene
    (its grasp offset, its sensor noise unless ``sensor`` is given)."""
    stored = dataclasses.replace(
        BulbSceneParams(), force_noise=0.5, torque_noise=0.01, grasp_offset=(2e-4, 0, 0)
    )
    alone = sim_factory("bulb", stored, perturbations=Perturbations(push=45.0), seed=3)(0).scene.params
    # all of the scene as the skill had it; only the noisy sensor's seed is the trial's own
    assert alone.noise_seed != stored.noise_seed
    assert dataclasses.replace(alone, noise_seed=stored.noise_seed) == stored
    drawn = Perturbations(grasp=5e-4, casing=5e-4, casing_deg=1.0)
    given = (3e-4, -1e-4, 0.0, 0.5)  # --offset
    bare = dataclasses.replace(stored, grasp_offset=(0.0, 0.0, 0.0))
    # The same draws on the skill's scene with --offset and on a bare scene: they differ by exactly the
    # skill's grasp offset and the given casing offset (added to, not replaced by, what was drawn).
    for trial in (0, 1):
        grasped = sim_factory("bulb", stored, offset=given, perturbations=drawn, seed=3)(trial).scene.params
        plain = sim_factory("bulb", bare, perturbations=drawn, seed=3)(trial).scene.params
        assert (grasped.force_noise, grasped.torque_noise) == (0.5, 0.01)
        assert plain.grasp_offset != (0.0, 0.0, 0.0)  # something was drawn
        np.testing.assert_allclose(
            np.subtract(grasped.grasp_offset, plain.grasp_offset), (2e-4, 0, 0), atol=1e-15
        )
        np.testing.assert_allclose(np.subtract(grasped.offset, plain.offset), given, atol=1e-15)
    noisy = sim_factory("bulb", stored, perturbations=Perturbations(sensor=1.0), seed=3)(0).scene.params
    assert noisy.force_noise == 1.0


def test_the_true_end_error_is_measured_against_the_worlds_own_assembled_pose() -> None:
    """``true_error``: where a simulated world knows the truly assembled pose (its scene's ground truth,
    a turned casing turned), the end is measured against it; a world without one (a real arm) gives
    None. The robot's own check is not involved."""
    import math
    from types import SimpleNamespace

    from takeapart.assembly.executor import ExecutionResult
    from takeapart.experiments.assembly_ilc import true_error
    from takeapart.geometry import Pose

    def turned(deg: float, x: float = 0.0) -> Pose:
        a = math.radians(deg) / 2
        return Pose((x, 0.0, 0.0), (math.cos(a), 0.0, 0.0, math.sin(a)))

    result = ExecutionResult(False, "", (), (), 0.0, 0.0, 1.0, turned(4.25, x=0.0012), 0.0, (0.0, 0.0), "")
    casing = SimpleNamespace(scene=SimpleNamespace(key_states={"start": turned(5.75, x=0.0002)}))
    metres, degrees = true_error(casing, result, ("z", "rz"))  # type: ignore[arg-type, misc]
    assert metres == pytest.approx(0.001)
    assert degrees == pytest.approx(1.5)
    # a part that is not turned (the maze's round pin, searching x and y): no orientation to assemble
    metres, angle = true_error(casing, result, ("x", "y"))  # type: ignore[arg-type, misc]
    assert metres == pytest.approx(0.001)
    assert angle is None
    assert true_error(SimpleNamespace(), result, ("z", "rz")) is None  # type: ignore[arg-type]
    assert true_error(SimpleNamespace(scene=SimpleNamespace(key_states={})), result, ("z", "rz")) is None  # type: ignore[arg-type]


def test_a_skill_whose_start_is_not_the_scene_s_is_refused_before_any_replay() -> None:
    """A skill in another frame (a maze learned on the point mass, whose cells are laid out from the
    maze's corner) would replay its motions against the walls: refused up front, by name."""
    from pointmass_skill import pointmass_bulb_skill
    from takeapart.experiments.assembly_ilc import check_start_in_scene, scene_params_of
    from takeapart.geometry import Pose

    skill = pointmass_bulb_skill({"world": "pointmass"})
    params = scene_params_of(skill, "s.json")
    check_start_in_scene(skill, params, "s.json")  # the bulb's point mass shares the scene's frame
    start = skill.graph.states[0]
    x, y, z = start.place.position
    start.place = Pose((x + 0.02, y, z), start.place.quaternion)
    with pytest.raises(InputError) as exc:
        check_start_in_scene(skill, params, "s.json")
    message = str(exc.value)
    assert message.startswith("s.json: the skill's start is at (20.0, 0.0, ")
    assert ", 20.0 mm and 0." in message
    assert "the bulb scene (0.0, 0.0, 0.0) mm (learned in world 'pointmass'" in message
    assert message.endswith("on the simulated Panda (takeapart learn --world sim)")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"grasp": "0.001"}, "grasp = '0.001': expected a number"),  # was: must be real number, not str
        ({"friction": 0.5}, "friction = 0.5: expected a list of 2 numbers"),  # was: cannot unpack
        ({"friction": (0.3,)}, "friction = [0.3]: expected a list of 2 numbers"),
        ({"push": None}, "push = None: expected a number"),
    ],
)
def test_perturbations_of_the_wrong_type_are_refused_naming_the_field(kwargs: dict, message: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(ValueError, match=f"^{message.replace('[', '.').replace(']', '.')}$"):
        Perturbations(**kwargs)
