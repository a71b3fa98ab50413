"""Simulation: scenarios (TOML configuration), closed-loop episodes and Monte-Carlo studies.

* :mod:`infoacq.sim.scenario` — the scenario schema, validation and model builders;
* :mod:`infoacq.sim.episode` — one closed-loop episode (plan, move, measure, filter);
* :mod:`infoacq.sim.montecarlo`, :mod:`infoacq.sim.metrics` — many episodes and their
  statistics.
"""

from .episode import EpisodeResult, EpisodeWorld, episode_world, run_episode, run_streams
from .scenario import (
    Scenario,
    builtin_scenario,
    builtin_scenario_names,
    load_scenario,
    resolve_scenario,
    scenario_from_dict,
    with_overrides,
)

__all__ = [
    "EpisodeResult",
    "EpisodeWorld",
    "Scenario",
    "builtin_scenario",
    "builtin_scenario_names",
    "episode_world",
    "load_scenario",
    "resolve_scenario",
    "run_episode",
    "run_streams",
    "scenario_from_dict",
    "with_overrides",
]
