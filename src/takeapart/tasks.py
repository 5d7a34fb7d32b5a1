"""Task files: what to learn, in which scene, with which settings (TOML, validated on load).

A task file has up to six tables; every table and every key is optional and takes its documented
default::

    [task]      scene = "bulb" | "maze" | a scene of your own (takeapart.scenes);
                search = the searched DOFs among x y z rx ry rz;
                force_limit (N), torque_limit (N·m): the safety limits of the contact wrench
    [scene]     the scene's parameters (BulbSceneParams / MazeSceneParams)
    [learning]  alpha, gamma, epsilon, rewards (LearningConfig) and the run's episodes and seed
    [explorer]  the compliant explorer's tunable defaults (ExplorerConfig, method.md §4)
    [assembly]  force monitoring and the exception strategy (ExecutionConfig, method.md §5), but for
                the safety limits, which are [task]'s for learning and assembly alike
    [ilc]       the force-profile ILC: gain, Q-filter, deadbands, saturation (ILCConfig, method.md §5)

Learning reads the first four and keeps the last two in the skill, for the assembly (``takeapart
demo``, ``takeapart assemble``, which also takes them from ``--config``), with the safety limits. These
two are kept as the keys given (validated): an assembly changes only those from its defaults, or from
a stored ILC correction's own.

The bundled tasks ``bulb`` and ``maze`` (``takeapart/data/tasks/*.toml``) are found by name; any other
argument is a path. Every error names the file, the table and the key (:class:`ConfigError`).
"""

from __future__ import annotations

import dataclasses
import importlib
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from takeapart.config import MAX_SEED, dataclass_from_table, is_utf8_text, shortened
from takeapart.control.robot import check_safety_limit
from takeapart.errors import ConfigError
from takeapart.learning.hierarchical import LearningConfig
from takeapart.scenes import scene_kind

SEARCH_AXES = ("x", "y", "z", "rx", "ry", "rz")
"""Names of the six DOFs of the TCP in the object frame: translations, then rotations about the axes."""

_EXPLORER = "takeapart.control.explorer_config:ExplorerConfig"
_TABLES = ("task", "scene", "learning", "explorer", "assembly", "ilc")
SAFETY_LIMITS = ("force_limit", "torque_limit")
"""The safety limits: keys of [task], for learning and assembly alike (a skill keeps them), not of
[assembly]."""



def _import(spec: str) -> Any:
    module, _, name = spec.partition(":")
    return getattr(importlib.import_module(module), name)


def scene_params_class(scene: str) -> Any:
    """The parameter dataclass of the scene ``scene`` (:mod:`takeapart.scenes`); raises
    :class:`ConfigError` for an unknown scene."""
    return scene_kind(scene).resolve("params")


@dataclass(frozen=True)
class TaskSection:
    """The ``[task]`` table."""

    scene: str = "bulb"
    """The scene to build: a name of :func:`takeapart.scenes.scene_names`."""
    search: tuple[str, ...] = ("z", "rz")
    """The DOFs the explorer searches (the only prior knowledge the robot is given, paper Sec. V)."""
    force_limit: float = 40.0
    """Safety limit of the contact force magnitude [N]: motion stops and the edge fails above it."""
    torque_limit: float = 5.0
    """Safety limit of the contact torque magnitude [N·m]. A probe that turns the bulb's pins into the
    end of their slot measures up to ~4 N·m for ~30 ms in the simulated casing (an impact, not a
    jam); the Panda's wrist joints take 12 N·m."""

    def __post_init__(self) -> None:
        try:
            scene_kind(self.scene)
        except ConfigError as exc:
            raise ValueError(str(exc)) from None
        if not self.search:
            raise ValueError("search = []: expected at least one of " + " ".join(SEARCH_AXES))
        for axis in self.search:
            if axis not in SEARCH_AXES:
                raise ValueError(f"search: {axis!r} is not a DOF; expected among " + " ".join(SEARCH_AXES))
        if len(set(self.search)) != len(self.search):
            raise ValueError(f"search = {shortened(list(self.search))}: a DOF is named twice")
        for name in SAFETY_LIMITS:
            problem = check_safety_limit(name, getattr(self, name))
            if problem is not None:
                raise ValueError(problem)


MAX_EPISODES = 10_000
"""Most roll-outs (episodes) of a run: a task file's ``[learning] episodes`` and the commands'
``--episodes``."""


@dataclass(frozen=True)
class RunSettings:
    """The run settings kept in the ``[learning]`` table beside :class:`LearningConfig`."""

    episodes: int = 6
    """Roll-outs (episodes) per learning run."""
    seed: int = 0
    """Seed of the run's random generator: the same seed gives the same run."""

    def __post_init__(self) -> None:
        # The task file's values are coerced before they get here; a caller in Python is held to the
        # same types (a bool is not a count, 2.5 roll-outs are none).
        def integer(value: object) -> bool:
            return isinstance(value, int) and not isinstance(value, bool)

        if not (integer(self.episodes) and 1 <= self.episodes <= MAX_EPISODES):
            raise ValueError(f"episodes = {self.episodes!r}: expected from 1 to {MAX_EPISODES}")
        if not (integer(self.seed) and 0 <= self.seed <= MAX_SEED):
            raise ValueError(f"seed = {self.seed!r}: expected an integer from 0 to 2**64 - 1")


@dataclass(frozen=True)
class Task:
    """A loaded, validated task file."""

    name: str
    """The bundled name, or the file's stem."""
    source: str
    """The file it was read from."""
    task: TaskSection
    scene: Any
    """The scene's parameter dataclass (:class:`takeapart.scenes.SceneKind`'s ``params``)."""
    learning: LearningConfig
    run: RunSettings
    explorer: Any
    """The explorer's configuration (``takeapart.control.explorer_config.ExplorerConfig``)."""
    assembly: dict[str, Any] = field(default_factory=dict)
    """The ``[assembly]`` keys given (``takeapart.assembly.executor.ExecutionConfig``), and the safety
    limits where ``[task]`` gives them: what an assembly changes from its defaults and the skill's
    limits."""
    ilc: dict[str, Any] = field(default_factory=dict)
    """The ``[ilc]`` keys given (``takeapart.assembly.ilc.ILCConfig``): what an assembly changes from a
    stored correction's settings, or from the defaults."""
    raw: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)
    """The parsed TOML, for provenance in results."""

    @classmethod
    def defaults(cls) -> Task:
        """A task file with no tables: every setting its default."""
        return task_from_dict({}, source="<defaults>")


def bundled_tasks() -> list[str]:
    """Names of the task files shipped with the package."""
    folder = resources.files("takeapart") / "data" / "tasks"
    return sorted(Path(p.name).stem for p in folder.iterdir() if p.name.endswith(".toml"))


def task_path(name_or_path: str | Path) -> Path:
    """The file of a bundled task name, or the given path."""
    text = str(name_or_path)
    if text in bundled_tasks():
        return Path(str(resources.files("takeapart") / "data" / "tasks" / f"{text}.toml"))
    return Path(text)


def load_task(name_or_path: str | Path) -> Task:
    """Read and validate a task file (bundled name or path); raises :class:`ConfigError`."""
    path = task_path(name_or_path)
    if path.is_dir():
        raise ConfigError(f"{path}: is a folder; expected a TOML task file (or a bundled task name)")
    if path.exists() and not path.is_file():  # a pipe or a device: reading it could block for ever
        raise ConfigError(f"{path}: not a regular file; expected a TOML task file (or a bundled task name)")
    if not path.is_file():
        raise ConfigError(
            f"{path}: no such task file (bundled tasks: {', '.join(bundled_tasks())}, or give a path)"
        )
    if not is_utf8_text(path.stem):  # the task's name, in the skill, the tables and the figures' titles
        shown = os.fsencode(path).decode("utf-8", "backslashreplace")  # its bytes as \xff, not \udcff
        raise ConfigError(
            f"{shown}: its name is not UTF-8 text (it names the task); expected a task file with a "
            "name in UTF-8"
        )
    try:
        data = path.read_bytes()
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise ConfigError(f"{path}: cannot be read ({reason}); expected a readable TOML task file") from None
    try:
        raw = tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a text file (expected a TOML task file)") from None
    except tomllib.TOMLDecodeError as exc:
        hint = " (a skill file? expected a TOML task file)" if path.suffix.lower() == ".json" else ""
        raise ConfigError(f"{path}: not valid TOML{hint}: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{path}: not a task file (nested too deeply); expected TOML tables") from None
    except ValueError as exc:  # e.g. an integer of thousands of digits
        raise ConfigError(f"{path}: not a task file ({exc}); expected TOML of ordinary numbers") from None
    return task_from_dict(raw, source=path)


def task_from_dict(raw: dict[str, Any], *, source: str | Path = "<task>") -> Task:
    """Validate a parsed task (as from TOML)."""
    outside = [name for name, value in raw.items() if not isinstance(value, Mapping)]
    if outside:  # a key before the first table (`scene = "maze"` above [task]) is in none
        name = outside[0]
        if name in _TABLES:
            got = type(raw[name]).__name__
            if isinstance(raw[name], list):  # [[scene]], an array of tables
                raise ConfigError(f"{source}: [{name}] must be a table, got {got}")
            hint = ": put it under [task]" if name == "scene" else ""
            raise ConfigError(
                f"{source}: [{name}] must be a table, got {got} (a key written above the first table "
                f"belongs to none{hint})"
            )
        raise ConfigError(
            f"{source}: key {name!r} is outside any table; expected it under one of: "
            + ", ".join(f"[{t}]" for t in _TABLES)
        )
    unknown = sorted(set(raw) - set(_TABLES))
    if unknown:
        raise ConfigError(f"{source}: unknown table [{unknown[0]}]; expected: {', '.join(_TABLES)}")
    task = dataclass_from_table(TaskSection, raw.get("task", {}), source=source, section="task")
    try:
        scene_cls = scene_params_class(task.scene)
    except ConfigError as exc:  # a scene of one's own whose parameters cannot be had
        raise ConfigError(f"{source}: [task] scene = {task.scene!r}: {exc}") from None
    scene = dataclass_from_table(scene_cls, raw.get("scene", {}), source=source, section="scene")
    learning_raw = raw.get("learning", {})  # a table: the keys outside any were refused above
    run_keys = {f.name for f in dataclasses.fields(RunSettings)}
    known = run_keys | {f.name for f in dataclasses.fields(LearningConfig)}
    unknown = sorted(set(learning_raw) - known)
    if unknown:
        raise ConfigError(
            f"{source}: [learning] unknown key {shortened(unknown[0])}; expected one of: "
            f"{', '.join(sorted(known))}"
        )
    learning_table = dict(learning_raw)
    run_table = {k: learning_table.pop(k) for k in sorted(run_keys) if k in learning_table}
    run = dataclass_from_table(RunSettings, run_table, source=source, section="learning")
    learning = dataclass_from_table(LearningConfig, learning_table, source=source, section="learning")
    explorer = dataclass_from_table(
        _import(_EXPLORER), raw.get("explorer", {}), source=source, section="explorer"
    )
    assembly, ilc = _assembly_tables(raw, source)
    limits = {k: getattr(task, k) for k in SAFETY_LIMITS if k in raw.get("task", {})}
    name = Path(source).stem
    return Task(name, str(source), task, scene, learning, run, explorer, {**assembly, **limits}, ilc, raw)


def _assembly_tables(raw: dict[str, Any], source: str | Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """The keys given in ``[assembly]`` and ``[ilc]``, validated (with the defaults of the others)."""

    def given(cls: Any, section: str) -> dict[str, Any]:
        if section not in raw:
            return {}
        table = raw[section]
        config = dataclass_from_table(cls, table, source=source, section=section)
        return {key: getattr(config, key) for key in table}

    table = raw.get("assembly")
    limits = sorted(set(SAFETY_LIMITS) & set(table)) if isinstance(table, Mapping) else []
    if limits:
        raise ConfigError(
            f"{source}: [assembly] {limits[0]}: expected in [task] (the safety limits hold for learning "
            "and assembly alike)"
        )
    assembly: dict[str, Any] = {}
    ilc: dict[str, Any] = {}
    if "assembly" in raw:
        from takeapart.assembly.executor import ExecutionConfig

        assembly = given(ExecutionConfig, "assembly")
    if "ilc" in raw:
        from takeapart.assembly.ilc import ILCConfig

        ilc = given(ILCConfig, "ilc")
    return assembly, ilc
