"""A scenario's world: its models, the random draws of each run and the study's setups.

The factory of :class:`~infoacq.sim.config.scenario.Scenario` (which is data only):

* :mod:`.models` — the models of a scenario: :func:`robot_model`, :func:`sensor_model`,
  :func:`target_model`, :func:`target_models`, :func:`target_position`, :func:`regions`,
  :func:`obstacle_map`, :func:`template_state`, :func:`true_start` and
  :func:`check_runnable`;
* :mod:`.streams` — the independent random streams of a run (:func:`run_streams`,
  :func:`target_streams`, :func:`robot_streams`);
* :mod:`.starts` — the per-run draws before the episode: :func:`start_state`,
  :func:`draw_start`, :func:`initial_estimate`, and :func:`check_starts_unblocked` (no run
  starts a robot the obstacles trap);
* :mod:`.world` — :class:`World`, built once per study (:func:`build_world`), the draw of a
  run (:class:`EpisodeWorld`) and the planning problems (:func:`initial_problem`,
  :func:`problem_at`).

Layering: the configuration's data modules (schema, sections, policies, scenario) come
below this package; the configuration's stages (feasibility, estimate, validation,
loading) build on it.
"""

from .models import (
    check_runnable,
    obstacle_map,
    regions,
    robot_model,
    sensor_model,
    target_model,
    target_models,
    target_position,
    template_state,
    true_start,
)
from .starts import START_TRIES, check_starts_unblocked, draw_start, initial_estimate, start_state
from .streams import (
    RobotStreams,
    RunStreams,
    TargetStreams,
    robot_streams,
    run_streams,
    target_streams,
)
from .world import (
    EpisodeWorld,
    PolicySetup,
    TargetDraw,
    World,
    build_world,
    episode_world,
    initial_problem,
    problem_at,
    tracked_targets,
)

__all__ = [
    "START_TRIES",
    "EpisodeWorld",
    "PolicySetup",
    "RobotStreams",
    "RunStreams",
    "TargetDraw",
    "TargetStreams",
    "World",
    "build_world",
    "check_runnable",
    "check_starts_unblocked",
    "draw_start",
    "episode_world",
    "initial_estimate",
    "initial_problem",
    "obstacle_map",
    "problem_at",
    "regions",
    "robot_model",
    "robot_streams",
    "run_streams",
    "sensor_model",
    "start_state",
    "target_model",
    "target_models",
    "target_position",
    "target_streams",
    "template_state",
    "tracked_targets",
    "true_start",
]
