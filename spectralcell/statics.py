"""Quasi-static stages solved as statics (``Numerics.equilibrium_method =
"static"``).

A stage that asks only for its equilibrium need not march the mechanics in
pseudo-time at steps limited by the interface's motion. Each static step
(:func:`static_step`, the contract of :meth:`Stepper.step
<spectralcell.stepping.Stepper.step>`) is:

1. the force imbalance r₀ = ∇·Σ(u) + F_tot(u) for the phase fields as they
   are (their derivatives and the mechanics' coefficients);
2. the static solve A'(ρ, ψ) δ = r₀ (no mass term) by the scheme's inner
   solver, inexact: to ``cg_tolerance`` of its right-hand side (at least to
   a tenth of the equilibrium tolerance), since the transport changes the
   forces by more; u ← u + δ is about the equilibrium of the frozen phase
   fields;
3. the phase fields' transport with the increment δ: the material moved by
   δ carries them, ∂φ/∂s + δ·∇φ = (phase-field relaxation), integrated over
   s ∈ [0, 1] in n substeps of the time scheme's phase update with the
   velocity δ/(n Δt) (n so that each substep changes φ by at most
   ``max_phase_change``, as a time step would; n Δt at least the
   interface's relaxation time w²/D, so that the profile the transport
   strained relaxes at the pace of the outer iteration).

The outer iteration ends when the residual at the start of a step is below
``equilibrium_tolerance`` (the test of :func:`spectralcell.integration.integrate`).
It converges like a fixed point whose rate is the change of the forces
with the interface's position times the displacement (a few per cent):
a handful of static solves. The path agrees with the time-marched one
where the displacement grows in proportion, u(x, t) = a(t) U(x): both move
the phase fields along the flow of U for unit "time". That premise is what limits the method: the equilibrium of
curvature-compensated phase fields depends on the path to it, and where
the shape changes much and not in proportion, or a contact acts, static
steps reach another equilibrium or none (measured at 128²–160²: the
invaginated arcs of the adhesion pattern 4–10 % shallower; plates in plane
strain diverge, the frozen contact force having no stiffness). So only
stages marked :attr:`Stage.quasi_static <spectralcell.protocols.Stage>`
(set-ups with ``SetupSpec.static_equilibrium``: the adhered disk) allow
it, and the run refuses it elsewhere. The time axis of a
static stage counts the pseudo-time of the phase fields' relaxation
applied during the transport (n Δt per static step, Δt = ``Numerics.dt``);
docs/model.md, "Quasi-static stages as statics".
"""

from __future__ import annotations

import math

import numpy as np

from . import kernels, schemes


def static_step(stepper, state, dt_limit=None):
    """One static step from ``state``; ``(new_state, StepInfo)``.

    ``StepInfo.residual`` is the equilibrium residual at the start (when it
    is at or below the tolerance, :func:`~spectralcell.integration.integrate`
    stops there and the new state is not used), ``dt`` the pseudo-time of
    the transport, ``iterations`` those of the static solve.
    """
    from .stepping import NonFiniteError, State, StepInfo

    model, numerics, fft = stepper.model, stepper.numerics, stepper.model.fft
    if not stepper.solver.iterative:
        raise ValueError(f"equilibrium_method = 'static' needs a scheme with an inner solve "
                         f"(scheme = 'implicit-pcg'), not scheme = {numerics.scheme!r}")
    counted = fft.transform_count
    model.set_time(state.time)
    fields = model.fields(state.rho, state.psi, state.phase_hats)
    mechanics = model.mechanics(fields)
    u_hat = state.displacement_hat if state.displacement_hat is not None else fft.forward(
        state.displacement)
    r0, residual_sq, drive_sq = stepper.force_residual(state.displacement, u_hat, fields,
                                                       mechanics)
    residual = stepper._relative(residual_sq, drive_sq)
    if residual <= numerics.equilibrium_tolerance:
        return state, StepInfo(0.0, residual, 0.0, ffts=fft.transform_count - counted)
    floor = 0.1 * numerics.equilibrium_tolerance * math.sqrt(drive_sq)
    # an inexact solve (to cg_tolerance of its residual, at least to the
    # floor): the transport changes the forces by more anyway
    result = stepper.solver.solve(model, mechanics, r0, 0.0, numerics, floor)
    increment = result.increment
    displacement = state.displacement + increment
    if not np.all(np.isfinite(displacement)):
        raise NonFiniteError(f"the static solve at t = {state.time:.6g} s gave a non-finite "
                             "displacement; check the parameters")
    change = kernels.advective_change(increment, fields.grad_rho, fields.grad_psi)
    substeps = max(1, math.ceil(change / numerics.max_phase_change))
    # at least the interface's relaxation time w²/D per static step: the
    # profile the transport strained relaxes with it (else a slow tail)
    relaxation = model.cell.interface_width ** 2 / model.cell.diffusion
    dt = max(numerics.dt, relaxation / substeps)
    if dt_limit is not None and substeps * dt > dt_limit:
        dt = dt_limit / substeps
    rho, psi, hats = transport(stepper, fields, increment / (substeps * dt), substeps, dt)
    new_state = State(rho, psi, displacement, state.time + substeps * dt, state.step + 1,
                      state.dt, None, hats, None, 0.0)
    return new_state, StepInfo(substeps * dt, residual, change / substeps, 0,
                               result.iterations, fft.transform_count - counted,
                               stagnations=int(result.stagnated))


def transport(stepper, fields, velocity, substeps: int, dt: float):
    """The phase fields after ``substeps`` backward-Euler phase updates of
    length ``dt`` (s) with the material ``velocity`` (µm/s, frozen);
    ``fields`` are those of the start. Returns (ρ, ψ, their rfft2)."""
    model, fft = stepper.model, stepper.model.fft
    cell = model.cell
    weights = schemes.scheme_for_order(1).phase_weights(dt, 0.0)
    velocity = np.ascontiguousarray(velocity)
    for substep in range(substeps):
        if substep:
            fields = model.fields(rho, psi, hats)
        explicit = fft.empty_real((2,))
        for index, (phi, grad, hessian) in enumerate((
                (fields.rho, fields.grad_rho, fields.hessian_rho),
                (fields.psi, fields.grad_psi, fields.hessian_psi))):
            kernels.phase_explicit(phi, grad, hessian, velocity, cell.diffusion,
                                   cell.well_depth, stepper.stabilisation,
                                   model._gradient_floor, explicit[index])
        explicit_hat = fft.forward(explicit)
        if stepper.numerics.phase_advection == "exact":
            from .stepping import undamp_advection
            undamp_advection(model, stepper.stabilisation, fields, velocity, explicit_hat,
                             weights, fields.hats, fields.hats)
        hats = fft.empty_spectral((2,))
        finite = kernels.phase_update(fields.hats, fields.hats, explicit_hat, *weights,
                                      stepper.stabilisation, cell.diffusion, model._kx,
                                      model._ky, fft.inverse_scale, hats, explicit_hat)
        if not finite:
            from .stepping import NonFiniteError
            raise NonFiniteError("the phase fields became non-finite in the transport of a "
                                 "static step; reduce max_phase_change")
        rho, psi = fft.inverse(explicit_hat, overwrite_input=True, normalise=False)
    return rho, psi, hats
