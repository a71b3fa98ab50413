"""The memory budget (``[planner] memory``, :mod:`infoacq.budget`).

Each estimate is checked against the allocation it predicts, measured with tracemalloc: the
estimate bounds the measured peak (so a check against the budget is made before the budget
is exceeded) and is not far above it (so the refusals do not come much too early). Then the
refusals, one line each naming the key and the largest value that fits (which is checked to
fit), at plan time, at load time and through the CLI with nothing written to ``--out``.
"""

from __future__ import annotations

import os
import resource
import struct
import subprocess
import sys
import tomllib
import tracemalloc
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from infoacq import budget
from infoacq.budget import (
    GIB,
    certificate_state_bytes,
    detection_search_bytes,
    expansion_bytes,
    grid_bytes,
    largest_fitting,
    max_scenario_bytes,
    plan_floor_bytes,
    using_memory,
)
from infoacq.cli import main
from infoacq.errors import ConfigError, InfoacqError, MemoryBudgetError, ModelError
from infoacq.models.occupancy_grid import grid_file_cells, load_occupancy_grid
from infoacq.models.range_sensor import RangeSensor
from infoacq.models.robot import SpeedHeadingRobot
from infoacq.planning import anytime, greedy, plan, rvi
from infoacq.planning.certification import certificate
from infoacq.planning.problem import PlanningProblem
from infoacq.planning.search import detection_search
from infoacq.planning.tree import CHUNK, best_successor, expand, expansion_need, root_layer
from infoacq.sim.config import builtin_scenario, load_scenario, with_overrides
from tests.helpers import load_benchmark
from tests.planning.test_planners import paper_problem

ROOT = Path(__file__).resolve().parents[1]

#: How far above the measured peak an estimate may be ("not absurdly above").
SLACK = 8.0


def traced_peak(f: Callable[[], Any]) -> tuple[int, Any]:
    """The tracemalloc peak of ``f()`` (after one call that compiles and warms caches)."""
    f()
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        out = f()
        return tracemalloc.get_traced_memory()[1], out
    finally:
        tracemalloc.stop()


def sampled(problem: PlanningProblem, K: int) -> PlanningProblem:
    """``problem`` with ``K`` sampled target paths (K blocks per node)."""
    if K == 1:
        return problem
    t = problem.targets[0]
    paths = np.random.default_rng(0).normal(size=(K, problem.horizon + 1, 4))
    return problem.with_start(problem.x0, t.Sigma0[None], t.y0[None], 0, [paths])


def one_line(exc: BaseException) -> str:
    text = str(exc)
    assert "\n" not in text and text
    return text


# --------------------------------------------------------------------------------------------
# Estimates against measured allocations
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("K", [1, 16])
def test_expansion_estimate_bounds_the_expansion(K: int) -> None:
    problem = sampled(paper_problem(5), K)
    layer = root_layer(problem)
    for k in range(1, 4):
        need = expansion_need(problem, layer)
        measured, nxt = traced_peak(lambda: expand(problem, layer, k))  # noqa: B023
        assert measured <= need <= SLACK * measured, (k, measured, need)
        chunked = expansion_need(problem, layer, chunked=True)
        measured_c, _ = traced_peak(lambda: best_successor(problem, layer, k))  # noqa: B023
        assert measured_c <= chunked <= SLACK * measured_c, (k, measured_c, chunked)
        layer = nxt


def test_chunked_estimate_counts_one_chunk() -> None:
    # best_successor holds one chunk of successors: its estimate does not grow past it
    m, n_x, B, n = 9, 4, 1, 4
    one = expansion_bytes(CHUNK // m, m, n_x, B, n, 2, 1, CHUNK)
    assert expansion_bytes(10 * CHUNK, m, n_x, B, n, 2, 1, CHUNK) > 9 * one


@pytest.mark.parametrize(("M", "N"), [(64, 3), (1024, 2)])
def test_detection_search_estimate_bounds_the_search(M: int, N: int) -> None:
    robot, sensor = SpeedHeadingRobot(), RangeSensor()
    particles = np.random.default_rng(1).normal(scale=5.0, size=(M, N + 1, 4))
    x0 = np.zeros(4)
    m = len(np.unique(robot.control_representatives))
    measured, _ = traced_peak(lambda: detection_search(robot, x0, sensor, particles, N))
    need = detection_search_bytes(m**N, M, 4)  # the last depth, before merging
    assert measured <= need <= SLACK * measured


def _png(path: Path, image: np.ndarray) -> None:
    import matplotlib.image

    matplotlib.image.imsave(path, image, cmap="gray")


@pytest.mark.parametrize("kind", ["png", "bool.npy", "float.npy", "int8.npy"])
def test_grid_estimate_bounds_loading(tmp_path: Path, kind: str) -> None:
    image = (np.random.default_rng(0).random((300, 500)) > 0.5).astype(np.float64)
    path = tmp_path / f"grid.{kind.split('.')[-1]}"
    if kind == "png":
        _png(path, image)
    else:
        dtype = {"bool.npy": np.bool_, "float.npy": np.float64, "int8.npy": np.int8}[kind]
        np.save(path, image.astype(dtype))
    shape, itemsize = grid_file_cells(str(path))
    assert shape == (300, 500)
    measured, grid = traced_peak(lambda: load_occupancy_grid(path))
    assert grid.shape == (300, 500)
    need = grid_bytes(300 * 500, itemsize)
    assert measured <= need <= SLACK * measured


@pytest.mark.parametrize(("K", "N"), [(1, 400), (1, 800), (16, 400)])
def test_plan_floor_bounds_a_greedy_plan_with_its_certificate(K: int, N: int) -> None:
    problem = sampled(paper_problem(N), K)
    measured, _ = traced_peak(lambda: plan(problem, "greedy", certify=True))
    need = plan_floor_bytes(N, K)
    assert measured <= need <= SLACK * measured


@pytest.mark.parametrize("K", [1, 16])
def test_certificate_estimate_bounds_the_certificate(K: int) -> None:
    problem = sampled(paper_problem(8), K)
    measured, cert = traced_peak(lambda: certificate(problem, work_budget=200_000))
    need = cert.work * certificate_state_bytes(4, 4, 1, K)
    assert measured <= need <= SLACK * measured


def test_scenario_text_allowance_bounds_toml_parsing() -> None:
    text = "\n".join(f"[[a]]\nb = {i}\nc = [1.5, 2.5]" for i in range(20_000))
    measured, _ = traced_peak(lambda: tomllib.loads(text))
    assert measured <= budget.SCENARIO_BYTES_PER_BYTE * len(text.encode())


def test_largest_fitting_is_the_boundary() -> None:
    f = lambda v: 10 * v + 3  # noqa: E731
    for limit in (2, 13, 14, 999, 10**6):
        v = largest_fitting(f, limit, 10**9)
        assert (v == 0 or f(v) <= limit) and f(v + 1) > limit


# --------------------------------------------------------------------------------------------
# Refusals at plan time
# --------------------------------------------------------------------------------------------


def test_expansion_over_the_budget_names_the_samples_that_fit() -> None:
    problem = sampled(paper_problem(4), 64)
    layer = expand(problem, expand(problem, root_layer(problem), 1), 2)
    limit = expansion_need(problem, layer) // 3
    with using_memory(limit), pytest.raises(MemoryBudgetError) as info:
        expand(problem, layer, 3)
    text = one_line(info.value)
    assert "planner.memory" in text and "(samples)" in text
    fit = int(text.split("at most ")[1].split(" target samples")[0])
    assert 1 <= fit < 64
    assert expansion_need(problem, layer, fit) <= limit < expansion_need(problem, layer, fit + 1)


def test_anytime_keeps_its_best_plan_and_rvi_refuses() -> None:
    problem = paper_problem(5)
    incumbent = greedy(problem)
    # room for greedy's expansions (one node a depth), not for RVI's second depth
    limit = expansion_need(problem, root_layer(problem))
    assert len(rvi(problem, 0.0, 0.0).stats.pruned) >= 0  # it runs without the budget
    with using_memory(limit):
        with pytest.raises(MemoryBudgetError) as info:
            rvi(problem, 0.0, 0.0)
        best = anytime(problem, initial_epsilon=0.0, initial_delta=0.0, levels=1)
    one_line(info.value)
    assert best.cost == incumbent.cost and np.array_equal(best.controls, incumbent.controls)
    # the certificate of the best plan so far, under the same budget
    with using_memory(limit):
        certified = plan(problem, "anytime", certify=True, initial_epsilon=0.0, initial_delta=0.0)
    assert np.isfinite(certified.lower_bound) and certified.lower_bound <= certified.cost


def test_detection_search_over_the_budget_names_the_particles() -> None:
    robot, sensor = SpeedHeadingRobot(), RangeSensor()
    particles = np.random.default_rng(1).normal(scale=5.0, size=(500, 4, 4))
    m = len(np.unique(robot.control_representatives))
    limit = detection_search_bytes(m * m, 500, 4) - 1  # depth 1 fits, depth 2 does not
    with using_memory(limit), pytest.raises(MemoryBudgetError) as info:
        detection_search(robot, np.zeros(4), sensor, particles, 3)
    text = one_line(info.value)
    assert "depth 2" in text and "(search_particles)" in text
    fit = int(text.split("at most ")[1].split(" particles")[0])
    assert (
        detection_search_bytes(m * m, fit, 4) <= limit < detection_search_bytes(m * m, fit + 1, 4)
    )


# --------------------------------------------------------------------------------------------
# Map and scenario files, checked before they are read
# --------------------------------------------------------------------------------------------


def _png_header(path: Path, width: int, height: int) -> None:
    """A PNG with a valid signature and IHDR claiming ``width × height`` (no pixels)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(kind + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IEND", b""))


def _npy_header(path: Path, shape: tuple[int, ...]) -> None:
    """An ``.npy`` whose header claims ``shape`` (no data)."""
    head = f"{{'descr': '|b1', 'fortran_order': False, 'shape': {shape}, }}"
    head += " " * (63 - (10 + len(head)) % 64) + "\n"
    path.write_bytes(b"\x93NUMPY\x01\x00" + struct.pack("<H", len(head)) + head.encode())


def test_map_bombs_are_refused_from_their_headers(tmp_path: Path) -> None:
    _png_header(tmp_path / "bomb.png", 20_000, 20_000)
    _npy_header(tmp_path / "big.npy", (100_000, 100_000))
    for name, shape in (("bomb.png", "20,000 × 20,000"), ("big.npy", "100,000 × 100,000")):
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        with pytest.raises(MemoryBudgetError) as info:
            load_occupancy_grid(tmp_path / name)
        assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 100_000  # KiB
        text = one_line(info.value)
        assert shape in text and "planner.memory" in text and "at most about" in text


def test_map_files_that_are_not_regular_files(tmp_path: Path) -> None:
    (tmp_path / "zero.npy").symlink_to("/dev/zero")
    os.mkfifo(tmp_path / "fifo.png")
    (tmp_path / "broken.npy").symlink_to(tmp_path / "nowhere.npy")
    expected = {
        "zero.npy": "is not a regular file",
        "fifo.png": "is not a regular file",
        "broken.npy": "is a broken symbolic link",
        "missing.npy": "does not exist",
    }
    for name, words in expected.items():
        with pytest.raises(ModelError) as info:
            load_occupancy_grid(tmp_path / name)
        assert words in one_line(info.value)


def test_a_map_over_the_scenario_budget_is_refused_at_load(tmp_path: Path) -> None:
    grid = np.zeros((400, 400), dtype=np.float64)
    np.save(tmp_path / "map.npy", grid)
    text = (ROOT / "scenarios" / "small.toml").read_text(encoding="utf-8")
    need = grid_bytes(grid.size, 8)
    gib = need / GIB
    for memory, fits in ((gib * 0.9, False), (gib * 1.1, True)):
        path = tmp_path / "s.toml"
        body = text.replace("[planner]", f"[planner]\nmemory = {memory!r}", 1)
        path.write_text(body + '\n[map]\nfile = "map.npy"\n', encoding="utf-8")
        if fits:
            assert load_scenario(path).map.file.endswith("map.npy")
        else:
            with pytest.raises(InfoacqError) as info:
                load_scenario(path)
            assert "map.file" in one_line(info.value) and "planner.memory" in str(info.value)


def test_scenario_files_that_are_not_regular_or_too_large(tmp_path: Path) -> None:
    (tmp_path / "zero.toml").symlink_to("/dev/zero")
    os.mkfifo(tmp_path / "fifo.toml")
    (tmp_path / "broken.toml").symlink_to(tmp_path / "nowhere.toml")
    with open(tmp_path / "huge.toml", "wb") as f:  # sparse: nothing is written
        f.truncate(max_scenario_bytes() + 1)
    expected = {
        "zero.toml": "is not a regular file",
        "fifo.toml": "is not a regular file",
        "broken.toml": "is a broken symbolic link",
        "huge.toml": "more than the 32 MiB a scenario may have",
    }
    for name, words in expected.items():
        with pytest.raises(ConfigError) as info:
            load_scenario(tmp_path / name)
        assert words in one_line(info.value)


# --------------------------------------------------------------------------------------------
# Limits at load time, derived from the budget
# --------------------------------------------------------------------------------------------


def _fit(text: str) -> int:
    return int(text.split("at most ")[1].split()[0].replace(",", ""))


def test_a_horizon_of_a_million_is_refused_at_load_with_the_longest_that_fits() -> None:
    paper = builtin_scenario("paper")
    with pytest.raises(ConfigError) as info:
        with_overrides(paper, **{"planner.horizon": 1_000_000})
    text = one_line(info.value)
    assert text.startswith("planner.horizon:") and "planner.memory = 2 GiB" in text
    fit = _fit(text)
    assert plan_floor_bytes(fit, 1) <= budget.DEFAULT_MEMORY < plan_floor_bytes(fit + 1, 1)
    with pytest.raises(ConfigError):
        with_overrides(paper, **{"planner.horizon": fit + 1})


def test_an_exhaustive_tree_over_the_budget_is_refused_at_load() -> None:
    paper = builtin_scenario("paper")
    # a node budget that covers the tree, so that the memory budget is what refuses it
    exhaustive = {"policies.0.method": "exhaustive", "policies.0.options": {"node_budget": 10**12}}
    with pytest.raises(ConfigError) as info:
        with_overrides(paper, **exhaustive, **{"policies.0.horizon": 9})
    text = one_line(info.value)
    assert text.startswith("policies[0].horizon:") and "expands its whole tree" in text
    fit = _fit(text)
    ok = with_overrides(paper, **exhaustive, **{"policies.0.horizon": fit})
    assert ok.policy(ok.policy_names[0]).horizon == fit


def test_samples_and_particles_over_the_budget_are_refused_at_load() -> None:
    paper = builtin_scenario("paper")
    small = {"planner.memory": 0.02}  # 20 MiB
    with pytest.raises(ConfigError) as info:
        with_overrides(paper, **small, **{"policies.0.samples": 4096})
    text = one_line(info.value)
    assert "policies[0].samples" in text
    fit = _fit(text)
    with_overrides(paper, **small, **{"policies.0.samples": fit})
    with pytest.raises(ConfigError):
        with_overrides(paper, **small, **{"policies.0.samples": fit + 1})
    tiny = {"planner.memory": 0.001, "policies.0.reacquire": True}  # 1 MiB
    with pytest.raises(ConfigError) as info:
        with_overrides(paper, **tiny, **{"policies.0.search_particles": 4096})
    text = one_line(info.value)
    assert text.startswith("policies[0].search_particles:")
    fit = _fit(text)
    with_overrides(paper, **tiny, **{"policies.0.search_particles": fit})


def test_the_memory_key_is_declared_once_with_its_default() -> None:
    paper = builtin_scenario("paper")
    assert paper.planner.memory == budget.DEFAULT_MEMORY_GIB
    assert paper.policy(paper.policy_names[0]).memory == budget.DEFAULT_MEMORY
    assert "memory" not in paper.to_dict()["planner"]  # the default is not written
    half = with_overrides(paper, **{"planner.memory": 0.5})
    assert half.policy(half.policy_names[0]).memory == GIB // 2
    for bad in (0.0, -1.0, 1e308):
        with pytest.raises(ConfigError, match=r"^planner\.memory: "):
            with_overrides(paper, **{"planner.memory": bad})


# --------------------------------------------------------------------------------------------
# Through the CLI: one line, exit 2, nothing written to --out
# --------------------------------------------------------------------------------------------


def test_cli_refuses_a_huge_horizon_before_touching_out(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = (ROOT / "scenarios" / "small.toml").read_text(encoding="utf-8")
    path = tmp_path / "s.toml"
    path.write_text(text.replace("[planner]\nhorizon = 3", "[planner]\nhorizon = 1000000"), "utf-8")
    out = tmp_path / "out"
    for argv in (["run", str(path), "--out", str(out)], ["plan", str(path)]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "planner.horizon" in err and "at most" in err
    assert not out.exists()


@pytest.mark.slow
def test_bearing_only_recommended_is_bounded_under_an_address_space_cap(tmp_path: Path) -> None:
    """The case that ran out of memory: under an address-space cap of the budget plus the
    interpreter's baseline it ends in one line (the budget's refusal) instead of a
    MemoryError, with its peak RSS below the cap."""
    memory = 0.01  # GiB: refused within the first plan (at 2 GiB it takes many minutes)
    cap = int((memory + 1.5) * GIB)  # + the interpreter, NumPy, numba and SciPy mappings
    scenario = load_benchmark("bench_memory").bearing_only_recommended(tmp_path, memory)
    out = tmp_path / "out"
    probe = (
        "import resource, sys\n"
        "from infoacq.cli import main\n"
        "code = main(sys.argv[1:])\n"
        # VmHWM: this process's own peak (ru_maxrss would carry the forking parent's over exec)
        "hwm = [ln for ln in open('/proc/self/status') if ln.startswith('VmHWM:')][0]\n"
        "print('peak', hwm.split()[1], file=sys.stderr)\n"
        "sys.exit(code)\n"
    )
    cmd = ["prlimit", f"--as={cap}", sys.executable, "-c", probe]
    cmd += ["run", str(scenario), "--out", str(out), "--workers", "1", "--quiet"]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=900, env=env)
    lines = [ln for ln in done.stderr.splitlines() if not ln.startswith("peak ")]
    assert "MemoryError" not in done.stderr and "Traceback" not in done.stderr, done.stderr
    peak_kib = int(done.stderr.split("peak ")[1].split()[0])
    assert peak_kib * 1024 < cap
    if done.returncode == 0:  # it ran, bounded
        assert (out / "results.nc").exists()
    else:
        assert done.returncode == 2 and len(lines) == 1, done.stderr
        assert "planner.memory = 0.01 GiB" in lines[0] and "at most" in lines[0]
