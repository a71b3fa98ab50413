"""Simulation: scenarios (TOML configuration), closed-loop episodes and Monte-Carlo studies.

* :mod:`infoacq.sim.scenario` — the scenario schema, validation and model builders;
* :mod:`infoacq.sim.episode` — one closed-loop episode (plan, move, measure, filter);
* :mod:`infoacq.sim.montecarlo`, :mod:`infoacq.sim.metrics` — many episodes and their
  statistics;
* :mod:`infoacq.sim.verification` — a scenario as the input of the theory checks
  (``infoacq verify``).
"""

from .episode import EpisodeResult, EpisodeWorld, episode_world, run_episode, run_streams
from .metrics import compute_metrics, paper_claims, summary_table
from .montecarlo import StudyResult, load_results, run_study
from .scenario import (
    Scenario,
    builtin_scenario,
    builtin_scenario_names,
    load_scenario,
    resolve_scenario,
    scenario_from_dict,
    with_overrides,
)
from .verification import setup_from_scenario, verify_scenario

__all__ = [
    "EpisodeResult",
    "EpisodeWorld",
    "Scenario",
    "StudyResult",
    "builtin_scenario",
    "builtin_scenario_names",
    "compute_metrics",
    "episode_world",
    "load_results",
    "load_scenario",
    "paper_claims",
    "resolve_scenario",
    "run_episode",
    "run_streams",
    "run_study",
    "scenario_from_dict",
    "setup_from_scenario",
    "summary_table",
    "verify_scenario",
    "with_overrides",
]
