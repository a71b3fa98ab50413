"""A map as ttenv sees it: its cells, its wall test with a margin, and its closest-obstacle
ray scan (``coco66/ttenv``, ``ttenv/maps/map_utils.py``), for the port of its targets.

ttenv's world is a box ``[lower, upper]`` (its ``mapmin``, ``mapmax``) of square cells of
side ``r`` (``mapres``), with an occupancy grid or none (its "empty" maps). Its conventions,
kept here to the bit because they decide where its targets bounce:

* **Cells.** Point ``p`` is in cell ``round((p − lower)/r − 0.5)`` with ``round`` half away
  from zero (``se2_to_cell``, ``map_utils.py:52-55``, ``round`` l. 16-20), so cell ``c``
  covers ``[c r, (c + 1) r)`` from ``lower``; its centre is ``(c + 0.5) r + lower``
  (``cell_to_se2``, l. 57-58). The grid's row is the ``y`` index from the bottom and its
  column the ``x`` index (``map_linear[cx + mapdim[0] cy]``, l. 64): infoacq's convention
  (:mod:`~infoacq.models.occupancy_grid`), with the grid's origin at ``lower``.
* **Wall test** (:func:`is_collision`, ``is_collision``/``in_bound``, l. 72-96): a point is
  in collision if it lies outside the box shrunk by ``margin`` (closed bounds), or, with a
  grid, if any cell of the ``2n × 2n`` window ``[c − n, c + n − 1]`` (each axis, indices
  clipped to the grid, ``n = ceil(margin / r)``) around its cell ``c`` (clipped to the last
  cell) is occupied: a Chebyshev clearance of about ``margin``, one cell less above and to
  the right. ``margin = 0`` tests the one cell (outside the grid counts as occupied).
* **Rays** (:func:`bresenham_rays`, ``bresenham2D``, l. 291-333): from the start cell to the
  end cell, every cell of the major axis (the longer of ``|Δx|, |Δy|``; ``|Δx|`` on a tie)
  once, end cells included; the minor offset after ``i`` steps of ``L`` with ``s`` minor
  steps in all is ``ceil((i s − ⌊L/2⌋) / L)`` (the closed form of ttenv's cumulative sum of
  ``diff(mod(⌊L/2⌋ − i s, L)) ≥ 0``).
* **Closest obstacle** (:func:`closest_obstacle`, ``get_closest_obstacle``, l. 153-190):
  rays at the angles ``arange(−fov/2, fov/2, angle_step)`` from the heading, each from the
  pose's cell (``se2_to_cell``, half away from zero) to the cell of the point ``r_max``
  along it (``se2_to_cell_batch``: ``np.round``, half to even), walked from the start to
  the first cell that blocks: with a grid, a cell occupied or outside the grid
  (``is_collision_ray_cell``, l. 60-70); without, a cell whose **centre** lies outside the
  shrunk box. The answer is the smallest distance from the pose to such a cell's centre
  over the rays, if it is below ``r_max`` (the first ray on a tie), with that ray's angle;
  ``None`` if no ray finds one.
* **Swept cells** (:func:`seen_cells`, ``update_visit_freq_map``, l. 192-219): the same
  rays (the sensor's 120°, 10 m), each walked up to its first blocking cell, that one
  excluded: the cells ttenv's evaluation adds to its visit map (grid maps only).

The scan walks all rays at once. A ray is walked no further than the box is long in cells
(plus two): from a start inside the grid (or with its cell centre in the shrunk box) every
ray has met a blocking cell by then, and from any other start the first cell blocks, so the
answer is ttenv's, bit for bit (the same floating-point operations in the same order, cell
indices in 64-bit integers where ttenv's are 16-bit, which no map of ttenv's size reaches).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validate import FloatArray
from ..errors import ModelError
from .obstacle_map import ObstacleMap
from .occupancy_grid import BoolArray

__all__ = [
    "TTEnvMap",
    "bresenham_rays",
    "closest_obstacle",
    "is_blocked",
    "is_collision",
    "ray_angles",
    "seen_cells",
    "start_cell",
]

IntArray = NDArray[np.int64]

#: ttenv's angle between two rays of the closest-obstacle scan, rad
#: (``get_closest_obstacle(..., ang_res=0.05)``, ``map_utils.py:153``).
ANGLE_STEP = 0.05


@dataclass(frozen=True, eq=False)
class TTEnvMap:
    """ttenv's map: the box ``[lower, upper]``, the cell size, the wall margin and an
    occupancy grid (``grid[cy, cx]``, True = occupied) or None (an "empty" map: the box
    alone).

    Attributes:
        lower: ``(x, y)`` of the box's lower-left corner (ttenv's ``mapmin``), m.
        upper: ``(x, y)`` of its upper-right corner (``mapmax``), m.
        resolution: the side of a cell (``mapres``), m.
        margin: the clearance of the wall test (``margin2wall``), m.
        grid: ``(rows, columns)`` occupancy with its lower-left corner at ``lower``, or None.
    """

    lower: tuple[float, float]
    upper: tuple[float, float]
    resolution: float
    margin: float
    grid: BoolArray | None = None

    def __post_init__(self) -> None:
        lo = np.asarray(self.lower, dtype=np.float64)
        hi = np.asarray(self.upper, dtype=np.float64)
        if lo.shape != (2,) or hi.shape != (2,) or not np.isfinite([*lo, *hi]).all():
            raise ModelError(
                f"the ttenv map box must be finite [x_lo, y_lo] and [x_hi, y_hi]; got"
                f" {self.lower!r}, {self.upper!r}"
            )
        if not (lo < hi).all():
            raise ModelError(
                f"the ttenv map box must have x_lo < x_hi and y_lo < y_hi; got lower"
                f" {lo.tolist()}, upper {hi.tolist()}"
            )
        r, m = float(self.resolution), float(self.margin)
        if not (math.isfinite(r) and r > 0):
            raise ModelError(f"the ttenv map's cell size must be > 0 m; got {self.resolution!r}")
        if not (math.isfinite(m) and m >= 0):
            raise ModelError(f"the ttenv map's wall margin must be >= 0 m; got {self.margin!r}")
        object.__setattr__(self, "lower", (float(lo[0]), float(lo[1])))
        object.__setattr__(self, "upper", (float(hi[0]), float(hi[1])))
        object.__setattr__(self, "resolution", r)
        object.__setattr__(self, "margin", m)

    @classmethod
    def of(
        cls,
        obstacles: ObstacleMap,
        margin: float,
        box: tuple[float, float, float, float] | None = None,
        resolution: float | None = None,
    ) -> TTEnvMap:
        """The ttenv map of an infoacq map: its grid with the grid's extent as the box and
        its cell size, or, without a grid, the ``box`` ``(x_lo, y_lo, x_hi, y_hi)`` of cells
        of side ``resolution`` (ttenv's empty maps).

        Raises:
            ModelError: for polygon obstacles (ttenv has none), a ``box`` or ``resolution``
                other than the grid's, or no grid and no ``box`` and ``resolution``.
        """
        if obstacles.polygons:
            raise ModelError(
                "the ttenv target moves on an occupancy grid or in a box; the map has polygon"
                " obstacles, which ttenv does not have (draw them into the grid)"
            )
        if obstacles.grid is None:
            if box is None or resolution is None:
                raise ModelError(
                    "the ttenv target needs the map's box and cell size: give a [map] grid, or"
                    " box = [x_lo, y_lo, x_hi, y_hi] and cell_size (ttenv's empty maps)"
                )
            return cls((box[0], box[1]), (box[2], box[3]), resolution, margin)
        x_lo, x_hi, y_lo, y_hi = obstacles.grid_extent or (0.0, 0.0, 0.0, 0.0)
        extent = (x_lo, y_lo, x_hi, y_hi)
        if box is not None and not np.allclose(box, extent, rtol=0.0, atol=1e-9):
            raise ModelError(
                f"the ttenv target's box {list(box)} is not the map grid's extent"
                f" {list(extent)}; leave box out with a [map] grid (ttenv's box is its grid)"
            )
        if resolution is not None and not math.isclose(
            resolution, obstacles.resolution, rel_tol=0.0, abs_tol=1e-12
        ):
            raise ModelError(
                f"the ttenv target's cell_size {resolution} is not the map grid's resolution"
                f" {obstacles.resolution}; leave cell_size out with a [map] grid"
            )
        return cls((x_lo, y_lo), (x_hi, y_hi), obstacles.resolution, margin, grid=obstacles.grid)

    @property
    def max_cells(self) -> int:
        """The longest walk a ray needs: the box's longer side in cells, plus two."""
        extent = max(self.upper[0] - self.lower[0], self.upper[1] - self.lower[1])
        return math.ceil(extent / self.resolution) + 2

    def in_bound(self, points: Any) -> BoolArray:
        """Whether ``points: (..., 2)`` lie in the box shrunk by the margin (closed;
        ``in_bound``, ``map_utils.py:92-96``)."""
        p = np.asarray(points, dtype=np.float64)
        x, y, m = p[..., 0], p[..., 1], self.margin
        (x_lo, y_lo), (x_hi, y_hi) = self.lower, self.upper
        out = ~((x < x_lo + m) | (x > x_hi - m) | (y < y_lo + m) | (y > y_hi - m))
        return np.asarray(out)

    def centres(self, cells: IntArray) -> FloatArray:
        """The centres ``(c + 0.5) r + lower`` of cells ``(..., 2)`` (``cell_to_se2``)."""
        return (cells + 0.5) * self.resolution + np.asarray(self.lower)

    def blocking(self, cells: IntArray) -> BoolArray:
        """Whether cells ``(..., 2)`` stop a ray: with a grid, occupied or outside it
        (``is_collision_ray_cell``); without, their centre outside the shrunk box."""
        if self.grid is None:
            return ~self.in_bound(self.centres(cells))
        rows, cols = self.grid.shape
        cx, cy = cells[..., 0], cells[..., 1]
        inside = np.asarray((cx >= 0) & (cy >= 0) & (cx < cols) & (cy < rows))
        occupied = self.grid[np.clip(cy, 0, rows - 1), np.clip(cx, 0, cols - 1)]
        return np.asarray(~inside | occupied)


def _round_half_away(x: FloatArray) -> IntArray:
    """ttenv's ``round`` (``map_utils.py:16-20``): ``int(x + 0.5)`` for ``x >= 0``, else
    ``int(x − 0.5)`` (truncation toward zero)."""
    return np.where(x >= 0, np.trunc(x + 0.5), np.trunc(x - 0.5)).astype(np.int64)


def start_cell(world: TTEnvMap, point: Any) -> IntArray:
    """The cell ``(cx, cy)`` of ``point: (..., 2)`` (``se2_to_cell``: half away from zero)."""
    p = np.asarray(point, dtype=np.float64)[..., :2]
    return _round_half_away((p - np.asarray(world.lower)) / world.resolution - 0.5)


def is_blocked(world: TTEnvMap, start: Any, end: Any) -> bool:
    """ttenv's line-of-sight test (``is_blocked``, ``map_utils.py:106-117``): whether a cell
    of the Bresenham line from ``start``'s cell to ``end``'s (both ``se2_to_cell``, both
    included) is occupied or outside the grid; never on a map without a grid."""
    if world.grid is None:
        return False
    first, last = start_cell(world, start), start_cell(world, end)
    cells, counts = bresenham_rays(first, last[None, :], 1 << 62)
    return bool(world.blocking(cells[0, : int(counts[0])]).any())


def ray_angles(fov: float, angle_step: float = ANGLE_STEP) -> FloatArray:
    """The scan's ray angles from the heading: ``arange(−fov/2, fov/2, angle_step)``
    (``map_utils.py:159``; 42 rays for 120°, 126 for 2π)."""
    return np.arange(-0.5 * fov, 0.5 * fov, angle_step)


def bresenham_rays(start: IntArray, ends: IntArray, max_cells: int) -> tuple[IntArray, IntArray]:
    """The cells of ttenv's Bresenham rays from cell ``start: (2,)`` to cells
    ``ends: (J, 2)`` (``bresenham2D``, ``map_utils.py:291-333``; module docstring).

    Returns:
        ``cells: (J, K, 2)``, the first ``K = min(max_cells, longest + 1)`` cells of each
        ray in walking order, and ``counts: (J,)``, how many of them a ray has (its
        ``L + 1`` cells, at most ``K``); cells past a ray's count repeat its last.
    """
    s = np.asarray(start, dtype=np.int64)
    e = np.asarray(ends, dtype=np.int64)
    delta = e - s
    dx, dy = np.abs(delta[:, 0]), np.abs(delta[:, 1])
    steep = dy > dx
    major_len = np.where(steep, dy, dx)
    minor_len = np.where(steep, dx, dy)
    k_cells = int(min(max_cells, int(major_len.max(initial=0)) + 1))
    counts = np.minimum(major_len + 1, k_cells)
    i = np.minimum(np.arange(k_cells)[None, :], major_len[:, None])  # (J, K)
    length = np.maximum(major_len, 1)[:, None]
    half = (major_len // 2)[:, None]
    offset = -((half - i * minor_len[:, None]) // length)  # ceil((i s − ⌊L/2⌋) / L)
    sign = np.where(delta >= 0, 1, -1)  # ttenv: ascending if start <= end
    step_x = np.where(steep[:, None], offset, i) * sign[:, 0:1]
    step_y = np.where(steep[:, None], i, offset) * sign[:, 1:2]
    cells = np.stack([s[0] + step_x, s[1] + step_y], axis=-1)
    return cells, counts


def _sensor_rays(
    world: TTEnvMap, pose: Any, fov: float, r_max: float, angle_step: float
) -> tuple[FloatArray, FloatArray, IntArray, BoolArray, BoolArray]:
    """The rays of a scan from ``pose`` (``map_utils.py:159-167``, ``198-203``): the ray
    angles ``(J,)``, the position ``(2,)``, the cells ``(J, K, 2)``, which of them belong to
    their ray ``(J, K)`` and which of those block ``(J, K)``."""
    odom = np.asarray(pose, dtype=np.float64)
    p = odom[:2]
    angles = ray_angles(fov, angle_step)
    theta = odom[-1]
    rotation = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    reach = r_max * np.array([np.cos(angles), np.sin(angles)])
    ends = rotation @ reach + p[:, np.newaxis]  # coord_change2g(...) + odom[:2]
    lower = np.asarray(world.lower)
    end_cells = np.round((ends.T - lower) / world.resolution - 0.5).astype(np.int64)
    cells, counts = bresenham_rays(start_cell(world, p), end_cells, world.max_cells)
    on_ray = np.arange(cells.shape[1])[None, :] < counts[:, None]
    return angles, p, cells, on_ray, world.blocking(cells) & on_ray


def closest_obstacle(
    world: TTEnvMap,
    pose: Any,
    fov: float,
    r_max: float,
    angle_step: float = ANGLE_STEP,
) -> tuple[float, float] | None:
    """ttenv's closest obstacle from ``pose = (x, y, θ)``: ``(distance, angle)`` of the
    nearest blocking cell's centre found by the rays of ``fov`` (rad) up to ``r_max`` (m),
    the angle from the heading, or None (``get_closest_obstacle``; module docstring).

    Args:
        world: the map.
        pose: ``(x, y, θ)`` (the heading is the last entry, as ttenv's ``odom[-1]``).
        fov: the scan's angular width, rad (ttenv: the sensor's ``120/180 π``, or ``2π``
            for its targets).
        r_max: the rays' length, m (ttenv: the sensor's 10, or 1000 for its targets).
        angle_step: the angle between two rays, rad.
    """
    angles, p, cells, _, stops = _sensor_rays(world, pose, fov, r_max, angle_step)
    hit = stops.any(axis=1)
    if not hit.any():
        return None
    first = np.argmax(stops, axis=1)
    found = cells[np.arange(len(first)), first]
    distance = np.sqrt(np.sum(np.square(world.centres(found) - p), axis=-1))
    distance = np.where(hit, distance, np.inf)
    j = int(np.argmin(distance))  # the first ray on a tie, as ttenv's strict "<"
    if not distance[j] < r_max:
        return None
    return float(distance[j]), float(angles[j])


def seen_cells(
    world: TTEnvMap,
    pose: Any,
    fov: float,
    r_max: float,
    angle_step: float = ANGLE_STEP,
) -> BoolArray:
    """The grid cells the sensor's rays from ``pose = (x, y, θ)`` sweep: on each ray of the
    scan (as :func:`closest_obstacle`'s), every cell before the first blocking one (that one
    excluded), ``(rows, columns)`` like the grid (``update_visit_freq_map``,
    ``map_utils.py:192-219``, which marks them in its visit map; ttenv's evaluation counts
    them only at steps that observe no target, ``target_tracking.py:211-213``).

    Raises:
        ModelError: for a map without a grid (ttenv's "empty" maps), on which ttenv's visit
            ratio divides by zero free cells.
    """
    if world.grid is None:
        raise ModelError(
            "the cells a scan sweeps (ttenv's visit map) are defined on a grid map only; this"
            " map is a box without a grid (give the scenario a [map] grid)"
        )
    _, _, cells, on_ray, stops = _sensor_rays(world, pose, fov, r_max, angle_step)
    before = on_ray & (np.cumsum(stops, axis=1) == 0)
    out = np.zeros(world.grid.shape, dtype=bool)
    swept = cells[before]
    out[swept[:, 1], swept[:, 0]] = True
    return out


def is_collision(world: TTEnvMap, point: Any) -> bool:
    """ttenv's wall test of ``point: (2,)`` (``is_collision``, ``map_utils.py:72-90``):
    outside the shrunk box, or an occupied cell in the margin window around its cell
    (module docstring)."""
    p = np.asarray(point, dtype=np.float64)[:2]
    if not bool(world.in_bound(p)):
        return True
    grid = world.grid
    if grid is None:
        return False
    rows, cols = grid.shape
    cell = np.minimum(np.array([cols - 1, rows - 1]), start_cell(world, p))
    if world.margin == 0.0:
        return bool(world.blocking(cell))
    n = math.ceil(world.margin / world.resolution)
    x0, x1 = (int(np.clip(cell[0] + d, 0, cols - 1)) for d in (-n, n - 1))
    y0, y1 = (int(np.clip(cell[1] + d, 0, rows - 1)) for d in (-n, n - 1))
    return bool(grid[y0 : y1 + 1, x0 : x1 + 1].any())
