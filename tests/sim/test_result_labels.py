"""results.nc names and units the components of every model, as the model declares them."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import xarray as xr

from infoacq.errors import ModelError
from infoacq.models import (
    BearingSensor,
    LinearTarget,
    RangeBearingSensor,
    RangeOnlySensor,
    RangeSensor,
    SE2Robot,
    constant_velocity_matrices,
    constant_velocity_target,
)
from infoacq.models.registry import ROBOTS, SENSORS
from infoacq.models.sensor_protocol import linear_measurement_labels
from infoacq.sim.dataset import assemble_dataset, model_axes, units_text
from infoacq.sim.scenario import builtin_scenario, with_overrides
from infoacq.sim.study import run_study


def _arrays(T: int, n_x: int, n_u: int, n_z: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    shapes = {
        "robot": (T + 1, n_x),
        "target": (T + 1, 1, 4),  # the per-target arrays: one target
        "estimate": (T + 1, 1, 4),
        "input_true": (T, 1, 2),
        "control_values": (T, n_u),
        "measurements": (T, 1, n_z),
    }
    return {f"p/{k}": rng.normal(size=s) for k, s in shapes.items()}


def test_the_paper_models_keep_the_names_and_units_the_files_always_had() -> None:
    # The strings the results of the paper's scenario carried before the models declared them.
    ds = assemble_dataset([_arrays(3, 4, 2, 4)], ("p",))
    assert list(ds["robot_state"].values) == ["px", "py", "vx", "vy"]
    assert list(ds["target_state"].values) == ["px", "py", "vx", "vy"]
    assert list(ds["measurement"].values) == ["px", "py", "vx", "vy"]
    assert list(ds["input"].values) == ["ax", "ay"]
    assert list(ds["control_component"].values) == ["speed", "heading"]
    assert ds["robot"].attrs["units"] == "m, m/s"
    assert ds["target"].attrs["units"] == ds["estimate"].attrs["units"] == "m, m/s"
    assert ds["input_true"].attrs["units"] == "m/s^2"
    assert ds["measurements"].attrs["units"] == "m, m/s"
    assert ds["control_values"].attrs == {
        "long_name": "applied control u_j (speed, heading)",
        "units": "m/s, rad",
    }
    assert ds["robot_state"].attrs["component_units"] == ["m", "m", "m/s", "m/s"]


def test_an_se2_robot_and_a_range_bearing_sensor_are_named_by_their_models() -> None:
    robot, sensor = SE2Robot(), RangeBearingSensor()
    axes = model_axes(robot, sensor, constant_velocity_target())
    ds = assemble_dataset([_arrays(2, 3, 2, 2)], ("p",), axes=axes)
    assert list(ds["robot_state"].values) == ["px", "py", "theta"]
    assert ds["robot_state"].attrs["component_units"] == ["m", "m", "rad"]
    assert ds["robot"].attrs["units"] == "m, rad"
    assert list(ds["control_component"].values) == ["speed", "turn_rate"]
    assert ds["control_values"].attrs["units"] == "m/s, rad/s"
    assert "(speed, turn_rate)" in ds["control_values"].attrs["long_name"]
    assert list(ds["measurement"].values) == ["range", "bearing"]
    assert ds["measurements"].attrs["units"] == "m, rad"


def test_a_model_without_labels_gets_generic_names_and_no_units() -> None:
    class Bare:
        controls = np.zeros((3, 2))
        state_dim = 3
        n_z = 1

    axes = model_axes(Bare(), Bare(), LinearTarget(*constant_velocity_matrices(1.0, 0.1)))
    assert set(axes) == {"target_state", "input"}  # the target's generic labels
    ds = assemble_dataset([_arrays(2, 3, 2, 1)], ("p",), axes=axes)
    assert list(ds["robot_state"].values) == ["robot_state0", "robot_state1", "robot_state2"]
    assert "units" not in ds["robot"].attrs and "component_units" not in ds["robot_state"].attrs
    assert list(ds["target_state"].values) == ["y0", "y1", "y2", "y3"]
    assert "units" not in ds["target"].attrs


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_every_robot_type_labels_each_state_and_control_component(name: str) -> None:
    robot = ROBOTS[name]()
    assert len(robot.state_names) == len(robot.state_units) == robot.state_dim
    assert len(robot.control_names) == len(robot.control_units) == robot.controls.shape[1]
    heading = robot.heading_index
    if heading is not None:  # the heading is an angle in radians
        assert robot.state_units[heading] == "rad"


@pytest.mark.parametrize("name", sorted(SENSORS))
def test_every_sensor_type_labels_each_measurement_component(name: str) -> None:
    sensor = SENSORS[name]()
    assert len(sensor.measurement_names) == len(sensor.measurement_units) == sensor.n_z
    y = np.array([3.0, 4.0, 1.0, -2.0])
    z = sensor.measurement(np.zeros(4), y)
    target = constant_velocity_target()
    labels = zip(sensor.measurement_names, sensor.measurement_units, z, strict=True)
    for label, unit, value in labels:
        if label == "range":  # the distance from the origin to (3, 4)
            assert (unit, value) == ("m", pytest.approx(5.0))
        elif label == "bearing":
            assert (unit, value) == ("rad", pytest.approx(np.arctan2(4.0, 3.0)))
        else:  # a target component the sensor measures directly
            i = target.state_names.index(label)
            assert (unit, value) == (target.state_units[i], y[i])


def test_the_planar_sensors_name_their_components() -> None:
    assert RangeOnlySensor().measurement_names == ("range",)
    assert BearingSensor().measurement_units == ("rad",)


def test_a_linear_sensor_names_the_rows_of_c_by_the_target_components_they_pick() -> None:
    names, units = linear_measurement_labels(
        [[0, 0, 1, 0], [1, 0, 0, 0], [1, 1, 0, 0], [1, 0, 1, 0], [2, 0, 0, 0]],
        ("px", "py", "vx", "vy"),
        ("m", "m", "m/s", "m/s"),
    )
    assert names == ("vx", "px", "z2", "z3", "z4")
    assert units == ("m/s", "m", "m", "", "m")
    sensor = RangeSensor(observation=[[1, 0, 0, 0], [0, 1, 0, 0]])
    assert sensor.measurement_names == ("px", "py")
    assert units_text(RangeSensor().measurement_units) == "m, m/s"


def test_target_labels_are_checked_and_take_no_part_in_equality() -> None:
    A, G, Q = constant_velocity_matrices(1.0, 0.1)
    with pytest.raises(ModelError, match=r"target\.state_names must be 4 strings"):
        LinearTarget(A, G, Q, state_names=("a", "b"))
    named = constant_velocity_target(1.0, 0.1)
    assert named.input_names == ("ax", "ay") and named.state_units[2] == "m/s"
    assert named == LinearTarget(A, G, Q) and hash(named) == hash(LinearTarget(A, G, Q))
    assert constant_velocity_target(dim=3).state_names[3:] == ("vx", "vy", "vz")


def _wrap(a: Any) -> Any:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@pytest.fixture(scope="module")
def office_study(tmp_path_factory: pytest.TempPathFactory) -> xr.Dataset:
    scenario = with_overrides(builtin_scenario("office-se2"), runs=1, steps=4)
    out = tmp_path_factory.mktemp("office")
    return run_study(scenario, out, workers=1, progress=False, policies=["greedy-kalman"]).dataset


def test_a_study_of_the_office_records_what_its_models_measure(office_study: xr.Dataset) -> None:
    ds = office_study.isel(run=0, policy=0, target_index=0)  # the one target
    robot = ds["robot"]
    # Each named column holds what its name says: theta integrates the turn rate (SE(2):
    # θ' = wrap(θ + ω τ), τ = 1), the range is the robot-target distance and the bearing its
    # direction relative to theta, within five noise standard deviations.
    theta = robot.sel(robot_state="theta").values
    turn = ds["control_values"].sel(control_component="turn_rate").values
    np.testing.assert_allclose(_wrap(theta[1:] - theta[:-1] - turn), 0.0, atol=1e-9)
    offset = (
        ds["target"].sel(target_state=["px", "py"]).values
        - robot.sel(robot_state=["px", "py"]).values
    )
    seen = ds["in_range"].values
    assert seen.any()
    dist = np.hypot(offset[1:, 0], offset[1:, 1])
    z = ds["measurements"]
    sigma_range = 0.2 + 0.02 * dist
    err = z.sel(measurement="range").values - dist
    assert np.all(np.abs(err[seen]) < 5 * sigma_range[seen])
    bearing = np.arctan2(offset[1:, 1], offset[1:, 0]) - theta[1:]
    sigma_bearing = np.radians(1.0 + 0.1 * dist)
    err_b = _wrap(z.sel(measurement="bearing").values - bearing)
    assert np.all(np.abs(err_b[seen]) < 5 * sigma_bearing[seen])
    assert office_study["measurements"].attrs["units"] == "m, rad"
    assert office_study["robot_state"].attrs["component_units"] == ["m", "m", "rad"]
