"""Fixtures shared by the test suite (plain helpers live in ``tests/helpers.py``)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers import SEED, ManoeuvreData, make_manoeuvre_data


@pytest.fixture
def rng() -> np.random.Generator:
    """A fresh generator with the fixed seed (each test gets its own)."""
    return np.random.default_rng(SEED)


@pytest.fixture(scope="session")
def manoeuvre_data() -> ManoeuvreData:
    """The Monte-Carlo data set of :func:`make_manoeuvre_data` with the fixed seed."""
    return make_manoeuvre_data()
