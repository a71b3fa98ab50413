"""Sampled estimators of the Lipschitz constants of the paper's assumptions, each with its
evidence, and the :class:`Estimate` every estimator of :mod:`infoacq.theory` returns.

* :func:`estimate_L_f` — Assumption 1, ``d(f(x1, u), f(x2, u)) <= L_f d(x1, x2)``;
* :func:`estimate_L_m` — Assumption 2 / Lemma 9 (``h_lemma``),
  ``H(x1) ⪯ (1 + L_m d(x1, x2)) H(x2)``, ``H = Cᵀ R⁻¹ C``.

Both are suprema over sampled pairs (lower estimates), and a discontinuity is detected by
bisection and reported as ``inf``; how, and why the bisection is exact (Thompson's part metric
for ``H``): ``docs/research/certificate.md`` (section "Estimators").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from .._validate import FloatArray, implements
from ..errors import ModelError
from ..models.robot import DescribeControl, MotionModel
from ..models.sensor_protocol import SensorModel, common_observation_matrix

__all__ = [
    "Estimate",
    "estimate_L_f",
    "estimate_L_m",
    "region_box",
    "thompson_distance",
]


#: Halvings of each sampled pair in the discontinuity search.
BISECTIONS = 30
#: A final bisection ratio this many times the sampled supremum (and at least this) is a jump.
JUMP_FACTOR = 1e4
#: Refinement (local random search) iterations for the best pairs.
REFINE_STEPS = 80
#: Pairs refined by local search.
REFINE_PAIRS = 32


@dataclass(frozen=True)
class Estimate:
    """A constant and how it was obtained.

    Attributes:
        name: the paper's symbol (``"L_f"``, ``"λ_Q"``, ...).
        value: the estimate (``math.inf`` when unbounded).
        evidence: one line: what was sampled or computed and what was found.
        location: where the estimate was decided (e.g. the state at which a discontinuity
            was found), if anywhere in particular.
    """

    name: str
    value: float
    evidence: str
    location: tuple[float, ...] | None = None

    def __float__(self) -> float:
        return self.value

    @property
    def finite(self) -> bool:
        """Whether the value is finite."""
        return math.isfinite(self.value)


# --------------------------------------------------------------------------------------------
# Sampling helpers (pure functions)
# --------------------------------------------------------------------------------------------


def region_box(states: Any, margin: float = 0.0) -> tuple[FloatArray, FloatArray]:
    """The bounding box ``(lower, upper)`` of ``states: (S, n)``, widened by ``margin``."""
    X = np.asarray(states, dtype=np.float64)
    if X.ndim != 2 or X.shape[0] == 0:
        raise ModelError(f"states must be a non-empty (S, n) array; got shape {X.shape}")
    return X.min(axis=0) - margin, X.max(axis=0) + margin


def _sample_pairs(
    lower: FloatArray, upper: FloatArray, count: int, rng: np.random.Generator
) -> tuple[FloatArray, FloatArray]:
    """``count`` pairs in the box: ``x1`` uniform, ``x2 = x1 + Δ`` clipped to the box, ``|Δ|``
    log-uniform from ``1e-4`` times to once the box diameter, in a uniformly random
    direction."""
    n = lower.shape[0]
    width = np.maximum(upper - lower, 0.0)
    diam = max(float(np.linalg.norm(width)), 1e-6)
    x1 = lower + rng.uniform(size=(count, n)) * width
    direction = rng.standard_normal((count, n))
    direction /= np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-300)
    scale = diam * 10.0 ** rng.uniform(-4.0, 0.0, size=(count, 1))
    return x1, np.clip(x1 + scale * direction, lower, upper)


def _bisect(
    a: FloatArray,
    b: FloatArray,
    gap: Callable[[FloatArray, FloatArray], FloatArray],
    steps: int = BISECTIONS,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Halve every segment ``[a_i, b_i]`` ``steps`` times keeping the half of larger ``gap``.

    ``gap(a, b) -> (B,)`` must be a (pseudo-)metric between the images of ``a`` and ``b``
    (triangle inequality), so the kept half has at least half of the segment's gap.

    Returns:
        The final ``(a, b, gap(a, b))``.
    """
    for _ in range(steps):
        m = 0.5 * (a + b)
        g1 = gap(a, m)
        g2 = gap(m, b)
        left = g1 >= g2
        b = np.where(left[:, None], m, b)
        a = np.where(left[:, None], a, m)
    return a, b, gap(a, b)


def _refine(
    x1: FloatArray,
    x2: FloatArray,
    ratio: Callable[[FloatArray, FloatArray], FloatArray],
    rng: np.random.Generator,
    lower: FloatArray,
    upper: FloatArray,
    steps: int = REFINE_STEPS,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Local random search, inside the box, increasing ``ratio(x1, x2)`` per pair; returns
    the best pairs and their ratios."""
    best = ratio(x1, x2)
    sep = np.maximum(np.linalg.norm(x2 - x1, axis=1, keepdims=True), 1e-9)
    step = 0.5 * sep
    for _ in range(steps):
        y1 = np.clip(x1 + step * rng.standard_normal(x1.shape) / np.sqrt(x1.shape[1]), lower, upper)
        y2 = np.clip(x2 + step * rng.standard_normal(x2.shape) / np.sqrt(x2.shape[1]), lower, upper)
        r = ratio(y1, y2)
        better = np.isfinite(r) & (r > best)
        x1 = np.where(better[:, None], y1, x1)
        x2 = np.where(better[:, None], y2, x2)
        best = np.where(better, r, best)
        step = np.where(better[:, None], step * 1.2, step * 0.85)
    return x1, x2, best


def _metric(robot: MotionModel) -> Callable[[FloatArray, FloatArray], FloatArray]:
    """The robot's metric ``d_X`` as a float array function of two batches of states."""

    def dist(x: FloatArray, y: FloatArray) -> FloatArray:
        return np.asarray(robot.distance(x, y), dtype=np.float64)

    return dist


def _per_distance(value: FloatArray, d: FloatArray) -> FloatArray:
    """``value / d`` where ``d > 0``, ``-inf`` where ``d = 0`` (a pair that bounds nothing)."""
    return np.where(d > 0.0, value / np.where(d > 0.0, d, 1.0), -np.inf)


def _fmt_point(x: FloatArray) -> str:
    return "(" + ", ".join(f"{float(v):.4g}" for v in x) + ")"


# --------------------------------------------------------------------------------------------
# The shared search for a supremum of ratios and for jumps
# --------------------------------------------------------------------------------------------

Pairwise = Callable[[FloatArray, FloatArray, np.ndarray], FloatArray]


@dataclass(frozen=True)
class _Search:
    """What :func:`_lipschitz_search` found."""

    sup: float  # sampled and refined supremum of ``ratio``
    blind: tuple[FloatArray, FloatArray, int, float] | None  # d_X = 0 but gap > 0
    jump: tuple[FloatArray, float, float, int] | None  # (location, gap, length, context)
    largest_final: float  # largest final bisection ratio
    bisected: int


def _lipschitz_search(
    a: FloatArray,
    b: FloatArray,
    ctx: np.ndarray,
    distance: Callable[[FloatArray, FloatArray], FloatArray],
    ratio: Pairwise,
    gap: Pairwise,
    lower: FloatArray,
    upper: FloatArray,
    rng: np.random.Generator,
    blind_tol: float,
) -> _Search:
    """Supremum of ``ratio`` over pairs ``(a_i, b_i)`` (context ``ctx_i``), and jumps of ``gap``.

    1. *Blind coordinates*: from each ``a_i``, a step along each coordinate axis; a step at
       ``d_X`` distance 0 with ``gap > blind_tol`` (round-off) means the map depends on
       coordinates ``d_X`` ignores (the ratio is unbounded).
    2. *Supremum*: ``ratio`` at the sampled pairs, then local random search from the best.
    3. *Jumps*: every pair is bisected (:func:`_bisect`) with ``gap`` (a pseudo-metric); a
       final ``gap / d_X`` above :data:`JUMP_FACTOR` times the sampled supremum of
       ``gap / d_X`` is a discontinuity.
    """
    n = a.shape[1]
    widths = upper - lower
    for i in range(n):
        step = np.zeros(n)
        step[i] = 1e-3 * (float(widths[i]) if widths[i] > 0 else 1.0)
        c = a + step
        d0 = np.asarray(distance(a, c), dtype=np.float64)
        g0 = gap(a, c, ctx)
        hit = (d0 == 0.0) & (g0 > blind_tol)
        if np.any(hit):
            j = int(np.argmax(np.where(hit, g0, -1.0)))
            return _Search(0.0, (a[j], c[j], int(ctx[j]), float(g0[j])), None, 0.0, 0)
    d_in = np.asarray(distance(a, b), dtype=np.float64)
    ok = d_in > 0.0
    a, b, ctx, d_in = a[ok], b[ok], ctx[ok], d_in[ok]
    r = ratio(a, b, ctx)
    r = np.where(np.isfinite(r), r, -np.inf)
    top = np.argsort(r)[-min(REFINE_PAIRS, r.shape[0]) :]
    ctop = ctx[top]
    _, _, refined = _refine(a[top], b[top], lambda x, y: ratio(x, y, ctop), rng, lower, upper)
    sup = max(
        float(np.max(r)) if r.size else 0.0, float(np.max(refined)) if refined.size else 0.0, 0.0
    )
    g_in = gap(a, b, ctx)
    scale = float(np.max(g_in / d_in)) if d_in.size else 0.0
    fa, fb, g = _bisect(a, b, lambda x, y: gap(x, y, ctx))
    length = np.asarray(distance(fa, fb), dtype=np.float64)
    final = np.where(
        length > 0.0, g / np.where(length > 0.0, length, 1.0), np.where(g > 0.0, np.inf, 0.0)
    )
    largest = float(np.max(final)) if final.size else 0.0
    jump = None
    if final.size and largest > JUMP_FACTOR * max(scale, 1e-12):
        j = int(np.argmax(final))
        jump = (0.5 * (fa[j] + fb[j]), float(g[j]), float(length[j]), int(ctx[j]))
    return _Search(sup, None, jump, largest, int(a.shape[0]))


# --------------------------------------------------------------------------------------------
# L_f (Assumption 1)
# --------------------------------------------------------------------------------------------


def _control_names(robot: MotionModel, reps: Sequence[int] | np.ndarray) -> list[str]:
    if not implements(robot, DescribeControl):
        return [f"u#{int(u)}" for u in reps]
    describe = cast(DescribeControl, robot).describe_control
    return [describe(int(u)) for u in reps]


def estimate_L_f(
    robot: MotionModel,
    states: Any,
    *,
    rng: np.random.Generator,
    pairs: int = 1000,
    margin: float = 0.0,
) -> Estimate:
    """Estimate the Lipschitz constant of ``f(·, u)`` over a region (Assumption 1).

    Pairs of states are sampled over the bounding box of ``states`` (e.g. the reachable
    states), for every representative control; the supremum of
    ``d(f(x1, u), f(x2, u)) / d(x1, x2)`` is refined by local search. Every pair is also
    bisected to detect a discontinuity (module docstring), reported as ``inf``; so is an
    ``f`` that depends on state coordinates the metric ``d_X`` ignores.

    Args:
        robot: the motion model (its ``step`` and ``distance``).
        states: ``(S, n_x)`` states spanning the region.
        rng: randomness of the sampling.
        pairs: number of sampled pairs (each is used with every control).
        margin: widen the box by this much in every coordinate.

    Returns:
        An :class:`Estimate` named ``"L_f"`` (a lower estimate of the true constant when
        finite).
    """
    lo, hi = region_box(states, margin)
    reps = np.unique(np.asarray(robot.control_representatives, dtype=np.intp))
    names = _control_names(robot, reps)
    m = reps.shape[0]
    x1, x2 = _sample_pairs(lo, hi, pairs, rng)
    a = np.repeat(x1, m, axis=0)
    b = np.repeat(x2, m, axis=0)
    ctrl = np.tile(np.arange(m), pairs)
    dist = _metric(robot)

    def out_dist(x: FloatArray, y: FloatArray, c: np.ndarray) -> FloatArray:
        rows = np.arange(x.shape[0])
        u = reps[c]
        return dist(robot.step(x)[rows, u], robot.step(y)[rows, u])

    def ratio(x: FloatArray, y: FloatArray, c: np.ndarray) -> FloatArray:
        return _per_distance(out_dist(x, y, c), dist(x, y))

    tol = 1e-9 * (1.0 + float(np.max(np.abs(np.concatenate([lo, hi])))))
    found = _lipschitz_search(a, b, ctrl, dist, ratio, out_dist, lo, hi, rng, tol)
    if found.blind is not None:
        p, q, c, g = found.blind
        return Estimate(
            "L_f",
            math.inf,
            f"unbounded: states {_fmt_point(p)} and {_fmt_point(q)} are at d_X distance 0 but"
            f" their successors under {names[c]} are {g:.3g} apart (f depends on state"
            " coordinates the metric d_X ignores)",
        )
    if found.jump is not None:
        where, g, length, c = found.jump
        return Estimate(
            "L_f",
            math.inf,
            f"unbounded: f(·, {names[c]}) is discontinuous near x ≈ {_fmt_point(where)}:"
            f" states {length:.2g} apart have successors {g:.3g} apart (bisection of"
            f" {found.bisected} sampled pairs; sampled sup {found.sup:.4g})",
            tuple(float(v) for v in where),
        )
    return Estimate(
        "L_f",
        found.sup,
        f"sup of d(f(x1,u), f(x2,u))/d(x1,x2) over {pairs} sampled pairs x {m} controls in the"
        f" box {_fmt_point(lo)}..{_fmt_point(hi)}, refined by local search; no"
        f" discontinuity found by bisection (largest final ratio {found.largest_final:.4g})",
    )


# --------------------------------------------------------------------------------------------
# L_m (Assumption 2, Lemma 9)
# --------------------------------------------------------------------------------------------


def _range_basis(C: FloatArray) -> FloatArray:
    """Orthonormal basis ``U`` of ``range(C)`` (``(p, r)``)."""
    U, s, _ = np.linalg.svd(C, full_matrices=False)
    keep = s > 1e-12 * max(float(s[0]) if s.size else 0.0, 1e-300)
    return U[:, keep]


def _reduced_information(U: FloatArray, R: FloatArray) -> FloatArray:
    """``K = Uᵀ R⁻¹ U`` (``(..., r, r)``): ``H = Cᵀ R⁻¹ C`` on ``range(Cᵀ)``.

    With ``C = U S Vᵀ`` (thin SVD), ``H = V S K S Vᵀ``, so ``H_a ⪯ c H_b`` iff ``K_a ⪯ c K_b``
    and the generalised eigenvalues of ``(H_a, H_b)`` on their common range are those of
    ``(K_a, K_b)``.
    """
    X = np.linalg.solve(R, np.broadcast_to(U, (*R.shape[:-2], *U.shape)))
    K = np.swapaxes(U, -1, -2) @ X
    return 0.5 * (K + np.swapaxes(K, -1, -2))


def _lambda_max_ratio(Ka: FloatArray, Kb: FloatArray) -> FloatArray:
    """``λ_max(K_b^{-1/2} K_a K_b^{-1/2})`` over leading axes (``K_b ≻ 0``)."""
    L = np.linalg.cholesky(Kb)
    Li = np.linalg.inv(L)
    W = Li @ Ka @ np.swapaxes(Li, -1, -2)
    return np.asarray(np.linalg.eigvalsh(0.5 * (W + np.swapaxes(W, -1, -2)))[..., -1])


def thompson_distance(Ka: Any, Kb: Any) -> FloatArray:
    """Thompson's part metric ``max(log λ_max(K_b⁻¹K_a), log λ_max(K_a⁻¹K_b))`` (``>= 0``)
    between positive definite matrices, over leading axes."""
    Ka = np.asarray(Ka, dtype=np.float64)
    Kb = np.asarray(Kb, dtype=np.float64)
    up = _lambda_max_ratio(Ka, Kb)
    down = _lambda_max_ratio(Kb, Ka)
    return np.asarray(np.log(np.maximum(np.maximum(up, down), 1.0)))


def _describe_jump(sensor: SensorModel, robot: MotionModel, x: FloatArray, y: FloatArray) -> str:
    """For the paper's range sensor, name the cause of a jump (range limit or cloud edge)."""
    max_range = getattr(sensor, "max_range", None)
    rp = getattr(sensor, "robot_position", None)
    tp = getattr(sensor, "target_position", None)
    if max_range is None or rp is None or tp is None:
        return ""
    dist = float(np.linalg.norm(x[list(rp)] - y[list(tp)]))
    if abs(dist - float(max_range)) < 1e-6 * max(1.0, float(max_range)):
        return f" (the range limit: robot–target distance {dist:.6g} = max_range)"
    clouds = getattr(sensor, "clouds", None)
    if clouds is not None and len(clouds):
        p = np.asarray(robot.position(x), dtype=np.float64)
        near = p + 1e-6 * np.array([[1, 0], [-1, 0], [0, 1], [0, -1]], dtype=np.float64)
        inside = np.asarray(clouds.contains(near))
        if inside.any() and not inside.all():
            return " (a cloud edge)"
    return ""


def estimate_L_m(
    robot: MotionModel,
    sensor: SensorModel,
    states: Any,
    targets: Any,
    *,
    rng: np.random.Generator,
    pairs: int = 1000,
    margin: float = 0.0,
) -> Estimate:
    """Estimate ``L_m`` of Lemma 9 / Assumption 2: ``H(x1) ⪯ (1 + L_m d(x1, x2)) H(x2)``.

    ``L_m = sup (λ_max(H(x2)^{-1/2} H(x1) H(x2)^{-1/2}) − 1) / d(x1, x2)`` over ordered pairs
    of robot states in the bounding box of ``states``, with ``H(x) = Cᵀ R(x, y)⁻¹ C`` at each
    of the target states ``targets`` (the noise may depend on the target). Both orders of
    each pair are used (the assumption is symmetric); ``H`` is compared on the range of
    ``Cᵀ``, where all ``H(x)`` live. Discontinuities of ``H`` (cloud edges, the range limit)
    are found by bisection in Thompson's metric and reported as ``inf``.

    Args:
        robot: the motion model (its metric ``distance``).
        sensor: the sensor (``C`` and ``noise_covariance``).
        states: ``(S, n_x)`` robot states spanning the region.
        targets: ``(T, n_y)`` target states at which ``R`` is evaluated.
        rng: randomness of the sampling.
        pairs: sampled pairs (each used with every target state).
        margin: widen the box by this much in every coordinate.

    Returns:
        An :class:`Estimate` named ``"L_m"`` (a lower estimate when finite).
    """
    lo, hi = region_box(states, margin)
    Y = np.atleast_2d(np.asarray(targets, dtype=np.float64))
    U = _range_basis(common_observation_matrix(sensor, states[:, None], Y[None]))
    if U.shape[1] == 0:
        raise ModelError("the sensor's C is zero: it measures nothing, so L_m is undefined")
    x1, x2 = _sample_pairs(lo, hi, pairs, rng)
    T = Y.shape[0]
    a = np.tile(x1, (T, 1))
    b = np.tile(x2, (T, 1))
    yi = np.repeat(np.arange(T), pairs)
    dist = _metric(robot)

    def K(x: FloatArray, which: np.ndarray) -> FloatArray:
        R = np.asarray(sensor.noise_covariance(x, Y[which]), dtype=np.float64)
        return _reduced_information(U, R)

    def slope(x: FloatArray, y: FloatArray, which: np.ndarray) -> FloatArray:
        Ka, Kb = K(x, which), K(y, which)
        lam = np.maximum(_lambda_max_ratio(Ka, Kb), _lambda_max_ratio(Kb, Ka))
        return _per_distance(lam - 1.0, dist(x, y))

    def gap(x: FloatArray, y: FloatArray, which: np.ndarray) -> FloatArray:
        return thompson_distance(K(x, which), K(y, which))

    found = _lipschitz_search(a, b, yi, dist, slope, gap, lo, hi, rng, 1e-9)
    if found.blind is not None:
        p, q, _, g = found.blind
        return Estimate(
            "L_m",
            math.inf,
            f"unbounded: robot states {_fmt_point(p)} and {_fmt_point(q)} are at d_X distance 0"
            f" but H differs by a factor {math.exp(g):.4g} (the noise depends on coordinates"
            " the metric ignores)",
        )
    if found.jump is not None:
        where, g, length, j = found.jump
        cause = _describe_jump(sensor, robot, where, Y[j])
        return Estimate(
            "L_m",
            math.inf,
            f"unbounded: H = CᵀR⁻¹C jumps by a factor {math.exp(g):.4g} near robot state"
            f" {_fmt_point(where)}{cause} (states {length:.2g} apart; bisection of"
            f" {found.bisected} sampled pairs over {T} target state(s))",
            tuple(float(v) for v in where),
        )
    return Estimate(
        "L_m",
        found.sup,
        f"sup of (λ_max(H2^-1/2 H1 H2^-1/2) − 1)/d(x1,x2) over {pairs} pairs x {T} target"
        f" state(s) in the box {_fmt_point(lo)}..{_fmt_point(hi)}, refined by local search;"
        " no discontinuity found by bisection",
    )
