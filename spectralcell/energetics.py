"""Diagnostics of the model on a state: stress trace, stress divergence,
strain energy, the outside springs' energy and the power of the moving
interfaces.

Pure functions of a :class:`~spectralcell.model.Model` (its moduli,
geometry, grid and FFT engine) and the state's fields; none changes the
model (the definitions: docs/model.md, "Stress trace and energies"). The
geometry forms the strain (the one the time step uses,
:meth:`~spectralcell.geometry.Geometry.strain`), its invariants and the
stress trace, and gives the volume element of the integrals.
"""

from __future__ import annotations

import types

import numpy as np

from . import operators, staggered, staggered_axi
from .model import Mechanics, interpolation, interpolation_derivative, shifted_outward


def moduli(model, rho, psi):
    """μ(x), λ(x) and the active stress s(x) of the phase fields ρ, ψ (nN/µm
    in plane stress, kPa otherwise)."""
    _, _, mu, lam, active, _ = model.coefficients(rho, psi)
    return mu, lam, active


def stress_trace(model, rho, psi, displacement, active=True):
    """tr Σ (in-plane trace, incl. the active part), nN/µm in plane stress;
    in axial symmetry the full trace σ_rr + σ_zz + σ_θθ.

    σ_xx + σ_yy = 2(μ + λ) ∇·u + 2 s for the isotropic σ = 2με + λ tr ε 1 +
    s 1 (:meth:`~spectralcell.geometry.Geometry.stress_trace`): three FFTs
    (û and ∇·u), cheap enough for a diagnostic of every step.

    Parameters
    ----------
    model : Model
    rho, psi : ndarray
        Phase fields, ``(ny, nx)``.
    displacement : ndarray
        u, ``(2, ny, nx)``, µm.
    active : bool
        False: the trace of the elastic part σ = Σ − Σ_act alone (s = 0).
    """
    mu, lam, stress, divergence = _trace_terms(model, rho, psi, displacement)
    if not active:
        stress = np.zeros_like(stress)
    return model.geometry.stress_trace(divergence, displacement, mu, lam, stress, model.grid)


def stress_traces(model, rho, psi, displacement):
    """(tr Σ, tr σ): the trace of the full stress and of its elastic part
    σ = Σ − Σ_act, from one ∇·u (three FFTs; see :func:`stress_trace`)."""
    mu, lam, active, divergence = _trace_terms(model, rho, psi, displacement)
    geometry, grid = model.geometry, model.grid
    return (geometry.stress_trace(divergence, displacement, mu, lam, active, grid),
            geometry.stress_trace(divergence, displacement, mu, lam, np.zeros_like(active),
                                  grid))


def _trace_terms(model, rho, psi, displacement):
    """μ, λ, s and ∇·u of a state (three FFTs)."""
    mu, lam, active = moduli(model, rho, psi)
    u_hat = model.fft.forward(displacement)
    divergence = model.fft.inverse(operators.divergence(u_hat, model.grid),
                                   overwrite_input=True)
    return mu, lam, active, divergence


def stress_divergence(model, rho, psi, displacement, displacement_hat=None):
    """∇·Σ of the full stress Σ = C(ρ, ψ):ε(u) + Σ_act at a state, the
    divergence the time step uses (:meth:`~spectralcell.model.Model.stress_divergence`,
    the model's discretisation): nN/µm² in plane stress, nN/µm³ otherwise,
    ``(2, ny, nx)``. 8 FFTs (10 without ``displacement_hat``, the rfft2 of u
    a state may carry)."""
    rho = np.ascontiguousarray(rho, dtype=float)
    psi = np.ascontiguousarray(psi, dtype=float)
    displacement = np.ascontiguousarray(displacement, dtype=float)
    _, _, mu, lam, active, stiffness = model.coefficients(rho, psi)
    mechanics = Mechanics(mu, lam, stiffness, active, None)
    if getattr(model, "discretisation", "fourier") == "rotated":
        mechanics.corner = model.corner_mechanics(types.SimpleNamespace(rho=rho, psi=psi))
    if displacement_hat is None:
        displacement_hat = model.fft.forward(displacement)
    divergence, _ = model.stress_divergence(displacement_hat, mechanics,
                                            displacement=displacement)
    return divergence


def seed_compression_force(model, rho, psi, displacement, displacement_hat=None) -> float:
    """F_seed = ∫ |∇·Σ| ρ dV over the whole domain: the compression force
    of the source's readings (docs/model.md, "The source's readings"), nN in axial
    symmetry, nN/µm (per length) in plane strain.

    |∇·Σ| is the length of the vector ∇·Σ (:func:`stress_divergence`), the
    integral over both plates' contacts together, with the geometry's
    volume element. In mechanical equilibrium ∇·Σ = −F_tot, so F_seed =
    ∫ ρ |F_tot| dV, the ρ-weighted magnitude of the forces that hold the
    cell (the plates' excluded-volume force and the suppression springs).
    """
    divergence = stress_divergence(model, rho, psi, displacement, displacement_hat)
    magnitude = np.sqrt(divergence[0] ** 2 + divergence[1] ** 2)
    return model.geometry.integrate(magnitude * rho, model.grid)


def suppression_energy(model, rho, displacement, volume_weight=None) -> float:
    """E_γ = ½∫γ(1 − h(ρ))|u|² dV, the energy stored in the suppression
    springs (docs/model.md, "Stress trace and energies"), in the unit of
    :func:`strain_energy`; γ = ``model.cell.suppression``.
    ``volume_weight``, the geometry's
    (:meth:`~spectralcell.geometry.Geometry.volume_weight`), saves making it."""
    weight = (model.geometry.volume_weight(model.grid) if volume_weight is None
              else volume_weight)
    u2 = displacement[0] ** 2 + displacement[1] ** 2
    if model.cell.interface_model == "second-order":
        rho = shifted_outward(rho)
    return 0.5 * model.cell.suppression * float(np.sum((1.0 - interpolation(rho)) * u2 *
                                                       weight))


def _rotated(model) -> bool:
    return getattr(model, "discretisation", "fourier") == "rotated"


def _at_corners(field):
    """The 4-point average of a grid field: its value at the cell corners."""
    out = np.empty_like(field)
    staggered.corner_average(np.ascontiguousarray(field, dtype=float), out)
    return out


def strain_energy_densities(model, displacement):
    """The energy densities W_C(ε), W_N(ε) of the cytoplasm's and the
    nucleus' moduli at the strain of ``displacement`` (µm, ``(2, ny, nx)``),
    everywhere: W = μ ε:ε + ½λ (tr ε)² (see :func:`strain_energy_density`;
    five FFTs). With the rotated discretisation, at the cell corners from
    the corner strain (no FFT), so that the energy is the one its
    dynamics dissipates (docs/model.md, "The rotated discretisation")."""
    trace, squares = _strain_invariants(model, displacement)
    return tuple(mu * squares + 0.5 * lam * trace ** 2
                 for lam, mu in (model.lame_cytoplasm, model.lame_nucleus))


def strain_energy_density(model, rho, psi, displacement, strain_energies=None):
    """½ σ:ε of the elastic stress σ = C(ρ, ψ):ε (nN/µm in plane stress,
    kPa = nN/µm² in plane strain and axial symmetry), on the grid.

    2W = 2μ (ε_xx² + ε_yy² + 2ε_xy²) + λ (tr ε)², in axial symmetry with
    the hoop strain ε_θθ = u_r/r in both sums. The active stress is left
    out: it is a prescribed load, not stored energy (the confinement
    set-ups have none, where ½∫Σ:ε dV is this). Outside the cell the moduli vanish, and
    so does W. Five FFTs (none with ``strain_energies``, the W_C, W_N of
    :func:`strain_energy_densities`).
    """
    if _rotated(model):  # the corners' energy, with the corners' moduli
        rho, psi = _at_corners(rho), _at_corners(psi)
    if model.cell.interface_model != "seed":
        # moduli that are not a mixture of the two compartments' by h
        return _energy_of_moduli(model, rho, psi, displacement)
    w_c, w_n = (strain_energy_densities(model, displacement) if strain_energies is None
                else strain_energies)
    h_rho, h_psi = interpolation(rho), interpolation(psi)
    return (h_rho - h_psi) * w_c + h_psi * w_n


def _energy_of_moduli(model, rho, psi, displacement):
    """μ ε:ε + ½λ(tr ε)² with the model's moduli of ρ, ψ (at the corners
    with the rotated discretisation: ρ, ψ given there)."""
    _, _, mu, lam, _, _ = model.coefficients(rho, psi)
    trace, squares = _strain_invariants(model, displacement)
    return mu * squares + 0.5 * lam * trace ** 2


def _strain_invariants(model, displacement):
    """tr ε and ε:ε of ``displacement`` with the model's discretisation (at
    the corners with the rotated one, no FFT; spectral: five FFTs)."""
    displacement = np.ascontiguousarray(displacement, dtype=float)
    geometry, grid = model.geometry, model.grid
    if _rotated(model) and geometry.axisymmetric:
        # (ε_rr, ε_zz, ε_rz, ε_θθ) at the corners, the hoop strain averaged
        # there; ε:ε carries the stencil's hourglass term ½η|q|² (its energy
        # is μ η |q|²/2 of the corner, staggered_axi.HOURGLASS)
        strain = np.empty((6,) + grid.shape)
        staggered_axi.corner_strain(displacement, grid.inverse_x, grid.dx, grid.dy, strain)
        return (strain[0] + strain[1] + strain[3],
                strain[0] ** 2 + strain[1] ** 2 + 2.0 * strain[2] ** 2 + strain[3] ** 2
                + 0.5 * staggered_axi.HOURGLASS * (strain[4] ** 2 + strain[5] ** 2))
    if _rotated(model):
        strain = np.empty((3,) + grid.shape)
        staggered.corner_strain(displacement, grid.dx, grid.dy, strain)
    else:
        strain = geometry.strain(model.fft, grid, model.fft.forward(displacement))
    return geometry.strain_invariants(strain, displacement, grid)


def interface_power(model, rho, psi, displacement, velocity, hats=None,
                    strain_energies=None) -> float:
    """Rate at which the moving interfaces change the stored energy, at
    fixed u (nN·µm/s in axial symmetry).

    The stored energy 𝓔 = ∫ [(h(ρ) − h(ψ)) W_C + h(ψ) W_N + ½γ(1 −
    h(ρ))|u|²] dV depends on the phase fields too, so along the model's
    dynamics d𝓔/dt = −∫ξ|∂t u|² dV + P with

        P = ∫ [h'(ρ) ∂t ρ (W_C − ½γ|u|²) + h'(ψ) ∂t ψ (W_N − W_C)] dV

    (the first part is ∫ (∂W/∂ε : ε̇ + γ(1 − h)u·u̇) = −∫(∇·σ + F_tot)·u̇
    after an integration by parts on the periodic grid, with no other
    force). ∂t φ is the right-hand side of the phase-field equation at
    the state, D n·H·n − c g'(φ) − v·∇φ (the form the stepper
    integrates), with v = ``velocity``, the material velocity of the
    step that made the state; P Δt then agrees with the exact change of
    the stored energy over a step at fixed u, 𝓔(u⁺; ρ⁺, ψ⁺) − 𝓔(u⁺; ρ,
    ψ), to 10⁻⁴ of 𝓔 over a relaxation (docs/validation.md, set-up 6).
    The advection alone is not enough: the profiles' own relaxation
    carries most of P after a compression. 17 FFTs; ``hats`` (ρ̂, ψ̂, as
    :meth:`~spectralcell.model.Model.fields` takes them) and
    ``strain_energies`` (W_C, W_N of :func:`strain_energy_densities`) save
    2 and 5 of them.
    """
    if model.cell.interface_model != "seed":
        raise NotImplementedError(
            f"the interfaces' power of interface_model = {model.cell.interface_model!r} is not "
            "implemented (its stored energy is not the seed's mixture of W_C and W_N)")
    rho = np.ascontiguousarray(rho, dtype=float)
    psi = np.ascontiguousarray(psi, dtype=float)
    w_c, w_n = (strain_energy_densities(model, displacement) if strain_energies is None
                else strain_energies)
    fields = model.fields(rho, psi, hats)
    rate_rho = _phase_rate(model, rho, fields.grad_rho, fields.hessian_rho, velocity)
    rate_psi = _phase_rate(model, psi, fields.grad_psi, fields.hessian_psi, velocity)
    u2 = displacement[0] ** 2 + displacement[1] ** 2
    gamma = model.cell.suppression
    if _rotated(model):
        # the springs are the points', the corner energy depends on the
        # corners' averaged phase fields (and has the corners' weights)
        springs = -interpolation_derivative(rho) * rate_rho * 0.5 * gamma * u2
        rho, psi = _at_corners(rho), _at_corners(psi)
        rate_rho, rate_psi = _at_corners(rate_rho), _at_corners(rate_psi)
        elastic = (interpolation_derivative(rho) * rate_rho * w_c
                   + interpolation_derivative(psi) * rate_psi * (w_n - w_c))
        return (model.geometry.integrate(springs, model.grid)
                + _corner_integral(model, elastic))
    else:
        density = (interpolation_derivative(rho) * rate_rho * (w_c - 0.5 * gamma * u2)
                   + interpolation_derivative(psi) * rate_psi * (w_n - w_c))
    return model.geometry.integrate(density, model.grid)


def _phase_rate(model, phi, grad, hessian, velocity):
    """∂t φ = N + D Δφ, the right-hand side of the phase-field equation, 1/s."""
    return (model.phase_field_explicit(phi, grad, hessian, velocity)
            + model.cell.diffusion * (hessian[0] + hessian[1]))


def strain_energy(model, rho, psi, displacement, strain_energies=None) -> float:
    """E_ε = ½∫σ:ε dV with the geometry's volume element (2πr dr dz in
    axial symmetry): nN·µm (fJ) in axial symmetry and plane stress, nN·µm
    per µm of length in plane strain. See :func:`strain_energy_density`."""
    density = strain_energy_density(model, rho, psi, displacement, strain_energies)
    if _rotated(model):
        return _corner_integral(model, density)
    return model.geometry.integrate(density, model.grid)


def _corner_integral(model, density) -> float:
    """Σ_c W_c density(c): the integral of a field at the cell corners with
    the corners' weights (:meth:`~spectralcell.geometry.Geometry.corner_weight`;
    the grid cell's area in the plane, π|r_c|ΔrΔz in axial symmetry)."""
    return float(np.sum(density * model.geometry.corner_weight(model.grid)))
