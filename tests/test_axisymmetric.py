"""Axial symmetry on the mirrored (r, z) grid: operators against closed forms
in cylindrical coordinates, the symmetric weak form of the inner solve, a
body-force problem and a sphere under uniform radial load."""

import dataclasses
import math

import numpy as np
import pytest

from spectralcell import io, shapes
from spectralcell.forces import CorticalTension, ForceTerm
from spectralcell.geometry import Axisymmetric
from spectralcell.grid import Grid
from spectralcell.model import Model
from spectralcell.params import Cell, Material, Numerics
from spectralcell.stepping import Stepper, integrate

GRID = Grid.square(64, 24.0)
NU = 0.3
A = 2.5   # width of the Gaussian potential, µm (decayed to 1e-10 at the boundary)


def _model(forces=(), friction=0.004, width=0.8, numerics=None, suppression=0.014, grid=GRID):
    """The spectral axisymmetric model (this file tests the Fourier operators
    in axial symmetry; ``"auto"``, the default, would take the rotated
    stencil of tests/test_rotated_axi.py)."""
    material = Material(1.0, NU)
    cell = Cell(cytoplasm=material, nucleus=material, active_stress=0.0, friction=friction,
                interface_width=width, suppression=suppression)
    numerics = numerics or Numerics()
    if numerics.discretisation == "auto":
        numerics = dataclasses.replace(numerics, discretisation="fourier")
    return Model(grid, cell, Axisymmetric(), list(forces), numerics)


def _potential():
    """Φ = exp(−s²/a²), s² = r² + z², and u = ∇Φ (u_r odd in r, u_z even)."""
    r, z = GRID.coordinates
    phi = np.exp(-(r * r + z * z) / A ** 2)
    u = np.stack([-2 * r / A ** 2 * phi, -2 * z / A ** 2 * phi])
    return r, z, phi, u


def _uniform_mechanics(model):
    ones, zeros = np.ones(GRID.shape), np.zeros(GRID.shape)
    return model.mechanics(model.fields(ones, zeros))


def test_stress_divergence_of_a_gradient_field():
    """For u = ∇Φ in a homogeneous solid, ∇·σ = (λ + 2μ)∇(ΔΦ) with the 3D
    Laplacian ΔΦ = Φ(4s²/a⁴ − 6/a²), so ∇·σ = (λ + 2μ) Φ (20/a⁴ − 8s²/a⁶)
    (r, z). This holds only with the hoop strain u_r/r and the terms
    (σ_rr − σ_θθ)/r, σ_rz/r: a plane operator misses it by O(1)."""
    model = _model()
    mechanics = _uniform_mechanics(model)
    r, z, phi, u = _potential()
    lam, mu = model.lame_cytoplasm
    divergence, _ = model.stress_divergence(model.fft.forward(u), mechanics, active=False,
                                            displacement=u)
    radial = (lam + 2 * mu) * phi * (20 / A ** 4 - 8 * (r * r + z * z) / A ** 6)
    scale = np.abs(radial * r).max()
    np.testing.assert_allclose(divergence[0], radial * r, atol=1e-6 * scale)
    np.testing.assert_allclose(divergence[1], radial * z, atol=1e-6 * scale)
    # the trace of the stress, (2μ + 3λ) tr ε with tr ε = ΔΦ
    trace = model.stress_trace(np.ones(GRID.shape), np.zeros(GRID.shape), u)
    expected = (2 * mu + 3 * lam) * phi * (4 * (r * r + z * z) / A ** 4 - 6 / A ** 2)
    np.testing.assert_allclose(trace, expected, atol=1e-6 * np.abs(expected).max())


def test_stress_divergence_of_an_axial_field():
    """u = (0, Φ): ∇·σ = μ Δu + (λ + μ)∇(∇·u) gives (λ + μ) ∂r∂zΦ and
    μ ΔΦ + (λ + μ) ∂zzΦ. The shear terms, and σ_rz/r in the z component,
    enter here (a gradient field tests only λ + 2μ)."""
    model = _model()
    mechanics = _uniform_mechanics(model)
    r, z, phi, _ = _potential()
    u = np.stack([np.zeros(GRID.shape), phi])
    lam, mu = model.lame_cytoplasm
    s2 = r * r + z * z
    expected_r = (lam + mu) * 4 * r * z / A ** 4 * phi
    expected_z = (mu * (4 * s2 / A ** 4 - 6 / A ** 2)
                  + (lam + mu) * (4 * z * z / A ** 4 - 2 / A ** 2)) * phi
    divergence, _ = model.stress_divergence(model.fft.forward(u), mechanics, active=False,
                                            displacement=u)
    scale = np.abs(expected_z).max()
    np.testing.assert_allclose(divergence[0], expected_r, atol=1e-6 * scale)
    np.testing.assert_allclose(divergence[1], expected_z, atol=1e-6 * scale)


def test_inner_solve_inverts_the_operator():
    """BiCGSTAB on the (non-symmetric) discrete operator: for δ = ∇Φ and
    r = (m + A)δ it gives δ back, for a large and a small mass term."""
    from spectralcell.stepping import PreconditionedCG

    model = _model()
    rho = shapes.disk(GRID, 7.0, 0.8)
    mechanics = model.mechanics(model.fields(rho, shapes.disk(GRID, 3.0, 0.8)))
    _, _, _, u = _potential()
    for mass in (10.0, 0.04):
        rhs = model.apply_operator(u, model.fft.forward(u), mechanics, mass)
        result = PreconditionedCG().solve(
            model, mechanics, rhs, mass, Numerics(cg_tolerance=1e-7, cg_max_iterations=600))
        assert result.iterations < 400
        np.testing.assert_allclose(result.increment, u, atol=1e-6 * np.abs(u).max())


def test_inner_solve_ignores_a_guess_worse_than_none():
    """A guess (the previous step's velocity × Δt) that leaves a larger
    residual than zero does, as after the velocity turned, is dropped: the
    solve costs what it costs from zero plus the one operator application
    that tested the guess (from −5δ BiCGSTAB needed 13 iterations instead
    of 8 before the guess was tested)."""
    from spectralcell.stepping import PreconditionedCG

    model = _model()
    rho = shapes.disk(GRID, 7.0, 0.8)
    mechanics = model.mechanics(model.fields(rho, shapes.disk(GRID, 3.0, 0.8)))
    _, _, _, u = _potential()
    numerics = Numerics(cg_tolerance=1e-3, cg_max_iterations=600)
    for mass in (10.0, 0.04):
        rhs = model.apply_operator(u, model.fft.forward(u), mechanics, mass)
        plain = PreconditionedCG().solve(model, mechanics, rhs, mass, numerics).iterations
        guessed = PreconditionedCG().solve(model, mechanics, rhs, mass, numerics,
                                           guess=-5.0 * u)
        assert guessed.iterations == plain + 1
        assert guessed.residual_norm <= 1e-3 * np.sqrt(np.sum(rhs * rhs))
        np.testing.assert_allclose(guessed.increment, u, atol=1e-2 * np.abs(u).max())


def test_volume_of_a_sphere():
    """∫ρ dV with dV = 2πr dr dz: a disk of radius R on the (r, z) grid is a
    sphere, 4/3 π R³ plus the second-order term of the diffuse interface."""
    geometry = Axisymmetric()
    radius, width = 7.0, 0.4
    rho = shapes.disk(GRID, radius, width)
    # the tanh profile adds (π³/3) w² R to 4/3 π R³ (Sommerfeld's expansion)
    expected = 4 / 3 * math.pi * radius ** 3 + math.pi ** 3 / 3 * width ** 2 * radius
    assert geometry.integrate(rho, GRID) == pytest.approx(expected, rel=1e-3)
    assert geometry.integrate(rho, GRID) != pytest.approx(4 / 3 * math.pi * radius ** 3,
                                                          rel=1e-3)


class BodyForce(ForceTerm):
    name = "body_force"

    def __init__(self, force):
        self.value = force

    def force(self, fields):
        return self.value


def test_body_force_problem_against_its_closed_form():
    """The whole domain solid (ρ = 1), the body force b = −(λ + 2μ)∇ΔΦ:
    equilibrium ∇·σ + b = 0 has the solution u = ∇Φ. Steps of 0.1 s, far
    beyond any explicit limit of the 1/r terms near the axis."""
    r, z, phi, exact = _potential()
    numerics = Numerics(dt=0.1, equilibrium_tolerance=1e-6, cg_tolerance=1e-4,
                        max_phase_change=0.5)
    model = _model(numerics=numerics, suppression=0.0)
    lam, mu = model.lame_cytoplasm
    radial = (lam + 2 * mu) * phi * (20 / A ** 4 - 8 * (r * r + z * z) / A ** 6)
    model.forces.append(BodyForce(-np.stack([radial * r, radial * z])))
    stepper = Stepper(model, numerics)
    state = stepper.initial_state(np.ones(GRID.shape), np.zeros(GRID.shape))
    state, history = integrate(stepper, state, 200.0, until_equilibrium=True, progress=False)
    assert history.converged
    assert max(history.dt) == pytest.approx(0.1)
    error = np.abs(state.displacement - exact).max() / np.abs(exact).max()
    assert error < 1e-3
    # parity kept far below the error of the solution: u_r odd, u_z even in r
    # (the inner solves converge to 10⁻⁴ and amplify the round-off's odd
    # part a little: 3·10⁻⁹ of max|u| when each step starts from the
    # previous velocity, 1.3·10⁻⁸ where a step drops that guess)
    scale = np.abs(exact).max()
    np.testing.assert_allclose(state.displacement[0], -state.displacement[0][:, ::-1],
                               atol=5e-8 * scale)
    np.testing.assert_allclose(state.displacement[1], state.displacement[1][:, ::-1],
                               atol=5e-8 * scale)


def test_sphere_under_uniform_radial_load():
    """A free sphere under cortical tension λ_S feels the Laplace pressure
    p = 2λ_S/R (mean curvature 2/R): uniform compression, u = −p(1−2ν)/E x
    in every direction. (The cylinder of the plane-strain test has
    p = λ_S/R and (1+ν)(1−2ν).) λ_S is small enough for a strain of 1 %.
    Radial and axial strain agree to 0.1 %; their value is 4.8 % below the
    sharp-interface one at w = 0.8 µm and 3.75 % at 0.6 µm (128²): the
    diffuse interface, linear in w. Tested within 6 %."""
    radius, tension = 6.0, 0.1
    numerics = Numerics(dt=0.01, equilibrium_tolerance=2e-4, cg_tolerance=1e-3)
    model = _model([CorticalTension(tension)], friction=0.04, numerics=numerics)
    stepper = Stepper(model, numerics)
    state = stepper.initial_state(shapes.disk(GRID, radius, 0.8), shapes.disk(GRID, 2.0, 0.8))
    state, history = integrate(stepper, state, 10.0, until_equilibrium=True, progress=False)
    assert history.converged
    r, z = GRID.coordinates
    s = np.hypot(r, z)
    inside = (s > 1.0) & (s < radius - 2 * 0.8)
    expected = -(2 * tension / radius) * (1 - 2 * NU) / 1.0
    slopes = [np.sum(state.displacement[c][inside] * coordinate[inside])
              / np.sum(coordinate[inside] ** 2) for c, coordinate in ((0, r), (1, z))]
    assert slopes[0] == pytest.approx(slopes[1], rel=2e-3)   # isotropic
    assert slopes[0] == pytest.approx(expected, rel=0.06)


def test_cell_at_rest_stays_at_rest():
    numerics = Numerics(dt=0.01)
    model = _model(numerics=numerics)
    stepper = Stepper(model, numerics)
    state = stepper.initial_state(shapes.disk(GRID, 6.0, 0.8), shapes.disk(GRID, 3.0, 0.8))
    end, _ = integrate(stepper, state, 0.2, progress=False)
    assert np.abs(end.displacement).max() < 1e-12
    assert np.abs(end.rho - state.rho).max() < 1e-3


def test_outputs_hold_the_half_plane_and_bad_choices_are_refused():
    model = _model()
    stepper = Stepper(model, Numerics())
    state = stepper.initial_state(shapes.disk(GRID, 6.0, 0.8), shapes.disk(GRID, 3.0, 0.8))
    ds = io.field_dataset(state, model)
    assert ds.rho.dims == ("z", "r") and ds.sizes["r"] == 32 and float(ds.r.min()) > 0
    assert set(ds.data_vars) >= {"u_r", "u_z", "stress_trace"}
    with pytest.raises(ValueError, match="semi-implicit.*axial symmetry"):
        Stepper(model, Numerics(scheme="semi-implicit"))
    with pytest.raises(ValueError, match="poisson_ratio = 0.5 .*axisymmetric"):
        Model(GRID, Cell(), Axisymmetric(), [], Numerics())
