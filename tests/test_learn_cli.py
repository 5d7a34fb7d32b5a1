"""``takeapart learn``: end to end in a subprocess (small budgets), its files and its errors."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from interrupts import interruptible
from takeapart.experiments.disassembly_learning import plane_coordinates
from takeapart.learning.protocol import StateKind
from takeapart.skill import load_skill


def _learn(*args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-m", "takeapart.cli", "learn", *args],
        capture_output=True,
        text=True,
        check=False,
        env=env,
        timeout=600,
    )


def _check_outputs(out: Path, runs: int, episodes: int) -> dict:
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == runs
    assert summary["episodes"] == episodes
    assert len(summary["actions_mean"]) == episodes
    assert len(summary["success"]) == runs
    for name in ("learning.png", "graph.png", "skill.json"):
        assert (out / name).stat().st_size > 1000
    skill = load_skill(out / "skill.json")
    assert skill.task == "bulb"
    return summary


def test_learn_bulb_on_the_point_mass(tmp_path: Path) -> None:
    proc = _learn(
        "bulb",
        "--world",
        "pointmass",
        "--runs",
        "2",
        "--episodes",
        "2",
        "--jobs",
        "2",
        "--out",
        str(tmp_path),
    )
    assert proc.returncode == 0, proc.stderr
    summary = _check_outputs(tmp_path, 2, 2)
    assert summary["success"] == [True, True]
    assert "disassembled in the last roll-out: 2/2" in proc.stdout
    assert (summary["robot_resets"], summary["retraced_returns"]) == ([2, 2], [0, 0])
    assert "returns to the start" not in proc.stdout


def test_learn_with_returns_along_the_path_resets_the_robot_once(tmp_path: Path) -> None:
    task = tmp_path / "bulb_retrace.toml"
    task.write_text('[task]\nscene = "bulb"\nsearch = ["z", "rz"]\n[explorer]\nretrace_to_start = true\n')
    out = tmp_path / "out"
    proc = _learn(str(task), "--world", "pointmass", "--episodes", "3", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] == [True]
    assert (summary["robot_resets"], summary["retraced_returns"]) == ([1], [2])
    assert "returns to the start along the path: 2; robot resets: 1 (1 to begin the runs)" in proc.stdout
    # resumed, such a run begins with a reset (it has no path to go back along), and says so
    resumed = ("--resume", str(out), "--episodes", "1", "--out", str(out))
    proc = _learn(str(task), "--world", "pointmass", *resumed)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("note: with [explorer] retrace_to_start the run went back along its path")
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["robot_resets"], summary["retraced_returns"], summary["episodes"]) == ([2], [2], 4)


def test_learn_keeps_a_tasks_assembly_tables_in_the_skill(tmp_path: Path) -> None:
    """A task's [assembly] and [ilc] are the assembly's: learn validates them, keeps the keys given in
    the skill (not the defaults of the others), and says where they take effect (not a silent drop)."""
    from takeapart.skill import load_skill

    task = tmp_path / "tuned.toml"
    task.write_text(
        "[task]\nforce_limit = 30.0\n[ilc]\nmax_rotation_deg = 8.0\n[assembly]\nangle_tolerance_deg = 6.0\n"
    )
    out = tmp_path / "out"
    proc = _learn(str(task), "--world", "pointmass", "--episodes", "1", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == (
        f"note: [assembly] and [ilc] of {task} are the assembly's; the skill keeps them for "
        f"'takeapart assemble {out}'"
    )
    skill = load_skill(out)
    assert skill.assembly_config == {"angle_tolerance_deg": 6.0}  # the limit stays in learning
    assert skill.ilc_config == {"max_rotation_deg": 8.0}
    assert skill.learning["force_limit"] == 30.0
    plain = _learn("bulb", "--world", "pointmass", "--episodes", "1", "--out", str(tmp_path / "plain"))
    assert "note:" not in plain.stdout
    assert (load_skill(tmp_path / "plain").assembly_config, load_skill(tmp_path / "plain").ilc_config) == (
        {},
        {},
    )


PANDA_RUN = ("bulb", "--runs", "1", "--episodes", "2", "--seed", "3")
"""The paper's bulb (Fig. 5) on the MuJoCo Panda, one run of two roll-outs (about 10 s)."""


@pytest.fixture(scope="module")
def panda_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("panda_run")
    proc = _learn(*PANDA_RUN, "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    return out


def test_learn_bulb_on_the_simulated_panda(panda_run: Path) -> None:
    tmp_path = panda_run
    summary = _check_outputs(tmp_path, 1, 2)
    assert summary["success"] == [True]
    assert summary["greedy_path_length"] == [2]
    assert summary["peak_force_N"][0] < 40.0
    # The decision state, which the assembly retraces, lies within 1° of the exit channel's centre line
    # (the lock angle, 30°; the channel's play is ±1.52°). The bundled task probes the junction from the
    # middle of the channel: this seed's state at 30.45° (29.51° with the fixed approach, which put
    # another seed's at 28.65°, docs/assembly.md).
    skill = load_skill(tmp_path / "skill.json")
    start = skill.graph.states[0]
    (decision,) = [s for s in skill.graph.states if s.kind is StateKind.DECISION]
    angle, _ = plane_coordinates("bulb", decision.place, start.place)
    assert abs(angle - skill.scene_params["lock_angle_deg"]) < 1.0


def test_a_filmed_run_is_the_same_run_with_its_film(panda_run: Path, tmp_path: Path) -> None:
    """--film renders run 0's roll-outs between steps: the skill is byte for byte the unfilmed one's."""
    from PIL import Image

    proc = _learn(*PANDA_RUN, "--film", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "skill.json").read_bytes() == (panda_run / "skill.json").read_bytes()
    summary = json.loads((tmp_path / "summary.json").read_text())
    plain = json.loads((panda_run / "summary.json").read_text())
    film = {"file": "rollouts.gif", "run": 0, "speed": 20.0, "roll_out_speeds": [20.0, 20.0]}
    assert summary.pop("film") == film
    del summary["wall_time_s"], plain["wall_time_s"]
    assert summary == plain
    assert "film" not in json.loads((panda_run / "summary.json").read_text())
    with Image.open(tmp_path / "rollouts.gif") as im:
        # one picture a simulated second (the run lasts tens of seconds), shown 50 ms each
        assert (im.format, im.size, im.info["duration"], im.info["loop"]) == ("GIF", (320, 240), 50, 0)
        assert abs(im.n_frames - 2 - plain["sim_time_s"][0]) <= 2  # and the end of each roll-out
    assert "rollouts.gif: run 0's roll-outs at 20x the robot's speed" in proc.stdout
    # results without a film into the same folder take the old film away: it showed another run
    proc = _learn("bulb", "--world", "pointmass", "--episodes", "1", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert not (tmp_path / "rollouts.gif").exists()


def test_a_run_resumed_from_its_skill_is_the_run_gone_on(panda_run: Path, tmp_path: Path) -> None:
    """One roll-out, then --resume for one more: the skill and summary of the two-roll-out run."""
    first, second = tmp_path / "first", tmp_path / "second"
    proc = _learn("bulb", "--runs", "1", "--episodes", "1", "--seed", "3", "--out", str(first))
    assert proc.returncode == 0, proc.stderr
    proc = _learn("bulb", "--resume", str(first), "--episodes", "1", "--out", str(second))
    assert proc.returncode == 0, proc.stderr
    assert "1 run x 2 roll-outs, seed 3, went on after roll-out 1" in proc.stdout
    assert (second / "skill.json").read_bytes() == (panda_run / "skill.json").read_bytes()
    summary = json.loads((second / "summary.json").read_text())
    plain = json.loads((panda_run / "summary.json").read_text())
    assert summary.pop("resumed_after") == 1
    del summary["wall_time_s"], plain["wall_time_s"]
    assert summary == plain
    # (going on in place, into the skill's own folder: the interrupt test below)
    refusals = {
        "--runs": "--runs 2: --resume goes on with the skill's one run; expected --runs 1",
        "--seed": "--seed 4: --resume goes on with the skill's random streams (seed 3); leave --seed out",
        "--world": "--world pointmass: the skill was learned in world 'sim'; expected --world sim",
    }
    for flag, value in (("--runs", "2"), ("--seed", "4"), ("--world", "pointmass")):
        proc = _learn("bulb", "--resume", str(first), flag, value, "--out", str(tmp_path / "refused"))
        assert proc.returncode == 2
        assert proc.stderr.strip() == f"takeapart learn: error: {refusals[flag]}"
    assert not (tmp_path / "refused").exists()


def test_a_film_is_refused_off_the_simulated_panda(tmp_path: Path) -> None:
    proc = _learn("bulb", "--world", "pointmass", "--film", "--out", str(tmp_path))
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        "takeapart learn: error: --film: the film is made on the simulated Panda; expected --world sim, "
        "not pointmass"
    )
    assert not (tmp_path / "summary.json").exists()


def test_errors_are_one_line(tmp_path: Path) -> None:
    proc = _learn("no-such-task", "--out", str(tmp_path))
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert "no-such-task" in proc.stderr
    proc = _learn("bulb", "--runs", "0", "--world", "pointmass", "--out", str(tmp_path))
    assert proc.returncode == 2
    assert "--runs" in proc.stderr


def _wait_for_workers(proc: subprocess.Popen[str], timeout: float = 120.0) -> None:
    """Wait until ``proc`` has its worker processes (joblib's two workers, or the process has ended)."""
    import time

    import psutil

    parent = psutil.Process(proc.pid)
    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        try:
            if len(parent.children(recursive=True)) >= 2:
                return
        except psutil.NoSuchProcess:
            return
        time.sleep(0.05)
    assert proc.poll() is not None, f"no worker processes within {timeout:g} s"


def test_an_interrupted_parallel_run_says_so_in_one_line_and_leaves_the_last_results(tmp_path: Path) -> None:
    """Ctrl-C (SIGINT to the command) while runs go on in worker processes: exit status 130, the one
    line "interrupted" (no traceback of the process pool), the workers stopped, and the results of the
    run before untouched. Without psutil, joblib could not stop its workers: about one interrupt in
    five printed its tracebacks, and one hung."""
    import signal
    import time

    out = tmp_path / "out"
    first = _learn("bulb", "--world", "pointmass", "--episodes", "1", "--out", str(out))
    assert first.returncode == 0, first.stderr
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    command = [sys.executable, "-m", "takeapart.cli", "learn", "bulb", "--world", "pointmass", "--runs", "2"]
    interrupted = 0
    for delay in (0.0, 1.5):  # as the workers start, and while they step
        proc = interruptible(
            [*command, "--jobs", "2", "--episodes", "3", "--out", str(out)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env={**os.environ, "MPLBACKEND": "Agg"},
        )
        # Counted from the workers' start, not the command's: on a loaded machine the libraries' import
        # took more than a fixed second, and the interrupt came before any worker existed.
        _wait_for_workers(proc)
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=120)  # no hang
        if proc.returncode == 0:  # the machine was fast enough to finish first: nothing to check
            continue
        assert proc.returncode == 130, stderr
        lines = [line for line in stderr.splitlines() if not line.startswith("learn bulb: ")]
        assert lines == ["takeapart learn: interrupted"]
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before
        interrupted += 1
    assert interrupted  # two runs of 3 roll-outs take ~9 s here: the interrupts come well before


def test_an_interrupted_single_run_keeps_its_finished_roll_outs_and_goes_on_from_them(tmp_path: Path) -> None:
    """Ctrl-C during one run: the results of the roll-outs it finished, status 130 and one line giving
    the command that goes on; --resume then goes on from them."""
    import signal

    out = tmp_path / "out"
    command = [sys.executable, "-m", "takeapart.cli", "learn", "bulb", "--world", "pointmass"]
    proc = interruptible(
        [*command, "--episodes", "10", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert proc.stderr is not None
    seen = []
    for line in proc.stderr:  # in a pipe, a progress line per tenth of the work: one per roll-out here
        seen.append(line.rstrip("\n"))
        if line.startswith("learn bulb: 1/10 roll-outs"):
            proc.send_signal(signal.SIGINT)  # during roll-out 2 (or a later one, on a slow signal)
            break
    _, rest = proc.communicate(timeout=120)
    assert proc.returncode == 130, "\n".join([*seen, rest])
    lines = [line for line in rest.splitlines() if not line.startswith("learn bulb: ")]
    summary = json.loads((out / "summary.json").read_text())
    kept = summary["episodes"]
    assert summary["interrupted_during"] == kept + 1
    assert lines == [
        f"takeapart learn: interrupted during roll-out {kept + 1}; wrote the results of roll-outs "
        f"1-{kept} (go on with 'takeapart learn bulb --world pointmass --resume {out} --episodes "
        f"{10 - kept} --out {out}')"  # the roll-outs left of the 10 asked for, into the same folder
    ]
    assert kept >= 1
    assert len(load_skill(out).run.roll_outs) == kept  # the skill of a run of that many (byte for byte:
    # tests/experiments/test_resume.py, where the interrupt comes at a set roll-out)
    resumed = ("--resume", str(out), "--episodes", "1", "--out", str(out))
    gone_on = _learn("bulb", "--world", "pointmass", *resumed)
    assert gone_on.returncode == 0, gone_on.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["episodes"], summary["resumed_after"]) == (kept + 1, kept)
    assert "interrupted_during" not in summary


def test_a_skill_whose_greedy_policy_does_not_get_out_yet_is_pointed_out(tmp_path: Path) -> None:
    # One roll-out of the maze reaches the exit (success) but leaves ways at 0 beside the way out: the
    # greedy policy is undetermined and assemble refuses the skill; the table alone showed "-1". (Seed
    # 1 did so until the point mass pulsed for its own 0.15 s, not the maze task's 0.6 s; seed 0 now.)
    out = tmp_path / "out"
    proc = _learn("maze", "--world", "pointmass", "--episodes", "1", "--seed", "0", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] == [True]
    assert summary["greedy_path_length"] == [-1]
    assert (
        f"note: run 0's greedy policy does not reach the target yet, so 'takeapart assemble {out}' would "
        "refuse its skill; use more --episodes"
    ) in proc.stdout.splitlines()


def test_a_run_that_learns_nothing_says_which_skill_it_replaced(tmp_path: Path) -> None:
    """Results go where --out says, but a skill that disassembled is not replaced by one that does not
    without a word."""
    out = tmp_path / "out"
    good = _learn("bulb", "--world", "pointmass", "--episodes", "1", "--out", str(out))
    assert good.returncode == 0, good.stderr
    assert load_skill(out).greedy_path
    stuck = tmp_path / "stuck.toml"  # a search that cannot free the bulb
    stuck.write_text('[task]\nscene = "bulb"\nsearch = ["x"]\n')
    proc = _learn(str(stuck), "--world", "pointmass", "--episodes", "1", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert (
        f"note: {out / 'skill.json'} held a skill of task 'bulb' that disassembled; this run's, which does "
        "not, replaced it (learn into another --out to keep a skill)"
    ) in proc.stdout.splitlines()
    again = _learn(str(stuck), "--world", "pointmass", "--episodes", "1", "--out", str(out))
    assert "held a skill" not in again.stdout  # the skill it replaced did not disassemble either


def test_the_table_s_headings_end_where_their_columns_do(capsys: pytest.CaptureFixture[str]) -> None:
    """Each right-aligned column of the printed table ends under the end of its heading ("wall s" stood
    one character beyond its numbers)."""
    from takeapart.commands.learn import _print_table

    summary = {
        "task": "bulb",
        "world": "pointmass",
        "runs": 1,
        "episodes": 2,
        "seed": 0,
        "state_kinds": [{"start": 1, "decision": 1, "penalty": 0, "target": 1}],
        "states": [3],
        "success": [True],
        "greedy_path_length": [2],
        "greedy_optimal_after": [1],
        "peak_force_N": [21.3],
        "sim_time_s": [201.2],
        "wall_time_s": [1234.5],
        "actions_mean": [3.0, 2.0],
        "retraced_returns": [0],
        "robot_resets": [2],
        "statements": [""],
    }
    _print_table(summary, Path("out"))
    header, row = capsys.readouterr().out.splitlines()[1:3]
    for heading, value in (("greedy", "2"), ("peak N", "21.3"), ("sim s", "201.2"), ("wall s", "1234.5")):
        assert header.index(heading) + len(heading) == row.index(value) + len(value), heading
    assert len(header) == len(row)
