"""Declared planner options: what a planner takes, of which type, in which range, and why.

A planner module declares one :class:`PlannerSpec` next to its function. The option
defaults are read from the function's signature (declared once); the spec adds each option's
type, range and meaning, which the scenario schema, the CLI and :func:`~.registry.plan` use
to validate options before anything runs. A renamed option keeps its old name as an alias
that still works and warns (:class:`DeprecationWarning`).
"""

from __future__ import annotations

import inspect
import math
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .._validate import interval_text, outside_interval
from ..errors import ModelError

__all__ = ["MERGE_OPTION", "TOL_OPTION", "OptionSpec", "PlannerSpec"]

#: Types an option may declare; ``"callable"`` options are for library use only (not config).
_KINDS = ("float", "int", "bool", "callable")


@dataclass(frozen=True)
class OptionSpec:
    """One keyword option of a planner.

    Attributes:
        name: the keyword.
        kind: ``"float"``, ``"int"``, ``"bool"`` or ``"callable"``.
        doc: what the option means (one line).
        low: smallest allowed value (numbers), or ``None``.
        low_open: whether ``low`` itself is excluded.
        high: largest allowed value, or ``None``.
        high_open: whether ``high`` itself is excluded.
        allow_inf: whether ``+inf`` is allowed (floats; e.g. ``δ = inf``).
        nullable: whether ``None`` is allowed (e.g. "no budget"); a scenario file cannot
            write ``None`` (TOML has no null), it leaves the key out for the default.
        aliases: former names, still accepted with a :class:`DeprecationWarning`.
    """

    name: str
    kind: str
    doc: str
    low: float | None = None
    low_open: bool = False
    high: float | None = None
    high_open: bool = False
    allow_inf: bool = False
    nullable: bool = False
    aliases: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise ValueError(f"OptionSpec.kind must be one of {_KINDS}; got {self.kind!r}")

    @property
    def configurable(self) -> bool:
        """Whether a scenario file may set the option (callables may not)."""
        return self.kind != "callable"

    def range_text(self) -> str:
        """The allowed range in words, e.g. ``">= 0"`` or ``"> 0 and < 1"``."""
        return interval_text(self.low, self.low_open, self.high, self.high_open)

    def check(self, value: Any, where: str) -> Any:
        """``value`` if it is valid for this option, else a one-line :class:`ModelError`.

        Args:
            value: the value given.
            where: how to name the option in the message (e.g. ``"rvi option tol"``).
        """
        if value is None:
            if self.nullable:
                return None
            raise ModelError(f"{where}: must be a {self._type_word()}; got None")
        if self.kind == "callable":
            if not callable(value):
                raise ModelError(f"{where}: must be callable; got {type(value).__name__}")
            return value
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise ModelError(f"{where}: must be a boolean (true or false); got {value!r}")
            return value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ModelError(f"{where}: must be {self._type_word()}; got {value!r}")
        if self.kind == "int":
            if not isinstance(value, int):
                raise ModelError(f"{where}: must be an integer; got {value!r}")
            out: float = int(value)
        else:
            out = float(value)
            if math.isnan(out) or (math.isinf(out) and not (self.allow_inf and out > 0)):
                raise ModelError(f"{where}: must be a finite number; got {value!r}")
        if outside_interval(out, self.low, self.low_open, self.high, self.high_open):
            raise ModelError(f"{where}: must be {self.range_text()}; got {value!r} ({self.doc})")
        return out

    def _type_word(self) -> str:
        word = {"float": "a number", "int": "an integer", "bool": "a boolean"}.get(
            self.kind, "a callable"
        )
        return f"{word} or None" if self.nullable else word


@dataclass(frozen=True)
class PlannerSpec:
    """A planner: its name, its function and its declared options.

    Attributes:
        name: the method name used by :func:`~.registry.plan` and scenario files.
        function: ``function(problem, **options) -> Plan``.
        summary: one line saying what the planner does.
        options: the declared options; every keyword of ``function`` after ``problem`` must
            be declared, and nothing else.
    """

    name: str
    function: Callable[..., Any]
    summary: str
    options: tuple[OptionSpec, ...] = ()
    _defaults: dict[str, Any] = field(init=False, repr=False, compare=False, default_factory=dict)

    def __post_init__(self) -> None:
        params = list(inspect.signature(self.function).parameters.values())[1:]
        declared = {o.name for o in self.options}
        taken = {p.name for p in params}
        if declared != taken:
            raise ValueError(
                f"planner {self.name!r}: declared options {sorted(declared)} differ from the"
                f" function's keywords {sorted(taken)}"
            )
        self._defaults.update(
            {p.name: p.default for p in params if p.default is not inspect.Parameter.empty}
        )

    def option(self, name: str) -> OptionSpec:
        """The declared option ``name`` (or the option it is an alias of)."""
        for o in self.options:
            if o.name == name or name in o.aliases:
                return o
        raise ModelError(self._unknown(name))

    def default(self, name: str) -> Any:
        """The default of option ``name`` (from the function's signature)."""
        return self._defaults[self.option(name).name]

    @property
    def configurable_options(self) -> tuple[OptionSpec, ...]:
        """The options a scenario file may set."""
        return tuple(o for o in self.options if o.configurable)

    def _unknown(self, name: str) -> str:
        names = ", ".join(o.name for o in self.options) or "none"
        return f"planner {self.name!r} does not take option {name!r}; its options are {names}"

    def check(self, options: Mapping[str, Any]) -> dict[str, Any]:
        """Validated options with aliases replaced by their current names.

        Raises:
            ModelError: one line naming the first unknown or invalid option.
        """
        out: dict[str, Any] = {}
        for key, value in options.items():
            spec = self.option(key)
            if key != spec.name:
                warnings.warn(
                    f"planner {self.name!r} option {key!r} is deprecated; call it {spec.name!r}",
                    DeprecationWarning,
                    stacklevel=3,
                )
                if spec.name in options:
                    raise ModelError(
                        f"planner {self.name!r}: give {spec.name!r} or its old name {key!r},"
                        " not both"
                    )
            out[spec.name] = spec.check(value, f"{self.name} option {spec.name}")
        return out


#: The ``merge`` option of every search that merges identical successors.
MERGE_OPTION = OptionSpec("merge", "bool", "merge identical successors (never changes the result)")
#: The ``tol`` option of every search that runs the exact redundancy test.
TOL_OPTION = OptionSpec("tol", "float", "relative tolerance of the redundancy test", low=0.0)
