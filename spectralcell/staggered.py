"""The rotated discretisation of the mechanics: strain and stress at the cell
corners, forces at the grid points (``Numerics.discretisation = "rotated"``).

The rotated staggered-grid scheme of Willot (2015, "Fourier-based schemes
for computing the mechanical response of composites with accurate local
fields", C. R. Mécanique 343, 232) takes the derivatives of the
displacement at the corner c = (i + ½, j + ½) of four grid points:

    ∂x u(c) = [u(i+1, j) + u(i+1, j+1) − u(i, j) − u(i, j+1)] / (2 Δx),
    ∂y u(c) = [u(i, j+1) + u(i+1, j+1) − u(i, j) − u(i+1, j)] / (2 Δy),

i.e. the Fourier multipliers D_x = (S_x − 1)(1 + S_y)/(2Δx),
D_y = (1 + S_x)(S_y − 1)/(2Δy) of the periodic shifts S. The elastic
energy is the corner sum E = ½ Σ_c ΔxΔy ε(c):C(c):ε(c) with the moduli of
the corner (the coefficients of the phase fields averaged over the four
points), and the force density at a grid point is −(1/ΔxΔy) ∂E/∂u: the
operator −∇·(C:ε) is Dᴴ C D, symmetric positive semi-definite in the plain
inner product, local (four neighbours) and free of the Gibbs coupling of
spectral derivatives, so that soft and empty regions decouple from the
cell (docs/model.md, "The rotated discretisation"). Its null space is the
constant and the checkerboard (π/Δx, π/Δy) mode of each component; the
springs of the force terms (adhesion, suppression, contact) and the mass
term remove them.

The stencil is real space: one pass over the corners computes the
strain, the stress and the forces (no FFT). The systems that
:class:`spectralcell.solvers.PreconditionedCG` solves with it (operator
and preconditioner: :class:`GreenJacobiSystem`,
:class:`RotatedReferenceSystem`) close this module.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernels
from .kernels import _jit


@dataclass
class CornerMechanics:
    """Coefficients of the mechanics at the cell corners.

    ``shear_modulus``, ``lame_lambda``, ``active_stress``: ``(ny, nx)`` arrays,
    entry ``[j, i]`` at the corner (i + ½, j + ½), in the units of
    :class:`spectralcell.model.Mechanics`.
    """

    shear_modulus: np.ndarray
    lame_lambda: np.ndarray
    active_stress: np.ndarray


@_jit
def corner_average(field, out):
    """out[j, i] = ¼ (f[j, i] + f[j, i+1] + f[j+1, i] + f[j+1, i+1]), periodic:
    the value at the corner (i + ½, j + ½)."""
    ny, nx = field.shape
    for j in range(ny):
        jp = j + 1 if j + 1 < ny else 0
        for i in range(nx):
            ip = i + 1 if i + 1 < nx else 0
            out[j, i] = 0.25 * (field[j, i] + field[j, ip] + field[jp, i] + field[jp, ip])


@_jit
def _gradient(u, j, i, jp, ip, ax, ay):
    """(∂x u_x, ∂y u_x, ∂x u_y, ∂y u_y) at the corner of points (i, j),
    (i+1, j), (i, j+1), (i+1, j+1); ``ax``, ``ay`` = 1/(2Δx), 1/(2Δy)."""
    return (ax * (u[0, j, ip] + u[0, jp, ip] - u[0, j, i] - u[0, jp, i]),
            ay * (u[0, jp, i] + u[0, jp, ip] - u[0, j, i] - u[0, j, ip]),
            ax * (u[1, j, ip] + u[1, jp, ip] - u[1, j, i] - u[1, jp, i]),
            ay * (u[1, jp, i] + u[1, jp, ip] - u[1, j, i] - u[1, j, ip]))


@_jit
def corner_strain(u, hx, hy, out):
    """(ε_xx, ε_yy, ε_xy) at the corners from u at the grid points."""
    ny, nx = u.shape[1], u.shape[2]
    ax, ay = 0.5 / hx, 0.5 / hy
    for j in range(ny):
        jp = j + 1 if j + 1 < ny else 0
        for i in range(nx):
            ip = i + 1 if i + 1 < nx else 0
            dxux, dyux, dxuy, dyuy = _gradient(u, j, i, jp, ip, ax, ay)
            out[0, j, i] = dxux
            out[1, j, i] = dyuy
            out[2, j, i] = 0.5 * (dyux + dxuy)


@_jit
def stress_divergence(u, mu, lam, active, use_active, hx, hy, out):
    """out = ∇·σ at the grid points, σ = 2μ ε + (λ tr ε + s) 1 at the
    corners (s only with ``use_active``): the force density −(1/ΔxΔy) ∂E/∂u
    of the corner energy. Returns Σ_c ε:C:ε (twice the energy per ΔxΔy,
    without the active part)."""
    ny, nx = u.shape[1], u.shape[2]
    ax, ay = 0.5 / hx, 0.5 / hy
    for f in range(2):
        for j in range(ny):
            for i in range(nx):
                out[f, j, i] = 0.0
    energy = 0.0
    for j in range(ny):
        jp = j + 1 if j + 1 < ny else 0
        for i in range(nx):
            ip = i + 1 if i + 1 < nx else 0
            dxux, dyux, dxuy, dyuy = _gradient(u, j, i, jp, ip, ax, ay)
            m, lm = mu[j, i], lam[j, i]
            trace = dxux + dyuy
            shear = 0.5 * (dyux + dxuy)
            pressure = lm * trace
            energy += 2.0 * m * (dxux * dxux + dyuy * dyuy + 2.0 * shear * shear) + (
                pressure * trace)
            if use_active:
                pressure += active[j, i]
            sxx = 2.0 * m * dxux + pressure
            syy = 2.0 * m * dyuy + pressure
            sxy = 2.0 * m * shear
            # −∂ε/∂u at the four points: (∓ax, ∓ay) by the point's side
            fx_x, fx_y = ax * sxx, ay * sxy  # pieces of the x force
            fy_x, fy_y = ax * sxy, ay * syy  # of the y force
            out[0, j, i] += fx_x + fx_y
            out[0, j, ip] += -fx_x + fx_y
            out[0, jp, i] += fx_x - fx_y
            out[0, jp, ip] += -fx_x - fx_y
            out[1, j, i] += fy_x + fy_y
            out[1, j, ip] += -fy_x + fy_y
            out[1, jp, i] += fy_x - fy_y
            out[1, jp, ip] += -fy_x - fy_y
    return energy


@_jit
def diagonal(mu, lam, stiffness, mass, hx, hy, out):
    """The diagonal of m + K + Dᴴ C D at every grid point and component:
    m + K + Σ over the four corners of [(λ + 2μ)/(4Δx²) + μ/(4Δy²)] for
    u_x (x ↔ y for u_y)."""
    ny, nx = mu.shape
    wx, wy = 0.25 / (hx * hx), 0.25 / (hy * hy)
    for j in range(ny):
        jm = j - 1 if j > 0 else ny - 1
        for i in range(nx):
            im = i - 1 if i > 0 else nx - 1
            m4 = mu[j, i] + mu[j, im] + mu[jm, i] + mu[jm, im]
            l4 = lam[j, i] + lam[j, im] + lam[jm, i] + lam[jm, im]
            base = mass + stiffness[j, i]
            out[0, j, i] = base + (l4 + 2.0 * m4) * wx + m4 * wy
            out[1, j, i] = base + m4 * wx + (l4 + 2.0 * m4) * wy


def multipliers(grid):
    """The Fourier multipliers (D_x, D_y) of the corner derivatives on the
    rfft2 grid, complex ``(ny, nx//2+1)`` each (exact for the stencil at
    every wavenumber, Nyquist included)."""
    hx, hy = grid.dx, grid.dy
    sx = np.exp(1j * grid.kx_line * hx)[np.newaxis, :]
    sy = np.exp(1j * grid.ky_line * hy)[:, np.newaxis]
    return (sx - 1.0) * (1.0 + sy) / (2.0 * hx), (1.0 + sx) * (sy - 1.0) / (2.0 * hy)


def symbol_parts(grid):
    """(|D_x|², |D_y|², D̄_x D_y, D̄_y D_x) on the rfft2 grid: the parts of
    :func:`reference_symbol`, which depend on the grid only."""
    dx, dy = multipliers(grid)
    return np.abs(dx) ** 2, np.abs(dy) ** 2, np.conj(dx) * dy, np.conj(dy) * dx


def reference_symbol(grid, lam, mu, parts=None):
    """The 2×2 blocks (a_xx, a_yy, a_xy) of Dᴴ C D for constant moduli
    (λ, μ) at every rfft2 wavevector: a_xx = (λ + 2μ)|D_x|² + μ|D_y|²,
    a_yy = μ|D_x|² + (λ + 2μ)|D_y|², a_xy = λ D̄_x D_y + μ D̄_y D_x (row x,
    column y; the block is Hermitian). ``parts``: :func:`symbol_parts` of
    the grid, when the caller keeps them."""
    px, py, xy, yx = symbol_parts(grid) if parts is None else parts
    return ((lam + 2.0 * mu) * px + mu * py, mu * px + (lam + 2.0 * mu) * py,
            lam * xy + mu * yx)


@_jit
def apply_block_inverse(vector_hat, inv_xx, inv_yy, inv_xy):
    """In place: v̂ ← B⁻¹ v̂ per wavevector with B⁻¹ = [[inv_xx, inv_xy],
    [conj(inv_xy), inv_yy]]."""
    ny, nk = vector_hat.shape[1], vector_hat.shape[2]
    for j in range(ny):
        for i in range(nk):
            a, b = vector_hat[0, j, i], vector_hat[1, j, i]
            c = inv_xy[j, i]
            vector_hat[0, j, i] = inv_xx[j, i] * a + c * b
            vector_hat[1, j, i] = np.conj(c) * a + inv_yy[j, i] * b


def unit_green_operator(grid, lam_over_mu: float, shift: float):
    """(inv_xx, inv_yy, inv_xy): the blocks of G = (S Dᴴ C₁ D S + σ 1)⁻¹ per
    wavevector, C₁ the isotropic medium of μ = 1 and λ = ``lam_over_mu``, S
    the constant scaling of each component to a unit diagonal; the shift
    ``shift`` σ > 0 makes it invertible at k = 0 and at the checkerboard
    mode. G is the Green operator of the Green–Jacobi preconditioner
    P⁻¹ = 𝔇^{-1/2} G 𝔇^{-1/2}, 𝔇 the diagonal of the variable-coefficient
    operator (Ladecký et al. 2025, arXiv 2508.02613; see
    :class:`GreenJacobiSystem`)."""
    a_xx, a_yy, a_xy = reference_symbol(grid, lam_over_mu, 1.0)
    # the constant diagonal of the stencil operator per component
    hx2, hy2 = grid.dx ** 2, grid.dy ** 2
    d_x = (lam_over_mu + 2.0) / hx2 + 1.0 / hy2
    d_y = 1.0 / hx2 + (lam_over_mu + 2.0) / hy2
    b_xx = a_xx / d_x + shift
    b_yy = a_yy / d_y + shift
    b_xy = a_xy / np.sqrt(d_x * d_y)
    determinant = b_xx * b_yy - np.abs(b_xy) ** 2
    return (np.ascontiguousarray(b_yy / determinant), np.ascontiguousarray(b_xx / determinant),
            np.ascontiguousarray(-b_xy / determinant))


# -- the systems of the inner solve ---------------------------------------------


class GreenJacobiSystem:
    """Operator and Green–Jacobi preconditioner of the rotated discretisation.

    The operator A = m + K + Dᴴ C D is the corner stencil
    (:func:`spectralcell.stress_divergence`), applied in real
    space. The preconditioner (Ladecký, Leute, Falsafi, Pultarová,
    Pastewka, Junge & Zeman 2025, "Green–Jacobi preconditioning of FFT-based
    solvers", arXiv 2508.02613) is P⁻¹ = 𝔇^{-1/2} G 𝔇^{-1/2}: 𝔇 the exact
    diagonal of A (:func:`spectralcell.diagonal`), G the inverse
    of the same stencil for a homogeneous medium of the stiffest
    material's ratio λ/μ, scaled to a unit diagonal and shifted by
    :attr:`shift` (:func:`spectralcell.unit_green_operator`). The
    diagonal scaling makes the preconditioner see the local stiffness, so
    the soft tails and the outside of the cell, where the moduli fall like
    h(ρ), are as well preconditioned as the cell (the constant-reference
    Fourier preconditioner hardly reaches them). 4 FFTs per iteration.
    """

    #: σ of the unit Green operator (corrects the k = 0 and checkerboard
    #: modes, which the stencil leaves to the springs and the mass)
    shift = 0.05

    def __init__(self, model, mechanics, mass):
        grid, fft = model.grid, model.fft
        self.model, self.fft, self.mechanics, self.mass = model, fft, mechanics, mass
        corner = mechanics.corner
        exact = fft.empty_real((2,))
        diagonal(corner.shear_modulus, corner.lame_lambda, mechanics.stiffness, mass,
                 grid.dx, grid.dy, exact)
        self.scale = 1.0 / np.sqrt(exact)
        #: the same with the inverse transform's 1/N folded in
        self.scale_out = self.scale * fft.inverse_scale
        self.green = _cached(model).green
        self.ap = fft.empty_real((2,))
        self.scratch = fft.empty_real((2,))

    def precondition(self, r):
        """z = P⁻¹ r; returns (z, r·z)."""
        fft = self.fft
        np.multiply(self.scale, r, out=self.scratch)
        z_hat = fft.forward(self.scratch)
        apply_block_inverse(z_hat, *self.green)
        z = fft.inverse(z_hat, overwrite_input=True, normalise=False)
        z *= self.scale_out
        return z, float(kernels.dot(r, z))

    def operator(self, p, out):
        """out = A p; returns p·A p."""
        corner = self.mechanics.corner
        divergence = self.scratch
        stress_divergence(p, corner.shear_modulus, corner.lame_lambda,
                                    corner.active_stress, False, self.model.grid.dx,
                                    self.model.grid.dy, divergence)
        return kernels.operator_finish(p, divergence, self.mechanics.stiffness, self.mass, out)

    def apply(self, x):
        """A x into the operator's buffer (which it returns)."""
        self.operator(np.ascontiguousarray(x), self.ap)
        return self.ap


class RotatedReferenceSystem(GreenJacobiSystem):
    """The rotated stencil preconditioned with the inverse of its own
    constant-coefficient reference, m + K_ref + Dᴴ C_ref D (Willot 2015's
    scheme as a preconditioner): the better choice for sharp, piecewise
    constant moduli, where the diagonal scaling of Green–Jacobi mixes the
    two sides of a jump (``PreconditionedCG.preconditioner =
    "reference"``; benchmarks/static_solve.py races both)."""

    def __init__(self, model, mechanics, mass, factor):
        grid, fft = model.grid, model.fft
        self.model, self.fft, self.mechanics, self.mass = model, fft, mechanics, mass
        lam, mu, k_ref = model.reference_moduli(mechanics, factor)
        a_xx, a_yy, a_xy = reference_symbol(grid, lam, mu, _cached(model).parts)
        # a floor on the mass keeps the k = 0 and checkerboard modes finite
        floor = mass + k_ref + 1e-12 * (lam + 2 * mu) / min(grid.dx, grid.dy) ** 2
        a_xx, a_yy = a_xx + floor, a_yy + floor
        determinant = a_xx * a_yy - np.abs(a_xy) ** 2
        scale = fft.inverse_scale
        self.green = (np.ascontiguousarray(scale * a_yy / determinant),
                      np.ascontiguousarray(scale * a_xx / determinant),
                      np.ascontiguousarray(-scale * a_xy / determinant))
        self.ap = fft.empty_real((2,))
        self.scratch = fft.empty_real((2,))

    def precondition(self, r):
        """z = P⁻¹ r; returns (z, r·z)."""
        z_hat = self.fft.forward(r)
        apply_block_inverse(z_hat, *self.green)
        z = self.fft.inverse(z_hat, overwrite_input=True, normalise=False)
        return z, float(kernels.dot(r, z))


class _Cached:
    """What the systems of one model compute once: the symbol's parts
    (every step of the semi-implicit scheme needs them) and the unit Green
    operator of :class:`GreenJacobiSystem` (made on first use)."""

    def __init__(self, model):
        self.model, self.parts, self._green = model, symbol_parts(model.grid), None

    @property
    def green(self):
        if self._green is None:
            (lam_c, mu_c), (lam_n, mu_n) = self.model.lame_cytoplasm, self.model.lame_nucleus
            lam, mu = (lam_c, mu_c) if mu_c >= mu_n else (lam_n, mu_n)
            self._green = unit_green_operator(self.model.grid, max(lam, 0.0) / mu,
                                              GreenJacobiSystem.shift)
        return self._green


def _cached(model) -> _Cached:
    """The :class:`_Cached` of ``model``, kept on it."""
    cached = getattr(model, "_staggered_cache", None)
    if cached is None:
        cached = model._staggered_cache = _Cached(model)
    return cached
