"""Static race on the periodic inclusion problem: one line of JSON.

    python benchmarks/static_solve.py --grid 512 --contrast 10 --tolerance 1e-8
        [--solver rotated-green-jacobi | fourier-cg | fourier-cg-jacobi]

Plane strain, a periodic square cell of side L = 1 with a circular
inclusion of radius L/4 whose Young's modulus is ``contrast`` times the
matrix's (E = 1, ν = 0.3 in both), loaded by a uniform macroscopic strain
E = (ε_xx, ε_yy, ε_xy) = (1, 0, 0): the periodic fluctuation u solves
−∇·(C:ε(u)) = ∇·(C:E). The moduli are the pixel (point or corner)
indicator of the inclusion: a sharp interface, the classic FFT
micromechanics benchmark (Moulinec & Suquet 1998; Willot 2015; Ladecký et
al. 2025). A vanishing mass term (10⁻¹⁰ of the matrix's μ/Δx²) fixes the
mean of u, which the periodic problem leaves free.

Solvers (``spectralcell.solvers.PreconditionedCG`` on a model of the grid):

``fourier-cg``
    spectral derivatives, CG preconditioned with the constant-reference
    Fourier inverse (the plain Fourier-preconditioned CG);
``fourier-cg-jacobi``
    the same plus the additive inverse diagonal (the library's
    ``implicit-pcg`` with ``discretisation = "fourier"``);
``rotated-green-jacobi``
    the rotated discretisation with the Green–Jacobi preconditioner
    (``discretisation = "rotated"``, the library's choice for phase fields);
``rotated-reference``
    the rotated discretisation preconditioned with its own constant
    reference (``PreconditionedCG.preconditioner = "reference"``).

Fields: ``iterations``, ``ffts_counted`` (the engine's count),
``fft_equivalents`` (wall time of the solve ÷ one real FFT of the grid,
timed in this process on a pool of fields larger than the caches),
``relative_residual`` (‖r‖/‖r₀‖ at the end), ``effective_modulus`` (the
homogenised C₁₁₁₁, from the mean stress: the answer, to compare the
discretisations).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from spectralcell import geometry, params, staggered, units  # noqa: E402
from spectralcell.grid import Grid  # noqa: E402
from spectralcell.model import Mechanics, Model  # noqa: E402
from spectralcell.solvers import PreconditionedCG  # noqa: E402

SOLVERS = ("rotated-green-jacobi", "rotated-reference", "fourier-cg", "fourier-cg-jacobi")


def moduli(grid, contrast, offset):
    """(λ, μ) fields of the inclusion problem at the points shifted by
    ``offset`` grid spacings (½: the corners)."""
    x, y = grid.coordinates
    x, y = x + offset * grid.dx, y + offset * grid.dy
    inside = (x * x + y * y) < (0.25 * grid.lengths[0]) ** 2
    lam_m, mu_m = units.lame_coefficients(1.0, 0.3, "plane-strain")
    lam_i, mu_i = units.lame_coefficients(contrast, 0.3, "plane-strain")
    return np.where(inside, lam_i, lam_m), np.where(inside, mu_i, mu_m)


def load(grid, lam, mu, rotated):
    """∇·(C:E) for E = (1, 0, 0) with the discretisation's divergence
    (−Dᴴ at the corners, or spectral)."""
    sxx, syy = lam + 2 * mu, lam
    sxx_hat, syy_hat = np.fft.rfft2(sxx), np.fft.rfft2(syy)
    if rotated:
        dx, dy = staggered.multipliers(grid)
        fx, fy = -np.conj(dx) * sxx_hat, -np.conj(dy) * syy_hat
    else:
        fx = 1j * grid.kx_derivative_line[np.newaxis, :] * sxx_hat
        fy = 1j * grid.ky_derivative_line[:, np.newaxis] * syy_hat
    return np.stack([np.fft.irfft2(fx, s=grid.shape), np.fft.irfft2(fy, s=grid.shape)])


def fft_seconds(model, samples=15):
    """One real FFT of the grid (median, fields cycled from a pool)."""
    rng = np.random.default_rng(0)
    n = model.grid.shape[0] * model.grid.shape[1]
    pool = [rng.standard_normal(model.grid.shape) for _ in range(max(4, (64 << 20) // (8 * n)))]
    model.fft.forward(pool[0])
    times = []
    for k in range(samples):
        start = time.perf_counter()
        for field in pool[:8]:
            model.fft.forward(field)
        times.append((time.perf_counter() - start) / 8)
        pool.append(pool.pop(0))
    return float(np.median(times))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", type=int, default=512)
    parser.add_argument("--contrast", type=float, default=10.0)
    parser.add_argument("--tolerance", type=float, default=1e-8)
    parser.add_argument("--solver", choices=SOLVERS, default="rotated-green-jacobi")
    parser.add_argument("--max-iterations", type=int, default=20000)
    args = parser.parse_args(argv)

    rotated = args.solver.startswith("rotated")
    grid = Grid((args.grid, args.grid), (1.0, 1.0))
    cell = params.Cell(cytoplasm=params.Material(1.0, 0.3),
                       nucleus=params.Material(args.contrast, 0.3), active_stress=0.0)
    numerics = params.Numerics(discretisation="rotated" if rotated else "fourier",
                               cg_tolerance=args.tolerance,
                               cg_max_iterations=args.max_iterations)
    model = Model(grid, cell, geometry.PlaneStrain(), numerics=numerics)
    lam, mu = moduli(grid, args.contrast, 0.5 if rotated else 0.0)
    zeros = np.zeros(grid.shape)
    corner = staggered.CornerMechanics(mu, lam, zeros) if rotated else None
    mechanics = Mechanics(mu, lam, zeros, zeros, None, corner)
    rhs = load(grid, lam, mu, rotated)
    mass = 1e-10 * units.lame_coefficients(1.0, 0.3, "plane-strain")[1] / grid.dx ** 2
    solver = PreconditionedCG()
    solver.additive = args.solver == "fourier-cg-jacobi"
    if args.solver == "rotated-reference":
        solver.preconditioner = "reference"
    import dataclasses
    solver.solve(model, mechanics, rhs, mass,  # compiles the kernels, plans the FFTs
                 dataclasses.replace(numerics, cg_max_iterations=2))
    unit = fft_seconds(model)
    start = time.perf_counter()
    result = solver.solve(model, mechanics, rhs, mass, numerics)
    wall = time.perf_counter() - start
    unit = 0.5 * (unit + fft_seconds(model))
    residual = float(np.linalg.norm(rhs - model.apply_operator(
        result.increment, model.fft.forward(result.increment), mechanics, mass)))
    # the mean stress C:(E + ε(u)) in x: the homogenised C₁₁₁₁
    u_hat = np.fft.rfft2(result.increment)
    if rotated:
        dx, dy = staggered.multipliers(grid)
    else:
        dx = 1j * grid.kx_derivative_line[np.newaxis, :]
        dy = 1j * grid.ky_derivative_line[:, np.newaxis]
    exx = 1.0 + np.fft.irfft2(dx * u_hat[0], s=grid.shape)
    eyy = np.fft.irfft2(dy * u_hat[1], s=grid.shape)
    effective = float(np.mean((lam + 2 * mu) * exx + lam * eyy))
    print(json.dumps({
        "benchmark": "static_solve", "grid": args.grid, "contrast": args.contrast,
        "tolerance": args.tolerance, "solver": args.solver, "iterations": result.iterations,
        "converged": bool(result.converged), "ffts_counted": result.ffts,
        "fft_ms": 1e3 * unit, "seconds": wall, "fft_equivalents": wall / unit,
        "relative_residual": residual / float(np.linalg.norm(rhs)),
        "effective_modulus": effective}))


if __name__ == "__main__":
    main()
