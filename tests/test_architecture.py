"""The arrows of architecture.md point down only: no module imports a layer above its own (imports
inside functions included), and nothing below the command line imports MuJoCo but the simulated worlds."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

import takeapart

PACKAGE = Path(takeapart.__file__).parent
LAYERS = ("primitives", "learning", "control", "assembly", "worlds", "experiments", "commands", "cli")
"""Top-level parts of the package checked here; the rest (errors, geometry, config, io, progress, tasks,
scenes, skill) are shared utilities and the configuration, which tasks, scenes and skill sit above
worlds for."""

FORBIDDEN: dict[str, frozenset[str]] = {
    "primitives": frozenset(LAYERS) - {"primitives"}
    | {"tasks", "scenes", "skill", "geometry", "errors", "config", "io", "progress", "mujoco"},
    "learning": frozenset({"control", "assembly", "worlds", "experiments", "commands", "cli"})
    | {"tasks", "scenes", "skill", "mujoco"},
    "control": frozenset(
        {"assembly", "worlds", "experiments", "commands", "cli", "tasks", "scenes", "skill", "mujoco"}
    ),
    "assembly": frozenset({"worlds", "experiments", "commands", "cli", "tasks", "scenes", "skill", "mujoco"}),
    "worlds": frozenset({"assembly", "experiments", "commands", "cli", "tasks", "scenes", "skill"}),
    "tasks": frozenset({"experiments", "commands", "cli", "mujoco"}),
    "scenes": frozenset({"experiments", "commands", "cli", "mujoco"}),
    "skill": frozenset({"experiments", "commands", "cli", "mujoco"}),
    "experiments": frozenset({"commands", "cli"}),
}
"""Per layer, what it must never import (architecture.md: primitives nothing of the project but itself;
learning no physics; control no MuJoCo and no worlds; nothing imports cli or experiments from below)."""


def _imports(path: Path, root: Path = PACKAGE.parent) -> set[str]:
    """The first part below ``takeapart`` of every project import in the file (or ``mujoco``): absolute
    (``import takeapart.x``, ``from takeapart.x import y``, ``from takeapart import x``) and relative."""
    package = list(path.relative_to(root).with_suffix("").parts[:-1])  # e.g. takeapart, worlds
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module.split(".") if node.module else []
            if node.level:  # relative: from the file's package up level - 1 folders
                base = package[: len(package) - node.level + 1] + base
            if base == ["takeapart"]:  # from takeapart import worlds, tasks
                names = [f"takeapart.{alias.name}" for alias in node.names]
            else:
                names = [".".join(base)]
        for name in names:
            parts = name.split(".")
            if parts[0] == "mujoco":
                found.add("mujoco")
            elif parts[0] == "takeapart" and len(parts) > 1:
                found.add(parts[1])
    return found


def _modules(layer: str) -> list[Path]:
    folder = PACKAGE / layer
    return sorted(folder.rglob("*.py")) if folder.is_dir() else [PACKAGE / f"{layer}.py"]


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_no_layer_imports_one_above_it(layer: str) -> None:
    modules = _modules(layer)
    assert modules, layer
    wrong = {
        str(path.relative_to(PACKAGE)): sorted(_imports(path) & FORBIDDEN[layer])
        for path in modules
        if _imports(path) & FORBIDDEN[layer]
    }
    assert not wrong, wrong


def test_only_the_simulated_worlds_import_mujoco() -> None:
    users = {
        str(path.relative_to(PACKAGE))
        for path in PACKAGE.rglob("*.py")
        if "mujoco" in _imports(path) and "sim" not in path.relative_to(PACKAGE).parts
    }
    assert not users, users


def test_the_check_sees_every_form_of_import(tmp_path: Path) -> None:
    """Inside a function, ``from takeapart import x``, and relative imports."""
    module = tmp_path / "takeapart" / "control" / "m.py"
    module.parent.mkdir(parents=True)
    module.write_text(
        "def f():\n    from takeapart.worlds.sim import build_scene\n    import mujoco\n"
        "from takeapart import tasks, skill\nfrom ..assembly import executor\nfrom . import robot\n"
    )
    assert _imports(module, root=tmp_path) == {"worlds", "mujoco", "tasks", "skill", "assembly", "control"}


def test_the_signal_layer_offers_every_public_name_it_lists() -> None:
    # takeapart.primitives loads its submodules on first use (so that the error classes import no
    # numpy); its table of where each name lives must cover __all__ exactly, and every name must load.
    import takeapart.primitives as primitives

    assert set(primitives._HOME) | {"PrimitiveInputError"} == set(primitives.__all__)
    for name, home in primitives._HOME.items():
        module = importlib.import_module(f"takeapart.primitives.{home}")
        assert getattr(primitives, name) is getattr(module, name)
    assert sorted(dir(primitives)) == sorted(primitives.__all__)
    with pytest.raises(AttributeError, match="no_such_name"):
        _ = primitives.no_such_name  # type: ignore[attr-defined]
