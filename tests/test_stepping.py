"""The stepper's bookkeeping: spectral coefficients carried in the State."""

import numpy as np
import pytest

import spectralcell as sc


@pytest.mark.parametrize("scheme", ["semi-implicit", "implicit-pcg"])
def test_carried_spectra_match_fresh_transforms(scheme):
    """A step from a state that carries ρ̂, ψ̂, û gives what a step from the
    same real fields, transformed afresh, gives (to round-off), and the
    carried spectra are those of the real fields."""
    run = sc.setups.adhered_disk(grid=64, domain_size=34.0, cell_radius=8.0, interface_width=1.2, scheme=scheme,
                                 adaptive=0, dt=1e-3)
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
                                 scheme="semi-implicit")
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
