"""Figures of disassembly learning: Fig. 5 (bulb) and Fig. 4 (maze) of the paper, from
:class:`~takeapart.experiments.disassembly_learning.LearningResults`.

Each function returns a ``matplotlib.figure.Figure`` (no pyplot, no GUI backend); the caller saves it
through :func:`takeapart.io.figure_bytes` and :func:`takeapart.io.write_files_atomic`.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

from takeapart.experiments.disassembly_learning import LearningResults, RunResult
from takeapart.experiments.plots import KIND_COLOURS

__all__ = ["plot_learning_curve", "plot_state_graph"]


def plot_learning_curve(results: LearningResults) -> Any:
    """Fig. 5 bottom: mean ± std (shaded) over runs of the high-level actions per roll-out; a roll-out
    in which not every run reached the target is marked with how many did."""
    from matplotlib.figure import Figure

    actions = results.actions()
    episodes = np.arange(1, results.episodes + 1)
    mean, std = actions.mean(axis=0), actions.std(axis=0)
    fig = Figure(figsize=(6, 3.6), layout="constrained")
    ax = fig.subplots()
    ax.plot(episodes, mean, "o-", color="C0", label="mean over runs")
    ax.fill_between(
        episodes, np.maximum(mean - std, 0.0), mean + std, color="C0", alpha=0.25, lw=0, label="± 1 std"
    )
    # A roll-out that did not reach the target has no steps to it: its actions (the cap, or 0 for one
    # that stopped with nothing left to explore) are in the mean, so such roll-outs are marked, with
    # how many runs reached the target there.
    reached = np.array([r.reached for r in results.runs], dtype=bool).sum(axis=0)
    short = reached < len(results.runs)
    if short.any():
        ax.plot(
            episodes[short],
            mean[short],
            "o",
            mfc="white",
            mec="C3",
            zorder=3,
            label="not every run reached the target",
        )
        for e, m, n in zip(episodes[short], mean[short], reached[short], strict=True):
            ax.annotate(
                f"{n}/{len(results.runs)}",
                (e, m),
                xytext=(0, 6),
                textcoords="offset points",
                ha="center",
                fontsize="x-small",
                color="C3",
            )
    ax.set_xlabel("roll-out")
    ax.set_ylabel("high-level actions to the target")
    ax.set_xticks(episodes)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize="small")
    ok = sum(r.success for r in results.runs)
    runs = len(results.runs)
    ax.set_title(
        f"{results.task} ({results.world}): {runs} run{'s' if runs != 1 else ''}, "
        f"{ok} disassembled in the last roll-out",
        fontsize="medium",
    )
    return fig


def _instance_of(obj: object, module: str, name: str) -> bool:
    """Whether ``obj`` is a ``module.name``, without importing ``module``."""
    loaded = sys.modules.get(module)
    return loaded is not None and isinstance(obj, getattr(loaded, name))


def _draw_bulb_slot(ax: Any, slot: Any) -> None:
    """The casing gap unrolled into (rotation [deg], z [mm]) (Fig. 5 top)."""
    poly = np.array(slot.outline, dtype=np.float64)
    ax.fill(poly[:, 0], 1e3 * poly[:, 1], color="#e8e8e8", zorder=0, label="casing gap")
    ax.plot(np.r_[poly[:, 0], poly[:1, 0]], 1e3 * np.r_[poly[:, 1], poly[:1, 1]], color="0.5", lw=0.8)
    ax.axhline(1e3 * slot.casing_top, color="0.5", ls=":", lw=0.8)


def _draw_maze_map(ax: Any, maze: Any) -> None:
    """The maze's corridors in (x, y) [mm] of the object frame (Fig. 4)."""
    from matplotlib.patches import Rectangle

    rows, cols = maze.layout.shape
    size = 1e3 * maze.cell_size
    for r in range(rows):
        for c in range(cols):
            if not maze.layout.is_open((r, c)):
                x, y = 1e3 * maze.cell_center((r, c))[:2]
                ax.add_patch(Rectangle((x - size / 2, y - size / 2), size, size, color="0.35", zorder=0))
    ax.set_xlim(-0.5 * size, (cols + 0.5) * size)
    ax.set_ylim(-0.5 * size, (rows + 0.5) * size)


_POINT_MASS_AXES = {"x": 0, "y": 1, "z": 2, "rz": 3}
"""The point mass's coordinates (x, y, z, r·θ_z) by DOF: it has no rx, ry."""


def _draw_boxes(ax: Any, geometry: Any, plane: Any) -> None:
    """The point-mass free space in the picture's plane, cut to the finite part around the constraint
    (nothing for a plane of a DOF the point mass does not have)."""
    from matplotlib.patches import Rectangle

    if plane.u not in _POINT_MASS_AXES or plane.v not in _POINT_MASS_AXES:
        return
    lower, upper = geometry.bounds()
    start = np.array([*geometry.start_position, geometry.radius * geometry.start_angle], dtype=np.float64)
    cols = (_POINT_MASS_AXES[plane.u], _POINT_MASS_AXES[plane.v])
    # mm, or degrees of the arc length at the radius; from the start on a relative plane
    scale = [np.degrees(1.0) / geometry.radius if c == 3 else 1e3 for c in cols]
    origin = [start[c] if plane.relative else 0.0 for c in cols]
    lo = np.column_stack([(lower[:, c] - o) * f for c, o, f in zip(cols, origin, scale, strict=True)])
    hi = np.column_stack([(upper[:, c] - o) * f for c, o, f in zip(cols, origin, scale, strict=True)])
    finite = np.concatenate([lo, hi])
    finite = np.where(np.isfinite(finite), finite, np.nan)
    low, high = np.nanmin(finite, axis=0), np.nanmax(finite, axis=0)
    margin = 0.2 * (high - low) + 1.0
    low, high = low - margin, high + margin
    # An unbounded box is cut far outside this view, not at its edge: the view grows later to keep
    # every state in it (the target lies up in the open half-space), and the free space must go on there.
    far = 100.0 * (high - low)
    for a, b in zip(np.clip(lo, low - far, high + far), np.clip(hi, low - far, high + far), strict=True):
        ax.add_patch(Rectangle((a[0], a[1]), b[0] - a[0], b[1] - a[1], color="#e8e8e8", zorder=0, lw=0))
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])


def plot_state_graph(results: LearningResults, run: int = 0) -> Any:
    """Fig. 5 top / Fig. 4: the states and edges one run discovered, over the free space projected into
    the searched plane; states coloured by kind and numbered in discovery order (1 = the start)."""
    from matplotlib.figure import Figure

    from takeapart.scenes import Plane, scene_kind

    r: RunResult = results.runs[run]
    plane = scene_kind(results.scene).plane
    fig = Figure(figsize=(6.5, 4.8), layout="constrained")
    ax = fig.subplots()
    fs = results.free_space
    # The bundled scenes' free spaces, by type, each in its own plane; a scene's own is not drawn. (Their
    # MuJoCo modules are not imported for it: if one is not loaded, no free space is of its type.)
    if _instance_of(fs, "takeapart.worlds.sim.bulb_scene", "BulbSlot"):
        if plane == Plane("rz", "z", relative=True):
            _draw_bulb_slot(ax, fs)
    elif _instance_of(fs, "takeapart.worlds.sim.maze_scene", "MazeMap"):
        if plane == Plane("x", "y"):
            _draw_maze_map(ax, fs)
    elif _instance_of(fs, "takeapart.worlds.pointmass", "ConstraintGeometry"):
        _draw_boxes(ax, fs, plane)
    for _, _, pts in r.edges:
        ax.plot(pts[:, 0], pts[:, 1], color="C0", lw=1.2, zorder=2)
        if len(pts) > 2:
            mid = len(pts) // 2
            ax.annotate(
                "",
                xy=pts[min(mid + 1, len(pts) - 1)],
                xytext=pts[mid],
                arrowprops={"arrowstyle": "->", "color": "C0"},
                zorder=2,
            )
    seen: set[str] = set()
    for sid, kind, (u, v) in r.states:
        label = kind if kind not in seen else None
        seen.add(kind)
        ax.scatter([u], [v], s=160, color=KIND_COLOURS.get(kind, "w"), edgecolors="k", zorder=3, label=label)
        ax.annotate(str(sid + 1), (u, v), ha="center", va="center", fontsize=8, zorder=4)
    if r.states:  # keep every state in view (the maze's target lies just outside its drawn ring)
        us = [u for _, _, (u, _v) in r.states]
        vs = [v for _, _, (_u, v) in r.states]
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        pad = 0.04 * max(x1 - x0, y1 - y0)
        ax.set_xlim(min(x0, min(us) - pad), max(x1, max(us) + pad))
        ax.set_ylim(min(y0, min(vs) - pad), max(y1, max(vs) + pad))
    xlabel, ylabel = plane.labels()
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if plane.equal_aspect:
        ax.set_aspect("equal")
    ax.legend(fontsize="small", loc="best")
    ax.set_title(
        f"{results.task} run {run}: {r.n_states} states, greedy path {r.greedy_path_length} steps",
        fontsize="medium",
    )
    return fig
