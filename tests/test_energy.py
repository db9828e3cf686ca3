"""The strain energy E_ε = ½∫σ:ε dV against closed forms, in every geometry.

For a gradient field u = ∇Φ of a radial Gaussian Φ(s) = exp(−s²/a²) the
strain is the Hessian of Φ, whose eigenvalues are Φ'' and Φ'/s (once in the
plane, twice in 3D). The energy density is then
μ (Φ''² + n (Φ'/s)²) + ½λ (Φ'' + n Φ'/s)², n = 1 (plane) or 2 (sphere), and
the integral over s with 2πs ds or 4πs² ds is done by quadrature in polar
or spherical coordinates, independently of the grid. In axial symmetry this
holds only with the hoop strain u_r/r and the volume element 2πr dr dz.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from spectralcell import shapes
from spectralcell.geometry import Axisymmetric, PlaneStrain, PlaneStress
from spectralcell.grid import Grid
from spectralcell.model import Model, interpolation
from spectralcell.params import Cell, Material, Numerics

GRID = Grid.square(96, 30.0)
A = 3.0   # Gaussian width, µm: Φ is 1e-21 at the boundary


def _model(geometry, nucleus_modulus=1.0, poisson=0.3, discretisation="fourier", grid=GRID):
    """The model of these checks; spectral derivatives unless told (the
    rotated discretisation's corner energy is second order, checked
    separately)."""
    cell = Cell(cytoplasm=Material(1.0, poisson), nucleus=Material(nucleus_modulus, poisson),
                active_stress=0.0, interface_width=0.8)
    return Model(grid, cell, geometry, numerics=Numerics(discretisation=discretisation))


def _gradient_field(grid=GRID):
    x, y = grid.coordinates
    phi = np.exp(-(x * x + y * y) / A ** 2)
    return np.stack([-2 * x / A ** 2 * phi, -2 * y / A ** 2 * phi])


def _radial_energy(lam, mu, dimensions):
    """∫ W dV of u = ∇Φ by quadrature over s (n = dimensions − 1 hoop terms)."""
    n = dimensions - 1

    def density(s):
        phi = math.exp(-s * s / A ** 2)
        second, first_over_s = (-2 / A ** 2 + 4 * s * s / A ** 4) * phi, -2 / A ** 2 * phi
        squares = second ** 2 + n * first_over_s ** 2
        trace = second + n * first_over_s
        measure = 2 * math.pi * s if dimensions == 2 else 4 * math.pi * s * s
        return (mu * squares + 0.5 * lam * trace ** 2) * measure

    return quad(density, 0.0, 12 * A, limit=200)[0]


@pytest.mark.parametrize("geometry, dimensions", [(PlaneStress(), 2), (PlaneStrain(), 2),
                                                  (Axisymmetric(), 3)])
def test_strain_energy_of_a_gradient_field_against_quadrature(geometry, dimensions):
    model = _model(geometry)
    lam, mu = model.lame_cytoplasm
    ones, zeros = np.ones(GRID.shape), np.zeros(GRID.shape)
    energy = model.strain_energy(ones, zeros, _gradient_field())
    expected = _radial_energy(lam, mu, dimensions)
    # plane: the grid sum of a smooth periodic field is spectrally accurate;
    # axial symmetry: fourth order in Δr (the end correction at the axis)
    assert energy == pytest.approx(expected, rel=1e-8 if dimensions == 2 else 1e-4)
    # without the hoop strain (or with the plane measure) axial symmetry is off by O(1)
    if dimensions == 3:
        assert abs(_radial_energy(lam, mu, 2) - expected) > 0.1 * expected


@pytest.mark.parametrize("geometry", [PlaneStress(), PlaneStrain()])
def test_rotated_corner_energy_is_second_order_against_quadrature(geometry):
    """The rotated discretisation's energy (the corner sum of ½σ:ε with
    corner strains) converges to the same quadrature at second order: the
    error falls about fourfold per halving of Δx."""
    errors = []
    for n in (48, 96):
        grid = Grid.square(n, 30.0)
        model = _model(geometry, discretisation="rotated", grid=grid)
        lam, mu = model.lame_cytoplasm
        ones, zeros = np.ones(grid.shape), np.zeros(grid.shape)
        energy = model.strain_energy(ones, zeros, _gradient_field(grid))
        errors.append(abs(energy / _radial_energy(lam, mu, 2) - 1))
    assert errors[1] < 0.02
    assert 3.0 < errors[0] / errors[1] < 5.0


def test_strain_energy_interpolates_cytoplasm_and_nucleus():
    """W = [h(ρ) − h(ψ)] W_C + h(ψ) W_N pointwise, with W_α from the analytic
    strains of u = ∇Φ (plane strain, E_N = 10 E_C, ν = 0.45), and zero
    outside the cell."""
    model = _model(PlaneStrain(), nucleus_modulus=10.0, poisson=0.45)
    rho = shapes.disk(GRID, 9.0, 0.8)
    psi = shapes.disk(GRID, 4.0, 0.8)
    u = _gradient_field()
    x, y = GRID.coordinates
    phi = np.exp(-(x * x + y * y) / A ** 2)
    exx = (-2 / A ** 2 + 4 * x * x / A ** 4) * phi
    eyy = (-2 / A ** 2 + 4 * y * y / A ** 4) * phi
    exy = 4 * x * y / A ** 4 * phi
    squares, trace = exx ** 2 + eyy ** 2 + 2 * exy ** 2, exx + eyy

    def w(lame):
        lam, mu = lame
        return mu * squares + 0.5 * lam * trace ** 2

    h_rho, h_psi = interpolation(rho), interpolation(psi)
    expected = (h_rho - h_psi) * w(model.lame_cytoplasm) + h_psi * w(model.lame_nucleus)
    density = model.strain_energy_density(rho, psi, u)
    np.testing.assert_allclose(density, expected, atol=1e-9 * expected.max())
    outside = rho < 1e-12
    assert outside.any() and np.abs(density[outside]).max() <= 1e-9 * expected.max()
    assert model.strain_energy(rho, psi, u) == pytest.approx(
        float(np.sum(expected)) * GRID.cell_area, rel=1e-9)


def test_axisymmetric_integrals_are_fourth_order_at_the_axis():
    """∫ exp(−s²/a²) dV = (π a²)^{3/2}: the volume element π|r|ΔrΔz alone is
    second order (the kink of |r| at the axis); with the end correction on
    the two columns next to it the error falls 16-fold per halving of Δr."""
    errors = []
    for n in (48, 96, 192):
        grid = Grid.square(n, 30.0)
        r, z = grid.coordinates
        volume = Axisymmetric().integrate(np.exp(-(r * r + z * z) / A ** 2), grid)
        errors.append(abs(volume / (math.pi * A * A) ** 1.5 - 1))
    assert errors[0] < 1e-4
    for coarse, fine in zip(errors, errors[1:]):
        assert 12 < coarse / fine < 20
