"""The range, bearing and range-bearing sensors' noise numbers are held to the filter's
floating-point scale at load (``check_numbers``), each refused in one line naming its key,
with no NumPy warning on the way."""

from __future__ import annotations

import warnings

import pytest

from infoacq.errors import ConfigError
from infoacq.sim.config import builtin_scenario, scenario_from_dict

from ...corpus2.cases import shipped


@pytest.mark.parametrize(
    ("base", "key", "value"),
    [
        ("bearing-only", "bearing_sigma0", 1e-300),
        ("bearing-only", "bearing_sigma0", 1e300),
        ("office-se2", "range_sigma1", 1e300),
        ("office-se2", "range_sigma0", 1e-200),
    ],
)
def test_noise_out_of_scale_is_refused_naming_its_key(base: str, key: str, value: float) -> None:
    data = shipped(base)
    data["sensor"][key] = value
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an overflow warning would reach the user's screen
        with pytest.raises(ConfigError, match=rf"^sensor\.{key}: .*computable range") as info:
            scenario_from_dict(data)
    assert "\n" not in str(info.value)


def test_the_shipped_planar_sensors_are_within_scale() -> None:
    for name in ("bearing-only", "range-bearing", "office-se2", "ttenv-v1"):
        builtin_scenario(name)
