"""Generated sections of a Markdown page (the README): blocks copied from result files, never typed in.

A block is

    <!-- include: results/synth/paper/main_table.md -->
    ... (replaced by the file's current text) ...
    <!-- end include -->

and `g2a readme README.md` rewrites every block from its file (paths relative to the page's folder).
"""

from __future__ import annotations

import re
from pathlib import Path

from g2a.errors import DataError
from g2a.io import atomic_path

BLOCK = re.compile(r"(<!-- include: (?P<path>[^>]+?) -->\n)(?P<body>.*?)(<!-- end include -->)", re.DOTALL)


def include_paths(text: str) -> list[str]:
    """The files that the page's include blocks name, in order."""
    return [match.group("path") for match in BLOCK.finditer(text)]


def fill_includes(text: str, base: Path) -> str:
    """`text` with every include block's body replaced by the named file's text."""

    def body(match: re.Match[str]) -> str:
        source = base / match.group("path")
        if not source.is_file():
            raise DataError("the page includes a file that does not exist", path=source,
                            fix="build it first (the README names the target that writes it)")
        content = source.read_text(encoding="utf-8").rstrip("\n") + "\n"
        return match.group(1) + content + match.group(4)

    return BLOCK.sub(body, text)


def update_page(page: Path) -> list[str]:
    """Rewrite `page` in place with its include blocks filled; return the files it included."""
    text = page.read_text(encoding="utf-8")
    paths = include_paths(text)
    if not paths:
        raise DataError("no `<!-- include: FILE -->` … `<!-- end include -->` block", path=page,
                        fix="add one where a generated table belongs")
    filled = fill_includes(text, page.resolve().parent)
    if filled != text:
        with atomic_path(page) as tmp:
            tmp.write_text(filled, encoding="utf-8")
    return paths
