"""A study folder carries its map: its scenario.toml runs on another machine."""

from __future__ import annotations

import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest

from infoacq.errors import ConfigError
from infoacq.sim import store
from infoacq.sim.scenario import builtin_scenario, load_scenario, with_overrides
from infoacq.sim.study import run_study
from infoacq.sim.world import obstacle_map

POLICY = ["greedy-kalman"]


def _office() -> object:
    return with_overrides(builtin_scenario("office-se2"), runs=1, steps=2)


def _same_results(a: Path, b: Path) -> None:
    x, y = store.load_results(a), store.load_results(b)
    assert sorted(x.data_vars) == sorted(y.data_vars)
    for name in x.data_vars:
        if name != "plan_seconds":
            assert np.array_equal(x[name].values, y[name].values, equal_nan=True), name


@pytest.mark.slow
def test_the_saved_scenario_names_a_copy_of_the_map_and_reruns_elsewhere(tmp_path: Path) -> None:
    scenario = _office()
    source = Path(scenario.map.file)
    assert source.is_absolute() or source.parent != Path("maps")  # resolved at load
    out = tmp_path / "study"
    run_study(scenario, out, workers=1, progress=False, policies=POLICY)
    saved = tomllib.loads((out / store.SCENARIO_FILE).read_text(encoding="utf-8"))
    assert saved["map"]["file"] == "maps/office.png"
    assert (out / "maps" / "office.png").read_bytes() == source.read_bytes()
    # Only the scenario and its map travel; the original folder is gone.
    moved = tmp_path / "elsewhere" / "copy"
    moved.mkdir(parents=True)
    shutil.copy(out / store.SCENARIO_FILE, moved / store.SCENARIO_FILE)
    shutil.copytree(out / "maps", moved / "maps")
    shutil.move(out, tmp_path / "gone")
    loaded = load_scenario(moved / store.SCENARIO_FILE)
    assert Path(loaded.map.file) == moved / "maps" / "office.png"
    new, old = obstacle_map(loaded), obstacle_map(scenario)
    assert old.grid is not None and np.array_equal(new.grid, old.grid)
    rerun = tmp_path / "rerun"
    run_study(loaded, rerun, workers=1, progress=False)
    _same_results(tmp_path / "gone", rerun)
    assert (rerun / store.SCENARIO_FILE).read_text(encoding="utf-8") == (
        moved / store.SCENARIO_FILE
    ).read_text(encoding="utf-8")
    # Resuming the folder from its own scenario.toml reuses its runs (the map is its own).
    again = run_study(load_scenario(rerun / store.SCENARIO_FILE), rerun, workers=1, progress=False)
    assert (again.runs_computed, again.runs_reused) == (0, 1)


@pytest.mark.slow
def test_runs_made_with_another_map_of_the_same_name_are_refused(tmp_path: Path) -> None:
    out = tmp_path / "study"
    run_study(_office(), out, workers=1, progress=False, policies=POLICY)
    copy = out / "maps" / "office.png"
    copy.write_bytes(copy.read_bytes() + b"\0")  # another file under the saved name
    before = copy.read_bytes()
    with pytest.raises(ConfigError, match=r"holds runs made with another maps/office\.png"):
        run_study(_office(), out, workers=1, progress=False, policies=POLICY)
    assert copy.read_bytes() == before


def test_a_failed_copy_leaves_no_scenario_and_no_half_written_map(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def full_disk(final: object, data: bytes) -> None:
        raise OSError(28, "no space left on device", str(final))

    monkeypatch.setattr(store, "write_bytes_atomic", full_disk)
    out = tmp_path / "study"
    with pytest.raises(OSError, match="no space"):
        run_study(_office(), out, workers=1, progress=False, policies=POLICY)
    assert not (out / store.SCENARIO_FILE).exists()
    assert not (out / "maps").exists() or not any((out / "maps").iterdir())


def test_a_scenario_without_a_map_is_saved_as_it_is() -> None:
    config = builtin_scenario("small").to_dict()
    saved, files = store.portable_config(config)
    assert (saved, files) == (config, {})
