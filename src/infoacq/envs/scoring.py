"""An agent scored by the study's own metrics: :func:`evaluate`.

:func:`evaluate` drives a :class:`~infoacq.envs.tracking.TrackingEnv` with an agent over
runs of its scenario, records each episode as the study records a policy's run (the arrays
of :class:`~infoacq.sim.episode.EpisodeResult`), assembles them into the dataset a study
assembles (:func:`~infoacq.sim.study.assemble_results`) and summarises it with the study's
code (:func:`~infoacq.sim.study.summarise_results`: :func:`~infoacq.sim.metrics.compute_metrics`,
:func:`~infoacq.sim.summary.summary_table`). A learned policy and the planners are scored by
the same code: ``evaluate(PlannerAgent(p), env, R)`` is the row of policy ``p`` in the
``summary.json`` of a study of ``p`` alone over runs ``0..R-1``, but for the wall-clock
columns.

:func:`ttenv_metrics` scores an agent on :class:`~infoacq.envs.ttenv.TTEnv` (ttenv's
``TargetTracking-v1``/``-v0``, whose episodes are not a study's) by ttenv's own evaluation
metrics instead (:meth:`TTEnv.metrics`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from .._validate import FloatArray
from ..errors import ConfigError
from ..sim.dataset import Arrays
from ..sim.episode import Decision, Episode
from ..sim.scenario import with_overrides
from ..sim.study import assemble_results, summarise_results
from .agents import Agent, FunctionAgent, tracking_env
from .ttenv import TTEnv

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["Evaluation", "TTEnvEvaluation", "evaluate", "ttenv_metrics"]


@dataclass(frozen=True, eq=False)
class Evaluation:
    """An agent's episodes and their scores.

    Attributes:
        agent: the agent's name (the policy label of the dataset and summary).
        runs: the runs evaluated, in order.
        summary: the agent's row of the study's summary
            (:func:`~infoacq.sim.summary.summary_table`: runs lost, tracked RMSE, mean
            ``log det Σ``, re-acquisitions, the reference re-scoring, ...).
        dataset: the episodes as a study's results (one policy, the agent).
        returns: ``(E,)`` the sum of each episode's rewards.
        collisions: ``(E,)`` whether each episode ended in a collision with the map.
    """

    agent: str
    runs: tuple[int, ...]
    summary: dict[str, Any]
    dataset: xr.Dataset
    returns: FloatArray
    collisions: NDArray[np.bool_]

    @property
    def runs_lost(self) -> int | float:
        """Tracks lost (runs × targets with a miss)."""
        return self.summary["runs_lost"]

    @property
    def position_rmse_tracked(self) -> float:
        """Position RMSE over the tracked run-steps (m)."""
        return float(self.summary["position_rmse_tracked_m"])

    @property
    def cost_mean(self) -> float:
        """Mean of ``log det Σ_k`` over runs and steps ``1..T``."""
        return float(self.summary["cost_mean"])

    @property
    def runs_reacquired(self) -> int | float:
        """Lost tracks detected again after their first miss."""
        return self.summary["runs_reacquired"]


def _runs(episodes: int | Sequence[int]) -> tuple[int, ...]:
    """The run indices of ``episodes`` (a count: ``0..n-1``), or a one-line error."""
    if isinstance(episodes, bool):
        raise ConfigError(f"episodes must be a count >= 1 or run indices; got {episodes!r}")
    if isinstance(episodes, int | np.integer):
        if episodes < 1:
            raise ConfigError(f"episodes must be a count >= 1 or run indices; got {episodes}")
        return tuple(range(int(episodes)))
    runs = tuple(episodes)
    if (
        not runs
        or any(isinstance(r, bool) or not isinstance(r, int | np.integer) or r < 0 for r in runs)
        or len(set(runs)) != len(runs)
    ):
        raise ConfigError(
            f"episodes must be a count >= 1 or distinct run indices >= 0; got {list(runs)!r}"
        )
    return tuple(int(r) for r in runs)


def _as_agent(agent: Agent | Callable[[Any], Any]) -> Agent:
    if isinstance(agent, Agent):
        return agent
    if callable(agent):
        return FunctionAgent(agent)
    raise ConfigError(
        f"evaluate needs an agent (reset(env), act(observation, info)) or a function of the"
        f" observation; got {type(agent).__name__}"
    )


def _record(
    episode: Episode, planned: FloatArray, lower: FloatArray, seconds: FloatArray, nodes: Any
) -> dict[str, NDArray[Any]]:
    """The episode's arrays as a study records them; after a collision (the episode ended
    at ``k < T``) the robot stays where the collision left it, the beliefs are undefined
    (NaN), nothing is detected (the run counts as lost from then on) and the controls are
    -1."""
    arrays = {
        name: np.array(value)
        for name, value in episode.result(planned, lower, seconds, nodes).to_arrays().items()
    }
    k = episode.k
    if k < episode.steps:
        arrays["robot"][k + 1 :] = arrays["robot"][k]
        for name in ("estimate", "Sigma", "logdet"):
            arrays[name][k + 1 :] = np.nan
        for name in (
            "input_estimate",
            "Sigma_input",
            "control_values",
            "measurements",
            "planned_cost",
            "lower_bound",
            "plan_seconds",
        ):
            arrays[name][k:] = np.nan
        arrays["in_range"][k:] = False
        arrays["controls"][k:] = -1
        arrays["nodes_expanded"][k:] = 0
    return arrays


def evaluate(
    agent: Agent | Callable[[Any], Any],
    env: gym.Env[Any, Any],
    episodes: int | Sequence[int] = 10,
) -> Evaluation:
    """Score ``agent`` on runs of ``env``'s scenario with the study's metrics.

    Each episode poses a run (``env.reset(seed=run)``: the run ``infoacq run`` simulates
    as that run), tells the agent (``agent.reset(env)``) and steps the agent's actions
    (``agent.act(observation, info)``) until the episode ends. The episodes' records are
    assembled as a study's results of one policy, the agent, whose belief is the
    environment's policy's filter, and summarised by the study's code. An episode that
    ends in a collision counts as lost from then on; its robot stays where the collision left
    it and its beliefs after it are NaN, so the all-runs curves lack it from then on (the
    tracked statistics are defined).

    Args:
        agent: an :class:`~infoacq.envs.agents.Agent` (:class:`~infoacq.envs.PlannerAgent`,
            :class:`~infoacq.envs.agents.RandomAgent`), or a function of the observation
            returning the action (a learned policy).
        env: a tracking environment (``gymnasium.make("infoacq/Tracking-v0", ...)``, wrapped
            or not; a wrapper's observations are what the agent sees).
        episodes: a number of runs (``0..n-1``) or the run indices.

    Returns:
        The :class:`Evaluation`: the summary row, the dataset, the returns, the collisions.

    Raises:
        ConfigError: bad ``episodes``, an environment that is not a tracking environment, or
            an agent that is neither.
    """
    base = tracking_env(env)
    runs = _runs(episodes)
    chosen = _as_agent(agent)
    name = str(getattr(chosen, "name", type(chosen).__name__))
    T = base.scenario.study.steps
    records: list[Arrays] = []
    returns = np.zeros(len(runs))
    collisions = np.zeros(len(runs), dtype=bool)
    for e, run in enumerate(runs):
        observation, info = env.reset(seed=run)
        chosen.reset(env)
        planned = np.full(T, np.nan)
        lower = np.full(T, np.nan)
        seconds = np.full(T, np.nan)
        nodes = np.zeros(T, dtype=np.int64)
        done = False
        while not done:
            assert base.episode is not None
            k = base.episode.k
            t0 = time.perf_counter()
            action = chosen.act(observation, info)
            seconds[k] = time.perf_counter() - t0
            decision = getattr(chosen, "last_decision", None)
            if isinstance(decision, Decision):
                planned[k], lower[k] = decision.planned_cost, decision.lower_bound
                nodes[k] = decision.nodes_expanded
            observation, reward, terminated, truncated, info = env.step(action)
            returns[e] += float(reward)
            collisions[e] = bool(terminated)
            done = bool(terminated or truncated)
        assert base.episode is not None
        arrays = _record(base.episode, planned, lower, seconds, nodes)
        records.append({f"{name}/{key}": value for key, value in arrays.items()})
    policy_filter = base.world.setup(base.policy).policy.filter
    scenario = with_overrides(base.scenario, runs=len(runs))
    dataset = assemble_results(scenario, records, (name,), (policy_filter,))
    dataset = dataset.assign_coords(run=np.asarray(runs))
    (row,) = summarise_results(dataset, scenario)["policies"]
    return Evaluation(name, runs, row, dataset, returns, collisions)


@dataclass(frozen=True, eq=False)
class TTEnvEvaluation:
    """An agent's episodes of a :class:`~infoacq.envs.ttenv.TTEnv` scored by ttenv's metrics.

    Attributes:
        agent: the agent's name.
        runs: the seeds of the episodes (``env.reset(seed=run)``), in order.
        returns: ``(E,)`` the sum of each episode's rewards.
        metrics: each of :meth:`TTEnv.metrics`'s names -> ``(E,)`` its value per episode
            (``visit_ratio`` only on a grid map; ``recovery_rate`` NaN for an episode
            without a loss).
    """

    agent: str
    runs: tuple[int, ...]
    returns: FloatArray
    metrics: dict[str, FloatArray]

    @property
    def summary(self) -> dict[str, float]:
        """The mean over the episodes of the returns (``returns``) and of each metric
        (``recovery_rate``: over the episodes with a loss, NaN if none had one)."""
        out = {"returns": float(np.mean(self.returns))}
        for name, values in self.metrics.items():
            finite = values[~np.isnan(values)]
            out[name] = float(np.mean(finite)) if finite.size else float("nan")
        return out


def ttenv_metrics(
    agent: Agent | Callable[[Any], Any],
    env: gym.Env[Any, Any],
    episodes: int | Sequence[int] = 10,
) -> TTEnvEvaluation:
    """Score ``agent`` on episodes of a TTEnv (``gymnasium.make("infoacq/TTEnv-v1")``,
    wrapped or not) by ttenv's evaluation metrics (:meth:`TTEnv.metrics`).

    Each episode is ``env.reset(seed=run)``, ``agent.reset(env)``, then the agent's actions
    (``agent.act(observation, info)``) until the episode ends (100 steps).

    Args:
        agent: an agent with ``reset(env)`` and ``act(observation, info)``
            (:class:`~infoacq.envs.agents.RandomAgent`, ...), or a function of the
            observation returning the action (a learned policy).
        env: a TTEnv, wrapped or not.
        episodes: a number of episodes (seeds ``0..n-1``) or the seeds.

    Raises:
        ConfigError: bad ``episodes``, an environment that is not a TTEnv, or an agent that
            is neither.
    """
    base = getattr(env, "unwrapped", env)
    if not isinstance(base, TTEnv):
        raise ConfigError(
            f"ttenv_metrics needs a TTEnv (gymnasium.make('infoacq/TTEnv-v1')); got"
            f" {type(base).__name__} (score a tracking environment with evaluate)"
        )
    runs = _runs(episodes)
    chosen = _as_agent(agent)
    returns = np.zeros(len(runs))
    rows: list[dict[str, float]] = []
    for e, run in enumerate(runs):
        observation, info = env.reset(seed=run)
        chosen.reset(env)
        done = False
        while not done:
            observation, reward, terminated, truncated, info = env.step(
                chosen.act(observation, info)
            )
            returns[e] += float(reward)
            done = bool(terminated or truncated)
        rows.append(base.metrics())
    metrics = {name: np.array([row[name] for row in rows]) for name in rows[0]}
    name = str(getattr(chosen, "name", type(chosen).__name__))
    return TTEnvEvaluation(name, runs, returns, metrics)
