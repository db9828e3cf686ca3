"""One table of a run's time series: name → (source, units, long_name).

Every run records, once per recorded step, the series of :data:`STEP_SERIES`
(the clock and the stepper's own report of the step, its
:class:`~spectralcell.stepping.StepInfo`) and the diagnostics its set-up
registers in a :class:`Diagnostics` table (functions of the state, each
with its units and long name, as pyqg's ``add_diagnostic``). A
:class:`Schema` joins the two: it makes the row of one record
(:meth:`Schema.row`), which the in-memory
:class:`~spectralcell.integration.History` keeps and the result stream
(:class:`~spectralcell.streaming.StreamingOutput`) appends to the file under
the same names, and it makes the dataset's time-series variables
(:meth:`Schema.variables`) from the History. Nothing else restates a series'
name, units or long name.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class Series:
    """One time series.

    Parameters
    ----------
    name : str
        Variable name in the History, the stream and the dataset.
    source : callable(state, info) -> float
        Its value for a recorded state and the
        :class:`~spectralcell.stepping.StepInfo` of the step that made it.
    units : str
    long_name : str
    """

    name: str
    source: Callable
    units: str
    long_name: str

    def value(self, state, info) -> float:
        """The value recorded for ``state`` (None becomes NaN)."""
        value = self.source(state, info)
        return math.nan if value is None else value


def _from_step(attribute: str) -> Callable:
    def source(_state, info):
        return getattr(info, attribute)

    source.__name__ = f"step_{attribute}"
    return source


def _time(state, _info):
    return state.time


#: the series of every run, in the order they are recorded: the clock and
#: the stepper's report of the step (docs/model.md, 'Equilibrium test' and
#: 'Adaptive step')
STEP_SERIES = {series.name: series for series in (
    Series("time", _time, "s", "time"),
    Series("dt", _from_step("dt"), "s", "time step taken"),
    Series("equilibrium_residual", _from_step("residual"), "1",
           "relative force-balance residual ‖ρ(∇·Σ+F)‖/max(‖ρ b‖, ξ v_f ‖ρ‖) at the start "
           "of the step (v_f: equilibrium_speed_floor)"),
    Series("phase_change", _from_step("phase_change"), "1",
           "largest advective phase-field change in the step"),
    Series("cg_iterations", _from_step("iterations"), "1", "inner CG iterations in the step"),
    Series("rejected_steps", _from_step("rejected"), "1",
           "shortened retries before the step was accepted"),
    Series("time_error", _from_step("error"), "1",
           "estimated relative local time error of the step (NaN: not estimated)"),
)}


class Diagnostics(Mapping):
    """A set-up's registry of diagnostics: functions of the state recorded
    as time series, each with its units and long name.

    A mapping name → function(state) -> float (the functions in the order
    they were added); :meth:`add` registers one.

    >>> table = Diagnostics()
    >>> table.add("cell_volume", lambda state: 1.0, "µm²", "cell area ∫ρ dΩ")
    >>> table.units["cell_volume"]
    ('µm²', 'cell area ∫ρ dΩ')
    """

    def __init__(self):
        self._functions: dict[str, Callable] = {}
        self._units: dict[str, tuple[str, str]] = {}

    @classmethod
    def from_tables(cls, functions: dict, units: dict) -> "Diagnostics":
        """A registry from ``{name: function}`` and ``{name: (units, long_name)}``."""
        table = cls()
        for name, function in functions.items():
            if name not in units:
                raise ValueError(f"diagnostic {name!r} has no units and long name")
            table.add(name, function, *units[name])
        return table

    def add(self, name: str, function: Callable, units: str, long_name: str):
        """Register ``function(state) -> float`` as the series ``name``."""
        if name in STEP_SERIES:
            raise ValueError(f"{name!r} is a series of every run: choose another name")
        self._functions[name] = function
        self._units[name] = (units, long_name)

    def extended(self, other: "Diagnostics") -> "Diagnostics":
        """A new registry: these diagnostics, then those of ``other``."""
        table = Diagnostics()
        for source in (self, other):
            for name, function in source.items():
                table.add(name, function, *source.units[name])
        return table

    @property
    def units(self) -> dict[str, tuple[str, str]]:
        """``{name: (units, long_name)}``."""
        return dict(self._units)

    def __getitem__(self, name):
        return self._functions[name]

    def __iter__(self):
        return iter(self._functions)

    def __len__(self):
        return len(self._functions)


class Schema:
    """The time series of one run: :data:`STEP_SERIES`, then the diagnostics.

    Parameters
    ----------
    diagnostics : Diagnostics, optional
    """

    def __init__(self, diagnostics: Diagnostics | None = None):
        self.entries = dict(STEP_SERIES)
        diagnostics = diagnostics if diagnostics is not None else Diagnostics()
        for name, function in diagnostics.items():
            self.entries[name] = Series(name, _of_state(function), *diagnostics.units[name])

    def row(self, state, info) -> dict:
        """``{name: value}`` of one record."""
        return {name: series.value(state, info) for name, series in self.entries.items()}

    def units(self) -> dict[str, tuple[str, str]]:
        """``{name: (units, long_name)}`` of every series but ``time`` (a coordinate)."""
        return {name: (series.units, series.long_name)
                for name, series in self.entries.items() if name != "time"}

    def variables(self, history) -> dict:
        """The dataset variables ``{name: ("time", values, attrs)}`` of every
        series but ``time``, from a :class:`~spectralcell.integration.History`."""
        records = history.records
        return {name: ("time", np.array(records.get(name, ()), dtype=float),
                       {"units": unit, "long_name": long_name})
                for name, (unit, long_name) in self.units().items()}


def _of_state(function: Callable) -> Callable:
    def source(state, _info):
        return function(state)

    return source


__all__ = ["Series", "STEP_SERIES", "Diagnostics", "Schema"]
