"""Fits against curves of known parameters."""

import numpy as np
import pytest

from spectralcell import fits


def test_kelvin_voigt_recovers_known_parameters():
    t = np.linspace(0, 3.0, 80)
    rng = np.random.default_rng(4)
    u = fits.kelvin_voigt(t, 0.42, 0.35) + 1e-4 * rng.standard_normal(t.size)
    result = fits.fit_kelvin_voigt(t, u)
    assert result["plateau"] == pytest.approx(0.42, rel=2e-3)
    assert result["relaxation_time"] == pytest.approx(0.35, rel=5e-3)
    assert result["r_squared"] > 0.999
    assert 0 < result["relaxation_time_error"] < 0.01


def test_kelvin_voigt_goodness_of_fit_drops_for_another_law():
    """A curve that is not Kelvin–Voigt (a delayed sigmoid) fits badly."""
    t = np.linspace(0, 3.0, 80)
    u = 1 / (1 + np.exp(-(t - 1.5) * 8))
    assert fits.fit_kelvin_voigt(t, u)["r_squared"] < 0.97


def test_kelvin_voigt_rejects_flat_or_short_curves():
    with pytest.raises(ValueError, match="three"):
        fits.fit_kelvin_voigt([0, 1], [0, 1])
    with pytest.raises(ValueError, match="change"):
        fits.fit_kelvin_voigt([0, 1, 2], [0, 0, 0])
