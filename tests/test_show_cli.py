"""``takeapart show SKILL``: a learned skill printed as a table or JSON, and a bad file refused."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from cli_errors import one_line_error
from pointmass_skill import pointmass_bulb_skill
from takeapart.cli import main
from takeapart.skill import Skill, load_skill, save_skill, skill_overview


@pytest.fixture(scope="module")
def skill_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return save_skill(pointmass_bulb_skill({"seed": 4, "episodes": 3}), tmp_path_factory.mktemp("learned"))


def test_show_prints_every_state_and_action_and_the_greedy_path(
    skill_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    skill: Skill = load_skill(skill_file)
    assert main(["show", str(skill_file.parent)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "skill of task bulb (scene bulb), searched z rz; seed 4, episodes 3"
    n_states = len(skill.graph.states)
    assert lines[1].startswith(f"{n_states} states (start 1, ")
    table = lines[lines.index("") + 1 :]
    rows = table[1 : table.index("")]
    assert len(rows) == sum(max(1, len(s.actions)) for s in skill.graph.states)  # a row per action
    for state in skill.graph.states:  # each state's row names its kind, once
        assert sum(r.split()[:2] == [str(state.id), state.kind.value] for r in rows) == 1
    assert skill.greedy_path is not None
    steps = " ".join(
        f"-{'+z' if i else '+rz'}-> {skill.graph.states[s].actions[a].destination}"
        for i, (s, a) in enumerate(skill.greedy_path)
    )
    assert lines[-1].startswith(f"greedy disassembly: 0 {steps} ({len(skill.greedy_path)} steps, ")


def test_show_json_is_the_overview(skill_file: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["show", str(skill_file), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    overview = skill_overview(load_skill(skill_file))
    assert printed.pop("scene_params_problem") is None
    assert printed == json.loads(json.dumps(overview))
    start = printed["states"][0]
    assert start["kind"] == "start"
    assert set(start["place"]) == {"z_mm", "rz_deg"}
    assert abs(start["place"]["z_mm"]) < 1.0  # the assembled start is the object frame's origin
    decision = next(s for s in printed["states"] if s["kind"] == "decision")
    assert 25.0 < decision["place"]["rz_deg"] < 35.0  # the bayonet's junction, 30° on
    assert printed["ilc_cycles"] is None
    assert printed["greedy_duration_s"] > 0


def test_show_refuses_a_bad_skill_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "skill.json"
    bad.write_text('{"format": "takeapart-skill", "version": 1, "skill": {"a": NaN}}')
    line = one_line_error(capsys, "show", bad)
    assert line == (
        f"takeapart show: error: {bad}: corrupt: the number NaN is not finite or out of range; "
        "a skill holds finite numbers"
    )


def _first_edge_array(body: dict[str, Any], *keys: str) -> dict[str, Any]:
    for state in body["graph"]["states"]:
        for action in state["actions"]:
            if action.get("edge") is not None:
                entry = action["edge"]
                for key in keys:
                    entry = entry[key]
                return entry  # type: ignore[no-any-return]
    raise AssertionError("no explored edge")


@pytest.mark.parametrize(
    ("keys", "edit", "expected"),
    [  # numpy's messages named no array: "cannot reshape array of size 233 into shape (39,6)"
        (
            ("dmp", "weights"),
            lambda a: a["data"].pop(),
            "dmp.weights: 155 numbers for shape [26, 6]; expected 156",
        ),
        (
            ("dmp", "goal_position"),
            lambda a: a.pop("data"),
            "dmp.goal_position: no 'data'; expected the array's",
        ),
        (  # was "could not convert string to float: '1'"
            ("signals", "force", "widths"),
            lambda a: a["data"].__setitem__(3, "1"),
            "signals.force.widths: data[3] = '1': expected numbers (dtype float64)",
        ),
        (  # was "'str' object cannot be interpreted as an integer"
            ("dmp", "start_position"),
            lambda a: a.__setitem__("__ndarray__", "3"),
            "dmp.start_position: shape '3': expected a list of non-negative integers",
        ),
        (  # was read as [False, False, True]: a goal 1 m up, silently
            ("dmp", "goal_position"),
            lambda a: a.__setitem__("dtype", "bool"),
            "dmp.goal_position: data[0] = 0.0: expected true or false (dtype bool)",
        ),
    ],
    ids=["short", "no-data", "string", "shape", "bool"],
)
def test_show_names_a_malformed_array_of_an_edge(
    skill_file: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    keys: tuple[str, ...],
    edit: Any,
    expected: str,
) -> None:
    from takeapart.skill import _checksum

    document = json.loads(skill_file.read_text())
    edit(_first_edge_array(document["skill"], *keys))
    document["sha256"] = _checksum(document["skill"])  # hand-edited, the checksum made to fit
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(document))
    line = one_line_error(capsys, "show", path)
    assert line.startswith(f"takeapart show: error: {path}: graph: states[")
    assert f".edge: {expected}" in line


@pytest.mark.parametrize("value", ["26", 26.5, None])
def test_show_names_an_edges_n_kernels_that_is_no_integer(
    skill_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], value: object
) -> None:
    from takeapart.skill import _checksum

    document = json.loads(skill_file.read_text())
    _first_edge_array(document["skill"], "dmp")["n_kernels"] = value
    document["sha256"] = _checksum(document["skill"])
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(document))
    line = one_line_error(capsys, "show", path)
    # "26" was told "d['weights']: expected 26 rows (n_kernels), got shape (26, 6)", the shape it had
    assert line.endswith(f".edge: edge: entry 'dmp': n_kernels: expected an integer ≥ 2, got {value!r}")


def test_show_tells_what_a_stored_ilc_correction_holds(
    skill_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A stored correction in brief: its cycles, the largest offset and turn it learned, its settings."""
    import numpy as np

    from takeapart.assembly.ilc import ForceILC, ILCConfig

    skill = load_skill(skill_file)
    ilc = ForceILC.zeros(len(skill.greedy_edges()), ILCConfig(gain=0.3, max_rotation_deg=12.0))
    ilc.edges[0].position[10] = (0.0012, 0.0, 0.0009)  # 1.5 mm
    ilc.edges[-1].rotation[20, 2] = np.deg2rad(7.5)
    ilc.cycles = 4
    path = save_skill(skill.with_ilc(ilc.to_dict()), tmp_path / "corrected.json")
    assert main(["show", str(path)]) == 0
    line = capsys.readouterr().out.splitlines()[1]
    assert line.endswith(
        "ILC correction: 4 cycles, largest 1.50 mm and 7.50° (gain 0.3, saturation 3 mm and 12°)"
    )
    assert main(["show", str(path), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)["ilc"]
    assert printed["largest_offset_mm"] == pytest.approx(1.5)
    assert printed["largest_rotation_deg"] == pytest.approx(7.5)
    assert printed["config"]["max_rotation_deg"] == 12.0


def test_show_tells_the_assembly_settings_kept_from_the_task_file(
    skill_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The [assembly] and [ilc] keys the skill keeps for 'assemble' are printed (none: no line)."""
    import dataclasses

    skill = load_skill(skill_file)
    tuned = dataclasses.replace(
        skill, assembly_config={"max_retries": 5, "angle_tolerance_deg": 6.0}, ilc_config={"gain": 0.3}
    )
    path = save_skill(tuned, tmp_path / "tuned.json")
    assert main(["show", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-2:] == [
        "[assembly] of its task file, for 'assemble': angle_tolerance_deg = 6.0, max_retries = 5",
        "[ilc] of its task file, for 'assemble': gain = 0.3",
    ]
    assert main(["show", str(path), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["assembly_config"] == {"max_retries": 5, "angle_tolerance_deg": 6.0}
    assert printed["ilc_config"] == {"gain": 0.3}
    assert main(["show", str(skill_file)]) == 0
    assert "of its task file" not in capsys.readouterr().out


def test_show_tells_the_roll_outs_of_a_run_that_can_go_on(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from takeapart.experiments.disassembly_learning import learn_task
    from takeapart.tasks import load_task

    results = learn_task(load_task("bulb"), runs=1, episodes=2, seed=0, world="pointmass")
    path = save_skill(results.runs[0].skill, tmp_path)
    assert main(["show", str(path)]) == 0
    actions = " ".join(str(n) for n in results.runs[0].actions)
    sim_time = results.runs[0].sim_time
    assert capsys.readouterr().out.splitlines()[-1] == (
        f"learned in 2 roll-outs ({actions} actions; {sim_time:.1f} s of robot time); "
        "'takeapart learn TASK --resume SKILL' goes on with them"
    )
    assert main(["show", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["run"]["roll_outs"] == 2


def test_show_tells_one_roll_out_in_the_singular(skill_file: Path) -> None:
    from takeapart.commands.show import overview_lines

    overview = {
        **skill_overview(load_skill(skill_file)),
        "run": {"roll_outs": 1, "actions": [4], "sim_time_s": 2},
    }
    assert overview_lines(overview)[-1] == (  # it said "1 roll-outs"
        "learned in 1 roll-out (4 actions; 2.0 s of robot time); 'takeapart learn TASK --resume SKILL' "
        "goes on with it"
    )


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"clearance": -1.0}, "[scene_params] clearance = -1.0: expected a positive gap"),
        ({"zzz": 1}, "[scene_params] unknown key 'zzz'; expected one of:"),
        ({"pins": 2.5}, "[scene_params] pins = 2.5: expected an integer"),
    ],
)
def test_show_says_when_assemble_would_refuse_the_skills_scene(
    skill_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], params: dict, message: str
) -> None:
    """A skill file whose scene parameters the assembly refuses (hand-edited, or a layout file gone) is
    still shown, with a note of what assemble would say."""
    import dataclasses

    skill = load_skill(skill_file)
    edited = save_skill(dataclasses.replace(skill, scene_params={**skill.scene_params, **params}), tmp_path)
    assert main(["show", str(edited)]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    assert last.startswith(f"note: 'takeapart assemble' would refuse its scene: {edited}: ")
    assert message in last
    assert main(["show", str(edited), "--json"]) == 0
    assert message in json.loads(capsys.readouterr().out)["scene_params_problem"]
