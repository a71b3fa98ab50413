"""A study on disk: its folder layout, run files, configuration check and results dataset.

Layout of a study directory::

    .lock                held (flock) by the study writing into the folder
    scenario.toml        resolved configuration (written first; guards resumption)
    maps/office.png      the scenario's map file, copied (scenario.toml names it relative
                         to the folder, so that the folder runs on another machine)
    runs/run_00042.npz   one file per finished run, written atomically as it completes
    results.nc           assembled xarray dataset (netCDF, engine h5netcdf), at the end
    summary.csv/.json    per-policy summary table and the paper-claims check, at the end

Every file is written through :func:`infoacq._atomic.atomic_path`, so an interrupted study
never leaves a half-written file under a final name. The dataset carries what the metrics
need besides the arrays: each policy's filter (the ``filter`` coordinate along ``policy``),
the target's position and velocity indices and the clouds (attributes).
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import os
import re
import socket
import tomllib
import zipfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .._atomic import atomic_path, write_bytes_atomic, write_text_atomic
from ..errors import ConfigError
from ..models.team import control_dim

if TYPE_CHECKING:
    import xarray as xr

# xarray (and pandas) are imported only where datasets are built or read, so that worker
# processes, which only run episodes, stay small.

__all__ = [
    "FILTER_COORD",
    "LOCK_FILE",
    "MAP_DIR",
    "RESULTS_FILE",
    "RUNS_DIR",
    "SCENARIO_FILE",
    "SUMMARY_CSV",
    "SUMMARY_JSON",
    "TARGET_POSITION_INDEX",
    "TARGET_VELOCITY_INDEX",
    "AxisLabels",
    "assemble_dataset",
    "check_or_write_config",
    "config_digest",
    "copy_study_files",
    "finished_runs",
    "load_finished",
    "load_results",
    "model_axes",
    "paper_axes",
    "portable_config",
    "read_run",
    "run_file",
    "split_key",
    "strict_json",
    "study_lock",
    "units_text",
    "write_dataset",
    "write_run",
    "write_summary",
]

LOCK_FILE = ".lock"
SCENARIO_FILE = "scenario.toml"
RUNS_DIR = "runs"
RESULTS_FILE = "results.nc"
SUMMARY_CSV = "summary.csv"
SUMMARY_JSON = "summary.json"
MAP_DIR = "maps"

FILTER_COORD = "filter"
"""Coordinate along ``policy``: each policy's filter (``"uif"``, ``"kalman"``)."""

#: Target-state components of the position and the velocity, ``y = (px, py, vx, vy)``.
TARGET_POSITION_INDEX = (0, 1)
TARGET_VELOCITY_INDEX = (2, 3)

_RUN_RE = re.compile(r"^run_(\d+)\.npz$")
_META = "__meta__"

Arrays = dict[str, NDArray[Any]]


# --------------------------------------------------------------------------------------------
# The lock on a study folder
# --------------------------------------------------------------------------------------------


@contextlib.contextmanager
def study_lock(out_dir: str | os.PathLike[str], *, wait: bool = False) -> Iterator[None]:
    """Hold the lock on the study folder ``out_dir`` (which must exist) while the block runs.

    The lock is an ``fcntl.flock`` on ``out_dir/.lock``, which the system releases when its
    process ends however it ends, so a lock left by a dead process never blocks. The file
    records the holder's PID and host for the message a second study gets. Where ``flock``
    does not exist (Windows) the folder is not locked.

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
        try:
            fh.seek(0)
            fh.truncate()
            fh.write(f"pid {os.getpid()} on {socket.gethostname()}\n")
            fh.flush()
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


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


def split_key(key: str, policies: Sequence[str]) -> tuple[str, str] | None:
    """``(policy, array)`` of a run file's key ``"<policy>/<array>"`` (policy names may
    themselves hold ``/``: the longest policy of ``policies`` that prefixes the key wins);
    ``None`` when no policy does."""
    owners = [p for p in policies if key.startswith(f"{p}/") and len(key) > len(p) + 1]
    if not owners:
        return None
    owner = max(owners, key=len)
    return owner, key[len(owner) + 1 :]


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
    from an interrupted write, since run files are written atomically).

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
        loaded[index] = arrays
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
            saved = tomllib.loads(saved_path.read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ConfigError(
                f"{saved_path} is not valid TOML ({' '.join(str(exc).split())}); use another --out"
            ) from None
        where = _first_difference(saved, config)
        if where is not None:
            raise ConfigError(
                f"{out_dir} holds a study of a different configuration ({where}:"
                f" saved {_lookup(saved, where)!r}, requested {_lookup(config, where)!r});"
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
# The results dataset
# --------------------------------------------------------------------------------------------

# Names of the non-time axes of the arrays an episode returns (EpisodeResult.to_arrays()).
_AXES: dict[str, tuple[str, ...]] = {
    "robot": ("robot_state",),
    "target": ("target_state",),
    "estimate": ("target_state",),
    "input_true": ("input",),
    "input_estimate": ("input",),
    "Sigma": ("target_state", "target_state_col"),
    "Sigma_input": ("input", "input_col"),
    "control_values": ("control_component",),
    "measurements": ("measurement",),
}
#: The arrays whose ``units`` attribute is that of their components (the first of _AXES).
_UNITS_FROM_AXIS = frozenset(
    {
        "robot",
        "target",
        "estimate",
        "input_true",
        "input_estimate",
        "control_values",
        "measurements",
    }
)
_ATTRS: dict[str, dict[str, str]] = {
    "robot": {"long_name": "robot (sensor) state x_k"},
    "target": {"long_name": "true target state y_k"},
    "estimate": {"long_name": "filtered target estimate ŷ_k"},
    "input_true": {"long_name": "true unknown input d_k"},
    "input_estimate": {"long_name": "estimated unknown input d̂_k"},
    "Sigma": {"long_name": "filtered state error covariance Σ_k (eq. neat_update)"},
    "Sigma_input": {"long_name": "input error covariance Σᵈ_k (eq. neat_update)"},
    "logdet": {"long_name": "trajectory cost log det Σ_k (eq. problem_reduce)", "units": "1"},
    "planned_cost": {"long_name": "planner's predicted cost of its plan", "units": "1"},
    "lower_bound": {
        "long_name": "optimality certificate: lower bound on the optimal planned cost",
        "units": "1",
    },
    "plan_seconds": {"long_name": "planning wall time per step", "units": "s"},
    "nodes_expanded": {"long_name": "search-tree nodes expanded per planning step"},
    "in_range": {"long_name": "target within sensor range at the measurement z_{j+1}"},
    "controls": {"long_name": "index of the applied control u_j in the control set"},
    "control_values": {"long_name": "applied control u_j"},
    "measurements": {"long_name": "measurement z_{j+1}"},
}


#: The episode arrays that are per target: with several targets their axis after time is
#: :data:`TARGET_DIM` (:class:`~infoacq.sim.episode.EpisodeResult`).
PER_TARGET: frozenset[str] = frozenset(
    {
        "target",
        "estimate",
        "input_true",
        "input_estimate",
        "Sigma",
        "Sigma_input",
        "logdet",
        "in_range",
        "measurements",
    }
)
#: The dimension of the targets in a several-target study (absent with one target).
TARGET_DIM = "target_index"


class AxisLabels(NamedTuple):
    """A name and a unit (``""``: unknown) per component along one axis of the results."""

    names: tuple[str, ...]
    units: tuple[str, ...]


def _model_labels(model: Any, names: str, units: str, size: int) -> AxisLabels | None:
    """``model``'s declared ``names`` and ``units`` (attribute names), or None when it
    declares none or they do not have ``size`` entries."""
    got_names = getattr(model, names, None)
    if got_names is None:
        return None
    got_units = getattr(model, units, None) or ("",) * len(got_names)
    if len(got_names) != size or len(got_units) != size:
        return None
    return AxisLabels(tuple(map(str, got_names)), tuple(map(str, got_units)))


def model_axes(robot: Any, sensor: Any, target: Any) -> dict[str, AxisLabels]:
    """The component names and units the models declare, by results axis.

    Read from the robot's ``state_names``/``state_units`` and
    ``control_names``/``control_units``, the sensor's
    ``measurement_names``/``measurement_units`` and the target's ``state_names``/
    ``state_units`` and ``input_names``/``input_units``; an axis whose model declares none
    is left out (it gets generic names, ``robot_state0, ...``, and no units).
    """
    n_u = control_dim(robot)
    found = {
        "robot_state": _model_labels(robot, "state_names", "state_units", robot.state_dim),
        "control_component": _model_labels(robot, "control_names", "control_units", n_u),
        "target_state": _model_labels(target, "state_names", "state_units", target.n_y),
        "input": _model_labels(target, "input_names", "input_units", target.n_d),
        "measurement": _model_labels(
            sensor, "measurement_names", "measurement_units", int(sensor.n_z)
        ),
    }
    return {axis: labels for axis, labels in found.items() if labels is not None}


def paper_axes() -> dict[str, AxisLabels]:
    """:func:`model_axes` of the paper's models (the robot, sensor and target defaults):
    the labels of a dataset assembled without any."""
    from ..models import RangeSensor, SpeedHeadingRobot, constant_velocity_target

    return model_axes(SpeedHeadingRobot(), RangeSensor(), constant_velocity_target())


def _axis_labels(axes: Mapping[str, AxisLabels], dim: str, size: int) -> AxisLabels:
    """The labels of axis ``dim`` (``*_col`` as its base axis), generic when unknown."""
    base = dim.removesuffix("_col")
    labels = axes.get(base)
    if labels is not None and len(labels.names) == size:
        return labels
    return AxisLabels(tuple(f"{base}{i}" for i in range(size)), ("",) * size)


def units_text(units: Sequence[str]) -> str:
    """The ``units`` attribute of an array with components in ``units``: the distinct known
    units in order, comma-separated (``"m, m/s"``; ``""`` when none is known)."""
    return ", ".join(dict.fromkeys(u for u in units if u))


def assemble_dataset(
    runs: Sequence[Arrays],
    policies: Sequence[str],
    attrs: Mapping[str, Any] | None = None,
    *,
    filters: Sequence[str] | None = None,
    axes: Mapping[str, AxisLabels] | None = None,
) -> xr.Dataset:
    """Stack per-run arrays into one dataset with dims run × policy × step × component.

    Args:
        runs: for each run (in run order), ``{"<policy>/<key>": array}`` as returned by
            :func:`infoacq.sim.study.simulate_run`.
        policies: policy names (the ``policy`` coordinate).
        attrs: dataset attributes (e.g. the resolved config as TOML text).
        filters: each policy's filter, stored as the :data:`FILTER_COORD` coordinate along
            ``policy`` (left out when ``None``).
        axes: the component names and units of the models (:func:`model_axes`), by axis;
            default those of the paper's models (:func:`paper_axes`). Names become the
            axes' coordinates (the units their ``component_units`` attribute), and an
            array's ``units`` attribute lists its components' units (:func:`units_text`).

    Returns:
        A dataset whose variables are the episode arrays with leading dims ``(run, policy)``;
        a first axis of length ``T+1`` is ``step`` (k = 0..T), of length ``T`` is ``stage``
        (decision k = 0..T-1); other axes are named components with coordinates.
    """
    if not runs:
        raise ConfigError("a study needs at least one run; set study.runs >= 1")
    if filters is not None and len(filters) != len(policies):
        raise ConfigError(f"got {len(filters)} filters for the {len(policies)} policies")
    keys = sorted(
        split[1]
        for split in (split_key(k, policies) for k in runs[0])
        if split is not None and split[0] == policies[0]
    )
    for index, run in enumerate(runs):
        missing = [f"{p}/{k}" for p in policies for k in keys if f"{p}/{k}" not in run]
        if missing:
            raise ConfigError(
                f"run {index} lacks {missing[0]!r}, which run 0 has; move its run file away"
                " to compute it again"
            )
    n_steps = max((runs[0][f"{policies[0]}/{k}"].shape or (0,))[0] for k in keys) - 1
    labels = paper_axes() if axes is None else axes
    units: dict[str, tuple[str, ...]] = {}
    data_vars: dict[str, Any] = {}
    coords: dict[str, Any] = {
        "run": np.arange(len(runs)),
        "policy": np.array(list(policies)),
        "step": np.arange(n_steps + 1),
        "stage": np.arange(n_steps),
    }
    if filters is not None:
        coords[FILTER_COORD] = ("policy", np.array([str(f) for f in filters]))
    for key in keys:
        stacked = np.stack([np.stack([r[f"{p}/{key}"] for p in policies]) for r in runs])
        shape = stacked.shape[2:]
        dims: list[str] = ["run", "policy"]
        rest = list(_AXES.get(key, ()))
        if key in PER_TARGET and len(shape) == len(rest) + 2:  # time, targets, components
            rest.insert(0, TARGET_DIM)
        for axis, size in enumerate(shape):
            if axis == 0 and size == n_steps + 1:
                dims.append("step")
            elif axis == 0 and size == n_steps:
                dims.append("stage")
            else:
                dim = rest.pop(0) if rest else f"{key}_axis{axis}"
                dims.append(dim)
                if dim == TARGET_DIM:
                    coords.setdefault(dim, np.arange(size))
                elif dim not in coords:
                    found = _axis_labels(labels, dim, size)
                    coords[dim] = list(found.names)
                    units[dim] = found.units
        data_vars[key] = (dims, stacked, _array_attrs(key, dims, coords, units))
    import xarray as xr

    ds = xr.Dataset(data_vars, coords=coords, attrs=dict(attrs or {}))
    ds["step"].attrs["long_name"] = "time step k"
    ds["stage"].attrs["long_name"] = (
        "stage j: from step k = j to k = j + 1 (plan, u_j, d_j, z_{j+1})"
    )
    if filters is not None:
        ds[FILTER_COORD].attrs["long_name"] = "the policy's filter"
    for dim, found_units in units.items():
        if any(found_units):
            ds[dim].attrs["component_units"] = list(found_units)
    return ds


def _array_attrs(
    key: str,
    dims: Sequence[str],
    coords: Mapping[str, Any],
    units: Mapping[str, tuple[str, ...]],
) -> dict[str, str]:
    """The attributes of array ``key``: its long name (a control's lists its components)
    and, for the arrays of model components, the units of its component axis."""
    attrs = dict(_ATTRS.get(key, {}))
    component = _AXES.get(key, ("",))[0]
    if key == "control_values" and component in dims:
        attrs["long_name"] += f" ({', '.join(coords[component])})"
    if key in _UNITS_FROM_AXIS and component in units:
        text = units_text(units[component])
        if text:
            attrs["units"] = text
    return attrs


def _filters_from_config_toml(ds: xr.Dataset) -> xr.Dataset:
    """Add the :data:`FILTER_COORD` coordinate to a dataset written before it existed.

    Such datasets carry the resolved scenario only as TOML text (``config_toml``); a policy
    it does not name gets ``""`` (unknown).
    """
    try:
        config = tomllib.loads(str(ds.attrs.get("config_toml", "")))
    except tomllib.TOMLDecodeError:
        config = {}
    found = {
        str(p["name"]): str(p.get("filter", ""))
        for p in config.get("policies", [])
        if isinstance(p, dict) and "name" in p
    }
    names = [found.get(str(p), "") for p in ds["policy"].values]
    return ds.assign_coords({FILTER_COORD: ("policy", np.array(names))})


def load_results(out_dir_or_file: str | os.PathLike[str]) -> xr.Dataset:
    """Load an assembled study (``results.nc`` or the directory holding it) into memory.

    A study written before datasets recorded each policy's filter gets its
    :data:`FILTER_COORD` coordinate from the scenario saved in its attributes.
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
            loaded = ds.load()
    except ImportError as exc:
        raise _missing_hdf5(exc) from None
    except (OSError, ValueError, KeyError) as exc:  # h5py/HDF5 errors name no file
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ConfigError(
            f"{path} cannot be read as study results ({reason}); delete it and re-run the"
            f" study's command to assemble it again from {RUNS_DIR}/"
        ) from None
    if FILTER_COORD not in loaded.coords:
        loaded = _filters_from_config_toml(loaded)
    return loaded


def _missing_hdf5(exc: ImportError) -> ConfigError:
    return ConfigError(
        f"netCDF files need the h5netcdf engine with h5py ({exc}); install it with pip install h5py"
    )


def write_dataset(ds: xr.Dataset, final: Path) -> None:
    """Write ``ds`` to ``final`` as netCDF (engine h5netcdf), atomically.

    The file is built in memory and then written to a temporary with plain file I/O, so
    that HDF5 never holds a handle on a file whose write can fail (a full disk): the error
    is an ordinary ``OSError`` naming ``final`` (:func:`infoacq._atomic.atomic_path`).
    """
    try:
        data = ds.to_netcdf(engine="h5netcdf")
    except ImportError as exc:
        raise _missing_hdf5(exc) from None
    write_bytes_atomic(final, bytes(data))


# --------------------------------------------------------------------------------------------
# Summary files
# --------------------------------------------------------------------------------------------


def strict_json(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python objects and every NaN or infinity
    as ``None``, so that it serialises to strict JSON (``null``, never bare ``NaN``)."""
    if isinstance(value, Mapping):
        return {str(k): strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return strict_json(value.tolist())
    if isinstance(value, np.generic):
        return strict_json(value.item())
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def _csv_cell(value: Any) -> Any:
    """A number as Python writes it (``repr``, all digits; ``nan``, ``inf``), numpy scalars
    included (whose own repr is ``np.float64(...)``)."""
    if isinstance(value, np.generic):
        value = value.item()
    return repr(value) if isinstance(value, float) else value


def _summary_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    buffer = io.StringIO()
    if rows:
        writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _csv_cell(v) for k, v in row.items()})
    return buffer.getvalue()


def write_summary(out_dir: Path, summary: Mapping[str, Any]) -> None:
    """Write ``summary.json`` (everything; strict JSON, a value that is not a finite number,
    e.g. the input RMSE of a filter that estimates no input, is ``null``) and
    ``summary.csv`` (its ``policies`` rows; such values are ``nan``)."""
    text = json.dumps(strict_json(summary), indent=2, allow_nan=False)
    write_text_atomic(out_dir / SUMMARY_JSON, text)
    write_text_atomic(out_dir / SUMMARY_CSV, _summary_csv(summary["policies"]))
