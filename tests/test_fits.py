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


def test_hertz_fit_recovers_the_modulus_and_the_three_halves_slope():
    from spectralcell.fits import fit_hertz, hertz_force

    delta = np.linspace(0.5, 2.5, 9)
    force = hertz_force(delta, 12.5, 1.0 / (1 - 0.48 ** 2))
    rng = np.random.default_rng(3)
    noisy = force * (1 + 0.01 * rng.standard_normal(delta.size))
    fit = fit_hertz(delta, noisy, 12.5, 0.48)
    assert fit["effective_modulus"] == pytest.approx(1.0, rel=0.02)
    assert fit["log_slope"] == pytest.approx(1.5, abs=0.05)
    assert 0 < fit["effective_modulus_error"] < 0.02 and fit["r_squared"] > 0.99
    # points without contact are left out, too few points are refused
    assert fit_hertz(np.r_[-1.0, 0.0, delta], np.r_[0.0, 0.0, force], 12.5, 0.48)[
        "effective_modulus"] == pytest.approx(1.0, rel=1e-9)
    with pytest.raises(ValueError, match="at least two points"):
        fit_hertz([0.0, 1.0], [0.0, 1.0], 12.5, 0.48)


def test_cylinder_fit_recovers_the_modulus_of_the_flamant_prefactor():
    """Synthetic data from δ = 4(1−ν²)/(πE) (F/L) ln(B/sqrt(F/L)) with E = 2
    kPa: the fit gives E back, and B."""
    from spectralcell.fits import cylinder_compression, fit_cylinder

    nu, modulus, scale = 0.48, 2.0, 30.0
    force = np.linspace(0.05, 1.5, 12)
    delta = cylinder_compression(force, 4 * (1 - nu ** 2) / (np.pi * modulus), scale)
    fit = fit_cylinder(delta, force, nu)
    assert fit["effective_modulus"] == pytest.approx(modulus, rel=1e-6)
    assert fit["scale"] == pytest.approx(scale, rel=1e-6)
    assert fit["r_squared"] > 0.999999
    with pytest.raises(ValueError, match="at least three points"):
        fit_cylinder([0.1, 0.2], [0.5, 1.0], nu)


def test_exponential_decay_recovers_known_parameters_with_the_rate_factor():
    """E = E_0 exp(−2t/τ_R): τ_R is recovered with k = 2, and reads half as
    long with k = 1 (the same curve)."""
    t = np.linspace(0, 1.0, 120)
    rng = np.random.default_rng(7)
    energy = fits.exponential_decay(t, 3.5, 0.2, 2.0) + 1e-4 * rng.standard_normal(t.size)
    result = fits.fit_exponential_decay(t, energy, rate_factor=2.0)
    assert result["amplitude"] == pytest.approx(3.5, rel=1e-3)
    assert result["relaxation_time"] == pytest.approx(0.2, rel=1e-3)
    assert result["r_squared"] > 0.9999
    assert fits.fit_exponential_decay(t, energy)["relaxation_time"] == pytest.approx(0.1, rel=1e-3)
    # two exponentials of very different rates are not one
    double = 0.5 * np.exp(-t / 0.02) + 0.5 * np.exp(-t / 0.5)
    assert fits.fit_exponential_decay(t, double)["r_squared"] < 0.97
    with pytest.raises(ValueError, match="decay"):
        fits.fit_exponential_decay(t, 1 + t)
