"""The filter-independent information metric (every path re-scored by one reference filter)
against independent per-run loops over the filters' validated ``step``."""

from __future__ import annotations

import csv
import json
import math
from typing import Any

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from infoacq.errors import ConfigError, ModelError
from infoacq.estimation.registry import filter_spec
from infoacq.models.range_sensor import RangeSensor
from infoacq.report import format_table
from infoacq.sim.config.loading import builtin_scenario, with_overrides
from infoacq.sim.dataset import TARGET_DIM
from infoacq.sim.metrics import compute_metrics
from infoacq.sim.reference import (
    REFERENCE_FILTERS,
    common_window,
    covariance_recursion,
    log_det,
    mean_interval,
    reference_information,
    reference_maps,
    sensor_noise_along_path,
    window_log_det,
)
from infoacq.sim.scenario import Scenario
from infoacq.sim.store import SUMMARY_CSV, SUMMARY_JSON
from infoacq.sim.study import StudyResult, run_study
from infoacq.sim.summary import REFERENCE_STATISTICS, reference_key, summary_table
from infoacq.sim.world import sensor_model, target_model
from tests.helpers import lost_study

# --------------------------------------------------------------------------- a study with misses


def _scenario() -> Scenario:
    """The paper scenario, 4 runs of 27 steps: greedy (unknown-input filter) loses the target
    around k = 24 in every run, RVI with the Kalman filter keeps it."""
    return with_overrides(builtin_scenario("paper"), runs=4, steps=27)


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> StudyResult:
    out = tmp_path_factory.mktemp("reference_study")
    return run_study(_scenario(), out, workers=1, progress=False, policies=["greedy", "rvi-kalman"])


def _per_run(ds: xr.Dataset, name: str, run: int, policy: str) -> np.ndarray:
    one = ds.isel({TARGET_DIM: 0})  # the one target
    return np.asarray(one[name].sel(run=run, policy=policy).values)


def _loop_window(ds: xr.Dataset, run: int) -> int:
    """Steps 1..w before any policy's first miss, by a plain loop."""
    w = int(ds.sizes["stage"])
    for policy in ds["policy"].values:
        seen = _per_run(ds, "in_range", run, str(policy))
        for j, detected in enumerate(seen):
            if not detected:
                w = min(w, j)  # the miss is z_{j+1}: steps 1..j are tracked
                break
    return w


def _loop_logdet(ds: xr.Dataset, scenario: Scenario, reference: str, run: int, policy: str):
    """The reference filter's ``log det Σ_k`` along one path with its validated ``step``,
    ``R`` at the true states (miss covariance on misses), one step at a time."""
    sensor, target = sensor_model(scenario), target_model(scenario)
    filt = filter_spec(reference).make_filter(target)
    robot, truth = _per_run(ds, "robot", run, policy), _per_run(ds, "target", run, policy)
    seen = _per_run(ds, "in_range", run, policy)
    Sigma = _per_run(ds, "Sigma", run, policy)[0]
    out = [float(np.linalg.slogdet(Sigma)[1])]
    for k in range(len(seen)):
        x1, y1 = robot[k + 1], truth[k + 1]
        R = sensor.noise_covariance(x1, y1) if seen[k] else sensor.miss_covariance(x1)
        C = sensor.observation_matrix(x1, y1)
        Sigma = filt.step(np.zeros(target.n_y), Sigma, np.zeros(sensor.n_z), C, R, k).covariance
        out.append(float(np.linalg.slogdet(Sigma)[1]))
    return np.array(out)


@pytest.mark.slow
def test_the_summary_equals_an_independent_loop_with_the_filters_step(study: StudyResult) -> None:
    ds, scenario = study.dataset, _scenario()
    runs, policies = range(ds.sizes["run"]), [str(p) for p in ds["policy"].values]
    windows = [_loop_window(ds, r) for r in runs]
    assert 1 <= min(windows) < ds.sizes["stage"]  # the window ends before the last step
    rows = {r["policy"]: r for r in study.summary["policies"]}
    for reference in REFERENCE_FILTERS:
        for policy in policies:
            means, finals = [], []
            for r, w in zip(runs, windows, strict=True):
                curve = _loop_logdet(ds, scenario, reference, r, policy)
                means.append(sum(curve[1 : w + 1]) / w)
                finals.append(curve[w])
            for stat, values in (("mean", means), ("final", finals)):
                mean = sum(values) / len(values)
                low, high = stats.t.interval(
                    0.95, len(values) - 1, loc=mean, scale=stats.sem(values)
                )
                row = rows[policy]
                assert row[reference_key(reference, stat)] == pytest.approx(mean, rel=1e-9)
                assert row[reference_key(reference, stat + "_ci_low")] == pytest.approx(
                    low, rel=1e-9
                )
                assert row[reference_key(reference, stat + "_ci_high")] == pytest.approx(
                    high, rel=1e-9
                )
    for row in rows.values():
        assert row["reference_window_runs"] == len(windows)
        assert row["reference_window_steps_mean"] == pytest.approx(np.mean(windows))
        assert row["reference_window_steps_min"] == min(windows)
        assert row["reference_window_steps_max"] == max(windows)


def test_a_policy_rescored_by_its_own_filter_where_it_saw_the_target_logs_its_own_log_det(
    study: StudyResult,
) -> None:
    # The recursion with C and R where the episode's filter evaluated them (its prediction
    # A ŷ_k, pulled onto the range disc after a detection; the miss covariance on a miss)
    # reproduces the filter's logged log det Σ_k over the whole run, misses included.
    ds, scenario = study.dataset, _scenario()
    sensor, target = sensor_model(scenario), target_model(scenario)
    for policy, own in zip(ds["policy"].values, ds["filter"].values, strict=True):
        sel = ds.sel(policy=policy).isel({TARGET_DIM: 0})  # the one target
        estimate = np.asarray(sel["estimate"].values)
        A = np.stack([target.matrices(k)[0] for k in range(ds.sizes["stage"])])
        predicted = np.einsum("kij,rkj->rki", A, estimate[:, :-1])
        C, R = sensor_noise_along_path(
            sensor, np.asarray(sel["robot"].values)[:, 1:], predicted, sel["in_range"].values
        )
        Sigma0 = np.asarray(sel["Sigma"].values)[:, 0]
        got = log_det(covariance_recursion(filter_spec(str(own)).make_map(target), Sigma0, C, R))
        np.testing.assert_allclose(got, sel["logdet"].values, rtol=1e-9, atol=1e-9)
    assert not np.all(ds["in_range"].values)  # misses were part of it


def test_the_other_reference_filter_scores_the_same_path_differently(study: StudyResult) -> None:
    ds = study.dataset
    ref = reference_information(
        ds, sensor_model(_scenario()), reference_maps(target_model(_scenario()))
    )
    uif, kalman = ref.references.index("uif"), ref.references.index("kalman")
    # The Kalman filter trusts its motion model along G: smaller log det on every path.
    assert np.all(ref.window_mean[kalman] < ref.window_mean[uif])
    assert ref.policies == tuple(ds["policy"].values)


def test_summary_files_carry_the_new_columns_after_the_existing_ones(study: StudyResult) -> None:
    m = compute_metrics(study.dataset)
    existing = list(summary_table(m)[0])
    with (study.out_dir / SUMMARY_CSV).open() as f:
        header = next(csv.reader(f))
    added = [reference_key(f, s) for f in REFERENCE_FILTERS for s in REFERENCE_STATISTICS]
    window = [
        "reference_window_runs",
        "reference_window_steps_mean",
        "reference_window_steps_min",
        "reference_window_steps_max",
    ]
    assert header == existing + added + window
    rows = json.loads((study.out_dir / SUMMARY_JSON).read_text())["policies"]
    assert all(isinstance(row[k], float) for row in rows for k in added)
    table = format_table(study.summary["policies"])
    assert "re-scored by one filter" in table and "uif: mean log det Σ (95% CI)" in table


# --------------------------------------------------------------------------- pure functions


def test_window_is_the_steps_before_any_policys_first_miss() -> None:
    # (runs=3, policies=2): first misses (5, 3) -> 2; (2, 7) -> 1; (1, 4) -> 0 (empty).
    np.testing.assert_array_equal(common_window([[5, 3], [2, 7], [1, 4]]), [2, 1, 0])
    with pytest.raises(ConfigError, match="policies"):
        common_window(np.zeros((3, 0), dtype=int))


def test_window_log_det_hand_values() -> None:
    logdet = np.array([[0.0, 1.0, 2.0, 6.0], [9.0, 3.0, 5.0, 7.0], [1.0, 2.0, 3.0, 4.0]])
    mean, final = window_log_det(logdet, np.array([2, 3, 0]))
    np.testing.assert_allclose(mean, [1.5, 5.0, np.nan])  # k = 0 never counts
    np.testing.assert_allclose(final, [2.0, 7.0, np.nan])
    with pytest.raises(ConfigError, match="window lengths"):
        window_log_det(logdet, np.array([1, 4, 0]))


def test_mean_interval_is_the_student_t_interval_of_the_finite_entries() -> None:
    x = np.array([[1.0, 2.0], [4.0, np.nan], [2.5, np.nan], [np.nan, np.nan]])
    mean, lo, hi = mean_interval(x, 0.9)
    values = [1.0, 4.0, 2.5]
    want = stats.t.interval(0.9, 2, loc=np.mean(values), scale=stats.sem(values))
    assert mean[0] == pytest.approx(2.5) and (lo[0], hi[0]) == pytest.approx(want)
    assert mean[1] == 2.0 and math.isnan(lo[1]) and math.isnan(hi[1])  # one entry: no spread
    with pytest.raises(ConfigError, match="confidence"):
        mean_interval(x, 1.0)


def test_sensor_noise_uses_the_miss_covariance_on_misses_and_the_detected_state_otherwise() -> None:
    sensor = RangeSensor(r0=0.1, r_slope=0.1, max_range=20.0, out_of_range_variance=1e6)
    robot = np.zeros((3, 4))
    states = np.array([[3.0, 4.0, 0, 0], [30.0, 0.0, 0, 0], [0.0, 25.0, 0, 0]])
    detected = np.array([True, False, True])  # the last: detected, though its state is far
    C, R = sensor_noise_along_path(sensor, robot, states, detected)
    assert C.shape == (3, 4, 4) and np.array_equal(C[1], np.eye(4))
    np.testing.assert_allclose(R[0], (0.1 + 0.1 * 5.0) * np.eye(4), rtol=1e-15)
    np.testing.assert_array_equal(R[1], 1e6 * np.eye(4))
    np.testing.assert_allclose(R[2], (0.1 + 0.1 * 20.0) * np.eye(4), rtol=1e-8)  # on the disc
    each = sensor_noise_along_path(sensor, robot, states, detected[:, None])  # robot axis
    np.testing.assert_array_equal(each[0], C)
    np.testing.assert_array_equal(each[1], R)
    _, raw = sensor_noise_along_path(sensor, robot, states, detected, report_misses=False)
    np.testing.assert_array_equal(raw[1], 1e6 * np.eye(4))  # beyond range: the far variance
    np.testing.assert_array_equal(raw[2], 1e6 * np.eye(4))  # not moved onto the disc
    with pytest.raises(ConfigError, match="one batch"):
        sensor_noise_along_path(sensor, robot, states, detected[:2])


def test_covariance_recursion_equals_the_maps_steps_one_by_one() -> None:
    target = target_model(_scenario())
    rng = np.random.default_rng(3)
    Sigma0 = np.stack([np.eye(4) * s for s in (0.5, 1.0)])
    R = rng.uniform(0.2, 2.0, size=(2, 5))[..., None, None] * np.eye(4)
    C = np.broadcast_to(np.eye(4), (2, 5, 4, 4))
    for name in REFERENCE_FILTERS:
        cov_map = filter_spec(name).make_map(target)
        got = covariance_recursion(cov_map, Sigma0, C, R)
        for b in range(2):
            S = Sigma0[b]
            np.testing.assert_array_equal(got[b, 0], S)
            for k in range(5):
                S = cov_map.checked(S, C[b, k], R[b, k], k)[0]
                np.testing.assert_allclose(got[b, k + 1], S, rtol=1e-12, atol=1e-14)
    with pytest.raises(ConfigError, match="one T"):
        covariance_recursion(cov_map, Sigma0, C, R[:, :4])


def test_log_det_is_infinite_where_sigma_is_not_positive_definite() -> None:
    got = log_det(np.stack([np.diag([2.0, 3.0]), np.diag([1.0, -1.0])]))
    assert got[0] == pytest.approx(math.log(6.0)) and got[1] == math.inf


class _Refusing:
    """A map that refuses every argument (as the unknown-input map does when
    ``rank(C G) < n_d``)."""

    def checked(self, *args: Any) -> Any:
        raise ModelError("rank(C G) = 1 < n_d = 2: the unknown input is not observable")


def test_a_reference_filter_that_cannot_run_gives_nan_and_its_reason() -> None:
    ds = lost_study()
    dims = ("run", "policy", "step", TARGET_DIM, "target_state", "target_state_col")
    ds["Sigma"] = (dims, np.broadcast_to(np.eye(4), (3, 2, 5, 1, 4, 4)).copy())
    target = target_model(_scenario())
    sensor = RangeSensor(max_range=100.0)
    maps: dict[str, Any] = {"kalman": filter_spec("kalman").make_map(target), "x": _Refusing()}
    ref = reference_information(ds, sensor, maps)
    assert ref.references == ("kalman", "x") and list(ref.unavailable) == ["x"]
    assert "not observable" in ref.unavailable["x"]
    assert np.all(np.isnan(ref.mean[1])) and np.all(np.isfinite(ref.mean[0]))
    np.testing.assert_array_equal(ref.window, [1, 3, 2])  # lost_study's first misses - 1
    rows = summary_table(compute_metrics(ds), ref)
    assert math.isnan(rows[0][reference_key("x", "mean")])
    with pytest.raises(ConfigError, match="same dataset"):
        summary_table(compute_metrics(ds.isel(policy=[0])), ref)


def test_a_summary_without_the_metric_prints_no_block() -> None:
    table = format_table(summary_table(compute_metrics(lost_study())))
    assert "re-scored by one filter" not in table
