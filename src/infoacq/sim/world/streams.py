"""The random streams of a run: one per draw, each its own child of a seed sequence.

``numpy.random.SeedSequence([study.seed, run_index])`` is spawned into independent streams
for the start state, the target's process noise, a random input schedule, the measurement
noise (standard normals), the initial estimate and the predictor's samples
(:func:`run_streams`). A further target ``i >= 1`` has streams of its own, children of
``SeedSequence([study.seed, run_index, i])`` (:func:`target_streams`); a further robot
``r >= 1`` of a team, children of ``SeedSequence([study.seed, run_index, 0, r])``
(:func:`robot_streams`). Adding a target or a robot leaves the others' draws unchanged.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...errors import ConfigError

__all__ = [
    "RobotStreams",
    "RunStreams",
    "TargetStreams",
    "robot_streams",
    "run_streams",
    "target_streams",
]


class RunStreams(NamedTuple):
    """The independent random streams of one run (children of ``SeedSequence([seed, run])``,
    spawned in this order)."""

    start: np.random.Generator
    process: np.random.Generator
    inputs: np.random.Generator
    measurement: np.random.Generator
    estimate: np.random.Generator
    #: Target trajectories sampled from the predictor's belief (policy ``samples`` and the
    #: re-acquisition search). Spawned last, so the other streams are those of earlier
    #: releases.
    prediction: np.random.Generator


def run_streams(seed: int, run_index: int) -> RunStreams:
    """The streams of run ``run_index`` of a study with master ``seed``.

    Each is ``default_rng`` of one child of ``numpy.random.SeedSequence([seed, run_index])``,
    so runs are independent and reproducible in any order, on any worker.
    """
    if run_index < 0:
        raise ConfigError(f"run_index must be >= 0; got {run_index}")
    children = np.random.SeedSequence([seed, run_index]).spawn(len(RunStreams._fields))
    return RunStreams(*(np.random.default_rng(c) for c in children))


class TargetStreams(NamedTuple):
    """The random streams of one target of a run, spawned in this order: target 0's are the
    run's own (:func:`run_streams`), target ``i >= 1``'s are children of
    ``SeedSequence([seed, run, i])``, so adding a target leaves the others' draws unchanged."""

    process: np.random.Generator
    inputs: np.random.Generator
    measurement: np.random.Generator
    estimate: np.random.Generator


def target_streams(
    seed: int, run_index: int, index: int, run: RunStreams | None = None
) -> TargetStreams:
    """The streams of target ``index`` in run ``run_index``; for target 0, those of ``run``
    (default: :func:`run_streams` of the run)."""
    if index < 0:
        raise ConfigError(f"target_streams needs a target index >= 0; got {index}")
    if index == 0:
        r = run_streams(seed, run_index) if run is None else run
        return TargetStreams(r.process, r.inputs, r.measurement, r.estimate)
    children = np.random.SeedSequence([seed, run_index, index]).spawn(len(TargetStreams._fields))
    return TargetStreams(*(np.random.default_rng(c) for c in children))


class RobotStreams(NamedTuple):
    """The random streams of a further robot ``r >= 1`` of a team in one run (children of
    ``SeedSequence([seed, run, 0, r])``, spawned in this order)."""

    start: np.random.Generator
    measurement: np.random.Generator


def robot_streams(seed: int, run_index: int, index: int) -> RobotStreams:
    """The streams of further robot ``index >= 1`` (``[[robots]]``) in run ``run_index``
    (robot 0 uses the run's own :func:`run_streams`): its random start, and the standard
    normals of its measurements of every target."""
    if index < 1:
        raise ConfigError(f"robot_streams is for further robots, index >= 1; got {index}")
    children = np.random.SeedSequence([seed, run_index, 0, index]).spawn(len(RobotStreams._fields))
    return RobotStreams(*(np.random.default_rng(c) for c in children))
