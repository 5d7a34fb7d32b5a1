"""A self-contained HTML report: figures, tables of results and rendered frames, in one folder.

Experiments write their pictures and ``summary.json`` into a folder; :func:`write_report` adds an
``index.html`` that shows them, for a researcher who would rather look than read JSON. Paths in the page
are relative, so the folder can be moved or served as it is.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from takeapart.io import write_text_atomic


@dataclass(frozen=True)
class Table:
    """A table of results: a header row and rows of cells (already formatted)."""

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class Section:
    """A titled part of the report."""

    title: str
    text: str = ""
    """A paragraph of plain text (escaped)."""
    tables: tuple[Table, ...] = ()
    images: tuple[str, ...] = ()
    """Image files, relative to the report folder."""
    image_width: int = 640
    """Display width of each image in pixels."""


@dataclass(frozen=True)
class Report:
    """The whole page."""

    title: str
    intro: str = ""
    sections: tuple[Section, ...] = field(default_factory=tuple)


def _table_html(table: Table) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in table.header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in table.rows
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def render_html(report: Report) -> str:
    """The report as an HTML page (no scripts, no external resources)."""
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(report.title)}</title>",
        "<style>body{font-family:sans-serif;max-width:1400px;margin:2em auto;padding:0 1em;color:#222}"
        "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:.3em .7em;"
        "text-align:right}th{background:#eee}img{margin:.3em;border:1px solid #ddd}"
        "h2{border-bottom:1px solid #ccc;margin-top:2em}</style></head><body>",
        f"<h1>{html.escape(report.title)}</h1>",
    ]
    if report.intro:
        parts.append(f"<p>{html.escape(report.intro)}</p>")
    for section in report.sections:
        parts.append(f"<h2>{html.escape(section.title)}</h2>")
        if section.text:
            parts.append(f"<p>{html.escape(section.text)}</p>")
        parts.extend(_table_html(t) for t in section.tables)
        for image in section.images:
            src = html.escape(image, quote=True)
            parts.append(f'<a href="{src}"><img src="{src}" width="{section.image_width}" alt="{src}"></a>')
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def write_report(folder: str | Path, report: Report) -> Path:
    """Write ``folder/index.html`` (atomically); refuses images that are not in the folder."""
    return write_text_atomic(Path(folder) / "index.html", checked_html(folder, report))


def checked_html(folder: str | Path, report: Report) -> str:
    """The page of ``report`` for ``folder/index.html``; refuses images that are not in the folder
    (ValueError) or not there (FileNotFoundError)."""
    root = Path(folder)
    images = [i for s in report.sections for i in s.images]
    inside = root.resolve()
    outside = [i for i in images if Path(i).is_absolute() or not (root / i).resolve().is_relative_to(inside)]
    if outside:
        raise ValueError(
            f"{root}: the report's images must be relative paths inside its folder (so that it can be "
            f"moved), not {', '.join(outside)}"
        )
    missing: Sequence[str] = [i for i in images if not (root / i).is_file()]
    if missing:
        raise FileNotFoundError(f"{root}: the report refers to missing images: {', '.join(missing)}")
    return render_html(report)
