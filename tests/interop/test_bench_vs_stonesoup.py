"""benchmarks/bench_vs_stonesoup.py: its helpers by hand, its exact Stone Soup search
against infoacq's, and a smoke run through the script."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stonesoup")

from tests.helpers import load_benchmark

bench = load_benchmark("bench_vs_stonesoup")


def test_ratio_summary_and_regret_by_hand() -> None:
    assert bench.ratio_summary([0.5, 0.1, 0.2]) == (0.2, 0.1, 0.5)
    moves = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    costs = np.array([3.0, 1.5, 2.0])
    assert bench.regret(moves, costs, np.array([1.0, 0.0])) == 0.0
    assert bench.regret(moves, costs, np.array([0.0, 1.0])) == pytest.approx(0.5)


def test_problem_sets_are_seeded_and_the_held_back_set_differs() -> None:
    a, b = bench.problem_set(1, 3, True), bench.problem_set(1, 3, True)
    assert all(np.array_equal(p.mean, q.mean) for p, q in zip(a, b, strict=True))
    c = bench.problem_set(2, 3, True)
    assert not np.array_equal(a[0].mean, c[0].mean)
    assert (
        len(a[0].sensor.clouds) == 1 and len(bench.problem_set(1, 1, False)[0].sensor.clouds) == 0
    )


@pytest.mark.parametrize("fog", [False, True])
def test_the_exact_stone_soup_search_agrees_with_infoacq(fog: bool) -> None:
    """Two independent implementations of the same problem: Stone Soup's Kalman filter on
    deep-copied platforms, and infoacq's exhaustive search (and its per-first-move costs)."""
    problem = bench.problem_set(5, 1, fog)[0]
    position, cost, seconds = bench.stonesoup_exact(problem, 2)
    ours, report, our_seconds = bench.infoacq_choice(problem, "exhaustive", 2)
    assert seconds > 0 and our_seconds > 0
    assert report.plan.cost == pytest.approx(cost, rel=1e-9, abs=1e-9)
    moves, costs = bench.first_move_costs(problem, 2)
    assert costs.min() == pytest.approx(cost, rel=1e-9, abs=1e-9)
    assert bench.regret(moves, costs, position) == pytest.approx(0.0, abs=1e-9)
    assert bench.regret(moves, costs, ours) == pytest.approx(0.0, abs=1e-9)
    # Brute force at N = 1 maximises the same reward as greedy.
    assert bench.regret(
        *bench.first_move_costs(problem, 1), bench.stonesoup_brute_force(problem)[0]
    ) == (pytest.approx(0.0, abs=1e-9))


@pytest.mark.slow
def test_quick_run_through_the_script(capsys: pytest.CaptureFixture[str]) -> None:
    assert bench.main(["--quick"]) == 0
    out = capsys.readouterr().out
    assert "Stone Soup 1.9" in out
    for label in ("N=1 greedy vs BruteForce", "N=3 exhaustive", "MCTS-100", "held back"):
        assert label in out
    assert "position RMSE" in out and "target lost in" in out


def test_profile_splits_a_decision_and_names_the_planner() -> None:
    problems = bench.problem_set(3, 2, True)
    split = bench.decision_split(problems, horizon=3)
    assert list(split) == ["decision", "problem", "plan", "plan+certificate"]
    assert all(len(v) == 2 and min(v) > 0 for v in split.values())
    interleaved = bench.interleaved_split(problems, horizon=3)
    assert list(interleaved) == ["after MCTS-100", "repeated", "greedy N=1 after"]
    assert all(len(v) == 2 and min(v) > 0 for v in interleaved.values())
    text = bench.profile_decisions(problems, horizon=3)
    assert "N=3 decision, median over 2 problems" in text and "after MCTS-100" in text
    assert "rvi_search" in text and "choose_actions" in text


def test_the_stripped_down_search_gives_the_engines_plan_or_declines() -> None:
    """The floor measurement's search (the engine's compiled steps in a row) gives RVI's
    cost and first move bit for bit, or None where a layer needs the exact test (both
    happen on this set)."""
    outcomes = []
    for p in bench.problem_set(bench.SEED, 8, True):
        manager = bench.infoacq_manager(p, "rvi", 5, bench.RVI_OPTIONS, True)
        problem = manager.problem({bench.track_of(p)}, bench.START + bench.STEP)[0]
        got = bench.stripped_down_rvi(problem)
        outcomes.append(got is not None)
        if got is not None:
            ref = bench.plan(
                problem,
                "rvi",
                certify=False,
                execution=manager.execution,  # the compiled kernel, as the stripped-down search
                **bench.RVI_OPTIONS,
            )
            assert got == (ref.cost, int(ref.controls[0]))
    assert any(outcomes) and not all(outcomes)


def test_floor_lines_report_both_searches() -> None:
    text = bench.floor_lines(bench.problem_set(bench.HELD_BACK_SEED, 2, False), horizon=3)
    assert "N=3 stripped-down search vs the engine, 2 problems" in text
    assert "bit for bit   2" in text and "after MCTS-100" in text and "×" in text
    assert "with the certificate stripped down too" in text and "bit for bit on 2" in text
    assert "of which posing the problem" in text


def test_floor_lines_say_so_when_no_problem_can_be_timed(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(bench, "stripped_down_rvi", lambda problem: None)
    text = bench.floor_lines(bench.problem_set(bench.HELD_BACK_SEED, 2, False), horizon=3)
    assert text.endswith("every one needs the exact test, left out; nothing to time")


@pytest.mark.parametrize("fog", [False, True])
def test_the_stripped_down_certificate_is_the_root_certificate_bit_for_bit(fog: bool) -> None:
    for p in bench.problem_set(bench.HELD_BACK_SEED, 3, fog):
        manager = bench.infoacq_manager(p, "rvi", 4, bench.RVI_OPTIONS, True)
        problem = manager.problem({bench.track_of(p)}, bench.START + bench.STEP)[0]
        bound = bench.certificate(problem, execution=manager.execution).lower_bound
        assert np.isfinite(bound)
        assert bench.stripped_down_certificate(problem) == bound
