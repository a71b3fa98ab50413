"""Tests of ``infoacq verify`` (infoacq.theory.verify) and of the estimators behind it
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
from infoacq.sim.scenario import builtin_scenario, with_overrides
from infoacq.theory.estimators import (
    estimate_beta_d_star,
    estimate_beta_star,
    estimate_gamma_d_star,
    estimate_L_f,
    estimate_L_m,
    estimate_lambda_Q,
    input_optimal_leaf,
    thompson_distance,
)
from infoacq.theory.verify import (
    LEMMA_RTOL,
    format_table,
    map_property_violations,
    setup_from_scenario,
    verify,
    verify_scenario,
)

SEED = 20210919
SMALL = dict(samples=2, pairs=150, lemma_samples=60)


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
        robot=SpeedHeadingRobot(), x0=np.array([6.0, -3.0, 0.0, 0.0]),
        target=constant_velocity_target(1.0, 0.1), sensor=RangeSensor(max_range=12.0),
        Sigma0=np.eye(4), y0=np.array([0.0, 0.0, 1.0, 0.5]), horizon=3,
    )
    base.update(kw)
    return PlanningProblem(**base)


def test_lambda_Q_is_zero_for_the_unknown_input_filter_and_positive_for_kalman() -> None:
    p = _problem()
    assert estimate_lambda_Q(p, plan(p, "exhaustive")).value == 0.0
    pk = _problem(filter="kalman")
    assert estimate_lambda_Q(pk, plan(pk, "exhaustive")).value > 0.0


def test_beta_estimates_are_peak_eigenvalues() -> None:
    p = _problem()
    o = plan(p, "exhaustive")
    assert estimate_beta_star(o).value == max(np.linalg.eigvalsh(S)[-1] for S in o.covariances[1:])
    assert estimate_beta_d_star(o).value == max(
        np.linalg.eigvalsh(S)[-1] for S in o.input_covariances
    )


def test_input_optimal_leaf_equals_brute_force_over_control_sequences() -> None:
    rng = np.random.default_rng(SEED + 6)
    for _ in range(4):
        p = _problem(x0=np.r_[rng.uniform(-10, 10, 2), 0, 0], horizon=3)
        reps = p.representative_controls
        best = (math.inf, None)
        C = p.sensor.observation_matrix(p.x0, p.y0)  # constant for the range sensor
        for seq in itertools.product(reps, repeat=p.horizon):
            x, S, Sd = p.x0, p.Sigma0, None
            for k, u in enumerate(seq, start=1):
                x = p.robot.step(x)[u]
                S, Sd = p.covariance_map(S, C, p.sensor.noise_covariance(x, p.target_means[k]),
                                         k - 1)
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

    fake = SimpleNamespace(covariance_map=inverse_map, sensor=p.sensor, k0=0, x0=p.x0, y0=p.y0)
    worst = map_property_violations(fake, Sigmas, Rs, ks, rng, 100)  # type: ignore[arg-type]
    assert worst["rho monotone"] < -0.01 and worst["rho concave"] < -0.01


# --------------------------------------------------------------------------- verify


def test_verify_the_paper_scenario() -> None:
    report = verify_scenario(builtin_scenario("paper"), **SMALL, seed=3)
    names = report.names()
    for must in ("filter exists: rank(C G) = n_d", "Theorem 1 bound (state)",
                 "Theorem 2 bound (input)", "λ_Q", "β*", "γ^{d*}"):
        assert must in names
    for c in report.checks:
        if c.name.startswith(("filter", "Lemma", "certificate", "RVI gap")):
            assert c.status == "pass", c
    assert report["λ_Q"].value == 0.0
    assert math.isinf(report["Theorem 1 bound (state)"].value)
    assert report["Assumption 2: L_m (information continuity)"].status == "fail"
    assert report.exit_code == (1 if report.failures else 0) == 1
    text = format_table(report, plain=True)
    assert all(n in text for n in names) and "exit status 1" in text
    assert "Assumption 2" in format_table(report)


def test_verify_passes_without_clouds_and_range_limit_and_with_exact_rvi() -> None:
    sc = with_overrides(builtin_scenario("paper"), **{
        "clouds": [], "sensor.max_range": 1000.0, "planner.epsilon": 0.0, "planner.delta": 0.0,
    })
    report = verify_scenario(sc, **SMALL)
    assert report.exit_code == 0, format_table(report, plain=True)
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
            setup, target=LinearTarget(A, np.array([[0.0], [0.0], [0.0], [1.0]]), Q),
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
    assert code in (0, 1) and "certificate: lower bound <= J*" in out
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
    assert err[0].startswith("infoacq: error: the unknown input is not observable")
    assert not out_dir.exists()
