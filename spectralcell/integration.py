"""The integrate() loop: steps a :class:`~spectralcell.stepping.Stepper` to a
time or to mechanical equilibrium, records the time series and drives the
streamed output and the progress bar."""

from __future__ import annotations

import sys
from array import array
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from .series import STEP_SERIES, Diagnostics, Schema
from .statics import static_step
from .stepping import NonFiniteError, State, Stepper


@dataclass
class History:
    """What :func:`integrate` recorded: one row per recorded step of every
    series of the run's :class:`~spectralcell.series.Schema` (``records``:
    ``{name: array of float64}``, the names of the dataset and of the
    streamed file), and the run's counters.

    A streamed run appends the same rows to its file
    (:class:`~spectralcell.streaming.StreamingOutput`); the History is the
    record the dataset is made from, so nothing is read back. A resumed run
    starts from the copy of the records in its checkpoint. Each value takes
    8 bytes (``array.array``), about 1 MB per 10⁴ records of a dozen series.
    """

    records: dict = field(default_factory=dict)
    ffts: int = 0
    steps: int = 0
    #: inner mechanics solves that stagnated (StepInfo.stagnations summed)
    stagnations: int = 0
    converged: bool = False
    #: residual of the final state when the run stopped at equilibrium, else
    #: the residual at the start of the last step
    final_residual: float = float("nan")

    def append(self, row: dict):
        """Add one record ``{name: value}``."""
        for name, value in row.items():
            self.records.setdefault(name, array("d")).append(value)

    def arrays(self, count=None) -> dict:
        """``{name: ndarray}`` of the records (the first ``count``)."""
        return {name: np.array(values, dtype=float)[:count]
                for name, values in self.records.items()}

    @classmethod
    def from_arrays(cls, series: dict, **counters) -> "History":
        """A History holding the records ``{name: values}`` (a checkpoint's copy)."""
        return cls(records={name: array("d", np.ascontiguousarray(values, dtype=float).tobytes())
                            for name, values in series.items()}, **counters)

    def _series(self, name) -> np.ndarray:
        # a copy: a numpy view would pin the array's buffer, and the next
        # append would fail
        return np.array(self.records.get(name, ()), dtype=float)

    # the stepper's series under the names of its StepInfo (benchmarks read these)
    time = property(lambda self: self._series("time"), doc="recorded times, s")
    dt = property(lambda self: self._series("dt"), doc="steps taken, s")
    residual = property(lambda self: self._series("equilibrium_residual"),
                        doc="equilibrium residual at the start of each step")
    phase_change = property(lambda self: self._series("phase_change"))
    iterations = property(lambda self: self._series("cg_iterations"))
    rejected = property(lambda self: self._series("rejected_steps"))
    error = property(lambda self: self._series("time_error"))

    @property
    def diagnostics(self) -> dict:
        """``{name: values}`` of the series that are not the stepper's own."""
        return {name: self._series(name) for name in self.records if name not in STEP_SERIES}


def _progress_enabled(progress):
    if progress is None:
        return sys.stderr.isatty()
    return bool(progress)


class _Progress:
    """The tqdm bar of one :func:`integrate` call (one stage), labelled with
    ``label``. A time-bounded stage counts simulated time (s); a stage that
    ends at equilibrium counts percent of the way to it: the larger of the
    simulated time's fraction of the stage and the residual's progress
    toward the tolerance, log(r0/r)/log(r0/tol), r0 the residual at the
    stage's start (relaxation is about exponential, so this grows about
    linearly and the ETA holds)."""

    def __init__(self, enabled, label, state, t_end, until_equilibrium, tolerance):
        from tqdm.auto import tqdm

        self.start, self.end = float(state.time), float(t_end)
        self.equilibrium, self.tolerance = until_equilibrium, tolerance
        self.start_residual = None
        if until_equilibrium:
            self.bar = tqdm(total=100.0, desc=label, unit="%", disable=not enabled, leave=False,
                            bar_format="{l_bar}{bar}| [{elapsed}<{remaining}{postfix}]")
        else:
            self.bar = tqdm(total=self.end, initial=self.start, desc=label, unit="s",
                            disable=not enabled, leave=False,
                            bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s "
                                       "[{elapsed}<{remaining}{postfix}]")

    def fraction(self, time, residual) -> float:
        """Progress of an equilibrium stage at ``time`` with ``residual``, 0 to 1."""
        span = self.end - self.start
        timed = (time - self.start) / span if span > 0 else 1.0
        r0, tol = self.start_residual, self.tolerance
        if not (np.isfinite(residual) and np.isfinite(r0)):
            toward = 0.0
        elif residual <= tol or r0 <= tol:
            toward = 1.0
        else:
            toward = max(np.log(r0 / residual), 0.0) / np.log(r0 / tol)
        return min(1.0, max(timed, toward))

    def update(self, state, info):
        """After a step (``info``) that led to ``state``."""
        if not self.equilibrium:
            self.bar.update(info.dt)
            self.bar.set_postfix_str(f"dt={info.dt:.2g} res={info.residual:.2g}", refresh=False)
            return
        residual = info.residual
        if self.start_residual is None:  # the first step starts at the stage's start
            self.start_residual = residual
        if np.isfinite(info.settled_residual):
            residual = min(residual, info.settled_residual)
        self.advance_to(100.0 * self.fraction(state.time, residual))
        self.bar.set_postfix_str(f"t={state.time:.3g} s res={residual:.2g}→{self.tolerance:.2g}",
                                 refresh=False)

    def advance_to(self, percent):
        if percent > self.bar.n:
            self.bar.update(percent - self.bar.n)

    def close(self, converged):
        """The end of the stage: an equilibrium reached shows its 100 %."""
        if self.equilibrium and converged:
            self.advance_to(100.0)
        self.bar.refresh()
        self.bar.close()


def integrate(stepper: Stepper, state: State, t_end: float, *, until_equilibrium=False,
              diagnostics=None, every=1, progress=None, max_steps=None, callback=None,
              output=None, history=None, label=None, static=False):
    """Advance ``state`` to ``t_end`` (or to equilibrium).

    Parameters
    ----------
    stepper : Stepper
    state : State
    t_end : float
        Final simulation time, s (the last step is shortened to land on it).
    until_equilibrium : bool
        Stop as soon as the equilibrium residual at the start of a step is
        below ``numerics.equilibrium_tolerance`` (the state then is the
        equilibrium; no step is taken from it), or the residual after a
        step's mechanics (``StepInfo.settled_residual``, schemes with an
        inner solve) is (the step's new state is then the equilibrium).
    diagnostics : Diagnostics or dict of name -> callable(state) -> float, optional
        Evaluated on the recorded states (a plain dict: series without units).
    every : int
        Record every ``every`` steps (and the last).
    progress : bool or None
        tqdm progress bar (None: only on a terminal): simulated time, or with
        ``until_equilibrium`` the percentage of the way to the tolerance.
    max_steps : int, optional
        Largest number of steps (counted by ``history``).
    callback : callable(state, info), optional
    output : spectralcell.streaming.StreamingOutput, optional
        Streams the records (the History's rows), snapshots and checkpoints
        to files.
    history : History, optional
        Counters to continue (a resumed run); a new History by default.
    label : str, optional
        The progress bar's label (the stage's name).
    static : bool
        With ``until_equilibrium``: reach the equilibrium by static steps
        (:func:`spectralcell.statics.static_step`: static solves and the
        phase fields' transport) instead of time steps.

    Returns
    -------
    (State, History)
    """
    history = History() if history is None else history
    loop = _Loop(stepper, state, t_end, until_equilibrium, Schema(_registry(diagnostics)),
                 every, callback, output, history, static and until_equilibrium)
    if output is not None:
        output.start(state)
    bar = _Progress(_progress_enabled(progress), label, state, t_end, until_equilibrium,
                    loop.tolerance)
    try:
        while loop.state.time < t_end * (1 - 1e-12):
            if max_steps is not None and history.steps >= max_steps:
                break
            info, done = loop.advance()
            if done:
                break
            bar.update(loop.state, info)
    except KeyboardInterrupt:
        if output is not None:  # keep what was computed, resumable from here
            output.finish(loop.state, history)
        raise
    finally:
        bar.close(history.converged)
    if output is not None:
        output.finish(loop.state, history)
    return loop.state, history


class _Loop:
    """One :func:`integrate` call: the step, the equilibrium test and the records."""

    def __init__(self, stepper, state, t_end, until_equilibrium, schema, every, callback,
                 output, history, static=False):
        #: the current state: the last one accepted (what an interrupt saves)
        self.state = state
        self.stepper, self.t_end, self.until_equilibrium = stepper, t_end, until_equilibrium
        self.schema, self.every, self.callback = schema, every, callback
        self.output, self.history = output, history
        self.tolerance = stepper.numerics.equilibrium_tolerance
        #: the step: a time step, or a static step (static solve and transport)
        self.step = partial(static_step, stepper) if static else stepper.step

    def record(self, recorded, info):
        """One row of the schema, kept by the History and streamed by the output."""
        row = self.schema.row(recorded, info)
        self.history.append(row)
        if self.output is not None:
            self.output.record(row)

    def advance(self):
        """One step from the current state: ``(info, done)``, done when the run
        reached equilibrium (at the start of the step, or after its mechanics)."""
        history, output, state = self.history, self.output, self.state
        try:
            new_state, info = self.step(state, dt_limit=self.t_end - state.time)
        except NonFiniteError as error:
            error.state, error.history = state, history
            if output is not None:  # the last good state: snapshot and checkpoint
                output.finish(state, history)
            raise
        history.ffts += info.ffts
        history.stagnations += info.stagnations
        history.final_residual = info.residual
        if self.until_equilibrium and info.residual <= self.tolerance:
            history.converged = True
            if history.steps == 0 or history.steps % self.every:
                self.record(state, info)
            return info, True
        self.state = state = new_state
        history.steps += 1
        settled = self.until_equilibrium and info.settled_residual <= self.tolerance
        if settled:
            history.converged = True
            history.final_residual = info.settled_residual
        if history.steps % self.every == 0 or state.time >= self.t_end * (1 - 1e-12) or settled:
            self.record(state, info)
        if output is not None:
            output.after_step(state, history)
        if self.callback is not None:
            self.callback(state, info)
        return info, settled


def _registry(diagnostics) -> Diagnostics:
    """A :class:`~spectralcell.series.Diagnostics` of ``diagnostics`` (a plain
    dict of functions gets series without units)."""
    if isinstance(diagnostics, Diagnostics):
        return diagnostics
    diagnostics = diagnostics or {}
    return Diagnostics.from_tables(diagnostics, {name: ("", name) for name in diagnostics})
