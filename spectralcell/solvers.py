"""Mechanics solvers: (m + A') δ = r for the displacement increment δ.

m is the time scheme's mass term (:mod:`spectralcell.schemes`), A' the
linearised elastic operator with the springs of the force terms, r the
right-hand side (the force imbalance r₀ at the step's start plus the
scheme's history term). Every solver implements
:meth:`MechanicsSolver.solve` and returns a :class:`SolveResult`; the
registry :data:`SOLVERS` maps ``Numerics.scheme`` to a solver class, and a
new solver is one class decorated with :func:`add_solver`.

``"semi-implicit"`` (:class:`ConstantReference`)
    A' replaced by its constant-coefficient reference A'_ref (stiffest
    values × 0.55), inverted in Fourier space: one solve, no inner
    iteration; the stiffness difference stays explicit (docs/model.md,
    "The semi-implicit split").
``"implicit-pcg"`` (:class:`PreconditionedCG`)
    The variable-coefficient system by a Krylov method preconditioned with
    (m + A'_ref)⁻¹ plus the inverse diagonal: conjugate gradients where
    the geometry's operator is symmetric (``Geometry.symmetric_operator``),
    BiCGSTAB otherwise (docs/model.md, "Axial symmetry: the mirrored grid").
    With the rotated discretisation (``Numerics.discretisation``) the
    operator is the corner stencil of :mod:`spectralcell.staggered` and the
    preconditioner Green–Jacobi (:class:`spectralcell.staggered.GreenJacobiSystem`);
    in axial symmetry the weighted corner stencil of
    :mod:`spectralcell.staggered_axi`, solved by CG with the exact inverse
    of its constant-coefficient reference plus the inverse diagonal.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass

import numpy as np

from . import kernels, staggered, staggered_axi

logger = logging.getLogger(__name__)

#: the registered mechanics solvers by ``Numerics.scheme`` name
SOLVERS: dict[str, type["MechanicsSolver"]] = {}


def add_solver(cls):
    """Class decorator: register a :class:`MechanicsSolver` under its ``name``."""
    if not cls.name or cls.name in SOLVERS:
        raise ValueError(f"solver name {cls.name!r} is empty or taken")
    SOLVERS[cls.name] = cls
    return cls


@dataclass(frozen=True)
class SolveResult:
    """What one mechanics solve gave.

    Attributes
    ----------
    increment : ndarray, shape (2, ny, nx)
        The displacement increment δ, µm.
    total_hat : ndarray or None
        rfft2 of u + δ where the solver had it at no cost, else None.
    iterations : int
        Inner iterations (a BiCGSTAB sweep counts two; a tested guess one).
    residual_norm : float
        ‖r − (m + A')δ‖₂ at the end, in the units of r (the part of the
        force balance the solve left); 0 for the constant-reference solve,
        which solves its own system exactly.
    converged : bool
        The residual met the solver's target.
    stagnated : bool
        The iteration stopped making progress (BiCGSTAB after its restarts).
    ffts : int
        Transforms of single fields the solve used (the engine's count).
    """

    increment: np.ndarray
    total_hat: np.ndarray | None
    iterations: int
    residual_norm: float
    converged: bool
    stagnated: bool = False
    ffts: int = 0


def _dot(a, b) -> float:
    """Euclidean inner product of two real arrays of any shape (fixed order)."""
    return float(kernels.dot(a, b))


def _power_of_ten(count: int) -> bool:
    """True for 1, 10, 100, ...: when a repeated warning is logged."""
    digits = str(count)
    return digits[0] == "1" and set(digits[1:]) <= {"0"}


class MechanicsSolver:
    """Interface of a mechanics solver.

    Attributes
    ----------
    name : str
        The ``Numerics.scheme`` name it is registered under.
    iterative : bool
        It iterates on the variable-coefficient system: it uses ``guess``
        and ``floor`` and its ``residual_norm`` measures what it left (the
        second-order time scheme and the settled residual need this).
    explicit : bool
        Part of A' stays explicit: only for geometries whose
        ``explicit_mechanics`` allows it.
    stagnations : int
        Solves of this instance that stagnated.
    """

    name = ""
    iterative = False
    explicit = False

    def __init__(self):
        self.stagnations = 0

    def solve(self, model, mechanics, residual, mass, numerics, floor=0.0, guess=None,
              base_hat=None) -> SolveResult:
        """Solve (``mass`` + A') δ = ``residual``.

        Parameters
        ----------
        model : spectralcell.model.Model
        mechanics : spectralcell.model.Mechanics
            The coefficients of A' (frozen phase fields).
        residual : ndarray, shape (2, ny, nx)
            Right-hand side, force density.
        mass : float
            The time scheme's mass term (friction / time).
        numerics : spectralcell.params.Numerics
            ``cg_tolerance`` and ``cg_max_iterations`` of an inner solve.
        floor : float
            Absolute ‖r‖ below which an inner solve may stop.
        guess : ndarray or None
            Initial increment of an inner solve.
        base_hat : ndarray or None
            rfft2 of u, for ``SolveResult.total_hat``.
        """
        before = model.fft.transform_count
        result = self._solve(model, mechanics, residual, mass, numerics, floor, guess, base_hat)
        return dataclasses.replace(result, ffts=model.fft.transform_count - before)

    def _solve(self, model, mechanics, residual, mass, numerics, floor, guess, base_hat):
        raise NotImplementedError

    def __repr__(self):
        return f"{type(self).__name__}()"


@add_solver
class ConstantReference(MechanicsSolver):
    """A'_ref in Fourier space, no inner iteration (the spectral reference, or
    the rotated stencil's with the rotated discretisation)."""

    name = "semi-implicit"
    explicit = True

    def _solve(self, model, mechanics, residual, mass, numerics, floor, guess, base_hat):
        if mechanics.corner is not None and model.geometry.axisymmetric:
            # the axisymmetric stencil's own reference, all 1/r terms in it
            increment = staggered_axi.constant_reference_solve(model, mechanics, residual,
                                                               mass, 0.55)
            return SolveResult(increment, None, 0, 0.0, True)
        if mechanics.corner is not None:
            # the rotated stencil's own reference (the spectral one would leave
            # the stencil's checkerboard-like modes undamped)
            system = staggered.RotatedReferenceSystem(model, mechanics, mass, 0.55)
            increment, _ = system.precondition(residual)
            return SolveResult(increment, None, 0, 0.0, True)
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
        return SolveResult(increment, total_hat, 0, 0.0, True)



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


class _SymmetricSystem:
    """Operator and preconditioner of a solve with a symmetric operator.

    The preconditioner is the constant-reference Fourier inverse plus (when
    ``jacobi`` is given) the inverse of the operator's diagonal.
    """

    def __init__(self, model, mechanics, mass, reference, jacobi):
        self.model, self.fft, self.mechanics, self.mass = model, model.fft, mechanics, mass
        self.reference, self.jacobi = reference, jacobi
        self.scratch = self.fft.empty_real((2,)) if jacobi is not None else None
        #: the operator's output buffer
        self.ap = self.fft.empty_real((2,))

    def precondition(self, r):
        """z = P⁻¹ r with its transform; returns (z, ẑ, r·z)."""
        fft = self.fft
        z_hat = self.model.reference_inverse(fft.forward(r), self.mass, *self.reference,
                                             overwrite=True)
        z = fft.inverse(z_hat * fft.inverse_scale, overwrite_input=True, normalise=False)
        if self.jacobi is None:
            return z, z_hat, _dot(r, z)
        rz = kernels.jacobi_add(self.jacobi, r, z, self.scratch)
        z_hat += fft.forward(self.scratch)
        return z, z_hat, rz

    def operator(self, p, p_hat, out):
        """out = A p; returns p·A p."""
        divergence, _ = self.model.stress_divergence(p_hat, self.mechanics, active=False)
        return kernels.operator_finish(p, divergence, self.mechanics.stiffness, self.mass, out)

    def apply(self, x):
        """A x into the operator's buffer (which it returns)."""
        self.operator(x, self.fft.forward(x), self.ap)
        return self.ap


class _GeneralSystem:
    """Operator and preconditioner of a solve with a non-symmetric operator:
    the reference Fourier inverse plus the inverse diagonal ``jacobi``."""

    def __init__(self, model, mechanics, mass, reference, jacobi):
        self.model, self.fft, self.mechanics, self.mass = model, model.fft, mechanics, mass
        self.reference, self.jacobi = reference, jacobi

    def precondition(self, r):
        """z = P⁻¹ r."""
        fft = self.fft
        z_hat = self.model.reference_inverse(fft.forward(r), self.mass, *self.reference,
                                             overwrite=True)
        z = fft.inverse(z_hat * fft.inverse_scale, overwrite_input=True, normalise=False)
        z += self.jacobi * r
        return z

    def operator(self, p):
        """A p (a new array)."""
        return self.model.apply_operator(p, self.fft.forward(p), self.mechanics, self.mass)


class _BiCGSTABIteration:
    """Vectors and scalars of one right-preconditioned BiCGSTAB solve (van
    der Vorst 1992), with the best iterate so far and its restarts."""

    def __init__(self, increment, r, iterations):
        self.increment, self.r, self.iterations = increment, r, iterations
        self.best_increment, self.best_r = increment.copy(), r.copy()
        self.norm = self.best = self.best_exact = math.sqrt(_dot(r, r))
        self.since_best, self.restarts = 0, 0
        self.shadow = r.copy()
        self.rho_old = self.alpha = self.omega = 1.0
        self.v = np.zeros_like(r)
        self.p = np.zeros_like(r)

    def remember(self):
        """Keep the current iterate if it is the best so far."""
        if self.norm < self.best_exact:
            self.best_exact = self.norm
            self.best_increment[...] = self.increment
            self.best_r[...] = self.r

    def restart(self):
        """Continue from the best iterate with a fresh shadow residual."""
        self.restarts += 1
        self.increment[...] = self.best_increment
        self.r, self.norm = self.best_r.copy(), self.best_exact
        self.shadow = self.r.copy()
        self.rho_old = self.alpha = self.omega = 1.0
        self.v, self.p = np.zeros_like(self.r), np.zeros_like(self.r)
        self.best, self.since_best = self.best_exact, 0

    def sweep(self, system, target) -> bool:
        """One BiCGSTAB iteration (two operator applications); True to stop."""
        self.since_best += 2
        rho = _dot(self.shadow, self.r)
        if rho == 0.0:
            return True
        beta = (rho / self.rho_old) * (self.alpha / self.omega)
        self.p = self.r + beta * (self.p - self.omega * self.v)
        y = system.precondition(self.p)
        self.v = system.operator(y)
        self.alpha = rho / _dot(self.shadow, self.v)
        s = self.r - self.alpha * self.v
        self.iterations += 1
        s_norm = math.sqrt(_dot(s, s))
        if s_norm <= target:
            self.increment += self.alpha * y
            self.r, self.norm = s, s_norm
            return True
        z = system.precondition(s)
        t = system.operator(z)
        tt = _dot(t, t)
        self.omega = _dot(t, s) / tt if tt > 0 else 0.0
        self.increment += self.alpha * y + self.omega * z
        self.r = s - self.omega * t
        self.iterations += 1
        self.norm = math.sqrt(_dot(self.r, self.r))
        if self.norm <= target or self.omega == 0.0:
            return True
        self.rho_old = rho
        return False


@add_solver
class PreconditionedCG(MechanicsSolver):
    """Krylov solve of the variable-coefficient system.

    Where the geometry's operator is symmetric (``symmetric_operator``) it
    is symmetric positive definite (mass + springs + elastic energy) and
    conjugate gradients solve it; the preconditioner is the
    constant-reference Fourier inverse plus the inverse of the operator's
    diagonal (additive, so that regions far softer than the reference,
    outside the cell and in the interface tails, are preconditioned too).
    Otherwise (axial symmetry) BiCGSTAB solves it, see
    :meth:`_bicgstab`. Stops when ‖r‖ ≤ max(``cg_tolerance`` ‖r₀‖, floor),
    the floor being a tenth of the equilibrium tolerance in units of the
    driving force: near equilibrium the inner solve costs little.
    """

    name = "implicit-pcg"
    iterative = True
    #: add the inverse diagonal to the Fourier preconditioner
    additive = True
    #: restarts of a stagnated BiCGSTAB solve from its best iterate
    restarts = 2
    #: fraction of the stiffest moduli taken as the Fourier reference (CG is
    #: stable with any; a softer reference suits the soft cytoplasm better)
    reference_factor = 0.05
    #: the preconditioner of the rotated discretisation: "green-jacobi"
    #: (smooth phase-field moduli, soft and empty regions) or "reference"
    #: (sharp piecewise-constant moduli)
    preconditioner = "green-jacobi"

    def _solve(self, model, mechanics, residual, mass, numerics, floor, guess, base_hat):
        norm0 = math.sqrt(_dot(residual, residual))
        if norm0 == 0.0 or norm0 <= floor:
            return SolveResult(np.zeros_like(residual), None, 0, norm0, True)
        target = max(numerics.cg_tolerance * norm0, floor)
        if mechanics.corner is not None and model.geometry.axisymmetric:
            system = staggered_axi.AxisymmetricSystem(model, mechanics, mass)
            return self._weighted_conjugate_gradients(system, residual, numerics, guess,
                                                      target, norm0)
        if mechanics.corner is not None:
            system = (staggered.GreenJacobiSystem(model, mechanics, mass)
                      if self.preconditioner == "green-jacobi" else
                      staggered.RotatedReferenceSystem(model, mechanics, mass,
                                                         self.reference_factor))
            return self._real_conjugate_gradients(system, residual, numerics, guess, target,
                                                  norm0)
        reference = model.reference_moduli(mechanics, self.reference_factor)
        if model.geometry.symmetric_operator:
            jacobi = self.jacobi(model, mechanics, mass) if self.additive else None
            system = _SymmetricSystem(model, mechanics, mass, reference, jacobi)
            return self._conjugate_gradients(system, residual, numerics, guess, target, norm0)
        jacobi = self.jacobi(model, mechanics, mass, model._inverse_r)
        system = _GeneralSystem(model, mechanics, mass, reference, jacobi)
        return self._bicgstab(system, residual, numerics, guess, target, norm0)

    @staticmethod
    def _conjugate_gradients(system, residual, numerics, guess, target, norm0):
        """Preconditioned conjugate gradients from ``guess`` (or zero)."""
        increment, r, iterations, done = _start(residual, guess, system.apply, target, norm0)
        if done:
            return SolveResult(increment, None, iterations, math.sqrt(_dot(r, r)), True)
        z, z_hat, rz = system.precondition(r)
        p, p_hat = z, z_hat
        converged = False
        while iterations < numerics.cg_max_iterations:
            alpha = rz / system.operator(p, p_hat, system.ap)
            norm = math.sqrt(kernels.cg_update(increment, r, p, system.ap, alpha))
            iterations += 1
            if norm <= target:
                converged = True
                break
            z, z_hat, rz_new = system.precondition(r)
            beta = rz_new / rz
            rz = rz_new
            kernels.add_scaled(p, z, beta)
            kernels.add_scaled(p_hat, z_hat, beta)
        else:
            logger.warning("CG stopped at cg_max_iterations = %d with relative residual %.3g",
                           numerics.cg_max_iterations, math.sqrt(_dot(r, r)) / norm0)
        return SolveResult(increment, None, iterations, math.sqrt(_dot(r, r)), converged)

    @staticmethod
    def _real_conjugate_gradients(system, residual, numerics, guess, target, norm0):
        """Preconditioned conjugate gradients whose vectors are all real
        (the operator is a real-space stencil)."""
        increment, r, iterations, done = _start(residual, guess, system.apply, target, norm0)
        if done:
            return SolveResult(increment, None, iterations, math.sqrt(_dot(r, r)), True)
        z, rz = system.precondition(r)
        p = z.copy()
        converged = False
        while iterations < numerics.cg_max_iterations:
            alpha = rz / system.operator(p, system.ap)
            norm = math.sqrt(kernels.cg_update(increment, r, p, system.ap, alpha))
            iterations += 1
            if norm <= target:
                converged = True
                break
            z, rz_new = system.precondition(r)
            beta = rz_new / rz
            rz = rz_new
            kernels.add_scaled(p, z, beta)
        else:
            logger.warning("CG stopped at cg_max_iterations = %d with relative residual %.3g",
                           numerics.cg_max_iterations, math.sqrt(_dot(r, r)) / norm0)
        return SolveResult(increment, None, iterations, math.sqrt(_dot(r, r)), converged)

    def _weighted_conjugate_gradients(self, system, residual, numerics, guess, target,
                                      norm0):
        """Preconditioned conjugate gradients on the weighted system S δ =
        W_g r of axial symmetry (:class:`spectralcell.staggered_axi.AxisymmetricSystem`),
        symmetric positive definite in the plain inner product; it stops on
        the force-density norm ‖r‖ of the library's other solves. A solve
        counts as stagnated when 100 iterations brought no 1 % gain."""
        increment, r, iterations, done = _start(residual, guess, system.apply, target, norm0)
        norm = math.sqrt(_dot(r, r))
        if done:
            return SolveResult(increment, None, iterations, norm, True)
        r = system.weigh(r)
        inverse_weight = system.cache.inverse_point_weight
        z, rz = system.precondition(r)
        p = z.copy()
        converged = stagnated = False
        best, since_best = norm, 0
        while iterations < numerics.cg_max_iterations:
            alpha = rz / system.operator(p, system.ap)
            norm = math.sqrt(staggered_axi.weighted_update(increment, r, p, system.ap, alpha,
                                                           inverse_weight))
            iterations += 1
            if norm <= target:
                converged = True
                break
            if norm < 0.99 * best:
                best, since_best = norm, 0
            else:
                since_best += 1
                if since_best >= 100:
                    stagnated = True
                    self._count_stagnation("CG", best / norm0, iterations)
                    break
            z, rz_new = system.precondition(r)
            beta = rz_new / rz
            rz = rz_new
            kernels.add_scaled(p, z, beta)
        else:
            logger.warning("CG stopped at cg_max_iterations = %d with relative residual %.3g",
                           numerics.cg_max_iterations, norm / norm0)
        return SolveResult(increment, None, iterations, norm, converged, stagnated)

    def _bicgstab(self, system, residual, numerics, guess, target, norm0):
        """BiCGSTAB for axial symmetry.

        There A is symmetric only in the r-weighted inner product, and its
        discrete spectral form (accurate, with the 1/r terms) only
        approximately; an exactly symmetric energy form, Bᵀ|r|CB, was tried
        and found inaccurate next to the axis, where |r| has a kink (its
        increments made the time stepping diverge). So the system is solved
        as it is, by BiCGSTAB (no symmetry needed) with the preconditioner
        of the plane solve plus the hoop stiffness (λ + 2μ)/r² on the u_r
        diagonal. Each iteration applies A and the preconditioner twice,
        counted as two iterations. Its residual is not monotone and it can
        stagnate (seen next to the axis where a plate presses the cell's
        interface): it keeps the best iterate, and when 100 iterations
        brought no 1 % gain restarts from it with a fresh shadow residual
        (up to :attr:`restarts` times), then stops with the best.
        """
        increment, r, iterations, done = _start(residual, guess, system.operator, target, norm0)
        if done:
            return SolveResult(increment, None, iterations, math.sqrt(_dot(r, r)), True)
        state = _BiCGSTABIteration(increment, r, iterations)
        stagnated = False
        while state.iterations < numerics.cg_max_iterations:
            state.remember()  # the norm is ‖r‖ of the current iterate
            if state.norm < 0.99 * state.best:
                state.best, state.since_best = state.norm, 0
            elif state.since_best >= 100:
                if state.restarts < self.restarts:
                    state.restart()
                    continue
                stagnated = True
                self._count_stagnation("BiCGSTAB", state.best_exact / norm0, state.iterations,
                                      state.restarts)
                break
            if state.sweep(system, target):
                break
        else:
            logger.warning("BiCGSTAB stopped at cg_max_iterations = %d with relative residual "
                           "%.3g", numerics.cg_max_iterations,
                           min(state.best_exact, state.norm) / norm0)
        increment, norm = state.increment, state.norm
        if norm > state.best_exact:
            increment, norm = state.best_increment, state.best_exact
        return SolveResult(increment, None, state.iterations, norm, norm <= target, stagnated)

    def _count_stagnation(self, solver, relative, iterations, restarts=None):
        """Count a stagnated solve of ``solver`` ("CG", "BiCGSTAB"); a long
        axisymmetric run can stagnate hundreds of times: log the 1st, 10th,
        100th, ... (with the count)."""
        self.stagnations += 1
        count = self.stagnations
        if _power_of_ten(count):
            after = (f"{iterations} iterations" if restarts is None else
                     f"{iterations} iterations and {restarts} restart"
                     f"{'' if restarts == 1 else 's'}")
            logger.warning("%s stagnated at a relative residual of %.3g after %s (%d time%s in "
                           "this run so far; logged at the 1st, 10th, 100th, ...)", solver,
                           relative, after, count, "" if count == 1 else "s")

    @staticmethod
    def jacobi(model, mechanics, mass, inverse_r=None):
        """Inverse of the diagonal of A (pointwise, both components).

        For Fourier differentiation the diagonal of −∇·(C ∇) at a point is the
        local modulus times the grid mean of k²: (λ + 2μ)⟨k_x²⟩ + μ⟨k_y²⟩ for
        u_x (and x ↔ y for u_y), ⟨k²⟩ = (π/Δ)²/3. With ``inverse_r`` (axial
        symmetry, 1/r, 1/µm) the u_r row also has the hoop stiffness
        (λ + 2μ)/r².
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
