"""Compiled (numba) kernels for the unknown-input filter's covariance maps.

The kernel computes ``(ρ(Σ), ρᵈ(Σ))`` of eq. ``neat_update`` for a flattened batch, one batch
element per iteration, with loops over the (small) matrix dimensions. Per element it needs one
``p × p`` and one ``n_d × n_d`` Cholesky factorisation and no ``n × n`` inversion:

* ``P = A Σ Aᵀ + Q``, ``R̃ = C P Cᵀ + R = L Lᵀ``, ``F = C G``;
* ``S = Fᵀ R̃⁻¹ F = Xᵀ X`` with ``X = L⁻¹ F``; ``S = Lₛ Lₛᵀ`` is factorised with the rank
  test (every pivot ``> 1e-10 · max diag(S)``, else ``rank(C G) < n_d``) and
  ``ρᵈ(Σ) = S⁻¹ = Lₛ⁻ᵀ Lₛ⁻¹`` (eq. ``neat_update``);
* ``K = P Cᵀ R̃⁻¹`` (eq. ``state_gain``), ``M = ρᵈ Fᵀ R̃⁻¹`` (eq. ``M_k``) and the total gain
  ``W = K + (I − K C) G M`` (the paper's ``W̃ = G M − K C G M + K``);
* ``ρ(Σ) = E P Eᵀ + W R Wᵀ`` with ``E = I − W C``.

The last line is the paper's covariance form ``Ã Σ Ãᵀ + F̃ Q F̃ᵀ + W̃ R W̃ᵀ`` with
``Ã = (I − K C)(I − G M C) A = E A`` and ``F̃ = −E``, evaluated from ``P`` (one ``n × n``
congruence instead of two). Being a Joseph form it is insensitive to first-order rounding
errors in the gains, so it stays accurate when ``P ≫ R`` (an ill-conditioned ``R̃``), where
the shorter ``P − K R̃ Kᵀ + (I − K C) G ρᵈ Gᵀ (I − K C)ᵀ`` loses up to ``cond(R̃) · ε``; it
needs neither ``P`` nor ``R`` to be invertible (only ``R̃``), unlike the information form
``ρ(Σ)⁻¹ = P⁻¹ + Cᵀ R⁻¹ C − P⁻¹ G (Gᵀ P⁻¹ G)⁻¹ Gᵀ P⁻¹``, which loses accuracy in ``ρᵈ`` when
``R ≫ P``.

Operands are passed as C-contiguous ``(B_x, r, c)`` arrays whose leading size ``B_x`` is either
``1`` (shared by the whole batch) or the batch size ``B``;
:func:`infoacq.estimation.uif.uif_covariance_compiled` broadcasts arbitrary leading axes to
that layout and turns the kernel's status code into a :class:`~infoacq.errors.ModelError`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._validate import FloatArray
from ._specialise import own_cache_entry

#: Status codes returned by the kernel.
STATUS_OK = 0
STATUS_UNOBSERVABLE_INPUT = 1
STATUS_INNOVATION_NOT_PD = 2
STATUS_NOT_FINITE = 3

#: Relative tolerance of the smallest Cholesky pivot of ``Fᵀ R̃⁻¹ F`` (relative to its largest
#: diagonal entry), the same tolerance as the NumPy reference's eigenvalue test.
RANK_TOL = 1e-10


def carray(buffer: FloatArray, shape: tuple[int, ...]) -> FloatArray:
    """Plain-Python stand-in for :func:`numba.carray` (replaced when numba compiles)."""
    return buffer.reshape(shape)


def _stack_buffer(size: int) -> FloatArray:
    """Plain-Python stand-in for the stack-allocation intrinsic (see :func:`_use_numba`)."""
    return np.empty(size)


_glue = {"numba": False}


def _use_numba() -> None:
    """Replace the stand-ins above by their numba versions (numba is imported lazily).

    ``_stack_buffer(size)`` becomes an intrinsic returning a pointer to ``size`` float64
    values allocated in the entry block of the compiled function (``size`` must be a
    compile-time constant); ``carray`` wraps it as an array.
    """
    if _glue["numba"]:
        return
    from numba import carray as numba_carray
    from numba import config, types
    from numba.core import cgutils
    from numba.extending import intrinsic

    @intrinsic
    def stack_buffer(typingctx: Any, size: Any) -> Any:
        if not isinstance(size, types.IntegerLiteral):
            return None  # only compile-time sizes can live on the stack
        count = max(int(size.literal_value), 1)

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            return cgutils.alloca_once(builder, context.get_value_type(types.float64), count)

        return types.CPointer(types.float64)(size), codegen

    if not getattr(config, "DISABLE_JIT", False):  # NUMBA_DISABLE_JIT: the kernels run as Python
        globals()["carray"] = numba_carray
        globals()["_stack_buffer"] = stack_buffer
    _glue["numba"] = True


def make_kernel(n_fixed: int = -1, p_fixed: int = -1, nd_fixed: int = -1) -> Any:
    """The kernel body as a plain Python function for numba to compile.

    The loop nests are written out in this one body, not factored into helper functions: the
    trip counts are then the closure constants within the function numba compiles (so the
    specialised kernels unroll without relying on cross-function inlining) and the stack
    buffers live in its entry block. Nests that look alike differ in index ranges or
    operands (forward vs back substitution; the Cholesky factorisation of ``R̃``, assembled
    on the fly, vs the in-place one of ``S`` with the rank test); the fixed-size (stack) and
    generic (heap) scratch allocations must differ because stack sizes are compile-time
    constants.

    Args:
        n_fixed, p_fixed, nd_fixed: sizes ``(n, p, n_d)`` baked in as closure constants, so
            that numba compiles loops of known trip count (unrolled for small sizes), one
            specialisation per size triple; ``-1`` (default) reads them from the array shapes
            (a generic kernel for all sizes).
    """
    fixed = min(n_fixed, p_fixed, nd_fixed) > 0
    # Buffer sizes as compile-time constants (unused, and 1, in the generic kernel).
    nn_, pn_, pp_ = max(n_fixed * n_fixed, 1), max(p_fixed * n_fixed, 1), max(p_fixed**2, 1)
    p_, pd_, dd_ = max(p_fixed, 1), max(p_fixed * nd_fixed, 1), max(nd_fixed**2, 1)
    nd_ = max(n_fixed * nd_fixed, 1)

    def _uif_kernel_py(
        Sigma: FloatArray,
        A: FloatArray,
        G: FloatArray,
        C: FloatArray,
        Q: FloatArray,
        R: FloatArray,
        B: int,
    ) -> tuple[FloatArray, FloatArray, int, int]:
        """Kernel body (compiled by numba; the generic one also runs as plain Python).

        Args:
            Sigma: ``(B_s, n, n)``; A: ``(B_a, n, n)``; G: ``(B_g, n, n_d)``; C: ``(B_c, p, n)``;
                Q: ``(B_q, n, n)``; R: ``(B_r, p, p)``; every ``B_x`` is ``1`` or ``B``.
            B: the batch size.

        Returns:
            ``(rho, rho_d, status, index)``: ``(B, n, n)`` and ``(B, n_d, n_d)`` outputs, a status
            code (``STATUS_*``) and the first failing batch index (``-1`` when all succeed).
        """
        n = Sigma.shape[1] if n_fixed < 0 else n_fixed
        p = C.shape[1] if p_fixed < 0 else p_fixed
        nd = G.shape[2] if nd_fixed < 0 else nd_fixed
        rho = np.empty((B, n, n))
        rho_d = np.empty((B, nd, nd))
        # Leading-axis strides: 0 for an operand shared by the batch, 1 otherwise.
        s_s = 1 if Sigma.shape[0] > 1 else 0
        s_a = 1 if A.shape[0] > 1 else 0
        s_g = 1 if G.shape[0] > 1 else 0
        s_c = 1 if C.shape[0] > 1 else 0
        s_q = 1 if Q.shape[0] > 1 else 0
        s_r = 1 if R.shape[0] > 1 else 0
        # Scratch space, reused by every batch element: on the stack when the sizes are fixed
        # (separate small buffers, which LLVM keeps in registers), else on the heap.
        if fixed:
            T = carray(_stack_buffer(nn_), (n, n))
            P = carray(_stack_buffer(nn_), (n, n))
            E = carray(_stack_buffer(nn_), (n, n))
            U = carray(_stack_buffer(pn_), (p, n))
            W = carray(_stack_buffer(pn_), (n, p))
            Y = carray(_stack_buffer(pn_), (n, p))
            L = carray(_stack_buffer(pp_), (p, p))
            linv = carray(_stack_buffer(p_), (p,))
            X = carray(_stack_buffer(pd_), (p, nd))
            Ls = carray(_stack_buffer(dd_), (nd, nd))
            D = carray(_stack_buffer(nd_), (n, nd))
            DS = carray(_stack_buffer(nd_), (n, nd))
        else:
            T = np.empty((n, n))
            P = np.empty((n, n))
            E = np.empty((n, n))
            U = np.empty((p, n))
            W = np.empty((n, p))
            Y = np.empty((n, p))
            L = np.empty((p, p))
            linv = np.empty((p,))
            X = np.empty((p, nd))
            Ls = np.empty((nd, nd))
            D = np.empty((n, nd))
            DS = np.empty((n, nd))
        # T: A Σ, then E P.  P: A Σ Aᵀ + Q.  E: I − W C.  U: C P, then L⁻¹ C P, then
        # R̃⁻¹ C P = Kᵀ.  W: total gain K + (G − K F) M.  Y: W R.  L: Cholesky factor of
        # R̃ = C P Cᵀ + R; linv: 1 / diag(L).  X: C G, then L⁻¹ C G, then R̃⁻¹ C G.
        # Ls: Cholesky factor of S = Xᵀ X, then its inverse.  D: G − K F.  DS: (G − K F) ρᵈ.

        for b in range(B):
            Sg = Sigma[b * s_s]
            Ab = A[b * s_a]
            Gb = G[b * s_g]
            Cb = C[b * s_c]
            Qb = Q[b * s_q]
            Rb = R[b * s_r]
            # T = A Σ.
            for i in range(n):
                for j in range(n):
                    acc = 0.0
                    for k in range(n):
                        acc += Ab[i, k] * Sg[k, j]
                    T[i, j] = acc
            # P = T Aᵀ + sym(Q) (lower triangle, mirrored).
            for i in range(n):
                for j in range(i + 1):
                    acc = 0.5 * (Qb[i, j] + Qb[j, i])
                    for k in range(n):
                        acc += T[i, k] * Ab[j, k]
                    P[i, j] = acc
                    P[j, i] = acc
            # U = C P; X = C G.
            for i in range(p):
                for j in range(n):
                    acc = 0.0
                    for k in range(n):
                        acc += Cb[i, k] * P[k, j]
                    U[i, j] = acc
                for j in range(nd):
                    acc = 0.0
                    for k in range(n):
                        acc += Cb[i, k] * Gb[k, j]
                    X[i, j] = acc
            # Cholesky of R̃ = U Cᵀ + sym(R), computed column by column into the lower triangle:
            # L[i, j] = (R̃[i, j] − Σ_{k<j} L[i, k] L[j, k]) / L[j, j].
            for j in range(p):
                for i in range(j, p):
                    acc = 0.5 * (Rb[i, j] + Rb[j, i])
                    for k in range(n):
                        acc += U[i, k] * Cb[j, k]
                    for k in range(j):
                        acc -= L[i, k] * L[j, k]
                    if i == j:
                        if not acc > 0.0:
                            return rho, rho_d, STATUS_INNOVATION_NOT_PD, b
                        d = math.sqrt(acc)
                        L[j, j] = d
                        linv[j] = 1.0 / d
                    else:
                        L[i, j] = acc * linv[j]
            # Forward substitution: U ← L⁻¹ U, X ← L⁻¹ X.
            for i in range(p):
                for j in range(n):
                    acc = U[i, j]
                    for k in range(i):
                        acc -= L[i, k] * U[k, j]
                    U[i, j] = acc * linv[i]
                for j in range(nd):
                    acc = X[i, j]
                    for k in range(i):
                        acc -= L[i, k] * X[k, j]
                    X[i, j] = acc * linv[i]
            # S = Xᵀ X (input information Fᵀ R̃⁻¹ F), lower triangle into Ls, and its scale.
            smax = 0.0
            for i in range(nd):
                for j in range(i + 1):
                    acc = 0.0
                    for k in range(p):
                        acc += X[k, i] * X[k, j]
                    Ls[i, j] = acc
                if Ls[i, i] > smax:
                    smax = Ls[i, i]
            # Cholesky of S in place with the rank test: every pivot must exceed tol · max diag(S)
            # (NaN fails the test too).
            thresh = RANK_TOL * smax
            for j in range(nd):
                for i in range(j, nd):
                    acc = Ls[i, j]
                    for k in range(j):
                        acc -= Ls[i, k] * Ls[j, k]
                    if i == j:
                        if not acc > thresh:
                            return rho, rho_d, STATUS_UNOBSERVABLE_INPUT, b
                        Ls[j, j] = math.sqrt(acc)
                    else:
                        Ls[i, j] = acc / Ls[j, j]
            # Ls ← Lₛ⁻¹ (lower triangular inverse, column by column, in place).
            for j in range(nd):
                Ls[j, j] = 1.0 / Ls[j, j]
                for i in range(j + 1, nd):
                    acc = 0.0
                    for k in range(j, i):
                        acc -= Ls[i, k] * Ls[k, j]
                    Ls[i, j] = acc / Ls[i, i]
            # ρᵈ = S⁻¹ = Lₛ⁻ᵀ Lₛ⁻¹.
            # ``fin`` sums the outputs: it is finite unless some output is NaN or infinite.
            fin = 0.0
            out_d = rho_d[b]
            for i in range(nd):
                for j in range(i + 1):
                    acc = 0.0
                    for k in range(i, nd):
                        acc += Ls[k, i] * Ls[k, j]
                    out_d[i, j] = acc
                    out_d[j, i] = acc
                    fin += acc
            # D = G − K F = G − Uᵀ X (before the back substitution below).
            for i in range(n):
                for j in range(nd):
                    acc = Gb[i, j]
                    for k in range(p):
                        acc -= U[k, i] * X[k, j]
                    D[i, j] = acc
            # Back substitution: U ← L⁻ᵀ U = R̃⁻¹ C P = Kᵀ, X ← L⁻ᵀ X = R̃⁻¹ F.
            for i in range(p - 1, -1, -1):
                for j in range(n):
                    acc = U[i, j]
                    for k in range(i + 1, p):
                        acc -= L[k, i] * U[k, j]
                    U[i, j] = acc * linv[i]
                for j in range(nd):
                    acc = X[i, j]
                    for k in range(i + 1, p):
                        acc -= L[k, i] * X[k, j]
                    X[i, j] = acc * linv[i]
            # Total gain W = K + (G − K F) M with M = ρᵈ Fᵀ R̃⁻¹ (eq. M_k), computed as
            # W = Uᵀ + (D ρᵈ) Xᵀ; then E = I − W C and Y = W R.
            for i in range(n):
                for j in range(nd):
                    acc = 0.0
                    for k in range(nd):
                        acc += D[i, k] * out_d[k, j]
                    DS[i, j] = acc
                for j in range(p):
                    acc = U[j, i]
                    for k in range(nd):
                        acc += DS[i, k] * X[j, k]
                    W[i, j] = acc
                for j in range(n):
                    acc = 1.0 if i == j else 0.0
                    for k in range(p):
                        acc -= W[i, k] * Cb[k, j]
                    E[i, j] = acc
                for j in range(p):
                    acc = 0.0
                    for k in range(p):
                        acc += W[i, k] * Rb[k, j]
                    Y[i, j] = acc
            # T = E P.
            for i in range(n):
                for j in range(n):
                    acc = 0.0
                    for k in range(n):
                        acc += E[i, k] * P[k, j]
                    T[i, j] = acc
            # ρ = E P Eᵀ + W R Wᵀ: the covariance form Ã Σ Ãᵀ + F̃ Q F̃ᵀ + W̃ R W̃ᵀ of eq.
            # neat_update with Ã = E A, F̃ = −E, W̃ = W (a Joseph form: first-order insensitive
            # to rounding errors in the gains, hence accurate when P ≫ R).
            out = rho[b]
            for i in range(n):
                for j in range(i + 1):
                    acc = 0.0
                    for k in range(n):
                        acc += T[i, k] * E[j, k]
                    for k in range(p):
                        acc += Y[i, k] * W[j, k]
                    out[i, j] = acc
                    out[j, i] = acc
                    fin += acc
            if fin - fin != 0.0:  # NaN or infinite output
                return rho, rho_d, STATUS_NOT_FINITE, b
        return rho, rho_d, STATUS_OK, -1

    return _uif_kernel_py


#: Cumulative batch elements after which a size triple gets its own specialised kernel
#: (compiling one costs a few seconds once per install, loading it from numba's cache well
#: under one; it runs 2–3 times as fast as the generic kernel, whose results it reproduces
#: bit for bit).
SPECIALISE_AFTER = 20_000

_GENERIC = (-1, -1, -1)
_compiled: dict[tuple[int, int, int], Any] = {}
_work: dict[tuple[int, int, int], int] = {}


def compiled_kernel(n: int = -1, p: int = -1, nd: int = -1) -> Any:
    """The kernel for sizes ``(n, p, n_d)`` (``-1``: generic), loaded from numba's on-disk
    cache on first use in this process (compiled, and cached, the first time).

    One explicit signature with read-only C-contiguous inputs, so that writable and read-only
    arrays (frozen models) share a single compiled specialisation.
    """
    key = (n, p, nd)
    kernel = _compiled.get(key)
    if kernel is None:
        from numba import njit, types

        _use_numba()

        arr_in = types.Array(types.float64, 3, "C", readonly=True)
        arr_out = types.Array(types.float64, 3, "C")
        sig = types.Tuple((arr_out, arr_out, types.int64, types.int64))(
            arr_in, arr_in, arr_in, arr_in, arr_in, arr_in, types.int64
        )
        # Every kernel is kept in numba's on-disk cache (compiling one takes about 5 s,
        # loading it well under one), each size under its own name (own_cache_entry: sizes
        # sharing one cache index could load each other's code when parallel workers
        # compiled them at once).
        body = own_cache_entry(make_kernel(*key), key)
        kernel = njit(sig, cache=True, error_model="numpy", nogil=True)(body)
        _compiled[key] = kernel
    return kernel


def uif_kernel(n: int, p: int, nd: int, size: int) -> Any:
    """The kernel to run on a batch of ``size`` elements of sizes ``(n, p, n_d)``.

    The generic kernel until the triple has processed :data:`SPECIALISE_AFTER` elements in
    this process (so one-off and small calls never wait for a compilation per size triple),
    the specialised one from then on.
    """
    key = (n, p, nd)
    kernel = _compiled.get(key)
    if kernel is not None:
        return kernel
    done = _work.get(key, 0) + size
    _work[key] = done
    return compiled_kernel(*key) if done >= SPECIALISE_AFTER else compiled_kernel(*_GENERIC)
