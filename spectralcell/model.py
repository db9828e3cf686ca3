"""The two-phase-field cell model: the explicit right-hand side N and the
implicit linear operator L of the semi-implicit split.

Mechanics (docs/model.md, "Mechanics: stress and force balance"): ξ ∂t u = ∇·Σ + F_tot with

    Σ = [h(ρ) − h(ψ)] σ^C + h(ψ) σ^N + [h(ρ) − f h(ψ)] σ0 d 1,
    F_tot = Σ_i F_i − γ (1 − h(ρ)) u.

Writing the u-linear forces as −K(x) u, the mechanics is linear in u for
frozen phase fields:

    ξ ∂t u = −A'(ρ, ψ) u + b(ρ, ψ),   A' u = K u − ∇·(C(x) : ε(u)),
    b = ∇·Σ_act + Σ_i F_i^explicit.

A' is symmetric positive semi-definite. Its constant-coefficient version
A'_ref (moduli λ_ref, μ_ref, spring K_ref) is diagonal in Fourier space (a
2×2 block per wavevector), which is what the steppers invert.

Phase fields, φ ∈ {ρ, ψ} (docs/model.md, "Phase-field equation"):

    ∂t φ = D Δφ + D (n·H·n − Δφ) − c g'(φ) − v·∇φ,

where D κ|∇φ| = D (n·H·n − Δφ) is the curvature compensation in its stable
Hessian form (n = ∇φ/|∇φ|, H the Hessian) and v = ∂t u the material
velocity. D Δφ is the implicit part L, the rest the explicit part N.

The geometry (:mod:`spectralcell.geometry`) forms the strain, the stress
divergence and the volume element; the grid holds the wavenumbers and the
FFT engine. Diagnostics of a state (stress trace, strain energy, interface
power) live in :mod:`spectralcell.energetics`; the methods of that name here
delegate to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import kernels, staggered, staggered_axi
from .forces import ForceTerm, Suppression
from .geometry import Geometry, normal_curvature
from .grid import Grid
from .params import Cell, Numerics


def interpolation(phi):
    """h(φ) = φ²(3 − 2φ)."""
    return phi * phi * (3.0 - 2.0 * phi)


def interpolation_derivative(phi):
    """h'(φ) = 6φ(1 − φ)."""
    return 6.0 * phi * (1.0 - phi)


def adhesion_interpolation(rho):
    """a(ρ) = h(ρ) + A ρ³(1 − ρ)²(ρ − 3/5), A = 47.613: the adhesion weight
    of the ``"second-order"`` interface model. Across the tanh profile its
    first moment is the sharp edge's and the w² term of the adhered disk's
    edge displacement cancels (docs/model.md, "The second-order interface
    model"); 0 ≤ a ≤ 1.105 on [0, 1]."""
    return interpolation(rho) + ADHESION_CORRECTION * rho ** 3 * (1.0 - rho) ** 2 * (rho - 0.6)


#: A of :func:`adhesion_interpolation`
ADHESION_CORRECTION = 47.613


def shifted_outward(rho, widths: float = 4.0):
    """ρ̃ = ρ e^{2n}/(ρ e^{2n} + 1 − ρ), n = ``widths``: for the profile
    ½[1 + tanh(s/w)] exactly the profile moved n·w outward (ρ̃(s) =
    ρ(s + n w)); ρ is clipped to [0, 1] first. The suppression spring of
    the ``"second-order"`` interface model acts where h(ρ̃) < 1."""
    rho = np.clip(rho, 0.0, 1.0)
    factor = np.exp(2.0 * widths)
    return rho * factor / (rho * factor + 1.0 - rho)


def double_well_derivative(phi):
    """g'(φ) = 2φ(1 − φ)(1 − 2φ) of g(φ) = φ²(1 − φ)²."""
    return 2.0 * phi * (1.0 - phi) * (1.0 - 2.0 * phi)


@dataclass
class Fields:
    """Phase fields and what the force terms and the mechanics need of them.

    ``hats`` is the ``(2, ny, nx//2+1)`` stack of ρ̂, ψ̂; gradients are
    ``(2, ny, nx)`` arrays (x, y components), 1/µm; the Hessians
    ``(3, ny, nx)`` arrays ``(xx, yy, xy)``, 1/µm²; ``h_rho``, ``h_psi`` the
    interpolations h(ρ), h(ψ); ``geometry`` and ``grid`` those of the model
    (force terms ask the geometry for curvatures).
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
    geometry: Geometry | None = None
    grid: Grid | None = None
    #: the adhesion's weight where the interface model has its own (else h(ρ))
    _adhesion_weight: np.ndarray = None
    #: the h in the suppression's 1 − h where the interface model has its own
    _suppression_h: np.ndarray = None

    @property
    def adhesion_weight(self):
        """The weight of the adhesion Y: h(ρ), or the interface model's."""
        return self.h_rho if self._adhesion_weight is None else self._adhesion_weight

    @property
    def suppression_h(self):
        """h of the suppression spring γ(1 − h): h(ρ), or the interface model's."""
        return self.h_rho if self._suppression_h is None else self._suppression_h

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
    geometry: Geometry | None = None
    grid: Grid | None = None


@dataclass
class Mechanics:
    """Coefficient fields of the mechanics for frozen phase fields.

    ``shear_modulus`` μ(x) and ``lame_lambda`` λ(x) in nN/µm (plane stress),
    ``stiffness`` K(x) in nN/µm³, ``active_stress`` s(x) = [h(ρ) − f h(ψ)] σ0 d
    in nN/µm, ``explicit_force`` the u-independent force density or None;
    ``corner`` the moduli and active stress at the cell corners
    (:class:`~spectralcell.staggered.CornerMechanics`) with the rotated
    discretisation, else None.
    """

    shear_modulus: np.ndarray
    lame_lambda: np.ndarray
    stiffness: np.ndarray
    active_stress: np.ndarray
    explicit_force: np.ndarray | None
    corner: staggered.CornerMechanics | None = None
    #: the part of ``stiffness`` that acts on a step's increment only
    #: (:meth:`spectralcell.forces.ForceTerm.increment_stiffness`), or None
    increment_stiffness: np.ndarray | None = None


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
        Used for the FFT engine choice and the mechanics' discretisation
        (``Numerics.discretisation``: spectral derivatives, or the rotated
        staggered differences of :mod:`spectralcell.staggered`).
    """

    def __init__(self, grid: Grid, cell: Cell, geometry: Geometry, forces=(),
                 numerics: Numerics | None = None):
        numerics = numerics or Numerics()
        self.grid, self.cell = grid, cell
        self.forces = list(forces)
        for term in self.forces:
            if not isinstance(term, ForceTerm):
                raise TypeError(f"forces entry {term!r} is not a ForceTerm")
        if not any(isinstance(term, Suppression) for term in self.forces):
            self.forces.append(Suppression(cell.suppression))
        self.fft = grid.fft_engine(numerics.fft_backend, numerics.fft_threads)
        #: the discretisation of the mechanics ("auto" resolved)
        self.discretisation = numerics.discretisation
        if self.discretisation == "auto":
            # rotated in axial symmetry (no stagnating inner solve, the same
            # readings), spectral in the plane (docs/model.md, "Choosing it")
            self.discretisation = "rotated" if geometry.axisymmetric else "fourier"
        # axial symmetry has a variant of its geometry for the rotated stencil
        self.geometry = geometry = geometry.for_discretisation(self.discretisation)
        self.lame_cytoplasm = geometry.lame(cell.cytoplasm, cell.thickness)
        self.lame_nucleus = geometry.lame(cell.nucleus, cell.thickness)
        self.active_stress_scale = cell.active_stress * geometry.stress_thickness(cell.thickness)
        # regularisation of |∇φ| in n = ∇φ/|∇φ|, 1/µm²
        self._gradient_floor = (1e-6 / cell.interface_width) ** 2
        # the grid's 1D wavenumbers, the form the kernels take
        self._kx, self._ky = grid.kx_line, grid.ky_line
        self._kxd, self._kyd = grid.kx_derivative_line, grid.ky_derivative_line
        # 1/|k|² of the first-derivative wavenumbers (0 where k = 0), for the
        # branch-free reference inverse
        self._inverse_k2 = grid.inverse_k_squared
        self._zeros = np.zeros(grid.shape)
        # 1/r of the columns where the geometry has a radius, else None
        self._inverse_r = geometry.inverse_radius(grid)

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

    def phase_history_allowed(self) -> bool:
        """Whether the phase fields may take the BDF2 update: unless a force
        term limits the step and is not known to stay stable with its
        extrapolated shape (the explicit cortical tension went unstable
        through it at its backward-Euler limit)."""
        return all(math.isinf(term.step_limit(self.cell, self.grid))
                   or term.stable_with_phase_history for term in self.forces)

    def mechanics_history_allowed(self) -> bool:
        """Whether the mechanics may take the BDF2 step: unless a force term
        carries an increment spring (a contact read from ρ with one step's
        lag: with BDF2's history it went unstable above about four times
        its explicit step limit, with backward Euler it did not at thirty)."""
        return all(term.stable_with_mechanics_history for term in self.forces)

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
                      derivatives[4:7], derivatives[7:10], geometry=self.geometry,
                      grid=self.grid)

    def curvature_compensation(self, grad, hessian):
        """n·H·n − Δφ = κ|∇φ| (1/µm²), n = ∇φ/|∇φ| regularised where ∇φ ≈ 0.

        The same in every geometry: in axial symmetry the 1/r terms of the
        Laplacian and of the curvature cancel (docs/model.md, "Axisymmetric
        operators")."""
        return normal_curvature(grad, hessian, self._gradient_floor)

    def phase_field_explicit(self, phi, grad, hessian, velocity):
        """Explicit part N of ∂t φ, 1/s.

        N = D (n·H·n − Δφ) − c g'(φ) − v·∇φ.
        """
        cell = self.cell
        advection = velocity[0] * grad[0] + velocity[1] * grad[1]
        return (cell.diffusion * self.curvature_compensation(grad, hessian)
                - cell.well_depth * double_well_derivative(phi) - advection)

    # -- mechanics ---------------------------------------------------------
    def coefficients(self, rho, psi):
        """h(ρ), h(ψ), μ(x), λ(x), the active stress s(x) and a zeroed
        stiffness field of the phase fields (one kernel pass; see
        :class:`Mechanics` for the units)."""
        shape = self.grid.shape
        (lam_c, mu_c), (lam_n, mu_n) = self.lame_cytoplasm, self.lame_nucleus
        h_rho, h_psi, mu, lam, active, stiffness = (np.empty(shape) for _ in range(6))
        kernels.mechanics_coefficients(
            np.ascontiguousarray(rho), np.ascontiguousarray(psi), lam_c, mu_c, lam_n, mu_n,
            self.cell.nucleus_contraction, self.active_stress_scale,
            self.cell.interface_model == "second-order", h_rho, h_psi, mu, lam, active,
            stiffness)
        return h_rho, h_psi, mu, lam, active, stiffness

    def mechanics(self, fields: Fields) -> Mechanics:
        """Coefficient fields of the mechanics for the current phase fields."""
        h_rho, h_psi, mu, lam, active, stiffness = self.coefficients(fields.rho, fields.psi)
        fields.h_rho, fields.h_psi = h_rho, h_psi
        if self.cell.interface_model == "second-order":
            fields._adhesion_weight = adhesion_interpolation(fields.rho)
            fields._suppression_h = interpolation(shifted_outward(fields.rho))
        explicit = increment = None
        for term in self.forces:
            term.add_stiffness(fields, stiffness)
            f = term.force(fields)
            if f is not None:
                explicit = f if explicit is None else explicit + f
            k = term.increment_stiffness(fields)
            if k is not None:
                increment = k if increment is None else increment + k
        if increment is not None:
            stiffness = stiffness + increment
        corner = self.corner_mechanics(fields) if self.discretisation == "rotated" else None
        return Mechanics(mu, lam, stiffness, active, explicit, corner, increment)

    def corner_mechanics(self, fields: Fields) -> staggered.CornerMechanics:
        """μ, λ and s at the cell corners: the coefficients of ρ and ψ
        averaged over each corner's four grid points (the rotated
        discretisation; the moduli stay as positive as h(ρ) and h(ψ))."""
        rho_c, psi_c = np.empty(self.grid.shape), np.empty(self.grid.shape)
        staggered.corner_average(np.ascontiguousarray(fields.rho), rho_c)
        staggered.corner_average(np.ascontiguousarray(fields.psi), psi_c)
        _, _, mu, lam, active, _ = self.coefficients(rho_c, psi_c)
        return staggered.CornerMechanics(mu, lam, active)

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
        """∇·Σ(u) in real space from û (8 FFTs) and the real strain used
        (with the rotated discretisation: its corner stencil, no FFT when the
        real u is given, and no strain returned).

        The geometry forms both (:meth:`Geometry.strain`,
        :meth:`Geometry.stress_divergence`); in axial symmetry it needs the
        real u (``displacement``) too, for ε_θθ = u_r/r, and transforms û
        back when it is not given."""
        geometry, grid = self.geometry, self.grid
        if mechanics.corner is not None:
            return self._corner_divergence(displacement_hat, mechanics, active, displacement)
        strain = geometry.strain(self.fft, grid, displacement_hat)
        active_stress = mechanics.active_stress if active else self._zeros
        divergence = geometry.stress_divergence(
            self.fft, grid, strain, mechanics.shear_modulus, mechanics.lame_lambda,
            active_stress, displacement_hat, displacement)
        return divergence, strain

    def _corner_divergence(self, displacement_hat, mechanics, active, displacement):
        """∇·Σ of the rotated discretisation (no FFT when the real u is
        given), and None for the strain (it lives at the corners:
        :func:`spectralcell.staggered.corner_strain`; in axial symmetry
        :func:`spectralcell.staggered_axi.stress_divergence`, the corner
        forces over the points' volume element)."""
        if displacement is None:
            displacement = self.fft.inverse(displacement_hat)
        displacement = np.ascontiguousarray(displacement)
        corner, grid = mechanics.corner, self.grid
        if self.geometry.axisymmetric:
            return staggered_axi.stress_divergence(self, displacement, corner, active), None
        divergence = self.fft.empty_real((2,))
        staggered.stress_divergence(displacement, corner.shear_modulus, corner.lame_lambda,
                                    corner.active_stress, active, grid.dx, grid.dy, divergence)
        return divergence, None

    def force_residual(self, displacement, displacement_hat, fields: Fields,
                       mechanics: Mechanics):
        """Force imbalance r₀ = ∇·Σ + F_tot at u (nN/µm² in plane stress,
        nN/µm³ otherwise), i.e. ξ ∂t u, and the squared norms Σ(ρ r₀)²,
        Σ(ρ b)² of it and of the driving force b (see :meth:`driving_force`)."""
        divergence, _ = self.stress_divergence(displacement_hat, mechanics,
                                               displacement=displacement)
        residual = self.fft.empty_real((2,))
        stiffness = (mechanics.stiffness if mechanics.increment_stiffness is None
                     else mechanics.stiffness - mechanics.increment_stiffness)
        sums = kernels.force_residual(divergence, stiffness, displacement, fields.rho,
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
        return InterfaceFields(rho, gradient, self.geometry, grid)

    # -- diagnostics on the model ------------------------------------------
    # spectralcell.energetics holds them (it imports this module, so these
    # one-line delegations import it when called)
    def stress_trace(self, rho, psi, displacement):
        """tr Σ of a state: :func:`spectralcell.energetics.stress_trace`."""
        from . import energetics
        return energetics.stress_trace(self, rho, psi, displacement)

    def strain_energy_density(self, rho, psi, displacement, strain_energies=None):
        """½ σ:ε: :func:`spectralcell.energetics.strain_energy_density`."""
        from . import energetics
        return energetics.strain_energy_density(self, rho, psi, displacement, strain_energies)

    def strain_energy_densities(self, displacement):
        """W_C, W_N: :func:`spectralcell.energetics.strain_energy_densities`."""
        from . import energetics
        return energetics.strain_energy_densities(self, displacement)

    def interface_power(self, rho, psi, displacement, velocity, hats=None,
                        strain_energies=None) -> float:
        """P of a state: :func:`spectralcell.energetics.interface_power`."""
        from . import energetics
        return energetics.interface_power(self, rho, psi, displacement, velocity, hats,
                                          strain_energies)

    def strain_energy(self, rho, psi, displacement, strain_energies=None) -> float:
        """E_ε = ½∫σ:ε dV: :func:`spectralcell.energetics.strain_energy`."""
        from . import energetics
        return energetics.strain_energy(self, rho, psi, displacement, strain_energies)
