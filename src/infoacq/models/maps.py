"""Obstacle maps: polygons and occupancy grids, with batched collision and visibility tests.

An :class:`ObstacleMap` holds polygon obstacles (simple polygons, convex or not) and/or an
occupancy grid. Every obstacle is a **closed** set: a path that touches an obstacle's
boundary (a polygon's edge or vertex, a grid cell's edge or corner) is blocked, and a point on
the boundary is contained. The tests are exact up to floating-point rounding:

* polygons: segment–edge intersection by orientation tests (collinear overlaps included) and
  closed point-in-polygon (boundary or crossing number); a ``margin`` is the exact Euclidean
  distance from the path to the polygon;
* occupancy grid: an exact traversal of every cell the closed segment meets (the cells of
  each column the segment crosses, from the segment's height range in that column — the
  "supercover" of the segment; passing through a cell's corner or along its edge counts as
  touching it); with a ``margin`` the candidates are the cells met by the segment's square
  of half-width ``margin`` and each is kept only if its exact distance to the segment is
  ``<= margin``.

Grid convention: ``grid[i, j]`` (row ``i``, column ``j``) is the closed square
``[ox + j r, ox + (j + 1) r] × [oy + i r, oy + (i + 1) r]`` with ``r = resolution`` (metres
per cell) and ``(ox, oy) = origin``, the world coordinates of the grid's lower-left corner:
rows go *up* in ``y``, columns right in ``x``. An image file is flipped on loading (its top
row is the grid's last row), so the picture and the world look the same. Space outside the
grid is free.

The hot loops (thousands of swept paths per planning layer) are compiled with numba.
"""

from __future__ import annotations

import base64
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from .._parallel import halves
from .._validate import FloatArray
from ..errors import ModelError

BoolArray = NDArray[np.bool_]

__all__ = [
    "DEFAULT_OCCUPIED_THRESHOLD",
    "GRID_FILE_SUFFIXES",
    "ObstacleMap",
    "admissible_controls",
    "check_polygon",
    "load_occupancy_grid",
]

#: Image pixels with a grey level (0 black .. 1 white) below this are occupied.
DEFAULT_OCCUPIED_THRESHOLD = 0.5
#: File types :func:`load_occupancy_grid` reads.
GRID_FILE_SUFFIXES = (".npy", ".png")


# --------------------------------------------------------------------------- geometry kernels
@njit(cache=True, nogil=True, inline="always")
def _orient(
    ax: float, ay: float, bx: float, by: float, cx: float, cy: float
) -> float:  # pragma: no cover - compiled
    """Twice the signed area of triangle ``abc`` (> 0: counter-clockwise)."""
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True, nogil=True, inline="always")
def _between(
    ax: float, ay: float, bx: float, by: float, cx: float, cy: float
) -> bool:  # pragma: no cover - compiled
    """Whether ``c``, collinear with segment ``ab``, lies within its bounding box."""
    return min(ax, bx) <= cx <= max(ax, bx) and min(ay, by) <= cy <= max(ay, by)


@njit(cache=True, nogil=True)
def _segments_intersect(
    ax: float, ay: float, bx: float, by: float, cx: float, cy: float, dx: float, dy: float
) -> bool:  # pragma: no cover - compiled
    """Whether closed segments ``ab`` and ``cd`` share a point (orientation tests)."""
    o1 = _orient(ax, ay, bx, by, cx, cy)
    o2 = _orient(ax, ay, bx, by, dx, dy)
    o3 = _orient(cx, cy, dx, dy, ax, ay)
    o4 = _orient(cx, cy, dx, dy, bx, by)
    if ((o1 > 0 and o2 < 0) or (o1 < 0 and o2 > 0)) and (
        (o3 > 0 and o4 < 0) or (o3 < 0 and o4 > 0)
    ):
        return True
    if o1 == 0 and _between(ax, ay, bx, by, cx, cy):
        return True
    if o2 == 0 and _between(ax, ay, bx, by, dx, dy):
        return True
    if o3 == 0 and _between(cx, cy, dx, dy, ax, ay):
        return True
    return o4 == 0 and _between(cx, cy, dx, dy, bx, by)


@njit(cache=True, nogil=True)
def _point_segment_dist2(
    px: float, py: float, ax: float, ay: float, bx: float, by: float
) -> float:  # pragma: no cover - compiled
    """Squared distance from point ``p`` to the closed segment ``ab``."""
    ux = bx - ax
    uy = by - ay
    wx = px - ax
    wy = py - ay
    uu = ux * ux + uy * uy
    t = 0.0
    if uu > 0.0:
        t = min(1.0, max(0.0, (wx * ux + wy * uy) / uu))
    ex = wx - t * ux
    ey = wy - t * uy
    return ex * ex + ey * ey


@njit(cache=True, nogil=True)
def _segment_segment_dist2(
    ax: float, ay: float, bx: float, by: float, cx: float, cy: float, dx: float, dy: float
) -> float:  # pragma: no cover - compiled
    """Squared distance between closed segments ``ab`` and ``cd`` (0 if they meet)."""
    if _segments_intersect(ax, ay, bx, by, cx, cy, dx, dy):
        return 0.0
    return min(
        min(
            _point_segment_dist2(ax, ay, cx, cy, dx, dy),
            _point_segment_dist2(bx, by, cx, cy, dx, dy),
        ),
        min(
            _point_segment_dist2(cx, cy, ax, ay, bx, by),
            _point_segment_dist2(dx, dy, ax, ay, bx, by),
        ),
    )


@njit(cache=True, nogil=True, inline="always")
def _in_polygon(
    px: float, py: float, verts: FloatArray, lo: int, hi: int
) -> bool:  # pragma: no cover - compiled
    """Whether ``p`` lies in the closed polygon ``verts[lo:hi]`` (boundary included)."""
    inside = False
    j = hi - 1
    for i in range(lo, hi):
        xi, yi = verts[i, 0], verts[i, 1]
        xj, yj = verts[j, 0], verts[j, 1]
        if _orient(xj, yj, xi, yi, px, py) == 0 and _between(xj, yj, xi, yi, px, py):
            return True
        if (yi > py) != (yj > py):
            # the edge crosses the horizontal line through p: is the crossing right of p?
            o = _orient(xj, yj, xi, yi, px, py)
            if (o > 0) == (yi > yj):
                inside = not inside
        j = i
    return inside


@njit(cache=True, nogil=True, inline="always")
def _segment_hits_polygon(
    ax: float,
    ay: float,
    bx: float,
    by: float,
    margin: float,
    verts: FloatArray,
    lo: int,
    hi: int,
    boxes: FloatArray,
    q: int,
) -> bool:  # pragma: no cover - compiled
    """Whether closed segment ``ab``, or a point within ``margin`` of it, is in the closed
    polygon ``verts[lo:hi]`` with bounding box ``boxes[q] = [x_lo, y_lo, x_hi, y_hi]``."""
    if (
        max(ax, bx) < boxes[q, 0] - margin
        or min(ax, bx) > boxes[q, 2] + margin
        or max(ay, by) < boxes[q, 1] - margin
        or min(ay, by) > boxes[q, 3] + margin
    ):
        return False
    if _in_polygon(ax, ay, verts, lo, hi):
        return True
    m2 = margin * margin
    j = hi - 1
    for i in range(lo, hi):
        if margin == 0.0:
            if _segments_intersect(
                ax, ay, bx, by, verts[j, 0], verts[j, 1], verts[i, 0], verts[i, 1]
            ):
                return True
        elif (
            _segment_segment_dist2(
                ax, ay, bx, by, verts[j, 0], verts[j, 1], verts[i, 0], verts[i, 1]
            )
            <= m2
        ):
            return True
        j = i
    return False


@njit(cache=True, nogil=True)
def _segment_box_dist2(
    u0: float, v0: float, u1: float, v1: float, bu0: float, bv0: float, bu1: float, bv1: float
) -> float:  # pragma: no cover - compiled
    """Squared distance from segment ``(u0, v0)-(u1, v1)`` to the closed box
    ``[bu0, bu1] × [bv0, bv1]`` (0 if they meet)."""
    if (bu0 <= u0 <= bu1 and bv0 <= v0 <= bv1) or (bu0 <= u1 <= bu1 and bv0 <= v1 <= bv1):
        return 0.0
    best = _segment_segment_dist2(u0, v0, u1, v1, bu0, bv0, bu1, bv0)
    best = min(best, _segment_segment_dist2(u0, v0, u1, v1, bu1, bv0, bu1, bv1))
    best = min(best, _segment_segment_dist2(u0, v0, u1, v1, bu1, bv1, bu0, bv1))
    return min(best, _segment_segment_dist2(u0, v0, u1, v1, bu0, bv1, bu0, bv0))


@njit(cache=True, nogil=True, inline="always")
def _segment_hits_grid(
    ax: float,
    ay: float,
    bx: float,
    by: float,
    margin: float,
    grid: BoolArray,
    resolution: float,
    ox: float,
    oy: float,
) -> bool:  # pragma: no cover - compiled
    """Whether closed segment ``ab``, or a point within ``margin`` of it, lies in an
    occupied closed cell of ``grid`` (column sweep over the cells the segment meets)."""
    rows, cols = grid.shape
    u0 = (ax - ox) / resolution
    v0 = (ay - oy) / resolution
    u1 = (bx - ox) / resolution
    v1 = (by - oy) / resolution
    if u1 < u0:
        u0, v0, u1, v1 = u1, v1, u0, v0
    mc = margin / resolution
    m2 = mc * mc
    j_lo = max(0, math.ceil(u0 - mc) - 1)
    j_hi = min(cols - 1, math.floor(u1 + mc))
    for j in range(j_lo, j_hi + 1):
        # the part of the segment within the column [j - mc, j + 1 + mc]
        ua = max(float(j) - mc, u0)
        ub = min(float(j) + 1.0 + mc, u1)
        if ua > ub:
            continue
        if u1 == u0:
            va, vb = v0, v1
        else:
            va = v1 if ua == u1 else v0 + (ua - u0) / (u1 - u0) * (v1 - v0)
            vb = v1 if ub == u1 else v0 + (ub - u0) / (u1 - u0) * (v1 - v0)
        if vb < va:
            va, vb = vb, va
        i_lo = max(0, math.ceil(va - mc) - 1)
        i_hi = min(rows - 1, math.floor(vb + mc))
        for i in range(i_lo, i_hi + 1):
            if grid[i, j]:
                if mc == 0.0:
                    return True
                d2 = _segment_box_dist2(
                    u0, v0, u1, v1, float(j), float(i), float(j) + 1.0, float(i) + 1.0
                )
                if d2 <= m2:
                    return True
    return False


@njit(cache=True, nogil=True)
def _paths_blocked(
    points: FloatArray,
    margin: float,
    verts: FloatArray,
    offsets: np.ndarray,
    boxes: FloatArray,
    grid: BoolArray,
    resolution: float,
    ox: float,
    oy: float,
    out: BoolArray,
    lo: int,
    hi: int,
) -> None:  # pragma: no cover - compiled
    """For each polyline ``points[k]: (P, 2)``, ``k = lo..hi-1``, whether it (or a point
    within ``margin`` of it) touches an obstacle, into ``out[k]``; ``P = 1`` is a single
    point."""
    P = points.shape[1]
    has_grid = grid.shape[0] > 0
    for k in range(lo, hi):
        hit = False
        for s in range(max(1, P - 1)):
            ax, ay = points[k, s, 0], points[k, s, 1]
            e = min(s + 1, P - 1)
            bx, by = points[k, e, 0], points[k, e, 1]
            x_lo, x_hi = min(ax, bx) - margin, max(ax, bx) + margin
            y_lo, y_hi = min(ay, by) - margin, max(ay, by) + margin
            for q in range(offsets.shape[0] - 1):
                if (  # bounding boxes apart (here: a call passing arrays costs more)
                    x_hi < boxes[q, 0]
                    or x_lo > boxes[q, 2]
                    or y_hi < boxes[q, 1]
                    or y_lo > boxes[q, 3]
                ):
                    continue
                if _segment_hits_polygon(
                    ax, ay, bx, by, margin, verts, offsets[q], offsets[q + 1], boxes, q
                ):
                    hit = True
                    break
            if not hit and has_grid:
                hit = _segment_hits_grid(ax, ay, bx, by, margin, grid, resolution, ox, oy)
            if hit:
                break
        out[k] = hit


@njit(cache=True, nogil=True)
def _self_intersection(verts: FloatArray) -> tuple[int, int]:  # pragma: no cover - compiled
    """The first pair of edges ``(i, j)`` of the closed polygon ``verts`` that meet other
    than at a shared vertex (edge ``i`` runs from vertex ``i`` to ``i + 1``), or
    ``(-1, -1)``."""
    n = verts.shape[0]
    for i in range(n):
        ax, ay = verts[i, 0], verts[i, 1]
        bx, by = verts[(i + 1) % n, 0], verts[(i + 1) % n, 1]
        for j in range(i + 1, n):
            cx, cy = verts[j, 0], verts[j, 1]
            dx, dy = verts[(j + 1) % n, 0], verts[(j + 1) % n, 1]
            if j == i + 1 or (i == 0 and j == n - 1):
                # adjacent edges share one vertex; they must not fold back onto each other
                if j == i + 1:
                    px, py, qx, qy = ax, ay, dx, dy  # far ends: a (edge i) and d (edge j)
                else:
                    px, py, qx, qy = bx, by, cx, cy
                sx, sy = (bx, by) if j == i + 1 else (ax, ay)  # the shared vertex
                if _orient(px, py, sx, sy, qx, qy) == 0 and (
                    (px - sx) * (qx - sx) + (py - sy) * (qy - sy) > 0
                ):
                    return i, j
            elif _segments_intersect(ax, ay, bx, by, cx, cy, dx, dy):
                return i, j
    return -1, -1


# ----------------------------------------------------------------------------- validation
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
    a, b = _self_intersection(np.ascontiguousarray(v))
    if a >= 0:
        raise ModelError(
            f"{name} is self-intersecting (edges {a} and {b} meet); give a simple polygon"
            " with its vertices in boundary order (split a crossing shape into several)"
        )
    v.setflags(write=False)
    return v


def _check_grid(value: Any) -> BoolArray:
    g = np.asarray(value)
    if g.ndim != 2 or g.shape[0] == 0 or g.shape[1] == 0:
        raise ModelError(
            f"map grid must be a non-empty 2-D array (rows, columns); got shape {g.shape}"
        )
    if g.dtype != np.bool_:
        if not np.issubdtype(g.dtype, np.number):
            raise ModelError(f"map grid must be boolean or numeric; got dtype {g.dtype}")
        if not np.all(np.isfinite(g)):
            raise ModelError("map grid contains NaN or infinite values; pass 0/1 occupancy")
        g = g != 0
    g = np.array(g, dtype=np.bool_, order="C")  # a copy: the caller's array stays writable
    g.setflags(write=False)
    return g


def load_occupancy_grid(
    path: str | os.PathLike[str], occupied_threshold: float = DEFAULT_OCCUPIED_THRESHOLD
) -> BoolArray:
    """An occupancy grid (rows going up in ``y``, see the module docstring) from a file.

    * ``.npy``: a 2-D array; nonzero (or ``True``) cells are occupied; row 0 is the lowest.
    * ``.png``: an image read with :func:`matplotlib.image.imread`; a pixel is occupied where
      its grey level (mean of R, G, B in ``[0, 1]``, composited on white by its alpha) is
      below ``occupied_threshold`` — dark pixels are walls. The image is flipped vertically
      so that its top row is the grid's last (highest) row.

    Raises:
        ModelError: naming ``map.file`` if the file is missing, of another type or not a
            2-D grid, and ``map.occupied_threshold`` if the threshold is outside ``(0, 1]``.
    """
    p = os.fspath(path)
    suffix = os.path.splitext(p)[1].lower()
    if suffix not in GRID_FILE_SUFFIXES:
        raise ModelError(
            f"map.file {p!r} must be a .npy array or a .png image; got suffix {suffix!r}"
        )
    if not os.path.isfile(p):
        raise ModelError(
            f"map.file {p!r} does not exist; give a path relative to the scenario file"
        )
    t = float(occupied_threshold)
    if not (0.0 < t <= 1.0):
        raise ModelError(
            f"map.occupied_threshold must be in (0, 1] (grey level below which a pixel is"
            f" occupied); got {occupied_threshold!r}"
        )
    try:
        if suffix == ".npy":
            raw = np.load(p, allow_pickle=False)
        else:
            from matplotlib.image import imread

            raw = _image_occupancy(np.asarray(imread(p), dtype=np.float64), t)
    except (OSError, ValueError, SyntaxError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ModelError(f"map.file {p!r} could not be read as a grid: {first}") from None
    try:
        return _check_grid(raw)
    except ModelError as exc:
        raise ModelError(f"map.file {p!r}: {exc}") from None


def _image_occupancy(image: FloatArray, threshold: float) -> BoolArray:
    """Occupied pixels (grey below ``threshold``) of an image ``(H, W[, 3 | 4])``, flipped so
    that row 0 is the image's bottom row."""
    if image.ndim == 3 and image.shape[2] in (3, 4):
        grey = image[..., :3].mean(axis=2)
        if image.shape[2] == 4:
            alpha = image[..., 3]
            grey = alpha * grey + (1.0 - alpha)
    elif image.ndim == 3 and image.shape[2] in (1, 2):
        grey = image[..., 0]
    elif image.ndim == 2:
        grey = image
    else:
        raise ModelError(f"an image of shape {image.shape} is not a 2-D grid")
    if grey.max() > 1.0:  # 8-bit or 16-bit levels
        grey = grey / (255.0 if grey.max() <= 255 else 65535.0)
    return np.asarray(grey < threshold)[::-1]


# ------------------------------------------------------------------------------ the map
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
        grid = None if self.grid is None else _check_grid(self.grid)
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
        kernel: Any = _paths_blocked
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


# ------------------------------------------------------------------- robots and controls
def admissible_controls(robot: Any, obstacles: ObstacleMap, x: Any) -> BoolArray:
    """Which controls are admissible at robot states ``x: (..., n_x)``: those whose swept
    path over one step (:meth:`~infoacq.models.robot.SweptPath.swept_path`) is not blocked
    by ``obstacles`` (or, for a robot with its own ``admissible_controls(obstacles, x)``,
    e.g. a team, what that says).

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
    own = getattr(robot, "admissible_controls", None)
    if own is not None:  # a robot that decides itself (a team: every robot's path)
        return np.asarray(own(obstacles, x), dtype=bool)
    swept = getattr(robot, "swept_path", None)
    if swept is None:
        raise ModelError(
            f"robot {type(robot).__name__} has no swept_path(x), which a map with obstacles"
            " needs to check its controls; implement the SweptPath protocol or use an empty"
            " map"
        )
    points, margin = swept(x)
    return ~obstacles.path_blocked(points, margin)
