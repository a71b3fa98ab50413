"""A learned policy (stable-baselines3 PPO) against the planners, on the same runs.

Two worlds:

* ``ttenv``: PPO trained on ``infoacq/TTEnv-v1`` (ttenv's port: its reward, its start
  sampler, its 12-number observation vector); scored on the runs of the scenario
  ``ttenv-v1`` in ``infoacq/Tracking-v0`` (``reset(seed=s)`` poses run ``s``), where the
  planners run. The learned policy there sees TTEnv's observation vector computed from
  the tracking environment's belief (:class:`TTEnvObservation`: the Kalman belief predicted
  one step, as TTEnv observes it). The planners are the scenario's policies ``greedy``,
  ``rvi``, ``recommended`` and ``arvi`` (ttenv's ARVI baseline: N = 12, δ = 3, ε = ∞, a
  plan every 5 steps within 0.5 s). The learned and random agents' return on TTEnv-v1
  itself (seeds ``0..E-1``) is printed too.
* ``paper``: PPO trained on ``infoacq/Tracking-v0`` with ``scenario="paper"`` (the
  observation ``Dict`` flattened, reward ``-logdet`` of the unknown-input filter of the
  policy ``rvi``); scored on runs ``0..E-1`` of the paper's study against ``greedy``,
  ``rvi``, ``recommended`` and ``arvi``, a variant of the paper's scenario with one more
  policy: ARVI with the settings above and the paper's unknown-input filter
  (:func:`paper_with_arvi`).

Every agent is scored by :func:`infoacq.envs.evaluate` (the study's metrics) on the same
runs; a planner in the environment of its own policy (``policy=p``: its filter and
predictor, as ``infoacq run`` runs it), the learned and random agents in the environment
they were trained in (the belief of ``rvi``; ``ttenv-v1``'s policies all use the Kalman
filter, ``recommended`` adds its IMM predictor). The episode reward (``-logdet``) depends
on the filter, so across filters compare the reference re-scoring (``ref log det``, the
study's filter-independent score of the path) and the runs lost.

PPO, not DQN: its cost per environment step is small (one forward pass; updates once per
rollout), so more of the budget goes to samples, and its default hyperparameters need no
tuning of a replay buffer or an exploration schedule. The networks are SB3's default
(two layers of 64), the observations and rewards normalised (``VecNormalize``, its
statistics frozen and saved with the model), 4 environments in one process, one torch
thread, fixed seeds (training runs/seeds from 10,000 on, disjoint from the scored runs).

Setup (the benchmark installs what it needs in a virtual environment outside the
checkout; torch is not a dependency of infoacq nor of CI)::

    python benchmarks/bench_learning.py --setup VENV

runs, from the checkout::

    python -m venv VENV
    VENV/bin/python -m pip install --upgrade "pip>=24"
    VENV/bin/python -m pip install -c requirements/ci.txt setuptools wheel
    VENV/bin/python -m pip install -c requirements/ci.txt --no-build-isolation \\
        -e ".[gym]" torch==2.13.0 stable-baselines3==2.9.2

(the CPU wheel of torch 2.13.0 must be where pip finds it, e.g. with
``--find-links``/``PIP_FIND_LINKS``; an unpinned ``torch`` from PyPI is the CUDA build).
Then::

    VENV/bin/python benchmarks/bench_learning.py --out OUT --worlds ttenv &
    VENV/bin/python benchmarks/bench_learning.py --out OUT --worlds paper

trains each world (models in ``OUT/<world>/``; the training under ``nice -n 10``, the
scoring at the niceness it started with, where the user may return to it), scores every
agent and prints the tables (markdown) and the wall times; one process per world (the
machine's two cores; without ``--worlds`` both, one after the other); ``--skip-training``
scores the saved models again.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from infoacq.envs import Evaluation, FunctionAgent, PlannerAgent, RandomAgent, TTEnv, evaluate
from infoacq.errors import PlanningError
from infoacq.sim import builtin_scenario
from infoacq.sim.scenario import Scenario, scenario_from_dict

ROOT = Path(__file__).resolve().parents[1]
#: The pinned versions the benchmark installs (torch: the CPU wheel; stable-baselines3:
#: the release whose requirements admit gymnasium 1.4).
TORCH = "torch==2.13.0"
SB3 = "stable-baselines3==2.9.2"
#: The belief the learned and random agents are trained and scored with.
LEARNER_POLICY = "rvi"
#: The planners scored, as named in the scenarios.
PLANNERS = ("greedy", "rvi", "recommended", "arvi")
#: ttenv's ARVI baseline (scenario ``ttenv-v1``'s policy ``arvi``) for the paper's world.
ARVI = {
    "name": "arvi",
    "method": "anytime",
    "filter": "uif",
    "horizon": 12,
    "replan_every": 5,
    "certify": False,
    "options": {"initial_epsilon": math.inf, "initial_delta": 3.0, "time_budget": 0.5},
}
#: Training runs (TrackingEnv) and seeds (TTEnv) start here, away from the scored runs.
TRAIN_SEED = 10_000
N_ENVS = 4
#: Training runs this much nicer than the scoring (whose ARVI plans have a wall-clock
#: budget: a niced planner on a busy machine would plan less).
NICE = 10


# -- setup ------------------------------------------------------------------------------


def setup_commands(venv: Path) -> list[list[str]]:
    """The commands that make ``venv`` (module docstring)."""
    python = str(venv / "bin" / "python")
    lock = str(ROOT / "requirements" / "ci.txt")
    pip = [python, "-m", "pip", "install"]
    return [
        [sys.executable, "-m", "venv", str(venv)],
        [*pip, "--upgrade", "pip>=24"],
        [*pip, "-c", lock, "setuptools", "wheel"],
        [*pip, "-c", lock, "--no-build-isolation", "-e", f"{ROOT}[gym]", TORCH, SB3],
    ]


def setup(venv: Path) -> None:
    """Create ``venv`` and install the benchmark's packages into it."""
    if venv.resolve().is_relative_to(ROOT):
        sys.exit(f"--setup {venv}: put the environment outside the checkout {ROOT}")
    for command in setup_commands(venv):
        print("$", " ".join(command), flush=True)
        subprocess.run(command, check=True)
    print(f"done: {venv}/bin/python {Path(__file__).name} --out OUT")


# -- the worlds -------------------------------------------------------------------------


def paper_with_arvi() -> Scenario:
    """The paper's scenario with one more policy, :data:`ARVI`."""
    data = builtin_scenario("paper").to_dict()
    data["policies"] = [*data["policies"], dict(ARVI)]
    return scenario_from_dict(data, name="paper")


class TTEnvObservation(gym.ObservationWrapper[np.ndarray, Any, Any]):
    """TTEnv's observation vector (:class:`infoacq.envs.TTEnv`) from a tracking
    environment's belief on a ``ttenv`` scenario: the filter's estimate and covariance
    predicted one step (``A ŷ``, ``A Σ Aᵀ + W``, TTEnv's ``KFbelief.predict``), the robot's
    pose, the last control's ``(v, w)``, this step's detections and the closest obstacle,
    through TTEnv's own observation function."""

    def __init__(self, env: gym.Env[Any, Any], scenario: str = "ttenv-v1") -> None:
        super().__init__(env)
        self._tt = TTEnv(scenario)
        self.observation_space = self._tt.observation_space
        self._vw = (0.0, 0.0)

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        self._vw = (0.0, 0.0)
        return super().reset(**kwargs)

    def step(self, action: Any) -> tuple[np.ndarray, Any, bool, bool, dict[str, Any]]:
        v, w = (float(u) for u in self._tt.robot.controls[int(action)])
        self._vw = (v, w)
        return super().step(action)

    def observation(self, observation: Any) -> np.ndarray:
        base = self.env.unwrapped
        episode = base.episode  # type: ignore[attr-defined]
        info = base.info()  # type: ignore[attr-defined]
        tt = self._tt
        # TTEnv's state, set to the tracking environment's (its observation reads these).
        tt._x = np.array(episode.robot[episode.k], dtype=np.float64)
        tt._mean = [A @ y for A, y in zip(tt._A, info["estimate"], strict=True)]
        tt._cov = [
            A @ S @ A.T + W for A, S, W in zip(tt._A, info["covariance"], tt._W, strict=True)
        ]
        return tt._observation(self._vw, np.asarray(info["detected"]))


@dataclass(frozen=True)
class World:
    """A world: how to make its training and scoring environments."""

    name: str
    train_env: Callable[[], gym.Env[Any, Any]]
    score_env: Callable[[str], gym.Env[Any, Any]]
    learner_env: Callable[[], gym.Env[Any, Any]]
    steps: int


class TrainingRuns(gym.Wrapper[Any, Any, Any, Any]):
    """Poses runs ``start, start + stride, ...`` at its resets (a tracking environment's
    runs for training, none of them scored)."""

    def __init__(self, env: gym.Env[Any, Any], start: int, stride: int) -> None:
        super().__init__(env)
        self._next, self._stride = start, stride

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        run, self._next = self._next, self._next + self._stride
        return self.env.reset(options={"run": run})


def _tracking(scenario: str | Scenario, policy: str) -> gym.Env[Any, Any]:
    return gym.make("infoacq/Tracking-v0", scenario=scenario, policy=policy)


def worlds(ttenv_steps: int, paper_steps: int) -> dict[str, World]:
    """The two worlds, with their training budgets (environment steps)."""
    paper = paper_with_arvi()
    return {
        "ttenv": World(
            "ttenv",
            train_env=lambda: gym.make("infoacq/TTEnv-v1"),
            score_env=lambda p: _tracking("ttenv-v1", p),
            learner_env=lambda: TTEnvObservation(_tracking("ttenv-v1", LEARNER_POLICY)),
            steps=ttenv_steps,
        ),
        "paper": World(
            "paper",
            train_env=lambda: gym.wrappers.FlattenObservation(_tracking(paper, LEARNER_POLICY)),
            score_env=lambda p: _tracking(paper, p),
            learner_env=lambda: gym.wrappers.FlattenObservation(_tracking(paper, LEARNER_POLICY)),
            steps=paper_steps,
        ),
    }


# -- training ---------------------------------------------------------------------------


@contextmanager
def niced(by: int) -> Iterator[None]:
    """Run the block ``by`` steps nicer (the calling thread, as ``nice -n``), then return
    to the niceness before it where allowed (lowering it needs privileges: otherwise the
    scoring stays niced too, and a note says so)."""
    before = os.getpriority(os.PRIO_PROCESS, 0)
    os.setpriority(os.PRIO_PROCESS, 0, min(before + by, 19))
    try:
        yield
    finally:
        try:
            os.setpriority(os.PRIO_PROCESS, 0, before)
        except PermissionError:
            print(f"note: scoring runs niced too (niceness {before} needs privileges)")


def train(world: World, out: Path, seed: int) -> float:
    """Train PPO on ``world`` for its budget; save the model and the normalisation in
    ``out``; the wall time (s)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import (
        DummyVecEnv,
        VecMonitor,
        VecNormalize,
    )

    torch.set_num_threads(1)
    tracking = world.name != "ttenv"

    def maker(i: int) -> Callable[[], gym.Env[Any, Any]]:
        def make() -> gym.Env[Any, Any]:
            env = world.train_env()
            return TrainingRuns(env, TRAIN_SEED + i, N_ENVS) if tracking else env

        return make

    vec = DummyVecEnv([maker(i) for i in range(N_ENVS)])
    vec.seed(TRAIN_SEED)
    vec = VecNormalize(VecMonitor(vec), norm_obs=True, norm_reward=True, clip_obs=10.0)
    model = PPO(
        "MlpPolicy",
        vec,
        n_steps=256,
        batch_size=256,
        n_epochs=10,
        learning_rate=3e-4,
        gamma=0.99,
        ent_coef=0.01,
        seed=seed,
        device="cpu",
        verbose=0,
    )
    with niced(NICE):
        t0 = time.perf_counter()
        model.learn(total_timesteps=world.steps, progress_bar=False)
        seconds = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / "ppo.zip")
    vec.save(str(out / "vecnormalize.pkl"))
    returns = [e["r"] for e in model.ep_info_buffer]
    print(
        f"[{world.name}] trained {world.steps} steps in {seconds:.0f} s;"
        f" last {len(returns)} training episodes' mean return {np.mean(returns):.1f}",
        flush=True,
    )
    return seconds


def learned_policy(out: Path) -> Callable[[Any], Any]:
    """The saved model's deterministic action for an observation (normalised by the
    saved, frozen statistics)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(1)
    model = PPO.load(out / "ppo.zip", device="cpu")
    stats = VecNormalize.load(str(out / "vecnormalize.pkl"), venv=_NoVec(model))
    stats.training = False

    def act(observation: Any) -> Any:
        x = stats.normalize_obs(np.asarray(observation, dtype=np.float32))
        return model.predict(x, deterministic=True)[0]

    return act


class _NoVec:
    """What ``VecNormalize.load`` needs of a vector environment: its spaces and count."""

    def __init__(self, model: Any) -> None:
        self.observation_space = model.observation_space
        self.action_space = model.action_space
        self.num_envs = 1
        self.render_mode = None


# -- scoring ----------------------------------------------------------------------------


#: The agents scored, in this order (the cheapest first).
AGENTS = ("ppo", "random", *PLANNERS)


def row(agent: str, result: Evaluation, seconds: float) -> dict[str, Any]:
    """An agent's line of the table: its scores (the study's summary) and wall time."""
    s = result.summary
    steps = int(result.dataset.sizes["step"]) - 1  # the times 0..T
    return {
        "agent": agent,
        "belief": s["filter"],
        "runs_lost": int(s["runs_lost"]),
        "runs": int(s["runs"]),
        "rmse_tracked": float(s["position_rmse_tracked_m"]),
        "logdet_mean": float(s["cost_mean"]),
        "ref_logdet_mean": float(s["reference_kalman_logdet_mean"]),
        "return_mean": float(np.mean(result.returns)),
        "return_sd": float(np.std(result.returns, ddof=1)) if len(result.returns) > 1 else 0.0,
        "ms_per_step": 1e3 * seconds / (len(result.runs) * steps),
        "seconds": seconds,
    }


def score(world: World, out: Path, episodes: int, agents: tuple[str, ...]) -> list[dict[str, Any]]:
    """``agents`` on runs ``0..episodes-1`` of ``world``; each line printed and saved in
    ``out/scores.json`` as soon as it is scored."""
    runs = list(range(episodes))
    rows: list[dict[str, Any]] = []
    for name in agents:
        if name == "ppo":
            agent: Any = FunctionAgent(learned_policy(out), "ppo")
        elif name == "random":
            agent = RandomAgent(seed=0)
        else:
            agent = PlannerAgent(name)
        env = world.learner_env() if name in ("ppo", "random") else world.score_env(name)
        t0 = time.perf_counter()
        try:
            result = evaluate(agent, env, runs)
        except PlanningError as exc:  # a planner that fails on a run: say so, go on
            base = env.unwrapped
            episode = getattr(base, "episode", None)
            where = f"run {episode.run_index}, step {episode.k}" if episode else "?"
            rows.append({"agent": name, "failed": f"{where}: {exc}"})
        else:
            rows.append(row(name, result, time.perf_counter() - t0))
        (out / "scores.json").write_text(json.dumps(rows, indent=1) + "\n")
        print(f"[{world.name}] {table_line(rows[-1])}", flush=True)
    return rows


def native_returns(out: Path, episodes: int) -> dict[str, np.ndarray]:
    """The learned and random agents' returns on TTEnv-v1 itself, seeds ``0..E-1``."""
    act = learned_policy(out)
    rng = np.random.default_rng(0)
    agents: dict[str, Callable[[Any], int]] = {
        "ppo": lambda obs: int(np.asarray(act(obs)).reshape(())),
        "random": lambda obs: int(rng.integers(12)),
    }
    returns: dict[str, np.ndarray] = {}
    env = gym.make("infoacq/TTEnv-v1")
    for name, agent in agents.items():
        total = np.zeros(episodes)
        for s in range(episodes):
            obs, _ = env.reset(seed=s)
            done = False
            while not done:
                obs, reward, terminated, truncated, _ = env.step(agent(obs))
                total[s] += float(reward)
                done = bool(terminated or truncated)
        returns[name] = total
    return returns


def _mean_sd(values: np.ndarray) -> str:
    return f"{np.mean(values):.1f} ± {np.std(values, ddof=1):.1f}"


def table_line(r: dict[str, Any]) -> str:
    """A row of :func:`table`."""
    if "failed" in r:
        return f"| {r['agent']} | failed at {r['failed']} |" + " |" * 7
    return (
        f"| {r['agent']} | {r['belief']} | {r['runs_lost']}/{r['runs']} |"
        f" {r['rmse_tracked']:.2f} | {r['logdet_mean']:.2f} | {r['ref_logdet_mean']:.2f} |"
        f" {r['return_mean']:.1f} ± {r['return_sd']:.1f} | {r['ms_per_step']:.1f} |"
        f" {r['seconds']:.0f} |"
    )


def table(rows: list[dict[str, Any]]) -> str:
    """The markdown table of ``rows``."""
    head = (
        "| agent | belief | runs lost | tracked RMSE (m) | mean log det Σ | ref log det"
        " (Kalman) | return | ms / step | wall (s) |"
    )
    return "\n".join([head, "|---|---|---|---|---|---|---|---|---|", *map(table_line, rows)])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--setup", type=Path, metavar="VENV", help="make VENV and stop")
    parser.add_argument("--out", type=Path, help="where the models go (outside the checkout)")
    parser.add_argument("--worlds", nargs="+", choices=("ttenv", "paper"), default=None)
    parser.add_argument("--ttenv-steps", type=int, default=60_000)
    parser.add_argument("--paper-steps", type=int, default=120_000)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0, help="PPO's seed")
    parser.add_argument("--skip-training", action="store_true", help="score the saved models")
    parser.add_argument("--agents", nargs="+", choices=AGENTS, default=AGENTS)
    args = parser.parse_args(argv)
    if args.setup is not None:
        setup(args.setup)
        return
    if args.out is None:
        parser.error("--out OUT is needed (a folder outside the checkout)")
    out = args.out.resolve()
    if out.is_relative_to(ROOT):
        parser.error(f"--out {args.out}: put the models outside the checkout")
    chosen = worlds(args.ttenv_steps, args.paper_steps)
    names = args.worlds or list(chosen)
    t_all = time.perf_counter()
    report: list[str] = []
    for name in names:
        world = chosen[name]
        folder = out / name
        if args.skip_training:
            trained = "the saved model"
        else:
            trained = f"{world.steps} steps, {train(world, folder, args.seed):.0f} s of training"
        t0 = time.perf_counter()
        rows = score(world, folder, args.episodes, tuple(args.agents))
        report += [
            f"\n### {name}: PPO ({trained}),"
            f" scoring {time.perf_counter() - t0:.0f} s ({args.episodes} runs)\n",
            table(rows),
        ]
        if name == "ttenv" and "ppo" in args.agents:
            native = native_returns(folder, args.episodes)
            report.append(
                "\nOn TTEnv-v1 itself (seeds 0.."
                f"{args.episodes - 1}): return ppo {_mean_sd(native['ppo'])},"
                f" random {_mean_sd(native['random'])}"
            )
    print("\n".join(report))
    print(f"\ntotal wall time {time.perf_counter() - t_all:.0f} s")


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    main()
