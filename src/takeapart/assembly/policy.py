"""The assembly policy: the learned disassembly path run backwards (paper Sec. IV, method.md §5).

From the greedy disassembly path (start → … → target) the assembly runs the edges in reverse order, each
with its reverse DMP (a DMP integrated backwards in time is unstable, ref. [23], so the reverse motion
was fitted anew when the edge was recorded). Everything else an edge carries is indexed by the phase of
its *forward* DMP and is evaluated at the mapped phase ``x_f = e^{−α_x} / x_r``:

- the stiffness frames R_p, R_o, from the tangent signals t_p, t_o, with the same compliance as during
  disassembly, except on the final free-space approach, where the stiffness is high in every direction
  for precise path tracking. method.md §5 names the whole last edge; here it is the free part of it only
  (:func:`free_space_mask`), since the last edge of a bayonet also runs up the exit channel, and stiff
  tracking there turns a 1° misplaced casing into a jam on the channel's rim;
- the reference wrench, the sign-flipped disassembly wrench (assembly pushes where disassembly pulled);
- f_c = 0.

All of it is tabulated once per edge on a grid of forward phase progress ``s = −ln(x_f)/α_x ∈ [0, 1]``,
the same grid the ILC learns on, so the 1 kHz loop only looks values up.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from takeapart.assembly.ilc import MAX_SAMPLES, progress_grid
from takeapart.control.compliance import edge_compliance
from takeapart.control.edges import Direction, RecordedEdge
from takeapart.control.explorer_config import ExplorerConfig
from takeapart.errors import InputError
from takeapart.geometry import Pose, is_real
from takeapart.learning.protocol import StateKind
from takeapart.primitives.dmp import CartesianDMP

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class AssemblyEdge:
    """One edge of the assembly: a disassembly edge run backwards, tabulated on its phase grid."""

    index: int
    """Position of the edge on the disassembly path (0 = the edge that leaves the start state)."""
    forward: CartesianDMP
    """The disassembly DMP (run for back-off, ref. [11])."""
    reverse: CartesianDMP
    """The reverse DMP that assembly executes."""
    frames_p: FloatArray
    """(n, 3, 3) R_p on the grid of forward progress."""
    frames_o: FloatArray
    """(n, 3, 3) R_o on the grid."""
    stiffness: FloatArray
    """(n, 6) stiffness along the frames' columns."""
    reference: FloatArray
    """(n, 6) reference wrench on the part: minus the disassembly force and torque at the same place."""
    origin: Pose
    """Where the disassembly edge started: the assembly edge's goal."""
    arrival: Pose
    """Where the disassembly edge ended: the assembly edge's start."""

    @property
    def samples(self) -> int:
        """Size of the phase grid."""
        return int(self.stiffness.shape[0])


@dataclass(frozen=True)
class AssemblyPolicy:
    """The reversed disassembly path, in assembly order (first element: leaves the target state)."""

    edges: tuple[AssemblyEdge, ...]
    start: Pose
    """The disassembled pose (the target state) where assembly begins."""
    goal: Pose
    """The assembled pose (the start state of disassembly) where assembly must end."""
    search: tuple[str, ...]
    explorer: ExplorerConfig
    """The explorer settings the edges were recorded with: their damping ratio, and what recognising the
    assembled state by probing (:func:`~takeapart.assembly.executor.recognise_home`) probes with."""
    home: tuple[Direction, ...] = ()
    """The admissible directions of the assembled state (the start state of disassembly), as the explorer
    found them there; none known: an assembly is judged by its pose alone."""

    @property
    def damping_ratio(self) -> float:
        """ζ of the impedance law the edges were recorded with (the explorer's), replayed with their
        stiffness."""
        return self.explorer.damping_ratio

    @property
    def path_length(self) -> int:
        """Number of edges."""
        return len(self.edges)

    @property
    def duration(self) -> float:
        """[s] the nominal duration of the assembly: the sum of the edges' recorded durations."""
        return float(sum(e.reverse.tau for e in self.edges))


def free_space_mask(
    edge: RecordedEdge, progress: FloatArray, free_length: float, free_angle_deg: float
) -> NDArray[np.bool_]:
    """Where on the grid the last disassembly edge moved in free space (Sec. IV).

    In a clearance fit the recorded contact force is near zero inside the channel as well as outside,
    so force cannot tell where the constraint ends. The explorer declares the target after advancing
    into the opening it found and probing there; the final ``free_length`` of the path (and
    ``free_angle_deg`` of rotation) before the target therefore lies outside the constraint.
    """
    roll = edge.dmp.rollout(min(1e-3, edge.dmp.tau / 200.0))
    along = np.linalg.norm(np.diff(roll.positions, axis=0), axis=1)
    remaining = np.concatenate([np.cumsum(along[::-1])[::-1], [0.0]])
    q_end = roll.quaternions[-1]
    turn = np.degrees(2.0 * np.arccos(np.clip(np.abs(roll.quaternions @ q_end), 0.0, 1.0)))
    s_roll = np.clip(-np.log(roll.phase) / edge.dmp.alpha_x, 0.0, 1.0)
    rem_grid = np.interp(progress, s_roll, remaining)
    turn_grid = np.interp(progress, s_roll, turn)
    mask: NDArray[np.bool_] = (rem_grid <= free_length) & (turn_grid <= free_angle_deg)
    return mask


def assembly_policy(
    path: Sequence[RecordedEdge],
    config: ExplorerConfig,
    *,
    samples: int = 200,
    free_length: float | None = None,
    free_angle_deg: float = 2.0,
    home: Sequence[Direction] = (),
) -> AssemblyPolicy:
    """Reverse a disassembly path (edges in disassembly order, start → target) into an assembly policy.

    Args:
        path: the greedy path's edges; the first leaves the start state, the last reaches the target.
        config: the explorer settings the edges were recorded with (their compliance).
        samples: size of each edge's phase grid (the ILC's grid).
        free_length: [m] final stretch of the last edge that is free space (default: 0.8 × the
            explorer's ``approach_distance``, see :func:`free_space_mask`), tracked stiffly.
        free_angle_deg: the rotational counterpart of ``free_length``.
        home: the admissible directions of the start state (:attr:`AssemblyPolicy.home`).

    Raises:
        InputError: an empty path, a path that does not end at the target, or edges that do not chain;
            ``samples`` not an integer from 2 to :data:`~takeapart.assembly.ilc.MAX_SAMPLES`;
            ``free_length`` or ``free_angle_deg`` not a finite number ≥ 0.
    """
    whole = isinstance(samples, int | np.integer) and not isinstance(samples, bool)
    if not (whole and 2 <= samples <= MAX_SAMPLES):
        raise InputError(f"samples = {samples!r}: expected an integer from 2 to {MAX_SAMPLES}")
    for name, value in (("free_length", free_length), ("free_angle_deg", free_angle_deg)):
        # a negative or NaN one left the approach compliant, silently (no grid point passes the test)
        if value is not None and not (is_real(value) and math.isfinite(value) and value >= 0.0):
            raise InputError(f"{name} = {value!r}: expected a finite number ≥ 0")
    if not path:
        raise InputError("assembly policy: the disassembly path is empty (was the skill ever learned?)")
    if path[-1].arrival_kind is not StateKind.TARGET:
        raise InputError(
            f"assembly policy: the disassembly path ends in a {path[-1].arrival_kind.value} state, "
            "not the target: the skill has not learned to disassemble"
        )
    if path[0].origin_kind is not StateKind.START:
        raise InputError("assembly policy: the disassembly path does not begin at the start state")
    for i, (a, b) in enumerate(itertools.pairwise(path)):
        dp, angle = a.arrival.distance(b.origin)
        if dp > config.place_tolerance or angle > config.place_tolerance_deg:
            raise InputError(
                f"assembly policy: edge {i} ends {dp * 1e3:.1f} mm and {angle:.1f}° from where edge "
                f"{i + 1} begins (place tolerance {config.place_tolerance * 1e3:.1f} mm, "
                f"{config.place_tolerance_deg:g}°): the edges do not form one path"
            )
    progress = progress_grid(samples)
    edges = []
    for i, edge in enumerate(path):
        x = np.exp(-edge.dmp.alpha_x * progress)
        t_p = edge.signals["t_p"].signal(x)
        t_o = edge.signals["t_o"].signal(x)
        frames_p, frames_o, stiffness = edge_compliance(edge.search, config, t_p, t_o)
        if i == len(path) - 1:
            length = 0.8 * config.approach_distance if free_length is None else free_length
            free = free_space_mask(edge, progress, length, free_angle_deg)
            if free.any():
                _, _, stiff = edge_compliance(
                    edge.search, config, t_p[free], t_o[free], stiff_everywhere=True
                )
                stiffness[free] = stiff
        reference = -np.hstack([edge.signals["force"].signal(x), edge.signals["torque"].signal(x)])
        edges.append(
            AssemblyEdge(
                i,
                edge.dmp,
                edge.reverse_dmp,
                frames_p,
                frames_o,
                stiffness,
                reference,
                edge.origin,
                edge.arrival,
            )
        )
    return AssemblyPolicy(
        tuple(reversed(edges)),
        path[-1].arrival,
        path[0].origin,
        tuple(path[0].search),
        config,
        tuple(tuple(float(x) for x in d) for d in home),
    )
