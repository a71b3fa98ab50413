"""docs/guide/extending.md stays true: its code blocks run, in order, in one namespace.

The page shows how to add a planner, a filter, a sensor, a robot and a target as one new file
plus one registry entry; this test executes every ``python`` block and then checks that the
registered models work through the public entry points (``plan``, the certificate) as the page
claims.
"""

from __future__ import annotations

import sys
import tomllib
import types
from typing import Any

import numpy as np
import pytest

from infoacq.estimation.registry import FILTERS
from infoacq.models.registry import ROBOTS, SENSORS, TARGETS
from infoacq.planning.registry import PLANNERS
from infoacq.sim.world import sensor_model, target_model
from tests.helpers import REPO_ROOT, doc_code_blocks, run_doc_blocks

DOC = REPO_ROOT / "docs" / "guide" / "extending.md"


def _blocks() -> list[str]:
    return doc_code_blocks(DOC)


@pytest.fixture
def clean_registries() -> Any:
    registries = (PLANNERS, FILTERS, SENSORS, ROBOTS, TARGETS)
    saved = [(registry, dict(registry)) for registry in registries]
    yield
    for registry, entries in saved:
        registry.clear()
        registry.update(entries)


def test_the_page_has_code_for_each_kind() -> None:
    text = "\n".join(_blocks())
    assert "register_planner(" in text
    assert "register_filter(" in text
    assert "register_sensor(" in text
    assert "register_robot(" in text
    assert "register_target(" in text


def test_every_block_runs_in_order(
    clean_registries: Any, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    # A real module, so that dataclasses defined on the page can find their module.
    module = types.ModuleType("extending_docs")
    monkeypatch.setitem(sys.modules, module.__name__, module)
    namespace = run_doc_blocks(DOC, _blocks(), module)
    assert "beam" in PLANNERS and "manoeuvre-kalman" in FILTERS and "position" in SENSORS
    assert "omni" in ROBOTS and "constant_acceleration" in TARGETS
    # The printed errors are the ones the page shows.
    out = capsys.readouterr().out
    assert "beam option width: must be >= 1; got 0" in out
    assert "filters.manoeuvre-kalman.manoeuvre_variance: must be finite and >= 0" in out
    assert "sensor.max_rnage: unknown key (did you mean max_range?)" in out
    assert "robot.start[0]: must be [p1, p2]; got 3 entries" in out
    assert "target.y0: must have 6 entries; got 4" in out
    # The page's filter takes its declared parameter from the scenario's [filters] table.
    kalman_scenario = namespace["kalman_scenario"]
    built = FILTERS["manoeuvre-kalman"].make_filter(
        target_model(kalman_scenario), **kalman_scenario.filter_parameters("manoeuvre-kalman")
    )
    assert type(built) is namespace["ManoeuvreKalmanFilter"]
    assert built.manoeuvre_variance == 2.0 and built.covariance_map().manoeuvre_variance == 2.0
    # The page's sensor is what the scenario built and the episode measured with.
    scenario = namespace["scenario"]
    sensor = sensor_model(scenario)
    assert type(sensor) is namespace["PositionSensor"] and sensor.max_range == 25.0
    C = sensor.observation_matrix(np.zeros(4), np.zeros(4))
    np.testing.assert_array_equal(C, np.eye(2, 4))
    episode = namespace["episode"]
    # Every step detected the target, and each measurement is its position plus noise of
    # the variance r0 + growth * distance (recomputed here from the states).
    assert episode.in_range.all()
    robot, target = episode.robot[1:], episode.target[1:, 0]  # the one target
    variance = 0.5 + 0.02 * np.hypot(*(target[:, :2] - robot[:, :2]).T)
    standardized = (episode.measurements[:, 0] - target[:, :2]) / np.sqrt(variance)[:, None]
    assert np.all(np.abs(standardized) < 5.0)
    # Its information ceiling bounds C^T R^-1 C at robot states near, far and out of range.
    rng = np.random.default_rng(0)
    xs = np.concatenate([rng.uniform(-40, 40, (200, 2)), np.zeros((200, 2))], axis=1)
    ys = np.zeros((200, 4))
    R = sensor.noise_covariance(xs, ys)
    H = C.T @ np.linalg.inv(R) @ C
    gap = sensor.information_ceiling(ys) - H
    assert np.linalg.eigvalsh(gap).min() >= -1e-12
    # The page's target is the scenario's: its layout places the sensor's view, and its
    # truth starts at y0 and follows its own matrices.
    ca = namespace["ca_scenario"]
    target = target_model(ca)
    assert type(target) is namespace["ConstantAccelerationTarget"] and target.n_y == 6
    assert sensor_model(ca).target_position == (0, 1)
    truth = namespace["ca_episode"].target[:, 0]
    assert truth.shape == (7, 6) and truth[0].tolist() == [0.0, 0.0, 1.0, 0.0, 0.0, 0.1]
    np.testing.assert_allclose(target.A @ truth[0], [1.0, 0.05, 1.0, 0.1, 0.0, 0.1])


def test_the_docs_position_sensor_can_be_the_scenario_sensor_of_a_toml_file(
    clean_registries: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The registered sensor round-trips through a scenario's TOML text."""
    module = types.ModuleType("extending_docs")
    monkeypatch.setitem(sys.modules, module.__name__, module)
    run_doc_blocks(DOC, _blocks()[:-1], module)  # everything up to the sensor's scenario
    from infoacq.sim.scenario import builtin_scenario, scenario_from_dict, with_overrides

    s = with_overrides(builtin_scenario("small"), sensor={"type": "position", "growth": 0.0})
    assert s.to_dict()["sensor"] == {
        "r0": 0.5,
        "growth": 0.0,
        "max_range": 15.0,
        "report_out_of_range": True,
        "miss": "predict",
        "type": "position",
    }
    assert scenario_from_dict(tomllib.loads(s.to_toml())) == s
    # Its declared noise variances are what the scenario checks, named by their keys.
    from infoacq.errors import ConfigError

    with pytest.raises(ConfigError, match=r"^sensor\.growth: .*measurement-noise variance"):
        with_overrides(s, sensor={"type": "position", "growth": 1e307})


def test_registering_a_taken_name_is_refused(clean_registries: Any) -> None:
    from infoacq import ModelError
    from infoacq.estimation.registry import register_filter
    from infoacq.models.registry import register_sensor
    from infoacq.planning.registry import register_planner

    with pytest.raises(ModelError, match="already registered"):
        register_planner(PLANNERS["rvi"])
    with pytest.raises(ModelError, match="already registered"):
        register_filter(FILTERS["uif"])
    with pytest.raises(ModelError, match="already registered"):
        register_sensor("range", SENSORS["range"])
    with pytest.raises(ModelError, match="PlannerSpec"):
        register_planner("rvi")  # type: ignore[arg-type]


def test_a_filter_whose_map_is_not_a_covariance_map_is_refused(clean_registries: Any) -> None:
    """The map must subclass CovarianceMap (its defaults are what planners call)."""
    from dataclasses import dataclass
    from typing import ClassVar

    from infoacq import ModelError
    from infoacq.estimation import CovarianceMap, KalmanFilter
    from infoacq.estimation.registry import FilterSpec, register_filter

    class ProtocolOnlyMap:  # declares everything but is no CovarianceMap
        estimates_input = False
        certifiable = True
        needs_observable_input = False
        fused_successors = False

    @dataclass(frozen=True)
    class OldStyle(KalmanFilter):
        map_type: ClassVar[type] = ProtocolOnlyMap

    with pytest.raises(ModelError, match=r"subclass of infoacq\.estimation\.CovarianceMap"):
        register_filter(FilterSpec("old-style", OldStyle, "a map of the protocol era"))

    class Undeclared(CovarianceMap):
        certifiable = None  # type: ignore[assignment]

        def __call__(self, Sigma: Any, C: Any, R: Any, k: int = 0) -> Any:
            raise NotImplementedError

    @dataclass(frozen=True)
    class Vague(KalmanFilter):
        map_type: ClassVar[type] = Undeclared

    with pytest.raises(ModelError, match=r"must declare .* as booleans"):
        register_filter(FilterSpec("vague", Vague, "a map that declares nothing"))
    assert "old-style" not in FILTERS and "vague" not in FILTERS
