"""Atomic file output: a temporary file in the target's directory, fsync, rename.

An existing output is never truncated: it is replaced only once the new content is
complete on disk. Interrupted writes leave no partial file behind, and a write never
lands after a stop request (SIGINT, SIGTERM; :mod:`atbmw_tool.stop`): the request is
checked on entry and immediately before the rename, which it aborts.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Callable, Iterator

from .. import stop
from ..errors import DataError

__all__ = ["atomic_path", "write_text_atomic", "write_bytes_atomic", "check_output_path",
           "check_output_dir"]


def check_output_path(path: str | os.PathLike) -> Path:
    """Fail early, with a clear message, if ``path`` cannot be written."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        raise DataError(f"output directory '{parent}' does not exist", source=str(p),
                        hint="create it first or choose another path")
    if not parent.is_dir():
        raise DataError(f"'{parent}' is not a directory", source=str(p))
    if p.exists() and p.is_dir():
        raise DataError("output path is a directory", source=str(p), hint="give a file name")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise DataError(f"output directory '{parent}' is not writable", source=str(p))
    return p


def check_output_dir(path: str | os.PathLike, what: str = "output") -> Path:
    """Fail early, before any work, if the directory ``path`` cannot be made or written into."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        raise DataError(f"the parent directory '{parent}' of the {what} directory does not exist",
                        source=str(p), hint="create it first or choose another directory")
    if not parent.is_dir():
        raise DataError(f"'{parent}' is not a directory", source=str(p))
    if p.exists() and not p.is_dir():
        raise DataError(f"the {what} path exists and is not a directory", source=str(p),
                        hint="give a directory")
    target = p if p.exists() else parent
    if not os.access(target, os.W_OK | os.X_OK):
        raise DataError(f"directory '{target}' is not writable", source=str(p))
    return p


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success fsync and rename it into place.

    A stop request (:func:`atbmw_tool.stop.check`) aborts the write on entry and right
    before the rename; the temporary file is removed and ``path`` keeps its old content.
    """
    stop.check()
    target = check_output_path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        with open(tmp_path, "rb+") as fh:
            os.fsync(fh.fileno())
        if target.exists():
            os.chmod(tmp_path, target.stat().st_mode & 0o7777)
        else:
            os.chmod(tmp_path, 0o666 & ~_umask())
        with stop.committing(target):
            os.replace(tmp_path, target)
        with contextlib.suppress(OSError):
            dfd = os.open(target.parent, os.O_RDONLY)
            try:
                os.fsync(dfd)
            finally:
                os.close(dfd)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp_path.unlink()
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> Path:
    return write_with(path, lambda tmp: tmp.write_bytes(data))


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    r"""Write ``text`` (UTF-8) to ``path`` atomically: a temporary file, then a rename.

    Parameters
    ----------
    path : str or path-like
        The file to write; a reader never sees it half-written.
    text : str
        The content, written as UTF-8.

    Returns
    -------
    Path

    Examples
    --------
    >>> import tempfile, pathlib, atbmw_tool as at
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "table.csv"
    >>> at.write_text_atomic(out, "a,b\n1,2\n").read_text()
    'a,b\n1,2\n'
    """
    return write_bytes_atomic(path, text.encode("utf-8"))


def write_with(path: str | os.PathLike, writer: Callable[[Path], None]) -> Path:
    """Call ``writer(tmp_path)`` and move the result atomically to ``path``."""
    with atomic_path(path) as tmp:
        writer(tmp)
    return Path(path)
