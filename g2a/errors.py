"""Errors that g2a reports to the user as one clear line: what is wrong, where, and what to do."""

from __future__ import annotations

from pathlib import Path


class G2AError(Exception):
    """A problem the user can fix; the CLI prints it as one line and exits with status 2."""

    def __init__(self, message: str, *, path: str | Path | None = None, fix: str | None = None) -> None:
        self.message = message
        self.path = None if path is None else Path(path)
        self.fix = fix
        super().__init__(str(self))

    def __str__(self) -> str:
        where = f"{self.path}: " if self.path is not None else ""
        todo = f" Fix: {self.fix}" if self.fix else ""
        return f"{where}{self.message}.{todo}"


class ConfigError(G2AError):
    """The configuration is invalid (a key names what is wrong)."""


class DataError(G2AError):
    """A data set on disk is missing, malformed or inconsistent."""


class NotG2AOutputError(G2AError):
    """A readable file that holds no g2a provenance record (a weights file, a list, a config)."""


class StaleInputError(G2AError):
    """An input was produced from something other than what the current chain expects."""
