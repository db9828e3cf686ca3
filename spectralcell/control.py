"""Step-size control: the first step, error control, retries, the next step.

docs/model.md, "Adaptive step (accuracy of the interface path)": a step is
accepted only if the advective change of the phase fields, max |δ·∇φ|, is
at most 1.5 × ``Numerics.max_phase_change`` and (with
``Numerics.error_tolerance`` > 0 and the previous step known) the
estimated local time error is at most the tolerance; otherwise it is
retried shorter. The next step grows by at most 2× towards ``Numerics.dt``.
:class:`StepController` makes every one of these decisions; the stepper
only computes the trial steps it asks for.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from . import kernels

logger = logging.getLogger(__name__)


class StepController:
    """Step sizes of a :class:`~spectralcell.stepping.Stepper`.

    Parameters
    ----------
    model : spectralcell.model.Model
        Its force terms may limit the step (``Model.step_limit``).
    numerics : spectralcell.params.Numerics
        ``dt`` (the largest step, s), ``adaptive``, ``max_phase_change``
        and ``error_tolerance``.
    """

    #: a rejected step this short (s) is accepted anyway
    minimum_step = 1e-9
    #: a step is rejected above this multiple of ``max_phase_change``
    change_allowance = 1.5
    #: safety factor on the shrink and growth factors
    safety = 0.9
    #: bounds of the shrink factor for a time error and for a phase change
    error_shrink_floor = 0.2
    change_shrink_floor = 0.1
    #: the largest growth of the next step, and its smallest factor
    growth_limit = 2.0
    growth_floor = 0.2

    def __init__(self, model, numerics):
        self.model, self.numerics = model, numerics
        self._warned_limit = False

    def __repr__(self):
        return f"StepController(dt = {self.numerics.dt:g} s, adaptive = {self.numerics.adaptive})"

    def error_control(self, history_known: bool) -> bool:
        """Whether the step's time error is estimated and controlled (it
        needs the previous step: ``history_known``)."""
        numerics = self.numerics
        return bool(numerics.adaptive and numerics.error_tolerance > 0 and history_known)

    def first_step(self, state, history_known: bool, dt_limit=None) -> float:
        """The step (s) to try first from ``state``, at most ``dt_limit``."""
        numerics = self.numerics
        limit = self.model.step_limit()
        if limit < numerics.dt and not self._warned_limit:
            self._warn_limit(limit)
        dt = min(state.dt or numerics.dt, numerics.dt, limit)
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
        return dt

    def _warn_limit(self, limit):
        """Log once that an explicit force term limits the step to ``limit`` s."""
        model = self.model
        limiting = min(model.forces, key=lambda term: term.step_limit(model.cell, model.grid))
        rule = limiting.step_limit_rule
        logger.warning("the time step is limited to %.3g s (below dt = %.3g s) by the "
                       "explicitly treated force term %s%s", limit, self.numerics.dt,
                       limiting.name, f" ({rule})" if rule else "")
        self._warned_limit = True

    @staticmethod
    def error_estimate(increment, state, dt) -> float:
        """½ max|δ − (Δt/Δt_prev) δ_prev| / max|u|: the local error of a
        backward-Euler step, ½Δt²|ü|, relative to the displacement (with a
        floor of 10⁻³ µm so that a cell at rest does not force tiny steps)."""
        scale = max(float(np.max(np.abs(state.displacement))), 1e-3)
        difference = kernels.difference_max(increment, state.velocity, dt)
        return 0.5 * difference / scale

    def error_shrink(self, increment, state, dt) -> tuple[float, float]:
        """``(error, shrink)``: the estimated error of the increment and the
        factor on ``dt`` it asks for (1 when it is within the tolerance)."""
        tolerance = self.numerics.error_tolerance
        error = self.error_estimate(increment, state, dt)
        shrink = 1.0
        if error > tolerance:
            shrink = max(self.error_shrink_floor, self.safety * math.sqrt(tolerance / error))
        return error, shrink

    def change_shrink(self, change: float, shrink: float) -> float:
        """``shrink`` lowered where the phase change rejects the step."""
        limit = self.numerics.max_phase_change
        if self.numerics.adaptive and change > self.change_allowance * limit:
            shrink = min(shrink, max(self.change_shrink_floor, self.safety * limit / change))
        return shrink

    def settle(self, attempt, work, dt):
        """Trial steps until one is accepted: ``attempt(work, dt, retried)``
        returns a trial with ``change`` (the phase change) and ``shrink``
        (the error control's factor); returns ``(trial, dt, rejected)``."""
        rejected = 0
        while True:
            trial = attempt(work, dt, rejected > 0)
            shrink = self.change_shrink(trial.change, trial.shrink)
            if shrink == 1.0 or dt <= self.minimum_step:
                return trial, dt, rejected
            dt *= shrink
            rejected += 1

    def next_step(self, dt: float, change: float, error: float, error_control: bool) -> float:
        """The step (s) to try after an accepted step ``dt`` with phase change
        ``change`` and estimated error ``error``."""
        numerics = self.numerics
        if not numerics.adaptive:
            return numerics.dt
        limit = numerics.max_phase_change
        growth = self.growth_limit
        if change > 0:
            growth = min(growth, self.safety * limit / change)
        if error_control and error > 0:
            growth = min(growth, self.safety * math.sqrt(numerics.error_tolerance / error))
        return min(numerics.dt, dt * max(growth, self.growth_floor))
