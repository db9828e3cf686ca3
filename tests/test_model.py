"""The model's operators: symmetry, the reference inverse, signs, stress."""

import numpy as np
import pytest

from spectralcell import shapes
from spectralcell.forces import ElasticFoundation, Suppression
from spectralcell.geometry import PlaneStrain, PlaneStress
from spectralcell.grid import Grid
from spectralcell.model import (Model, double_well_derivative, interpolation,
                                interpolation_derivative)
from spectralcell.params import Cell, Material, Numerics
from spectralcell.units import lame_coefficients


def small_model(shape=(48, 64), lengths=(24.0, 32.0), adhesion=0.8, **cell):
    grid = Grid(shape, lengths)
    model = Model(grid, Cell(**cell), PlaneStress(), [ElasticFoundation(adhesion)], Numerics(discretisation="fourier"))
    rho = shapes.disk(grid, 7.0, 0.6)
    psi = shapes.disk(grid, 3.5, 0.6)
    return model, model.fields(rho, psi)


def test_helper_functions():
    phi = np.linspace(0, 1, 11)
    assert interpolation(0.0) == 0 and interpolation(1.0) == 1
    eps = 1e-6
    np.testing.assert_allclose(interpolation_derivative(phi),
                               (interpolation(phi + eps) - interpolation(phi - eps)) / (2 * eps),
                               atol=1e-8)
    g = lambda p: p ** 2 * (1 - p) ** 2  # noqa: E731
    np.testing.assert_allclose(double_well_derivative(phi), (g(phi + eps) - g(phi - eps)) / (2 * eps),
                               atol=1e-8)


@pytest.mark.parametrize("geometry,nu,expected", [
    ("plane-stress", 0.5, (2.0 / 3.0, 1.0 / 3.0)),
    ("plane-strain", 0.25, (0.4, 0.4)),
])
def test_lame(geometry, nu, expected):
    np.testing.assert_allclose(lame_coefficients(1.0, nu, geometry), expected)


@pytest.mark.parametrize("geometry", ["plane-strain", "axisymmetric"])
def test_incompressible_rejected_where_forbidden(geometry):
    with pytest.raises(ValueError, match="poisson_ratio"):
        lame_coefficients(1.0, 0.5, geometry)


def test_operator_is_symmetric_positive():
    model, fields = small_model()
    mechanics = model.mechanics(fields)
    rng = np.random.default_rng(1)
    v, w = rng.standard_normal((2, 2) + model.grid.shape)
    av = model.apply_operator(v, model.fft.forward(v), mechanics, 0.3)
    aw = model.apply_operator(w, model.fft.forward(w), mechanics, 0.3)
    assert np.vdot(w, av) == pytest.approx(np.vdot(v, aw), rel=1e-10)
    assert np.vdot(v, av) > 0 and np.vdot(w, aw) > 0


def test_reference_inverse_inverts_constant_operator():
    """With uniform moduli the Fourier inverse must undo the real-space operator."""
    model, fields = small_model()
    mechanics = model.mechanics(fields)
    lam, mu, k = 0.7, 0.4, 0.9
    mechanics.lame_lambda = np.full(model.grid.shape, lam)
    mechanics.shear_modulus = np.full(model.grid.shape, mu)
    mechanics.stiffness = np.full(model.grid.shape, k)
    rng = np.random.default_rng(2)
    u = rng.standard_normal((2,) + model.grid.shape)
    # remove the Nyquist content, which first derivatives cannot see
    u_hat = model.fft.forward(u)
    u_hat[:, model.grid.shape[0] // 2, :] = 0
    u_hat[:, :, -1] = 0
    u = model.fft.inverse(u_hat)
    au = model.apply_operator(u, u_hat, mechanics, 0.25)
    back = model.fft.inverse(model.reference_inverse(model.fft.forward(au), 0.25, lam, mu, k))
    np.testing.assert_allclose(back, u, atol=1e-10)


def test_uniform_field_stress():
    """A uniform strain in a uniform material gives σ = 2με + λ tr ε (+ active)."""
    model, fields = small_model()
    mechanics = model.mechanics(fields)
    strain = np.stack([np.full(model.grid.shape, v) for v in (0.01, -0.02, 0.005)])
    stress = model.stress(strain, mechanics)
    i = model.grid.shape[0] // 2, model.grid.shape[1] // 2  # centre: nucleus
    lam, mu = model.lame_nucleus
    s0 = model.active_stress_scale * (interpolation(fields.rho[i]) - 0.0)
    h_psi = interpolation(fields.psi[i])
    assert h_psi > 0.999
    assert stress[0][i] == pytest.approx(2 * mu * 0.01 + lam * (-0.01) + s0, rel=1e-3)
    assert stress[2][i] == pytest.approx(2 * mu * 0.005, rel=1e-3)


def test_contraction_pulls_edge_inwards():
    """The active force ∇·Σ_act points inwards at the cell edge."""
    model, fields = small_model()
    mechanics = model.mechanics(fields)
    u = np.zeros((2,) + model.grid.shape)
    force, _, _ = model.force_residual(u, model.fft.forward(u), fields, mechanics)
    xx, yy = model.grid.coordinates
    radial = (force[0] * xx + force[1] * yy) / np.hypot(xx, yy)
    edge = np.abs(np.hypot(xx, yy) - 7.0) < 0.5
    assert np.all(radial[edge] < 0)
    # and the total force vanishes (momentum balance of internal stresses)
    assert abs(force[0].sum()) < 1e-8 * np.abs(force[0]).sum()


def test_adhesion_and_suppression_are_springs():
    model, fields = small_model(adhesion=0.8, suppression=0.02)
    k = model.mechanics(fields).stiffness
    inside = fields.rho > 0.999
    outside = fields.rho < 1e-6
    np.testing.assert_allclose(k[inside], 0.8, rtol=1e-3)
    np.testing.assert_allclose(k[outside], 0.02, rtol=1e-3)
    assert any(isinstance(f, Suppression) for f in model.forces)


def test_curvature_compensation_vanishes_on_a_flat_front():
    grid = Grid((32, 128), (8.0, 32.0))
    model = Model(grid, Cell(), PlaneStress(), [], Numerics(discretisation="fourier"))
    xx, _ = grid.coordinates
    rho = 0.5 * (1 + np.tanh((6.0 - np.abs(xx)) / 0.5))
    fields = model.fields(rho, rho)
    term = model.curvature_compensation(fields.grad_rho, fields.hessian_rho)
    assert np.max(np.abs(term)) < 1e-4 * np.max(np.abs(fields.hessian_rho))


def test_curvature_compensation_on_a_disk_is_minus_curvature_term():
    """For a radial profile κ|∇φ| = −φ'(r)/r... i.e. n·H·n − Δφ = −φ_r / r."""
    grid = Grid.square(128, 32.0)
    model = Model(grid, Cell(), PlaneStress(), [], Numerics(discretisation="fourier"))
    radius, width = 8.0, 0.8
    rho = shapes.disk(grid, radius, width)
    fields = model.fields(rho, rho)
    term = model.curvature_compensation(fields.grad_rho, fields.hessian_rho)
    r = shapes.radial_distance(grid)
    dphi_dr = -0.5 / width / np.cosh((radius - r) / width) ** 2
    expected = -dphi_dr / r
    band = np.abs(r - radius) < width
    np.testing.assert_allclose(term[band], expected[band], rtol=2e-3,
                               atol=1e-3 * np.abs(expected).max())


def test_plane_strain_lame_used():
    grid = Grid.square(32, 32.0)
    cell = Cell(cytoplasm=Material(1.0, 0.3), nucleus=Material(2.0, 0.3))
    model = Model(grid, cell, PlaneStrain(), [], Numerics(discretisation="fourier"))
    assert model.lame_cytoplasm == pytest.approx(lame_coefficients(1.0, 0.3, "plane-strain"))
    with pytest.raises(ValueError, match="poisson_ratio"):
        Model(grid, Cell(), PlaneStrain(), [], Numerics(discretisation="fourier"))


def test_forces_validate():
    with pytest.raises(ValueError, match="adhesion"):
        ElasticFoundation(-1.0)
    with pytest.raises(ValueError, match="suppression"):
        Suppression(float("nan"))
    with pytest.raises(TypeError):
        Model(Grid.square(32, 32.0), Cell(), PlaneStress(), ["not a force"], Numerics(discretisation="fourier"))


def test_model_takes_wavenumbers_and_engine_from_the_grid():
    """The kernels' wavenumbers, 1/|k|² and the FFT engine are the grid's
    (one engine per grid, backend and threads); 1/r only where the geometry
    has a radius; the moduli carry the thickness in plane stress only."""
    from spectralcell.geometry import Axisymmetric

    grid = Grid((48, 64), (24.0, 32.0))
    numerics = Numerics(fft_backend="scipy", discretisation="fourier")
    material = Material(1.0, 0.3)
    cell = Cell(cytoplasm=material, nucleus=material, thickness=2.0, active_stress=1.5)
    model = Model(grid, cell, PlaneStress(), (), numerics)
    assert model.fft is grid.fft_engine("scipy", numerics.fft_threads)
    assert model._kx is grid.kx_line and model._ky is grid.ky_line
    assert model._kxd is grid.kx_derivative_line and model._kyd is grid.ky_derivative_line
    assert model._inverse_k2 is grid.inverse_k_squared and model._inverse_r is None
    assert model.active_stress_scale == 1.5 * 2.0
    assert Model(grid, cell, PlaneStrain(), (), numerics).active_stress_scale == 1.5
    # a second model on the grid shares the engine
    assert Model(grid, cell, PlaneStrain(), (), numerics).fft is model.fft
    axial = Model(grid, cell, Axisymmetric(), (), numerics)
    np.testing.assert_array_equal(axial._inverse_r, 1.0 / grid.x)


def test_model_diagnostics_delegate_to_energetics():
    """Model.stress_trace, strain_energy(_density, _densities) and
    interface_power are spectralcell.energetics' functions of the model."""
    from spectralcell import energetics

    model, fields = small_model(active_stress=0.7)
    grid = model.grid
    xx, yy = grid.coordinates
    u = 0.05 * np.stack([np.sin(2 * np.pi * xx / 32.0), np.cos(2 * np.pi * yy / 24.0)])
    velocity = 0.5 * u
    rho, psi = fields.rho, fields.psi
    np.testing.assert_array_equal(model.stress_trace(rho, psi, u),
                                  energetics.stress_trace(model, rho, psi, u))
    densities = model.strain_energy_densities(u)
    for mine, theirs in zip(densities, energetics.strain_energy_densities(model, u)):
        np.testing.assert_array_equal(mine, theirs)
    np.testing.assert_array_equal(model.strain_energy_density(rho, psi, u),
                                  energetics.strain_energy_density(model, rho, psi, u))
    assert model.strain_energy(rho, psi, u) == energetics.strain_energy(model, rho, psi, u)
    assert model.strain_energy(rho, psi, u, densities) == model.strain_energy(rho, psi, u)
    assert (model.interface_power(rho, psi, u, velocity)
            == energetics.interface_power(model, rho, psi, u, velocity))
    # the moduli are those of the mechanics
    mechanics = model.mechanics(fields)
    for mine, theirs in zip(energetics.moduli(model, rho, psi),
                            (mechanics.shear_modulus, mechanics.lame_lambda,
                             mechanics.active_stress)):
        np.testing.assert_array_equal(mine, theirs)
