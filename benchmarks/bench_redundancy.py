"""Benchmark of the exact ε-algebraic redundancy test (Definition 2 of the ICRA 2021 paper).

For ``n = 4`` and ``K ∈ {1, 2, 4, 8, 16}`` it draws random *near-boundary* cases (``ε`` within
``1e-4 · scale`` of the value where the answer flips, on either side) and reports, per ``K``:

* the median time per decision of :func:`infoacq.planning.redundancy.is_algebraically_redundant`
  (fast paths + solver),
* the median time of a direct Clarabel solve of the same LMI (``redundancy_margin``),
* the median time of the same problem written in cvxpy and solved by its default SDP solver,
* the fraction of decisions taken by each path, and the agreement of the three answers.

Times are the median over cases of one repeat, then the median over ``--repeats`` repeats.

Usage: ``python benchmarks/bench_redundancy.py [--cases 20] [--repeats 3] [--seed 0]``
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections import Counter
from collections.abc import Callable

import numpy as np

from infoacq.planning.redundancy import is_algebraically_redundant, redundancy_margin

METHODS = ("dominance", "trace", "direction", "pair", "solver")


def _rand_psd(rng: np.random.Generator, n: int, rank: int) -> np.ndarray:
    B = rng.standard_normal((n, rank)) * rng.uniform(0.2, 2.0)
    return B @ B.T / rank


def _scale(Sigma: np.ndarray, others: np.ndarray, eps: float) -> float:
    return max(float(np.max(np.diag(Sigma))) + eps, float(np.max(np.diagonal(others, 0, 1, 2))))


def near_boundary_cases(
    rng: np.random.Generator, n: int, K: int, count: int
) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Random ``(Σ, {Σ_i}, ε)`` with ``ε = ε₀ ± 1e-4 · scale`` where ``t*(ε₀) = 0``."""
    cases = []
    for _ in range(count):
        Sigma = _rand_psd(rng, n, n)
        others = np.array([_rand_psd(rng, n, int(rng.integers(1, n + 1))) for _ in range(K)])
        t0, _ = redundancy_margin(Sigma, others, 0.0)
        # Shifting every Σ_i by cI shifts t* by exactly −c: make ε₀ = −t*(0) positive.
        c = max(0.0, t0 + rng.uniform(0.02, 0.5) * _scale(Sigma, others, 0.0))
        others = others + c * np.eye(n)
        eps0 = c - t0
        eps = eps0 + rng.choice([-1.0, 1.0]) * 1e-4 * _scale(Sigma, others, eps0)
        cases.append((Sigma, others, float(eps)))
    return cases


def _cvxpy_decide() -> Callable[[np.ndarray, np.ndarray, float], bool] | None:
    try:
        import cvxpy as cp
    except ImportError:
        return None

    def decide(Sigma: np.ndarray, others: np.ndarray, eps: float) -> bool:
        n, K = Sigma.shape[0], others.shape[0]
        a = cp.Variable(K)
        expr = Sigma + eps * np.eye(n) - sum(a[i] * others[i] for i in range(K))
        prob = cp.Problem(cp.Maximize(cp.lambda_min((expr + expr.T) / 2)), [a >= 0, cp.sum(a) == 1])
        prob.solve()
        return bool(prob.value >= 0.0)

    return decide


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=4)
    parser.add_argument("--ks", type=int, nargs="+", default=[1, 2, 4, 8, 16])
    parser.add_argument("--cases", type=int, default=20, help="random cases per K")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-cvxpy", action="store_true", help="skip the (slow) cvxpy column")
    args = parser.parse_args()

    cvx = None if args.no_cvxpy else _cvxpy_decide()
    rng = np.random.default_rng(args.seed)
    header = (
        f"{'K':>3} {'ours [us]':>10} {'clarabel [us]':>14} {'cvxpy [us]':>11}  "
        + " ".join(f"{m:>9}" for m in METHODS)
        + "  agree"
    )
    print(f"n = {args.n}, {args.cases} near-boundary cases per K, median of {args.repeats} repeats")
    print(header)
    print("-" * len(header))
    for K in args.ks:
        cases = near_boundary_cases(rng, args.n, K, args.cases)
        med: dict[str, list[float]] = {"ours": [], "clarabel": [], "cvxpy": []}
        methods: Counter[str] = Counter()
        answers: dict[str, list[bool]] = {"ours": [], "clarabel": [], "cvxpy": []}
        for Sigma, others, eps in cases[:2]:  # warm-up (imports, caches)
            is_algebraically_redundant(Sigma, others, eps)
            redundancy_margin(Sigma, others, eps)
        for rep in range(args.repeats):
            times: dict[str, list[float]] = {"ours": [], "clarabel": [], "cvxpy": []}
            for Sigma, others, eps in cases:
                t0 = time.perf_counter()
                dec = is_algebraically_redundant(Sigma, others, eps)
                t1 = time.perf_counter()
                t_star, _ = redundancy_margin(Sigma, others, eps)
                t2 = time.perf_counter()
                times["ours"].append(t1 - t0)
                times["clarabel"].append(t2 - t1)
                if rep == 0:
                    methods[dec.method] += 1
                    answers["ours"].append(dec.redundant)
                    answers["clarabel"].append(t_star >= 0.0)
                    if cvx is not None:  # cvxpy is slow: time it once per case
                        t0 = time.perf_counter()
                        answers["cvxpy"].append(cvx(Sigma, others, eps))
                        times["cvxpy"].append(time.perf_counter() - t0)
            for key, vals in times.items():
                if vals:
                    med[key].append(statistics.median(vals))
        agree = sum(
            a == b and (not answers["cvxpy"] or a == answers["cvxpy"][i])
            for i, (a, b) in enumerate(zip(answers["ours"], answers["clarabel"], strict=True))
        )

        def us(key: str, med: dict[str, list[float]] = med) -> str:
            return f"{statistics.median(med[key]) * 1e6:.0f}" if med[key] else "-"

        fractions = " ".join(f"{methods[m] / len(cases):>9.2f}" for m in METHODS)
        print(
            f"{K:>3} {us('ours'):>10} {us('clarabel'):>14} {us('cvxpy'):>11}  {fractions}"
            f"  {agree}/{len(cases)}"
        )
    if cvx is not None:
        print("cvxpy column: one timed solve per case (model build + default SDP solver).")


if __name__ == "__main__":
    main()
