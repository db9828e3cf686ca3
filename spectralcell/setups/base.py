"""The Run: a ready-to-execute set-up, and the parameter machinery of set-ups."""

from __future__ import annotations

import dataclasses
import logging
import time as _time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..params import check_choice, check_number

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Parameter:
    """One set-up parameter: default, unit, allowed range or choices, help."""

    name: str
    default: Any
    unit: str = "1"
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple | None = None
    integer: bool = False
    doc: str = ""

    def validate(self, value):
        if self.choices is not None:
            return check_choice(self.name, value, self.choices)
        return check_number(self.name, value, self.unit, self.low, self.high, self.low_open,
                            self.high_open, self.integer)

    def parse(self, text: str):
        """Parse a command-line string (never evaluated as code)."""
        if self.choices is not None:
            return self.validate(text)
        try:
            value = int(text) if self.integer else float(text)
        except ValueError:
            kind = "an integer" if self.integer else "a number"
            raise ValueError(f"{self.name} = {text!r} is not {kind}"
                             f"{'' if self.unit in ('', '1') else f' ({self.unit})'}") from None
        return self.validate(value)

    def describe(self) -> str:
        unit = "" if self.unit in ("", "1") else f" {self.unit}"
        if self.choices is not None:
            allowed = f"one of {', '.join(map(str, self.choices))}"
        else:
            lo = "" if self.low is None else f"{self.low} {'<' if self.low_open else '<='} "
            hi = "" if self.high is None else f" {'<' if self.high_open else '<='} {self.high}"
            allowed = f"{lo}{self.name}{hi}" if (lo or hi) else "any number"
        return f"{self.name} = {self.default}{unit}  ({allowed}) {self.doc}".rstrip()


def resolve_parameters(setup: str, declared: dict[str, Parameter], given: dict) -> dict:
    """Defaults updated by ``given``; unknown names and bad values raise ValueError."""
    unknown = sorted(set(given) - set(declared))
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown} for set-up {setup!r}; "
                         f"valid: {sorted(declared)}")
    values = {name: p.default for name, p in declared.items()}
    for name, value in given.items():
        values[name] = declared[name].validate(value)
    return values


@dataclass
class Run:
    """A set-up ready to execute.

    Attributes
    ----------
    setup : str
        Registry name of the set-up.
    parameters : dict
        The set-up's parameters (validated); rebuild with
        ``spectralcell.setups.get(setup)(**parameters)``.
    model, stepper, state
        The model, its stepper and the initial state.
    t_end : float
        Largest simulation time, s.
    until_equilibrium : bool
        Stop at mechanical equilibrium (quasi-static runs).
    postprocess : callable(run, state, history, elapsed) -> xarray.Dataset
    title : str
    """

    setup: str
    parameters: dict
    model: Any
    stepper: Any
    state: Any
    t_end: float
    until_equilibrium: bool
    postprocess: Callable
    title: str
    diagnostics: dict = dataclasses.field(default_factory=dict)

    def __repr__(self):
        changed = ", ".join(f"{k}={v!r}" for k, v in self.parameters.items())
        return (f"Run({self.setup!r}: {self.model.geometry.name}, grid "
                f"{self.model.grid.shape[0]}×{self.model.grid.shape[1]}, "
                f"{self.stepper.scheme.name} dt ≤ {self.stepper.numerics.dt:g} s, "
                f"t_end = {self.t_end:g} s; {changed})")

    def execute(self, progress=None):
        """Integrate and post-process; returns the result dataset."""
        from ..stepping import NonFiniteError, integrate

        start = _time.perf_counter()
        try:
            state, history = integrate(self.stepper, self.state, self.t_end,
                                       until_equilibrium=self.until_equilibrium,
                                       diagnostics=self.diagnostics, progress=progress)
        except NonFiniteError as error:
            self.final_state, self.history = error.state, error.history
            dataset = self.postprocess(self, error.state, error.history,
                                       _time.perf_counter() - start)
            dataset.attrs["status"] = f"failed: {error}"
            raise RunFailed(str(error), dataset) from error
        elapsed = _time.perf_counter() - start
        if self.until_equilibrium and not history.converged:
            logger.warning("%s: no equilibrium within t_end = %g s (residual %.3g > %.3g)",
                           self.setup, self.t_end, history.residual[-1] if history.residual
                           else float("nan"), self.stepper.numerics.equilibrium_tolerance)
        self.final_state = state
        self.history = history
        dataset = self.postprocess(self, state, history, elapsed)
        dataset.attrs["status"] = "completed" if (history.converged or not self.until_equilibrium) \
            else "stopped at t_end before equilibrium"
        return dataset


class RunFailed(RuntimeError):
    """A run stopped by a non-finite or runaway step. ``dataset`` holds the
    last good state (post-processed), so nothing computed is lost."""

    def __init__(self, message, dataset):
        super().__init__(message)
        self.dataset = dataset


def history_variables(history, extra_units: dict) -> dict:
    """Time-series variables of a :class:`~spectralcell.stepping.History`."""
    data = {
        "dt": ("time", np.asarray(history.dt), {"units": "s", "long_name": "time step taken"}),
        "equilibrium_residual": ("time", np.asarray(history.residual), {
            "units": "1", "long_name": "relative force-balance residual ‖ρ(∇·Σ+F)‖/‖ρ b‖ "
                                       "at the start of the step"}),
        "phase_change": ("time", np.asarray(history.phase_change), {
            "units": "1", "long_name": "largest advective phase-field change in the step"}),
        "cg_iterations": ("time", np.asarray(history.iterations), {
            "units": "1", "long_name": "inner CG iterations in the step"}),
        "rejected_steps": ("time", np.asarray(history.rejected), {
            "units": "1", "long_name": "shortened retries before the step was accepted"}),
    }
    for name, values in history.diagnostics.items():
        unit, long_name = extra_units[name]
        data[name] = ("time", np.asarray(values), {"units": unit, "long_name": long_name})
    return data
