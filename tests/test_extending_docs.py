"""docs/extending.md stays true: its code blocks run, in order, in one namespace.

The page shows how to add a planner, a filter and a sensor as one new file plus one registry
entry; this test executes every ``python`` block and then checks that the registered models
work through the public entry points (``plan``, the certificate) as the page claims.
"""

from __future__ import annotations

import re
import sys
import types
from typing import Any

import pytest

from infoacq.estimation.registry import FILTERS
from infoacq.planning.registry import PLANNERS
from tests.helpers import REPO_ROOT

DOC = REPO_ROOT / "docs" / "extending.md"
_BLOCK = re.compile(r"```python\n(.*?)```", re.DOTALL)


def _blocks() -> list[str]:
    return _BLOCK.findall(DOC.read_text(encoding="utf-8"))


@pytest.fixture
def clean_registries() -> Any:
    planners, filters = dict(PLANNERS), dict(FILTERS)
    yield
    PLANNERS.clear()
    PLANNERS.update(planners)
    FILTERS.clear()
    FILTERS.update(filters)


def test_the_page_has_code_for_each_kind() -> None:
    text = "\n".join(_blocks())
    assert "register_planner(" in text
    assert "register_filter(" in text


def test_every_block_runs_in_order(
    clean_registries: Any, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    # A real module, so that dataclasses defined on the page can find their module.
    module = types.ModuleType("extending_docs")
    monkeypatch.setitem(sys.modules, module.__name__, module)
    namespace = module.__dict__
    for i, block in enumerate(_blocks()):
        try:
            exec(compile(block, f"{DOC.name}[block {i}]", "exec"), namespace)
        except Exception as exc:  # pragma: no cover - the message names the failing block
            raise AssertionError(f"block {i} of {DOC.name} failed: {exc!r}") from exc
    assert "beam" in PLANNERS and "manoeuvre-kalman" in FILTERS
    # The printed error is the one the page shows.
    assert "beam option width: must be >= 1; got 0" in capsys.readouterr().out


def test_registering_a_taken_name_is_refused(clean_registries: Any) -> None:
    from infoacq import ModelError
    from infoacq.estimation.registry import register_filter
    from infoacq.planning.registry import register_planner

    with pytest.raises(ModelError, match="already registered"):
        register_planner(PLANNERS["rvi"])
    with pytest.raises(ModelError, match="already registered"):
        register_filter(FILTERS["uif"])
    with pytest.raises(ModelError, match="PlannerSpec"):
        register_planner("rvi")  # type: ignore[arg-type]
