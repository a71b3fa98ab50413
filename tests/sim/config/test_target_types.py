"""A target section of a registered target type: its keys are the class's declared fields,
``y0`` has the model's state dimension, and the model's declared state layout places the
robot's random start, the sensor's view and the results' position and velocity."""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from infoacq.errors import ConfigError, ModelError
from infoacq.models import ConstantVelocityTarget, TargetModel, config_key
from infoacq.models._config import FROM_SCENARIO
from infoacq.models.registry import TARGETS, register_target
from infoacq.models.target import Matrices, constant_velocity_target
from infoacq.sim.config.schema import iter_keys
from infoacq.sim.dataset import target_layout
from infoacq.sim.scenario import Scenario, TargetConfig, scenario_from_dict
from infoacq.sim.world import initial_estimate, sensor_model, target_model, target_position


@dataclass(frozen=True, eq=False)
class VelocityFirstTarget(TargetModel):
    """The constant-velocity target with its state in the other order, ``[vx, vy, px, py]``."""

    tau: float = field(default=1.0, metadata={FROM_SCENARIO: "tau"})
    q: float = config_key(0.1, kind="float", low=0.0, low_open=True, doc="noise strength")

    @staticmethod
    def system(tau: float = 1.0, q: float = 0.1) -> Matrices:
        eye, zero = np.eye(2), np.zeros((2, 2))
        A = np.block([[eye, zero], [tau * eye, eye]])
        G = np.vstack([tau * eye, tau**2 / 2 * eye])
        Q = q * np.block([[tau * eye, tau**2 / 2 * eye], [tau**2 / 2 * eye, tau**3 / 3 * eye]])
        return A, G, Q

    def labels(self) -> dict[str, tuple[str, ...]]:
        return {"state_names": ("vx", "vy", "px", "py")}

    @property
    def position_index(self) -> tuple[int, int]:
        return (2, 3)

    @property
    def velocity_index(self) -> tuple[int, int]:
        return (0, 1)


@dataclass(frozen=True, eq=False)
class RandomWalkTarget(TargetModel):
    """A planar random walk ``p' = p + τ d + w``: a position and no velocity."""

    tau: float = field(default=1.0, metadata={FROM_SCENARIO: "tau"})
    spread: float = config_key(0.2, kind="float", low=0.0, low_open=True, doc="noise per step")

    @staticmethod
    def system(tau: float = 1.0, spread: float = 0.2) -> Matrices:
        return np.eye(2), tau * np.eye(2), spread * tau * np.eye(2)

    @property
    def position_index(self) -> tuple[int, int]:
        return (0, 1)


@dataclass(frozen=True, eq=False)
class ScalarWalkTarget(TargetModel):
    """A 1-D random walk: one position component, one input."""

    @staticmethod
    def system() -> Matrices:
        return np.eye(1), np.eye(1), np.eye(1)

    @property
    def position_index(self) -> tuple[int]:
        return (0,)


@pytest.fixture
def targets() -> Iterator[Any]:
    saved = dict(TARGETS)
    register_target("velocity_first", VelocityFirstTarget)
    register_target("random_walk", RandomWalkTarget)
    yield TARGETS
    TARGETS.clear()
    TARGETS.update(saved)


VELOCITY_FIRST = """
name = "velocity-first"

[target]
type = "velocity_first"
q = 0.05
y0 = [1.0, 0.0, 30.0, -20.0]

[robot]
start = { around_target = true, min_distance = 4.0, max_distance = 8.0 }

[planner]
horizon = 2

[[policies]]
name = "rvi"
method = "rvi"
filter = "kalman"

[study]
runs = 2
steps = 3
"""


# --------------------------------------------------------------------------- the registry


def test_the_constant_velocity_target_is_the_first_and_default_entry() -> None:
    assert next(iter(TARGETS)) == "constant_velocity"
    assert TARGETS["constant_velocity"] is ConstantVelocityTarget
    config = TargetConfig(y0=(0.0, 0.0, 1.0, 0.0))
    assert config.type == "constant_velocity" and config.q == 0.1
    assert config.model(0.5) == constant_velocity_target(0.5, 0.1)
    with pytest.raises(ModelError, match=r"^target\.q must be finite and > 0; got -1"):
        ConstantVelocityTarget(q=-1.0)
    assert (
        "type" not in scenario_from_dict({"target": {"y0": [0, 0, 1, 0]}}).to_dict()["targets"][0]
    )


def test_register_target_refuses_taken_names_and_bad_classes(targets: Any) -> None:
    before = dict(targets)
    with pytest.raises(ModelError, match=r"'constant_velocity' is already registered"):
        register_target("constant_velocity", VelocityFirstTarget)
    with pytest.raises(ModelError, match=r"non-empty name"):
        register_target("", VelocityFirstTarget)
    with pytest.raises(ModelError, match=r"^dict is not a TargetModel"):
        register_target("bad", dict)
    with pytest.raises(ModelError, match=r"needs a target class"):
        register_target("bad", VelocityFirstTarget())  # type: ignore[arg-type]

    @dataclass(frozen=True, eq=False)
    class NoLayout(TargetModel):
        @staticmethod
        def system() -> Matrices:
            return np.eye(2), np.eye(2), np.eye(2)

    with pytest.raises(ModelError, match=r"^NoLayout does not implement .*position_index"):
        register_target("bad", NoLayout)

    @dataclass(frozen=True, eq=False, kw_only=True)
    class Required(RandomWalkTarget):
        extra: float = config_key(kind="float", doc="a key without a default")

    with pytest.raises(ModelError, match=r"^Required cannot be built with its defaults"):
        register_target("bad", Required)

    @dataclass(frozen=True, eq=False)
    class OutOfState(RandomWalkTarget):
        @property
        def position_index(self) -> tuple[int, int]:
            return (1, 2)

    with pytest.raises(ModelError, match=r"position_index must be distinct indices below"):
        register_target("bad", OutOfState)
    assert dict(targets) == before
    register_target("constant_velocity", VelocityFirstTarget, replace=True)
    assert targets["constant_velocity"] is VelocityFirstTarget


# --------------------------------------------------------------------------- scenarios


def test_a_registered_target_type_is_used_from_a_scenario_file(
    targets: Any, tmp_path: Path
) -> None:
    from infoacq.sim.scenario import load_scenario

    path = tmp_path / "velocity-first.toml"
    path.write_text(VELOCITY_FIRST, encoding="utf-8")
    s = load_scenario(path)
    model = target_model(s)
    assert isinstance(model, VelocityFirstTarget) and model.q == 0.05 and model.tau == 1.0
    assert s.to_dict()["targets"][0]["type"] == "velocity_first"
    assert scenario_from_dict(tomllib.loads(s.to_toml())) == s
    # Its keys are listed for the type.
    keys = {k.path: k.doc for k in iter_keys(Scenario)}
    assert "type 'velocity_first'" in keys["target.q"] and "noise strength" in keys["target.q"]
    # A key of another type is refused with the type's keys.
    with pytest.raises(
        ConfigError, match=r"^target\.spread: unknown key; allowed keys are tau, q,"
    ):
        scenario_from_dict(tomllib.loads(VELOCITY_FIRST.replace("q = 0.05", "spread = 1.0")))


def test_the_declared_layout_places_the_start_the_sensor_and_the_results(targets: Any) -> None:
    s = scenario_from_dict(tomllib.loads(VELOCITY_FIRST))
    centre = np.array([30.0, -20.0])  # y0[2:4]: the position, not y0[:2]
    np.testing.assert_array_equal(target_position(s), centre)
    from infoacq.sim.world import draw_start

    for run in range(20):
        start = draw_start(s, s.study.seed, run)
        assert 4.0 <= float(np.hypot(*(start[:2] - centre))) <= 8.0
    assert sensor_model(s).target_position == (2, 3)
    assert target_layout(target_model(s)) == ((2, 3), (0, 1))
    # The sensor sees the target where its model puts the position: a detection at the
    # start, which lies 4..8 m from (30, -20) and 30 m or more from y0[:2].
    from infoacq.sim.episode import run_episode

    episode = run_episode(s, "rvi", run_index=0)
    assert episode.in_range[0] and episode.target.shape == (4, 1, 4)


def test_a_target_without_a_velocity_has_no_velocity_error(targets: Any, tmp_path: Path) -> None:
    from infoacq.sim.metrics import compute_metrics
    from infoacq.sim.study import run_study

    text = """
    [target]
    type = "random_walk"
    y0 = [0.0, 0.0]
    [sensor]
    type = "range_bearing"
    [planner]
    horizon = 2
    [[policies]]
    name = "greedy"
    method = "greedy"
    filter = "kalman"
    [study]
    runs = 1
    steps = 3
    """
    s = scenario_from_dict(tomllib.loads(text))
    ds = run_study(s, tmp_path / "out", progress=False).dataset
    assert list(ds.attrs["target_position_index"]) == [0, 1]
    assert len(ds.attrs["target_velocity_index"]) == 0
    assert list(ds["target_state"].values) == ["y0", "y1"]
    m = compute_metrics(ds)
    assert np.isnan(m.velocity_rmse).all() and np.isfinite(m.position_rmse[:, 1:]).all()


def test_an_unknown_target_type_is_one_line_naming_the_key() -> None:
    for data, where in (
        ({"target": {"type": "constant_acceleration", "y0": [0, 0, 1, 0]}}, "target"),
        ({"targets": [{"type": "constant_acceleration", "y0": [0, 0, 1, 0]}]}, "targets[0]"),
    ):
        with pytest.raises(ConfigError) as info:
            scenario_from_dict(copy.deepcopy(data))
        message = str(info.value)
        assert "\n" not in message
        assert message.startswith(f"{where}.type: must be one of 'constant_velocity'")
        assert "got 'constant_acceleration'" in message


def test_y0_sigma0_and_estimate_follow_the_state_dimension(targets: Any) -> None:
    walk = {"type": "random_walk", "y0": [1.0, 2.0]}
    with pytest.raises(ConfigError, match=r"^target\.y0: must have 2 entries; got 4"):
        scenario_from_dict({"target": {**walk, "y0": [0.0, 0.0, 1.0, 0.0]}})
    with pytest.raises(ConfigError, match=r"^target\.estimate: must have 2 entries; got 3"):
        scenario_from_dict({"target": {**walk, "estimate": [0.0, 0.0, 0.0]}})
    with pytest.raises(ConfigError, match=r"^target\.Sigma0: must be a 2x2 matrix"):
        scenario_from_dict({"target": {**walk, "Sigma0": np.eye(4).tolist()}})
    # The paper's range sensor observes the constant-velocity state only.
    with pytest.raises(ConfigError, match=r"^sensor: its observation matrix C has 4 columns"):
        scenario_from_dict({"target": walk})
    s = scenario_from_dict({"target": walk, "sensor": {"type": "range_bearing"}})
    np.testing.assert_array_equal(s.sigma0(), np.eye(2))
    assert initial_estimate(s, np.random.default_rng(0)).shape == (2,)


def test_targets_of_a_scenario_share_one_layout_and_planar_inputs(targets: Any) -> None:
    first = {"y0": [0.0, 0.0, 1.0, 0.0]}
    other = {"type": "velocity_first", "y0": [1.0, 0.0, 5.0, 5.0]}
    with pytest.raises(ConfigError, match=r"^targets\[0\]\.type: .* the targets need one state"):
        scenario_from_dict({"target": first, "targets": [other]})
    register_target("scalar_walk", ScalarWalkTarget)
    with pytest.raises(ConfigError, match=r"^target\.type: target type 'scalar_walk' has a"):
        scenario_from_dict({"target": {"type": "scalar_walk", "y0": [0.0]}})


def test_the_number_checks_name_the_target_types_own_key(targets: Any) -> None:
    walk = {"type": "random_walk", "y0": [0.0, 0.0]}
    sensor = {"type": "range_bearing"}
    with pytest.raises(ConfigError, match=r"^target\.spread: 1e\+200 is too large"):
        scenario_from_dict({"target": {**walk, "spread": 1e200}, "sensor": sensor})
    with pytest.raises(ConfigError, match=r"^target\.tau: .*bring tau and spread closer to 1"):
        scenario_from_dict({"target": {**walk, "tau": 1e-140, "spread": 1e-140}, "sensor": sensor})
    assert math.isfinite(scenario_from_dict({"target": walk, "sensor": sensor}).tau)


def test_the_results_and_the_trajectory_figure_read_the_recorded_layout(
    targets: Any, tmp_path: Path
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from infoacq.plots import plot_trajectory
    from infoacq.sim.metrics import compute_metrics
    from infoacq.sim.study import run_study

    s = scenario_from_dict(tomllib.loads(VELOCITY_FIRST))
    ds = run_study(s, tmp_path / "out", progress=False).dataset
    assert list(ds.attrs["target_position_index"]) == [2, 3]
    assert list(ds.attrs["target_velocity_index"]) == [0, 1]
    truth = ds["target"].isel(run=0, policy=0, target_index=0).values
    error = (ds["estimate"] - ds["target"]).isel(target_index=0).values  # (run, policy, k, 4)
    m = compute_metrics(ds)
    expected = np.sqrt(np.mean(np.sum(error[..., 2:4] ** 2, axis=-1), axis=0))
    np.testing.assert_allclose(m.position_rmse, expected)
    fig, ax = plt.subplots()
    plot_trajectory(ax, ds, run=0)
    drawn = [line.get_xydata() for line in ax.get_lines() if line.get_label() == "target"]
    plt.close(fig)
    np.testing.assert_array_equal(drawn[0], truth[:, 2:4])
