"""Tests of ``infoacq verify`` (the checks in infoacq.theory.checks, the scenario adapter in
infoacq.sim.verification, the command in infoacq.cli) and of the estimators behind it
(infoacq.theory.estimators), against closed forms and brute force."""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from infoacq.cli import main
from infoacq.models import (
    Disc,
    LinearTarget,
    RangeSensor,
    Regions,
    SpeedHeadingRobot,
    constant_velocity_target,
)
from infoacq.planning import PlanningProblem, plan
from infoacq.report import format_verify_table as format_table
from infoacq.sim.scenario import builtin_scenario, with_overrides
from infoacq.sim.verification import setup_from_scenario, verify_scenario
from infoacq.theory.checks import verify
from infoacq.theory.evidence import LEMMA_RTOL
from infoacq.theory.filter_checks import map_property_violations
from infoacq.theory.lipschitz import estimate_L_f, estimate_L_m, thompson_distance
from infoacq.theory.optimal_trajectory import (
    estimate_beta_d_star,
    estimate_beta_star,
    estimate_gamma_d_star,
    estimate_lambda_Q,
    input_optimal_leaf,
)
from tests.helpers import one_target_problem

SEED = 20210919
SMALL = dict(samples=2, pairs=150, lemma_samples=100)
NO_JUMPS = {  # every assumption holds: no clouds, no range limit, exact RVI
    "clouds": [],
    "sensor.max_range": 1000.0,
    "planner.epsilon": 0.0,
    "planner.delta": 0.0,
}


# --------------------------------------------------------------------------- test models


@dataclass(frozen=True, eq=False)
class LinearRobot:
    """``x' = A x + B u`` with a finite control set; metric on the first ``q`` coordinates
    (all by default). ``L_f = ‖A‖₂`` for the full metric."""

    A: np.ndarray
    B: np.ndarray
    U: np.ndarray
    q: int | None = None

    @property
    def controls(self) -> np.ndarray:
        return self.U

    @property
    def state_dim(self) -> int:
        return int(self.A.shape[0])

    @property
    def control_representatives(self) -> np.ndarray:
        return np.arange(self.U.shape[0])

    def step(self, x: Any) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        return (x @ self.A.T)[..., None, :] + self.U @ self.B.T

    def metric_coordinates(self, x: Any) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        return x if self.q is None else x[..., : self.q]

    def distance(self, x1: Any, x2: Any) -> np.ndarray:
        d = self.metric_coordinates(x1) - self.metric_coordinates(x2)
        return np.sqrt(np.sum(d**2, axis=-1))

    def position(self, x: Any) -> np.ndarray:
        return np.asarray(x, dtype=np.float64)[..., :2]


def _linear_robot(rng: np.random.Generator, q: int | None = None) -> LinearRobot:
    A = rng.standard_normal((4, 4)) * rng.uniform(0.2, 1.5)
    if q == 2:  # positions driven by positions only: L_f = ‖A[:2, :2]‖₂ under the metric
        A[:2, 2:] = 0.0
    return LinearRobot(A, np.eye(4)[:, :2], rng.standard_normal((3, 2)), q)


BOX = np.array([[-5.0, -5.0, -1.0, -1.0], [5.0, 5.0, 1.0, 1.0]])


# --------------------------------------------------------------------------- L_f


def test_L_f_of_a_linear_robot_is_its_spectral_norm() -> None:
    rng = np.random.default_rng(SEED)
    for _ in range(5):
        robot = _linear_robot(rng)
        true = float(np.linalg.norm(robot.A, 2))
        est = estimate_L_f(robot, BOX, rng=rng, pairs=300)
        assert est.finite
        # a sampled supremum: never above the true constant, within 1% of it
        assert 0.99 * true <= est.value <= true * (1 + 1e-9)


def test_L_f_under_the_position_metric() -> None:
    rng = np.random.default_rng(SEED + 1)
    robot = _linear_robot(rng, q=2)
    true = float(np.linalg.norm(robot.A[:2, :2], 2))
    est = estimate_L_f(robot, BOX, rng=rng, pairs=300)
    assert 0.99 * true <= est.value <= true * (1 + 1e-9)
    # positions fed by velocities, which the position metric ignores: unbounded
    coupled = dataclasses.replace(robot, A=robot.A + np.eye(4, k=2))
    est = estimate_L_f(coupled, BOX, rng=rng, pairs=100)
    assert math.isinf(est.value) and "ignores" in est.evidence


def test_L_f_of_the_paper_robot_is_one_without_clouds_and_inf_with_a_cloud() -> None:
    rng = np.random.default_rng(SEED + 2)
    est = estimate_L_f(SpeedHeadingRobot(), BOX, rng=rng, pairs=200)
    assert est.value == pytest.approx(1.0, abs=1e-9)
    cloudy = SpeedHeadingRobot(slow_regions=Regions((Disc(np.zeros(2), 2.0),)))
    est = estimate_L_f(cloudy, BOX, rng=rng, pairs=200)
    assert math.isinf(est.value) and "discontinuous" in est.evidence
    # the jump is on the cloud's edge
    assert est.location is not None
    assert abs(np.linalg.norm(est.location[:2]) - 2.0) < 1e-6


# --------------------------------------------------------------------------- L_m


@pytest.mark.slow
def test_L_m_of_a_linear_range_sensor_has_its_closed_form() -> None:
    """``R = (r0 + s d) I``: ``L_m = s / (r0 + s d_min)`` with ``d_min`` the least robot-target
    distance over the region (0 when the target is inside)."""
    rng = np.random.default_rng(SEED + 3)
    robot = SpeedHeadingRobot()
    for C in (np.eye(4), np.eye(4)[:2]):  # H singular when only positions are measured
        for target_xy, d_min in (((0.0, 0.0), 0.0), ((9.0, 0.0), 4.0)):
            r0, s = float(rng.uniform(0.05, 1.0)), float(rng.uniform(0.01, 0.5))
            sensor = RangeSensor(r0=r0, r_slope=s, max_range=1e3, observation=C)
            y = np.array([*target_xy, 0.0, 0.0])
            est = estimate_L_m(robot, sensor, BOX, y[None], rng=rng, pairs=400)
            true = s / (r0 + s * d_min)
            assert 0.99 * true <= est.value <= true * (1 + 1e-9), (est, true)


def test_L_m_is_inf_at_the_range_limit_and_at_cloud_edges() -> None:
    rng = np.random.default_rng(SEED + 4)
    robot = SpeedHeadingRobot()
    y = np.zeros((1, 4))
    est = estimate_L_m(robot, RangeSensor(max_range=4.0), BOX, y, rng=rng, pairs=200)
    assert math.isinf(est.value) and "range limit" in est.evidence
    cloudy = RangeSensor(max_range=1e3, clouds=Regions((Disc(np.array([1.0, 1.0]), 1.5),)))
    est = estimate_L_m(robot, cloudy, BOX, y, rng=rng, pairs=200)
    assert math.isinf(est.value) and "cloud edge" in est.evidence


def test_thompson_distance_is_a_metric_on_random_matrices() -> None:
    rng = np.random.default_rng(SEED + 5)
    B = rng.standard_normal((300, 3, 3, 3))
    M = B @ np.swapaxes(B, -1, -2) + 0.05 * np.eye(3)
    a, b, c = M[:, 0], M[:, 1], M[:, 2]
    dab, dbc, dac = thompson_distance(a, b), thompson_distance(b, c), thompson_distance(a, c)
    assert np.all(dac <= dab + dbc + 1e-9)
    np.testing.assert_allclose(dab, thompson_distance(b, a), rtol=1e-9)
    np.testing.assert_allclose(thompson_distance(a, 3.0 * a), math.log(3.0), rtol=1e-9)


# --------------------------------------------------------------------------- trajectory constants


def _problem(**kw: Any) -> PlanningProblem:
    base: dict[str, Any] = dict(
        robot=SpeedHeadingRobot(),
        x0=np.array([6.0, -3.0, 0.0, 0.0]),
        target=constant_velocity_target(1.0, 0.1),
        sensor=RangeSensor(max_range=12.0),
        Sigma0=np.eye(4),
        y0=np.array([0.0, 0.0, 1.0, 0.5]),
        horizon=3,
    )
    base.update(kw)
    return one_target_problem(**base)


def test_lambda_Q_is_zero_for_the_unknown_input_filter_and_positive_for_kalman() -> None:
    p = _problem()
    assert estimate_lambda_Q(p, plan(p, "exhaustive")).value == 0.0
    pk = _problem(filter="kalman")
    assert estimate_lambda_Q(pk, plan(pk, "exhaustive")).value > 0.0


def test_beta_estimates_are_peak_eigenvalues() -> None:
    p = _problem()
    o = plan(p, "exhaustive")
    assert estimate_beta_star(o).value == max(
        np.linalg.eigvalsh(S)[-1] for S in o.covariances[1:, 0]
    )
    assert estimate_beta_d_star(o).value == max(
        np.linalg.eigvalsh(S)[-1] for S in o.input_covariances[:, 0]
    )


@pytest.mark.slow
def test_input_optimal_leaf_equals_brute_force_over_control_sequences() -> None:
    rng = np.random.default_rng(SEED + 6)
    for _ in range(4):
        p = _problem(x0=np.r_[rng.uniform(-10, 10, 2), 0, 0], horizon=3)
        reps = p.representative_controls
        best = (math.inf, None)
        C = p.sensor.observation_matrix(p.x0, p.targets[0].y0)  # constant for the range sensor
        for seq in itertools.product(reps, repeat=p.horizon):
            x, S, Sd = p.x0, p.targets[0].Sigma0, None
            for k, u in enumerate(seq, start=1):
                x = p.robot.step(x)[u]
                S, Sd = p.target_blocks[0].covariance_map(
                    S, C, p.sensor.noise_covariance(x, p.target_means[0][k]), k - 1
                )
            J = float(np.linalg.slogdet(Sd)[1])
            if best[0] > J:
                best = (J, x)
        xd, Jd = input_optimal_leaf(p)
        assert Jd == pytest.approx(best[0], abs=1e-10)
        o = plan(p, "exhaustive")
        g = estimate_gamma_d_star(p, o, 0.5)
        d = float(p.robot.distance(o.states[-1], xd))
        assert g.value == pytest.approx(1.0 / (1.0 + 0.5 * d))


# --------------------------------------------------------------------------- lemma checks


def test_lemma_checks_pass_for_the_filter_maps_and_fail_for_an_order_reversing_map() -> None:
    rng = np.random.default_rng(SEED + 7)
    p = _problem()
    B = rng.standard_normal((50, 4, 4))
    Sigmas = B @ np.swapaxes(B, -1, -2) + 0.01 * np.eye(4)
    Rs = np.array([np.eye(4) * r for r in rng.uniform(0.05, 5.0, 30)])
    ks = np.ones(30, dtype=int)
    for flt in ("uif", "kalman"):
        q = _problem(filter=flt)
        worst = map_property_violations(q, Sigmas, Rs, ks, rng, 300)
        names = ("rho monotone", "rho concave") if flt == "kalman" else tuple(worst)
        assert all(worst[k] >= -LEMMA_RTOL for k in names), worst

    def inverse_map(S: Any, C: Any, R: Any, k: int = 0) -> tuple[np.ndarray, np.ndarray]:
        inv = np.linalg.inv(S)
        return inv, inv[..., :2, :2]

    part = SimpleNamespace(covariance_map=inverse_map, target=p.targets[0])
    fake = SimpleNamespace(target_blocks=(part,), sensor=p.sensor, k0=0, x0=p.x0)
    worst = map_property_violations(fake, Sigmas, Rs, ks, rng, 100)  # type: ignore[arg-type]
    assert worst["rho monotone"] < -0.01 and worst["rho concave"] < -0.01


# --------------------------------------------------------------------------- verify


@pytest.mark.slow
def test_verify_the_paper_scenario() -> None:
    report = verify_scenario(builtin_scenario("paper"), **SMALL, seed=3)
    names = report.names()
    for must in (
        "filter exists: rank(C G) = n_d",
        "Theorem 1 bound (state)",
        "Theorem 2 bound (input)",
        "λ_Q",
        "β*",
        "γ^{d*}",
    ):
        assert must in names
    for c in report.checks:
        if c.name.startswith(("filter", "Lemma", "certificate", "RVI gap")):
            assert c.status == "pass", c
    assert report["λ_Q"].value == 0.0
    assert math.isinf(report["Theorem 1 bound (state)"].value)
    assert report["Assumption 2: L_m (information continuity)"].status == "fail"
    assert report.exit_code == (1 if report.failures else 0) == 1
    text = format_table(report)
    assert all(n in text for n in names) and "exit status 1" in text


@pytest.mark.slow
def test_verify_passes_without_clouds_and_range_limit_and_with_exact_rvi() -> None:
    sc = with_overrides(builtin_scenario("paper"), **NO_JUMPS)
    report = verify_scenario(sc)  # the default settings decide every sampled check
    assert report.exit_code == 0, format_table(report)
    assert not report.inconclusive
    assert report["Assumption 1: L_f (motion Lipschitz)"].value == pytest.approx(1.0)
    # R = (r0 + s d) I, target in the region: L_m = s / r0
    assert report["Assumption 2: L_m (information continuity)"].value == pytest.approx(
        sc.sensor.r_slope / sc.sensor.r0, rel=0.02
    )
    assert report["Theorem 1 bound (state)"].value == 0.0
    assert report["RVI gap: 0 <= J(RVI) − J* <= Theorem 1"].value == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("blind", ["one coordinate", "input direction"])
def test_verify_fails_clearly_when_the_sensor_cannot_see_the_unknown_input(blind: str) -> None:
    setup = setup_from_scenario(builtin_scenario("paper"), samples=1)
    if blind == "one coordinate":  # C measures p1 only: C G = [τ²/2, 0] has rank 1 < 2
        setup = dataclasses.replace(
            setup, sensor=RangeSensor(observation=np.array([[1.0, 0.0, 0.0, 0.0]]))
        )
    else:  # the input pushes velocity 2 only and C = [I 0] measures positions: C G = 0
        A, _, Q = setup.target.matrices()
        setup = dataclasses.replace(
            setup,
            target=LinearTarget(A, np.array([[0.0], [0.0], [0.0], [1.0]]), Q),
            sensor=RangeSensor(observation=np.eye(4)[:2]),
        )
    report = verify(setup, pairs=50, lemma_samples=20)
    first = report.checks[0]
    assert first.status == "fail" and "cannot see the unknown-input direction" in first.evidence
    assert report.exit_code == 1
    assert report.checks[-1].evidence.startswith("not run")


def test_cli_verify_prints_the_table_and_returns_the_exit_code(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code = main(["verify", "paper", "--samples", "1", "--pairs", "60", "--plain"])
    out = capsys.readouterr().out
    assert code in (0, 1, 3) and "certificate: lower bound <= J*" in out
    assert f"exit status {code}" in out
    assert main(["verify", "paper", "--samples", "0"]) == 2
    assert "samples" in capsys.readouterr().err


BLIND_TOML = """
[sensor]
# C measures the x position and the x velocity only: C G = [[1/2, 0], [1, 0]] has rank 1.
observation = [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]]
"""


def test_verify_cli_fails_on_a_scenario_file_with_a_blind_sensor(
    tmp_path: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    """A scenario file whose sensor cannot see the unknown input: verify exits 1 and says
    why; run and plan refuse it with one line and exit 2, writing nothing."""
    from importlib import resources

    path = tmp_path / "blind.toml"
    small = (resources.files("infoacq") / "scenarios" / "small.toml").read_text()
    path.write_text(small.replace("[sensor]", BLIND_TOML.strip(), 1))
    assert main(["verify", str(path), "--samples", "2"]) == 1
    out = capsys.readouterr().out
    assert "rank(C G)" in out and "no unbiased unknown-input filter exists" in out
    out_dir = tmp_path / "study"
    assert main(["run", str(path), "--out", str(out_dir), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith(
        "infoacq: error: policy 'greedy' (filter 'uif'): the unknown input is not observable"
    )
    assert not out_dir.exists()


# --------------------------------------------------------------------------- certificate once


@pytest.mark.parametrize("cost", ["state", "state+input"])
@pytest.mark.slow
def test_verify_computes_each_certificate_once_and_reports_the_independent_bound(
    cost: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """One certificate per planning problem (``samples`` problems for the state cost, twice
    as many when the scenario's cost differs from the reduced problem's), and the reported
    gap is the exhaustive optimum minus the bound computed independently."""
    from infoacq.planning import certification

    setup = dataclasses.replace(
        setup_from_scenario(builtin_scenario("paper"), samples=2), cost=cost
    )
    expected_gaps = [
        plan(setup.problem(i), "exhaustive", certify=False).cost
        - certification.optimal_cost_lower_bound(setup.problem(i), 1)
        for i in range(2)
    ]
    calls: list[int] = []
    real = certification.certificate

    def counting(problem: PlanningProblem, depth: int = 0, **limits: Any) -> Any:
        calls.append(depth)
        return real(problem, depth, **limits)

    monkeypatch.setattr(certification, "certificate", counting)
    report = verify(setup, pairs=50, lemma_samples=20, depth=1)
    assert calls == [1] * (2 if cost == "state" else 4)
    check = report[f"certificate: lower bound <= J* ({cost})"]
    assert check.status == "pass"
    assert check.value == pytest.approx(float(np.median(expected_gaps)), abs=1e-12)


# --------------------------------------------------------------------------- output


def _report(statuses: tuple[str, ...]) -> Any:
    from infoacq.theory.evidence import Check, VerifyReport

    values = (1.5, math.inf, math.nan, -math.inf)
    checks = tuple(
        Check(f"check {i}", s, values[i % 4], f"evidence {i}")  # type: ignore[arg-type]
        for i, s in enumerate(statuses)
    )
    return VerifyReport("demo", checks, 0.25)


def test_format_value_and_the_plain_table() -> None:
    from infoacq.report import format_value

    assert [format_value(v) for v in (1.23456, math.inf, -math.inf, math.nan)] == [
        "1.235",
        "+inf",
        "-inf",
        "—",
    ]
    ok = _report(("pass", "info"))
    lines = format_table(ok).splitlines()
    assert lines[0].split() == ["check", "status", "value", "evidence"]
    assert lines[1].split() == ["check", "0", "pass", "1.5", "evidence", "0"]
    assert lines[2].split() == ["check", "1", "info", "+inf", "evidence", "1"]
    assert lines[-1] == "demo: all checks hold (0.2 s); exit status 0"
    bad = _report(("pass", "fail", "fail"))
    assert bad.exit_code == 1 and bad.verdict == (
        "demo: 2 check(s) failed: check 1; check 2 (0.2 s); exit status 1"
    )


def test_cli_renders_the_report_with_rich_and_the_same_cells() -> None:
    from infoacq.cli.verify import _verify_table

    report = _report(("pass", "fail", "info"))
    text = _verify_table(report, width=100)
    assert "infoacq verify: demo" in text
    for c in report.checks:
        assert c.name in text and c.status in text and c.evidence in text
    assert "+inf" in text and "—" in text
    assert text.endswith(report.verdict)


# --------------------------------------------------------------------------- inconclusive


def test_sampled_status_a_counterexample_is_conclusive_whatever_the_sample_size() -> None:
    from infoacq.theory.evidence import sampled_status

    assert sampled_status(True, 1, 10**6) == "fail"
    assert sampled_status(True, 10**6, 1) == "fail"
    assert sampled_status(False, 9, 10) == "inconclusive"
    assert sampled_status(False, 10, 10) == "pass"


def test_exit_code_and_verdict_of_inconclusive_reports() -> None:
    from infoacq.theory.evidence import Check, VerifyReport

    unsure = Check("L", "inconclusive", 1.0, "e", used=5, needed=70, setting="lemma_samples")
    assert unsure.remedy == "raise --lemma-samples to at least 70"
    assert Check("p", "pass", 1.0, "e", used=80, needed=70, setting="pairs").remedy == ""
    hold = VerifyReport("demo", (Check("a", "pass", 0.0, "e"), Check("b", "info", 0.0, "e")), 0.0)
    assert hold.exit_code == 0
    report = VerifyReport("demo", (Check("a", "pass", 0.0, "e"), unsure), 0.0)
    assert report.exit_code == 3 and report.inconclusive == (unsure,)
    assert report.verdict == (
        "demo: 1 check(s) inconclusive at these settings: L (raise --lemma-samples to at least"
        " 70) (0.0 s); exit status 3"
    )
    both = VerifyReport("demo", (Check("f", "fail", 0.0, "e"), unsure), 0.0)
    assert both.exit_code == 1 and "1 check(s) failed: f; 1 check(s) inconclusive" in both.verdict
    rows = format_table(report).splitlines()
    assert rows[2].split()[:2] == ["L", "inconclusive"]


def _least_n(ok: Any) -> int:
    n = 1
    while not ok(n):
        n += 1
    return n


def test_lemma_minimum_draws_every_pooled_covariance_with_95_percent() -> None:
    from infoacq.theory.evidence import MISS_PROBABILITY, lemma_samples_needed

    assert lemma_samples_needed(1) == 1
    for P in (2, 7, 49):
        n = lemma_samples_needed(P)
        assert n == _least_n(lambda m, P=P: P * (1 - 1 / P) ** m <= MISS_PROBABILITY)
    # empirically: with P = 7 and n draws, every covariance is drawn in >= 95% of trials
    rng = np.random.default_rng(SEED)
    n = lemma_samples_needed(7)
    draws = rng.integers(0, 7, size=(4000, n))
    covered = np.mean([len(np.unique(d)) == 7 for d in draws])
    assert covered >= 1 - MISS_PROBABILITY - 0.01


def test_lipschitz_minimum_crosses_a_step_sized_jump_with_95_percent() -> None:
    """Independent Monte Carlo of the estimators' own sampling rule: the fraction of segments
    that cross the circle of diameter one robot step (h = 1: speed 1, τ = 1) at the centre of
    the region; ``lipschitz_pairs_needed`` pairs miss it with probability <= 5%, and half
    of them would not suffice (the minimum is not wildly conservative)."""
    from infoacq.theory.evidence import MISS_PROBABILITY, lipschitz_pairs_needed
    from infoacq.theory.lipschitz import _sample_pairs

    robot = SpeedHeadingRobot()
    rng = np.random.default_rng(SEED)
    states = rng.uniform(BOX[0], BOX[1], size=(500, 4))
    states = np.vstack([states, BOX])
    n = lipschitz_pairs_needed(robot, states)
    a, b = _sample_pairs(states.min(axis=0), states.max(axis=0), 400_000, rng)
    p, q = a[:, :2], b[:, :2]  # position metric
    r = 0.5
    t = np.clip(
        np.sum(-p * (q - p), axis=1) / np.maximum(np.sum((q - p) ** 2, axis=1), 1e-300), 0.0, 1.0
    )
    closest = np.linalg.norm(p + t[:, None] * (q - p), axis=1)
    far = np.maximum(np.linalg.norm(p, axis=1), np.linalg.norm(q, axis=1))
    hit = float(np.mean((closest <= r) & (far >= r)))
    assert (1 - hit) ** n <= MISS_PROBABILITY
    assert (1 - hit) ** (n // 2) > MISS_PROBABILITY
    # a robot that cannot move has a point region: one pair decides
    still = SpeedHeadingRobot(speeds=(0.0,))
    assert lipschitz_pairs_needed(still, states) == 1


def _stdout_rows(out: str) -> dict[str, str]:
    return {line.split("  ")[0]: line for line in out.splitlines() if "  " in line}


@pytest.mark.slow
def test_cli_verify_paper_tiny_settings_are_inconclusive_and_defaults_fail(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from infoacq.theory.applicability import reachable_region
    from infoacq.theory.evidence import lemma_samples_needed, lipschitz_pairs_needed

    args = ["verify", "paper", "--samples", "1", "--pairs", "1", "--lemma-samples", "5"]
    assert main([*args, "--plain"]) == 3
    out = capsys.readouterr().out
    setup = setup_from_scenario(builtin_scenario("paper"), samples=1)
    pairs = lipschitz_pairs_needed(setup.robot, reachable_region(setup)[0])
    lemma = lemma_samples_needed(1 + setup.horizon + 1)  # the prior and the optimal plan's
    rows = _stdout_rows(out)
    for name in (
        "Assumption 1: L_f (motion Lipschitz)",
        "Assumption 2: L_m (information continuity)",
    ):
        assert rows[name].split()[len(name.split())] == "inconclusive"
        assert f"raise --pairs to at least {pairs}" in rows[name]
    lemma_rows = [row for name, row in rows.items() if name.startswith("Lemma")]
    assert len(lemma_rows) == 4
    assert all(f"raise --lemma-samples to at least {lemma}" in row for row in lemma_rows)
    assert out.rstrip().endswith("exit status 3")
    assert "6 check(s) inconclusive at these settings" in out
    assert "failed" not in out.splitlines()[-1]
    # the rich table shows the same rows and the same exit status
    assert main(args) == 3
    rich_out = capsys.readouterr().out
    assert "inconclusive" in rich_out and rich_out.rstrip().endswith("exit status 3")
    # the defaults find the jumps: a counterexample is conclusive
    assert main(["verify", "paper", "--plain"]) == 1
    out = capsys.readouterr().out
    assert "inconclusive" not in out
    assert out.rstrip().endswith("exit status 1")


@pytest.mark.slow
def test_cli_verify_exits_0_where_every_assumption_holds(
    tmp_path: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "no_jumps.toml"
    with_overrides(builtin_scenario("paper"), **NO_JUMPS).to_toml(path)
    assert main(["verify", str(path), "--plain"]) == 0
    out = capsys.readouterr().out
    assert "inconclusive" not in out
    assert "all checks hold" in out and out.rstrip().endswith("exit status 0")
    # too few pairs for this region: inconclusive, with the minimum to reach
    assert main(["verify", str(path), "--plain", "--pairs", "10"]) == 3
    assert "raise --pairs to at least" in capsys.readouterr().out


def test_cli_verify_help_documents_the_exit_statuses(capsys: pytest.CaptureFixture[str]) -> None:
    main(["verify", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for phrase in (
        "exit 0 all checks hold",
        "1 a check fails",
        "3 none fails but some are inconclusive",
        "2 a usage or configuration error",
        "--lemma-samples",
    ):
        assert phrase in text


def test_gamma_d_star_at_apart_states_is_the_lipschitz_formula(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """γ^{d*} = (1 + L_m d(x*_N, x^{d*}_N))⁻¹ when the two states differ and L_m is finite;
    0 with L_m = inf; 1 when they coincide whatever L_m (Theorem 2). The shipped problems'
    leaves coincide, so the input-optimal leaf is moved here."""
    from infoacq.theory import optimal_trajectory

    p = _problem()
    o = plan(p, "exhaustive")
    apart = o.states[-1] + np.array([3.0, -4.0, 0.0, 0.0])  # 5 m away
    monkeypatch.setattr(optimal_trajectory, "input_optimal_leaf", lambda _p: (apart, -1.0))
    d = float(p.robot.distance(o.states[-1], apart))
    assert d > 0.0
    assert estimate_gamma_d_star(p, o, 0.5).value == pytest.approx(1.0 / (1.0 + 0.5 * d))
    assert estimate_gamma_d_star(p, o, math.inf).value == 0.0
    monkeypatch.setattr(
        optimal_trajectory, "input_optimal_leaf", lambda _p: (o.states[-1].copy(), -1.0)
    )
    assert estimate_gamma_d_star(p, o, math.inf).value == 1.0
