"""The rotated discretisation (spectralcell.staggered), its Green–Jacobi
solve and the static steps (spectralcell.statics), against theory: the
stencil's Fourier symbol, second-order accuracy on a manufactured solution,
the symmetry and energy of the operator, its exact diagonal, and the
equilibrium of the adhered disk reached by static steps agreeing with the
time-marched one."""

import dataclasses

import numpy as np
import pytest

import spectralcell as sc
from spectralcell import staggered
from spectralcell.grid import Grid


def _random_fields(n, seed=0):
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((2, n, n))
    mu = 0.5 + rng.random((n, n))
    lam = 0.5 + rng.random((n, n))
    return u, mu, lam


def _divergence(u, mu, lam, grid, active=None):
    out = np.empty_like(u)
    active = np.zeros_like(mu) if active is None else active
    staggered.stress_divergence(u, mu, lam, active, True, grid.dx, grid.dy, out)
    return out


def test_constant_moduli_divergence_is_the_fourier_symbol():
    """For constant moduli the stencil is −Dᴴ C D with the multipliers of
    the corner differences: the real-space pass and the symbol agree."""
    grid = Grid((32, 48), (8.0, 10.0))
    rng = np.random.default_rng(1)
    u = rng.standard_normal((2,) + grid.shape)
    lam, mu = 1.7, 0.6
    divergence = _divergence(u, np.full(grid.shape, mu), np.full(grid.shape, lam), grid)
    a_xx, a_yy, a_xy = staggered.reference_symbol(grid, lam, mu)
    u_hat = np.fft.rfft2(u)
    expected = -np.stack([np.fft.irfft2(a_xx * u_hat[0] + a_xy * u_hat[1], s=grid.shape),
                          np.fft.irfft2(np.conj(a_xy) * u_hat[0] + a_yy * u_hat[1],
                                        s=grid.shape)])
    assert np.max(np.abs(divergence - expected)) < 1e-10 * np.max(np.abs(expected))


def test_operator_is_symmetric_and_its_energy_is_the_corner_sum():
    grid = Grid((24, 24), (6.0, 6.0))
    u, mu, lam = _random_fields(24)
    v = np.random.default_rng(2).standard_normal(u.shape)
    zeros = np.zeros_like(mu)
    au, av = np.empty_like(u), np.empty_like(u)
    energy = staggered.stress_divergence(u, mu, lam, zeros, False, grid.dx, grid.dy, au)
    staggered.stress_divergence(v, mu, lam, zeros, False, grid.dx, grid.dy, av)
    assert abs(np.sum(v * au) - np.sum(u * av)) < 1e-10 * abs(np.sum(u * au))
    # −u·∇·σ(u) summed over the points is Σ_c ε:C:ε (twice the energy per cell area)
    assert np.sum(-u * au) == pytest.approx(energy, rel=1e-12)
    assert energy > 0


def test_diagonal_is_exact():
    """diagonal() against the operator applied to unit vectors."""
    n = 12
    grid = Grid((n, n), (3.0, 4.0))
    _, mu, lam = _random_fields(n, seed=3)
    stiffness = np.random.default_rng(4).random((n, n))
    diag = np.empty((2, n, n))
    staggered.diagonal(mu, lam, stiffness, 0.3, grid.dx, grid.dy, diag)
    zeros = np.zeros_like(mu)
    for component, j, i in ((0, 0, 0), (1, 5, 11), (0, 11, 7), (1, 3, 3)):
        e = np.zeros((2, n, n))
        e[component, j, i] = 1.0
        ae = np.empty_like(e)
        staggered.stress_divergence(e, mu, lam, zeros, False, grid.dx, grid.dy, ae)
        exact = 0.3 + stiffness[j, i] - ae[component, j, i]
        assert diag[component, j, i] == pytest.approx(exact, rel=1e-12)


def test_manufactured_solution_converges_at_second_order():
    """∇·σ of a smooth u with smooth moduli: error of the grid-point force
    O(h²) (corner moduli from the 4-point average)."""
    length = 2 * np.pi
    errors = []
    for n in (32, 64, 128):
        grid = Grid((n, n), (length, length))
        x, y = grid.coordinates
        x, y = x + length / 2, y + length / 2  # any origin: all fields periodic
        u = np.stack([np.sin(x) * np.cos(2 * y), np.cos(x + y)])
        xc, yc = x + grid.dx / 2, y + grid.dy / 2
        mu_c, lam_c = 1.0 + 0.5 * np.sin(xc + yc), 2.0 + np.cos(xc)
        # exact ∇·σ at the points (symbolic derivatives)
        uxx, uxy = np.cos(x) * np.cos(2 * y), -2 * np.sin(x) * np.sin(2 * y)
        uyx = uyy = -np.sin(x + y)
        exx, eyy, exy = uxx, uyy, 0.5 * (uxy + uyx)
        mu, lam = 1.0 + 0.5 * np.sin(x + y), 2.0 + np.cos(x)
        mux = muy = 0.5 * np.cos(x + y)
        lamx, lamy = -np.sin(x), 0.0
        tr = exx + eyy
        # derivatives of the strains
        exx_x, exx_y = -np.sin(x) * np.cos(2 * y), -2 * np.cos(x) * np.sin(2 * y)
        eyy_x = eyy_y = -np.cos(x + y)
        uxy_x, uxy_y = -2 * np.cos(x) * np.sin(2 * y), -4 * np.sin(x) * np.cos(2 * y)
        uyx_x = uyx_y = -np.cos(x + y)
        exy_x, exy_y = 0.5 * (uxy_x + uyx_x), 0.5 * (uxy_y + uyx_y)
        fx = (2 * mux * exx + 2 * mu * exx_x + lamx * tr + lam * (exx_x + eyy_x)
              + 2 * muy * exy + 2 * mu * exy_y)
        fy = (2 * mux * exy + 2 * mu * exy_x + 2 * muy * eyy + 2 * mu * eyy_y
              + lamy * tr + lam * (exx_y + eyy_y))
        out = _divergence(np.ascontiguousarray(u), mu_c, lam_c, grid)
        errors.append(max(np.max(np.abs(out[0] - fx)), np.max(np.abs(out[1] - fy))))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.9), (errors, orders)


def _disk(grid, discretisation, method, tolerance=1e-4):
    run = sc.setups.adhered_disk(grid=grid, discretisation=discretisation,
                                 equilibrium_method=method, equilibrium_tolerance=tolerance,
                                 fft_backend="scipy")
    return run, run.execute(progress=False)


def test_green_jacobi_solve_is_robust_outside_the_cell():
    """The frozen static problem of the adhered disk (no mass): Green–Jacobi
    CG on the rotated stencil reaches 10⁻⁶ in far fewer iterations than the
    Fourier CG with its constant reference, and its solution balances the
    forces."""
    iterations = {}
    for discretisation in ("fourier", "rotated"):
        run = sc.setups.adhered_disk(grid=96, discretisation=discretisation,
                                     fft_backend="scipy")
        model, state = run.model, run.state
        numerics = dataclasses.replace(run.stepper.numerics, cg_tolerance=1e-6,
                                       cg_max_iterations=5000)
        fields = model.fields(state.rho, state.psi)
        mechanics = model.mechanics(fields)
        u = state.displacement
        r0, _, _ = model.force_residual(u, model.fft.forward(u), fields, mechanics)
        result = run.stepper.solver.solve(model, mechanics, r0, 0.0, numerics)
        assert result.converged
        u1 = u + result.increment
        r1, _, _ = model.force_residual(u1, model.fft.forward(u1), fields, mechanics)
        assert np.linalg.norm(r1) <= 1.01e-6 * np.linalg.norm(r0)
        iterations[discretisation] = result.iterations
    assert iterations["rotated"] < 100 < 3 * iterations["rotated"] < iterations["fourier"]


def test_static_steps_reach_the_marched_equilibrium():
    """Item 2 of issue 18: the equilibrium of static steps equals the
    time-marched one (edge displacement within 0.1 %; 0.03 % measured at
    200², w = 0.5 µm), in a few steps."""
    _, marched = _disk(200, "rotated", "march")
    _, static = _disk(200, "rotated", "static")
    assert bool(marched.converged) and bool(static.converged)
    edge_marched = float(marched.edge_displacement_simulated)
    edge_static = float(static.edge_displacement_simulated)
    assert edge_static == pytest.approx(edge_marched, rel=1e-3)
    assert int(static.steps) <= 10 < int(marched.steps)


@pytest.mark.parametrize("grid, tolerance, agreement", [
    (128, 1e-3, 5e-3),  # measured 0.35 % (w widened to 0.98 µm)
    pytest.param(256, 1e-4, 1.5e-3, marks=pytest.mark.slow),  # measured 0.10 %
])
def test_rotated_and_fourier_converge_to_the_same_equilibrium(grid, tolerance, agreement):
    """Two discretisations of one problem: their edge displacements come
    closer as the grid is refined."""
    _, fourier = _disk(grid, "fourier", "march", tolerance)
    _, rotated = _disk(grid, "rotated", "march", tolerance)
    assert float(rotated.edge_displacement_simulated) == pytest.approx(
        float(fourier.edge_displacement_simulated), rel=agreement)


def test_static_needs_an_inner_solve():
    with pytest.raises(ValueError, match="equilibrium_method = 'static'"):
        sc.setups.adhered_disk(grid=64, scheme="semi-implicit",
                               equilibrium_method="static").execute(progress=False)


def test_interrupted_static_run_resumes_exactly(tmp_path, monkeypatch):
    """Ctrl-C during the static steps, then resume: the same numbers as
    the uninterrupted run (the static steps depend on the state only)."""
    from spectralcell import integration
    from spectralcell.streaming import Schedule

    settings = dict(grid=96, discretisation="rotated", equilibrium_method="static",
                    equilibrium_tolerance=1e-4, fft_backend="scipy")
    schedules = dict(checkpoints=Schedule(steps=1), snapshots=Schedule(steps=2))
    reference = sc.setups.adhered_disk(**settings).execute(progress=False,
                                                           out=tmp_path / "ref.nc", **schedules)
    original, calls = integration.static_step, {"n": 0}

    def interrupted(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt
        return original(*args, **kwargs)

    monkeypatch.setattr(integration, "static_step", interrupted)
    out = tmp_path / "interrupted.nc"
    with pytest.raises(KeyboardInterrupt):
        sc.setups.adhered_disk(**settings).execute(progress=False, out=out, **schedules)
    monkeypatch.setattr(integration, "static_step", original)
    resumed = sc.setups.resume(out, progress=False)
    assert int(reference.steps) > 4
    for name in reference.variables:
        if name != "wall_time":
            assert np.array_equal(reference[name].values, resumed[name].values,
                                  equal_nan=True), name


@pytest.mark.parametrize("name, settings", [
    ("adhesion-pattern", {}),  # free arcs: another equilibrium (invagination 4-10 % off)
    ("plate-compression", {"geometry": "plane-strain"}),  # a contact: no convergence
])
def test_static_steps_are_refused_where_they_reach_another_equilibrium(name, settings):
    with pytest.raises(ValueError, match="equilibrium_method = 'static' is not available"):
        sc.setups.get(name)(grid=160, discretisation="rotated", equilibrium_method="static",
                            **settings)
