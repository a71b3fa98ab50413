"""The filters' sections: the parameters of the filters of :data:`~infoacq.estimation.FILTERS`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ...estimation.imm import MODE_NAMES, check_transition_matrix
from ...estimation.registry import filter_spec
from .schema import join, key, model_errors

__all__ = [
    "ImmConfig",
]


_IMM = filter_spec("imm").parameters  # the IMM filter's defaults, declared on its class


@dataclass(frozen=True, kw_only=True)
class ImmConfig:
    """``[imm]``: the parameters of the IMM filter (policies with ``filter`` or ``predictor``
    ``"imm"``), defaults from :class:`~infoacq.estimation.ImmFilter`."""

    transition: tuple[tuple[float, ...], ...] = key(
        _IMM["transition"],
        kind="matrix",
        rows=len(MODE_NAMES),
        length=len(MODE_NAMES),
        doc="mode-transition matrix: row i gives the probabilities of the next mode after"
        f" mode i (modes {', '.join(MODE_NAMES)}); rows sum to 1",
    )
    manoeuvre_variance: float = key(
        _IMM["manoeuvre_variance"],
        kind="float",
        low=0.0,
        hint="the manoeuvre mode's input variance",
        doc="variance (m/s^2)^2 of the manoeuvre mode's noise in the directions of G",
    )

    def validate(self, path: str) -> None:
        """Entries >= 0 and rows that sum to 1 (the IMM's check_transition_matrix)."""
        where = join(path, "transition")
        model_errors(path, lambda: check_transition_matrix(self.transition, name=where))

    def parameters(self) -> dict[str, Any]:
        """The keyword parameters of the IMM filter and its map."""
        return {"transition": self.transition, "manoeuvre_variance": self.manoeuvre_variance}
