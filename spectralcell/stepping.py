"""Semi-implicit time stepping, the equilibrium test and the integrate() loop.

One step from t to t + Δt (backward Euler; BDF2 below):

1. Phase-field derivatives at t (∇φ, Hessian) and the mechanics
   coefficients for the frozen phase fields.
2. Mechanics, backward Euler for the increment δ = u(t+Δt) − u(t):

       (ξ/Δt + A') δ = r₀,   r₀ = ∇·Σ(u) + F_tot(u)   (the force imbalance at t).

   ``"semi-implicit"`` replaces A' by its constant-coefficient reference
   A'_ref (stiffest values × 0.55) and inverts it in Fourier space: one
   solve, no inner iteration; the stiffness difference is explicit.
   ``"implicit-pcg"`` solves the variable-coefficient system by conjugate
   gradients preconditioned with (ξ/Δt + A'_ref)⁻¹ (MODEL.md, "known
   weakness": every region relaxes at its own rate, outside the cell too).
   The mass term ξ/Δt stays, which keeps the system well conditioned.
3. Material velocity v = δ/Δt; phase fields by the stabilised IMEX step

       (1/Δt + S − D Δ) φ⁺ = φ/Δt + S φ + N(φ, v),   S = 2c,

   N the explicit part of :meth:`spectralcell.model.Model.phase_field_explicit`.
   S φ on both sides cancels in equilibrium; it bounds the explicit double
   well (|c g''| ≤ 2c) so that steps far above 1/c stay stable.

Second order (``implicit-pcg`` with ``Numerics.time_order = 2``, once the
previous step is known): the phase fields are first extrapolated to the
step's end, φ* = (1 + ω) φ − ω φ_prev (ω = Δt/Δt_prev), and steps 1–2 use
φ* instead of φ, with the variable-step BDF2 mass and right-hand side for
the mechanics; the phase fields then take the variable-step BDF2 step

    ((1+2ω)/((1+ω)Δt) + S − D Δ) φ⁺ = ((1+ω) φ − ω²/(1+ω) φ_prev)/Δt
                                       + S φ* + N(φ*, u̇⁺),

u̇⁺ the BDF2 derivative of u. With the phase fields frozen at t instead
(the coupling of the backward-Euler step), the coupled error stayed first
order even with BDF2 mechanics. A model with a force term that limits the
step (the explicit cortical tension) keeps the frozen phase fields: the
extrapolated shape made its feedback unstable at the limit.

Accuracy control (``Numerics.adaptive``): the path the interface takes
depends on how the fast mechanical transient (ξ/Y ≈ 5 ms) is resolved, and
the equilibrium of a curvature-compensated phase field remembers that path.
A step is therefore accepted only if the advective change of the phase
fields, max |δ·∇φ|, is at most 1.5 × ``max_phase_change``; otherwise it is
retried shorter (the phase-field derivatives and the mechanics coefficients
are reused, or made again where φ* depends on Δt). The next step grows by
at most 2× towards ``Numerics.dt``. With this, runs at Δt = 10⁻³ s and
10⁻² s follow the same path.

The equilibrium residual is ‖ρ r₀‖₂ / ‖ρ b‖₂ with b the driving force
density (active stress and explicit forces): the force imbalance in the
cell relative to what drives it. Quasi-static runs end when it is below
``Numerics.equilibrium_tolerance``, measured at the start of a step or,
with an inner solve, after its mechanics: there the imbalance at the new
displacement is ξ u̇⁺ (plus what the inner solve left), which measures how
fast the cell still moves whatever Δt. (At the start of a long step the
imbalance also holds the phase fields' move during the step before, which
grows with Δt; the test at the start alone stopped long steps late, after
a slow creep of the shape, and so at another state than short steps.)
"""

from __future__ import annotations

import dataclasses
import logging
import math
import sys
from dataclasses import dataclass, field

import numpy as np

from . import kernels
from .model import Model
from .params import Numerics

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class State:
    """The dynamic state: phase fields, displacement, clock.

    ``dt`` is the step the stepper will try next (adaptive stepping) and
    ``velocity`` the material velocity of the last step (the initial guess of
    an inner solve); both are part of the state so that a restarted run
    continues identically.

    ``phase_hats`` (ρ̂, ψ̂ stacked) and ``displacement_hat`` (û) are the
    spectral coefficients the step that made the state computed anyway; the
    next step starts from them instead of transforming again (4 FFTs less).
    They are derived data: ``None`` means "transform the real fields", and
    :meth:`replace` drops them when the fields they belong to change. A
    restart that is to continue bit for bit keeps them (a transform of the
    real fields agrees with them only to round-off).
    """

    rho: np.ndarray
    psi: np.ndarray
    displacement: np.ndarray
    time: float = 0.0
    step: int = 0
    dt: float = 0.0
    #: material velocity ∂t u of the last step (µm/s), the inner solve's guess
    velocity: np.ndarray | None = None
    #: rfft2 of (ρ, ψ), shape (2, ny, nx//2+1), or None
    phase_hats: np.ndarray | None = None
    #: rfft2 of u, shape (2, ny, nx//2+1), or None
    displacement_hat: np.ndarray | None = None
    #: the length of the last step taken, s (0 before the first): BDF2 and the
    #: error estimate need it together with ``velocity``
    previous_dt: float = 0.0
    #: (ρ, ψ) of the state before, shape (2, ny, nx), and their rfft2: the phase
    #: fields' BDF2 needs them (kept by ``implicit-pcg`` with ``time_order`` 2)
    previous_phases: np.ndarray | None = None
    previous_phase_hats: np.ndarray | None = None

    def replace(self, **changes) -> "State":
        """A copy with ``changes``; spectral coefficients of changed fields are dropped."""
        if ("rho" in changes or "psi" in changes) and "phase_hats" not in changes:
            changes["phase_hats"] = None
        if ("rho" in changes or "psi" in changes) and "previous_phases" not in changes:
            changes["previous_phases"] = changes["previous_phase_hats"] = None
        if "displacement" in changes and "displacement_hat" not in changes:
            changes["displacement_hat"] = None
        if "displacement" in changes and "velocity" not in changes:
            changes["velocity"], changes["previous_dt"] = None, 0.0
        return dataclasses.replace(self, **changes)

    def __repr__(self):
        return (f"State(t = {self.time:.6g} s, step {self.step}, grid {self.rho.shape}, "
                f"max|u| = {np.abs(self.displacement).max():.4g} µm)")


@dataclass
class StepInfo:
    """What one accepted step did."""

    dt: float
    residual: float
    phase_change: float
    rejected: int = 0
    iterations: int = 0
    ffts: int = 0
    #: estimated relative local time error (see ``Numerics.error_tolerance``), NaN if none
    error: float = float("nan")
    #: equilibrium residual after the step's mechanics, ‖ρ ξ u̇⁺‖/‖ρ b‖ plus the
    #: norm the inner solve left (the force imbalance at the new displacement
    #: and the phase fields the mechanics saw, which an exact implicit solve
    #: makes ξ u̇⁺); NaN where the scheme does not give it (the
    #: constant-reference scheme, whose u̇ is damped by its reference)
    settled_residual: float = float("nan")


class NonFiniteError(FloatingPointError):
    """A step produced NaN/Inf or a runaway displacement."""


# -- mechanics schemes (a registry) --------------------------------------------


def _dot(a, b) -> float:
    """Euclidean inner product of two real arrays of any shape (fixed order)."""
    return float(kernels.dot(a, b))


def _start(residual, guess, apply, target, norm0):
    """Start of an inner solve: ``(increment, r, iterations, done)`` from the
    extrapolated increment of the previous step (``guess``, one operator
    application) or from zero (also when the guess leaves a larger residual
    than zero does, ``norm0`` = ‖residual‖); ``done`` when the guess already
    meets ``target``."""
    if guess is None:
        return np.zeros_like(residual), residual.copy(), 0, False
    increment = guess.copy()
    r = residual - apply(increment)
    norm = math.sqrt(_dot(r, r))
    if norm > norm0:
        # the guess is worse than none (the velocity turned): start from zero
        return np.zeros_like(residual), residual.copy(), 1, False
    return increment, r, 1, norm <= target


def _power_of_ten(count: int) -> bool:
    """True for 1, 10, 100, ...: when a repeated warning is logged."""
    digits = str(count)
    return digits[0] == "1" and set(digits[1:]) <= {"0"}


class MechanicsScheme:
    """Solves (ξ/Δt + A') δ = r₀ for the displacement increment δ."""

    name = ""
    #: FFTs per call besides those of the inner iterations
    ffts_per_solve = 0
    ffts_per_iteration = 0

    def solve(self, model: Model, mechanics, residual, mass, numerics: Numerics, floor=0.0,
              guess=None, base_hat=None):
        """Return ``(increment, iterations, total_hat)``; ``total_hat`` is the
        rfft2 of u + increment, where ``base_hat`` (the rfft2 of u) is given
        and the scheme had the increment's transform at no cost, else ``None``.

        ``floor`` is an absolute residual norm below which an inner solve may
        stop; ``guess`` an initial increment for it (schemes without an inner
        solve ignore both).
        """
        raise NotImplementedError


class ConstantReference(MechanicsScheme):
    """A'_ref in Fourier space, no inner iteration."""

    name = "semi-implicit"
    ffts_per_solve = 4

    def solve(self, model, mechanics, residual, mass, numerics, floor=0.0, guess=None,
              base_hat=None):
        lam_ref, mu_ref, k_ref = model.reference_moduli(mechanics)
        fft = model.fft
        vector_hat = fft.forward(residual)
        if base_hat is None:
            model.reference_inverse(vector_hat, mass, lam_ref, mu_ref, k_ref, overwrite=True)
            vector_hat *= fft.inverse_scale
            total_hat = None
        else:
            # one pass: δ̂/N into the transform's input and û + δ̂ for the new state
            total_hat = fft.empty_spectral((2,))
            kernels.reference_solve(vector_hat, base_hat, model._kxd, model._kyd,
                                    model._inverse_k2, mass + k_ref, lam_ref, mu_ref,
                                    fft.inverse_scale, total_hat)
        increment = fft.inverse(vector_hat, overwrite_input=True, normalise=False)
        return increment, 0, total_hat


class PreconditionedCG(MechanicsScheme):
    """Conjugate gradients on the variable-coefficient system.

    The operator is symmetric positive definite (mass + springs + elastic
    energy); the preconditioner is the constant-reference Fourier inverse plus
    the inverse of the operator's diagonal (additive, so that regions far
    softer than the reference, outside the cell and in the interface tails,
    are preconditioned too). Stops when ‖r‖ ≤ max(``cg_tolerance`` ‖r₀‖,
    floor), the floor being a tenth of the equilibrium tolerance in units of
    the driving force: near equilibrium the inner solve costs little.
    """

    name = "implicit-pcg"
    #: inner solves of axial symmetry that stagnated (BiCGSTAB), this stepper
    stagnations = 0
    #: ‖r‖ at the end of the last solve (the part of the force balance it left)
    last_residual_norm = 0.0
    ffts_per_solve = 0
    # preconditioner 6 (r̂, Ĵr, z), operator 8 (strain 3, stress 3, divergence 2)
    ffts_per_iteration = 14

    def solve(self, model, mechanics, residual, mass, numerics, floor=0.0, guess=None,
              base_hat=None):
        if model.axisymmetric:
            return self._solve_axisymmetric(model, mechanics, residual, mass, numerics, floor,
                                            guess)
        fft = model.fft
        reference = model.reference_moduli(mechanics, self.reference_factor)
        jacobi = self.jacobi(model, mechanics, mass) if self.additive else None
        scratch = fft.empty_real((2,)) if self.additive else None

        def precondition(r):
            """z = P⁻¹ r with its transform; returns (z, ẑ, r·z)."""
            z_hat = model.reference_inverse(fft.forward(r), mass, *reference, overwrite=True)
            z = fft.inverse(z_hat * fft.inverse_scale, overwrite_input=True, normalise=False)
            if jacobi is None:
                return z, z_hat, _dot(r, z)
            rz = kernels.jacobi_add(jacobi, r, z, scratch)
            z_hat += fft.forward(scratch)
            return z, z_hat, rz

        def operator(p, p_hat, out):
            """out = A p; returns p·A p."""
            divergence, _ = model.stress_divergence(p_hat, mechanics, active=False)
            return kernels.operator_finish(p, divergence, mechanics.stiffness, mass, out)

        norm0 = math.sqrt(_dot(residual, residual))
        if norm0 == 0.0 or norm0 <= floor:
            self.last_residual_norm = norm0
            return np.zeros_like(residual), 0, None
        target = max(numerics.cg_tolerance * norm0, floor)
        iterations = 0
        ap = fft.empty_real((2,))

        def apply(x):
            operator(x, fft.forward(x), ap)
            return ap

        increment, r, iterations, done = _start(residual, guess, apply, target, norm0)
        if done:
            self.last_residual_norm = math.sqrt(_dot(r, r))
            return increment, iterations, None
        z, z_hat, rz = precondition(r)
        p, p_hat = z, z_hat
        while iterations < numerics.cg_max_iterations:
            alpha = rz / operator(p, p_hat, ap)
            norm = math.sqrt(kernels.cg_update(increment, r, p, ap, alpha))
            iterations += 1
            if norm <= target:
                break
            z, z_hat, rz_new = precondition(r)
            beta = rz_new / rz
            rz = rz_new
            kernels.add_scaled(p, z, beta)
            kernels.add_scaled(p_hat, z_hat, beta)
        else:
            logger.warning("CG stopped at cg_max_iterations = %d with relative residual %.3g",
                           numerics.cg_max_iterations, math.sqrt(_dot(r, r)) / norm0)
        self.last_residual_norm = math.sqrt(_dot(r, r))
        return increment, iterations, None

    def _solve_axisymmetric(self, model, mechanics, residual, mass, numerics, floor, guess):
        """Axial symmetry: A is symmetric only in the r-weighted inner
        product, and its discrete spectral form (accurate, with the 1/r terms)
        only approximately; an exactly symmetric energy form, Bᵀ|r|CB, was
        tried and found inaccurate next to the axis, where |r| has a kink
        (its increments made the time stepping diverge). So the system is
        solved as it is, by BiCGSTAB (van der Vorst 1992, right-preconditioned;
        no symmetry needed) with the preconditioner of the plane solve plus
        the hoop stiffness (λ + 2μ)/r² on the u_r diagonal. Each iteration
        applies A and the preconditioner twice (28 FFTs), counted as two
        iterations.
        """
        fft = model.fft
        reference = model.reference_moduli(mechanics, self.reference_factor)
        jacobi = self.jacobi(model, mechanics, mass, model._inverse_r)

        def precondition(r):
            z_hat = model.reference_inverse(fft.forward(r), mass, *reference, overwrite=True)
            z = fft.inverse(z_hat * fft.inverse_scale, overwrite_input=True, normalise=False)
            z += jacobi * r
            return z

        def operator(p):
            return model.apply_operator(p, fft.forward(p), mechanics, mass)

        norm0 = math.sqrt(_dot(residual, residual))
        if norm0 == 0.0 or norm0 <= floor:
            self.last_residual_norm = norm0
            return np.zeros_like(residual), 0, None
        target = max(numerics.cg_tolerance * norm0, floor)
        increment, r, iterations, done = _start(residual, guess, operator, target, norm0)
        if done:
            self.last_residual_norm = math.sqrt(_dot(r, r))
            return increment, iterations, None
        # BiCGSTAB's residual is not monotone and it can stagnate (seen next
        # to the axis where a plate presses the cell's interface): keep the
        # best iterate, and when 100 iterations brought no 1 % gain restart
        # from it with a fresh shadow residual (up to ``restarts`` times),
        # then stop with the best
        best_increment, best_r = increment.copy(), r.copy()
        norm = best = best_exact = math.sqrt(_dot(r, r))
        since_best, restarts = 0, 0
        shadow = r.copy()
        rho_old = alpha = omega = 1.0
        v = np.zeros_like(r)
        p = np.zeros_like(r)
        while iterations < numerics.cg_max_iterations:
            # norm = ‖r‖ of the current iterate
            if norm < best_exact:
                best_exact = norm
                best_increment[...] = increment
                best_r[...] = r
            if norm < 0.99 * best:
                best, since_best = norm, 0
            elif since_best >= 100:
                if restarts < self.restarts:
                    restarts += 1
                    increment[...] = best_increment
                    r, norm = best_r.copy(), best_exact
                    shadow = r.copy()
                    rho_old = alpha = omega = 1.0
                    v, p = np.zeros_like(r), np.zeros_like(r)
                    best, since_best = best_exact, 0
                    continue
                self.stagnations += 1
                # a long axisymmetric run can stagnate hundreds of times: log the
                # 1st, 10th, 100th, ... (each with the count so far), not every one
                count = self.stagnations
                if _power_of_ten(count):
                    logger.warning("BiCGSTAB stagnated at a relative residual of %.3g after "
                                   "%d iterations and %d restart%s (%d time%s in this run so "
                                   "far; logged at the 1st, 10th, 100th, ...)",
                                   best_exact / norm0, iterations, restarts,
                                   "" if restarts == 1 else "s", count,
                                   "" if count == 1 else "s")
                break
            since_best += 2
            rho = _dot(shadow, r)
            if rho == 0.0:
                break
            beta = (rho / rho_old) * (alpha / omega)
            p = r + beta * (p - omega * v)
            y = precondition(p)
            v = operator(y)
            alpha = rho / _dot(shadow, v)
            s = r - alpha * v
            iterations += 1
            s_norm = math.sqrt(_dot(s, s))
            if s_norm <= target:
                increment += alpha * y
                r, norm = s, s_norm
                break
            z = precondition(s)
            t = operator(z)
            tt = _dot(t, t)
            omega = _dot(t, s) / tt if tt > 0 else 0.0
            increment += alpha * y + omega * z
            r = s - omega * t
            iterations += 1
            norm = math.sqrt(_dot(r, r))
            if norm <= target or omega == 0.0:
                break
            rho_old = rho
        else:
            logger.warning("BiCGSTAB stopped at cg_max_iterations = %d with relative residual "
                           "%.3g", numerics.cg_max_iterations,
                           min(best_exact, norm) / norm0)
        if norm > best_exact:
            increment, norm = best_increment, best_exact
        self.last_residual_norm = norm
        return increment, iterations, None

    additive = True
    #: restarts of a stagnated BiCGSTAB solve (axial symmetry) from its best iterate
    restarts = 2
    #: fraction of the stiffest moduli taken as the Fourier reference (CG is
    #: stable with any; a softer reference suits the soft cytoplasm better)
    reference_factor = 0.05

    @staticmethod
    def jacobi(model, mechanics, mass, inverse_r=None):
        """Inverse of the diagonal of A (pointwise, both components).

        For Fourier differentiation the diagonal of −∇·(C ∇) at a point is the
        local modulus times the grid mean of k²: (λ + 2μ)⟨k_x²⟩ + μ⟨k_y²⟩ for
        u_x (and x ↔ y for u_y), ⟨k²⟩ = (π/Δ)²/3. With ``inverse_r`` (axial
        symmetry, 1/r) the u_r row also has the hoop stiffness (λ + 2μ)/r².
        """
        grid = model.grid
        mean_kx2 = (np.pi / grid.dx) ** 2 / 3.0
        mean_ky2 = (np.pi / grid.dy) ** 2 / 3.0
        mu, lam = mechanics.shear_modulus, mechanics.lame_lambda
        base = mass + mechanics.stiffness
        first = base + (lam + 2 * mu) * mean_kx2 + mu * mean_ky2
        second = base + mu * mean_kx2 + (lam + 2 * mu) * mean_ky2
        if inverse_r is not None:
            first = first + (lam + 2 * mu) * inverse_r * inverse_r
        return np.stack([1.0 / first, 1.0 / second])


SCHEMES = {cls.name: cls for cls in (ConstantReference, PreconditionedCG)}


# -- the stepper ---------------------------------------------------------------


class Stepper:
    """Advances a :class:`State` of a :class:`~spectralcell.model.Model`.

    Parameters
    ----------
    model : Model
    numerics : Numerics
    """

    def __init__(self, model: Model, numerics: Numerics):
        self.model, self.numerics = model, numerics
        self._warned_limit = False
        if model.geometry.axisymmetric and numerics.scheme != "implicit-pcg":
            raise ValueError(f"scheme = {numerics.scheme!r} is not available in axial symmetry: "
                             "its 1/r terms would be explicit and limit dt near the axis; use "
                             "scheme = 'implicit-pcg'")
        self.scheme = SCHEMES[numerics.scheme]()
        self.stabilisation = 2.0 * model.cell.well_depth
        # phase-field derivatives 10, force residual 8, solve, phase update 4
        # (+ 2 for ρ̂, ψ̂ and 2 for û when the state does not carry them)
        self.ffts_per_step = 10 + 8 + self.scheme.ffts_per_solve + 4
        #: (forward, inverse) transforms of a step from a state carrying its spectra
        self.ffts_per_step_split = (3 + 2 + self.scheme.ffts_per_solve // 2,
                                    10 + 3 + 2 + 2 + self.scheme.ffts_per_solve // 2)

    def __repr__(self):
        return f"Stepper({self.scheme.name}, dt = {self.numerics.dt:g} s, model = {self.model!r})"

    def initial_state(self, rho, psi, displacement=None) -> State:
        shape = self.model.grid.shape
        if displacement is None:
            displacement = np.zeros((2,) + shape)
        return State(np.asarray(rho, float), np.asarray(psi, float),
                     np.asarray(displacement, float), 0.0, 0, self.numerics.dt)

    def residual(self, state: State) -> float:
        """Equilibrium residual ‖ρ r₀‖/‖ρ b‖ of a state (see module docs)."""
        model = self.model
        model.set_time(state.time)
        fields = model.fields(state.rho, state.psi)
        mechanics = model.mechanics(fields)
        _, residual_sq, drive_sq = model.force_residual(
            state.displacement, model.fft.forward(state.displacement), fields, mechanics)
        return self._relative(residual_sq, drive_sq)

    @staticmethod
    def _relative(residual_sq, drive_sq):
        if drive_sq == 0.0:
            return 0.0 if residual_sq == 0.0 else math.inf
        return math.sqrt(residual_sq / drive_sq)

    def step(self, state: State, dt_limit: float | None = None):
        """One accepted step; returns ``(new_state, StepInfo)``.

        ``dt_limit`` caps the step (to land on an output time).
        """
        model, numerics = self.model, self.numerics
        cell, fft = model.cell, model.fft
        limit = model.step_limit()
        if limit < numerics.dt and not self._warned_limit:
            limiting = min(model.forces, key=lambda term: term.step_limit(cell, model.grid))
            logger.warning("the time step is limited to %.3g s (below dt = %.3g s) by the "
                           "explicitly treated force term %s%s", limit, numerics.dt,
                           limiting.name, " (0.5 ξΔx²/λ_S)" if limiting.name ==
                           "cortical_tension" else "")
            self._warned_limit = True
        dt = min(state.dt or numerics.dt, numerics.dt, limit)
        history_known = state.velocity is not None and state.previous_dt > 0
        if numerics.adaptive and numerics.error_tolerance > 0 and not history_known:
            # the first step of a run, or after a stage changed the forces, has
            # no error estimate (that needs the previous increment) while the
            # velocity jumps: start it at Δt·sqrt(tol) and let the error control
            # grow the steps from there. (Taken at the last step length of the
            # stage before, it lost ~1 % of the stored energy to backward
            # Euler's numerical dissipation after a removal of the plates.)
            dt = min(dt, numerics.dt * math.sqrt(numerics.error_tolerance))
        if dt_limit is not None:
            dt = min(dt, dt_limit)
        ffts = self.ffts_per_step
        second_order = (numerics.time_order == 2 and history_known
                        and self.scheme.name == "implicit-pcg")
        # BDF2 takes the phase fields to second order as well where the
        # previous ones are known: the mechanics and the explicit phase-field
        # terms see them extrapolated to the step's end (see the module docs).
        # Not with a force term that limits the step (the explicit cortical
        # tension): through the extrapolated shape it went unstable at its
        # backward-Euler limit.
        phase_history = second_order and state.previous_phases is not None \
            and state.previous_phase_hats is not None and math.isinf(model.step_limit())
        keep_history = numerics.time_order == 2 and self.scheme.name == "implicit-pcg"
        current_hats = state.phase_hats
        if current_hats is None and (phase_history or keep_history):
            stack = fft.empty_real((2,))
            stack[0], stack[1] = state.rho, state.psi
            current_hats = fft.forward(stack)
            ffts += 2
        elif current_hats is None:
            ffts += 2  # fields() transforms them
        model.set_time(state.time)  # time-dependent terms (moving plates) at the step's start
        u_hat = state.displacement_hat
        if u_hat is None:
            u_hat = fft.forward(state.displacement)
            ffts += 2

        def prepare(dt):
            """Phase fields the step's mechanics and explicit terms see, their
            derivatives and coefficients, and the force imbalance r₀ at u."""
            if phase_history:
                omega = dt / state.previous_dt
                phases = fft.empty_real((2,))
                kernels.extrapolate(state.rho, state.psi, state.previous_phases, omega, phases)
                hats = (1.0 + omega) * current_hats - omega * state.previous_phase_hats
                fields = model.fields(phases[0], phases[1], hats)
            else:
                fields = model.fields(state.rho, state.psi, current_hats)
            mechanics = model.mechanics(fields)
            r0, residual_sq, drive_sq = model.force_residual(state.displacement, u_hat, fields,
                                                             mechanics)
            return fields, mechanics, r0, residual_sq, drive_sq

        fields, mechanics, r0, residual_sq, drive_sq = prepare(dt)
        residual = self._relative(residual_sq, drive_sq)
        limit = numerics.max_phase_change
        rejected, iterations = 0, 0
        # an inner solve need not go below a tenth of the equilibrium tolerance
        floor = 0.1 * numerics.equilibrium_tolerance * math.sqrt(drive_sq) if drive_sq else 0.0
        error_control = numerics.adaptive and numerics.error_tolerance > 0 and history_known
        inner_solve = self.scheme.ffts_per_iteration > 0
        displacement, velocity = fft.empty_real((2,)), fft.empty_real((2,))
        # the advecting velocity u̇⁺: δ/Δt (backward Euler) or the BDF2 derivative
        rate = fft.empty_real((2,)) if phase_history else velocity
        changes = [0.0, 0.0]
        current = [fields]

        def explicit_part(index, out):
            # N(φ, u̇⁺) + S φ (φ extrapolated for BDF2); the kernel also gives
            # max |u̇⁺·∇φ|, the advective change per unit time
            step_fields = current[0]
            phi, grad, hessian = ((step_fields.rho, step_fields.grad_rho,
                                   step_fields.hessian_rho) if index == 0 else
                                  (step_fields.psi, step_fields.grad_psi,
                                   step_fields.hessian_psi))
            changes[index] = kernels.phase_explicit(
                phi, grad, hessian, rate, cell.diffusion, cell.well_depth,
                self.stabilisation, model._gradient_floor, out)

        def advance(increment, dt, mass, omega):
            """u⁺, δ/Δt and the advecting velocity; returns (finite, max |u⁺|,
            Σ ρ² |ξ u̇⁺|² or NaN)."""
            finite, largest = kernels.advance_displacement(state.displacement, increment, dt,
                                                           displacement, velocity)
            friction = cell.friction
            if not inner_solve:
                return finite, largest, float("nan")
            # the rate of a step without phase history only measures (rate
            # is then the velocity array itself: write elsewhere)
            out = rate if phase_history else fft.empty_real((2,))
            if second_order:
                norm = kernels.bdf2_rate(current[0].rho, increment, state.velocity,
                                         mass / friction, omega / (1 + omega), out)
            else:
                norm = kernels.bdf2_rate(current[0].rho, increment, increment, 1.0 / dt, 0.0,
                                         out)
            return finite, largest, friction * friction * norm

        while True:
            friction = cell.friction
            if second_order:
                # variable-step BDF2 for the increment δ = u⁺ − u, ω = Δt/Δt_prev:
                # (ξ(1+2ω)/((1+ω)Δt) + A') δ = r₀ + ξ ω/(1+ω) v_prev
                omega = dt / state.previous_dt
                mass = friction * (1 + 2 * omega) / ((1 + omega) * dt)
                rhs = r0 + (friction * omega / (1 + omega)) * state.velocity
            else:
                omega = 0.0
                mass, rhs = friction / dt, r0
            guess = None if state.velocity is None or not inner_solve else state.velocity * dt
            increment, its, displacement_hat = self.scheme.solve(
                model, mechanics, rhs, mass, numerics, floor, guess, base_hat=u_hat)
            iterations += its
            error = float("nan")
            shrink = 1.0
            if error_control:
                error = self._error_estimate(increment, state, dt)
                if error > numerics.error_tolerance:
                    shrink = max(0.2, 0.9 * math.sqrt(numerics.error_tolerance / error))
            if shrink < 1.0:
                # rejected already: the advective change (for the same shrink
                # as if both were tested together) without the phase work
                change = kernels.advective_change(increment, fields.grad_rho, fields.grad_psi)
                explicit_hat = None
            else:
                finite, largest, rate_sq = advance(increment, dt, mass, omega)
                explicit_hat = fft.forward_each(2, explicit_part)
                change = dt * max(changes) if not any(c != c for c in changes) else math.nan
            if not math.isfinite(change):
                raise NonFiniteError(
                    f"the displacement became non-finite at step {state.step + 1}, "
                    f"t = {state.time + dt:.6g} s (dt = {dt:.3g} s); the forces are not "
                    "finite: check the parameters, reduce dt or max_phase_change")
            if numerics.adaptive and change > 1.5 * limit:
                shrink = min(shrink, max(0.1, 0.9 * limit / change))
            if shrink == 1.0 or dt <= 1e-9:
                break
            dt *= shrink
            rejected += 1
            if phase_history:  # the extrapolation depends on Δt
                fields, mechanics, r0, residual_sq, drive_sq = prepare(dt)
                current[0] = fields
                residual = self._relative(residual_sq, drive_sq)
                ffts += 18
        if explicit_hat is None:  # dt reached its floor while rejected
            finite, largest, rate_sq = advance(increment, dt, mass, omega)
            explicit_hat = fft.forward_each(2, explicit_part)
        phase_hats = fft.empty_spectral((2,))
        phases_finite = [True, True]
        if phase_history:
            # variable-step BDF2: ((1+2ω)/((1+ω)Δt) + S − DΔ) φ⁺
            #   = ((1+ω) φ − ω²/(1+ω) φ_prev)/Δt + N(φ*, u̇⁺) + S φ*
            weights = ((1 + omega) / dt, omega * omega / ((1 + omega) * dt),
                       (1 + 2 * omega) / ((1 + omega) * dt))
            previous_hats = state.previous_phase_hats
        else:
            # backward Euler: (1/Δt + S − DΔ) φ⁺ = φ/Δt + N(φ, δ/Δt) + S φ
            weights = (1.0 / dt, 0.0, 1.0 / dt)
            previous_hats = current_hats if current_hats is not None else fields.hats
        phi_hats = current_hats if current_hats is not None else fields.hats

        def updated(index, out):
            part = slice(index, index + 1)
            phases_finite[index] = kernels.phase_update(
                phi_hats[part], previous_hats[part], explicit_hat[part], *weights,
                self.stabilisation, cell.diffusion, model._kx, model._ky, fft.inverse_scale,
                phase_hats[part], out[np.newaxis])

        rho_new, psi_new = fft.inverse_each(2, updated)
        self._check(phases_finite, finite, largest, state, dt)
        if numerics.adaptive:
            growth = 2.0
            if change > 0:
                growth = min(growth, 0.9 * limit / change)
            if error_control and error > 0:
                growth = min(growth, 0.9 * math.sqrt(numerics.error_tolerance / error))
            dt_next = min(numerics.dt, dt * max(growth, 0.2))
        else:
            dt_next = numerics.dt
        previous = (np.stack([state.rho, state.psi]), phi_hats) if keep_history else (None, None)
        new_state = State(rho_new, psi_new, displacement, state.time + dt, state.step + 1,
                          dt_next, velocity, phase_hats, displacement_hat, dt, *previous)
        ffts += iterations * self.scheme.ffts_per_iteration + rejected * self.scheme.ffts_per_solve
        settled = float("nan")
        if inner_solve:
            # ξ u̇⁺ = mass δ − ξ ω/(1+ω) v_prev = r(u⁺, φ) up to what the inner
            # solve left, which is added (a stagnated solve must not look settled)
            norm = math.sqrt(rate_sq) + self.scheme.last_residual_norm
            settled = self._relative(norm * norm, drive_sq)
        return new_state, StepInfo(dt, residual, change, rejected, iterations, ffts, error,
                                   settled)

    @staticmethod
    def _error_estimate(increment, state, dt):
        """½ max|δ − (Δt/Δt_prev) δ_prev| / max|u|: the local error of a
        backward-Euler step, ½Δt²|ü|, relative to the displacement (with a
        floor of 10⁻³ µm so that a cell at rest does not force tiny steps)."""
        scale = max(float(np.max(np.abs(state.displacement))), 1e-3)
        difference = kernels.difference_max(increment, state.velocity, dt)
        return 0.5 * difference / scale

    def _check(self, phases_finite, displacement_finite, largest_displacement, state, dt):
        for name, finite in (("rho", phases_finite[0]), ("psi", phases_finite[1]),
                             ("displacement", displacement_finite)):
            if not finite:
                raise NonFiniteError(
                    f"{name} became non-finite at step {state.step + 1}, "
                    f"t = {state.time + dt:.6g} s (dt = {dt:.3g} s); reduce dt or "
                    "max_phase_change (with scheme='semi-implicit', try 'implicit-pcg')")
        size = max(self.model.grid.lengths)
        if largest_displacement > size:
            raise NonFiniteError(
                f"the displacement exceeds the domain size {size:g} µm at step "
                f"{state.step + 1}, t = {state.time + dt:.6g} s; the run is unstable: "
                "reduce dt or max_phase_change")


# the integrate() loop and its History live in spectralcell.integration
from .integration import History, integrate  # noqa: E402,F401
