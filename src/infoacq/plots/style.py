"""How a policy looks in every figure: its colour, line style, drawing order and label."""

from __future__ import annotations

from typing import Any

__all__ = ["policy_color", "policy_style"]

_COLORS = {
    "rvi": "#1f77b4",
    "greedy": "#d62728",
    "rvi-kalman": "#ff7f0e",
    "exhaustive": "#2ca02c",
    "anytime": "#9467bd",
}
_CYCLE = ("#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f")
_LABELS = {
    "rvi": "RVI",
    "greedy": "Greedy",
    "exhaustive": "Exhaustive",
    "anytime": "Anytime RVI",
    "rvi-kalman": "RVI, Kalman filter",
}


def policy_color(policy: str, index: int = 0) -> str:
    """A fixed colour per known policy (RVI blue, greedy red), else from a cycle."""
    return _COLORS.get(policy, _CYCLE[index % len(_CYCLE)])


_STYLES = {"rvi": "-", "greedy": "--"}
_STYLE_CYCLE = ("-.", ":", (0, (5, 1, 1, 1)), (0, (3, 1, 1, 1, 1, 1)))


def policy_style(policy: str, index: int = 0) -> Any:
    """A fixed line style per known policy (RVI solid, greedy dashed), else from a cycle, so
    that overlapping curves and paths stay distinguishable."""
    return _STYLES.get(policy, _STYLE_CYCLE[index % len(_STYLE_CYCLE)])


def _zorder(policy: str, index: int, base: float = 2.0) -> float:
    # Broken lines above solid ones, so that identical curves of two policies both show.
    return base + 0.1 * (policy_style(policy, index) != "-")


def _label(policy: str) -> str:
    return _LABELS.get(policy, policy)
