"""Tests of the compiled covariance-map kernel (:mod:`infoacq.estimation._kernels`).

The compiled path of :func:`uif_covariance` is checked against references that share no
code with it:

* the two NumPy references, :func:`uif_covariance_covariance_form` (the paper's covariance
  form with explicit gains) and :func:`uif_covariance_information_form` (the appendix's
  information form);
* an exact rational-arithmetic evaluation of the paper's covariance form (``fractions``) for
  extreme inputs (``Σ`` and ``R`` entries spanning ``1e-4`` to ``1e6``);
* the same call made element by element (batched equals looped), and the plain-Python run of
  the kernel body.
"""

from __future__ import annotations

import os
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from infoacq.errors import ModelError
from infoacq.estimation import (
    UnknownInputMap,
    _kernels,
    uif_covariance,
    uif_covariance_covariance_form,
    uif_covariance_information_form,
)
from infoacq.estimation.observability import unobservable_input_error
from infoacq.models import constant_velocity_target
from tests.helpers import random_spd, random_system

#: Relative tolerance against the NumPy references on well-conditioned random systems.
REL = 1e-10

#: Sizes ``(n, p, n_d)``: fewer, as many and more measurements than states, and p = n_d.
DIMS = [(4, 4, 2), (5, 3, 2), (3, 1, 1), (2, 4, 2), (6, 6, 3)]


def rel_err(got: np.ndarray, ref: np.ndarray) -> float:
    """Largest entry-wise error relative to the largest entry, per matrix, over the batch."""
    err = np.max(np.abs(got - ref), axis=(-2, -1))
    scale = np.max(np.abs(ref), axis=(-2, -1))
    return float(np.max(err / scale))


def compiled(*args: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return uif_covariance(*args, backend="compiled")


def batched_system(
    rng: np.random.Generator, n: int, p: int, n_d: int, size: int
) -> tuple[np.ndarray, ...]:
    """``(Σ, A, G, C, Q, R)``: ``Σ`` and ``R`` batched ``(size, ...)``, the rest shared."""
    s = random_system(rng, n, n_d, p)
    Sigma = np.array([random_spd(rng, n, 0.05, 5.0) for _ in range(size)])
    R = np.array([random_spd(rng, p, 0.05, 5.0) for _ in range(size)])
    return Sigma, s.A, s.G, s.C, s.Q, R


def paper_system(
    rng: np.random.Generator, size: int, sigma_max: float, r_values: np.ndarray
) -> tuple[np.ndarray, ...]:
    """The planner's call: paper target (τ = 1), ``C = I₄``, ``R = r I`` per node."""
    A, G, Q = constant_velocity_target(tau=1.0, q=0.1).matrices()
    M = rng.standard_normal((size, 4, 4)) * 10.0 ** rng.uniform(-3, 0, (size, 1, 4))
    S = M @ np.swapaxes(M, -1, -2)
    Sigma = sigma_max * S / np.max(np.abs(S), axis=(-2, -1), keepdims=True) + 1e-3 * np.eye(4)
    Sigma = 0.5 * (Sigma + np.swapaxes(Sigma, -1, -2))
    R = r_values[:, None, None] * np.eye(4)
    return Sigma, A, G, np.eye(4), Q, R


# --------------------------------------------------------------------------- exact reference


def _frac(a: np.ndarray) -> list[list[Fraction]]:
    return [[Fraction(float(v)) for v in row] for row in np.asarray(a, dtype=np.float64)]


def _mul(a: list[list[Fraction]], b: list[list[Fraction]]) -> list[list[Fraction]]:
    cols = range(len(b[0]))
    return [
        [sum((row[k] * b[k][j] for k in range(len(b))), Fraction(0)) for j in cols] for row in a
    ]


def _tr(a: list[list[Fraction]]) -> list[list[Fraction]]:
    return [list(r) for r in zip(*a, strict=True)]


def _add(a: list[list[Fraction]], b: list[list[Fraction]], s: int = 1) -> list[list[Fraction]]:
    return [[x + s * y for x, y in zip(ra, rb, strict=True)] for ra, rb in zip(a, b, strict=True)]


def _eye(n: int) -> list[list[Fraction]]:
    return [[Fraction(int(i == j)) for j in range(n)] for i in range(n)]


def _inv(a: list[list[Fraction]]) -> list[list[Fraction]]:
    """Exact inverse by Gauss-Jordan elimination."""
    n = len(a)
    m = [list(r) + e for r, e in zip(a, _eye(n), strict=True)]
    for c in range(n):
        piv = next(r for r in range(c, n) if m[r][c] != 0)
        m[c], m[piv] = m[piv], m[c]
        m[c] = [x / m[c][c] for x in m[c]]
        for r in range(n):
            if r != c and m[r][c] != 0:
                f = m[r][c]
                m[r] = [x - f * y for x, y in zip(m[r], m[c], strict=True)]
    return [r[n:] for r in m]


def exact_covariance_form(*args: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The paper's covariance form ``Ã Σ Ãᵀ + F̃ Q F̃ᵀ + W̃ R W̃ᵀ`` in exact arithmetic."""
    S, A, G, C, Q, R = (_frac(x) for x in args)
    eye = _eye(len(A))
    P = _add(_mul(_mul(A, S), _tr(A)), Q)
    Rt_inv = _inv(_add(_mul(_mul(C, P), _tr(C)), R))
    F = _mul(C, G)
    Sd = _inv(_mul(_mul(_tr(F), Rt_inv), F))
    M = _mul(_mul(Sd, _tr(F)), Rt_inv)
    K = _mul(_mul(P, _tr(C)), Rt_inv)
    IKC_IGMC = _mul(_add(eye, _mul(K, C), -1), _add(eye, _mul(_mul(G, M), C), -1))
    At = _mul(IKC_IGMC, A)
    Wt = _add(_add(_mul(G, M), _mul(_mul(_mul(K, C), G), M), -1), K)
    out = _add(
        _add(_mul(_mul(At, S), _tr(At)), _mul(_mul(IKC_IGMC, Q), _tr(IKC_IGMC))),
        _mul(_mul(Wt, R), _tr(Wt)),
    )
    return (
        np.array([[float(x) for x in r] for r in out]),
        np.array([[float(x) for x in r] for r in Sd]),
    )


# --------------------------------------------------------------------------- agreement


@pytest.mark.parametrize(("n", "p", "n_d"), DIMS)
def test_compiled_matches_both_numpy_references(
    rng: np.random.Generator, n: int, p: int, n_d: int
) -> None:
    args = batched_system(rng, n, p, n_d, size=16)
    rho, rho_d = compiled(*args)
    assert rho.shape == (16, n, n) and rho_d.shape == (16, n_d, n_d)
    for reference in (uif_covariance_covariance_form, uif_covariance_information_form):
        ref, ref_d = reference(*args)
        assert rel_err(rho, ref) < REL
        assert rel_err(rho_d, ref_d) < REL
    assert np.array_equal(rho, np.swapaxes(rho, -1, -2))
    assert np.all(np.linalg.eigvalsh(rho) > 0) and np.all(np.linalg.eigvalsh(rho_d) > 0)


def test_every_operand_batched_matches_references(rng: np.random.Generator) -> None:
    """Per-element ``A, G, C, Q`` too (a time-varying target, one sensor per node)."""
    n, p, n_d, size = 5, 3, 2, 12
    systems = [random_system(rng, n, n_d, p) for _ in range(size)]
    args = tuple(np.array([s[k] for s in systems]) for k in (5, 0, 1, 2, 3, 4))
    rho, rho_d = compiled(*args)
    ref, ref_d = uif_covariance_covariance_form(*args)
    assert rel_err(rho, ref) < REL and rel_err(rho_d, ref_d) < REL


def test_planner_call_with_huge_noise_and_covariances(rng: np.random.Generator) -> None:
    """``R = r I`` up to the out-of-range 1e6 and ``Σ`` entries up to 1e6 (cond up to 1e9)."""
    size = 400
    r = np.concatenate([10.0 ** rng.uniform(-2, 6, size - 50), np.full(50, 1e6)])
    for sigma_max in (1.0, 1e3, 1e6):
        args = paper_system(rng, size, sigma_max, r)
        rho, rho_d = compiled(*args)
        ref, ref_d = uif_covariance_covariance_form(*args)
        assert rel_err(rho, ref) < 1e-9
        assert rel_err(rho_d, ref_d) < 1e-9
        # The NumPy information form loses ~cond digits in ρᵈ when R ≫ P (measured ~1e-8).
        info, info_d = uif_covariance_information_form(*args)
        assert rel_err(rho, info) < 1e-6 and rel_err(rho_d, info_d) < 1e-6


@pytest.mark.parametrize(("sigma_max", "r"), [(1e6, 1e-4), (1e6, 1.0), (1e3, 1e-4), (1e-3, 1e6)])
def test_extreme_inputs_match_exact_rational_reference(
    rng: np.random.Generator, sigma_max: float, r: float
) -> None:
    """Accurate where ``P ≫ R`` (``R̃`` ill-conditioned) and where ``R ≫ P``."""
    args = paper_system(rng, 2, sigma_max, np.array([r, 3.0 * r]))
    rho, rho_d = compiled(*args)
    for b in range(2):
        ex, ex_d = exact_covariance_form(*(x[b] if x.ndim == 3 else x for x in args))
        assert rel_err(rho[b], ex) < 1e-12
        assert rel_err(rho_d[b], ex_d) < 1e-10  # ρᵈ's own conditioning: NumPy's is ~1e-12


def test_broadcast_leading_axes_equal_looped_calls(rng: np.random.Generator) -> None:
    n, p, n_d = 4, 3, 2
    s = random_system(rng, n, n_d, p)
    Sigma = np.array([random_spd(rng, n) for _ in range(3)])[:, None]  # (3, 1, n, n)
    R = np.array([[random_spd(rng, p) for _ in range(4)]])  # (1, 4, p, p)
    C = s.C + 0.1 * rng.standard_normal((4, p, n))  # (4, p, n)
    G = s.G + 0.1 * rng.standard_normal((3, 1, n, n_d))  # (3, 1, n, n_d)
    Q = s.Q[None, None]  # (1, 1, n, n)
    rho, rho_d = compiled(Sigma, s.A, G, C, Q, R)
    assert rho.shape == (3, 4, n, n) and rho_d.shape == (3, 4, n_d, n_d)
    for i in range(3):
        for j in range(4):
            one = (Sigma[i, 0], s.A, G[i, 0], C[j], s.Q, R[0, j])
            got, got_d = compiled(*one)
            np.testing.assert_allclose(rho[i, j], got, rtol=1e-14, atol=0)
            np.testing.assert_allclose(rho_d[i, j], got_d, rtol=1e-14, atol=0)
            ref, ref_d = uif_covariance_covariance_form(*one)
            assert rel_err(got, ref) < REL and rel_err(got_d, ref_d) < REL


@pytest.mark.parametrize(("n", "p", "n_d"), [(4, 4, 2), (5, 3, 2)])
def test_specialised_kernel_equals_generic_and_plain_python(
    rng: np.random.Generator, n: int, p: int, n_d: int
) -> None:
    """The size-specialised kernel reproduces the generic one bit for bit."""
    Sigma, A, G, C, Q, R = batched_system(rng, n, p, n_d, size=33)
    flat = [x if x.ndim == 3 else x[None] for x in (Sigma, A, G, C, Q, R)]
    generic = _kernels.compiled_kernel()(*flat, 33)
    special = _kernels.compiled_kernel(n, p, n_d)(*flat, 33)
    python = _kernels.make_kernel()(*(x[:3] for x in flat), 3)  # the body run as Python
    assert generic[2:] == special[2:] == (_kernels.STATUS_OK, -1)
    np.testing.assert_array_equal(generic[0], special[0])
    np.testing.assert_array_equal(generic[1], special[1])
    np.testing.assert_allclose(python[0], special[0][:3], rtol=1e-13)
    np.testing.assert_allclose(python[1], special[1][:3], rtol=1e-13)
    ref, ref_d = uif_covariance_information_form(Sigma, A, G, C, Q, R)
    assert rel_err(special[0], ref) < REL and rel_err(special[1], ref_d) < REL


def test_specialisation_policy(monkeypatch: pytest.MonkeyPatch) -> None:
    """Generic kernel until a size triple has seen SPECIALISE_AFTER elements, then its own."""
    monkeypatch.setattr(_kernels, "SPECIALISE_AFTER", 10)
    monkeypatch.setattr(_kernels, "_work", {})
    monkeypatch.setattr(
        _kernels, "_compiled", {k: v for k, v in _kernels._compiled.items() if k != (5, 3, 2)}
    )
    generic = _kernels.compiled_kernel()
    assert _kernels.uif_kernel(5, 3, 2, 4) is generic
    assert _kernels.uif_kernel(5, 3, 2, 4) is generic
    special = _kernels.uif_kernel(5, 3, 2, 4)
    assert special is not generic and special is _kernels.compiled_kernel(5, 3, 2)
    assert _kernels.uif_kernel(5, 3, 2, 1) is special


@pytest.mark.parametrize("size", [1, 2, 9, 257])
def test_batch_sizes_equal_looped(rng: np.random.Generator, size: int) -> None:
    args = batched_system(rng, 4, 4, 2, size)
    rho, rho_d = compiled(*args)
    for b in range(size):
        one = (args[0][b], *args[1:5], args[5][b])
        got, got_d = compiled(*one)
        assert got.shape == (4, 4) and got_d.shape == (2, 2)
        np.testing.assert_allclose(rho[b], got, rtol=1e-14, atol=0)
        np.testing.assert_allclose(rho_d[b], got_d, rtol=1e-14, atol=0)


def test_unbatched_and_empty_batches(rng: np.random.Generator) -> None:
    Sigma, A, G, C, Q, R = batched_system(rng, 4, 3, 2, size=1)
    rho, rho_d = compiled(Sigma[0], A, G, C, Q, R[0])
    assert rho.shape == (4, 4) and rho_d.shape == (2, 2)
    ref, ref_d = uif_covariance_covariance_form(Sigma[0], A, G, C, Q, R[0])
    assert rel_err(rho, ref) < REL and rel_err(rho_d, ref_d) < REL
    empty = compiled(np.empty((0, 4, 4)), A, G, C, Q, R[0])
    assert empty[0].shape == (0, 4, 4) and empty[1].shape == (0, 2, 2)


# --------------------------------------------------------------------------- dispatch


def test_default_dispatch_and_backends(rng: np.random.Generator) -> None:
    args = batched_system(rng, 4, 4, 2, size=5)
    fast = compiled(*args)
    for got, want in zip(uif_covariance(*args), fast, strict=True):
        np.testing.assert_array_equal(got, want)  # auto + information form → compiled
    info = uif_covariance_information_form(*args)
    for got, want in zip(uif_covariance(*args, backend="numpy"), info, strict=True):
        np.testing.assert_array_equal(got, want)
    cov = uif_covariance_covariance_form(*args)
    for got, want in zip(uif_covariance(*args, form="covariance"), cov, strict=True):
        np.testing.assert_array_equal(got, want)  # an explicit form keeps its reference
    with pytest.raises(ModelError, match="backend"):
        uif_covariance(*args, backend="gpu")  # type: ignore[arg-type]
    with pytest.raises(
        ModelError,
        match=r"C must have 4 columns \(n = 4 from A of shape \(4, 4\)\); got shape \(4, 3\)",
    ):
        compiled(args[0], args[1], args[2], args[3][:, :3], args[4], args[5])


def test_inputs_are_converted_and_may_be_read_only(rng: np.random.Generator) -> None:
    Sigma, A, G, C, Q, R = batched_system(rng, 4, 4, 2, size=3)
    want = compiled(Sigma, A, G, C, Q, R)
    frozen = [x.copy() for x in (Sigma, A, G, C, Q, R)]
    for x in frozen:
        x.setflags(write=False)
    for got, ref in zip(compiled(*frozen), want, strict=True):
        np.testing.assert_array_equal(got, ref)
    # Integer C, a transposed (non-contiguous) A, nested lists for G.
    C_int = np.eye(4, dtype=np.int64)
    rho, rho_d = compiled(Sigma, np.ascontiguousarray(A.T).T, G.tolist(), C_int, Q, R)
    ref, ref_d = uif_covariance_covariance_form(Sigma, A, G, C_int, Q, R)
    assert rel_err(rho, ref) < REL and rel_err(rho_d, ref_d) < REL


def test_unknown_input_map_uses_the_fast_path(rng: np.random.Generator) -> None:
    target = constant_velocity_target(tau=0.5, q=0.2)
    Sigma = np.array([random_spd(rng, 4) for _ in range(6)])
    R = rng.uniform(0.1, 10.0, 6)[:, None, None] * np.eye(4)
    got = UnknownInputMap(target)(Sigma, np.eye(4), R)
    A, G, Q = target.matrices()
    for a, b in zip(got, compiled(Sigma, A, G, np.eye(4), Q, R), strict=True):
        np.testing.assert_array_equal(a, b)


# --------------------------------------------------------------------------- errors


def test_rank_deficient_sensor_raises_the_same_error(rng: np.random.Generator) -> None:
    """``C`` sees only x-position and x-velocity: ``rank(C G) = 1 < n_d = 2``."""
    A, G, Q = constant_velocity_target().matrices()
    C = np.eye(4)[[0, 2]]
    Sigma = np.array([random_spd(rng, 4) for _ in range(5)])
    R = np.eye(2)
    expected = str(unobservable_input_error(2, 2))
    for fn in (compiled, uif_covariance, uif_covariance_information_form):
        with pytest.raises(ModelError) as info:
            fn(Sigma, A, G, C, Q, R)
        assert str(info.value) == expected
    # One bad sensor among nine nodes is enough.
    Cs = np.repeat(np.eye(4)[None], 9, axis=0)
    Cs[5] = np.diag([1.0, 0.0, 1.0, 0.0])
    with pytest.raises(ModelError, match="not observable"):
        compiled(random_spd(rng, 4), A, G, Cs, Q, np.eye(4))
    # Fewer measurements than unknown inputs.
    with pytest.raises(ModelError, match="not observable"):
        compiled(Sigma, A, G, np.eye(4)[:1], Q, np.eye(1))


@pytest.mark.parametrize(("delta", "raises"), [(1e-8, True), (1e-3, False)])
def test_rank_tolerance_agrees_with_reference(
    rng: np.random.Generator, delta: float, raises: bool
) -> None:
    """Nearly collinear input directions: both paths refuse, or both accept."""
    A, _, Q = constant_velocity_target().matrices()
    G = np.array([[1.0, 1.0], [0.0, delta], [0.5, 0.5], [0.0, 0.0]])
    Sigma, R = random_spd(rng, 4), np.eye(4)
    for fn in (compiled, uif_covariance_covariance_form):
        if raises:
            # (The reference's diagnosis may name R̃ instead: it tests rank(C G) by SVD at a
            # looser tolerance than the 1e-10 eigenvalue test of Fᵀ R̃⁻¹ F ~ σ_min².)
            match = "not observable" if fn is compiled else None
            with pytest.raises(ModelError, match=match):
                fn(Sigma, A, G, np.eye(4), Q, R)
        else:
            rho, rho_d = fn(Sigma, A, G, np.eye(4), Q, R)
            assert np.all(np.isfinite(rho)) and np.all(np.isfinite(rho_d))


def test_non_finite_and_indefinite_inputs_raise(rng: np.random.Generator) -> None:
    A, G, Q = constant_velocity_target().matrices()
    Sigma = np.array([random_spd(rng, 4) for _ in range(3)])
    Sigma[1, 0, 0] = np.nan
    with pytest.raises(ModelError, match="Sigma contains NaN"):
        compiled(Sigma, A, G, np.eye(4), Q, np.eye(4))
    with pytest.raises(ModelError, match="R must be positive semi-definite"):
        compiled(random_spd(rng, 4), A, G, np.eye(4), Q, -100.0 * np.eye(4))


def test_every_kernel_size_is_cached_on_disk_under_its_own_name() -> None:
    """Every unknown-input kernel (the generic one and each specialisation) and every
    Riccati successor kernel is kept in numba's on-disk cache, each size in its own index
    file: sizes sharing one index (one generated function to numba) could load each other's
    machine code when parallel workers compiled them at once ("NRT_adapt_ndarray_to_python:
    descr is NULL")."""
    from numba.core.caching import NullCache

    from infoacq.estimation import _kernels, kalman

    kernels = [_kernels.compiled_kernel(*sizes) for sizes in [(-1, -1, -1), (4, 2, 2), (4, 3, 2)]]
    kernels += [kalman._successor_kernel(n, p) for n, p in [(4, 2), (4, 3)]]
    for kernel in kernels:
        assert not isinstance(kernel._cache, NullCache)
    index_files = {kernel._cache._cache_file._index_name for kernel in kernels}
    assert len(index_files) == len(kernels)


_CACHED_KERNEL_RUN = """
import sys
import numpy as np
from infoacq.estimation import _kernels
n, p, nd = map(int, sys.argv[1:4])
rng = np.random.default_rng(3)
B = 64
def ro(a):
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a
M = rng.standard_normal((B, n, n))
Sigma = ro(M @ M.transpose(0, 2, 1) + np.eye(n))
A = ro(np.eye(n)[None] + 0.1 * rng.standard_normal((1, n, n)))
G = ro(np.eye(n)[None, :, :nd])
C = ro(np.eye(n)[None, :p] + 0.01 * rng.standard_normal((1, p, n)))
Q = ro(0.1 * np.eye(n)[None])
R = ro(np.eye(p)[None])
kernel = _kernels.compiled_kernel(n, p, nd) if sys.argv[4] == "specialised" else (
    _kernels.compiled_kernel(-1, -1, -1))
rho, rho_d, status, _ = kernel(Sigma, A, G, C, Q, R, B)
assert status == _kernels.STATUS_OK, status
sys.stdout.write(rho.tobytes().hex() + rho_d.tobytes().hex())
"""


@pytest.mark.slow
def test_cached_kernels_load_in_parallel_processes(tmp_path: Path) -> None:
    """Processes that write and read numba's cache at once (a cold cache, then a warm one),
    compiling the generic kernel and two specialisations each at the same time, all box
    their outputs, and every specialisation agrees bit for bit with the generic kernel."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    jobs = [
        (sizes, kind)
        for sizes in [(4, 2, 2), (4, 3, 2)]
        for kind in ("generic", "specialised", "specialised")
    ]
    outputs: dict[tuple[int, int, int], set[str]] = {}
    for _ in range(2):  # cold, then warm
        procs = [
            (
                sizes,
                subprocess.Popen(
                    [sys.executable, "-c", _CACHED_KERNEL_RUN, *map(str, sizes), kind],
                    stdout=subprocess.PIPE,
                    stderr=subprocess.PIPE,
                    text=True,
                    env=env,
                ),
            )
            for sizes, kind in jobs
        ]
        for sizes, proc in procs:
            out, err = proc.communicate(timeout=600)
            assert proc.returncode == 0, err
            outputs.setdefault(sizes, set()).add(out)
    for sizes, seen in outputs.items():
        assert len(seen) == 1 and next(iter(seen)), sizes


_ANNOUNCED_COMPILE = """
from infoacq.estimation import _kernels
from infoacq.estimation._specialise import announce_compiling
announce_compiling()
announce_compiling()  # twice: still one listener
_kernels.compiled_kernel(3, 2, 1)
_kernels.compiled_kernel(3, 1, 1)
"""


@pytest.mark.slow
def test_a_compilation_is_announced_once_and_a_cache_load_not_at_all(tmp_path: Path) -> None:
    from infoacq.estimation._specialise import COMPILE_SECONDS

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    line = (
        f"infoacq: compiling the planning kernels (once per install, about {COMPILE_SECONDS} s;"
        " later runs load them from numba's cache)"
    )
    said = []
    for _ in range(2):  # a cold cache, then a warm one
        done = subprocess.run(
            [sys.executable, "-c", _ANNOUNCED_COMPILE],
            capture_output=True,
            text=True,
            env=env,
            timeout=600,
        )
        assert done.returncode == 0, done.stderr
        said.append(done.stderr.strip().splitlines())
    assert said == [[line], []]
