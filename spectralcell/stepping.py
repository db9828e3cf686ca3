"""Semi-implicit time stepping and the equilibrium test.

The step is a template of named sub-steps (:meth:`Stepper.step`); what it
delegates lives elsewhere: the time schemes and their coefficients in
:mod:`spectralcell.schemes`, the mechanics solves in
:mod:`spectralcell.solvers`, the step sizes, error control and retries in
:mod:`spectralcell.control`, the integrate() loop in
:mod:`spectralcell.integration`. docs/model.md, "The semi-implicit split",
"Time order: BDF2 for the mechanics and the phase fields" and "Adaptive
step (accuracy of the interface path)", state the equations.

One step from t to t + Δt (backward Euler; BDF2 below):

1. Phase-field derivatives at t (∇φ, Hessian) and the mechanics
   coefficients for the frozen phase fields.
2. Mechanics, backward Euler for the increment δ = u(t+Δt) − u(t):

       (ξ/Δt + A') δ = r₀,   r₀ = ∇·Σ(u) + F_tot(u)   (the force imbalance at t).

   ``"semi-implicit"`` replaces A' by its constant-coefficient reference
   A'_ref (stiffest values × 0.55) and inverts it in Fourier space: one
   solve, no inner iteration; the stiffness difference is explicit.
   ``"implicit-pcg"`` solves the variable-coefficient system by conjugate
   gradients preconditioned with (ξ/Δt + A'_ref)⁻¹ (docs/model.md,
   "The semi-implicit split": every region relaxes at its own rate, outside
   the cell too).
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
10⁻² s follow the same path (:class:`~spectralcell.control.StepController`).

The equilibrium residual is ‖ρ r₀‖₂ / ‖ρ b‖₂ with b the driving force
density (active stress and explicit forces): the force imbalance in the
cell relative to what drives it. With ``Numerics.equilibrium_speed_floor``
v_f > 0 the denominator is at least ξ v_f ‖ρ‖₂ (as scipy's solvers take
max(rtol‖b‖, atol)): a stage whose drive all but vanishes (the plates
before they touch the cell) is at equilibrium once the cell's ρ-weighted
RMS speed is below ``equilibrium_tolerance`` × v_f. Quasi-static runs end
when it is below ``Numerics.equilibrium_tolerance``, measured at the start
of a step or, with an inner solve, after its mechanics: there the imbalance
at the new displacement is ξ u̇⁺ (plus what the inner solve left), which
measures how fast the cell still moves whatever Δt. (At the start of a long step the
imbalance also holds the phase fields' move during the step before, which
grows with Δt; the test at the start alone stopped long steps late, after
a slow creep of the shape, and so at another state than short steps.)
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import partial

import numpy as np

from . import kernels, schemes
from .control import StepController
from .model import Model
from .params import Numerics
from .solvers import (SOLVERS, ConstantReference, MechanicsSolver,  # noqa: F401
                      PreconditionedCG, SolveResult, _power_of_ten)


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
    #: inner solves of this step (its trials) that stagnated
    stagnations: int = 0


class NonFiniteError(FloatingPointError):
    """A step produced NaN/Inf or a runaway displacement."""


# -- the stepper ---------------------------------------------------------------


@dataclass
class _StepWork:
    """What the sub-steps of one step share: the start state, the schemes
    the step uses, the phase fields the mechanics sees, the force imbalance
    and the output buffers."""

    state: State
    #: time scheme of the mechanics and of the phase update this step
    mechanics_scheme: schemes.TimeScheme
    phase_scheme: schemes.TimeScheme
    #: the phase fields are extrapolated (and take the phase scheme's history)
    phase_history: bool
    #: rfft2 of (ρ, ψ) at the start, or None (``Model.fields`` transforms them)
    current_hats: np.ndarray | None
    #: rfft2 of u at the start
    u_hat: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    #: the advecting velocity u̇⁺ (the ``velocity`` array itself without history)
    rate: np.ndarray
    error_control: bool
    fields: object = None
    mechanics: object = None
    r0: np.ndarray | None = None
    drive_sq: float = 0.0
    residual: float = float("nan")
    floor: float = 0.0
    iterations: int = 0
    stagnations: int = 0
    #: max |u̇⁺·∇φ| of ρ and ψ from the explicit phase-field terms
    changes: list = dataclasses.field(default_factory=lambda: [0.0, 0.0])
    phases_finite: list = dataclasses.field(default_factory=lambda: [True, True])


@dataclass
class _Trial:
    """One trial of a step of a given Δt."""

    result: SolveResult
    coefficients: schemes.MechanicsCoefficients
    error: float
    #: the error control's factor on Δt (1: accepted by it)
    shrink: float
    change: float = float("nan")
    explicit_hat: np.ndarray | None = None
    finite: bool = True
    largest: float = 0.0
    rate_sq: float = float("nan")


class Stepper:
    """Advances a :class:`State` of a :class:`~spectralcell.model.Model`.

    Parameters
    ----------
    model : Model
    numerics : Numerics

    Attributes
    ----------
    solver : spectralcell.solvers.MechanicsSolver
        The mechanics solver ``numerics.scheme`` names.
    time_scheme : spectralcell.schemes.TimeScheme
        The scheme of ``numerics.time_order`` (backward Euler with a solver
        without inner iteration); steps without the history it needs take
        :attr:`start_scheme`.
    controller : spectralcell.control.StepController
    """

    def __init__(self, model: Model, numerics: Numerics):
        self.model = model
        self.solver = None
        self.start_scheme = schemes.scheme_for_order(1)
        self.controller = StepController(model, numerics)
        self.numerics = numerics
        self.stabilisation = 2.0 * model.cell.well_depth

    @property
    def numerics(self) -> Numerics:
        """The numerical parameters; assigning new ones (a stage that
        tightens the inner solve) reconfigures the solver, the time scheme
        and the controller."""
        return self._numerics

    @numerics.setter
    def numerics(self, numerics: Numerics):
        solver_class = SOLVERS[numerics.scheme]
        if solver_class.explicit and not self.model.geometry.explicit_mechanics:
            raise ValueError(f"scheme = {numerics.scheme!r} is not available in the "
                             f"{self.model.geometry.name} geometry (in axial symmetry its 1/r "
                             "terms would be explicit and limit dt near the axis); use "
                             "scheme = 'implicit-pcg'")
        if not isinstance(self.solver, solver_class):
            self.solver = solver_class()
        self.time_scheme = (schemes.scheme_for_order(numerics.time_order)
                            if self.solver.iterative else self.start_scheme)
        self._numerics = self.controller.numerics = numerics

    @property
    def scheme(self) -> MechanicsSolver:
        """The mechanics solver (the name ``Numerics.scheme`` gives it)."""
        return self.solver

    def __repr__(self):
        return f"Stepper({self.solver.name}, dt = {self.numerics.dt:g} s, model = {self.model!r})"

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
        _, residual_sq, drive_sq = self.force_residual(
            state.displacement, model.fft.forward(state.displacement), fields, mechanics)
        return self._relative(residual_sq, drive_sq)

    def force_residual(self, displacement, displacement_hat, fields, mechanics):
        """:meth:`Model.force_residual <spectralcell.model.Model.force_residual>`
        with the drive's norm raised to at least ξ v_f ‖ρ‖, v_f =
        ``Numerics.equilibrium_speed_floor``: where the forces that drive a
        stage vanish, the relative residual measures the cell's speed
        against v_f (see the module docs)."""
        residual, residual_sq, drive_sq = self.model.force_residual(
            displacement, displacement_hat, fields, mechanics)
        speed = self.numerics.equilibrium_speed_floor
        if speed > 0.0:
            floor = self.model.cell.friction * speed
            drive_sq = max(drive_sq, floor * floor * float(np.vdot(fields.rho, fields.rho)))
        return residual, residual_sq, drive_sq

    @staticmethod
    def _relative(residual_sq, drive_sq):
        if drive_sq == 0.0:
            return 0.0 if residual_sq == 0.0 else math.inf
        return math.sqrt(residual_sq / drive_sq)

    def step(self, state: State, dt_limit: float | None = None):
        """One accepted step; returns ``(new_state, StepInfo)``.

        ``dt_limit`` caps the step (to land on an output time). The
        sub-steps: the schemes and buffers of the step (:meth:`_begin`),
        the phase fields the mechanics sees and the force imbalance
        (:meth:`_prepare`), trial steps until the controller accepts one
        (:meth:`_attempt`, retried shorter by
        :meth:`~spectralcell.control.StepController.settle`), the phase
        update (:meth:`_update_phases`), the checks, the next step size
        and the new state. ``StepInfo.ffts`` is the FFT engine's count.
        """
        fft, controller = self.model.fft, self.controller
        counted = fft.transform_count
        history_known = state.velocity is not None and state.previous_dt > 0
        dt = controller.first_step(state, history_known, dt_limit)
        work = self._begin(state, history_known)
        self._prepare(work, dt)
        # an inner solve need not go below a tenth of the equilibrium tolerance
        drive_sq = work.drive_sq
        work.floor = (0.1 * self.numerics.equilibrium_tolerance * math.sqrt(drive_sq)
                      if drive_sq else 0.0)
        trial, dt, rejected = controller.settle(self._attempt, work, dt)
        if trial.explicit_hat is None:  # dt reached its floor while rejected
            self._advance(work, trial, dt)
        rho_new, psi_new, phase_hats = self._update_phases(work, trial, dt)
        self._check(work.phases_finite, trial.finite, trial.largest, state, dt)
        dt_next = controller.next_step(dt, trial.change, trial.error, work.error_control)
        previous = (None, None)
        if self.time_scheme.needs_previous_phases:
            previous = (np.stack([state.rho, state.psi]), self._phase_hats(work))
        new_state = State(rho_new, psi_new, work.displacement, state.time + dt, state.step + 1,
                          dt_next, work.velocity, phase_hats, trial.result.total_hat, dt,
                          *previous)
        return new_state, StepInfo(dt, work.residual, trial.change, rejected, work.iterations,
                                   fft.transform_count - counted, trial.error,
                                   self._settled(work, trial), work.stagnations)

    def _begin(self, state, history_known) -> _StepWork:
        """The schemes of this step, the start spectra and the buffers.

        The time scheme's mechanics needs the previous velocity; its phase
        update (with the extrapolated phase fields) also the previous phase
        fields, and no force term that limits the step unless it stays stable
        with that update (:meth:`~spectralcell.model.Model.phase_history_allowed`:
        the explicit cortical tension went unstable through the extrapolated
        shape at its backward-Euler limit; docs/model.md, "Time order: BDF2
        for the mechanics and the phase fields")."""
        model, fft, scheme = self.model, self.model.fft, self.time_scheme
        if not model.mechanics_history_allowed():
            # BDF2's history destabilises a lagged contact that the increment
            # spring keeps stable with backward Euler (docs/model.md, "The
            # contact's increment spring")
            scheme = self.start_scheme
        # the step can take the time scheme where the history it needs is known
        history_met = history_known or not scheme.needs_previous_velocity
        phase_history = (history_met and scheme.needs_previous_phases
                         and state.previous_phases is not None
                         and state.previous_phase_hats is not None
                         and model.phase_history_allowed())
        current_hats = state.phase_hats
        if current_hats is None and scheme.needs_previous_phases:  # kept for the next step
            stack = fft.empty_real((2,))
            stack[0], stack[1] = state.rho, state.psi
            current_hats = fft.forward(stack)
        model.set_time(state.time)  # time-dependent terms (moving plates) at the step's start
        u_hat = state.displacement_hat
        if u_hat is None:
            u_hat = fft.forward(state.displacement)
        velocity = fft.empty_real((2,))
        return _StepWork(state, scheme if history_met else self.start_scheme,
                         scheme if phase_history else self.start_scheme, phase_history,
                         current_hats, u_hat, fft.empty_real((2,)), velocity,
                         fft.empty_real((2,)) if phase_history else velocity,
                         self.controller.error_control(history_known))

    def _prepare(self, work: _StepWork, dt: float):
        """Phase fields the step's mechanics and explicit terms see (φ, or φ*
        extrapolated to the step's end), their derivatives and coefficients,
        the force imbalance r₀ at u and the equilibrium residual."""
        model, state = self.model, work.state
        if work.phase_history:
            omega = work.phase_scheme.extrapolation(dt, state.previous_dt)
            phases = model.fft.empty_real((2,))
            kernels.extrapolate(state.rho, state.psi, state.previous_phases, omega, phases)
            hats = (1.0 + omega) * work.current_hats - omega * state.previous_phase_hats
            work.fields = model.fields(phases[0], phases[1], hats)
        else:
            work.fields = model.fields(state.rho, state.psi, work.current_hats)
        work.mechanics = model.mechanics(work.fields)
        work.r0, residual_sq, work.drive_sq = self.force_residual(
            state.displacement, work.u_hat, work.fields, work.mechanics)
        work.residual = self._relative(residual_sq, work.drive_sq)

    def _attempt(self, work: _StepWork, dt: float, retried: bool) -> _Trial:
        """A trial step of length ``dt``: the mechanics solve, its error
        estimate and the phase change (with the explicit phase-field terms
        where the error control does not reject it already)."""
        state, numerics = work.state, self.numerics
        if retried and work.phase_history:  # the extrapolation depends on Δt
            self._prepare(work, dt)
        scheme = work.mechanics_scheme
        coefficients = scheme.mechanics(self.model.cell.friction, dt, state.previous_dt)
        rhs = scheme.right_hand_side(work.r0, coefficients, state.velocity)
        guess = (None if state.velocity is None or not self.solver.iterative
                 else state.velocity * dt)
        result = self.solver.solve(self.model, work.mechanics, rhs, coefficients.mass, numerics,
                                   work.floor, guess, base_hat=work.u_hat)
        work.iterations += result.iterations
        work.stagnations += result.stagnated
        error, shrink = float("nan"), 1.0
        if work.error_control:
            error, shrink = self.controller.error_shrink(result.increment, state, dt)
        trial = _Trial(result, coefficients, error, shrink)
        if shrink < 1.0:
            # rejected already: the advective change (for the same shrink
            # as if both were tested together) without the phase work
            trial.change = kernels.advective_change(result.increment, work.fields.grad_rho,
                                                    work.fields.grad_psi)
        else:
            self._advance(work, trial, dt)
            changes = work.changes
            trial.change = dt * max(changes) if not any(c != c for c in changes) else math.nan
        if not math.isfinite(trial.change):
            raise NonFiniteError(
                f"the displacement became non-finite at step {state.step + 1}, "
                f"t = {state.time + dt:.6g} s (dt = {dt:.3g} s); the forces are not "
                "finite: check the parameters, reduce dt or max_phase_change")
        return trial

    def _advance(self, work: _StepWork, trial: _Trial, dt: float):
        """u⁺, δ/Δt, the advecting velocity u̇⁺ (with Σ ρ² |ξ u̇⁺|² for an
        inner solve) and the transforms of the explicit phase-field terms."""
        increment = trial.result.increment
        trial.finite, trial.largest = kernels.advance_displacement(
            work.state.displacement, increment, dt, work.displacement, work.velocity)
        if self.solver.iterative:
            friction = self.model.cell.friction
            # the rate of a step without phase history only measures (rate
            # is then the velocity array itself: write elsewhere)
            out = work.rate if work.phase_history else self.model.fft.empty_real((2,))
            previous = (work.state.velocity if work.mechanics_scheme.needs_previous_velocity
                        else increment)
            norm = kernels.bdf2_rate(work.fields.rho, increment, previous,
                                     *trial.coefficients.rate_weights, out)
            trial.rate_sq = friction * friction * norm
        trial.explicit_hat = self.model.fft.forward_each(2, partial(self._explicit_part, work))

    def _explicit_part(self, work: _StepWork, index: int, out):
        """N(φ, u̇⁺) + S φ of field ``index`` (0: ρ, 1: ψ; φ extrapolated
        with history) into ``out``; the kernel also gives max |u̇⁺·∇φ|, the
        advective change per unit time."""
        fields, cell = work.fields, self.model.cell
        phi, grad, hessian = ((fields.rho, fields.grad_rho, fields.hessian_rho) if index == 0
                              else (fields.psi, fields.grad_psi, fields.hessian_psi))
        work.changes[index] = kernels.phase_explicit(
            phi, grad, hessian, work.rate, cell.diffusion, cell.well_depth, self.stabilisation,
            self.model._gradient_floor, out)

    @staticmethod
    def _phase_hats(work: _StepWork):
        """rfft2 of (ρ, ψ) at the step's start."""
        return work.current_hats if work.current_hats is not None else work.fields.hats

    def _update_phases(self, work: _StepWork, trial: _Trial, dt: float):
        """(c + S − DΔ) φ⁺ = a φ − b φ_prev + N + S φ* with the phase
        scheme's weights; returns (ρ⁺, ψ⁺, their rfft2)."""
        scheme, state = work.phase_scheme, work.state
        weights = scheme.phase_weights(dt, state.previous_dt)
        phi_hats = self._phase_hats(work)
        previous_hats = state.previous_phase_hats if scheme.needs_previous_phases else phi_hats
        if self.numerics.phase_advection == "exact":
            undamp_advection(self.model, self.stabilisation, work.fields, work.rate,
                             trial.explicit_hat, weights, phi_hats, previous_hats)
        phase_hats = self.model.fft.empty_spectral((2,))
        update = partial(self._update_phase, work, trial.explicit_hat, weights, phi_hats,
                         previous_hats, phase_hats)
        rho_new, psi_new = self.model.fft.inverse_each(2, update)
        return rho_new, psi_new, phase_hats

    def _update_phase(self, work, explicit_hat, weights, phi_hats, previous_hats, phase_hats,
                      index, out):
        """The phase update of field ``index`` into ``phase_hats`` and the
        scaled coefficients into ``out`` (the inverse transform's input)."""
        model, part = self.model, slice(index, index + 1)
        work.phases_finite[index] = kernels.phase_update(
            phi_hats[part], previous_hats[part], explicit_hat[part], *weights,
            self.stabilisation, model.cell.diffusion, model._kx, model._ky,
            model.fft.inverse_scale, phase_hats[part], out[np.newaxis])

    def _settled(self, work: _StepWork, trial: _Trial) -> float:
        """The residual after the mechanics (NaN without an inner solve):
        ξ u̇⁺ = r(u⁺, φ) up to what the inner solve left, which is added (a
        stagnated solve must not look settled)."""
        if not self.solver.iterative:
            return float("nan")
        norm = math.sqrt(trial.rate_sq) + trial.result.residual_norm
        return self._relative(norm * norm, work.drive_sq)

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


def undamp_advection(model, stabilisation, fields, velocity, explicit_hat, weights, phi_hats,
                     previous_hats):
    """Centre the phase update's stabilisation on the phase fields carried by
    the advection (``Numerics.phase_advection = "exact"``; docs/model.md,
    "The phase fields' transport"): ``explicit_hat`` (the explicit terms'
    spectra, the advection −v·∇φ of ``fields`` by ``velocity`` included) is
    corrected in place (:func:`~spectralcell.kernels.undamp_advection`);
    ``weights`` are the scheme's (a, b, c), ``phi_hats`` and
    ``previous_hats`` the spectra of the step's start and of the step
    before, ``fields.hats`` those the explicit terms were evaluated on. Two
    forward transforms."""
    fft = model.fft
    grads = (fields.grad_rho, fields.grad_psi)

    def fill(index, out):
        kernels.advection(velocity, grads[index], out)

    advection_hat = fft.forward_each(2, fill)
    current, previous, diagonal = weights
    kernels.undamp_advection(explicit_hat, advection_hat, phi_hats, previous_hats, fields.hats,
                             current, previous, diagonal, stabilisation, model.cell.diffusion,
                             model._kx, model._ky)


# the integrate() loop and its History live in spectralcell.integration
from .integration import History, integrate  # noqa: E402,F401
