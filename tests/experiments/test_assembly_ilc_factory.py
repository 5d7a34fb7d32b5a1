"""The MuJoCo robot factory of the assembly experiment refuses displacements the scene cannot take
before any trial's scene is built."""

from __future__ import annotations

import dataclasses

import pytest

from takeapart.errors import InputError
from takeapart.experiments.assembly_ilc import Perturbations, sim_factory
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


def test_each_trial_draws_its_own_perturbations_from_the_seed() -> None:
    """Trials ≥ 0 draw from (seed, trial): the same pair the same scene, another trial or seed
    another one; trial -1 (the ILC cycles) is the deterministic scene with only the offset."""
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
