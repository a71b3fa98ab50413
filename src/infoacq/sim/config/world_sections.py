"""The world's sections: ``[[clouds]]`` (regions that slow the robot and raise the
measurement noise), ``[map]`` (an occupancy grid) and ``[[obstacles]]`` (polygons).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, cast

from ...errors import ConfigError
from ...models.obstacle_map import check_polygon
from ...models.occupancy_grid import DEFAULT_OCCUPIED_THRESHOLD
from ...models.registry import REGIONS
from ...models.world import Region
from .schema import join, key, model_errors

__all__ = [
    "CloudConfig",
    "MapConfig",
    "ObstacleConfig",
]


# --------------------------------------------------------------------------------------------
# [[clouds]]
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class CloudConfig:
    """One ``[[clouds]]`` entry: a region of :data:`~infoacq.models.registry.REGIONS`
    (a rectangle ``lower, upper`` or a disc ``center, radius``)."""

    shape: str | None = key(
        None,
        kind="str",
        choices=lambda: tuple(REGIONS),
        doc="region type (default: from the keys given)",
    )
    lower: tuple[float, float] | None = key(
        None, kind="floats", length=2, doc="rectangle: lower corner"
    )
    upper: tuple[float, float] | None = key(
        None, kind="floats", length=2, doc="rectangle: upper corner"
    )
    center: tuple[float, float] | None = key(None, kind="floats", length=2, doc="disc: centre")
    radius: float | None = key(None, kind="float", low=0.0, low_open=True, doc="disc: radius")

    def validate(self, path: str) -> CloudConfig:
        """The shape (inferred from the keys if not given) and its keys, all present."""
        given = {s: [n for n in self._names(s) if getattr(self, n) is not None] for s in REGIONS}
        forms = [s for s in REGIONS if given[s]]
        if len(forms) > 1 or (self.shape is not None and forms and forms != [self.shape]):
            raise ConfigError(
                f"{path}: a cloud is a rectangle (lower, upper) or a disc (center, radius),"
                " not both"
            )
        shape = self.shape or (forms[0] if forms else next(iter(REGIONS)))
        for name in self._names(shape):
            if getattr(self, name) is None:
                raise ConfigError(f"{path}.{name}: required key is missing; add it")
        cloud = dataclasses.replace(self, shape=shape)
        if shape == "rectangle":
            lo, hi = cast(tuple[float, float], cloud.lower), cast(tuple[float, float], cloud.upper)
            if hi[0] <= lo[0] or hi[1] <= lo[1]:
                raise ConfigError(
                    f"{path}.upper: must exceed lower {list(lo)} in both coordinates; got"
                    f" {list(hi)}"
                )
        return cloud

    @staticmethod
    def _names(shape: str) -> tuple[str, ...]:
        """The keys of region type ``shape`` (its model's constructor fields)."""
        return tuple(f.name for f in dataclasses.fields(REGIONS[shape]))

    def region(self) -> Region:
        """The :mod:`infoacq.models.world` region."""
        shape = self.shape or "rectangle"
        region: Region = REGIONS[shape](**{n: getattr(self, n) for n in self._names(shape)})
        return region

    def to_dict(self) -> dict[str, Any]:
        """The entry as written in TOML (with its ``shape``)."""
        return self.region().to_dict()


# --------------------------------------------------------------------------------------------
# [map] and [[obstacles]]
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class MapConfig:
    """``[map]``: an occupancy grid loaded from a file
    (:func:`~infoacq.models.occupancy_grid.load_occupancy_grid`): ``.npy`` (nonzero cells occupied,
    row 0 lowest) or ``.png`` (pixels darker than ``occupied_threshold`` occupied, the
    picture's top row the highest). Cell ``[i, j]`` (row, column) covers
    ``[ox + j r, ox + (j+1) r] × [oy + i r, oy + (i+1) r]``; outside the grid is free."""

    file: str = key(
        "",
        kind="str",
        doc="occupancy grid, .npy or .png, relative to the scenario file (empty: no grid)",
    )
    resolution: float = key(
        1.0,
        kind="float",
        low=0.0,
        low_open=True,
        hint="metres per grid cell",
        doc="metres per grid cell (r)",
    )
    origin: tuple[float, float] = key(
        (0.0, 0.0),
        kind="floats",
        length=2,
        doc="world coordinates [ox, oy] of the grid's lower-left corner",
    )
    occupied_threshold: float = key(
        DEFAULT_OCCUPIED_THRESHOLD,
        kind="float",
        low=0.0,
        low_open=True,
        high=1.0,
        hint="a grey level",
        doc="PNG: pixels with grey level (0 black .. 1 white) below this are occupied",
    )


@dataclass(frozen=True, kw_only=True)
class ObstacleConfig:
    """One ``[[obstacles]]`` entry: a simple polygon (convex or not), its vertices in
    boundary order."""

    vertices: tuple[tuple[float, ...], ...] = key(
        kind="matrix",
        length=2,
        required=True,
        missing="add vertices = [[x, y], ...] (at least 3)",
        doc="the polygon's vertices [[x, y], ...] in boundary order (either direction)",
    )

    def validate(self, path: str) -> None:
        """A simple polygon: no repeated vertex, no crossing edges."""
        model_errors(path, lambda: check_polygon(join(path, "vertices"), self.vertices))
