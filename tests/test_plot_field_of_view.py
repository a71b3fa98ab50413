"""The trajectory panel draws a sensor's field of view below 360 degrees as a wedge at the
robot's heading (SE(2)); an all-round sensor's figures stay as they were."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest
import xarray as xr
from matplotlib.patches import Wedge

from infoacq.models import SE2Robot, constant_velocity_target
from infoacq.models.range_bearing_sensor import RangeBearingSensor
from infoacq.plots import plot_trajectory
from infoacq.sim.dataset import WorldDescription, assemble_dataset, model_axes
from infoacq.sim.scenario import builtin_scenario

FOV, FAR, NEAR = 90.0, 6.0, 0.5
POLICIES = ("greedy", "rvi")


def _se2_dataset(view: bool = True) -> xr.Dataset:
    T = 3
    # Every policy starts at the origin facing +x; policy i ends at (i + 1, 2) facing
    # 60° + 90° i.
    arrays = {}
    for i, p in enumerate(POLICIES):
        robot = np.zeros((T + 1, 3))
        robot[-1] = (i + 1.0, 2.0, math.radians(60.0 + 90.0 * i))
        arrays[f"{p}/robot"] = robot
        arrays[f"{p}/target"] = np.tile([3.0, 3.0, 0.0, 0.0], (T + 1, 1, 1))  # one target
    axes = model_axes(SE2Robot(), RangeBearingSensor(), constant_velocity_target())
    ds = assemble_dataset([arrays], POLICIES, axes=axes)
    ds.attrs["robot_heading_index"] = 2
    if view:
        ds.attrs.update(sensor_field_of_view=FOV, sensor_max_range=FAR, sensor_min_range=NEAR)
    return ds


def _wedges(ds: xr.Dataset) -> list[Wedge]:
    fig, ax = plt.subplots()
    plot_trajectory(ax, ds, 0)
    found = [p for p in ax.patches if isinstance(p, Wedge)]
    plt.close(fig)
    return found


def test_a_wedge_at_the_start_and_at_the_end_of_every_path_turns_with_the_heading() -> None:
    wedges = _wedges(_se2_dataset())
    assert len(wedges) == 1 + len(POLICIES)  # the shared start, then each path's end
    expected = [((0.0, 0.0), 0.0)] + [
        ((i + 1.0, 2.0), 60.0 + 90.0 * i) for i in range(len(POLICIES))
    ]
    for wedge, (centre, heading) in zip(
        sorted(wedges, key=lambda w: w.center), expected, strict=True
    ):
        assert tuple(wedge.center) == pytest.approx(centre)
        assert (wedge.r, wedge.width) == pytest.approx((FAR, FAR - NEAR))
        path = wedge.get_path()
        # Independent geometry: points at 2 m straight ahead and 40° off it are seen; 50°
        # off it, behind the robot, nearer than min_range or beyond max_range are not.
        for angle, dist, seen in (
            (0, 2, True),
            (40, 2, True),
            (-40, 5.9, True),
            (50, 2, False),
            (-50, 2, False),
            (180, 2, False),
            (0, 0.3, False),
            (0, 6.2, False),
        ):
            a = math.radians(heading + angle)
            point = (centre[0] + dist * math.cos(a), centre[1] + dist * math.sin(a))
            assert path.contains_point(point) is seen, (heading, angle, dist)


def test_without_a_field_of_view_no_wedge_is_drawn() -> None:
    assert _wedges(_se2_dataset(view=False)) == []


def test_a_study_records_the_view_only_of_a_sensor_that_sees_less_than_all_round() -> None:
    keys = ("sensor_field_of_view", "sensor_max_range", "sensor_min_range")
    paper = WorldDescription.of_scenario(builtin_scenario("paper")).to_attrs()
    assert not set(keys) & set(paper)
    office = WorldDescription.of_scenario(builtin_scenario("office-se2")).to_attrs()
    assert {k: office[k] for k in keys} == {
        "sensor_field_of_view": 90.0,
        "sensor_max_range": 15.0,
        "sensor_min_range": 0.5,
    }
