"""Metrics of a study against hand-computed values on small arrays."""

from __future__ import annotations

import math

import numpy as np
import pytest

from infoacq.errors import ConfigError
from infoacq.sim.metrics import (
    compare_curves,
    compute_metrics,
    format_claims,
    format_table,
    has_paper_pair,
    mean_and_band,
    out_of_range_fraction,
    paper_claims,
    rmse,
    summary_table,
    time_stats,
)
from infoacq.sim.montecarlo import assemble_dataset


def test_rmse_is_root_mean_over_runs_of_squared_error_norm() -> None:
    # Two runs, one step, two components: errors (3, 4) and (0, 0).
    # Squared norms 25 and 0 -> mean 12.5 -> sqrt(12.5).
    truth = np.zeros((2, 1, 2))
    est = np.array([[[3.0, 4.0]], [[0.0, 0.0]]])
    assert rmse(est, truth).shape == (1,)
    assert rmse(est, truth)[0] == pytest.approx(math.sqrt(12.5), rel=1e-15)
    # Only the second component: squares 16 and 0 -> sqrt(8).
    assert rmse(est, truth, components=[1])[0] == pytest.approx(math.sqrt(8.0), rel=1e-15)


def test_rmse_keeps_leading_axes_and_refuses_mismatched_shapes() -> None:
    rng = np.random.default_rng(1)
    est = rng.normal(size=(5, 3, 7, 4))
    tru = rng.normal(size=(5, 3, 7, 4))
    got = rmse(est, tru, components=(0, 1))
    # Loop form of the same definition.
    want = np.empty((3, 7))
    for p in range(3):
        for k in range(7):
            sq = [np.sum((est[r, p, k, :2] - tru[r, p, k, :2]) ** 2) for r in range(5)]
            want[p, k] = math.sqrt(sum(sq) / 5)
    np.testing.assert_allclose(got, want, rtol=1e-14)
    with pytest.raises(ConfigError, match="one shape"):
        rmse(est, tru[:, :2])


def test_mean_and_band_hand_values() -> None:
    # Values 1..5 over runs: mean 3; linear quantiles 0.1 -> 1.4, 0.9 -> 4.6.
    x = np.array([[5.0], [1.0], [3.0], [2.0], [4.0]])
    mean, lo, hi = mean_and_band(x, (0.1, 0.9))
    assert mean[0] == pytest.approx(3.0)
    assert lo[0] == pytest.approx(1.4)
    assert hi[0] == pytest.approx(4.6)
    with pytest.raises(ConfigError, match="quantiles"):
        mean_and_band(x, (0.9, 0.1))


def test_out_of_range_fraction_hand_values() -> None:
    # (runs=2, policies=2, steps=4): policy 0 out of range at 1 of 8 entries, policy 1 at 4.
    inside = np.ones((2, 2, 4), dtype=bool)
    inside[1, 0, 2] = False
    inside[0, 1, :] = False
    np.testing.assert_allclose(out_of_range_fraction(inside), [1 / 8, 4 / 8])


def test_time_stats_hand_values() -> None:
    # Times 1..20 (two runs of 10 stages): median 10.5; p95 at position 0.95*19 = 18.05 of
    # the sorted values -> 19 + 0.05 * (20 - 19) = 19.05.
    t = np.arange(1.0, 21.0).reshape(2, 1, 10)
    med, p95 = time_stats(t)
    assert med[0] == pytest.approx(10.5)
    assert p95[0] == pytest.approx(19.05)


def test_compare_curves_counts_and_worst_step() -> None:
    held, total, worst, margin = compare_curves([1.0, 2.0, 5.0, 1.0], [2.0, 2.5, 4.0, 3.0])
    assert (held, total, worst) == (3, 4, 2)
    assert margin == pytest.approx(-1.0)


def _toy_study() -> tuple[object, dict[str, np.ndarray]]:
    """Two runs, policies greedy and rvi, T = 3 steps, hand-chosen errors."""
    T, runs = 3, 2
    arrays = []
    for r in range(runs):
        out: dict[str, np.ndarray] = {}
        for p, scale in (("greedy", 2.0), ("rvi", 1.0)):
            target = np.zeros((T + 1, 4))
            est = np.zeros((T + 1, 4))
            # position error (scale*(r+1), 0) at every step; velocity error (0, r+1).
            est[:, 0] = scale * (r + 1)
            est[:, 3] = r + 1
            d_true = np.zeros((T, 2))
            d_hat = np.full((T, 2), 0.5 * scale)
            logdet = np.array([0.0, 1.0, 2.0, 3.0]) * (1.0 if p == "greedy" else 0.5)
            if p == "rvi":
                logdet[3] = 4.0  # worse than greedy (3.0) at the last step only
            out |= {
                f"{p}/robot": np.zeros((T + 1, 4)),
                f"{p}/target": target,
                f"{p}/estimate": est,
                f"{p}/input_true": d_true,
                f"{p}/input_estimate": d_hat,
                f"{p}/logdet": logdet + r,
                f"{p}/plan_seconds": np.full(T, 0.001 * scale),
                f"{p}/nodes_expanded": np.full(T, int(10 * scale)),
                f"{p}/in_range": np.array([True, r == 0, True]),
            }
        arrays.append(out)
    ds = assemble_dataset(arrays, ("greedy", "rvi"))
    return ds, arrays[0]


def test_compute_metrics_on_a_toy_study() -> None:
    ds, _ = _toy_study()
    m = compute_metrics(ds)
    # Position errors greedy: 2 and 4 -> sqrt((4 + 16) / 2) = sqrt(10); rvi: sqrt((1+4)/2).
    np.testing.assert_allclose(m.position_rmse[0], math.sqrt(10.0))
    np.testing.assert_allclose(m.position_rmse[1], math.sqrt(2.5))
    # Velocity errors 1 and 2 for both -> sqrt(2.5).
    np.testing.assert_allclose(m.velocity_rmse, math.sqrt(2.5))
    # Input error (0.5 s, 0.5 s): norm² = 0.5 s² -> RMSE sqrt(0.5) s.
    np.testing.assert_allclose(m.input_rmse[0], 2 * math.sqrt(0.5))
    np.testing.assert_allclose(m.input_rmse[1], math.sqrt(0.5))
    # Cost: runs offset by 0 and 1 -> mean = curve + 0.5.
    np.testing.assert_allclose(m.cost_mean[0], [0.5, 1.5, 2.5, 3.5])
    np.testing.assert_allclose(m.cost_mean[1], [0.5, 1.0, 1.5, 4.5])
    # One of 6 (run, stage) pairs out of range, for each policy.
    np.testing.assert_allclose(m.out_of_range, [1 / 6, 1 / 6])
    np.testing.assert_allclose(m.plan_median, [0.002, 0.001])
    np.testing.assert_allclose(m.nodes_mean, [20.0, 10.0])


def test_summary_table_and_claims_on_a_toy_study() -> None:
    ds, _ = _toy_study()
    m = compute_metrics(ds)
    rows = {r["policy"]: r for r in summary_table(m)}
    assert rows["rvi"]["position_rmse_m"] == pytest.approx(math.sqrt(2.5))
    # Mean over steps 1..3 of the mean cost: greedy (1.5+2.5+3.5)/3, rvi (1+1.5+4.5)/3.
    assert rows["greedy"]["cost_mean"] == pytest.approx(2.5)
    assert rows["rvi"]["cost_mean"] == pytest.approx(7.0 / 3.0)
    assert rows["rvi"]["cost_final"] == pytest.approx(4.5)
    assert rows["greedy"]["plan_median_ms"] == pytest.approx(2.0)
    assert has_paper_pair(m)
    cost, pos = paper_claims(m)
    assert cost.holds and cost.steps_holding == 2 and cost.steps_compared == 3
    assert cost.worst_step == 3 and cost.worst_margin == pytest.approx(-1.0)
    assert pos.holds and pos.steps_holding == 3
    text = format_claims([cost, pos])
    assert text.count("HOLDS") == 2 and "k=3" in text
    table = format_table(summary_table(m))
    assert table.splitlines()[1].startswith("greedy") and "rvi" in table.splitlines()[2]


def test_position_claim_fails_when_one_step_is_worse() -> None:
    ds, _ = _toy_study()
    est = ds["estimate"].values.copy()
    est[:, 1, 2, 0] = 10.0  # rvi: large position error at step 2 only
    ds["estimate"].values[:] = est
    pos = paper_claims(compute_metrics(ds))[1]
    assert not pos.holds
    assert (pos.steps_holding, pos.worst_step) == (2, 2)
    assert pos.worst_margin == pytest.approx(math.sqrt(10.0) - 10.0)


def test_unknown_policy_is_a_config_error() -> None:
    ds, _ = _toy_study()
    with pytest.raises(ConfigError, match="not in this study"):
        paper_claims(compute_metrics(ds), proposed="anytime")
