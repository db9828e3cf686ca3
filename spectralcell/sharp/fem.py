"""Small-strain linear elasticity with P2 triangles and a frictionless
unilateral contact, in plane strain and in axial symmetry.

Weak form (docs/sharp-reference.md): find u with

    ∫ σ(u) : ε(v) dV = ∫_Γ t · v dA + Σ_c λ_c v_c   for all v,

σ = 2μ ε + λ tr(ε) 1. In plane strain dV = dx dy (per unit length, forces in
nN/µm); in axial symmetry (r, z) the strain has the hoop part ε_θθ = u_r/r
and dV = 2π r dr dz, so assembled forces are totals (nN). The P2 vector
space and the isoparametric quadrature are scikit-fem's (Gustafsson &
McBain, J. Open Source Softw. 5, 2369, 2020).

Contact: each candidate constraint c bounds one displacement component of
one surface node by its initial gap, u_c ≤ g_c (the wall's normal is a
coordinate direction: plates, the pipette's face and inner wall), with a
reaction λ_c ≥ 0 pushing the body back, λ_c (g_c − u_c) = 0. The gap is the
small-displacement (linearised) one: measured along the fixed wall normal
from the reference position. With the flexibility C = Bᵀ K⁻¹ B of the
candidate components (K the stiffness with the fixed supports), the
conditions are the linear complementarity problem

    g₀ − u₀ + C λ ≥ 0,   λ ≥ 0,   λ · (g₀ − u₀ + C λ) = 0,

u₀ the displacement without contact; C is symmetric positive definite, so
the problem is the strictly convex quadratic programme
min ½ λᵀCλ + (g₀ − u₀)ᵀλ over λ ≥ 0, solved exactly (an active set,
Lawson–Hanson non-negative least squares on the Cholesky factor).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse.linalg
from scipy.optimize import nnls
from skfem import (Basis, BilinearForm, ElementTriP2, ElementVector, FacetBasis,
                   Functional, LinearForm)
from skfem.helpers import ddot, dot, sym_grad, trace

GEOMETRIES = ("plane-strain", "axisymmetric")


def lame(modulus, poisson_ratio):
    """(λ, μ) of Young's modulus E (kPa) and Poisson's ratio ν < ½ (plane
    strain and axial symmetry: the three-dimensional coefficients)."""
    if not 0.0 <= poisson_ratio < 0.5:
        raise ValueError(f"poisson_ratio = {poisson_ratio} must lie in [0, 0.5)")
    lam = modulus * poisson_ratio / ((1 + poisson_ratio) * (1 - 2 * poisson_ratio))
    return lam, modulus / (2 * (1 + poisson_ratio))


def _weight(geometry, x):
    return 2.0 * np.pi * x[0] if geometry == "axisymmetric" else 1.0 + 0.0 * x[0]


def _stiffness_form(geometry, moduli):
    """The bilinear form ∫σ(u):ε(v) dV; ``moduli(x)`` gives (λ, μ) at the
    quadrature points."""
    axisymmetric = geometry == "axisymmetric"

    @BilinearForm
    def form(u, v, w):
        lam, mu = moduli(w.x)
        eu, ev = sym_grad(u), sym_grad(v)
        tu, tv = trace(eu), trace(ev)
        energy = 2.0 * mu * ddot(eu, ev)
        if axisymmetric:
            hoop_u, hoop_v = u[0] / w.x[0], v[0] / w.x[0]
            energy = energy + 2.0 * mu * hoop_u * hoop_v
            tu, tv = tu + hoop_u, tv + hoop_v
        return (energy + lam * tu * tv) * _weight(geometry, w.x)

    return form


def region_moduli(modulus, poisson_ratio, inclusion=None):
    """(λ, μ)(x) of a homogeneous body, or of one with a concentric
    inclusion ``(radius, modulus, poisson_ratio)`` (µm, kPa, 1) inside
    |x| < radius (the mesh must have that ring: the quadrature points then
    lie on one side of it)."""
    outer = lame(modulus, poisson_ratio)
    inner = None if inclusion is None else lame(inclusion[1], inclusion[2])

    def moduli(x):
        if inner is None:
            return outer
        inside = np.linalg.norm(x, axis=0) < inclusion[0]
        return (np.where(inside, inner[0], outer[0]), np.where(inside, inner[1], outer[1]))

    return moduli


@dataclass
class Body:
    """An assembled elastic body.

    Attributes
    ----------
    basis : skfem.Basis
        The P2 vector basis on the curved mesh.
    stiffness : scipy.sparse matrix
        K: K u is the nodal force (nN/µm in plane strain, nN in axial
        symmetry) of a nodal displacement u (µm).
    geometry : str
        ``plane-strain`` or ``axisymmetric``.
    """

    basis: Basis
    stiffness: object
    geometry: str

    @property
    def locations(self):
        """(2, ndofs) positions of the degrees of freedom (µm)."""
        return self.basis.doflocs

    def component_dofs(self, nodes, component):
        """Global DOF numbers of one component (0: r or x, 1: z or y) at the
        given ``nodes`` (indices into the mesh's quadratic nodes)."""
        return _component_dofs(self.basis, nodes, component)

    def pressure_load(self, facets, traction_normal):
        """Nodal forces of a normal traction t = ``traction_normal`` · n (kPa;
        positive pulls outwards) on the boundary ``facets``."""
        fbasis = FacetBasis(self.basis.mesh, self.basis.elem, facets=facets)
        geometry = self.geometry

        @LinearForm
        def load(v, w):
            return traction_normal * dot(w.n, v) * _weight(geometry, w.x)

        return load.assemble(fbasis)


def _component_dofs(basis, nodes, component):
    """DOF of ``component`` at quadratic-mesh nodes (vertices first, then
    edge nodes, the ordering of MeshTri2.doflocs)."""
    nvert = basis.mesh.t.max() + 1
    nodes = np.asarray(nodes)
    out = np.empty(nodes.shape, dtype=np.int64)
    vertex = nodes < nvert
    out[vertex] = basis.nodal_dofs[component, nodes[vertex]]
    out[~vertex] = basis.facet_dofs[component, nodes[~vertex] - nvert]
    return out


def assemble(mesh, geometry, moduli):
    """Assemble the P2 stiffness of ``mesh`` (a ``MeshTri2``)."""
    if geometry not in GEOMETRIES:
        raise ValueError(f"geometry = {geometry!r} must be one of {GEOMETRIES}")
    basis = Basis(mesh, ElementVector(ElementTriP2()), intorder=4)
    return Body(basis, _stiffness_form(geometry, moduli).assemble(basis), geometry)


def boundary_nodes(mesh, facets):
    """The quadratic nodes (vertices and edge nodes) of boundary ``facets``."""
    nvert = mesh.t.max() + 1
    return np.unique(np.concatenate([mesh.facets[:, facets].ravel(), nvert + facets]))


@dataclass
class Contact:
    """The solution of one contact problem.

    Attributes
    ----------
    displacement : ndarray
        u at every DOF (µm).
    reaction : ndarray
        λ at every candidate constraint (nN/µm or nN): the wall's push.
    active : ndarray of bool
        Which candidates touch (λ > 0).
    """

    displacement: np.ndarray
    reaction: np.ndarray
    active: np.ndarray


class ContactSolver:
    """K u = f − B λ with fixed supports and unilateral bounds u_c ≤ g_c.

    Parameters
    ----------
    body : Body
    fixed : array of int
        DOFs held at zero (symmetry planes, the axis, a bonded patch).
    candidates : array of int
        DOFs with a unilateral bound (each pushed back by λ ≥ 0 when it
        reaches its gap; B is the identity on them).
    """

    def __init__(self, body, fixed, candidates):
        self.body = body
        n = body.stiffness.shape[0]
        self.free = np.setdiff1d(np.arange(n), fixed)
        self.candidates = np.asarray(candidates)
        if self.candidates.size == 0:
            raise ValueError("ContactSolver needs at least one contact candidate")
        position = np.full(n, -1)
        position[self.free] = np.arange(self.free.size)
        if np.any(position[self.candidates] < 0):
            raise ValueError("a contact candidate is also a fixed DOF")
        self._where = position[self.candidates]
        stiffness = body.stiffness.tocsr()[self.free][:, self.free].tocsc()
        self._lu = scipy.sparse.linalg.splu(stiffness)
        columns = np.zeros((self.free.size, self.candidates.size), order="F")
        columns[self._where, np.arange(self.candidates.size)] = 1.0
        self._influence = self._lu.solve(columns)          # K⁻¹B on the free DOFs
        flexibility = self._influence[self._where]
        self._cholesky = scipy.linalg.cholesky(0.5 * (flexibility + flexibility.T),
                                               lower=True)

    def solve(self, load, gap):
        """Displacement and reactions under nodal ``load`` (f) with the
        candidates' gaps ``gap`` (µm)."""
        n = self.body.stiffness.shape[0]
        u0 = self._lu.solve(load[self.free])
        q = np.asarray(gap, dtype=float) - u0[self._where]
        # min ½λᵀCλ + qᵀλ, C = LLᵀ: min ½|Lᵀλ + L⁻¹q|², λ ≥ 0
        rhs = -scipy.linalg.solve_triangular(self._cholesky, q, lower=True)
        reaction, _ = nnls(self._cholesky.T, rhs, maxiter=50 * q.size)
        u = np.zeros(n)
        u[self.free] = u0 - self._influence @ reaction
        return Contact(u, reaction, reaction > 0)


def solve_fixed(body, fixed, load):
    """u with K u = f on the free DOFs and u = 0 on ``fixed`` (no contact)."""
    n = body.stiffness.shape[0]
    free = np.setdiff1d(np.arange(n), fixed)
    u = np.zeros(n)
    stiffness = body.stiffness.tocsr()[free][:, free].tocsc()
    u[free] = scipy.sparse.linalg.splu(stiffness).solve(load[free])
    return u


def l2_error(body, displacement, exact):
    """‖u_h − u‖ over the body (µm·µm^(d/2)): ``exact(x)`` returns the (2, ...)
    exact displacement at the points x."""
    geometry = body.geometry

    @Functional
    def error(w):
        diff = w.u - exact(w.x)
        return dot(diff, diff) * _weight(geometry, w.x)

    return float(np.sqrt(error.assemble(body.basis, u=body.basis.interpolate(displacement))))
