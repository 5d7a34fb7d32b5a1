"""The skill file: exact round trip, and clear refusals of anything that is not a good skill."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pointmass_skill import pointmass_bulb_skill
from takeapart.errors import InputError, SkillFileError
from takeapart.skill import EDGE_CODEC, Skill, load_skill, save_skill


@pytest.fixture(scope="module")
def skill() -> Skill:
    return pointmass_bulb_skill({"runs": 1})


def test_round_trip_is_exact(skill: Skill, tmp_path: Path) -> None:
    assert skill.greedy_path is not None
    path = save_skill(skill, tmp_path)
    assert path == tmp_path / "skill.json"
    back = load_skill(tmp_path)
    assert back.to_dict() == skill.to_dict()
    for a, b in zip(skill.greedy_edges(), back.greedy_edges(), strict=True):
        assert np.array_equal(a.dmp.weights, b.dmp.weights)
        assert np.array_equal(a.reverse_dmp.weights, b.reverse_dmp.weights)
        ra, rb = a.dmp.rollout(1e-3), b.dmp.rollout(1e-3)
        assert np.array_equal(ra.positions, rb.positions)
        assert np.array_equal(ra.quaternions, rb.quaternions)
        for name in a.signals:
            assert np.array_equal(a.signals[name].weights, b.signals[name].weights)
    # saving the loaded skill writes the same bytes
    again = save_skill(back, tmp_path / "again.json")
    assert again.read_bytes() == path.read_bytes()


def test_ilc_correction_is_kept(skill: Skill, tmp_path: Path) -> None:
    from takeapart.assembly.ilc import ForceILC

    ilc = ForceILC.zeros(2)
    ilc.edges[0].position[:] = np.random.default_rng(3).normal(size=ilc.edges[0].position.shape) * 1e-4
    ilc.cycles = 5
    save_skill(skill.with_ilc(ilc.to_dict()), tmp_path)
    loaded = load_skill(tmp_path)
    assert loaded.ilc is not None
    back = ForceILC.from_dict(loaded.ilc)
    assert back.cycles == 5
    assert np.array_equal(back.edges[0].position, ilc.edges[0].position)


def test_assembly_settings_are_kept(skill: Skill, tmp_path: Path) -> None:
    """The [assembly] and [ilc] keys of the skill's task file come back as given (only those), and a
    version-1 file, written before the skill kept them, is read with none."""
    import dataclasses

    from takeapart.skill import VERSION, _checksum

    tuned = dataclasses.replace(
        skill, assembly_config={"angle_tolerance_deg": 6.0, "max_retries": 5}, ilc_config={"gain": 0.3}
    )
    path = save_skill(tuned, tmp_path / "tuned.json")
    back = load_skill(path)
    assert back.assembly_config == {"angle_tolerance_deg": 6.0, "max_retries": 5}
    assert back.ilc_config == {"gain": 0.3}
    assert isinstance(back.assembly_config["max_retries"], int)
    document = json.loads(path.read_text())
    assert document["version"] == VERSION == 3
    del document["skill"]["assembly_config"], document["skill"]["ilc_config"], document["skill"]["run"]
    document["version"] = 1
    document["sha256"] = _checksum(document["skill"])
    old = tmp_path / "version1.json"
    old.write_text(json.dumps(document))
    first = load_skill(old)
    assert (first.assembly_config, first.ilc_config) == ({}, {})
    assert first.graph.to_dict(EDGE_CODEC) == skill.graph.to_dict(EDGE_CODEC)


def test_damaged_files_are_refused(skill: Skill, tmp_path: Path) -> None:
    good = save_skill(skill, tmp_path / "good.json")
    text = good.read_text()
    cases = {
        "truncated.json": (text[: len(text) // 2], "truncated"),
        "other.json": (json.dumps({"hello": 1}), "not a skill file"),
        "empty.json": ("", "truncated"),
    }
    document = json.loads(text)
    document["version"] = 99
    cases["newer.json"] = (json.dumps(document), "newer takeapart")
    document = json.loads(text)
    document["skill"]["task"] = "maze"
    cases["corrupt.json"] = (json.dumps(document), "checksum")
    for name, (content, message) in cases.items():
        (tmp_path / name).write_text(content)
        with pytest.raises(SkillFileError, match=message) as exc:
            load_skill(tmp_path / name)
        assert name in str(exc.value)
    (tmp_path / "binary.json").write_bytes(b"\x89PNG\x00\xff\xfe")
    with pytest.raises(SkillFileError, match="binary"):
        load_skill(tmp_path / "binary.json")
    with pytest.raises(SkillFileError, match="no such skill file"):
        load_skill(tmp_path / "missing.json")
    # a name without a suffix is looked for as a results folder: named as given, not as nosuch/skill.json
    with pytest.raises(SkillFileError, match=f"^{tmp_path / 'nosuch'}: no such skill file or results folder"):
        load_skill(tmp_path / "nosuch")
    os.mkfifo(tmp_path / "pipe")  # something there that is not a file: not "no such file"
    for odd in (tmp_path / "pipe", Path(os.devnull)):
        with pytest.raises(SkillFileError, match=f"^{odd}: not a regular file; expected a skill file"):
            load_skill(odd)


def test_a_skill_that_never_learned_is_refused(skill: Skill) -> None:
    import dataclasses

    never = dataclasses.replace(skill, greedy_path=None)
    with pytest.raises(InputError, match="never learned"):
        never.greedy_edges()


def _edited(skill: Skill, folder: Path, name: str, entry: str, value: object) -> Path:
    """The skill saved to ``folder/name`` with ``entry`` set to ``value`` and a checksum that matches,
    as a careless hand edit (or another program) would leave it."""
    from takeapart.skill import _checksum

    document = json.loads(save_skill(skill, folder / name).read_text())
    document["skill"][entry] = value
    document["sha256"] = _checksum(document["skill"])
    path = folder / name
    path.write_text(json.dumps(document))
    return path


BAD_CONTENTS = [
    ("scene", "car", "entry 'scene' = 'car': expected one of bulb, maze"),
    ("scene", 5, "entry 'scene' = 5: expected one of bulb, maze"),
    ("task", 5, "entry 'task' = 5: expected the name of a task"),
    # an escape of half a surrogate pair, valid JSON: 'show' crashed printing it
    ("task", "bulb\ud800", "entry 'task' = 'bulb\\ud800': expected the name of a task"),
    ("search", ["q"], "entry 'search': 'q' is not a DOF; expected among x y z rx ry rz"),
    ("search", 5, "entry 'search' = 5: expected a non-empty list"),
    ("search", ["z", "z"], "entry 'search' = ['z', 'z']: a DOF is named twice"),
    ("scene_params", 5, "entry 'scene_params': expected a mapping, got int"),
    (
        "scene_params",
        {"offset": {"__ndarray__": [2], "data": [1]}},
        "entry 'scene_params': a malformed array",
    ),
    ("explorer", {"foo": 1}, "entry 'explorer': unknown key 'foo'; expected one of:"),
    ("explorer", {"probe_force": "abc"}, "entry 'explorer': probe_force = 'abc': expected a number"),
    ("explorer", 5, "entry 'explorer': must be a mapping, got int"),
    ("learning", 5, "entry 'learning': expected a mapping, got int"),
    ("learning", {"world": "mars"}, "entry 'learning': world = 'mars': expected 'sim' or 'pointmass'"),
    (  # an array of two numbers: was a ValueError (the truth value of an array is ambiguous)
        "learning",
        {"world": {"__ndarray__": [2], "data": [1, 2]}},
        "entry 'learning': world = array([1., 2.]): expected 'sim' or 'pointmass'",
    ),
    (  # an integer beyond int64 in an int64 array: was an OverflowError
        "learning",
        {"n": {"__ndarray__": [1], "dtype": "int64", "data": [2**63]}},
        "entry 'learning': a malformed array",
    ),
    (
        "learning",
        {"scene_files": {"bogus": "0" * 64}},
        "entry 'learning': scene_files names 'bogus'; expected file fields of the bulb scene's parameters",
    ),
    ("learning", {"scene_files": {"layout": "abc"}}, "entry 'learning': scene_files = {'layout': 'abc'}"),
    ("learning", {"seed": 2**70}, "entry 'learning': seed = 1180591620717411303424: expected an integer"),
    ("learning", {"episodes": -1}, "entry 'learning': episodes = -1: expected an integer from 0 to 2**64"),
    ("states", {"start": 5}, "entry 'states' = {'start': 5}: expected the graph's states by kind, {'start'"),
    ("learning", {"force_limit": "abc"}, "entry 'learning': force_limit = 'abc': expected a finite positive"),
    ("learning", {"force_limit": -5}, "entry 'learning': force_limit = -5: expected a finite positive"),
    ("learning", {"torque_limit": True}, "entry 'learning': torque_limit = True: expected a finite positive"),
    (
        "learning",
        {"torque_limit": 101},
        "entry 'learning': torque_limit = 101: expected a finite positive number, at most 100 [N·m]",
    ),
    ("ilc", 5, "entry 'ilc': expected a mapping of config, cycles, position, rotation; got int"),
    (
        "ilc",
        {"foo": 1},
        "entry 'ilc': unknown key 'foo'; expected the keys config, cycles, position, rotation",
    ),
    ("assembly_config", 5, "entry 'assembly_config': expected a mapping, got int"),
    ("assembly_config", {"settle": 1.0}, "entry 'assembly_config': unknown key 'settle'; expected one of:"),
    ("assembly_config", {"max_retries": 10**6}, "entry 'assembly_config': max_retries = 1000000: expected"),
    (
        "assembly_config",
        {"force_limit": 10.0},
        "entry 'assembly_config': force_limit is not an assembly setting (the skill's safety limits are in",
    ),
    ("ilc_config", [], "entry 'ilc_config': expected a mapping, got list"),
    ("ilc_config", {"gain": "high"}, "entry 'ilc_config': gain = 'high': expected a number"),
    ("ilc_config", {"cutoff": 1e-9}, "entry 'ilc_config': cutoff = 1e-09"),
    ("greedy_path", 5, "entry 'greedy_path': expected null or a list of [state, action] pairs"),
    ("greedy_path", [[0, "a"]], "entry 'greedy_path': expected null or a list of [state, action] pairs"),
    ("greedy_path", [[0, 0], [0, 0]], "greedy_path: step 1 leaves state 0, but the path is at state "),
    ("greedy_path", [[0, 0]], "greedy_path: ends in state 1, a decision; expected a target"),
    ("greedy_path", [[7, 0]], "greedy_path: (7, 0) is not an action of the graph"),
    ("q", 5, "Q table: expected a mapping"),
    ("graph", 5, "graph: expected a mapping"),
]


@pytest.mark.parametrize(
    ("entry", "value", "message"), BAD_CONTENTS, ids=[f"{e}={v!r}" for e, v, _ in BAD_CONTENTS]
)
def test_bad_contents_are_refused_naming_file_and_entry(
    skill: Skill, tmp_path: Path, entry: str, value: object, message: str
) -> None:
    path = _edited(skill, tmp_path, "edited.json", entry, value)
    with pytest.raises(SkillFileError) as exc:
        load_skill(path)
    assert str(exc.value).startswith(f"{path}: ")
    assert message in str(exc.value)


def test_a_bad_ilc_correction_is_refused_at_load(skill: Skill, tmp_path: Path) -> None:
    from takeapart.assembly.ilc import ForceILC

    good = ForceILC.zeros(2).to_dict()
    cases = [
        ({**good, "cycles": -1}, "entry 'ilc': cycles = -1: expected a non-negative integer"),
        # read, it once made the next cycle write a number the reader refuses (309 digits)
        ({**good, "cycles": 10**308 - 1}, "entry 'ilc': cycles = 999999999999... (308 digits): expected a"),
        ({**good, "config": {**good["config"], "gain": 5.0}}, "entry 'ilc': config: gain = 5.0"),
        ({**good, "config": {"gian": 0.5}}, "entry 'ilc': config: unknown key 'gian'"),
        ({**good, "position": [[1, 2]]}, "entry 'ilc': position: shape [1, 2], expected [edges, 200, 3]"),
    ]
    for data, message in cases:
        from takeapart.skill import _encode_arrays

        path = _edited(skill, tmp_path, "ilc.json", "ilc", _encode_arrays(data))
        with pytest.raises(SkillFileError, match="^" + str(path)) as exc:
            load_skill(path)
        assert message in str(exc.value)


def test_a_skill_file_without_a_suffix_is_a_file_not_a_folder(skill: Skill, tmp_path: Path) -> None:
    from takeapart.skill import skill_path

    save_skill(skill, tmp_path / "a.json").rename(tmp_path / "myskill")
    assert skill_path(tmp_path / "myskill") == tmp_path / "myskill"
    assert load_skill(tmp_path / "myskill").to_dict() == skill.to_dict()
    assert skill_path(tmp_path / "results") == tmp_path / "results" / "skill.json"  # a folder to be


def test_numbers_no_skill_holds_are_refused_as_corrupt(skill: Skill, tmp_path: Path) -> None:
    text = save_skill(skill, tmp_path / "good.json").read_text()
    friction = '"friction": ' + json.dumps(skill.scene_params["friction"])
    assert friction in text
    for bad in ("NaN", "Infinity", "-Infinity", "1e999", "1" + "0" * 400):
        path = tmp_path / "edited.json"
        path.write_text(text.replace(friction, f'"friction": {bad}', 1))  # a hand edit: checksum not redone
        with pytest.raises(
            SkillFileError, match=r"corrupt: the number .* is not finite or out of range"
        ) as exc:
            load_skill(path)
        assert str(exc.value).startswith(f"{path}: ")


def test_a_file_nested_too_deeply_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(SkillFileError, match="nested too deeply"):
        load_skill(path)


def _graph_edited(skill: Skill, folder: Path, edit: object) -> Path:
    """The skill with its ``graph`` entry changed by ``edit(graph_dict)``, checksum redone."""
    from takeapart.skill import _checksum

    document = json.loads(save_skill(skill, folder / "edited.json").read_text())
    edit(document["skill"])  # type: ignore[operator]
    document["sha256"] = _checksum(document["skill"])
    path = folder / "edited.json"
    path.write_text(json.dumps(document))
    return path


def _first_edge(body: dict[str, object]) -> dict[str, object]:
    for state in body["graph"]["states"]:  # type: ignore[index]
        for action in state["actions"]:
            if action.get("edge") is not None:
                return action  # type: ignore[no-any-return]
    raise AssertionError("no explored edge")


def test_entries_that_do_not_fit_together_are_refused(skill: Skill, tmp_path: Path) -> None:
    def q_row_short(body: dict[str, object]) -> None:
        body["q"]["values"][0] = body["q"]["values"][0][:-1]  # type: ignore[index]

    def direction_3d(body: dict[str, object]) -> None:
        _first_edge(body)["direction"] = [0.0, 1.0, 0.0]

    def goal_far(body: dict[str, object]) -> None:
        dmp = _first_edge(body)["edge"]["dmp"]  # type: ignore[index]
        dmp["goal_position"] = {**dmp["goal_position"], "data": [1e308, -1e308, 1e308]}

    def huge_weights(body: dict[str, object]) -> None:
        weights = _first_edge(body)["edge"]["reverse_dmp"]["weights"]  # type: ignore[index]
        weights["data"] = [1e300] * len(weights["data"])

    cases = [
        (q_row_short, r"the Q table does not match the graph: state 0 has \d+ actions, its Q row \d+ values"),
        (
            direction_3d,
            r"direction \[0.0, 1.0, 0.0\] has 3 components; expected 2, one per searched DOF \(z rz\)",
        ),
        (goal_far, r"dmp.goal_position = \[1e\+308, -1e\+308, 1e\+308\] m: expected within 2.0 m"),
        (huge_weights, r"reverse_dmp.weights reach 1e\+300; expected at most 1e\+09"),
    ]

    def edge_set(*keys: str, value: object) -> object:
        def edit(body: dict[str, object]) -> None:
            entry: Any = _first_edge(body)["edge"]
            for key in keys[:-1]:
                entry = entry[key]
            entry[keys[-1]] = value

        return edit

    def signal_data(name: str, value: float) -> object:
        def edit(body: dict[str, object]) -> None:
            array = _first_edge(body)["edge"]["signals"]["force"][name]  # type: ignore[index]
            array["data"] = [value] * len(array["data"])

        return edit

    def many_kernels(body: dict[str, object]) -> None:
        dmp = _first_edge(body)["edge"]["dmp"]  # type: ignore[index]
        n = 1000
        dmp["n_kernels"] = n
        dmp["weights"] = {"__ndarray__": [n, 6], "dtype": "float64", "data": [0.0] * (6 * n)}

    def no_states(body: dict[str, object]) -> None:
        body["graph"]["states"] = []  # type: ignore[index]
        body["q"]["values"] = []  # type: ignore[index]
        body["greedy_path"] = None

    def huge_q(body: dict[str, object]) -> None:
        body["q"]["values"][0][0] = 1e300  # type: ignore[index]

    def state_direction(value: object) -> object:
        def edit(body: dict[str, object]) -> None:
            body["graph"]["states"][0]["actions"][0]["direction"] = value  # type: ignore[index]

        return edit

    def state_place(value: object) -> object:
        def edit(body: dict[str, object]) -> None:
            body["graph"]["states"][0]["place"] = value  # type: ignore[index]

        return edit

    unit = r"direction: .*: expected a unit vector of finite numbers"
    not_pose = r"states\[0\]\.place: Pose .*: expected 7 numbers"

    cases += [  # corrupt in ways a checksum made to fit does not catch (each crashed or hung before)
        (edge_set("dmp", "weights", "dtype", value="int8"), r"an array of dtype 'int8'; expected one of"),
        (signal_data("weights", 1e300), r"'signals'\['force'\]: weights reach 1e\+300; expected at most"),
        (signal_data("centers", 1e200), r"'signals'\['force'\]: centers, widths: the kernels' exponents"),
        (edge_set("dmp", "alpha_x", value=1e-20), r"entry 'dmp': alpha_x: expected at least 0.01"),
        (edge_set("dmp", "tau", value="6"), r"entry 'dmp': tau: expected a number, got '6'"),
        (  # was a ZeroDivisionError
            edge_set("dmp", "alpha_z", value=5e-324),
            r"entry 'dmp': alpha_z = 4.94066e-324 with beta_z = 12: expected gains whose ratio is a finite",
        ),
        (many_kernels, r"entry 'dmp': 1000 kernels for [\d.]+ s; expected at most \d+"),
        (edge_set("duration", value=1e300), r"entry 'duration' = 1e\+300 s: expected at most 3600 s"),
        (no_states, r"entry 'graph': no states"),
        (huge_q, r"Q table: state 0: a value of 1e\+300; expected within"),
        # a state's own action directions and places are checked as strictly as an edge's (they were
        # read with float(): "10" passed for (1, 0), true for 1, a zero vector was kept)
        (state_direction("10"), unit),
        (state_direction([True, False]), unit),
        (state_direction([0.0, 0.0]), unit),
        (state_direction([5.0, 0.0]), unit),
        (state_direction([1e300, 0.0]), unit),  # its squared length overflowed (OverflowError)
        (state_place(["0", 0, 0, 1, 0, 0, 0]), not_pose),
        (state_place([0, 0, 0, True, 0, 0, 0]), not_pose),
        # numpy reads true as 1.0: a goal 1 m up, silently
        (
            edge_set("dmp", "goal_position", "data", value=[True, 0.0, 0.0]),
            r"dmp.goal_position: data\[0\] = true: expected numbers \(dtype float64\)",
        ),
        # the same DOFs in another order: every direction has the right length, but in other axes
        (lambda body: body.update(search=["rz", "z"]), r"edge explored in z rz; expected rz z"),
    ]
    for edit, message in cases:
        path = _graph_edited(skill, tmp_path, edit)
        with pytest.raises(SkillFileError, match=message):
            load_skill(path)


@pytest.mark.parametrize(
    ("position", "quaternion", "expected"),
    [
        ([1.0, 2.0], [1.0, 0.0, 0.0, 0.0], "shape"),  # was an IndexError
        ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0, 5.0], "shape"),  # was cut to four numbers
        ([[0.0, 0.0, 0.0]], [1.0, 0.0, 0.0, 0.0], "shape"),
        ([0.0, 0.0, 0.0], [2.0, 0.0, 0.0, 0.0], "unit quaternion"),  # was accepted
        ([0.0, float("nan"), 0.0], [1.0, 0.0, 0.0, 0.0], "finite"),
    ],
)
def test_a_pose_from_arrays_is_checked(position, quaternion, expected) -> None:
    from takeapart.geometry import Pose

    with pytest.raises(InputError, match=expected):
        Pose.of(position, quaternion)


def test_a_pose_from_arrays_normalises_a_measurements_drift_and_keeps_a_unit_one() -> None:
    from takeapart.geometry import Pose

    drifted = Pose.of([0.0, 0.0, 0.0], [1.0 + 5e-4, 0.0, 0.0, 0.0])  # a backend's drift: taken
    assert drifted.quaternion == (1.0, 0.0, 0.0, 0.0)
    assert Pose.from_list(drifted.to_list()) == drifted  # and it saves and loads back
    q = (0.9238795325112867, 0.0, 0.0, 0.3826834323650898)  # unit to the last bits: kept as it is
    assert Pose.of(np.zeros(3), np.array(q)).quaternion == q
