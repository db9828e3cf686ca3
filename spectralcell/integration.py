"""The integrate() loop: steps a :class:`~spectralcell.stepping.Stepper` to a
time or to mechanical equilibrium, records the time series and drives the
streamed output and the progress bar."""

from __future__ import annotations

import sys
from dataclasses import dataclass, field

from .stepping import NonFiniteError, State, Stepper


@dataclass
class History:
    """Time series recorded by :func:`integrate` (plain lists, one entry per
    recorded step)."""

    time: list = field(default_factory=list)
    dt: list = field(default_factory=list)
    residual: list = field(default_factory=list)
    phase_change: list = field(default_factory=list)
    iterations: list = field(default_factory=list)
    rejected: list = field(default_factory=list)
    error: list = field(default_factory=list)
    diagnostics: dict = field(default_factory=dict)
    ffts: int = 0
    steps: int = 0
    converged: bool = False
    #: residual of the final state when the run stopped at equilibrium, else
    #: the residual at the start of the last step
    final_residual: float = float("nan")

    def record(self, state, info, diagnostics):
        self.time.append(state.time)
        self.dt.append(info.dt)
        self.residual.append(info.residual)
        self.phase_change.append(info.phase_change)
        self.iterations.append(info.iterations)
        self.rejected.append(info.rejected)
        self.error.append(info.error)
        for name, value in diagnostics.items():
            self.diagnostics.setdefault(name, []).append(value)


def _progress_enabled(progress):
    if progress is None:
        return sys.stderr.isatty()
    return bool(progress)


def integrate(stepper: Stepper, state: State, t_end: float, *, until_equilibrium=False,
              diagnostics=None, every=1, progress=None, max_steps=None, callback=None,
              output=None, history=None):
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
    diagnostics : dict of name -> callable(state) -> float, optional
        Evaluated on the recorded states.
    every : int
        Record every ``every`` steps (and the last).
    progress : bool or None
        tqdm progress bar over simulation time; None: only on a terminal.
    max_steps : int, optional
        Largest number of steps (counted by ``history``).
    callback : callable(state, info), optional
    output : spectralcell.streaming.StreamingOutput, optional
        Streams the records, snapshots and checkpoints to files instead of
        keeping the records in the History (whose lists then stay empty:
        memory does not grow with the run).
    history : History, optional
        Counters to continue (a resumed run); a new History by default.

    Returns
    -------
    (State, History)
    """
    from tqdm.auto import tqdm

    diagnostics = diagnostics or {}
    history = History() if history is None else history

    def record(recorded, info):
        values = {k: f(recorded) for k, f in diagnostics.items()}
        if output is None:
            history.record(recorded, info, values)
        else:
            output.record(recorded, info, values)

    if output is not None:
        output.start(state)
    tolerance = stepper.numerics.equilibrium_tolerance
    bar = tqdm(total=float(t_end), initial=float(state.time), unit="s", unit_scale=False,
               disable=not _progress_enabled(progress), leave=False,
               bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} s [{elapsed}<{remaining}{postfix}]")
    try:
        while state.time < t_end * (1 - 1e-12):
            if max_steps is not None and history.steps >= max_steps:
                break
            remaining = t_end - state.time
            try:
                new_state, info = stepper.step(state, dt_limit=remaining)
            except NonFiniteError as error:
                error.state, error.history = state, history
                if output is not None:  # the last good state: snapshot and checkpoint
                    output.finish(state, history)
                raise
            history.ffts += info.ffts
            history.final_residual = info.residual
            if until_equilibrium and info.residual <= tolerance:
                history.converged = True
                if history.steps == 0 or history.steps % every:
                    record(state, info)
                break
            state = new_state
            history.steps += 1
            settled = until_equilibrium and info.settled_residual <= tolerance
            if settled:
                history.converged = True
                history.final_residual = info.settled_residual
            if history.steps % every == 0 or state.time >= t_end * (1 - 1e-12) or settled:
                record(state, info)
            if output is not None:
                output.after_step(state, history)
            if settled:
                if callback is not None:
                    callback(state, info)
                break
            if callback is not None:
                callback(state, info)
            bar.update(info.dt)
            bar.set_postfix_str(f"dt={info.dt:.2g} res={info.residual:.2g}", refresh=False)
    except KeyboardInterrupt:
        if output is not None:  # keep what was computed, resumable from here
            output.finish(state, history)
        raise
    finally:
        bar.close()
    if output is not None:
        output.finish(state, history)
    return state, history
