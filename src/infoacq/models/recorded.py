"""Recorded trajectories as targets: a constant-velocity target that replays a track.

:class:`RecordedTarget` keeps the constant-velocity model (and its ``q``) for the filters
and planners; its true path is a recorded track (:class:`Track`, read from a CSV file by
:func:`read_track`) resampled to the time step by linear interpolation, so every deviation
of the track from constant velocity is the unknown input
(:func:`~infoacq.models.truth.implied_inputs`). Formats, resampling and the projection of
``wgs84`` tracks: ``docs/guide/targets.md``.
"""

from __future__ import annotations

import csv
import functools
import glob
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from .._keys import Key
from .._validate import FloatArray
from ..errors import ModelError
from ._config import config_key
from .angles import wrap_angle
from .target import ConstantVelocityTarget

__all__ = [
    "CRS",
    "RecordedTarget",
    "Track",
    "project_wgs84",
    "read_track",
]

#: The coordinate systems of a track file: ``local`` (``x, y`` in metres) or ``wgs84``
#: (``lat, lon`` in degrees, projected to local metres about the first sample).
CRS = ("local", "wgs84")

#: The WGS84 ellipsoid: semi-major axis (m) and flattening.
_WGS84_A = 6378137.0
_WGS84_F = 1.0 / 298.257223563

#: Slack of a track's duration, in time steps, before a step counts as not covered.
_STEP_SLACK = 1e-9


@dataclass(frozen=True, eq=False)
class Track:
    """A recorded track: sample times and planar positions (and velocities if recorded).

    Attributes:
        times: ``(K,)`` increasing sample times (s), ``K >= 2``.
        positions: ``(K, 2)`` positions (m).
        velocities: ``(K, 2)`` velocities (m/s), or None (then finite differences).
        source: what the track came from in messages (the file's path).
        lines: ``(K,)`` the file line of each sample (empty for a track not from a file).
    """

    times: FloatArray
    positions: FloatArray
    velocities: FloatArray | None = None
    source: str = "track"
    lines: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        t = np.array(self.times, dtype=np.float64)
        p = np.array(self.positions, dtype=np.float64)
        v = None if self.velocities is None else np.array(self.velocities, dtype=np.float64)
        if t.ndim != 1 or p.shape != (t.size, 2) or (v is not None and v.shape != p.shape):
            raise ModelError(
                f"{self.source}: times must be (K,) and positions (and velocities) (K, 2); got"
                f" {t.shape}, {p.shape}" + ("" if v is None else f", {v.shape}")
            )
        for name, values in (("time", t), ("position", p), ("velocity", v)):
            if values is not None and not np.isfinite(values).all():
                at = int(np.argwhere(~np.isfinite(values))[0][0])
                raise ModelError(f"{self._where(at)}: the {name} is NaN or infinite; fix the file")
        if t.size < 2:
            raise ModelError(f"{self.source}: a track needs at least two samples; got {t.size}")
        steps = np.diff(t)
        if not (steps > 0).all():
            at = int(np.argmax(steps <= 0)) + 1
            raise ModelError(
                f"{self._where(at)}: time {float(t[at])!r} is not after the previous"
                f" sample's {float(t[at - 1])!r}; the times must increase"
            )
        for name, value in (("times", t), ("positions", p), ("velocities", v)):
            if value is not None:
                value.setflags(write=False)
                object.__setattr__(self, name, value)

    def _where(self, index: int) -> str:
        """The source and the line of sample ``index`` (its index without a file)."""
        if self.lines:
            return f"{self.source} line {self.lines[index]}"
        return f"{self.source} sample {index}"

    @property
    def duration(self) -> float:
        """Seconds from the first sample to the last."""
        return float(self.times[-1] - self.times[0])

    def covered_steps(self, tau: float) -> int:
        """How many time steps of ``tau`` seconds the track covers from its first sample."""
        return math.floor(self.duration / tau + _STEP_SLACK)

    def positions_at(self, times: FloatArray) -> FloatArray:
        """``(n, 2)`` the positions at ``times`` by linear interpolation (the samples'
        positions exactly at their times)."""
        return np.stack(
            [np.interp(times, self.times, self.positions[:, i]) for i in range(2)], axis=-1
        )

    def states(self, tau: float, steps: int) -> FloatArray:
        """``(steps + 1, 4)`` the states ``[x, y, vx, vy]`` at ``t_0 + k τ``: positions by
        linear interpolation; velocities the file's (interpolated) or else the forward
        difference of the resampled positions (at the last covered step: the backward one).

        Raises:
            ModelError: if the track covers fewer than ``steps`` steps.
        """
        covered = self.covered_steps(tau)
        if covered < max(steps, 1):
            line = f" (line {self.lines[-1]})" if self.lines else ""
            fix = f"lower study.steps to {covered}" if covered else "give a longer track"
            raise ModelError(
                f"{self.source}: the track covers {covered} step(s) of tau = {tau:g} s"
                f" ({self.duration:g} s to its last sample{line}), fewer than the"
                f" {max(steps, 1)} asked for; {fix}"
            )
        n = min(steps + 1, covered) + 1  # one more sample for the forward difference
        times = self.times[0] + tau * np.arange(n)
        positions = self.positions_at(times)
        if self.velocities is not None:
            velocities = np.stack(
                [np.interp(times, self.times, self.velocities[:, i]) for i in range(2)], axis=-1
            )
        else:
            velocities = np.empty_like(positions)
            with np.errstate(over="ignore", invalid="ignore"):  # refused by the scale check
                velocities[:-1] = (positions[1:] - positions[:-1]) / tau
            velocities[-1] = velocities[-2]
        return np.concatenate([positions, velocities], axis=-1)[: steps + 1]

    def start(self, tau: float) -> FloatArray:
        """``(4,)`` the state at the first sample (:meth:`states` at step 0)."""
        return self.states(tau, 0)[0]


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------


def _columns(crs: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The required and the optional columns of a track file in ``crs``."""
    if crs == "wgs84":
        return ("t", "lat", "lon"), ()
    return ("t", "x", "y"), ("vx", "vy")


def read_track(path: str | Path, crs: str = "local") -> Track:
    """The track of a CSV file (read once per path, modification time and ``crs``).

    The header names the columns: ``t,x,y`` (seconds, metres), optionally ``vx,vy`` (m/s);
    with ``crs = "wgs84"``, ``t,lat,lon`` (degrees), projected by :func:`project_wgs84`
    about the first sample.

    Raises:
        ModelError: one line naming the file (and the line) if it is missing or unreadable,
            has unknown or missing columns, a value that is not a number, NaN, fewer than two
            samples or times that do not increase.
    """
    if crs not in CRS:
        raise ModelError(f"target.crs must be one of {', '.join(map(repr, CRS))}; got {crs!r}")
    p = Path(path)
    try:
        stamp = p.stat().st_mtime_ns
    except OSError:
        raise ModelError(
            f"{p}: track file not found; check the path (relative paths are"
            " relative to the scenario file)"
        ) from None
    return _read_track(str(p), stamp, crs)


@functools.lru_cache(maxsize=64)
def _read_track(path: str, stamp: int, crs: str) -> Track:
    """The track of ``path`` as of modification time ``stamp`` (cached: a study reads each
    file once)."""
    required, optional = _columns(crs)
    try:
        with open(path, encoding="utf-8-sig", newline="") as f:
            rows = [(line, row) for line, row in _numbered(csv.reader(f)) if row]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ModelError(f"{path}: cannot read the track file ({exc})") from None
    if not rows:
        raise ModelError(f"{path}: the track file is empty; give a header {','.join(required)}")
    _, header = rows[0]
    names = [h.strip() for h in header]
    unknown = [n for n in names if n not in required + optional]
    if unknown:
        raise ModelError(
            f"{path} line 1: unknown column {unknown[0]!r}; the columns are"
            f" {', '.join(required + optional)} (crs = {crs!r})"
        )
    missing = [n for n in required if n not in names]
    if optional and sum(n in names for n in optional) == 1:
        missing += [n for n in optional if n not in names]
    if missing or len(set(names)) != len(names):
        what = f"missing column {missing[0]!r}" if missing else "a column is named twice"
        raise ModelError(
            f"{path} line 1: {what}; the header must be {','.join(required)}"
            + (f" (optionally {','.join(optional)})" if optional else "")
            + f" for crs = {crs!r}"
        )
    values = np.empty((len(rows) - 1, len(names)))
    lines = []
    for i, (line, row) in enumerate(rows[1:]):
        if len(row) != len(names):
            raise ModelError(
                f"{path} line {line}: {len(row)} value(s), but the header has {len(names)}"
            )
        for j, cell in enumerate(row):
            try:
                values[i, j] = float(cell)
            except ValueError:
                raise ModelError(
                    f"{path} line {line}: {names[j]} = {cell.strip()!r} is not a number"
                ) from None
        lines.append(line)
    col = {n: values[:, names.index(n)] for n in names}
    velocities = None
    if crs == "wgs84":
        bad = ~np.isfinite(col["lat"]) | ~np.isfinite(col["lon"])
        if bad.any():
            at = lines[int(np.argmax(bad))]
            raise ModelError(f"{path} line {at}: the position is NaN or infinite; fix the file")
        out_of_range = (np.abs(col["lat"]) > 90) | (np.abs(col["lon"]) > 180)
        if out_of_range.any():
            at = lines[int(np.argmax(out_of_range))]
            raise ModelError(
                f"{path} line {at}: lat must be in [-90, 90] and lon in [-180, 180] degrees"
            )
        positions = (
            project_wgs84(col["lat"], col["lon"], col["lat"][0], col["lon"][0])
            if len(lines)
            else np.empty((0, 2))
        )
    else:
        positions = np.stack([col["x"], col["y"]], axis=-1)
        if "vx" in col:
            velocities = np.stack([col["vx"], col["vy"]], axis=-1)
    return Track(col["t"], positions, velocities, source=path, lines=tuple(lines))


def _numbered(reader: Any) -> Any:
    """``(line, row)`` of each row of a ``csv.reader`` (the line the row ends on)."""
    for row in reader:
        yield reader.line_num, row


def project_wgs84(lat: Any, lon: Any, lat0: float, lon0: float) -> FloatArray:
    """``(n, 2)`` east and north metres of WGS84 points about ``(lat0, lon0)`` (degrees):
    the azimuthal equidistant projection on the ellipsoid, from Vincenty's inverse
    geodesic (distance ``s`` and azimuth ``α`` from the origin: ``(s sin α, s cos α)``).

    The distance from the origin is the geodesic distance (to about 0.1 mm); distances
    between two other points are exact to first order, with a relative error of about
    ``(d / 6400 km)²`` at a distance ``d`` from the origin (1e-6 at 6 km).
    """
    phi1 = math.radians(lat0)
    a, f = _WGS84_A, _WGS84_F
    b = a * (1 - f)
    U1 = math.atan((1 - f) * math.tan(phi1))
    phi2 = np.radians(np.asarray(lat, dtype=np.float64))
    L = np.radians(np.asarray(lon, dtype=np.float64) - lon0)
    L = wrap_angle(L)
    U2 = np.arctan((1 - f) * np.tan(phi2))
    sinU1, cosU1 = math.sin(U1), math.cos(U1)
    sinU2, cosU2 = np.sin(U2), np.cos(U2)
    lam = L.copy()
    for _ in range(200):
        sin_lam, cos_lam = np.sin(lam), np.cos(lam)
        sin_sigma = np.hypot(cosU2 * sin_lam, cosU1 * sinU2 - sinU1 * cosU2 * cos_lam)
        cos_sigma = sinU1 * sinU2 + cosU1 * cosU2 * cos_lam
        sigma = np.arctan2(sin_sigma, cos_sigma)
        with np.errstate(invalid="ignore", divide="ignore"):
            sin_alpha = np.where(sin_sigma > 0, cosU1 * cosU2 * sin_lam / sin_sigma, 0.0)
            cos2_alpha = 1 - sin_alpha**2
            cos_2sm = np.where(cos2_alpha > 0, cos_sigma - 2 * sinU1 * sinU2 / cos2_alpha, 0.0)
        C = f / 16 * cos2_alpha * (4 + f * (4 - 3 * cos2_alpha))
        previous = lam
        lam = L + (1 - C) * f * sin_alpha * (
            sigma + C * sin_sigma * (cos_2sm + C * cos_sigma * (-1 + 2 * cos_2sm**2))
        )
        if np.all(np.abs(lam - previous) < 1e-13):
            break
    u2 = cos2_alpha * (a**2 - b**2) / b**2
    A = 1 + u2 / 16384 * (4096 + u2 * (-768 + u2 * (320 - 175 * u2)))
    B = u2 / 1024 * (256 + u2 * (-128 + u2 * (74 - 47 * u2)))
    d_sigma = (
        B
        * sin_sigma
        * (
            cos_2sm
            + B
            / 4
            * (
                cos_sigma * (-1 + 2 * cos_2sm**2)
                - B / 6 * cos_2sm * (-3 + 4 * sin_sigma**2) * (-3 + 4 * cos_2sm**2)
            )
        )
    )
    s = b * A * (sigma - d_sigma)
    sin_lam, cos_lam = np.sin(lam), np.cos(lam)
    alpha = np.arctan2(cosU2 * sin_lam, cosU1 * sinU2 - sinU1 * cosU2 * cos_lam)
    out = np.stack([s * np.sin(alpha), s * np.cos(alpha)], axis=-1)
    out[s == 0] = 0.0
    return out


def _files(trajectory: str | None, trajectories: str | Sequence[str] | None) -> list[str]:
    """The track files of the keys, in run order (a glob's matches sorted)."""
    if trajectory is not None:
        return [trajectory]
    if trajectories is None:
        return []
    if isinstance(trajectories, str):
        found = sorted(glob.glob(trajectories))
        if not found:
            raise ModelError(
                f"target.trajectories: no file matches {trajectories!r} (relative paths are"
                " relative to the scenario file); check the pattern"
            )
        return found
    return [os.fspath(t) for t in trajectories]


# --------------------------------------------------------------------------------------------
# The target type
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RecordedTarget(ConstantVelocityTarget):
    """A constant-velocity target whose true path is a recorded track (scenario type
    ``"recorded"``): run ``r`` replays track ``r mod n`` from its first sample, resampled to
    the time step; the filters keep the constant-velocity model with its ``q``.

    Attributes:
        trajectory: one CSV file, replayed in every run.
        trajectories: CSV files (or a glob pattern, its matches sorted); run ``r`` replays
            file ``r mod n``.
        crs: ``"local"`` (``x, y`` in metres) or ``"wgs84"`` (``lat, lon``).
        tracks: the tracks themselves (:meth:`from_positions`); the files' otherwise.

    The model equals (and hashes as) the constant-velocity target with the same ``tau`` and
    ``q``: the filters and planners see only its matrices.
    """

    trajectory: str | None = config_key(
        None,
        kind="str",
        nullable=True,
        conflicts=("trajectories",),
        doc="CSV file of the track (relative to the scenario file), replayed in every run",
    )
    trajectories: str | tuple[str, ...] | None = config_key(
        None,
        kind="one_of",
        nullable=True,
        expect="a glob pattern or an array of file names",
        forms=(
            ("string", Key("str", "a glob pattern (its matches sorted)")),
            ("array", Key("strs", "CSV files", min_len=1)),
        ),
        doc="CSV files or a glob pattern (sorted); run r replays file r mod n",
    )
    crs: str = config_key(
        "local",
        kind="str",
        choices=CRS,
        doc='coordinates of the files: "local" (t,x,y in m) or "wgs84" (t,lat,lon)',
    )
    tracks: tuple[Track, ...] = field(default=(), compare=False, repr=False)

    y0_optional: ClassVar[bool] = True

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.dim != 2:
            raise ModelError(f"a recorded target is planar (dim = 2); got dim = {self.dim}")
        if self.crs not in CRS:
            choices = ", ".join(map(repr, CRS))
            raise ModelError(f"target.crs must be one of {choices}; got {self.crs!r}")
        if self.trajectory is not None and self.trajectories is not None:
            raise ModelError(
                "target.trajectory and target.trajectories cannot be given together; keep one"
            )
        if not self.tracks:
            files = _files(self.trajectory, self.trajectories)
            tracks = tuple(read_track(p, self.crs) for p in files)
            object.__setattr__(self, "tracks", tracks)
        elif not all(isinstance(t, Track) for t in self.tracks):
            raise ModelError("RecordedTarget.tracks must be Track objects")
        else:
            object.__setattr__(self, "tracks", tuple(self.tracks))

    @classmethod
    def from_csv(
        cls,
        path: str | Path | Sequence[str | Path],
        *,
        tau: float = 1.0,
        q: float = 0.1,
        crs: str = "local",
    ) -> RecordedTarget:
        """The target replaying the CSV file ``path`` (or files, run ``r`` the ``r mod n``-th).

        Raises:
            ModelError: for a missing or bad file (one line naming it and the line).
        """
        if isinstance(path, str | Path):
            return cls(tau=tau, q=q, trajectory=os.fspath(path), crs=crs)
        return cls(tau=tau, q=q, trajectories=tuple(os.fspath(p) for p in path), crs=crs)

    @classmethod
    def from_positions(
        cls,
        times: Any,
        positions: Any,
        *,
        tau: float = 1.0,
        q: float = 0.1,
        velocities: Any = None,
    ) -> RecordedTarget:
        """The target replaying positions ``(K, 2)`` sampled at ``times`` ``(K,)`` (seconds;
        optionally the velocities ``(K, 2)`` too)."""
        track = Track(
            np.asarray(times, dtype=np.float64),
            np.asarray(positions, dtype=np.float64),
            None if velocities is None else np.asarray(velocities, dtype=np.float64),
        )
        return cls(tau=tau, q=q, tracks=(track,))

    def _track(self, run_index: int) -> Track:
        if not self.tracks:
            raise ModelError(
                'a recorded target needs a track; give target.trajectory = "file.csv" or'
                " target.trajectories (RecordedTarget.from_csv / from_positions)"
            )
        return self.tracks[run_index % len(self.tracks)]

    def _given_start(self, y0: FloatArray, start: FloatArray, track: Track) -> FloatArray:
        """``start`` with the velocity of a given ``y0`` (NaN: not given), whose position
        must be the track's first."""
        y = np.asarray(y0, dtype=np.float64)
        if y.shape != (4,) or np.isnan(y).all():
            return start
        if not np.allclose(y[:2], start[:2], rtol=0.0, atol=1e-6):
            raise ModelError(
                f"target.y0 has the position {y[:2].tolist()}, but {track.source} starts at"
                f" {start[:2].tolist()}; leave out y0 (the start is the track's) or give its"
                " first position"
            )
        out = start.copy()
        out[2:] = y[2:]
        return out

    def true_start(self, y0: FloatArray, run_index: int) -> FloatArray:
        """The state at the first sample of the run's track: its position, and the file's
        velocity, or the difference of the first two resampled positions over ``τ``, or the
        velocity of ``y0`` if the scenario gives it."""
        track = self._track(run_index)
        return self._given_start(y0, track.start(self.tau), track)

    def true_path(
        self, y0: FloatArray, steps: int, run_index: int, rng: np.random.Generator
    ) -> FloatArray:
        """:meth:`Track.states` of the run's track, starting at :meth:`true_start`."""
        track = self._track(run_index)
        path = track.states(self.tau, steps)
        path[0] = self._given_start(y0, path[0], track)
        return path

    def run_steps(self, runs: int) -> tuple[int, ...]:
        """The steps of ``τ`` each track that runs ``0 … runs-1`` replay covers."""
        return tuple(
            self._track(r).covered_steps(self.tau) for r in range(min(runs, len(self.tracks)))
        )

    def check_truth(self, y0: FloatArray, steps: int, runs: int) -> float:
        """Check that the tracks of runs ``0 … runs-1`` cover ``steps`` (and a given
        ``y0``); return the largest speed (m/s) of their resampled paths."""
        fastest = 0.0
        for r in range(min(runs, max(len(self.tracks), 1))):
            path = self.true_path(y0, steps, r, np.random.default_rng(0))
            fastest = max(fastest, float(np.hypot(path[:, 2], path[:, 3]).max()))
        return fastest
