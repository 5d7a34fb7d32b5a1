"""``takeapart assemble`` refuses what it cannot use before it simulates anything: one line on stderr,
exit status 2, naming the option or the skill file's entry and the value (no MuJoCo run in these)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cli_errors import one_line_error
from pointmass_skill import pointmass_bulb_skill
from takeapart.skill import _checksum, save_skill
from takeapart.tasks import load_task


@pytest.fixture(scope="module")
def learned(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A results folder of 'learn': a skill learned on the bulb's point-mass analogue, and a summary."""
    task = load_task("bulb")
    skill = pointmass_bulb_skill(
        {"force_limit": task.task.force_limit, "torque_limit": task.task.torque_limit}
    )
    assert skill.greedy_path
    folder = tmp_path_factory.mktemp("learn")
    save_skill(skill, folder / "skill.json")
    (folder / "summary.json").write_text('{"learned": true}\n')
    return folder


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--offset", "1,0,0,0"], "--offset '1,0,0,0': expected DX, DY, DZ within ±0.01 m (10 mm)"),
        (["--offset", "0,0,0,-12"], "--offset '0,0,0,-12': expected DX, DY, DZ within ±0.01 m"),
        (["--offset", "nan,0,0,0"], "--offset 'nan,0,0,0': expected four finite numbers DX,DY,DZ,RZ_DEG"),
        (["--offset", "0,0,0"], "--offset '0,0,0': expected four finite numbers DX,DY,DZ,RZ_DEG"),
        (["--offset", "0,0,0,0_5"], "--offset '0,0,0,0_5': expected four finite numbers"),  # not 5°
        (["--perturb", "grasp=1"], "--perturb 'grasp=1': grasp = 1: expected at most 0.01 m"),
        (["--perturb", "casing=1"], "--perturb 'casing=1': casing = 1: expected at most 0.01 m"),
        (["--perturb", "casing_deg=11"], "--perturb 'casing_deg=11': casing_deg = 11: expected at most 10°"),
        (
            ["--perturb", "sensor=nan"],
            "--perturb 'sensor=nan': sensor = nan: expected a finite non-negative number",
        ),
        (
            ["--perturb", "push=inf"],
            "--perturb 'push=inf': push = inf: expected a finite non-negative number",
        ),
        (
            ["--perturb", "sensor=6"],
            "--perturb 'sensor=6': sensor = 6: expected at most 5 N (a real wrist sensor's noise is below 1",
        ),
        (["--perturb", "push=-5"], "--perturb 'push=-5': push = -5.0: expected a finite non-negative number"),
        (
            ["--perturb", "push=101"],
            "--perturb 'push=101': push = 101: expected at most 100 N (2.5 × the default safety limit)",
        ),
        (
            ["--perturb", "grasp=-0.001"],
            "--perturb 'grasp=-0.001': grasp = -0.001: expected a finite non-negative",
        ),
        (["--perturb", "grasp="], "--perturb 'grasp=': ''; expected a number"),
        (["--perturb", "grasp=1_0"], "--perturb 'grasp=1_0': '1_0'; expected a number"),  # not 10
        (["--perturb", "friction=0.3:0.9:1"], "'0.3:0.9:1'; expected LO:HI (two numbers) or one number"),
        # a frictionless contact: the scene refuses it, once the trials had begun (was accepted here)
        (["--perturb", "friction=0:0.5"], "--perturb 'friction=0:0.5': friction = 0.0:0.5: expected 0 < LO"),
        (
            ["--perturb", "grasp=0.001", "grasp=0.002"],
            "--perturb 'grasp=0.002': grasp is given twice; expected each NAME once",
        ),
        (
            ["--offset", "0.008,0,0,0", "--perturb", "casing=0.005"],
            "--offset '0.008,0,0,0' with --perturb casing=0.005 casing_deg=0: the casing would be up to "
            "13 mm",
        ),
        (["--seed", "-1"], "--seed -1: expected a non-negative integer"),
        (["--trials", "-1"], "--trials -1: expected a non-negative integer"),
        (["--ilc-cycles", "-3"], "--ilc-cycles -3: expected a non-negative integer"),
        (["--trials", "10001"], "--trials 10001: expected at most 10000"),
        (["--ilc-cycles", "1001"], "--ilc-cycles 1001: expected at most 1000"),
        (["--jobs", "0"], "--jobs 0: expected at least 1"),
        (["--jobs", "257"], "--jobs 257: expected at most 256"),
    ],
)
def test_bad_options_name_the_option_and_value(
    learned: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    out = tmp_path / "out"
    line = one_line_error(capsys, "assemble", learned, *args, "--out", out)
    assert line.startswith("takeapart assemble: error: --"), line
    assert message in line
    assert not out.exists()


@pytest.mark.parametrize("out", ["learned", "learned/", "learned/skill.json/.."])
def test_the_skills_own_folder_is_refused_as_out(
    learned: Path, capsys: pytest.CaptureFixture[str], out: str
) -> None:
    before = {p.name: p.read_bytes() for p in learned.iterdir()}
    target = str(learned) + out.removeprefix("learned")
    for skill in (learned, learned / "skill.json"):
        line = one_line_error(capsys, "assemble", skill, "--trials", "0", "--out", target)
        assert f"--out {target}: is the folder of the skill {learned / 'skill.json'}" in line
        assert "give another folder" in line
    assert {p.name: p.read_bytes() for p in learned.iterdir()} == before


@pytest.mark.parametrize("out", ["file", "summary-dir", "skill-dir", "/proc/takeapart-assemble"])
def test_an_unwritable_out_is_refused_before_the_trials(
    learned: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], out: str
) -> None:
    if out == "file":
        target = tmp_path / "file"
        target.write_text("keep")
        expected = "exists and is not a folder"
    elif out.endswith("-dir"):
        target = tmp_path / "out"
        name = "summary.json" if out == "summary-dir" else "skill.json"
        (target / name).mkdir(parents=True)
        expected = f"{target / name} is a folder"
    else:
        if not Path("/proc/self").is_dir():
            pytest.skip("needs the Linux /proc file system")
        target = Path(out)
        expected = "cannot create files in /proc"
    line = one_line_error(capsys, "assemble", learned, "--out", target)
    assert line.startswith(f"takeapart assemble: error: --out {target}: ")
    assert expected in line


@pytest.mark.parametrize(
    ("entry", "value", "message"),
    [
        ("scene", "car", "entry 'scene' = 'car': expected one of bulb, maze"),
        ("ilc", 5, "entry 'ilc': expected a mapping"),
        ("ilc", {"foo": 1}, "entry 'ilc': unknown key 'foo'"),
        ("learning", 5, "entry 'learning': expected a mapping, got int"),
        (
            "learning",
            {"force_limit": "abc"},
            "entry 'learning': force_limit = 'abc': expected a finite positive",
        ),
        ("learning", {"force_limit": -5}, "entry 'learning': force_limit = -5: expected a finite positive"),
        ("search", ["q"], "entry 'search': 'q' is not a DOF"),
        ("explorer", {"nope": 1}, "entry 'explorer': unknown key 'nope'"),
        ("scene_params", {"friction": "abc"}, "[scene_params] friction = 'abc': expected a number"),
    ],
)
def test_a_skill_with_bad_contents_is_refused_naming_file_and_entry(
    learned: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], entry: str, value: object, message: str
) -> None:
    document = json.loads((learned / "skill.json").read_text())
    document["skill"][entry] = value
    document["sha256"] = _checksum(document["skill"])  # a valid checksum over the bad content
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(document))
    line = one_line_error(capsys, "assemble", path, "--out", tmp_path / "out")
    assert line.startswith(f"takeapart assemble: error: {path}: ")
    assert message in line


def test_a_config_on_another_ilc_grid_than_the_stored_correction_is_refused(
    learned: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--config``'s [ilc] replaces a stored correction's settings but must keep its phase grid; the
    refusal names the config file, the table and key, and the skill (before anything runs)."""
    from takeapart.assembly.ilc import ForceILC
    from takeapart.skill import load_skill

    skill = load_skill(learned / "skill.json")
    stored = ForceILC.zeros(len(skill.greedy_edges()))
    path = tmp_path / "corrected.json"
    save_skill(skill.with_ilc(stored.to_dict()), path)
    config = tmp_path / "tuned.toml"
    config.write_text("[ilc]\nsamples = 100\n")
    out = tmp_path / "out"
    line = one_line_error(capsys, "assemble", path, "--config", config, "--out", out)
    assert line == (
        f"takeapart assemble: error: {config}: [ilc] samples = 100: the stored ILC correction has 200 "
        "samples per edge; give that, or start from a skill without a correction (the one 'learn' wrote); "
        f"the skill with the correction: {path}"
    )
    assert not out.exists()


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("[ilc]\nmax_rotation_deg = 90", "[ilc] max_rotation_deg = 90.0: expected at most 45"),
        ("[assembly]\ntorque_limit = 1.0", "[assembly] torque_limit: expected in [task]"),
        ("[monitoring]\nx = 1", "unknown table [monitoring]; expected: task, scene, learning, explorer,"),
        ('[task]\nscene = "maze"', "[task] scene = 'maze': expected the skill's, 'bulb' ("),
    ],
)
def test_a_bad_config_is_refused_naming_file_table_and_key(
    learned: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, message: str
) -> None:
    config = tmp_path / "tuned.toml"
    config.write_text(content + "\n")
    out = tmp_path / "out"
    line = one_line_error(capsys, "assemble", learned, "--config", config, "--out", out)
    assert line.startswith(f"takeapart assemble: error: {config}: "), line
    assert message in line
    assert not out.exists()


def test_a_config_whose_assembly_keys_do_not_fit_the_skill_s_is_refused_naming_both(
    learned: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--config``'s [assembly] keys are valid over the defaults, but not with the skill's own
    (``backoff_nu`` above the skill's ``slowdown_nu``): one line naming the config, the table, the values
    and the skill (a ValueError traceback before)."""
    import dataclasses

    from takeapart.skill import load_skill

    skill = load_skill(learned / "skill.json")
    cautious = {"backoff_nu": 0.2, "slowdown_nu": 0.5, "slowdown_release_nu": 0.6}
    path = tmp_path / "cautious.json"
    save_skill(dataclasses.replace(skill, assembly_config=cautious), path)
    config = tmp_path / "tuned.toml"
    config.write_text("[assembly]\nbackoff_nu = 0.6\n")
    out = tmp_path / "out"
    line = one_line_error(capsys, "assemble", path, "--config", config, "--out", out)
    assert line.startswith(
        f"takeapart assemble: error: {config}: [assembly] backoff_nu = 0.6, slowdown_nu = 0.5: expected "
        "0 < backoff_nu < slowdown_nu < 1"
    ), line
    assert line.endswith(f"with the skill's assembly_config {cautious} ({path})"), line
    assert not out.exists()
