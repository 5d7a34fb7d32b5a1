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
