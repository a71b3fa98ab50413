"""Obstacle maps: polygons and occupancy grids, with batched collision and visibility tests.

An :class:`ObstacleMap` holds polygon obstacles (simple polygons, convex or not) and/or an
occupancy grid (:mod:`infoacq.models.occupancy_grid`: its cell convention and file loading).
Every obstacle is a **closed** set: a path that touches an obstacle's boundary (a polygon's
edge or vertex, a grid cell's edge or corner) is blocked, and a point on the boundary is
contained. The tests are exact up to floating-point rounding (the compiled kernels of
:mod:`infoacq.models.geometry`):

* polygons: segment–edge intersection by orientation tests (collinear overlaps included) and
  closed point-in-polygon (boundary or crossing number); a ``margin`` is the exact Euclidean
  distance from the path to the polygon;
* occupancy grid: an exact traversal of every cell the closed segment meets (the cells of
  each column the segment crosses, from the segment's height range in that column — the
  "supercover" of the segment; passing through a cell's corner or along its edge counts as
  touching it); with a ``margin`` the candidates are the cells met by the segment's square
  of half-width ``margin`` and each is kept only if its exact distance to the segment is
  ``<= margin``.

:func:`admissible_controls` applies a map to a robot's swept paths.
"""

from __future__ import annotations

import base64
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._parallel import halves
from .._validate import FloatArray, implements
from ..errors import ModelError
from .geometry import BoolArray, paths_blocked, self_intersection
from .occupancy_grid import DEFAULT_OCCUPIED_THRESHOLD, check_grid, load_occupancy_grid
from .robot import AdmissibleControls, SweptPath

__all__ = ["ObstacleMap", "admissible_controls", "check_polygon"]


def _finite_points(name: str, value: Any) -> FloatArray:
    try:
        p = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ModelError(
            f"{name} must be numeric points of shape (..., 2); got {type(value).__name__}"
        ) from None
    if p.ndim < 1 or p.shape[-1] != 2:
        raise ModelError(f"{name} must have shape (..., 2) (planar points); got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ModelError(f"{name} contains NaN or infinite coordinates; pass finite values")
    return p


def check_polygon(name: str, value: Any) -> FloatArray:
    """A read-only ``(V, 2)`` copy of the vertices of a simple polygon (a closing repeat of
    the first vertex dropped).

    Raises:
        ModelError: naming ``name`` if there are fewer than 3 vertices, a coordinate is not
            finite, a vertex repeats, or two edges meet other than at a shared vertex.
    """
    try:
        v = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ModelError(
            f"{name} must be a list of [x, y] vertices; got {type(value).__name__}"
        ) from None
    if v.ndim != 2 or v.shape[1] != 2:
        raise ModelError(f"{name} must be a list of [x, y] vertices; got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ModelError(f"{name} contains NaN or infinite coordinates; pass finite values")
    if v.shape[0] >= 2 and np.array_equal(v[0], v[-1]):
        v = v[:-1]  # a closed ring: the first vertex repeated at the end
    if v.shape[0] < 3:
        raise ModelError(f"{name} needs at least 3 vertices (a polygon); got {v.shape[0]}")
    repeated = np.flatnonzero(np.all(v == np.roll(v, -1, axis=0), axis=1))
    if repeated.size:
        raise ModelError(
            f"{name} repeats vertex {int(repeated[0])} ({v[repeated[0]].tolist()}); drop the"
            " duplicate"
        )
    a, b = self_intersection(np.ascontiguousarray(v))
    if a >= 0:
        raise ModelError(
            f"{name} is self-intersecting (edges {a} and {b} meet); give a simple polygon"
            " with its vertices in boundary order (split a crossing shape into several)"
        )
    v.setflags(write=False)
    return v


_EMPTY_GRID = np.zeros((0, 0), dtype=np.bool_)


@dataclass(frozen=True, eq=False)
class ObstacleMap:
    """Obstacles of the environment: simple polygons and/or an occupancy grid.

    ``ObstacleMap()`` is the empty map (``len(m) == 0``, ``m.is_empty``): nothing is
    blocked and planners skip every check. All tests are batched over leading axes.

    Attributes:
        polygons: simple polygons (convex or not), each an ``(V, 2)`` array of vertices in
            boundary order (either orientation), ``V >= 3``.
        grid: an occupancy grid ``(rows, columns)`` (True = occupied) or None; ``grid[i, j]``
            is the closed cell ``[ox + j r, ox + (j+1) r] × [oy + i r, oy + (i+1) r]``.
        resolution: ``r``, metres per grid cell (> 0).
        origin: ``(ox, oy)``, world coordinates of the grid's lower-left corner.
    """

    polygons: tuple[FloatArray, ...] = ()
    grid: BoolArray | None = None
    resolution: float = 1.0
    origin: tuple[float, float] = (0.0, 0.0)
    _packed: tuple[Any, ...] = field(init=False, repr=False, compare=False, default=())

    def __post_init__(self) -> None:
        if not isinstance(self.polygons, tuple | list):
            raise ModelError(
                "ObstacleMap.polygons must be a tuple of (V, 2) vertex arrays; got"
                f" {type(self.polygons).__name__}"
            )
        polygons = tuple(
            check_polygon(f"obstacles[{i}].vertices", v) for i, v in enumerate(self.polygons)
        )
        try:
            r = float(self.resolution)
        except (TypeError, ValueError):
            raise ModelError(
                f"map.resolution must be a number (metres per cell); got {self.resolution!r}"
            ) from None
        if not (math.isfinite(r) and r > 0):
            raise ModelError(
                f"map.resolution must be > 0 (metres per grid cell, e.g. 0.05); got"
                f" {self.resolution!r}"
            )
        origin = _finite_points("map.origin", self.origin)
        if origin.shape != (2,):
            raise ModelError(f"map.origin must be [x, y]; got shape {origin.shape}")
        grid = None if self.grid is None else check_grid(self.grid)
        object.__setattr__(self, "polygons", polygons)
        object.__setattr__(self, "grid", grid)
        object.__setattr__(self, "resolution", r)
        object.__setattr__(self, "origin", (float(origin[0]), float(origin[1])))
        if polygons:
            verts = np.ascontiguousarray(np.concatenate(polygons))
            sizes = [len(v) for v in polygons]
            offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
            boxes = np.array([[*v.min(axis=0), *v.max(axis=0)] for v in polygons])
        else:
            verts, offsets, boxes = np.zeros((0, 2)), np.zeros(1, np.int64), np.zeros((0, 4))
        packed_grid = _EMPTY_GRID if grid is None or not grid.any() else grid
        object.__setattr__(
            self,
            "_packed",
            (verts, offsets, boxes, packed_grid, r, float(origin[0]), float(origin[1])),
        )

    @classmethod
    def from_file(
        cls,
        path: str | os.PathLike[str],
        *,
        resolution: float,
        origin: Any = (0.0, 0.0),
        occupied_threshold: float = DEFAULT_OCCUPIED_THRESHOLD,
        polygons: tuple[Any, ...] = (),
    ) -> ObstacleMap:
        """A map whose grid is loaded by :func:`load_occupancy_grid` (``.npy`` or ``.png``)."""
        grid = load_occupancy_grid(path, occupied_threshold)
        return cls(polygons=polygons, grid=grid, resolution=resolution, origin=origin)

    def __len__(self) -> int:
        """The number of obstacles: polygons plus occupied grid cells."""
        cells = 0 if self.grid is None else int(np.count_nonzero(self.grid))
        return len(self.polygons) + cells

    @property
    def is_empty(self) -> bool:
        """Whether nothing is an obstacle (no polygon, no occupied cell)."""
        return len(self.polygons) == 0 and self._packed[3].shape[0] == 0

    @property
    def grid_extent(self) -> tuple[float, float, float, float] | None:
        """``(x_lo, x_hi, y_lo, y_hi)`` of the grid in world coordinates (None without one),
        e.g. the ``extent`` of ``imshow(grid, origin="lower")``."""
        if self.grid is None:
            return None
        rows, cols = self.grid.shape
        ox, oy = self.origin
        r = self.resolution
        return (ox, ox + cols * r, oy, oy + rows * r)

    def to_dict(self) -> dict[str, Any]:
        """The map as plain JSON-ready data (the grid's bits packed, base64); inverse of
        :meth:`from_dict`."""
        out: dict[str, Any] = {"polygons": [v.tolist() for v in self.polygons]}
        if self.grid is not None:
            bits = np.packbits(self.grid, axis=None)
            out["grid"] = {
                "shape": list(self.grid.shape),
                "bits": base64.b64encode(bits.tobytes()).decode("ascii"),
                "resolution": self.resolution,
                "origin": list(self.origin),
            }
        return out

    @classmethod
    def from_dict(cls, data: Any) -> ObstacleMap:
        """The map :meth:`to_dict` wrote.

        Raises:
            ModelError: if ``data`` is not such a dictionary.
        """
        try:
            polygons = tuple(np.array(v, dtype=np.float64) for v in data.get("polygons", []))
            g = data.get("grid")
            if g is None:
                return cls(polygons=polygons)
            rows, cols = (int(n) for n in g["shape"])
            bits = np.frombuffer(base64.b64decode(g["bits"]), dtype=np.uint8)
            grid = np.unpackbits(bits, count=rows * cols).reshape(rows, cols).astype(bool)
            return cls(polygons, grid, float(g["resolution"]), tuple(g["origin"]))
        except (AttributeError, KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"not an obstacle map written by ObstacleMap.to_dict: {exc}") from None

    def path_blocked(self, points: Any, margin: float = 0.0) -> BoolArray:
        """Whether the polyline through ``points: (..., P, 2)``, or any point within
        ``margin`` of it, touches an obstacle; returns ``(...)`` booleans (``P = 1``: a
        single point)."""
        p = _finite_points("path points", points)
        if p.ndim < 2 or p.shape[-2] < 1:
            raise ModelError(f"path points must have shape (..., P, 2), P >= 1; got {p.shape}")
        m = float(margin)
        if not (math.isfinite(m) and m >= 0):
            raise ModelError(f"path margin must be a finite number >= 0; got {margin!r}")
        lead = p.shape[:-2]
        if self.is_empty:
            return np.zeros(lead, dtype=bool)
        flat = np.ascontiguousarray(p.reshape(-1, p.shape[-2], 2))
        out = np.zeros(flat.shape[0], dtype=bool)
        packed = self._packed
        kernel: Any = paths_blocked
        halves(
            lambda lo, hi: kernel(flat, m, *packed, out, lo, hi),
            flat.shape[0],
            work=flat.shape[0] * flat.shape[1],
        )
        return out.reshape(lead)

    def contains(self, points: Any) -> BoolArray:
        """Whether ``points: (..., 2)`` lie in an obstacle (closed: boundaries included)."""
        p = _finite_points("points", points)
        return self.path_blocked(p[..., None, :])

    def visible(self, a: Any, b: Any) -> BoolArray:
        """Line of sight: whether the closed segment ``a -> b`` (``(..., 2)`` each, broadcast)
        touches no obstacle; returns ``(...)`` booleans."""
        pa = _finite_points("line-of-sight start", a)
        pb = _finite_points("line-of-sight end", b)
        pa, pb = np.broadcast_arrays(pa, pb)
        return ~self.path_blocked(np.stack([pa, pb], axis=-2))


def admissible_controls(robot: Any, obstacles: ObstacleMap, x: Any) -> BoolArray:
    """Which controls are admissible at robot states ``x: (..., n_x)``: those whose swept
    path over one step (:meth:`~infoacq.models.robot.SweptPath.swept_path`) is not blocked
    by ``obstacles`` (or, for a robot with its own
    :class:`~infoacq.models.robot.AdmissibleControls`, e.g. a team, what that says).

    Returns:
        ``(..., m)`` booleans, one per control of ``robot.controls`` (all True on an empty
        map, without asking the robot).

    Raises:
        ModelError: if the map is not empty and the robot has no ``swept_path``.
    """
    x = np.asarray(x, dtype=np.float64)
    m = int(np.asarray(robot.controls).shape[0])
    if obstacles.is_empty:
        return np.ones((*x.shape[:-1], m), dtype=bool)
    if implements(robot, AdmissibleControls):  # it decides itself (a team: every path)
        return np.asarray(robot.admissible_controls(obstacles, x), dtype=bool)
    if not implements(robot, SweptPath):
        raise ModelError(
            f"robot {type(robot).__name__} has no swept_path(x), which a map with obstacles"
            " needs to check its controls; implement the SweptPath protocol or use an empty"
            " map"
        )
    points, margin = robot.swept_path(x)
    return ~obstacles.path_blocked(points, margin)
