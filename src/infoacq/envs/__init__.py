"""Gymnasium environments of infoacq's scenarios (the optional extra ``infoacq[gym]``).

Importing this package registers ``infoacq/Tracking-v0`` with Gymnasium
(:func:`register_envs`), so ``gymnasium.make("infoacq/Tracking-v0", scenario="paper")``
works after ``import infoacq.envs``, and ``gymnasium.make("infoacq.envs:infoacq/Tracking-v0",
...)`` works without it (Gymnasium imports the module named before the colon). ``import
infoacq`` never imports Gymnasium.

* :mod:`.tracking` — :class:`TrackingEnv`, one robot (or a team's joint controls), drawn
  with ``render_mode="rgb_array"`` or ``"human"``;
* :mod:`.team` — :func:`parallel_env`, a team's robots as PettingZoo agents;
* :mod:`.agents` — :class:`PlannerAgent` (the scenario's planners as agents),
  :class:`RandomAgent`, :class:`FunctionAgent`;
* :mod:`.scoring` — :func:`evaluate`, an agent scored by the study's metrics;
  :func:`ttenv_metrics`, an agent on a :class:`TTEnv` scored by ttenv's;
* :mod:`.observation` — the observation ``Dict`` space;
* :mod:`.rewards` — the rewards by name (:data:`REWARDS`).

The guide: ``docs/guide/environments.md``.
"""

from __future__ import annotations

try:
    import gymnasium as _gymnasium
except ImportError as exc:  # pragma: no cover - the extra is missing
    raise ImportError(
        "infoacq.envs needs Gymnasium; install it with pip install 'infoacq[gym]'"
    ) from exc

from .agents import Agent, FunctionAgent, PlannerAgent, RandomAgent
from .observation import OBSERVATION_KEYS, observation_space, observation_spec, observe
from .rewards import REWARDS, RewardSpec, reward_names, reward_spec
from .scoring import Evaluation, TTEnvEvaluation, evaluate, ttenv_metrics
from .team import TeamParallelEnv, parallel_env
from .tracking import RENDER_MODES, TrackingEnv, load_env_scenario
from .ttenv import TTEnv, TTEnvV0

__all__ = [
    "ENV_IDS",
    "OBSERVATION_KEYS",
    "RENDER_MODES",
    "REWARDS",
    "Agent",
    "Evaluation",
    "FunctionAgent",
    "PlannerAgent",
    "RandomAgent",
    "RewardSpec",
    "TTEnv",
    "TTEnvEvaluation",
    "TTEnvV0",
    "TeamParallelEnv",
    "TrackingEnv",
    "evaluate",
    "load_env_scenario",
    "observation_space",
    "observation_spec",
    "observe",
    "parallel_env",
    "register_envs",
    "reward_names",
    "reward_spec",
    "ttenv_metrics",
]

#: The environments this package registers: id -> entry point.
ENV_IDS: dict[str, str] = {
    "infoacq/Tracking-v0": "infoacq.envs.tracking:TrackingEnv",
    "infoacq/TTEnv-v1": "infoacq.envs.ttenv:TTEnv",
    "infoacq/TTEnv-v0": "infoacq.envs.ttenv:TTEnvV0",
}


def register_envs() -> None:
    """Register :data:`ENV_IDS` with Gymnasium (once: ids already registered are kept)."""
    for env_id, entry_point in ENV_IDS.items():
        if env_id not in _gymnasium.registry:
            _gymnasium.register(id=env_id, entry_point=entry_point)


register_envs()
