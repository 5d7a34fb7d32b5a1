"""worlds/sim: the simulated Franka Panda (MuJoCo) and the two scenes of the paper's Sec. V.

- :mod:`.panda`: :class:`~.panda.PandaRobot`, the :class:`~takeapart.control.robot.Robot` of a scene.
- :mod:`.bulb_scene`: the car bulb in its bayonet casing (Fig. 5).
- :mod:`.maze_scene`: the physical maze (Fig. 4).
- :mod:`.render`: offscreen pictures.

A scene is built by name with :func:`takeapart.scenes.build_scene` (the registry of scenes).

Importing this package does not import MuJoCo; the modules do. It selects headless EGL rendering
(``MUJOCO_GL=egl``, unless already set) before any of them imports MuJoCo, since MuJoCo reads the variable
once, on import.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

MAX_FORCE_NOISE = 5.0
"""[N] the largest standard deviation of the wrist sensor's force noise a scene takes: a real wrist
sensor's is below 1 N, and at 5 N the default 40 N safety limit is still 8 standard deviations away."""
MAX_TORQUE_NOISE = 0.25
"""[N·m] the torque counterpart (the default torque limit 5 N·m is 20 standard deviations away)."""
