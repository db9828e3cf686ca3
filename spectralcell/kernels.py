"""Fused element-wise kernels of the time step (numba).

A semi-implicit step needs 26 real FFTs (the engine counts them,
``FFTEngine.counts``); done with plain numpy, the
element-wise work around them (≈ 200 passes over the grid, most allocating a
temporary) costs more than the FFTs themselves. Each kernel here makes one
pass over the grid and computes what would otherwise be a dozen numpy
expressions. They are compiled once per installation: numba keeps the
machine code next to the package's ``.pyc`` files (``__pycache__``) and
loads it in later processes. That cache is numba's own format (which uses
pickle), written and read only by the installed package, like Python's
byte code; no data file (result, checkpoint, wisdom) is ever unpickled.
``SPECTRALCELL_NUMBA_CACHE=off`` switches the cache off: every process then
compiles the kernels again (about 3 s).

Every kernel states the formula it evaluates; the readable numpy
definitions live in :mod:`spectralcell.model` and
:mod:`spectralcell.operators`, and tests/test_kernels.py compares both.
Arrays are 2D ``(ny, nx)`` real fields or ``(ny, nx//2+1)`` rfft2
coefficients; stacks have the component first.
"""

from __future__ import annotations

import os

import numpy as np
from numba import njit

_CACHE = os.environ.get("SPECTRALCELL_NUMBA_CACHE", "on").strip().lower() not in (
    "0", "off", "no", "false")
_jit = njit(cache=_CACHE, nogil=True, fastmath=False, boundscheck=False)


#: (field, derivative) of each of the 10 phase-field derivative fields, in the
#: order of :class:`spectralcell.model.Fields`: ∇ρ, ∇ψ, Hessian of ρ, of ψ;
#: derivative 0 ∂x, 1 ∂y, 2 ∂xx, 3 ∂yy, 4 ∂xy
PHASE_DERIVATIVES = ((0, 0), (0, 1), (1, 0), (1, 1), (0, 2), (0, 3), (0, 4), (1, 2), (1, 3),
                     (1, 4))


@_jit
def derivative_hat(phi_hat, which, kx, ky, kxd, kyd, scale, out):
    """out = ``scale`` × (i kx, i ky, −kx², −ky², −kx ky)[which] φ̂.

    ``kx``/``ky`` are the full wavenumbers, ``kxd``/``kyd`` those of first
    derivatives (Nyquist zero); 1D arrays of length nx//2+1 and ny. The
    mixed derivative uses first-derivative wavenumbers.
    """
    ny, nk = phi_hat.shape
    for j in range(ny):
        kyj, kydj = ky[j], kyd[j]
        for i in range(nk):
            a = phi_hat[j, i] * scale
            if which == 0:
                out[j, i] = 1j * kxd[i] * a
            elif which == 1:
                out[j, i] = 1j * kydj * a
            elif which == 2:
                out[j, i] = -kx[i] * kx[i] * a
            elif which == 3:
                out[j, i] = -kyj * kyj * a
            else:
                out[j, i] = -kxd[i] * kydj * a


@_jit
def _harmonic(weight, a, b):
    """[(1 − w)/a + w/b]⁻¹, the harmonic interpolation of two moduli
    (0 where one of them is 0, except at its own end w = 0 or 1)."""
    if a <= 0.0 or b <= 0.0:
        return (1.0 - weight) * a if weight <= 0.0 else (b if weight >= 1.0 else 0.0)
    return 1.0 / ((1.0 - weight) / a + weight / b)


@_jit
def mechanics_coefficients(rho, psi, lam_c, mu_c, lam_n, mu_n, contraction, active_scale,
                           harmonic, h_rho, h_psi, mu, lam, active, stiffness):
    """h(ρ), h(ψ) with h(φ) = φ²(3 − 2φ); μ = (h_ρ − h_ψ) μ_C + h_ψ μ_N (same
    for λ); s = (h_ρ − f h_ψ) σ0 d; ``stiffness`` set to 0 (the force terms
    add theirs). With ``harmonic`` (the ``"second-order"`` interface model,
    docs/model.md, "The second-order interface model") μ = h_ρ [(1 − h_ψ)/μ_C
    + h_ψ/μ_N]⁻¹ (same for λ): the compliances interpolated across the
    nucleus' interface."""
    ny, nx = rho.shape
    for j in range(ny):
        for i in range(nx):
            r = rho[j, i]
            p = psi[j, i]
            hr = r * r * (3.0 - 2.0 * r)
            hp = p * p * (3.0 - 2.0 * p)
            h_rho[j, i] = hr
            h_psi[j, i] = hp
            if harmonic:
                mu[j, i] = hr * _harmonic(hp, mu_c, mu_n)
                lam[j, i] = hr * _harmonic(hp, lam_c, lam_n)
            else:
                mu[j, i] = (hr - hp) * mu_c + hp * mu_n
                lam[j, i] = (hr - hp) * lam_c + hp * lam_n
            active[j, i] = (hr - contraction * hp) * active_scale
            stiffness[j, i] = 0.0


@_jit
def strain_hat(u_hat, component, kxd, kyd, scale, out):
    """One strain component × ``scale``: ε̂_xx = i kx û_x (0), ε̂_yy = i ky û_y
    (1), ε̂_xy = ½ i (ky û_x + kx û_y) (2)."""
    ny, nk = u_hat.shape[1], u_hat.shape[2]
    for j in range(ny):
        kyj = kyd[j] * scale
        for i in range(nk):
            kxi = kxd[i] * scale
            if component == 0:
                out[j, i] = 1j * kxi * u_hat[0, j, i]
            elif component == 1:
                out[j, i] = 1j * kyj * u_hat[1, j, i]
            else:
                out[j, i] = 0.5j * (kyj * u_hat[0, j, i] + kxi * u_hat[1, j, i])


@_jit
def stress_component(strain, mu, lam, active, component, out):
    """One component of σ = 2 μ ε + (λ tr ε + s) 1: xx (0), yy (1), xy (2)."""
    ny, nx = mu.shape
    for j in range(ny):
        for i in range(nx):
            if component == 2:
                out[j, i] = 2.0 * mu[j, i] * strain[2, j, i]
            else:
                exx = strain[0, j, i]
                eyy = strain[1, j, i]
                out[j, i] = (2.0 * mu[j, i] * strain[component, j, i]
                             + lam[j, i] * (exx + eyy) + active[j, i])


@_jit
def divergence_hat(stress_hat, component, kxd, kyd, scale, out):
    """One component of ∇·σ × ``scale``: i kx σ̂_xx + i ky σ̂_xy (0),
    i kx σ̂_xy + i ky σ̂_yy (1)."""
    ny, nk = stress_hat.shape[1], stress_hat.shape[2]
    first = 0 if component == 0 else 2
    second = 2 if component == 0 else 1
    for j in range(ny):
        kyj = kyd[j] * scale
        for i in range(nk):
            out[j, i] = 1j * (kxd[i] * scale * stress_hat[first, j, i]
                              + kyj * stress_hat[second, j, i])


@_jit
def force_residual(divergence, stiffness, u, rho, psi, grad_rho, grad_psi, contraction,
                   active_scale, out):
    """r₀ = ∇·Σ − K u into ``out``; returns (Σ(ρ r₀)², Σ(ρ b)²) with the
    driving force b = σ0 d (h'(ρ) ∇ρ − f h'(ψ) ∇ψ), h'(φ) = 6φ(1 − φ).
    With f = 0, ψ and ∇ψ are not read (a third less memory traffic)."""
    ny, nx = rho.shape
    residual_sum = 0.0
    drive_sum = 0.0
    nucleus = contraction != 0.0
    for j in range(ny):
        for i in range(nx):
            k = stiffness[j, i]
            r = rho[j, i]
            rx = divergence[0, j, i] - k * u[0, j, i]
            ry = divergence[1, j, i] - k * u[1, j, i]
            out[0, j, i] = rx
            out[1, j, i] = ry
            dr = 6.0 * r * (1.0 - r)
            bx = dr * grad_rho[0, j, i]
            by = dr * grad_rho[1, j, i]
            if nucleus:
                p = psi[j, i]
                dp = contraction * 6.0 * p * (1.0 - p)
                bx -= dp * grad_psi[0, j, i]
                by -= dp * grad_psi[1, j, i]
            bx *= active_scale
            by *= active_scale
            residual_sum += r * r * (rx * rx + ry * ry)
            drive_sum += r * r * (bx * bx + by * by)
    return residual_sum, drive_sum


@_jit
def _reference_pair(a, b, kxi, kyj, inverse_k2, mass, longitudinal_modulus, mu_ref):
    """(m + μ|k|² + (λ + μ) k kᵀ)⁻¹ (a, b) at one wavevector (see
    :func:`reference_inverse`)."""
    k2 = kxi * kxi + kyj * kyj
    transverse = 1.0 / (mass + mu_ref * k2)
    longitudinal = 1.0 / (mass + longitudinal_modulus * k2)
    projection = (kxi * a + kyj * b) * (inverse_k2 * (longitudinal - transverse))
    return transverse * a + projection * kxi, transverse * b + projection * kyj


@_jit
def reference_inverse(vector_hat, kxd, kyd, inverse_k2, mass, lam_ref, mu_ref):
    """In place: v̂ ← (1 − k̂k̂ᵀ) v̂/(m + μ|k|²) + k̂k̂ᵀ v̂/(m + (λ + 2μ)|k|²),
    the inverse of m 1 + μ|k|² 1 + (λ + μ) k kᵀ (m includes K_ref).
    ``inverse_k2`` is 1/|k|² of the first-derivative wavenumbers, 0 where
    |k| = 0 (no branch in the loop)."""
    ny, nk = vector_hat.shape[1], vector_hat.shape[2]
    longitudinal_modulus = lam_ref + 2.0 * mu_ref
    for j in range(ny):
        for i in range(nk):
            vector_hat[0, j, i], vector_hat[1, j, i] = _reference_pair(
                vector_hat[0, j, i], vector_hat[1, j, i], kxd[i], kyd[j], inverse_k2[j, i],
                mass, longitudinal_modulus, mu_ref)


@_jit
def reference_solve(vector_hat, base_hat, kxd, kyd, inverse_k2, mass, lam_ref, mu_ref, scale,
                    total_hat):
    """The constant-reference solve of a step in one pass: δ̂ = (reference
    operator)⁻¹ r̂ as in :func:`reference_inverse`; ``vector_hat`` (r̂ on
    entry) ← ``scale`` δ̂, the input of the inverse transform, and
    ``total_hat`` ← ``base_hat`` + δ̂, the spectrum of the new displacement."""
    ny, nk = vector_hat.shape[1], vector_hat.shape[2]
    longitudinal_modulus = lam_ref + 2.0 * mu_ref
    for j in range(ny):
        for i in range(nk):
            da, db = _reference_pair(vector_hat[0, j, i], vector_hat[1, j, i], kxd[i], kyd[j],
                                     inverse_k2[j, i], mass, longitudinal_modulus, mu_ref)
            vector_hat[0, j, i] = scale * da
            vector_hat[1, j, i] = scale * db
            total_hat[0, j, i] = base_hat[0, j, i] + da
            total_hat[1, j, i] = base_hat[1, j, i] + db


@_jit
def advective_change(increment, grad_rho, grad_psi):
    """max over the grid of |δ·∇ρ| and |δ·∇ψ| (NaN propagates)."""
    ny, nx = grad_rho.shape[1], grad_rho.shape[2]
    largest = 0.0
    for j in range(ny):
        for i in range(nx):
            dx = increment[0, j, i]
            dy = increment[1, j, i]
            a = abs(dx * grad_rho[0, j, i] + dy * grad_rho[1, j, i])
            b = abs(dx * grad_psi[0, j, i] + dy * grad_psi[1, j, i])
            if a != a or b != b:
                return np.nan
            if a > largest:
                largest = a
            if b > largest:
                largest = b
    return largest


@_jit
def phase_explicit(phi, grad, hessian, velocity, diffusion, well_depth, stabilisation,
                   gradient_floor, out):
    """N + Sφ with N = D (n·H·n − Δφ) − c g'(φ) − v·∇φ,
    n·H·n = (φx² φxx + φy² φyy + 2 φx φy φxy)/(|∇φ|² + floor),
    g'(φ) = 2φ(1 − φ)(1 − 2φ). Returns max |v·∇φ| over the grid (NaN if
    any of it is NaN), the advective change per unit time."""
    ny, nx = phi.shape
    largest = 0.0
    nan = False
    for j in range(ny):
        for i in range(nx):
            gx = grad[0, j, i]
            gy = grad[1, j, i]
            hxx = hessian[0, j, i]
            hyy = hessian[1, j, i]
            hxy = hessian[2, j, i]
            gx2 = gx * gx
            gy2 = gy * gy
            normal = (gx2 * hxx + gy2 * hyy + 2.0 * gx * gy * hxy) / (gx2 + gy2 + gradient_floor)
            p = phi[j, i]
            well = 2.0 * p * (1.0 - p) * (1.0 - 2.0 * p)
            advection = velocity[0, j, i] * gx + velocity[1, j, i] * gy
            out[j, i] = (diffusion * (normal - hxx - hyy) - well_depth * well - advection
                         + stabilisation * p)
            a = abs(advection)
            if a > largest:
                largest = a
            elif a != a:
                nan = True
    return np.nan if nan else largest


@_jit
def advection(velocity, grad, out):
    """out = −v·∇φ, the advective rate of change of a phase field."""
    ny, nx = out.shape
    for j in range(ny):
        for i in range(nx):
            out[j, i] = -(velocity[0, j, i] * grad[0, j, i] + velocity[1, j, i]
                          * grad[1, j, i])


@_jit
def undamp_advection(explicit_hat, advection_hat, phi_hat, previous_hat, extrapolated_hat,
                     current_weight, previous_weight, diagonal, stabilisation, diffusion,
                     kx, ky):
    """Ê += (S + D|k|²)(φ̂_T − φ̂*) in place, φ̂_T = (a φ̂ − b φ̂_prev + Â)/c the
    phase fields carried by the advection Â alone (the scheme's own explicit
    transport), φ̂* those the stabilisation is centred on (the extrapolated
    fields; φ̂ for backward Euler, where b = 0): :func:`phase_update` then
    stabilises around φ_T, so that its φ̂⁺ keeps the transport undamped
    (backward Euler: it gains Â/c instead of Â/(c + S + D|k|²))."""
    m, ny, nk = explicit_hat.shape
    inverse = 1.0 / diagonal
    history = previous_weight != 0.0
    for j in range(ny):
        ky2 = ky[j] * ky[j]
        for i in range(nk):
            factor = stabilisation + diffusion * (kx[i] * kx[i] + ky2)
            for f in range(m):
                carried = current_weight * phi_hat[f, j, i] + advection_hat[f, j, i]
                if history:
                    carried -= previous_weight * previous_hat[f, j, i]
                explicit_hat[f, j, i] += factor * (carried * inverse - extrapolated_hat[f, j, i])


@_jit
def phase_update(phi_hat, previous_hat, explicit_hat, current_weight, previous_weight,
                 diagonal, stabilisation, diffusion, kx, ky, scale, kept, scaled):
    """φ̂⁺ = (a φ̂ − b φ̂_prev + Ê)/(c + S + D|k|²) for a stack of fields into
    ``kept``, and ``scale`` φ̂⁺ into ``scaled`` (the input of the inverse
    transform, which destroys it; ``scale`` is its 1/N). ``scaled`` may be
    ``explicit_hat`` itself. Backward Euler: a = c = 1/Δt, b = 0
    (``previous_hat`` is then not read); variable-step BDF2: a = (1+ω)/Δt,
    b = ω²/((1+ω)Δt), c = (1+2ω)/((1+ω)Δt).

    Returns True when every scaled coefficient is finite with
    |Re| + |Im| ≤ 10³⁰⁰ scale: the inverse transform (N terms) is then finite
    everywhere, so the real field need not be checked again."""
    m, ny, nk = explicit_hat.shape
    bound = 1e300 * scale
    finite = True
    history = previous_weight != 0.0
    for j in range(ny):
        ky2 = ky[j] * ky[j]
        for i in range(nk):
            symbol = 1.0 / (diagonal + stabilisation + diffusion * (kx[i] * kx[i] + ky2))
            for f in range(m):
                value = phi_hat[f, j, i] * current_weight + explicit_hat[f, j, i]
                if history:
                    value -= previous_weight * previous_hat[f, j, i]
                value *= symbol
                kept[f, j, i] = value
                value = value * scale
                scaled[f, j, i] = value
                if not abs(value.real) + abs(value.imag) <= bound:
                    finite = False
    return finite


@_jit
def extrapolate(rho, psi, previous, omega, out):
    """out = (1 + ω)(ρ, ψ) − ω ``previous``: the phase fields extrapolated
    linearly to the end of a step ω times as long as the last one."""
    ny, nx = rho.shape
    a = 1.0 + omega
    for j in range(ny):
        for i in range(nx):
            out[0, j, i] = a * rho[j, i] - omega * previous[0, j, i]
            out[1, j, i] = a * psi[j, i] - omega * previous[1, j, i]


@_jit
def bdf2_rate(rho, increment, previous_velocity, a, b, out):
    """out = a δ − b v_prev, the variable-step BDF2 derivative u̇⁺ (a =
    (1+2ω)/((1+ω)Δt), b = ω/(1+ω); backward Euler: a = 1/Δt, b = 0);
    returns Σ ρ² |out|², the squared ρ-weighted norm."""
    ny, nx = rho.shape
    total = 0.0
    for j in range(ny):
        for i in range(nx):
            r = rho[j, i]
            x = a * increment[0, j, i] - b * previous_velocity[0, j, i]
            y = a * increment[1, j, i] - b * previous_velocity[1, j, i]
            out[0, j, i] = x
            out[1, j, i] = y
            total += r * r * (x * x + y * y)
    return total


@_jit
def advance_displacement(u, increment, dt, out, velocity):
    """out = u + δ and velocity = δ/Δt in one pass; returns (all finite,
    max |out|)."""
    m, ny, nx = u.shape
    finite = True
    largest = 0.0
    for f in range(m):
        for j in range(ny):
            for i in range(nx):
                d = increment[f, j, i]
                velocity[f, j, i] = d / dt
                value = u[f, j, i] + d
                out[f, j, i] = value
                a = abs(value)
                if a > largest:
                    largest = a
                elif not a <= largest:
                    finite = False
    return finite and largest < np.inf, largest


@_jit
def add_product(out, a, b):
    """out += a b (in place; ``a`` a field like ``b``)."""
    flat_o, flat_a, flat_b = out.ravel(), a.ravel(), b.ravel()
    for i in range(flat_o.size):
        flat_o[i] += flat_a[i] * flat_b[i]


@_jit
def add_multiple(out, a, b):
    """out += a b (in place; ``a`` a number)."""
    flat_o, flat_b = out.ravel(), b.ravel()
    for i in range(flat_o.size):
        flat_o[i] += a * flat_b[i]


@_jit
def add_complement(out, a, b):
    """out += a (1 − b) (in place; ``a`` a number)."""
    flat_o, flat_b = out.ravel(), b.ravel()
    for i in range(flat_o.size):
        flat_o[i] += a * (1.0 - flat_b[i])


@_jit
def difference_max(increment, velocity, dt):
    """max |δ − Δt v| over the grid (both components)."""
    flat_d, flat_v = increment.ravel(), velocity.ravel()
    largest = 0.0
    for i in range(flat_d.size):
        value = abs(flat_d[i] - dt * flat_v[i])
        if value > largest:
            largest = value
    return largest


# -- conjugate gradients -----------------------------------------------------------


@_jit
def operator_finish(p, divergence, stiffness, mass, out):
    """out = (m + K) p − ∇·(C:ε(p)); returns p·out."""
    m, ny, nx = p.shape
    dot = 0.0
    for f in range(m):
        for j in range(ny):
            for i in range(nx):
                value = (mass + stiffness[j, i]) * p[f, j, i] - divergence[f, j, i]
                out[f, j, i] = value
                dot += p[f, j, i] * value
    return dot


@_jit
def cg_update(increment, residual, p, ap, alpha):
    """δ += α p, r −= α A p (in place); returns r·r."""
    flat_x, flat_r = increment.ravel(), residual.ravel()
    flat_p, flat_ap = p.ravel(), ap.ravel()
    norm = 0.0
    for i in range(flat_r.size):
        flat_x[i] += alpha * flat_p[i]
        value = flat_r[i] - alpha * flat_ap[i]
        flat_r[i] = value
        norm += value * value
    return norm


@_jit
def jacobi_add(jacobi, residual, z, jacobi_residual):
    """jr = J r, z += jr (in place); returns r·z."""
    flat_j, flat_r = jacobi.ravel(), residual.ravel()
    flat_z, flat_jr = z.ravel(), jacobi_residual.ravel()
    dot = 0.0
    for i in range(flat_r.size):
        value = flat_j[i] * flat_r[i]
        flat_jr[i] = value
        flat_z[i] += value
        dot += flat_r[i] * flat_z[i]
    return dot


@_jit
def dot(a, b):
    """Σ a b over all entries, summed in a fixed order (reproducible in any
    process, unlike a threaded BLAS reduction)."""
    flat_a, flat_b = a.ravel(), b.ravel()
    total = 0.0
    for i in range(flat_a.size):
        total += flat_a[i] * flat_b[i]
    return total


@_jit
def add_scaled(target, source, beta):
    """target ← source + β target (in place), real or complex."""
    flat_t, flat_s = target.ravel(), source.ravel()
    for i in range(flat_t.size):
        flat_t[i] = flat_s[i] + beta * flat_t[i]


# -- axial symmetry ----------------------------------------------------------------


@_jit
def axisymmetric_stress(strain, u_r, inverse_r, mu, lam, active, stress, hoop):
    """Stress of the (r, z) grid from the real strain (ε_rr, ε_zz, ε_rz) and
    u_r: σ_rr, σ_zz, σ_rz into ``stress`` and the terms of ∇·σ that are not
    derivatives, (σ_rr − σ_θθ)/r and σ_rz/r, into ``hoop``, with
    ε_θθ = u_r/r, σ = 2με + (λ tr ε + s) 1 and tr ε = ε_rr + ε_zz + ε_θθ.
    ``inverse_r`` is 1/r of the columns (signed: the grid mirrors r)."""
    ny, nx = mu.shape
    for j in range(ny):
        for i in range(nx):
            inv = inverse_r[i]
            err = strain[0, j, i]
            ezz = strain[1, j, i]
            ett = u_r[j, i] * inv
            m2 = 2.0 * mu[j, i]
            isotropic = lam[j, i] * (err + ezz + ett) + active[j, i]
            srr = m2 * err + isotropic
            srz = m2 * strain[2, j, i]
            stress[0, j, i] = srr
            stress[1, j, i] = m2 * ezz + isotropic
            stress[2, j, i] = srz
            hoop[0, j, i] = (srr - (m2 * ett + isotropic)) * inv
            hoop[1, j, i] = srz * inv
