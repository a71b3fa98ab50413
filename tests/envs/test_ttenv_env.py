"""TTEnv (``infoacq/TTEnv-v1``, ``-v0``): Gymnasium's checker, one step against a direct
transcription of ttenv's step (``coco66/ttenv`` master: ``base.py:69-93``,
``agent_models.py:144-229``, ``belief_tracker.py:44-78``, ``target_tracking.py:189-213``,
``util.py``), collisions, seeded resets and bad input."""

from __future__ import annotations

import copy
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from scipy.stats import norm

import infoacq.envs  # noqa: F401 - registers the environments
from infoacq.envs.ttenv import TTEnv
from infoacq.errors import ConfigError
from tests.models.ttenv_reference import (
    GridMapReference,
    static_step_reference,
    target_step_reference,
)

TAU, Q, V_MAX = 0.5, 0.5, 3.5  # base.py:39, metadata.py:41, metadata.py:32
ACTION_V = [3.0, 2.0, 1.0, 0.0]  # metadata.py:39
ACTION_W = [np.pi / 2, 0.0, -np.pi / 2]  # metadata.py:40
R_SD = (0.2, 0.01)  # metadata.py:28-29


def _make(env_id: str) -> TTEnv:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # "-v0 is out of date"
        env = gym.make(env_id).unwrapped
    assert isinstance(env, TTEnv)
    return env


@pytest.mark.parametrize("env_id", ["infoacq/TTEnv-v1", "infoacq/TTEnv-v0"])
def test_check_env_passes(env_id: str) -> None:
    check_env(_make(env_id), skip_render_check=True)


# -- ttenv's step, transcribed ------------------------------------------------------------


def _wrap_around(a: float) -> float:
    if a >= np.pi:
        return a - 2 * np.pi
    if a < -np.pi:
        return a + 2 * np.pi
    return a


def _se2_dynamics(x: np.ndarray, dt: float, u: tuple[float, float]) -> np.ndarray:
    tw = dt * u[1]
    if abs(tw) < 0.001:
        diff = np.array([dt * u[0] * np.cos(x[2] + tw / 2), dt * u[0] * np.sin(x[2] + tw / 2), tw])
    else:
        diff = np.array(
            [
                u[0] / u[1] * (np.sin(x[2] + tw) - np.sin(x[2])),
                u[0] / u[1] * (np.cos(x[2]) - np.cos(x[2] + tw)),
                tw,
            ]
        )
    new = x + diff
    new[2] = _wrap_around(new[2])
    return new


def _polar(p: np.ndarray, a: np.ndarray) -> tuple[float, float]:
    c, s = np.cos(a[2]), np.sin(a[2])
    d = np.matmul(np.array([[c, s], [-s, c]]), p[:2] - a[:2])
    return float(np.sqrt(np.sum(d**2))), float(np.arctan2(d[1], d[0]))


def _rot_dot(p: np.ndarray, pd: np.ndarray, th: float, w: float) -> np.ndarray:
    c, s = np.cos(th), np.sin(th)
    return np.array(
        [
            (-s * p[0] + c * p[1]) * w + c * pd[0] + s * pd[1],
            (-c * p[0] - s * p[1]) * w - s * pd[0] + c * pd[1],
        ]
    )


def _rel_vel_polar(
    pt: np.ndarray, vt: np.ndarray, a: np.ndarray, v: float, w: float
) -> list[float]:
    th = a[2]
    if w < 0.001:
        base = np.array([v * np.cos(th + w / 2), v * np.sin(th + w / 2)])
    else:
        base = np.array(
            [v / w * (np.sin(th + w) - np.sin(th)), v / w * (np.cos(th) - np.cos(th + w))]
        )
    c, s = np.cos(th), np.sin(th)
    q = np.matmul(np.array([[c, s], [-s, c]]), pt - a[:2])
    qd = _rot_dot(pt, vt, th, w) - _rot_dot(a[:2], base, th, w)
    r2 = q[0] ** 2 + q[1] ** 2
    return [(q[0] * qd[0] + q[1] * qd[1]) / np.sqrt(r2), (q[0] * qd[1] - qd[0] * q[1]) / r2]


def _reference_step(
    x: np.ndarray,
    truth: np.ndarray,
    mean: np.ndarray,
    cov: np.ndarray,
    action: int,
    rng: np.random.Generator,
) -> dict[str, object]:
    """ttenv's ``step`` (``base.py:69-93``) of v1 (4-state target) or v0 (2-state) with the
    draws taken from ``rng`` in the environment's order."""
    n = len(truth)
    ref = GridMapReference(None, (0.0, 0.0), (101.0, 101.0), 0.5, 1.0)  # maps/empty.yaml
    v, w = ACTION_V[action // 3], ACTION_W[action % 3]
    new = _se2_dynamics(x, TAU, (v, w))
    is_col = ref.is_collision(new[:2])
    if is_col or np.linalg.norm(new[:2] - truth[:2]) < 1.0:
        new[:2] = x[:2]
    x = np.clip(new, [0.0, 0.0, -np.pi], [101.0, 101.0, np.pi])
    if n == 4:
        eps = rng.standard_normal(6)
        Wm = Q * np.block(
            [
                [TAU**3 / 3 * np.eye(2), TAU**2 / 2 * np.eye(2)],
                [TAU**2 / 2 * np.eye(2), TAU * np.eye(2)],
            ]
        )
        A = np.block([[np.eye(2), TAU * np.eye(2)], [np.zeros((2, 2)), np.eye(2)]])
        truth = target_step_reference(
            truth,
            ref,
            TAU,
            Q,
            V_MAX,
            V_MAX,
            np.linalg.cholesky(Wm) @ eps[:4],
            lambda: float(eps[4]),
            lambda: float(norm.cdf(eps[5])),
        )
        lo = np.array([0.0, 0.0, -V_MAX, -V_MAX])
        hi = np.array([101.0, 101.0, V_MAX, V_MAX])
    else:
        Wm = Q * TAU**3 / 3 * np.eye(2)  # target_tracking.py:130-135
        A = np.eye(2)
        truth = static_step_reference(truth, ref, np.linalg.cholesky(Wm) @ rng.standard_normal(2))
        lo, hi = np.array([0.0, 0.0]), np.array([101.0, 101.0])
    r, alpha = _polar(truth, x)
    observed = r <= 10.0 and abs(alpha) <= 120 / 2 / 180 * np.pi
    if observed:
        z = np.array([r, alpha]) + np.array(R_SD) * rng.standard_normal(2)
        r_pred, alpha_pred = _polar(mean, x)
        d = mean[:2] - x[:2]
        H = np.zeros((2, n))
        H[:, :2] = np.array([[d[0], d[1]], [-d[1] / r_pred, d[0] / r_pred]]) / r_pred
        nu = z - np.array([r_pred, alpha_pred])
        nu[1] = _wrap_around(nu[1])
        S = H @ cov @ H.T + np.diag(np.square(R_SD))
        K = cov @ H.T @ np.linalg.inv(S)
        cov = (np.eye(n) - K @ H) @ cov
        mean = np.clip(mean + K @ nu, lo, hi)
    reward = 0.1 * -np.log(np.linalg.det(cov))
    if is_col:
        reward = min(0.0, reward) - 1.0
    mean = np.clip(A @ mean, lo, hi)
    cov = A @ cov @ A.T + Wm
    rb, ab = _polar(mean, x)
    obs = [rb, ab]
    if n == 4:
        obs += _rel_vel_polar(mean[:2], mean[2:], x, v, w)
    obs += [np.log(np.linalg.det(cov)), float(observed)]
    o = ref.get_closest_obstacle(x, fov=120 / 180 * np.pi, r_max=10)
    obs += [10.0, np.pi] if o is None else list(o)
    return {
        "x": x,
        "truth": truth,
        "mean": mean,
        "cov": cov,
        "reward": reward,
        "obs": obs,
        "col": is_col,
        "seen": observed,
    }


CASES = {
    # the target in view, the robot turning left
    "detected": ([50.5, 50.5, 0.1], [56.0, 51.0, 1.0, 0.5], [55.0, 50.0, 0.5, 0.2], 0),
    # the end point beyond the wall's margin: position kept, heading taken, penalty
    "collision": ([2.0, 50.0, np.pi - 0.05], [8.0, 52.0, 0.0, 1.0], [7.0, 52.5, 0.0, 0.5], 2),
    # the step would end within 1 m of the true target
    "target margin": ([50.0, 50.0, 0.0], [51.6, 50.0, 0.0, 0.0], [52.0, 50.0, 0.0, 0.0], 1),
    # the target behind the robot, turning right (vw_to_xydot's straight branch)
    "missed": ([30.0, 30.0, 0.0], [25.0, 31.0, -0.5, 0.0], [24.0, 31.0, 0.0, 0.0], 5),
}


@pytest.mark.parametrize("version", ["v1", "v0"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_one_step_matches_a_transcription_of_ttenv(case: str, version: str) -> None:
    x0, truth0, mean0, action = CASES[case]
    n = 4 if version == "v1" else 2
    x = np.array(x0, dtype=float)
    truth, mean = np.array(truth0[:n], dtype=float), np.array(mean0[:n], dtype=float)
    env = _make(f"infoacq/TTEnv-{version}")
    env.reset(seed=3)
    cov = np.array(
        [[4.0, 0.5, 0.2, 0.0], [0.5, 3.0, 0.0, 0.1], [0.2, 0.0, 1.0, 0.0], [0.0, 0.1, 0.0, 1.5]]
    )[:n, :n]
    env._x, env._truth, env._mean, env._cov = x.copy(), [truth.copy()], [mean.copy()], [cov.copy()]
    ref = _reference_step(x, truth, mean, cov, int(action), copy.deepcopy(env.np_random))
    obs, reward, terminated, truncated, info = env.step(int(action))
    tol = {"rtol": 0, "atol": 1e-9}
    np.testing.assert_allclose(env._x, ref["x"], **tol)
    np.testing.assert_allclose(info["truth"][0], ref["truth"], **tol)
    np.testing.assert_allclose(info["estimate"][0], ref["mean"], **tol)
    np.testing.assert_allclose(info["covariance"][0], ref["cov"], **tol)
    assert reward == pytest.approx(ref["reward"], abs=1e-9)
    expected = np.clip(np.array(ref["obs"]), env.observation_space.low, env.observation_space.high)
    np.testing.assert_allclose(obs, expected.astype(np.float32), rtol=1e-6, atol=1e-5)
    assert info["collisions"] == int(bool(ref["col"])) == int(case == "collision")
    assert bool(info["detected"][0]) == ref["seen"] == (case in ("detected", "target margin"))
    assert not terminated and not truncated


def _sampler_reference(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``get_init_pose_random`` on the empty map (``base.py:142-194``) with METADATA_v1's
    ranges (``metadata.py:33-36``): the robot's pose and the target's position."""

    def gen_rand_pose(frame, rmin, rmax, amin, amax):  # type: ignore[no-untyped-def]
        if amax < amin:
            amax += 2 * np.pi
        ang = _wrap_around(rng.random() * (amax - amin) + amin)
        r = rng.random() * (rmax - rmin) + rmin
        c, s = np.cos(frame[2]), np.sin(frame[2])
        xy = np.array([[c, -s], [s, c]]) @ np.array([r * np.cos(ang), r * np.sin(ang)])
        return np.array([xy[0] + frame[0], xy[1] + frame[1], ang + frame[2]])

    agent = np.array([50.5, 50.5, rng.random() * 2 * np.pi - np.pi])
    belief = gen_rand_pose(agent, 5.0, 20.0, -np.pi, np.pi)
    target = gen_rand_pose(belief, 0.0, 20.0, -np.pi / 2, np.pi / 2)
    return agent, target[:2]


def test_collisions_are_counted_and_cost_one() -> None:
    env = _make("infoacq/TTEnv-v1")
    env.reset(seed=0)
    env._x = np.array([1.5, 50.0, np.pi])  # facing the west wall, 0.5 m inside its margin
    rewards = [float(env.step(1)[1]) for _ in range(3)]  # 3 m/s straight on
    info = env.step(1)[4]
    assert info["collisions"] == 4
    assert all(r <= -1.0 for r in rewards)
    np.testing.assert_array_equal(env._x[:2], [1.5, 50.0])


def test_reset_is_seeded_and_episodes_truncate_at_100() -> None:
    env = _make("infoacq/TTEnv-v1")
    runs = []
    for _ in range(2):
        obs, info = env.reset(seed=11)
        steps = [env.step(k % 12) for k in range(100)]
        runs.append((obs, info["truth"], [s[0] for s in steps], [s[1] for s in steps]))
        assert [s[3] for s in steps] == [False] * 99 + [True]
        assert not any(s[2] for s in steps)
    for a, b in zip(runs[0], runs[1], strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    other = env.reset(seed=12)[1]["truth"]
    assert not np.array_equal(other, runs[0][1])


def test_the_start_follows_ttenvs_sampler() -> None:
    env = _make("infoacq/TTEnv-v1")
    for seed in range(30):
        info = env.reset(seed=seed)[1]
        agent, target = _sampler_reference(gym.utils.seeding.np_random(seed)[0])
        np.testing.assert_array_equal(env._x, agent)
        np.testing.assert_allclose(info["truth"][0][:2], target, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(info["truth"][0][2:], [0.0, 0.0])


@pytest.mark.parametrize("action", [12, -1, 1.5, "1"])
def test_an_action_outside_the_space_raises(action: object) -> None:
    env = _make("infoacq/TTEnv-v1")
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="action"):
        env.step(action)  # type: ignore[arg-type]


def test_a_step_before_reset_or_after_the_episode_raises() -> None:
    env = _make("infoacq/TTEnv-v1")
    with pytest.raises(ConfigError, match="reset"):
        env.step(0)
    env.reset(seed=0)
    for _ in range(100):
        env.step(10)
    with pytest.raises(ConfigError, match="ended"):
        env.step(10)


def test_a_scenario_without_a_ttenv_target_is_refused() -> None:
    with pytest.raises(ConfigError, match="ttenv"):
        TTEnv(scenario="paper")


def test_relative_speed_uses_ttenvs_vw_quirk() -> None:
    from infoacq.envs.ttenv import vw_to_xydot

    left = math.hypot(*vw_to_xydot(1.0, math.pi / 2, 0.3))
    right = math.hypot(*vw_to_xydot(1.0, -math.pi / 2, 0.3))
    assert right == pytest.approx(1.0, abs=1e-15)
    assert left == pytest.approx(2 * math.sin(math.pi / 4) / (math.pi / 2), abs=1e-15)


# -- ttenv's evaluation metrics -------------------------------------------------------------


def _grid_env(tmp_path: object) -> TTEnv:
    """``TTEnv-v1`` on a 20 m grid with an outer wall and blocks (ttenv's obstacle maps are
    not shipped): the scenario ``ttenv-v1`` with a ``[map]`` in place of the box."""
    from importlib import resources
    from pathlib import Path

    folder = Path(str(tmp_path))
    rng = np.random.default_rng(5)
    grid = np.zeros((100, 100), dtype=bool)
    grid[:3], grid[-3:], grid[:, :3], grid[:, -3:] = True, True, True, True
    for _ in range(5):
        r, c = rng.integers(10, 80, 2)
        grid[r : r + 12, c : c + 8] = True
    grid[45:55, 45:55] = False  # free around the centre, where y0 is
    np.save(folder / "grid.npy", grid)
    text = (resources.files("infoacq") / "scenarios" / "ttenv-v1.toml").read_text("utf-8")
    lines = [
        line
        for line in text.splitlines()
        if not line.startswith(("box =", "cell_size =", "y0 =", "estimate ="))
    ]
    text = "\n".join(lines).replace(
        "[target]\n", "[target]\ny0 = [10.0, 10.0, 0.0, 0.0]\nestimate = [11.0, 10.0, 0.0, 0.0]\n"
    )
    text += '\n[map]\nfile = "grid.npy"\nresolution = 0.2\norigin = [0.0, 0.0]\n'
    (folder / "grid.toml").write_text(text, encoding="utf-8")
    return TTEnv(str(folder / "grid.toml"))


def _episode(env: TTEnv, seed: int, actions: np.ndarray) -> tuple[list[dict], dict]:
    info = env.reset(seed=seed)[1]
    infos = [info]
    poses = [env._x.copy()]
    for a in actions:
        info = env.step(int(a))[4]
        infos.append(info)
        poses.append(env._x.copy())
    return [dict(i, pose=p) for i, p in zip(infos, poses, strict=True)], info["metrics"]


def test_the_normalised_logdet_is_zero_exactly_without_a_detection() -> None:
    """ttenv's lower bound is the episode that never measures (``util.py:168-192``): such an
    episode scores exactly 0, and any detection scores more (an update shrinks ``Σ`` and
    the prediction keeps the order)."""
    env = _make("infoacq/TTEnv-v1")
    zero = some = 0
    for seed in range(8):
        # turning on the spot (action 9) sweeps the view round; standing (10) rarely sees
        infos, metrics = _episode(env, seed, np.full(100, 9 if seed % 2 else 10))
        detected = any(bool(i["detected"].any()) for i in infos)
        if detected:
            assert metrics["nlogdetcov_normalised"] > 0.0
            some += 1
        else:
            assert metrics["nlogdetcov_normalised"] == 0.0
            zero += 1
        # the sum of the predicted covariances that info shows (steps 1..100)
        total = sum(-math.log(np.linalg.det(i["covariance"][0])) for i in infos[1:])
        assert metrics["nlogdetcov"] == pytest.approx(total, rel=1e-12)
        assert metrics["collisions"] == infos[-1]["collisions"]
        seen = np.array([bool(i["detected"][0]) for i in infos])
        assert metrics["detected_fraction"] == pytest.approx(seen.mean(), abs=1e-15)
    assert zero > 0 and some > 0


def test_the_recovery_rate_uses_the_flags_ttenvs_evaluation_records() -> None:
    """The flags of the reset and of steps 1..99 (recorded before each step), each loss
    (a detection, then a miss) counted as recovered if a detection follows."""
    env = _make("infoacq/TTEnv-v1")
    checked = 0
    for seed in range(8):
        infos, metrics = _episode(env, seed, np.full(100, 9))  # turning on the spot
        flags = [bool(i["detected"][0]) for i in infos[:100]]
        losses = [t for t in range(1, 100) if flags[t - 1] and not flags[t]]
        if not losses:
            assert math.isnan(metrics["recovery_rate"])
            continue
        recovered = [any(flags[t + 1 :]) for t in losses]
        assert metrics["recovery_rate"] == pytest.approx(np.mean(recovered), abs=1e-15)
        checked += len(losses) > 1
    assert checked > 0  # episodes with several losses
    # the last step's flag is not in the history: scripted detections show it
    for script, want in (([True] * 100 + [False], math.nan), ([True] + [False] * 99 + [True], 0.0)):
        flags = iter(script)
        env._observe_and_update = lambda f=flags: np.array([next(f)])  # type: ignore[method-assign]
        env.reset(seed=0)
        for _ in range(100):
            info = env.step(9)[4]
        got = info["metrics"]["recovery_rate"]
        assert (math.isnan(got) and math.isnan(want)) or got == want


def test_the_visit_ratio_is_ttenvs_on_a_grid_map(tmp_path: object) -> None:
    """The visit map of a transcription of ttenv's ``update_visit_freq_map``
    (``map_utils.py:192-219``), fed the episode's poses after each step with
    ``observed = any(detected)`` (``target_tracking.py:211-213``), reset after the reset
    (``eval_anytime_planner.py:129``); the ratio ``sum(visit_map > 0) / sum(map == 0)``."""
    env = _grid_env(tmp_path)
    assert env.map.grid is not None
    ref = GridMapReference(env.map.grid, env.map.lower, env.map.upper, 0.2, 1.0)
    rng = np.random.default_rng(2)
    observed_steps = 0
    for seed in range(4):
        infos, metrics = _episode(env, seed, rng.integers(12, size=100))
        ref.reset_visit_map()
        for i in infos[1:]:
            observed = bool(np.mean(i["detected"]))
            observed_steps += observed
            ref.update_visit_freq_map(i["pose"], observed=observed)
        want = np.sum(ref.visit_map > 0) / np.sum(ref.map == 0)
        assert metrics["visit_ratio"] == pytest.approx(want, abs=1e-15)
        assert 0 < metrics["visit_ratio"] < 1
    env.reset(seed=0)
    assert env.visit_ratio() == 0.0  # reset clears the map


def test_the_visit_ratio_is_refused_without_a_grid() -> None:
    env = _make("infoacq/TTEnv-v1")
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="grid map only"):
        env.visit_ratio()
    for _ in range(100):
        info = env.step(10)[4]
    assert "visit_ratio" not in info["metrics"]


def test_ttenv_metrics_scores_the_episodes_an_agent_drives() -> None:
    from infoacq.envs import RandomAgent, ttenv_metrics

    env = gym.make("infoacq/TTEnv-v1")
    result = ttenv_metrics(RandomAgent(seed=4), env, [3, 5])
    agent = RandomAgent(seed=4)
    base = env.unwrapped
    for e, seed in enumerate((3, 5)):
        base.reset(seed=seed)
        agent.reset(base)
        total = 0.0
        for _ in range(100):
            _, reward, _, _, info = base.step(agent.act(None))
            total += float(reward)
        assert result.returns[e] == total
        for name, value in info["metrics"].items():
            np.testing.assert_array_equal(result.metrics[name][e], value)
    assert result.runs == (3, 5)
    assert result.summary["collisions"] == pytest.approx(np.mean(result.metrics["collisions"]))
    with pytest.raises(ConfigError, match="TTEnv"):
        ttenv_metrics(RandomAgent(seed=0), gym.make("infoacq/Tracking-v0", scenario="small"), 1)


def _grid_world() -> object:
    from infoacq.models import ObstacleMap
    from infoacq.models.ttenv_map import TTEnvMap

    grid = np.zeros((100, 100), dtype=bool)
    grid[40:60, 20:80] = True  # a wall across the middle of a 50 m room (0.5 m cells)
    grid[:2], grid[-2:], grid[:, :2], grid[:, -2:] = True, True, True, True
    return TTEnvMap.of(ObstacleMap(grid=grid, resolution=0.5, origin=(0.0, 0.0)), 1.0)


@pytest.mark.parametrize("name", ["random", "tracking", "discovery", "navigation", "multi"])
def test_each_start_set_draws_within_its_ranges_and_its_line_of_sight_rule(name: str) -> None:
    """ttenv's named sets (``metadata.py:69-109``): distances robot → belief and belief →
    target in the set's ranges, both off the walls, and hidden from the robot (``blocked``
    True) or seen by it (False) by ttenv's line-of-sight test."""
    from infoacq.envs.ttenv import START_SETS, sample_start
    from infoacq.models.ttenv_map import is_blocked, is_collision

    world, ranges = _grid_world(), START_SETS[name]
    rng = np.random.default_rng(3)
    for _ in range(40):
        robot, beliefs, targets = sample_start(rng, world, 2, ranges)
        for b, t in zip(beliefs, targets, strict=True):
            a2b, b2t = np.hypot(*(b - robot[:2])), np.hypot(*(t - b))
            assert ranges.lin_a2b[0] <= a2b <= ranges.lin_a2b[1]
            assert ranges.lin_b2t[0] <= b2t <= ranges.lin_b2t[1]
            assert not is_collision(world, b) and not is_collision(world, t)
            if ranges.blocked is not None:
                assert is_blocked(world, robot[:2], b) == ranges.blocked
                assert is_blocked(world, robot[:2], t) == ranges.blocked


def test_a_start_set_sets_the_targets_speed_limit_and_noise() -> None:
    env = TTEnv(start_set="tracking")  # target_speed_limit 3.2, const_q 0.5
    assert env.scenario.targets[0].max_speed == 3.2 and env.scenario.targets[0].q == 0.5
    assert float(env.targets[0].max_speed) == 3.2
    moved = TTEnv(start_set="multi", overrides={"target.q": 0.1})  # overrides come last
    assert moved.scenario.targets[0].q == 0.1 and moved.scenario.targets[0].max_speed == 1.0
    v0 = gym.make("infoacq/TTEnv-v0", start_set="discovery").unwrapped
    assert v0.scenario.targets[0].q == 0.2  # the static target has no speed limit
    with pytest.raises(ConfigError, match=r"^start_set: unknown set 'hard'; choose one of random"):
        TTEnv(start_set="hard")


@pytest.mark.parametrize("name", ["tracking", "navigation"])
def test_check_env_passes_with_a_start_set(name: str) -> None:
    """On the shipped empty box ``blocked`` is ignored (ttenv's rule without a grid)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(gym.make("infoacq/TTEnv-v1", start_set=name).unwrapped)
