"""The recorded target: tracks read from CSV files, resampled to the time step, projected
from WGS84, replayed run by run; every bad file refused in one line."""

from __future__ import annotations

import math
import os
import pickle
from pathlib import Path

import numpy as np
import pytest

from infoacq.errors import ModelError
from infoacq.models import ConstantVelocityTarget, RecordedTarget, Track
from infoacq.models.recorded import project_wgs84, read_track
from infoacq.models.truth import CheckTruth, OwnTruth

NAN4 = np.full(4, np.nan)


def _write(path: Path, header: str, rows: list[tuple[float, ...]]) -> Path:
    path.write_text(
        header + "\n" + "".join(",".join(repr(float(v)) for v in r) + "\n" for r in rows),
        encoding="utf-8",
    )
    return path


def test_samples_replay_bit_for_bit_and_interpolate_between(tmp_path: Path) -> None:
    times = np.array([0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0])
    xy = np.random.default_rng(1).normal(size=(7, 2)) * 10
    path = _write(tmp_path / "a.csv", "t,x,y", [(t, *p) for t, p in zip(times, xy, strict=True)])
    target = RecordedTarget.from_csv(path, tau=0.5)
    states = target.true_path(NAN4, 6, 0, np.random.default_rng(0))
    assert np.array_equal(states[:, :2], xy)  # the file's floats at its sample times
    # finite differences of the positions (forward; backward at the last step)
    np.testing.assert_array_equal(states[:-1, 2:], (xy[1:] - xy[:-1]) / 0.5)
    # a time step of 0.25 s: the samples at even steps, the midpoints between them
    fine = RecordedTarget.from_csv(path, tau=0.25).true_path(NAN4, 12, 0, np.random.default_rng(0))
    assert np.array_equal(fine[::2, :2], xy)
    np.testing.assert_allclose(fine[1::2, :2], (xy[1:] + xy[:-1]) / 2, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(target.true_start(NAN4, 0), states[0])


def test_velocity_columns_are_the_true_velocity(tmp_path: Path) -> None:
    rows = [(float(k), 2.0 * k, 1.0, 2.0, -0.5 * k) for k in range(5)]
    target = RecordedTarget.from_csv(_write(tmp_path / "v.csv", "t,x,y,vx,vy", rows), tau=0.5)
    states = target.true_path(NAN4, 8, 0, np.random.default_rng(0))
    np.testing.assert_array_equal(states[::2, 2:], [[r[3], r[4]] for r in rows])
    np.testing.assert_allclose(states[1, 2:], [2.0, -0.25])


def test_a_given_y0_sets_the_start_velocity(tmp_path: Path) -> None:
    target = RecordedTarget.from_positions([0.0, 1.0, 2.0], [[1.0, 2.0], [2.0, 2.0], [3.0, 2.0]])
    np.testing.assert_array_equal(target.true_start(NAN4, 0), [1.0, 2.0, 1.0, 0.0])
    y0 = np.array([1.0, 2.0, 0.0, 3.0])
    np.testing.assert_array_equal(target.true_start(y0, 0), y0)
    np.testing.assert_array_equal(target.true_path(y0, 2, 0, np.random.default_rng(0))[0], y0)
    with pytest.raises(ModelError, match=r"y0 has the position \[5\.0, 2\.0\].*starts at"):
        target.true_start(np.array([5.0, 2.0, 0.0, 0.0]), 0)


def test_from_positions_is_the_constant_velocity_model(tmp_path: Path) -> None:
    t = np.arange(11) * 0.2
    p = np.stack([np.cos(t), np.sin(t)], axis=-1)
    target = RecordedTarget.from_positions(t, p, tau=0.2, q=0.3)
    assert isinstance(target, OwnTruth) and isinstance(target, CheckTruth)
    assert target == ConstantVelocityTarget(tau=0.2, q=0.3)
    path = target.true_path(NAN4, 10, 0, np.random.default_rng(0))
    assert np.array_equal(path[:, :2], p)
    again = pickle.loads(pickle.dumps(target))
    assert np.array_equal(again.true_path(NAN4, 10, 0, np.random.default_rng(0)), path)
    hash(target)
    assert target.check_truth(NAN4, 10, 3) == pytest.approx(
        float(np.hypot(*np.diff(p, axis=0).T).max() / 0.2)
    )


def test_runs_cycle_through_the_files(tmp_path: Path) -> None:
    for name, y in (("b.csv", 1.0), ("a.csv", 0.0), ("c.csv", 2.0)):
        _write(tmp_path / name, "t,x,y", [(0.0, 0.0, y), (5.0, 5.0, y)])
    target = RecordedTarget(trajectories=str(tmp_path / "*.csv"))
    assert [Path(t.source).name for t in target.tracks] == ["a.csv", "b.csv", "c.csv"]
    starts = [target.true_start(NAN4, r)[1] for r in range(7)]
    assert starts == [0.0, 1.0, 2.0, 0.0, 1.0, 2.0, 0.0]
    listed = RecordedTarget.from_csv([tmp_path / "c.csv", tmp_path / "a.csv"])
    assert [listed.true_start(NAN4, r)[1] for r in range(3)] == [2.0, 0.0, 2.0]
    with pytest.raises(ModelError, match="no file matches"):
        RecordedTarget(trajectories=str(tmp_path / "*.txt"))


def test_files_are_read_once_per_modification(tmp_path: Path) -> None:
    path = _write(tmp_path / "a.csv", "t,x,y", [(0.0, 0.0, 0.0), (1.0, 1.0, 0.0)])
    assert read_track(path) is read_track(path)
    first = read_track(path)
    _write(path, "t,x,y", [(0.0, 0.0, 0.0), (1.0, 2.0, 0.0)])
    os.utime(path, ns=(first_ns := path.stat().st_mtime_ns + 10**9, first_ns))
    assert read_track(path) is not first
    assert read_track(path).positions[1, 0] == 2.0


def test_wgs84_is_the_azimuthal_equidistant_projection_of_the_ellipsoid() -> None:
    # Vincenty's (1975) test line, Flinders Peak to Buninyong (Geoscience Australia):
    # geodesic distance 54 972.271 m, forward azimuth 306° 52' 05.37".
    def dms(d: float, m: float, s: float) -> float:
        return math.copysign(abs(d) + m / 60 + s / 3600, d)

    lat1, lon1 = dms(-37, 57, 3.72030), dms(144, 25, 29.52440)
    lat2, lon2 = dms(-37, 39, 10.15610), dms(143, 55, 35.38390)
    (x, y), origin = project_wgs84([lat2, lat1], [lon2, lon1], lat1, lon1)
    assert math.hypot(x, y) == pytest.approx(54972.271, abs=1e-3)
    azimuth = math.degrees(math.atan2(x, y)) % 360
    assert azimuth == pytest.approx(dms(306, 52, 5.37), abs=0.01 / 3600)
    assert origin.tolist() == [0.0, 0.0]
    # about 1 km: within 0.5 % of the spherical haversine distance (R = 6371 km)
    lat, lon = 48.8584, 2.2945
    x2, y2 = project_wgs84([lat + 0.006], [lon + 0.008], lat, lon)[0]
    p1, p2, dl = math.radians(lat), math.radians(lat + 0.006), math.radians(0.008)
    h = math.sin((p2 - p1) / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    assert math.hypot(x2, y2) == pytest.approx(2 * 6371e3 * math.asin(math.sqrt(h)), rel=5e-3)
    assert x2 > 0 and y2 > 0  # east and north


def test_a_wgs84_file_starts_at_the_origin(tmp_path: Path) -> None:
    path = _write(
        tmp_path / "g.csv",
        "t,lat,lon",
        [(0.0, 52.0, 4.0), (10.0, 52.0001, 4.0), (20.0, 52.0002, 4.0)],
    )
    target = RecordedTarget.from_csv(path, tau=10.0, crs="wgs84")
    path_ = target.true_path(NAN4, 2, 0, np.random.default_rng(0))
    assert path_[0, :2].tolist() == [0.0, 0.0]
    assert path_[1, 1] == pytest.approx(11.13, abs=0.01)  # 1e-4° of latitude ≈ 11.13 m
    assert abs(path_[1, 0]) < 1e-9


@pytest.mark.parametrize(
    ("header", "rows", "message"),
    [
        (
            "t,x,y",
            [(0.0, 0.0, 0.0), (1.0, 1.0, 1.0), (1.0, 2.0, 2.0)],
            r"line 4: time 1\.0 is not after",
        ),
        ("t,x,y", [(0.0, 0.0, 0.0), (1.0, math.nan, 1.0)], r"line 3: the position is NaN"),
        ("t,x,y", [(0.0, 0.0, 0.0)], r"at least two samples; got 1"),
        ("t,x,y", [], r"at least two samples; got 0"),
        ("t,x,z", [(0.0, 0.0, 0.0)], r"line 1: unknown column 'z'"),
        ("t,x", [(0.0, 0.0)], r"line 1: missing column 'y'"),
        ("t,x,y,vx", [(0.0, 0.0, 0.0, 1.0)], r"line 1: missing column 'vy'"),
        ("t,x,y", [(0.0, 0.0)], r"line 2: 2 value\(s\), but the header has 3"),
        ("t,lat,lon", [(0.0, 1.0, 2.0)], r"line 1: unknown column 'lat'"),
    ],
)
def test_bad_files_are_refused_in_one_line(
    tmp_path: Path, header: str, rows: list[tuple[float, ...]], message: str
) -> None:
    path = _write(tmp_path / "bad.csv", header, rows)
    with pytest.raises(ModelError, match=message) as info:
        RecordedTarget.from_csv(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_other_bad_inputs_are_refused_in_one_line(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match=r"missing\.csv: track file not found"):
        RecordedTarget.from_csv(tmp_path / "missing.csv")
    (tmp_path / "word.csv").write_text("t,x,y\n0,1,one\n", encoding="utf-8")
    with pytest.raises(ModelError, match=r"word\.csv line 2: y = 'one' is not a number"):
        RecordedTarget.from_csv(tmp_path / "word.csv")
    short = RecordedTarget.from_positions([0.0, 1.0, 2.5], [[0.0, 0.0]] * 3, tau=1.0)
    with pytest.raises(ModelError, match=r"covers 2 step\(s\).*lower study\.steps to 2"):
        short.true_path(NAN4, 3, 0, np.random.default_rng(0))
    with pytest.raises(ModelError, match="needs a track"):
        RecordedTarget().true_start(NAN4, 0)
    with pytest.raises(ModelError, match="sample 1: time"):
        Track(np.array([0.0, 0.0]), np.zeros((2, 2)))
