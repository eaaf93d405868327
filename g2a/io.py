"""Atomic writes and content hashes: no output ever appears half-written under its final name."""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from g2a.errors import G2AError

_CHUNK = 1 << 20
# write failures that mean "no room": the disk or quota is full, or the file size limit (ulimit -f) is reached
_NO_SPACE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG})
_NO_SPACE_TEXTS = ("errno = 28", "errno = 122", "errno = 27", "no space left", "file too large", "quota exceeded")


def is_no_space(error: BaseException) -> bool:
    """True if `error` says the disk (or quota, or file size limit) is full; HDF5 reports errno in its text."""
    if isinstance(error, OSError) and error.errno in _NO_SPACE_ERRNOS:
        return True
    text = str(error).lower()
    return isinstance(error, OSError | RuntimeError) and any(marker in text for marker in _NO_SPACE_TEXTS)


def _umask() -> int:
    """The process's umask (read by setting it, then set back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(final: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside `final`; on success fsync and rename it to `final`, else delete it.

    A write that fails for want of space, or because nothing can be written there (`final` a directory, its
    folder a file or not writable: commands check that before their work, `g2a.cli.check_outputs`), becomes a
    G2AError naming `final`; whatever was at `final` before is left as it was.
    """
    final = Path(final)
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent)
    except OSError as error:
        raise (_no_space(final, error) if is_no_space(error) else _unwritable(final, error)) from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        tmp.chmod(0o666 & ~_umask())  # mkstemp makes it 0600: give it the mode a plain open() would
        try:
            os.replace(tmp, final)
        except OSError as error:
            if is_no_space(error):
                raise
            raise _unwritable(final, error) from None
    except BaseException as error:
        tmp.unlink(missing_ok=True)
        if is_no_space(error):
            raise _no_space(final, error) from None
        raise


def _no_space(final: Path, error: BaseException) -> G2AError:
    return G2AError(
        f"could not write it: no space left on the device or file size limit reached "
        f"({getattr(error, 'strerror', None) or type(error).__name__}); any previous version is untouched",
        path=final, fix=f"free space in {final.parent} (or raise the quota or `ulimit -f`) and rerun",
    )


def _unwritable(final: Path, error: OSError) -> G2AError:
    return G2AError(f"cannot write it ({error.strerror or type(error).__name__}: {error.filename or final})",
                    path=final, fix="give an output path in a folder you can write to, not a directory or a path "
                                    "under a file")


def check_output_path(final: str | Path) -> Path:
    """`final` as a Path, or a G2AError if nothing can be written there: an existing directory, or a path whose
    folder is a file (called before a command's work, so that the work is not lost at its end)."""
    final = Path(final)
    if os.path.isdir(final):  # os.path's: False, not an exception, where a folder on the way cannot be read
        raise G2AError("is a directory, not a file to write", path=final,
                       fix="name the output file itself (a folder's contents are never replaced)")
    _check_writable_folder(next((p for p in final.parents if os.path.exists(p)), None), final)
    return final


def _check_writable_folder(folder: Path | None, final: Path) -> None:
    """G2AError unless `folder` (the nearest existing folder of `final`) is a folder this process can write in."""
    if folder is not None and not os.path.isdir(folder):
        raise G2AError(f"cannot write it: {folder} is a file, not a folder", path=final,
                       fix="give an output path in a folder")
    if folder is not None and not os.access(folder, os.W_OK | os.X_OK):
        raise G2AError(f"cannot write it: no write permission in {folder}", path=final,
                       fix="give an output path in a folder you can write to")


def check_output_folder(folder: str | Path) -> Path:
    """`folder` as a Path, or a G2AError if it cannot hold outputs: an existing file, or a path under a file."""
    folder = Path(folder)
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise G2AError("is a file, not a folder for the outputs", path=folder, fix="name a folder (new or existing)")
    _check_writable_folder(next((p for p in (folder, *folder.parents) if os.path.exists(p)), None), folder)
    return folder


def sha256_file(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        while block := handle.read(_CHUNK):
            digest.update(block)
    return digest.hexdigest()


def sha256_arrays(arrays: Iterable[np.ndarray]) -> str:
    """Hex SHA-256 over arrays' dtypes, shapes and bytes, in order."""
    digest = hashlib.sha256()
    for array in arrays:
        array = np.ascontiguousarray(array)
        digest.update(f"{array.dtype.str}{array.shape}".encode())
        digest.update(memoryview(array).cast("B"))
    return digest.hexdigest()


def sha256_text(text: str) -> str:
    """Hex SHA-256 of a string (UTF-8)."""
    return hashlib.sha256(text.encode()).hexdigest()
