"""A study on disk: its folder layout, lock, run files, configuration check and results file.

Layout of a study directory::

    .lock                held (flock) by the study writing into the folder
    scenario.toml        resolved configuration (written first; guards resumption)
    maps/office.png      the scenario's map file, copied (scenario.toml names it relative
                         to the folder, so that the folder runs on another machine)
    runs/run_00042.npz   one file per finished run, written atomically as it completes
    results.nc           assembled xarray dataset (netCDF, engine h5netcdf), at the end
    summary.csv/.json    per-policy summary table and the paper-claims check, at the end

Every file is written through :func:`infoacq._atomic.atomic_path`, so an interrupted study
never leaves a half-written file under a final name. What ``results.nc`` holds is
:mod:`infoacq.sim.dataset`'s; the summary files are written by
:func:`infoacq.sim.summary.write_summary`.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import socket
import zipfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._atomic import atomic_path, write_bytes_atomic, write_text_atomic
from ..errors import ConfigError
from .config.toml import read_toml
from .dataset import Arrays, split_key, upgrade_dataset, upgrade_run

if TYPE_CHECKING:
    import xarray as xr

# xarray is imported only where results files are read or written, so that worker
# processes, which only run episodes, stay small.

__all__ = [
    "LOCK_FILE",
    "MAP_DIR",
    "RESULTS_FILE",
    "RUNS_DIR",
    "SCENARIO_FILE",
    "SUMMARY_CSV",
    "SUMMARY_JSON",
    "check_or_write_config",
    "config_digest",
    "copy_study_files",
    "finished_runs",
    "load_finished",
    "load_results",
    "portable_config",
    "read_run",
    "run_file",
    "study_lock",
    "write_dataset",
    "write_run",
]

LOCK_FILE = ".lock"
SCENARIO_FILE = "scenario.toml"
RUNS_DIR = "runs"
RESULTS_FILE = "results.nc"
SUMMARY_CSV = "summary.csv"
SUMMARY_JSON = "summary.json"
MAP_DIR = "maps"

_RUN_RE = re.compile(r"^run_(\d+)\.npz$")
_META = "__meta__"


# --------------------------------------------------------------------------------------------
# The lock on a study folder
# --------------------------------------------------------------------------------------------


@contextlib.contextmanager
def study_lock(out_dir: str | os.PathLike[str], *, wait: bool = False) -> Iterator[None]:
    """Hold the lock on the study folder ``out_dir`` (which must exist) while the block runs.

    The lock is an ``fcntl.flock`` on ``out_dir/.lock``, which the system releases when its
    process ends however it ends, so a lock left by a dead process never blocks. A process
    forked while the lock is held (a worker of the study's pool) does not share it
    (:func:`_release_locks_in_child`): the lock ends with the study's own process, even
    if its workers were to outlive it. The file records the holder's PID and host for the
    message a second study gets. Where ``flock`` does not exist (Windows) the folder is not
    locked.

    Args:
        out_dir: the study folder.
        wait: wait for the holder to finish instead of refusing at once.

    Raises:
        ConfigError: another process holds the lock (and ``wait`` is false).
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not on POSIX
        yield
        return
    path = Path(out_dir) / LOCK_FILE
    with open(path, "a+", encoding="utf-8") as fh:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            fh.seek(0)
            holder = " ".join(fh.read().split()) or "another process"
            raise ConfigError(
                f"{out_dir} is in use by another study ({holder}); wait for it to finish"
                " (or pass --wait), or choose another --out"
            ) from None
        _held_locks.add(fh.fileno())
        try:
            fh.seek(0)
            fh.truncate()
            fh.write(f"pid {os.getpid()} on {socket.gethostname()}\n")
            fh.flush()
            yield
        finally:
            _held_locks.discard(fh.fileno())
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


#: File descriptors of the study locks this process holds (:func:`study_lock`).
_held_locks: set[int] = set()


def _release_locks_in_child() -> None:
    """In a process just forked from a study's (a pool worker), let go of the study locks
    it inherited without unlocking them: an ``flock`` belongs to the open file, which
    parent and child share, so unlocking here would unlock the parent's; pointing the
    child's descriptor at ``/dev/null`` instead leaves the lock to the parent alone."""
    if not _held_locks:
        return
    null = os.open(os.devnull, os.O_RDONLY)
    try:
        for fd in _held_locks:
            with contextlib.suppress(OSError):
                os.dup2(null, fd, inheritable=False)
    finally:
        os.close(null)
    _held_locks.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_release_locks_in_child)


# --------------------------------------------------------------------------------------------
# Run files
# --------------------------------------------------------------------------------------------


def run_file(out_dir: str | os.PathLike[str], run_index: int) -> Path:
    """Path of the file holding finished run ``run_index`` of the study in ``out_dir``."""
    return Path(out_dir) / RUNS_DIR / f"run_{run_index:05d}.npz"


def finished_runs(out_dir: str | os.PathLike[str]) -> list[int]:
    """Indices of the runs whose files are complete in ``out_dir/runs`` (temporaries ignored)."""
    folder = Path(out_dir) / RUNS_DIR
    if not folder.is_dir():
        return []
    found = []
    for entry in folder.iterdir():
        m = _RUN_RE.match(entry.name)
        if m is not None:
            found.append(int(m.group(1)))
    return sorted(found)


def write_run(path: Path, arrays: Arrays, run_index: int, digest: str) -> None:
    """Write one finished run (``{"<policy>/<key>": array}``) atomically, tagged with the
    configuration digest it belongs to."""
    meta = np.frombuffer(
        json.dumps({"run": run_index, "config_sha256": digest}).encode(), dtype=np.uint8
    )
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        payload: dict[str, Any] = {_META: meta, **arrays}
        np.savez(fh, **payload)
        fh.flush()


def read_run(path: Path) -> tuple[dict[str, Any], Arrays]:
    """The metadata and arrays of a run file written by :func:`write_run`."""
    with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as data:
        meta = json.loads(bytes(data[_META]).decode())
        arrays = {k: data[k] for k in data.files if k != _META}
    return meta, arrays


def _unreadable(path: Path, why: str) -> ConfigError:
    return ConfigError(
        f"run file {path} {why}; move it out of {path.parent} (its run is then computed"
        " again) or use another output directory"
    )


def _check_run_arrays(path: Path, arrays: Arrays, policies: Sequence[str]) -> None:
    """Refuse a run file whose arrays are not exactly ``"<policy>/<array>"`` for the study's
    policies, each with the same arrays."""
    per_policy: dict[str, set[str]] = {p: set() for p in policies}
    for key in arrays:
        split = split_key(key, policies)
        if split is None:
            raise _unreadable(
                path, f"holds {key!r}, which belongs to none of the policies {', '.join(policies)}"
            )
        per_policy[split[0]].add(split[1])
    first = per_policy[policies[0]]
    for policy, names in per_policy.items():
        if not names or names != first:
            raise _unreadable(
                path, f"does not hold the same arrays for policy {policy!r} as for {policies[0]!r}"
            )


def load_finished(
    out_dir: Path,
    runs: int,
    digest: str,
    policies: Sequence[str],
    only: Sequence[int] | None = None,
) -> dict[int, Arrays]:
    """Finished runs on disk (or those of ``only``) that belong to this configuration.

    A run file is finished work: it is never deleted. One that cannot be read, or does not
    hold exactly the study's policies, is refused with a message naming it (it cannot arise
    from an interrupted write, since run files are written atomically). One written by an
    earlier version is read as this version writes it
    (:func:`infoacq.sim.dataset.upgrade_run`: the target axis of a one-target study), so
    a study resumed across versions assembles one layout.

    Raises:
        ConfigError: a run file that cannot be read, of another configuration or of other
            policies, or a run index ``>= runs``.
    """
    loaded: dict[int, Arrays] = {}
    wanted = None if only is None else set(only)
    for index in finished_runs(out_dir):
        if wanted is not None and index not in wanted:
            continue
        path = run_file(out_dir, index)
        if index >= runs:
            raise ConfigError(
                f"{path} has run index {index} >= study.runs = {runs}; move it away or use"
                " another output directory"
            )
        try:
            meta, arrays = read_run(path)
        except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
            reason = " ".join(str(exc).split()) or type(exc).__name__
            raise _unreadable(path, f"cannot be read ({reason})") from None
        if meta.get("config_sha256") != digest or meta.get("run") != index:
            raise ConfigError(
                f"{path} was written by another configuration than {SCENARIO_FILE};"
                " move the run files away or use another output directory"
            )
        _check_run_arrays(path, arrays, policies)
        loaded[index] = upgrade_run(arrays, policies)
    return loaded


# --------------------------------------------------------------------------------------------
# The configuration that guards resumption
# --------------------------------------------------------------------------------------------


def config_digest(config: Mapping[str, Any]) -> str:
    """SHA-256 of a configuration dictionary in canonical JSON (sorted keys)."""
    text = json.dumps(config, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _first_difference(a: Any, b: Any, path: str = "") -> str | None:
    """Dotted key path of the first difference between two nested configs (``None`` if equal)."""
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        for key in sorted(set(a) | set(b), key=str):
            sub = f"{path}.{key}" if path else str(key)
            if key not in a or key not in b:
                return sub
            found = _first_difference(a[key], b[key], sub)
            if found is not None:
                return found
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return path or "<root>"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            found = _first_difference(x, y, f"{path}[{i}]")
            if found is not None:
                return found
        return None
    return None if a == b else (path or "<root>")


def _lookup(config: Mapping[str, Any], dotted: str) -> Any:
    node: Any = config
    for part in re.split(r"\.|\[", dotted):
        part = part.rstrip("]")
        if isinstance(node, Mapping) and part in node:
            node = node[part]
        elif isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        else:
            return "<absent>"
    return node


def check_or_write_config(
    out_dir: Path,
    text: str,
    config: dict[str, Any],
    files: Mapping[str, Path] | None = None,
) -> None:
    """Write the study's configuration, or check it equals the one saved in ``out_dir``.

    Once the configuration is accepted, ``files`` are copied into the folder
    (:func:`copy_study_files`), before ``scenario.toml``, which names them, is written.

    Args:
        out_dir: the study directory.
        text: the resolved scenario as TOML (written to ``scenario.toml``).
        config: ``text`` parsed.
        files: the files ``config`` names, ``{path in out_dir: source}``
            (:func:`portable_config`).

    Raises:
        ConfigError: ``out_dir`` holds finished runs of another configuration (naming the
            first key that differs), or run files without their configuration. A folder
            without finished runs (e.g. of a study refused before its first run finished)
            never blocks: its configuration is overwritten.
    """
    saved_path = out_dir / SCENARIO_FILE
    if saved_path.is_file() and finished_runs(out_dir):
        try:
            saved = read_toml(saved_path.read_text(encoding="utf-8"), str(saved_path))
        except UnicodeDecodeError as exc:
            raise ConfigError(
                f"{saved_path} is not valid TOML ({' '.join(str(exc).split())}); use another --out"
            ) from None
        except ConfigError as exc:  # invalid, or nested too deeply
            raise ConfigError(f"{exc} (the results folder's copy: or use another --out)") from None
        from .config.loading import listed_config  # the layout of earlier folders, listed

        listed = listed_config(saved)
        where = _first_difference(listed, config)
        if where is not None:
            raise ConfigError(
                f"{out_dir} holds a study of a different configuration ({where}:"
                f" saved {_lookup(listed, where)!r}, requested {_lookup(config, where)!r});"
                " choose another output directory or delete that one to start afresh"
            )
        copy_study_files(out_dir, files or {})
        return
    if finished_runs(out_dir):
        raise ConfigError(
            f"{out_dir / RUNS_DIR} holds run files but {saved_path.name} is missing, so they"
            " cannot be checked against this scenario; delete them or use another directory"
        )
    copy_study_files(out_dir, files or {})
    write_text_atomic(saved_path, text)


def portable_config(config: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Path]]:
    """A resolved configuration as a study folder saves it, with the files it names.

    A ``[map] file`` (resolved to a path on this machine when the scenario was loaded) is
    renamed ``maps/<its name>``, relative to the study folder, where
    :func:`copy_study_files` copies it: ``infoacq run <folder>/scenario.toml`` then finds
    it wherever the folder is.

    Returns:
        ``(config, files)``: the configuration to save and ``{path in the folder: source}``.
    """
    table = config.get("map")
    file = table.get("file") if isinstance(table, Mapping) else None
    if not isinstance(table, Mapping) or not isinstance(file, str) or not file:
        return dict(config), {}
    source = Path(file)
    relative = f"{MAP_DIR}/{source.name}"
    return {**config, "map": {**table, "file": relative}}, {relative: source}


def copy_study_files(out_dir: Path, files: Mapping[str, Path]) -> None:
    """Copy ``files`` (``{path in out_dir: source}``, :func:`portable_config`) into the study
    folder, each atomically; a copy already there with the same bytes is kept.

    Raises:
        ConfigError: a source cannot be read, or ``out_dir`` holds finished runs and a copy
            with other bytes (the runs were made with another file).
    """
    for relative, source in files.items():
        try:
            data = source.read_bytes()
        except OSError as exc:
            reason = exc.strerror or type(exc).__name__
            raise ConfigError(
                f"map.file: cannot read {source} ({reason}) to copy it into {out_dir}; check"
                " the path"
            ) from None
        final = out_dir / relative
        if final.is_file() and final.read_bytes() == data:
            continue
        if final.exists() and finished_runs(out_dir):
            raise ConfigError(
                f"{out_dir} holds runs made with another {relative} than {source}; choose"
                " another output directory or delete that one to start afresh"
            )
        final.parent.mkdir(parents=True, exist_ok=True)
        write_bytes_atomic(final, data)


# --------------------------------------------------------------------------------------------
# The results file
# --------------------------------------------------------------------------------------------


def load_results(out_dir_or_file: str | os.PathLike[str]) -> xr.Dataset:
    """Load an assembled study (``results.nc`` or the directory holding it) into memory.

    The file's checksums are verified (:func:`write_dataset`; a corrupted file is refused in
    one line); a file written before checksums loads without the check. A dataset written
    by an earlier version is brought up to this one
    (:func:`infoacq.sim.dataset.upgrade_dataset`: the ``filter`` coordinate of a study
    written before datasets recorded each policy's filter, the target axis of a one-target
    study).
    """
    path = Path(out_dir_or_file)
    if path.is_dir():
        path = path / RESULTS_FILE
    if not path.is_file():
        raise ConfigError(
            f"no study results at {path}; run the study first (infoacq run / reproduce),"
            " or re-run it to finish an interrupted one"
        )
    import xarray as xr

    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            loaded = ds.load()  # HDF5 verifies each numeric variable's Fletcher-32 checksum
    except ImportError as exc:
        raise _missing_hdf5(exc) from None
    except (OSError, ValueError, KeyError, RuntimeError) as exc:  # HDF5's name no file
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise _unreadable_results(path, reason) from None
    saved = loaded.attrs.pop(ATTRS_DIGEST, None)  # the file's, not the content's
    if saved is not None and str(saved) != _content_digest(loaded):
        raise _unreadable_results(path, "its content does not match its SHA-256 checksum")
    return upgrade_dataset(loaded)


def _unreadable_results(path: Path, reason: str) -> ConfigError:
    return ConfigError(
        f"{path} cannot be read as study results ({reason}); delete it and re-run the"
        f" study's command to assemble it again from {RUNS_DIR}/"
    )


#: The attribute holding the SHA-256 of a results file's content (:func:`write_dataset`).
ATTRS_DIGEST = "infoacq_content_sha256"


def _plain(value: Any) -> Any:
    """An attribute's value as JSON data, the same before writing and after reading."""
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _content_digest(ds: xr.Dataset) -> str:
    """SHA-256 of a dataset as read back: its attributes and every variable's name, type,
    shape, attributes and values (numbers by their bytes, text by its characters). The
    variables the attribute ``nondeterministic_variables`` names (the wall times) are left
    out, so that the digest is the same for every worker count and machine, as the rest is;
    they are covered by Fletcher-32 alone."""
    h = hashlib.sha256()
    skipped = set(str(ds.attrs.get("nondeterministic_variables", "")).split(","))
    attrs = {k: _plain(v) for k, v in ds.attrs.items() if k != ATTRS_DIGEST}
    h.update(json.dumps(attrs, sort_keys=True, default=str).encode("utf-8"))
    for name in sorted(map(str, ds.variables)):
        if name in skipped:
            continue
        var = ds.variables[name]
        values = np.asarray(var.values)
        own = {str(k): _plain(v) for k, v in var.attrs.items()}
        head: list[Any] = [name, values.dtype.str, list(values.shape), list(var.dims), own]
        h.update(json.dumps(head, sort_keys=True, default=str).encode("utf-8"))
        if values.dtype.kind in "biufcmM":
            h.update(np.ascontiguousarray(values).tobytes())
        else:
            h.update("\x00".join(map(str, values.ravel().tolist())).encode("utf-8"))
    return h.hexdigest()


def _checksummed(var: Any) -> bool:
    """Whether HDF5 stores ``var`` with a Fletcher-32 checksum: numeric data in chunks (HDF5
    filters take neither text nor a scalar or empty variable)."""
    return var.dtype.kind in "biuf" and var.ndim > 0 and var.size > 0


def _missing_hdf5(exc: ImportError) -> ConfigError:
    return ConfigError(
        f"netCDF files need the h5netcdf engine with h5py ({exc}); install it with pip install h5py"
    )


def write_dataset(ds: xr.Dataset, final: Path) -> None:
    """Write ``ds`` to ``final`` as netCDF (engine h5netcdf), atomically, with checksums:
    HDF5's Fletcher-32 on every numeric variable (verified by HDF5 on every read; it misses
    a flip of a whole chunk with its checksum) and a SHA-256 of the whole content as read
    back (attributes, names, types, values) in the attribute :data:`ATTRS_DIGEST`, verified
    by :func:`load_results`. A file written before either loads as it is.

    The file is built in memory and then written to a temporary with plain file I/O, so
    that HDF5 never holds a handle on a file whose write can fail (a full disk): the error
    is an ordinary ``OSError`` naming ``final`` (:func:`infoacq._atomic.atomic_path`).
    """
    import io

    import xarray as xr

    encoding = {name: {"fletcher32": True} for name, v in ds.variables.items() if _checksummed(v)}
    try:
        data = ds.to_netcdf(engine="h5netcdf", encoding=encoding)
        # The digest of the content as a reader will see it (netCDF's types and fill values).
        with xr.open_dataset(io.BytesIO(bytes(data)), engine="h5netcdf") as stored:
            digest = _content_digest(stored.load())
        data = ds.assign_attrs({ATTRS_DIGEST: digest}).to_netcdf(
            engine="h5netcdf", encoding=encoding
        )
    except ImportError as exc:
        raise _missing_hdf5(exc) from None
    write_bytes_atomic(final, bytes(data))
