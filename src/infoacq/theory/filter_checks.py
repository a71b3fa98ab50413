"""The checks of ``infoacq verify`` on the filter: it exists, and its covariance maps are monotone
and concave.

:func:`filter_exists_check` tests ``rank(C G) = n_d`` and ``Gᵀ H(x) G ≻ 0`` at every reachable
state; :func:`map_property_violations` samples Lemmas 1 and 4 (``ρ`` and ``ρᵈ`` monotone and
concave). What the checks mean and how many samples decide them:
``docs/research/certificate.md`` (section ``infoacq verify``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._validate import FloatArray
from ..models.sensor_protocol import common_observation_matrix
from ..planning import PlanningProblem
from ..planning.certification import information_matrices
from .evidence import RANK_RTOL, Check, Status, VerifySetup

__all__ = ["filter_exists_check", "map_property_violations"]


def _rel_min_eig(D: FloatArray, scale: FloatArray) -> FloatArray:
    """``λ_min(D) / scale`` over leading axes."""
    lam = np.linalg.eigvalsh(0.5 * (D + np.swapaxes(D, -1, -2)))[..., 0]
    return np.asarray(lam / np.maximum(scale, 1e-300))


def _random_psd(rng: np.random.Generator, size: int, n: int, traces: FloatArray) -> FloatArray:
    """``size`` random PSD matrices of random rank, trace ``traces · U(0.01, 1)``."""
    out = np.empty((size, n, n))
    for i in range(size):
        r = int(rng.integers(1, n + 1))
        B = rng.standard_normal((n, r))
        X = B @ B.T
        out[i] = X * (traces[i] * rng.uniform(0.01, 1.0) / np.trace(X))
    return out


def map_property_violations(
    problem: PlanningProblem,
    Sigmas: FloatArray,
    Rs: FloatArray,
    ks: np.ndarray,
    rng: np.random.Generator,
    samples: int,
) -> dict[str, float]:
    """Worst relative violations of monotonicity and concavity of ``ρ`` and ``ρᵈ``.

    Lemma 1 (``mc_theorem``) and Lemma 4 (``input_map``). For ``samples`` draws of a
    covariance ``Σ₁`` from ``Sigmas``, a sensor noise ``R`` from ``Rs`` (with its step in
    ``ks``), a random PSD ``X`` and ``α ∈ [0, 1]``:

    * monotone: ``ρ(Σ₁ + X) − ρ(Σ₁) ⪰ 0``;
    * concave: ``ρ(αΣ₁ + (1−α)Σ₂) − αρ(Σ₁) − (1−α)ρ(Σ₂) ⪰ 0`` with ``Σ₂`` another draw
      plus a random PSD matrix;

    and the same for ``ρᵈ``. The violation is ``λ_min`` of the matrix that must be PSD,
    divided by the largest eigenvalue of the maps' values involved; a property holds when
    the worst value is ``>= −LEMMA_RTOL``.

    Returns:
        ``{"rho monotone": v, "rho concave": v, "rho_d monotone": v, "rho_d concave": v}``,
        each the minimum found (``0`` when no violation).
    """
    n = Sigmas.shape[-1]
    i1 = rng.integers(0, Sigmas.shape[0], samples)
    i2 = rng.integers(0, Sigmas.shape[0], samples)
    j = rng.integers(0, Rs.shape[0], samples)
    S1 = Sigmas[i1]
    traces = np.trace(S1, axis1=-2, axis2=-1)
    S2 = S1 + _random_psd(rng, samples, n, traces)
    S3 = Sigmas[i2] + _random_psd(rng, samples, n, traces)
    alpha = rng.uniform(0.0, 1.0, samples)[:, None, None]
    Smix = alpha * S1 + (1.0 - alpha) * S3
    part = problem.target_blocks[0]
    C = np.asarray(problem.sensor.observation_matrix(problem.x0, part.target.y0), dtype=np.float64)
    worst = {"rho monotone": 0.0, "rho concave": 0.0, "rho_d monotone": 0.0, "rho_d concave": 0.0}
    for k in np.unique(ks[j]):
        sel = ks[j] == k
        R = Rs[j[sel]]
        kk = int(problem.k0 + k - 1)
        outs = [part.covariance_map(S[sel], C, R, kk) for S in (S1, S2, S3, Smix)]
        (r1, d1), (r2, d2), (r3, d3), (rm, dm) = outs
        a = alpha[sel]
        for tag, v1, v2, v3, vm in (("rho", r1, r2, r3, rm), ("rho_d", d1, d2, d3, dm)):
            big = np.max(np.abs(np.linalg.eigvalsh(np.stack([v1, v2, v3, vm]))), axis=(0, 2))
            mono = float(np.min(_rel_min_eig(v2 - v1, big)))
            conc = float(np.min(_rel_min_eig(vm - a * v1 - (1.0 - a) * v3, big)))
            worst[f"{tag} monotone"] = min(worst[f"{tag} monotone"], mono)
            worst[f"{tag} concave"] = min(worst[f"{tag} concave"], conc)
    return worst


def filter_exists_check(setup: VerifySetup, states: FloatArray, ys: FloatArray) -> Check:
    """The first check: ``rank(C G_k) = n_d`` for every step, and ``Gᵀ H(x) G ≻ 0`` at the given
    states (else no unbiased unknown-input filter exists and nothing else can run)."""
    C = common_observation_matrix(setup.sensor, states, ys)
    n_d = setup.target.n_d
    name = "filter exists: rank(C G) = n_d"
    for k in range(setup.horizon):
        _, G, _ = setup.target.matrices(k)
        F = C @ G
        rank = int(np.linalg.matrix_rank(F))
        if rank < n_d:
            _, _, Vt = np.linalg.svd(F)
            v = Vt[-1]
            blind = G @ v
            return Check(
                name,
                "fail",
                float(rank),
                f"rank(C G) = {rank} < n_d = {n_d} at step {k}: the sensor cannot see the"
                f" unknown-input direction G·v = {_vec(blind)} (C G v = 0 for v = {_vec(v)}),"
                " so no unbiased unknown-input filter exists (Gillijns & De Moor 2007);"
                " measure more of the state so that C G has full column rank",
            )
    R = np.asarray(setup.sensor.noise_covariance(states, ys), dtype=np.float64)
    H = information_matrices(C, R)
    worst = math.inf
    for k in range(setup.horizon):
        _, G, _ = setup.target.matrices(k)
        GHG = np.swapaxes(G, -1, -2)[None] @ H @ G[None]
        lam = np.linalg.eigvalsh(0.5 * (GHG + np.swapaxes(GHG, -1, -2)))
        rel = lam[:, 0] / np.maximum(lam[:, -1], 1e-300)
        worst = min(worst, float(np.min(rel)))
    status: Status = "pass" if worst > RANK_RTOL else "fail"
    return Check(
        name,
        status,
        float(n_d),
        f"rank(C G_k) = n_d = {n_d} for k < {setup.horizon}; min λ_min/λ_max of Gᵀ H(x) G over"
        f" {states.shape[0]} reachable robot states = {worst:.3g}"
        + ("" if status == "pass" else " (singular: R(x) hides the input there)"),
    )


def _vec(x: Any) -> str:
    return "[" + ", ".join(f"{float(v):.3g}" for v in np.asarray(x).ravel()) + "]"
