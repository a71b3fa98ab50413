"""The results dataset: each policy's filter is stored as data, and old studies still load."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from infoacq.errors import ConfigError
from infoacq.sim.metrics import compute_metrics
from infoacq.sim.store import FILTER_COORD, assemble_dataset, load_results, write_dataset


def _runs(policies: tuple[str, ...], n_runs: int = 2, T: int = 3) -> list[dict[str, np.ndarray]]:
    rng = np.random.default_rng(5)
    return [
        {
            f"{p}/{key}": rng.normal(size=shape)
            for p in policies
            for key, shape in (
                ("target", (T + 1, 4)),
                ("estimate", (T + 1, 4)),
                ("input_true", (T, 2)),
                ("input_estimate", (T, 2)),
                ("logdet", (T + 1,)),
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
