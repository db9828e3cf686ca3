"""The rotated discretisation of the mechanics in axial symmetry
(``Numerics.discretisation = "rotated"`` with the axisymmetric geometry).

The rotated staggered differences of Willot (2015, "Fourier-based schemes
for computing the mechanical response of composites with accurate local
fields", C. R. Mécanique 343, 232; :mod:`spectralcell.staggered` holds the
plane scheme) on the mirrored (r, z) grid. At the corner c = (i + ½, j + ½)
of four grid points, at radius r_c = x_i + Δr/2 (the corners lie on the
axis, at ±Δr, …, and at the periodic wrap r = L/2):

    ε_rr = D_r u_r,   ε_zz = D_z u_z,   γ = 2ε_rz = D_z u_r + D_r u_z,
    ε_θθ = M (u_r / r),   M = (1 + S_r)(1 + S_z)/4,

D_r, D_z the corner differences of the plane scheme and M the four-point
average (u_r/r is even in r on the mirrored grid, so the average is smooth
across the axis). The elastic energy is the corner sum
E = ½ Σ_c W_c ε(c):C(c):ε(c) with the corner weights W_c = π|r_c|ΔrΔz,
the trapezoidal rule of ∫ 2πr dr dz on the mirrored grid, which vanishes on
the axis (the volume element multiplies local corner energies, not a
spectral product, so the kink of |r| at the axis does no harm). The
force at a grid point is −∂E/∂u = −Bᵀ W_c σ(B u), and the force density
∇·Σ = −(1/W_g) Bᵀ W_c σ with W_g = π|r|ΔrΔz, the exact volume of the
point's dual cell between its two corners, which is also the volume
element of :class:`spectralcell.geometry.RotatedAxisymmetric` (the
spectral geometry's :meth:`~spectralcell.geometry.Axisymmetric.volume_weight`
is 1/12 smaller on the two columns next to the axis, an end correction
for smooth integrands; taken here, it stiffens those columns by 9 % and
lowers the plate curve's compression by 1.5 % at 64² and 1.2 % at 128²).

The corner strain does not see the checkerboard mode (π/Δr, π/Δz) of
either component, and modes near it are soft; with no spring inside the
cell only the mass term held them, and the micropipette's suction drove
one into a runaway at the mouth. The corner energy therefore carries the
hourglass term ½ W_c η μ |q|² (:data:`HOURGLASS`), an O(Δ²) change for
smooth fields.

The mechanics system (m + K − ∇·Σ) δ = r is then, multiplied by W_g,

    S δ = W_g r,   S = W_g (m + K) + Bᵀ W_c C B,

symmetric positive definite in the plain inner product: conjugate
gradients solve it, no BiCGSTAB. The preconditioner is additive: the exact
inverse of the constant-coefficient operator A0 = m0 W_g + Bᵀ W_c C0 B
(:class:`AxisymmetricReference`: an FFT along z, then per z mode a 2×2
block-tridiagonal solve along r; the axis corner has no weight and cuts the
mirrored line into one chain) plus the inverse of the exact diagonal of S
(:func:`diagonal`). docs/model.md, "The rotated discretisation", gives the
measurements.
"""

from __future__ import annotations

import math

import numpy as np

from . import kernels
from .fft import ColumnTransforms
from .kernels import _jit


# -- the stencil ------------------------------------------------------------------


def corner_radius(grid) -> np.ndarray:
    """r_c of the corner columns (signed, µm, length nx): (i − nx/2 + 1) Δr;
    exactly 0 for the axis corner i = nx/2 − 1, L/2 for the wrap corner."""
    nx = grid.shape[1]
    return (np.arange(nx) - nx // 2 + 1) * grid.dx


def corner_weight_line(grid) -> np.ndarray:
    """W_c = π|r_c| Δr Δz of the corner columns (µm³, length nx; 0 on the axis)."""
    return np.pi * np.abs(corner_radius(grid)) * grid.dx * grid.dy


def point_weight_line(grid) -> np.ndarray:
    """W_g = π|r| Δr Δz of the grid columns (µm³, length nx): the volume of
    each point's dual cell between its two corners, exactly (on the
    mirrored grid, each half carrying half of 2πr dr dz)."""
    return np.pi * np.abs(np.asarray(grid.x, dtype=float)) * grid.dx * grid.dy


#: η of the hourglass control: the corner energy gets ½ W_c η μ |q|², q =
#: (u(i, j) − u(i+1, j) − u(i, j+1) + u(i+1, j+1))/(2 sqrt(ΔrΔz)) per
#: component, the one pattern the corner strain does not see (the
#: checkerboard (π/Δr, π/Δz) and, softly, its neighbourhood); for smooth u,
#: q = ½ sqrt(ΔrΔz) ∂_r∂_z u + O(Δ³), an O(Δ²) change of the energy (the
#: hourglass control of reduced-integration quadrilaterals, Flanagan &
#: Belytschko 1981, Int. J. Numer. Meth. Eng. 17, 679); 4 because with 1
#: the micropipette's aspiration stalled at the pipette's rim (docs/model.md)
HOURGLASS = 4.0


@_jit
def _strain(u, j, i, jp, ip, inverse_r, ar, az):
    """(ε_rr, ε_zz, γ, ε_θθ) at the corner of points (i, j), (i+1, j),
    (i, j+1), (i+1, j+1); ``ar``, ``az`` = 1/(2Δr), 1/(2Δz)."""
    a0, a1, a2, a3 = u[0, j, i], u[0, j, ip], u[0, jp, i], u[0, jp, ip]
    b0, b1, b2, b3 = u[1, j, i], u[1, j, ip], u[1, jp, i], u[1, jp, ip]
    err = ar * (a1 + a3 - a0 - a2)
    ezz = az * (b2 + b3 - b0 - b1)
    gamma = az * (a2 + a3 - a0 - a1) + ar * (b1 + b3 - b0 - b2)
    hoop = 0.25 * ((a0 + a2) * inverse_r[i] + (a1 + a3) * inverse_r[ip])
    return err, ezz, gamma, hoop


@_jit
def corner_strain(u, inverse_r, hr, hz, out):
    """(ε_rr, ε_zz, ε_rz, ε_θθ, q_r, q_z) at the corners, ``out`` ``(6, ny,
    nx)``, from u = (u_r, u_z) at the grid points (µm); ``inverse_r`` the
    signed 1/r of the grid columns (1/µm); q the hourglass pattern of
    :data:`HOURGLASS`."""
    ny, nx = u.shape[1], u.shape[2]
    ar, az = 0.5 / hr, 0.5 / hz
    ah = 0.5 / math.sqrt(hr * hz)
    for j in range(ny):
        jp = j + 1 if j + 1 < ny else 0
        for i in range(nx):
            ip = i + 1 if i + 1 < nx else 0
            err, ezz, gamma, hoop = _strain(u, j, i, jp, ip, inverse_r, ar, az)
            out[0, j, i] = err
            out[1, j, i] = ezz
            out[2, j, i] = 0.5 * gamma
            out[3, j, i] = hoop
            for f in range(2):
                out[4 + f, j, i] = ah * (u[f, j, i] - u[f, j, ip] - u[f, jp, i] + u[f, jp, ip])


@_jit
def forces(u, mu, lam, active, use_active, inverse_r, weight, hr, hz, out):
    """out = −Bᵀ W_c σ(B u) at the grid points (nN with kPa moduli): the
    force −∂E/∂u of the corner energy, σ = 2μ ε + (λ tr ε + s) 1 at the
    corners (s only with ``use_active``), plus the hourglass term
    η μ |q|² (:data:`HOURGLASS`); ``mu``, ``lam``, ``active`` at the
    corners, ``weight`` the corner weights W_c of each column. Returns
    Σ_c W_c (ε:C:ε + η μ |q|²) (twice the elastic energy, without the
    active part).

    A row of corners at a time: what each corner gives its left and right
    points goes to row buffers first, then every point of the two rows it
    touches gathers from its two corners of the row (no scatter between
    neighbouring iterations, about a fifth faster than adding to the four
    points corner by corner)."""
    ny, nx = u.shape[1], u.shape[2]
    ar, az = 0.5 / hr, 0.5 / hz
    ah = 0.5 / math.sqrt(hr * hz)
    # per corner of the row: the r parts ∂/∂r (px) and ∂/∂z (pz) of the u_r
    # force, those of the u_z force (qx, qz), the hoop terms at the left and
    # right points (hl, hr_), the hourglass terms (gr, gz)
    px, pz, qx, qz = np.empty(nx), np.empty(nx), np.empty(nx), np.empty(nx)
    hl, hr_, gr, gz = np.empty(nx), np.empty(nx), np.empty(nx), np.empty(nx)
    for f in range(2):
        for j in range(ny):
            for i in range(nx):
                out[f, j, i] = 0.0
    energy = 0.0
    for j in range(ny):
        jp = j + 1 if j + 1 < ny else 0
        for i in range(nx):
            ip = i + 1 if i + 1 < nx else 0
            w = weight[i]
            err, ezz, gamma, hoop = _strain(u, j, i, jp, ip, inverse_r, ar, az)
            m, lm = w * mu[j, i], w * lam[j, i]
            trace = err + ezz + hoop
            pressure = lm * trace
            # hourglass control: q = ah (u00 − u10 − u01 + u11) per component
            q0 = ah * (u[0, j, i] - u[0, j, ip] - u[0, jp, i] + u[0, jp, ip])
            q1 = ah * (u[1, j, i] - u[1, j, ip] - u[1, jp, i] + u[1, jp, ip])
            energy += 2.0 * m * (err * err + ezz * ezz + hoop * hoop) + m * gamma * gamma + (
                pressure * trace) + HOURGLASS * m * (q0 * q0 + q1 * q1)
            if use_active:
                pressure += w * active[j, i]
            srz = m * gamma
            stt = 2.0 * m * hoop + pressure
            # −∂ε/∂u at the four points: ∓ar, ∓az by the point's side
            px[i] = ar * (2.0 * m * err + pressure)
            pz[i] = az * srz
            qx[i] = ar * srz
            qz[i] = az * (2.0 * m * ezz + pressure)
            hl[i] = 0.25 * stt * inverse_r[i]
            hr_[i] = 0.25 * stt * inverse_r[ip]
            gr[i] = HOURGLASS * m * q0 * ah
            gz[i] = HOURGLASS * m * q1 * ah
        # point i is the left point of corner i and the right one of corner i − 1
        for i in range(nx):
            k = i - 1 if i > 0 else nx - 1
            out[0, j, i] += (px[i] + pz[i] - hl[i] - gr[i]) + (-px[k] + pz[k] - hr_[k] + gr[k])
            out[0, jp, i] += (px[i] - pz[i] - hl[i] + gr[i]) + (-px[k] - pz[k] - hr_[k] - gr[k])
            out[1, j, i] += (qx[i] + qz[i] - gz[i]) + (-qx[k] + qz[k] + gz[k])
            out[1, jp, i] += (qx[i] - qz[i] + gz[i]) + (-qx[k] - qz[k] - gz[k])
    return energy


@_jit
def diagonal(mu, lam, inverse_r, weight, lump, hr, hz, out):
    """The exact diagonal of S = W_g (m + K) + Bᵀ W_c C B (``lump`` =
    W_g (m + K) at the points): for u_r the sum over the point's four
    corners of W_c [(λ + 2μ)(1/(4Δr²) + 1/(16r²)) + μ/(4Δz²) ± λ/(4Δr r)]
    (+ where the point is its corner's right one), for u_z of
    W_c [(λ + 2μ)/(4Δz²) + μ/(4Δr²)], both plus W_c η μ/(4ΔrΔz) of the
    hourglass term."""
    ny, nx = mu.shape
    wr, wz = 0.25 / (hr * hr), 0.25 / (hz * hz)
    wh = HOURGLASS * 0.25 / (hr * hz)
    for j in range(ny):
        jm = j - 1 if j > 0 else ny - 1
        for i in range(nx):
            im = i - 1 if i > 0 else nx - 1
            q = inverse_r[i]
            drr, dzz = lump[j, i], lump[j, i]
            for jc in (j, jm):
                for ic, side in ((i, -1.0), (im, 1.0)):
                    w = weight[ic]
                    m, lm = w * mu[jc, ic], w * lam[jc, ic]
                    p2m = lm + 2.0 * m
                    drr += p2m * (wr + q * q / 16.0) + m * (wz + wh) + 0.25 * side * lm * q / hr
                    dzz += p2m * wz + m * (wr + wh)
            out[0, j, i] = drr
            out[1, j, i] = dzz


def stress_divergence(model, displacement, corner, active):
    """∇·Σ = −(1/W_g) Bᵀ W_c σ at the grid points (nN/µm³), ``(2, ny, nx)``,
    of the real u (µm) and the corner coefficients ``corner``
    (:class:`spectralcell.staggered.CornerMechanics`)."""
    cache = cached(model)
    out = model.fft.empty_real((2,))
    forces(np.ascontiguousarray(displacement), corner.shear_modulus, corner.lame_lambda,
           corner.active_stress, active, cache.inverse_r, cache.corner_weight,
           model.grid.dx, model.grid.dy, out)
    out *= cache.inverse_point_weight
    return out


# -- the constant-coefficient reference ----------------------------------------


@_jit
def _corner_blocks(e, hr, hz, r_left, r_right, c0, left, right):
    """B_L, B_R (6 × 2, rows ε_rr, ε_zz, ε_θθ, γ and the hourglass q_r,
    q_z) of a corner at z mode e = exp(i k_z Δz), and C0 B_L, C0 B_R into
    ``left``, ``right`` (each (2, 6, 2): B and C0 B)."""
    bx, az, m = (1.0 + e) / (2.0 * hr), (e - 1.0) / (2.0 * hz), (1.0 + e) / 4.0
    hg = (1.0 - e) * 0.5 / math.sqrt(hr * hz)
    for block, sign, radius in ((left, -1.0, r_left), (right, 1.0, r_right)):
        b = block[0]
        b[:, :] = 0.0
        b[0, 0] = sign * bx
        b[1, 1] = az
        b[2, 0] = m / radius
        b[3, 0] = az
        b[3, 1] = sign * bx
        b[4, 0] = -sign * hg
        b[5, 1] = -sign * hg
        for row in range(6):
            for col in range(2):
                total = 0.0j
                for k in range(6):
                    total += c0[row, k] * b[k, col]
                block[1, row, col] = total


@_jit
def _assemble(ny, order, radius, corner_w, point_w, hr, hz, c0, mass, diag, upper):
    """The chain blocks of A0 = m0 W_g + Bᵀ W_c C0 B per z mode: ``diag``
    (nk, n, 2, 2), ``upper`` (nk, n − 1, 2, 2) (chain point p to p + 1)."""
    nk, n = diag.shape[0], diag.shape[1]
    left = np.empty((2, 6, 2), np.complex128)
    right = np.empty((2, 6, 2), np.complex128)
    for k in range(nk):
        e = np.exp(2j * np.pi * k / ny)
        for p in range(n):
            diag[k, p, :, :] = 0.0
            diag[k, p, 0, 0] = mass * point_w[order[p]]
            diag[k, p, 1, 1] = mass * point_w[order[p]]
        for p in range(n - 1):
            i = order[p]
            w = corner_w[i]
            _corner_blocks(e, hr, hz, radius[order[p]], radius[order[p + 1]], c0, left, right)
            for a in range(2):
                for b in range(2):
                    dl, dr, up = 0.0j, 0.0j, 0.0j
                    for s in range(6):
                        dl += np.conj(left[0, s, a]) * left[1, s, b]
                        dr += np.conj(right[0, s, a]) * right[1, s, b]
                        up += np.conj(left[0, s, a]) * right[1, s, b]
                    diag[k, p, a, b] += w * dl
                    diag[k, p + 1, a, b] += w * dr
                    upper[k, p, a, b] = w * up


@_jit
def _factor(diag, upper):
    """Block LU along each chain, in place: ``diag`` becomes the inverses of
    the pivots (the lower blocks are the upper ones' Hermitian transposes)."""
    nk, n = diag.shape[0], diag.shape[1]
    for k in range(nk):
        for p in range(n):
            a, b = diag[k, p, 0, 0], diag[k, p, 0, 1]
            c, d = diag[k, p, 1, 0], diag[k, p, 1, 1]
            if p > 0:
                inv, u = diag[k, p - 1], upper[k, p - 1]
                # pivot −= Uᴴ inv U
                t00 = np.conj(u[0, 0]) * inv[0, 0] + np.conj(u[1, 0]) * inv[1, 0]
                t01 = np.conj(u[0, 0]) * inv[0, 1] + np.conj(u[1, 0]) * inv[1, 1]
                t10 = np.conj(u[0, 1]) * inv[0, 0] + np.conj(u[1, 1]) * inv[1, 0]
                t11 = np.conj(u[0, 1]) * inv[0, 1] + np.conj(u[1, 1]) * inv[1, 1]
                a -= t00 * u[0, 0] + t01 * u[1, 0]
                b -= t00 * u[0, 1] + t01 * u[1, 1]
                c -= t10 * u[0, 0] + t11 * u[1, 0]
                d -= t10 * u[0, 1] + t11 * u[1, 1]
            det = a * d - b * c
            diag[k, p, 0, 0], diag[k, p, 0, 1] = d / det, -b / det
            diag[k, p, 1, 0], diag[k, p, 1, 1] = -c / det, a / det


@_jit
def _chain_solve(inverse, upper, vector_hat, order):
    """In place: v̂ ← A0⁻¹ v̂ per z mode, ``vector_hat`` (2, nk, nx) in grid
    column order, by forward and back substitution along the chain."""
    nk, n = inverse.shape[0], inverse.shape[1]
    y0 = np.empty(n, np.complex128)
    y1 = np.empty(n, np.complex128)
    for k in range(nk):
        for p in range(n):
            f0, f1 = vector_hat[0, k, order[p]], vector_hat[1, k, order[p]]
            if p > 0:
                inv, u = inverse[k, p - 1], upper[k, p - 1]
                g0 = inv[0, 0] * y0[p - 1] + inv[0, 1] * y1[p - 1]
                g1 = inv[1, 0] * y0[p - 1] + inv[1, 1] * y1[p - 1]
                f0 -= np.conj(u[0, 0]) * g0 + np.conj(u[1, 0]) * g1
                f1 -= np.conj(u[0, 1]) * g0 + np.conj(u[1, 1]) * g1
            y0[p], y1[p] = f0, f1
        x0, x1 = 0.0j, 0.0j
        for p in range(n - 1, -1, -1):
            f0, f1 = y0[p], y1[p]
            if p < n - 1:
                u = upper[k, p]
                f0 -= u[0, 0] * x0 + u[0, 1] * x1
                f1 -= u[1, 0] * x0 + u[1, 1] * x1
            inv = inverse[k, p]
            x0 = inv[0, 0] * f0 + inv[0, 1] * f1
            x1 = inv[1, 0] * f0 + inv[1, 1] * f1
            vector_hat[0, k, order[p]], vector_hat[1, k, order[p]] = x0, x1


class AxisymmetricReference:
    """A0⁻¹ for A0 = m0 W_g + Bᵀ W_c C0 B, the rotated axisymmetric stencil
    with constant moduli (λ0, μ0) and mass m0 (nN/µm⁴ · µm³ per µm).

    A0 commutes with the shifts along z: the rfft along z makes it block
    diagonal in the z mode e = exp(i k_z Δz), and for each mode it is 2×2
    block tridiagonal along r. The axis corner has W_c = 0, so the
    mirrored line of columns is one open chain, x_{n/2}, …, x_{n−1}, (the
    wrap corner at r = L/2), x_0, …, x_{n/2−1}, factorised once by block
    LU (:func:`_factor`); an application is 2 transforms along z (each
    about one 2D FFT of one field, counted so on the model's engine) and a
    substitution per mode.
    """

    def __init__(self, model, lam0, mu0, mass0):
        grid = model.grid
        cache = cached(model)
        ny, nx = grid.shape
        self.model = model
        self.order = (np.arange(nx) + nx // 2) % nx
        c0 = np.zeros((6, 6))
        c0[:3, :3] = lam0
        c0[0, 0] = c0[1, 1] = c0[2, 2] = lam0 + 2.0 * mu0
        c0[3, 3] = mu0
        c0[4, 4] = c0[5, 5] = HOURGLASS * mu0
        nk = ny // 2 + 1
        self.inverse = np.empty((nk, nx, 2, 2), np.complex128)
        self.upper = np.empty((nk, nx - 1, 2, 2), np.complex128)
        _assemble(ny, self.order, np.ascontiguousarray(grid.x), cache.corner_weight,
                  cache.point_weight_line, grid.dx, grid.dy, c0.astype(np.complex128),
                  float(mass0), self.inverse, self.upper)
        _factor(self.inverse, self.upper)

    def solve(self, vector):
        """A0⁻¹ v of a real ``(2, ny, nx)`` v (a new array)."""
        columns = cached(self.model).columns
        vector_hat = columns.forward(vector)
        _chain_solve(self.inverse, self.upper, vector_hat, self.order)
        self.model.fft.forward_count += 1
        self.model.fft.inverse_count += 1
        return columns.inverse()


# -- what a model keeps --------------------------------------------------------


class _Cached:
    """What the axisymmetric rotated stencil of one model needs every time:
    the weights, 1/r, and the reference factorisations by key (the
    preconditioner's mass rounded in log2, so that the time schemes'
    varying mass does not refactor it every step)."""

    #: references kept at once (the semi-implicit scheme's exact masses
    #: and the preconditioner's rounded ones)
    keep = 6

    def __init__(self, model):
        grid = model.grid
        self.inverse_r = np.ascontiguousarray(grid.inverse_x, dtype=float)
        self.corner_weight = np.ascontiguousarray(corner_weight_line(grid))
        self.point_weight_line = np.ascontiguousarray(point_weight_line(grid))
        self.point_weight = np.ascontiguousarray(
            np.broadcast_to(self.point_weight_line, grid.shape))
        self.inverse_point_weight = 1.0 / self.point_weight
        self.references = {}
        #: the references' transforms along z (:class:`~spectralcell.fft.ColumnTransforms`)
        self.columns = ColumnTransforms(model.fft, 2)

    def reference(self, model, lam0, mu0, mass0):
        """The :class:`AxisymmetricReference` of (λ0, μ0, m0), made on first use."""
        key = (float(lam0), float(mu0), float(mass0))
        if key not in self.references:
            if len(self.references) >= self.keep:
                self.references.pop(next(iter(self.references)))
            self.references[key] = AxisymmetricReference(model, lam0, mu0, mass0)
        return self.references[key]


def cached(model) -> _Cached:
    """The :class:`_Cached` of ``model``, kept on it."""
    value = getattr(model, "_staggered_axi_cache", None)
    if value is None:
        value = model._staggered_axi_cache = _Cached(model)
    return value


#: step of log2(m) between the preconditioner's reference masses: one octave
#: (with 0.25, half the steps of an adaptive plate run at 256² assembled a new
#: reference, 271 in 525 steps, 42 ms each at 512²; with 1.0 and six kept, 39,
#: at 3.50 CG iterations per step against 3.70)
MASS_STEP = 1.0


def preconditioner_mass(mass: float, floor: float) -> float:
    """The reference mass of the preconditioner for the scheme's ``mass``:
    2^(MASS_STEP · round(log2(m)/MASS_STEP)), at least ``floor``."""
    mass = max(float(mass), floor)
    return 2.0 ** (MASS_STEP * round(math.log2(mass) / MASS_STEP))


# -- the systems of the inner solve ---------------------------------------------


@_jit
def weighted_update(increment, residual, p, ap, alpha, inverse_weight):
    """δ += α p, r −= α S p (in place, r the weighted residual); returns
    Σ (r/W_g)², the squared force-density norm of what is left."""
    nf, ny, nx = residual.shape
    norm = 0.0
    for f in range(nf):
        for j in range(ny):
            for i in range(nx):
                increment[f, j, i] += alpha * p[f, j, i]
                value = residual[f, j, i] - alpha * ap[f, j, i]
                residual[f, j, i] = value
                scaled = value * inverse_weight[j, i]
                norm += scaled * scaled
    return norm


@_jit
def _operator(p, force, lump, out):
    """out = lump p − force (= S p with force = −Bᵀ W_c C B p); returns p·out."""
    nf, ny, nx = p.shape
    dot = 0.0
    for f in range(nf):
        for j in range(ny):
            for i in range(nx):
                value = lump[j, i] * p[f, j, i] - force[f, j, i]
                out[f, j, i] = value
                dot += p[f, j, i] * value
    return dot


class AxisymmetricSystem:
    """The weighted system S δ = W_g r of the inner solve, S = W_g (m + K) +
    Bᵀ W_c C B, and its additive preconditioner P⁻¹ = A0⁻¹ + 𝔇⁻¹: A0 the
    constant-coefficient operator (:class:`AxisymmetricReference`) with the
    geometric mean of the two compartments' moduli and the scheme's mass
    rounded to :data:`MASS_STEP` in log2, 𝔇 the exact diagonal of S
    (:func:`diagonal`). In the soft outside and the interface tails 𝔇⁻¹
    acts, in the cell the reference; both are symmetric positive definite,
    so preconditioned CG applies."""

    def __init__(self, model, mechanics, mass):
        grid, cache = model.grid, cached(model)
        self.model, self.mechanics, self.cache = model, mechanics, cache
        corner = mechanics.corner
        self.lump = cache.point_weight * (mass + mechanics.stiffness)
        exact = np.empty((2,) + grid.shape)
        diagonal(corner.shear_modulus, corner.lame_lambda, cache.inverse_r,
                 cache.corner_weight, self.lump, grid.dx, grid.dy, exact)
        self.inverse_diagonal = 1.0 / exact
        (lam_c, mu_c), (lam_n, mu_n) = model.lame_cytoplasm, model.lame_nucleus
        lam0, mu0 = math.sqrt(max(lam_c, 0.0) * max(lam_n, 0.0)), math.sqrt(mu_c * mu_n)
        # the static solve's floor: 10⁻⁴ of the longest mode's stiffness
        floor = 1e-4 * (lam0 + 2.0 * mu0) * (2.0 * np.pi / max(grid.lengths)) ** 2
        self.reference = cache.reference(model, lam0, mu0, preconditioner_mass(mass, floor))
        self.force = np.empty((2,) + grid.shape)
        self.ap = np.empty((2,) + grid.shape)
        self.density = np.empty((2,) + grid.shape)

    def weigh(self, r):
        """W_g r (a new array)."""
        return r * self.cache.point_weight

    def precondition(self, r):
        """z = P⁻¹ r of a weighted residual; returns (z, r·z)."""
        z = self.reference.solve(r)
        z += self.inverse_diagonal * r
        return z, float(kernels.dot(r, z))

    def operator(self, p, out):
        """out = S p; returns p·S p."""
        corner, grid, cache = self.mechanics.corner, self.model.grid, self.cache
        forces(p, corner.shear_modulus, corner.lame_lambda, corner.active_stress, False,
               cache.inverse_r, cache.corner_weight, grid.dx, grid.dy, self.force)
        return _operator(p, self.force, self.lump, out)

    def apply(self, x):
        """(m + K − ∇·Σ) x = S x / W_g, the force density, into a buffer."""
        self.operator(np.ascontiguousarray(x), self.ap)
        np.multiply(self.ap, self.cache.inverse_point_weight, out=self.density)
        return self.density


def constant_reference_solve(model, mechanics, residual, mass, factor):
    """δ = A_ref⁻¹ (W_g r) with A_ref = (m + K_ref) W_g + Bᵀ W_c C_ref B, the
    stencil's own constant reference (``factor`` × the stiffest moduli and
    springs, :meth:`spectralcell.model.Model.reference_moduli`): the
    semi-implicit scheme's solve. Every 1/r term is in A_ref, so only the
    moduli's and springs' excess over the reference stays explicit."""
    lam, mu, k_ref = model.reference_moduli(mechanics, factor)
    cache = cached(model)
    floor = 1e-12 * (lam + 2.0 * mu) / min(model.grid.dx, model.grid.dy) ** 2
    reference = cache.reference(model, lam, mu, mass + k_ref + floor)
    return reference.solve(residual * cache.point_weight)
