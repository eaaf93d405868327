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

# markers are whole lines (a page may mention them in its text); a block's body stops at the next marker line
BLOCK = re.compile(r"^(<!-- include: (?P<path>[^>\n]+?) -->\n)(?P<body>(?:(?!^<!-- include: ).)*?)"
                   r"^(<!-- end include -->)$", re.DOTALL | re.MULTILINE)
MARKER = re.compile(r"^(?:<!-- include: [^>\n]+? -->|<!-- end include -->)$", re.MULTILINE)


def check_blocks(text: str, page: Path) -> None:
    """DataError unless every include marker is closed by an end marker before the next one opens: a block
    left open would otherwise swallow the page's text up to the next block's end."""
    open_line = None
    for match in MARKER.finditer(text):
        line = text.count("\n", 0, match.start()) + 1
        opens = match.group().startswith("<!-- include: ")
        if opens and open_line is not None:
            raise DataError(f"the include block at line {open_line} has no `<!-- end include -->` before the next "
                            f"block (line {line})", path=page, fix="add it where that block's text ends")
        if not opens and open_line is None:
            raise DataError(f"`<!-- end include -->` at line {line} closes no include block", path=page,
                            fix="remove it, or add the `<!-- include: FILE -->` line of its block")
        open_line = line if opens else None
    if open_line is not None:
        raise DataError(f"the include block at line {open_line} has no `<!-- end include -->`", path=page,
                        fix="add it where that block's text ends")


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
        try:
            content = source.read_text(encoding="utf-8").rstrip("\n") + "\n"
        except (OSError, UnicodeDecodeError) as error:
            raise DataError(f"cannot read the included file as UTF-8 text ({error})", path=source,
                            fix="include a Markdown or text file (a figure goes in as ![…](file.png))") from None
        return match.group(1) + content + match.group(4)

    return BLOCK.sub(body, text)


def update_page(page: Path) -> list[str]:
    """Rewrite `page` in place with its include blocks filled; return the files it included."""
    try:
        text = page.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise DataError(f"cannot read the page ({error})", path=page, fix="name a Markdown page, e.g. README.md") \
            from None
    check_blocks(text, page)
    paths = include_paths(text)
    if not paths:
        raise DataError("no `<!-- include: FILE -->` … `<!-- end include -->` block", path=page,
                        fix="add one where a generated table belongs")
    filled = fill_includes(text, page.resolve().parent)
    if filled != text:
        with atomic_path(page) as tmp:
            tmp.write_text(filled, encoding="utf-8")
    return paths
