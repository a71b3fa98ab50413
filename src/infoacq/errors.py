"""The exception family of infoacq.

Every error that a user can cause is an :class:`InfoacqError` (catch that to catch them
all) whose one-line message names the offending object, what is wrong with it and how to fix
it:

* :class:`ModelError` (also a ``ValueError``): an invalid model, matrix or argument (bad
  shapes, non-finite values, covariances that are not positive definite, a sensor that
  cannot see the unknown input);
* :class:`ConfigError`, a :class:`ModelError`: an invalid scenario configuration;
* :class:`UnobservableInputError`, a :class:`ModelError`: ``rank(C G) < n_d``, so the
  unknown-input filter cannot see the input (callers that can add measurements catch it);
* :class:`PlanningError` (a ``RuntimeError``, *not* a :class:`ModelError`): a valid planning
  request that cannot be carried out (e.g. it exceeds its node budget, or the conic solver
  of the redundancy test fails);
* :class:`MemoryBudgetError`, a :class:`PlanningError`: a step would allocate more than the
  memory budget (``[planner] memory``, :mod:`infoacq.budget`); raised before allocating.
"""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "InfoacqError",
    "MemoryBudgetError",
    "ModelError",
    "PlanningError",
    "UnobservableInputError",
]


class InfoacqError(Exception):
    """Base class of every exception raised on purpose by infoacq."""


class ModelError(InfoacqError, ValueError):
    """A model, matrix or argument is invalid (shape, value, rank, definiteness)."""


class ConfigError(ModelError):
    """A scenario configuration is invalid (unknown key, wrong type, impossible value)."""


class UnobservableInputError(ModelError):
    """The sensor cannot see the unknown input: ``rank(C G) < n_d`` (no unbiased
    unknown-input filter exists)."""


class PlanningError(InfoacqError, RuntimeError):
    """A planning request cannot be carried out (e.g. it exceeds its node budget)."""


class MemoryBudgetError(PlanningError):
    """A step would allocate more than the memory budget (checked before allocating; the
    message names the budget's key and the largest value that fits)."""
