"""``infoacq plan``: the plan of one planning problem (step 0 of a run of a scenario)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from ..errors import ConfigError
from .commands import _int_at_least, _load_scenario, command

__all__: list[str] = []


def _configure_plan(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", metavar="CONFIG", help="scenario file (or built-in name, e.g. paper)")
    p.add_argument(
        "--method",
        help="planner: greedy, exhaustive, rvi or anytime (default: the scenario's first rvi"
        " policy, else its first policy); the scenario's first policy of that method, or, if it"
        " has none, the default policy's settings with this method (said on stderr)",
    )
    p.add_argument("--horizon", type=_int_at_least(1), help="planning horizon N")
    p.add_argument(
        "--epsilon",
        type=_pruning_number("epsilon"),
        help="redundancy tolerance ε (rvi; inf allowed)",
    )
    p.add_argument(
        "--delta", type=_pruning_number("delta"), help="crossing distance δ (rvi; inf allowed)"
    )
    p.add_argument(
        "--run",
        type=_int_at_least(0),
        default=0,
        help="Monte-Carlo run whose initial state is planned from (default 0)",
    )
    p.add_argument(
        "--no-certify",
        dest="certify",
        action="store_false",
        default=None,
        help="skip the optimality certificate (lower_bound is then null; default: the"
        " policy's certify setting)",
    )
    p.add_argument("--json", action="store_true", help="print the plan as one JSON object")


def _pruning_number(flag: str) -> Any:
    """An argparse type for ``--epsilon``/``--delta``: RVI's declared option (its range, and
    ``inf`` where the option allows it, as in a scenario file)."""

    def parse(text: str) -> float:
        from ..errors import ModelError
        from ..planning import planner_spec

        value: float | str
        try:
            value = float(text)
        except ValueError:
            value = text  # refused by the option's check, as not a number
        try:
            return float(planner_spec("rvi").option(flag).check(value, flag))
        except ModelError as exc:
            raise argparse.ArgumentTypeError(str(exc).removeprefix(f"{flag}: ")) from None

    parse.__name__ = flag
    return parse


def _plan_policy(scenario: Any, args: argparse.Namespace) -> Any:
    """The policy ``infoacq plan`` plans with: the scenario's first policy of ``--method``;
    without ``--method`` its first rvi policy, else its first. A ``--method`` no policy uses
    borrows the settings of that default policy (filter, predictor, horizon, ε, δ, cost,
    certify) without its planner-specific options, and says so on stderr."""
    from dataclasses import replace

    from ..sim.scenario import METHODS, PRUNING_OPTIONS

    if args.method is not None and args.method not in METHODS:
        raise ConfigError(
            f"--method: unknown planner {args.method!r}; choose one of {', '.join(METHODS)}"
        )
    policies = [scenario.policy(name) for name in scenario.policy_names]
    default = next((p for p in policies if p.method == "rvi"), policies[0])
    if args.method is None:
        policy = default
    else:
        policy = next((p for p in policies if p.method == args.method), None)
        if policy is None:
            policy = replace(default, method=args.method, options=())
            dropped = " without its options" if default.options else ""
            print(
                f"infoacq plan: no policy of scenario {scenario.name!r} uses {args.method};"
                f" planning with {args.method} and the settings of policy {default.name!r}"
                f" (filter {default.filter}, horizon {default.horizon}){dropped}",
                file=sys.stderr,
            )
    for flag in ("epsilon", "delta"):
        if getattr(args, flag) is not None and flag not in PRUNING_OPTIONS[policy.method]:
            raise ConfigError(
                f"--{flag} applies to rvi only, not to {policy.method} (the anytime planner's"
                " starting epsilon and delta are set in its policy's options table)"
            )
    changes = {
        k: getattr(args, k)
        for k in ("horizon", "epsilon", "delta", "certify")
        if getattr(args, k) is not None
    }
    return replace(policy, **changes)


@command("plan", "plan at step 0 of a scenario and print the plan", _configure_plan)
def _plan(args: argparse.Namespace) -> int:
    from ..budget import using_memory
    from ..models.team import control_text
    from ..planning import plan, plan_to_dict
    from ..sim.world import check_runnable, initial_problem

    scenario = _load_scenario(args.config)
    policy = _plan_policy(scenario, args)
    check_runnable(scenario, [policy])  # the check of infoacq run, for this policy
    with using_memory(policy.memory):
        problem = initial_problem(scenario, policy, args.run)
        options = policy.plan_options()
        result = plan(problem, method=policy.method, certify=policy.certify, **options)
    x0 = problem.x0
    data = plan_to_dict(result)
    if args.json:
        print(json.dumps(data, allow_nan=False))
        return 0
    print(
        f"plan by {data['method']} over horizon N={result.horizon} from"
        f" x0={_vector(x0)}, run {args.run} of scenario {scenario.name!r}"
    )
    for k, u in enumerate(data["controls"]):
        print(f"  u_{k} = #{u:<3d} {control_text(problem.robot, u)}")
    print(f"cost log det Σ_N = {result.cost:.6g}")
    if data["lower_bound"] is not None:
        print(
            f"lower bound      = {data['lower_bound']:.6g}"
            f" (gap certificate {data['gap_certificate']:.3g})"
        )
    print(
        f"nodes expanded {data['nodes_expanded']}, kept {data['nodes_kept']},"
        f" {1e3 * data['seconds']:.2f} ms"
    )
    return 0


def _vector(x: Any) -> str:
    return "[" + ", ".join(f"{float(v):.3g}" for v in x) + "]"
