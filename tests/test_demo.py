"""End to end, at a small budget: ``takeapart demo`` learns, assembles and writes its report; the
``assemble`` command refuses what it cannot use with one line and exit status 2."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from interrupts import interruptible

ENV = {**os.environ, "MPLBACKEND": "Agg", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}


def takeapart(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "takeapart.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=ENV,
        timeout=900,
        check=False,
    )


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("demo") / "report"
    proc = takeapart(
        "demo",
        "--episodes",
        "2",
        "--trials",
        "1",
        "--ilc-cycles",
        "1",
        "--frames",
        "2",
        "--out",
        str(out),
        cwd=out.parent,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "assemblies" in proc.stdout
    return out


def test_demo_writes_a_report_with_its_figures(demo: Path) -> None:
    page = (demo / "index.html").read_text()
    images = (
        "learn/learning.png",
        "learn/graph.png",
        "assemble/forces.png",
        "assemble/exceptions.png",
        "frames/assembly_1.png",
    )
    for image in images:
        assert (demo / image).is_file(), image
        assert f'src="{image}"' in page
    summary = json.loads((demo / "summary.json").read_text())
    assert summary["learning"]["reached_target"][-1] is True
    assert summary["assembly"]["trials"] == 1
    assert summary["assembly"]["disassembly_success"] == [True]  # replayed, not handed over
    assert summary["assembly"]["success"] == [True]
    assert summary["assembly"]["ilc_cycle_success"] == [True, True]
    assert len(summary["assembly"]["ilc_rms_force_error_N"]) == 2
    # the rendered runs are checked, and the report says what they show
    assert summary["frames_show"]["disassembly"]["success"] is True
    assert summary["frames_show"]["assembly"]["success"] is True
    assert "Assembly (succeeded)" in page
    # each motion is animated too: every snapshot, 0.1 s of robot time apart, played at twice the speed
    # (the bulb's motions are short enough for all of their snapshots)
    from PIL import Image

    for motion in ("disassembly", "assembly"):
        gif = f"frames/{motion}.gif"
        assert summary["animations"][motion] == {"file": gif, "speed": 2.0}
        assert f'src="{gif}"' in page
        with Image.open(demo / gif) as im:
            assert im.format == "GIF"
            assert im.size == (320, 240)
            assert im.n_frames > 20  # a motion of the bulb lasts seconds
            assert im.info["duration"] == 50
            assert im.info["loop"] == 0
            first = np.asarray(im.convert("RGB"))
            im.seek(im.n_frames - 1)
            assert np.abs(first.astype(int) - np.asarray(im.convert("RGB"))).max() > 0  # it moves
    # and the learning is filmed: every roll-out, one picture a simulated second
    # (a roll-out a chapter, each ending with its last pose; two short roll-outs keep the first pace)
    paces = {"speed": 20.0, "roll_out_speeds": [20.0, 20.0]}
    assert summary["learning"]["film"] == {"file": "learn/rollouts.gif", **paces}
    learn_summary = json.loads((demo / "learn" / "summary.json").read_text())
    assert learn_summary["film"] == {"file": "rollouts.gif", "run": 0, **paces}
    assert 'src="learn/rollouts.gif"' in page
    assert "Every roll-out of the learning, at 20× the robot&#x27;s speed." in page
    with Image.open(demo / "learn" / "rollouts.gif") as im:
        assert abs(im.n_frames - 2 - summary["learning"]["sim_time_s"]) <= 2
    # the states read as on the terminal, not as JSON
    cell = page.split("<td>states found</td><td>", 1)[1].split("</td>", 1)[0]
    kinds = {f"{k} {n}" for k, n in summary["learning"]["state_kinds"].items() if n}
    assert set(cell.split(", ")) == kinds, cell
    skill = json.loads((demo / "assemble" / "skill.json").read_text())
    assert skill["skill"]["ilc"] is not None  # the correction is stored for the next run


def test_an_interrupted_demo_leaves_the_previous_report_whole(demo: Path, tmp_path: Path) -> None:
    """A demo interrupted while it assembles (its learning done) writes nothing into the report: every
    file of the previous one stays as it was, and no staging folder is left behind. (Before, learn/ and
    assemble/ held the new run beside the old summary and frames.)"""
    import shutil
    import signal
    import time

    report = tmp_path / "report"
    shutil.copytree(demo, report)
    before = {p.relative_to(report): p.read_bytes() for p in report.rglob("*") if p.is_file()}
    args = ["demo", "--episodes", "2", "--trials", "1", "--ilc-cycles", "1", "--frames", "2", "--seed", "1"]
    proc = interruptible(
        [sys.executable, "-m", "takeapart.cli", *args, "--out", str(report)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=tmp_path,
        env=ENV,
    )
    deadline = time.monotonic() + 600
    assert proc.stderr is not None
    for line in proc.stderr:  # the progress lines: interrupt once the assembly has begun
        if line.startswith("assemble:") or time.monotonic() > deadline:
            break
    proc.send_signal(signal.SIGINT)
    _, rest = proc.communicate(timeout=300)
    assert proc.returncode == 130, rest[-2000:]
    assert rest.strip().splitlines()[-1] == "takeapart demo: interrupted"
    after = {p.relative_to(report): p.read_bytes() for p in report.rglob("*") if p.is_file()}
    assert after == before
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]


def test_assemble_refuses_another_task_and_bad_arguments(demo: Path) -> None:
    learned = str(demo / "learn")
    cases = [
        (["assemble", learned, "--task", "maze"], "learned on task 'bulb'"),
        (["assemble", learned, "--offset", "1,2"], "--offset '1,2': expected four finite numbers"),
        (["assemble", learned, "--perturb", "wind=3"], "--perturb 'wind=3': expected NAME=VALUE"),
        (["assemble", learned, "--perturb", "friction=0.9:0.3"], "friction"),
        (["assemble", str(demo / "nothing")], "no such skill file"),
        (  # the casing 9 mm aside: the part can neither be taken out nor placed above it
            ["assemble", learned, "--offset", "0.009,0,0,0", "--trials", "0", "--ilc-cycles", "0"],
            "skill.json, the fixed part at offset [0.009, 0.0, 0.0, 0.0]: ILC cycle 0: cannot start an "
            "assembly: the disassembly replay failed",
        ),
    ]
    for args, message in cases:
        proc = takeapart(*args, cwd=demo)
        assert proc.returncode == 2, (args, proc.stderr)
        assert "Traceback" not in proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        assert message in proc.stderr, (message, proc.stderr)


def test_assemble_refuses_a_skill_that_never_learned(demo: Path, tmp_path: Path) -> None:
    from takeapart.skill import load_skill, save_skill

    skill = load_skill(demo / "learn")
    import dataclasses

    save_skill(dataclasses.replace(skill, greedy_path=None), tmp_path / "never.json")
    proc = takeapart("assemble", str(tmp_path / "never.json"), "--trials", "1", cwd=tmp_path)
    assert proc.returncode == 2
    assert "never learned" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_assemble_is_reproducible_from_its_seed(demo: Path, tmp_path: Path) -> None:
    """The same seed gives the same trials, filmed or not (--film renders trial 0's assembly between
    steps); another seed other trials; an unfilmed run takes an earlier film away."""
    from PIL import Image

    def summary(seed: int, name: str, *film: str) -> str:
        out = tmp_path / name
        args = ["assemble", str(demo / "learn"), "--trials", "1", "--ilc-cycles", "0", "--seed", str(seed)]
        args += ["--perturb", "grasp=0.0005", "casing_deg=1", "friction=0.3:0.9", "sensor=0.5", *film]
        proc = takeapart(*args, "--out", str(out), cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr[-2000:]
        # without ILC cycles the table gives the uncorrected run's error, and says that no ILC ran
        assert "RMS force error, no ILC" in proc.stdout, proc.stdout
        assert "ILC RMS" not in proc.stdout
        return (out / "summary.json").read_text()

    first = summary(5, "a")
    filmed = json.loads(summary(5, "b", "--film"))
    assert filmed.pop("film") == {"file": "assembly.gif", "trial": 0, "speed": 2.0}
    assert filmed == json.loads(first)
    assert (tmp_path / "b" / "skill.json").read_bytes() == (tmp_path / "a" / "skill.json").read_bytes()
    with Image.open(tmp_path / "b" / "assembly.gif") as im:
        assert (im.size, im.info["duration"]) == ((320, 240), 50)
        assert im.n_frames > 20  # seconds of assembly at 0.1 s a picture
    assert not (tmp_path / "a" / "assembly.gif").exists()
    assert summary(6, "b") != first
    assert not (tmp_path / "b" / "assembly.gif").exists()


# A T: the start at the west end, a junction under the exit, a dead end east of it (the bulb's graph).
T_MAZE = "###E###\n#S....#\n#######\n"


def test_demo_on_the_physical_maze_learns_and_puts_the_pin_back(tmp_path: Path, maze_task_on) -> None:
    """The physical maze end to end at a small budget: the bundled maze task on a T-shaped layout.

    The paper layout took 8 of the suite's 22 minutes on a slow machine; its edges (bends, the T
    beside the exit, the junctions) are tested one by one in ``tests/sim/test_maze_explorer.py``.
    """
    maze_task_on("t", T_MAZE)
    out = tmp_path / "report"
    args = ("--task", "t.toml", "--episodes", "4", "--trials", "1", "--ilc-cycles", "1", "--frames", "2")
    proc = takeapart("demo", *args, "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["task"] == "t"
    assert summary["assembly"]["scene"] == "maze"
    assert summary["learning"]["reached_target"][-1] is True
    assert summary["learning"]["greedy_path_length"] == 2  # start -> junction -> exit
    assert summary["assembly"]["disassembly_success"] == [True]  # replayed, not handed over
    assert summary["assembly"]["success"] == [True]
    assert summary["frames_show"]["assembly"]["success"] is True
    for image in ("learn/graph.png", "assemble/forces.png", "frames/assembly_1.png"):
        assert (out / image).is_file(), image


def test_demo_refuses_a_run_whose_greedy_policy_does_not_reach_the_target(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The last roll-out got out, but the greedy policy does not (as ``demo --episodes 1`` can end):
    the demo says so before it writes anything, instead of blaming the skill file it would write."""
    from types import SimpleNamespace

    from takeapart.errors import InputError
    from takeapart.experiments import demo as demo_module
    from takeapart.experiments import disassembly_learning

    run = SimpleNamespace(
        skill=SimpleNamespace(greedy_path=None), success=True, greedy_path_length=-1, statement=""
    )
    monkeypatch.setattr(disassembly_learning, "learn_task", lambda *a, **k: SimpleNamespace(runs=[run]))
    out = tmp_path / "report"
    with pytest.raises(InputError) as exc:
        demo_module.run_demo("bulb", out=out, episodes=1, progress=False)
    assert str(exc.value) == (
        "the disassembly of 'bulb' was not learned in 1 roll-out (the last one reached the target, "
        "but the greedy policy does not reach it); use more --episodes"
    )
    assert not out.exists()


def test_a_previous_runs_frames_are_removed_and_nothing_else(tmp_path: Path) -> None:
    from takeapart.experiments.demo import remove_stale_frames

    frames = tmp_path / "frames"
    frames.mkdir()
    names = ("disassembly_0.png", "disassembly_1.png", "assembly_0.png", "assembly_7.png", "mine.png")
    for name in (*names, "assembly.gif", "disassembly.gif", "mine.gif"):
        (frames / name).write_bytes(b"png")
    (frames / "notes.txt").write_text("keep")
    keep = [frames / "disassembly_0.png", tmp_path / "frames" / "assembly_0.png", frames / "disassembly.gif"]
    removed = remove_stale_frames(tmp_path, keep)
    assert [p.name for p in removed] == ["assembly.gif", "assembly_7.png", "disassembly_1.png"]
    assert sorted(p.name for p in frames.iterdir()) == [
        "assembly_0.png",
        "disassembly.gif",
        "disassembly_0.png",
        "mine.gif",
        "mine.png",
        "notes.txt",
    ]


def test_no_frames_folder_is_nothing_to_remove(tmp_path: Path) -> None:
    from takeapart.experiments.demo import remove_stale_frames

    assert remove_stale_frames(tmp_path, []) == []


def test_the_assembly_ends_are_measured_from_the_learned_and_the_true_assembled_pose(
    demo: Path, tmp_path: Path
) -> None:
    """Where an assembly ended is reported from the pose the robot learned (its own check) and from the
    truly assembled pose of the scene (its ground truth). With the casing turned 4° the part goes into
    the turned lock: near the true pose, and the turn away from the learned one."""
    s = json.loads((demo / "assemble" / "summary.json").read_text())
    assert len(s["ilc_cycle_end_error"]) == len(s["ilc_cycle_true_error"]) == 2
    assert len(s["end_error"]) == len(s["true_error"]) == 1
    out = tmp_path / "turned"
    args = ["assemble", str(demo / "learn"), "--trials", "0", "--ilc-cycles", "0", "--offset", "0,0,0,4"]
    proc = takeapart(*args, "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    (own,), (true,) = s["ilc_cycle_end_error"], s["ilc_cycle_true_error"]
    assert s["ilc_cycle_coverage"] == [1.0]
    # The learned pose lies within the pins' play in the groove (±1.52°) of the nominal lock, and the true
    # one 4° from that: the two errors together span the turn, give or take the play.
    assert true["angle_deg"] < 2.0
    assert own["angle_deg"] + true["angle_deg"] == pytest.approx(4.0, abs=1.4)
    assert true["position_mm"] < 0.5
    assert "end from the true pose (last ILC cycle)" in proc.stdout


def test_a_part_home_in_a_casing_turned_beyond_the_tolerance_is_recognised_by_probing(
    demo: Path, tmp_path: Path
) -> None:
    """The casing turned 5.75°: the pins lock home against the turned lock's end wall, more than the
    robot's 3° from the pose it learned; probed there, the bulb allows only the turn out, as the
    assembled state did, and the assembly counts (the ground truth agrees: within the pins' play of
    the true pose). Without the probe the pose check fails it."""
    args = ["assemble", str(demo / "learn"), "--trials", "0", "--ilc-cycles", "0", "--offset", "0,0,0,5.75"]
    proc = takeapart(*args, "--out", str(tmp_path / "probed"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads((tmp_path / "probed" / "summary.json").read_text())
    ((own,), (true,)) = s["ilc_cycle_end_error"], s["ilc_cycle_true_error"]
    assert own["angle_deg"] > 3.0
    assert true["angle_deg"] < 2.0
    assert s["ilc_cycle_success"] == [True]
    assert s["ilc_cycle_recognised_home"] == [
        "recognised home by probing: it allows +rz, as the assembled state"
    ]
    row = next(line for line in proc.stdout.splitlines() if line.startswith("recognised home by probing"))
    assert row.split() == ["recognised", "home", "by", "probing", "ILC", "cycles", "0"]
    config = tmp_path / "unprobed.toml"
    config.write_text("[assembly]\nrecognise_home = false\n")
    proc = takeapart(*args, "--config", str(config), "--out", str(tmp_path / "unprobed"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads((tmp_path / "unprobed" / "summary.json").read_text())
    assert s["ilc_cycle_success"] == [False]
    assert s["ilc_cycle_recognised_home"] == [""]


def test_assemble_takes_its_monitoring_and_ilc_settings_from_a_config(demo: Path, tmp_path: Path) -> None:
    """``assemble --config``: the [assembly], [ilc] and [task] limit keys of a task file set the run. With
    the ILC's saturation at zero nothing is learned on the casing the demo displaced, so cycle 1 repeats
    cycle 0 to the digit, where the demo's own run (the defaults, the same skill, offset and cycle)
    learned; with an angle tolerance of 0.01° (and no probing for home) the robot's own check fails
    every cycle."""
    from takeapart.assembly.ilc import ForceILC
    from takeapart.skill import load_skill, save_skill

    config = tmp_path / "tuned.toml"
    config.write_text(
        "[task]\nforce_limit = 35.0\n\n[assembly]\nangle_tolerance_deg = 0.01\nrecognise_home = false\n\n"
        "[ilc]\nmax_offset = 0.0\nmax_rotation_deg = 0.0\n\n[explorer]\nmove_threshold = 0.002\n"
    )
    skill = load_skill(demo / "learn" / "skill.json")
    limited = save_skill(  # learned under a torque limit of 4.5 N·m (the bulb task's is 5)
        dataclasses.replace(skill, learning={**skill.learning, "torque_limit": 4.5}), tmp_path / "limited"
    )
    out = tmp_path / "tuned"
    offset = "0.0005,0,0,1"
    args = ["assemble", str(limited), "--trials", "0", "--ilc-cycles", "1", "--offset", offset]
    proc = takeapart(*args, "--config", str(config), "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (  # a table that changes nothing here is said to, not silently dropped
        f"note: [explorer] of {config} is not used by assemble: the scene, the search and what was "
        "learned are the skill's"
    ) in proc.stdout.splitlines()
    s = json.loads((out / "summary.json").read_text())
    assert s["ilc_config"]["max_offset"] == 0.0
    assert s["ilc_config"]["max_rotation_deg"] == 0.0
    assert s["ilc_config"]["gain"] == 0.5  # keys not given keep their defaults (no stored correction)
    assert s["assembly_config"]["angle_tolerance_deg"] == 0.01
    assert s["force_limit_N"] == s["assembly_config"]["force_limit"] == 35.0  # the config's [task] limit
    assert s["torque_limit_Nm"] == 4.5  # the skill's, not ExecutionConfig's default
    assert all("tolerance 1.50 mm, 0.01°" in reason for reason in s["ilc_cycle_reasons"])
    rms = s["ilc_rms_force_error_N"]
    assert len(rms) == 2
    assert rms[0] > 0.2
    assert rms[1] == rms[0]
    stored = load_skill(out / "skill.json").ilc
    assert stored is not None
    learned = ForceILC.from_dict(stored)
    assert learned.config.max_offset == 0.0
    assert learned.cycles == 1
    assert all(not e.position.any() and not e.rotation.any() for e in learned.edges)
    default = json.loads((demo / "assemble" / "summary.json").read_text())
    assert default["offset"] == [0.0005, 0.0, 0.0, 1.0]
    assert default["ilc_config"]["max_offset"] == 0.003
    assert default["assembly_config"]["angle_tolerance_deg"] == 3.0
    assert default["ilc_rms_force_error_N"][0] == pytest.approx(rms[0], rel=0.05)
    assert default["ilc_rms_force_error_N"][1] < 0.9 * default["ilc_rms_force_error_N"][0]


def test_a_config_changes_only_the_keys_it_gives_of_a_stored_correction(demo: Path, tmp_path: Path) -> None:
    """A stored correction learned under its own [ilc] settings (12° saturation, 100 samples, turns of
    8°): a config that gives only the gain keeps the rest, and the correction with them."""
    import numpy as np

    from takeapart.assembly.ilc import ForceILC, ILCConfig
    from takeapart.skill import load_skill, save_skill

    skill = load_skill(demo / "learn" / "skill.json")
    stored = ForceILC.zeros(len(skill.greedy_edges()), ILCConfig(samples=100, max_rotation_deg=12.0))
    turn = np.deg2rad(8.0)
    for e in stored.edges:
        e.rotation[:, 2] = turn
    stored.cycles = 3
    path = tmp_path / "corrected.json"
    save_skill(skill.with_ilc(stored.to_dict()), path)
    config = tmp_path / "gain.toml"
    config.write_text("[ilc]\ngain = 0.3\n")
    out = tmp_path / "out"
    args = ["assemble", str(path), "--trials", "0", "--ilc-cycles", "0", "--config", str(config)]
    proc = takeapart(*args, "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["trials"] == 0
    assert s["success_rate"] is None  # no trial, no rate (0.0 read as "every trial failed")
    assert s["ilc_config"] == {
        **dataclasses.asdict(ILCConfig(samples=100, max_rotation_deg=12.0)),
        "gain": 0.3,
    }
    assert s["ilc_prior_cycles"] == 3
    kept = load_skill(out / "skill.json").ilc
    assert kept is not None
    again = ForceILC.from_dict(kept)
    assert again.config.max_rotation_deg == 12.0
    assert again.config.samples == 100
    for e in again.edges:
        np.testing.assert_allclose(e.rotation[:, 2], turn)  # not cut back to the default 3°


def test_assemble_uses_the_settings_the_skill_keeps_from_its_task_file(demo: Path, tmp_path: Path) -> None:
    """A skill learned on a task file with [assembly] and [ilc] assembles under them without --config
    (an angle tolerance of 0.01° fails the robot's own check; the ILC on 100 samples with gain 0.3), and
    a --config changes only the keys it gives over them."""
    from takeapart.assembly.ilc import ForceILC
    from takeapart.skill import load_skill, save_skill

    skill = load_skill(demo / "learn" / "skill.json")
    assert (skill.assembly_config, skill.ilc_config) == ({}, {})  # the bundled bulb task gives none
    tuned = dataclasses.replace(
        skill,
        assembly_config={"angle_tolerance_deg": 0.01, "recognise_home": False},  # the pose check alone
        ilc_config={"gain": 0.3, "samples": 100},
    )
    path = save_skill(tuned, tmp_path / "tuned.json")
    args = ["assemble", str(path), "--trials", "0", "--ilc-cycles", "1", "--offset", "0,0,0,1"]
    proc = takeapart(*args, "--out", str(tmp_path / "kept"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads((tmp_path / "kept" / "summary.json").read_text())
    assert s["assembly_config"]["angle_tolerance_deg"] == 0.01
    assert s["assembly_config"]["max_retries"] == 3  # the default: a key the skill does not keep
    assert (s["ilc_config"]["gain"], s["ilc_config"]["samples"]) == (0.3, 100)
    assert all("tolerance 1.50 mm, 0.01°" in reason for reason in s["ilc_cycle_reasons"])
    assert s["force_limit_N"] == 40.0  # the skill's limits stay where they were
    learned = load_skill(tmp_path / "kept" / "skill.json")
    assert learned.assembly_config == {"angle_tolerance_deg": 0.01, "recognise_home": False}  # kept
    assert learned.ilc is not None
    correction = ForceILC.from_dict(learned.ilc)
    assert (correction.config.gain, correction.config.samples, correction.cycles) == (0.3, 100, 1)

    config = tmp_path / "wide.toml"
    config.write_text("[assembly]\nangle_tolerance_deg = 6.0\n")
    args = ["assemble", str(path), "--trials", "0", "--ilc-cycles", "0", "--offset", "0,0,0,1"]
    proc = takeapart(*args, "--config", str(config), "--out", str(tmp_path / "wide"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads((tmp_path / "wide" / "summary.json").read_text())
    assert s["assembly_config"]["angle_tolerance_deg"] == 6.0  # the config's, over the skill's
    assert (s["ilc_config"]["gain"], s["ilc_config"]["samples"]) == (0.3, 100)  # the skill's
    assert s["ilc_cycle_success"] == [True]


def test_a_hard_push_during_the_assembly_is_met_by_a_back_off_and_a_retry_that_succeeds(
    demo: Path, tmp_path: Path
) -> None:
    """The exception strategy's recovery on the Panda: a 60 N push (someone bumping the part) is met by
    a back-off along the forward DMP and a retry, and every trial assembles."""
    out = tmp_path / "pushed"
    args = ["assemble", str(demo / "learn"), "--trials", "2", "--ilc-cycles", "0", "--perturb", "push=60"]
    proc = takeapart(*args, "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "a 60 N push included" in proc.stdout  # the peak force it reports is the push's
    s = json.loads((out / "summary.json").read_text())
    assert s["perturbations"]["push_N"] == 60.0
    assert s["success"] == [True, True]
    assert (out / "exceptions.png").is_file()
    for push, trace in zip(s["disturbances"], s["force_traces"], strict=True):
        assert push["kind"] == "push"
        assert np.linalg.norm(push["force_N"]) == pytest.approx(60.0, abs=1e-3)
        # the push happened during the assembly, where the trace has its peak
        peak_time = max(trace, key=lambda row: row[1])[0]
        assert push["start_s"] <= peak_time <= push["start_s"] + push["duration_s"] + 0.05
    recovered = 0
    for events in s["events"]:
        kinds = [e["kind"] for e in events]
        assert "giveup" not in kinds
        assert "timeout" not in kinds
        for i, kind in enumerate(kinds):
            if kind == "backoff":
                assert kinds[i + 1] == "retry", kinds
                recovered += 1
    # Where a push presses the part into the casing, the casing takes it and a slow-down suffices;
    # these two (seed 0) pull it along the free directions: backed off (past the limit) and retried.
    assert recovered >= 1
    assert any(e["force_N"] > s["force_limit_N"] for ev in s["events"] for e in ev if e["kind"] == "backoff")
