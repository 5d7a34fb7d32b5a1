"""Headless rendering for the simulation tests: MuJoCo picks its GL backend once, when first imported."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")
