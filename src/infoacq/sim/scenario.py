"""Scenario configuration: a TOML schema, its validation, and builders of the model objects.

A scenario describes one experiment of the kind of the paper's Section VI ("Illustrative
Simulations"): a constant-velocity target pushed by process noise and unknown inputs, a
speed-heading robot carrying a range-limited sensor, clouds that slow the robot and raise the
measurement noise, the planner settings, the policies to compare and the Monte-Carlo study.

Sections of the TOML file (every key except ``target.y0`` has a default)::

    name, description                  top-level strings
    [target]   tau, q, y0, Sigma0, estimate, noise_seed
    [inputs]   steps, accelerations | random = {magnitude, seed}
    [robot]    speeds, headings (degrees), slowdown, metric, start
    [sensor]   r0, r_slope, cloud_factor, max_range, out_of_range_variance,
               report_out_of_range, miss ("predict" | "measure"), observation (C)
    [[clouds]] lower, upper (rectangle) | center, radius (disc)
    [planner]  horizon, epsilon, delta, cost
    [[policies]] name, method, filter, and optional horizon, epsilon, delta, cost, options
    [study]    runs, steps, seed

Validation happens once, on load: unknown keys, wrong types and impossible values raise
:class:`~infoacq.errors.ConfigError` with a one-line message that starts with the key path
(``sensor.max_rnage: unknown key (did you mean max_range?)``) and says how to fix it.
"""

from __future__ import annotations

import difflib
import json
import math
import re
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, cast

import numpy as np

from .._validate import FloatArray
from ..errors import ConfigError, ModelError
from ..models.robot import SpeedHeadingRobot
from ..models.sensor import RangeSensor
from ..models.target import LinearTarget, constant_velocity_target
from ..models.world import Disc, Rectangle, Region, Regions
from ..planning.registry import planner_names, planner_options, planner_spec

if TYPE_CHECKING:
    from ..planning import PlanningProblem

__all__ = [
    "METHODS",
    "CloudConfig",
    "InputsConfig",
    "PlannerConfig",
    "PolicyConfig",
    "RandomInputs",
    "ResolvedPolicy",
    "RobotConfig",
    "Scenario",
    "SensorConfig",
    "StartAround",
    "StudyConfig",
    "TargetConfig",
    "builtin_scenario",
    "builtin_scenario_names",
    "dump_toml",
    "load_scenario",
    "resolve_scenario",
    "scenario_from_dict",
    "with_overrides",
]

Cost = Literal["state", "state+input"]

METHODS: tuple[str, ...] = planner_names()
"""Planner methods a policy may name (the keys of ``infoacq.planning.PLANNERS``)."""
FILTERS: tuple[str, ...] = ("uif", "kalman")
COSTS: tuple[str, ...] = ("state", "state+input")
METRICS: tuple[str, ...] = ("position", "full")
#: The ``[planner]`` / policy settings passed to each method as keyword options. Only RVI
#: takes ``epsilon`` and ``delta`` (the paper's ε, δ); the anytime planner's ``epsilon`` and
#: ``delta`` are its *starting* coarse values, so they are set in its ``options`` table.
PRUNING_OPTIONS: dict[str, tuple[str, ...]] = {
    name: tuple(k for k in ("epsilon", "delta") if k in planner_options(name))
    for name in METHODS
}

_TARGET_KEYS = ("tau", "q", "y0", "Sigma0", "estimate", "noise_seed")
_INPUT_KEYS = ("steps", "accelerations", "random")
_RANDOM_KEYS = ("magnitude", "seed")
_ROBOT_KEYS = ("speeds", "headings", "slowdown", "metric", "start")
_START_KEYS = ("around_target", "min_distance", "max_distance", "outside_clouds")
_SENSOR_KEYS = (
    "r0",
    "r_slope",
    "cloud_factor",
    "max_range",
    "out_of_range_variance",
    "report_out_of_range",
    "miss",
    "observation",
)
_PLANNER_KEYS = ("horizon", "epsilon", "delta", "cost")
_POLICY_KEYS = ("name", "method", "filter", "horizon", "epsilon", "delta", "cost", "options")
_STUDY_KEYS = ("runs", "steps", "seed")
_TOP_KEYS = (
    "name",
    "description",
    "target",
    "inputs",
    "robot",
    "sensor",
    "clouds",
    "planner",
    "policies",
    "study",
)
_START_TRIES = 10_000

_REQUIRED: Any = object()

Scalar = bool | int | float | str


# --------------------------------------------------------------------------------------------
# Resolved configuration (frozen, hashable, picklable: tuples only, no arrays).
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TargetConfig:
    """``[target]``: the constant-velocity target of Section VI and the filter's prior.

    Attributes:
        tau: time step ``τ`` (also the robot's).
        q: diffusion strength of the process noise.
        y0: true initial state ``[p1, p2, v1, v2]``.
        Sigma0: prior covariance ``Σ₀``: a scalar ``s`` (meaning ``s I``) or a 4×4 matrix.
        estimate: the filter's initial estimate ``ŷ₀``: ``"sampled"`` (``y0 + chol(Σ₀) e``
            with ``e`` standard normal, drawn per run, so the prior is consistent),
            ``"truth"`` (``ŷ₀ = y0``) or an explicit 4-vector.
        noise_seed: if set, the target's process noise — hence its true trajectory — is
            drawn from ``numpy.random.default_rng(noise_seed)`` and is the same in every run
            (runs then differ by start, measurement noise and initial estimate); if ``None``
            (default), each run draws its own from its process stream.
    """

    y0: tuple[float, ...]
    tau: float = 1.0
    q: float = 0.1
    Sigma0: float | tuple[tuple[float, ...], ...] = 1.0
    estimate: str | tuple[float, ...] = "sampled"
    noise_seed: int | None = None

    def sigma0_matrix(self) -> FloatArray:
        """``Σ₀`` as a ``(4, 4)`` array."""
        if isinstance(self.Sigma0, float):
            return self.Sigma0 * np.eye(len(self.y0))
        return np.array(self.Sigma0, dtype=np.float64)


@dataclass(frozen=True)
class RandomInputs:
    """``inputs.random``: random sharp accelerations at the scheduled steps.

    Each acceleration has a direction uniform on the circle and a magnitude uniform in
    ``magnitude``. With ``seed`` the schedule is the same in every run (drawn from
    ``numpy.random.default_rng(seed)``); without it, each run draws its own schedule from
    its dedicated input stream (the same for every policy).
    """

    magnitude: tuple[float, float]
    seed: int | None = None


@dataclass(frozen=True)
class InputsConfig:
    """``[inputs]``: the unknown-input schedule ``d_k`` (zero except at ``steps``).

    Steps at or beyond the study's number of steps are ignored (so that a shortened study
    keeps the same schedule).
    """

    steps: tuple[int, ...] = ()
    accelerations: tuple[tuple[float, float], ...] | None = None
    random: RandomInputs | None = None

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


@dataclass(frozen=True)
class StartAround:
    """``robot.start = {around_target = true, ...}``: random start near the target.

    The start position is uniform (by area) in the annulus ``min_distance ≤ r ≤
    max_distance`` around the target's true initial position, optionally rejecting points
    inside clouds; the start velocity is zero.
    """

    min_distance: float = 5.0
    max_distance: float = 15.0
    outside_clouds: bool = True


@dataclass(frozen=True)
class RobotConfig:
    """``[robot]``: the speed-heading robot of Section VI.

    Attributes:
        speeds: admissible speeds (m/s).
        headings: admissible headings in degrees.
        slowdown: speed factor ``κ`` inside a cloud, in ``(0, 1]``.
        metric: ``d_X`` for δ-crossing: ``"position"`` or ``"full"``.
        start: :class:`StartAround`, or explicit start states (``[p1, p2]`` or
            ``[p1, p2, v1, v2]``), run ``i`` using entry ``i mod len``.
    """

    speeds: tuple[float, ...] = (0.0, 1.0, 2.0)
    headings: tuple[float, ...] = (0.0, 90.0, 180.0, -90.0)
    slowdown: float = 0.5
    metric: str = "position"
    start: StartAround | tuple[tuple[float, ...], ...] = field(default_factory=StartAround)


@dataclass(frozen=True)
class SensorConfig:
    """``[sensor]``: the range sensor of Section VI (``C = I₄``, ``R = r I``).

    ``r = r0 + r_slope · distance``, times ``cloud_factor`` when the robot is in a cloud,
    ``out_of_range_variance`` beyond ``max_range``.

    ``report_out_of_range``: a real range-limited sensor *knows* when it has no detection.
    With ``true`` (default) the filter uses ``out_of_range_variance`` whenever the true
    target is beyond ``max_range`` (a missed detection is an observation), and ``R`` at its
    own estimate otherwise; with ``false`` the filter always uses ``R`` at its own estimate
    and may then trust a measurement that is pure noise.

    ``miss`` (used with ``report_out_of_range = true``) says what a missed detection
    delivers to the filter: ``"predict"`` (default) — no reading; the filter predicts its
    mean (``d̂ = 0``, ``ŷ⁺ = A ŷ``, i.e. it processes its own predicted measurement) and takes
    the covariance ``ρ(Σ)`` with ``R = out_of_range_variance``, the same covariance the
    planner predicts; ``"measure"`` — a reading whose noise has variance
    ``out_of_range_variance``, processed as any other (the literal reading of the paper's
    "effectively infinite" noise; the unknown-input filter has no prior on ``d``, so it
    takes such a reading at face value and its error jumps to the scale of that noise).

    ``observation``: the matrix ``C`` (rows of 4 numbers; default ``I₄``, the paper's). A
    ``C`` with ``rank(C G) < n_d`` cannot see the unknown input: no unknown-input filter
    exists, which ``infoacq verify`` reports and ``run``/``reproduce`` refuse.
    """

    r0: float = 0.1
    r_slope: float = 0.05
    cloud_factor: float = 10.0
    max_range: float = 20.0
    out_of_range_variance: float = 1e6
    report_out_of_range: bool = True
    miss: Literal["predict", "measure"] = "predict"
    observation: tuple[tuple[float, ...], ...] = (
        (1.0, 0.0, 0.0, 0.0),
        (0.0, 1.0, 0.0, 0.0),
        (0.0, 0.0, 1.0, 0.0),
        (0.0, 0.0, 0.0, 1.0),
    )


@dataclass(frozen=True)
class CloudConfig:
    """One ``[[clouds]]`` entry: an axis-aligned rectangle or a disc."""

    shape: Literal["rectangle", "disc"]
    lower: tuple[float, float] | None = None
    upper: tuple[float, float] | None = None
    center: tuple[float, float] | None = None
    radius: float | None = None

    def region(self) -> Region:
        """The :mod:`infoacq.models.world` region."""
        if self.shape == "rectangle":
            return Rectangle(np.array(self.lower), np.array(self.upper))
        return Disc(np.array(self.center), float(cast(float, self.radius)))

    def to_dict(self) -> dict[str, Any]:
        """The entry as written in TOML (with its ``shape``)."""
        return self.region().to_dict()


@dataclass(frozen=True)
class PlannerConfig:
    """``[planner]``: defaults of every policy (paper: ``N = 5``, ``ε = 0.1``, ``δ = 1``).

    Planner-specific keyword options (e.g. a node budget) are set per policy, in its
    ``options`` table, since the methods take different options.
    """

    horizon: int = 5
    epsilon: float = 0.1
    delta: float = 1.0
    cost: str = "state"


@dataclass(frozen=True)
class PolicyConfig:
    """One ``[[policies]]`` entry; a ``None`` setting inherits from ``[planner]``.

    ``options`` are extra keyword arguments of the method's planner (checked against its
    signature on load), stored as sorted ``(key, value)`` pairs.
    """

    name: str
    method: str
    filter: str = "uif"
    horizon: int | None = None
    epsilon: float | None = None
    delta: float | None = None
    cost: str | None = None
    options: tuple[tuple[str, Scalar], ...] = ()

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True)
class ResolvedPolicy:
    """A policy with every planner setting filled in (see :meth:`Scenario.policy`)."""

    name: str
    method: str
    filter: str
    horizon: int
    epsilon: float
    delta: float
    cost: str
    options: tuple[tuple[str, Scalar], ...] = ()

    @property
    def estimates_input(self) -> bool:
        """Whether the policy's filter estimates the unknown input (``uif``)."""
        return self.filter == "uif"

    def plan_options(self) -> dict[str, Any]:
        """Keyword arguments for ``plan(problem, method, **options)``.

        ``epsilon`` and ``delta`` are passed only to ``rvi`` (see :data:`PRUNING_OPTIONS`);
        ``options`` are passed as given.
        """
        opts: dict[str, Any] = {k: getattr(self, k) for k in PRUNING_OPTIONS[self.method]}
        opts.update(dict(self.options))
        return opts


@dataclass(frozen=True)
class StudyConfig:
    """``[study]``: ``runs`` Monte-Carlo runs of ``steps`` time steps, master ``seed``.

    A run's randomness is ``numpy.random.SeedSequence([seed, run_index])``.
    """

    runs: int = 150
    steps: int = 51
    seed: int = 0


DEFAULT_POLICIES: tuple[PolicyConfig, ...] = (
    PolicyConfig("greedy", "greedy", "uif"),
    PolicyConfig("rvi", "rvi", "uif"),
    PolicyConfig("rvi-kalman", "rvi", "kalman"),
)


@dataclass(frozen=True)
class Scenario:
    """A validated, fully resolved scenario. Build it with :func:`load_scenario`,
    :func:`scenario_from_dict` or :func:`builtin_scenario`; never mutate, derive with
    :func:`with_overrides`.
    """

    name: str
    target: TargetConfig
    description: str = ""
    inputs: InputsConfig = field(default_factory=InputsConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    clouds: tuple[CloudConfig, ...] = ()
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    policies: tuple[PolicyConfig, ...] = DEFAULT_POLICIES
    study: StudyConfig = field(default_factory=StudyConfig)

    # ---- builders ------------------------------------------------------------------------

    @property
    def regions(self) -> Regions:
        """The clouds as a :class:`~infoacq.models.world.Regions` union (``to_list()`` gives
        plain dictionaries)."""
        return Regions(tuple(c.region() for c in self.clouds))

    def target_model(self) -> LinearTarget:
        """The constant-velocity target (Section VI) with ``τ`` and ``q``."""
        return constant_velocity_target(self.target.tau, self.target.q)

    def robot_model(self) -> SpeedHeadingRobot:
        """The speed-heading robot, slowed down in the clouds."""
        r = self.robot
        return SpeedHeadingRobot(
            speeds=r.speeds,
            headings=tuple(math.radians(h) for h in r.headings),
            tau=self.target.tau,
            slowdown=r.slowdown,
            slow_regions=self.regions,
            metric=cast(Literal["position", "full"], r.metric),
        )

    def sensor_model(self) -> RangeSensor:
        """The range sensor, noisier when the robot is in a cloud."""
        s = self.sensor
        return RangeSensor(
            r0=s.r0,
            r_slope=s.r_slope,
            cloud_factor=s.cloud_factor,
            max_range=s.max_range,
            out_of_range_variance=s.out_of_range_variance,
            clouds=self.regions,
            observation=np.array(s.observation, dtype=np.float64),
        )

    def check_runnable(self) -> None:
        """Refuse a scenario whose policies cannot run, before anything is simulated.

        Raises:
            ModelError: if a policy uses the unknown-input filter but ``rank(C G) < n_d``
                (the sensor cannot see the unknown input, so no such filter exists).
        """
        from ..estimation.uif import check_input_observable

        if any(self.policy(name).filter == "uif" for name in self.policy_names):
            check_input_observable(self.sensor_model().C, self.target_model().G)

    def sigma0(self) -> FloatArray:
        """The prior covariance ``Σ₀`` as a ``(4, 4)`` array."""
        return self.target.sigma0_matrix()

    @property
    def policy_names(self) -> tuple[str, ...]:
        """Names of the policies, in file order."""
        return tuple(p.name for p in self.policies)

    def policy(self, name: str) -> ResolvedPolicy:
        """The policy ``name`` with every planner setting filled in from ``[planner]``."""
        for p in self.policies:
            if p.name == name:
                pl = self.planner
                return ResolvedPolicy(
                    name=p.name,
                    method=p.method,
                    filter=p.filter,
                    horizon=pl.horizon if p.horizon is None else p.horizon,
                    epsilon=pl.epsilon if p.epsilon is None else p.epsilon,
                    delta=pl.delta if p.delta is None else p.delta,
                    cost=pl.cost if p.cost is None else p.cost,
                    options=p.options,
                )
        raise ConfigError(
            f"policies: no policy named {name!r}; choose one of {', '.join(self.policy_names)}"
        )

    def problem_at(
        self,
        robot_state: Any,
        estimate: Any,
        covariance: Any,
        k: int = 0,
        policy: str | ResolvedPolicy | None = None,
    ) -> PlanningProblem:
        """The planning problem at time ``k`` from the filter's current belief.

        Args:
            robot_state: ``(4,)`` the robot's state ``x_k``.
            estimate: ``(4,)`` the filter's estimate ``ŷ_k`` (never the true target).
            covariance: ``(4, 4)`` the filter's covariance ``Σ_k``.
            k: the time index (``k0`` of the problem).
            policy: a policy name or resolved policy (default: the first policy); gives
                the horizon, cost and filter.
        """
        from ..planning import PlanningProblem

        if policy is None:
            policy = self.policies[0].name
        pol = self.policy(policy) if isinstance(policy, str) else policy
        return PlanningProblem(
            robot=self.robot_model(),
            x0=np.asarray(robot_state, dtype=np.float64),
            target=self.target_model(),
            sensor=self.sensor_model(),
            Sigma0=np.asarray(covariance, dtype=np.float64),
            y0=np.asarray(estimate, dtype=np.float64),
            horizon=pol.horizon,
            cost=cast(Cost, pol.cost),
            filter=pol.filter,
            k0=k,
        )

    # ---- per-run randomness --------------------------------------------------------------

    def initial_estimate(self, rng: np.random.Generator) -> FloatArray:
        """The filter's ``ŷ₀`` (see :attr:`TargetConfig.estimate`); ``rng`` is the run's
        estimate stream (4 standard normals are drawn whatever the mode)."""
        e = rng.standard_normal(len(self.target.y0))
        y0 = np.array(self.target.y0)
        est = self.target.estimate
        if est == "sampled":
            return y0 + np.linalg.cholesky(self.sigma0()) @ e
        if est == "truth":
            return y0
        return np.array(est, dtype=np.float64)

    def start_state(self, run_index: int, rng: np.random.Generator) -> FloatArray:
        """The robot's start state ``x_0`` for run ``run_index``.

        Args:
            run_index: the run (selects an explicit start state ``i mod len``).
            rng: the run's start stream (used for :class:`StartAround`).
        """
        start = self.robot.start
        if not isinstance(start, StartAround):
            s = np.zeros(4)
            entry = start[run_index % len(start)]
            s[: len(entry)] = entry
            return s
        centre = np.array(self.target.y0[:2])
        regions = self.regions
        lo, hi = start.min_distance, start.max_distance
        for _ in range(_START_TRIES):
            r = math.sqrt(rng.uniform(lo**2, hi**2))
            a = rng.uniform(0.0, 2.0 * math.pi)
            p = centre + r * np.array([math.cos(a), math.sin(a)])
            if not (start.outside_clouds and len(regions) and bool(regions.contains(p))):
                return np.array([p[0], p[1], 0.0, 0.0])
        raise ConfigError(
            "robot.start: no start position outside the clouds was found in the annulus"
            f" {lo:g}..{hi:g} m around the target; widen it or set outside_clouds = false"
        )

    # ---- serialisation -------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The resolved configuration as plain TOML-compatible data, every default filled.

        Policy settings that inherit from ``[planner]`` are left out (TOML has no null, and
        writing them would break the inheritance); :meth:`policy` resolves them.
        ``scenario_from_dict(s.to_dict()) == s``.
        """
        t = self.target
        target: dict[str, Any] = {
            "tau": t.tau,
            "q": t.q,
            "y0": list(t.y0),
            "Sigma0": t.Sigma0 if isinstance(t.Sigma0, float) else [list(r) for r in t.Sigma0],
            "estimate": t.estimate if isinstance(t.estimate, str) else list(t.estimate),
        }
        if t.noise_seed is not None:
            target["noise_seed"] = t.noise_seed
        inputs: dict[str, Any] = {"steps": list(self.inputs.steps)}
        if self.inputs.accelerations is not None:
            inputs["accelerations"] = [list(a) for a in self.inputs.accelerations]
        if self.inputs.random is not None:
            rnd: dict[str, Any] = {"magnitude": list(self.inputs.random.magnitude)}
            if self.inputs.random.seed is not None:
                rnd["seed"] = self.inputs.random.seed
            inputs["random"] = rnd
        r = self.robot
        start: Any
        if isinstance(r.start, StartAround):
            start = {
                "around_target": True,
                "min_distance": r.start.min_distance,
                "max_distance": r.start.max_distance,
                "outside_clouds": r.start.outside_clouds,
            }
        else:
            start = [list(s) for s in r.start]
        robot = {
            "speeds": list(r.speeds),
            "headings": list(r.headings),
            "slowdown": r.slowdown,
            "metric": r.metric,
            "start": start,
        }
        s = self.sensor
        sensor = {k: getattr(s, k) for k in _SENSOR_KEYS}
        sensor["observation"] = [list(row) for row in s.observation]
        p = self.planner
        planner = {
            "horizon": p.horizon,
            "epsilon": p.epsilon,
            "delta": p.delta,
            "cost": p.cost,
        }
        policies = []
        for pol in self.policies:
            entry: dict[str, Any] = {"name": pol.name, "method": pol.method, "filter": pol.filter}
            for key in ("horizon", "epsilon", "delta", "cost"):
                if getattr(pol, key) is not None:
                    entry[key] = getattr(pol, key)
            if pol.options:
                entry["options"] = dict(pol.options)
            policies.append(entry)
        return {
            "name": self.name,
            "description": self.description,
            "target": target,
            "inputs": inputs,
            "robot": robot,
            "sensor": sensor,
            "clouds": [c.to_dict() for c in self.clouds],
            "planner": planner,
            "policies": policies,
            "study": {"runs": self.study.runs, "steps": self.study.steps, "seed": self.study.seed},
        }

    def to_toml(self, path: str | Path | None = None) -> str:
        """The resolved configuration as TOML text (also written to ``path`` if given).

        Sections are written as ``[tables]``, clouds and policies as ``[[arrays of
        tables]]``, and every value on one line; ``tomllib.loads(s.to_toml()) ==
        s.to_dict()``.
        """
        text = dump_toml(self.to_dict())
        if path is not None:
            Path(path).write_text(text, encoding="utf-8")
        return text


# --------------------------------------------------------------------------------------------
# TOML output: one line per key (``tomli_w`` spreads every array over several lines).
# --------------------------------------------------------------------------------------------

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_key(key: str) -> str:
    return key if _BARE_KEY.match(key) else _toml_string(key)


def _toml_string(text: str) -> str:
    # JSON string escapes are TOML basic-string escapes; TOML also forbids a raw DEL.
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        if not value:
            return "{}"
        items = ", ".join(f"{_toml_key(str(k))} = {_toml_value(v)}" for k, v in value.items())
        return "{ " + items + " }"
    raise ConfigError(f"cannot write {type(value).__name__} values to TOML")


def _is_table_array(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, Mapping) for v in value)


def dump_toml(data: Mapping[str, Any]) -> str:
    """``data`` as TOML: top-level tables as ``[name]``, non-empty lists of tables as
    ``[[name]]``, everything deeper inline, one key per line."""
    lines: list[str] = []
    for key, value in data.items():
        if not isinstance(value, Mapping) and not _is_table_array(value):
            lines.append(f"{_toml_key(key)} = {_toml_value(value)}")
    for key, value in data.items():
        entries = [value] if isinstance(value, Mapping) else value if _is_table_array(value) else []
        header = f"[{_toml_key(key)}]" if isinstance(value, Mapping) else f"[[{_toml_key(key)}]]"
        for entry in entries:
            lines += ["", header]
            lines += [f"{_toml_key(str(k))} = {_toml_value(v)}" for k, v in entry.items()]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------
# Validation helpers: one-line ConfigError messages that start with the key path.
# --------------------------------------------------------------------------------------------


def _type_name(value: Any) -> str:
    names = {bool: "a boolean", int: "an integer", float: "a number", str: "a string"}
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list | tuple):
        return "an array"
    return names.get(type(value), type(value).__name__)


def _fmt(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _unknown_key(path: str, key: str, allowed: Sequence[str]) -> ConfigError:
    full = f"{path}.{key}" if path else key
    close = difflib.get_close_matches(key, list(allowed), n=1, cutoff=0.6)
    if close:
        return ConfigError(f"{full}: unknown key (did you mean {close[0]}?)")
    return ConfigError(f"{full}: unknown key; allowed keys are {', '.join(allowed)}")


class _Table:
    """Typed access to one TOML table with exact key-path error messages."""

    def __init__(self, data: Any, path: str, allowed: Sequence[str]) -> None:
        if not isinstance(data, Mapping):
            raise ConfigError(f"{path}: must be a table; got {_type_name(data)}")
        for key in data:
            if key not in allowed:
                raise _unknown_key(path, str(key), allowed)
        self.data = data
        self.path = path

    def key(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = _REQUIRED) -> Any:
        if key in self.data:
            return self.data[key]
        if default is _REQUIRED:
            raise ConfigError(f"{self.key(key)}: required key is missing; add it")
        return default

    def number(
        self,
        key: str,
        default: Any = _REQUIRED,
        *,
        low: float | None = None,
        low_open: bool = False,
        high: float | None = None,
        high_open: bool = False,
        hint: str = "",
    ) -> float:
        return _number(self.key(key), self.raw(key, default), low, low_open, high, high_open, hint)

    def integer(self, key: str, default: Any = _REQUIRED, *, low: int | None = None) -> int:
        return _integer(self.key(key), self.raw(key, default), low)

    def boolean(self, key: str, default: Any = _REQUIRED) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise ConfigError(
                f"{self.key(key)}: must be a boolean (true or false); got {_fmt(value)}"
            )
        return value

    def string(self, key: str, default: Any = _REQUIRED, choices: Sequence[str] = ()) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise ConfigError(f"{self.key(key)}: must be a string; got {_type_name(value)}")
        if choices and value not in choices:
            close = difflib.get_close_matches(value, list(choices), n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(
                f"{self.key(key)}: must be one of {', '.join(map(repr, choices))}; got"
                f" {value!r}{hint}"
            )
        return value


def _number(
    path: str,
    value: Any,
    low: float | None = None,
    low_open: bool = False,
    high: float | None = None,
    high_open: bool = False,
    hint: str = "",
) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{path}: must be a number; got {_type_name(value)} {_fmt(value)}")
    x = float(value)
    bad = not math.isfinite(x)
    if low is not None:
        bad |= x <= low if low_open else x < low
    if high is not None:
        bad |= x >= high if high_open else x > high
    if bad:
        parts = []
        if low is not None:
            parts.append(f"{'>' if low_open else '>='} {low:g}")
        if high is not None:
            parts.append(f"{'<' if high_open else '<='} {high:g}")
        want = " and ".join(parts) if parts else "finite"
        extra = f" ({hint})" if hint else ""
        raise ConfigError(f"{path}: must be finite and {want}; got {_fmt(value)}{extra}")
    return x


def _integer(path: str, value: Any, low: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(
            f"{path}: must be an integer; got {_type_name(value)} {_fmt(value)}"
        )
    if low is not None and value < low:
        raise ConfigError(f"{path}: must be >= {low}; got {value}")
    return int(value)


def _vector(
    path: str, value: Any, length: int | None = None, min_len: int = 0
) -> tuple[float, ...]:
    if not isinstance(value, list | tuple):
        raise ConfigError(f"{path}: must be an array of numbers; got {_type_name(value)}")
    if length is not None and len(value) != length:
        raise ConfigError(f"{path}: must have {length} entries; got {len(value)}")
    if len(value) < min_len:
        raise ConfigError(f"{path}: must have at least {min_len} entries; got {len(value)}")
    return tuple(_number(f"{path}[{i}]", v) for i, v in enumerate(value))


def _options(path: str, value: Any) -> tuple[tuple[str, Scalar], ...]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"{path}: must be a table of planner keyword arguments")
    for k, v in value.items():
        if not isinstance(v, bool | int | float | str):
            raise ConfigError(
                f"{path}.{k}: planner options must be numbers, strings or booleans; got"
                f" {_type_name(v)}"
            )
    return tuple(sorted((str(k), v) for k, v in value.items()))


def _list_of_tables(path: str, value: Any) -> list[Any]:
    if not isinstance(value, list | tuple):
        raise ConfigError(
            f"{path}: must be an array of tables (write [[{path}]] sections); got"
            f" {_type_name(value)}"
        )
    return list(value)


def _wrap_model_errors(section: str, build: Callable[[], Any]) -> Any:
    try:
        return build()
    except ConfigError:
        raise
    except ModelError as exc:
        msg = str(exc)
        # Model messages read "sensor.r0 must be ..."; make them "sensor.r0: must be ...".
        head, _, rest = msg.partition(" ")
        if head.startswith(f"{section}.") and not head.endswith(":") and rest:
            raise ConfigError(f"{head}: {rest}") from None
        raise ConfigError(f"{section}: {msg}") from None


# --------------------------------------------------------------------------------------------
# Section parsers.
# --------------------------------------------------------------------------------------------


def _parse_target(data: Any) -> TargetConfig:
    t = _Table(data, "target", _TARGET_KEYS)
    tau = t.number("tau", 1.0, low=0.0, low_open=True, hint="the time step")
    q = t.number("q", 0.1, low=0.0, low_open=True, hint="the diffusion strength")
    y0 = _vector("target.y0", t.raw("y0"), length=4)
    raw_sigma = t.raw("Sigma0", 1.0)
    Sigma0: float | tuple[tuple[float, ...], ...]
    if isinstance(raw_sigma, list | tuple):
        if len(raw_sigma) != 4:
            raise ConfigError(f"target.Sigma0: must be a 4x4 matrix; got {len(raw_sigma)} rows")
        Sigma0 = tuple(_vector(f"target.Sigma0[{i}]", r, 4) for i, r in enumerate(raw_sigma))
        from .._validate import check_covariance

        _wrap_model_errors("target", lambda: check_covariance("target.Sigma0", Sigma0, n=4))
    else:
        Sigma0 = t.number("Sigma0", 1.0, low=0.0, low_open=True, hint="a scalar s means s I")
    raw_est = t.raw("estimate", "sampled")
    estimate: str | tuple[float, ...]
    if isinstance(raw_est, str):
        estimate = t.string("estimate", "sampled", choices=("sampled", "truth"))
    else:
        estimate = _vector("target.estimate", raw_est, length=4)
    noise_seed = t.integer("noise_seed", low=0) if t.has("noise_seed") else None
    return TargetConfig(
        y0=y0, tau=tau, q=q, Sigma0=Sigma0, estimate=estimate, noise_seed=noise_seed
    )


def _parse_inputs(data: Any) -> InputsConfig:
    t = _Table(data, "inputs", _INPUT_KEYS)
    raw_steps = t.raw("steps", [])
    if not isinstance(raw_steps, list | tuple):
        raise ConfigError(
            f"inputs.steps: must be an array of integers; got {_type_name(raw_steps)}"
        )
    steps = tuple(_integer(f"inputs.steps[{i}]", s, low=0) for i, s in enumerate(raw_steps))
    if len(set(steps)) != len(steps):
        raise ConfigError("inputs.steps: steps must be distinct; remove the repeated step")
    if t.has("accelerations") and t.has("random"):
        raise ConfigError(
            "inputs: give either accelerations or random, not both; remove one of them"
        )
    accelerations: tuple[tuple[float, float], ...] | None = None
    random: RandomInputs | None = None
    if t.has("accelerations"):
        raw = t.raw("accelerations")
        if not isinstance(raw, list | tuple):
            raise ConfigError(
                f"inputs.accelerations: must be an array of [a1, a2] pairs; got {_type_name(raw)}"
            )
        if len(raw) != len(steps):
            raise ConfigError(
                f"inputs.accelerations: must have one [a1, a2] pair per step ({len(steps)});"
                f" got {len(raw)}"
            )
        accelerations = tuple(
            cast(tuple[float, float], _vector(f"inputs.accelerations[{i}]", a, 2))
            for i, a in enumerate(raw)
        )
    elif t.has("random"):
        r = _Table(t.raw("random"), "inputs.random", _RANDOM_KEYS)
        mag = _vector("inputs.random.magnitude", r.raw("magnitude"), 2)
        if mag[0] < 0 or mag[1] < mag[0]:
            raise ConfigError(
                f"inputs.random.magnitude: must be [low, high] with 0 <= low <= high; got"
                f" {list(mag)}"
            )
        seed = r.integer("seed", low=0) if r.has("seed") else None
        random = RandomInputs(magnitude=cast(tuple[float, float], mag), seed=seed)
    elif steps:
        raise ConfigError(
            "inputs: steps are given but not what happens at them; add accelerations ="
            " [[a1, a2], ...] or random = {magnitude = [low, high]}"
        )
    return InputsConfig(steps=steps, accelerations=accelerations, random=random)


def _parse_robot(data: Any) -> RobotConfig:
    t = _Table(data, "robot", _ROBOT_KEYS)
    speeds = _vector("robot.speeds", t.raw("speeds", [0.0, 1.0, 2.0]), min_len=1)
    if any(s < 0 for s in speeds):
        raise ConfigError("robot.speeds: speeds must be >= 0 (the heading gives the direction)")
    headings = _vector("robot.headings", t.raw("headings", [0.0, 90.0, 180.0, -90.0]), min_len=1)
    slowdown = t.number(
        "slowdown", 0.5, low=0.0, low_open=True, high=1.0, hint="the speed factor in a cloud"
    )
    metric = t.string("metric", "position", METRICS)
    raw_start = t.raw("start", {"around_target": True})
    start: StartAround | tuple[tuple[float, ...], ...]
    if isinstance(raw_start, Mapping):
        s = _Table(raw_start, "robot.start", _START_KEYS)
        if not s.boolean("around_target"):
            raise ConfigError(
                "robot.start.around_target: must be true for a random start; give explicit"
                " start states as start = [[p1, p2], ...] instead"
            )
        lo = s.number("min_distance", 5.0, low=0.0)
        hi = s.number("max_distance", 15.0, low=0.0, low_open=True)
        if hi < lo:
            raise ConfigError(
                f"robot.start.max_distance: must be >= min_distance ({lo:g}); got {hi:g}"
            )
        start = StartAround(lo, hi, s.boolean("outside_clouds", True))
    elif isinstance(raw_start, list | tuple):
        if not raw_start:
            raise ConfigError("robot.start: give at least one start state [p1, p2]")
        states = []
        for i, st in enumerate(raw_start):
            v = _vector(f"robot.start[{i}]", st)
            if len(v) not in (2, 4):
                raise ConfigError(
                    f"robot.start[{i}]: must be [p1, p2] or [p1, p2, v1, v2]; got {len(v)}"
                    " entries"
                )
            states.append(v)
        start = tuple(states)
    else:
        raise ConfigError(
            "robot.start: must be a table {around_target = true, ...} or an array of start"
            f" states; got {_type_name(raw_start)}"
        )
    return RobotConfig(speeds, headings, slowdown, metric, start)


def _parse_sensor(data: Any) -> SensorConfig:
    t = _Table(data, "sensor", _SENSOR_KEYS)
    r0 = t.number("r0", 0.1, low=0.0, low_open=True, hint="the noise variance at zero distance")
    slope = t.number("r_slope", 0.05, low=0.0, hint="the variance growth per metre")
    cf = t.number("cloud_factor", 10.0, low=1.0, hint="clouds can only add noise")
    max_range = t.number("max_range", 20.0, low=0.0, low_open=True, hint="the range limit in m")
    oor = t.number("out_of_range_variance", 1e6, low=0.0, low_open=True)
    worst = cf * (r0 + slope * max_range)
    if oor < worst:
        raise ConfigError(
            f"sensor.out_of_range_variance: must be at least the largest in-range variance"
            f" cloud_factor * (r0 + r_slope * max_range) = {worst:g}; got {oor:g}"
        )
    report = t.boolean("report_out_of_range", True)
    miss = t.string("miss", "predict", choices=("predict", "measure"))
    observation = SensorConfig.observation
    if t.has("observation"):
        rows = t.raw("observation")
        if not isinstance(rows, list | tuple) or not rows:
            raise ConfigError(
                "sensor.observation: must be a non-empty array of rows of 4 numbers (the matrix"
                f" C); got {_type_name(rows)}"
            )
        observation = tuple(
            _vector(f"sensor.observation[{i}]", r, 4) for i, r in enumerate(rows)
        )
    return SensorConfig(r0, slope, cf, max_range, oor, report, cast(Any, miss), observation)


def _parse_cloud(data: Any, path: str) -> CloudConfig:
    t = _Table(data, path, ("shape", "lower", "upper", "center", "radius"))
    rect = t.has("lower") or t.has("upper")
    disc = t.has("center") or t.has("radius")
    shape = t.string("shape", "rectangle" if rect or not disc else "disc", ("rectangle", "disc"))
    if (shape == "rectangle" and disc) or (shape == "disc" and rect) or (rect and disc):
        raise ConfigError(
            f"{path}: a cloud is a rectangle (lower, upper) or a disc (center, radius), not both"
        )
    if shape == "rectangle":
        lo = _vector(f"{path}.lower", t.raw("lower"), 2)
        hi = _vector(f"{path}.upper", t.raw("upper"), 2)
        if hi[0] <= lo[0] or hi[1] <= lo[1]:
            raise ConfigError(
                f"{path}.upper: must exceed lower {list(lo)} in both coordinates; got {list(hi)}"
            )
        return CloudConfig("rectangle", lower=(lo[0], lo[1]), upper=(hi[0], hi[1]))
    c = _vector(f"{path}.center", t.raw("center"), 2)
    radius = t.number("radius", low=0.0, low_open=True)
    return CloudConfig("disc", center=(c[0], c[1]), radius=radius)


def _parse_planner(data: Any) -> PlannerConfig:
    t = _Table(data, "planner", _PLANNER_KEYS)
    return PlannerConfig(
        horizon=t.integer("horizon", 5, low=1),
        epsilon=t.number("epsilon", 0.1, low=0.0, hint="the redundancy tolerance"),
        delta=t.number("delta", 1.0, low=0.0, hint="the crossing distance"),
        cost=t.string("cost", "state", COSTS),
    )


def _parse_policy(data: Any, path: str) -> PolicyConfig:
    t = _Table(data, path, _POLICY_KEYS)
    name = t.string("name")
    if not name.strip():
        raise ConfigError(f"{path}.name: must be a non-empty string")
    return PolicyConfig(
        name=name,
        method=t.string("method", choices=METHODS),
        filter=t.string("filter", "uif", FILTERS),
        horizon=t.integer("horizon", low=1) if t.has("horizon") else None,
        epsilon=t.number("epsilon", low=0.0) if t.has("epsilon") else None,
        delta=t.number("delta", low=0.0) if t.has("delta") else None,
        cost=t.string("cost", choices=COSTS) if t.has("cost") else None,
        options=_options(f"{path}.options", t.raw("options", {})),
    )


def _check_policy(policy: PolicyConfig, path: str, planner: PlannerConfig) -> None:
    """Cross-checks of one policy against its method (options the planner takes)."""
    for key in ("epsilon", "delta"):
        if getattr(policy, key) is not None and key not in PRUNING_OPTIONS[policy.method]:
            where = "its options table" if policy.method == "anytime" else "rvi policies"
            raise ConfigError(
                f"{path}.{key}: method {policy.method!r} takes no {key} here; remove it"
                f" (it belongs to {where})"
            )
    cost = planner.cost if policy.cost is None else policy.cost
    if cost == "state+input" and policy.filter == "kalman":
        raise ConfigError(
            f"{path}.cost: 'state+input' needs the unknown-input estimate, which the Kalman"
            " filter does not produce; use cost = 'state' or filter = 'uif'"
        )
    spec = planner_spec(policy.method)
    allowed = planner_options(policy.method)
    aliases = {a for o in spec.options for a in o.aliases}
    for key, _ in policy.options:
        if (key not in allowed and key not in aliases) or key in PRUNING_OPTIONS[policy.method]:
            take = [a for a in allowed if a not in PRUNING_OPTIONS[policy.method]]
            raise ConfigError(
                f"{path}.options.{key}: planner {policy.method!r} does not take this option;"
                f" its options are {', '.join(take) or 'none'}"
            )


def _parse_study(data: Any) -> StudyConfig:
    t = _Table(data, "study", _STUDY_KEYS)
    return StudyConfig(
        runs=t.integer("runs", 150, low=1),
        steps=t.integer("steps", 51, low=1),
        seed=t.integer("seed", 0, low=0),
    )


def scenario_from_dict(data: Mapping[str, Any], name: str = "scenario") -> Scenario:
    """Validate a configuration (as parsed from TOML) and resolve every default.

    Args:
        data: the configuration tables (see the module docstring).
        name: the scenario's name if ``data`` has none.

    Raises:
        ConfigError: naming the key path of the first problem found.
    """
    top = _Table(data, "", _TOP_KEYS)
    scen_name = top.string("name", name)
    description = top.string("description", "")
    if not top.has("target"):
        raise ConfigError("target: required table is missing; add [target] with y0 = [...]")
    target = _parse_target(top.raw("target"))
    inputs = _parse_inputs(top.raw("inputs", {}))
    robot = _parse_robot(top.raw("robot", {}))
    sensor = _parse_sensor(top.raw("sensor", {}))
    clouds = tuple(
        _parse_cloud(c, f"clouds[{i}]")
        for i, c in enumerate(_list_of_tables("clouds", top.raw("clouds", [])))
    )
    planner = _parse_planner(top.raw("planner", {}))
    if top.has("policies"):
        raw = _list_of_tables("policies", top.raw("policies"))
        if not raw:
            raise ConfigError(
                "policies: at least one policy is needed; add [[policies]] with name and method"
                " (or remove the key for the defaults greedy, rvi, rvi-kalman)"
            )
        policies = tuple(_parse_policy(p, f"policies[{i}]") for i, p in enumerate(raw))
    else:
        policies = DEFAULT_POLICIES
    names = [p.name for p in policies]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise ConfigError(f"policies[{i}].name: {n!r} is used twice; give each a new name")
    for i, p in enumerate(policies):
        _check_policy(p, f"policies[{i}]", planner)
    study = _parse_study(top.raw("study", {}))
    scenario = Scenario(
        name=scen_name,
        description=description,
        target=target,
        inputs=inputs,
        robot=robot,
        sensor=sensor,
        clouds=clouds,
        planner=planner,
        policies=policies,
        study=study,
    )
    # Build the model objects once so that every model-level check runs at load time.
    _wrap_model_errors("target", scenario.target_model)
    _wrap_model_errors("robot", scenario.robot_model)
    _wrap_model_errors("sensor", scenario.sensor_model)
    _wrap_model_errors("clouds", lambda: scenario.regions)
    return scenario


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario TOML file.

    Raises:
        ConfigError: if the file is missing, is not valid TOML, or its content is invalid.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(
            f"{p}: scenario file not found; check the path or use a built-in scenario"
            f" ({', '.join(builtin_scenario_names())})"
        ) from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the scenario file ({exc.strerror})") from None
    return _from_toml_text(text, source=str(p), name=p.stem)


def _from_toml_text(text: str, source: str, name: str) -> Scenario:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: invalid TOML ({exc}); fix the syntax") from None
    return scenario_from_dict(data, name=name)


def builtin_scenario_names() -> tuple[str, ...]:
    """Names of the scenarios shipped with the package (``paper``, ``small``, ...)."""
    folder = resources.files("infoacq") / "scenarios"
    return tuple(
        sorted(e.name[: -len(".toml")] for e in folder.iterdir() if e.name.endswith(".toml"))
    )


def builtin_scenario(name: str) -> Scenario:
    """A scenario shipped with the package, e.g. ``builtin_scenario("paper")``."""
    names = builtin_scenario_names()
    if name not in names:
        raise ConfigError(
            f"{name!r}: no such built-in scenario; choose one of {', '.join(names)}"
        )
    entry = resources.files("infoacq") / "scenarios" / f"{name}.toml"
    return _from_toml_text(entry.read_text(encoding="utf-8"), source=f"builtin:{name}", name=name)


def resolve_scenario(path_or_name: str | Path) -> Scenario:
    """Load ``path_or_name`` as a file if it exists, else as a built-in scenario name."""
    p = Path(path_or_name)
    if p.exists() or p.suffix == ".toml" or len(p.parts) > 1:
        return load_scenario(p)
    return builtin_scenario(str(path_or_name))


# --------------------------------------------------------------------------------------------
# Overrides.
# --------------------------------------------------------------------------------------------

_BARE_SECTIONS = ("study", "planner")
_SECTION_KEYS: dict[str, tuple[str, ...]] = {
    "study": _STUDY_KEYS,
    "planner": _PLANNER_KEYS,
    "target": _TARGET_KEYS,
    "inputs": _INPUT_KEYS,
    "robot": _ROBOT_KEYS,
    "sensor": _SENSOR_KEYS,
}


def _override_path(key: str) -> list[str]:
    parts = key.replace("__", ".").split(".")
    if len(parts) > 1:
        return parts
    if key in _TOP_KEYS:
        return [key]
    for section in _BARE_SECTIONS:
        if key in _SECTION_KEYS[section]:
            return [section, key]
    known = [k for s in _BARE_SECTIONS for k in _SECTION_KEYS[s]]
    close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
    hint = f" (did you mean {close[0]}?)" if close else ""
    raise ConfigError(
        f"{key}: unknown override{hint}; use a dotted path such as sensor.max_range or one of"
        f" {', '.join(known)}"
    )


def with_overrides(scenario: Scenario, **dotted: Any) -> Scenario:
    """A new scenario with some settings replaced, validated like a file.

    Keys are dotted paths (``**{"sensor.max_range": 30}``), the same with ``__`` for dots
    (``sensor__max_range=30``), or bare names of ``[study]`` and ``[planner]`` keys
    (``runs=3, steps=10, horizon=2``). A value of ``None`` removes the key, i.e. restores
    its default (``**{"target.noise_seed": None}``: a new target trajectory in every run).

    Raises:
        ConfigError: for an unknown key or an invalid value.
    """
    if not dotted:
        return scenario
    data = scenario.to_dict()
    for key, value in dotted.items():
        parts = _override_path(key)
        node: Any = data
        for i, part in enumerate(parts[:-1]):
            nxt = node.get(part) if isinstance(node, dict) else None
            if nxt is None:
                nxt = {}
                node[part] = nxt
            if not isinstance(nxt, dict):
                raise ConfigError(
                    f"{'.'.join(parts[: i + 1])}: is not a table, cannot override {key}"
                )
            node = nxt
        if value is None:
            node.pop(parts[-1], None)
        else:
            node[parts[-1]] = _plain(value)
    return scenario_from_dict(data, name=scenario.name)


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value

