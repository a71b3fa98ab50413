"""A direct transcription of ttenv's map code, v1 target and metric bounds (``coco66/ttenv``
master, ``ttenv/maps/map_utils.py``, ``ttenv/agent_models.py``, ``ttenv/util.py``), loop by
loop, as the independent reference of the port's vectorised functions. Only the random draws
are parameters."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np


def ttenv_round(x: float) -> int:
    """``map_utils.py:16-20``."""
    if x >= 0:
        return int(x + 0.5)
    return int(x - 0.5)


def bresenham2d(sx: float, sy: float, ex: float, ey: float) -> np.ndarray:
    """``map_utils.py:291-333`` (``round`` is the module's)."""
    sx, sy, ex, ey = (int(ttenv_round(v)) for v in (sx, sy, ex, ey))
    dx = abs(ex - sx)
    dy = abs(ey - sy)
    steep = abs(dy) > abs(dx)
    if steep:
        dx, dy = dy, dx
    if dy == 0:
        q = np.zeros((dx + 1, 1))
    else:
        q = np.append(
            0,
            np.greater_equal(
                np.diff(
                    np.mod(np.arange(np.floor(dx / 2), -dy * dx + np.floor(dx / 2) - 1, -dy), dx)
                ),
                0,
            ),
        )
    if steep:
        y = np.arange(sy, ey + 1) if sy <= ey else np.arange(sy, ey - 1, -1)
        x = sx + np.cumsum(q) if sx <= ex else sx - np.cumsum(q)
    else:
        x = np.arange(sx, ex + 1) if sx <= ex else np.arange(sx, ex - 1, -1)
        y = sy + np.cumsum(q) if sy <= ey else sy - np.cumsum(q)
    return np.vstack((x, y)).astype(np.int64)


class GridMapReference:
    """ttenv's ``GridMap`` (``map_utils.py:22-190``) over a given grid (None: empty map)."""

    def __init__(
        self,
        grid: np.ndarray | None,
        mapmin: tuple[float, float],
        mapmax: tuple[float, float],
        mapres: float,
        margin2wall: float,
    ) -> None:
        self.map = None if grid is None else np.asarray(grid, dtype=float)
        if self.map is not None:
            self.map_linear = np.squeeze(self.map.astype(np.int8).reshape(-1, 1))
            self.mapdim = [self.map.shape[1], self.map.shape[0]]
        else:
            self.mapdim = [
                round((mapmax[0] - mapmin[0]) / mapres),
                round((mapmax[1] - mapmin[1]) / mapres),
            ]
        self.mapres = np.array([mapres, mapres])
        self.mapmin = np.array(mapmin, dtype=float)
        self.mapmax = np.array(mapmax, dtype=float)
        self.margin2wall = margin2wall

    def se2_to_cell(self, pos: np.ndarray) -> tuple[int, int]:
        cell_idx = (np.asarray(pos)[:2] - self.mapmin) / self.mapres - 0.5
        return ttenv_round(cell_idx[0]), ttenv_round(cell_idx[1])

    def cell_to_se2(self, cell_idx: Any) -> np.ndarray:
        return (np.array(cell_idx) + 0.5) * self.mapres + self.mapmin

    def is_collision_ray_cell(self, cell: Any) -> bool:
        idx = cell[0] + self.mapdim[0] * cell[1]
        if cell[0] < 0 or cell[1] < 0 or cell[0] >= self.mapdim[0] or cell[1] >= self.mapdim[1]:
            return True
        return bool(self.map is not None and self.map_linear[idx] == 1)

    def is_blocked(self, start_pos: Any, end_pos: Any) -> bool:
        """``map_utils.py:106-117``."""
        if self.map is None:
            return False
        start_rc = self.se2_to_cell(start_pos)
        end_rc = self.se2_to_cell(end_pos)
        ray_cells = bresenham2d(start_rc[0], start_rc[1], end_rc[0], end_rc[1])
        i = 0
        while i < ray_cells.shape[-1]:
            if self.is_collision_ray_cell(ray_cells[:, i]):
                return True
            i += 1
        return False

    def in_bound(self, pos: Any) -> bool:
        m = self.margin2wall
        return not (
            pos[0] < self.mapmin[0] + m
            or pos[0] > self.mapmax[0] - m
            or pos[1] < self.mapmin[1] + m
            or pos[1] > self.mapmax[1] - m
        )

    def is_collision(self, pos: Any) -> bool:
        if not self.in_bound(pos):
            return True
        if self.map is not None:
            cell = np.minimum([self.mapdim[0] - 1, self.mapdim[1] - 1], self.se2_to_cell(pos))
            margin = self.margin2wall
            if margin == 0.0:
                return self.is_collision_ray_cell(cell)
            n = np.ceil(margin / self.mapres).astype(np.int16)
            for r_add in np.arange(-n[1], n[1], 1):
                for c_add in np.arange(-n[0], n[0], 1):
                    x_c = np.clip(cell[0] + r_add, 0, self.mapdim[0] - 1).astype(np.int16)
                    y_c = np.clip(cell[1] + c_add, 0, self.mapdim[1] - 1).astype(np.int16)
                    if self.map_linear[x_c + self.mapdim[0] * y_c] == 1:
                        return True
        return False

    def _ray_ends(
        self, odom: np.ndarray, ang_res: float, fov: float, r_max: float
    ) -> tuple[np.ndarray, tuple[int, int], tuple[np.ndarray, np.ndarray]]:
        """The rays' angles, start cell and end cells, as both scans compute them
        (``map_utils.py:159-167``, ``198-203``)."""
        ang_grid = np.arange(-0.5 * fov, 0.5 * fov, ang_res)
        start_rc = self.se2_to_cell(odom[:2])
        cs = r_max * np.array([np.cos(ang_grid), np.sin(ang_grid)])
        rot = np.array(
            [[np.cos(odom[-1]), -np.sin(odom[-1])], [np.sin(odom[-1]), np.cos(odom[-1])]]
        )
        end = (rot @ cs + odom[:2, np.newaxis]).T
        end_rc = (
            np.round((end[:, 0] - self.mapmin[0]) / self.mapres[0] - 0.5),
            np.round((end[:, 1] - self.mapmin[1]) / self.mapres[1] - 0.5),
        )
        return ang_grid, start_rc, end_rc

    def get_closest_obstacle(
        self, odom: Any, ang_res: float = 0.05, fov: float = 2 * np.pi, r_max: float = 10.0
    ) -> tuple[float, float] | None:
        odom = np.array(odom, dtype=float)
        closest = (r_max, 0.0)
        ang_grid, start_rc, end_rc = self._ray_ends(odom, ang_res, fov, r_max)
        for j in range(len(ang_grid)):
            ray = bresenham2d(start_rc[0], start_rc[1], end_rc[0][j], end_rc[1][j])
            i = 0
            pt = None
            while i < ray.shape[-1]:
                if self.map is None:
                    pt = self.cell_to_se2(ray[:, i])
                    if not self.in_bound(pt):
                        break
                elif self.is_collision_ray_cell(ray[:, i]):
                    pt = self.cell_to_se2(ray[:, i])
                    break
                i += 1
            if i < ray.shape[-1] and pt is not None:
                d = np.sqrt(np.sum(np.square(pt - odom[:2])))
                if d < closest[0]:
                    closest = (float(d), float(ang_grid[j]))
        return None if closest[0] == r_max else closest

    def reset_visit_map(self) -> None:
        """``map_utils.py:42-43``."""
        self.visit_map = np.zeros(self.mapdim)

    def update_visit_freq_map(
        self,
        odom: Any,
        ang_res: float = 0.05,
        fov: float = 120 / 180.0 * np.pi,
        r_max: float = 10.0,
        observed: bool = True,
    ) -> None:
        """``map_utils.py:192-219`` without the visit-frequency map (None in v0/v1)."""
        odom = np.array(odom, dtype=float)
        ang_grid, start_rc, end_rc = self._ray_ends(odom, ang_res, fov, r_max)
        visit_map_tmp = np.zeros(self.mapdim)
        for j in range(len(ang_grid)):
            ray_cells = bresenham2d(start_rc[0], start_rc[1], end_rc[0][j], end_rc[1][j])
            i = 0
            while i < ray_cells.shape[-1]:
                if self.is_collision_ray_cell(ray_cells[:, i]):
                    break
                if not observed:
                    visit_map_tmp[ray_cells[0, i], ray_cells[1, i]] = 1.0
                i += 1
        if not observed:
            self.visit_map += visit_map_tmp


def get_nlogdetcov_bounds(P0: Any, A: Any, W: Any, TH: int) -> tuple[float, float]:
    """``util.py:168-192``."""
    upper_bound = -TH * np.log(np.linalg.det(W))
    lower_bound = 0
    X = P0
    X = np.matmul(np.matmul(A, X), A.T) + W
    for _ in range(TH):
        X = np.matmul(np.matmul(A, X), A.T) + W
        lower_bound += -np.log(np.linalg.det(X))
    return lower_bound, upper_bound


def target_step_reference(
    state: np.ndarray,
    world: GridMapReference,
    tau: float,
    q: float,
    v_max: float,
    detour_v: float,
    w: np.ndarray,
    normal: Callable[[], float],
    uniform: Callable[[], float],
) -> np.ndarray:
    """``AgentDoubleInt2D_Nonlinear.update`` (``agent_models.py:68-142``) with the draws
    given: ``w`` the 4 normals' image, ``normal()`` and ``uniform()`` the bounce's draws."""
    A = np.concatenate(
        (np.concatenate((np.eye(2), tau * np.eye(2)), axis=1), [[0, 0, 1, 0], [0, 0, 0, 1]])
    )
    limit = [
        np.concatenate((world.mapmin, [-v_max, -v_max])),
        np.concatenate((world.mapmax, [v_max, v_max])),
    ]

    def scan(s: np.ndarray) -> tuple[float, float] | None:
        odom = [s[0], s[1], np.arctan2(s[3], s[2])]
        return world.get_closest_obstacle(odom, fov=2 * np.pi, r_max=10e2)

    new = np.matmul(A, state[:4])
    new += w
    if world.is_collision(new[:2]):
        odom = [state[0], state[1], np.arctan2(state[3], state[2])]
        obs = scan(state)
        assert obs is not None
        v = np.sqrt(np.sum(np.square(state[2:]))) + normal()
        if obs[1] >= 0:
            th = obs[1] - (1 + uniform()) * np.pi / 2
        else:
            th = obs[1] + (1 + uniform()) * np.pi / 2
        new = np.array([state[0], state[1], v * np.cos(th + odom[2]), v * np.sin(th + odom[2])])
    odom = [state[0], state[1], np.arctan2(state[3], state[2])]
    obs = scan(state)
    speed = np.sqrt(np.sum(state[2:] ** 2))
    rot_ang = np.pi / 2 * (1.0 + 1.0 / (1.0 + np.exp(-(speed - 0.5 * detour_v))))
    if obs is not None:
        r_margin = detour_v * tau * 2
        acc = max(0.0, speed * np.cos(obs[1])) / max(world.margin2wall, obs[0] - r_margin)
        th = obs[1] - rot_ang if obs[1] >= 0 else obs[1] + rot_ang
        new[2] += acc * np.cos(th + odom[2]) * tau
        new[3] += acc * np.sin(th + odom[2]) * tau
    new[:2] = np.clip(new[:2], limit[0][:2], limit[1][:2])
    v_square = new[2:] ** 2
    del_v = np.sum(v_square) - limit[1][2] ** 2
    if del_v > 0.0:
        new[2] = np.sign(new[2]) * np.sqrt(
            max(0.0, v_square[0] - del_v * v_square[0] / (v_square[0] + v_square[1]))
        )
        new[3] = np.sign(new[3]) * np.sqrt(
            max(0.0, v_square[1] - del_v * v_square[1] / (v_square[0] + v_square[1]))
        )
    return new


def static_step_reference(state: np.ndarray, world: GridMapReference, w: np.ndarray) -> np.ndarray:
    """``AgentDoubleInt2D.update`` with ``A = I2`` (``agent_models.py:46-59``,
    ``target_tracking.py:130-141``) with the draw ``w`` given."""
    new = np.matmul(np.eye(2), state[:2])
    new += w
    if world.is_collision(new[:2]):
        new[:2] = state[:2]
    return np.clip(new, world.mapmin, world.mapmax)
