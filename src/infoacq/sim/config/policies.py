"""The planning sections of a scenario file: ``[planner]``, ``[[policies]]`` and ``[study]``.

Method names, their options (types, ranges, defaults, former names) and filter names are
read from the planner and filter registries (``infoacq.planning.PLANNERS``,
``infoacq.estimation.FILTERS``), never listed here; the ``[planner]`` defaults of ε and δ
are RVI's signature defaults.
"""

from __future__ import annotations

import dataclasses
import re
import typing
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from ..._keys import Key
from ...budget import DEFAULT_MEMORY_GIB
from ...errors import ConfigError, ModelError
from ...estimation.registry import filter_names
from ...planning.registry import planner_names, planner_spec
from ...planning.search import DEFAULT_SEARCH_HORIZON
from .schema import join, key

__all__ = [
    "COSTS",
    "DEFAULT_POLICIES",
    "DEFAULT_SEARCH_PARTICLES",
    "MAX_MEMORY_GIB",
    "MAX_SEARCH_HORIZON",
    "MAX_TARGET_SAMPLES",
    "METHODS",
    "POLICY_NAME_MAX",
    "POLICY_NAME_RULE",
    "PRUNING_OPTIONS",
    "STEPS_TRACK",
    "Cost",
    "PlannerConfig",
    "PolicyConfig",
    "Scalar",
    "StudyConfig",
    "check_policy_name",
]

Scalar = bool | int | float | str
Cost = Literal["state", "state+input"]

COSTS: tuple[str, ...] = typing.get_args(Cost)
"""The planning costs: ``log det Σ_N`` of the state, or of the state and the input."""


class _PlannerNames(Sequence[str]):
    """The registered planner names, read from the registry at every use (a planner
    registered after import is seen)."""

    def __getitem__(self, index: Any) -> Any:
        return planner_names()[index]

    def __len__(self) -> int:
        return len(planner_names())

    def __repr__(self) -> str:
        return repr(planner_names())


class _PruningOptions(Mapping[str, tuple[str, ...]]):
    """Method -> the policy-level settings passed to it (a live view of the registry)."""

    def __getitem__(self, method: str) -> tuple[str, ...]:
        if method not in planner_names():
            raise KeyError(method)
        return planner_spec(method).pruning_options

    def __iter__(self) -> Iterator[str]:
        return iter(planner_names())

    def __len__(self) -> int:
        return len(planner_names())


#: Planner methods a policy may name: the keys of ``infoacq.planning.PLANNERS`` (live).
METHODS: Sequence[str] = _PlannerNames()

#: The ``[planner]`` / policy-level settings passed to each method as keyword options:
#: those of ``epsilon`` and ``delta`` the method declares
#: (:attr:`~infoacq.planning.PlannerSpec.pruning_options`; RVI's ε and δ). The anytime
#: planner's starting values are ``initial_epsilon`` and ``initial_delta`` in its options.
#: A live view of the planner registry.
PRUNING_OPTIONS: Mapping[str, tuple[str, ...]] = _PruningOptions()

_RVI = planner_spec("rvi")

#: The most target trajectories a policy may sample per plan (``samples``, ``search_particles``).
MAX_TARGET_SAMPLES = 4096
#: The longest re-acquisition look-ahead (the search is exhaustive: ``m_r ** horizon`` paths).
MAX_SEARCH_HORIZON = 6
#: The largest memory budget a scenario may set (GiB): 1 TiB.
MAX_MEMORY_GIB = 1024.0
#: Target trajectories the re-acquisition search samples by default.
DEFAULT_SEARCH_PARTICLES = 64

POLICY_NAME_MAX = 64
_POLICY_NAME = re.compile(r"[A-Za-z0-9_+-][A-Za-z0-9._+-]*")
POLICY_NAME_RULE = f"1 to {POLICY_NAME_MAX} letters, digits and - _ . + (not starting with a dot)"
"""Policy names become file and variable names downstream (result keys, table columns,
plot labels), so they are restricted to characters that are safe in all of them."""


def _suggest_name(name: str) -> str:
    """A valid spelling of ``name``: other characters become ``-`` (runs of them one),
    leading dots and dashes are dropped, and the result is cut to the maximum length."""
    fixed = re.sub(r"[^A-Za-z0-9._+-]+", "-", name.strip()).lstrip(".-")
    return fixed[:POLICY_NAME_MAX].rstrip("-") or "policy"


def check_policy_name(name: str, where: str) -> str:
    """``name`` if it follows :data:`POLICY_NAME_RULE`.

    Raises:
        ConfigError: naming ``where`` and suggesting a valid spelling.
    """
    if len(name) <= POLICY_NAME_MAX and _POLICY_NAME.fullmatch(name):
        return name
    raise ConfigError(
        f"{where}: {name[:POLICY_NAME_MAX]!r} is not a valid policy name (names are"
        f" {POLICY_NAME_RULE}); call it e.g. {_suggest_name(name)!r}"
    )


# --------------------------------------------------------------------------------------------
# [planner], [[policies]], [study]
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class PlannerConfig:
    """``[planner]``: defaults of every policy (paper: ``N = 5``, ``ε = 0.1``, ``δ = 1``).

    Planner-specific keyword options (e.g. a node budget) are set per policy, in its
    ``options`` table, since the methods take different options.
    """

    horizon: int = key(5, kind="int", low=1, doc="planning horizon N")
    epsilon: float = key(
        _RVI.default("epsilon"),
        kind="float",
        low=0.0,
        allow_inf=_RVI.option("epsilon").allow_inf,
        hint="the redundancy tolerance",
        doc="redundancy tolerance ε (planners that take epsilon)",
    )
    delta: float = key(
        _RVI.default("delta"),
        kind="float",
        low=0.0,
        allow_inf=_RVI.option("delta").allow_inf,
        hint="the crossing distance",
        doc="crossing distance δ (planners that take delta)",
    )
    cost: str = key(
        "state",
        kind="str",
        choices=COSTS,
        doc="log det of the state's covariance, or of the state's and the input's",
    )
    certify: bool = key(
        True,
        kind="bool",
        omit_default=True,
        doc="attach the optimality certificate (a lower bound on the optimal cost) to every"
        " plan; false records lower_bound as NaN",
    )
    memory: float = key(
        DEFAULT_MEMORY_GIB,
        kind="float",
        low=0.0,
        low_open=True,
        high=MAX_MEMORY_GIB,
        omit_default=True,
        hint="the memory budget in GiB",
        doc="memory budget in GiB of one plan (search layers, target samples, certificate,"
        " re-acquisition search) and of loading a map; a step estimated above it is refused"
        " before it allocates (anytime planners keep their best plan so far)",
    )


@dataclass(frozen=True, kw_only=True)
class PolicyConfig:
    """One ``[[policies]]`` entry; a ``None`` setting inherits from ``[planner]``.

    ``options`` are keyword options of the method's planner, checked on load against its
    declared options (``infoacq.planning.PLANNERS``) and stored under their current names as
    sorted ``(key, value)`` pairs.
    """

    name: str = key(kind="str", doc=f"the policy's name in results: {POLICY_NAME_RULE}")
    method: str = key(kind="str", choices=planner_names, doc="planner method")
    filter: str = key(
        "uif",
        kind="str",
        choices=filter_names,
        doc="the filter whose estimate is reported and whose covariance is the planning cost",
    )
    predictor: str | None = key(
        None,
        kind="str",
        choices=filter_names,
        doc="the filter whose belief mean places the target along the horizon (default: the"
        " policy's filter)",
    )
    samples: int = key(
        1,
        kind="int",
        low=1,
        high=MAX_TARGET_SAMPLES,
        omit_default=True,
        doc="target trajectories drawn from the predictor's belief at every plan; the cost is"
        " the mean over them of log det Σ_N (1: the predictor's mean path, the paper's planner)",
    )
    reacquire: bool = key(
        False,
        kind="bool",
        omit_default=True,
        doc="after a missed detection, plan to maximise the probability of detecting the target"
        " again (the predictor's belief) until it is detected, then track again",
    )
    search_horizon: int = key(
        DEFAULT_SEARCH_HORIZON,
        kind="int",
        low=1,
        high=MAX_SEARCH_HORIZON,
        omit_default=True,
        doc="look-ahead of the re-acquisition search (steps)",
    )
    search_particles: int = key(
        DEFAULT_SEARCH_PARTICLES,
        kind="int",
        low=1,
        high=MAX_TARGET_SAMPLES,
        omit_default=True,
        doc="target trajectories drawn from the predictor's belief for the re-acquisition search",
    )
    allow_unstable: bool = key(
        False,
        kind="bool",
        omit_default=True,
        doc="run the policy even where its filter's error cannot converge with the sensor (the"
        " unknown-input filter with as many measurements as unknown inputs, e.g. a"
        " range-bearing sensor): a warning instead of the refusal",
    )
    replan_every: int = key(
        1,
        kind="int",
        low=1,
        omit_default=True,
        doc="controls of each plan applied before planning again (1: plan at every step, the"
        " paper's receding horizon; at most the horizon)",
    )
    horizon: int | None = key(None, kind="int", low=1, doc="overrides planner.horizon")
    epsilon: float | None = key(
        None,
        kind="float",
        low=0.0,
        allow_inf=_RVI.option("epsilon").allow_inf,
        doc="overrides planner.epsilon",
    )
    delta: float | None = key(
        None,
        kind="float",
        low=0.0,
        allow_inf=_RVI.option("delta").allow_inf,
        doc="overrides planner.delta",
    )
    cost: str | None = key(None, kind="str", choices=COSTS, doc="overrides planner.cost")
    certify: bool | None = key(None, kind="bool", doc="overrides planner.certify")
    options: tuple[tuple[str, Scalar], ...] = key(
        (), kind="options", omit_default=True, doc="the planner's keyword options"
    )

    def __str__(self) -> str:
        return self.name

    def validate(self, path: str) -> PolicyConfig:
        """A name, settings the method takes, and valid planner options."""
        check_policy_name(self.name, f"{path}.name")
        spec = planner_spec(self.method)
        for name in ("epsilon", "delta"):
            if getattr(self, name) is not None and name not in PRUNING_OPTIONS[self.method]:
                renamed = [o.name for o in spec.options if name in o.aliases]
                where = (
                    f"its options table as {renamed[0]}"
                    if renamed
                    else "policies of " + ", ".join(m for m in METHODS if PRUNING_OPTIONS[m])
                )
                raise ConfigError(
                    f"{path}.{name}: method {self.method!r} takes no {name} here; remove it"
                    f" (it belongs to {where})"
                )
        return dataclasses.replace(self, options=_check_options(self.method, self.options, path))


def _check_options(
    method: str, options: tuple[tuple[str, Scalar], ...], path: str
) -> tuple[tuple[str, Scalar], ...]:
    """``options`` validated by the planner's declared options, under their current names.

    A former name (alias) is accepted with a :class:`DeprecationWarning`.
    """
    spec = planner_spec(method)
    taken = [o.name for o in spec.configurable_options if o.name not in PRUNING_OPTIONS[method]]
    out: dict[str, Scalar] = {}
    for name, value in options:
        where = join(f"{path}.options", name)
        try:
            opt = spec.option(name)
        except ModelError:
            opt = None
        if opt is None or opt.name in PRUNING_OPTIONS[method] or not opt.configurable:
            raise ConfigError(
                f"{where}: planner {method!r} does not take this option; its options are"
                f" {', '.join(taken) or 'none'}"
            )
        if name != opt.name:
            warnings.warn(
                f"{where}: option {name!r} of planner {method!r} is deprecated; call it"
                f" {opt.name!r}",
                DeprecationWarning,
                stacklevel=2,
            )
            if opt.name in dict(options):
                raise ConfigError(f"{where}: give {opt.name} or its old name {name}, not both")
        try:
            out[opt.name] = opt.check(value, where)
        except ModelError as exc:
            raise ConfigError(str(exc)) from None
    return tuple(sorted(out.items()))


#: ``study.steps = "track"``: run to the end of the recorded tracks.
STEPS_TRACK = "track"


@dataclass(frozen=True, kw_only=True)
class StudyConfig:
    """``[study]``: ``runs`` Monte-Carlo runs of ``steps`` time steps, master ``seed``.

    A run's randomness is ``numpy.random.SeedSequence([seed, run_index])``.
    """

    runs: int = key(150, kind="int", low=1, doc="Monte-Carlo runs")
    #: A file may write ``steps = "track"``: the loader resolves it to the steps the
    #: recorded tracks cover, so a loaded scenario's ``steps`` is an int.
    steps: int = key(
        51,
        kind="one_of",
        doc='time steps per run, or "track": as many as the recorded tracks cover',
        expect='a positive integer or "track"',
        forms=(
            ("number", Key("int", "steps", low=1)),
            ("string", Key("str", "to the end of the tracks", choices=(STEPS_TRACK,))),
        ),
    )
    seed: int = key(0, kind="int", low=0, doc="master seed")


DEFAULT_POLICIES: tuple[PolicyConfig, ...] = (
    PolicyConfig(name="greedy", method="greedy", filter="uif"),
    PolicyConfig(name="rvi", method="rvi", filter="uif"),
    PolicyConfig(name="rvi-kalman", method="rvi", filter="kalman"),
)
