"""Trajectory-aligned compliance of a recorded edge (Eqs. 12-13 with frames from Eqs. 4-9).

During exploration and whenever an edge is executed again (replayed, reversed, or run backwards for
assembly, paper Sec. IV: "identical compliance settings as for disassembly"), the stiffness frames come
from the edge's tangent signals t_p, t_o at the (mapped) phase: stiff along the tangent, compliant
across it inside the searched subspace, held stiffly in the DOFs that are not searched.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

AXES = ("x", "y", "z", "rx", "ry", "rz")
"""The six DOFs of the TCP in the object frame, in the order of the generalised coordinates."""

TANGENT, LATERAL, HELD = 0, 1, 2
"""Roles of the columns of a frame from :func:`subspace_frame`."""


class StiffnessSettings(Protocol):
    """The stiffness values an edge was recorded with (``ExplorerConfig`` has them)."""

    @property
    def follow_stiffness(self) -> float: ...
    @property
    def follow_rot_stiffness(self) -> float: ...
    @property
    def lateral_stiffness(self) -> float: ...
    @property
    def lateral_rot_stiffness(self) -> float: ...
    @property
    def hold_stiffness(self) -> float: ...
    @property
    def hold_rot_stiffness(self) -> float: ...


def subspace_frame(tangent: npt.ArrayLike, searched: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """A frame R = [t n b] (Eq. 4) adapted to a searched subspace of the three axes.

    Args:
        tangent: (3,) the (translational or rotational) tangent; inside the searched span, or zero.
        searched: (3,) bools, which world axes are searched.

    Returns:
        ``(R, roles)``: R (3, 3) a rotation matrix whose columns are, in order, the tangent (if nonzero),
        the other searched directions (Gram-Schmidt on the searched axes) and the held directions;
        ``roles`` (3,) marks each column :data:`TANGENT`, :data:`LATERAL` or :data:`HELD`.
    """
    t = np.asarray(tangent, dtype=np.float64)
    mask = np.asarray(searched, dtype=bool)
    cols: list[FloatArray] = []
    roles: list[int] = []
    norm = math.sqrt(float(t @ t))
    if norm > 1e-9 and mask.any():
        cols.append(t / norm)
        roles.append(TANGENT)
    for group, role in ((np.flatnonzero(mask), LATERAL), (np.flatnonzero(~mask), HELD)):
        for axis in group:
            v = np.zeros(3)
            v[axis] = 1.0
            for c in cols:
                v -= (v @ c) * c
            n = math.sqrt(float(v @ v))
            if n > 1e-6 and len(cols) < 3:
                cols.append(v / n)
                roles.append(role)
    r = np.column_stack(cols)
    if np.linalg.det(r) < 0.0:
        r[:, 2] = -r[:, 2]
    return r, np.array(roles, dtype=np.float64)


def search_masks(search: Sequence[str]) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Which world axes are searched, for translations and for rotations: two (3,) bool arrays."""
    mask_p = np.zeros(3, dtype=bool)
    mask_o = np.zeros(3, dtype=bool)
    for name in search:
        a = AXES.index(name)
        (mask_o if a >= 3 else mask_p)[a % 3] = True
    return mask_p, mask_o


def axis_stiffness(
    roles: npt.ArrayLike, tangent_weight: float, along: float, across: float, hold: float
) -> FloatArray:
    """(3,) stiffness of the columns of one frame from their roles (:func:`subspace_frame`).

    The tangent column is stiff (``along``) only when this part (translation or rotation) carries at
    least half of the scaled tangent; otherwise the motion is mostly in the other part and this one
    stays compliant (``across``). Lateral columns get ``across``, held columns ``hold``.
    """
    r = np.asarray(roles)
    k = np.full(3, hold)
    k[r == LATERAL] = across
    k[r == TANGENT] = along if tangent_weight >= 0.5 else across
    return k


def edge_compliance(
    search: Sequence[str],
    config: StiffnessSettings,
    t_p: npt.ArrayLike,
    t_o: npt.ArrayLike,
    *,
    stiff_everywhere: bool = False,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Frames and stiffness for the tangent signals ``t_p``, ``t_o`` of an edge at n phases.

    Args:
        search: the searched DOFs the edge was recorded in.
        config: the explorer's stiffness settings.
        t_p, t_o: (n, 3) translational and rotational parts of the scaled tangent.
        stiff_everywhere: the free-space approach of assembly (Sec. IV): the held stiffness in every
            direction, for precise path tracking.

    Returns:
        R_p (n, 3, 3), R_o (n, 3, 3) and the stiffness (n, 6) along their columns.
    """
    tp = np.atleast_2d(np.asarray(t_p, dtype=np.float64))
    to = np.atleast_2d(np.asarray(t_o, dtype=np.float64))
    mask_p, mask_o = search_masks(search)
    n = tp.shape[0]
    frames_p = np.empty((n, 3, 3))
    frames_o = np.empty((n, 3, 3))
    stiffness = np.empty((n, 6))
    for i in range(n):
        r_p, roles_p = subspace_frame(tp[i], mask_p)
        r_o, roles_o = subspace_frame(to[i], mask_o)
        frames_p[i], frames_o[i] = r_p, r_o
        if stiff_everywhere:
            stiffness[i, :3] = config.hold_stiffness
            stiffness[i, 3:] = config.hold_rot_stiffness
            continue
        w_p, w_o = float(tp[i] @ tp[i]), float(to[i] @ to[i])
        stiffness[i, :3] = axis_stiffness(
            roles_p, w_p, config.follow_stiffness, config.lateral_stiffness, config.hold_stiffness
        )
        stiffness[i, 3:] = axis_stiffness(
            roles_o, w_o, config.follow_rot_stiffness, config.lateral_rot_stiffness, config.hold_rot_stiffness
        )
    return frames_p, frames_o, stiffness


__all__ = [
    "AXES",
    "HELD",
    "LATERAL",
    "TANGENT",
    "StiffnessSettings",
    "axis_stiffness",
    "edge_compliance",
    "search_masks",
    "subspace_frame",
]
