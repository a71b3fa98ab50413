"""Declared planner options: what a planner takes, of which type, in which range, and why.

A planner module declares one :class:`PlannerSpec` next to its function. The option
defaults are read from the function's signature (declared once); the spec adds each option's
type, range and meaning as a :class:`~infoacq._keys.Key` (``Key("float", "...", name="tol",
low=0.0)``, the declaration type every configurable component uses), which the scenario
schema, the CLI and :func:`~.registry.plan` use to validate options before anything runs.
A renamed option keeps its old name as an alias that still works and warns
(:class:`DeprecationWarning`). A function's ``execution`` keyword, if it has one, is not an
option: it receives the search's :class:`~.execution.ExecutionOptions`.
"""

from __future__ import annotations

import inspect
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .._keys import Key
from ..errors import ModelError
from .cost import DEFAULT_COST, PlanCost
from .execution import DEFAULT_EXECUTION, ExecutionOptions
from .execution import check_execution as _check_execution

__all__ = [
    "EXECUTION_KEYWORD",
    "MERGE_OPTION",
    "PRUNING_SETTINGS",
    "TOL_OPTION",
    "Key",
    "OptionSpec",
    "PlannerSpec",
]

#: The keyword through which a planner function receives the search's execution options.
EXECUTION_KEYWORD = "execution"

#: The policy-level settings a pruning planner may take as options (RVI's ε and δ).
PRUNING_SETTINGS = ("epsilon", "delta")

#: Kinds a planner option may declare; ``"callable"`` options are for library use only.
_OPTION_KINDS = ("float", "int", "bool", "callable")


def OptionSpec(name: str, kind: str, doc: str, **spec: Any) -> Key:
    """Deprecated: ``Key(kind, doc, name=name, ...)``, the one declaration type.

    Kept so that planners declared with the former ``OptionSpec(name, kind, doc, ...)`` still
    work; it warns (:class:`DeprecationWarning`) and returns the :class:`~infoacq._keys.Key`.
    """
    warnings.warn(
        "OptionSpec(name, kind, doc, ...) is deprecated; declare planner options with"
        " infoacq.planning.Key(kind, doc, name=name, ...)",
        DeprecationWarning,
        stacklevel=2,
    )
    return Key(kind, doc, name=name, **spec)


@dataclass(frozen=True)
class PlannerSpec:
    """A planner: its name, its function, its declared options and its capabilities.

    Attributes:
        name: the method name used by :func:`~.registry.plan` and scenario files.
        function: ``function(problem, **options) -> Plan``, optionally with a keyword
            ``execution`` (:data:`EXECUTION_KEYWORD`) that receives the
            :class:`~.execution.ExecutionOptions` (:meth:`run`).
        summary: one line saying what the planner does.
        options: the declared options (:class:`~infoacq._keys.Key` with a ``name`` and kind
            ``"float"``, ``"int"``, ``"bool"`` or ``"callable"``); every keyword of
            ``function`` after ``problem`` but ``execution`` must be declared, and nothing
            else.
        cost: its rough cost of one plan (:class:`~.cost.PlanCost`), which the study-time
            estimate reads; default :data:`~.cost.DEFAULT_COST` (costed like anytime RVI).
        decomposes_team: it searches one robot at a time (a team's plan from per-robot
            searches), so a team's joint control count does not limit it.
        prunes: it prunes the joint search tree by ε-redundancy and δ-crossing
            (Definitions 1 and 2), so ``infoacq verify`` checks a policy of it by default.
    """

    name: str
    function: Callable[..., Any]
    summary: str
    options: tuple[Key, ...] = ()
    cost: PlanCost = DEFAULT_COST
    decomposes_team: bool = False
    prunes: bool = False
    _defaults: dict[str, Any] = field(init=False, repr=False, compare=False, default_factory=dict)
    _takes_execution: bool = field(init=False, repr=False, compare=False, default=False)

    def __post_init__(self) -> None:
        for o in self.options:
            if not o.name or o.kind not in _OPTION_KINDS:
                raise ValueError(
                    f"planner {self.name!r}: an option must be a Key with a name and a kind"
                    f" of {_OPTION_KINDS}; got {o!r}"
                )
        params = list(inspect.signature(self.function).parameters.values())[1:]
        takes_execution = any(p.name == EXECUTION_KEYWORD for p in params)
        object.__setattr__(self, "_takes_execution", takes_execution)
        params = [p for p in params if p.name != EXECUTION_KEYWORD]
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

    def check_execution(self, execution: Any) -> ExecutionOptions:
        """``execution`` if it is an :class:`~.execution.ExecutionOptions` this planner
        takes (any, if its function has the ``execution`` keyword; else the defaults).

        Raises:
            ModelError: one line, otherwise.
        """
        execution = _check_execution(execution)
        if not self._takes_execution and execution != DEFAULT_EXECUTION:
            raise ModelError(
                f"planner {self.name!r} does not take execution options (its function has no"
                f" {EXECUTION_KEYWORD!r} keyword); plan it with the default ExecutionOptions()"
            )
        return execution

    def run(
        self,
        problem: Any,
        options: Mapping[str, Any],
        execution: ExecutionOptions = DEFAULT_EXECUTION,
    ) -> Any:
        """``function(problem, **options)``, with ``execution`` for a function that takes it
        (both checked before: :meth:`check`, :meth:`check_execution`)."""
        if self._takes_execution:
            return self.function(problem, **options, execution=execution)
        return self.function(problem, **options)

    def option(self, name: str) -> Key:
        """The declared option ``name`` (or the option it is an alias of)."""
        for o in self.options:
            if o.name == name or name in o.aliases:
                return o
        raise ModelError(self._unknown(name))

    def default(self, name: str) -> Any:
        """The default of option ``name`` (from the function's signature)."""
        return self._defaults[self.option(name).name]

    @property
    def pruning_options(self) -> tuple[str, ...]:
        """The settings of :data:`PRUNING_SETTINGS` it declares as options (under those
        names, not as aliases): a policy's ``epsilon`` and ``delta`` are passed to it."""
        names = {o.name for o in self.options}
        return tuple(k for k in PRUNING_SETTINGS if k in names)

    @property
    def configurable_options(self) -> tuple[Key, ...]:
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
MERGE_OPTION = Key("bool", "merge identical successors (never changes the result)", name="merge")
#: The ``tol`` option of every search that runs the exact redundancy test.
TOL_OPTION = Key("float", "relative tolerance of the redundancy test", name="tol", low=0.0)
