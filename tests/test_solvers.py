"""Mechanics solvers (spectralcell.solvers): the SolveResult of each on a
small problem (r = (m + A)u for a known u) — converged flag, residual norm
equal to the true residual, FFTs equal to the engine's count."""

import numpy as np
import pytest

from spectralcell import shapes
from spectralcell.geometry import Axisymmetric, PlaneStrain
from spectralcell.grid import Grid
from spectralcell.model import Model
from spectralcell.params import Cell, Material, Numerics
from spectralcell.solvers import SOLVERS, ConstantReference, PreconditionedCG, add_solver

GRID = Grid.square(48, 24.0)


def _problem(geometry, mass=10.0):
    """Model, mechanics of a cell with a nucleus, u = ∇Φ and r = (m + A)u."""
    cell = Cell(cytoplasm=Material(1.0, 0.3), nucleus=Material(4.0, 0.3), active_stress=0.0,
                friction=0.004, interface_width=1.0)
    model = Model(GRID, cell, geometry, [], Numerics(discretisation="fourier"))
    rho, psi = shapes.disk(GRID, 7.0, 1.0), shapes.disk(GRID, 3.0, 1.0)
    mechanics = model.mechanics(model.fields(rho, psi))
    x, y = GRID.coordinates
    phi = np.exp(-(x * x + y * y) / 2.5 ** 2)
    u = np.stack([-2 * x / 2.5 ** 2 * phi, -2 * y / 2.5 ** 2 * phi])
    rhs = model.apply_operator(u, model.fft.forward(u), mechanics, mass)
    return model, mechanics, u, rhs, mass


def _true_residual(model, mechanics, rhs, mass, increment):
    applied = model.apply_operator(increment, model.fft.forward(increment), mechanics, mass)
    return float(np.sqrt(np.sum((rhs - applied) ** 2)))


def _counted_solve(solver, model, *args, **kwargs):
    before = model.fft.counts()
    result = solver.solve(model, *args, **kwargs)
    after = model.fft.counts()
    return result, after[0] - before[0] + after[1] - before[1]


@pytest.mark.parametrize("geometry", [PlaneStrain(), Axisymmetric()], ids=lambda g: g.name)
def test_krylov_solve_reports_its_result(geometry):
    """CG (plane) or BiCGSTAB (axial symmetry, no symmetric operator)."""
    model, mechanics, u, rhs, mass = _problem(geometry)
    numerics = Numerics(cg_tolerance=1e-8, cg_max_iterations=800, discretisation="fourier")
    result, counted = _counted_solve(PreconditionedCG(), model, mechanics, rhs, mass, numerics)
    norm0 = np.sqrt(np.sum(rhs * rhs))
    assert result.converged and not result.stagnated
    assert result.residual_norm <= 1e-8 * norm0
    true = _true_residual(model, mechanics, rhs, mass, result.increment)
    assert abs(result.residual_norm - true) <= 1e-3 * true + 1e-12 * norm0
    assert result.ffts == counted > 0
    assert result.total_hat is None
    np.testing.assert_allclose(result.increment, u, atol=1e-5 * np.abs(u).max())


@pytest.mark.parametrize("geometry", [PlaneStrain(), Axisymmetric()], ids=lambda g: g.name)
def test_krylov_solve_stopped_early_is_not_converged(geometry):
    model, mechanics, _, rhs, mass = _problem(geometry, mass=0.04)
    numerics = Numerics(cg_tolerance=1e-12, cg_max_iterations=4, discretisation="fourier")
    solver = PreconditionedCG()
    result, counted = _counted_solve(solver, model, mechanics, rhs, mass, numerics)
    assert not result.converged and result.iterations == 4
    true = _true_residual(model, mechanics, rhs, mass, result.increment)
    assert abs(result.residual_norm - true) <= 1e-6 * true
    assert result.ffts == counted
    assert solver.stagnations == 0


def test_a_zero_right_hand_side_is_solved_without_work():
    model, mechanics, _, rhs, mass = _problem(PlaneStrain())
    result, counted = _counted_solve(PreconditionedCG(), model, mechanics, np.zeros_like(rhs),
                                     mass, Numerics(discretisation="fourier"))
    assert result.converged and result.iterations == 0 and result.residual_norm == 0.0
    assert result.ffts == counted == 0
    assert not result.increment.any()


def test_constant_reference_solve():
    """One forward and one inverse transform of the two components; with
    ``base_hat`` the transform of u + δ comes with it."""
    model, mechanics, _, rhs, mass = _problem(PlaneStrain())
    solver = ConstantReference()
    result, counted = _counted_solve(solver, model, mechanics, rhs, mass, Numerics(discretisation="fourier"))
    assert result.converged and result.iterations == 0 and result.total_hat is None
    assert result.ffts == counted == 4
    base = np.zeros_like(rhs)
    with_base = solver.solve(model, mechanics, rhs, mass, Numerics(discretisation="fourier"),
                             base_hat=model.fft.forward(base))
    np.testing.assert_array_equal(with_base.increment, result.increment)
    expected = model.fft.forward(result.increment)
    np.testing.assert_allclose(with_base.total_hat, expected, atol=1e-9 * np.abs(expected).max())
    # it solves its reference system: the preconditioner inverse of rhs
    lam_ref, mu_ref, k_ref = model.reference_moduli(mechanics)
    inverse = model.reference_inverse(model.fft.forward(rhs), mass, lam_ref, mu_ref, k_ref)
    np.testing.assert_allclose(result.increment, model.fft.inverse(inverse),
                               atol=1e-12 * np.abs(result.increment).max())


def test_registry_adds_a_solver_in_one_class():
    assert SOLVERS["semi-implicit"] is ConstantReference
    assert SOLVERS["implicit-pcg"] is PreconditionedCG
    assert not ConstantReference.iterative and PreconditionedCG.iterative
    try:
        @add_solver
        class Another(ConstantReference):
            name = "test-another"

        assert SOLVERS["test-another"] is Another
        with pytest.raises(ValueError, match="taken"):
            add_solver(Another)
    finally:
        SOLVERS.pop("test-another", None)


def test_every_dataset_counts_the_stagnated_inner_solves(monkeypatch):
    """``inner_solve_stagnations`` (issue 18): the stagnated solves of the
    run's steps, summed; here every third solve is made to report one."""
    import dataclasses

    import spectralcell as sc
    from spectralcell import solvers

    original = solvers.PreconditionedCG._solve
    calls = {"n": 0, "stagnated": 0}

    def flaky(self, *args):
        result = original(self, *args)
        calls["n"] += 1
        if calls["n"] % 3 == 0:
            calls["stagnated"] += 1
            return dataclasses.replace(result, stagnated=True)
        return result

    monkeypatch.setattr(solvers.PreconditionedCG, "_solve", flaky)
    ds = sc.setups.adhered_disk(grid=48, t_end=0.05, fft_backend="scipy",
                                equilibrium_method="march").execute(
        progress=False)
    assert calls["stagnated"] > 0
    assert int(ds.inner_solve_stagnations) == calls["stagnated"]
    assert ds.inner_solve_stagnations.attrs["units"] == "1"
