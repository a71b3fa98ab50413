"""``infoacq run`` gives bitwise-equal results with one worker and with two, on every shipped
scenario.

With one worker both runs are computed in this process, one after the other; with two, each
in its own worker process. A result that depends on what ran before it in a process (a
cache whose contents change an answer) differs between the two: ``office-se2``'s run 1
certified its first ``greedy-kalman`` plan at −27.08 after run 0 and at −27.18 on its own
(the reachable sets remembered from run 0's policies under a larger budget), so two runs of
one step each are enough to show it. Policies with a ``time_budget`` stop their rounds by
the wall clock, so their node counts (and possibly their plans) depend on the machine's
load: they are left out with ``--policies``. The figures are not drawn (their own tests
cover them; they are most of the cost of a study this small).
"""

from __future__ import annotations

from pathlib import Path

import pytest

import infoacq.plots
from infoacq.cli import main
from infoacq.sim.montecarlo import load_results
from infoacq.sim.scenario import builtin_scenario, builtin_scenario_names
from tests.helpers import assert_identical


def _clock_free_policies(name: str) -> list[str]:
    """The scenario's policies that do not stop by the wall clock (no ``time_budget``)."""
    scenario = builtin_scenario(name)
    return [
        p
        for p in scenario.policy_names
        if dict(scenario.policy(p).options).get("time_budget") is None
    ]


@pytest.mark.slow
@pytest.mark.parametrize("name", builtin_scenario_names())
def test_one_and_two_workers_give_bitwise_equal_results(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(infoacq.plots, "save_figures", lambda *args, **kwargs: [])
    policies = _clock_free_policies(name)
    assert policies, f"{name}: every policy has a time budget; nothing to compare"
    chosen = [] if policies == list(builtin_scenario(name).policy_names) else policies
    results = []
    for workers in (1, 2):
        out = tmp_path / f"workers-{workers}"
        args = ["run", name, "--runs", "2", "--steps", "1", "--workers", str(workers)]
        args += ["--out", str(out), "--quiet"]
        args += ["--policies", ",".join(chosen)] if chosen else []
        status = main(args)
        assert status == 0, capsys.readouterr().err
        results.append(load_results(out))
    one, two = results
    assert list(one["policy"].values) == policies
    assert_identical(one, two)
