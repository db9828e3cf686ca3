"""The rotated discretisation in axial symmetry (spectralcell.staggered_axi)
against theory: the weighted operator's symmetry and positivity, its exact
diagonal, the exact inverse of its constant-coefficient reference,
second-order accuracy on manufactured solutions centred on the axis, the
uniform strain of a pressurised sphere (Lamé), the strain energy as the
corner sum, and a plate compression that agrees with the spectral one."""

import dataclasses

import numpy as np
import pytest

import spectralcell as sc
from spectralcell import energetics, staggered, staggered_axi
from spectralcell.geometry import Axisymmetric, RotatedAxisymmetric, make_geometry
from spectralcell.grid import Grid
from spectralcell.model import Mechanics, Model
from spectralcell.params import Cell, Material, Numerics
from spectralcell.solvers import PreconditionedCG

ROTATED = Numerics(discretisation="rotated", scheme="implicit-pcg")


def _model(grid, youngs=1.0, poisson=0.45, nucleus=None, numerics=ROTATED):
    material = Material(youngs, poisson)
    cell = Cell(cytoplasm=material, nucleus=material if nucleus is None else nucleus)
    return Model(grid, cell, make_geometry("axisymmetric"), numerics=numerics)


def _random_mechanics(grid, seed=0):
    rng = np.random.default_rng(seed)
    mu, lam = 0.5 + rng.random(grid.shape), 0.5 + rng.random(grid.shape)
    stiffness = rng.random(grid.shape)
    corner = staggered.CornerMechanics(mu, lam, np.zeros(grid.shape))
    return Mechanics(mu, lam, stiffness, np.zeros(grid.shape), None, corner), rng


def _apply(system, u):
    out = np.empty_like(u)
    system.operator(np.ascontiguousarray(u), out)
    return out


def test_rotated_is_taken_in_axial_symmetry_and_auto_chooses_it():
    grid = Grid.square(16, 8.0)
    model = _model(grid)
    assert model.discretisation == "rotated"
    assert isinstance(model.geometry, RotatedAxisymmetric)
    assert model.geometry.symmetric_operator and model.geometry.explicit_mechanics
    auto = _model(grid, numerics=Numerics(discretisation="auto"))
    assert auto.discretisation == "rotated" and isinstance(auto.geometry, RotatedAxisymmetric)
    spectral = _model(grid, numerics=Numerics(discretisation="fourier"))
    assert type(spectral.geometry) is Axisymmetric and not spectral.geometry.symmetric_operator


def test_operator_is_symmetric_positive_and_its_energy_is_the_corner_sum():
    """u·S v = v·S u in the plain inner product (random moduli, springs and
    vectors), u·S u > 0, and the stencil's force is −∂E/∂u of the corner
    energy: −u·F(u) = Σ_c W_c ε:C:ε."""
    grid = Grid((16, 20), (8.0, 10.0))
    model = _model(grid)
    mechanics, rng = _random_mechanics(grid)
    system = staggered_axi.AxisymmetricSystem(model, mechanics, 0.3)
    u, v = rng.standard_normal((2, 2) + grid.shape)
    su, sv = _apply(system, u), _apply(system, v)
    scale = np.sqrt(np.sum(su * su) * np.sum(v * v))
    assert abs(np.sum(u * sv) - np.sum(v * su)) < 1e-13 * scale
    assert np.sum(u * su) > 0
    force = np.empty_like(u)
    corner = mechanics.corner
    energy = staggered_axi.forces(u, corner.shear_modulus, corner.lame_lambda,
                                  corner.active_stress, False, grid.inverse_x,
                                  staggered_axi.corner_weight_line(grid), grid.dx, grid.dy,
                                  force)
    assert -np.sum(u * force) == pytest.approx(energy, rel=1e-12)
    # a rigid translation along the axis stores nothing; one across it does (hoop)
    shift = np.zeros_like(u)
    shift[1] = 1.0
    assert abs(staggered_axi.forces(shift, corner.shear_modulus, corner.lame_lambda,
                                    corner.active_stress, False, grid.inverse_x,
                                    staggered_axi.corner_weight_line(grid), grid.dx, grid.dy,
                                    force)) < 1e-20


def test_checkerboard_stores_the_hourglass_energy():
    """The corner strain does not see the checkerboard (π/Δr, π/Δz); the
    hourglass term gives it the energy Σ_c W_c η μ q², q = 2/sqrt(ΔrΔz)
    (without it the mode is free inside the cell, and the micropipette's
    suction drove it into a runaway at the mouth)."""
    grid = Grid((16, 20), (8.0, 12.0))
    ny, nx = grid.shape
    mu, lam = np.full(grid.shape, 0.7), np.full(grid.shape, 1.9)
    checkerboard = np.zeros((2,) + grid.shape)
    checkerboard[1] = (-1.0) ** (np.arange(ny)[:, None] + np.arange(nx)[None, :])
    force = np.empty_like(checkerboard)
    weight = staggered_axi.corner_weight_line(grid)
    twice = staggered_axi.forces(checkerboard, mu, lam, 0 * mu, False, grid.inverse_x, weight,
                                 grid.dx, grid.dy, force)
    expected = staggered_axi.HOURGLASS * 0.7 * 4.0 / (grid.dx * grid.dy) * ny * weight.sum()
    assert staggered_axi.HOURGLASS > 0
    assert twice == pytest.approx(expected, rel=1e-12)


def test_diagonal_is_exact():
    """The closed-form diagonal of S against probing with 3 × 3 combs (the
    stencil couples neighbours only)."""
    grid = Grid((12, 18), (6.0, 9.0))
    model = _model(grid)
    mechanics, _ = _random_mechanics(grid, seed=3)
    system = staggered_axi.AxisymmetricSystem(model, mechanics, 0.7)
    probed = np.zeros((2,) + grid.shape)
    for component in range(2):
        for a in range(3):
            for b in range(3):
                comb = np.zeros((2,) + grid.shape)
                comb[component, a::3, b::3] = 1.0
                probed[component] += _apply(system, comb)[component] * comb[component]
    exact = 1.0 / system.inverse_diagonal
    assert np.max(np.abs(exact - probed)) < 1e-13 * np.max(np.abs(probed))


def test_reference_inverse_reproduces_the_constant_operator():
    """A0⁻¹ (z-FFT and a block-tridiagonal chain along r) against the
    stencil applied with the same constant moduli and mass."""
    grid = Grid((16, 24), (8.0, 12.0))
    model = _model(grid)
    lam0, mu0, mass0 = 1.3, 0.7, 0.2
    one = np.ones(grid.shape)
    corner = staggered.CornerMechanics(mu0 * one, lam0 * one, 0 * one)
    mechanics = Mechanics(mu0 * one, lam0 * one, 0 * one, 0 * one, None, corner)
    system = staggered_axi.AxisymmetricSystem(model, mechanics, mass0)
    reference = staggered_axi.AxisymmetricReference(model, lam0, mu0, mass0)
    v = np.random.default_rng(5).standard_normal((2,) + grid.shape)
    x = reference.solve(v)
    assert np.max(np.abs(_apply(system, x) - v)) < 1e-12 * np.max(np.abs(v))


def _gaussian_problem(n, kind, length=20.0, width=1.5, mass=0.05):
    """u = ∇Φ or Φ e_z of a Gaussian Φ centred on the axis and the body force
    b = m u − ∇·σ(u) that makes it the solution (ν = 0.48, E = 1 kPa)."""
    grid = Grid.square(n, length)
    model = _model(grid, poisson=0.48)
    lam, mu = model.lame_cytoplasm
    x, z = grid.coordinates
    r2 = x * x + z * z
    phi = np.exp(-r2 / (2 * width ** 2))
    if kind == "gradient":
        u = np.stack([-x / width ** 2 * phi, -z / width ** 2 * phi])
        grad_lap = phi * (5 / width ** 4 - r2 / width ** 6)
        body = mass * u - (lam + 2 * mu) * np.stack([x * grad_lap, z * grad_lap])
    else:
        u = np.stack([0 * phi, phi])
        lap = (r2 / width ** 4 - 3 / width ** 2) * phi
        body = mass * u - np.stack([(lam + mu) * x * z / width ** 4 * phi,
                                    (lam + mu) * (z * z / width ** 4 - 1 / width ** 2) * phi
                                    + mu * lap])
    one = np.ones(grid.shape)
    corner = staggered.CornerMechanics(mu * one, lam * one, 0 * one)
    mechanics = Mechanics(mu * one, lam * one, 0 * one, 0 * one, None, corner)
    return model, mechanics, u, body, mass


@pytest.mark.parametrize("kind", ["gradient", "axial"])
def test_manufactured_solution_on_the_axis_converges_at_second_order(kind):
    """The error, largest on the axis column, falls as Δ² (no loss of order
    next to the axis, no kink artefact)."""
    errors = []
    numerics = dataclasses.replace(ROTATED, cg_tolerance=1e-11, cg_max_iterations=2000)
    for n in (64, 128, 256):
        model, mechanics, exact, body, mass = _gaussian_problem(n, kind)
        result = PreconditionedCG().solve(model, mechanics, body, mass, numerics)
        assert result.converged and not result.stagnated
        axis = n // 2
        errors.append(np.max(np.abs(result.increment - exact)[:, :, axis])
                      / np.max(np.abs(exact)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # measured: gradient 2.95 (pre-asymptotic at 64²), 2.37; axial 1.95, 1.99
    assert np.all(orders > 1.8) and 1.8 < orders[-1] < 2.5, (errors, orders)


def test_pressurised_sphere_strains_uniformly():
    """Lamé: a homogeneous phase-field sphere under a pressure P on its
    interface (force P ∇h(ρ)) strains uniformly, ε_rr = ε_θθ = ε_zz =
    −P/(3K), inside. The hoop strain u_r/r and the axial one u_z/z are
    uniform to 2 %, agree to 1 % (0.3 % measured) and are the closed form's
    within 5 % (3.5 % low measured: the diffuse load and the suppression
    springs outside take part of P); a response without the hoop term would
    be off by half (the plane-strain bulk modulus λ + μ instead of K)."""
    n, length, radius, width, pressure = 96, 40.0, 12.0, 1.0, 0.1
    grid = Grid.square(n, length)
    model = _model(grid, poisson=0.45)
    x, z = grid.coordinates
    rho = 0.5 * (1.0 + np.tanh((radius - np.hypot(x, z)) / width))
    fields = model.fields(rho, np.zeros(grid.shape))
    mechanics = model.mechanics(fields)
    load = pressure * 6.0 * rho * (1.0 - rho) * fields.grad_rho
    numerics = dataclasses.replace(ROTATED, cg_tolerance=1e-9, cg_max_iterations=3000)
    result = PreconditionedCG().solve(model, mechanics, load, 0.0, numerics)
    assert result.converged and not result.stagnated
    lam, mu = model.lame_cytoplasm
    exact = -pressure / (3.0 * (lam + 2.0 * mu / 3.0))
    u = result.increment
    inside = np.hypot(x, z) < radius - 3 * width
    hoop = (u[0] / x)[inside]
    axial_points = inside & (np.abs(z) > 1.0)
    axial = (u[1] / z)[axial_points]
    assert np.mean(hoop) == pytest.approx(exact, rel=0.05)
    assert np.ptp(hoop) < 0.02 * abs(exact)
    assert np.ptp(axial) < 0.02 * abs(exact)
    assert np.mean(axial) == pytest.approx(np.mean(hoop), rel=0.01)


def test_strain_energy_is_the_corner_sum():
    """energetics.strain_energy of a rotated axisymmetric model is
    ½ Σ_c W_c ε:C:ε of the stencil (the energy its dynamics dissipates),
    with the corner moduli of the averaged phase fields."""
    grid = Grid.square(32, 16.0)
    model = _model(grid, nucleus=Material(3.0, 0.4))
    x, z = grid.coordinates
    distance = np.hypot(x, z)
    rho = 0.5 * (1.0 + np.tanh((5.0 - distance) / 0.8))
    psi = 0.5 * (1.0 + np.tanh((2.5 - distance) / 0.8))
    rng = np.random.default_rng(2)
    u = rng.standard_normal((2,) + grid.shape) * 0.01
    u[0] = u[0] * np.sign(x)  # u_r odd in r, as on the mirrored grid
    corner = model.corner_mechanics(model.fields(rho, psi))
    force = np.empty_like(u)
    twice = staggered_axi.forces(u, corner.shear_modulus, corner.lame_lambda,
                                 corner.active_stress, False, grid.inverse_x,
                                 staggered_axi.corner_weight_line(grid), grid.dx, grid.dy,
                                 force)
    assert energetics.strain_energy(model, rho, psi, u) == pytest.approx(0.5 * twice,
                                                                         rel=1e-12)


def _plates(discretisation):
    run = sc.setups.plate_compression(grid=64, interface_width=2.0,
                                      discretisation=discretisation)
    return run, run.execute(progress=False)


def test_plate_compression_agrees_with_the_spectral_run():
    """The homogeneous sphere between plates (64², w = 2 µm, to δ/(2R_C) =
    0.1): no inner solve stagnates, and the forces and compressions are the
    spectral run's within 0.5 % (0.1 % and 0.2 % measured)."""
    rotated_run, rotated = _plates("rotated")
    _, fourier = _plates("fourier")
    assert rotated_run.stepper.scheme.stagnations == 0
    assert int(rotated.inner_solve_stagnations) == 0
    assert np.all(rotated.step_converged.values == 1)
    np.testing.assert_allclose(rotated.plate_force.values, fourier.plate_force.values,
                               rtol=5e-3)
    np.testing.assert_allclose(rotated.compression.values, fourier.compression.values,
                               rtol=5e-3)
