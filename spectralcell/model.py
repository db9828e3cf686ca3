"""The two-phase-field cell model: the explicit right-hand side N and the
implicit linear operator L of the semi-implicit split.

Mechanics (MODEL.md): ξ ∂t u = ∇·Σ + F_tot with

    Σ = [h(ρ) − h(ψ)] σ^C + h(ψ) σ^N + [h(ρ) − f h(ψ)] σ0 d 1,
    F_tot = Σ_i F_i − γ (1 − h(ρ)) u.

Writing the u-linear forces as −K(x) u, the mechanics is linear in u for
frozen phase fields:

    ξ ∂t u = −A'(ρ, ψ) u + b(ρ, ψ),   A' u = K u − ∇·(C(x) : ε(u)),
    b = ∇·Σ_act + Σ_i F_i^explicit.

A' is symmetric positive semi-definite. Its constant-coefficient version
A'_ref (moduli λ_ref, μ_ref, spring K_ref) is diagonal in Fourier space (a
2×2 block per wavevector), which is what the steppers invert.

Phase fields, φ ∈ {ρ, ψ}:

    ∂t φ = D Δφ + D (n·H·n − Δφ) − c g'(φ) − v·∇φ,

where D κ|∇φ| = D (n·H·n − Δφ) is the curvature compensation in its stable
Hessian form (n = ∇φ/|∇φ|, H the Hessian) and v = ∂t u the material
velocity. D Δφ is the implicit part L, the rest the explicit part N.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernels, operators
from .fft import FFTEngine
from .forces import ForceTerm, Suppression
from .geometry import Geometry
from .grid import Grid
from .params import Cell, Numerics


def interpolation(phi):
    """h(φ) = φ²(3 − 2φ)."""
    return phi * phi * (3.0 - 2.0 * phi)


def interpolation_derivative(phi):
    """h'(φ) = 6φ(1 − φ)."""
    return 6.0 * phi * (1.0 - phi)


def double_well_derivative(phi):
    """g'(φ) = 2φ(1 − φ)(1 − 2φ) of g(φ) = φ²(1 − φ)²."""
    return 2.0 * phi * (1.0 - phi) * (1.0 - 2.0 * phi)


@dataclass
class Fields:
    """Phase fields and what the force terms and the mechanics need of them.

    ``hats`` is the ``(2, ny, nx//2+1)`` stack of ρ̂, ψ̂; gradients are
    ``(2, ny, nx)`` arrays (x, y components), 1/µm; the Hessians
    ``(3, ny, nx)`` arrays ``(xx, yy, xy)``, 1/µm²; ``h_rho``, ``h_psi`` the
    interpolations h(ρ), h(ψ).
    """

    rho: np.ndarray
    psi: np.ndarray
    hats: np.ndarray
    grad_rho: np.ndarray
    grad_psi: np.ndarray
    hessian_rho: np.ndarray
    hessian_psi: np.ndarray
    _h_rho: np.ndarray = None
    _h_psi: np.ndarray = None
    #: 1/r of the grid columns in axial symmetry (signed, shape (nx,)); None
    #: in the plane geometries
    inverse_radius: np.ndarray | None = None

    @property
    def h_rho(self):
        """h(ρ), computed on first use (Model.mechanics sets it from its kernel)."""
        if self._h_rho is None:
            self._h_rho = interpolation(self.rho)
        return self._h_rho

    @h_rho.setter
    def h_rho(self, value):
        self._h_rho = value

    @property
    def h_psi(self):
        """h(ψ)."""
        if self._h_psi is None:
            self._h_psi = interpolation(self.psi)
        return self._h_psi

    @h_psi.setter
    def h_psi(self, value):
        self._h_psi = value

    @property
    def rho_hat(self):
        return self.hats[0]

    @property
    def psi_hat(self):
        return self.hats[1]


@dataclass
class InterfaceFields:
    """ρ and ∇ρ only (:meth:`Model.interface_fields`)."""

    rho: np.ndarray
    grad_rho: np.ndarray


@dataclass
class Mechanics:
    """Coefficient fields of the mechanics for frozen phase fields.

    ``shear_modulus`` μ(x) and ``lame_lambda`` λ(x) in nN/µm (plane stress),
    ``stiffness`` K(x) in nN/µm³, ``active_stress`` s(x) = [h(ρ) − f h(ψ)] σ0 d
    in nN/µm, ``explicit_force`` the u-independent force density or None.
    """

    shear_modulus: np.ndarray
    lame_lambda: np.ndarray
    stiffness: np.ndarray
    active_stress: np.ndarray
    explicit_force: np.ndarray | None


class Model:
    """Geometry + materials + active stress + force terms on a grid.

    Parameters
    ----------
    grid : Grid
    cell : Cell
        Materials and phase-field parameters.
    geometry : Geometry
    forces : list of ForceTerm
        The terms of F; a :class:`~spectralcell.forces.Suppression` with
        ``cell.suppression`` is added unless one is given.
    numerics : Numerics
        Used for the FFT engine choice.
    """

    def __init__(self, grid: Grid, cell: Cell, geometry: Geometry, forces=(),
                 numerics: Numerics | None = None):
        numerics = numerics or Numerics()
        self.grid, self.cell, self.geometry = grid, cell, geometry
        self.forces = list(forces)
        for term in self.forces:
            if not isinstance(term, ForceTerm):
                raise TypeError(f"forces entry {term!r} is not a ForceTerm")
        if not any(isinstance(term, Suppression) for term in self.forces):
            self.forces.append(Suppression(cell.suppression))
        self.fft = FFTEngine(grid.shape, numerics.fft_backend, numerics.fft_threads)
        self.lame_cytoplasm = geometry.lame(cell.cytoplasm, cell.thickness)
        self.lame_nucleus = geometry.lame(cell.nucleus, cell.thickness)
        self.active_stress_scale = cell.active_stress * (
            cell.thickness if geometry.name == "plane-stress" else 1.0)
        # regularisation of |∇φ| in n = ∇φ/|∇φ|, 1/µm²
        self._gradient_floor = (1e-6 / cell.interface_width) ** 2
        # 1D wavenumbers for the kernels
        self._kx = np.ascontiguousarray(grid.kx[0])
        self._ky = np.ascontiguousarray(grid.ky[:, 0])
        self._kxd = np.ascontiguousarray(grid.kx_derivative[0])
        self._kyd = np.ascontiguousarray(grid.ky_derivative[:, 0])
        # 1/|k|² of the first-derivative wavenumbers (0 where k = 0), for the
        # branch-free reference inverse
        k2 = self._kyd[:, None] ** 2 + self._kxd[None, :] ** 2
        self._inverse_k2 = np.divide(1.0, k2, out=np.zeros_like(k2), where=k2 > 0)
        self._zeros = np.zeros(grid.shape)
        self.axisymmetric = bool(geometry.axisymmetric)
        if self.axisymmetric:
            radius = np.ascontiguousarray(geometry.radius(grid), dtype=float)
            self._inverse_r = 1.0 / radius
            self._abs_r = np.abs(radius)
        else:
            self._inverse_r = self._abs_r = None

    def __repr__(self):
        forces = ", ".join(type(f).__name__ for f in self.forces)
        return (f"Model({self.geometry.name}, {self.grid!r}, E_C = "
                f"{self.cell.cytoplasm.youngs_modulus:g} kPa, E_N = "
                f"{self.cell.nucleus.youngs_modulus:g} kPa, forces: {forces})")

    def step_limit(self) -> float:
        """Largest stable time step of the explicitly treated force terms, s
        (∞ when none limits it)."""
        return min((term.step_limit(self.cell, self.grid) for term in self.forces),
                   default=float("inf"))

    def set_time(self, time: float):
        """Bring time-dependent force terms (moving plates) to ``time``, s."""
        for term in self.forces:
            term.at_time(time)

    # -- phase fields ------------------------------------------------------
    def fields(self, rho, psi, hats=None) -> Fields:
        """Transforms and derivatives of the phase fields (2 + 10 FFTs).

        ``hats``, the stack (ρ̂, ψ̂) when the caller has it, saves the 2
        forward transforms.
        """
        fft = self.fft
        if hats is None:
            stack = fft.empty_real((2,))
            stack[0], stack[1] = rho, psi
            rho, psi = stack
            hats = fft.forward(stack)
        kx, ky, kxd, kyd, scale = self._kx, self._ky, self._kxd, self._kyd, fft.inverse_scale

        def fill(index, out):
            field, which = kernels.PHASE_DERIVATIVES[index]
            kernels.derivative_hat(hats[field], which, kx, ky, kxd, kyd, scale, out)

        derivatives = fft.inverse_each(10, fill)
        return Fields(rho, psi, hats, derivatives[0:2], derivatives[2:4],
                      derivatives[4:7], derivatives[7:10], inverse_radius=self._inverse_r)

    def curvature_compensation(self, grad, hessian):
        """n·H·n − Δφ = κ|∇φ| (1/µm²), n = ∇φ/|∇φ| regularised where ∇φ ≈ 0."""
        gx, gy = grad
        gx2, gy2 = gx * gx, gy * gy
        normal_second = (gx2 * hessian[0] + gy2 * hessian[1] + 2.0 * gx * gy * hessian[2]) / (
            gx2 + gy2 + self._gradient_floor)
        return normal_second - hessian[0] - hessian[1]

    def phase_field_explicit(self, phi, grad, hessian, velocity):
        """Explicit part N of ∂t φ, 1/s.

        N = D (n·H·n − Δφ) − c g'(φ) − v·∇φ.
        """
        cell = self.cell
        advection = velocity[0] * grad[0] + velocity[1] * grad[1]
        return (cell.diffusion * self.curvature_compensation(grad, hessian)
                - cell.well_depth * double_well_derivative(phi) - advection)

    # -- mechanics ---------------------------------------------------------
    def mechanics(self, fields: Fields) -> Mechanics:
        """Coefficient fields of the mechanics for the current phase fields."""
        shape = self.grid.shape
        (lam_c, mu_c), (lam_n, mu_n) = self.lame_cytoplasm, self.lame_nucleus
        h_rho, h_psi, mu, lam, active, stiffness = (np.empty(shape) for _ in range(6))
        kernels.mechanics_coefficients(fields.rho, fields.psi, lam_c, mu_c, lam_n, mu_n,
                                       self.cell.nucleus_contraction, self.active_stress_scale,
                                       h_rho, h_psi, mu, lam, active, stiffness)
        fields.h_rho, fields.h_psi = h_rho, h_psi
        explicit = None
        for term in self.forces:
            term.add_stiffness(fields, stiffness)
            f = term.force(fields)
            if f is not None:
                explicit = f if explicit is None else explicit + f
        return Mechanics(mu, lam, stiffness, active, explicit)

    def stress(self, strain, mechanics: Mechanics, active=True):
        """Σ components ``(xx, yy, xy)`` from real strain components.

        σ = 2 μ ε + λ tr(ε) 1, plus the active part s 1 when ``active``.
        """
        mu, lam = mechanics.shear_modulus, mechanics.lame_lambda
        trace_term = lam * (strain[0] + strain[1])
        if active:
            trace_term = trace_term + mechanics.active_stress
        return np.stack([2.0 * mu * strain[0] + trace_term,
                         2.0 * mu * strain[1] + trace_term,
                         2.0 * mu * strain[2]])

    def stress_divergence(self, displacement_hat, mechanics: Mechanics, active=True,
                          displacement=None):
        """∇·Σ(u) in real space from û (8 FFTs) and the real strain used.

        In axial symmetry the real u (``displacement``) is needed too, for
        ε_θθ = u_r/r; the divergence then has the terms (σ_rr − σ_θθ)/r and
        σ_rz/r."""
        fft = self.fft
        kxd, kyd, scale = self._kxd, self._kyd, fft.inverse_scale
        strain = fft.inverse_each(3, lambda component, out: kernels.strain_hat(
            displacement_hat, component, kxd, kyd, scale, out))
        mu, lam = mechanics.shear_modulus, mechanics.lame_lambda
        active_stress = mechanics.active_stress if active else self._zeros
        if self.axisymmetric:
            if displacement is None:
                displacement = fft.inverse(displacement_hat)
            stress, hoop = fft.empty_real((3,)), np.empty((2,) + self.grid.shape)
            kernels.axisymmetric_stress(strain, displacement[0], self._inverse_r, mu, lam,
                                        active_stress, stress, hoop)
            stress_hat = fft.forward(stress)
            divergence = fft.inverse_each(2, lambda component, out: kernels.divergence_hat(
                stress_hat, component, kxd, kyd, scale, out))
            divergence += hoop
            return divergence, strain
        stress_hat = fft.forward_each(3, lambda component, out: kernels.stress_component(
            strain, mu, lam, active_stress, component, out))
        divergence = fft.inverse_each(2, lambda component, out: kernels.divergence_hat(
            stress_hat, component, kxd, kyd, scale, out))
        return divergence, strain

    def force_residual(self, displacement, displacement_hat, fields: Fields,
                       mechanics: Mechanics):
        """Force imbalance r₀ = ∇·Σ + F_tot at u (nN/µm³ in plane stress), i.e.
        ξ ∂t u, and the squared norms Σ(ρ r₀)², Σ(ρ b)² of it and of the
        driving force b (see :meth:`driving_force`)."""
        divergence, _ = self.stress_divergence(displacement_hat, mechanics,
                                               displacement=displacement)
        residual = self.fft.empty_real((2,))
        sums = kernels.force_residual(divergence, mechanics.stiffness, displacement, fields.rho,
                                      fields.psi, fields.grad_rho, fields.grad_psi,
                                      self.cell.nucleus_contraction, self.active_stress_scale,
                                      residual)
        if mechanics.explicit_force is not None:
            residual += mechanics.explicit_force
            drive = self.driving_force(fields, mechanics)
            sums = (float(np.sum((fields.rho * residual) ** 2)),
                    float(np.sum((fields.rho * drive) ** 2)))
        return residual, sums[0], sums[1]

    def driving_force(self, fields: Fields, mechanics: Mechanics):
        """The u-independent force density b = σ0 d (h'(ρ)∇ρ − f h'(ψ)∇ψ) +
        F_explicit (the chain rule of ∇·Σ_act), used to normalise residuals."""
        scale, f = self.active_stress_scale, self.cell.nucleus_contraction
        drive = scale * (interpolation_derivative(fields.rho) * fields.grad_rho
                         - f * interpolation_derivative(fields.psi) * fields.grad_psi)
        if mechanics.explicit_force is not None:
            drive = drive + mechanics.explicit_force
        return drive

    def apply_operator(self, displacement, displacement_hat, mechanics: Mechanics, mass):
        """(mass + K) u − ∇·(C:ε(u)), the implicit mechanics operator A."""
        divergence, _ = self.stress_divergence(displacement_hat, mechanics, active=False,
                                               displacement=displacement)
        return (mass + mechanics.stiffness) * displacement - divergence

    def reference_moduli(self, mechanics: Mechanics, factor: float = 0.55):
        """Constant reference (λ_ref, μ_ref, K_ref) of the Fourier-space operator.

        The constant-reference scheme is stable when the reference is at least
        half the largest real value of each coefficient (then A ≤ 2 A_ref);
        ``factor`` = 0.55 keeps a margin.
        """
        (lam_c, mu_c), (lam_n, mu_n) = self.lame_cytoplasm, self.lame_nucleus
        return (factor * max(lam_c, lam_n, 0.0), factor * max(mu_c, mu_n),
                factor * float(np.max(mechanics.stiffness)))

    def reference_inverse(self, vector_hat, mass, lam_ref, mu_ref, k_ref, overwrite=False):
        """Apply (mass + K_ref − ∇·C_ref:∇)⁻¹ to vector coefficients.

        For isotropic constant moduli the operator at wavevector k is
        m 1 + μ|k|² 1 + (λ + μ) k kᵀ with m = mass + K_ref, whose inverse is
        (1 − k̂k̂ᵀ)/(m + μ|k|²) + k̂k̂ᵀ/(m + (λ + 2μ)|k|²).
        """
        out = vector_hat if overwrite else vector_hat.copy()
        kernels.reference_inverse(out, self._kxd, self._kyd, self._inverse_k2, mass + k_ref,
                                  lam_ref, mu_ref)
        return out

    def interface_fields(self, rho, rho_hat=None) -> "InterfaceFields":
        """ρ and its spectral gradient ∇ρ (3 FFTs, 2 with ``rho_hat``, the
        rfft2 of ρ a state may carry): what the obstacle and suction forces
        need of the phase fields, for diagnostics that evaluate them on a
        state (cheaper than :meth:`fields`)."""
        grid = self.grid
        rho = np.ascontiguousarray(rho, dtype=float)
        if rho_hat is None:
            rho_hat = self.fft.forward(rho)
        gradient = np.stack([self.fft.inverse(1j * grid.kx_derivative * rho_hat),
                             self.fft.inverse(1j * grid.ky_derivative * rho_hat)])
        return InterfaceFields(rho, gradient)

    # -- diagnostics on the model ------------------------------------------
    def stress_trace(self, rho, psi, displacement):
        """tr Σ (in-plane trace, incl. the active part), nN/µm in plane stress;
        in axial symmetry the full trace σ_rr + σ_zz + σ_θθ.

        σ_xx + σ_yy = 2(μ + λ) ∇·u + 2 s for the isotropic σ = 2με + λ tr ε 1 + s 1:
        three FFTs (û and ∇·u), cheap enough for a diagnostic of every step.
        """
        mu, lam, active = self._moduli(rho, psi)
        u_hat = self.fft.forward(displacement)
        divergence = self.fft.inverse(1j * self.grid.kx_derivative * u_hat[0]
                                      + 1j * self.grid.ky_derivative * u_hat[1],
                                      overwrite_input=True)
        if self.axisymmetric:
            # tr Σ = σ_rr + σ_zz + σ_θθ = (2μ + 3λ) tr ε + 3s, tr ε = ∇·u + u_r/r
            trace = divergence + displacement[0] * self._inverse_r
            return (2.0 * mu + 3.0 * lam) * trace + 3.0 * active
        return 2.0 * (mu + lam) * divergence + 2.0 * active

    def _moduli(self, rho, psi):
        """μ(x), λ(x) and the active stress s(x) of the phase fields."""
        shape = self.grid.shape
        (lam_c, mu_c), (lam_n, mu_n) = self.lame_cytoplasm, self.lame_nucleus
        h_rho, h_psi, mu, lam, active, stiffness = (np.empty(shape) for _ in range(6))
        kernels.mechanics_coefficients(np.ascontiguousarray(rho), np.ascontiguousarray(psi),
                                       lam_c, mu_c, lam_n, mu_n, self.cell.nucleus_contraction,
                                       self.active_stress_scale, h_rho, h_psi, mu, lam, active,
                                       stiffness)
        return mu, lam, active

    def strain_energy_density(self, rho, psi, displacement, strain_energies=None):
        """½ σ:ε of the elastic stress σ = C(ρ, ψ):ε (nN/µm in plane stress,
        kPa = nN/µm² in plane strain and axial symmetry), on the grid.

        2W = 2μ (ε_xx² + ε_yy² + 2ε_xy²) + λ (tr ε)², in axial symmetry with
        the hoop strain ε_θθ = u_r/r in both sums. The active stress is left
        out: it is a prescribed load, not stored energy (MODEL.md's
        confinement set-ups have none, where ½∫Σ:ε dV is this). Outside the
        cell the moduli vanish, and so does W. Five FFTs (none with
        ``strain_energies``, the W_C, W_N of :meth:`strain_energy_densities`).
        """
        w_c, w_n = (self.strain_energy_densities(displacement) if strain_energies is None
                    else strain_energies)
        h_rho, h_psi = interpolation(rho), interpolation(psi)
        return (h_rho - h_psi) * w_c + h_psi * w_n

    def strain_energy_densities(self, displacement):
        """The energy densities W_C(ε), W_N(ε) of the cytoplasm's and the
        nucleus' moduli at the strain of ``displacement``, everywhere (see
        :meth:`strain_energy_density`; five FFTs)."""
        displacement = np.ascontiguousarray(displacement, dtype=float)
        u_hat = self.fft.forward(displacement)
        strain = self.fft.inverse(operators.symmetric_gradient(u_hat, self.grid),
                                  overwrite_input=True)
        trace = strain[0] + strain[1]
        squares = strain[0] ** 2 + strain[1] ** 2 + 2.0 * strain[2] ** 2
        if self.axisymmetric:
            hoop = displacement[0] * self._inverse_r
            trace = trace + hoop
            squares = squares + hoop ** 2
        return tuple(mu * squares + 0.5 * lam * trace ** 2
                     for lam, mu in (self.lame_cytoplasm, self.lame_nucleus))

    def interface_power(self, rho, psi, displacement, velocity, hats=None,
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
        :meth:`fields` takes them) and ``strain_energies`` (W_C, W_N of
        :meth:`strain_energy_densities`) save 2 and 5 of them.
        """
        rho = np.ascontiguousarray(rho, dtype=float)
        psi = np.ascontiguousarray(psi, dtype=float)
        w_c, w_n = (self.strain_energy_densities(displacement) if strain_energies is None
                    else strain_energies)
        grid = self.grid
        fields = self.fields(rho, psi, hats)
        diffusion = self.cell.diffusion
        rate_rho = (self.phase_field_explicit(rho, fields.grad_rho, fields.hessian_rho, velocity)
                    + diffusion * (fields.hessian_rho[0] + fields.hessian_rho[1]))
        rate_psi = (self.phase_field_explicit(psi, fields.grad_psi, fields.hessian_psi, velocity)
                    + diffusion * (fields.hessian_psi[0] + fields.hessian_psi[1]))
        u2 = displacement[0] ** 2 + displacement[1] ** 2
        gamma = self.cell.suppression
        density = (interpolation_derivative(rho) * rate_rho * (w_c - 0.5 * gamma * u2)
                   + interpolation_derivative(psi) * rate_psi * (w_n - w_c))
        return self.geometry.integrate(density, grid)

    def strain_energy(self, rho, psi, displacement, strain_energies=None) -> float:
        """E_ε = ½∫σ:ε dV with the geometry's volume element (2πr dr dz in
        axial symmetry): nN·µm (fJ) in axial symmetry and plane stress, nN·µm
        per µm of length in plane strain. See :meth:`strain_energy_density`."""
        density = self.strain_energy_density(rho, psi, displacement, strain_energies)
        return self.geometry.integrate(density, self.grid)
