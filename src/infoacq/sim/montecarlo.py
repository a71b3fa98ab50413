"""Monte-Carlo studies: many closed-loop episodes over any ``concurrent.futures.Executor``.

A study runs every policy of a scenario on ``runs`` independent episodes (paper Section VI:
150 Monte-Carlo simulations of 51 steps, greedy against RVI). One *task* is one run index
with all of its policies, so that the policies of a run (which share its start, target path
and noise draws) stay together on one worker and a finished run is one unit on disk.

Tasks execute on a local process pool (default), in-process (``workers=1``), on any
executor the caller passes, or on a Dask cluster through ``Client.get_executor()`` (the same
code path). Episodes are deterministic functions of the scenario's seed and the run index,
so results are bitwise identical whatever executes them; only the measured planning wall
times (``plan_seconds``) differ between executions.

Layout of a study directory::

    scenario.toml        resolved configuration (written first; guards resumption)
    runs/run_00042.npz   one file per finished run, written atomically as it completes
    results.nc           assembled xarray dataset (netCDF, engine h5netcdf), at the end
    summary.csv/.json    per-policy summary table and the paper-claims check, at the end

Every file is written under a temporary name and moved into place with ``os.replace``, so
an interrupted study (Ctrl-C, a killed worker, a crash) never leaves a half-written file
under a final name. Re-running the same study resumes: finished runs are loaded, missing
ones are computed, and the assembled results equal those of an uninterrupted study.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import hashlib
import json
import multiprocessing
import os
import re
import signal
import sys
import time
import tomllib
import uuid
import zipfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .. import __version__
from ..errors import ConfigError, InfoacqError

if TYPE_CHECKING:
    import xarray as xr

    from .scenario import Scenario

# xarray (and pandas) are imported only where datasets are built or read, so that worker
# processes, which only run episodes, stay small.

__all__ = [
    "RESULTS_FILE",
    "RUNS_DIR",
    "SCENARIO_FILE",
    "SUMMARY_CSV",
    "SUMMARY_JSON",
    "StudyInterruptedError",
    "StudyResult",
    "assemble_dataset",
    "config_digest",
    "finished_runs",
    "load_results",
    "run_file",
    "run_study",
    "simulate_run",
]

SCENARIO_FILE = "scenario.toml"
RUNS_DIR = "runs"
RESULTS_FILE = "results.nc"
SUMMARY_CSV = "summary.csv"
SUMMARY_JSON = "summary.json"

_RUN_RE = re.compile(r"^run_(\d+)\.npz$")
_TMP_MARK = ".tmp-"
_META = "__meta__"

Arrays = dict[str, NDArray[Any]]
EpisodeFn = Callable[[Any, str, int], Any]
"""``episode(scenario, policy, run_index)`` returning an object with ``to_arrays()``."""


class StudyInterruptedError(InfoacqError, RuntimeError):
    """A study stopped before all runs finished; its finished runs are saved on disk."""


# --------------------------------------------------------------------------------------------
# Small pure helpers
# --------------------------------------------------------------------------------------------


def run_file(out_dir: str | os.PathLike[str], run_index: int) -> Path:
    """Path of the file holding finished run ``run_index`` of the study in ``out_dir``."""
    return Path(out_dir) / RUNS_DIR / f"run_{run_index:05d}.npz"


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


def _tmp_path(final: Path) -> Path:
    return final.with_name(f".{final.name}{_TMP_MARK}{os.getpid()}-{uuid.uuid4().hex[:8]}")


def _is_tmp(name: str) -> bool:
    return name.startswith(".") and _TMP_MARK in name


@contextlib.contextmanager
def _atomic_path(final: Path) -> Iterator[Path]:
    """Yield a temporary path next to ``final``; move it onto ``final`` only on success."""
    tmp = _tmp_path(final)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, final)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def _write_text_atomic(final: Path, text: str) -> None:
    with _atomic_path(final) as tmp:
        tmp.write_text(text, encoding="utf-8")


def _remove_stale_temporaries(*folders: Path) -> None:
    for folder in folders:
        if folder.is_dir():
            for entry in folder.iterdir():
                if _is_tmp(entry.name) and entry.is_file():
                    with contextlib.suppress(FileNotFoundError):
                        entry.unlink()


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


# --------------------------------------------------------------------------------------------
# One task: all policies of one run
# --------------------------------------------------------------------------------------------


def _default_episode() -> EpisodeFn:
    from .episode import run_episode

    return run_episode


def simulate_run(
    scenario: Any, run_index: int, policies: Sequence[str], episode: EpisodeFn | None = None
) -> Arrays:
    """Every policy of run ``run_index``: ``{"<policy>/<key>": array}`` (a study's task).

    Args:
        scenario: the resolved scenario.
        run_index: the Monte-Carlo run (seeds the episode together with the scenario seed).
        policies: policy names, in output order.
        episode: ``episode(scenario, policy, run_index)``; default
            :func:`infoacq.sim.episode.run_episode`.
    """
    fn = episode if episode is not None else _default_episode()
    out: Arrays = {}
    for policy in policies:
        result = fn(scenario, policy, run_index)
        arrays = result.to_arrays() if hasattr(result, "to_arrays") else dict(result)
        for key, value in arrays.items():
            out[f"{policy}/{key}"] = np.asarray(value)
    return out


def _write_run(path: Path, arrays: Arrays, run_index: int, digest: str) -> None:
    meta = np.frombuffer(
        json.dumps({"run": run_index, "config_sha256": digest}).encode(), dtype=np.uint8
    )
    with _atomic_path(path) as tmp, open(tmp, "wb") as fh:
        payload: dict[str, Any] = {_META: meta, **arrays}
        np.savez(fh, **payload)
        fh.flush()


def _read_run(path: Path) -> tuple[dict[str, Any], Arrays]:
    with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as data:
        meta = json.loads(bytes(data[_META]).decode())
        arrays = {k: data[k] for k in data.files if k != _META}
    return meta, arrays


# --------------------------------------------------------------------------------------------
# Assembling the dataset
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
_ATTRS: dict[str, dict[str, str]] = {
    "robot": {"long_name": "robot (sensor) state x_k", "units": "m, m/s"},
    "target": {"long_name": "true target state y_k", "units": "m, m/s"},
    "estimate": {"long_name": "filtered target estimate ŷ_k", "units": "m, m/s"},
    "input_true": {"long_name": "true unknown input d_k", "units": "m/s^2"},
    "input_estimate": {"long_name": "estimated unknown input d̂_k", "units": "m/s^2"},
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
    "control_values": {"long_name": "applied control u_j (speed, heading)", "units": "m/s, rad"},
    "measurements": {"long_name": "measurement z_{j+1}", "units": "m, m/s"},
}
_DEFAULT_NAMES = {
    "robot_state": ("px", "py", "vx", "vy"),
    "target_state": ("px", "py", "vx", "vy"),
    "input": ("ax", "ay"),
    "measurement": ("px", "py", "vx", "vy"),
    "control_component": ("speed", "heading"),
}


def _component_names(dim: str, size: int) -> list[str]:
    base = dim.removesuffix("_col")
    names = _DEFAULT_NAMES.get(base)
    if names is not None and len(names) == size:
        return list(names)
    return [f"{base}{i}" for i in range(size)]


def assemble_dataset(
    runs: Sequence[Arrays],
    policies: Sequence[str],
    attrs: Mapping[str, Any] | None = None,
) -> xr.Dataset:
    """Stack per-run arrays into one dataset with dims run × policy × step × component.

    Args:
        runs: for each run (in run order), ``{"<policy>/<key>": array}`` as returned by
            :func:`simulate_run`.
        policies: policy names (the ``policy`` coordinate).
        attrs: dataset attributes (e.g. the resolved config as TOML text).

    Returns:
        A dataset whose variables are the episode arrays with leading dims ``(run, policy)``;
        a first axis of length ``T+1`` is ``step`` (k = 0..T), of length ``T`` is ``stage``
        (decision k = 0..T-1); other axes are named components with coordinates.
    """
    if not runs:
        raise ConfigError("a study needs at least one run; set study.runs >= 1")
    keys = sorted({k.split("/", 1)[1] for k in runs[0] if "/" in k})
    n_steps = max((runs[0][f"{policies[0]}/{k}"].shape or (0,))[0] for k in keys) - 1
    data_vars: dict[str, Any] = {}
    coords: dict[str, Any] = {
        "run": np.arange(len(runs)),
        "policy": np.array(list(policies)),
        "step": np.arange(n_steps + 1),
        "stage": np.arange(n_steps),
    }
    for key in keys:
        stacked = np.stack([np.stack([r[f"{p}/{key}"] for p in policies]) for r in runs])
        shape = stacked.shape[2:]
        dims: list[str] = ["run", "policy"]
        rest = list(_AXES.get(key, ()))
        for axis, size in enumerate(shape):
            if axis == 0 and size == n_steps + 1:
                dims.append("step")
            elif axis == 0 and size == n_steps:
                dims.append("stage")
            else:
                dim = rest.pop(0) if rest else f"{key}_axis{axis}"
                dims.append(dim)
                if dim not in coords:
                    coords[dim] = _component_names(dim, size)
        data_vars[key] = (dims, stacked, dict(_ATTRS.get(key, {})))
    import xarray as xr

    ds = xr.Dataset(data_vars, coords=coords, attrs=dict(attrs or {}))
    ds["step"].attrs["long_name"] = "time step k"
    ds["stage"].attrs["long_name"] = (
        "stage j: from step k = j to k = j + 1 (plan, u_j, d_j, z_{j+1})"
    )
    return ds


def load_results(out_dir_or_file: str | os.PathLike[str]) -> xr.Dataset:
    """Load an assembled study (``results.nc`` or the directory holding it) into memory."""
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
            return ds.load()
    except ImportError as exc:
        raise _missing_hdf5(exc) from None


def _missing_hdf5(exc: ImportError) -> ConfigError:
    return ConfigError(
        f"netCDF files need the h5netcdf engine with h5py ({exc}); install it with pip install h5py"
    )


def _write_dataset(ds: xr.Dataset, final: Path) -> None:
    try:
        with _atomic_path(final) as tmp:
            ds.to_netcdf(tmp, engine="h5netcdf")
    except ImportError as exc:
        raise _missing_hdf5(exc) from None


# --------------------------------------------------------------------------------------------
# Executors
# --------------------------------------------------------------------------------------------


class _InlineExecutor(cf.Executor):
    """Runs each task in the calling process when it is submitted (``workers=1``)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
        future: cf.Future[Any] = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:
            future.set_exception(exc)
        return future


def _worker_init() -> None:
    # Ctrl-C reaches the whole process group; only the parent handles it (and then stops the
    # workers), so that a study interrupts cleanly and prints no traceback per worker.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(ImportError):
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)  # one BLAS thread per worker process: no oversubscription


def _process_pool(workers: int) -> cf.ProcessPoolExecutor:
    methods = multiprocessing.get_all_start_methods()
    ctx: Any
    if "forkserver" in methods:
        # forkserver: safe with threads in the parent (progress bar, Dask) and fast per worker.
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["infoacq.sim.montecarlo", "infoacq.sim.episode"])
    else:
        ctx = multiprocessing.get_context("spawn")
    return cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init)


def _stop_process_pool(pool: cf.ProcessPoolExecutor) -> None:
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.terminate()
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.join(timeout=5)


@contextlib.contextmanager
def _dask_executor(cluster: str, workers: int) -> Iterator[tuple[cf.Executor, int]]:
    """A Dask ``ClientExecutor`` and the cluster's total number of worker threads."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError(
            f"cluster={cluster!r} needs Dask distributed; install it with"
            " pip install 'infoacq[dask]'"
        ) from None
    local = None
    try:
        if cluster == "local":
            local = LocalCluster(
                n_workers=max(1, workers),
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
            )
            client = Client(local)
        elif re.match(r"^[a-z]+://", cluster):
            client = Client(cluster, timeout="20s")
        else:
            raise ConfigError(
                f"cluster must be 'local' or a scheduler address like tcp://host:8786;"
                f" got {cluster!r}"
            )
    except OSError as exc:
        if local is not None:
            local.close()
        raise ConfigError(f"cannot connect to the Dask scheduler at {cluster}: {exc}") from None
    try:
        threads = sum(client.nthreads().values()) or max(1, workers)
        yield client.get_executor(pure=False), threads
    finally:
        client.close()
        if local is not None:
            local.close()


# --------------------------------------------------------------------------------------------
# Progress
# --------------------------------------------------------------------------------------------


class _Progress:
    """A rich progress bar on stderr, or nothing."""

    def __init__(self, enabled: bool, total: int, done: int, label: str) -> None:
        self._bar: Any = None
        self._task: Any = None
        if enabled:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self._bar = Progress(
                TextColumn("[bold]{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("runs"),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
                console=Console(stderr=True),
                transient=False,
            )
            self._task = self._bar.add_task(label, total=total, completed=done)

    def __enter__(self) -> _Progress:
        if self._bar is not None:
            self._bar.start()
        return self

    def advance(self) -> None:
        if self._bar is not None:
            self._bar.advance(self._task)

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.stop()


# --------------------------------------------------------------------------------------------
# The study
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StudyResult:
    """What :func:`run_study` produced.

    Attributes:
        out_dir: the study directory.
        dataset: the assembled results (also in ``out_dir/results.nc``).
        summary: the summary table and paper-claims check (also in ``summary.json``).
        runs_computed: runs computed by this call.
        runs_reused: finished runs found on disk and reused (resumption).
        seconds: wall time of this call.
    """

    out_dir: Path
    dataset: xr.Dataset
    summary: dict[str, Any]
    runs_computed: int
    runs_reused: int
    seconds: float

    @property
    def results_path(self) -> Path:
        return self.out_dir / RESULTS_FILE

    @property
    def files(self) -> dict[str, Path]:
        """The study's final files by role."""
        return {
            "results": self.out_dir / RESULTS_FILE,
            "summary_csv": self.out_dir / SUMMARY_CSV,
            "summary_json": self.out_dir / SUMMARY_JSON,
            "scenario": self.out_dir / SCENARIO_FILE,
            "runs": self.out_dir / RUNS_DIR,
        }


def _scenario_config(scenario: Any) -> tuple[str, dict[str, Any]]:
    text = scenario.to_toml()
    return text, tomllib.loads(text)


def _check_or_write_config(out_dir: Path, text: str, config: dict[str, Any]) -> None:
    saved_path = out_dir / SCENARIO_FILE
    if saved_path.is_file():
        try:
            saved = tomllib.loads(saved_path.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{saved_path} is not valid TOML ({exc}); use a new --out") from None
        where = _first_difference(saved, config)
        if where is not None:
            raise ConfigError(
                f"{out_dir} holds a study of a different configuration ({where}:"
                f" saved {_lookup(saved, where)!r}, requested {_lookup(config, where)!r});"
                " choose another output directory or delete that one to start afresh"
            )
        return
    if finished_runs(out_dir):
        raise ConfigError(
            f"{out_dir / RUNS_DIR} holds run files but {saved_path.name} is missing, so they"
            " cannot be checked against this scenario; delete them or use another directory"
        )
    _write_text_atomic(saved_path, text)


def _policy_names(scenario: Any) -> tuple[str, ...]:
    raw = getattr(scenario, "policy_names", None)
    if raw is None:
        raw = [getattr(p, "name", p) for p in scenario.policies]
    names = tuple(str(p) for p in raw)
    if not names:
        raise ConfigError("the scenario names no policies; add [[policies]] with name and method")
    if len(set(names)) != len(names):
        raise ConfigError(f"the scenario lists a policy twice: {list(names)}")
    return names


def _study_numbers(scenario: Any) -> tuple[int, int, int]:
    study = scenario.study
    runs, steps, seed = int(study.runs), int(study.steps), int(study.seed)
    if runs < 1:
        raise ConfigError(f"study.runs must be >= 1; got {runs}")
    return runs, steps, seed


def _dataset_attrs(scenario: Any, text: str, digest: str) -> dict[str, Any]:
    runs, steps, seed = _study_numbers(scenario)
    attrs: dict[str, Any] = {
        "title": "infoacq Monte-Carlo study",
        "infoacq_version": __version__,
        "config_toml": text,
        "config_sha256": digest,
        "runs": runs,
        "steps": steps,
        "seed": seed,
        "policies": ",".join(_policy_names(scenario)),
        "regions_json": json.dumps(_scenario_regions(scenario)),
        "target_position_index": list(_target_index(scenario, "position", (0, 1))),
        "target_velocity_index": list(_target_index(scenario, "velocity", (2, 3))),
        "nondeterministic_variables": "plan_seconds",
        "Conventions": "CF-1.8",
    }
    return attrs


def _scenario_regions(scenario: Any) -> list[dict[str, Any]]:
    """Clouds of the scenario as plain dictionaries (for figures), if it has any."""
    regions = getattr(scenario, "regions", None)
    if callable(regions):
        regions = regions()
    if regions is not None and hasattr(regions, "to_list"):
        return list(regions.to_list())
    return []


def _target_index(scenario: Any, which: str, default: tuple[int, int]) -> tuple[int, ...]:
    target = getattr(scenario, "target", None)
    for name in (f"{which}_index", f"{which}_indices", which):
        value = getattr(target, name, None)
        if isinstance(value, (tuple, list)) and all(isinstance(v, int) for v in value):
            return tuple(value)
    return default


def _load_finished(
    out_dir: Path,
    runs: int,
    digest: str,
    policies: Sequence[str],
    only: Sequence[int] | None = None,
) -> dict[int, Arrays]:
    """Finished runs on disk (or those of ``only``) that belong to this configuration."""
    loaded: dict[int, Arrays] = {}
    wanted = None if only is None else set(only)
    for index in finished_runs(out_dir):
        if wanted is not None and index not in wanted:
            continue
        path = run_file(out_dir, index)
        if index >= runs:
            raise ConfigError(f"{path} has run index {index} >= study.runs = {runs}")
        try:
            meta, arrays = _read_run(path)
        except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError):
            # Unreadable (e.g. written while the disk filled up): compute this run again.
            path.unlink(missing_ok=True)
            continue
        if meta.get("config_sha256") != digest or meta.get("run") != index:
            raise ConfigError(
                f"{path} was written by another configuration than {SCENARIO_FILE};"
                " delete the run files or use another output directory"
            )
        if {k.split("/", 1)[0] for k in arrays} != set(policies):
            path.unlink(missing_ok=True)
            continue
        loaded[index] = arrays
    return loaded


def run_study(
    scenario: Scenario,
    out_dir: str | os.PathLike[str],
    *,
    executor: cf.Executor | None = None,
    workers: int = 1,
    cluster: str | None = None,
    progress: bool | None = None,
    resume: bool = True,
    episode: EpisodeFn | None = None,
    max_in_flight: int | None = None,
) -> StudyResult:
    """Run (or resume) a Monte-Carlo study and write its results as they complete.

    Each task computes every policy of one run (``simulate_run``); its arrays are written to
    ``out_dir/runs/run_NNNNN.npz`` as soon as it finishes. When all runs exist they are
    assembled into ``results.nc`` with ``summary.csv`` and ``summary.json``.

    Args:
        scenario: the resolved scenario (policies, study.runs, study.steps, study.seed).
        out_dir: the study directory (created if needed).
        executor: any ``concurrent.futures.Executor`` to run tasks on; it is not shut down.
        workers: size of the local process pool when neither ``executor`` nor ``cluster`` is
            given (1 runs in this process), or of the local Dask cluster.
        cluster: ``"local"`` starts a ``distributed.LocalCluster`` with ``workers`` workers;
            ``"tcp://host:port"`` connects to a running scheduler (needs ``infoacq[dask]``).
        progress: show a progress bar; ``None`` shows it when stdout is a terminal.
        resume: reuse finished runs found in ``out_dir`` (their config must match); with
            ``False`` an existing study in ``out_dir`` is refused.
        episode: ``episode(scenario, policy, run_index) -> EpisodeResult``, a picklable
            top-level function; default :func:`infoacq.sim.episode.run_episode`.
        max_in_flight: most tasks submitted but not finished at once (default 2 per worker
            process or Dask worker thread, 64 for a given ``executor``).

    A script that calls this with ``workers > 1`` must guard its entry point with
    ``if __name__ == "__main__":``: worker processes are started with the ``forkserver`` (or
    ``spawn``) method, which re-imports the main module.

    Returns:
        The assembled dataset (as read back from ``results.nc``), summary and counts.

    Raises:
        ConfigError: bad arguments, or ``out_dir`` holds a study of another configuration.
        StudyInterruptedError: a worker died; the finished runs are on disk, re-run to resume.
        KeyboardInterrupt: on Ctrl-C, after the pool is stopped; finished runs are on disk.
    """
    start = time.perf_counter()
    if executor is not None and cluster is not None:
        raise ConfigError("pass either executor or cluster to run_study, not both")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers must be an integer >= 1; got {workers!r}")
    policies = _policy_names(scenario)
    runs, _steps, _seed = _study_numbers(scenario)
    text, config = _scenario_config(scenario)
    digest = config_digest(config)

    check_runnable = getattr(scenario, "check_runnable", None)
    if check_runnable is not None:  # refuse before anything is written
        check_runnable()

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"output path {out} exists and is not a directory; choose another")
    if not resume and ((out / SCENARIO_FILE).exists() or finished_runs(out)):
        raise ConfigError(f"{out} already holds a study; delete it or choose another --out")
    (out / RUNS_DIR).mkdir(parents=True, exist_ok=True)
    _remove_stale_temporaries(out, out / RUNS_DIR)
    _check_or_write_config(out, text, config)

    done = _load_finished(out, runs, digest, policies)
    reused = len(done)
    todo = [i for i in range(runs) if i not in done]
    show = sys.stdout.isatty() if progress is None else bool(progress)

    if todo:
        with contextlib.ExitStack() as stack:
            pool: cf.Executor
            own_pool: cf.ProcessPoolExecutor | None = None
            if executor is not None:
                pool, window = executor, max_in_flight or 64
            elif cluster is not None:
                pool, threads = stack.enter_context(_dask_executor(cluster, workers))
                window = max_in_flight or 2 * threads
            elif workers == 1 or len(todo) == 1:
                pool, window = _InlineExecutor(), 1
            else:
                own_pool = _process_pool(min(workers, len(todo)))
                pool, window = own_pool, max_in_flight or 2 * workers
            bar = stack.enter_context(
                _Progress(show, total=runs, done=reused, label=f"study {out.name}")
            )
            _execute(pool, own_pool, scenario, policies, todo, window, episode, bar, out, digest)
        done.update(_load_finished(out, runs, digest, policies, only=todo))

    dataset = assemble_dataset(
        [done[i] for i in range(runs)], policies, _dataset_attrs(scenario, text, digest)
    )
    _write_dataset(dataset, out / RESULTS_FILE)
    dataset = load_results(out)  # exactly what is on disk (attributes as netCDF stores them)
    summary = _summarise(dataset)
    _write_text_atomic(out / SUMMARY_JSON, json.dumps(summary, indent=2, default=_json_default))
    _write_text_atomic(out / SUMMARY_CSV, _summary_csv(summary["policies"]))
    return StudyResult(
        out_dir=out,
        dataset=dataset,
        summary=summary,
        runs_computed=len(todo),
        runs_reused=reused,
        seconds=time.perf_counter() - start,
    )


def _execute(
    pool: cf.Executor,
    own_pool: cf.ProcessPoolExecutor | None,
    scenario: Any,
    policies: Sequence[str],
    todo: Sequence[int],
    window: int,
    episode: EpisodeFn | None,
    bar: _Progress,
    out: Path,
    digest: str,
) -> None:
    pending: dict[cf.Future[Arrays], int] = {}
    queue = iter(todo)
    finished = 0
    completed = False

    def fill() -> None:
        while len(pending) < max(1, window):
            index = next(queue, None)
            if index is None:
                return
            pending[pool.submit(simulate_run, scenario, index, policies, episode)] = index

    try:
        fill()
        while pending:
            ready, _ = cf.wait(list(pending), return_when=cf.FIRST_COMPLETED)
            for future in sorted(ready, key=lambda f: pending[f]):
                index = pending.pop(future)
                try:
                    arrays = future.result()
                except cf.process.BrokenProcessPool as exc:
                    raise StudyInterruptedError(
                        f"a worker process died during run {index} ({exc}); {finished} runs"
                        f" finished in this call are saved in {out / RUNS_DIR}; re-run the"
                        " same command to resume"
                    ) from None
                _write_run(run_file(out, index), arrays, index, digest)
                finished += 1
                bar.advance()
            fill()
        completed = True
    finally:
        if not completed:
            for future in pending:
                future.cancel()
            if own_pool is not None:
                _stop_process_pool(own_pool)
        elif own_pool is not None:
            own_pool.shutdown(wait=True)


# --------------------------------------------------------------------------------------------
# Summary files
# --------------------------------------------------------------------------------------------


def _summarise(dataset: xr.Dataset) -> dict[str, Any]:
    from . import metrics

    m = metrics.compute_metrics(dataset)
    rows = metrics.summary_table(m)
    claims = [c.to_dict() for c in metrics.paper_claims(m)] if metrics.has_paper_pair(m) else []
    return {
        "infoacq_version": __version__,
        "runs": int(dataset.sizes["run"]),
        "steps": int(dataset.sizes["step"]) - 1,
        "policies": rows,
        "claims": claims,
    }


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot serialise {type(value).__name__}")


def _summary_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    import csv
    import io

    buffer = io.StringIO()
    if rows:
        writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _csv_cell(v) for k, v in row.items()})
    return buffer.getvalue()


def _csv_cell(value: Any) -> Any:
    if isinstance(value, float):
        return repr(value)
    return value
