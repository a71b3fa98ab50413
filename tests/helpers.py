"""Shared helpers of the test suite: generators for the model and filter tests, paths.

* seeded ``numpy.random.Generator`` fixtures and generators of random well-posed systems
  ``(A, G, C, Q, R, Σ)`` with ``rank(C G) = n_d``, including ``C`` with fewer rows than states;
* Hypothesis strategies for random positive semi-definite matrices and systems;
* one Monte-Carlo data set (a manoeuvring constant-velocity target seen by ``C = I₄``) shared
  by the unbiasedness test of the unknown-input filter and the bias test of the Kalman
  baseline.

Test modules import these with ``from tests.helpers import ...``; the fixtures built on them
live in ``tests/conftest.py``. ``REPO_ROOT`` and ``DATA`` locate the checkout's files.
"""

from __future__ import annotations

import importlib.util
import re
import sys
import tomllib
import types
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import xarray as xr
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from infoacq.models import LinearTarget, constant_velocity_target
from infoacq.sim.dataset import assemble_dataset
from infoacq.sim.scenario import Scenario, scenario_from_dict

#: The repository root (the folder holding ``src/``, ``tests/``, ``docs/``).
REPO_ROOT = Path(__file__).resolve().parents[1]

#: Test data files (scenario files and references).
DATA = REPO_ROOT / "tests" / "data"

_PYTHON_BLOCK = re.compile(r"```python\n(.*?)```", re.DOTALL)


def doc_code_blocks(doc: Path) -> list[str]:
    """The ``python`` code blocks of a Markdown page, in order."""
    return _PYTHON_BLOCK.findall(doc.read_text(encoding="utf-8"))


def run_doc_blocks(doc: Path, blocks: list[str], module: types.ModuleType) -> dict[str, Any]:
    """Execute ``blocks`` of ``doc`` in order in ``module``'s namespace (a real module, put
    in ``sys.modules`` by the caller, so that dataclasses defined on the page find it).

    Returns:
        The namespace after the last block.

    Raises:
        AssertionError: naming the block that failed and its error.
    """
    namespace = module.__dict__
    for i, block in enumerate(blocks):
        try:
            exec(compile(block, f"{doc.name}[block {i}]", "exec"), namespace)
        except Exception as exc:  # pragma: no cover - the message names the failing block
            raise AssertionError(f"block {i} of {doc.name} failed: {exc!r}") from exc
    return namespace


#: Seed of every fixed-seed test in these modules.
SEED = 20210918

#: Hypothesis settings of the property tests: deterministic (the same examples on every
#: run, so a failure is reproducible) and without per-example deadlines.
PROPERTY_SETTINGS = settings(
    max_examples=300,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)


# --------------------------------------------------------------------------- random matrices


class System(NamedTuple):
    """One filter step's data: target ``(A, G, Q)``, sensor ``(C, R)`` and prior ``Σ``."""

    A: np.ndarray
    G: np.ndarray
    C: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    Sigma: np.ndarray


def random_orthogonal(rng: np.random.Generator, n: int) -> np.ndarray:
    """A Haar-distributed random orthogonal ``(n, n)`` matrix."""
    q, r = np.linalg.qr(rng.standard_normal((n, n)))
    return q * np.sign(np.diag(r))


def random_spd(rng: np.random.Generator, n: int, low: float = 0.2, high: float = 2.0) -> np.ndarray:
    """A random symmetric positive definite matrix with eigenvalues uniform in ``[low, high]``."""
    U = random_orthogonal(rng, n)
    S = (U * rng.uniform(low, high, n)) @ U.T
    return 0.5 * (S + S.T)


def random_system(
    rng: np.random.Generator, n: int, n_d: int, p: int, max_cond: float = 30.0
) -> System:
    """A random system with ``rank(G) = rank(C G) = n_d``, ``cond(C G) <= max_cond``.

    ``A`` has spectral norm about 1; ``Q``, ``R`` have eigenvalues in ``[0.2, 2]``; ``Σ`` is a
    random positive definite matrix. Requires ``1 <= n_d <= min(n, p)``.
    """
    if not 1 <= n_d <= min(n, p):
        raise ValueError(f"need 1 <= n_d <= min(n, p); got n={n}, n_d={n_d}, p={p}")
    A = rng.standard_normal((n, n)) / np.sqrt(n)
    for _ in range(1000):
        G = rng.standard_normal((n, n_d))
        C = rng.standard_normal((p, n))
        if np.linalg.cond(G) <= max_cond and np.linalg.cond(C @ G) <= max_cond:
            break
    else:  # pragma: no cover - the rejection loop accepts within a few draws
        raise RuntimeError("could not draw a well-conditioned (G, C G)")
    return System(A, G, C, random_spd(rng, n), random_spd(rng, p), random_spd(rng, n, 0.1, 3.0))


def random_dims(rng: np.random.Generator, max_n: int = 6) -> tuple[int, int, int]:
    """Random ``(n, n_d, p)`` with ``1 <= n_d <= n`` and ``n_d <= p <= n + 2``.

    Covers ``p < n`` (fewer measurements than states), ``p = n`` and ``p > n``, and the
    boundary ``p = n_d``.
    """
    n = int(rng.integers(2, max_n + 1))
    n_d = int(rng.integers(1, n + 1))
    p = int(rng.integers(n_d, n + 3))
    return n, n_d, p


def random_systems(rng: np.random.Generator, count: int, max_n: int = 6) -> list[System]:
    """``count`` random systems of random dimensions (see :func:`random_dims`)."""
    return [random_system(rng, *random_dims(rng, max_n)) for _ in range(count)]


def sym(X: np.ndarray) -> np.ndarray:
    """The symmetric part ``(X + Xᵀ) / 2`` over the last two axes."""
    return 0.5 * (X + np.swapaxes(X, -1, -2))


# --------------------------------------------------------------------------- hypothesis


def psd_matrices(
    n: int, min_rank: int = 0, max_abs: float = 3.0, min_eig: float = 0.0
) -> st.SearchStrategy[np.ndarray]:
    """Random ``(n, n)`` positive semi-definite matrices ``B Bᵀ + min_eig I``.

    ``B`` is an ``(n, r)`` array of floats in ``[-max_abs, max_abs]`` with a drawn number of
    columns ``r`` in ``[min_rank, n]`` (so singular matrices, down to ``0``, are included).
    """

    @st.composite
    def build(draw: st.DrawFn) -> np.ndarray:
        r = draw(st.integers(min_rank, n))
        B = draw(
            hnp.arrays(
                np.float64,
                (n, r),
                elements=st.floats(-max_abs, max_abs, allow_nan=False, allow_subnormal=False),
            )
        )
        return B @ B.T + min_eig * np.eye(n)

    return build()


@st.composite
def systems(draw: st.DrawFn, max_n: int = 5) -> System:
    """A random system (see :func:`random_system`) of drawn dimensions.

    The matrices come from a generator seeded by a drawn integer, so that Hypothesis explores
    dimensions and seeds while the systems stay well conditioned.
    """
    n = draw(st.integers(2, max_n))
    n_d = draw(st.integers(1, n))
    p = draw(st.integers(n_d, n + 2))
    seed = draw(st.integers(0, 2**32 - 1))
    return random_system(np.random.default_rng(seed), n, n_d, p)


# --------------------------------------------------------------------------- Monte-Carlo data


class ManoeuvreData(NamedTuple):
    """Monte-Carlo runs of a manoeuvring target (see :func:`manoeuvre_data`).

    Attributes:
        target: the paper's constant-velocity target (``τ = 1``, ``q = 0.1``).
        C: ``(4, 4)`` observation matrix ``I₄``.
        R: ``(4, 4)`` measurement noise covariance.
        inputs: ``(T, 2)`` the deterministic unknown inputs ``d_0..d_{T-1}`` (m/s²).
        manoeuvre_steps: the steps ``k`` with ``d_k ≠ 0``.
        y0_hat: ``(4,)`` the initial estimate shared by all runs.
        Sigma0: ``(4, 4)`` its error covariance (true states are drawn from ``N(ŷ0, Σ0)``).
        states: ``(runs, T + 1, 4)`` true states ``y_0..y_T``.
        measurements: ``(runs, T, 4)`` measurements ``z_1..z_T``.
    """

    target: LinearTarget
    C: np.ndarray
    R: np.ndarray
    inputs: np.ndarray
    manoeuvre_steps: tuple[int, ...]
    y0_hat: np.ndarray
    Sigma0: np.ndarray
    states: np.ndarray
    measurements: np.ndarray


MC_RUNS = 2000
MC_STEPS = 30


def make_manoeuvre_data(seed: int = SEED + 1) -> ManoeuvreData:
    """2,000 runs of 30 steps with sharp accelerations of 3–6 m/s² at steps 4, 9, 19, 24.

    As in the paper's Section VI (manoeuvres at ``k ∈ {4, 9, 19, 24, ...}``), with ``C = I₄``
    and ``R = 0.5 I₄``. The inputs are the same in every run (deterministic and unknown to
    the filters); the initial state, process and measurement noise are random.
    """
    rng = np.random.default_rng(seed)
    target = constant_velocity_target(tau=1.0, q=0.1)
    A, G, Q = target.matrices()
    C = np.eye(4)
    R = 0.5 * np.eye(4)
    inputs = np.zeros((MC_STEPS, 2))
    manoeuvres = {4: (4.0, -3.0), 9: (-5.0, 2.0), 19: (0.0, 6.0), 24: (-3.0, -3.0)}
    for k, d in manoeuvres.items():
        inputs[k] = d
    y0_hat = np.array([0.0, 0.0, 1.0, 0.5])
    Sigma0 = np.diag([1.0, 1.0, 0.25, 0.25])
    states = np.empty((MC_RUNS, MC_STEPS + 1, 4))
    states[:, 0] = y0_hat + rng.standard_normal((MC_RUNS, 4)) @ np.linalg.cholesky(Sigma0).T
    L_Q = np.linalg.cholesky(Q)
    for k in range(MC_STEPS):
        w = rng.standard_normal((MC_RUNS, 4)) @ L_Q.T
        states[:, k + 1] = states[:, k] @ A.T + inputs[k] @ G.T + w
    v = rng.standard_normal((MC_RUNS, MC_STEPS, 4)) @ np.linalg.cholesky(R).T
    measurements = states[:, 1:] @ C.T + v
    return ManoeuvreData(
        target,
        C,
        R,
        inputs,
        tuple(sorted(manoeuvres)),
        y0_hat,
        Sigma0,
        states,
        measurements,
    )


# --------------------------------------------------------------------------- tiny studies

#: A tiny study (3 runs x 5 steps, horizon 2, greedy and rvi) for the study and CLI tests.
TINY = """
name = "tiny"
[target]
y0 = [0.0, 0.0, 1.0, 0.0]
Sigma0 = 1.0
estimate = "sampled"
[inputs]
steps = [2]
accelerations = [[1.5, -1.0]]
[[clouds]]
lower = [4.0, -6.0]
upper = [8.0, -2.0]
[planner]
horizon = 2
[[policies]]
name = "greedy"
method = "greedy"
[[policies]]
name = "rvi"
method = "rvi"
[study]
runs = 3
steps = 5
seed = 7
"""

TIMING = ("plan_seconds",)


def tiny_scenario() -> Scenario:
    """The :data:`TINY` scenario."""
    return scenario_from_dict(tomllib.loads(TINY))


def assert_identical(a: xr.Dataset, b: xr.Dataset) -> None:
    """Bitwise equality of every variable (NaN equal to NaN) except the wall times."""
    assert sorted(a.data_vars) == sorted(b.data_vars)
    for name in a.data_vars:
        if name in TIMING:
            continue
        x, y = a[name].values, b[name].values
        assert x.dtype == y.dtype, name
        assert x.shape == y.shape, name
        if x.dtype.kind == "f":
            assert np.array_equal(x.view(np.int64), y.view(np.int64)), name
        else:
            assert np.array_equal(x, y), name
    for coord in a.coords:
        assert np.array_equal(a[coord].values, b[coord].values), coord
    assert sorted(a.attrs) == sorted(b.attrs)
    for key, value in a.attrs.items():
        assert np.array_equal(np.asarray(value), np.asarray(b.attrs[key])), key


# --------------------------------------------------------------------------- a study with losses

LOST = 1000.0  # error of every run-step after the first miss (arbitrary, as in a lost track)


def lost_study(greedy_run2_lost_at_4: bool = False, filters: tuple[str, str] = ("uif", "uif")):
    """Three runs, T = 4, with runs lost at known steps and huge errors after each loss.

    First miss k*: greedy runs 0, 1, 2 at 2, 4, never (or 4); rvi runs at never, never, 3.
    Before the miss: greedy's position error is (r + 1, 0), rvi's (1, 0); the velocity error
    is (0, 0.5); log det Σ_k = k; the input error (made from z_{j+1}) is (0.1, 0). From the
    miss on every error is LOST and log det Σ is 50.
    """
    T = 4
    firsts = {"greedy": [2, 4, 4 if greedy_run2_lost_at_4 else 5], "rvi": [5, 5, 3]}
    arrays = []
    for r in range(3):
        out: dict[str, np.ndarray] = {}
        for p in ("greedy", "rvi"):
            k_star = firsts[p][r]
            k = np.arange(T + 1)
            tracked = k < k_star
            e = float(r + 1) if p == "greedy" else 1.0
            est = np.zeros((T + 1, 4))
            est[:, 0] = np.where(tracked, e, LOST)
            est[:, 3] = np.where(tracked, 0.5, LOST)
            stage_tracked = tracked[1:]  # d̂_j is made at step j + 1
            d_hat = np.zeros((T, 2))
            d_hat[:, 0] = np.where(stage_tracked, 0.1, LOST)
            out |= {  # the per-target arrays with their target axis (one target)
                f"{p}/robot": np.zeros((T + 1, 4)),
                f"{p}/target": np.zeros((T + 1, 1, 4)),
                f"{p}/estimate": est[:, None],
                f"{p}/input_true": np.zeros((T, 1, 2)),
                f"{p}/input_estimate": d_hat[:, None],
                f"{p}/logdet": np.where(tracked, k, 50.0).astype(float)[:, None],
                f"{p}/in_range": (np.arange(1, T + 1) != k_star)[:, None],
            }
        arrays.append(out)
    return assemble_dataset(arrays, ("greedy", "rvi"), filters=filters)


def recording_planner(problems: list[Any]) -> Any:
    """A ``planner=`` hook for ``run_episode`` that appends every planning problem it is
    given to ``problems`` and plans with :func:`infoacq.planning.plan`."""
    from infoacq.planning import plan

    def planner(problem: Any, method: str, **options: Any) -> Any:
        problems.append(problem)
        return plan(problem, method, **options)

    return planner


def load_benchmark(name: str) -> types.ModuleType:
    """The script ``benchmarks/<name>.py`` imported as module ``name`` (registered in
    ``sys.modules``: dataclasses look their module up)."""
    path = REPO_ROOT / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def paper_noise_covariance(sensor: Any, positions: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The paper's range sensor's ``R = r I₄`` written out from its formula (an independent
    reference for brute-force searches): ``r = r0 + r_slope d``, times ``cloud_factor`` at
    robot positions ``(S, 2)`` in a cloud, ``out_of_range_variance`` beyond ``max_range``."""
    dist = np.linalg.norm(positions - y[:2], axis=1)
    r = sensor.r0 + sensor.r_slope * dist
    r = np.where(sensor.clouds.contains(positions), sensor.cloud_factor * r, r)
    r = np.where(dist > sensor.max_range, sensor.out_of_range_variance, r)
    return np.asarray(r[:, None, None] * np.eye(4))


def one_target_problem(**args: Any) -> Any:
    """A :class:`~infoacq.planning.PlanningProblem` from keyword arguments that give its one
    target's fields beside the problem's: ``target`` (the model), ``y0``, ``Sigma0`` and
    optional ``target_samples``, ``target_weight`` and ``others`` (further
    :class:`~infoacq.planning.TrackedTarget` entries). The tests' shorthand for the tuple of
    one (or a first target and others)."""
    from infoacq.planning import PlanningProblem, TrackedTarget

    first = TrackedTarget(
        args.pop("target"),
        args.pop("y0"),
        args.pop("Sigma0"),
        args.pop("target_samples", None),
        args.pop("target_weight", 1.0),
    )
    return PlanningProblem(targets=(first, *args.pop("others", ())), **args)


def default_stop_signals() -> None:
    """A ``preexec_fn`` for a command a test stops with a signal: SIGINT, SIGTERM and SIGHUP
    at their default action in the child, whatever the test process inherited (``nohup``
    ignores SIGHUP, a shell's background job SIGINT), so that the child starts as it would
    from a terminal."""
    import signal

    for name in ("SIGINT", "SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_DFL)
