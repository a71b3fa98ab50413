"""Studies with several targets (``[[targets]]``): draws, filters, plans, results, metrics.

References: the one-target scenario's own draws (a further target must not change them), the
models' formulas recomputed here (measurements, detections), a planning problem built by hand
from the recorded beliefs, the filters' validated ``step`` replayed over the recorded
readings, and the one-target metrics of each target's slice of the dataset.
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from infoacq.errors import ConfigError
from infoacq.planning import PlanningProblem, TrackedTarget, exhaustive
from infoacq.report import format_table
from infoacq.sim.dataset import TARGET_DIM
from infoacq.sim.episode import EpisodeResult, run_episode
from infoacq.sim.metrics import compute_metrics, fold_targets
from infoacq.sim.scenario import Scenario, scenario_from_dict
from infoacq.sim.study import run_study
from infoacq.sim.summary import summary_table
from infoacq.sim.world import build_world, initial_problem, target_streams

BASE = """
name = "two"
[target]
y0 = [0.0, 0.0, 1.0, 0.0]
[inputs]
steps = [2]
accelerations = [[0.0, 1.0]]
[robot]
start = { around_target = true, min_distance = 3.0, max_distance = 6.0 }
[sensor]
max_range = 9.0
[planner]
horizon = 2
[[policies]]
name = "exhaustive"
method = "exhaustive"
[[policies]]
name = "rvi-kalman"
method = "rvi"
filter = "kalman"
[study]
runs = 3
steps = 6
seed = 3
"""

FURTHER = """
[[targets]]
q = 0.05
y0 = [4.0, 6.0, 0.0, -0.5]
Sigma0 = 2.0
weight = 2.0
inputs = { steps = [3], accelerations = [[1.0, 0.0]] }
"""


def _scenario(text: str) -> Scenario:
    return scenario_from_dict(tomllib.loads(text))


@pytest.fixture(scope="module")
def one() -> Scenario:
    return _scenario(BASE)


@pytest.fixture(scope="module")
def two() -> Scenario:
    return _scenario(BASE + FURTHER)


@pytest.fixture(scope="module")
def episode(two: Scenario) -> EpisodeResult:
    return run_episode(two, "exhaustive", 1)


def test_a_further_target_leaves_the_first_targets_draws_unchanged(
    one: Scenario, two: Scenario
) -> None:
    a, b = build_world(one).draw(1), build_world(two).draw(1)
    np.testing.assert_array_equal(a.start, b.start)
    for name in ("target", "inputs", "noise", "estimate0", "Sigma0"):
        np.testing.assert_array_equal(getattr(a.targets[0], name), getattr(b.targets[0], name))
    assert len(b.targets) == 2 and len(a.targets) == 1
    other = b.targets[1]
    streams = target_streams(two.study.seed, 1, 1)
    np.testing.assert_array_equal(other.noise, streams.measurement.standard_normal((6, 4)))
    np.testing.assert_array_equal(other.target[0], [4.0, 6.0, 0.0, -0.5])
    expected_inputs = np.zeros((6, 2))
    expected_inputs[3] = [1.0, 0.0]
    np.testing.assert_array_equal(other.inputs, expected_inputs)
    np.testing.assert_array_equal(other.Sigma0, 2.0 * np.eye(4))


def test_episode_arrays_carry_a_target_axis(episode: EpisodeResult) -> None:
    T, M = 6, 2
    assert episode.target.shape == (T + 1, M, 4)
    assert episode.estimate.shape == (T + 1, M, 4)
    assert episode.Sigma.shape == (T + 1, M, 4, 4)
    assert episode.input_true.shape == (T, M, 2)
    assert episode.logdet.shape == (T + 1, M)
    assert episode.in_range.shape == (T, M)
    assert episode.measurements.shape == (T, M, 4)
    assert episode.planned_cost.shape == (T,)
    assert episode.steps == T


def test_each_target_is_measured_at_its_own_truth(two: Scenario, episode: EpisodeResult) -> None:
    world = build_world(two)
    draw = world.draw(1)
    sensor = world.sensor
    noises = [d.noise for d in draw.targets]
    for k in range(episode.steps):
        x = episode.robot[k + 1]
        for t in range(2):
            y = episode.target[k + 1, t]
            R = sensor.noise_covariance(x, y)
            z = sensor.measurement(x, y) + np.linalg.cholesky(R) @ noises[t][k]
            np.testing.assert_allclose(episode.measurements[k, t], z, rtol=0, atol=1e-12)
            assert episode.in_range[k, t] == bool(sensor.detects(x, y))


def test_each_targets_filter_replays_with_its_own_model(
    two: Scenario, episode: EpisodeResult
) -> None:
    world = build_world(two)
    sensor = world.sensor
    for t, target in enumerate(world.targets):
        flt = world.setup("exhaustive").estimators[t]
        y, S = episode.estimate[0, t], episode.Sigma[0, t]
        for k in range(episode.steps):
            x = episode.robot[k + 1]
            A, _, _ = target.matrices(k)
            pred = A @ y
            if episode.in_range[k, t]:
                R = sensor.noise_covariance(x, sensor.detected_state(x, pred))
                z = episode.measurements[k, t]
            else:
                R = sensor.miss_covariance(x)
                z = sensor.measurement(x, pred)
            C = sensor.observation_matrix(x, pred)
            out = flt.step(y, S, sensor.linearized_measurement(x, pred, z), C, R, k)
            y, S = out.state, out.covariance
            np.testing.assert_allclose(episode.estimate[k + 1, t], y, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(episode.Sigma[k + 1, t], S, rtol=1e-12, atol=1e-12)


def test_every_plan_is_the_several_target_problem_of_the_beliefs(
    two: Scenario, episode: EpisodeResult
) -> None:
    world = build_world(two)
    robot, sensor = world.robot, world.sensor
    models = world.targets
    for k in range(episode.steps):
        problem = PlanningProblem(
            robot=robot,
            x0=episode.robot[k],
            sensor=sensor,
            targets=[
                TrackedTarget(models[0], episode.estimate[k, 0], episode.Sigma[k, 0]),
                *[
                    TrackedTarget(
                        models[1], episode.estimate[k, 1], episode.Sigma[k, 1], weight=2.0
                    )
                ],
            ],
            horizon=2,
            k0=k,
        )
        assert episode.planned_cost[k] == pytest.approx(exhaustive(problem).cost, abs=1e-9)


def test_initial_problem_poses_every_target(two: Scenario, episode: EpisodeResult) -> None:
    p = initial_problem(two, "exhaustive", 1)
    assert p.target_count == 2 and p.blocks == 2
    np.testing.assert_array_equal(p.targets[0].y0, episode.estimate[0, 0])
    np.testing.assert_array_equal(p.targets[1].y0, episode.estimate[0, 1])
    assert p.targets[1].weight == 2.0 and p.targets[0].weight == 1.0


def test_study_results_metrics_and_report(two: Scenario, tmp_path: Path) -> None:
    result = run_study(two, tmp_path / "out", workers=1)
    ds = result.dataset
    assert ds.sizes[TARGET_DIM] == 2
    assert ds["target"].dims == ("run", "policy", "step", TARGET_DIM, "target_state")
    assert ds["planned_cost"].dims == ("run", "policy", "stage")
    m = compute_metrics(ds)
    assert m.targets == 2 and m.runs == 6 and len(m.per_target) == 2
    for t, mt in enumerate(m.per_target):
        alone = compute_metrics(ds.isel({TARGET_DIM: [t]}))  # a study of target t alone
        assert alone.targets == 1 and alone.per_target == () and alone.runs == 3
        np.testing.assert_array_equal(mt.runs_lost, alone.runs_lost)
        np.testing.assert_array_equal(mt.position_rmse, alone.position_rmse)
    lost = sum(mt.runs_lost for mt in m.per_target)
    np.testing.assert_array_equal(m.runs_lost, lost)
    np.testing.assert_allclose(m.targets_kept, 1.0 - lost / 6)
    folded = fold_targets(ds)
    np.testing.assert_array_equal(
        folded["target"].values[3], ds["target"].isel(run=1, target_index=1).values
    )
    np.testing.assert_array_equal(folded["robot"].values[3], ds["robot"].isel(run=1).values)
    rows = summary_table(m)
    assert rows[0]["targets"] == 2 and rows[0]["runs"] == 6
    assert rows[0]["target2_runs_lost"] == int(m.per_target[1].runs_lost[0])
    text = " ".join(format_table(rows).split())
    assert "targets kept" in text and "6 tracks (3 runs × 2 targets" in text
    assert result.summary["claims"] == []


@pytest.mark.slow
def test_trajectory_figure_draws_every_target(two: Scenario, tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from infoacq.plots import plot_trajectory

    ds = run_study(two, tmp_path / "out", workers=1).dataset
    fig, ax = plt.subplots()
    plot_trajectory(ax, ds, run=0)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "target 1" in labels and "target 2" in labels
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    np.testing.assert_array_equal(
        lines["target 2"].get_xydata(), ds["target"].isel(run=0, policy=0, target_index=1)[:, :2]
    )
    plt.close(fig)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            "[[targets]]\ntau = 0.5\ny0 = [0.0, 0.0, 0.0, 0.0]\n",
            r"targets\[0\]\.tau: the targets share",
        ),
        ("[[targets]]\nweight = 0.0\ny0 = [0.0, 0.0, 0.0, 0.0]\n", r"targets\[0\]\.weight"),
        ("[[targets]]\nq = 0.1\n", r"targets\[0\]\.y0"),
        ("[[targets]]\ny0 = [0.0, 0.0]\n", r"targets\[0\]\.y0"),
        ("[[targets]]\ny0 = [0, 0, 0, 0]\ncolour = 1\n", r"targets\[0\]\.colour"),
        (
            "[[targets]]\ny0 = [0, 0, 0, 0]\nSigma0 = [[1, 2, 0, 0], [2, 1, 0, 0], [0, 0, 1, 0],"
            " [0, 0, 0, 1]]\n",
            r"targets\[0\]\.Sigma0",
        ),
    ],
)
def test_bad_further_targets_are_refused_naming_the_key(extra: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        _scenario(BASE + extra)


def test_reacquisition_is_refused_with_several_targets() -> None:
    data: Any = tomllib.loads(BASE + FURTHER)
    data = copy.deepcopy(data)
    data["policies"][0]["reacquire"] = True
    with pytest.raises(ConfigError, match=r"policies\[0\]\.reacquire: .* tracks 2"):
        scenario_from_dict(data)


def test_the_resolved_scenario_round_trips(two: Scenario) -> None:
    again = scenario_from_dict(tomllib.loads(two.to_toml()))
    assert again == two
    assert again.targets[1].weight == 2.0 and again.targets[0].weight == 1.0
    assert again.target_count == 2


def test_the_two_target_scenario_keeps_the_papers_target() -> None:
    from infoacq.sim.scenario import builtin_scenario

    paper = build_world(builtin_scenario("paper")).draw(0)
    two = build_world(builtin_scenario("two-targets")).draw(0)
    np.testing.assert_array_equal(paper.start, two.start)
    for name in ("target", "inputs", "noise", "estimate0"):
        np.testing.assert_array_equal(
            getattr(paper.targets[0], name), getattr(two.targets[0], name)
        )
    assert len(two.targets) == 2
    assert builtin_scenario("four-targets").target_count == 4
