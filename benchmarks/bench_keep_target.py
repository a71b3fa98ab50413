"""Benchmark: runs lost on the paper scenario and its variants, against issue 10's target.

For each scenario file (default: ``scenarios/paper.toml`` and every
``scenarios/paper-*.toml``) the script runs the Monte-Carlo study of all its policies
(:func:`infoacq.sim.study.run_study`, so the runs are paired: in a run every policy sees
the same start, target path and noise) and prints, per scenario and policy:

* runs lost ``x/n`` (a run is lost from its first missed detection on,
  :func:`infoacq.sim.tracking.first_miss_step`) with the 95 % Wilson interval
  (:func:`infoacq.sim.stats.wilson_interval`);
* the two-sided exact McNemar p-value of the policy against ``rvi`` and against
  ``rvi-kalman`` over the same runs (:func:`infoacq.sim.stats.mcnemar_exact`);
* the fraction of its lost runs in which the target is detected again after the first
  miss ("re-acquired");
* the median and 90th percentile of the planning time per tracking step (certificate
  included when the policy attaches one; re-acquisition search steps left out),
  :func:`infoacq.sim.stats.time_stats`.

Then the totals over all scenarios and, when a policy named ``recommended`` is present, the
issue's target as PASS/FAIL lines: ``recommended`` loses at most a quarter as many runs as
``rvi`` over all scenarios, in no scenario significantly more than ``rvi-kalman``
(one-sided exact McNemar test in that direction, p < 0.05), and its median plan time
(certificate included) is at most 20 ms when timed alone (closed-loop episodes of the first
scenario run one after another in this process, after the studies).

Usage::

    python benchmarks/bench_keep_target.py                      # every paper scenario
    python benchmarks/bench_keep_target.py --runs 10            # fewer runs each
    python benchmarks/bench_keep_target.py scenarios/paper-q001.toml --workers 2
    python benchmarks/bench_keep_target.py --out DIR            # keep the studies in DIR
    python benchmarks/bench_keep_target.py --select             # the rule choosing recommended

Without ``--out`` the studies are written to a temporary folder and removed; with it each
scenario's study goes to ``DIR/<scenario name>`` and re-running resumes it. Plan times are
wall times on a shared machine: quote medians of several runs.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from infoacq.sim.episode import run_episode
from infoacq.sim.metrics import fold_targets, tracking_plan_seconds
from infoacq.sim.scenario import load_scenario, with_overrides
from infoacq.sim.stats import mcnemar_exact, time_stats, wilson_interval
from infoacq.sim.study import run_study
from infoacq.sim.tracking import first_miss_step
from infoacq.sim.world import build_world

#: The paper's policy (RVI with the unknown-input filter) and its Kalman-filter counterpart,
#: the references of the paired tests.
REFERENCES = ("rvi", "rvi-kalman")
#: The policy the issue's target is checked for.
RECOMMENDED = "recommended"
#: The target: ``recommended`` loses at most this fraction of ``rvi``'s runs lost in total.
TARGET_FRACTION = 0.25
#: Significance level of the per-scenario comparison with ``rvi-kalman``.
ALPHA = 0.05
#: The upper percentile of the plan time reported beside the median.
PLAN_PERCENTILE = 90.0

REPO = Path(__file__).resolve().parents[1]

#: ``--select``: the candidates for ``recommended``, fixed before any comparison. Each
#: plans with RVI over 8 steps against K = 16 target trajectories drawn from an IMM
#: predictor's belief, prunes by single dominance (``convex = false``: the conic test over
#: 16 blocks costs 0.3 s a plan) and searches after a miss; they differ in the filter whose
#: covariance is the cost (Kalman or IMM) and in δ (1, the paper's, or 2, faster).
CANDIDATES: tuple[dict[str, object], ...] = tuple(
    {
        "name": f"{filt}-delta{delta:g}",
        "method": "rvi",
        "filter": filt,
        "predictor": "imm",
        "horizon": 8,
        "samples": 16,
        "delta": delta,
        "reacquire": True,
        "options": {"convex": False},
    }
    for filt in ("kalman", "imm")
    for delta in (1.0, 2.0)
)
#: ``--select``: runs per scenario.
SELECT_RUNS = 40
#: Issue 10's plan-time target for ``recommended``: median over its tracking plans on the
#: first scenario, certificate included, timed alone.
SELECT_PLAN_CEILING = 0.020
#: ``--select``: closed-loop episodes of the first scenario timed alone per candidate.
SELECT_TIMING_RUNS = 3


# --------------------------------------------------------------------------------------------
# Pure functions (tested in tests/test_bench_keep_target.py)
# --------------------------------------------------------------------------------------------


def lost_runs(in_range: ArrayLike) -> NDArray[np.bool_]:
    """Which runs lost the target: ``(R, T)`` detections -> ``(R,)`` at least one miss."""
    inside = np.asarray(in_range, dtype=bool)
    return np.asarray(first_miss_step(inside) <= inside.shape[-1], dtype=bool)


def reacquired_runs(in_range: ArrayLike) -> NDArray[np.bool_]:
    """Which runs detected the target again after their first miss (``(R, T)`` -> ``(R,)``)."""
    inside = np.asarray(in_range, dtype=bool)
    first = first_miss_step(inside)  # step k of z_k; entry j of in_range is z_(j+1)
    after = np.arange(1, inside.shape[-1] + 1) > first[..., None]
    return np.asarray((inside & after).any(axis=-1), dtype=bool)


def discordant(lost_a: ArrayLike, lost_b: ArrayLike) -> tuple[int, int]:
    """Paired runs lost only by ``a`` and only by ``b`` (McNemar's ``b`` and ``c``)."""
    a = np.asarray(lost_a, dtype=bool)
    b = np.asarray(lost_b, dtype=bool)
    if a.shape != b.shape:
        raise ValueError(f"paired outcomes need one shape; got {a.shape} and {b.shape}")
    return int(np.sum(a & ~b)), int(np.sum(b & ~a))


def mcnemar_more(lost_a: ArrayLike, lost_b: ArrayLike) -> float:
    """One-sided exact McNemar p-value for "``a`` loses more runs than ``b``".

    Under the null each discordant pair is lost by ``a`` only with probability 1/2, so the
    p-value is ``P(X >= b)`` for ``X ~ Binomial(b + c, 1/2)`` (1 without discordant pairs).
    """
    only_a, only_b = discordant(lost_a, lost_b)
    if only_a + only_b == 0:
        return 1.0
    return float(stats.binomtest(only_a, only_a + only_b, 0.5, alternative="greater").pvalue)


@dataclass(frozen=True)
class PolicyRow:
    """One policy's line of a scenario's table.

    Attributes:
        policy: the policy's name.
        lost: runs lost.
        runs: runs.
        lost_low: lower end of the 95 % Wilson interval of the fraction lost.
        lost_high: upper end of that interval.
        p_vs: two-sided exact McNemar p-value against each reference present (not itself).
        reacquired: fraction of the lost runs re-acquired (NaN when none was lost).
        plan_median: median plan time per step [s] (NaN without plan times).
        plan_high: the :data:`PLAN_PERCENTILE` percentile of the plan time [s].
    """

    policy: str
    lost: int
    runs: int
    lost_low: float
    lost_high: float
    p_vs: Mapping[str, float]
    reacquired: float
    plan_median: float
    plan_high: float


def policy_rows(
    in_range: Mapping[str, ArrayLike], plan_seconds: Mapping[str, ArrayLike] | None = None
) -> list[PolicyRow]:
    """The table of one scenario from each policy's ``(R, T)`` detections and plan times.

    Args:
        in_range: ``{policy: (R, T) booleans}``, the same runs for every policy.
        plan_seconds: ``{policy: (R, T) wall times}`` (optional).
    """
    lost = {p: lost_runs(v) for p, v in in_range.items()}
    rows: list[PolicyRow] = []
    for policy, inside in in_range.items():
        x, n = int(lost[policy].sum()), int(lost[policy].size)
        low, high = wilson_interval(x, n)
        p_vs = {
            ref: mcnemar_exact(*discordant(lost[policy], lost[ref]))
            for ref in REFERENCES
            if ref in lost and ref != policy
        }
        again = reacquired_runs(inside)[lost[policy]]
        median = high_t = float("nan")
        if plan_seconds is not None and policy in plan_seconds:
            m, h = time_stats(plan_seconds[policy], PLAN_PERCENTILE)
            median, high_t = float(m), float(h)
        rows.append(
            PolicyRow(
                policy=policy,
                lost=x,
                runs=n,
                lost_low=float(low),
                lost_high=float(high),
                p_vs=p_vs,
                reacquired=float(again.mean()) if again.size else float("nan"),
                plan_median=median,
                plan_high=high_t,
            )
        )
    return rows


def totals(tables: Mapping[str, Sequence[PolicyRow]]) -> dict[str, tuple[int, int]]:
    """Runs lost and runs per policy summed over scenarios (policies every scenario has)."""
    names = [set(r.policy for r in rows) for rows in tables.values()]
    common = set.intersection(*names) if names else set()
    out: dict[str, tuple[int, int]] = {}
    for rows in tables.values():
        for r in rows:
            if r.policy in common:
                lost, runs = out.get(r.policy, (0, 0))
                out[r.policy] = (lost + r.lost, runs + r.runs)
    return out


@dataclass(frozen=True)
class TargetCheck:
    """One line of the target check: what was checked, whether it passed, the numbers."""

    passed: bool
    text: str

    def line(self) -> str:
        return f"{'PASS' if self.passed else 'FAIL'}  {self.text}"


def target_checks(
    lost: Mapping[str, Mapping[str, ArrayLike]], policy: str = RECOMMENDED
) -> list[TargetCheck]:
    """The issue's target for ``policy`` (empty if a scenario lacks it or a reference).

    Args:
        lost: ``{scenario: {policy: (R,) lost booleans}}``.
        policy: the policy checked.

    Returns:
        One check of the total against :data:`TARGET_FRACTION` of ``rvi``'s, then one per
        scenario: not significantly more runs lost than ``rvi-kalman`` (one-sided exact
        McNemar, p >= :data:`ALPHA`).
    """
    needed = {policy, *REFERENCES}
    if not lost or any(not needed <= set(by_policy) for by_policy in lost.values()):
        return []
    mine = sum(int(np.sum(v[policy])) for v in lost.values())
    paper = sum(int(np.sum(v["rvi"])) for v in lost.values())
    checks = [
        TargetCheck(
            mine <= TARGET_FRACTION * paper,
            f"{policy} loses {mine} runs in total, at most {TARGET_FRACTION:g} x rvi's {paper}"
            f" = {TARGET_FRACTION * paper:g}",
        )
    ]
    for scenario, by_policy in lost.items():
        p = mcnemar_more(by_policy[policy], by_policy["rvi-kalman"])
        a, b = discordant(by_policy[policy], by_policy["rvi-kalman"])
        checks.append(
            TargetCheck(
                p >= ALPHA,
                f"{scenario}: {policy} not significantly more lost than rvi-kalman"
                f" ({a} runs lost by {policy} only, {b} by rvi-kalman only; one-sided exact"
                f" McNemar p = {p:.3g}, needs >= {ALPHA:g})",
            )
        )
    return checks


def _percent(x: float) -> str:
    return f"{100 * x:.0f}%"


def format_table(scenario: str, rows: Sequence[PolicyRow]) -> str:
    """A scenario's table as plain text."""
    refs = [ref for ref in REFERENCES if any(ref == r.policy for r in rows)]
    head = f"{'policy':<14s} {'lost':>6s} {'95% Wilson':>11s}"
    head += "".join(f" {'p vs ' + ref:>14s}" for ref in refs)
    head += f" {'re-acquired':>11s} {'plan med':>9s} {'plan p90':>9s}"
    lines = [f"{scenario}", head]
    for r in rows:
        text = f"{r.policy:<14s} {f'{r.lost}/{r.runs}':>6s}"
        text += f" {f'{_percent(r.lost_low)}-{_percent(r.lost_high)}':>11s}"
        text += "".join(
            f" {r.p_vs[ref]:>14.3g}" if ref in r.p_vs else f" {'-':>14s}" for ref in refs
        )
        again = "-" if np.isnan(r.reacquired) else _percent(r.reacquired)
        text += f" {again:>11s}"
        for t in (r.plan_median, r.plan_high):
            text += f" {'-':>9s}" if np.isnan(t) else f" {1e3 * t:>6.2f} ms"
        lines.append(text)
    return "\n".join(lines)


def format_totals(total: Mapping[str, tuple[int, int]]) -> str:
    """The totals over all scenarios as plain text (runs lost with the Wilson interval)."""
    lines = ["all scenarios", f"{'policy':<14s} {'lost':>8s} {'95% Wilson':>11s}"]
    for policy, (x, n) in total.items():
        low, high = wilson_interval(x, n)
        interval = f"{_percent(float(low))}-{_percent(float(high))}"
        lines.append(f"{policy:<14s} {f'{x}/{n}':>8s} {interval:>11s}")
    return "\n".join(lines)


def select_candidate(tables: Mapping[str, Sequence[PolicyRow]], times: Mapping[str, float]) -> str:
    """The rule that chooses ``recommended`` from the ``--select`` tables: the candidate that
    loses the fewest runs over all scenarios; ties broken by the median plan time ``times``
    (measured alone, :func:`time_alone`). Keeping the target comes first; the plan-time
    target is checked separately (:func:`main`)."""
    total = totals(tables)
    return min(total, key=lambda p: (total[p][0], times.get(p, np.inf)))


# --------------------------------------------------------------------------------------------
# Running the studies
# --------------------------------------------------------------------------------------------


def default_scenarios(root: Path = REPO) -> list[Path]:
    """``scenarios/paper.toml`` and every ``scenarios/paper-*.toml`` of the checkout."""
    folder = root / "scenarios"
    return [folder / "paper.toml", *sorted(folder.glob("paper-*.toml"))]


def study_arrays(
    dataset: xr.Dataset,
) -> tuple[dict[str, NDArray[np.bool_]], dict[str, NDArray[np.float64]]]:
    """Each policy's ``(R, T)`` detections (of the tracks, :func:`fold_targets`: the runs of
    a one-target scenario) and plan times from a study's dataset."""
    policies = [str(p) for p in dataset["policy"].values]
    tracks = fold_targets(dataset)
    in_range = {
        p: np.asarray(tracks["in_range"].sel(policy=p).values, dtype=bool) for p in policies
    }
    tracking = tracking_plan_seconds(dataset)  # (R, P, T); NaN at re-acquisition steps
    seconds = {p: tracking[:, i] for i, p in enumerate(policies)}
    return in_range, seconds


def run_scenario(
    path: Path, out: Path, runs: int | None, workers: int, select: bool = False
) -> tuple[str, xr.Dataset]:
    """Run (or resume) one scenario's study in ``out/<name>``; return its name and dataset
    (with ``select``, of the :data:`CANDIDATES` instead of the file's policies)."""
    scenario = load_scenario(path)
    if select:
        scenario = with_overrides(scenario, policies=list(CANDIDATES))
    if runs is not None:
        scenario = with_overrides(scenario, runs=runs)
    result = run_study(scenario, out / scenario.name, workers=workers, progress=False)
    return scenario.name, result.dataset


def time_alone(
    path: Path, policies: Sequence[str], runs: int = SELECT_TIMING_RUNS
) -> dict[str, float]:
    """Median plan time of each policy's tracking plans over ``runs`` closed-loop episodes of
    the scenario at ``path``, one after another in this process (none in parallel, so the
    figure is that of one plan on an otherwise idle machine)."""
    scenario = load_scenario(path)
    if any(p not in scenario.policy_names for p in policies):
        scenario = with_overrides(scenario, policies=list(CANDIDATES))
    world = build_world(scenario)
    out: dict[str, float] = {}
    for policy in policies:
        seconds = [run_episode(scenario, policy, run, world=world) for run in range(runs)]
        tracking = np.concatenate([ep.plan_seconds[np.isfinite(ep.planned_cost)] for ep in seconds])
        out[policy] = float(np.median(tracking)) if tracking.size else float("nan")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenarios", nargs="*", type=Path, help="scenario files (default: paper*)")
    parser.add_argument("--runs", type=int, help="runs per scenario (default: each file's)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--out", type=Path, help="keep the studies here (default: temporary)")
    parser.add_argument(
        "--select",
        action="store_true",
        help=f"run the candidates for {RECOMMENDED!r} ({SELECT_RUNS} runs each unless --runs)"
        " and apply the rule that chooses it (fewest runs lost; ties by plan time)",
    )
    args = parser.parse_args(argv)
    if args.runs is not None and args.runs < 1:
        parser.error("--runs must be >= 1")
    paths = args.scenarios or default_scenarios()
    if args.select and args.runs is None:
        args.runs = SELECT_RUNS

    tables: dict[str, list[PolicyRow]] = {}
    lost: dict[str, dict[str, NDArray[np.bool_]]] = {}
    with tempfile.TemporaryDirectory(prefix="bench-keep-target-") as tmp:
        out = args.out if args.out is not None else Path(tmp)
        for path in paths:
            name, dataset = run_scenario(path, out, args.runs, args.workers, args.select)
            in_range, seconds = study_arrays(dataset)
            tables[name] = policy_rows(in_range, seconds)
            lost[name] = {p: lost_runs(v) for p, v in in_range.items()}
            print(format_table(name, tables[name]), end="\n\n", flush=True)
    print(format_totals(totals(tables)))
    if args.select:
        names = [str(c["name"]) for c in CANDIDATES]
        times = time_alone(paths[0], names)
        print(f"\nplan time alone on {paths[0].stem} ({SELECT_TIMING_RUNS} runs, median):")
        for name in names:
            print(f"  {name:<16s} {1e3 * times[name]:7.2f} ms")
        chosen = select_candidate(tables, times)
        print(f"\nselected for {RECOMMENDED!r}: {chosen} (fewest runs lost; ties by plan time)")
        return 0
    checks = target_checks(lost)
    if checks:
        alone = time_alone(paths[0], [RECOMMENDED])[RECOMMENDED]
        checks.append(
            TargetCheck(
                alone <= SELECT_PLAN_CEILING,
                f"{RECOMMENDED} plans in {1e3 * alone:.2f} ms (median over the tracking plans"
                f" of {SELECT_TIMING_RUNS} runs of {paths[0].stem}, certificate included,"
                f" timed alone), at most {1e3 * SELECT_PLAN_CEILING:g} ms",
            )
        )
        print(f"\ntarget for {RECOMMENDED!r} (issue 10):")
        for check in checks:
            print(check.line())
    else:
        print(f"\nno policy {RECOMMENDED!r} (with rvi, rvi-kalman) in every scenario: not checked")
    return 0


if __name__ == "__main__":
    sys.exit(main())
