"""The Run: a ready-to-execute set-up, and the parameter machinery of set-ups."""

from __future__ import annotations

import dataclasses
import logging
import time as _time
from dataclasses import dataclass
from pathlib import Path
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


def numerics_parameters(equilibrium_tolerance: float, tolerance_doc: str,
                        error_tolerance: float = 0.0, cg_tolerance: float = 3e-2) -> tuple:
    """The numerical parameters every set-up declares (Numerics, see
    :class:`spectralcell.params.Numerics`), with the set-up's default
    equilibrium tolerance (and local time-error and inner-solve tolerances)."""
    from ..params import SCHEMES

    return (
        Parameter("scheme", "implicit-pcg", choices=SCHEMES,
                  doc="mechanics scheme (semi-implicit: cheaper steps, slower equilibrium)"),
        Parameter("equilibrium_tolerance", equilibrium_tolerance, "1", 0.0, 1.0,
                  low_open=True, doc=tolerance_doc),
        Parameter("max_phase_change", 0.02, "1", 0.0, 0.5, low_open=True,
                  doc="adaptive-step bound on the advective phase-field change"),
        Parameter("adaptive", 1, "1", 0, 1, integer=True,
                  doc="1: shorten steps in fast transients (accuracy); 0: fixed dt"),
        Parameter("error_tolerance", error_tolerance, "1", 0.0, 1.0,
                  doc="with adaptive: relative local time error per step (0: no error control)"),
        Parameter("time_order", 2, "1", 1, 2, integer=True,
                  doc="mechanics time stepping: 1 backward Euler, 2 BDF2 (implicit-pcg)"),
        Parameter("cg_tolerance", cg_tolerance, "1", 0.0, 1.0, low_open=True,
                  doc="implicit-pcg: each step's inner solve stops at this fraction of "
                      "its initial residual"),
        Parameter("fft_backend", "auto", choices=("auto", "pyfftw", "scipy"), doc="FFT library"),
        Parameter("fft_threads", 1, "1", 1, 256, integer=True, doc="threads per FFT"),
    )


def material_parameters() -> tuple:
    """The material parameters shared by the spread-cell set-ups (MODEL.md
    defaults): E_C, ν, ξ, γ."""
    return (
        Parameter("cytoplasm_modulus", 1.0, "kPa", 0.0, None, low_open=True, doc="E_C"),
        Parameter("poisson_ratio", 0.5, "1", -1.0, 0.5, low_open=True, doc="ν_C = ν_N"),
        Parameter("friction", 0.004, "nN·s/µm³", 0.0, None, low_open=True, doc="ξ"),
        Parameter("suppression", 0.014, "nN·s/µm³", 0.0, None, doc="γ"),
    )


def cell_from(p: dict, **extra):
    """The :class:`~spectralcell.params.Cell` of resolved set-up parameters
    (``stiffness_ratio`` = E_N/E_C, the shared materials, ``active_stress``,
    ``interface_width``; ``extra`` for anything else, e.g. f)."""
    from ..params import Cell, Material

    check_active_stress(p["active_stress"], p["cytoplasm_modulus"])
    return Cell(cytoplasm=Material(p["cytoplasm_modulus"], p["poisson_ratio"]),
                nucleus=Material(p["cytoplasm_modulus"] * p["stiffness_ratio"],
                                 p["poisson_ratio"]),
                active_stress=p["active_stress"], friction=p["friction"],
                suppression=p["suppression"], interface_width=p["interface_width"], **extra)


#: largest σ0/E_C: the model is linear elasticity, whose strains are of order
#: σ0/E (MODEL.md's set-ups use at most 1)
MAX_ACTIVE_STRESS_RATIO = 10.0


def check_active_stress(active_stress: float, cytoplasm_modulus: float):
    """ValueError unless σ0 <= 10 E_C (strains of order one at most)."""
    if active_stress > MAX_ACTIVE_STRESS_RATIO * cytoplasm_modulus:
        raise ValueError(
            f"active_stress = {active_stress} kPa with cytoplasm_modulus = "
            f"{cytoplasm_modulus} kPa: σ0/E_C = {active_stress / cytoplasm_modulus:.3g} is "
            f"outside the range 0 <= σ0/E_C <= {MAX_ACTIVE_STRESS_RATIO:g} of linear "
            "elasticity (strains of order σ0/E_C)")


def numerics_from(p: dict):
    """The :class:`~spectralcell.params.Numerics` of resolved set-up parameters."""
    from ..params import Numerics

    return Numerics(dt=p["dt"], scheme=p["scheme"],
                    equilibrium_tolerance=p["equilibrium_tolerance"],
                    max_phase_change=p["max_phase_change"], adaptive=p["adaptive"],
                    error_tolerance=p["error_tolerance"], time_order=p["time_order"],
                    cg_tolerance=p["cg_tolerance"],
                    fft_backend=p["fft_backend"], fft_threads=p["fft_threads"])


def check_interface_width(width: float, grid, points: int, length: float,
                          length_name: str = "domain_size"):
    """ValueError unless w ≥ 2Δx, naming the width and grid that would do."""
    if width < 2 * grid.spacing:
        raise ValueError(
            f"interface_width = {width} µm is below two grid spacings (2Δx = "
            f"{2 * grid.spacing:.4g} µm at grid = {points} over {length_name} = {length} µm): "
            f"use interface_width >= {2 * grid.spacing:.4g} µm or grid >= "
            f"{int(np.ceil(2 * length / width / 2) * 2)}")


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
    model : Model
        The model.
    stepper : Stepper
        Its stepper.
    state : State
        The initial state.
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
    #: ``{name: (units, long_name)}`` of the ``diagnostics``
    diagnostic_units: dict = dataclasses.field(default_factory=dict)
    #: the loading programme (:class:`~spectralcell.protocols.Stage` s); empty:
    #: one stage to ``t_end`` (or equilibrium)
    stages: tuple = ()

    def __repr__(self):
        from . import REGISTRY

        declared = REGISTRY[self.setup][1] if self.setup in REGISTRY else {}
        changed = [f"{k}={v!r}" for k, v in self.parameters.items()
                   if k not in declared or declared[k].default != v]
        rest = len(self.parameters) - len(changed)
        settings = ", ".join(changed) + (f"; {rest} more at their defaults" if changed else
                                         f"all {rest} parameters at their defaults")
        return (f"Run({self.setup!r}: {self.model.geometry.name}, grid "
                f"{self.model.grid.shape[0]}×{self.model.grid.shape[1]}, "
                f"{self.stepper.scheme.name} dt ≤ {self.stepper.numerics.dt:g} s, "
                f"t_end = {self.t_end:g} s; {settings})")

    def parameter_record(self) -> dict:
        """Every parameter of the run (the ``parameters`` attribute of results)."""
        model, numerics = self.model, self.stepper.numerics
        return {"setup": self.parameters, "cell": model.cell.to_attrs(),
                "numerics": numerics.to_attrs(), "grid": model.grid.to_dict(),
                "forces": {f.name: f.to_attrs() for f in model.forces}}

    def execute(self, progress=None, *, out=None, overwrite=False, snapshots=None,
                checkpoints=None, flush=None):
        """Integrate and post-process; returns the result dataset.

        Parameters
        ----------
        progress : bool or None
            tqdm progress bar (None: only on a terminal).
        out : path, optional
            Stream the run to this netCDF file as it goes (time series and
            snapshots, see :mod:`spectralcell.streaming`); at the end it is
            replaced by the full dataset. Refuses to replace an existing file
            unless ``overwrite``.
        snapshots, checkpoints, flush : Schedule, optional
            With ``out``: when to save the fields (besides the initial and
            the final state), when to write the checkpoint ``out.checkpoint``
            (default: every 60 s of wall time) and when to append buffered
            records (default: every 10 s of wall time).
        """
        from ..streaming import Schedule

        if out is None:
            return self._integrate_and_postprocess(progress, None, None)
        checkpoints = Schedule(wall=60.0) if checkpoints is None else checkpoints
        flush = Schedule(wall=10.0) if flush is None else flush
        settings = {"t_end": self.t_end, "until_equilibrium": self.until_equilibrium,
                    "snapshots": None if snapshots is None else snapshots.to_dict(),
                    "checkpoints": checkpoints.to_dict(), "flush": flush.to_dict(),
                    "stage": 0, "stage_starts": []}
        output = self._output(Path(out), settings, create=True, overwrite=overwrite)
        return self._integrate_and_postprocess(progress, output, None)

    def resume(self, out, progress=None, *, snapshots=None, checkpoints=None, flush=None,
               checkpoint=None):
        """Continue a run streamed to ``out`` from its checkpoint (see
        :func:`resume`, which also rebuilds the Run). Schedules given here
        replace those of the checkpoint from now on; ``checkpoint`` is what
        :func:`~spectralcell.streaming.read_checkpoint` returned, if read already."""
        from ..stepping import History
        from ..streaming import ResultStream, checkpoint_path, read_checkpoint

        out = Path(out)
        if checkpoint is None:
            checkpoint = read_checkpoint(checkpoint_path(out))
        state, counters, settings, counts, series = checkpoint
        settings = {**settings, "t_end": self.t_end}
        for name, schedule in (("snapshots", snapshots), ("checkpoints", checkpoints),
                               ("flush", flush)):
            if schedule is not None:
                settings[name] = schedule.to_dict()
        ResultStream(out).truncate(*counts, fallback_series=series,
                                   template=self._stream_template())
        history = History(steps=counters["steps"], ffts=counters["ffts"],
                          converged=bool(counters["converged"]),
                          final_residual=counters["final_residual"])
        self.state = state
        output = self._output(out, settings, create=False)
        return self._integrate_and_postprocess(progress, output, history,
                                               stage=settings.get("stage", 0),
                                               stage_starts=settings.get("stage_starts", []),
                                               stage_converged=settings.get("stage_converged",
                                                                            []))

    # -- internals -----------------------------------------------------------------
    def _stream_template(self) -> dict:
        """The layout of the result file (see ResultStream.create)."""
        from .. import io
        from ..streaming import STEP_SERIES

        model = self.model
        grid, dims = model.grid, model.geometry.dims
        cols = model.geometry.output_columns(grid)
        coords = {dims[0]: (grid.y, {"units": "µm", "long_name": dims[0]}),
                  dims[1]: (grid.x[cols], {"units": "µm", "long_name": dims[1]})}
        fields = dict(io.FIELD_LONG_NAMES)
        for name in model.geometry.displacement_names:
            fields[name] = (f"displacement {name}", "µm")
        series = {**STEP_SERIES, **{name: self.diagnostic_units[name]
                                    for name in self.diagnostics}}
        if self.stages:
            series["stage"] = ("1", "index of the protocol stage (0 = first)")
        attrs = io.global_attributes(title=self.title, setup=self.setup, model=model,
                                     parameters=self.parameter_record())
        return {"coords": coords, "field_names": fields, "series": series, "attrs": attrs}

    def _output(self, out, settings, *, create, overwrite=False):
        from ..streaming import ResultStream, Schedule, StreamingOutput

        template = self._stream_template()
        stream = ResultStream.create(out, overwrite=overwrite, **template) if create \
            else ResultStream(out)
        settings = {**settings, "setup": self.setup, "parameters": self.parameters}

        def schedule(entry):
            return None if entry is None else Schedule(**entry)

        return StreamingOutput(stream, field_names=template["field_names"],
                               flush=schedule(settings["flush"]),
                               snapshots=schedule(settings["snapshots"]),
                               checkpoints=schedule(settings["checkpoints"]),
                               run_settings=settings,
                               displacement_names=self.model.geometry.displacement_names,
                               columns=self.model.geometry.output_columns(self.model.grid))

    def _snapshot_variables(self, states) -> dict:
        """Snapshot variables of ``states`` as a streamed run writes them."""
        template = self._stream_template()
        dims = ("snapshot",) + tuple(template["coords"])
        out = {"snapshot_time": ("snapshot", np.array([s.time for s in states]),
                                 {"units": "s", "long_name": "time of the snapshot"})}
        components = dict(zip(self.model.geometry.displacement_names, range(2)))
        cols = self.model.geometry.output_columns(self.model.grid)
        for name, (long_name, unit) in template["field_names"].items():
            if name in components:
                values = [s.displacement[components[name]][:, cols] for s in states]
            else:
                values = [getattr(s, name)[:, cols] for s in states]
            out[f"{name}_snapshot"] = (dims, np.stack(values),
                                       {"units": unit, "long_name": f"{long_name}, snapshot"})
        return out

    def stage_list(self) -> tuple:
        """The stages of the run (one to ``t_end`` when none were given)."""
        from ..protocols import Stage

        if self.stages:
            return tuple(self.stages)
        return (Stage("run", self.t_end, self.until_equilibrium),)

    def _integrate_and_postprocess(self, progress, output, history, stage=0, stage_starts=(),
                                   stage_converged=()):
        from ..stepping import History, NonFiniteError, integrate

        stages = self.stage_list()
        self.stage_starts = list(stage_starts)
        #: whether each stage ended at equilibrium (True) or at its duration
        self.stage_converged = list(stage_converged)
        # without a result file, the states at the ends of a protocol's stages
        # are kept as snapshots (a streamed run takes them anyway)
        self._memory_snapshots = [] if output is None and self.stages else None
        if self._memory_snapshots is not None:
            self._memory_snapshots.append(self.state)
        # a resumed run: the changes of the stages already begun, made again
        for begun, started in zip(stages, self.stage_starts):
            for change in begun.changes:
                change.apply(self.model, started)
        diagnostics = dict(self.diagnostics)
        if self.stages:
            diagnostics["stage"] = lambda _state: float(self.current_stage)
        history = History() if history is None else history
        state = self.state
        start = _time.perf_counter()
        try:
            for index in range(stage, len(stages)):
                current = stages[index]
                self.current_stage = index
                if index >= len(self.stage_starts):  # the stage begins now
                    for change in current.changes:
                        change.apply(self.model, state.time)
                    if current.changes:
                        # the forces jump: a multistep method must not reach
                        # back across the change (BDF2 restarts with Euler)
                        state = dataclasses.replace(state, previous_dt=0.0)
                    self.stage_starts.append(state.time)
                    history.converged = False
                    if output is not None:
                        output.run_settings.update(stage=index, stage_starts=self.stage_starts)
                end = self.stage_starts[index] + current.duration
                if index == len(stages) - 1 and not self.stages:
                    end = self.t_end
                state, history = integrate(self.stepper, state, end,
                                           until_equilibrium=current.until_equilibrium,
                                           diagnostics=diagnostics, progress=progress,
                                           output=output, history=history)
                self.stage_converged.append(bool(history.converged))
                if output is not None:
                    output.run_settings.update(stage_converged=self.stage_converged)
                if self._memory_snapshots is not None and \
                        state.time != self._memory_snapshots[-1].time:
                    self._memory_snapshots.append(state)
        except NonFiniteError as error:
            self.final_state, self.history = error.state, error.history
            dataset = self._finish(output, error.state, error.history,
                                   _time.perf_counter() - start)
            dataset.attrs["status"] = f"failed: {error}"
            if output is not None:
                _write_final(dataset, output.stream.path)
            raise RunFailed(str(error), dataset) from error
        elapsed = _time.perf_counter() - start
        last = stages[-1]
        if last.until_equilibrium and not history.converged:
            logger.warning("%s: no equilibrium within the stage %r (residual %.3g > %.3g)",
                           self.setup, last.name, history.final_residual,
                           self.stepper.numerics.equilibrium_tolerance)
        self.final_state = state
        self.history = history
        dataset = self._finish(output, state, history, elapsed)
        dataset.attrs["status"] = "completed" if (history.converged or not last.until_equilibrium) \
            else "stopped at t_end before equilibrium"
        if output is not None:
            _write_final(dataset, output.stream.path)
        return dataset

    def _finish(self, output, state, history, elapsed):
        """The set-up's dataset; with a stream, its time series and snapshots
        are read back from the file (the History holds none)."""
        if output is None:
            dataset = self.postprocess(self, state, history, elapsed)
            if self._memory_snapshots:
                dataset = dataset.assign(self._snapshot_variables(self._memory_snapshots))
                dataset = dataset.set_coords("snapshot_time")
            return dataset
        series = output.stream.series(output.records)
        # arrays, not lists: a run of 10⁵ steps would otherwise hold ~40 MB of
        # Python floats while the dataset is made
        full = dataclasses.replace(history)
        full.time = series.pop("time")
        for name, attribute in (("dt", "dt"), ("equilibrium_residual", "residual"),
                                ("phase_change", "phase_change"), ("cg_iterations", "iterations"),
                                ("rejected_steps", "rejected"), ("time_error", "error")):
            setattr(full, attribute, series.pop(name))
        full.diagnostics = series
        dataset = self.postprocess(self, state, full, elapsed)
        for name, variable in output.stream.snapshots().items():
            dataset[name] = variable
        return dataset.set_coords("snapshot_time")


def _write_final(dataset, path):
    """Replace the streamed result file by the full dataset (atomically: if
    the write fails, the streamed file and the checkpoint stay as they were)."""
    from ..io import write_netcdf
    from ..streaming import OutputError, ResultStream, checkpoint_path

    try:
        write_netcdf(dataset, path, overwrite=True, unlimited_dims=("time", "snapshot"))
    except OSError as error:
        reason = getattr(error, "strerror", None) or str(error)
        message = (f"writing {path} failed at the end of the run: {reason}; the streamed "
                   f"results in {path} and the checkpoint {checkpoint_path(path)} are intact: "
                   f"free the space and run `spectralcell resume {path}` to write it")
        raise (OutputError(error.errno, message) if error.errno else OutputError(message)) \
            from error
    ResultStream(path).remove_mirror()


def resume(out, *, t_end=None, progress=None, snapshots=None, checkpoints=None, flush=None):
    """Continue the run streamed to ``out`` from its checkpoint ``out.checkpoint``.

    The run is rebuilt from the parameters in the checkpoint. ``t_end``
    (s) extends (or shortens) the run; by default the original one.
    ``snapshots``, ``checkpoints``, ``flush`` (:class:`~spectralcell.streaming.Schedule`)
    replace the run's schedules from the checkpoint on. Returns the result
    dataset, which is also written to ``out``.
    """
    from . import get
    from ..streaming import checkpoint_path, read_checkpoint

    checkpoint = read_checkpoint(checkpoint_path(out))
    settings = checkpoint[2]
    run = get(settings["setup"])(**settings["parameters"])
    if t_end is not None:
        run.t_end = check_number("t_end", t_end, "s", 0.0, None, low_open=True)
    else:
        run.t_end = settings["t_end"]
    return run.resume(out, progress=progress, snapshots=snapshots, checkpoints=checkpoints,
                      flush=flush, checkpoint=checkpoint)


class RunFailed(RuntimeError):
    """A run stopped by a non-finite or runaway step. ``dataset`` holds the
    last good state (post-processed), so nothing computed is lost."""

    def __init__(self, message, dataset):
        super().__init__(message)
        self.dataset = dataset


def complete_dataset(ds, run, history, elapsed, scalars: dict, diagnostic_units: dict):
    """The common end of a set-up's post-processing: the run's scalars
    (steps, FFT count, wall time, convergence, final residual) and the
    set-up's own ``scalars`` ``{name: (value, units, long_name)}`` as 0-d
    variables, the time series, and the global attributes of the output
    contract."""
    from .. import io

    common = {
        "steps": (history.steps, "1", "time steps taken"),
        "fft_count": (history.ffts, "1", "FFTs performed (estimate from the step structure)"),
        "wall_time": (elapsed, "s", "wall-clock time of the run"),
        "converged": (int(history.converged), "1",
                      "1 if the (last) equilibrium test was met"),
        "final_residual": (history.final_residual, "1",
                           "equilibrium residual of the final state if converged, else at "
                           "the start of the last step"),
    }
    for name, (value, unit, long_name) in {**scalars, **common}.items():
        ds[name] = ((), value, {"units": unit, "long_name": long_name})
    ds = ds.assign(history_variables(history, diagnostic_units))
    ds.attrs.update(io.global_attributes(title=run.title, setup=run.setup, model=run.model,
                                         parameters=run.parameter_record()))
    return ds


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
        "time_error": ("time", np.asarray(history.error, dtype=float), {
            "units": "1", "long_name": "estimated relative local time error of the step "
                                       "(NaN: not estimated)"}),
    }
    for name, values in history.diagnostics.items():
        unit, long_name = extra_units[name]
        data[name] = ("time", np.asarray(values), {"units": unit, "long_name": long_name})
    return data
