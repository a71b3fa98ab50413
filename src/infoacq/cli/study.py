"""``infoacq reproduce``, ``infoacq run`` and ``infoacq plot``: a study and its figures."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any, TextIO

from ..errors import ConfigError
from .commands import _int_at_least, _load_scenario, command
from .signals import _exit_status, _signal_name, stop_line

__all__: list[str] = []


def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


_STUDY_EPILOG = (
    "Exit status: 0 done; 2 an error (bad input, a full disk, --out in use by another study);"
    " after Ctrl-C, SIGTERM or SIGHUP 128 + the signal's number (130, 143, 129): the workers"
    " are stopped, finished runs are kept, and re-running the same command resumes."
)


def _steps(text: str) -> int | str:
    """``--steps``: an integer >= 1 or ``track``."""
    from ..sim.config.policies import STEPS_TRACK

    if text == STEPS_TRACK:
        return STEPS_TRACK
    try:
        return _int_at_least(1)(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"expected an integer >= 1 or {STEPS_TRACK!r}, got {text!r}"
        ) from None


_steps.__name__ = "integer >= 1 or 'track'"


def _study_options(p: argparse.ArgumentParser, default_out: str | None) -> None:
    p.epilog = _STUDY_EPILOG
    p.add_argument("--runs", type=_int_at_least(1), help="Monte-Carlo runs (default: scenario's)")
    p.add_argument(
        "--steps",
        type=_steps,
        help="time steps per run, or 'track': to the end of the recorded tracks (default:"
        " scenario's)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None if default_out is None else Path(default_out),
        help=f"output directory (default: {default_out or 'infoacq-<scenario name>'});"
        " re-running into it resumes an interrupted study",
    )
    p.add_argument(
        "--workers",
        type=_int_at_least(1),
        default=None,
        help="worker processes (default: the number of available cores)",
    )
    p.add_argument(
        "--cluster",
        metavar="ADDR",
        help="run on Dask: 'local' starts a local cluster, tcp://host:port connects to one"
        " (needs infoacq[dask])",
    )
    p.add_argument(
        "--policies",
        metavar="NAME[,NAME...]",
        type=_policy_list,
        default=None,
        help="run only these of the scenario's policies (default: all); the study directory"
        " then holds that subset",
    )
    p.add_argument(
        "--wait",
        action="store_true",
        help="if another study is writing into --out, wait for it to finish (default: refuse)",
    )
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress or status messages (progress otherwise goes to stderr: a bar on a"
        " terminal, else a line every few seconds)",
    )


def _policy_list(text: str) -> tuple[str, ...]:
    names = tuple(name.strip() for name in text.split(","))
    if not all(names):
        raise argparse.ArgumentTypeError(
            f"expected policy names separated by commas, like greedy,rvi; got {text!r}"
        )
    return names


def _say(args: argparse.Namespace, text: str, stream: TextIO | None = None) -> None:
    if not getattr(args, "quiet", False):
        print(text, file=stream or sys.stderr, flush=True)


def _study(args: argparse.Namespace, scenario: Any, out: Path) -> int:
    from ..plots import save_figures
    from ..report import format_claims, format_table
    from ..sim.claims import Claim
    from ..sim.executors import stop_forkserver
    from ..sim.scenario import with_overrides
    from ..sim.store import finished_runs
    from ..sim.study import run_study

    overrides = {k: getattr(args, k) for k in ("runs", "steps") if getattr(args, k) is not None}
    if overrides:
        scenario = with_overrides(scenario, **overrides)
    workers = args.workers if args.workers is not None else _default_workers()
    if not args.quiet:
        from ..estimation._specialise import announce_compiling
        from ..sim.config.estimate import study_estimate

        announce_compiling()

        warning = study_estimate(scenario).warning
        if warning is not None:
            print(f"infoacq: warning: {warning}", file=sys.stderr, flush=True)
    runs = int(scenario.study.runs)
    where = f"Dask cluster {args.cluster}" if args.cluster else f"{workers} worker(s)"

    def interrupted(name: str) -> str:
        done = len(finished_runs(out))
        return (
            f"infoacq: interrupted ({name}); {done} of {runs} runs are saved in {out};"
            " re-run the same command to resume"
        )

    try:
        with stop_line(interrupted):
            result = run_study(
                scenario,
                out,
                workers=workers,
                cluster=args.cluster,
                progress=False if args.quiet else None,
                policies=args.policies,
                wait=args.wait,
            )
    except KeyboardInterrupt as exc:
        print(interrupted(_signal_name(exc)), file=sys.stderr, flush=True)
        return _exit_status(exc)
    finally:
        stop_forkserver()  # it holds our stdout and stderr
    resumed = (
        f", resumed: {result.runs_reused} runs were already done" if result.runs_reused else ""
    )
    _say(
        args,
        f"infoacq: study {scenario.name!r}: {runs} runs x {scenario.study.steps} steps,"
        f" policies {', '.join(map(str, result.dataset['policy'].values))};"
        f" {result.runs_computed} computed"
        f" on {where} in {result.seconds:.1f} s{resumed}",
    )
    figures = save_figures(result.dataset, out / "figures")
    summary = result.summary
    print(format_table(summary["policies"]))
    if summary["claims"]:
        print("\nPaper claims (Section VI), steps 1..T:")
        print(format_claims([Claim(**c) for c in summary["claims"]]))
    print("\nFiles:")
    for role, path in result.files.items():
        print(f"  {role:<13}{path}")
    print(
        f"  {'figures':<13}{out / 'figures'} ({', '.join(sorted({p.stem for p in figures}))};"
        " png and pdf)"
    )
    return 0


def _configure_reproduce(p: argparse.ArgumentParser) -> None:
    _study_options(p, default_out="infoacq-paper")


@command(
    "reproduce",
    "run the paper's experiment (Section VI) and write figures, data and a summary table",
    _configure_reproduce,
)
def _reproduce(args: argparse.Namespace) -> int:
    from ..sim.scenario import builtin_scenario

    return _study(args, builtin_scenario("paper"), args.out)


def _configure_run(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", metavar="SCENARIO.toml", help="scenario file (or built-in name)")
    _study_options(p, default_out=None)


@command("run", "run the Monte-Carlo study of a scenario file", _configure_run)
def _run(args: argparse.Namespace) -> int:
    scenario = _load_scenario(args.scenario)
    out = args.out if args.out is not None else Path(f"infoacq-{scenario.name}")
    return _study(args, scenario, out)


def _configure_plot(p: argparse.ArgumentParser) -> None:
    p.add_argument("results", metavar="RESULTS_DIR", type=Path, help="a study directory")
    p.add_argument(
        "--run",
        type=_int_at_least(0),
        default=0,
        help="run shown as the example trajectory (default 0)",
    )


@command("plot", "redraw the figures of a finished study from its saved data", _configure_plot)
def _plot(args: argparse.Namespace) -> int:
    from ..plots import save_figures
    from ..sim.store import load_results

    if not args.results.is_dir():
        raise ConfigError(f"{args.results}: no such study directory")
    ds = load_results(args.results)
    written = save_figures(ds, args.results / "figures", run=args.run)
    for path in written:
        print(path)
    return 0
