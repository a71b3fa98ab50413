"""benchmarks/bench_learning.py without torch: TTEnv's observation computed from a tracking
environment's belief against the same quantities computed here from the episode, the
paper's scenario with the ARVI policy, and the setup's pins."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from infoacq.sim.scenario import builtin_scenario
from tests.helpers import load_benchmark

bench = load_benchmark("bench_learning")


def _expected(env: gym.Env, vw: tuple[float, float]) -> np.ndarray:
    """TTEnv's ``[r, α, ṙ, α̇, log det Σ, seen, o_d, o_α]`` written out from the episode: the
    belief predicted one step with the filter's ``A`` and ``W``, in the robot's frame."""
    base = env.unwrapped
    episode = base.episode
    k = episode.k
    x = episode.robot[k]
    setup = base.world.setup(bench.LEARNER_POLICY)
    target = setup.estimators[0].target
    A, W = np.asarray(target.A), np.asarray(target.Q)
    mean = A @ episode.estimate[k, 0]
    Sigma = A @ episode.Sigma[k, 0] @ A.T + W
    d = mean[:2] - x[:2]
    c, s = math.cos(x[2]), math.sin(x[2])
    q = (c * d[0] + s * d[1], -s * d[0] + c * d[1])
    r_dot, alpha_dot = _relative(mean, x, vw)
    seen = float(episode.detected[k - 1, 0]) if k else 0.0
    return np.array(
        [
            math.hypot(*q),
            math.atan2(q[1], q[0]),
            r_dot,
            alpha_dot,
            math.log(np.linalg.det(Sigma)),
            seen,
            10.0,  # the sensor's range: no obstacle on the empty map
            math.pi,
        ]
    )


def _relative(mean: np.ndarray, x: np.ndarray, vw: tuple[float, float]) -> tuple[float, float]:
    from infoacq.envs.ttenv import relative_velocity_polar

    r_dot, alpha_dot = relative_velocity_polar(mean[:2], mean[2:4], x, *vw)
    return float(r_dot), float(alpha_dot)


def test_ttenv_observation_is_ttenvs_vector_of_the_tracking_belief() -> None:
    env = bench.TTEnvObservation(
        gym.make("infoacq/Tracking-v0", scenario="ttenv-v1", policy=bench.LEARNER_POLICY)
    )
    observation, _ = env.reset(seed=3)
    assert env.observation_space.contains(observation)
    space = env.observation_space
    clip = lambda v: np.clip(v, space.low, space.high).astype(np.float32)  # noqa: E731
    np.testing.assert_allclose(observation, clip(_expected(env, (0.0, 0.0))), rtol=1e-5)
    controls = env.unwrapped.world.robot.controls
    for action in (1, 4, 0, 7, 1, 1):
        observation, *_ = env.step(action)
        vw = tuple(float(u) for u in controls[action])
        np.testing.assert_allclose(observation, clip(_expected(env, vw)), rtol=1e-5, atol=1e-6)
        assert env.observation_space.contains(observation)
    assert observation.shape == (8,)


def test_paper_with_arvi_adds_only_the_arvi_policy() -> None:
    paper = builtin_scenario("paper")
    variant = bench.paper_with_arvi()
    assert variant.policy_names == (*paper.policy_names, "arvi")
    for old, new in zip(paper.policies, variant.policies, strict=False):
        assert old == new
    arvi = variant.policies[-1]
    assert (arvi.method, arvi.filter, arvi.horizon, arvi.replan_every) == ("anytime", "uif", 12, 5)
    assert dict(arvi.options) == {
        "initial_epsilon": math.inf,
        "initial_delta": 3.0,
        "time_budget": 0.5,
    }
    assert variant.study == paper.study


def test_setup_pins_torch_and_sb3_and_refuses_the_checkout(tmp_path: Path) -> None:
    commands = bench.setup_commands(tmp_path / "venv")
    install = commands[-1]
    assert "torch==2.13.0" in install and "stable-baselines3==2.9.2" in install
    assert not any(arg == "torch" for command in commands for arg in command)
    with pytest.raises(SystemExit, match="outside the checkout"):
        bench.setup(bench.ROOT / "venv-inside")
