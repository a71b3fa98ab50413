"""The filters' sections: ``[filters.NAME]``, the parameters of a filter of
:data:`~infoacq.estimation.FILTERS`.

A filter declares its scenario keys on its own dataclass fields with
:func:`~infoacq.models._config.config_key` (default, kind, range and meaning, once, as the
sensors, robots and targets do); :func:`filter_section` makes each filter's section dataclass
from them on first use, with the machinery of :mod:`.sections`. A filter with no declared
keys has an empty section, refusing every key. Cross-checks that a key cannot declare (the
IMM's rows summing to 1) are the filter class's ``check_parameters(parameters, where)``,
called once when the section is read.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

from ...estimation.registry import FILTERS, FilterSpec
from ...models._config import to_model_units
from .schema import model_errors
from .sections import _declared_key, _make_type_section, _section_of

__all__ = ["FilterConfig", "filter_parameters", "filter_section"]


class FilterConfig:
    """``[filters.NAME]``: the keys filter ``NAME``'s class declares with
    :func:`~infoacq.models._config.config_key` (``[filters.imm]``: the IMM filter's
    ``transition`` and ``manoeuvre_variance``).

    Each filter has its own frozen dataclass, a subclass made once by
    :func:`filter_section`; the scenario's ``filters`` key holds them by name. The values
    are in the file's form (tuples of rows for matrices) and :meth:`parameters` gives them
    to the filter (``FilterSpec.make_filter``) and its map in the filter's units.
    """

    #: The filter's name in :data:`~infoacq.estimation.FILTERS` and its class (set on each
    #: filter's dataclass).
    type_name: ClassVar[str]
    model_class: ClassVar[type[Any]]
    #: ``(name, kind, file unit)`` of the filter's keys, in its field order.
    model_keys: ClassVar[tuple[tuple[str, str, str | None], ...]]

    @classmethod
    def section(cls, name: str) -> type[FilterConfig]:
        """:func:`filter_section` (the schema's hook of a ``"named_tables"`` key)."""
        return filter_section(name)

    def validate(self, path: str) -> None:
        """The filter class's own cross-checks of its parameters (``check_parameters``), if
        it has any."""
        check = getattr(self.model_class, "check_parameters", None)
        if check is not None:
            model_errors(path, lambda: check(self.parameters(), path))

    def parameters(self) -> dict[str, Any]:
        """The filter's keyword parameters: every declared key, in the filter's units."""
        return {
            name: to_model_units(getattr(self, name), unit) for name, _, unit in self.model_keys
        }

    def __reduce__(self) -> tuple[Any, ...]:
        # Each filter's dataclass is made at run time: pickle by filter name and key values.
        values = tuple((name, getattr(self, name)) for name, _, _ in self.model_keys)
        return (_rebuild_filter_section, (self.type_name, values))


def _rebuild_filter_section(name: str, values: tuple[tuple[str, Any], ...]) -> FilterConfig:
    return filter_section(name)(**dict(values))


#: Each filter's dataclass, by (name, registered spec), made once.
_FILTER_SECTIONS: dict[tuple[str, Any], type[FilterConfig]] = {}


def filter_section(name: str) -> type[FilterConfig]:
    """The ``[filters.NAME]`` dataclass of filter ``name`` (made on first use).

    Raises:
        ModelError: if ``name`` is not a registered filter (naming the filters).
    """
    return _section_of("filter", FILTERS, _FILTER_SECTIONS, _make_filter_section, name)


def _make_filter_section(name: str, spec: FilterSpec) -> type[FilterConfig]:
    """A frozen dataclass whose fields are the keys the filter's class declares."""
    model = spec.filter_type
    title = f"``[filters.{name}]``, the parameters of {model.__name__}: "
    return _make_type_section(FilterConfig, name, model, title, lambda d: [*map(_declared_key, d)])


def filter_parameters(
    tables: tuple[tuple[str, FilterConfig], ...] | Mapping[str, FilterConfig], name: str
) -> dict[str, Any]:
    """The keyword parameters of filter ``name`` (``FilterSpec.make_filter``) from a
    scenario's ``filters`` tables: its table's values, or its keys' defaults without one."""
    given = dict(tables)
    section = given[name] if name in given else filter_section(name)()
    return section.parameters()
