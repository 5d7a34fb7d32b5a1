"""The registry of scenes: a scene of one's own is registered, not written into the package."""

from __future__ import annotations

import dataclasses
import importlib.metadata
import math

import pytest

from takeapart import scenes
from takeapart.errors import ConfigError, InputError
from takeapart.geometry import Pose
from takeapart.scenes import Plane, SceneKind, register_scene, scene_kind, scene_names
from takeapart.tasks import task_from_dict


@pytest.fixture(autouse=True)
def own_registry(monkeypatch: pytest.MonkeyPatch) -> None:
    """Each test registers into a copy: the bundled registry is left as it was."""
    monkeypatch.setattr(scenes, "_REGISTRY", dict(scenes._REGISTRY))


def _turned(deg: float, z: float) -> Pose:
    a = math.radians(deg)
    return Pose.of((0.0, 0.0, z), (math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)))


def test_the_bundled_scenes_and_their_planes() -> None:
    assert scene_names()[:2] == ("bulb", "maze")
    start = _turned(10.0, 0.002)
    bulb = scene_kind("bulb").plane
    assert bulb.coordinates(_turned(40.0, 0.007), start) == pytest.approx((30.0, 5.0))
    assert bulb.labels() == ("rotation about z from the start [deg]", "z from the start [mm]")
    assert not bulb.equal_aspect
    maze = scene_kind("maze").plane
    pose = Pose.of((0.03, -0.06, 0.001), (1.0, 0.0, 0.0, 0.0))
    assert maze.coordinates(pose, start) == pytest.approx((30.0, -60.0))  # the plate's own frame
    assert maze.labels() == ("x [mm]", "y [mm]")
    assert maze.equal_aspect


def test_a_turn_past_half_a_revolution_is_drawn_the_short_way() -> None:
    plane = Plane("rz", "z", relative=True)
    u, _ = plane.coordinates(_turned(170.0, 0.0), _turned(-170.0, 0.0))
    assert u == pytest.approx(-20.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"params": "no colon"}, "SceneKind.params = 'no colon': expected a 'module:name' reference"),
        ({"build": 5}, "SceneKind.build = 5: expected a 'module:name' reference or a callable"),
        ({"plane": ("x", "y")}, "SceneKind.plane = .*: expected a takeapart.scenes.Plane"),
        ({"demo_offset": (0.0, 0.0, 0.0)}, r"SceneKind.demo_offset = .*: expected \(dx, dy, dz \[m\], rz"),
        ({"demo_offset": (0.0, 0.0, math.nan, 0.0)}, "SceneKind.demo_offset = .*: expected"),
        # beyond what the scenes take: it failed only after the demo's learning (was accepted here)
        ({"demo_offset": (1.0, 0.0, 0.0, 0.0)}, r"expected dx, dy, dz within ±0\.01 m and rz within ±10°"),
        ({"demo_offset": (0.0, 0.0, 0.0, -11.0)}, r"and rz within ±10°"),
    ],
)
def test_a_wrong_scene_kind_is_refused_by_field(kwargs: dict[str, object], message: str) -> None:
    fields = {"params": "m:P", "build": "m:build", **kwargs}
    with pytest.raises(ValueError, match=message):
        SceneKind(**fields)  # type: ignore[arg-type]


def test_a_wrong_plane_is_refused() -> None:
    with pytest.raises(ValueError, match=r"Plane\.u = 'w': expected one of x y z rx ry rz"):
        Plane("w", "y")
    with pytest.raises(ValueError, match="expected two different DOFs"):
        Plane("z", "z")


def test_register_scene_refuses_a_bad_name_or_a_taken_one() -> None:
    peg = dataclasses.replace(scene_kind("bulb"), demo_offset=(0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="scene name 'Peg scene': expected lower-case letters"):
        register_scene("Peg scene", peg)
    with pytest.raises(ValueError, match=r"scene 'peg': expected a takeapart\.scenes\.SceneKind, got dict"):
        register_scene("peg", {"params": "m:P"})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="scene 'bulb' is already registered; pass replace=True"):
        register_scene("bulb", peg)
    register_scene("bulb", scene_kind("bulb"))  # the same entry again is no change
    register_scene("peg", peg)
    register_scene("peg", peg, replace=True)
    assert scene_kind("peg") is peg


def test_an_unknown_scene_names_the_known_ones() -> None:
    with pytest.raises(ConfigError, match=r"^scene = 'peg': expected one of bulb, maze$"):
        scene_kind("peg")
    with pytest.raises(ConfigError, match=r"<t>: \[task\] scene = 'peg': expected one of bulb, maze"):
        task_from_dict({"task": {"scene": "peg"}}, source="<t>")


def test_a_reference_that_does_not_import_is_named() -> None:
    register_scene("peg", SceneKind(params="takeapart.no_such_module:Params", build="m:build"))
    with pytest.raises(
        ConfigError, match=r"scene params 'takeapart\.no_such_module:Params' cannot be imported"
    ):
        task_from_dict({"task": {"scene": "peg"}})


def test_a_registered_scene_is_learned_as_its_original_also_in_parallel_workers() -> None:
    # The bulb registered again under another name learns run for run as the bulb: every step goes
    # through the registry. With two jobs the runs are in worker processes, which know only the bundled
    # scenes of their own: learn_task hands them the entry.
    from takeapart.experiments.disassembly_learning import learn_task, summary_from_results

    register_scene("bulb-copy", dataclasses.replace(scene_kind("bulb"), demo_offset=(0.0, 0.0, 0.0, 0.0)))
    table = {"search": ["z", "rz"]}
    runs = {}
    for name, jobs in (("bulb", 1), ("bulb-copy", 2)):
        task = task_from_dict({"task": {"scene": name, **table}, "learning": {"max_actions": 30}})
        results = learn_task(task, runs=2, episodes=2, seed=3, jobs=jobs, world="pointmass")
        assert results.scene == name
        summary = summary_from_results(results)
        del summary["wall_time_s"]
        runs[name] = summary
        assert all(summary["success"])
    assert runs["bulb-copy"] == runs["bulb"]


def test_a_scene_of_an_installed_package_is_found_by_its_entry_point(monkeypatch: pytest.MonkeyPatch) -> None:
    offered = [
        importlib.metadata.EntryPoint("peg", "takeapart.scenes:_BULB", scenes.ENTRY_POINT_GROUP),
        importlib.metadata.EntryPoint("broken", "takeapart.no_such_module:PEG", scenes.ENTRY_POINT_GROUP),
        importlib.metadata.EntryPoint("Not A Name", "takeapart.scenes:_BULB", scenes.ENTRY_POINT_GROUP),
    ]

    def entry_points(*, group: str) -> list[importlib.metadata.EntryPoint]:
        assert group == "takeapart.scenes"
        return offered

    monkeypatch.setattr(importlib.metadata, "entry_points", entry_points)
    assert scene_names() == ("bulb", "maze", "peg", "broken")  # named, not loaded; no task could give
    # "Not A Name"
    assert "peg" not in scenes._REGISTRY
    assert scene_kind("peg") is scenes._BULB  # a broken offer does not stop another
    assert "peg" in scenes._REGISTRY
    assert task_from_dict({"task": {"scene": "peg"}}).task.scene == "peg"
    with pytest.raises(
        ConfigError, match=r"^scene 'broken' \(entry point 'takeapart.no_such_module:PEG'\) cannot be "
    ):
        scene_kind("broken")
    with pytest.raises(ConfigError, match=r"^scene = 'car': expected one of bulb, maze, peg, broken$"):
        scene_kind("car")


def test_an_entry_point_that_is_not_a_scene_kind_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    offered = [importlib.metadata.EntryPoint("peg", "takeapart.scenes:scene_names", scenes.ENTRY_POINT_GROUP)]
    monkeypatch.setattr(importlib.metadata, "entry_points", lambda *, group: offered)
    with pytest.raises(
        ConfigError, match=r"entry point 'takeapart\.scenes:scene_names': scene 'peg': expected"
    ):
        scene_kind("peg")


def test_a_start_cell_for_a_scene_without_start_cells_is_refused() -> None:
    from takeapart.experiments.disassembly_learning import build_robot

    task = task_from_dict({"task": {"scene": "bulb"}})
    with pytest.raises(InputError, match=r"start_cell = \(1, 2\): the scene 'bulb' has no start cells"):
        build_robot(task, "pointmass", start_cell=(1, 2), seed=0)


def test_a_reference_whose_module_fails_or_that_is_no_class_is_named_in_one_line(
    tmp_path, monkeypatch
) -> None:
    (tmp_path / "raising_scene.py").write_text("raise RuntimeError('the driver is not installed')\n")
    (tmp_path / "not_a_class.py").write_text("P = {'depth': 1}\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    register_scene("raising", SceneKind(params="raising_scene:P", build="m:build"))
    register_scene("dict", SceneKind(params="not_a_class:P", build="m:build"))
    with pytest.raises(
        ConfigError,
        match=r"^t\.toml: \[task\] scene = 'raising': scene params 'raising_scene:P' cannot be imported: "
        "RuntimeError: the driver is not installed$",
    ):
        task_from_dict({"task": {"scene": "raising"}}, source="t.toml")
    with pytest.raises(ConfigError, match=r"scene params 'not_a_class:P' is not a dataclass; expected"):
        task_from_dict({"task": {"scene": "dict"}}, source="t.toml")
    register_scene("number", SceneKind(params=scenes._BULB.params, build="math:pi"))
    with pytest.raises(ConfigError, match=r"^scene build 'math:pi' is a float; expected a callable$"):
        scene_kind("number").resolve("build")


def test_a_demo_offset_may_be_a_list() -> None:
    kind = SceneKind(params="m:P", build="m:b", demo_offset=[0.001, 0, 0, 2])  # type: ignore[arg-type]
    assert kind.demo_offset == (0.001, 0, 0, 2)


def test_start_cells_need_a_start_cell_field_and_a_cell() -> None:
    from takeapart.experiments.disassembly_learning import learn_task

    bulb = scene_kind("bulb")
    register_scene("no-field", dataclasses.replace(bulb, start_cells="takeapart.scenes:_maze_start_cells"))
    register_scene("no-cell", dataclasses.replace(scene_kind("maze"), start_cells=lambda params: []))
    task = task_from_dict({"task": {"scene": "no-field"}})
    with pytest.raises(
        InputError,
        match=r"^scene 'no-field' draws its runs' start cells .* its parameters "
        "BulbSceneParams have no start_cell field",
    ):
        learn_task(task, runs=1, episodes=1, seed=0, world="pointmass")
    task = task_from_dict({"task": {"scene": "no-cell", "search": ["x", "y"]}})
    with pytest.raises(
        InputError, match=r"^scene 'no-cell': start_cells\(params\) gave no cell to start from$"
    ):
        learn_task(task, runs=1, episodes=1, seed=0, world="pointmass")


def test_a_scene_without_a_point_mass_is_refused_before_any_run_starts(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from takeapart.experiments import disassembly_learning as dl

    def no_run(*args: object, **kwargs: object) -> None:
        raise AssertionError("a run was started")

    monkeypatch.setattr(dl, "learn_run", no_run)  # the refusal must come first (before any worker)
    register_scene("peg", dataclasses.replace(scene_kind("bulb"), pointmass=None))
    task = task_from_dict({"task": {"scene": "peg"}})
    with pytest.raises(InputError, match="scene 'peg' has no point-mass analogue"):
        dl.learn_task(task, runs=2, episodes=1, seed=0, jobs=1, world="pointmass")


def _one_run():
    """A learning run's result with two states and one edge, for the pictures."""
    import numpy as np

    from takeapart.experiments.disassembly_learning import RunResult

    return RunResult(
        index=0,
        seed=0,
        start=(),
        actions=(1,),
        reached=(True,),
        state_kinds={"start": 1, "target": 1},
        greedy_path_length=1,
        shortest_path_length=1,
        greedy_optimal_after=1,
        peak_force=1.0,
        peak_torque=0.1,
        sim_time=1.0,
        wall_time=1.0,
        robot_resets=1,
        retraced_returns=0,
        statement="",
        states=((0, "start", (0.0, 0.0)), (1, "target", (0.0, 12.0))),
        edges=((0, 1, np.array([[0.0, 0.0], [0.0, 12.0]])),),
    )


def test_a_bundled_free_space_is_drawn_only_in_its_own_plane() -> None:
    # The bulb's casing gap is drawn in (rotation about z, z); a scene that reuses the bulb's builder
    # with another plane draws its states there, and not over the gap drawn in the other plane.

    from takeapart.experiments.disassembly_learning import LearningResults
    from takeapart.experiments.learning_plots import plot_state_graph
    from takeapart.worlds.sim.bulb_scene import BulbSlot

    outline = ((0.0, -0.001), (30.0, -0.001), (30.0, 0.01), (0.0, 0.01))
    slot = BulbSlot((0.0, 0.0), (30.0, 0.0), (30.0, 0.01), None, outline, 1.5, 0.0003, 0.01)
    run = _one_run()
    register_scene("bulb-xz", dataclasses.replace(scene_kind("bulb"), plane=Plane("x", "z", relative=True)))
    drawn = {}
    for scene in ("bulb", "bulb-xz"):
        results = LearningResults("t", scene, "sim", 1, 0, (run,), free_space=slot)
        ax = plot_state_graph(results).axes[0]
        drawn[scene] = [p.get_label() for p in ax.patches]
        assert ax.get_xlabel() == scene_kind(scene).plane.labels()[0]
    assert "casing gap" in drawn["bulb"]
    assert "casing gap" not in drawn["bulb-xz"]


def test_a_free_space_of_ones_own_is_not_drawn_whatever_its_attributes() -> None:
    # A free space with a `layout` was handed to the maze's drawing (which crashed on it).
    from types import SimpleNamespace

    from takeapart.experiments.disassembly_learning import LearningResults
    from takeapart.experiments.learning_plots import plot_state_graph

    register_scene("mine", SceneKind(params="m:P", build="m:b"))
    run = _one_run()
    for fs in (SimpleNamespace(layout=[[0, 1]]), SimpleNamespace(outline=5), SimpleNamespace(boxes=None)):
        ax = plot_state_graph(LearningResults("t", "mine", "sim", 1, 0, (run,), free_space=fs)).axes[0]
        assert not ax.patches


def test_an_exception_of_several_lines_is_named_in_one(tmp_path, monkeypatch) -> None:
    (tmp_path / "multi_line.py").write_text("raise RuntimeError('line one\\nline two')\n")
    (tmp_path / "silent.py").write_text("raise KeyError()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    register_scene("multi", SceneKind(params="multi_line:P", build="m:b"))
    register_scene("silent", SceneKind(params="silent:P", build="m:b"))
    with pytest.raises(ConfigError) as exc:
        scene_kind("multi").resolve("params")
    assert str(exc.value) == "scene params 'multi_line:P' cannot be imported: RuntimeError: line one line two"
    with pytest.raises(ConfigError, match=r"^scene params 'silent:P' cannot be imported: KeyError$"):
        scene_kind("silent").resolve("params")


def test_an_entry_point_under_a_name_no_task_can_give_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    offered = [importlib.metadata.EntryPoint("Peg", "takeapart.scenes:_BULB", scenes.ENTRY_POINT_GROUP)]
    monkeypatch.setattr(importlib.metadata, "entry_points", lambda *, group: offered)
    assert scene_names() == ("bulb", "maze")
    with pytest.raises(ConfigError, match=r"^scene = 'Peg': an installed package offers it \(entry point "):
        scene_kind("Peg")
