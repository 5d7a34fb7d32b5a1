"""What ``exceptions.png`` and ``forces.png`` draw, checked on summaries written by hand (no robot)."""

from __future__ import annotations

from typing import Any

import pytest

from takeapart.experiments.assembly_ilc import AssemblyRun
from takeapart.experiments.assembly_plots import plot_assembly_forces, plot_exceptions


def _event(kind: str, time: float) -> dict[str, Any]:
    return {"kind": kind, "time_s": time, "edge": 0, "phase": 0.5, "force_N": 45.0}


def _one_trial(events: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "force_traces": [[[0.0, 1.0], [1.0, 45.0], [3.0, 45.0]]],
        "force_limit_N": 40.0,
        "force_trace_period_s": 0.02,
        "disturbances": [None],
        "success": [False],
        "events": [events],
    }


@pytest.mark.parametrize("end", ["retry", "timeout", "giveup"])
def test_the_time_spent_backing_off_is_shaded_whatever_ends_it(end: str) -> None:
    """A back-off still at the safety limit when its time is up backs off on until the edge times out
    (or gives up on a broken sensor): that time is spent backing off too, as after one that retries."""
    ax = plot_exceptions(_one_trial([_event("backoff", 1.0), _event(end, 3.0)])).axes[0]
    spans = [p.get_x() for p in ax.patches], [p.get_x() + p.get_width() for p in ax.patches]
    assert spans == ([1.0], [3.0])


def _cycles_summary(rms: list[float], prior: int) -> dict[str, Any]:
    """What ``forces.png`` and the table read of a run whose skill stored ``prior`` ILC cycles."""
    flat = [[0.0] * 6, [0.0] * 6]
    return {
        "path_progress": [0.25, 0.75],
        "reference_wrench": flat,
        "disassembly_force_mean": flat,
        "assembly_force_mean_before_ilc": flat,
        "assembly_force_mean_after_ilc": flat,
        "ilc_rms_force_error_N": rms,
        "ilc_prior_cycles": prior,
        "trials": 0,
        "success": [],
        "peak_force_N": [],
        "slowdowns": [],
        "backoffs": [],
        "recognised_home": [],
        "end_error": [],
        "true_error": [],
        "ilc_cycle_backoffs": [0] * len(rms),
        "ilc_cycle_recognised_home": [""] * len(rms),
        "ilc_cycle_end_error": [None] * len(rms),
        "ilc_cycle_true_error": [None] * len(rms),
        "perturbations": {"push_N": 0.0},
        "force_limit_N": 40.0,
    }


def _table(summary: dict[str, Any]) -> str:
    return AssemblyRun(summary, "out", None).table()  # type: ignore[arg-type]  # the table reads the summary


def _forces_labels(summary: dict[str, Any]) -> tuple[list[str], str]:
    figure = plot_assembly_forces(summary)
    legend = figure.axes[0].get_legend()
    assert legend is not None
    return [t.get_text() for t in legend.get_texts()], figure.axes[2].get_xlabel()


def test_without_a_stored_correction_cycle_0_is_before_ilc() -> None:
    names, xlabel = _forces_labels(_cycles_summary([1.75, 1.41], prior=0))
    assert "−assembly before ILC" in names
    assert xlabel == "ILC cycle (0 = before ILC)"
    assert "ILC RMS force error, cycles 0 → 1  " in _table(_cycles_summary([1.75, 1.41], prior=0))
    assert "RMS force error, no ILC  " in _table(_cycles_summary([1.75], prior=0))


def test_a_continued_ilc_does_not_call_its_cycle_0_before_ilc() -> None:
    """A skill written by ``assemble`` stores its correction; assembling it again starts from that: cycle
    0 then ran with the correction of the stored cycles (1.30 N on the point-mass skill, against 1.75 N
    before any ILC), and neither the figure nor the table may call it "before ILC" or "no ILC"."""
    names, xlabel = _forces_labels(_cycles_summary([1.30, 1.25], prior=2))
    assert not any("before ILC" in name for name in names)
    assert "−assembly, cycle 0 (stored correction of 2 cycles)" in names
    assert "before ILC" not in xlabel
    assert "stored correction of 2 cycles" in xlabel
    again = _table(_cycles_summary([1.30, 1.25], prior=2))
    assert "cycles 0 → 1 (cycle 0: the stored correction of 2)" in again
    stored = _table(_cycles_summary([1.30], prior=2))
    assert "no ILC" not in stored
    assert "RMS force error, the stored correction of 2 cycles  1.30 N" in stored


def test_where_ilc_worked_the_solid_lines_lie_on_the_dotted_ones() -> None:
    """``forces.png`` draws the recorded disassembly wrench (dotted) and the assemblies sign-flipped
    (solid: after ILC; dashed: before), each wrench column in its own colour on its own axes: an
    assembly that met the reference exactly lies on the dotted line. (The curves' data was not checked:
    every summary here was flat zeros.)"""
    u = [0.25, 0.75, 1.25, 1.75]
    reference = [[1.0 + i + j for j in range(6)] for i in range(4)]  # what assembly should measure
    recorded = [[-v for v in row] for row in reference]  # the disassembly wrench: minus it
    before = [[2.0 * v for v in row] for row in reference]
    summary = {
        **_cycles_summary([1.0, 0.0], prior=0),
        "path_progress": u,
        "reference_wrench": reference,
        "disassembly_force_mean": recorded,
        "assembly_force_mean_before_ilc": before,
        "assembly_force_mean_after_ilc": reference,
    }
    figure = plot_assembly_forces(summary)
    for row, ax in enumerate(figure.axes[:2]):
        lines = {}
        for line in ax.get_lines():
            if list(line.get_xdata()) == u:
                lines.setdefault(line.get_linestyle(), []).append(list(line.get_ydata()))
        for j in range(3):
            k = 3 * row + j
            assert lines[":"][j] == [r[k] for r in recorded]  # learned disassembly
            assert lines["-"][j] == lines[":"][j]  # after ILC, sign-flipped: on it
            assert lines["--"][j] == [-r[k] for r in before]
            assert lines["-."][j] == [r[k] for r in recorded]  # the replays, as measured
