"""The command line: a tiny study end to end, plot, plan, and every error path."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import infoacq
from infoacq import cli
from infoacq.cli import main
from infoacq.plots import FIGURES
from infoacq.sim.config import builtin_scenario, dump_toml
from infoacq.sim.montecarlo import RESULTS_FILE, load_results
from tests.helpers import TINY, assert_identical


@pytest.fixture(scope="module")
def tiny_toml(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("cfg") / "tiny.toml"
    path.write_text(TINY)
    return path


def tiny_study_args(config: Path, out: Path, *, workers: int = 1, quiet: bool = True) -> list[str]:
    """The arguments of ``infoacq run`` for the tiny study (2 runs × 4 steps) into ``out``."""
    args = ["run", str(config), "--runs", "2", "--steps", "4", "--out", str(out)]
    return [*args, "--workers", str(workers), *(["--quiet"] if quiet else [])]


@pytest.fixture(scope="module")
def study_dir(tiny_toml: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny study run through ``infoacq run`` in-process (2 runs × 4 steps)."""
    out = tmp_path_factory.mktemp("cli") / "study"
    status = main(tiny_study_args(tiny_toml, out))
    assert status == 0
    return out


def one_error_line(capsys: pytest.CaptureFixture[str], status: int) -> str:
    """Assert the contract of an error: exit 2 and exactly one line on stderr."""
    captured = capsys.readouterr()
    assert status == 2, captured
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("infoacq: error: ")
    assert "Traceback" not in captured.err
    return lines[0]


# --------------------------------------------------------------------------- studies


@pytest.mark.slow
def test_run_writes_data_figures_and_summary(study_dir: Path) -> None:
    ds = load_results(study_dir)
    assert ds.sizes["run"] == 2 and ds.sizes["step"] == 5
    for name in FIGURES:
        for ext in ("png", "pdf"):
            path = study_dir / "figures" / f"{name}.{ext}"
            assert path.stat().st_size > 1000, path
    assert (study_dir / "figures" / "figure1.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (study_dir / "figures" / "figure1.pdf").read_bytes()[:5] == b"%PDF-"
    summary = json.loads((study_dir / "summary.json").read_text())
    assert summary["runs"] == 2 and summary["steps"] == 4


@pytest.mark.slow
def test_run_prints_table_claims_and_files(
    study_dir: Path, tiny_toml: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Re-running the same command resumes: nothing is computed, the output is printed again.
    status = main(tiny_study_args(tiny_toml, study_dir, quiet=False))
    out = capsys.readouterr()
    assert status == 0
    lines = out.out.splitlines()
    assert lines[0].startswith("policy") and "pos RMSE [m]" in lines[0]
    assert lines[1].startswith("greedy") and lines[2].startswith("rvi")
    assert "Paper claims" in out.out and "position RMSE" in out.out
    assert str(study_dir / RESULTS_FILE) in out.out
    assert "0 computed" in out.err and "resumed: 2 runs were already done" in out.err


@pytest.mark.slow
def test_plot_redraws_figures(study_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for path in (study_dir / "figures").iterdir():
        path.unlink()
    assert main(["plot", str(study_dir), "--run", "1"]) == 0
    printed = capsys.readouterr().out.split()
    assert len(printed) == 2 * len(FIGURES)
    assert all(Path(p).is_file() for p in printed)


@pytest.mark.slow
def test_reproduce_runs_the_paper_scenario(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status = main(
        [
            "reproduce",
            "--runs",
            "1",
            "--steps",
            "2",
            "--out",
            str(tmp_path),
            "--workers",
            "1",
            "--quiet",
        ]
    )
    out = capsys.readouterr().out
    assert status == 0
    ds = load_results(tmp_path)
    assert ds.attrs["config_toml"].startswith('name = "paper"')
    assert {"greedy", "rvi"} <= {str(p) for p in ds["policy"].values}
    assert "Paper claims" in out and (tmp_path / "figures" / "figure1.png").is_file()


@pytest.mark.slow
def test_python_dash_m_with_two_workers(study_dir: Path, tiny_toml: Path, tmp_path: Path) -> None:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.run(
        [sys.executable, "-m", "infoacq", *tiny_study_args(tiny_toml, tmp_path / "sub", workers=2)],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Paper claims" in proc.stdout
    # Same results as the in-process single-worker study.
    assert_identical(load_results(tmp_path / "sub"), load_results(study_dir))


# --------------------------------------------------------------------------- plan


def plan_json(capsys: pytest.CaptureFixture[str], *args: str) -> dict[str, object]:
    return plan_json_and_notes(capsys, *args)[0]


def plan_json_and_notes(
    capsys: pytest.CaptureFixture[str], *args: str
) -> tuple[dict[str, object], list[str]]:
    """The plan ``infoacq plan ... --json`` prints, and the lines it writes to stderr."""
    assert main(["plan", *args, "--json"]) == 0
    captured = capsys.readouterr()
    return json.loads(captured.out), captured.err.strip().splitlines()


def test_plan_json_object(tiny_toml: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = plan_json(capsys, str(tiny_toml), "--horizon", "3")
    for key in ("controls", "cost", "nodes_expanded", "nodes_kept", "seconds"):
        assert key in data
    assert len(data["controls"]) == 3  # type: ignore[arg-type]
    assert data["method"] == "rvi"  # the file's first rvi policy (greedy comes first)
    assert data["lower_bound"] is not None and data["gap_certificate"] >= 0.0


def test_plan_methods_agree_with_exhaustive_search(
    tiny_toml: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    exact = plan_json(capsys, str(tiny_toml), "--method", "exhaustive", "--horizon", "3")
    rvi0 = plan_json(
        capsys,
        str(tiny_toml),
        "--method",
        "rvi",
        "--horizon",
        "3",
        "--epsilon",
        "0",
        "--delta",
        "0",
    )
    rvi = plan_json(capsys, str(tiny_toml), "--method", "rvi", "--horizon", "3")
    greedy = plan_json(capsys, str(tiny_toml), "--method", "greedy", "--horizon", "3")
    # ε = δ = 0 prunes nothing that matters: RVI's cost equals the exhaustive optimum, and no
    # planner beats the optimum.
    assert rvi0["cost"] == pytest.approx(exact["cost"], rel=1e-12, abs=1e-12)
    for other in (rvi, greedy):
        assert float(other["cost"]) >= float(exact["cost"]) - 1e-9  # type: ignore[arg-type]
    assert int(exact["nodes_expanded"]) >= int(rvi["nodes_expanded"])  # type: ignore[call-overload]


def test_plan_text_output(tiny_toml: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", str(tiny_toml), "--method", "rvi"]) == 0
    out = capsys.readouterr().out
    assert "plan by rvi over horizon N=2" in out
    assert "u_0 = #" in out and "u_1 = #" in out and "nodes expanded" in out


KALMAN_ONLY = TINY.replace('method = "greedy"', 'method = "greedy"\nfilter = "kalman"').replace(
    'method = "rvi"', 'method = "rvi"\nfilter = "kalman"'
)


def test_plan_with_a_method_no_policy_uses_says_so_and_keeps_the_filter(
    tmp_path: Path, tiny_toml: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--method exhaustive`` on a scenario of Kalman policies plans with the Kalman filter
    (not quietly the unknown-input filter), said on stderr: the same plan as a scenario that
    declares that policy."""
    kalman = tmp_path / "kalman.toml"
    kalman.write_text(KALMAN_ONLY)
    declared = tmp_path / "declared.toml"
    declared.write_text(
        KALMAN_ONLY.replace(
            "[study]",
            '[[policies]]\nname = "ex"\nmethod = "exhaustive"\nfilter = "kalman"\n[study]',
        )
    )
    borrowed, notes = plan_json_and_notes(capsys, str(kalman), "--method", "exhaustive")
    assert len(notes) == 1
    assert notes[0].startswith("infoacq plan: no policy of scenario 'tiny' uses exhaustive")
    assert "settings of policy 'rvi' (filter kalman, horizon 2)" in notes[0]
    direct, notes = plan_json_and_notes(capsys, str(declared), "--method", "exhaustive")
    assert notes == []
    for key in ("controls", "cost", "states", "lower_bound"):
        assert borrowed[key] == direct[key]
    uif = plan_json(capsys, str(tiny_toml), "--method", "exhaustive")
    assert uif["cost"] != direct["cost"]  # the filter matters: the borrowed one is kept


def test_plan_a_method_no_policy_uses_on_a_bearing_only_world(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The shipped bearing-only world has Kalman policies only; the unknown-input filter is
    refused for it, so planning with another method must keep the Kalman filter."""
    data, notes = plan_json_and_notes(
        capsys, "bearing-only", "--method", "exhaustive", "--horizon", "2"
    )
    assert len(notes) == 1 and "settings of policy 'rvi-kalman' (filter kalman" in notes[0]
    assert data["method"] == "exhaustive" and len(data["controls"]) == 2  # type: ignore[arg-type]


def test_plan_epsilon_inf_as_in_a_scenario_file(
    tmp_path: Path, tiny_toml: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "inf.toml"
    path.write_text(TINY.replace("horizon = 2", "horizon = 3\nepsilon = inf"))
    from_file = plan_json(capsys, str(path), "--method", "rvi")
    flag = plan_json(capsys, str(tiny_toml), "--epsilon", "inf", "--horizon", "3")
    for key in ("controls", "cost", "lower_bound", "nodes_kept"):
        assert from_file[key] == flag[key]
    finite = plan_json(capsys, str(tiny_toml), "--horizon", "3")
    assert int(flag["nodes_kept"]) <= int(finite["nodes_kept"])  # type: ignore[call-overload]


@pytest.mark.parametrize("role", ["filter", "predictor"])
def test_plan_and_run_refuse_the_unknown_input_filter_of_a_bearing_only_world_alike(
    role: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """One check of a policy's filters against the sensor, for ``run`` and ``plan``: the same
    one line (naming the policy), and nothing written to ``--out``."""
    config = builtin_scenario("bearing-only").to_dict()
    rvi = next(p for p in config["policies"] if p["name"] == "rvi-kalman")
    rvi[role] = "uif"
    path = tmp_path / "uif.toml"
    path.write_text(dump_toml(config))
    out = tmp_path / "out"
    lines = [
        one_error_line(capsys, main(["plan", str(path), "--no-certify"])),
        one_error_line(capsys, main(["run", str(path), "--runs", "1", "--out", str(out)])),
    ]
    assert lines[0] == lines[1]
    assert f"policy 'rvi-kalman' ({role} 'uif'): the unknown input is not observable" in lines[0]
    assert not out.exists()


#: TOML nested beyond any reader's recursion: 100,000 arrays, 5,000 inline tables.
DEEP_TOML = {
    "arrays": "x = " + "[" * 100_000 + "]" * 100_000 + "\n",
    "inline-tables": "x = " + "{a = " * 5000 + "1" + "}" * 5000 + "\n",
}


@pytest.mark.parametrize("kind", sorted(DEEP_TOML))
@pytest.mark.parametrize("command", ["run", "plan", "verify"])
def test_toml_nested_too_deeply_is_one_line(
    kind: str, command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "deep.toml"
    path.write_text(TINY + DEEP_TOML[kind])
    out = tmp_path / "out"
    extra = ["--out", str(out)] if command == "run" else []
    line = one_error_line(capsys, main([command, str(path), *extra]))
    assert f"{path}: invalid TOML (arrays or inline tables nested too deeply" in line
    assert not out.exists()


@pytest.mark.parametrize("kind", sorted(DEEP_TOML))
def test_a_results_folder_with_a_deeply_nested_scenario_copy_is_one_line(
    kind: str, tiny_toml: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The copy of the scenario in a results folder is read by the same reader."""
    out = tmp_path / "study"
    assert main(tiny_study_args(tiny_toml, out)) == 0
    (out / "scenario.toml").write_text(TINY + DEEP_TOML[kind])
    capsys.readouterr()
    line = one_error_line(capsys, main(tiny_study_args(tiny_toml, out)))
    assert "scenario.toml: invalid TOML (arrays or inline tables nested too deeply" in line


# --------------------------------------------------------------------------- version, errors


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"infoacq {infoacq.__version__}"


def test_every_subcommand_is_registered() -> None:
    assert {"reproduce", "run", "plot", "plan"} <= set(cli.COMMANDS)
    help_text = cli.build_parser().format_help()
    for name in cli.COMMANDS:
        assert name in help_text


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        ([], "required: COMMAND"),
        (["frobnicate"], "invalid choice: 'frobnicate'"),
        (["run"], "SCENARIO.toml"),
        (["run", "x.toml", "--runs", "0"], "--runs: expected an integer >= 1, got 0"),
        (["run", "x.toml", "--workers", "two"], "--workers: expected an integer >= 1"),
        (["run", "x.toml", "--bogus"], "unrecognized arguments: --bogus"),
        (["run", "{missing}"], "scenario file not found"),
        (["run", "{bad_toml}"], "invalid TOML"),
        (["run", "{bad_key}"], "unknown key"),
        (["run", "{tiny}", "--out", "{file}"], "not a directory"),
        pytest.param(  # runs a study first (module-scoped)
            ["run", "{tiny}", "--runs", "1", "--out", "{study}", "--quiet"],
            "different config",
            marks=pytest.mark.slow,
        ),
        (
            ["run", "{tiny}", "--out", "{tmp}/c", "--cluster", "nowhere", "--quiet"],
            "cluster must be",
        ),
        (["plot", "{tmp}/none"], "no such study directory"),
        (["plot", "{tmp}"], "no study results"),
        (["plan", "{tiny}", "--method", "bogus"], "unknown planner 'bogus'"),
        (["plan", "{tiny}", "--method", "greedy", "--epsilon", "0.1"], "--epsilon applies"),
        (["plan", "{tiny}", "--epsilon", "-1"], "--epsilon: must be >= 0; got -1.0"),
        (["plan", "{tiny}", "--delta", "nan"], "--delta: must be a finite number"),
        (["plan", "{tiny}", "--epsilon", "lots"], "--epsilon: must be a number; got 'lots'"),
        (["plan", "{tiny}", "--delta", "-1"], "--delta: must be >= 0; got -1.0"),
        (["plan", "{missing}"], "scenario file not found"),
        (["plan", "{tiny}", "--horizon", "0"], "--horizon: expected an integer >= 1"),
    ],
)
def test_errors_print_one_line_and_exit_2(
    argv: list[str],
    needle: str,
    tiny_toml: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    request: pytest.FixtureRequest,
) -> None:
    (tmp_path / "bad.toml").write_text("[[[ not toml")
    (tmp_path / "key.toml").write_text(TINY + "\n[sensor]\nmax_rnage = 3\n")
    (tmp_path / "file").write_text("")
    paths = {
        "missing": str(tmp_path / "missing.toml"),
        "bad_toml": str(tmp_path / "bad.toml"),
        "bad_key": str(tmp_path / "key.toml"),
        "tiny": str(tiny_toml),
        "file": str(tmp_path / "file"),
        # Only the case that needs a finished study runs one (module-scoped, shared).
        "study": str(request.getfixturevalue("study_dir")) if "{study}" in argv else "",
        "tmp": str(tmp_path),
    }
    line = one_error_line(capsys, main([a.format(**paths) for a in argv]))
    assert needle in line


def test_ctrl_c_during_a_study_is_one_line_and_exit_130(
    tiny_toml: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import infoacq.sim.study as mc

    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(mc, "run_study", interrupted)
    status = main(["run", str(tiny_toml), "--out", str(tmp_path), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 130
    assert len(err) == 1 and "re-run the same command to resume" in err[0]


def _disk_full(*args: object, **kwargs: object) -> None:
    raise OSError(errno.ENOSPC, "No space left on device")


@pytest.mark.slow
@pytest.mark.parametrize("where", ["results", "runs"])
def test_a_full_disk_names_the_file_and_says_free_space_and_resume(
    where: str,
    tiny_toml: Path,
    study_dir: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import numpy as np

    from infoacq import _atomic

    out = tmp_path / "study"
    with monkeypatch.context() as patch:
        if where == "results":  # the netCDF file, after every run is saved
            patch.setattr(_atomic, "_write_file", _disk_full)
        else:  # the first run file
            patch.setattr(np, "savez", _disk_full)
        line = one_error_line(capsys, main(tiny_study_args(tiny_toml, out)))
    name = "results.nc" if where == "results" else "run_00000.npz"
    assert line.endswith(f"{name}: no space left on device; free space and re-run to resume")
    assert not [p for p in out.rglob(".*") if ".tmp-" in p.name]
    assert main(tiny_study_args(tiny_toml, out)) == 0  # space freed: the re-run resumes
    assert_identical(load_results(out), load_results(study_dir))


@pytest.mark.parametrize(("signame", "status"), [("SIGTERM", 143), ("SIGHUP", 129)])
def test_a_stop_signal_during_a_study_is_one_line_and_128_plus_its_number(
    signame: str,
    status: int,
    tiny_toml: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import signal

    import infoacq.sim.study as mc

    signum = getattr(signal, signame)

    def stopped(*args: object, **kwargs: object) -> None:
        signal.raise_signal(signum)  # through the handler main installs

    monkeypatch.setattr(mc, "run_study", stopped)
    before = signal.getsignal(signum)  # the default, or ignored under nohup
    assert main(["run", str(tiny_toml), "--out", str(tmp_path), "--quiet"]) == status
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"infoacq: interrupted ({signame});"), err
    assert signal.getsignal(signum) is before  # restored after the command


def test_study_help_documents_the_exit_statuses(capsys: pytest.CaptureFixture[str]) -> None:
    for name in ("run", "reproduce"):
        assert main([name, "--help"]) == 0
        text = " ".join(capsys.readouterr().out.split())
        assert "130, 143, 129" in text and "the same command resumes" in text
        assert "--wait" in text


@pytest.mark.slow
def test_a_study_estimated_to_take_hours_is_warned_about(
    tiny_toml: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from infoacq.sim.config import estimate

    # Any study "takes hours" once the threshold is below its estimate; --quiet silences it.
    monkeypatch.setattr(estimate, "WARN_SECONDS", 0.0)
    assert main(tiny_study_args(tiny_toml, tmp_path / "a", quiet=False)) == 0
    err = capsys.readouterr().err
    assert "infoacq: warning: this study may take about" in err
    assert main(tiny_study_args(tiny_toml, tmp_path / "b", quiet=True)) == 0
    assert "warning" not in capsys.readouterr().err
