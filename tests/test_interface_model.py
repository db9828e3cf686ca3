"""The "second-order" interface model (docs/model.md, "The second-order
interface model"): its weights against their defining properties, and the
adhered disk's edge displacement against the analytic solution, converging
at second order in the interface width where the seed model converges at
first order."""

import numpy as np
import pytest
from scipy import integrate

import spectralcell as sc
from spectralcell.model import (adhesion_interpolation, interpolation, shifted_outward)
from spectralcell.shapes import tanh_profile


def test_adhesion_weight_is_bounded_and_keeps_the_total_adhesion():
    rho = np.linspace(0.0, 1.0, 2001)
    a = adhesion_interpolation(rho)
    assert a.min() >= -1e-12 and a.max() <= 1.106
    assert a[0] == 0.0 and a[-1] == 1.0
    # across the flat profile ½[1 + tanh(s/w)] the weight adheres as much as
    # the sharp edge (the step at s = 0): ∫ (a(ρ(s)) − H(s)) ds = 0
    width = 0.5
    excess, _ = integrate.quad(
        lambda s: adhesion_interpolation(tanh_profile(s, width)) - (s > 0), -40 * width,
        40 * width, points=[0.0], limit=200)
    assert abs(excess) < 1e-9
    # the seed's h keeps it too (by symmetry), but the correction is not zero
    first_moment, _ = integrate.quad(
        lambda s: s * (adhesion_interpolation(tanh_profile(s, width))
                       - interpolation(tanh_profile(s, width))), -40 * width, 40 * width,
        limit=200)
    assert abs(first_moment) > 1e-3 * width ** 2


def test_suppression_acts_four_widths_outside():
    width = 0.5
    s = np.linspace(-6.0, 3.0, 901)
    rho = tanh_profile(s, width)
    assert np.allclose(shifted_outward(rho), tanh_profile(s + 4 * width, width),
                       atol=1e-12, rtol=0)
    # the spring 1 − h(ρ̃) is below 1 % of γ from 2.5 w outside the edge
    # inwards (the seed's: from 1.5 w inside), half of γ at 4 w outside
    spring = 1.0 - interpolation(shifted_outward(rho))
    assert np.all(spring[s > -2.5 * width] < 0.01)
    assert np.interp(-4 * width, s, spring) == pytest.approx(0.5, abs=1e-6)
    assert np.all(np.isfinite(shifted_outward(np.array([-1e-3, 1.0 + 1e-3]))))


def _edge_error(model, grid, width, **case):
    ds = sc.setups.adhered_disk(grid=grid, interface_width=width, interface_model=model,
                                equilibrium_tolerance=1e-4, discretisation="rotated",
                                equilibrium_method="static", fft_backend="scipy",
                                **case).execute(progress=False)
    assert bool(ds.converged)
    return float(ds.edge_displacement_error)


@pytest.mark.parametrize("case", [
    dict(stiffness_ratio=10.0, nucleus_radius_ratio=0.5),  # measured 1.94 %, 0.18 %
    dict(stiffness_ratio=10.0, nucleus_radius_ratio=0.75),  # 2.35 %, 0.31 %
])
def test_disk_edge_converges_at_second_order_in_the_width(case):
    """Set-up 1a at w = 1 µm (128²) and 0.5 µm (256²): the second-order
    model's edge error is below 1 % at w = 0.5 µm and falls by more than 3
    when w halves (the seed's, 16.8 % and 6.4 %, by 2.6)."""
    coarse = _edge_error("second-order", 128, 1.0, **case)
    fine = _edge_error("second-order", 256, 0.5, **case)
    assert abs(fine) < 0.01
    assert abs(coarse) / abs(fine) > 3.0


def test_seed_is_first_order_on_the_same_disk():
    coarse = _edge_error("seed", 128, 1.0)
    fine = _edge_error("seed", 256, 0.5)
    assert 0.05 < fine < 0.08
    assert 2.0 < coarse / fine < 3.0


def test_set_ups_without_the_model_refuse_it():
    with pytest.raises(ValueError, match="interface_model = 'second-order' is not available"):
        sc.setups.adhesion_failure(grid=64, interface_model="second-order")
    with pytest.raises(ValueError, match="interface_model = 'bogus'"):
        sc.setups.adhered_disk(grid=64, interface_model="bogus")


def test_energies_follow_the_model():
    """E_γ with the moved spring; the strain energy from the model's own
    (harmonic) moduli; the interfaces' power is refused, not wrong. (The
    density is checked on spectral strains: fourier pinned.)"""
    run = sc.setups.adhered_disk(grid=64, interface_model="second-order", t_end=0.02,
                                 fft_backend="scipy", discretisation="fourier",
                                 equilibrium_method="march")
    ds = run.execute(progress=False)
    model, state = run.model, run.final_state
    from spectralcell import energetics
    rho, psi, u = state.rho, state.psi, state.displacement
    weight = model.geometry.volume_weight(model.grid)
    expected = 0.5 * model.cell.suppression * np.sum(
        (1 - interpolation(shifted_outward(rho))) * (u[0] ** 2 + u[1] ** 2) * weight)
    assert energetics.suppression_energy(model, rho, u) == pytest.approx(expected, rel=1e-12)
    _, _, mu, lam, _, _ = model.coefficients(rho, psi)
    strain = model.geometry.strain(model.fft, model.grid, model.fft.forward(u))
    trace, squares = model.geometry.strain_invariants(strain, u, model.grid)
    density = energetics.strain_energy_density(model, rho, psi, u)
    assert np.allclose(density, mu * squares + 0.5 * lam * trace ** 2)
    with pytest.raises(NotImplementedError, match="second-order"):
        energetics.interface_power(model, rho, psi, u, np.zeros_like(u))
    assert ds.attrs["setup"] == "adhered-disk"
