"""The results dataset: its variables, coordinates and attributes, and the world it shows.

:func:`assemble_dataset` stacks the arrays of a study's runs into one
:class:`xarray.Dataset` (dims run × policy × step × component; the per-target arrays have
a target axis, :data:`TARGET_DIM`, of size 1 with one target); :func:`model_axes` names and
gives units to its component axes; :func:`upgrade_dataset` and :func:`upgrade_run` bring a
dataset and a run file of an earlier version up to this one. Besides the arrays the
dataset carries what the metrics need (each policy's filter, the :data:`FILTER_COORD`
coordinate; the target's position and velocity indices, :func:`target_layout`) and what the
figures draw: the :class:`~infoacq.sim.world_description.WorldDescription` (clouds,
obstacles, robots; re-exported here), written and read back through its ``to_attrs`` and
``from_attrs``. Files on disk are :mod:`infoacq.sim.store`'s.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .._validate import implements
from ..errors import ConfigError
from ..models.robot import ControlLabels, StateLabels
from ..models.sensor_protocol import MeasurementLabels
from ..models.target import InputLabels
from ..models.team import control_dim
from .config.toml import read_toml
from .world_description import RobotDescription, SensorView, WorldDescription

if TYPE_CHECKING:
    import xarray as xr

# xarray is imported only where datasets are built, so that worker processes, which only
# run episodes, stay small.

__all__ = [
    "FILTER_COORD",
    "PER_TARGET",
    "TARGET_DIM",
    "Arrays",
    "AxisLabels",
    "RobotDescription",
    "SensorView",
    "WorldDescription",
    "assemble_dataset",
    "model_axes",
    "paper_axes",
    "paper_layout",
    "recorded_layout",
    "split_key",
    "target_count",
    "target_layout",
    "units_text",
    "upgrade_dataset",
    "upgrade_run",
]

FILTER_COORD = "filter"
"""Coordinate along ``policy``: each policy's filter (``"uif"``, ``"kalman"``)."""

Arrays = dict[str, NDArray[Any]]
"""One run's arrays, ``{"<policy>/<array>": array}`` (:func:`infoacq.sim.study.simulate_run`)."""


def split_key(key: str, policies: Sequence[str]) -> tuple[str, str] | None:
    """``(policy, array)`` of a run file's key ``"<policy>/<array>"`` (policy names may
    themselves hold ``/``: the longest policy of ``policies`` that prefixes the key wins);
    ``None`` when no policy does."""
    owners = [p for p in policies if key.startswith(f"{p}/") and len(key) > len(p) + 1]
    if not owners:
        return None
    owner = max(owners, key=len)
    return owner, key[len(owner) + 1 :]


# --------------------------------------------------------------------------------------------
# Variables and coordinates
# --------------------------------------------------------------------------------------------

# Names of the non-time axes of the arrays an episode returns (EpisodeResult.to_arrays()).
_AXES: dict[str, tuple[str, ...]] = {
    "robot": ("robot_state",),
    "target": ("target_state",),
    "estimate": ("target_state",),
    "input_true": ("input",),
    "input_estimate": ("input",),
    "Sigma": ("target_state", "target_state_col"),
    "Sigma_input": ("input", "input_col"),
    "control_values": ("control_component",),
    "measurements": ("measurement",),
}
#: The arrays whose ``units`` attribute is that of their components (the first of _AXES).
_UNITS_FROM_AXIS = frozenset(
    {
        "robot",
        "target",
        "estimate",
        "input_true",
        "input_estimate",
        "control_values",
        "measurements",
    }
)
_ATTRS: dict[str, dict[str, str]] = {
    "robot": {"long_name": "robot (sensor) state x_k"},
    "target": {"long_name": "true target state y_k"},
    "estimate": {"long_name": "filtered target estimate ŷ_k"},
    "input_true": {"long_name": "true unknown input d_k"},
    "input_estimate": {"long_name": "estimated unknown input d̂_k"},
    "Sigma": {"long_name": "filtered state error covariance Σ_k (eq. neat_update)"},
    "Sigma_input": {"long_name": "input error covariance Σᵈ_k (eq. neat_update)"},
    "logdet": {"long_name": "trajectory cost log det Σ_k (eq. problem_reduce)", "units": "1"},
    "planned_cost": {"long_name": "planner's predicted cost of its plan", "units": "1"},
    "lower_bound": {
        "long_name": "optimality certificate: lower bound on the optimal planned cost",
        "units": "1",
    },
    "plan_seconds": {"long_name": "planning wall time per step", "units": "s"},
    "nodes_expanded": {"long_name": "search-tree nodes expanded per planning step"},
    "in_range": {"long_name": "target within sensor range at the measurement z_{j+1}"},
    "controls": {"long_name": "index of the applied control u_j in the control set"},
    "control_values": {"long_name": "applied control u_j"},
    "measurements": {"long_name": "measurement z_{j+1}"},
}


#: The episode arrays that are per target: their axis after time is :data:`TARGET_DIM`
#: (:class:`~infoacq.sim.episode.EpisodeResult`).
PER_TARGET: frozenset[str] = frozenset(
    {
        "target",
        "estimate",
        "input_true",
        "input_estimate",
        "Sigma",
        "Sigma_input",
        "logdet",
        "in_range",
        "measurements",
    }
)
#: The dimension of the targets (size 1 in a one-target study).
TARGET_DIM = "target_index"


def target_count(ds: xr.Dataset) -> int:
    """The number of targets of a study dataset: the size of its :data:`TARGET_DIM` axis.

    Raises:
        ConfigError: ``ds`` has no target axis (a dataset of an earlier version not read
            by :func:`~infoacq.sim.store.load_results`; :func:`upgrade_dataset` converts it).
    """
    size = ds.sizes.get(TARGET_DIM)
    if size is None:
        raise ConfigError(
            f"the study results have no {TARGET_DIM} axis (results of an earlier version);"
            " read them with infoacq.sim.store.load_results, or convert them with"
            " infoacq.sim.dataset.upgrade_dataset"
        )
    return int(size)


class AxisLabels(NamedTuple):
    """A name and a unit (``""``: unknown) per component along one axis of the results."""

    names: tuple[str, ...]
    units: tuple[str, ...]


def _model_labels(model: Any, labels: type, names: str, units: str, size: int) -> AxisLabels | None:
    """``model``'s ``names`` and ``units`` (the members of the protocol ``labels`` it
    implements; no units: ``""`` each), or None when it does not implement ``labels``,
    declares no names, or they do not have ``size`` entries."""
    if not implements(model, labels):
        return None
    got_names = getattr(model, names)
    if got_names is None:
        return None
    got_units = getattr(model, units) or ("",) * len(got_names)
    if len(got_names) != size or len(got_units) != size:
        return None
    return AxisLabels(tuple(map(str, got_names)), tuple(map(str, got_units)))


def model_axes(robot: Any, sensor: Any, target: Any) -> dict[str, AxisLabels]:
    """The component names and units the models declare, by results axis.

    Read from the robot's :class:`~infoacq.models.robot.StateLabels` and
    :class:`~infoacq.models.robot.ControlLabels`, the sensor's
    :class:`~infoacq.models.sensor_protocol.MeasurementLabels` and the target's
    :class:`~infoacq.models.robot.StateLabels` and
    :class:`~infoacq.models.target.InputLabels`; an axis whose model declares none is left
    out (it gets generic names, ``robot_state0, ...``, and no units).
    """
    n_u = control_dim(robot)
    found = {
        "robot_state": _model_labels(
            robot, StateLabels, "state_names", "state_units", robot.state_dim
        ),
        "control_component": _model_labels(
            robot, ControlLabels, "control_names", "control_units", n_u
        ),
        "target_state": _model_labels(
            target, StateLabels, "state_names", "state_units", target.n_y
        ),
        "input": _model_labels(target, InputLabels, "input_names", "input_units", target.n_d),
        "measurement": _model_labels(
            sensor, MeasurementLabels, "measurement_names", "measurement_units", int(sensor.n_z)
        ),
    }
    return {axis: labels for axis, labels in found.items() if labels is not None}


def paper_axes() -> dict[str, AxisLabels]:
    """:func:`model_axes` of the paper's models (the robot, sensor and target defaults):
    the labels of a dataset assembled without any."""
    from ..models import RangeSensor, SpeedHeadingRobot, constant_velocity_target

    return model_axes(SpeedHeadingRobot(), RangeSensor(), constant_velocity_target())


def target_layout(target: Any) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """The indices of the position and of the velocity in ``target``'s state, as its model
    declares them (``position_index``, ``velocity_index``; no velocity: ``()``); those of
    the paper's target for a model that declares none. A study's results record them
    (attributes ``target_position_index``, ``target_velocity_index``)."""
    if not hasattr(target, "position_index"):
        return paper_layout()
    velocity = target.velocity_index
    return tuple(target.position_index), () if velocity is None else tuple(velocity)


def recorded_layout(ds: xr.Dataset) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """The position and velocity indices a study's results record (attributes
    ``target_position_index``, ``target_velocity_index``; the paper target's, from
    :func:`paper_layout`, where one is absent)."""
    paper = paper_layout()
    found = []
    for name, default in zip(
        ("target_position_index", "target_velocity_index"), paper, strict=True
    ):
        value = ds.attrs.get(name)
        found.append(default if value is None else tuple(int(v) for v in np.atleast_1d(value)))
    return found[0], found[1]


def paper_layout() -> tuple[tuple[int, ...], tuple[int, ...]]:
    """:func:`target_layout` of the paper's target: what results without the layout
    attributes hold."""
    from ..models import constant_velocity_target

    return target_layout(constant_velocity_target())


def _axis_labels(axes: Mapping[str, AxisLabels], dim: str, size: int) -> AxisLabels:
    """The labels of axis ``dim`` (``*_col`` as its base axis), generic when unknown."""
    base = dim.removesuffix("_col")
    labels = axes.get(base)
    if labels is not None and len(labels.names) == size:
        return labels
    return AxisLabels(tuple(f"{base}{i}" for i in range(size)), ("",) * size)


def units_text(units: Sequence[str]) -> str:
    """The ``units`` attribute of an array with components in ``units``: the distinct known
    units in order, comma-separated (``"m, m/s"``; ``""`` when none is known)."""
    return ", ".join(dict.fromkeys(u for u in units if u))


def assemble_dataset(
    runs: Sequence[Arrays],
    policies: Sequence[str],
    attrs: Mapping[str, Any] | None = None,
    *,
    filters: Sequence[str] | None = None,
    axes: Mapping[str, AxisLabels] | None = None,
) -> xr.Dataset:
    """Stack per-run arrays into one dataset with dims run × policy × step × component.

    Args:
        runs: for each run (in run order), ``{"<policy>/<key>": array}`` as returned by
            :func:`infoacq.sim.study.simulate_run`.
        policies: policy names (the ``policy`` coordinate).
        attrs: dataset attributes (e.g. the resolved config as TOML text).
        filters: each policy's filter, stored as the :data:`FILTER_COORD` coordinate along
            ``policy`` (left out when ``None``).
        axes: the component names and units of the models (:func:`model_axes`), by axis;
            default those of the paper's models (:func:`paper_axes`). Names become the
            axes' coordinates (the units their ``component_units`` attribute), and an
            array's ``units`` attribute lists its components' units (:func:`units_text`).

    Returns:
        A dataset whose variables are the episode arrays with leading dims ``(run, policy)``;
        a first axis of length ``T+1`` is ``step`` (k = 0..T), of length ``T`` is ``stage``
        (decision k = 0..T-1); other axes are named components with coordinates.
    """
    if not runs:
        raise ConfigError("a study needs at least one run; set study.runs >= 1")
    if filters is not None and len(filters) != len(policies):
        raise ConfigError(f"got {len(filters)} filters for the {len(policies)} policies")
    keys = sorted(
        split[1]
        for split in (split_key(k, policies) for k in runs[0])
        if split is not None and split[0] == policies[0]
    )
    for index, run in enumerate(runs):
        missing = [f"{p}/{k}" for p in policies for k in keys if f"{p}/{k}" not in run]
        if missing:
            raise ConfigError(
                f"run {index} lacks {missing[0]!r}, which run 0 has; move its run file away"
                " to compute it again"
            )
        for key in (k for k in keys if k in PER_TARGET):
            components = len(_AXES.get(key, ()))
            for name in (f"{p}/{key}" for p in policies):
                if np.ndim(run[name]) != components + 2:  # time, targets, components
                    raise ConfigError(
                        f"run {index}'s {name} has shape {np.shape(run[name])}: a per-target"
                        f" array has a time axis, a target axis ({TARGET_DIM}, size 1 with"
                        f" one target) and {components} component axes (upgrade_run"
                        " converts the arrays of an earlier version)"
                    )
    n_steps = max((runs[0][f"{policies[0]}/{k}"].shape or (0,))[0] for k in keys) - 1
    labels = paper_axes() if axes is None else axes
    units: dict[str, tuple[str, ...]] = {}
    data_vars: dict[str, Any] = {}
    coords: dict[str, Any] = {
        "run": np.arange(len(runs)),
        "policy": np.array(list(policies)),
        "step": np.arange(n_steps + 1),
        "stage": np.arange(n_steps),
    }
    if filters is not None:
        coords[FILTER_COORD] = ("policy", np.array([str(f) for f in filters]))
    for key in keys:
        stacked = np.stack([np.stack([r[f"{p}/{key}"] for p in policies]) for r in runs])
        shape = stacked.shape[2:]
        dims: list[str] = ["run", "policy"]
        rest = list(_AXES.get(key, ()))
        if key in PER_TARGET:  # time, targets, components
            rest.insert(0, TARGET_DIM)
        for axis, size in enumerate(shape):
            if axis == 0 and size == n_steps + 1:
                dims.append("step")
            elif axis == 0 and size == n_steps:
                dims.append("stage")
            else:
                dim = rest.pop(0) if rest else f"{key}_axis{axis}"
                dims.append(dim)
                if dim == TARGET_DIM:
                    coords.setdefault(dim, np.arange(size))
                elif dim not in coords:
                    found = _axis_labels(labels, dim, size)
                    coords[dim] = list(found.names)
                    units[dim] = found.units
        data_vars[key] = (dims, stacked, _array_attrs(key, dims, coords, units))
    import xarray as xr

    ds = xr.Dataset(data_vars, coords=coords, attrs=dict(attrs or {}))
    ds["step"].attrs["long_name"] = "time step k"
    ds["stage"].attrs["long_name"] = (
        "stage j: from step k = j to k = j + 1 (plan, u_j, d_j, z_{j+1})"
    )
    if filters is not None:
        ds[FILTER_COORD].attrs["long_name"] = "the policy's filter"
    for dim, found_units in units.items():
        if any(found_units):
            ds[dim].attrs["component_units"] = list(found_units)
    return ds


def _array_attrs(
    key: str,
    dims: Sequence[str],
    coords: Mapping[str, Any],
    units: Mapping[str, tuple[str, ...]],
) -> dict[str, str]:
    """The attributes of array ``key``: its long name (a control's lists its components)
    and, for the arrays of model components, the units of its component axis."""
    attrs = dict(_ATTRS.get(key, {}))
    component = _AXES.get(key, ("",))[0]
    if key == "control_values" and component in dims:
        attrs["long_name"] += f" ({', '.join(coords[component])})"
    if key in _UNITS_FROM_AXIS and component in units:
        text = units_text(units[component])
        if text:
            attrs["units"] = text
    return attrs


def upgrade_dataset(ds: xr.Dataset) -> xr.Dataset:
    """A dataset read from disk as this version assembles it.

    Two conversions, each for datasets of earlier versions (0.1.0 and since):

    * one written before datasets recorded each policy's filter gets its
      :data:`FILTER_COORD` coordinate from the resolved scenario saved as TOML text in its
      attributes (``config_toml``); a policy it does not name gets ``""`` (unknown);
    * one of a one-target study, whose per-target variables (:data:`PER_TARGET`) have no
      target axis, gets one (:data:`TARGET_DIM`, size 1) after their time axis.

    A dataset of this version is returned as it is.
    """
    return _with_target_axis(_with_filters(ds))


def upgrade_run(arrays: Arrays, policies: Sequence[str]) -> Arrays:
    """One run's arrays (``{"<policy>/<array>": array}``) as this version's episodes return
    them: a per-target array (:data:`PER_TARGET`) of the one-target layout of earlier
    versions, without a target axis, gets one of size 1 after its time axis. Other arrays,
    and those of this version, are returned as they are."""
    out = dict(arrays)
    for key, value in arrays.items():
        split = split_key(key, policies)
        if split is not None and _lacks_target_axis(split[1], np.ndim(value) - 1):
            out[key] = np.expand_dims(value, 1)
    return out


def _lacks_target_axis(name: str, components: int) -> bool:
    """Whether an array ``name`` with ``components`` axes after its time axis is a
    per-target array without a target axis (the one-target layout of earlier versions)."""
    return name in PER_TARGET and components == len(_AXES.get(name, ()))


def _with_filters(ds: xr.Dataset) -> xr.Dataset:
    """``ds`` with its :data:`FILTER_COORD` coordinate (:func:`upgrade_dataset`)."""
    if FILTER_COORD in ds.coords:
        return ds
    try:
        config = read_toml(str(ds.attrs.get("config_toml", "")), "config_toml")
    except ConfigError:
        config = {}
    found = {
        str(p["name"]): str(p.get("filter", ""))
        for p in config.get("policies", [])
        if isinstance(p, dict) and "name" in p
    }
    names = [found.get(str(p), "") for p in ds["policy"].values]
    return ds.assign_coords({FILTER_COORD: ("policy", np.array(names))})


#: The dimensions of a results variable that are not its components.
_LEADING_DIMS = ("run", "policy", "step", "stage")


def _with_target_axis(ds: xr.Dataset) -> xr.Dataset:
    """``ds`` with a target axis of size 1 on the per-target variables that have none
    (:func:`upgrade_dataset`)."""
    old = [
        str(name)
        for name, da in ds.data_vars.items()
        if _lacks_target_axis(str(name), len([d for d in da.dims if d not in _LEADING_DIMS]))
    ]
    if not old:
        return ds
    upgraded = ds.assign(
        {name: ds[name].expand_dims({TARGET_DIM: 1}, axis=_time_axis(ds[name]) + 1) for name in old}
    )
    return upgraded.assign_coords({TARGET_DIM: np.arange(1)})


def _time_axis(da: xr.DataArray) -> int:
    """The position of ``da``'s time dimension (``step`` or ``stage``)."""
    return next(i for i, d in enumerate(da.dims) if d in ("step", "stage"))
