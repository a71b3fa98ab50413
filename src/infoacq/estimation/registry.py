"""The filter registry: the one list of filter names and what each filter declares.

A filter is a :class:`~.base.SequentialFilter` class (validated ``step``, fast ``update``,
``run``) whose ``map_type`` is its covariance map (a :class:`~.base.CovarianceMap`: what
planners propagate). The map class declares ``estimates_input``, ``certifiable``,
``needs_observable_input`` and ``fused_successors`` once; :class:`FilterSpec` reads them
from there. Each filter's module gives its entry, ``SPEC`` (:mod:`~.uif`, :mod:`~.kalman`,
:mod:`~.imm`). The scenario schema, planning problems and episodes look filters up here by
name. Adding a filter is one new module plus one entry in :data:`FILTERS`
(``docs/guide/extending.md``).
"""

from __future__ import annotations

from .._registry import Registry
from ..errors import ModelError
from . import imm, kalman, uif
from .base import CovarianceMap, FilterSpec

__all__ = ["FILTERS", "FilterSpec", "filter_names", "filter_spec", "register_filter"]


#: The filters by name: the only list of them.
FILTERS: Registry[FilterSpec] = Registry(
    "filter", ((spec.name, spec) for spec in (uif.SPEC, kalman.SPEC, imm.SPEC))
)


def register_filter(spec: FilterSpec, *, replace: bool = False) -> FilterSpec:
    """Add a filter to :data:`FILTERS` (for filters defined outside infoacq).

    Raises:
        ModelError: if the name is taken and ``replace`` is false, or the filter class's
            ``map_type`` is not a :class:`~.base.CovarianceMap` whose declarations are
            booleans.
    """
    if not isinstance(spec, FilterSpec):
        raise ModelError(f"register_filter needs a FilterSpec; got {type(spec).__name__}")
    map_type = getattr(spec.filter_type, "map_type", None)
    if not (isinstance(map_type, type) and issubclass(map_type, CovarianceMap)):
        raise ModelError(
            f"filter {spec.name!r}: its class must set map_type to a subclass of"
            " infoacq.estimation.CovarianceMap (which declares estimates_input, certifiable,"
            f" needs_observable_input and fused_successors); got {map_type!r}"
        )
    declared = ("estimates_input", "certifiable", "needs_observable_input", "fused_successors")
    if not all(isinstance(getattr(map_type, a), bool) for a in declared):
        raise ModelError(
            f"filter {spec.name!r}: its map {map_type.__name__} must declare"
            f" {', '.join(declared)} as booleans"
        )
    return FILTERS.register(spec, replace=replace)


def filter_names() -> tuple[str, ...]:
    """The registered filter names, in registry order."""
    return FILTERS.names()


def filter_spec(name: str) -> FilterSpec:
    """The filter called ``name``, or a :class:`ModelError` naming the choices."""
    return FILTERS.lookup(name)
