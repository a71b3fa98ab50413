"""``infoacq verify`` on the worlds of issue 11: an SE(2) robot is checked (and correctly),
a linearised sensor, a map and a team are refused with a one-line reason and fix."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from infoacq.cli import main
from infoacq.errors import ModelError
from infoacq.models import SE2Robot
from infoacq.sim.scenario import Scenario, builtin_scenario, with_overrides
from infoacq.sim.verification import verify_scenario
from infoacq.sim.world import obstacle_map, robot_model, sensor_model
from tests.test_cli import one_error_line

SPEEDS = [0.0, 1.0]
TURNS = [-30.0, 0.0, 30.0]  # degrees per second
WEIGHT = 1.5


def _small(**changes: object) -> Scenario:
    """The range-bearing scenario with the paper's sensor (no range limit) and one short
    pruning policy (fast to verify)."""
    base = with_overrides(
        builtin_scenario("range-bearing"),
        policies=[{"name": "rvi", "method": "rvi", "filter": "uif", "allow_unstable": True}],
        sensor={"max_range": 1000.0},
        **{"planner.horizon": 2, "planner.epsilon": 0.0, "planner.delta": 0.0},
    )
    return with_overrides(base, **changes)


def _se2_lipschitz(robot: SE2Robot) -> float:
    """The exact L_f of the unicycle under the pose metric, written out.

    A primitive moves the position by ``R(θ) D`` (``|D| = c = |v| τ |sinc(ωτ/2)|``) and turns
    by ``ωτ``. For two poses ``Δθ`` apart, with ``s = 2|sin(Δθ/2)|`` and ``a = |Δp|``: the
    heading chord stays ``w s``; the positions move apart by at most ``a + c s`` (the rotated
    displacements differ by ``c s``). So the ratio of squared distances is at most
    ``((r + c)² + w²)/(r² + w²)`` with ``r = a/s``, attained by aligned offsets, largest at
    ``r² + r c − w² = 0``.
    """
    tau, w = robot.tau, robot.heading_weight
    best = 1.0
    for v, omega in robot.controls:
        half = omega * tau / 2.0
        c = abs(v) * tau * (1.0 if half == 0.0 else abs(math.sin(half) / half))
        r = (-c + math.sqrt(c * c + 4.0 * w * w)) / 2.0
        best = max(best, math.sqrt(((r + c) ** 2 + w * w) / (r * r + w * w)))
    return best


@pytest.mark.slow
def test_an_se2_robot_is_verified_and_its_lipschitz_constant_is_the_closed_form() -> None:
    scenario = _small(
        robot={
            "type": "se2",
            "speeds": SPEEDS,
            "turn_rates": TURNS,
            "heading_weight": WEIGHT,
            "start": {"around_target": True, "min_distance": 4.0, "max_distance": 10.0},
        },
    )
    robot = robot_model(scenario)
    assert isinstance(robot, SE2Robot)
    report = verify_scenario(scenario, samples=1)
    checks = {c.name.split(" (")[0].split(":")[0]: c for c in report.checks}
    assert report.exit_code == 0, report.verdict
    L_f = checks["Assumption 1"].value
    exact = _se2_lipschitz(robot)
    assert exact > 1.0
    # A sampled supremum: never above the true constant, and found to three digits.
    assert L_f <= exact * (1 + 1e-9)
    assert L_f == pytest.approx(exact, rel=1e-3)
    assert checks["RVI gap"].value == pytest.approx(0.0, abs=1e-9)  # ε = δ = 0: exact


@pytest.mark.parametrize("kind", ["range_only", "bearing", "range_bearing"])
def test_a_linearised_sensor_is_refused_naming_it_and_the_paper_sensor(kind: str) -> None:
    scenario = _small(sensor={"type": kind, "min_range": 0.5})
    name = type(sensor_model(scenario)).__name__
    with pytest.raises(ModelError, match=rf"the {name} is linearised.*sensor\.type = \"range\""):
        verify_scenario(scenario, samples=1)


@pytest.mark.slow
def test_a_scenario_with_a_map_is_refused_with_the_reason_and_the_fix(tmp_path: Path) -> None:
    wall = {"vertices": [[30.0, -5.0], [31.0, -5.0], [31.0, 5.0], [30.0, 5.0]]}
    scenario = _small(obstacles=[wall])
    assert not obstacle_map(scenario).is_empty
    with pytest.raises(ModelError, match=r"map .*verify the scenario without its map"):
        verify_scenario(scenario, samples=1)
    # The same scenario without the wall is verified (the map was the reason).
    assert verify_scenario(_small(), samples=1).exit_code == 0


@pytest.mark.parametrize(
    ("scenario", "reason"),
    [
        ("office-se2", "scenario's map"),
        ("bearing-only", "BearingSensor is linearised"),
        ("team-2", "a team of 2 ([[robots]])"),
    ],
)
def test_the_cli_refuses_in_one_line(
    scenario: str, reason: str, capsys: pytest.CaptureFixture[str]
) -> None:
    line = one_error_line(capsys, main(["verify", scenario, "--samples", "1", "--plain"]))
    assert reason in line and "infoacq run" in line
