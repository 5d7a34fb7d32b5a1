"""The signal layer (Secs. III–IV of the paper; method.md §3): numpy, scipy and pytransform3d only.

It imports nothing of the project but itself (architecture.md).

- :mod:`.quaternion` — wxyz unit-quaternion helpers (log of Eq. 7, rotation error, validation).
- :mod:`.dmp` — :class:`CartesianDMP` (Ude et al. 2014) with temporal scaling, phase stopping,
  reversal and switching; :class:`DMPState`, :class:`DMPRollout`, :data:`DEFAULTS`.
- :mod:`.rbf` — :class:`PhaseSignal` (forces, torques, tangents on the DMP's phase),
  :class:`PhaseSignalStack`, :func:`rbf_activations`.
- :mod:`.frames` — the spatial direction filter (Eqs. 5, 8) and :func:`frame_from_tangent` (Eqs. 4, 9).

Errors on bad input are :class:`PrimitiveInputError` (a :class:`ValueError`) naming the argument.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from takeapart.primitives._errors import PrimitiveInputError

if TYPE_CHECKING:
    from takeapart.primitives.dmp import (
        DEFAULTS,
        CartesianDMP,
        DMPDefaults,
        DMPRollout,
        DMPState,
        default_n_kernels,
        reverse_phase,
    )
    from takeapart.primitives.frames import (
        ROTATION_FILTER_DEFAULTS,
        TRANSLATION_FILTER_DEFAULTS,
        DirectionFilter,
        DirectionFilterSettings,
        RotationDirectionFilter,
        frame_from_tangent,
        spatial_filter_step,
    )
    from takeapart.primitives.quaternion import (
        check_quaternion,
        check_quaternions,
        quat_conj,
        quat_exp,
        quat_log,
        quat_mul,
        rotation_error,
    )
    from takeapart.primitives.rbf import (
        PhaseSignal,
        PhaseSignalStack,
        kernel_centers,
        kernel_widths,
        rbf_activations,
    )

__all__ = [
    "DEFAULTS",
    "ROTATION_FILTER_DEFAULTS",
    "TRANSLATION_FILTER_DEFAULTS",
    "CartesianDMP",
    "DMPDefaults",
    "DMPRollout",
    "DMPState",
    "DirectionFilter",
    "DirectionFilterSettings",
    "PhaseSignal",
    "PhaseSignalStack",
    "PrimitiveInputError",
    "RotationDirectionFilter",
    "check_quaternion",
    "check_quaternions",
    "default_n_kernels",
    "frame_from_tangent",
    "kernel_centers",
    "kernel_widths",
    "quat_conj",
    "quat_exp",
    "quat_log",
    "quat_mul",
    "rbf_activations",
    "reverse_phase",
    "rotation_error",
    "spatial_filter_step",
]

_HOME = {
    "DEFAULTS": "dmp",
    "CartesianDMP": "dmp",
    "DMPDefaults": "dmp",
    "DMPRollout": "dmp",
    "DMPState": "dmp",
    "default_n_kernels": "dmp",
    "reverse_phase": "dmp",
    "ROTATION_FILTER_DEFAULTS": "frames",
    "TRANSLATION_FILTER_DEFAULTS": "frames",
    "DirectionFilter": "frames",
    "DirectionFilterSettings": "frames",
    "RotationDirectionFilter": "frames",
    "frame_from_tangent": "frames",
    "spatial_filter_step": "frames",
    "check_quaternion": "quaternion",
    "check_quaternions": "quaternion",
    "quat_conj": "quaternion",
    "quat_exp": "quaternion",
    "quat_log": "quaternion",
    "quat_mul": "quaternion",
    "rotation_error": "quaternion",
    "PhaseSignal": "rbf",
    "PhaseSignalStack": "rbf",
    "kernel_centers": "rbf",
    "kernel_widths": "rbf",
    "rbf_activations": "rbf",
}
"""The submodule that defines each public name: loaded on first use, so that importing the project
(and its error classes) does not import numpy, scipy and pytransform3d: a command's first
fraction of a second stays interruptible with one line, and ``takeapart --help`` is quick."""


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
