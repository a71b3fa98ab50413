"""The cases of the second bad-input corpus, each named by what it tries.

A case is a command line (``infoacq run|plan|verify|animate|plot ...``) and the files it
reads: a scenario built from a shipped one (:func:`patched`) or written as raw bytes, and
whatever maps, tracks or special files (a FIFO, a symlink to ``/dev/zero``, a sparse file) it
names. Every case expects either a clean refusal (one line, exit 2, nothing left in
``--out``) or, where the input is valid and bounded, to be accepted (``why`` says why
accepting is right). The families:

* the scenario file itself (special files, sizes, encodings, TOML nesting);
* ``[map]`` files (PNG and ``.npy`` headers that lie, decompression bombs, dtypes, shapes,
  special files) and ``[[obstacles]]`` polygons;
* recorded tracks (special files, sizes, times, coordinates);
* robots and teams (sizes of control sets and teams, starts, SE(2) primitives);
* targets (counts, weights, motions' parameters);
* sensors (with the filters that cannot use them, degenerate geometry);
* planners (horizons, samples, budgets, the keep-the-target options);
* the command line's options and the results files the other commands read.
"""

from __future__ import annotations

import copy
import struct
import tomllib
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

from infoacq.sim.config import dump_toml

#: The outcomes a case may have (:func:`tests.corpus2.run.classify`).
CLASSES = ("clean", "traceback", "signal", "hang", "memory", "accepted", "partial")

#: A file of a case: its bytes, a function making them (large files, made when run), or a
#: special file: ``"fifo"``, ``"devzero"`` (a symlink to /dev/zero), ``"dir"``,
#: ``"dangling"`` (a symlink to nothing), ``"loop"`` (a symlink to itself), ``("sparse", n)``
#: (an ``n``-byte file of zeros that takes no disk).
FileSpec = bytes | Callable[[], bytes] | str | tuple[str, int]

RUN = ("run", "{scenario}", "--out", "{out}", "--workers", "1", "--quiet")
RUN2 = ("run", "{scenario}", "--out", "{out}", "--workers", "2", "--quiet")
PLAN = ("plan", "{scenario}", "--json")
VERIFY = ("verify", "{scenario}", "--samples", "1")


@dataclass(frozen=True)
class Case:
    """One input tried: ``argv`` (``{scenario}``, ``{out}`` and ``{results}`` are filled in by
    the runner), the files of its folder (``scenario.toml`` is the scenario) and the outcome
    it must have."""

    id: str
    argv: tuple[str, ...]
    files: dict[str, FileSpec] = field(default_factory=dict)
    expect: str = "clean"
    why: str = ""
    #: The stored study of :data:`RESULTS_SCENARIO` the case reads (``{results}``): ``""``
    #: none, ``"intact"``, or its ``results.nc`` damaged: ``"flip-4-KiB"`` (4 KiB in the
    #: middle inverted), ``"truncated"`` (cut in half), ``"garbage"`` (not netCDF).
    results: str = ""


def shipped(name: str) -> dict[str, Any]:
    """The shipped scenario ``name`` as a dict (read with the standard library)."""
    text = (resources.files("infoacq.scenarios") / f"{name}.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


def small_study(data: dict[str, Any], runs: int = 1, steps: int = 3) -> dict[str, Any]:
    """``data`` with a study of ``runs`` runs of ``steps`` steps (cases run quickly)."""
    data.setdefault("study", {})
    data["study"]["runs"] = runs
    data["study"]["steps"] = steps
    return data


def patched(
    base: str, edit: Callable[[dict[str, Any]], None] | None = None, *, small: bool = True
) -> bytes:
    """The TOML of shipped scenario ``base`` (a small study unless ``small=False``) after
    ``edit`` changed its dict in place. The files the shipped scenario names (a map,
    tracks) are given by their installed paths, so that the case's folder need not hold
    them."""
    data = copy.deepcopy(shipped(base))
    folder = resources.files("infoacq.scenarios")
    if data.get("map", {}).get("file"):
        data["map"]["file"] = str(folder / data["map"]["file"])
    for target in [data.get("target", {}), *data.get("targets", [])]:
        if isinstance(target.get("trajectories"), str):
            target["trajectories"] = str(folder / target["trajectories"])
    if small:
        small_study(data)
    if edit is not None:
        edit(data)
    return dump_toml(data).encode("utf-8")


def one_policy(data: dict[str, Any], policy: dict[str, Any]) -> None:
    """Keep one policy only."""
    data["policies"] = [policy]


def setter(path: str, value: Any) -> Callable[[dict[str, Any]], None]:
    """An edit setting the dotted ``path`` (``"sensor.max_range"``; a numeric part indexes a
    list) to ``value``."""

    def edit(data: dict[str, Any]) -> None:
        parts = path.split(".")
        node: Any = data
        for part in parts[:-1]:
            node = node[int(part)] if part.isdigit() else node.setdefault(part, {})
        last = parts[-1]
        if last.isdigit():
            node[int(last)] = value
        else:
            node[last] = value

    return edit


def chain(*edits: Callable[[dict[str, Any]], None]) -> Callable[[dict[str, Any]], None]:
    """The edits one after another."""

    def edit(data: dict[str, Any]) -> None:
        for e in edits:
            e(data)

    return edit


# --------------------------------------------------------------------------------------------
# Files: PNG and .npy written by hand (the corpus does not trust the loaders' writers)
# --------------------------------------------------------------------------------------------


def _png_chunk(kind: bytes, payload: bytes) -> bytes:
    crc = zlib.crc32(kind + payload) & 0xFFFFFFFF
    return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", crc)


def png(
    width: int,
    height: int,
    *,
    bit_depth: int = 8,
    colour: int = 0,
    rows: Callable[[int], bytes] | None = None,
    truncate: bool = False,
) -> bytes:
    """A PNG of ``width × height`` (grey, 8 bit by default) with white pixels, or the rows
    ``rows(y)`` give (filter byte included); ``truncate`` cuts the image data in half."""
    channels = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}[colour]
    row_bytes = (width * channels * bit_depth + 7) // 8
    header = struct.pack(">IIBBBBB", width, height, bit_depth, colour, 0, 0, 0)
    squash = zlib.compressobj(9)
    parts = []
    white = b"\x00" + b"\xff" * row_bytes
    for y in range(height):
        parts.append(squash.compress(rows(y) if rows is not None else white))
    parts.append(squash.flush())
    data = b"".join(parts)
    if truncate:
        data = data[: len(data) // 2]
    chunks = [_png_chunk(b"IHDR", header)]
    if colour == 3:
        chunks.append(_png_chunk(b"PLTE", b"\xff\xff\xff\x00\x00\x00"))
    chunks += [_png_chunk(b"IDAT", data), _png_chunk(b"IEND", b"")]
    return b"\x89PNG\r\n\x1a\n" + b"".join(chunks)


def png_bomb(side: int = 20000) -> bytes:
    """A ``side × side`` grey PNG of white pixels: a few hundred kB that decode to
    ``side²`` bytes (a decompression bomb)."""
    squash = zlib.compressobj(9)
    row = b"\x00" + b"\xff" * side
    block = row * 100
    parts = [squash.compress(block) for _ in range(side // 100)]
    parts.append(squash.flush())
    header = struct.pack(">IIBBBBB", side, side, 8, 0, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + _png_chunk(b"IHDR", header)
        + _png_chunk(b"IDAT", b"".join(parts))
        + _png_chunk(b"IEND", b"")
    )


def npy(
    shape: tuple[int, ...], descr: str = "<f8", data: bytes | None = None, fortran=False
) -> bytes:
    """An ``.npy`` (format 1.0) whose header declares ``shape`` and ``descr``; ``data`` is the
    payload (default: zeros for the declared shape, capped at 1 MB)."""
    header = f"{{'descr': {descr!r}, 'fortran_order': {fortran}, 'shape': {shape!r}, }}"
    pad = 64 - (10 + len(header) + 1) % 64
    header_bytes = (header + " " * pad + "\n").encode("latin1")
    if data is None:
        count = 1
        for s in shape:
            count *= s
        size = {"<f8": 8, ">f8": 8, "<f4": 4, "|b1": 1, "|u1": 1, "<c16": 16, "<i8": 8}.get(
            descr, 8
        )
        data = b"\x00" * min(count * size, 1 << 20)
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header_bytes)) + header_bytes + data


def csv(
    rows: list[tuple[float, ...]] | Iterator[tuple[float, ...]], header: str = "t,x,y"
) -> bytes:
    """A track file: the header line and one line per row."""
    lines = [header] + [",".join(repr(float(v)) for v in row) for row in rows]
    return ("\n".join(lines) + "\n").encode("utf-8")


def straight_track(samples: int = 20, dt: float = 1.0, speed: float = 1.0) -> bytes:
    """A track along x at ``speed`` m/s, ``samples`` samples ``dt`` apart."""
    return csv((k * dt, 10.0 + speed * k * dt, 0.0) for k in range(samples))


def nested_arrays(depth: int) -> bytes:
    """A scenario whose description is an array nested ``depth`` deep."""
    return ("description = " + "[" * depth + "]" * depth + "\n").encode()


def nested_tables(depth: int) -> bytes:
    """A scenario with an inline table nested ``depth`` deep."""
    return ("x = " + "{a = " * depth + "1" + "}" * depth + "\n").encode()


def recorded(data: dict[str, Any], **target: Any) -> None:
    """Make the first target a recorded one (``target`` are its keys)."""
    data["target"] = {"type": "recorded", "tau": 1.0, "q": 0.1, "Sigma0": 1.0, **target}
    data.pop("inputs", None)


# --------------------------------------------------------------------------------------------
# The families
# --------------------------------------------------------------------------------------------

COMMANDS = {"run": RUN, "plan": PLAN, "verify": VERIFY}


#: The inputs that are valid and bounded, with why accepting them is right. They are tried
#: with ``infoacq plan`` only (a whole study of each would add nothing but time).
ACCEPTED: dict[str, str] = {
    "scenario-utf8-bom": "a UTF-8 byte-order mark (as some editors write) is read as UTF-8",
    "policies-10000": "ten thousand policies are valid; a plan uses one of them",
    "clouds-100000": "a hundred thousand clouds are valid and cheap to test",
    "map-png-1x1": "a one-pixel map is a valid (tiny) map",
    "map-png-16-bit": "a 16-bit grey PNG is a valid image, read as grey levels",
    "map-png-rgba": "an RGBA PNG is a valid image, read as grey levels",
    "map-png-palette": "a palette PNG is a valid image, read as grey levels",
    "slowdown-1e-300": "a robot that all but stops in a cloud is valid",
    "target-weights-1e-300-and-1": "a negligible target weight is valid (its cost stays finite)",
    "target-weights-1e200-both": "equal large weights only scale the cost, which stays finite",
    "delta-1e308": "a crossing distance larger than the world is valid (prune by cost only)",
    "anytime-levels-64": "64 rounds are within the anytime planner's node budget",
    "team-bearing-and-range-uif": "the team's range sensor sees the unknown input",
    "track-1000000-samples": "a long, finely sampled track is valid and resampled to tau",
    "track-100-m-per-step": "a track faster than the robot is valid (with a warning)",
    "track-bom-header": "a UTF-8 byte-order mark in a CSV file is read as UTF-8",
    "track-wgs84-near-pole": "a track near the pole is valid (the projection is ellipsoidal)",
    "track-wgs84-antipodal-jump": "an antipodal jump is valid data (warned: faster than the robot)",
    "track-time-1e300": "a track whose samples are far apart in time is valid",
    "track-glob-2000-files": "2000 small tracks are valid (run r replays file r mod 2000)",
    "sensor-field-of-view-1e-9": "a very narrow view is valid (the target is rarely seen)",
    "epsilon-inf": "epsilon = inf is documented (prune by delta-crossing only)",
    "anytime-time-budget-1e-9": "a tiny time budget is valid: anytime RVI returns its first plan",
    "targets-100": "a hundred targets are valid; their plans fit the memory budget",
    "rvi-horizon-40": "a long RVI horizon is valid; its layers are held to the memory budget",
    "target-weight-1e300": "1e300 is below the largest weight whose cost stays finite (~1e304)",
    "ttenv-box-1e9-wide": "a very large box is valid for ttenv's target",
    "search-particles-4096-horizon-6": "the largest re-acquisition search fits the memory budget",
}


def _each_command(
    stem: str, files: dict[str, FileSpec], commands: tuple[str, ...] = ("run", "plan", "verify")
) -> list[Case]:
    if stem in ACCEPTED:
        return [Case(f"{stem}/plan", PLAN, files, "accepted", ACCEPTED[stem])]
    return [Case(f"{stem}/{c}", COMMANDS[c], files) for c in commands]


def scenario_file_cases() -> list[Case]:
    """The scenario path itself: special files, sizes, encodings, TOML nesting."""
    cases: list[Case] = []
    specials: dict[str, FileSpec] = {
        "scenario-symlink-to-dev-zero": "devzero",
        "scenario-fifo": "fifo",
        "scenario-directory": "dir",
        "scenario-dangling-symlink": "dangling",
        "scenario-symlink-loop": "loop",
        "scenario-sparse-2-GiB": ("sparse", 2 << 30),
        "scenario-empty-file": b"",
        "scenario-binary-garbage": bytes(range(256)) * 64,
        "scenario-nul-bytes": b"name = 'x'\x00\x00\n",
        "scenario-latin1": "name = 'caf\xe9'\n".encode("latin1"),
    }
    for stem, spec in specials.items():
        cases += _each_command(stem, {"scenario.toml": spec})
    cases += _each_command(
        "scenario-utf8-bom", {"scenario.toml": b"\xef\xbb\xbf" + patched("small")}
    )
    nesting = {
        "toml-100000-nested-arrays": nested_arrays(100_000),
        "toml-5000-nested-inline-tables": nested_tables(5_000),
        "toml-500-nested-arrays": nested_arrays(500),
        "toml-5000-dotted-key-parts": ("a" + ".a" * 5000 + " = 1\n").encode(),
        "toml-5000-deep-table-header": ("[" + ".".join(["t"] * 5000) + "]\n").encode(),
        "toml-description-50-MB": b'description = "' + b"x" * (50 << 20) + b'"\n',
        "toml-duplicate-key": b"name = 'a'\nname = 'b'\n",
    }
    for stem, spec in nesting.items():
        cases += _each_command(stem, {"scenario.toml": spec}, ("run", "plan"))
    big_lists = {
        "inputs-steps-1000000-entries": setter("inputs.steps", list(range(1_000_000))),
        "policies-10000": lambda d: d.__setitem__(
            "policies",
            [{"name": f"p{i}", "method": "greedy", "filter": "kalman"} for i in range(10_000)],
        ),
        "clouds-100000": lambda d: d.__setitem__(
            "clouds",
            [{"center": [float(i), 50.0], "radius": 0.1} for i in range(100_000)],
        ),
    }
    for stem, edit in big_lists.items():
        cases += _each_command(stem, {"scenario.toml": patched("small", edit)}, ("run", "plan"))
    return cases


def map_cases() -> list[Case]:
    """``[map]`` files and ``[[obstacles]]`` polygons."""

    def with_map(name: str, **keys: Any) -> bytes:
        return patched("office-se2", setter("map", {"file": name, "resolution": 0.25, **keys}))

    files: dict[str, tuple[str, FileSpec]] = {
        "map-png-decompression-bomb-20000x20000": ("m.png", png_bomb),
        "map-png-header-claims-100000x100000": (
            "m.png",
            png(100_000, 100_000, truncate=True, rows=lambda y: b""),
        ),
        "map-png-truncated-data": ("m.png", png(64, 64, truncate=True)),
        "map-png-not-a-png": ("m.png", b"this is not an image\n"),
        "map-png-zero-bytes": ("m.png", b""),
        "map-png-1x1": ("m.png", png(1, 1)),
        "map-png-16-bit": ("m.png", png(64, 64, bit_depth=16)),
        "map-png-rgba": ("m.png", png(64, 64, colour=6)),
        "map-png-palette": ("m.png", png(64, 64, colour=3, rows=lambda y: b"\x00" + b"\x00" * 64)),
        "map-npy-header-claims-1e10-cells": ("m.npy", npy((100_000, 100_000))),
        "map-npy-3d": ("m.npy", npy((4, 4, 4))),
        "map-npy-1d": ("m.npy", npy((16,))),
        "map-npy-0x0": ("m.npy", npy((0, 0))),
        "map-npy-object-dtype": ("m.npy", npy((2, 2), "|O", b"\x80\x04N.")),
        "map-npy-complex": ("m.npy", npy((8, 8), "<c16")),
        "map-npy-nan": ("m.npy", npy((2, 2), "<f8", struct.pack("<4d", *(float("nan"),) * 4))),
        "map-npy-truncated": ("m.npy", npy((64, 64), "<f8", b"\x00" * 100)),
        "map-npy-bad-magic": ("m.npy", b"\x93NUMPZ" + b"\x00" * 100),
        "map-npy-header-not-a-dict": (
            "m.npy",
            b"\x93NUMPY\x01\x00" + struct.pack("<H", 6) + b"[1,2]\n",
        ),
        "map-npy-header-huge-length": ("m.npy", b"\x93NUMPY\x02\x00" + struct.pack("<I", 1 << 31)),
        "map-npy-values-2-and-minus-1": (
            "m.npy",
            npy((2, 2), "<f8", struct.pack("<4d", 2, -1, 0, 1)),
        ),
        "map-symlink-to-dev-zero": ("m.npy", "devzero"),
        "map-fifo": ("m.npy", "fifo"),
        "map-directory": ("m.npy", "dir"),
        "map-sparse-4-GiB-npy": ("m.npy", ("sparse", 4 << 30)),
        "map-unknown-extension": ("m.bmp", b"BM" + b"\x00" * 60),
    }
    cases: list[Case] = []
    for stem, (name, spec) in files.items():
        cases += _each_command(stem, {"scenario.toml": with_map(name), name: spec}, ("run", "plan"))
    geometry: dict[str, Callable[[dict[str, Any]], None]] = {
        "map-resolution-1e-9": setter("map.resolution", 1e-9),
        "map-resolution-1e9": setter("map.resolution", 1e9),
        "map-origin-1e300": setter("map.origin", [1e300, 1e300]),
        "map-file-outside-folder": setter("map.file", "../../../../../etc/passwd"),
        "map-file-missing": setter("map.file", "nowhere.png"),
    }
    for stem, edit in geometry.items():
        cases.append(Case(f"{stem}/run", RUN, {"scenario.toml": patched("office-se2", edit)}))
    square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
    import math

    ring = [
        [
            30.0 + 5 * math.cos(2 * math.pi * i / 100_000),
            30 + 5 * math.sin(2 * math.pi * i / 100_000),
        ]
        for i in range(100_000)
    ]
    polygons: dict[str, Any] = {
        "polygon-100000-vertices": [{"vertices": ring}],
        "polygon-10000-obstacles": [{"vertices": [[x + 40.0, y + 40.0] for x, y in square]}]
        * 10_000,
        "polygon-two-vertices": [{"vertices": [[0.0, 0.0], [1.0, 1.0]]}],
        "polygon-zero-area": [{"vertices": [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]}],
        "polygon-self-intersecting": [
            {"vertices": [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]}
        ],
        "polygon-vertex-1e300": [{"vertices": [[0.0, 0.0], [1e300, 0.0], [0.0, 1e300]]}],
        "polygon-covers-the-robot": [
            {"vertices": [[-1e3, -1e3], [1e3, -1e3], [1e3, 1e3], [-1e3, 1e3]]}
        ],
    }
    for stem, obstacles in polygons.items():
        scenario = patched("small", setter("obstacles", obstacles))
        cases += _each_command(stem, {"scenario.toml": scenario}, ("run", "plan"))
    return cases


def track_cases() -> list[Case]:
    """Recorded tracks."""

    def scenario(**target: Any) -> bytes:
        return patched("small", lambda d: recorded(d, trajectory="t.csv", **target))

    tracks: dict[str, tuple[FileSpec, dict[str, Any]]] = {
        "track-symlink-to-dev-zero": ("devzero", {}),
        "track-fifo": ("fifo", {}),
        "track-directory": ("dir", {}),
        "track-sparse-2-GiB": (("sparse", 2 << 30), {}),
        "track-binary-garbage": (bytes(range(256)) * 16, {}),
        "track-empty": (b"", {}),
        "track-header-only": (b"t,x,y\n", {}),
        "track-positions-1e308": (
            csv([(0, 1e308, 0), (1, -1e308, 0), (2, 1e308, 0), (3, 0, 0), (4, 0, 0)]),
            {},
        ),
        "track-two-samples-1e9-s-apart-steps-track": (
            csv([(0, 0, 0), (1e9, 1, 0)]),
            {"__steps": "track"},
        ),
        "track-time-1e300": (csv([(0, 0, 0), (1e300, 1, 0)]), {}),
        "track-wgs84-latitude-91": (
            csv([(0, 91.0, 0.0), (1, 91.0, 0.1), (2, 91.0, 0.2), (3, 91.0, 0.3)], "t,lat,lon"),
            {"crs": "wgs84"},
        ),
        "track-wgs84-antipodal-jump": (
            csv([(0, 0.0, 0.0), (1, 0.0, 179.9999), (2, 0.0, 0.0), (3, 0.0, 179.99)], "t,lat,lon"),
            {"crs": "wgs84"},
        ),
        "track-wgs84-near-pole": (
            csv([(k, 89.99999, 10.0 * k) for k in range(6)], "t,lat,lon"),
            {"crs": "wgs84"},
        ),
        "track-tab-separated": (b"t\tx\ty\n0\t0\t0\n1\t1\t0\n2\t2\t0\n3\t3\t0\n", {}),
        "track-duplicate-times": (csv([(0, 0, 0), (0, 1, 0), (1, 2, 0), (2, 3, 0)]), {}),
        "track-inf-string": (b"t,x,y\n0,0,0\n1,inf,0\n2,0,0\n3,0,0\n", {}),
        "track-1000000-samples": (straight_track(1_000_000, 0.001, 1.0), {}),
        "track-100-m-per-step": (straight_track(20, 1.0, 100.0), {}),
        "track-bom-header": (b"\xef\xbb\xbf" + straight_track(20), {}),
    }
    cases: list[Case] = []
    for stem, (spec, keys) in tracks.items():
        steps = keys.pop("__steps", None)
        text = scenario(**keys)
        if steps is not None:
            data = tomllib.loads(text.decode())
            data["study"]["steps"] = steps
            text = dump_toml(data).encode()
        cases += _each_command(stem, {"scenario.toml": text, "t.csv": spec}, ("run",))
    glob = patched("small", lambda d: recorded(d, trajectories="tracks/*.csv"))
    many = {f"tracks/{i:04d}.csv": straight_track(10) for i in range(2000)}
    cases += _each_command("track-glob-2000-files", {"scenario.toml": glob, **many})
    return cases


def robot_cases() -> list[Case]:
    """Robots and teams."""

    def team(n: int, method: str, **options: Any) -> bytes:
        def edit(d: dict[str, Any]) -> None:
            base = {k: v for k, v in d["robot"].items() if k != "name"}
            d["robots"] = [{"name": f"robot {i + 2}", **base} for i in range(n - 1)]
            d["policies"] = [{"name": "p", "method": method, "filter": "uif", "options": options}]

        return patched("team-2", edit)

    cases: list[Case] = []
    for n in (18, 50, 200):
        cases.append(
            Case(
                f"team-{n}-robots-coordinate-descent/run",
                RUN,
                {"scenario.toml": team(n, "coordinate_descent")},
            )
        )
        cases.append(
            Case(
                f"team-{n}-robots-coordinate-descent/plan",
                PLAN,
                {"scenario.toml": team(n, "coordinate_descent")},
            )
        )
    for n in (3, 4):
        cases.append(Case(f"team-{n}-robots-joint-rvi/run", RUN, {"scenario.toml": team(n, "rvi")}))
        cases.append(
            Case(
                f"team-{n}-robots-joint-exhaustive/plan",
                PLAN,
                {"scenario.toml": team(n, "exhaustive")},
            )
        )
    cases.append(Case("team-1000-robots-greedy/run", RUN, {"scenario.toml": team(1000, "greedy")}))
    se2 = {
        "se2-1000000-primitives": chain(
            setter("robot.speeds", [float(i) / 1000 for i in range(1000)]),
            setter("robot.turn_rates", [float(i) / 10 for i in range(1000)]),
        ),
        "se2-10000-primitives-1000-path-samples": chain(
            setter("robot.speeds", [float(i) / 100 for i in range(100)]),
            setter("robot.turn_rates", [float(i) / 10 for i in range(100)]),
            setter("robot.path_samples", 1000),
        ),
        "se2-speeds-1e308": setter("robot.speeds", [0.0, 1e308]),
        "se2-turn-rates-1e308": setter("robot.turn_rates", [0.0, 1e308]),
        "se2-speeds-empty": setter("robot.speeds", []),
        "se2-heading-weight-1e308": setter("robot.heading_weight", 1e308),
        "se2-start-inside-wall": setter("robot.start", [[0.1, 0.1, 0.0]]),
        "se2-start-outside-map": setter("robot.start", [[-100.0, -100.0, 0.0]]),
        "se2-start-1e300": setter("robot.start", [[1e300, 1e300, 0.0]]),
        "se2-start-two-entries": setter("robot.start", [[5.0, 15.0]]),
    }
    for stem, edit in se2.items():
        scenario = patched("office-se2", edit)
        cases += _each_command(stem, {"scenario.toml": scenario}, ("run", "plan"))
    speed_heading = {
        "headings-100000": setter("robot.headings", [i * 0.001 for i in range(100_000)]),
        "speeds-1e308": setter("robot.speeds", [0.0, 1e308]),
        "speeds-empty": setter("robot.speeds", []),
        "headings-nan-string": setter("robot.headings", ["nan"]),
        "slowdown-1e-300": setter("robot.slowdown", 1e-300),
        "start-annulus-1e300": setter(
            "robot.start", {"around_target": True, "min_distance": 1e300, "max_distance": 1e301}
        ),
        "start-annulus-inside-out": setter(
            "robot.start", {"around_target": True, "min_distance": 10.0, "max_distance": 5.0}
        ),
        "start-all-in-clouds": chain(
            setter("clouds", [{"lower": [-1e4, -1e4], "upper": [1e4, 1e4]}]),
            setter("robot.start", {"around_target": True, "outside_clouds": True}),
        ),
    }
    for stem, edit in speed_heading.items():
        cases += _each_command(stem, {"scenario.toml": patched("small", edit)}, ("run", "plan"))
    radius = chain(setter("robot.radius", 1e300), setter("robots.0.radius", 1e300))
    cases += _each_command(
        "team-robot-radius-1e300", {"scenario.toml": patched("team-2", radius)}, ("run", "plan")
    )
    dup = patched("team-2", setter("robots.0.name", "robot 1"))
    cases += _each_command("team-duplicate-robot-names", {"scenario.toml": dup}, ("run", "plan"))
    return cases


def target_cases() -> list[Case]:
    """Targets: counts, weights and the motions' parameters."""

    def targets(n: int) -> Callable[[dict[str, Any]], None]:
        def edit(d: dict[str, Any]) -> None:
            d["targets"] = [
                {"q": 0.05, "y0": [float(i), 5.0, 0.8, 0.1], "Sigma0": 1.0} for i in range(n - 1)
            ]

        return edit

    edits: dict[str, tuple[str, Callable[[dict[str, Any]], None]]] = {
        "targets-1000": ("two-targets", targets(1000)),
        "targets-100": ("two-targets", targets(100)),
        "target-weight-1e300": ("two-targets", setter("target.weight", 1e300)),
        "target-weights-1e-300-and-1": ("two-targets", setter("target.weight", 1e-300)),
        "target-weights-1e200-both": (
            "two-targets",
            chain(setter("target.weight", 1e200), setter("targets.0.weight", 1e200)),
        ),
        "targets-mixed-state-sizes": (
            "two-targets",
            setter(
                "targets.0",
                {"type": "ttenv_static", "y0": [0.0, 5.0], "box": [-50.0, -50.0, 50.0, 50.0]},
            ),
        ),
        "target-y0-1e300": ("small", setter("target.y0", [1e300, 0.0, 1.0, 0.0])),
        "target-velocity-1e300": ("small", setter("target.y0", [0.0, 0.0, 1e300, 0.0])),
        "target-Sigma0-1e300": ("small", setter("target.Sigma0", 1e300)),
        "target-Sigma0-1e-300": ("small", setter("target.Sigma0", 1e-300)),
        "target-q-1e300": ("small", setter("target.q", 1e300)),
        "target-q-1e-300": ("small", setter("target.q", 1e-300)),
        "target-tau-1e-300": ("small", setter("target.tau", 1e-300)),
        "target-tau-1e300": ("small", setter("target.tau", 1e300)),
        "inputs-acceleration-1e300": (
            "small",
            setter("inputs.accelerations", [[0.0, 1e300], [0.0, -1.0]]),
        ),
        "inputs-random-magnitude-1e300": (
            "small",
            setter("inputs", {"steps": [1, 2], "random": {"magnitude": [1e299, 1e300]}}),
        ),
        "waypoints-100000": (
            "small",
            setter(
                "target",
                {
                    "type": "waypoints",
                    "y0": [0.0, 0.0, 1.0, 0.0],
                    "waypoints": [[float(i % 7), float(i % 5)] for i in range(100_000)],
                    "tau": 1.0,
                },
            ),
        ),
        "waypoints-all-equal": (
            "small",
            setter(
                "target",
                {
                    "type": "waypoints",
                    "y0": [0.0, 0.0, 1.0, 0.0],
                    "waypoints": [[1.0, 1.0]] * 5,
                    "tau": 1.0,
                },
            ),
        ),
        "waypoints-speed-1e308": (
            "small",
            setter(
                "target",
                {"type": "waypoints", "y0": [0.0, 0.0, 1.0, 0.0], "speeds": 1e308, "tau": 1.0},
            ),
        ),
        "waypoints-speed-1e-300": (
            "small",
            setter(
                "target",
                {"type": "waypoints", "y0": [0.0, 0.0, 1.0, 0.0], "speeds": 1e-300, "tau": 1.0},
            ),
        ),
        "turn-max-turn-rate-1e308": (
            "small",
            setter(
                "target",
                {
                    "type": "coordinated_turn",
                    "y0": [0.0, 0.0, 1.0, 0.0],
                    "max_turn_rate": 1e308,
                    "turn_rate_noise": 1e300,
                    "tau": 1.0,
                },
            ),
        ),
        "evasive-max-speed-1e308": (
            "small",
            setter(
                "target",
                {
                    "type": "evasive",
                    "y0": [0.0, 0.0, 1.0, 0.0],
                    "max_speed": 1e308,
                    "max_acceleration": 1e308,
                    "tau": 1.0,
                },
            ),
        ),
        "evasive-wander-1e300": (
            "small",
            setter(
                "target",
                {"type": "evasive", "y0": [0.0, 0.0, 1.0, 0.0], "wander": 1e300, "tau": 1.0},
            ),
        ),
        "ttenv-cell-size-1e-6": ("ttenv-v1", setter("target.cell_size", 1e-6)),
        "ttenv-box-1e9-wide": ("ttenv-v1", setter("target.box", [-1e9, -1e9, 1e9, 1e9])),
        "ttenv-box-degenerate": ("ttenv-v1", setter("target.box", [0.0, 0.0, 0.0, 0.0])),
        "ttenv-margin-1e300": ("ttenv-v1", setter("target.margin2wall", 1e300)),
    }
    cases: list[Case] = []
    for stem, (base, edit) in edits.items():
        scenario = patched(base, edit)
        cases += _each_command(stem, {"scenario.toml": scenario}, ("run", "plan"))
    return cases


def sensor_cases() -> list[Case]:
    """Sensors, also with filters that cannot use them."""
    kalman = {"name": "p", "method": "rvi", "filter": "kalman"}
    edits: dict[str, tuple[str, Callable[[dict[str, Any]], None]]] = {
        "bearing-only-predictor-uif": (
            "bearing-only",
            lambda d: one_policy(
                d, {"name": "p", "method": "rvi", "filter": "kalman", "predictor": "uif"}
            ),
        ),
        "bearing-only-filter-uif": (
            "bearing-only",
            lambda d: one_policy(d, {"name": "p", "method": "rvi", "filter": "uif"}),
        ),
        "range-bearing-uif-horizon-8": (
            "range-bearing",
            lambda d: one_policy(d, {"name": "p", "method": "rvi", "filter": "uif", "horizon": 8}),
        ),
        "range-only-uif": (
            "small",
            chain(
                setter("sensor", {"type": "range_only"}),
                lambda d: one_policy(d, {"name": "p", "method": "greedy", "filter": "uif"}),
            ),
        ),
        "sensor-field-of-view-1e-9": ("office-se2", setter("sensor.field_of_view", 1e-9)),
        "sensor-max-range-1e308": ("small", setter("sensor.max_range", 1e308)),
        "sensor-min-range-above-max": ("bearing-only", setter("sensor.min_range", 100.0)),
        "sensor-bearing-sigma-1e-300": (
            "bearing-only",
            chain(
                setter("sensor.bearing_sigma0", 1e-300),
                setter("sensor.bearing_sigma1", 0.0),
                lambda d: one_policy(d, kalman),
            ),
        ),
        "sensor-bearing-sigma-1e300": (
            "bearing-only",
            chain(setter("sensor.bearing_sigma0", 1e300), lambda d: one_policy(d, kalman)),
        ),
        "sensor-range-sigma1-1e300": ("office-se2", setter("sensor.range_sigma1", 1e300)),
        "sensor-r0-1e-300": ("small", setter("sensor.r0", 1e-300)),
        "sensor-r-slope-1e300": ("small", setter("sensor.r_slope", 1e300)),
        "sensor-out-of-range-variance-1e308": (
            "small",
            setter("sensor.out_of_range_variance", 1e308),
        ),
        "sensor-cloud-factor-1e308": ("small", setter("sensor.cloud_factor", 1e308)),
        "sensor-observation-1000-rows": (
            "small",
            setter("sensor.observation", [[1.0, 0.0, 0.0, 0.0]] * 1000),
        ),
        "sensor-observation-zeros": ("small", setter("sensor.observation", [[0.0] * 4, [0.0] * 4])),
        "sensor-observation-5-columns": (
            "small",
            setter("sensor.observation", [[1.0, 0.0, 0.0, 0.0, 0.0]]),
        ),
        "robot-sensor-unknown-type": ("team-2", setter("robots.0.sensor", {"type": "sonar"})),
        "team-bearing-and-range-uif": ("team-2", setter("robots.0.sensor", {"type": "bearing"})),
    }
    cases: list[Case] = []
    for stem, (base, edit) in edits.items():
        scenario = patched(base, edit)
        cases += _each_command(stem, {"scenario.toml": scenario}, ("run", "plan"))
    return cases


def planner_cases() -> list[Case]:
    """Planners: horizons, samples, budgets, the keep-the-target options."""

    def policy(base: str, **keys: Any) -> bytes:
        return patched(base, lambda d: one_policy(d, {"name": "p", **keys}))

    policies: dict[str, bytes] = {
        "greedy-horizon-1000000": policy("small", method="greedy", filter="uif", horizon=1_000_000),
        "rvi-horizon-1000000": policy("small", method="rvi", filter="uif", horizon=1_000_000),
        "rvi-horizon-40": policy("small", method="rvi", filter="kalman", horizon=40),
        "exhaustive-horizon-8": policy("small", method="exhaustive", filter="kalman", horizon=8),
        "exhaustive-horizon-1000000": policy(
            "small", method="exhaustive", filter="kalman", horizon=1_000_000
        ),
        "exhaustive-node-budget-1": policy(
            "small", method="exhaustive", filter="kalman", options={"node_budget": 1}
        ),
        "anytime-node-budget-1": policy(
            "small", method="anytime", filter="kalman", options={"node_budget": 1}
        ),
        "anytime-levels-64": policy(
            "small", method="anytime", filter="kalman", horizon=8, options={"levels": 64}
        ),
        "samples-4096-horizon-12": policy(
            "small", method="rvi", filter="kalman", predictor="imm", horizon=12, samples=4096
        ),
        "search-particles-4096-horizon-6": policy(
            "small",
            method="rvi",
            filter="kalman",
            predictor="imm",
            reacquire=True,
            search_horizon=6,
            search_particles=4096,
        ),
        "recommended-bearing-only": policy(
            "bearing-only",
            method="rvi",
            filter="kalman",
            predictor="imm",
            horizon=8,
            samples=16,
            reacquire=True,
            options={"convex": False},
        ),
        "replan-every-1000000": policy("small", method="rvi", filter="uif", replan_every=1_000_000),
        "delta-1e308": policy("small", method="rvi", filter="uif", delta=1e308),
        "study-runs-1000000000": patched("small", setter("study.runs", 1_000_000_000), small=False),
        "study-steps-1000000000": patched(
            "small", setter("study.steps", 1_000_000_000), small=False
        ),
        "policy-name-too-long": policy("small", method="greedy", filter="uif", name="p" * 100),
    }
    cases: list[Case] = []
    for stem, scenario in policies.items():
        cases += _each_command(stem, {"scenario.toml": scenario}, ("run", "plan"))
    tiny_budget = policy("small", method="anytime", filter="kalman", options={"time_budget": 1e-9})
    cases += _each_command("anytime-time-budget-1e-9", {"scenario.toml": tiny_budget})
    no_epsilon = policy("small", method="rvi", filter="uif", epsilon=float("inf"))
    cases += _each_command("epsilon-inf", {"scenario.toml": no_epsilon})
    many_samples = patched(
        "small",
        chain(
            lambda d: small_study(d, runs=2),
            lambda d: one_policy(
                d,
                {
                    "name": "p",
                    "method": "rvi",
                    "filter": "kalman",
                    "predictor": "imm",
                    "horizon": 12,
                    "samples": 4096,
                },
            ),
        ),
    )
    cases.append(
        Case("two-workers-over-memory-leave-no-orphans/run", RUN2, {"scenario.toml": many_samples})
    )
    return cases


#: The scenario of the stored study the results cases read.
RESULTS_SCENARIO = "small"


def cli_cases() -> list[Case]:
    """The command line's options and the results files the other commands read."""
    small = patched("small")
    s = {"scenario.toml": small}
    cases = [
        Case(
            "run-runs-1000000000/run",
            ("run", "{scenario}", "--out", "{out}", "--runs", "1000000000", "--quiet"),
            s,
        ),
        Case(
            "run-steps-1000000000/run",
            ("run", "{scenario}", "--out", "{out}", "--steps", "1000000000", "--quiet"),
            s,
        ),
        Case(
            "run-steps-zero/run",
            ("run", "{scenario}", "--out", "{out}", "--steps", "0", "--quiet"),
            s,
        ),
        Case(
            "run-steps-track-without-track/run",
            ("run", "{scenario}", "--out", "{out}", "--steps", "track", "--quiet"),
            s,
        ),
        Case(
            "run-workers-zero/run",
            ("run", "{scenario}", "--out", "{out}", "--workers", "0", "--quiet"),
            s,
        ),
        Case(
            "run-workers-1000000/run",
            ("run", "{scenario}", "--out", "{out}", "--workers", "1000000", "--quiet"),
            s,
        ),
        Case(
            "run-policies-unknown/run",
            ("run", "{scenario}", "--out", "{out}", "--policies", "nope", "--quiet"),
            s,
        ),
        Case(
            "run-out-is-a-file/run", ("run", "{scenario}", "--out", "scenario.toml", "--quiet"), s
        ),
        Case(
            "plan-method-not-in-scenario",
            ("plan", "{scenario}", "--method", "exhaustive"),
            s,
            "accepted",
            "the default policy's settings with the method asked for, said on stderr",
        ),
        Case("plan-method-unknown", ("plan", "{scenario}", "--method", "mcts"), s),
        Case("plan-horizon-1000000", ("plan", "{scenario}", "--horizon", "1000000"), s),
        Case(
            "plan-run-1000000000",
            ("plan", "{scenario}", "--run", "1000000000"),
            s,
            "accepted",
            "every run index has its own random streams, in the study or not",
        ),
        Case("plan-run-negative", ("plan", "{scenario}", "--run", "-1"), s),
        Case("plan-epsilon-nan", ("plan", "{scenario}", "--epsilon", "nan"), s),
        Case(
            "plan-delta-inf",
            ("plan", "{scenario}", "--delta", "inf"),
            s,
            "accepted",
            "delta = inf is valid (every node crosses: prune by cost only)",
        ),
        Case(
            "plan-epsilon-inf",
            ("plan", "{scenario}", "--epsilon", "inf"),
            s,
            "accepted",
            "epsilon = inf is allowed by the schema and the README",
        ),
        Case("verify-samples-1000000000", ("verify", "{scenario}", "--samples", "1000000000"), s),
        Case("verify-pairs-1000000000000", ("verify", "{scenario}", "--pairs", "1000000000000"), s),
        Case(
            "verify-depth-1000",
            ("verify", "{scenario}", "--depth", "1000"),
            s,
            "accepted",
            "the certificate's depth is held to its work budget",
        ),
        Case("animate-missing-results", ("animate", "nowhere", "--run", "0", "--out", "a.gif"), s),
        Case(
            "animate-run-1000000",
            ("animate", "{results}", "--run", "1000000", "--out", "a.gif"),
            s,
            results="intact",
        ),
        Case(
            "animate-out-unknown-extension",
            ("animate", "{results}", "--run", "0", "--out", "a.txt"),
            s,
            results="intact",
        ),
        Case(
            "animate-size-100000x100000",
            ("animate", "{results}", "--run", "0", "--out", "a.gif", "--size", "100000x100000"),
            s,
            results="intact",
        ),
        *[
            Case(f"{command}-results-{damage}", argv, s, results=damage)
            for damage in ("flip-4-KiB", "truncated", "garbage")
            for command, argv in (
                ("plot", ("plot", "{results}")),
                ("animate", ("animate", "{results}", "--run", "0", "--out", "a.gif")),
            )
        ],
    ]
    return cases


def all_cases() -> list[Case]:
    """Every case of the corpus, in family order, ids unique."""
    cases = (
        scenario_file_cases()
        + map_cases()
        + track_cases()
        + robot_cases()
        + target_cases()
        + sensor_cases()
        + planner_cases()
        + cli_cases()
    )
    ids = [c.id for c in cases]
    assert len(ids) == len(set(ids)), "case ids must be unique"
    return cases
