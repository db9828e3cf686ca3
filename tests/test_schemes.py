"""Time schemes (spectralcell.schemes) against the exact solution of a
linear relaxation, driven only through each scheme's coefficients: the
measured order of convergence is the scheme's, and a wrong coefficient
breaks it."""

import math

import numpy as np
import pytest

from spectralcell import schemes
from spectralcell.schemes import SCHEMES, BackwardEuler, VariableBDF2

FRICTION, STIFFNESS = 2.0, 3.0  # ξ u̇ = −k u: u = exp(−k t/ξ)
SPAN = 1.0


def _steps(count):
    """Variable steps over SPAN: alternately 0.7 h and 1.3 h (ω ≠ 1)."""
    h = SPAN / count
    return [(0.7 if i % 2 else 1.3) * h for i in range(count)]


def _relax_mechanics(scheme, count):
    """u(SPAN) of ξ u̇ = −k u, u(0) = 1, with the scheme's mechanics
    coefficients: (m + k) δ = −k u + w ξ v_prev, v = δ/Δt. The first step
    (no previous velocity) is backward Euler, as in the stepper."""
    start = BackwardEuler()
    u, velocity, dt_prev = 1.0, None, 0.0
    for dt in _steps(count):
        this = scheme if velocity is not None or not scheme.needs_previous_velocity else start
        coefficients = this.mechanics(FRICTION, dt, dt_prev)
        rhs = this.right_hand_side(np.array([-STIFFNESS * u]), coefficients,
                                   None if velocity is None else np.array([velocity]))
        delta = float(rhs[0]) / (coefficients.mass + STIFFNESS)
        a, b = coefficients.rate_weights
        rate = a * delta - b * (velocity if this.needs_previous_velocity else delta)
        # the rate the scheme reports is the one its equation balanced
        assert math.isclose(FRICTION * rate, -STIFFNESS * (u + delta), rel_tol=1e-12)
        u, velocity, dt_prev = u + delta, delta / dt, dt
    return u


def _relax_phase(scheme, count, rate=0.8):
    """φ(SPAN) of φ̇ = −λ φ, φ(0) = 1, with the scheme's phase weights:
    (c + λ) φ⁺ = a φ − b φ_prev (first step backward Euler)."""
    start = BackwardEuler()
    phi, previous, dt_prev = 1.0, None, 0.0
    for dt in _steps(count):
        this = scheme if previous is not None or not scheme.needs_previous_phases else start
        a, b, c = this.phase_weights(dt, dt_prev)
        value = (a * phi - (b * previous if b else 0.0)) / (c + rate)
        phi, previous, dt_prev = value, phi, dt
    return phi


def _orders(relax, scheme, exact):
    errors = [abs(relax(scheme, n) - exact) for n in (16, 32, 64, 128)]
    return np.log2(np.array(errors[:-1]) / np.array(errors[1:]))


@pytest.mark.parametrize("name", sorted(SCHEMES))
def test_scheme_converges_at_its_order(name):
    scheme = SCHEMES[name]()
    mechanics = _orders(_relax_mechanics, scheme, math.exp(-STIFFNESS * SPAN / FRICTION))
    phase = _orders(_relax_phase, scheme, math.exp(-0.8 * SPAN))
    for measured in (mechanics, phase):
        assert np.all(np.abs(measured - scheme.order) < 0.15), (name, measured)


def test_the_registry_has_both_orders():
    assert {cls.order for cls in SCHEMES.values()} == {1, 2}
    assert isinstance(schemes.scheme_for_order(1), BackwardEuler)
    assert isinstance(schemes.scheme_for_order(2), VariableBDF2)
    with pytest.raises(ValueError, match="order"):
        schemes.scheme_for_order(3)
    with pytest.raises(ValueError, match="taken"):
        schemes.add_scheme(type("Again", (BackwardEuler,), {}))


class _WrongMass(VariableBDF2):
    """BDF2 with the constant-step mass 3ξ/(2Δt) whatever ω."""

    def mechanics(self, friction, dt, dt_prev):
        right = super().mechanics(friction, dt, dt_prev)
        mass = 1.5 * friction / dt
        return schemes.MechanicsCoefficients(mass, right.velocity_weight,
                                             (mass / friction, right.rate_weights[1]),
                                             right.omega)


class _WrongPhaseWeight(VariableBDF2):
    """BDF2 with the constant-step history weight 1/(2Δt) whatever ω."""

    def phase_weights(self, dt, dt_prev):
        a, _, c = super().phase_weights(dt, dt_prev)
        return a, 0.5 / dt, c


def test_a_wrong_coefficient_loses_the_order():
    """Variable steps (ω = 0.54 and 1.86): the constant-step BDF2 weights are
    inconsistent and the error stops falling as Δt²."""
    mechanics = _orders(_relax_mechanics, _WrongMass(), math.exp(-STIFFNESS * SPAN / FRICTION))
    phase = _orders(_relax_phase, _WrongPhaseWeight(), math.exp(-0.8 * SPAN))
    assert np.all(mechanics < 1.5), mechanics
    assert np.all(phase < 1.5), phase


def test_bdf2_extrapolation_is_exact_for_linear_motion():
    """φ* = (1 + ω) φ − ω φ_prev reproduces a field moving linearly in time."""
    scheme = VariableBDF2()
    dt_prev, dt = 0.3, 0.5
    omega = scheme.extrapolation(dt, dt_prev)
    line = lambda t: 2.0 - 0.7 * t  # noqa: E731
    assert math.isclose((1 + omega) * line(0.0) - omega * line(-dt_prev), line(dt))
    assert BackwardEuler().extrapolation(dt, dt_prev) == 0.0
