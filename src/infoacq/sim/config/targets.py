"""The target sections: ``[target]`` / ``[[targets]]`` (each target type's keys declared on
its model class), ``[inputs]`` (the unknown-input schedule) and its random form.
"""

# ruff: noqa: RUF009  (key() returns a dataclasses.field, like field() itself)
from __future__ import annotations

import builtins
import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, cast

import numpy as np

from ..._validate import FloatArray, check_covariance
from ...errors import ConfigError
from ...models.registry import TARGETS
from ...models.target import TargetModel
from .schema import Key, key, model_errors
from .sections import (
    TypedSection,
    _common,
    _declared_key,
    _make_type_section,
    _matrix_form,
    _model_values,
    _section_of,
    _source_values,
)

__all__ = [
    "DEFAULT_TARGET",
    "InputsConfig",
    "RandomInputs",
    "TargetConfig",
    "target_section",
]


# --------------------------------------------------------------------------------------------
# [inputs]
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class RandomInputs:
    """``inputs.random``: random sharp accelerations at the scheduled steps.

    Each acceleration has a direction uniform on the circle and a magnitude uniform in
    ``magnitude``; with ``seed`` the schedule is the same in every run, without it each run
    draws its own from its input stream (the same for every policy).
    """

    magnitude: tuple[float, float] = key(
        kind="floats", length=2, doc="[low, high] of the magnitudes"
    )
    seed: int | None = key(
        None, kind="int", low=0, doc="seed of the schedule, the same in every run"
    )

    def validate(self, path: str) -> None:
        """``0 <= low <= high``."""
        lo, hi = self.magnitude
        if lo < 0 or hi < lo:
            raise ConfigError(
                f"{path}.magnitude: must be [low, high] with 0 <= low <= high; got"
                f" {list(self.magnitude)}"
            )


@dataclass(frozen=True, kw_only=True)
class InputsConfig:
    """``[inputs]``: the unknown-input schedule ``d_k`` (zero except at ``steps``).

    Steps at or beyond the study's number of steps are ignored (so that a shortened study
    keeps the same schedule).
    """

    steps: tuple[int, ...] = key((), kind="ints", low=0, doc="time steps of the manoeuvres")
    accelerations: tuple[tuple[float, float], ...] | None = key(
        None, kind="matrix", length=2, doc="one [a1, a2] per step"
    )
    random: RandomInputs | None = key(
        None,
        kind="table",
        section=RandomInputs,
        conflicts=("accelerations",),
        doc="random accelerations instead of given ones",
    )

    def validate(self, path: str) -> None:
        """Distinct steps, and one acceleration (given or random) per step."""
        if len(set(self.steps)) != len(self.steps):
            raise ConfigError(f"{path}.steps: steps must be distinct; remove the repeated step")
        if self.accelerations is not None and len(self.accelerations) != len(self.steps):
            raise ConfigError(
                f"{path}.accelerations: must have one [a1, a2] pair per step"
                f" ({len(self.steps)}); got {len(self.accelerations)}"
            )
        if self.steps and self.accelerations is None and self.random is None:
            raise ConfigError(
                f"{path}: steps are given but not what happens at them; add accelerations ="
                " [[a1, a2], ...] or random = {magnitude = [low, high]}"
            )

    def schedule(self, n_steps: int, rng: np.random.Generator | None = None) -> FloatArray:
        """The inputs ``d_0 … d_{T-1}`` as a ``(T, 2)`` array.

        Args:
            n_steps: ``T``.
            rng: the run's input stream; used only for a random schedule without a seed.
        """
        d = np.zeros((n_steps, 2))
        if self.accelerations is not None:
            for k, a in zip(self.steps, self.accelerations, strict=True):
                if k < n_steps:
                    d[k] = a
        elif self.random is not None:
            if self.random.seed is not None:
                rng = np.random.default_rng(self.random.seed)
            elif rng is None:
                raise ConfigError(
                    "inputs.random: a random schedule without a seed needs the run's stream;"
                    " pass rng or set inputs.random.seed"
                )
            lo, hi = self.random.magnitude
            n = len(self.steps)
            mag = rng.uniform(lo, hi, size=n)
            ang = rng.uniform(0.0, 2.0 * np.pi, size=n)
            acc = mag[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
            for k, a in zip(self.steps, acc, strict=True):
                if k < n_steps:
                    d[k] = a
        return d


# --------------------------------------------------------------------------------------------
# [[targets]] (and [target], the first)
# --------------------------------------------------------------------------------------------

#: The target type of a scenario that names none: the paper's constant-velocity target.
DEFAULT_TARGET = "constant_velocity"

#: The target type of a table that gives ``trajectory`` or ``trajectories`` and no ``type``.
RECORDED_TARGET = "recorded"

#: The keys every target type has, besides the model's (``tau`` first, ``type`` last).
_TARGET_TYPE_KEY = Key(
    "str", "target model type", choices=lambda: tuple(TARGETS), omit_default=True
)
_TAU_KEY = Key(
    "float",
    "time step τ (also the robot's), shared by every target (default: 1, or the first target's)",
    low=0.0,
    low_open=True,
    hint="the time step",
)
_NOISE_SEED_KEY = Key(
    "int",
    "seed of the target's process noise, the same in every run; none: each run draws its own",
    low=0,
)
_WEIGHT_KEY = Key(
    "float",
    "weight β of this target's log det in the planning cost (several targets)",
    low=0.0,
    low_open=True,
    hint="the target's weight",
    omit_default=True,
)
_INPUTS_KEY = Key(
    "table",
    "this target's unknown-input schedule (the first target's may also be [inputs]; default: none)",
    section=InputsConfig,
    omit_default=True,
)


def _state_keys(model: TargetModel) -> tuple[tuple[str, Any, Any], ...]:
    """The section fields whose shapes follow the model's state: ``y0``, ``Sigma0`` and
    ``estimate`` (the model built with its defaults gives the dimension and the names);
    ``y0`` is required unless the type declares ``y0_optional``."""
    n = model.n_y
    optional = type(model).y0_optional
    y0 = Key(
        "floats",
        f"true initial state [{', '.join(model.state_names)}]"
        + (" (default: the start of the type's own motion)" if optional else ""),
        length=n,
        nullable=optional,
    )
    sigma0 = Key(
        "one_of",
        f"prior covariance Σ₀: a scalar s (meaning s I) or a {n}×{n} matrix",
        expect=f"a number or a {n}x{n} matrix",
        forms=(
            ("number", Key("float", "s I", low=0.0, low_open=True, hint="a scalar s means s I")),
            ("array", _matrix_form("Σ₀", n)),
        ),
    )
    estimate = Key(
        "one_of",
        f'the filter\'s ŷ₀: "sampled" (from N(y0, Σ₀) per run), "truth" (y0) or a {n}-vector',
        expect=f"'sampled', 'truth' or an array of {n} numbers",
        forms=(
            ("string", Key("str", "mode", choices=("sampled", "truth"))),
            ("array", Key("floats", "ŷ₀", length=n)),
        ),
    )
    return (
        _common("y0", None if optional else dataclasses.MISSING, y0),
        _common("Sigma0", 1.0, sigma0),
        _common("estimate", "sampled", estimate),
    )


class TargetConfig(TypedSection):
    """One target (``[[targets]]``; ``[target]`` with ``[inputs]`` is the first): ``type`` (a
    name of :data:`~infoacq.models.registry.TARGETS`, default the constant-velocity target
    of Section VI), the keys the selected target class declares
    (:func:`~infoacq.models.config_key` fields), its unknown inputs and the filter's prior
    (``docs/guide/several-targets.md``); ``y0``, ``Sigma0`` and ``estimate`` have the
    model's state dimension.

    ``estimate = "sampled"`` draws ``ŷ₀ = y0 + chol(Σ₀) e`` (``e`` standard normal) per run,
    so the prior is consistent; ``noise_seed`` fixes the target's process noise (hence its
    true trajectory) for every run, which then differ by start, measurement noise and
    initial estimate. The targets share the time step: ``tau`` is given on the first
    (default 1) and may be left out, not changed, on the others. Each target's process
    noise, random inputs, measurement noise and initial estimate come from streams of its
    own, so adding a target leaves the others' draws unchanged.

    Each target type has its own frozen dataclass (made once per registered class by
    :func:`target_section`, a subclass of this one); ``TargetConfig(**keys)`` builds the
    one of ``keys["type"]`` (default :data:`DEFAULT_TARGET`). The model's own keys are
    attributes too (``config.q``).
    """

    tau: float | None
    y0: tuple[float, ...] | None
    Sigma0: float | tuple[tuple[float, ...], ...]
    estimate: str | tuple[float, ...]
    noise_seed: int | None
    weight: float
    inputs: InputsConfig

    section_name: ClassVar[str] = "target"
    default_type: ClassVar[str] = DEFAULT_TARGET
    type_key: ClassVar[Key] = _TARGET_TYPE_KEY
    registry: ClassVar[Mapping[str, builtins.type[Any]]] = TARGETS

    #: The dimension of the type's state (of its model built with its defaults).
    state_size: ClassVar[int]

    @classmethod
    def section(cls, name: str) -> builtins.type[TypedSection]:
        """:func:`target_section`."""
        return target_section(name)

    @classmethod
    def section_for(cls, data: Mapping[str, Any], path: str) -> builtins.type[TypedSection]:
        """The section of ``data``'s type; a table with ``trajectory`` or ``trajectories``
        and no ``type`` is a recorded track (``type = "recorded"``)."""
        if "type" not in data and ("trajectory" in data or "trajectories" in data):
            return cls.section(RECORDED_TARGET)
        return super().section_for(data, path)

    def validate(self, path: str) -> None:
        """``Σ₀`` given as a matrix is symmetric positive definite."""
        if not isinstance(self.Sigma0, float):
            n = self.state_size
            model_errors(path, lambda: check_covariance(f"{path}.Sigma0", self.Sigma0, n=n))

    def sigma0_matrix(self) -> FloatArray:
        """``Σ₀`` as an ``(n_y, n_y)`` array."""
        if isinstance(self.Sigma0, float):
            return self.Sigma0 * np.eye(self.state_size)
        return np.array(self.Sigma0, dtype=np.float64)

    def replace(self, **changes: Any) -> TargetConfig:
        """The section with ``changes`` (:func:`dataclasses.replace`)."""
        return cast(TargetConfig, dataclasses.replace(cast(Any, self), **changes))

    def parameters(self, tau: float) -> dict[str, Any]:
        """The model's constructor arguments: its keys in model units and ``tau``, the
        scenario's time step (``FROM_SCENARIO`` ``"tau"``)."""
        values = _model_values(self, self.model_keys)
        values.update(_source_values("target", self.model_class, self.model_sources, {"tau": tau}))
        return values

    def model(self, tau: float) -> TargetModel:
        """The target model with the scenario's time step ``tau``."""
        target: TargetModel = self.model_class(**self.parameters(tau))
        return target


#: Each target type's dataclass, by (name, registered class), made once.
_TARGET_SECTIONS: dict[tuple[str, type[Any]], type[TargetConfig]] = {}


def target_section(name: str) -> type[TargetConfig]:
    """The ``[target]`` / ``[[targets]]`` dataclass of target type ``name`` (made on first
    use).

    Raises:
        ModelError: if ``name`` is not a registered target type.
    """
    return _section_of("target", TARGETS, _TARGET_SECTIONS, _make_target_section, name)


def _make_target_section(name: str, model: type[Any]) -> type[TargetConfig]:
    """A frozen dataclass whose fields are ``tau``, ``model``'s declared keys, the state's
    keys (:func:`_state_keys`), ``noise_seed``, ``weight``, ``inputs`` and ``type``."""

    default = model()

    def layout(declared: list[dataclasses.Field[Any]]) -> list[tuple[str, Any, Any]]:
        return [
            _common("tau", None, _TAU_KEY),
            *map(_declared_key, declared),
            *_state_keys(default),
            _common("noise_seed", None, _NOISE_SEED_KEY),
            _common("weight", 1.0, _WEIGHT_KEY),
            (
                "inputs",
                Any,
                dataclasses.field(default_factory=InputsConfig, metadata={"key": _INPUTS_KEY}),
            ),
            _common("type", DEFAULT_TARGET, _TARGET_TYPE_KEY),
        ]

    section = _make_type_section(
        TargetConfig, name, model, f"``[target]`` of type {model.__name__}: ", layout
    )
    section.state_size = default.n_y
    return section
