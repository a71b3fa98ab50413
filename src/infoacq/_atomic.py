"""Atomic file writes: a file appears under its final name complete, or not at all.

Every file infoacq writes (study run files, ``results.nc``, summaries, figures) is written to
a temporary name in the same folder, flushed to disk and moved onto its final name with
``os.replace`` (atomic on POSIX and Windows). On any error, including ``KeyboardInterrupt``,
the temporary is removed, so an interrupted write never leaves a half-written file under a
final name, nor a temporary behind. A full disk (``ENOSPC``) is raised as an ``OSError``
naming the final file and saying what to do (:data:`DISK_FULL_HINT`).
"""

from __future__ import annotations

import contextlib
import errno
import os
import uuid
from collections.abc import Iterator
from pathlib import Path

__all__ = [
    "DISK_FULL_HINT",
    "TEMPORARY_MARK",
    "atomic_path",
    "is_temporary",
    "remove_stale_temporaries",
    "write_bytes_atomic",
    "write_text_atomic",
]

TEMPORARY_MARK = ".tmp-"
"""Part of every temporary file name: ``.<final name>.tmp-<pid>-<random>``."""

DISK_FULL_HINT = "free space and re-run to resume"
"""What the message of a full disk tells the user to do."""


def _temporary_for(final: Path) -> Path:
    return final.with_name(f".{final.name}{TEMPORARY_MARK}{os.getpid()}-{uuid.uuid4().hex[:8]}")


def is_temporary(name: str) -> bool:
    """Whether ``name`` is the name of a temporary written by :func:`atomic_path`."""
    return name.startswith(".") and TEMPORARY_MARK in name


@contextlib.contextmanager
def atomic_path(final: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path next to ``final``; move it onto ``final`` only on success.

    The caller writes the whole file to the yielded path inside the ``with`` block. When the
    block ends normally the file is flushed to disk (``fsync``) and renamed onto ``final``;
    when it raises, the temporary is deleted and ``final`` is left as it was.

    Args:
        final: the file's final path (its folder must exist).
    """
    target = Path(final)
    tmp = _temporary_for(target)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except OSError as exc:
        if exc.errno != errno.ENOSPC:
            raise
        raise OSError(
            errno.ENOSPC, f"no space left on device; {DISK_FULL_HINT}", str(target)
        ) from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def write_text_atomic(final: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``final`` atomically (see :func:`atomic_path`)."""
    with atomic_path(final) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_bytes_atomic(final: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``final`` atomically (see :func:`atomic_path`)."""
    with atomic_path(final) as tmp:
        _write_file(tmp, data)


def _write_file(path: Path, data: bytes) -> None:
    with open(path, "wb") as fh:
        fh.write(data)


def remove_stale_temporaries(*folders: str | os.PathLike[str]) -> None:
    """Delete the temporaries an interrupted process left in ``folders`` (not recursive)."""
    for folder in map(Path, folders):
        if folder.is_dir():
            for entry in folder.iterdir():
                if is_temporary(entry.name) and entry.is_file():
                    with contextlib.suppress(FileNotFoundError):
                        entry.unlink()
