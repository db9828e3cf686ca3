"""The one runner of every set-up: stages, streaming, checkpoints, restart,
failures and the result dataset.

A :class:`Run` is a set-up ready to execute (a
:class:`~spectralcell.setups.spec.SetupSpec` makes it from its
:class:`~spectralcell.setups.spec.Parts`). :meth:`Run.execute` runs the
stages one after the other with :func:`~spectralcell.integration.integrate`
(:func:`run_stages`), optionally streaming to a result file with
checkpoints (:func:`open_output`); :meth:`Run.resume` continues a streamed
run from its checkpoint. The time series of the run are one
:class:`~spectralcell.series.Schema` (:meth:`Run.schema`): the in-memory
:class:`~spectralcell.integration.History` and the streamed file record
the same rows, and the dataset is made from the History
(:func:`complete_dataset`). A non-finite step ends the run with
:class:`RunFailed`, which carries the dataset of the last good state.
"""

from __future__ import annotations

import dataclasses
import logging
import time as _time
import uuid
from pathlib import Path

import numpy as np

from .series import Diagnostics, Schema

logger = logging.getLogger(__name__)

#: long name of the ``stage`` series of a staged run (a set-up may say more)
STAGE_LONG_NAME = "index of the protocol stage (0 = first)"


class RunFailed(RuntimeError):
    """A run stopped by a non-finite or runaway step. ``dataset`` holds the
    last good state (post-processed), so nothing computed is lost."""

    def __init__(self, message, dataset):
        super().__init__(message)
        self.dataset = dataset


class Run:
    """A set-up ready to execute.

    Parameters
    ----------
    setup : str
        Registry name of the set-up.
    parameters : dict
        The set-up's parameters (validated); rebuild with
        ``spectralcell.setups.get(setup)(**parameters)``.
    model, stepper, state :
        The model, its stepper and the initial state.
    t_end : float
        Largest simulation time, s.
    until_equilibrium : bool
        Without stages: stop at mechanical equilibrium.
    postprocess : callable(run, state, history, elapsed) -> xarray.Dataset
    title : str
    diagnostics : Diagnostics or dict of name -> callable(state), optional
        The set-up's time series (a dict needs ``diagnostic_units``,
        ``{name: (units, long_name)}``).
    stages : tuple of Stage
        The loading programme; empty: one stage to ``t_end`` (or equilibrium).
    facts : dict, optional
        The set-up's derived numbers, for its post-processing.
    spec : SetupSpec, optional
    stage_long_name : str
        Long name of the ``stage`` series of a staged run.
    """

    def __init__(self, setup, parameters, model, stepper, state, t_end, until_equilibrium,
                 postprocess, title, diagnostics=None, diagnostic_units=None, stages=(), *,
                 facts=None, spec=None, stage_long_name=STAGE_LONG_NAME):
        self.setup, self.parameters = setup, parameters
        self.model, self.stepper, self.state = model, stepper, state
        self.t_end, self.until_equilibrium = t_end, until_equilibrium
        self.postprocess, self.title = postprocess, title
        if not isinstance(diagnostics, Diagnostics):
            diagnostics = Diagnostics.from_tables(diagnostics or {}, diagnostic_units or {})
        self.diagnostics = diagnostics
        self.stages = tuple(stages)
        self.facts = dict(facts or {})
        self.spec = spec
        self.stage_long_name = stage_long_name
        #: start time of each stage begun, and whether each stage ended at equilibrium
        self.stage_starts, self.stage_converged = [], []
        self.current_stage = 0
        self.final_state = self.history = None
        self._memory_snapshots = None
        #: the run's identity (uuid4 hex), made by :meth:`execute`, kept by a resume
        self.run_id = None
        #: a finished run extended by resume: ``{"equilibrium": bool}`` (does the
        #: last stage, now ending at ``t_end``, keep its equilibrium test?)
        self.extension = None

    @classmethod
    def from_spec(cls, spec, p: dict) -> "Run":
        """The run of a :class:`~spectralcell.setups.spec.SetupSpec` at resolved parameters."""
        model_name = p.get("interface_model", "seed")
        if model_name not in spec.interface_models:
            raise ValueError(
                f"interface_model = {model_name!r} is not available for set-up {spec.name!r} "
                f"yet (its contact, energy or surface terms are the seed's); available: "
                f"{list(spec.interface_models)}")
        parts = spec.build(p)
        until = spec.until_equilibrium(p)
        run = cls(spec.name, p, parts.model, parts.stepper, parts.state, spec.end_time(parts),
                  until, spec.postprocess, spec.title(p), parts.diagnostics,
                  stages=parts.stages, facts=parts.facts, spec=spec,
                  stage_long_name=spec.stage_long_name)
        if (parts.stepper.numerics.equilibrium_method == "static"
                and not any(s.until_equilibrium and s.quasi_static for s in run.stage_list())):
            raise ValueError(
                f"equilibrium_method = 'static' is not available for set-up {spec.name!r}: "
                "static steps reach another equilibrium than time steps where the shape "
                "changes much or a contact acts (docs/model.md, 'Quasi-static stages as "
                "statics'); use equilibrium_method = 'march'")
        return run

    @property
    def diagnostic_units(self) -> dict:
        """``{name: (units, long_name)}`` of the set-up's diagnostics."""
        return self.diagnostics.units

    def __repr__(self):
        declared = self._declared()
        changed = [f"{k}={v!r}" for k, v in self.parameters.items()
                   if k not in declared or declared[k].default != v]
        rest = len(self.parameters) - len(changed)
        settings = ", ".join(changed) + (f"; {rest} more at their defaults" if changed else
                                         f"all {rest} parameters at their defaults")
        return (f"Run({self.setup!r}: {self.model.geometry.name}, grid "
                f"{self.model.grid.shape[0]}×{self.model.grid.shape[1]}, "
                f"{self.stepper.solver.name} dt ≤ {self.stepper.numerics.dt:g} s, "
                f"t_end = {self.t_end:g} s; {settings})")

    def _declared(self) -> dict:
        if self.spec is not None:
            return self.spec.parameters
        from .setups import REGISTRY   # a run made without a spec: its registered parameters

        return REGISTRY[self.setup][1] if self.setup in REGISTRY else {}

    def parameter_record(self) -> dict:
        """Every parameter of the run (the ``parameters`` attribute of results)."""
        model, numerics = self.model, self.stepper.numerics
        return {"setup": self.parameters, "cell": model.cell.to_attrs(),
                "numerics": numerics.to_attrs(), "grid": model.grid.to_dict(),
                "forces": {f.name: f.to_attrs() for f in model.forces}}

    def stage_list(self) -> tuple:
        """The stages of the run (one to ``t_end`` when none were given)."""
        from .protocols import Stage

        if self.stages:
            return tuple(self.stages)
        static = self.spec is not None and self.spec.static_equilibrium
        return (Stage("run", self.t_end, self.until_equilibrium, quasi_static=static),)

    def recorded_diagnostics(self) -> Diagnostics:
        """The set-up's diagnostics and, for a staged run, the stage index."""
        if not self.stages:
            return self.diagnostics
        stage = Diagnostics()
        stage.add("stage", lambda _state: float(self.current_stage), "1",
                  self.stage_long_name)
        return self.diagnostics.extended(stage)

    def schema(self) -> Schema:
        """The run's time series: the stepper's, then the recorded diagnostics."""
        return Schema(self.recorded_diagnostics())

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
        from .paths import check_output_file
        from .streaming import Schedule

        self.run_id = uuid.uuid4().hex
        if out is None:
            return run_stages(self, progress, None, None)
        check_output_file(out, "out =", overwrite)  # before the first step
        checkpoints = Schedule(wall=60.0) if checkpoints is None else checkpoints
        flush = Schedule(wall=10.0) if flush is None else flush
        settings = {"t_end": self.t_end, "until_equilibrium": self.until_equilibrium,
                    "snapshots": None if snapshots is None else snapshots.to_dict(),
                    "checkpoints": checkpoints.to_dict(), "flush": flush.to_dict(),
                    "stage": 0, "stage_starts": [], "run_id": self.run_id}
        output = open_output(self, Path(out), settings, create=True, overwrite=overwrite)
        return run_stages(self, progress, output, None)

    def resume(self, out, progress=None, *, snapshots=None, checkpoints=None, flush=None,
               checkpoint=None, extend=False):
        """Continue a run streamed to ``out`` from its checkpoint (see
        :func:`spectralcell.setups.resume`, which also rebuilds the Run and
        checks that the checkpoint belongs to ``out``).
        Schedules given here replace those of the checkpoint from now on;
        ``checkpoint`` is what :func:`~spectralcell.streaming.read_checkpoint`
        returned, if read already. ``extend``: the run is finished and goes
        on to ``t_end`` (its last stage ends there; a last stage that ended
        at equilibrium continues in time without the equilibrium test)."""
        from .integration import History
        from .streaming import ResultStream, checkpoint_path, read_checkpoint

        out = Path(out)
        if checkpoint is None:
            checkpoint = read_checkpoint(checkpoint_path(out))
        state, counters, settings, counts, series = checkpoint
        settings = {**settings, "t_end": self.t_end}
        if extend:
            settings["extended"] = {"equilibrium": not counters["converged"]}
        self.run_id, self.extension = settings.get("run_id"), settings.get("extended")
        for name, schedule in (("snapshots", snapshots), ("checkpoints", checkpoints),
                               ("flush", flush)):
            if schedule is not None:
                settings[name] = schedule.to_dict()
        ResultStream(out).truncate(*counts, fallback_series=series,
                                   template=stream_template(self))
        history = History.from_arrays(series, steps=counters["steps"], ffts=counters["ffts"],
                                      stagnations=counters.get("stagnations", 0),
                                      converged=bool(counters["converged"]),
                                      final_residual=counters["final_residual"])
        self.state = state
        output = open_output(self, out, settings, create=False)
        return run_stages(self, progress, output, history, stage=settings.get("stage", 0),
                          stage_starts=settings.get("stage_starts", []),
                          stage_converged=settings.get("stage_converged", []),
                          elapsed_before=float(settings.get("wall_time", 0.0)))


# -- the streamed output -------------------------------------------------------------


def stream_template(run: Run) -> dict:
    """The layout of the run's result file (see ResultStream.create)."""
    from . import io

    model = run.model
    grid, dims = model.grid, model.geometry.dims
    cols = model.geometry.output_columns(grid)
    coords = {dims[0]: (grid.y, {"units": "µm", "long_name": dims[0]}),
              dims[1]: (grid.x[cols], {"units": "µm", "long_name": dims[1]})}
    fields = dict(io.FIELD_LONG_NAMES)
    for name in model.geometry.displacement_names:
        fields[name] = (f"displacement {name}", "µm")
    attrs = io.global_attributes(title=run.title, setup=run.setup, model=model,
                                 parameters=run.parameter_record())
    if run.run_id is not None:
        attrs["run_id"] = run.run_id
    return {"coords": coords, "field_names": fields, "series": run.schema().units(),
            "attrs": attrs}


def open_output(run: Run, out, settings: dict, *, create: bool, overwrite=False):
    """The :class:`~spectralcell.streaming.StreamingOutput` of a run to
    ``out`` (a new file with ``create``, else the file of a resumed run)."""
    from .streaming import ResultStream, Schedule, StreamingOutput

    template = stream_template(run)
    stream = ResultStream.create(out, overwrite=overwrite, **template) if create \
        else ResultStream(out)
    settings = {**settings, "setup": run.setup, "parameters": run.parameters}

    def schedule(entry):
        return None if entry is None else Schedule(**entry)

    geometry = run.model.geometry
    return StreamingOutput(stream, field_names=template["field_names"],
                           flush=schedule(settings["flush"]),
                           snapshots=schedule(settings["snapshots"]),
                           checkpoints=schedule(settings["checkpoints"]),
                           run_settings=settings,
                           displacement_names=geometry.displacement_names,
                           columns=geometry.output_columns(run.model.grid))


def snapshot_variables(run: Run, states) -> dict:
    """Snapshot variables of ``states`` as a streamed run writes them."""
    template = stream_template(run)
    dims = ("snapshot",) + tuple(template["coords"])
    out = {"snapshot_time": ("snapshot", np.array([s.time for s in states]),
                             {"units": "s", "long_name": "time of the snapshot"})}
    components = dict(zip(run.model.geometry.displacement_names, range(2)))
    cols = run.model.geometry.output_columns(run.model.grid)
    for name, (long_name, unit) in template["field_names"].items():
        if name in components:
            values = [s.displacement[components[name]][:, cols] for s in states]
        else:
            values = [getattr(s, name)[:, cols] for s in states]
        out[f"{name}_snapshot"] = (dims, np.stack(values),
                                   {"units": unit, "long_name": f"{long_name}, snapshot"})
    return out


def write_final(dataset, path):
    """Replace the streamed result file by the full dataset (atomically: if
    the write fails, the streamed file and the checkpoint stay as they were)."""
    from .io import write_netcdf
    from .streaming import OutputError, ResultStream, checkpoint_path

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


# -- the stages --------------------------------------------------------------------


def run_stages(run: Run, progress, output, history, stage=0, stage_starts=(),
               stage_converged=(), elapsed_before=0.0):
    """Integrate the run's stages from ``stage`` on, post-process and (with
    ``output``) write the final dataset; returns it. ``stage_starts`` and
    ``stage_converged`` are those of the stages done or begun already, and
    ``elapsed_before`` the wall time of the earlier parts (a resumed run)."""
    from .integration import History
    from .stepping import NonFiniteError

    run.stage_starts = list(stage_starts)
    run.stage_converged = list(stage_converged)
    # without a result file, the states at the ends of a protocol's stages
    # are kept as snapshots (a streamed run takes them anyway)
    run._memory_snapshots = [run.state] if output is None and run.stages else None
    _replay_begun_stages(run)
    history = History() if history is None else history
    start = _time.perf_counter() - elapsed_before
    try:
        state, history = _integrate_stages(run, progress, output, history, stage)
    except NonFiniteError as error:
        return _failed(run, output, error, _time.perf_counter() - start)
    elapsed = _time.perf_counter() - start
    last = run.stage_list()[-1]
    if last.until_equilibrium and not history.converged:
        logger.warning("%s: no equilibrium within the stage %r (residual %.3g > %.3g)",
                       run.setup, last.name, history.final_residual,
                       run.stepper.numerics.equilibrium_tolerance)
    run.final_state, run.history = state, history
    dataset = _dataset(run, output, state, history, elapsed)
    dataset.attrs["status"] = "completed" if (history.converged or not last.until_equilibrium) \
        else "stopped at t_end before equilibrium"
    if output is not None:
        write_final(dataset, output.stream.path)
    return dataset


def _replay_begun_stages(run: Run):
    """A resumed run: the changes of the stages already begun, made again."""
    for begun, started in zip(run.stage_list(), run.stage_starts):
        for change in begun.changes:
            change.apply(run.model, started)


def _integrate_stages(run: Run, progress, output, history, first: int):
    """Integrate stage ``first`` and the ones after it; ``(state, history)``."""
    from .integration import integrate

    stages = run.stage_list()
    diagnostics = run.recorded_diagnostics()
    state = run.state
    for index in range(first, len(stages)):
        current = stages[index]
        run.current_stage = index
        if index >= len(run.stage_starts):  # the stage begins now
            state = _begin_stage(run, current, state, history, output)
        end = run.stage_starts[index] + current.duration
        until = current.until_equilibrium
        if index == len(stages) - 1 and (not run.stages or run.extension is not None):
            end = run.t_end
            until = until and (run.extension is None or run.extension["equilibrium"])
        static = until and static_steps(current, run.stepper)
        state, history = integrate(run.stepper, state, end, until_equilibrium=until,
                                   diagnostics=diagnostics, progress=progress,
                                   output=output, history=history,
                                   label=stage_label(run, index), static=static)
        # an extended stage replaces its entry
        run.stage_converged[index:] = [bool(history.converged)]
        if output is not None:
            output.run_settings.update(stage_converged=run.stage_converged)
        snapshots = run._memory_snapshots
        if snapshots is not None and state.time != snapshots[-1].time:
            snapshots.append(state)
    return state, history


def static_steps(stage, stepper) -> bool:
    """Whether ``stage`` reaches its equilibrium by static steps with
    ``stepper``: a stage marked ``quasi_static``, and
    ``Numerics.equilibrium_method`` "static", or "auto" with an inner-solve
    scheme (docs/model.md, "Quasi-static stages as statics")."""
    method = stepper.numerics.equilibrium_method
    return stage.quasi_static and (method == "static"
                                   or (method == "auto" and stepper.solver.iterative))


def stage_label(run: Run, index: int) -> str:
    """The progress bar's label of stage ``index``: the set-up's name, and
    for a staged run the stage's name and number."""
    if not run.stages:
        return run.setup
    return f"{run.setup}: {run.stages[index].name} ({index + 1}/{len(run.stages)})"


def _begin_stage(run: Run, stage, state, history, output):
    """Make the stage's changes at ``state.time``; the state to go on from."""
    for change in stage.changes:
        change.apply(run.model, state.time)
    if stage.changes:
        # the forces jump: a multistep method must not reach back across
        # the change (BDF2 restarts with Euler)
        state = dataclasses.replace(state, previous_dt=0.0)
    run.stage_starts.append(state.time)
    history.converged = False
    if output is not None:
        output.run_settings.update(stage=len(run.stage_starts) - 1,
                                   stage_starts=run.stage_starts)
    return state


def _failed(run: Run, output, error, elapsed):
    """A non-finite step: the dataset of the last good state, then RunFailed."""
    run.final_state, run.history = error.state, error.history
    dataset = _dataset(run, output, error.state, error.history, elapsed)
    dataset.attrs["status"] = f"failed: {error}"
    if output is not None:
        write_final(dataset, output.stream.path)
    raise RunFailed(str(error), dataset) from error


def _dataset(run: Run, output, state, history, elapsed):
    """The set-up's dataset, with the snapshots: those of the stream (read
    from the file: fields are not kept in memory) or those kept in memory."""
    dataset = run.postprocess(run, state, history, elapsed)
    if run.run_id is not None:
        dataset.attrs["run_id"] = run.run_id
    if output is not None:
        for name, variable in output.stream.snapshots().items():
            dataset[name] = variable
        return dataset.set_coords("snapshot_time")
    if run._memory_snapshots:
        dataset = dataset.assign(snapshot_variables(run, run._memory_snapshots))
        dataset = dataset.set_coords("snapshot_time")
    return dataset


# -- the dataset --------------------------------------------------------------------


def complete_dataset(ds, run: Run, history, elapsed, scalars: dict, diagnostic_units=None):
    """The common end of a set-up's post-processing: the run's scalars
    (steps, FFT count, wall time, convergence, final residual) and the
    set-up's own ``scalars`` ``{name: (value, units, long_name)}`` as 0-d
    variables, the time series of the run's :class:`~spectralcell.series.Schema`,
    and the global attributes of the output contract. (``diagnostic_units``
    is not needed: the schema carries the units.)"""
    from . import io

    common = {
        "steps": (history.steps, "1", "time steps taken"),
        "fft_count": (history.ffts, "1", "FFTs performed (counted by the FFT engine)"),
        "inner_solve_stagnations": (history.stagnations, "1",
                                    "inner mechanics solves that stagnated (BiCGSTAB after "
                                    "its restarts)"),
        "wall_time": (elapsed, "s", "wall-clock time of the run (of all its parts, resumed)"),
        "converged": (int(history.converged), "1",
                      "1 if the (last) equilibrium test was met"),
        "final_residual": (history.final_residual, "1",
                           "equilibrium residual of the final state if converged, else at "
                           "the start of the last step"),
    }
    add_scalars(ds, {**scalars, **common})
    ds = ds.assign(run.schema().variables(history))
    ds.attrs.update(io.global_attributes(title=run.title, setup=run.setup, model=run.model,
                                         parameters=run.parameter_record()))
    return ds


def add_scalars(ds, scalars: dict):
    """Add ``{name: (value, units, long_name)}`` to ``ds`` as 0-d variables."""
    for name, (value, unit, long_name) in scalars.items():
        ds[name] = ((), value, {"units": unit, "long_name": long_name})
    return ds


def time_coordinate(ds, history):
    """``ds`` with the ``time`` coordinate of the History's records (s)."""
    from .io import TIME_ATTRS

    return ds.assign_coords(time=("time", np.asarray(history.time, dtype=float),
                                  dict(TIME_ATTRS)))


__all__ = ["Run", "RunFailed", "run_stages", "open_output", "stream_template",
           "snapshot_variables", "write_final", "complete_dataset", "add_scalars",
           "time_coordinate"]
