"""The plain-text table renderer."""

from __future__ import annotations

import pytest

from infoacq.errors import ConfigError
from infoacq.report import render_table


def test_columns_are_as_wide_as_their_widest_cell() -> None:
    lines = render_table(["policy", "n"], [["rvi", "12345"], ["greedy-long", "7"]])
    assert lines == [
        "policy           n",
        "rvi          12345",
        "greedy-long      7",
    ]
    # The first column is left-aligned, the others right-aligned, two spaces apart.
    assert all(len(line) == len("greedy-long") + 2 + 5 for line in lines)


def test_a_row_of_the_wrong_length_is_refused() -> None:
    with pytest.raises(ConfigError, match="needs 2 cells"):
        render_table(["a", "b"], [["1"]])
