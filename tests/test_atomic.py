"""One atomic writer: a final name holds a complete file or nothing, on every error path.

Each writer of a study file (run files, ``results.nc``, summaries, figures) goes through
:func:`infoacq._atomic.atomic_path`; here an ``OSError`` is injected at each stage of a write
(while writing, at ``fsync``, at the rename) and after it no final-named file has changed and
no temporary is left.
"""

from __future__ import annotations

import errno
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from infoacq import _atomic
from infoacq._atomic import (
    DISK_FULL_HINT,
    atomic_path,
    is_temporary,
    remove_stale_temporaries,
    write_text_atomic,
)


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def test_success_moves_the_complete_file_onto_its_final_name(tmp_path: Path) -> None:
    final = tmp_path / "a.txt"
    with atomic_path(final) as tmp:
        assert tmp.parent == tmp_path and is_temporary(tmp.name) and tmp.name != final.name
        tmp.write_text("first")
        assert not final.exists()  # nothing under the final name until the block ends
    assert _files(tmp_path) == {"a.txt": b"first"}
    write_text_atomic(final, "second ✓")
    assert _files(tmp_path) == {"a.txt": "second ✓".encode()}


@pytest.mark.parametrize("stage", ["write", "fsync", "replace", "interrupt"])
def test_an_error_at_any_stage_leaves_the_old_file_and_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, stage: str
) -> None:
    final = tmp_path / "a.txt"
    final.write_text("old")

    def fail(*args: Any, **kwargs: Any) -> None:
        raise OSError(28, "No space left on device")

    if stage == "fsync":
        monkeypatch.setattr(_atomic.os, "fsync", fail)
    if stage == "replace":
        monkeypatch.setattr(_atomic.os, "replace", fail)
    error: type[BaseException] = KeyboardInterrupt if stage == "interrupt" else OSError
    with pytest.raises(error), atomic_path(final) as tmp:
        tmp.write_text("half of the new")
        if stage == "write":
            raise OSError(28, "No space left on device")
        if stage == "interrupt":
            raise KeyboardInterrupt
    assert _files(tmp_path) == {"a.txt": b"old"}


def test_stale_temporaries_are_removed_and_final_files_kept(tmp_path: Path) -> None:
    (tmp_path / "keep.npz").write_bytes(b"x")
    (tmp_path / ".keep.npz.tmp-123-abcdef12").write_bytes(b"half")
    (tmp_path / ".hidden").write_bytes(b"not ours")
    remove_stale_temporaries(tmp_path, tmp_path / "missing")
    assert sorted(_files(tmp_path)) == [".hidden", "keep.npz"]


def _half_then_fail(*args: Any, **kwargs: Any) -> None:
    """Stand-in for a writer (function or method) that dies half-way (e.g. on a full disk):
    it writes part of the file to its first path or file argument, then fails."""
    path = next(a for a in args if isinstance(a, str | os.PathLike) or hasattr(a, "write"))
    if hasattr(path, "write"):
        path.write(b"half")
    else:
        Path(path).write_bytes(b"half")
    raise OSError(28, "No space left on device")


def test_study_writers_leave_nothing_half_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import xarray as xr
    from matplotlib.figure import Figure

    from infoacq.plots import study as figures
    from infoacq.sim import store

    run = store.run_file(tmp_path, 0)
    run.parent.mkdir()
    monkeypatch.setattr(np, "savez", _half_then_fail)
    with pytest.raises(OSError):
        store.write_run(run, {"rvi/logdet": np.zeros(3)}, 0, "digest")
    monkeypatch.setattr(_atomic, "_write_file", _half_then_fail)
    with pytest.raises(OSError, match=DISK_FULL_HINT) as info:
        store.write_dataset(xr.Dataset({"x": ("a", np.zeros(2))}), tmp_path / "results.nc")
    assert info.value.errno == errno.ENOSPC
    assert info.value.filename == str(tmp_path / "results.nc")  # the final name
    monkeypatch.setattr(Figure, "savefig", _half_then_fail)
    with pytest.raises(OSError):
        figures._save(Figure(), tmp_path / "figure1.png", "png")
    assert _files(tmp_path) == {} and _files(run.parent) == {}
    assert os.listdir(tmp_path) == ["runs"]
