"""The HTML report shows its figures and tables and refuses to point at missing files."""

from __future__ import annotations

from pathlib import Path

import pytest

from takeapart.experiments.report import Report, Section, Table, write_report


def test_report_lists_images_and_escapes_text(tmp_path: Path) -> None:
    (tmp_path / "a.png").write_bytes(b"\x89PNG")
    report = Report(
        "Bulb <demo>",
        sections=(Section("Results", "peak < limit", (Table(("k", "v"), (("x", "1"),)),), ("a.png",)),),
    )
    page = write_report(tmp_path, report).read_text()
    assert '<img src="a.png"' in page
    assert "Bulb &lt;demo&gt;" in page
    assert "<td>x</td><td>1</td>" in page


def test_missing_image_is_refused(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"missing images: b\.png"):
        write_report(tmp_path, Report("r", sections=(Section("s", images=("b.png",)),)))
    assert not (tmp_path / "index.html").exists()


@pytest.mark.parametrize("image", ["/tmp/elsewhere.png", "../outside.png", "sub/../../outside.png"])
def test_an_image_outside_the_folder_is_refused(tmp_path: Path, image: str) -> None:
    folder = tmp_path / "report"
    folder.mkdir()
    (tmp_path / "outside.png").write_bytes(b"png")
    with pytest.raises(ValueError, match="relative paths inside its folder"):
        write_report(folder, Report("r", sections=(Section("s", images=(image,)),)))
    assert not (folder / "index.html").exists()
