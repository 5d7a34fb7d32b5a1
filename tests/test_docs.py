"""The documents hold together: every relative link of the README and of docs/ names a file that exists,
every document in docs/ is listed in the README's index, and the Python examples import what exists."""

from __future__ import annotations

import ast
import importlib
import re
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


@pytest.mark.parametrize("document", DOCUMENTS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_relative_link_names_a_file_that_exists(document: Path) -> None:
    links = [m.group(1) for m in LINK.finditer(document.read_text(encoding="utf-8"))]
    broken = [
        link for link in links if "://" not in link and not (document.parent / link).resolve().exists()
    ]
    assert broken == [], f"{document.name}: {broken}"


def test_the_readme_lists_every_document() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    listed = {Path(m.group(1)).name for m in LINK.finditer(readme) if m.group(1).startswith("docs/")}
    assert listed == {p.name for p in DOCUMENTS[1:]}


PYTHON_BLOCK = re.compile(r"^ *```python\n(.*?)^ *```", re.MULTILINE | re.DOTALL)


def _python_blocks() -> list[tuple[str, str]]:
    blocks = []
    for document in DOCUMENTS:
        for i, m in enumerate(PYTHON_BLOCK.finditer(document.read_text(encoding="utf-8"))):
            blocks.append((f"{document.relative_to(ROOT).as_posix()}#{i}", textwrap.dedent(m.group(1))))
    return blocks


@pytest.mark.parametrize(("where", "code"), _python_blocks(), ids=[w for w, _ in _python_blocks()])
def test_every_python_example_parses_and_imports_what_exists(where: str, code: str) -> None:
    # Not every example is run (some learn for minutes; the quick ones are, below), but what they
    # import from takeapart must exist: a renamed or moved function leaves a document that no longer
    # works.
    tree = ast.parse(code, filename=where)
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "takeapart":
            module = importlib.import_module(node.module or "")
            missing = [a.name for a in node.names if not hasattr(module, a.name)]
            assert not missing, f"{where}: {node.module} has no {missing}"
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "takeapart":
                    importlib.import_module(alias.name)


RUN_AS_WRITTEN = ("docs/primitives.md#0", "docs/simulation.md#0", "docs/simulation.md#1")
"""The examples that take seconds: run, as written, one after the other in one namespace (a document's
later example may go on from its earlier one)."""


def test_the_quick_examples_run_as_written(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocks = dict(_python_blocks())
    monkeypatch.chdir(tmp_path)  # what they write goes here
    namespaces: dict[str, dict[str, object]] = {}
    for where in RUN_AS_WRITTEN:
        namespace = namespaces.setdefault(where.split("#")[0], {"__name__": "__doc_example__"})
        exec(compile(blocks[where], where, "exec"), namespace)
    pulled = namespaces["docs/simulation.md"]["s"]  # what its comments say: blocked after 0.3 mm, −9.7 N
    assert abs(pulled.position[2] - 3e-4) < 5e-5  # type: ignore[attr-defined]
    assert abs(pulled.force[2] + 9.7) < 0.3  # type: ignore[attr-defined]
    assert (tmp_path / "pull.gif").stat().st_size > 1000
