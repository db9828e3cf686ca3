"""Fits of measured curves to the laws of the reference set-ups.

Each fit returns a small dict of plain floats: the parameters, their
standard errors, and the coefficient of determination R² = 1 − SS_res/SS_tot.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import curve_fit


def kelvin_voigt(time, plateau, relaxation_time):
    """u(t) = u_max [1 − exp(−t/τ_R)], the creep of a Kelvin–Voigt solid."""
    return plateau * (1.0 - np.exp(-np.asarray(time) / relaxation_time))


def _r_squared(observed, predicted):
    residual = np.sum((observed - predicted) ** 2)
    total = np.sum((observed - np.mean(observed)) ** 2)
    return float(1.0 - residual / total) if total > 0 else float("nan")


def _time_series(time, values):
    """The finite (time, value) points as float arrays; ValueError unless
    there are at least three of equal shape."""
    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float)
    if time.shape != values.shape or time.size < 3:
        raise ValueError(f"need at least three (time, value) points of equal shape, got "
                         f"{time.shape} and {values.shape}")
    finite = np.isfinite(time) & np.isfinite(values)
    return time[finite], values[finite]


def fit_kelvin_voigt(time, values) -> dict:
    """Fit ``values(time) = u_max [1 − exp(−t/τ_R)]`` (t from the start of the
    relaxation, s).

    Returns ``{"plateau", "relaxation_time", "plateau_error",
    "relaxation_time_error", "r_squared"}``; the errors are one standard
    deviation from the covariance of the least-squares fit.

    Raises ValueError for fewer than three points or a curve without change.
    """
    time, values = _time_series(time, values)
    last = values[-1]
    if last == 0 or not np.any(values != values[0]):
        raise ValueError("the curve does not change: nothing to fit")
    # initial guess: the plateau is the last value, τ where 63 % is reached
    reached = np.nonzero(np.abs(values) >= 0.632 * abs(last))[0]
    tau0 = time[reached[0]] if reached.size and time[reached[0]] > 0 else np.ptp(time) / 3
    (plateau, tau), covariance = curve_fit(kelvin_voigt, time, values, p0=(last, tau0),
                                           maxfev=20000)
    errors = np.sqrt(np.diag(covariance))
    return {"plateau": float(plateau), "relaxation_time": float(tau),
            "plateau_error": float(errors[0]), "relaxation_time_error": float(errors[1]),
            "r_squared": _r_squared(values, kelvin_voigt(time, plateau, tau))}


def exponential_decay(time, amplitude, relaxation_time, rate_factor=1.0):
    """E(t) = E_0 exp(−k t/τ), k = ``rate_factor``."""
    return amplitude * np.exp(-rate_factor * np.asarray(time) / relaxation_time)


def fit_exponential_decay(time, values, rate_factor: float = 1.0) -> dict:
    """Fit ``values(time) = E_0 exp(−k t/τ)`` with k = ``rate_factor`` fixed
    (k = 2 for an energy that decays as the square of a Kelvin–Voigt
    displacement, E_ε = E_0 exp(−2t/τ_R)).

    Returns ``{"amplitude", "relaxation_time", "amplitude_error",
    "relaxation_time_error", "r_squared"}`` (errors: one standard deviation
    from the covariance of the least-squares fit).

    Raises ValueError for fewer than three points or a curve that does not
    decay.
    """
    time, values = _time_series(time, values)
    first = values[0]
    if first == 0 or not abs(values[-1]) < abs(first):
        raise ValueError("the curve does not decay: nothing to fit")
    # initial guess: τ where the curve has fallen to exp(−k) of its start
    fallen = np.nonzero(np.abs(values) <= np.exp(-1.0) * abs(first))[0]
    tau0 = (rate_factor * time[fallen[0]] if fallen.size and time[fallen[0]] > 0
            else rate_factor * np.ptp(time))

    def law(t, amplitude, tau):
        return exponential_decay(t, amplitude, tau, rate_factor)

    (amplitude, tau), covariance = curve_fit(law, time, values, p0=(first, tau0),
                                             maxfev=20000)
    errors = np.sqrt(np.diag(covariance))
    return {"amplitude": float(amplitude), "relaxation_time": float(tau),
            "amplitude_error": float(errors[0]), "relaxation_time_error": float(errors[1]),
            "r_squared": _r_squared(values, law(time, amplitude, tau))}


def hertz_force(compression, radius, reduced_modulus):
    """F = (sqrt(2R) E'/3) δ^{3/2}: a sphere of radius R (µm) between two
    rigid plates, δ the total compression (µm), E' = E/(1 − ν²) (kPa); F in
    nN. (Hertz's sphere on a flat, F = (4/3) E' sqrt(R) d^{3/2}, with the
    approach d = δ/2 at each plate; Johnson, Contact Mechanics, 1985, §4.2.)"""
    return np.sqrt(2.0 * radius) * reduced_modulus / 3.0 * np.asarray(compression) ** 1.5


def _points(compression, force, name):
    compression = np.asarray(compression, dtype=float)
    force = np.asarray(force, dtype=float)
    if compression.shape != force.shape:
        raise ValueError(f"{name}: compression and force must have the same shape, got "
                         f"{compression.shape} and {force.shape}")
    keep = np.isfinite(compression) & np.isfinite(force) & (compression > 0) & (force > 0)
    if keep.sum() < 2:
        raise ValueError(f"{name}: need at least two points with compression > 0 and "
                         f"force > 0, got {int(keep.sum())}")
    return compression[keep], force[keep]


def fit_hertz(compression, force, radius, poisson_ratio) -> dict:
    """Fit the Hertz law of a sphere between two plates,
    F = (sqrt(2R) E'/3) δ^{3/2}, to (δ in µm, F in nN); one parameter, E'.

    Returns ``{"reduced_modulus", "reduced_modulus_error",
    "effective_modulus", "effective_modulus_error", "log_slope",
    "log_slope_error", "r_squared"}``: E' and E_eff = E'(1 − ν²) (kPa, ν the
    given ``poisson_ratio``) with one-standard-deviation errors, and the slope
    of log F against log δ from a free power-law fit (3/2 for Hertz).
    Points with δ <= 0 or F <= 0 are left out.
    """
    delta, force = _points(compression, force, "fit_hertz")
    (modulus,), covariance = curve_fit(lambda d, e: hertz_force(d, radius, e), delta, force,
                                       p0=(float(np.median(force / hertz_force(delta, radius,
                                                                              1.0))),))
    error = float(np.sqrt(covariance[0, 0]))
    slope, slope_error = _log_slope(delta, force)
    factor = 1.0 - poisson_ratio ** 2
    return {"reduced_modulus": float(modulus), "reduced_modulus_error": error,
            "effective_modulus": float(modulus * factor),
            "effective_modulus_error": error * factor,
            "log_slope": slope, "log_slope_error": slope_error,
            "r_squared": _r_squared(force, hertz_force(delta, radius, modulus))}


def _log_slope(delta, force):
    if delta.size < 3:
        return float("nan"), float("nan")
    coefficients, covariance = np.polyfit(np.log(delta), np.log(force), 1, cov=True)
    return float(coefficients[0]), float(np.sqrt(covariance[0, 0]))


def cylinder_compression(force_per_length, prefactor, scale):
    """δ = a (F/L) ln(B/sqrt(F/L)): the compression (µm) of a long cylinder
    between two rigid plates under a force per length F/L (nN/µm).

    Each contact is a Hertz line contact of half-width b ∝ sqrt(F/L) on a
    body that, at the distances that matter, is a half-plane: by Flamant's
    solution its surface sinks by (2(1−ν²)/(πE)) (F/L) ln(R/b) + O(F/L), so
    the two contacts together give a = 4(1 − ν²)/(π E) and the O(F/L) terms
    and R go into B (Johnson, Contact Mechanics, 1985, §5.6 and §2.2).
    """
    p = np.asarray(force_per_length, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):  # the fit may try B <= 0
        return prefactor * p * np.log(scale / np.sqrt(p))


def fit_cylinder(compression, force_per_length, poisson_ratio) -> dict:
    """Fit δ = a (F/L) ln(B/sqrt(F/L)) to (δ in µm, F/L in nN/µm).

    Returns ``{"prefactor", "prefactor_error", "scale", "scale_error",
    "effective_modulus", "effective_modulus_error", "r_squared"}`` with
    E_eff = 4(1 − ν²)/(π a) (kPa) and one-standard-deviation errors; R² is
    that of δ.
    """
    delta, force = _points(compression, force_per_length, "fit_cylinder")
    if delta.size < 3:
        raise ValueError(f"fit_cylinder: need at least three points with compression > 0 "
                         f"and force > 0, got {delta.size}")
    # start from E_eff = the stiffness of the secant and B = 10 sqrt(max F/L)
    scale0 = 10.0 * np.sqrt(force.max())
    prefactor0 = float(np.median(delta / (force * np.log(scale0 / np.sqrt(force)))))
    (prefactor, scale), covariance = curve_fit(cylinder_compression, force, delta,
                                               p0=(prefactor0, scale0), maxfev=20000)
    errors = np.sqrt(np.diag(covariance))
    factor = 4.0 * (1.0 - poisson_ratio ** 2) / np.pi
    modulus = factor / prefactor
    return {"prefactor": float(prefactor), "prefactor_error": float(errors[0]),
            "scale": float(scale), "scale_error": float(errors[1]),
            "effective_modulus": float(modulus),
            "effective_modulus_error": float(modulus * errors[0] / prefactor),
            "r_squared": _r_squared(delta, cylinder_compression(force, prefactor, scale))}
