"""Monte-Carlo studies: many closed-loop episodes over any ``concurrent.futures.Executor``.

A study runs every policy of a scenario (or a chosen subset) on ``runs`` independent
episodes (paper Section VI: 150 Monte-Carlo simulations of 51 steps, greedy against RVI).
One *task* is one run index with all of its policies, so that the policies of a run (which
share its start, target path and noise draws) stay together on one worker and a finished
run is one unit on disk (:mod:`infoacq.sim.store`); the results are assembled into one
dataset (:mod:`infoacq.sim.dataset`) with the world the figures draw.

Tasks execute on a local process pool (default), in-process (``workers=1``), on any
executor the caller passes, or on a Dask cluster through ``Client.get_executor()``
(:mod:`infoacq.sim.executors`). Episodes are deterministic functions of the scenario's seed
and the run index, so results are bitwise identical whatever executes them, and a policy's
results do not depend on which other policies run with it; only the measured planning wall
times (``plan_seconds``) differ between executions.

Re-running the same study resumes: finished runs are loaded, missing ones are computed, and
the assembled results equal those of an uninterrupted study.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import os
import sys
import time
import tomllib
from collections.abc import Callable, Collection, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import __version__
from .._atomic import remove_stale_temporaries
from ..errors import ConfigError, InfoacqError
from . import dataset, store
from .config import dump_toml
from .config.scenario import Scenario
from .dataset import Arrays
from .executors import StudyExecutor, check_dask_available, stop_process_pool, study_executor
from .world import (
    check_runnable,
    check_starts_unblocked,
    robot_model,
    sensor_model,
    target_model,
)
from .world_description import WorldDescription

if TYPE_CHECKING:
    import xarray as xr

__all__ = [
    "PROGRESS_SECONDS",
    "EpisodeFn",
    "StudyInterruptedError",
    "StudyResult",
    "assemble_results",
    "progress_line",
    "run_study",
    "select_policies",
    "simulate_run",
    "summarise_results",
]

EpisodeFn = Callable[[Any, str, int], Any]
"""``episode(scenario, policy, run_index)`` returning an object with ``to_arrays()``."""


class StudyInterruptedError(InfoacqError, RuntimeError):
    """A study stopped before all runs finished; its finished runs are saved on disk."""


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
        return self.out_dir / store.RESULTS_FILE

    @property
    def files(self) -> dict[str, Path]:
        """The study's final files by role."""
        return {
            "results": self.out_dir / store.RESULTS_FILE,
            "summary_csv": self.out_dir / store.SUMMARY_CSV,
            "summary_json": self.out_dir / store.SUMMARY_JSON,
            "scenario": self.out_dir / store.SCENARIO_FILE,
            "runs": self.out_dir / store.RUNS_DIR,
        }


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


# --------------------------------------------------------------------------------------------
# The scenario's policies and numbers
# --------------------------------------------------------------------------------------------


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


def select_policies(scenario: Scenario, policies: Collection[str] | None) -> Scenario:
    """The scenario restricted to the named policies (in the scenario's order).

    The result is a scenario like any other: its ``to_toml()`` (the study's saved
    configuration) lists only these policies, so a study of a subset resumes only as that
    subset.

    Args:
        scenario: the resolved scenario.
        policies: names of some of its policies; ``None`` keeps them all.

    Raises:
        ConfigError: an empty selection, or a name the scenario does not have.
    """
    if policies is None:
        return scenario
    wanted = [str(p) for p in policies]
    choices = _policy_names(scenario)
    unknown = [p for p in wanted if p not in choices]
    if unknown or not wanted:
        what = f"no policy named {unknown[0]!r}" if unknown else "no policy selected"
        raise ConfigError(
            f"policies: {what} in scenario {scenario.name!r}; choose from {', '.join(choices)}"
        )
    if set(wanted) == set(choices):
        return scenario
    from .scenario import scenario_from_dict

    data = scenario.to_dict()
    data["policies"] = [p for p in data["policies"] if p["name"] in set(wanted)]
    return scenario_from_dict(data, name=scenario.name)


def _study_numbers(scenario: Any) -> tuple[int, int, int]:
    study = scenario.study
    runs, steps, seed = int(study.runs), int(study.steps), int(study.seed)
    if runs < 1:
        raise ConfigError(f"study.runs must be >= 1; got {runs}")
    return runs, steps, seed


def _policy_filters(scenario: Any, policies: Sequence[str]) -> list[str]:
    return [str(scenario.policy(name).filter) for name in policies]


def _scenario_axes(scenario: Any) -> dict[str, dataset.AxisLabels] | None:
    """The component names and units of the scenario's models (:func:`dataset.model_axes`);
    None (the paper's) for an object that is not a :class:`Scenario`."""
    if not isinstance(scenario, Scenario):
        return None
    robot = robot_model(scenario)
    return dataset.model_axes(robot, sensor_model(scenario, robot), target_model(scenario))


def _dataset_attrs(scenario: Any, text: str, digest: str) -> dict[str, Any]:
    """The results' attributes: the configuration, the study's numbers, the target's
    position and velocity indices (:func:`~infoacq.sim.dataset.target_layout`; the paper
    target's for an object that is not a :class:`Scenario`) and the world the figures
    draw (:class:`~infoacq.sim.world_description.WorldDescription`)."""
    runs, steps, seed = _study_numbers(scenario)
    position, velocity = (
        dataset.target_layout(target_model(scenario))
        if isinstance(scenario, Scenario)
        else dataset.paper_layout()
    )
    return {
        "title": "infoacq Monte-Carlo study",
        "infoacq_version": __version__,
        "config_toml": text,
        "config_sha256": digest,
        "runs": runs,
        "steps": steps,
        "seed": seed,
        "policies": ",".join(_policy_names(scenario)),
        "target_position_index": list(position),
        "target_velocity_index": list(velocity),
        "nondeterministic_variables": "plan_seconds",
        "Conventions": "CF-1.8",
        **WorldDescription.of_scenario(scenario).to_attrs(),
    }


# --------------------------------------------------------------------------------------------
# Progress
# --------------------------------------------------------------------------------------------


PROGRESS_SECONDS = 5.0
"""Seconds between two plain progress lines (when stderr is not a terminal)."""


def _clock(seconds: float) -> str:
    whole = round(seconds)
    return f"{whole // 3600:d}:{whole // 60 % 60:02d}:{whole % 60:02d}"


def progress_line(label: str, done: int, total: int, computed: int, elapsed: float) -> str:
    """A plain progress line: runs done of ``total``, time elapsed and estimated remaining
    (from the ``computed`` runs finished in ``elapsed`` seconds by this call)."""
    if computed > 0:
        remaining = f"~{_clock(elapsed / computed * (total - done))} remaining"
    else:
        remaining = "remaining time not known yet"
    return f"infoacq: {label}: {done}/{total} runs done, {_clock(elapsed)} elapsed, {remaining}"


class _Progress:
    """Progress on stderr: a rich bar on a terminal, a plain line every
    :data:`PROGRESS_SECONDS` otherwise (e.g. a log file), or nothing."""

    def __init__(self, enabled: bool, total: int, done: int, label: str) -> None:
        self._bar: Any = None
        self._task: Any = None
        terminal = sys.stderr is not None and sys.stderr.isatty()
        self._lines = enabled and not terminal
        self._label, self._total, self._done, self._first = label, total, done, done
        self._start = self._last = time.monotonic()
        if enabled and not self._lines:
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
        self._done += 1
        if self._bar is not None:
            self._bar.advance(self._task)
        self.tick()

    def tick(self) -> None:
        """Print a plain line if :data:`PROGRESS_SECONDS` passed since the last one."""
        now = time.monotonic()
        if not self._lines or now - self._last < PROGRESS_SECONDS:
            return
        self._last = now
        line = progress_line(
            self._label, self._done, self._total, self._done - self._first, now - self._start
        )
        print(line, file=sys.stderr, flush=True)

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.stop()


# --------------------------------------------------------------------------------------------
# The study
# --------------------------------------------------------------------------------------------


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
    policies: Collection[str] | None = None,
    wait: bool = False,
) -> StudyResult:
    """Run (or resume) a Monte-Carlo study and write its results as they complete.

    Each task computes every policy of one run (:func:`simulate_run`); its arrays are written
    to ``out_dir/runs/run_NNNNN.npz`` as soon as it finishes. When all runs exist they are
    assembled into ``results.nc`` with ``summary.csv`` and ``summary.json``.

    Args:
        scenario: the resolved scenario (policies, study.runs, study.steps, study.seed).
        out_dir: the study directory (created if needed).
        executor: any ``concurrent.futures.Executor`` to run tasks on; it is not shut down.
        workers: size of the local process pool when neither ``executor`` nor ``cluster`` is
            given (1 runs in this process), or of the local Dask cluster.
        cluster: ``"local"`` starts a ``distributed.LocalCluster`` with ``workers`` workers;
            ``"tcp://host:port"`` connects to a running scheduler (needs ``infoacq[dask]``).
        progress: show progress on stderr (``None``, the default, and ``True``): a bar when
            stderr is a terminal, else a plain line every :data:`PROGRESS_SECONDS`
            (runs done, time elapsed and remaining); ``False`` shows nothing.
        resume: reuse finished runs found in ``out_dir`` (their config must match); with
            ``False`` an existing study in ``out_dir`` is refused.
        episode: ``episode(scenario, policy, run_index) -> EpisodeResult``, a picklable
            top-level function; default :func:`infoacq.sim.episode.run_episode`.
        max_in_flight: most tasks submitted but not finished at once (default 2 per worker
            process or Dask worker thread, 64 for a given ``executor``).
        policies: run only these of the scenario's policies (:func:`select_policies`); the
            saved ``scenario.toml`` then lists only them. ``None`` runs them all.
        wait: when another study holds ``out_dir`` (:func:`infoacq.sim.store.study_lock`),
            wait for it instead of refusing at once.

    A script that calls this with ``workers > 1`` should guard its entry point with
    ``if __name__ == "__main__":``: worker processes are forked on Linux when this process
    runs a single thread, but elsewhere they are started with the ``forkserver`` (or
    ``spawn``) method, which re-imports the main module
    (:func:`~infoacq.sim.executors.worker_start_method`).

    Returns:
        The assembled dataset (as read back from ``results.nc``), summary and counts.

    Raises:
        ConfigError: bad arguments, the obstacles trap a robot at a run's start
            (:func:`~infoacq.sim.world.check_starts_unblocked`; refused before ``out_dir`` is
            touched), ``out_dir`` holds finished runs of another configuration or a run
            file it cannot read, or another study is writing into it.
        StudyInterruptedError: a worker died; the finished runs are on disk, re-run to resume.
        InfoacqError: a run failed (its error, of its type, naming the run and saying that
            the finished runs are on disk and re-running resumes).
        KeyboardInterrupt: on Ctrl-C, after the pool is stopped; finished runs are on disk.
    """
    start = time.perf_counter()
    if executor is not None and cluster is not None:
        raise ConfigError("pass either executor or cluster to run_study, not both")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"workers must be an integer >= 1; got {workers!r}")
    scenario = select_policies(scenario, policies)
    _policy_names(scenario)  # refuse before anything is written
    _study_numbers(scenario)
    config, files = store.portable_config(scenario.to_dict())
    text = dump_toml(config)
    config = tomllib.loads(text)
    digest = store.config_digest(config)

    if isinstance(scenario, Scenario):  # refuse before anything is written
        check_runnable(scenario)
        check_starts_unblocked(scenario)

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"output path {out} exists and is not a directory; choose another")
    if not resume and ((out / store.SCENARIO_FILE).exists() or store.finished_runs(out)):
        raise ConfigError(f"{out} already holds a study; delete it or choose another --out")
    if executor is None:
        check_dask_available(cluster)  # before anything is written
    out.mkdir(parents=True, exist_ok=True)
    with store.study_lock(out, wait=wait):
        return _run_locked(
            scenario,
            out,
            start=start,
            text=text,
            config=config,
            files=files,
            digest=digest,
            executor=executor,
            workers=workers,
            cluster=cluster,
            progress=progress is not False,
            episode=episode,
            max_in_flight=max_in_flight,
        )


def _run_locked(
    scenario: Any,
    out: Path,
    *,
    start: float,
    text: str,
    config: dict[str, Any],
    files: dict[str, Path],
    digest: str,
    executor: cf.Executor | None,
    workers: int,
    cluster: str | None,
    progress: bool,
    episode: EpisodeFn | None,
    max_in_flight: int | None,
) -> StudyResult:
    """:func:`run_study` once it holds the lock on ``out``."""
    names = _policy_names(scenario)
    runs, _steps, _seed = _study_numbers(scenario)
    (out / store.RUNS_DIR).mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(out, out / store.RUNS_DIR, out / store.MAP_DIR)
    store.check_or_write_config(out, text, config, files)

    done = store.load_finished(out, runs, digest, names)
    reused = len(done)
    todo = [i for i in range(runs) if i not in done]
    show = progress

    if todo:
        with contextlib.ExitStack() as stack:
            chosen = study_executor(
                stack,
                executor=executor,
                cluster=cluster,
                workers=workers,
                tasks=len(todo),
                max_in_flight=max_in_flight,
            )
            bar = stack.enter_context(
                _Progress(show, total=runs, done=reused, label=f"study {out.name}")
            )
            done.update(_execute(chosen, scenario, names, todo, episode, bar, out, digest))

    try:
        assembled = dataset.assemble_dataset(
            [done[i] for i in range(runs)],
            names,
            _dataset_attrs(scenario, text, digest),
            filters=_policy_filters(scenario, names),
            axes=_scenario_axes(scenario),
        )
    except ConfigError as exc:  # name the folder; nothing on disk is touched
        raise ConfigError(f"{out / store.RUNS_DIR}: {exc}") from None
    store.write_dataset(assembled, out / store.RESULTS_FILE)
    results = store.load_results(out)  # exactly what is on disk (as netCDF stores it)
    summary = summarise_results(results, scenario)
    from .summary import write_summary  # with the metrics: not in worker processes

    write_summary(out, summary)
    return StudyResult(
        out_dir=out,
        dataset=results,
        summary=summary,
        runs_computed=len(todo),
        runs_reused=reused,
        seconds=time.perf_counter() - start,
    )


def _execute(
    chosen: StudyExecutor,
    scenario: Any,
    policies: Sequence[str],
    todo: Sequence[int],
    episode: EpisodeFn | None,
    bar: _Progress,
    out: Path,
    digest: str,
) -> dict[int, Arrays]:
    """Submit the runs of ``todo`` (at most ``chosen.window`` at a time) and write each one
    as it finishes; on any error or Ctrl-C cancel the rest and stop an own process pool.

    Returns:
        The arrays of every run of ``todo`` by run index (as written: a run file holds the
        same arrays exactly, so they need not be read back).
    """
    pending: dict[cf.Future[Arrays], int] = {}
    results: dict[int, Arrays] = {}
    queue = iter(todo)
    finished = 0
    completed = False

    def fill() -> None:
        while len(pending) < max(1, chosen.window):
            index = next(queue, None)
            if index is None:
                return
            future = chosen.pool.submit(simulate_run, scenario, index, policies, episode)
            pending[future] = index

    try:
        fill()
        while pending:
            ready, _ = cf.wait(
                list(pending), timeout=max(PROGRESS_SECONDS, 0.1), return_when=cf.FIRST_COMPLETED
            )
            bar.tick()
            for future in sorted(ready, key=lambda f: pending[f]):
                index = pending.pop(future)
                try:
                    arrays = future.result()
                except BrokenProcessPool as exc:
                    raise StudyInterruptedError(
                        f"a worker process died during run {index} ({exc}); {finished} runs"
                        f" finished in this call are saved in {out / store.RUNS_DIR}; re-run"
                        " the same command to resume"
                    ) from None
                except InfoacqError as exc:
                    raise _run_failed(exc, index, out) from exc
                store.write_run(store.run_file(out, index), arrays, index, digest)
                results[index] = arrays
                finished += 1
                bar.advance()
            fill()
        completed = True
    finally:
        if not completed:
            for future in pending:
                future.cancel()
            if chosen.own_pool is not None:
                stop_process_pool(chosen.own_pool)
        elif chosen.own_pool is not None:
            chosen.own_pool.shutdown(wait=True)
    return results


def _run_failed(exc: InfoacqError, index: int, out: Path) -> InfoacqError:
    """The error of run ``index`` (same type), saying which run failed and that the study
    directory keeps the finished runs, so that re-running resumes from them."""
    saved = len(store.finished_runs(out))
    kept = f"its {saved} finished runs are saved" if saved else "no run had finished"
    return type(exc)(
        f"run {index} failed: {exc}; the study in {out} stays resumable ({kept}):"
        " re-running the same command resumes it"
    )


def assemble_results(
    scenario: Scenario, runs: Sequence[Arrays], policies: Sequence[str], filters: Sequence[str]
) -> xr.Dataset:
    """The results a study of ``scenario`` assembles, in memory, from the arrays of its runs
    (in run order, each ``{"<policy>/<key>": array}`` as :func:`simulate_run` returns them)
    for ``policies`` whose beliefs come from ``filters``: the dataset of ``results.nc``, with
    the same attributes (the configuration, the target's layout, the world), brought to the
    form :func:`~infoacq.sim.store.load_results` returns.

    Raises:
        ConfigError: runs whose arrays do not fit together.
    """
    from .dataset import upgrade_dataset

    config, _ = store.portable_config(scenario.to_dict())
    text = dump_toml(config)
    digest = store.config_digest(tomllib.loads(text))
    attrs = _dataset_attrs(scenario, text, digest) | {"policies": ",".join(policies)}
    assembled = dataset.assemble_dataset(
        list(runs), policies, attrs, filters=list(filters), axes=_scenario_axes(scenario)
    )
    return upgrade_dataset(assembled)


def summarise_results(results: xr.Dataset, scenario: Any) -> dict[str, Any]:
    """What a study writes into ``summary.json``: the per-policy summary rows of
    :func:`~infoacq.sim.summary.summary_table` (with every path re-scored by the reference
    filters on the scenario's models, :mod:`infoacq.sim.reference`, over the steps before
    any policy's first miss) and, when the study has both, the paper-claims check."""
    from .claims import has_paper_pair, paper_claims
    from .metrics import compute_metrics
    from .reference import reference_information, reference_maps
    from .summary import summary_table
    from .world import build_world

    m = compute_metrics(results)
    reference = None  # the summary reports the re-scoring of one target only
    if "in_range" in results and m.targets == 1:
        world = build_world(scenario, policies=())  # the models only
        reference = reference_information(
            results,
            world.sensor,
            reference_maps(world.targets[0]),
            report_misses=world.report_misses,
            miss_rules=world.miss_rules,
        )
    # The paper's claims are about one target.
    claims = [c.to_dict() for c in paper_claims(m)] if has_paper_pair(m) and m.targets == 1 else []
    return {
        "infoacq_version": __version__,
        "runs": int(results.sizes["run"]),
        "steps": int(results.sizes["step"]) - 1,
        "policies": summary_table(m, reference),
        "claims": claims,
    }
