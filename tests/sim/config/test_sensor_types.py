"""``[sensor]`` of a registered sensor type: its keys are the class's declared fields."""

from __future__ import annotations

import copy
import pickle
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import pytest

from infoacq.errors import ConfigError
from infoacq.models import config_key
from infoacq.models.linear_sensor import LinearSensor
from infoacq.models.range_sensor import RangeSensor
from infoacq.models.registry import SENSORS, register_sensor
from infoacq.models.world import Regions
from infoacq.sim.config import scenario_keys_markdown
from infoacq.sim.config.estimate import result_bytes_per_run
from infoacq.sim.config.schema import iter_keys
from infoacq.sim.scenario import (
    Scenario,
    SensorConfig,
    builtin_scenario,
    scenario_from_dict,
    with_overrides,
)
from infoacq.sim.world import regions, sensor_model

MINIMAL: dict[str, Any] = {"target": {"y0": [0.0, 0.0, 1.0, 0.0]}}


@dataclass(frozen=True)
class BearingFreeSensor(LinearSensor):
    """Position readings ``C = [I 0]`` of variance ``sigma2`` (plus ``per_cloud`` per cloud
    the target is in), a weight matrix, and a field that is not a key."""

    sigma2: float = config_key(2.0, kind="float", low=0.0, low_open=True, doc="variance")
    gain: int = config_key(3, kind="int", low=1, doc="an integer key")
    weights: tuple[float, ...] = config_key(
        factory=lambda: np.array([1.0, 2.0]), kind="floats", length=2, doc="two weights"
    )
    clouds: Regions = field(default_factory=Regions, metadata={"from_scenario": "clouds"})
    label: str = "not a key"
    observation: ClassVar[Any] = np.hstack([np.eye(2), np.zeros((2, 2))])

    def noise_covariance(self, x: Any, y: Any) -> Any:
        return self.sigma2 * np.eye(2)


@pytest.fixture
def bearing_free() -> Iterator[type[BearingFreeSensor]]:
    saved = dict(SENSORS)
    register_sensor("bearing_free", BearingFreeSensor)
    yield BearingFreeSensor
    SENSORS.clear()
    SENSORS.update(saved)


def _with_sensor(sensor: dict[str, Any], **extra: Any) -> dict[str, Any]:
    d = copy.deepcopy(MINIMAL)
    d["sensor"] = sensor
    d.update(extra)
    return d


def test_keys_are_the_common_keys_and_the_classes_declared_fields(bearing_free: Any) -> None:
    s = scenario_from_dict(_with_sensor({"type": "bearing_free"}))
    written = s.to_dict()["sensor"]
    # Defaults from the class (an array default written as numbers), the common keys'
    # defaults, the type; no key for clouds or for a field declared without config_key.
    assert written == {
        "sigma2": 2.0,
        "gain": 3,
        "report_out_of_range": True,
        "miss": "predict",
        "weights": [1.0, 2.0],
        "type": "bearing_free",
    }
    paths = {i.path for i in iter_keys(Scenario)}
    assert {"sensor.sigma2", "sensor.gain", "sensor.weights"} <= paths
    assert "sensor.label" not in paths and "sensor.clouds" not in paths


def test_given_keys_reach_the_model_and_clouds_come_from_the_scenario(bearing_free: Any) -> None:
    clouds = [{"center": [3.0, 4.0], "radius": 1.0}]
    s = scenario_from_dict(
        _with_sensor({"type": "bearing_free", "sigma2": 0.25, "gain": 7}, clouds=clouds)
    )
    sensor = sensor_model(s)
    assert type(sensor) is BearingFreeSensor
    assert (sensor.sigma2, sensor.gain, sensor.weights, sensor.label) == (
        0.25,
        7,
        (1.0, 2.0),
        "not a key",
    )
    assert sensor.clouds == regions(s) and len(sensor.clouds) == 1
    np.testing.assert_array_equal(
        sensor.noise_covariance(np.zeros(4), np.zeros(4)), 0.25 * np.eye(2)
    )
    assert s.sensor.sigma2 == 0.25 and s.sensor.type == "bearing_free"


def test_common_keys_apply_to_every_type(bearing_free: Any) -> None:
    s = scenario_from_dict(
        _with_sensor({"type": "bearing_free", "report_out_of_range": False, "miss": "measure"})
    )
    assert (s.sensor.report_out_of_range, s.sensor.miss) == (False, "measure")
    with pytest.raises(ConfigError, match=r"^sensor\.miss: must be one of 'predict', 'measure'"):
        scenario_from_dict(_with_sensor({"type": "bearing_free", "miss": "drop"}))


@pytest.mark.parametrize(
    ("sensor", "message"),
    [
        # A range sensor key is unknown for this type; the did-you-mean is among its keys.
        (
            {"type": "bearing_free", "r0": 1.0},
            r"^sensor\.r0: unknown key; allowed keys are"
            r" sigma2, gain, report_out_of_range, miss, weights, type$",
        ),
        (
            {"type": "bearing_free", "sigma": 1.0},
            r"^sensor\.sigma: unknown key \(did you mean sigma2\?\)$",
        ),
        ({"type": "bearing_free", "label": "x"}, r"^sensor\.label: unknown key"),
        (
            {"type": "bearing_free", "sigma2": 0.0},
            r"^sensor\.sigma2: must be finite and > 0; got 0\.0$",
        ),
        ({"type": "bearing_free", "gain": 1.5}, r"^sensor\.gain: must be an integer; got a number"),
        (
            {"type": "bearing_free", "weights": [1.0]},
            r"^sensor\.weights: must have 2 entries; got 1$",
        ),
        (
            {"type": "bearing_fre"},
            r"^sensor\.type: must be one of 'range', 'range_only', 'bearing', 'range_bearing',"
            r" 'bearing_free'; got"
            r" 'bearing_fre' \(did you mean 'bearing_free'\?\)$",
        ),
        ({"type": 3, "sigma2": 1.0}, r"^sensor\.type: must be a string; got an integer$"),
    ],
)
def test_errors_name_the_key_and_the_selected_types_keys(
    bearing_free: Any, sensor: dict[str, Any], message: str
) -> None:
    with pytest.raises(ConfigError, match=message):
        scenario_from_dict(_with_sensor(sensor))


def test_the_range_sensors_keys_are_refused_with_its_own_list_for_a_misspelling() -> None:
    with pytest.raises(
        ConfigError, match=r"^sensor\.max_rnage: unknown key \(did you mean max_range\?\)$"
    ):
        scenario_from_dict(_with_sensor({"max_rnage": 3.0}))
    with pytest.raises(
        ConfigError, match=r"allowed keys are r0, r_slope, cloud_factor, max_range,"
    ):
        scenario_from_dict(_with_sensor({"zzz": 3.0}))


def test_round_trip_through_dict_toml_and_pickle(bearing_free: Any) -> None:
    s = scenario_from_dict(_with_sensor({"type": "bearing_free", "sigma2": 0.5, "weights": [3, 4]}))
    assert s.sensor.weights == (3.0, 4.0)
    assert scenario_from_dict(s.to_dict()) == s
    assert scenario_from_dict(tomllib.loads(s.to_toml())) == s
    assert pickle.loads(pickle.dumps(s)) == s
    assert hash(scenario_from_dict(s.to_dict())) == hash(s)
    # Overriding one key keeps the type's other keys; replacing the table changes the type.
    t = with_overrides(s, **{"sensor.gain": 5})
    assert (t.sensor.type, t.sensor.gain, t.sensor.sigma2) == ("bearing_free", 5, 0.5)
    r = with_overrides(s, sensor={"max_range": 9.0})
    assert type(sensor_model(r)) is RangeSensor and r.sensor.type == "range"


def test_sensor_config_builds_the_named_types_section(bearing_free: Any) -> None:
    c = SensorConfig(type="bearing_free", sigma2=4.0)
    assert isinstance(c, SensorConfig) and type(c).__name__ == "BearingFreeSensorConfig"
    assert (c.type, c.sigma2, c.gain) == ("bearing_free", 4.0, 3)
    assert SensorConfig() == SensorConfig(type="range") != c
    with pytest.raises(TypeError):
        SensorConfig(type="bearing_free", r0=1.0)
    # A type's section built directly knows its type; it refuses another one.
    assert type(c)().type == "bearing_free"
    with pytest.raises(ConfigError, match=r"^sensor\.type: this section configures sensor type"):
        type(SensorConfig())(type="bearing_free")


def test_a_sensor_type_replaced_in_the_registry_gets_its_own_keys(bearing_free: Any) -> None:
    @dataclass(frozen=True)
    class Wider(BearingFreeSensor):
        width: float = config_key(1.0, kind="float", doc="width")

    register_sensor("bearing_free", Wider, replace=True)
    s = scenario_from_dict(_with_sensor({"type": "bearing_free", "width": 2.0}))
    assert type(sensor_model(s)) is Wider and sensor_model(s).width == 2.0


def test_the_key_list_marks_the_keys_of_each_type(bearing_free: Any) -> None:
    rows = {i.path: i for i in iter_keys(Scenario)}
    assert rows["sensor.sigma2"].doc == "type 'bearing_free': variance"
    assert rows["sensor.r0"].doc == "type 'range': noise variance at zero distance"
    # Keys every type has are listed once, unmarked.
    assert rows["sensor.miss"].doc == "what a reported miss delivers"
    assert "type 'bearing_free': variance" in scenario_keys_markdown()
    # The page in the repository lists the built-in types only.
    SENSORS.pop("bearing_free")
    assert "bearing_free" not in scenario_keys_markdown()


def test_a_custom_sensor_scenario_is_checked_and_runs_a_step(bearing_free: Any) -> None:
    from infoacq.sim.episode import run_episode

    s = with_overrides(builtin_scenario("small"), sensor={"type": "bearing_free"}, steps=2, runs=1)
    # (its two position readings leave the unknown-input filter unable to converge: the
    # Kalman policy, tests/sim/test_unstable_filter.py)
    result = run_episode(s, "rvi-kalman", run_index=0)
    assert result.measurements.shape == (2, 1, 2)  # steps, the one target, components
    assert result.in_range.all()  # LinearSensor always detects
    # The study's size estimate counts the type's measurement dimension (2, not 4).
    ranged = with_overrides(s, sensor={})
    per_run = result_bytes_per_run(s), result_bytes_per_run(ranged)
    assert per_run[1] - per_run[0] == 2 * 8 * s.study.steps * len(s.policies)
