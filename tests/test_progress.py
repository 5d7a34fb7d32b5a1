"""Progress on stderr: plain lines where stderr is not a terminal (a log, CI), at most one per tenth."""

from __future__ import annotations

import re

import pytest

from takeapart.progress import Progress

LINE = re.compile(r"^learn: (\d+)/(\d+) roll-outs \((\d+) %\), \d+ s(: .*)?$")


def lines(capsys: pytest.CaptureFixture[str]) -> list[str]:
    return capsys.readouterr().err.splitlines()


def test_lines_at_each_tenth_and_at_the_end(capsys: pytest.CaptureFixture[str]) -> None:
    with Progress(25, "learn", "roll-out") as bar:
        for i in range(25):
            bar.set_postfix_str(f"{i} actions")
            bar.update(1)
    out = lines(capsys)
    assert len(out) == 10
    counts = []
    for line in out:
        m = LINE.match(line)
        assert m is not None, line
        counts.append(int(m.group(1)))
        assert int(m.group(3)) == 100 * int(m.group(1)) // 25
    assert counts == [3, 5, 8, 10, 13, 15, 18, 20, 23, 25]
    assert out[-1].endswith(": 24 actions")


def test_short_runs_report_every_unit_and_disabled_nothing(capsys: pytest.CaptureFixture[str]) -> None:
    bar = Progress(3, "learn", "roll-out")
    for _ in range(3):
        bar.update()
    bar.close()
    assert [LINE.match(x) is not None for x in lines(capsys)] == [True, True, True]
    quiet = Progress(3, "learn", "roll-out", enabled=False)
    quiet.update(3)
    quiet.close()
    assert lines(capsys) == []
