"""Occupancy grids: validation and loading from ``.npy`` arrays and PNG images.

Grid convention: ``grid[i, j]`` (row ``i``, column ``j``) is the closed square
``[ox + j r, ox + (j + 1) r] × [oy + i r, oy + (i + 1) r]`` with ``r = resolution`` (metres
per cell) and ``(ox, oy) = origin``, the world coordinates of the grid's lower-left corner:
rows go *up* in ``y``, columns right in ``x``. An image file is flipped on loading (its top
row is the grid's last row), so the picture and the world look the same. Space outside the
grid is free. The map that holds a grid is :class:`~infoacq.models.obstacle_map.ObstacleMap`.
"""

from __future__ import annotations

import os
import stat
import struct
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validate import FloatArray
from ..budget import PNG_BYTES_PER_PIXEL, check_memory, format_bytes, grid_bytes, memory_budget
from ..errors import ModelError

__all__ = [
    "DEFAULT_OCCUPIED_THRESHOLD",
    "GRID_FILE_SUFFIXES",
    "check_grid",
    "check_grid_file",
    "grid_file_cells",
    "load_occupancy_grid",
]

BoolArray = NDArray[np.bool_]


#: Image pixels with a grey level (0 black .. 1 white) below this are occupied.
DEFAULT_OCCUPIED_THRESHOLD = 0.5
#: File types :func:`load_occupancy_grid` reads.
GRID_FILE_SUFFIXES = (".npy", ".png")


def check_grid(value: Any) -> BoolArray:
    """A read-only boolean copy of an occupancy grid (numeric cells: nonzero is occupied).

    Raises:
        ModelError: for an empty or non-2-D array, a non-numeric dtype or NaN/inf cells.
    """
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

    The file is checked before it is read (:func:`check_grid_file`): a regular file, no
    larger than the memory budget, whose header's cell count fits it
    (:func:`infoacq.budget.grid_bytes`).

    Raises:
        ModelError: naming ``map.file`` if the file is missing, of another type or not a
            2-D grid, and ``map.occupied_threshold`` if the threshold is outside ``(0, 1]``.
        MemoryBudgetError: if the file or its grid would exceed the memory budget.
    """
    p = os.fspath(path)
    suffix = os.path.splitext(p)[1].lower()
    if suffix not in GRID_FILE_SUFFIXES:
        raise ModelError(
            f"map.file {p!r} must be a .npy array or a .png image; got suffix {suffix!r}"
        )
    check_grid_file(p, memory_budget())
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
        return check_grid(raw)
    except ModelError as exc:
        raise ModelError(f"map.file {p!r}: {exc}") from None


def grid_file_cells(path: str) -> tuple[tuple[int, ...], int]:
    """``(shape, itemsize)`` of the grid in the ``.npy`` or ``.png`` file ``path``, read from
    its header alone: an ``.npy``'s shape and dtype size, a PNG's ``(height, width)`` and
    :data:`~infoacq.budget.PNG_BYTES_PER_PIXEL`.

    Raises:
        ModelError: naming ``map.file`` for a header that cannot be read.
    """
    try:
        with open(path, "rb") as f:
            if path.lower().endswith(".npy"):
                fmt = np.lib.format
                version = fmt.read_magic(f)
                read = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
                shape_, _, dtype = read(f)
                shape = tuple(int(n) for n in shape_)
                return shape, int(np.dtype(dtype).itemsize)
            head = f.read(24)
    except (OSError, ValueError, SyntaxError, TypeError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ModelError(f"map.file {path!r} could not be read as a grid: {first}") from None
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise ModelError(
            f"map.file {path!r} could not be read as a grid: not a PNG file (no PNG signature"
            " and IHDR header); save the image as PNG"
        )
    width, height = struct.unpack(">II", head[16:24])
    return (int(height), int(width)), PNG_BYTES_PER_PIXEL


def check_grid_file(path: str, budget: int) -> None:
    """Refuse the grid file ``path`` before reading it: it must be a regular file (not a
    device, FIFO or directory; a symbolic link counts as its target), no larger than
    ``budget`` bytes, and the grid its header declares (:func:`grid_file_cells`) must load
    within ``budget`` (:func:`infoacq.budget.grid_bytes`).

    Raises:
        ModelError: for a missing or non-regular file.
        MemoryBudgetError: for a file or a grid over the budget.
    """
    try:
        info = os.stat(path)
    except OSError:
        if os.path.lexists(path):
            raise ModelError(
                f"map.file {path!r} is a broken symbolic link; point it at a .npy or .png file"
            ) from None
        raise ModelError(
            f"map.file {path!r} does not exist; give a path relative to the scenario file"
        ) from None
    if not stat.S_ISREG(info.st_mode):
        what = "a directory" if stat.S_ISDIR(info.st_mode) else "not a regular file"
        raise ModelError(
            f"map.file {path!r} is {what} (a device, FIFO or directory cannot hold a grid);"
            " give a .npy or .png file"
        )
    check_memory(
        f"map.file {path!r} ({format_bytes(info.st_size)} on disk)",
        info.st_size,
        "use a smaller map file",
        budget,
    )
    shape, itemsize = grid_file_cells(path)
    cells = int(np.prod(shape, dtype=np.float64)) if shape else 1
    need = grid_bytes(cells, itemsize)
    if need > budget:
        side = int((budget // grid_bytes(1, itemsize)) ** 0.5)
        check_memory(
            f"map.file {path!r} (a grid of {' × '.join(f'{n:,}' for n in shape)} cells)",
            need,
            f"at most about {side:,} × {side:,} cells fit (downsample the map and raise"
            " map.resolution)",
            budget,
        )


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
