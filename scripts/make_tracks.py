"""Make the recorded tracks shipped with ``scenarios/recorded.toml`` (run once; committed).

    python scripts/make_tracks.py

writes ``scenarios/tracks/*.csv`` and the identical packaged copies
``src/infoacq/scenarios/tracks/*.csv``. The output is deterministic (fixed seeds, fixed
rounding): running it again rewrites the same bytes.

The tracks are synthetic, not measured: manoeuvring motion in the world of
``scenarios/paper.toml`` (metres and seconds; the target starts at the origin heading
roughly east, into the fog bank north-east of it). Each track is a list of legs, each a
commanded speed and heading held for a while, drawn from the track's own seeded
generator:

- ``walker-*``: pedestrian-like, 0.5-1.3 m/s, stops of 2-5 s, sharp turns of 60-120 degrees;
- ``cart-*``: vehicle-like, 0.9-1.5 m/s, turns of 30-90 degrees, a single short stop.

The motion is integrated at 0.05 s with an acceleration limit (1.5 m/s^2 for walkers,
0.8 m/s^2 for carts) and a turn-rate limit (120 and 45 degrees/s), so speed changes and
turns take time; the speed never exceeds 1.5 m/s (asserted). The headings are kept within
100 degrees of east so that the track crosses the paper's fog bank instead of leaving the
scene. The tracks are sampled at an irregular rate: 0.5 s steps with a uniform jitter of
+-0.15 s, so that the loader's resampling to the scenario's time step (1 s) is exercised.
Each CSV has the columns ``t,x,y`` (no velocities: the loader differences the positions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
OUT = (ROOT / "scenarios" / "tracks", ROOT / "src" / "infoacq" / "scenarios" / "tracks")

#: Seconds of each track (the scenario runs 45 steps of 1 s; every track covers more).
DURATION = 56.0
#: The integration step (s), and the nominal sample step and its jitter (s).
DT = 0.05
SAMPLE = 0.5
JITTER = 0.15
#: No track is faster than this (m/s).
MAX_SPEED = 1.5


@dataclass(frozen=True)
class Kind:
    """How a kind of mover moves: speed range (m/s), stop length (s), turn sizes (deg),
    leg length (s), limits of acceleration (m/s^2) and turn rate (deg/s), stops per track."""

    speeds: tuple[float, float]
    stop: tuple[float, float]
    turns: tuple[float, float]
    leg: tuple[float, float]
    accel: float
    turn_rate: float
    stop_chance: float


WALKER = Kind((0.5, 1.3), (2.0, 5.0), (60.0, 120.0), (4.0, 9.0), 1.5, 120.0, 0.3)
CART = Kind((0.9, 1.5), (1.5, 3.0), (30.0, 90.0), (5.0, 11.0), 0.8, 45.0, 0.1)

#: The tracks: file name, kind and seed.
TRACKS = (
    ("walker-a", WALKER, 11),
    ("walker-b", WALKER, 12),
    ("walker-c", WALKER, 13),
    ("cart-a", CART, 21),
    ("cart-b", CART, 22),
)


def legs(kind: Kind, rng: np.random.Generator) -> list[tuple[float, float, float]]:
    """Commanded ``(speed, heading in degrees, duration)`` legs covering ``DURATION``."""
    out: list[tuple[float, float, float]] = []
    heading = float(rng.uniform(-20.0, 20.0))
    t = 0.0
    while t < DURATION + 5.0:
        if out and out[-1][0] > 0 and rng.random() < kind.stop_chance:
            out.append((0.0, heading, float(rng.uniform(*kind.stop))))
        else:
            if out:
                turn = float(rng.uniform(*kind.turns)) * (1 if rng.random() < 0.5 else -1)
                # keep within 100 degrees of east: turn the other way if it would leave
                if abs(heading + turn) > 100.0:
                    turn = -turn
                heading += turn
            out.append((float(rng.uniform(*kind.speeds)), heading, float(rng.uniform(*kind.leg))))
        t += out[-1][2]
    return out


def integrate(kind: Kind, plan: list[tuple[float, float, float]]) -> np.ndarray:
    """``(n, 3)`` rows ``t, x, y`` at ``DT`` following the legs under the limits."""
    rows = [(0.0, 0.0, 0.0)]
    x = y = 0.0
    speed, heading = 0.0, plan[0][1]
    t = 0.0
    for target_speed, target_heading, duration in plan:
        end = t + duration
        while t < end - 1e-9 and t < DURATION + 1.0:
            turn = max(-kind.turn_rate * DT, min(kind.turn_rate * DT, target_heading - heading))
            # turn while moving; a mover at rest turns on the spot
            heading += turn
            ds = max(-kind.accel * DT, min(kind.accel * DT, target_speed - speed))
            speed = min(MAX_SPEED, max(0.0, speed + ds))
            x += speed * DT * math.cos(math.radians(heading))
            y += speed * DT * math.sin(math.radians(heading))
            t += DT
            rows.append((t, x, y))
    return np.array(rows)


def sample(path: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The path at irregular times: ``SAMPLE`` steps with a uniform jitter of ``JITTER``
    (the first sample at 0, the last at or after ``DURATION``)."""
    times = [0.0]
    while times[-1] < DURATION:
        times.append(times[-1] + SAMPLE + float(rng.uniform(-JITTER, JITTER)))
    t = np.round(np.array(times), 3)
    x, y = (np.interp(t, path[:, 0], path[:, i]) for i in (1, 2))
    return np.stack([t, x, y], axis=1)


def main() -> None:
    for d in OUT:
        d.mkdir(parents=True, exist_ok=True)
    for name, kind, seed in TRACKS:
        rng = np.random.default_rng(seed)
        path = integrate(kind, legs(kind, rng))
        samples = sample(path, rng)
        steps = np.diff(samples[:, 1:], axis=0)
        speeds = np.hypot(*steps.T) / np.diff(samples[:, 0])
        assert speeds.max() <= MAX_SPEED + 1e-6, (name, speeds.max())
        text = "t,x,y\n" + "".join(f"{t:.3f},{x:.3f},{y:.3f}\n" for t, x, y in samples)
        for d in OUT:
            (d / f"{name}.csv").write_text(text, encoding="utf-8")
        print(
            f"{name}: {len(samples)} samples over {samples[-1, 0]:.1f} s, ends at"
            f" ({samples[-1, 1]:.1f}, {samples[-1, 2]:.1f}) m, speed up to {speeds.max():.2f} m/s,"
            f" stopped {np.mean(speeds < 0.05):.0%} of the time"
        )


if __name__ == "__main__":
    main()
