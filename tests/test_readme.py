"""`g2a readme`: generated README sections come from result files."""

from __future__ import annotations

from pathlib import Path

import pytest

from g2a.cli import main
from g2a.errors import DataError
from g2a.readme import fill_includes, include_paths, update_page

PAGE = """# Title

<!-- include: results/table.md -->
old table
<!-- end include -->

text between

<!-- include: results/other.md -->
<!-- end include -->
tail
"""


def _write(folder: Path, name: str, text: str) -> None:
    (folder / "results").mkdir(exist_ok=True)
    (folder / "results" / name).write_text(text)


def test_blocks_are_replaced_by_the_files_text_and_the_rest_is_kept(tmp_path: Path) -> None:
    _write(tmp_path, "table.md", "| a |\n|---|\n| 1 |\n")
    _write(tmp_path, "other.md", "second")
    filled = fill_includes(PAGE, tmp_path)
    assert "old table" not in filled
    assert "<!-- include: results/table.md -->\n| a |\n|---|\n| 1 |\n<!-- end include -->" in filled
    assert "<!-- include: results/other.md -->\nsecond\n<!-- end include -->" in filled
    assert filled.startswith("# Title\n") and "text between" in filled and filled.endswith("tail\n")
    # idempotent: filling again changes nothing
    assert fill_includes(filled, tmp_path) == filled
    assert include_paths(PAGE) == ["results/table.md", "results/other.md"]


def test_missing_file_names_it_and_leaves_the_page_untouched(tmp_path: Path) -> None:
    page = tmp_path / "README.md"
    page.write_text(PAGE)
    _write(tmp_path, "table.md", "x")
    with pytest.raises(DataError, match="other.md"):
        update_page(page)
    assert page.read_text() == PAGE


def test_cli_rewrites_the_page(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    page = tmp_path / "README.md"
    page.write_text(PAGE)
    _write(tmp_path, "table.md", "new")
    _write(tmp_path, "other.md", "more")
    assert main(["readme", str(page)]) == 0
    assert "new\n<!-- end include -->" in page.read_text()
    assert "included results/table.md" in capsys.readouterr().out


def test_page_without_blocks_is_an_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    page = tmp_path / "README.md"
    page.write_text("# nothing\n")
    assert main(["readme", str(page)]) == 2
    err = capsys.readouterr().err
    assert str(page) in err and "no `<!-- include: FILE -->`" in err and page.read_text() == "# nothing\n"


@pytest.mark.parametrize(("broken", "message"), [
    (PAGE.replace("old table\n<!-- end include -->", "old table"), "block at line 3 has no `<!-- end include -->` "
                                                                  "before the next block \\(line 8\\)"),
    (PAGE.replace("<!-- include: results/other.md -->\n", ""), "`<!-- end include -->` at line 9 closes no"),
    (PAGE.replace("<!-- end include -->\ntail", "tail"), "block at line 9 has no `<!-- end include -->`$"),
])
def test_a_block_left_open_or_an_end_without_a_block_is_refused_and_the_page_kept(tmp_path: Path, broken: str,
                                                                                  message: str) -> None:
    """A block without its end marker would swallow the text up to the next block's end: refused, by line."""
    page = tmp_path / "README.md"
    page.write_text(broken)
    _write(tmp_path, "table.md", "new")
    _write(tmp_path, "other.md", "more")
    with pytest.raises(DataError, match=message.replace("$", r"\. Fix")):
        update_page(page)
    assert page.read_text() == broken


def test_markers_inside_a_line_of_text_are_text(tmp_path: Path) -> None:
    """A sentence that names the markers, `<!-- include: FILE -->` … `<!-- end include -->`, is left alone."""
    page = tmp_path / "README.md"
    text = "Blocks are `<!-- include: FILE -->` … `<!-- end include -->` pairs.\n" + PAGE
    page.write_text(text)
    _write(tmp_path, "table.md", "new")
    _write(tmp_path, "other.md", "more")
    assert update_page(page) == ["results/table.md", "results/other.md"]
    assert page.read_text().startswith("Blocks are `<!-- include: FILE -->` … `<!-- end include -->` pairs.\n")


def test_an_unreadable_page_or_included_file_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["readme", str(tmp_path / "READMEE.md")]) == 2
    assert "READMEE.md: cannot read the page" in capsys.readouterr().err
    page = tmp_path / "README.md"
    page.write_text(PAGE)
    _write(tmp_path, "other.md", "more")
    (tmp_path / "results" / "table.md").write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    assert main(["readme", str(page)]) == 2
    assert "table.md: cannot read the included file as UTF-8 text" in capsys.readouterr().err
    assert page.read_text() == PAGE


@pytest.mark.parametrize("page", ["README.md", "docs/measurements.md", "docs/runs.md"])
def test_the_page_holds_the_current_text_of_every_committed_file_it_includes(page: str) -> None:
    """Blocks of files under docs/ (committed, unlike results/) match those files: `g2a readme PAGE` was rerun."""
    from g2a.readme import BLOCK

    repo = Path(__file__).resolve().parents[1]
    page_path = repo / page
    blocks = {m.group("path"): m.group("body") for m in BLOCK.finditer(page_path.read_text())}
    committed = {path: body for path, body in blocks.items()
                 if (page_path.parent / path).resolve().is_relative_to(repo / "docs")}
    assert committed, f"{page} includes no committed table"
    for path, body in committed.items():
        assert body == (page_path.parent / path).read_text().rstrip("\n") + "\n", f"rerun `g2a readme {page}` ({path})"
