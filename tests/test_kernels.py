"""The fused numba kernels against the plain numpy definitions of the model."""

import numpy as np
import pytest

from spectralcell import kernels, operators, shapes
from spectralcell.forces import ElasticFoundation
from spectralcell.geometry import PlaneStress
from spectralcell.grid import Grid
from spectralcell.model import (Model, double_well_derivative, interpolation,
                                interpolation_derivative)
from spectralcell.params import Cell, Numerics


@pytest.fixture(scope="module")
def setting():
    grid = Grid((48, 64), (24.0, 32.0))
    cell = Cell(nucleus_contraction=0.3)
    model = Model(grid, cell, PlaneStress(), [ElasticFoundation(0.8)], Numerics(discretisation="fourier"))
    rng = np.random.default_rng(3)
    rho = shapes.disk(grid, 7.0, 0.8) + 0.01 * rng.standard_normal(grid.shape)
    psi = shapes.disk(grid, 3.0, 0.8)
    u = 0.3 * rng.standard_normal((2,) + grid.shape)
    return model, model.fields(rho, psi), u, rng


def test_phase_field_derivatives(setting):
    model, fields, _, _ = setting
    grid = model.grid
    for phi, grad, hessian in ((fields.rho, fields.grad_rho, fields.hessian_rho),
                               (fields.psi, fields.grad_psi, fields.hessian_psi)):
        phi_hat = np.fft.rfft2(phi)
        np.testing.assert_allclose(grad, np.fft.irfft2(operators.gradient(phi_hat, grid),
                                                       s=grid.shape), atol=1e-12)
        np.testing.assert_allclose(hessian, np.fft.irfft2(operators.hessian(phi_hat, grid),
                                                          s=grid.shape), atol=1e-10)


def test_mechanics_coefficients(setting):
    model, fields, _, _ = setting
    mechanics = model.mechanics(fields)
    h_rho, h_psi = interpolation(fields.rho), interpolation(fields.psi)
    (lam_c, mu_c), (lam_n, mu_n) = model.lame_cytoplasm, model.lame_nucleus
    np.testing.assert_allclose(mechanics.shear_modulus, (h_rho - h_psi) * mu_c + h_psi * mu_n)
    np.testing.assert_allclose(mechanics.lame_lambda, (h_rho - h_psi) * lam_c + h_psi * lam_n)
    np.testing.assert_allclose(mechanics.active_stress,
                               (h_rho - 0.3 * h_psi) * model.active_stress_scale)
    np.testing.assert_allclose(mechanics.stiffness, 0.8 * h_rho + 0.014 * (1 - h_rho))


def test_stress_and_residual(setting):
    model, fields, u, _ = setting
    grid = model.grid
    mechanics = model.mechanics(fields)
    u_hat = np.fft.rfft2(u)
    strain = np.fft.irfft2(operators.symmetric_gradient(u_hat, grid), s=grid.shape)
    stress = model.stress(strain, mechanics)
    divergence = np.fft.irfft2(operators.tensor_divergence(np.fft.rfft2(stress), grid),
                               s=grid.shape)
    expected = divergence - mechanics.stiffness * u
    residual, residual_sq, drive_sq = model.force_residual(u, u_hat, fields, mechanics)
    np.testing.assert_allclose(residual, expected, atol=1e-10 * np.abs(expected).max())
    drive = model.driving_force(fields, mechanics)
    assert residual_sq == pytest.approx(np.sum((fields.rho * expected) ** 2), rel=1e-10)
    assert drive_sq == pytest.approx(np.sum((fields.rho * drive) ** 2), rel=1e-10)


def test_phase_explicit_and_update(setting):
    model, fields, u, _ = setting
    cell = model.cell
    velocity = u / 0.01
    out = np.empty(model.grid.shape)
    largest = kernels.phase_explicit(fields.rho, fields.grad_rho, fields.hessian_rho, velocity,
                                     cell.diffusion, cell.well_depth, 20.0,
                                     model._gradient_floor, out)
    expected = model.phase_field_explicit(fields.rho, fields.grad_rho, fields.hessian_rho,
                                          velocity) + 20.0 * fields.rho
    np.testing.assert_allclose(out, expected, atol=1e-10 * np.abs(expected).max())
    # it also returns the advective change rate max |v·∇ρ|, NaN if any of it is NaN
    advection = velocity[0] * fields.grad_rho[0] + velocity[1] * fields.grad_rho[1]
    assert largest == pytest.approx(np.abs(advection).max(), rel=1e-14)
    bad = velocity.copy()
    bad[0, 5, 6] = np.nan
    assert np.isnan(kernels.phase_explicit(fields.rho, fields.grad_rho, fields.hessian_rho, bad,
                                           cell.diffusion, cell.well_depth, 20.0,
                                           model._gradient_floor, np.empty_like(out)))
    explicit_hat = np.fft.rfft2(np.stack([out, out]))
    phi_hat = fields.hats.copy()
    symbol = 1 / 0.01 + 20.0 + cell.diffusion * model.grid.k_squared
    expected_hat = (phi_hat / 0.01 + explicit_hat) / symbol
    kept = np.empty_like(explicit_hat)
    finite = kernels.phase_update(phi_hat, phi_hat, explicit_hat.copy(), 1 / 0.01, 0.0, 1 / 0.01,
                                  20.0, cell.diffusion, model._kx, model._ky, 0.25, kept,
                                  explicit_hat)
    np.testing.assert_allclose(kept, expected_hat, rtol=1e-12)
    np.testing.assert_allclose(explicit_hat, 0.25 * expected_hat, rtol=1e-12)
    assert finite
    # a NaN, an infinity or a coefficient whose inverse transform could
    # overflow is reported (then the real field is not finite, or may not be)
    for bad_value in (np.nan, np.inf, 1e306 * (1 + 1j)):
        bad = phi_hat.copy()
        bad[1, 2, 3] = bad_value * 0.01  # ×Δt: phase_update multiplies φ̂ by 1/Δt
        assert not kernels.phase_update(bad, bad, np.zeros_like(bad), 1 / 0.01, 0.0, 1 / 0.01,
                                        20.0, cell.diffusion, model._kx, model._ky, 0.25, kept,
                                        np.empty_like(bad))
    # variable-step BDF2 (ω = 0.5): ((1+2ω)/((1+ω)Δt) + S + D k²) φ̂⁺
    #   = (1+ω)/Δt φ̂ − ω²/((1+ω)Δt) φ̂_prev + Ê
    omega, dt = 0.5, 0.01
    previous = 0.7 * phi_hat
    kernels.phase_update(phi_hat, previous, explicit_hat.copy(), (1 + omega) / dt,
                         omega ** 2 / ((1 + omega) * dt), (1 + 2 * omega) / ((1 + omega) * dt),
                         20.0, cell.diffusion, model._kx, model._ky, 0.25, kept,
                         np.empty_like(kept))
    expected_bdf2 = ((1 + omega) / dt * phi_hat - omega ** 2 / ((1 + omega) * dt) * previous
                     + explicit_hat) / ((1 + 2 * omega) / ((1 + omega) * dt) + 20.0
                                        + cell.diffusion * model.grid.k_squared)
    np.testing.assert_allclose(kept, expected_bdf2, rtol=1e-12)


def test_helpers_and_checks(setting):
    model, fields, u, _ = setting
    largest = kernels.advective_change(u, fields.grad_rho, fields.grad_psi)
    expected = max(np.abs(u[0] * fields.grad_rho[0] + u[1] * fields.grad_rho[1]).max(),
                   np.abs(u[0] * fields.grad_psi[0] + u[1] * fields.grad_psi[1]).max())
    assert largest == pytest.approx(expected)
    bad = u.copy()
    bad[1, 3, 4] = np.nan
    assert np.isnan(kernels.advective_change(bad, fields.grad_rho, fields.grad_psi))
    out, velocity = np.empty_like(u), np.empty_like(u)
    finite, big = kernels.advance_displacement(u, u, 0.5, out, velocity)
    assert finite and big == pytest.approx(2 * np.abs(u).max())
    np.testing.assert_array_equal(out, 2 * u)
    np.testing.assert_array_equal(velocity, u / 0.5)
    finite, _ = kernels.advance_displacement(u, bad, 0.5, out, velocity)
    assert not finite
    infinite = u.copy()
    infinite[0, 1, 2] = -np.inf
    assert not kernels.advance_displacement(u, infinite, 0.5, out, velocity)[0]
    assert interpolation_derivative(0.5) == pytest.approx(1.5)
    assert double_well_derivative(0.5) == 0.0


def test_shapes():
    grid = Grid.square(64, 32.0)
    ring = shapes.annulus(grid, 4.0, 8.0, 0.3)
    r = shapes.radial_distance(grid)
    assert ring[(r > 5) & (r < 7)].min() > 0.99 and ring[r < 3].max() < 0.01
    blobs = shapes.spots(grid, [(-8.0, 0.0), (8.0, 0.0)], 2.0, 0.3)
    assert blobs[32, 15] > 0.99 or blobs[31, 15] > 0.99
    assert shapes.edge_width(0.5, 0.25, 1.25) == pytest.approx(0.5 * np.sqrt(0.2))


def test_stress_trace_equals_trace_of_the_stress(setting):
    """The cheap tr Σ = 2(μ + λ)∇·u + 2s equals σ_xx + σ_yy of the full stress."""
    model, fields, u, _ = setting
    grid = model.grid
    mechanics = model.mechanics(fields)
    strain = np.fft.irfft2(operators.symmetric_gradient(np.fft.rfft2(u), grid), s=grid.shape)
    stress = model.stress(strain, mechanics)
    expected = stress[0] + stress[1]
    np.testing.assert_allclose(model.stress_trace(fields.rho, fields.psi, u), expected,
                               atol=1e-10 * np.abs(expected).max())


def test_stiffness_terms_add_in_place(setting):
    """The in-place sums of the force terms equal their stiffness fields, for
    a uniform and a spatial adhesion Y(x), and a term without its own
    add_stiffness goes through the default."""
    from spectralcell.forces import ForceTerm

    model, fields, _, rng = setting
    grid = model.grid
    field = 0.5 + rng.random(grid.shape)

    class Plain(ForceTerm):
        name = "plain"

        def stiffness(self, fields):
            return 0.3 * fields.h_psi

    other = Model(grid, model.cell, PlaneStress(), [ElasticFoundation(field), Plain()],
                  Numerics(discretisation="fourier"))
    mechanics = other.mechanics(fields)
    h_rho, h_psi = interpolation(fields.rho), interpolation(fields.psi)
    np.testing.assert_allclose(mechanics.stiffness,
                               field * h_rho + 0.3 * h_psi + 0.014 * (1 - h_rho), rtol=1e-13)


def test_reference_solve_is_the_reference_inverse(setting):
    """The one-pass solve of the semi-implicit scheme gives the reference
    inverse, scaled, and adds it to the base spectrum."""
    model, _, u, rng = setting
    r_hat = np.fft.rfft2(u)
    base = np.fft.rfft2(rng.standard_normal(u.shape))
    expected = model.reference_inverse(r_hat, 0.4, 2.0, 0.7, 0.1)
    scaled, total = r_hat.copy(), np.empty_like(r_hat)
    kernels.reference_solve(scaled, base, model._kxd, model._kyd, model._inverse_k2, 0.4 + 0.1,
                            2.0, 0.7, 0.25, total)
    np.testing.assert_allclose(scaled, 0.25 * expected, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(total, base + expected, rtol=1e-12, atol=1e-12)
    # and the inverse itself: (m + μk² + (λ+μ) k kᵀ) applied to it gives r̂ back
    kx, ky = model._kxd[None, :], model._kyd[:, None]
    m, lam, mu = 0.5, 2.0, 0.7
    k2 = kx ** 2 + ky ** 2
    divergence = kx * expected[0] + ky * expected[1]
    back = np.stack([(m + mu * k2) * expected[0] + (lam + mu) * kx * divergence,
                     (m + mu * k2) * expected[1] + (lam + mu) * ky * divergence])
    np.testing.assert_allclose(back, r_hat, rtol=1e-10, atol=1e-10 * np.abs(r_hat).max())
