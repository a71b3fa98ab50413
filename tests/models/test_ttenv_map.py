"""ttenv's map conventions (:mod:`infoacq.models.ttenv_map`) against a loop-by-loop
transcription of ttenv's code (``tests/models/ttenv_reference.py``): the Bresenham rays, the
closest-obstacle scan, the cells a scan sweeps (the visit map) and the wall test agree
exactly, on random grids and on empty boxes."""

from __future__ import annotations

import numpy as np
import pytest

from infoacq.errors import ModelError
from infoacq.models import ObstacleMap
from infoacq.models.ttenv_map import (
    TTEnvMap,
    bresenham_rays,
    closest_obstacle,
    is_blocked,
    is_collision,
    ray_angles,
    seen_cells,
    start_cell,
)
from tests.models.ttenv_reference import GridMapReference, bresenham2d, ttenv_round

SENSOR_FOV = 120 / 180.0 * np.pi


def _random_grid(rng: np.random.Generator, rows: int, cols: int, wall: int) -> np.ndarray:
    """Blocks at random places, and an outer wall ``wall`` cells thick (0: none)."""
    grid = np.zeros((rows, cols), dtype=bool)
    for _ in range(6):
        r, c = rng.integers(0, rows - 5), rng.integers(0, cols - 5)
        grid[r : r + rng.integers(2, 12), c : c + rng.integers(2, 12)] = True
    if wall:
        grid[:wall], grid[-wall:], grid[:, :wall], grid[:, -wall:] = True, True, True, True
    return grid


def _maps() -> list[tuple[TTEnvMap, GridMapReference]]:
    rng = np.random.default_rng(7)
    out = []
    for rows, cols, res, wall, margin in ((60, 60, 0.2, 3, 1.0), (40, 50, 0.5, 0, 0.5)):
        grid = _random_grid(rng, rows, cols, wall)
        obstacles = ObstacleMap(grid=grid, resolution=res, origin=(0.0, 0.0))
        world = TTEnvMap.of(obstacles, margin)
        out.append(
            (world, GridMapReference(grid, (0.0, 0.0), (cols * res, rows * res), res, margin))
        )
    for lo, hi, res, margin in (
        ((0.0, 0.0), (27.0, 27.0), 0.2, 1.0),
        ((0.0, 0.0), (101.0, 101.0), 0.5, 1.0),
    ):
        world = TTEnvMap.of(ObstacleMap(), margin, (*lo, *hi), res)
        out.append((world, GridMapReference(None, lo, hi, res, margin)))
    return out


MAPS = _maps()


def test_rays_are_ttenvs_bresenham_lines() -> None:
    rng = np.random.default_rng(0)
    starts = rng.integers(-30, 30, (300, 2))
    ends = np.concatenate(
        [rng.integers(-60, 60, (250, 2)), starts[:50] + rng.integers(-1, 2, (50, 2))]
    )
    for s, e in zip(starts, ends, strict=True):
        cells, counts = bresenham_rays(s, e[None, :], max_cells=10_000)
        ref = bresenham2d(*s, *e).T
        assert counts[0] == len(ref)
        np.testing.assert_array_equal(cells[0, : counts[0]], ref)


def test_rays_past_their_count_repeat_their_last_cell() -> None:
    cells, counts = bresenham_rays(np.array([0, 0]), np.array([[3, 1], [10, -4]]), max_cells=50)
    assert counts.tolist() == [4, 11]
    np.testing.assert_array_equal(
        cells[0, 4:], np.repeat(cells[0, 3:4], cells.shape[1] - 4, axis=0)
    )


def test_cells_round_half_away_from_zero() -> None:
    world = TTEnvMap((0.0, 0.0), (10.0, 10.0), 0.5, 0.0)
    for x in (0.0, 0.25, 0.5, 0.75, 1.0, 1.25, -0.25, -0.5, 3.3, 9.99):
        cell = start_cell(world, (x, x))
        want = ttenv_round((x - 0.0) / 0.5 - 0.5)
        assert cell.tolist() == [want, want]


def _poses(world: TTEnvMap, rng: np.random.Generator, n: int) -> np.ndarray:
    lo, hi = np.array(world.lower), np.array(world.upper)
    xy = rng.uniform(lo - 0.5, hi + 0.5, (n, 2))
    xy[: n // 5] = np.round(xy[: n // 5] / world.resolution) * world.resolution  # on cell edges
    return np.column_stack([xy, rng.uniform(-np.pi, np.pi, n)])


@pytest.mark.parametrize("index", range(len(MAPS)))
@pytest.mark.parametrize(("fov", "r_max"), [(SENSOR_FOV, 10.0), (2 * np.pi, 10e2)])
def test_closest_obstacle_is_ttenvs(index: int, fov: float, r_max: float) -> None:
    world, ref = MAPS[index]
    rng = np.random.default_rng(index)
    found = 0
    for pose in _poses(world, rng, 25):
        got = closest_obstacle(world, pose, fov, r_max)
        want = ref.get_closest_obstacle(pose, fov=fov, r_max=r_max)
        assert got == want, pose
        found += got is not None
    assert found > 0  # the rays did meet obstacles


@pytest.mark.parametrize("index", range(len(MAPS)))
def test_line_of_sight_is_ttenvs(index: int) -> None:
    world, ref = MAPS[index]
    rng = np.random.default_rng(100 + index)
    starts, ends = _poses(world, rng, 200), _poses(world, rng, 200)
    got = [is_blocked(world, a[:2], b[:2]) for a, b in zip(starts, ends, strict=True)]
    want = [ref.is_blocked(a[:2], b[:2]) for a, b in zip(starts, ends, strict=True)]
    assert got == want
    if world.grid is not None:
        assert 0 < sum(got) < len(got)  # both outcomes occur
    else:
        assert not any(got)


@pytest.mark.parametrize("index", [i for i, (w, _) in enumerate(MAPS) if w.grid is not None])
def test_swept_cells_are_ttenvs_visit_map(index: int) -> None:
    """``seen_cells`` is the cells ``update_visit_freq_map`` marks (its ``visit_map`` is
    indexed ``[x, y]``, the grid ``[y, x]``), pose by pose and accumulated."""
    world, ref = MAPS[index]
    rng = np.random.default_rng(100 + index)
    ref.reset_visit_map()
    total = np.zeros_like(world.grid, dtype=bool)
    for pose in _poses(world, rng, 25):
        before = ref.visit_map.copy()
        ref.update_visit_freq_map(pose, observed=False)
        got = seen_cells(world, pose, SENSOR_FOV, 10.0)
        np.testing.assert_array_equal(got, (ref.visit_map - before).T > 0)
        assert not (got & world.grid).any()  # only free cells
        total |= got
    np.testing.assert_array_equal(total, ref.visit_map.T > 0)
    assert total.sum() > 100  # the rays did sweep cells


def test_swept_cells_need_a_grid() -> None:
    world = TTEnvMap.of(ObstacleMap(), 1.0, (0.0, 0.0, 100.0, 100.0), 0.5)
    with pytest.raises(ModelError, match="grid map only"):
        seen_cells(world, (50.0, 50.0, 0.3), SENSOR_FOV, 10.0)


def test_no_obstacle_in_reach_is_none() -> None:
    world = TTEnvMap.of(ObstacleMap(), 1.0, (0.0, 0.0, 100.0, 100.0), 0.5)
    assert closest_obstacle(world, (50.0, 50.0, 0.3), SENSOR_FOV, 10.0) is None
    d, a = closest_obstacle(world, (50.0, 50.0, 0.0), 2 * np.pi, 10e2) or (np.nan, np.nan)
    assert 48.0 < d < 50.0 and a in ray_angles(2 * np.pi)


def test_ray_angles_are_ttenvs() -> None:
    assert len(ray_angles(SENSOR_FOV)) == 42 and len(ray_angles(2 * np.pi)) == 126


@pytest.mark.parametrize("index", range(len(MAPS)))
@pytest.mark.parametrize("margin", [None, 0.0, 0.3])
def test_wall_test_is_ttenvs(index: int, margin: float | None) -> None:
    world, ref = MAPS[index]
    if margin is not None:
        world = TTEnvMap(world.lower, world.upper, world.resolution, margin, world.grid)
        ref.margin2wall, keep = margin, ref.margin2wall
    rng = np.random.default_rng(index + 10)
    lo, hi = np.array(world.lower), np.array(world.upper)
    points = rng.uniform(lo - 1.0, hi + 1.0, (400, 2))
    try:
        got = [is_collision(world, p) for p in points]
        want = [ref.is_collision(p) for p in points]
    finally:
        if margin is not None:
            ref.margin2wall = keep
    assert got == want
    assert 0 < sum(got) < len(got)


def test_bad_maps_are_refused_in_one_line() -> None:
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    grid = ObstacleMap(grid=np.zeros((10, 10)), resolution=0.5)
    cases = [
        (lambda: TTEnvMap.of(ObstacleMap(polygons=(square,)), 1.0, (0, 0, 5, 5), 0.5), "polygon"),
        (lambda: TTEnvMap.of(ObstacleMap(), 1.0), "box"),
        (lambda: TTEnvMap.of(grid, 1.0, (0.0, 0.0, 6.0, 5.0)), "extent"),
        (lambda: TTEnvMap.of(grid, 1.0, None, 0.2), "resolution"),
        (lambda: TTEnvMap((0.0, 0.0), (0.0, 1.0), 0.5, 1.0), "x_lo < x_hi"),
        (lambda: TTEnvMap((0.0, 0.0), (1.0, 1.0), 0.0, 1.0), "cell size"),
        (lambda: TTEnvMap((0.0, 0.0), (1.0, 1.0), 0.5, -1.0), "margin"),
    ]
    for make, word in cases:
        with pytest.raises(ModelError) as err:
            make()
        assert word in str(err.value) and "\n" not in str(err.value)
