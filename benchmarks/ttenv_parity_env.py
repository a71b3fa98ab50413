"""The ttenv port's environments against ttenv's own: ``infoacq/TTEnv-v1`` (``-v0``) and
ttenv's ``TargetTracking-v1`` (``-v0``) on one of ttenv's maps, from the same starts with the
same actions, step by step and in distribution, and their speed.

ttenv (``coco66/ttenv``, master ``ebfac1f``) needs the legacy ``gym`` (< 0.26), so it runs in
a separate virtual environment, called as a subprocess (CI never installs it), as in
``benchmarks/ttenv_parity_models.py`` (whose docstring says how to make the checkout and the
venv). ttenv has no licence: its maps are read from the checkout and converted on the fly
(``scripts/convert_ttenv_maps.py``'s conversion) into a temporary folder.

Run::

    python benchmarks/ttenv_parity_env.py --ttenv-src ttenv-src --ttenv-python ttenv-venv/bin/python

The defaults make ttenv run about 2,300 v1 and 4,300 v0 steps plus the timed ones (its side
is the slow one: about 20 v1 and 75 v0 steps/s on ``obstacles02`` on an idle core, 4 on its
101 m empty map), the port 40,000 steps beside them: about 5 minutes on an idle two-core
machine, several times that on a loaded one. ``--episodes``, ``--ttenv-episodes``,
``--injected`` and ``--repeats`` scale it; ``--map`` picks another of ttenv's maps
(``obstacles02`` by default: a grid, so the visit ratio is defined). Three parts, for v1
and v0:

1. **Injected** (``--injected`` episodes): the port's episode (its random start and its
   draws, recorded) replayed in ttenv: the same start (``reset(init_pose_list=...)``), the
   same actions (a seeded random sequence) and the same noise (the port's target and
   measurement draws, injected into ttenv's ``np.random``). Printed: the steps compared,
   the steps whose detection flags and collision counts agree, and the largest per-step
   difference of the robot pose, the true target, the belief mean and covariance, the
   observation vector (ttenv's clipped to the port's box, as float32) and the reward, over
   the steps up to the first disagreement of a detection flag (after it the two beliefs
   differ by a whole update).
2. **Distribution** (``--episodes`` port and ``--ttenv-episodes`` ttenv episodes per policy):
   each side with its own random streams (the port: ``reset(seed=e)``; ttenv:
   ``np.random.seed(e)``), actions from ``np.random.RandomState(1000 + e).randint(12, 100)``
   (``random``) or a fixed pattern (``scripted``: four steps at 3 m/s straight on, one left
   turn at 3 m/s, repeated); per-episode statistics: the sum of rewards, the normalised
   −log det of ttenv's evaluation (``TTEnv.metrics()``; on ttenv's side its own formula,
   ``util.get_nlogdetcov_bounds``), the collisions, the fraction of the reset and steps
   with a detection, the mean true target speed (v0: the mean step length over τ) and the
   visit ratio. Printed per statistic: both means, the difference of means with a 95 %
   Welch interval and the two-sample Kolmogorov-Smirnov p-value.
3. **Speed**: ``env.step`` of both (random actions, resets not timed), steps/s, the median
   of ``--repeats`` repeats of 300 steps each, one side after the other.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

import infoacq.envs.ttenv as ttenv_module
from infoacq.envs import TTEnv

STEPS = 100  # ttenv/__init__.py:31,57
TAU = 0.5  # base.py:39
R_SD = (0.2, 0.01)  # metadata.py:28-29
SCRIPTED = [1, 1, 1, 1, 0] * 20  # (3 m/s, 0), four times, then (3 m/s, pi/2): base.py:29-33
STATS = ("reward sum", "normalised -logdet", "collisions", "detected fraction",
         "target speed", "visit ratio")  # fmt: skip
TIMED_STEPS = 300

# Runs in ttenv's environment: reads a JSON request on stdin, answers JSON on stdout.
_TTENV_SIDE = r"""
import json, sys, time, warnings
warnings.filterwarnings("ignore")
import yaml as _yaml
_load = _yaml.load
_yaml.load = lambda stream, Loader=_yaml.FullLoader: _load(stream, Loader=Loader)
import numpy as np
import ttenv
from ttenv import agent_models, base
from ttenv.util import get_nlogdetcov_bounds

req = json.load(sys.stdin)
out = {}

def make(version):
    env = ttenv.make("TargetTracking-" + version, map_name=req["map"], num_targets=1,
                     is_training=False)
    return env, env.env

def per_target(version):
    return 6 if version == "v1" else 4

def episode_stats(env, core, version, actions, obs):
    n = per_target(version)
    if core.MAP.map is not None:
        core.MAP.reset_visit_map()
    lb, ub = get_nlogdetcov_bounds(core.target_init_cov * np.eye(core.target_dim),
                                   core.targetA, core.target_noise_cov, 100)
    total, rewards, seen, speed = 0.0, 0.0, [obs[n - 1]], []
    previous = np.array(core.targets[0].state[:2])
    for a in actions:
        obs, r, done, info = env.step(int(a))
        total += -obs[n - 2]
        rewards += r
        seen.append(obs[n - 1])
        state = np.array(core.targets[0].state)
        if version == "v1":
            speed.append(float(np.hypot(*state[2:4])))
        else:
            speed.append(float(np.hypot(*(state[:2] - previous)) / core.sampling_period))
        previous = state[:2]
    visit = (float(np.sum(core.MAP.visit_map > 0) / np.sum(core.MAP.map == 0))
             if core.MAP.map is not None else float("nan"))
    return [float(rewards), float((total - lb) / (ub - lb)), float(core.num_collisions),
            float(np.mean(seen)), float(np.mean(speed)), visit]

def distribution(version, episodes, policy):
    env, core = make(version)
    rows = []
    for e in range(episodes):
        np.random.seed(e)
        actions = (np.random.RandomState(1000 + e).randint(12, size=100) if policy == "random"
                   else req["scripted"])
        obs = env.reset()
        rows.append(episode_stats(env, core, version, actions, obs))
    return rows

class _Queue:
    def __init__(self):
        self.items, self.starved = [], 0
    def take(self, shape):
        if self.items:
            return self.items.pop(0)
        self.starved += 1
        return np.zeros(shape) if shape else 0.0
class _Random:
    def __init__(self, queue): self.q = queue
    def multivariate_normal(self, mean, cov): return np.array(self.q.take(len(mean)))
    def normal(self, loc, scale): return self.q.take(0)
    def random(self, *a): return self.q.take(0)
class _Np:
    def __init__(self, queue): self.random = _Random(queue)
    def __getattr__(self, name): return getattr(np, name)

def _list(x):
    return np.asarray(x, dtype=float).tolist()

def injected(version, episodes):
    motion, sensing = _Queue(), _Queue()
    real = agent_models.np, base.np
    agent_models.np, base.np = _Np(motion), _Np(sensing)
    try:
        env, core = make(version)
        n = per_target(version)
        runs = []
        for ep in episodes:
            sensing.items = list(ep["reset_noise"])
            core.reset_num = 0  # base.py:110-114: the list's next entry
            obs = env.reset(init_pose_list=[ep["start"]])
            record = [dict(x=_list(core.agent.state), truth=_list(core.targets[0].state),
                           mean=_list(core.belief_targets[0].state),
                           cov=_list(core.belief_targets[0].cov), obs=list(map(float, obs)),
                           reward=0.0, seen=bool(obs[n - 1]), col=0)]
            for a, draws, noise in zip(ep["actions"], ep["motion"], ep["noise"]):
                motion.items, sensing.items = list(draws), list(noise)
                obs, r, done, info = env.step(int(a))
                record.append(dict(x=_list(core.agent.state),
                                   truth=_list(core.targets[0].state),
                                   mean=_list(core.belief_targets[0].state),
                                   cov=_list(core.belief_targets[0].cov),
                                   obs=list(map(float, obs)), reward=float(r),
                                   seen=bool(obs[n - 1]), col=int(core.num_collisions)))
            runs.append(record)
        return {"runs": runs, "starved": motion.starved + sensing.starved}
    finally:
        agent_models.np, base.np = real

def timing(version, repeats, steps):
    env, core = make(version)
    rates = []
    for rep in range(repeats):
        np.random.seed(rep)
        actions = np.random.RandomState(2000 + rep).randint(12, size=steps)
        env.reset()
        spent = 0.0
        for k, a in enumerate(actions):
            t0 = time.perf_counter()
            obs, r, done, info = env.step(int(a))
            spent += time.perf_counter() - t0
            if done:
                env.reset()
        rates.append(steps / spent)
    return rates

for version, job in req["jobs"]:
    if job["kind"] == "distribution":
        out[version + "/" + job["policy"]] = distribution(version, job["episodes"], job["policy"])
    elif job["kind"] == "injected":
        out[version + "/injected"] = injected(version, job["episodes"])
    else:
        out[version + "/timing"] = timing(version, job["repeats"], job["steps"])
json.dump(out, sys.stdout)
"""


def _start_ttenv(python: str, src: Path, request: dict[str, Any]) -> subprocess.Popen[str]:
    """ttenv's side (the script above) started on ``request``; read it with :func:`_answer`."""
    proc = subprocess.Popen(
        [python, "-W", "ignore", "-c", _TTENV_SIDE],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(src)},
    )
    assert proc.stdin is not None
    proc.stdin.write(json.dumps(request))
    proc.stdin.close()
    return proc


def _answer(proc: subprocess.Popen[str]) -> dict[str, Any]:
    assert proc.stdout is not None and proc.stderr is not None
    text, err = proc.stdout.read(), proc.stderr.read()
    if proc.wait():
        lines = err.strip().splitlines() or ["(no message)"]
        raise SystemExit(f"ttenv failed: {lines[-1]}")
    return dict(json.loads(text))


# -- the port's side ------------------------------------------------------------------------


def _scenarios(src: Path, name: str, folder: Path) -> dict[str, Path]:
    """``ttenv-v1``/``ttenv-v0`` on ttenv's map ``name`` (converted from the checkout into
    ``folder``): the shipped scenarios with its ``[map]`` (or its box) in place of theirs."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))
    from convert_ttenv_maps import convert  # the script's conversion, not a copy

    grid, keys = convert(name, src / "ttenv" / "maps")
    out = {}
    for version in ("v1", "v0"):
        text = (
            Path(ttenv_module.__file__).parent.parent / "scenarios" / f"ttenv-{version}.toml"
        ).read_text(encoding="utf-8")
        kept = [
            line
            for line in text.splitlines()
            if not line.startswith(("box =", "cell_size =", "y0 =", "estimate ="))
        ]
        body = "\n".join(kept)
        if grid is None:  # an empty map: its box
            box = [line for line in keys.splitlines() if line.startswith(("box", "cell_size"))]
            lo = [float(v) for v in box[0].split("[")[1].split(",")[:2]]
            body = body.replace("[target]\n", "[target]\n" + "\n".join(box) + "\n", 1)
        else:
            np.save(folder / f"{name}.npy", grid)
            lo = [0.0, 0.0]
            body += "\n" + keys.split("\n", 1)[1]
        free = _free_point(grid, lo)
        pad = ", 0.0, 0.0" if version == "v1" else ""
        body = body.replace(
            "[target]\n",
            f"[target]\ny0 = [{free[0]}, {free[1]}{pad}]\nestimate = [{free[0]}, {free[1]}{pad}]\n",
            1,
        )
        path = folder / f"ttenv-{version}-{name}.toml"
        path.write_text(body, encoding="utf-8")
        out[version] = path
    return out


def _free_point(grid: np.ndarray | None, lower: list[float]) -> tuple[float, float]:
    """A point 2 m or more from any occupied cell (the scenario's ``y0``; the environment
    draws its own starts)."""
    if grid is None:
        return lower[0] + 5.0, lower[1] + 5.0
    from scipy.ndimage import distance_transform_edt

    clear = distance_transform_edt(~grid) * 0.2  # ttenv's grid maps have 0.2 m cells
    row, col = np.unravel_index(int(np.argmax(clear)), grid.shape)
    return lower[0] + (col + 0.5) * 0.2, lower[1] + (row + 0.5) * 0.2


class _Recorder:
    """The environment's generator, its normal draws recorded (the start's uniforms pass)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.normals: list[np.ndarray] = []

    def random(self, *args: Any) -> Any:
        return self.rng.random(*args)

    def standard_normal(self, n: int) -> np.ndarray:
        draw = self.rng.standard_normal(n)
        self.normals.append(draw.copy())
        return draw


class _RecordedTTEnv(TTEnv):
    """A TTEnv whose draws are recorded (the port's episode replayed in ttenv)."""

    _recorder: _Recorder | None = None

    @property  # type: ignore[misc]
    def np_random(self) -> Any:
        rng = super().np_random
        if self._recorder is None or self._recorder.rng is not rng:
            self._recorder = _Recorder(rng)
        return self._recorder


def _port_episode(env: _RecordedTTEnv, seed: int, actions: np.ndarray) -> dict[str, Any]:
    """One episode of the port with its start and draws, and per step what is compared."""
    starts: list[Any] = []
    sampler = ttenv_module.sample_start

    def recorded(*args: Any) -> Any:
        starts.append(sampler(*args))
        return starts[-1]

    ttenv_module.sample_start = recorded  # type: ignore[assignment]
    try:
        obs, info = env.reset(seed=seed)
    finally:
        ttenv_module.sample_start = sampler
    rec = env._recorder
    assert rec is not None
    robot, beliefs, targets = starts[0]
    v1 = env._n_y == 4
    chol = np.linalg.cholesky(env._W[0])
    sd = np.array(R_SD)
    out: dict[str, Any] = {
        "start": {
            "agent": robot.tolist(),
            "belief_targets": [[*beliefs[0].tolist(), 0.0]],
            "targets": [[*targets[0].tolist(), 0.0]],
        },
        "reset_noise": [(sd * z).tolist() for z in rec.normals],
        "actions": [int(a) for a in actions],
        "motion": [],
        "noise": [],
    }
    steps = [_port_state(env, obs, info, 0.0)]
    for a in actions:
        rec.normals = []
        obs, reward, _, _, info = env.step(int(a))
        eps, *measured = rec.normals
        if v1:
            from infoacq.models.ttenv_target import _uniform

            out["motion"].append([(chol @ eps[:4]).tolist(), float(eps[4]), _uniform(eps[5])])
        else:
            out["motion"].append([(chol @ eps).tolist()])
        out["noise"].append([(sd * z).tolist() for z in measured])
        steps.append(_port_state(env, obs, info, float(reward)))
    out["port"] = steps
    return out


def _port_state(env: TTEnv, obs: np.ndarray, info: dict[str, Any], reward: float) -> dict[str, Any]:
    assert env._x is not None
    return {
        "x": env._x.copy(),
        "truth": info["truth"][0],
        "mean": info["estimate"][0],
        "cov": info["covariance"][0],
        "obs": obs,
        "reward": reward,
        "seen": bool(info["detected"][0]),
        "col": int(info["collisions"]),
    }


def _port_distribution(env: TTEnv, episodes: int, policy: str) -> list[list[float]]:
    rows = []
    for e in range(episodes):
        actions = (
            np.random.RandomState(1000 + e).randint(12, size=STEPS)
            if policy == "random"
            else np.array(SCRIPTED)
        )
        info = env.reset(seed=e)[1]
        seen, speed, rewards = [bool(info["detected"][0])], [], 0.0
        previous = info["truth"][0][:2]
        for a in actions:
            _, reward, _, _, info = env.step(int(a))
            rewards += float(reward)
            seen.append(bool(info["detected"][0]))
            y = info["truth"][0]
            speed.append(
                math.hypot(*y[2:4]) if len(y) == 4 else math.hypot(*(y[:2] - previous)) / TAU
            )
            previous = y[:2]
        m = info["metrics"]
        rows.append(
            [
                rewards,
                m["nlogdetcov_normalised"],
                m["collisions"],
                float(np.mean(seen)),
                float(np.mean(speed)),
                m.get("visit_ratio", math.nan),
            ]
        )
    return rows


def _port_timing(env: TTEnv, repeats: int, steps: int) -> list[float]:
    rates = []
    for rep in range(repeats):
        actions = np.random.RandomState(2000 + rep).randint(12, size=steps)
        env.reset(seed=rep)
        spent, k = 0.0, 0
        for a in actions:
            if k == STEPS:
                env.reset(seed=10_000 + rep)
                k = 0
            t0 = time.perf_counter()
            env.step(int(a))
            spent += time.perf_counter() - t0
            k += 1
        rates.append(steps / spent)
    return rates


# -- the comparisons ------------------------------------------------------------------------


def _injected_table(
    version: str, runs: list[dict[str, Any]], theirs: dict[str, Any], env: TTEnv
) -> None:
    low, high = env._low, env._high  # the port's observation box
    n_steps = flags = cols = until = 0
    worst = dict.fromkeys(("pose", "target", "mean", "cov", "obs", "reward"), 0.0)
    for run, ref in zip(runs, theirs["runs"], strict=True):
        split = False
        for mine, t in zip(run["port"], ref, strict=True):
            n_steps += 1
            same_flag = mine["seen"] == t["seen"]
            flags += same_flag
            cols += mine["col"] == t["col"]
            split = split or not same_flag
            if split:
                continue
            until += 1
            obs_t = np.clip(np.array(t["obs"]), low, high).astype(np.float32)
            dx = np.array(mine["x"]) - np.array(t["x"])
            dx[2] = (dx[2] + math.pi) % (2 * math.pi) - math.pi  # (-pi, pi] vs [-pi, pi)
            for key, diff in (
                ("pose", dx),
                ("target", np.array(mine["truth"]) - np.array(t["truth"])),
                ("mean", np.array(mine["mean"]) - np.array(t["mean"])),
                ("cov", np.array(mine["cov"]) - np.array(t["cov"])),
                ("obs", mine["obs"].astype(np.float64) - obs_t),
                ("reward", np.array([mine["reward"] - t["reward"]])),
            ):
                worst[key] = max(worst[key], float(np.abs(diff).max()))
    print(
        f"{version} injected: {len(runs)} episodes, {n_steps} states (reset + steps);"
        f" detection flags equal {flags}/{n_steps}, collision counts equal {cols}/{n_steps};"
        f" {until} states before a flag differs; ttenv draws not supplied: {theirs['starved']}"
    )
    print(
        "  largest |port - ttenv| up to then: "
        + ", ".join(f"{k} {v:.2g}" for k, v in worst.items())
    )


def _distribution_table(
    version: str, policy: str, mine: list[list[float]], theirs: list[list[float]]
) -> None:
    a, b = np.array(mine), np.array(theirs)
    print(f"{version} {policy}: port {len(a)} episodes, ttenv {len(b)}")
    print(
        f"  {'statistic':<20} {'port mean':>10} {'ttenv mean':>10}"
        f" {'difference [95 % CI]':>28} {'KS p':>7}"
    )
    for j, name in enumerate(STATS):
        x, y = a[:, j], b[:, j]
        if np.isnan(x).all() or np.isnan(y).all():
            print(f"  {name:<20} {'(not defined on this map)':>40}")
            continue
        d = x.mean() - y.mean()
        vx, vy = x.var(ddof=1) / len(x), y.var(ddof=1) / len(y)
        se = math.sqrt(vx + vy)
        if se > 0:
            dof = (vx + vy) ** 2 / (vx**2 / (len(x) - 1) + vy**2 / (len(y) - 1))
            half = float(stats.t.ppf(0.975, dof)) * se
        else:
            half = 0.0
        p = stats.ks_2samp(x, y).pvalue
        ci = f"{d:+.3g} [{d - half:+.3g}, {d + half:+.3g}]"
        print(f"  {name:<20} {x.mean():>10.4g} {y.mean():>10.4g} {ci:>28} {p:>7.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ttenv-src", type=Path, required=True, help="a checkout of ttenv")
    parser.add_argument("--ttenv-python", required=True, help="python of a venv running ttenv")
    parser.add_argument("--map", default="obstacles02", help="one of ttenv's maps")
    parser.add_argument("--episodes", type=int, default=100, help="port episodes per policy")
    parser.add_argument(
        "--ttenv-episodes", type=int, default=10, help="ttenv v1 episodes per policy (v0: twice)"
    )
    parser.add_argument("--injected", type=int, default=3, help="episodes replayed in ttenv")
    parser.add_argument("--repeats", type=int, default=3, help="timing repeats")
    args = parser.parse_args()
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        paths = _scenarios(args.ttenv_src, args.map, Path(tmp))
        envs = {v: _RecordedTTEnv(str(p)) for v, p in paths.items()}
        injected = {}
        for version, env in envs.items():
            rng = np.random.default_rng(7)
            injected[version] = [
                _port_episode(env, 500 + e, rng.integers(12, size=STEPS))
                for e in range(args.injected)
            ]
        jobs: list[tuple[str, dict[str, Any]]] = []
        for version in ("v1", "v0"):
            episodes = [{k: v for k, v in run.items() if k != "port"} for run in injected[version]]
            jobs.append((version, {"kind": "injected", "episodes": episodes}))
            count = args.ttenv_episodes * (1 if version == "v1" else 2)
            for policy in ("random", "scripted"):
                jobs.append(
                    (version, {"kind": "distribution", "policy": policy, "episodes": count})
                )
        request = {"map": args.map, "jobs": jobs, "scripted": SCRIPTED}
        proc = _start_ttenv(args.ttenv_python, args.ttenv_src, request)
        mine = {
            (v, policy): _port_distribution(env, args.episodes, policy)
            for v, env in envs.items()
            for policy in ("random", "scripted")
        }
        theirs = _answer(proc)
        print(f"map {args.map}; {STEPS} steps an episode")
        for version, env in envs.items():
            _injected_table(version, injected[version], theirs[f"{version}/injected"], env)
        for (version, policy), rows in mine.items():
            _distribution_table(version, policy, rows, theirs[f"{version}/{policy}"])
        timing_jobs = [
            (v, {"kind": "timing", "repeats": args.repeats, "steps": TIMED_STEPS})
            for v in ("v1", "v0")
        ]
        port_rates = {v: _port_timing(env, args.repeats, TIMED_STEPS) for v, env in envs.items()}
        ttenv_rates = _answer(
            _start_ttenv(args.ttenv_python, args.ttenv_src, {"map": args.map, "jobs": timing_jobs})
        )
    print(f"env.step, random actions, {args.repeats} x {TIMED_STEPS} steps (median, steps/s):")
    for version in ("v1", "v0"):
        p, t = (
            statistics.median(port_rates[version]),
            statistics.median(ttenv_rates[f"{version}/timing"]),
        )
        print(
            f"  {version}: port {p:8.1f} ({', '.join(f'{r:.0f}' for r in port_rates[version])}),"
            f" ttenv {t:8.1f} ({', '.join(f'{r:.1f}' for r in ttenv_rates[f'{version}/timing'])})"
            f"  ratio {p / t:.1f}x"
        )
    print(f"total {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()
