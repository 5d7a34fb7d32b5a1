"""Typed TOML tables: unknown keys, wrong types and impossible values are refused by name."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pytest

from takeapart.config import dataclass_from_mapping, dataclass_from_table
from takeapart.errors import ConfigError


@dataclass(frozen=True)
class _Example:
    gain: float = 1.0
    count: int = 3
    flag: bool = False
    axes: tuple[str, ...] = ("x",)
    offset: tuple[float, float] = (0.0, 0.0)
    layout: str = field(default="paper", metadata={"relative_path": True, "names": ("paper",)})
    maybe: float | None = None

    def __post_init__(self) -> None:
        if self.gain <= 0:
            raise ValueError(f"gain = {self.gain}: expected a positive number")


def _load(table: dict[str, object]) -> _Example:
    return dataclass_from_table(_Example, table, source=Path("/tmp/tasks/t.toml"), section="scene")


def test_defaults_and_coercion() -> None:
    ex = _load({"gain": 2, "axes": ["x", "y"], "offset": [1, 2.5], "maybe": 3})
    assert ex.gain == 2.0
    assert isinstance(ex.gain, float)
    assert ex.axes == ("x", "y")
    assert ex.offset == (1.0, 2.5)
    assert ex.maybe == 3.0
    assert ex.count == 3


def test_unknown_key_names_file_table_and_choices() -> None:
    with pytest.raises(ConfigError, match=r"t\.toml: \[scene\] unknown key 'gian'.*gain"):
        _load({"gian": 1.0})


@pytest.mark.parametrize(
    ("table", "pattern"),
    [
        ({"gain": "fast"}, r"gain = 'fast': expected a number"),
        ({"count": 2.5}, r"count = 2.5: expected an integer"),
        ({"count": True}, r"count = true: expected an integer"),  # spelled as the file spells it
        ({"flag": 1}, r"flag = 1: expected true or false"),
        ({"axes": "x"}, r"axes = 'x': expected a list of strings"),
        ({"offset": [1.0]}, r"offset = \[1.0\]"),
        ({"offset": [1.0, 2.0, 3.0]}, r"offset = \[1.0, 2.0, 3.0\]: expected a list of 2 numbers"),
    ],
)
def test_wrong_types_are_refused(table: dict[str, object], pattern: str) -> None:
    with pytest.raises(ConfigError, match=pattern):
        _load(table)


def test_a_huge_value_or_key_is_cut_in_the_message() -> None:
    """A wrong value, or an unknown key, of 100 000 characters made a message as long."""
    from takeapart.tasks import task_from_dict

    cases = [
        (lambda: _load({"gain": "x" * 100_000}), "gain = 'xxxxxxxxxxx... (100002 characters): expected a"),
        (lambda: _load({"count": [1] * 50_000}), "count = [1, 1, 1, 1,... (150000 characters): expected"),
        (lambda: _load({"k" * 100_000: 1}), "unknown key 'kkkkkkkkkkk... (100002 characters); expected"),
        (
            lambda: task_from_dict({"learning": {"k" * 1000: 1}}),
            "[learning] unknown key 'kkkkkkkkkkk... (1002 characters); expected one of",
        ),
        (
            lambda: task_from_dict({"task": {"search": ["z"] * 50_000}}),
            "[task] search = ['z', 'z', '... (250000 characters): a DOF is named twice",
        ),
    ]
    for make, expected in cases:
        with pytest.raises(ConfigError) as exc:
            make()
        assert expected in str(exc.value)
        assert len(str(exc.value)) < 300


def test_range_check_gets_file_and_table() -> None:
    with pytest.raises(ConfigError, match=r"t\.toml: \[scene\] gain = -1.0: expected a positive number"):
        _load({"gain": -1})


def test_relative_paths_resolve_against_the_task_file() -> None:
    assert _load({"layout": "paper"}).layout == "paper"  # a name the field knows
    assert _load({"layout": "mazes/a.txt"}).layout == str(Path("/tmp/tasks/mazes/a.txt"))
    assert _load({"layout": "mymaze"}).layout == str(Path("/tmp/tasks/mymaze"))  # beside the task, too


def test_table_must_be_a_table() -> None:
    with pytest.raises(ConfigError, match="must be a table"):
        dataclass_from_table(_Example, [1, 2], source="f.toml", section="scene")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("table", "pattern"),
    [
        ({"gain": float("inf")}, r"gain = inf: expected a finite number"),
        ({"gain": float("-inf")}, r"gain = -inf: expected a finite number"),
        ({"gain": float("nan")}, r"gain = nan: expected a finite number"),
        ({"maybe": float("nan")}, r"maybe = nan: expected a finite number"),
        ({"gain": 10**400}, r"gain = 1000.*: expected a finite number"),
        ({"offset": [float("nan"), 0.0]}, r"offset = \[nan, 0.0\]: expected finite numbers"),
    ],
)
def test_non_finite_numbers_are_refused_by_name(table: dict[str, object], pattern: str) -> None:
    with pytest.raises(ConfigError, match=r"t\.toml: \[scene\] " + pattern):
        _load(table)


def test_fixed_length_lists_say_how_many() -> None:
    @dataclass(frozen=True)
    class Cell:
        cell: tuple[int, int] | None = None
        offset: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    with pytest.raises(ConfigError, match=r"cell = \[1\]: expected a list of 2 integers"):
        dataclass_from_table(Cell, {"cell": [1]}, source="f.toml", section="scene")
    with pytest.raises(ConfigError, match=r"offset = \[0.001, 0, 0\]: expected a list of 4 numbers"):
        dataclass_from_table(Cell, {"offset": [0.001, 0, 0]}, source="f.toml", section="scene")


def test_plain_data_gets_the_same_checks_under_its_own_name() -> None:
    where = "entry 'explorer':"
    assert dataclass_from_mapping(_Example, {"gain": 2}, where=where).gain == 2.0
    with pytest.raises(ConfigError, match=r"^entry 'explorer': must be a mapping, got int$"):
        dataclass_from_mapping(_Example, 5, where=where)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"^entry 'explorer': unknown key 'foo'; expected one of: axes"):
        dataclass_from_mapping(_Example, {"foo": 1}, where=where)
    with pytest.raises(ConfigError, match=r"^entry 'explorer': gain = 'abc': expected a number$"):
        dataclass_from_mapping(_Example, {"gain": "abc"}, where=where)
    with pytest.raises(ConfigError, match=r"^entry 'explorer': gain = -1.0: expected a positive number$"):
        dataclass_from_mapping(_Example, {"gain": -1}, where=where)
    # relative paths are left alone: there is no task file to resolve them against
    assert dataclass_from_mapping(_Example, {"layout": "mazes/a.txt"}, where=where).layout == "mazes/a.txt"


def test_the_safety_limits_have_one_default_for_learning_and_assembly() -> None:
    """A task's [task] limits, the explorer's and the exception strategy's defaults are the same, so
    that a library user who builds them directly gets the limits a task file would give."""
    import inspect

    from takeapart.assembly.executor import ExecutionConfig
    from takeapart.control.explorer import CompliantExplorer
    from takeapart.tasks import TaskSection

    explorer = inspect.signature(CompliantExplorer).parameters
    for name in ("force_limit", "torque_limit"):
        assert getattr(TaskSection(), name) == getattr(ExecutionConfig(), name) == explorer[name].default


@pytest.mark.parametrize(
    ("cls", "kwargs", "message"),
    [
        ("RunSettings", {"episodes": True}, r"episodes = True: expected from 1"),
        ("RunSettings", {"episodes": 2.5}, r"episodes = 2.5: expected from 1"),
        ("RunSettings", {"seed": False}, r"seed = False: expected an integer"),
        ("TaskSection", {"force_limit": True}, r"force_limit = True: expected a finite positive number"),
        ("TaskSection", {"torque_limit": "5"}, r"torque_limit = '5': expected a finite positive number"),
    ],
)
def test_settings_built_in_python_are_held_to_the_task_file_s_types(
    cls: str, kwargs: dict, message: str
) -> None:
    # The task file coerces its values first; a caller constructing these directly once got a bool
    # accepted as a count of roll-outs.
    import takeapart.tasks as tasks

    with pytest.raises(ValueError, match=message):
        getattr(tasks, cls)(**kwargs)


def _config_classes():  # type: ignore[no-untyped-def]
    from takeapart.assembly.executor import ExecutionConfig
    from takeapart.assembly.ilc import ILCConfig
    from takeapart.control.explorer_config import ExplorerConfig
    from takeapart.worlds.sim.params import BulbSceneParams, MazeSceneParams

    return BulbSceneParams, MazeSceneParams, ExplorerConfig, ILCConfig, ExecutionConfig


@pytest.mark.parametrize(
    ("cls_index", "kwargs", "expected"),
    [
        (0, {"clearance": "0.0003"}, "clearance = '0.0003': expected a number"),  # was a TypeError
        (0, {"pins": 2.5}, "pins = 2.5: expected an integer"),  # was accepted
        (0, {"noise_seed": 1.5}, "noise_seed = 1.5: expected an integer"),  # was accepted
        (0, {"offset": None}, "offset = None: expected a list of 4 numbers"),  # was a TypeError on len
        (1, {"cell_size": "0.03"}, "cell_size = '0.03': expected a number"),
        (1, {"start_cell": (1,)}, "start_cell = [1]: expected a list of 2 integers"),  # an unpacking error
        (2, {"probe_force": "3"}, "probe_force = '3': expected a number"),
        (3, {"samples": 200.0}, "samples = 200.0: expected an integer"),
        (4, {"max_retries": True}, "max_retries = true: expected an integer"),
    ],
)
def test_a_configuration_made_in_python_is_held_to_the_task_files_types(cls_index, kwargs, expected) -> None:
    cls = _config_classes()[cls_index]
    with pytest.raises(ValueError, match=expected.replace("[", r"\[").replace("]", r"\]")):
        cls(**kwargs)


def test_a_configuration_made_in_python_takes_numpy_numbers_as_python_ones() -> None:
    # The type check must not refuse what numpy computes (np.int64 counts, np.float32 forces, an
    # array offset), as before it; it stores them as the Python values a file would hold.
    import numpy as np

    bulb, _, explorer, ilc, execution = _config_classes()
    p = bulb(pins=np.int64(3), noise_seed=np.uint32(7), offset=np.zeros(4), friction=np.float32(0.25))
    assert (p.pins, p.noise_seed, p.offset, p.friction) == (3, 7, (0.0, 0.0, 0.0, 0.0), 0.25)
    assert type(p.pins) is int
    assert type(p.friction) is float
    assert explorer(probe_count=np.int64(8), probe_force=np.float32(3.0)).probe_count == 8
    assert ilc(samples=np.int64(200)).samples == 200
    assert execution(max_retries=np.int64(3)).max_retries == 3
    with pytest.raises(ValueError, match=r"pins = 2\.5: expected an integer"):
        bulb(pins=np.float64(2.5))
