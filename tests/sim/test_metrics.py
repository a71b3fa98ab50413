"""Metrics of a study against hand-computed values on small arrays."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from infoacq.errors import ConfigError
from infoacq.plots import figure_combined, plot_state_rmse, plot_tracked
from infoacq.report import format_claims, format_table
from infoacq.sim.claims import Claim, compare_curves, has_paper_pair, paper_claims
from infoacq.sim.dataset import assemble_dataset
from infoacq.sim.metrics import compute_metrics
from infoacq.sim.stats import (
    masked_mean,
    mcnemar_exact,
    mean_and_band,
    pooled_rmse,
    rmse,
    time_stats,
    wilson_interval,
)
from infoacq.sim.summary import summary_table
from infoacq.sim.tracking import (
    detected_after_first_miss,
    first_miss_step,
    out_of_range_fraction,
    reacquisition_statistics,
    tracked_mask,
)
from tests.helpers import LOST, lost_study

#: The 97.5 % standard normal quantile (two-sided 95 %), to 16 digits.
Z95 = 1.959963984540054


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
            out |= {  # the per-target arrays with their target axis (one target)
                f"{p}/robot": np.zeros((T + 1, 4)),
                f"{p}/target": target[:, None],
                f"{p}/estimate": est[:, None],
                f"{p}/input_true": d_true[:, None],
                f"{p}/input_estimate": d_hat[:, None],
                f"{p}/logdet": (logdet + r)[:, None],
                f"{p}/plan_seconds": np.full(T, 0.001 * scale),
                f"{p}/nodes_expanded": np.full(T, int(10 * scale)),
                f"{p}/in_range": np.array([[True], [r == 0], [True]]),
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
    cost, pos, pos_tracked, lost = paper_claims(m)
    assert cost.holds and cost.steps_holding == 2 and cost.steps_compared == 3
    assert cost.worst_step == 3 and cost.worst_margin == pytest.approx(-1.0)
    assert pos.holds and pos.steps_holding == 3
    # Both policies lose run 1 at step 2, so neither has fewer losses.
    assert (pos_tracked.name, lost.name) == ("position_rmse_tracked", "runs_lost")
    assert pos_tracked.holds and pos_tracked.steps_compared == 3
    assert not lost.holds and lost.proposed_mean == lost.baseline_mean == 0.5
    text = format_claims([cost, pos])
    assert text.count("HOLDS") == 2 and "k=3" in text
    table = format_table(summary_table(m))
    assert table.splitlines()[1].startswith("greedy") and "rvi" in table.splitlines()[2]


def test_position_claim_fails_when_one_step_is_worse() -> None:
    ds, _ = _toy_study()
    est = ds["estimate"].values.copy()
    est[:, 1, 2, 0, 0] = 10.0  # rvi: large position error at step 2 only (of the one target)
    ds["estimate"].values[:] = est
    pos = paper_claims(compute_metrics(ds))[1]
    assert not pos.holds
    assert (pos.steps_holding, pos.worst_step) == (2, 2)
    assert pos.worst_margin == pytest.approx(math.sqrt(10.0) - 10.0)


def test_unknown_policy_is_a_config_error() -> None:
    ds, _ = _toy_study()
    with pytest.raises(ConfigError, match="not in this study"):
        paper_claims(compute_metrics(ds), proposed="anytime")


# --------------------------------------------------------------------------- lost and tracked


def test_first_miss_and_tracked_mask_hand_values() -> None:
    # T = 4 measurements z_1..z_4: a miss at z_3 (step 3), none, a miss at z_1 and a later
    # re-detection (still lost from step 1 on), a miss only at z_4.
    inside = np.array(
        [
            [True, True, False, True],
            [True, True, True, True],
            [False, True, True, True],
            [True, True, True, False],
        ]
    )
    first = first_miss_step(inside)
    np.testing.assert_array_equal(first, [3, 5, 1, 4])
    mask = tracked_mask(first, 5)  # steps k = 0..4
    np.testing.assert_array_equal(
        mask,
        [
            [1, 1, 1, 0, 0],
            [1, 1, 1, 1, 1],
            [1, 0, 0, 0, 0],
            [1, 1, 1, 1, 0],
        ],
    )
    # Leading axes are kept: (runs, policies, T).
    assert first_miss_step(inside.reshape(2, 2, 4)).shape == (2, 2)
    with pytest.raises(ConfigError, match="in_range"):
        first_miss_step(np.ones((3, 0), dtype=bool))


def test_wilson_interval_closed_forms() -> None:
    n = np.array([12, 12, 12, 150, 150, 7])
    x = np.array([0, 12, 4, 85, 29, 3])
    lo, hi = wilson_interval(x, n)
    # x = 0: the interval is [0, z²/(n + z²)]; x = n: [n/(n + z²), 1].
    assert lo[0] == pytest.approx(0.0, abs=1e-15)
    assert hi[0] == pytest.approx(Z95**2 / (12 + Z95**2), rel=1e-14)
    assert lo[1] == pytest.approx(12 / (12 + Z95**2), rel=1e-14)
    assert hi[1] == pytest.approx(1.0, abs=1e-15)
    # In general the ends are the roots of the score equation (p̂ - p)² = z² p (1 - p) / n,
    # i.e. (1 + z²/n) p² - (2 p̂ + z²/n) p + p̂² = 0 (solved here with np.roots).
    for i in range(2, n.size):
        p_hat, zn = x[i] / n[i], Z95**2 / n[i]
        roots = np.sort(np.roots([1 + zn, -(2 * p_hat + zn), p_hat**2]).real)
        assert lo[i] == pytest.approx(roots[0], rel=1e-12)
        assert hi[i] == pytest.approx(roots[1], rel=1e-12)
        # Brute force: the p on a fine grid that the score test does not reject.
        grid = np.linspace(0.0, 1.0, 200_001)
        kept = grid[np.abs(p_hat - grid) <= Z95 * np.sqrt(grid * (1 - grid) / n[i])]
        assert kept.min() == pytest.approx(lo[i], abs=1e-5)
        assert kept.max() == pytest.approx(hi[i], abs=1e-5)
    # A wider interval at a higher confidence; bad counts are refused.
    lo99, hi99 = wilson_interval(4, 12, confidence=0.99)
    assert lo99 < lo[2] and hi99 > hi[2]
    with pytest.raises(ConfigError, match="successes"):
        wilson_interval(5, 4)
    with pytest.raises(ConfigError, match="whole counts"):
        wilson_interval(1.5, 4)
    # Broadcasting: a (2, 3) grid of counts against one number of trials; the second row is
    # the failures of the first, and the interval of a failure rate mirrors that of the rate.
    grid_lo, grid_hi = wilson_interval(np.array([[0, 4, 12], [12, 8, 0]]), 12)
    assert grid_lo.shape == grid_hi.shape == (2, 3)
    np.testing.assert_allclose(grid_hi[0], 1.0 - grid_lo[1], rtol=1e-12)
    assert (grid_lo[0, 1], grid_hi[0, 1]) == (lo[2], hi[2])
    with pytest.raises(ConfigError, match="confidence"):
        wilson_interval(1, 4, confidence=1.0)


def _mcnemar_brute_force(b: int, c: int) -> float:
    """Two-sided exact p-value by enumeration: the total Binomial(b + c, 1/2) probability of
    the outcomes no more likely than the observed one (exact rational arithmetic)."""
    n = b + c
    if n == 0:
        return 1.0
    prob = [Fraction(math.comb(n, i), 2**n) for i in range(n + 1)]
    return float(sum(q for q in prob if q <= prob[b]))


@pytest.mark.slow
def test_mcnemar_exact_against_enumeration_and_the_closed_form() -> None:
    # No discordant pair gives no evidence; (0, 8): 2 * (1/2)^8.
    assert mcnemar_exact(0, 0) == 1.0
    assert mcnemar_exact(0, 8) == pytest.approx(2 / 256, rel=1e-15)
    for b in range(31):
        for c in range(31):
            assert mcnemar_exact(b, c) == pytest.approx(_mcnemar_brute_force(b, c), rel=1e-12)
    # Large counts: the closed form min(1, 2 P(X <= min(b, c))).
    for b, c in [(58, 1), (400, 700), (350, 350)]:
        n = b + c
        tail = Fraction(sum(math.comb(n, i) for i in range(min(b, c) + 1)), 2**n)
        assert mcnemar_exact(b, c) == pytest.approx(float(min(1, 2 * tail)), rel=1e-12)
    with pytest.raises(ConfigError, match="McNemar"):
        mcnemar_exact(-1, 2)


def test_masked_mean_and_rmse_where_hand_values() -> None:
    x = np.array([[1.0, 2.0], [3.0, np.nan], [5.0, 6.0]])
    keep = np.array([[True, False], [True, False], [False, False]])
    # Column 0: mean of 1 and 3; column 1: nothing selected -> NaN (the NaN is not selected).
    np.testing.assert_allclose(masked_mean(x, keep, axis=0), [2.0, np.nan])
    assert masked_mean(x, np.ones_like(keep), axis=(0, 1)) != masked_mean(x, keep, axis=(0, 1))
    assert np.isnan(masked_mean(x, np.ones_like(keep), axis=(0, 1)))  # a selected NaN shows
    # rmse with where: runs (3, 4) and (0, 0) and (6, 8); the second is excluded at step 0.
    truth = np.zeros((3, 2, 2))
    est = np.array([[[3.0, 4.0]] * 2, [[0.0, 0.0]] * 2, [[6.0, 8.0]] * 2])
    where = np.array([[True, True], [False, True], [True, False]])
    # Step 0: sqrt((25 + 100) / 2); step 1: sqrt((25 + 0) / 2).
    np.testing.assert_allclose(
        rmse(est, truth, where=where), [math.sqrt(62.5), math.sqrt(12.5)], rtol=1e-15
    )
    np.testing.assert_allclose(
        rmse(est, truth, where=np.zeros((3, 2), dtype=bool)), [np.nan, np.nan]
    )
    # Pooled over runs and steps: the 4 selected pairs have squared errors 25, 25, 0, 100.
    assert pooled_rmse(est, truth, where) == pytest.approx(math.sqrt(150 / 4), rel=1e-15)
    with pytest.raises(ConfigError, match="mask"):
        rmse(est, truth, where=where[:, :1])


def test_loss_statistics_of_runs_lost_at_known_steps() -> None:
    m = compute_metrics(lost_study())
    g, v = m.index("greedy"), m.index("rvi")
    np.testing.assert_array_equal(m.first_miss[:, g], [2, 4, 5])
    np.testing.assert_array_equal(m.lost[:, v], [False, False, True])
    np.testing.assert_array_equal(m.runs_lost, [2, 1])
    lo, hi = wilson_interval([2, 1], [3, 3])
    np.testing.assert_allclose(m.lost_lower, lo)
    np.testing.assert_allclose(m.lost_upper, hi)
    # Median first miss over lost runs: greedy median(2, 4) = 3, rvi 3.
    np.testing.assert_allclose(m.first_miss_median, [3.0, 3.0])
    # Steps 1..T tracked: greedy 1 + 3 + 4, rvi 4 + 4 + 2, over 3 runs.
    np.testing.assert_allclose(m.steps_tracked_mean, [8 / 3, 10 / 3])
    np.testing.assert_array_equal(m.tracked_runs[g], [3, 3, 2, 2, 1])
    np.testing.assert_array_equal(m.tracked_runs[v], [3, 3, 3, 2, 2])
    np.testing.assert_allclose(m.tracked_fraction[g], np.array([3, 3, 2, 2, 1]) / 3)
    assert m.filters == ("uif", "uif")


def test_tracked_errors_leave_out_every_step_after_the_first_miss() -> None:
    m = compute_metrics(lost_study())
    g, v = m.index("greedy"), m.index("rvi")
    # Per step over the tracked runs: greedy errors 1, 2, 3 -> runs {0,1,2}, {1,2}, {2}.
    third, two = math.sqrt(14 / 3), math.sqrt(6.5)
    np.testing.assert_allclose(m.position_rmse_tracked[g], [third, third, two, two, 3.0])
    np.testing.assert_allclose(m.position_rmse_tracked[v], 1.0)
    np.testing.assert_allclose(m.velocity_rmse_tracked, 0.5)
    np.testing.assert_allclose(m.input_rmse_tracked, 0.1)
    # All runs still include the lost ones: greedy at k = 4 has errors LOST, LOST, 3.
    assert m.position_rmse[g, 4] == pytest.approx(math.sqrt((2 * LOST**2 + 9) / 3))
    # Pooled over tracked run-steps k = 1..4: greedy 1 + 3*4 + 4*9 over 8 pairs.
    assert m.position_rmse_pooled[g] == pytest.approx(math.sqrt(49 / 8))
    assert m.position_rmse_pooled[v] == pytest.approx(1.0)
    np.testing.assert_allclose(m.velocity_rmse_pooled, 0.5)
    np.testing.assert_allclose(m.input_rmse_pooled, 0.1)
    # Mean log det Σ_k = k over tracked k = 1..4: greedy (1 + 6 + 10)/8, rvi (10 + 10 + 3)/10.
    np.testing.assert_allclose(m.cost_tracked, [17 / 8, 2.3])
    # Median position error over all runs: greedy (1,2,3) (1,2,3) (L,2,3) (L,2,3) (L,L,3).
    np.testing.assert_allclose(m.position_error_median[g], [2, 2, 3, 3, LOST])
    np.testing.assert_allclose(m.position_error_median[v], 1.0)
    rows = {r["policy"]: r for r in summary_table(m)}
    assert rows["greedy"]["position_error_median_m"] == pytest.approx((2 + 3 + 3 + LOST) / 4)
    assert rows["greedy"]["position_rmse_tracked_m"] == pytest.approx(math.sqrt(49 / 8))
    assert rows["greedy"]["position_rmse_m"] > 100  # the all-runs mean, kept
    assert rows["rvi"]["runs_lost"] == 1 and rows["rvi"]["runs_lost_fraction"] == 1 / 3
    assert rows["rvi"]["tracked_runs_final"] == 2 and rows["rvi"]["steps_tracked_mean"] == 10 / 3
    assert rows["greedy"]["cost_mean_tracked"] == pytest.approx(17 / 8)


def test_claims_report_tracked_rmse_runs_lost_and_the_filter_caveat() -> None:
    m = compute_metrics(lost_study())
    cost, pos, tracked, lost = paper_claims(m)
    assert "both use 'uif'" in cost.note
    assert f"{m.cost_tracked[1]:.3f} vs {m.cost_tracked[0]:.3f}" in cost.note
    assert pos.name == "position_rmse" and "all runs, incl. lost" in pos.statement
    # Tracked-only: rvi's RMSE 1 is below greedy's at each of steps 1..4.
    assert tracked.holds and (tracked.steps_holding, tracked.steps_compared) == (4, 4)
    greedy_curve = [math.sqrt(14 / 3), math.sqrt(6.5), math.sqrt(6.5), 3.0]
    assert tracked.baseline_mean == pytest.approx(np.mean(greedy_curve))
    assert tracked.worst_step == 1 and tracked.worst_margin == pytest.approx(greedy_curve[0] - 1)
    assert "runs tracked at k=4: 2/3 vs 1/3" in tracked.note
    # Runs lost: 1/3 vs 2/3; discordant pairs: rvi only run 2, greedy only runs 0 and 1, so the
    # exact McNemar p-value is 2 * P(Bin(3, 1/2) <= 1) = 1.
    assert lost.holds
    assert (lost.proposed_mean, lost.baseline_mean) == (1 / 3, 2 / 3)
    assert lost.proposed_interval == pytest.approx(tuple(map(float, wilson_interval(1, 3))))
    assert "1 lost by rvi only, 2 by greedy only" in lost.note and "p = 1" in lost.note
    # The JSON round trip of the summary (Claim(**dict)) formats the same.
    text = format_claims([Claim(**c.to_dict()) for c in (cost, pos, tracked, lost)])
    assert text == format_claims([cost, pos, tracked, lost])
    assert "33.3% vs 66.7%" in text and "(tracked runs only)" in text


def test_tracked_claim_compares_only_steps_where_both_policies_track_a_run() -> None:
    # Greedy now loses run 2 at step 4 too: no greedy run is tracked at k = 4.
    m = compute_metrics(lost_study(greedy_run2_lost_at_4=True))
    assert m.tracked_runs[0, 4] == 0 and np.isnan(m.position_rmse_tracked[0, 4])
    tracked = paper_claims(m)[2]
    assert tracked.steps_compared == 3 and tracked.holds
    assert "compared at the 3 of 4 steps" in tracked.note


def test_cost_claim_flags_policies_with_different_filters() -> None:
    m = compute_metrics(lost_study(filters=("uif", "kalman")))
    cost = paper_claims(m)[0]
    assert cost.note.startswith("NOT comparable") and "'kalman'" in cost.note
    table = format_table(summary_table(m))
    assert "only between policies with the same filter (uif: greedy; kalman: rvi)" in (
        " ".join(table.split())
    )


def test_table_shows_both_blocks_with_the_computed_numbers() -> None:
    m = compute_metrics(lost_study())
    lines = format_table(summary_table(m)).splitlines()
    assert lines[0].startswith("policy") and "runs lost (95% CI)" in lines[0]
    lo, hi = wilson_interval(2, 3)
    assert lines[1].startswith("greedy")
    assert f"2/3 67% ({100 * float(lo):.0f}–{100 * float(hi):.0f}%)" in lines[1]
    assert f"{math.sqrt(49 / 8):.3f}" in lines[1]
    header = next(line for line in lines if line.startswith("all runs, incl. lost"))
    assert "pos RMSE [m]" in header and "mean log det Σ" in header


def test_without_in_range_losses_are_unknown_not_zero() -> None:
    ds = lost_study().drop_vars("in_range")
    m = compute_metrics(ds)
    assert not m.has_tracking
    assert np.all(np.isnan(m.runs_lost)) and np.all(np.isnan(m.position_rmse_tracked))
    assert [c.name for c in paper_claims(m)] == ["cost", "position_rmse"]
    assert "-" in format_table(summary_table(m)).splitlines()[1]


def test_figures_draw_tracked_and_all_runs_curves() -> None:
    from matplotlib.figure import Figure

    m = compute_metrics(lost_study())
    fig = Figure()
    ax_pos, ax_vel = fig.subplots(2, 1)
    plot_state_rmse(ax_pos, ax_vel, m)
    # Per policy: the all-runs curve (faint, first) then the tracked one (full).
    lines = ax_pos.get_lines()
    assert len(lines) == 4
    np.testing.assert_allclose(lines[0].get_ydata(), m.position_rmse[0])
    np.testing.assert_allclose(lines[1].get_ydata(), m.position_rmse_tracked[0])
    assert lines[0].get_alpha() < 1 and lines[1].get_alpha() in (None, 1)
    assert ax_pos.get_yscale() == "log"  # errors of 1 and LOST span three decades
    ax = Figure().add_subplot()
    plot_tracked(ax, m)
    np.testing.assert_allclose(ax.get_lines()[1].get_ydata(), m.tracked_fraction[1])
    labels = [a.get_ylabel() for a in figure_combined(lost_study(), metrics=m).axes]
    assert "runs tracked" in labels and "position RMSE [m]" in labels


def test_certificate_statistics_hand_values() -> None:
    """Certified gaps ``planned_cost − lower_bound`` over runs and steps: median, p90, max and
    the fraction proved optimal, against values computed here; NaN without certificates."""
    from infoacq.sim.metrics import certificate_statistics

    ds, _ = _toy_study()
    assert np.isnan(certificate_statistics(ds, 2)[0]).all()  # no certificate recorded
    planned = {"greedy": [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], "rvi": [[1.0, 1.0, 1.0]] * 2}
    lower = {"greedy": [[1.0, 1.5, 1.0], [4.0, 1.0, 6.0]], "rvi": [[np.nan] * 3] * 2}
    arrays = []
    for r in range(2):
        out: dict[str, np.ndarray] = {}
        for p in ("greedy", "rvi"):
            out |= {
                f"{p}/target": np.zeros((4, 1, 4)),
                f"{p}/estimate": np.zeros((4, 1, 4)),
                f"{p}/input_true": np.zeros((3, 1, 2)),
                f"{p}/input_estimate": np.zeros((3, 1, 2)),
                f"{p}/logdet": np.zeros((4, 1)),
                f"{p}/planned_cost": np.array(planned[p][r]),
                f"{p}/lower_bound": np.array(lower[p][r]),
            }
        arrays.append(out)
    gaps, optimal = certificate_statistics(assemble_dataset(arrays, ("greedy", "rvi")), 2)
    greedy_gaps = np.array([0.0, 0.5, 2.0, 0.0, 4.0, 0.0])  # planned − lower, by hand
    np.testing.assert_allclose(gaps[0], np.quantile(greedy_gaps, [0.5, 0.9, 1.0]))
    assert gaps[0, 0] == 0.25 and gaps[0, 2] == 4.0
    assert optimal[0] == pytest.approx(3 / 6)
    assert np.isnan(gaps[1]).all() and np.isnan(optimal[1])  # rvi's plans carry none


def reacquisition_by_loops(inside: np.ndarray) -> dict[str, list[float]]:
    """Re-acquisition statistics of ``(R, P, T)`` booleans, one run at a time."""
    R, P, _ = inside.shape
    out: dict[str, list[float]] = {k: [] for k in ("lost", "found", "detected", "after")}
    for p in range(P):
        lost = found = detected = after = 0
        for r in range(R):
            seen = [bool(v) for v in inside[r, p]]
            detected += sum(seen)
            if all(seen):
                continue
            lost += 1
            later = seen[seen.index(False) + 1 :]
            after += sum(later)
            found += any(later)
        out["lost"].append(lost)
        out["found"].append(found)
        out["detected"].append(detected / R)
        out["after"].append(after / lost if lost else math.nan)
    return out


@pytest.mark.parametrize("seed", range(6))
def test_reacquisition_statistics_against_loops(seed: int) -> None:
    rng = np.random.default_rng(seed)
    R, P, T = int(rng.integers(1, 30)), int(rng.integers(1, 4)), int(rng.integers(1, 12))
    inside = rng.random((R, P, T)) < rng.uniform(0.5, 1.0, (1, P, 1))
    inside[:, 0] = True  # a policy that is never lost: no fraction, no interval
    ref = reacquisition_by_loops(inside)
    got = reacquisition_statistics(inside)
    np.testing.assert_array_equal(got.runs_lost, ref["lost"])
    np.testing.assert_array_equal(got.runs_reacquired, ref["found"])
    np.testing.assert_allclose(got.steps_detected_mean, ref["detected"], rtol=1e-15)
    np.testing.assert_allclose(got.steps_detected_after_loss_mean, ref["after"], rtol=1e-15)
    for p in range(P):
        if ref["lost"][p]:
            assert got.fraction[p] == ref["found"][p] / ref["lost"][p]
            lo, hi = wilson_interval(ref["found"][p], ref["lost"][p])
            assert (got.lower[p], got.upper[p]) == (lo, hi)
        else:
            assert np.isnan([got.fraction[p], got.lower[p], got.upper[p]]).all()
    for r in range(R):
        for p in range(P):
            seen = list(inside[r, p])
            found = not all(seen) and any(seen[seen.index(False) + 1 :])
            assert got.reacquired[r, p] == found


def test_detected_after_first_miss_hand_values() -> None:
    inside = np.array(
        [
            [True, False, True, True],  # lost at step 2, two detections after
            [True, True, True, True],  # never lost
            [False, False, False, True],  # lost at step 1, one detection after
            [True, True, True, False],  # lost at the last step
        ]
    )
    np.testing.assert_array_equal(detected_after_first_miss(inside), [2, 0, 1, 0])
    with pytest.raises(ConfigError, match="runs, policies, T"):
        reacquisition_statistics(inside)


def test_reacquisition_in_the_metrics_summary_and_table() -> None:
    # lost_study misses only at its first miss: greedy lost at 2 (z_3, z_4 seen again) and
    # at 4 (nothing after), rvi at 3 (z_4 seen again).
    m = compute_metrics(lost_study())
    rows = {r["policy"]: r for r in summary_table(m)}
    g, v = rows["greedy"], rows["rvi"]
    assert (g["runs_reacquired"], g["reacquired_fraction"]) == (1, 0.5)
    assert (v["runs_reacquired"], v["reacquired_fraction"]) == (1, 1.0)
    lo, hi = wilson_interval(1, 2)
    assert (g["reacquired_ci_low"], g["reacquired_ci_high"]) == (float(lo), float(hi))
    assert g["steps_detected_mean"] == 10 / 3 and v["steps_detected_mean"] == 11 / 3
    assert g["steps_detected_after_loss_mean"] == 1.0 and v["steps_detected_after_loss_mean"] == 1
    # The new columns come after every existing one.
    assert list(g)[-6:] == [
        "runs_reacquired",
        "reacquired_fraction",
        "reacquired_ci_low",
        "reacquired_ci_high",
        "steps_detected_mean",
        "steps_detected_after_loss_mean",
    ]
    lines = format_table(list(rows.values())).splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("re-acquisition"))
    assert "lost runs re-acquired (95% CI)" in lines[start]
    assert lines[start + 1].startswith("greedy")
    assert f"1/2 50% ({100 * float(lo):.0f}–{100 * float(hi):.0f}%)" in lines[start + 1]
    assert lines[start + 1].split()[-2:] == ["3.3", "1.0"]


def test_reacquisition_is_unknown_without_in_range() -> None:
    m = compute_metrics(lost_study().drop_vars("in_range"))
    row = summary_table(m)[0]
    assert math.isnan(row["runs_reacquired"]) and math.isnan(row["steps_detected_mean"])
    block = format_table(summary_table(m)).splitlines()
    start = next(i for i, line in enumerate(block) if line.startswith("re-acquisition"))
    assert block[start + 1].split()[1:] == ["-", "-", "-"]
