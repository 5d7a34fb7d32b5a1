"""A skill learned quickly, without MuJoCo: the bulb task on its point-mass analogue (three roll-outs)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from takeapart.control.explorer import CompliantExplorer, ExplorerConfig
from takeapart.learning.hierarchical import HierarchicalLearner
from takeapart.skill import Skill, skill_from_learner
from takeapart.tasks import load_task
from takeapart.worlds.pointmass import PointMassRobot, bulb_slot


def pointmass_bulb_skill(extra: Mapping[str, Any] | None = None, episodes: int = 3) -> Skill:
    """The bundled bulb task learned for ``episodes`` roll-outs on the point mass in a bayonet slot
    (explorer seed 0, learner seed 1); ``extra`` goes into the skill's ``learning`` entry."""
    task = load_task("bulb")
    config = ExplorerConfig()
    explorer = CompliantExplorer(
        PointMassRobot(bulb_slot()), task.task.search, config, np.random.default_rng(0)
    )
    learner = HierarchicalLearner(explorer, task.learning, np.random.default_rng(1))
    learner.learn(episodes)
    return skill_from_learner(task, learner, explorer=config, extra=extra)
