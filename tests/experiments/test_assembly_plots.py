"""What ``exceptions.png`` and ``forces.png`` draw, checked on summaries written by hand (no robot)."""

from __future__ import annotations

from typing import Any

import pytest

from takeapart.experiments.assembly_plots import plot_exceptions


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
