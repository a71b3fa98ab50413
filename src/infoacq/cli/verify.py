"""``infoacq verify``: a scenario checked against the paper's assumptions, lemmas and bounds."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from .commands import _int_at_least, _load_scenario, command

if TYPE_CHECKING:
    from ..theory.evidence import VerifyReport

__all__: list[str] = []


def _configure_verify(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file or built-in name")
    p.add_argument(
        "--samples", type=_int_at_least(1), default=8, help="sampled start states (default 8)"
    )
    p.add_argument("--seed", type=int, default=None, help="master seed (default: the study's)")
    p.add_argument(
        "--pairs",
        type=_int_at_least(1),
        default=None,
        help="sampled pairs for L_f and L_m (default: the minimum the reachable region needs"
        " to decide, at least 1000)",
    )
    p.add_argument(
        "--lemma-samples",
        type=_int_at_least(1),
        default=400,
        help="sampled covariance pairs for Lemmas 1 and 4 (default 400)",
    )
    p.add_argument(
        "--depth", type=_int_at_least(0), default=1, help="certificate depth (default 1)"
    )
    p.add_argument("--policy", default=None, help="policy whose planner settings are used")
    p.add_argument("--plain", action="store_true", help="plain-text table")


def _verify_table(report: VerifyReport, width: int = 120) -> str:
    """A :class:`~infoacq.theory.evidence.VerifyReport` as a ``rich`` table and its verdict."""
    import io

    from rich.console import Console
    from rich.table import Table

    from ..report import format_value

    table = Table(title=f"infoacq verify: {report.scenario}", show_lines=True)
    table.add_column("check", overflow="fold", max_width=34)
    table.add_column("status")
    table.add_column("value", justify="right")
    table.add_column("evidence", overflow="fold")
    style = {"pass": "green", "fail": "bold red", "inconclusive": "bold yellow", "info": "cyan"}
    for c in report.checks:
        status = f"[{style[c.status]}]{c.status}[/]"
        table.add_row(c.name, status, format_value(c.value), c.evidence)
    buf = io.StringIO()
    Console(file=buf, width=width, force_terminal=False, color_system=None).print(table)
    return buf.getvalue() + report.verdict


@command(
    "verify",
    "check a scenario against the paper's assumptions, lemmas and bounds; exit 0 all checks"
    " hold, 1 a check fails, 3 none fails but some are inconclusive (too few samples), 2 a usage"
    " or configuration error",
    _configure_verify,
)
def _verify(args: argparse.Namespace) -> int:
    from ..report import format_verify_table
    from ..sim.verification import verify_scenario

    report = verify_scenario(
        _load_scenario(args.scenario),
        samples=args.samples,
        seed=args.seed,
        pairs=args.pairs,
        lemma_samples=args.lemma_samples,
        depth=args.depth,
        policy=args.policy,
    )
    print(format_verify_table(report) if args.plain else _verify_table(report))
    return int(report.exit_code)
