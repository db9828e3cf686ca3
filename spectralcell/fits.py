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


def fit_kelvin_voigt(time, values) -> dict:
    """Fit ``values(time) = u_max [1 − exp(−t/τ_R)]`` (t from the start of the
    relaxation, s).

    Returns ``{"plateau", "relaxation_time", "plateau_error",
    "relaxation_time_error", "r_squared"}``; the errors are one standard
    deviation from the covariance of the least-squares fit.

    Raises ValueError for fewer than three points or a curve without change.
    """
    time = np.asarray(time, dtype=float)
    values = np.asarray(values, dtype=float)
    if time.shape != values.shape or time.size < 3:
        raise ValueError(f"need at least three (time, value) points of equal shape, got "
                         f"{time.shape} and {values.shape}")
    finite = np.isfinite(time) & np.isfinite(values)
    time, values = time[finite], values[finite]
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
