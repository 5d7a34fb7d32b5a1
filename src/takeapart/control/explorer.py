"""The intelligent compliant controller of the lower level (paper Sec. III, method.md §4).

Probes for admissible directions in the searched subspace, follows the constraints with
trajectory-aligned stiffness, tests for branches at equally spaced test positions, classifies the key
states and records every edge as primitives. Implements :class:`takeapart.learning.protocol.LowerLevel`
on any :class:`takeapart.control.robot.Robot`; imports nothing of MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ExplorerConfig:
    """Tunable defaults of the explorer (method.md §4); the ``[explorer]`` table of a task file."""

    probe_force: float = 3.0
    """f₀ [N]: magnitude of a probing / test force pulse."""
    probe_torque: float = 0.3
    """m₀ [N·m]: magnitude of a probing / test torque pulse."""
    probe_stiffness: float = 500.0
    """k_low [N/m]: stiffness in the searched translations while probing (f₀/k_low ≈ 3δ)."""
    probe_rot_stiffness: float = 2.0
    """k_low [N·m/rad]: stiffness in the searched rotations while probing (m₀/k ≈ 3δ_r)."""
    move_threshold: float = 0.002
    """δ [m]: a probe that moves the part further than this found an admissible direction."""
    turn_threshold_deg: float = 3.0
    """δ_r [deg]: the rotational counterpart of δ."""

    def __post_init__(self) -> None:
        for name in (
            "probe_force",
            "probe_torque",
            "probe_stiffness",
            "probe_rot_stiffness",
            "move_threshold",
            "turn_threshold_deg",
        ):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} = {getattr(self, name)}: expected a positive number")
