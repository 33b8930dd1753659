"""β: bounded, non-increasing in arousal and speech rate, configurable."""

import numpy as np
import pytest

from resinhr.core.config import TimingConfig, load_config
from resinhr.core.errors import ConfigError
from resinhr.timing.rhythm import beta


def test_beta_stays_in_bounds_and_never_rises_with_arousal_or_rate():
    arousals = np.linspace(-10, 10, 41)
    rates = np.linspace(0.6, 1.5, 19)
    grid = np.array([[beta(a, r) for r in rates] for a in arousals])
    assert grid.min() >= 0.9 and grid.max() <= 1.1
    assert np.all(np.diff(grid, axis=0) <= 1e-12)  # arousal up → β down or equal
    assert np.all(np.diff(grid, axis=1) <= 1e-12)  # rate up → β down or equal
    assert beta(0.0, 1.0) == 1.0
    assert beta(10.0, 1.5) < beta(-10.0, 0.6)


def test_beta_follows_the_documented_formula_and_config():
    assert beta(5.0, 1.2) == pytest.approx(1 - 0.06 * 0.5 - 0.2 * 0.2)
    cfg = TimingConfig(beta_arousal=-0.5, beta_rate=0.0)
    assert beta(10.0, 1.0, cfg) == 0.9  # clipped
    assert beta(-10.0, 1.0, cfg) == 1.1


def test_config_refuses_coefficients_that_would_break_monotonicity():
    with pytest.raises(ConfigError):
        load_config(overrides={"timing": {"beta_arousal": 0.1}}, environ={})
    assert load_config(overrides={"timing": {"epsilon_s": 0.05}}, environ={}).timing.epsilon_s == 0.05


def test_beta_rejects_out_of_range_inputs():
    with pytest.raises(ValueError):
        beta(11.0)
    with pytest.raises(ValueError):
        beta(0.0, 0.0)
