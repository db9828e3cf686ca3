"""The stepper's bookkeeping: spectral coefficients carried in the State, the
FFT count, the step controller."""

import dataclasses

import numpy as np
import pytest

import spectralcell as sc


@pytest.mark.parametrize("scheme", ["semi-implicit", "implicit-pcg"])
def test_carried_spectra_match_fresh_transforms(scheme):
    """A step from a state that carries ρ̂, ψ̂, û gives what a step from the
    same real fields, transformed afresh, gives (to round-off), and the
    carried spectra are those of the real fields."""
    # the spectral discretisation: the one whose steps carry û
    run = sc.setups.adhered_disk(grid=64, domain_size=34.0, cell_radius=8.0, interface_width=1.2, scheme=scheme,
                                 adaptive=0, dt=1e-3, discretisation="fourier")
    stepper, state = run.stepper, run.state
    for _ in range(3):
        state, _ = stepper.step(state)
    assert state.phase_hats is not None
    fft = run.model.fft
    np.testing.assert_allclose(state.phase_hats, fft.forward(np.stack([state.rho, state.psi])),
                               atol=1e-9 * np.abs(state.phase_hats).max())
    if scheme == "semi-implicit":
        np.testing.assert_allclose(state.displacement_hat, fft.forward(state.displacement),
                                   atol=1e-9 * np.abs(state.displacement_hat).max())
    else:
        assert state.displacement_hat is None  # CG does not have û at the end
    fresh = state.replace(phase_hats=None, displacement_hat=None)
    carried, _ = stepper.step(state)
    recomputed, _ = stepper.step(fresh)
    for name in ("rho", "psi", "displacement"):
        a, b = getattr(carried, name), getattr(recomputed, name)
        np.testing.assert_allclose(a, b, atol=1e-9 * np.abs(b).max(), err_msg=name)


def test_replace_drops_spectra_of_changed_fields():
    run = sc.setups.adhered_disk(grid=48, domain_size=34.0, cell_radius=8.0, interface_width=1.5,
                                 scheme="semi-implicit", discretisation="fourier")
    state, _ = run.stepper.step(run.state)
    assert state.phase_hats is not None and state.displacement_hat is not None
    moved = state.replace(displacement=np.zeros_like(state.displacement))
    assert moved.displacement_hat is None and moved.phase_hats is state.phase_hats
    reshaped = state.replace(rho=state.rho * 0.5)
    assert reshaped.phase_hats is None and reshaped.displacement_hat is state.displacement_hat
    later = state.replace(time=1.0)
    assert later.phase_hats is state.phase_hats


def test_repeated_solver_warnings_are_logged_at_powers_of_ten():
    """A long axisymmetric run can stagnate hundreds of times; the warning
    comes at the 1st, 10th, 100th, ... with the count."""
    from spectralcell.stepping import _power_of_ten

    logged = [n for n in range(1, 2001) if _power_of_ten(n)]
    assert logged == [1, 10, 100, 1000]


def test_coupled_step_is_second_order_in_time():
    """With BDF2 (``time_order`` 2) the phase fields are extrapolated for the
    mechanics and take a BDF2 step too, so the coupled error falls at least
    4× per halving of Δt (measured 5.6 and 6.1 here); backward Euler
    (``time_order`` 1) falls 2×. Measured on
    the adhered disk's relaxation from a state 0.05 s after the start (no
    history: the first step is backward Euler in both), against Δt/32.
    Before the phase fields were coupled at second order, BDF2's phase
    error also fell only 2× per halving."""
    import dataclasses

    import spectralcell as sc
    from spectralcell.stepping import integrate

    base = dict(domain_size=36.0, cell_radius=10.0, grid=48, interface_width=1.5)
    run = sc.setups.adhered_disk(**base, dt=1e-3, adaptive=0)
    start, _ = integrate(run.stepper, run.state, 0.05, progress=False)
    # no history (velocity, previous phases), and the next step is each run's own Δt
    start = start.replace(displacement=start.displacement.copy(), dt=0.0)
    span = 0.2

    def final(steps, order):
        other = sc.setups.adhered_disk(**base, dt=span / steps, adaptive=0, time_order=order)
        other.stepper.numerics = dataclasses.replace(other.stepper.numerics, cg_tolerance=1e-8)
        state, history = integrate(other.stepper, start, start.time + span, progress=False)
        assert history.steps == steps
        return state.rho

    for order, low, high in ((2, 3.3, 10.0), (1, 1.7, 2.4)):
        reference = final(256, order)
        errors = [np.abs(final(n, order) - reference).max() for n in (8, 16, 32)]
        ratios = np.array(errors[:-1]) / np.array(errors[1:])
        assert np.all((ratios > low) & (ratios < high)), (order, errors, ratios)


@pytest.mark.parametrize("scheme", ["semi-implicit", "implicit-pcg"])
def test_step_reports_the_engines_count_of_transforms(scheme):
    """``StepInfo.ffts`` is what the FFT engine counted during the step."""
    run = sc.setups.adhered_disk(grid=48, domain_size=34.0, cell_radius=8.0, interface_width=1.5,
                                 scheme=scheme, dt=1e-3)
    stepper, state, fft = run.stepper, run.state, run.model.fft
    for _ in range(3):
        fft.reset_counts()
        state, info = stepper.step(state)
        assert info.ffts == fft.transform_count > 0


def _controller(**changes):
    from spectralcell.control import StepController

    run = sc.setups.adhered_disk(grid=48, domain_size=34.0, cell_radius=8.0, interface_width=1.5)
    numerics = dataclasses.replace(run.stepper.numerics, **changes)
    return StepController(run.model, numerics), numerics, run.state


def test_controller_first_step_and_next_step():
    """The first step without history starts at Δt·sqrt(tol); the next step
    grows by at most 2×, towards dt, and shrinks with the phase change and
    the error."""
    controller, numerics, state = _controller(adaptive=1, error_tolerance=1e-2, dt=0.01,
                                              max_phase_change=0.1)
    first = controller.first_step(state.replace(dt=0.0), history_known=False)
    assert first == pytest.approx(0.01 * 0.1)
    assert controller.first_step(state.replace(dt=0.004), history_known=True) == 0.004
    assert controller.first_step(state, history_known=True, dt_limit=1e-5) == 1e-5
    assert controller.next_step(1e-3, 0.0, 0.0, True) == 2e-3
    assert controller.next_step(8e-3, 0.0, 0.0, True) == 0.01
    assert controller.next_step(1e-3, 0.09, 0.0, True) == pytest.approx(1e-3)
    assert controller.next_step(1e-3, 0.0, 4e-2, True) == pytest.approx(0.45e-3)
    assert controller.next_step(1e-3, 10.0, 0.0, True) == pytest.approx(0.2e-3)


def test_controller_retries_until_accepted():
    """A trial whose phase change is above 1.5 × max_phase_change is retried
    shorter; the error control's shrink is kept when smaller."""
    import types

    controller, numerics, _ = _controller(adaptive=1, max_phase_change=0.1)
    tried = []

    def attempt(work, dt, retried):
        tried.append((dt, retried))
        change = 0.4 if len(tried) == 1 else 0.05
        return types.SimpleNamespace(change=change, shrink=0.5 if len(tried) == 2 else 1.0)

    trial, dt, rejected = controller.settle(attempt, None, 1e-2)
    assert rejected == 2 and trial.change == 0.05
    assert tried[0] == (1e-2, False) and tried[1][1] and tried[2][1]
    assert tried[1][0] == pytest.approx(1e-2 * 0.9 * 0.1 / 0.4)
    assert dt == pytest.approx(tried[1][0] * 0.5)
