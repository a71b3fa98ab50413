"""infoacq: active information acquisition under arbitrary unknown disturbances.

Implements Wakulicz, Kong & Sukkarieh, "Active Information Acquisition under Arbitrary
Unknown Disturbances" (ICRA 2021): the unknown-input filter and its covariance maps, the
planning problem, Reduced Value Iteration with exact ε-algebraic-redundancy pruning, and
baselines.
"""

from ._version import __version__
from .errors import (
    ConfigError,
    InfoacqError,
    MemoryBudgetError,
    ModelError,
    PlanningError,
    UnobservableInputError,
)

__all__ = [
    "ConfigError",
    "InfoacqError",
    "MemoryBudgetError",
    "ModelError",
    "PlanningError",
    "UnobservableInputError",
    "__version__",
]
