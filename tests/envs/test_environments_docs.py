"""The guide's examples (``docs/guide/environments.md``) run as written."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest

GUIDE = Path(__file__).resolve().parents[2] / "docs" / "guide" / "environments.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", GUIDE.read_text(encoding="utf-8"), flags=re.S)


def test_the_guide_has_examples() -> None:
    assert len(_blocks()) >= 3


@pytest.mark.slow  # the vector example starts four worker processes
def test_the_guides_examples_run_in_order() -> None:
    """The examples before "Watching an episode" (the test below runs the others)."""
    text = GUIDE.read_text(encoding="utf-8")
    first = text[: text.index("## Watching an episode")]
    namespace: dict[str, object] = {}
    for block in re.findall(r"```python\n(.*?)```", first, flags=re.S):
        exec(compile(block, str(GUIDE), "exec"), namespace)
    vec = namespace["vec"]
    info = namespace["info"]
    assert list(info["run"]) == [0, 1, 2, 3]  # type: ignore[index]
    vec.close()  # type: ignore[attr-defined]


def _blocks_from(heading: str, end: str = "## Speed") -> list[str]:
    text = GUIDE.read_text(encoding="utf-8")
    section = text[text.index(heading) : text.index(end)]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def test_the_rendering_agents_scoring_and_team_examples_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The examples from "Watching an episode" on, in order (they need only the first
    block's imports), and what they print."""
    import imageio.v3 as iio
    import numpy as np

    monkeypatch.chdir(tmp_path)
    blocks = _blocks_from("## Watching an episode", "## ttenv's environments")
    assert len(blocks) == 4
    namespace: dict[str, object] = {}
    exec("import gymnasium as gym\nimport infoacq.envs", namespace)
    for block in blocks:
        exec(compile(block, str(GUIDE), "exec"), namespace)
    gif = iio.imread(tmp_path / "office.gif", index=None)
    assert gif.shape[0] == 4 and gif.shape[-1] in (3, 4)
    frames = namespace["frames"]
    assert all(np.asarray(f).dtype == np.uint8 for f in frames)  # type: ignore[attr-defined]
    lines = capsys.readouterr().out.splitlines()
    agent: Any = namespace["agent"]
    assert float(lines[0]) == agent.last_decision.planned_cost
    keys = ("runs_lost", "position_rmse_tracked_m", "cost_mean", "runs_reacquired")
    for line, name in zip(lines[1:3], ("planner", "random"), strict=True):
        result: Any = namespace[name]
        assert line == " ".join([result.agent, *(str(result.summary[k]) for k in keys)])
        assert result.summary["runs"] == 3
    assert lines[3] == "['robot 1', 'robot 2']"


def test_the_ttenv_examples_run(capsys: pytest.CaptureFixture[str]) -> None:
    """The examples of "ttenv's environments": a reset and one step of ``TTEnv-v1``, then
    two episodes scored by ttenv's metrics, and what they print."""
    import numpy as np

    step, scoring = _blocks_from("## ttenv's environments")
    namespace: dict[str, object] = {}
    exec("import gymnasium as gym\nimport infoacq.envs", namespace)
    exec(compile(step, str(GUIDE), "exec"), namespace)
    info: Any = namespace["tt_info"]
    assert info["truth"].shape == (1, 4) and info["collisions"] == 0
    exec(compile(scoring, str(GUIDE), "exec"), namespace)
    scores: Any = namespace["scores"]
    assert scores.runs == (0, 1)
    assert scores.summary["nlogdetcov_normalised"] == np.mean(
        scores.metrics["nlogdetcov_normalised"]
    )
    printed = capsys.readouterr().out.split(" ", 1)
    assert float(printed[0]) == scores.summary["nlogdetcov_normalised"]
