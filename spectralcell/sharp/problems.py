"""The sharp-interface problems of set-ups 4 and 7 of docs/model.md, and
Lamé's pressurised thick sphere and cylinder (the solver's analytic check).

Every body is a disk sector meshed by :mod:`spectralcell.sharp.mesh` (a
point at radius s and polar angle θ from the second axis is (s sin θ,
s cos θ)); the displacement solves :mod:`spectralcell.sharp.fem`.
docs/sharp-reference.md describes each problem and its choices.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from .fem import _component_dofs, assemble, l2_error, lame, region_moduli, solve_fixed
from .mesh import sector_mesh


def _sizes(points, radius, fine, grade, coarse):
    """A size function (µm): ``fine`` at the given (2, n) points, growing
    by ``grade`` per µm of distance, at most ``coarse``."""
    tree = cKDTree(np.asarray(points).T)

    def target(x):
        distance, _ = tree.query(np.asarray(x).T)
        return np.minimum(coarse, fine + grade * distance)

    return target


def _arc(radius, lo, hi, count=400):
    theta = np.linspace(lo, hi, count)
    return np.vstack([radius * np.sin(theta), radius * np.cos(theta)])


def _polar(points):
    """(s, θ) of (2, n) points."""
    return np.linalg.norm(points, axis=0), np.arctan2(points[0], points[1])


def _outer_facets(mesh, radius):
    """Boundary facets on the outer circle and their midpoints' polar angle."""
    facets = mesh.boundary_facets()
    ends = mesh.p[:, mesh.facets[:, facets]]
    on = np.all(np.abs(np.linalg.norm(ends, axis=0) - radius) < 1e-6 * radius, axis=0)
    _, theta = _polar(ends.mean(axis=1))
    return facets[on], theta[on]


def _side_dofs(body, mesh, angle, component):
    """DOFs of ``component`` at the nodes of the straight side at polar
    angle ``angle`` (0 or π: the axis x = 0; π/2: the plane y = 0)."""
    x = mesh.doflocs
    scale = float(np.max(np.abs(x)))
    if abs(math.sin(angle)) < 1e-12:
        nodes = np.nonzero(np.abs(x[0]) < 1e-9 * scale)[0]
        nodes = nodes[np.sign(x[1, nodes]) * math.cos(angle) >= 0]
    else:
        nodes = np.nonzero(np.abs(x[1]) < 1e-9 * scale)[0]
    return _component_dofs(body.basis, nodes, component)


# -- Lamé ---------------------------------------------------------------------------


def _radial_stress_row(geometry, lam, mu, s):
    """Coefficients of (A, B) in σ_ss(s) for u = A s + B/s^k."""
    if geometry == "axisymmetric":
        return np.array([3 * lam + 2 * mu, -4 * mu / s ** 3])
    return np.array([2 * (lam + mu), -2 * mu / s ** 2])


def lame_displacement(geometry, inner, layers, inner_pressure=0.0, outer_pressure=0.0):
    """The radial displacement u(s) (µm) of a layered thick sphere (axial
    symmetry) or cylinder (plane strain) under internal and external
    pressures (kPa).

    Each layer i, from ``inner`` (µm; 0 for a solid body) outwards, is
    ``(outer_radius, modulus, poisson_ratio)`` (µm, kPa, 1) and carries u =
    A_i s + B_i/s^k, k = 2 (sphere) or 1 (cylinder), with σ_ss = (3λ + 2μ)A −
    4μB/s³ or 2(λ + μ)A − 2μB/s² (Lamé; Timoshenko & Goodier, Theory of
    Elasticity, 1970, §33 and §141). u and σ_ss are continuous between the
    layers, σ_ss = −p at the loaded surfaces, B_0 = 0 in a solid body.
    """
    k = 2 if geometry == "axisymmetric" else 1
    n = len(layers)
    matrix, rhs, row = np.zeros((2 * n, 2 * n)), np.zeros(2 * n), 0
    moduli = [lame(e, nu) for _, e, nu in layers]
    if inner > 0:
        matrix[row, :2] = _radial_stress_row(geometry, *moduli[0], inner)
        rhs[row] = -inner_pressure
    else:
        matrix[row, 1] = 1.0
    row += 1
    for i in range(n - 1):
        s = layers[i][0]
        matrix[row, 2 * i:2 * i + 4] = [s, s ** -k, -s, -s ** -k]
        matrix[row + 1, 2 * i:2 * i + 2] = _radial_stress_row(geometry, *moduli[i], s)
        matrix[row + 1, 2 * i + 2:2 * i + 4] = -_radial_stress_row(geometry, *moduli[i + 1], s)
        row += 2
    matrix[row, -2:] = _radial_stress_row(geometry, *moduli[-1], layers[-1][0])
    rhs[row] = -outer_pressure
    coefficients = np.linalg.solve(matrix, rhs).reshape(n, 2)
    bounds = np.array([layer[0] for layer in layers])

    def displacement(s):
        s = np.asarray(s, dtype=float)
        index = np.minimum(np.searchsorted(bounds, s), n - 1)
        a, b = coefficients[index, 0], coefficients[index, 1]
        return a * s + b / s ** k

    return displacement


def _circle_facets(mesh, radius):
    facets = mesh.boundary_facets()
    ends = np.linalg.norm(mesh.p[:, mesh.facets[:, facets]], axis=0)
    return facets[np.all(np.abs(ends - radius) < 1e-6 * radius, axis=0)]


def lame_error(geometry, refinements, inner=5.0, outer=10.0, inner_pressure=0.1,
               outer_pressure=0.0, modulus=1.0, poisson_ratio=0.48, inclusion=None,
               size=2.5):
    """Relative L² error of the P2 solution of Lamé's pressurised thick
    sphere or cylinder (a quarter: symmetry on both straight sides) after
    ``refinements`` uniform refinements of a mesh of edge ``size`` (µm).

    ``inclusion`` = (R_N, E_N, ν_N) adds a concentric layer of other
    moduli inside R_N (with ``inner`` = 0: a nucleated solid body), the
    ring R_N a chain of mesh edges.

    Returns
    -------
    (float, float, int)
        ‖u_h − u‖/‖u‖, the largest element edge (µm), the number of DOFs.
    """
    layers = [(outer, modulus, poisson_ratio)]
    if inclusion is not None:
        layers.insert(0, tuple(inclusion))
    rings = () if inclusion is None else (inclusion[0],)
    mesh = sector_mesh(outer, size, inner=inner, rings=rings, refinements=refinements).mesh
    body = assemble(mesh, geometry, region_moduli(modulus, poisson_ratio, inclusion))
    load = body.pressure_load(_circle_facets(mesh, outer), -outer_pressure)
    if inner > 0:
        load = load + body.pressure_load(_circle_facets(mesh, inner), -inner_pressure)
    fixed = np.concatenate([_side_dofs(body, mesh, 0.0, 0),
                            _side_dofs(body, mesh, 0.5 * np.pi, 1)])
    u = solve_fixed(body, fixed, load)
    radial = lame_displacement(geometry, inner, layers, inner_pressure, outer_pressure)

    def exact(x):
        r = np.maximum(np.linalg.norm(x, axis=0), 1e-300)
        return x * (radial(r) / r)

    error = l2_error(body, u, exact)
    norm = l2_error(body, np.zeros_like(u), exact)
    corners = mesh.p[:, mesh.t]
    longest = max(float(np.max(np.linalg.norm(corners[:, i] - corners[:, (i + 1) % 3],
                                              axis=0))) for i in range(3))
    return error / norm, longest, int(body.basis.N)
