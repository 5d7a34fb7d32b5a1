"""The scenes takeapart learns and assembles in: one registry entry a scene, all that the commands need.

A :class:`SceneKind` names, by reference, the scene's parameter dataclass (a task file's ``[scene]``
table), its MuJoCo builder, its point-mass analogue (``--world pointmass``), where a run may start, the
plane its pictures are drawn in and the demo's displacement of its fixed part. The two scenes of the
paper are bundled; a scene of your own is added without editing the package:

- from Python, :func:`register_scene` (``register_scene("peg", SceneKind(params=..., build=...))``);
- for the command line, an entry point of an installed package in the group ``takeapart.scenes``,
  named as the scene, whose object is its :class:`SceneKind` (``peg = "mypkg.scenes:PEG"`` under
  ``[project.entry-points."takeapart.scenes"]`` of its ``pyproject.toml``), loaded when a task first
  names it.

References are ``"module:name"`` strings, imported when used, or the objects themselves: this module
imports no MuJoCo (task files are read without it), and a :class:`SceneKind` of strings and
module-level objects pickles, so the parallel runs of ``takeapart learn`` get it too.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.metadata
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from takeapart.errors import ConfigError
from takeapart.geometry import MAX_PART_DISPLACEMENT, MAX_PART_TURN_DEG, Pose, is_real

__all__ = [
    "ENTRY_POINT_GROUP",
    "Plane",
    "SceneKind",
    "build_scene",
    "register_scene",
    "scene_kind",
    "scene_names",
]

ENTRY_POINT_GROUP = "takeapart.scenes"
"""The entry-point group in which installed packages offer scenes (name: the scene's; object: its
:class:`SceneKind`)."""

Ref = str | Callable[..., Any]
"""A ``"module:name"`` reference, imported when first used, or the object itself."""

_TRANSLATIONS = ("x", "y", "z")
_ROTATIONS = ("rx", "ry", "rz")
_NAME = re.compile(r"[a-z][a-z0-9_-]*")
_REF = re.compile(r"[A-Za-z_][\w.]*:[A-Za-z_]\w*")


@dataclass(frozen=True)
class Plane:
    """The plane a scene's graph is drawn in (``graph.png``): two of the object frame's six DOFs.

    A translation is drawn in mm, a rotation in degrees (the angle of the part's rotation about that
    axis, exact for a rotation about the one axis, as the bulb's about z). ``relative``: from the start
    (the bulb's casing gap, unrolled), else as they are in the object frame (the maze's plate).
    """

    u: str = "x"
    v: str = "y"
    relative: bool = False

    def __post_init__(self) -> None:
        for name in ("u", "v"):
            axis = getattr(self, name)
            if axis not in _TRANSLATIONS + _ROTATIONS:
                raise ValueError(f"Plane.{name} = {axis!r}: expected one of x y z rx ry rz")
        if self.u == self.v:
            raise ValueError(f"Plane(u={self.u!r}, v={self.v!r}): expected two different DOFs")

    def coordinates(self, pose: Pose, start: Pose) -> tuple[float, float]:
        """``pose`` in the plane: (u, v) in mm or degrees, from ``start`` if :attr:`relative`."""
        return self._value(self.u, pose, start), self._value(self.v, pose, start)

    def labels(self) -> tuple[str, str]:
        """The axis labels of the picture."""
        return self._label(self.u), self._label(self.v)

    @property
    def equal_aspect(self) -> bool:
        """Both axes lengths (a map, drawn to scale)."""
        return self.u in _TRANSLATIONS and self.v in _TRANSLATIONS

    def _value(self, axis: str, pose: Pose, start: Pose) -> float:
        if axis in _TRANSLATIONS:
            i = _TRANSLATIONS.index(axis)
            value = 1e3 * float(pose.position[i])
            return value - 1e3 * float(start.position[i]) if self.relative else value
        i = 1 + _ROTATIONS.index(axis)
        angle = 2.0 * math.atan2(pose.quaternion[i], pose.quaternion[0])
        if self.relative:
            angle -= 2.0 * math.atan2(start.quaternion[i], start.quaternion[0])
        return math.degrees(math.remainder(angle, 2.0 * math.pi))

    def _label(self, axis: str) -> str:
        start = " from the start" if self.relative else ""
        if axis in _TRANSLATIONS:
            return f"{axis}{start} [mm]"
        return f"rotation about {axis[1]}{start} [deg]"


@dataclass(frozen=True)
class SceneKind:
    """What takeapart needs of one scene (docs/extending.md, "A MuJoCo scene of your own")."""

    params: Ref
    """Its parameter dataclass (frozen; validated in ``__post_init__``; imports no MuJoCo): a task
    file's ``[scene]`` table fills it, a skill stores it."""
    build: Ref
    """``build(params) -> worlds.sim.scene.Scene``: the compiled MuJoCo scene."""
    pointmass: Ref | None = None
    """``pointmass(params) -> worlds.pointmass.ConstraintGeometry``: the point-mass analogue (``--world
    pointmass``); None: that world is refused for this scene, by name."""
    start_cells: Ref | None = None
    """``start_cells(params) -> list of cells``: where ``takeapart learn`` may start a run, one drawn
    per run, when the parameters' ``start_cell`` is None (which the parameters must then have: the
    maze's). None: every run starts where the scene does."""
    plane: Plane = field(default_factory=Plane)
    """The plane of ``graph.png``."""
    demo_offset: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    """The demo's displacement of the fixed part after learning (dx, dy, dz [m], rz [deg]), within what
    the fit takes; the default: none."""

    def __post_init__(self) -> None:
        for name in ("params", "build", "pointmass", "start_cells"):
            ref = getattr(self, name)
            if ref is None and name in ("pointmass", "start_cells"):
                continue
            if isinstance(ref, str):
                if not _REF.fullmatch(ref):
                    raise ValueError(f"SceneKind.{name} = {ref!r}: expected a 'module:name' reference")
            elif not callable(ref):
                raise ValueError(
                    f"SceneKind.{name} = {ref!r}: expected a 'module:name' reference or a callable"
                )
        if not isinstance(self.plane, Plane):
            raise ValueError(f"SceneKind.plane = {self.plane!r}: expected a takeapart.scenes.Plane")
        if isinstance(self.demo_offset, list):  # as a TOML or JSON file would give it
            object.__setattr__(self, "demo_offset", tuple(self.demo_offset))
        offset = self.demo_offset
        if not (
            isinstance(offset, tuple)
            and len(offset) == 4
            and all(
                is_real(v) and math.isfinite(v) for v in offset
            )
        ):
            raise ValueError(f"SceneKind.demo_offset = {offset!r}: expected (dx, dy, dz [m], rz [deg])")
        if max(abs(v) for v in offset[:3]) > MAX_PART_DISPLACEMENT or abs(offset[3]) > MAX_PART_TURN_DEG:
            raise ValueError(
                f"SceneKind.demo_offset = {offset!r}: expected dx, dy, dz within "
                f"±{MAX_PART_DISPLACEMENT:g} m and rz within ±{MAX_PART_TURN_DEG:g}° (what the scenes take)"
            )

    def resolve(self, name: str) -> Any:
        """The object the field ``name`` refers to (imported now if a reference); None if unset.
        :class:`ConfigError` if a reference cannot be imported, or is not a callable (for ``params``,
        a dataclass)."""
        ref = getattr(self, name)
        if ref is None:
            return None
        obj = ref
        if isinstance(ref, str):
            module, _, attr = ref.partition(":")
            try:
                obj = getattr(importlib.import_module(module), attr)
            except Exception as exc:  # whatever the module's import raises: named, in one line
                raise ConfigError(f"scene {name} {ref!r} cannot be imported: {_one_line(exc)}") from None
        if name == "params" and not (isinstance(obj, type) and dataclasses.is_dataclass(obj)):
            raise ConfigError(f"scene params {ref!r} is not a dataclass; expected the parameters' class")
        if not callable(obj):
            raise ConfigError(f"scene {name} {ref!r} is a {type(obj).__name__}; expected a callable")
        return obj


_BULB = SceneKind(
    params="takeapart.worlds.sim.params:BulbSceneParams",
    build="takeapart.worlds.sim.bulb_scene:build_bulb_scene",
    pointmass="takeapart.scenes:_bulb_analogue",
    plane=Plane("rz", "z", relative=True),  # Fig. 5 top: the casing gap unrolled
    # the casing 0.5 mm and 1° off: the fit takes 0.3 mm of radial clearance and ±1.52° of channel play
    demo_offset=(0.0005, 0.0, 0.0, 1.0),
)
_MAZE = SceneKind(
    params="takeapart.worlds.sim.params:MazeSceneParams",
    build="takeapart.worlds.sim.maze_scene:build_maze_scene",
    pointmass="takeapart.scenes:_maze_analogue",
    start_cells="takeapart.scenes:_maze_start_cells",
    plane=Plane("x", "y"),  # Fig. 4: over the maze
    # the plate 0.3 mm off (0.5 mm groove clearance; a turn about the plate's corner would move its far
    # walls by millimetres)
    demo_offset=(0.0003, 0.0, 0.0, 0.0),
)

_REGISTRY: dict[str, SceneKind] = {"bulb": _BULB, "maze": _MAZE}


def register_scene(name: str, kind: SceneKind, *, replace: bool = False) -> None:
    """Make the scene ``kind`` known as ``name`` (lower case, digits, ``-`` and ``_``): task files may
    then name it in ``[task] scene``. A name already taken is refused unless ``replace``."""
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ValueError(f"scene name {name!r}: expected lower-case letters, digits, '-' or '_'")
    if not isinstance(kind, SceneKind):
        raise ValueError(f"scene {name!r}: expected a takeapart.scenes.SceneKind, got {type(kind).__name__}")
    if name in _REGISTRY and not replace and _REGISTRY[name] != kind:
        raise ValueError(f"scene {name!r} is already registered; pass replace=True to replace it")
    _REGISTRY[name] = kind


def _one_line(exc: BaseException) -> str:
    """An exception as one line: its type, and its message with the line breaks folded."""
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _offered(*, valid: bool = True) -> dict[str, importlib.metadata.EntryPoint]:
    """The scenes installed packages offer (group :data:`ENTRY_POINT_GROUP`), by name, not loaded;
    ``valid``: only those under a name a task can give."""
    return {
        ep.name: ep
        for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)
        if not valid or _NAME.fullmatch(ep.name)
    }


def scene_names() -> tuple[str, ...]:
    """The names of the scenes known: the bundled ones, those registered, those of entry points."""
    return (*_REGISTRY, *(name for name in _offered() if name not in _REGISTRY))


def scene_kind(name: object) -> SceneKind:
    """The registry entry of the scene ``name``, loaded from its entry point if an installed package
    offers it; :class:`ConfigError` naming the known scenes if none is ``name``."""
    if isinstance(name, str) and name in _REGISTRY:
        return _REGISTRY[name]
    ep = _offered().get(name) if isinstance(name, str) else None
    if ep is None:
        odd = _offered(valid=False).get(name) if isinstance(name, str) else None
        if odd is not None:
            raise ConfigError(
                f"scene = {name!r}: an installed package offers it (entry point {odd.value!r}), but a "
                "scene's name is lower-case letters, digits, '-' and '_'; expected one of "
                + ", ".join(scene_names())
            )
        raise ConfigError(f"scene = {name!r}: expected one of {', '.join(scene_names())}")
    try:
        kind = ep.load()
    except Exception as exc:  # whatever the package's import raises: named, in one line
        raise ConfigError(
            f"scene {ep.name!r} (entry point {ep.value!r}) cannot be loaded: {_one_line(exc)}"
        ) from None
    try:
        register_scene(ep.name, kind)
    except ValueError as exc:
        raise ConfigError(f"entry point {ep.value!r}: {exc}") from None
    return kind


def build_scene(name: str, params: Any = None) -> Any:
    """The compiled MuJoCo scene ``name`` (a ``worlds.sim.scene.Scene``) from its parameters (default:
    the parameter dataclass's defaults)."""
    kind = scene_kind(name)
    if params is None:
        params = kind.resolve("params")()
    return kind.resolve("build")(params)


# -- the bundled scenes' point-mass analogues and start cells ------------------------------------------


def _bulb_analogue(params: Any) -> Any:
    from takeapart.worlds.pointmass import bulb_slot

    return bulb_slot(
        lock_angle_deg=params.lock_angle_deg,
        dead_end_deg=params.dead_end_angle_deg,
        clearance=params.clearance,
        exit_height=params.insert_depth,
    )


def _maze_analogue(params: Any) -> Any:
    from takeapart.worlds.gridmaze import load_layout
    from takeapart.worlds.pointmass import grid_maze

    layout = load_layout(params.layout)
    # The pin's free space in a groove of the MuJoCo scene: 2 × clearance across.
    return grid_maze(
        layout.rows, start_cell=params.start_cell, pitch=params.cell_size, corridor=2.0 * params.clearance
    )


def _maze_start_cells(params: Any) -> list[tuple[int, int]]:
    from takeapart.worlds.gridmaze import load_layout

    layout = load_layout(params.layout)
    exits = set(layout.exits)
    return [c for c in layout.corridor_cells if c not in exits]
