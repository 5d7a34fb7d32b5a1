"""Pictures of the assembly experiment (paper Fig. 6). Draws from ``summary.json``-shaped data.

Each function returns a ``matplotlib.figure.Figure`` (no pyplot, no GUI backend); the caller saves it."""

from __future__ import annotations

from collections.abc import Mapping
from itertools import pairwise
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.figure import Figure

_COLOURS = ("tab:red", "tab:green", "tab:blue")


def plot_assembly_forces(summary: Mapping[str, Any], *, title: str = "") -> Figure:
    """``forces.png``: the mean wrench on the disassembly path (edge e covers [e, e+1), from the
    assembled state out), plus the RMS force error per ILC cycle.

    Four curves per axis: the disassembly wrench recorded while learning (dotted: the ILC's target),
    the assemblies after ILC (solid) and before it (faint dashed), and the disassembly replays of this
    experiment's trials (thin dash-dot). Assembly wrenches are drawn sign-flipped (the paper: they have
    the opposite sign), so that where ILC worked the solid lines lie on the dotted ones. On a displaced
    fixed part the replays differ from the recording: the offset presses the part the same way in
    both directions, which no sign flip matches; that is the error ILC removes.
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    u = np.asarray(summary["path_progress"], dtype=float)
    learned = -np.asarray(summary["reference_wrench"], dtype=float).reshape(-1, 6)
    replay = np.asarray(summary["disassembly_force_mean"], dtype=float).reshape(-1, 6)
    after = np.asarray(summary["assembly_force_mean_after_ilc"], dtype=float).reshape(-1, 6)
    before = np.asarray(summary["assembly_force_mean_before_ilc"], dtype=float).reshape(-1, 6)
    rms = np.asarray(summary["ilc_rms_force_error_N"], dtype=float)
    # a skill's stored correction, learned over `prior` cycles, is what this run's cycle 0 runs with
    prior = int(summary.get("ilc_prior_cycles", 0))
    first = f"−assembly, cycle 0 (stored correction of {prior} cycles)" if prior else "−assembly before ILC"
    fig = Figure(figsize=(11, 7.5), layout="constrained")
    grid = fig.add_gridspec(2, 3)
    axes = (fig.add_subplot(grid[0, :2]), fig.add_subplot(grid[1, :2]))
    labels = (("$F_x$", "$F_y$", "$F_z$"), ("$M_x$", "$M_y$", "$M_z$"))
    units = ("force [N]", "torque [N·m]")
    styles = (
        (learned, 1.0, ":", 1.8, 1.0, "disassembly, learned (ILC target)"),
        (replay, 1.0, "-.", 0.7, 0.6, "disassembly, replays"),
        (before, -1.0, "--", 0.8, 0.35, first),
        (after, -1.0, "-", 1.3, 1.0, "−assembly after ILC"),
    )
    for row, ax in enumerate(axes):
        for j, colour in enumerate(_COLOURS):
            k = 3 * row + j
            for data, sign, style, width, alpha, _ in styles:
                if data.size:
                    ax.plot(u, sign * data[:, k], style, color=colour, lw=width, alpha=alpha)
        ax.set_ylabel(units[row])
        ax.grid(alpha=0.3)
        edges = int(np.ceil(u.max())) if u.size else 0
        for e in range(1, edges):
            ax.axvline(e, color="0.6", lw=0.8)
        handles = [Line2D([], [], color=c, lw=1.5, label=labels[row][j]) for j, c in enumerate(_COLOURS)]
        handles += [
            Line2D([], [], color="k", ls=style, lw=width, alpha=alpha, label=name)
            for _, _, style, width, alpha, name in styles
        ]
        ax.legend(handles=handles, fontsize=7, ncol=2, loc="upper right")
    axes[1].set_xlabel("position on the disassembly path (edge index + phase progress)")
    axes[0].set_title("Mean wrench on the disassembly path (assembly sign-flipped)")
    ax_rms = fig.add_subplot(grid[:, 2])
    ax_rms.plot(np.arange(rms.size), rms, "o-", color="k")
    stored = f"ILC cycle of this run (0 = the stored correction of {prior} cycles)"
    ax_rms.set_xlabel(stored if prior else "ILC cycle (0 = before ILC)")
    ax_rms.set_ylabel("RMS force error vs. the learned disassembly, sign-flipped [N]")
    ax_rms.set_ylim(bottom=0)
    ax_rms.grid(alpha=0.3)
    ax_rms.set_title("ILC")
    if title:
        fig.suptitle(title)
    return fig


_EVENT_STYLE = {
    "slowdown": ("v", "tab:orange", "slow-down"),
    "backoff": ("X", "tab:red", "back-off"),
    "retry": ("^", "tab:green", "retry"),
    "giveup": ("s", "k", "give-up"),
    "timeout": ("D", "k", "time-out"),
}
"""Marker, colour and legend name of each kind of exception event."""


def plot_exceptions(summary: Mapping[str, Any], *, title: str = "") -> Figure:
    """``exceptions.png``: the exception strategy at work, one panel per traced trial.

    Each panel is the contact force of the trial's assembly over time (``force_traces``: the largest
    of every ``force_trace_period_s``, so short peaks stay), the safety limit, and the events
    (slow-down, back-off, retry, give-up, time-out) where they happened, at the force measured then;
    shaded, a push (``disturbances``) and the time spent backing off. The title of a panel says
    whether that trial assembled.
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    traces = summary["force_traces"]
    n = max(1, len(traces))
    fig = Figure(figsize=(9, 1.2 + 1.5 * n), layout="constrained")
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    limit = float(summary["force_limit_N"])
    if not traces:
        axes[0].text(0.5, 0.5, "no assembly trials", ha="center", va="center", transform=axes[0].transAxes)
    for i, (ax, trace) in enumerate(zip(axes, traces, strict=False)):
        rows = np.asarray(trace, dtype=float).reshape(-1, 2)
        disturbance = summary["disturbances"][i]
        if disturbance:
            start = float(disturbance["start_s"])
            ax.axvspan(start, start + float(disturbance["duration_s"]), color="tab:blue", alpha=0.15, lw=0)
        events = summary["events"][i]
        # A back-off lasts until the next event: the retry, or the time-out or give-up that ends it (no
        # other event is logged while backing off).
        for back, end in pairwise(events):
            if back["kind"] == "backoff":
                ax.axvspan(back["time_s"], end["time_s"], color="tab:red", alpha=0.12, lw=0)
        ax.plot(rows[:, 0], rows[:, 1], color="0.25", lw=0.9)
        ax.axhline(limit, color="tab:red", ls="--", lw=0.8)
        for e in events:
            marker, colour, _ = _EVENT_STYLE.get(e["kind"], ("o", "tab:purple", e["kind"]))
            force = e["force_N"] if e["force_N"] is not None else limit  # None: no number was measured
            ax.plot(e["time_s"], force, marker, color=colour, ms=7, mec="k", mew=0.5)
        ok = summary["success"][i]
        ax.set_title(f"trial {i}: {'assembled' if ok else 'FAILED'}", fontsize=9, loc="left")
        ax.set_ylabel("|F| [N]")
        ax.set_ylim(bottom=0, top=max(limit * 1.15, float(rows[:, 1].max(initial=0.0)) * 1.1))
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time since the assembly began [s]")
    period_ms = 1e3 * float(summary["force_trace_period_s"])
    handles: list[Artist] = [
        Line2D([], [], color="0.25", lw=0.9, label=f"contact force (max per {period_ms:g} ms)"),
        Line2D([], [], color="tab:red", ls="--", lw=0.8, label=f"safety limit {limit:g} N"),
        Patch(color="tab:blue", alpha=0.15, lw=0, label="push (--perturb push)"),
        Patch(color="tab:red", alpha=0.12, lw=0, label="backing off"),
    ]
    handles += [
        Line2D([], [], ls="", marker=m, color=c, mec="k", mew=0.5, label=name)
        for m, c, name in _EVENT_STYLE.values()
    ]
    fig.legend(handles=handles, loc="outside upper right", ncol=4, fontsize=7)
    if title:
        fig.suptitle(title, x=0.02, ha="left", fontsize=10)
    return fig
