"""Monte-Carlo studies: identity across executors, resumption, atomic files, config checks.

Every study here runs the real closed-loop episodes of a tiny scenario (3 runs × 5 steps,
horizon 2, policies greedy and rvi). "Identical" means bitwise equal arrays for every
variable except the measured planning wall times ``plan_seconds``.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import os
import shutil
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import xarray as xr

import infoacq
from infoacq.errors import ConfigError, ModelError
from infoacq.sim.dataset import PER_TARGET, TARGET_DIM, assemble_dataset, split_key
from infoacq.sim.episode import run_episode
from infoacq.sim.montecarlo import (
    RESULTS_FILE,
    SCENARIO_FILE,
    StudyInterruptedError,
    StudyResult,
    finished_runs,
    load_results,
    run_file,
    run_study,
)
from infoacq.sim.scenario import Scenario, with_overrides
from infoacq.sim.store import read_run, write_run
from tests.helpers import TIMING, TINY, assert_identical, tiny_scenario


def temporaries(out: Path) -> list[Path]:
    return [p for p in out.rglob(".*") if ".tmp-" in p.name]


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, xr.Dataset]:
    """An uninterrupted in-process study (workers=1) of the tiny scenario."""
    out = tmp_path_factory.mktemp("reference")
    result = run_study(tiny_scenario(), out, workers=1, progress=False)
    assert result.runs_computed == 3 and result.runs_reused == 0
    return out, result.dataset


@pytest.fixture
def study_copy(reference: tuple[Path, xr.Dataset], tmp_path: Path) -> Path:
    """A copy of the reference study's folder (to damage or to resume)."""
    out = tmp_path / "study"
    shutil.copytree(reference[0], out)
    return out


def run_and_check(out: Path, reference: xr.Dataset, **kwargs: Any) -> StudyResult:
    """Run (or resume) the tiny study in ``out``; check it equals ``reference`` in memory and
    on disk."""
    result = run_study(tiny_scenario(), out, progress=False, **kwargs)
    assert_identical(result.dataset, reference)
    assert_identical(load_results(out), reference)
    return result


# --------------------------------------------------------------------------- results on disk


def test_study_writes_a_self_describing_dataset(reference: tuple[Path, xr.Dataset]) -> None:
    out, ds = reference
    scenario = tiny_scenario()
    assert (out / SCENARIO_FILE).read_text() == scenario.to_toml()
    assert finished_runs(out) == [0, 1, 2]
    assert not temporaries(out)
    saved = load_results(out)
    assert_identical(saved, ds)
    assert dict(saved.sizes) | {} == dict(ds.sizes)
    assert saved.sizes["run"] == 3 and saved.sizes["step"] == 6 and saved.sizes["stage"] == 5
    assert list(saved["policy"].values) == ["greedy", "rvi"]
    # One target: the per-target arrays keep a target axis of size 1.
    assert saved.sizes[TARGET_DIM] == 1 and list(saved[TARGET_DIM].values) == [0]
    assert saved["estimate"].dims == ("run", "policy", "step", TARGET_DIM, "target_state")
    assert saved["Sigma"].dims == (
        "run",
        "policy",
        "step",
        TARGET_DIM,
        "target_state",
        "target_state_col",
    )
    assert saved["input_estimate"].dims == ("run", "policy", "stage", TARGET_DIM, "input")
    assert saved["in_range"].dims == ("run", "policy", "stage", TARGET_DIM)
    assert saved["robot"].dims == ("run", "policy", "step", "robot_state")
    assert saved["planned_cost"].dims == ("run", "policy", "stage")
    assert saved.attrs["infoacq_version"] == infoacq.__version__
    assert tomllib.loads(saved.attrs["config_toml"]) == tomllib.loads(scenario.to_toml())
    assert json.loads(saved.attrs["regions_json"])[0]["shape"] == "rectangle"
    # Each episode's arrays are stored exactly (compare with a direct episode).
    direct = run_episode(scenario, "rvi", 1).to_arrays()
    for key, value in direct.items():
        if key not in TIMING:
            np.testing.assert_array_equal(saved[key].sel(run=1, policy="rvi").values, value)
    summary = json.loads((out / "summary.json").read_text())
    assert [row["policy"] for row in summary["policies"]] == ["greedy", "rvi"]
    assert {c["name"] for c in summary["claims"]} == {
        "cost",
        "position_rmse",
        "position_rmse_tracked",
        "runs_lost",
    }
    csv_lines = (out / "summary.csv").read_text().splitlines()
    assert csv_lines[0].startswith("policy,position_rmse_m") and len(csv_lines) == 3


# --------------------------------------------------------------------------- identity


@pytest.mark.slow
def test_two_workers_give_identical_results(
    reference: tuple[Path, xr.Dataset], tmp_path: Path
) -> None:
    run_and_check(tmp_path, reference[1], workers=2)


def test_any_executor_gives_identical_results(
    reference: tuple[Path, xr.Dataset], tmp_path: Path
) -> None:
    with cf.ThreadPoolExecutor(max_workers=2) as pool:
        run_and_check(tmp_path, reference[1], executor=pool)


@pytest.mark.slow
def test_local_dask_cluster_gives_identical_results(
    reference: tuple[Path, xr.Dataset], tmp_path: Path
) -> None:
    run_and_check(tmp_path, reference[1], cluster="local", workers=2)


# --------------------------------------------------------------------------- resumption


@pytest.mark.slow
def test_resume_after_deleted_runs_and_results(
    reference: tuple[Path, xr.Dataset], study_copy: Path
) -> None:
    out = study_copy
    run_file(out, 0).unlink()
    run_file(out, 2).unlink()
    (out / RESULTS_FILE).unlink()
    result = run_and_check(out, reference[1])
    assert (result.runs_reused, result.runs_computed) == (1, 2)


def test_a_study_resumed_on_run_files_without_the_target_axis_assembles_one_layout(
    reference: tuple[Path, xr.Dataset], study_copy: Path
) -> None:
    out = study_copy
    # Runs 0 and 1 as versions before the target axis wrote them (one target: no axis).
    for index in (0, 1):
        meta, arrays = read_run(run_file(out, index))
        old = {k: v[:, 0] if k.split("/", 1)[1] in PER_TARGET else v for k, v in arrays.items()}
        write_run(run_file(out, index), old, index, meta["config_sha256"])
    on_disk = run_file(out, 0).read_bytes()
    run_file(out, 2).unlink()
    (out / RESULTS_FILE).unlink()
    result = run_and_check(out, reference[1])  # run 2 computed with the axis: one layout
    assert (result.runs_reused, result.runs_computed) == (2, 1)
    assert result.dataset["target"].dims == ("run", "policy", "step", TARGET_DIM, "target_state")
    assert run_file(out, 0).read_bytes() == on_disk  # finished work is read, never rewritten


def interrupt_in_run_2(scenario: Scenario, policy: str, run_index: int) -> Any:
    """The real episode, except that Ctrl-C arrives during run 2."""
    if run_index == 2 and policy == "rvi":
        raise KeyboardInterrupt
    return run_episode(scenario, policy, run_index)


def test_ctrl_c_loses_no_finished_run_and_resume_completes(
    reference: tuple[Path, xr.Dataset], tmp_path: Path
) -> None:
    with pytest.raises(KeyboardInterrupt):
        run_study(tiny_scenario(), tmp_path, episode=interrupt_in_run_2, progress=False)
    assert finished_runs(tmp_path) == [0, 1]
    assert not (tmp_path / RESULTS_FILE).exists()
    assert not temporaries(tmp_path)
    result = run_and_check(tmp_path, reference[1])
    assert (result.runs_reused, result.runs_computed) == (2, 1)


def die_in_run_2(scenario: Scenario, policy: str, run_index: int) -> Any:
    """The real episode, except that the worker process is killed during run 2."""
    if run_index == 2:
        os._exit(3)
    return run_episode(scenario, policy, run_index)


@pytest.mark.slow
def test_killed_worker_is_reported_and_resume_completes(
    reference: tuple[Path, xr.Dataset], tmp_path: Path
) -> None:
    with pytest.raises(StudyInterruptedError, match="re-run the same command to resume"):
        run_study(tiny_scenario(), tmp_path, workers=2, episode=die_in_run_2, progress=False)
    assert 2 not in finished_runs(tmp_path)
    assert not (tmp_path / RESULTS_FILE).exists()
    for index in finished_runs(tmp_path):  # whatever finished is complete and correct
        with np.load(run_file(tmp_path, index)) as data:
            np.testing.assert_array_equal(
                data["rvi/Sigma"], reference[1]["Sigma"].sel(run=index, policy="rvi").values
            )
    result = run_and_check(tmp_path, reference[1], workers=2)
    assert result.runs_computed >= 1


@pytest.mark.slow
def test_temporaries_are_never_taken_as_complete_and_unreadable_runs_are_kept(
    reference: tuple[Path, xr.Dataset], study_copy: Path
) -> None:
    out = study_copy
    # A finished-looking temporary of run 1 (a copy of a real run file) and a truncated
    # final-named file of run 2 (finished work that cannot be read).
    stale = out / "runs" / ".run_00001.npz.tmp-123-abcdef12"
    run_file(out, 1).rename(stale)
    data = run_file(out, 2).read_bytes()
    run_file(out, 2).write_bytes(data[: len(data) // 2])
    (out / RESULTS_FILE).unlink()
    assert finished_runs(out) == [0, 2]
    with pytest.raises(ConfigError, match=r"run file .*run_00002\.npz cannot be read.*move it"):
        run_study(tiny_scenario(), out, progress=False)
    assert run_file(out, 2).read_bytes() == data[: len(data) // 2]  # kept as it was
    assert not stale.exists() and not temporaries(out)
    run_file(out, 2).rename(out / "run_00002.npz.damaged")  # what the message says to do
    result = run_and_check(out, reference[1])
    assert (result.runs_reused, result.runs_computed) == (1, 2)


def test_assembly_never_deletes_run_files_it_cannot_use(study_copy: Path) -> None:
    out = study_copy
    (out / RESULTS_FILE).unlink()
    before = {p.name: p.read_bytes() for p in (out / "runs").iterdir()}
    # Run 1 rewritten with another set of policies (same configuration digest).
    meta, arrays = read_run(run_file(out, 1))
    renamed = {k.replace("rvi/", "rvi/kalman/", 1): v for k, v in arrays.items()}
    write_run(run_file(out, 1), renamed, 1, meta["config_sha256"])
    damaged = run_file(out, 1).read_bytes()
    with pytest.raises(ConfigError, match=r"run_00001\.npz .*policy"):
        run_study(tiny_scenario(), out, progress=False)
    after = {p.name: p.read_bytes() for p in (out / "runs").iterdir()}
    assert after == {**before, "run_00001.npz": damaged}
    assert not (out / RESULTS_FILE).exists()


def test_policy_names_with_a_slash_are_split_by_the_longest_policy() -> None:
    policies = ("rvi", "rvi/kalman")
    assert split_key("rvi/kalman/logdet", policies) == ("rvi/kalman", "logdet")
    assert split_key("rvi/logdet", policies) == ("rvi", "logdet")
    assert split_key("greedy/logdet", policies) is None
    rng = np.random.default_rng(0)
    shapes = {"logdet": (4, 1), "planned": (4,)}  # logdet per target (one)
    run = {f"{p}/{k}": rng.normal(size=shapes[k]) for p in policies for k in shapes}
    ds = assemble_dataset([run, run], policies)
    assert list(ds["policy"].values) == list(policies)
    np.testing.assert_array_equal(
        ds["logdet"].sel(run=1, policy="rvi/kalman"), run["rvi/kalman/logdet"]
    )
    with pytest.raises(ConfigError, match="run 1 lacks 'rvi/planned'"):
        assemble_dataset([run, {k: v for k, v in run.items() if k != "rvi/planned"}], policies)


# --------------------------------------------------------------------------- refusals


def test_resume_refuses_a_different_configuration(study_copy: Path) -> None:
    out = study_copy
    before = {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()}
    with pytest.raises(ConfigError, match=r"study\.steps: saved 5, requested 4"):
        run_study(with_overrides(tiny_scenario(), steps=4), out, progress=False)
    with pytest.raises(ConfigError, match=r"planner\.horizon"):
        run_study(with_overrides(tiny_scenario(), horizon=3), out, progress=False)
    with pytest.raises(ConfigError, match="already holds a study"):
        run_study(tiny_scenario(), out, resume=False, progress=False)
    assert before == {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()}


def test_run_files_without_their_config_are_refused(study_copy: Path) -> None:
    out = study_copy
    (out / SCENARIO_FILE).unlink()
    with pytest.raises(ConfigError, match=r"scenario\.toml is missing"):
        run_study(tiny_scenario(), out, progress=False)


def test_bad_arguments_are_config_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="workers"):
        run_study(tiny_scenario(), tmp_path, workers=0)
    with (
        pytest.raises(ConfigError, match="either executor or cluster"),
        cf.ThreadPoolExecutor(1) as pool,
    ):
        run_study(tiny_scenario(), tmp_path, executor=pool, cluster="local")
    with pytest.raises(ConfigError, match="cluster must be"):
        run_study(tiny_scenario(), tmp_path, cluster="nowhere")
    (tmp_path / "file").write_text("x")
    with pytest.raises(ConfigError, match="not a directory"):
        run_study(tiny_scenario(), tmp_path / "file")
    with pytest.raises(ConfigError, match="no study results"):
        load_results(tmp_path / "missing")


@pytest.mark.slow
def test_dask_scheduler_address_gives_identical_results(
    reference: tuple[Path, xr.Dataset], tmp_path: Path
) -> None:
    from distributed import LocalCluster

    # A scheduler listening on the loopback address, with one in-process worker thread.
    with LocalCluster(
        n_workers=1,
        processes=False,
        threads_per_worker=1,
        dashboard_address=":0",
        protocol="tcp",
        host="127.0.0.1",
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        run_and_check(tmp_path, reference[1], cluster=address)


# --------------------------------------------------------------------------- policy subsets


@pytest.mark.slow
def test_a_subset_of_policies_equals_the_full_study_restricted_to_them(
    reference: tuple[Path, xr.Dataset], tmp_path: Path
) -> None:
    result = run_study(tiny_scenario(), tmp_path, policies=["rvi"], progress=False)
    ds = result.dataset
    assert list(ds["policy"].values) == ["rvi"] and list(ds["filter"].values) == ["uif"]
    assert_identical(ds, reference[1].sel(policy=["rvi"]).assign_attrs(ds.attrs))
    saved = tomllib.loads((tmp_path / SCENARIO_FILE).read_text())
    assert [p["name"] for p in saved["policies"]] == ["rvi"]
    assert ds.attrs["policies"] == "rvi"
    assert result.summary["claims"] == []  # no greedy to compare with
    # Resuming works per subset; the full set is another configuration for this folder.
    run_file(tmp_path, 1).unlink()
    again = run_study(tiny_scenario(), tmp_path, policies=("rvi",), progress=False)
    assert (again.runs_reused, again.runs_computed) == (2, 1)
    assert_identical(again.dataset, ds)
    with pytest.raises(ConfigError, match=r"different configuration \(policies"):
        run_study(tiny_scenario(), tmp_path, progress=False)


def test_all_policies_in_any_order_are_the_whole_scenario() -> None:
    from infoacq.sim.study import select_policies

    scenario = tiny_scenario()
    assert select_policies(scenario, ["rvi", "greedy"]) is scenario
    assert select_policies(scenario, None) is scenario
    assert select_policies(scenario, ["rvi"]).policy_names == ("rvi",)


@pytest.mark.parametrize(
    ("names", "problem"), [(["rvi", "rvi-exact"], "no policy named 'rvi-exact'"), ([], "no policy")]
)
def test_unknown_policies_are_refused_listing_the_choices(
    tmp_path: Path, names: list[str], problem: str
) -> None:
    with pytest.raises(ConfigError, match=problem) as info:
        run_study(tiny_scenario(), tmp_path, policies=names, progress=False)
    assert str(info.value).endswith("choose from greedy, rvi") and "\n" not in str(info.value)
    assert not any(tmp_path.iterdir())  # refused before anything is written


@pytest.mark.slow
def test_cli_policies_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from infoacq.cli import main

    config = tmp_path / "tiny.toml"
    config.write_text(TINY)
    out = tmp_path / "out"
    args = ["run", str(config), "--out", str(out), "--workers", "1", "--quiet"]
    assert main([*args, "--policies", "greedy"]) == 0
    assert list(load_results(out)["policy"].values) == ["greedy"]
    capsys.readouterr()
    assert main([*args, "--policies", "greedy,nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no policy named 'nope'" in err[0] and "greedy, rvi" in err[0]
    assert main([*args, "--policies", "greedy,"]) == 2
    assert "policy names separated by commas" in capsys.readouterr().err


@pytest.mark.slow
def test_a_folder_left_by_a_refused_study_takes_the_corrected_one(
    reference: tuple[Path, xr.Dataset], tmp_path: Path
) -> None:
    # What a study refused at run time leaves: its configuration and an empty runs/.
    refused = with_overrides(tiny_scenario(), horizon=3)
    (tmp_path / "runs").mkdir()
    (tmp_path / SCENARIO_FILE).write_text(refused.to_toml(), encoding="utf-8")
    run_and_check(tmp_path, reference[1])
    assert (tmp_path / SCENARIO_FILE).read_text(encoding="utf-8") == tiny_scenario().to_toml()


def test_a_study_into_a_folder_in_use_refuses_at_once(tmp_path: Path) -> None:
    from infoacq.sim.store import study_lock

    tmp_path.mkdir(exist_ok=True)
    with study_lock(tmp_path), pytest.raises(ConfigError, match="in use by another study"):
        run_study(tiny_scenario(), tmp_path, progress=False, episode=_never_called)
    assert finished_runs(tmp_path) == []


def _never_called(scenario: Scenario, policy: str, run_index: int) -> Any:
    raise AssertionError("a refused study computed a run")


# --------------------------------------------------------------------------- progress


def slow_episode(scenario: Scenario, policy: str, run_index: int) -> Any:
    import time

    time.sleep(0.05)
    return run_episode(scenario, policy, run_index)


@pytest.mark.slow
def test_progress_off_a_terminal_is_a_plain_line_every_few_seconds(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import infoacq.sim.study as study

    monkeypatch.setattr(study, "PROGRESS_SECONDS", 0.0)  # a line at every chance
    run_study(tiny_scenario(), tmp_path / "a", episode=slow_episode)  # stderr is not a tty
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines, "no progress line"
    pattern = (
        r"infoacq: study a: (\d)/3 runs done, \d:\d\d:\d\d elapsed,"
        r" (~\d:\d\d:\d\d remaining|remaining time not known yet)"
    )
    import re

    done = [int(re.fullmatch(pattern, line).group(1)) for line in lines]  # type: ignore[union-attr]
    assert done[-1] == 3 and done == sorted(done)
    run_study(tiny_scenario(), tmp_path / "b", progress=False, episode=slow_episode)
    assert capsys.readouterr().err == ""


def test_progress_line_estimates_the_remaining_time() -> None:
    import infoacq.sim.study as study

    line = study.progress_line("study x", done=30, total=150, computed=20, elapsed=40.0)
    # 20 runs in 40 s: 2 s per run, 120 runs to go.
    assert line == "infoacq: study x: 30/150 runs done, 0:00:40 elapsed, ~0:04:00 remaining"
    assert "not known yet" in study.progress_line("s", 5, 9, 0, 1.0)


def _failing_episode(scenario: Any, policy: str, run_index: int) -> Any:
    """An episode stand-in whose run 1 fails the way a model does on bad numbers."""
    if run_index == 1:
        raise ModelError("problem.targets[0].Sigma0 must be positive definite (a test)")
    return run_episode(scenario, policy, run_index)


def _failure_line(tmp_path: Path, workers: int) -> str:
    """The last line of the traceback of a study whose run 1 fails, in a fresh interpreter
    (as the CLI is), with ``workers`` workers."""
    import subprocess
    import sys

    from tests.helpers import REPO_ROOT

    code = (
        "from tests.sim.test_study import _failing_episode\n"
        "from tests.helpers import tiny_scenario\n"
        "from infoacq.sim.study import run_study\n"
        f"run_study(tiny_scenario(), {str(tmp_path / f'out{workers}')!r}, workers={workers},"
        " progress=False, episode=_failing_episode)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO_ROOT, capture_output=True, text=True, timeout=600
    )
    assert done.returncode != 0
    assert "AttributeError" not in done.stderr, done.stderr[-2000:]
    return done.stderr.strip().splitlines()[-1]


def test_a_run_that_fails_in_process_raises_its_own_error(tmp_path: Path) -> None:
    """With one worker the runs execute in the calling process, where the process pool's
    module need not have been imported: the run's own error must come out, not an
    AttributeError from the broken-pool handler, the same error as with two workers."""
    line = _failure_line(tmp_path, workers=1)
    assert line.startswith(
        "infoacq.errors.ModelError: run 1 failed: problem.targets[0].Sigma0 must be positive"
        " definite (a test); the study in "
    )
    assert line.endswith("re-running the same command resumes it")  # says it is resumable
    two = _failure_line(tmp_path, workers=2)

    def error(text: str, folder: str) -> str:  # how many runs had finished depends on timing
        return text.replace(str(tmp_path / folder), "OUT").split(" stays resumable (")[0]

    assert error(two, "out2") == error(line, "out1")
