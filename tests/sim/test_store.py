"""The results dataset: each policy's filter is stored as data, and old studies still load."""

from __future__ import annotations

import dataclasses
import json
import os
import socket
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import xarray as xr

from infoacq.errors import ConfigError
from infoacq.sim.dataset import (
    FILTER_COORD,
    PER_TARGET,
    TARGET_DIM,
    assemble_dataset,
    upgrade_dataset,
    upgrade_run,
)
from infoacq.sim.metrics import compute_metrics
from infoacq.sim.store import (
    LOCK_FILE,
    RUNS_DIR,
    SCENARIO_FILE,
    SUMMARY_CSV,
    SUMMARY_JSON,
    check_or_write_config,
    load_results,
    study_lock,
    write_dataset,
)
from infoacq.sim.summary import strict_json, summary_table, write_summary
from tests.helpers import DATA, assert_identical, lost_study


def _runs(policies: tuple[str, ...], n_runs: int = 2, T: int = 3) -> list[dict[str, np.ndarray]]:
    rng = np.random.default_rng(5)
    return [
        {
            f"{p}/{key}": rng.normal(size=shape)
            for p in policies
            for key, shape in (  # one target: each per-target array has a target axis of 1
                ("target", (T + 1, 1, 4)),
                ("estimate", (T + 1, 1, 4)),
                ("input_true", (T, 1, 2)),
                ("input_estimate", (T, 1, 2)),
                ("logdet", (T + 1, 1)),
            )
        }
        for _ in range(n_runs)
    ]


POLICIES = ("greedy", "rvi-kalman")


def test_the_filter_of_each_policy_is_a_coordinate_the_metrics_read() -> None:
    ds = assemble_dataset(_runs(POLICIES), POLICIES, filters=("uif", "kalman"))
    assert ds[FILTER_COORD].dims == ("policy",)
    assert list(ds[FILTER_COORD].values) == ["uif", "kalman"]
    # The metrics read the coordinate, not the configuration text (here contradicting it).
    ds.attrs["config_toml"] = '[[policies]]\nname = "greedy"\nmethod = "greedy"\nfilter = "x"\n'
    assert compute_metrics(ds).filters == ("uif", "kalman")
    del ds.coords[FILTER_COORD]
    assert compute_metrics(ds).filters == ("", "")
    with pytest.raises(ConfigError, match="filters for the 2 policies"):
        assemble_dataset(_runs(POLICIES), POLICIES, filters=("uif",))


@pytest.mark.slow
def test_a_study_written_before_the_filter_coordinate_loads_with_it(tmp_path: Path) -> None:
    # As the earlier format: the resolved scenario only as TOML text in the attributes.
    config = "\n".join(
        f'[[policies]]\nname = "{p}"\nmethod = "rvi"\nfilter = "{f}"\n'
        for p, f in (("rvi-kalman", "kalman"), ("greedy", "uif"))
    )
    old = assemble_dataset(_runs(POLICIES), POLICIES, attrs={"config_toml": config})
    assert FILTER_COORD not in old.coords
    write_dataset(old, tmp_path / "results.nc")
    loaded = load_results(tmp_path)
    assert list(loaded[FILTER_COORD].values) == ["uif", "kalman"]
    assert compute_metrics(loaded).filters == ("uif", "kalman")
    for name in old.data_vars:
        np.testing.assert_array_equal(loaded[name].values, old[name].values)
    # Unparsable or missing configuration text: the filters are unknown, not an error.
    for attrs in ({"config_toml": "not = [toml"}, {}):
        write_dataset(assemble_dataset(_runs(POLICIES), POLICIES, attrs=attrs), tmp_path / "b.nc")
        assert list(load_results(tmp_path / "b.nc")[FILTER_COORD].values) == ["", ""]


def test_a_new_study_round_trips_its_filters(tmp_path: Path) -> None:
    ds = assemble_dataset(_runs(POLICIES), POLICIES, filters=("uif", "kalman"))
    write_dataset(ds, tmp_path / "results.nc")
    assert list(load_results(tmp_path)[FILTER_COORD].values) == ["uif", "kalman"]


# --------------------------------------------------------------------------- the target axis


def _one_target_layout(ds: xr.Dataset) -> xr.Dataset:
    """A one-target dataset as versions before the target axis wrote it (0.1.0 and since)."""
    old = ds.isel({TARGET_DIM: 0}, drop=True)
    assert TARGET_DIM not in old.dims
    assert old["estimate"].dims == ("run", "policy", "step", "target_state")
    assert old["in_range"].dims == ("run", "policy", "stage")
    return old


def _assert_same_metrics(a: Any, b: Any, where: str = "metrics") -> None:
    """Every field of two metrics objects, nested ones too, equal (NaN equal to NaN)."""
    if dataclasses.is_dataclass(a):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            _assert_same_metrics(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, tuple) and a and dataclasses.is_dataclass(a[0]):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same_metrics(x, y, f"{where}[{i}]")
    else:
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=where)


def test_every_per_target_variable_has_the_target_axis_with_one_target() -> None:
    ds = lost_study()
    assert ds.sizes[TARGET_DIM] == 1 and list(ds[TARGET_DIM].values) == [0]
    for name in ds.data_vars:
        assert (TARGET_DIM in ds[name].dims) == (name in PER_TARGET), name
        if name in PER_TARGET:  # right after the time axis
            assert ds[name].dims[3] == TARGET_DIM, name
    m = compute_metrics(ds)
    assert m.targets == 1 and m.per_target == () and m.runs == 3


def test_a_per_target_array_without_the_target_axis_is_refused_when_assembled() -> None:
    runs = _runs(POLICIES)
    runs[0]["greedy/logdet"] = runs[0]["greedy/logdet"][:, 0]
    with pytest.raises(ConfigError, match=r"run 0's greedy/logdet has shape \(4,\): a per-target"):
        assemble_dataset(runs, POLICIES)


def test_a_one_target_dataset_of_an_earlier_version_converts_to_the_same_metrics(
    tmp_path: Path,
) -> None:
    new = lost_study()
    assert upgrade_dataset(new) is new  # this version's layout: nothing to convert
    old = _one_target_layout(new)
    with pytest.raises(ConfigError, match=r"no target_index axis .*load_results"):
        compute_metrics(old)  # not misread as something else
    write_dataset(old, tmp_path / "results.nc")
    expected = compute_metrics(new)
    for ds in (upgrade_dataset(old), load_results(tmp_path)):
        assert dict(ds.sizes) == dict(new.sizes)
        for name in new.data_vars:
            assert ds[name].dims == new[name].dims, name
            assert ds[name].attrs == new[name].attrs, name
        assert_identical(ds, new)
        got = compute_metrics(ds)
        _assert_same_metrics(got, expected)
        assert strict_json(summary_table(got)) == strict_json(summary_table(expected))


def test_a_results_file_of_0_1_0_loads_with_its_filters_and_the_target_axis(
    tmp_path: Path,
) -> None:
    # As 0.1.0 wrote it: no filter coordinate, no target axis, its attributes.
    attrs = json.loads((DATA / "old-results-attrs.json").read_text())["0.1.0"]
    config = '[[policies]]\nname = "greedy"\nfilter = "uif"\n[[policies]]\nname = "rvi"\n'
    new = lost_study(filters=("uif", ""))
    old = _one_target_layout(new).drop_vars(FILTER_COORD)
    write_dataset(old.assign_attrs(attrs | {"config_toml": config}), tmp_path / "results.nc")
    loaded = load_results(tmp_path)
    assert list(loaded[FILTER_COORD].values) == ["uif", ""]
    assert loaded["target"].dims == new["target"].dims
    _assert_same_metrics(compute_metrics(loaded), compute_metrics(new))


def test_run_files_of_an_earlier_version_are_read_with_the_target_axis() -> None:
    new = _runs(POLICIES)[0] | {"rvi-kalman/robot": np.zeros((4, 4))}
    old = {
        key: value[:, 0] if key.split("/", 1)[1] in PER_TARGET else value
        for key, value in new.items()
    }
    upgraded = upgrade_run(old, POLICIES)
    assert set(upgraded) == set(new)
    for key, value in new.items():
        assert upgraded[key].shape == value.shape, key
        np.testing.assert_array_equal(upgraded[key], value)
    assert upgrade_run(new, POLICIES) == new  # this version's run: as it is
    assert upgraded["rvi-kalman/robot"] is old["rvi-kalman/robot"]  # not per target
    kept = {"other/logdet": np.zeros(4)}  # of no policy: left to the run-file check
    assert upgrade_run(kept, POLICIES) == kept


# --------------------------------------------------------------------------- summary.json


def _refuse_constant(name: str) -> Any:
    raise AssertionError(f"summary.json holds the non-JSON constant {name}")


def test_summary_json_is_strict_json_with_null_for_non_finite_values(tmp_path: Path) -> None:
    summary = {
        "runs": np.int64(3),
        "policies": [
            {"policy": "rvi-kalman", "input_rmse": float("nan"), "gap": np.float64(np.inf)},
            {"policy": "rvi", "input_rmse": np.float32(0.25), "gap": 1.5},
        ],
        "claims": [{"bounds": np.array([1.0, -np.inf])}],
    }
    write_summary(tmp_path, summary)
    loaded = json.loads(
        (tmp_path / SUMMARY_JSON).read_text(encoding="utf-8"), parse_constant=_refuse_constant
    )
    assert loaded["runs"] == 3
    assert loaded["policies"][0] == {"policy": "rvi-kalman", "input_rmse": None, "gap": None}
    assert loaded["policies"][1] == {"policy": "rvi", "input_rmse": 0.25, "gap": 1.5}
    assert loaded["claims"] == [{"bounds": [1.0, None]}]
    rows = (tmp_path / SUMMARY_CSV).read_text(encoding="utf-8").splitlines()
    assert rows[1] == "rvi-kalman,nan,inf"


# --------------------------------------------------------------------------- results.nc


def test_a_corrupt_results_file_is_named_with_what_to_do(tmp_path: Path) -> None:
    (tmp_path / "results.nc").write_bytes(b"\x89HDF\r\n\x1a\n" + b"garbage" * 50)
    with pytest.raises(ConfigError) as info:
        load_results(tmp_path)
    message = str(info.value)
    assert str(tmp_path / "results.nc") in message
    assert "delete it and re-run" in message and "runs/" in message
    assert "\n" not in message


# --------------------------------------------------------------------------- the folder


def test_a_folder_holding_no_finished_run_takes_a_new_configuration(tmp_path: Path) -> None:
    # A study refused late left its configuration and an empty runs/.
    (tmp_path / RUNS_DIR).mkdir()
    (tmp_path / SCENARIO_FILE).write_text('name = "old"\n[study]\nruns = 9\n', encoding="utf-8")
    new = 'name = "new"\n[study]\nruns = 3\n'
    check_or_write_config(tmp_path, new, tomllib.loads(new))
    assert (tmp_path / SCENARIO_FILE).read_text(encoding="utf-8") == new
    # Once a run is finished, the configuration guards it.
    (tmp_path / RUNS_DIR / "run_00000.npz").write_bytes(b"finished")
    other = 'name = "other"\n[study]\nruns = 3\n'
    with pytest.raises(ConfigError, match=r"different configuration \(name: saved 'new'"):
        check_or_write_config(tmp_path, other, tomllib.loads(other))
    assert (tmp_path / SCENARIO_FILE).read_text(encoding="utf-8") == new


def test_the_study_lock_refuses_a_second_holder_and_a_dead_ones_lock_never_blocks(
    tmp_path: Path,
) -> None:
    (tmp_path / LOCK_FILE).write_text("pid 999999999 on a-dead-host\n")  # left by a dead process
    with study_lock(tmp_path):
        text = (tmp_path / LOCK_FILE).read_text()
        assert text == f"pid {os.getpid()} on {socket.gethostname()}\n"
        refused = pytest.raises(ConfigError, match=r"in use by another study \(pid \d+ on .*--wait")
        with refused, study_lock(tmp_path):  # a second open file: flock locks conflict
            pass
    with study_lock(tmp_path):  # released on exit
        pass


@pytest.mark.skipif(not hasattr(os, "fork"), reason="forks a process")
def test_a_process_forked_by_the_holder_does_not_keep_the_lock_after_the_holder_dies(
    tmp_path: Path,
) -> None:
    """A study's forked workers inherit its lock's open file; the holder ending without
    releasing it (``kill -9``) must free the folder even while such a child lives."""
    import subprocess
    import sys

    import infoacq

    src = str(Path(infoacq.__file__).resolve().parents[1])
    code = (
        "import os, sys, time\n"
        "from infoacq.sim.store import study_lock\n"
        f"with study_lock({str(tmp_path)!r}):\n"
        "    child = os.fork()\n"
        "    if child == 0:  # lets go of the caller's pipes, then lives on\n"
        "        null = os.open(os.devnull, os.O_RDWR)\n"
        "        os.dup2(null, 1)\n"
        "        os.dup2(null, 2)\n"
        "        time.sleep(120)\n"
        "        os._exit(0)\n"
        "    print(child, flush=True)\n"
        "    os._exit(9)  # dies holding the lock, as after kill -9\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code],
        env={**os.environ, "PYTHONPATH": src},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 9, done.stderr
    child = int(done.stdout)
    try:
        os.kill(child, 0)  # the child still lives ...
        with study_lock(tmp_path):  # ... and the folder is free
            pass
    finally:
        os.kill(child, 9)


def test_wait_waits_for_the_holder(tmp_path: Path) -> None:
    import threading

    order: list[str] = []
    held = threading.Event()

    def hold() -> None:
        with study_lock(tmp_path):
            held.set()
            time.sleep(0.5)
            order.append("first done")

    thread = threading.Thread(target=hold)
    thread.start()
    assert held.wait(timeout=30)
    with study_lock(tmp_path, wait=True):
        order.append("second holds")
    thread.join(timeout=30)
    assert order == ["first done", "second holds"]


def test_a_folder_of_the_first_target_and_further_ones_resumes_under_the_listed_targets(
    tmp_path: Path,
) -> None:
    """A study folder written before the targets were listed (``[target]``, ``[inputs]`` and
    further ``[[targets]]``; the resolved form the loader of that release wrote, kept in
    ``tests/data``) guards its runs against the same scenario loaded today, and still refuses
    another one, naming the key in the listed layout."""
    from infoacq.sim.config import dump_toml, load_scenario
    from tests.helpers import REPO_ROOT

    old = json.loads((DATA / "two-targets.resolved.json").read_text(encoding="utf-8"))
    assert "target" in old and "inputs" in old and len(old["targets"]) == 1
    (tmp_path / RUNS_DIR).mkdir()
    (tmp_path / SCENARIO_FILE).write_text(dump_toml(old), encoding="utf-8")
    (tmp_path / RUNS_DIR / "run_00000.npz").write_bytes(b"finished")
    current = load_scenario(REPO_ROOT / "scenarios" / "two-targets.toml").to_dict()
    assert "target" not in current and len(current["targets"]) == 2
    check_or_write_config(tmp_path, dump_toml(current), current)  # accepted: the same study
    current["targets"][1]["q"] = 0.5
    with pytest.raises(ConfigError, match=r"different configuration \(targets\[1\]\.q: saved"):
        check_or_write_config(tmp_path, dump_toml(current), current)
