"""Theory: the paper's suboptimality bounds (Theorems 1 and 2) as exact functions.

:mod:`infoacq.theory.bounds` evaluates the right-hand sides of Theorem 1 (state tracking)
and Theorem 2 (unknown-input tracking) of Wakulicz, Kong & Sukkarieh (ICRA 2021), and the
filter constants they are built from (``λ_Q``, ``λ̄_H``, ``λ̄_G̃``).

Read this before using the numbers: for the unknown-input filter ``λ_Q = λ_min(F̃QF̃ᵀ)`` is
**zero for every problem with an unknown input** (``F̃ G = 0``), so the bounds as stated are
``+inf`` (vacuous) as soon as ``ε > 0`` (and, for Theorem 1, as soon as ``ζ_N > 1``). They
are 0 when ``ε = 0`` and ``ζ_N = 1`` (e.g. ``ε = δ = 0``, where RVI is exact). See
``docs/theory.md``.
"""

from .bounds import (
    BoundIngredients,
    BoundResult,
    delta_N,
    eta,
    explain_bound,
    gamma_of_distance,
    input_bound,
    lambda_G_tilde_bar_of_sensor,
    lambda_H_bar_of_sensor,
    lambda_Q_of_filter,
    max_eig,
    state_bound,
    theorem1_bound,
    theorem2_bound,
    zeta,
)

__all__ = [
    "BoundIngredients",
    "BoundResult",
    "delta_N",
    "eta",
    "explain_bound",
    "gamma_of_distance",
    "input_bound",
    "lambda_G_tilde_bar_of_sensor",
    "lambda_H_bar_of_sensor",
    "lambda_Q_of_filter",
    "max_eig",
    "state_bound",
    "theorem1_bound",
    "theorem2_bound",
    "zeta",
]
