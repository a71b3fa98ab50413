"""benchmarks/bench_keep_target.py: the table's pure functions against hand-counted cases,
and a tiny study through the script."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from infoacq.sim.scenario import builtin_scenario, scenario_from_dict
from infoacq.sim.store import load_results
from tests.helpers import load_benchmark

bench = load_benchmark("bench_keep_target")

T, F = True, False
# Five runs of four measurements. Lost: runs 1, 2, 4. Run 1 sees the target again at k = 3,
# run 2 never, run 4 misses only its last measurement.
IN_RANGE_A = np.array(
    [
        [T, T, T, T],
        [T, F, T, F],
        [F, F, F, F],
        [T, T, T, T],
        [T, T, T, F],
    ]
)
# Lost: runs 2 and 3.
IN_RANGE_B = np.array(
    [
        [T, T, T, T],
        [T, T, T, T],
        [F, T, T, T],
        [T, F, T, T],
        [T, T, T, T],
    ]
)


def test_lost_and_reacquired_runs_by_hand() -> None:
    assert bench.lost_runs(IN_RANGE_A).tolist() == [F, T, T, F, T]
    assert bench.reacquired_runs(IN_RANGE_A).tolist() == [F, T, F, F, F]
    assert bench.lost_runs(IN_RANGE_B).tolist() == [F, F, T, T, F]
    assert bench.reacquired_runs(IN_RANGE_B).tolist() == [F, F, T, T, F]


def test_discordant_pairs_and_one_sided_mcnemar() -> None:
    a, b = bench.lost_runs(IN_RANGE_A), bench.lost_runs(IN_RANGE_B)
    assert bench.discordant(a, b) == (2, 1)  # runs 1 and 4 by a only, run 3 by b only
    # P(X >= 2), X ~ Binomial(3, 1/2) = (3 + 1) / 8.
    assert bench.mcnemar_more(a, b) == pytest.approx(0.5)
    # P(X >= 1), X ~ Binomial(3, 1/2) = 7 / 8.
    assert bench.mcnemar_more(b, a) == pytest.approx(7 / 8)
    five = np.array([T] * 5 + [F] * 5)
    assert bench.mcnemar_more(five, np.zeros(10, bool)) == pytest.approx(1 / 32)
    assert bench.mcnemar_more(five, five) == 1.0
    with pytest.raises(ValueError, match="one shape"):
        bench.discordant(five, five[:3])


def test_policy_rows_by_hand() -> None:
    seconds = np.arange(20, dtype=float).reshape(5, 4) * 1e-3
    rows = bench.policy_rows(
        {"greedy": IN_RANGE_A, "rvi": IN_RANGE_B, "rvi-kalman": np.ones((5, 4), bool)},
        {"greedy": seconds},
    )
    by = {r.policy: r for r in rows}
    g = by["greedy"]
    assert (g.lost, g.runs) == (3, 5)
    # Wilson interval of 3/5 at 95 %, from its closed form.
    z = stats.norm.ppf(0.975)
    centre = (0.6 + z**2 / 10) / (1 + z**2 / 5)
    half = z * math.sqrt(0.6 * 0.4 / 5 + z**2 / 100) / (1 + z**2 / 5)
    assert (g.lost_low, g.lost_high) == pytest.approx((centre - half, centre + half))
    # vs rvi: 2 lost by greedy only, 1 by rvi only: two-sided p = min(1, 2 P(X <= 1)) = 1.
    assert g.p_vs["rvi"] == pytest.approx(1.0)
    # vs rvi-kalman (never lost): 3 discordant pairs, p = 2 / 8.
    assert g.p_vs["rvi-kalman"] == pytest.approx(0.25)
    assert g.reacquired == pytest.approx(1 / 3)
    assert g.plan_median == pytest.approx(9.5e-3)
    assert g.plan_high == pytest.approx(np.percentile(np.arange(20), 90) * 1e-3)
    assert set(by["rvi"].p_vs) == {"rvi-kalman"}
    assert math.isnan(by["rvi-kalman"].reacquired) and math.isnan(by["rvi"].plan_median)
    text = bench.format_table("example", rows)
    assert "3/5" in text and "9.50 ms" in text


def _lost(*runs: list[bool]) -> np.ndarray:
    return np.array(runs, dtype=bool)


def test_totals_over_the_policies_every_scenario_has() -> None:
    rows_1 = bench.policy_rows({"rvi": IN_RANGE_A, "x": IN_RANGE_B})
    rows_2 = bench.policy_rows({"rvi": IN_RANGE_B})
    assert bench.totals({"s1": rows_1, "s2": rows_2}) == {"rvi": (5, 10)}
    assert "5/10" in bench.format_totals({"rvi": (5, 10)})


def test_target_checks() -> None:
    n = 20
    rvi = np.zeros(n, bool)
    rvi[:12] = True  # 12 lost
    kalman = np.zeros(n, bool)
    kalman[:2] = True
    good = np.zeros(n, bool)
    good[:3] = True  # 3 <= 12 / 4, and 1 run lost by it only: p = 1/2
    checks = bench.target_checks({"a": {"recommended": good, "rvi": rvi, "rvi-kalman": kalman}})
    assert [c.passed for c in checks] == [True, True]
    assert checks[0].line().startswith("PASS") and "3 runs" in checks[0].text
    bad = np.zeros(n, bool)
    bad[:8] = True  # 8 > 24 / 4 over the two scenarios; in "b" 6 lost by it only: p = 1/64
    checks = bench.target_checks(
        {
            "a": {"recommended": np.zeros(n, bool), "rvi": rvi, "rvi-kalman": kalman},
            "b": {"recommended": bad, "rvi": rvi, "rvi-kalman": kalman},
        }
    )
    assert [c.passed for c in checks] == [False, True, False]
    assert "p = 0.0156" in checks[2].text and checks[2].line().startswith("FAIL")
    assert bench.target_checks({"a": {"rvi": rvi, "rvi-kalman": kalman}}) == []


def test_default_scenarios_are_the_paper_family() -> None:
    names = [p.stem for p in bench.default_scenarios()]
    assert names[0] == "paper" and len(names) >= 5
    assert all(n.startswith("paper-") for n in names[1:])


@pytest.mark.slow
def test_tiny_run_through_the_script(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    small = builtin_scenario("small")  # it has greedy, rvi, rvi-kalman and recommended
    data = small.to_dict()
    path = tmp_path / "small.toml"
    scenario_from_dict(data).to_toml(path)
    assert bench.main([str(path), "--runs", "2", "--workers", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    ds = load_results(tmp_path / "small")
    lost = int(bench.lost_runs(ds["in_range"].sel(policy="rvi", target_index=0).values).sum())
    rvi_line = next(line for line in out.splitlines() if line.startswith("rvi "))
    assert rvi_line.split()[1] == f"{lost}/2"
    assert "all scenarios" in out and "target for 'recommended'" in out
    assert out.count("PASS") + out.count("FAIL") == 3  # total, one scenario, plan time


def test_select_candidate_takes_the_fewest_lost_then_the_fastest() -> None:
    """b loses 2 + 2, a and c 3 + 3: b whatever its time; between a and c the faster."""
    tables = {
        "paper": bench.policy_rows({"a": IN_RANGE_A, "b": IN_RANGE_B, "c": IN_RANGE_A}),
        "other": bench.policy_rows({"a": IN_RANGE_A, "b": IN_RANGE_B, "c": IN_RANGE_A}),
    }
    assert bench.select_candidate(tables, {"a": 0.010, "b": 0.025, "c": 0.012}) == "b"
    no_b = {k: [r for r in v if r.policy != "b"] for k, v in tables.items()}
    assert bench.select_candidate(no_b, {"a": 0.015, "c": 0.011}) == "c"
    assert bench.select_candidate(no_b, {"a": 0.010, "c": 0.011}) == "a"


def test_candidates_are_valid_policies_of_the_paper_scenario() -> None:
    data = builtin_scenario("paper").to_dict()
    data["policies"] = [dict(c) for c in bench.CANDIDATES]
    scenario = scenario_from_dict(data)
    assert set(scenario.policy_names) == {str(c["name"]) for c in bench.CANDIDATES}
