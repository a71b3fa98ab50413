"""How a search runs, apart from what it solves: :class:`ExecutionOptions`.

A :class:`~infoacq.planning.problem.PlanningProblem` says what is planned; the execution
options say how the planners compute it (today: which kernel evaluates the Riccati map).
They are passed to :func:`~infoacq.planning.registry.plan`, the planners, the certificate,
:class:`~infoacq.planning.receding.RecedingHorizonController` and
:func:`~infoacq.planning.ranking.rank_first_controls`; the engine reads them where it
chooses a kernel (no module state: a call's results depend on its arguments only).
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from typing import Any, Literal

from ..errors import ModelError

__all__ = [
    "DEFAULT_EXECUTION",
    "RICCATI_KERNELS",
    "ExecutionOptions",
    "RiccatiKernel",
    "check_execution",
]

RiccatiKernel = Literal["reference", "compiled"]
#: The kernels that may evaluate the Riccati map (:attr:`ExecutionOptions.riccati_kernel`).
RICCATI_KERNELS: tuple[str, ...] = typing.get_args(RiccatiKernel)


@dataclass(frozen=True)
class ExecutionOptions:
    """How the search evaluates a planning problem (not part of the problem).

    Attributes:
        riccati_kernel: how the search evaluates the Riccati map (Kalman, IMM) of a
            one-target problem: ``"reference"`` (default) NumPy's batched solve, the numbers
            every study so far was computed with; ``"compiled"`` the compiled Cholesky kernel
            (:func:`~infoacq.estimation.kalman.riccati_successors`) that sampled and
            several-target plans always use: the same map to round-off, about twice as fast
            on small problems, but its last digits differ, so exact ties between plans may
            break the other way. The unknown-input filter's map is compiled either way.

    Raises:
        ModelError: on a Riccati kernel not in :data:`RICCATI_KERNELS`.
    """

    riccati_kernel: RiccatiKernel = "reference"

    def __post_init__(self) -> None:
        if self.riccati_kernel not in RICCATI_KERNELS:
            raise ModelError(
                f"riccati_kernel must be one of {', '.join(map(repr, RICCATI_KERNELS))}; got"
                f" {self.riccati_kernel!r}"
            )

    @property
    def compiled_riccati(self) -> bool:
        """Whether one-target Riccati maps run the compiled kernel."""
        return self.riccati_kernel == "compiled"


#: The default execution options (every default of :class:`ExecutionOptions`).
DEFAULT_EXECUTION = ExecutionOptions()


def check_execution(value: Any) -> ExecutionOptions:
    """``value`` if it is an :class:`ExecutionOptions`, else a one-line :class:`ModelError`."""
    if not isinstance(value, ExecutionOptions):
        raise ModelError(
            "execution must be an ExecutionOptions (e.g."
            f" ExecutionOptions(riccati_kernel='compiled')); got {type(value).__name__}"
        )
    return value
