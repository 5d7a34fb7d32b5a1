"""The documents hold together: every relative link of the README and of docs/ names a file that exists,
and every document in docs/ is listed in the README's index."""

from __future__ import annotations

import re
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
