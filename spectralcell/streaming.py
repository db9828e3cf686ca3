"""Long runs: results streamed to netCDF as they are made, checkpoints, exact restart.

A run with an output file writes, while it goes,

* its time series (one record per step, dimension ``time``, unlimited) and
  snapshots of the fields (dimension ``snapshot``, unlimited, with the
  coordinate ``snapshot_time``) to the result file ``OUT``. Records are
  buffered and appended on a schedule (:class:`Schedule`); between appends
  the file is closed and complete, so ``xarray.open_dataset(OUT)`` works
  while the run is going and after it was killed. Snapshots are held in
  memory only until they are appended; the time series stay in the run's
  :class:`~spectralcell.integration.History` too (8 bytes a value), which
  is the record the final dataset is made from.
* a checkpoint ``OUT.checkpoint`` on its own schedule: the whole
  :class:`~spectralcell.stepping.State` (fields, clock, next step, last
  velocity, the carried spectra and the previous phase fields), the run's
  counters and a copy of the time series (the in-memory
  :class:`~spectralcell.integration.History`), written to a temporary file
  and renamed, so a killed write leaves the previous checkpoint intact.

:func:`resume` continues a killed run from its checkpoint: it cuts the result
file back to the checkpoint (records written after it are made again), and
steps on. Because the state is restored bit for bit and the arithmetic is
reproducible across processes (see :mod:`spectralcell.fft` on FFTW wisdom),
the resumed run ends with the same fields, to the last bit, as a run that
was never stopped, and its time series has no gaps and no duplicates.

Appending to a netCDF4 (HDF5) file changes it in place, and a process
killed in the middle of an append can leave it unreadable (in a stress test
of back-to-back appends, 1 kill in 20). So while the run goes every append
is made twice, to ``OUT`` and then to its mirror ``OUT.mirror``: a kill
damages at most one of the two, and :meth:`ResultStream.truncate` (called
by resume) rebuilds ``OUT`` from whichever is intact. The mirror doubles
the disk space of a running run and is deleted when the run ends.

A write that fails (a full disk, a lost mount) stops the run with
:class:`OutputError`, which names the file, the cause and the intact
checkpoint to resume from.

When the run ends the result file is replaced (atomically) by the set-up's
full dataset, which keeps the time series and the snapshots
(``rho_snapshot(snapshot, y, x)``, ...). The final checkpoint stays, so a
finished run can be extended: ``resume(OUT, t_end=...)``.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import sys
import time as _time
from dataclasses import dataclass
from pathlib import Path

import netCDF4
import numpy as np
import xarray as xr

from . import io

logger = logging.getLogger(__name__)

@dataclass(frozen=True)
class Schedule:
    """When an action is due: every ``steps`` steps, every ``time`` seconds of
    simulated time, every ``wall`` seconds of wall-clock time (any
    combination; ``None`` = not by that measure).

    Step and simulated-time schedules depend only on the run, so a resumed
    run takes its snapshots at the same states; wall-time schedules suit
    flushing and checkpoints, whose timing does not change any result.
    """

    steps: int | None = None
    time: float | None = None
    wall: float | None = None

    def __post_init__(self):
        for name, low in (("steps", 1), ("time", 0.0), ("wall", 0.0)):
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer,
                                                                 np.floating)) \
                    or not math.isfinite(value) or value < low or (low == 0.0 and value == 0):
                unit = {"steps": "steps", "time": "s", "wall": "s"}[name]
                raise ValueError(f"schedule {name} = {value!r} {unit}: must be a number "
                                 f"{'>= 1' if low == 1 else '> 0'} or None")

    def due(self, step: int, previous_time: float, time: float, wall_since: float) -> bool:
        """Is the action due after the step that took the run from
        ``previous_time`` to ``time`` (step count ``step``), ``wall_since``
        seconds after it was last done?"""
        if self.steps is not None and step % int(self.steps) == 0:
            return True
        if self.time is not None and math.floor(time / self.time + 1e-9) > \
                math.floor(previous_time / self.time + 1e-9):
            return True
        return self.wall is not None and wall_since >= self.wall

    def to_dict(self) -> dict:
        return {"steps": self.steps, "time": self.time, "wall": self.wall}


class OutputError(OSError):
    """Writing a result file or checkpoint failed (disk full, lost mount, ...).
    The message names the file, the cause and the checkpoint to resume from."""


def mirror_path(result_path) -> Path:
    """The mirror of a running run's result file: ``OUT.mirror``."""
    result_path = Path(result_path)
    return result_path.with_name(result_path.name + ".mirror")


def _readable_counts(path):
    """(records, snapshots) of a result file, or None if it cannot be read."""
    try:
        with netCDF4.Dataset(path, "r") as nc:
            return len(nc.dimensions["time"]), len(nc.dimensions["snapshot"])
    except (OSError, RuntimeError, KeyError):
        return None


def _copy_file(source, target):
    """Copy ``source`` to ``target`` atomically."""
    import shutil

    with io.atomic_path(target) as temporary:
        shutil.copyfile(source, temporary)


class ResultStream:
    """The result file of a running run: time series and snapshots appended
    to it and to its mirror (see the module's notes).

    Parameters
    ----------
    path : path
        The netCDF4 file. Created (refusing to replace an existing file
        unless ``overwrite``) by :meth:`create`, reopened by :meth:`open`.
    """

    def __init__(self, path):
        self.path = Path(path)

    @classmethod
    def create(cls, path, *, coords: dict, field_names, series: dict, attrs: dict,
               overwrite=False, mirror=True) -> "ResultStream":
        """A new result file.

        ``coords``: ``{dim: (values, attrs)}`` of the two grid axes;
        ``field_names``: ``{name: (long_name, units)}`` of the snapshot fields;
        ``series``: ``{name: (units, long_name)}`` of the time series;
        ``mirror``: also make the mirror ``OUT.mirror``.
        """
        path = Path(path)
        if path.exists() and not overwrite:
            raise FileExistsError(f"{path} exists; pass overwrite=True (CLI: --overwrite) "
                                  "to replace it")
        if mirror and not overwrite:
            for left in (checkpoint_path(path), mirror_path(path)):
                if left.exists():
                    raise FileExistsError(
                        f"{left} of an earlier run exists: continue that run with "
                        f"`spectralcell resume {path}`, or pass overwrite=True (CLI: "
                        "--overwrite) to start a new one")
        with io.atomic_path(path) as temporary:
            with netCDF4.Dataset(temporary, "w", format="NETCDF4") as nc:
                nc.createDimension("time", None)
                nc.createDimension("snapshot", None)
                for dim, (values, var_attrs) in coords.items():
                    nc.createDimension(dim, len(values))
                    var = nc.createVariable(dim, "f8", (dim,))
                    var[:] = values
                    var.setncatts(var_attrs)
                var = nc.createVariable("time", "f8", ("time",))
                var.setncatts(io.TIME_ATTRS)
                var = nc.createVariable("snapshot_time", "f8", ("snapshot",))
                var.setncatts({"units": "s", "long_name": "time of the snapshot"})
                for name, (unit, long_name) in series.items():
                    var = nc.createVariable(name, "f8", ("time",))
                    var.setncatts({"units": unit, "long_name": long_name})
                dims = ("snapshot",) + tuple(coords)
                for name, (long_name, unit) in field_names.items():
                    var = nc.createVariable(f"{name}_snapshot", "f8", dims, zlib=True,
                                            complevel=4)
                    var.setncatts({"units": unit, "long_name": f"{long_name}, snapshot"})
                nc.setncatts({**attrs, "status": "running"})
        if mirror:
            _copy_file(path, mirror_path(path))
        return cls(path)

    @property
    def mirror(self) -> Path:
        return mirror_path(self.path)

    def remove_mirror(self):
        """Delete the mirror (the run is over and its result file complete)."""
        self.mirror.unlink(missing_ok=True)

    def counts(self) -> tuple[int, int]:
        """(time records, snapshots) in the file."""
        with netCDF4.Dataset(self.path, "r") as nc:
            return len(nc.dimensions["time"]), len(nc.dimensions["snapshot"])

    def append(self, rows: list[dict], snapshots: list[tuple[float, dict]]):
        """Append time-series rows and ``(time, {field: array})`` snapshots
        in one open/close of the file."""
        if not rows and not snapshots:
            return
        self._append_to(self.path, rows, snapshots)
        if self.mirror.exists():
            self._append_to(self.mirror, rows, snapshots)

    @staticmethod
    def _append_to(path, rows, snapshots):
        with netCDF4.Dataset(path, "a") as nc:
            start = len(nc.dimensions["time"])
            if rows:
                names = rows[0].keys()
                for name in names:
                    nc.variables[name][start:start + len(rows)] = \
                        np.array([row[name] for row in rows], dtype=float)
            first = len(nc.dimensions["snapshot"])
            for offset, (time, fields) in enumerate(snapshots):
                index = first + offset
                for name, values in fields.items():
                    nc.variables[f"{name}_snapshot"][index] = values
                nc.variables["snapshot_time"][index] = time

    def series(self, count=None) -> dict[str, np.ndarray]:
        """The time series (the first ``count`` records)."""
        with netCDF4.Dataset(self.path, "r") as nc:
            n = len(nc.dimensions["time"]) if count is None else count
            return {name: np.asarray(var[:n], dtype=float)
                    for name, var in nc.variables.items() if var.dimensions == ("time",)}

    def snapshots(self, count=None) -> dict:
        """``{name: xarray.Variable}`` of the snapshot fields and
        ``snapshot_time`` (the first ``count`` snapshots)."""
        with xr.open_dataset(self.path, engine="netcdf4") as ds:
            return {name: var.isel(snapshot=slice(0, count)).load()
                    for name, var in ds.variables.items() if "snapshot" in var.dims}

    def truncate(self, records: int, snapshots: int, fallback_series: dict | None = None,
                 template: dict | None = None):
        """Cut the file back to its first ``records`` rows and ``snapshots``
        snapshots (rewritten to a temporary file and renamed), and make its
        mirror again. The file is cut from itself if it is intact, else from
        its mirror (one of them survives a process killed while appending).
        If neither opens (a file damaged by other means), it is rebuilt with
        :meth:`create` from ``template`` and filled from ``fallback_series``,
        without snapshots."""
        source_path = None
        for candidate in (self.path, self.mirror):
            have = _readable_counts(candidate) if candidate.exists() else None
            if have is not None and have[0] >= records and have[1] >= snapshots:
                source_path = candidate
                break
        if source_path == self.mirror:
            logger.warning("%s could not be read (killed while writing?); restoring it from "
                           "its mirror %s", self.path, self.mirror)
        with io.atomic_path(self.path) as temporary:
            if source_path is not None:
                with netCDF4.Dataset(source_path, "r") as source, \
                        netCDF4.Dataset(temporary, "w", format="NETCDF4") as target:
                    _copy_structure(source, target)
                    for name, var in source.variables.items():
                        if var.dimensions and var.dimensions[0] == "time":
                            target.variables[name][:records] = var[:records]
                        elif var.dimensions and var.dimensions[0] == "snapshot":
                            for index in range(snapshots):
                                target.variables[name][index] = var[index]
                        else:
                            target.variables[name][:] = var[:]
            else:
                if fallback_series is None or template is None:
                    raise OSError(f"{self.path} cannot be read and there is no copy of its "
                                  "time series")
                logger.warning("%s and its mirror could not be read; rebuilding its time "
                               "series from the checkpoint, without snapshots", self.path)
                ResultStream.create(temporary, overwrite=True, mirror=False, **template)
                with netCDF4.Dataset(temporary, "a") as target:
                    for name, values in fallback_series.items():
                        target.variables[name][:records] = values[:records]
        _copy_file(self.path, self.mirror)


def _copy_structure(source, target):
    """Dimensions, variables and attributes of ``source`` (time and snapshot
    unlimited, whatever they were: the final dataset of a finished run has
    them fixed)."""
    for name, dim in source.dimensions.items():
        unlimited = dim.isunlimited() or name in ("time", "snapshot")
        target.createDimension(name, None if unlimited else len(dim))
    for name, var in source.variables.items():
        filters = var.filters() or {}
        attrs = {k: var.getncattr(k) for k in var.ncattrs()}
        fill = attrs.pop("_FillValue", None)
        out = target.createVariable(name, var.datatype, var.dimensions,
                                    zlib=bool(filters.get("zlib")),
                                    complevel=filters.get("complevel", 4) or 4,
                                    fill_value=fill)
        out.setncatts(attrs)
    target.setncatts({k: source.getncattr(k) for k in source.ncattrs()})


# -- checkpoints ------------------------------------------------------------------


#: format of the checkpoint files this version writes (2: with a checksum;
#: format 1, written before checksums existed, is still read)
CHECKPOINT_VERSION = 2


def _checksum(dataset) -> str:
    """SHA-256 of a checkpoint's arrays and attributes (but the checksum itself)."""
    digest = hashlib.sha256()
    for name in sorted(dataset.data_vars):
        values = np.ascontiguousarray(dataset[name].values)
        digest.update(name.encode())
        digest.update(str(values.shape).encode())
        digest.update(values.astype(float).tobytes())
    attrs = {k: v for k, v in dataset.attrs.items() if k != "checksum"}
    digest.update(json.dumps(attrs, sort_keys=True, default=io._json_default).encode())
    return digest.hexdigest()


def checkpoint_path(result_path) -> Path:
    """The checkpoint of a result file: ``OUT.checkpoint``."""
    result_path = Path(result_path)
    return result_path.with_name(result_path.name + ".checkpoint")


def write_checkpoint(path, state, history, *, run_settings: dict, stream_counts, series: dict):
    """Write a checkpoint atomically (temporary file + rename)."""
    data = {"rho": (("y", "x"), state.rho), "psi": (("y", "x"), state.psi),
            "displacement": (("component", "y", "x"), state.displacement)}
    if state.velocity is not None:
        data["velocity"] = (("component", "y", "x"), state.velocity)
    if state.previous_phases is not None:
        data["previous_phases"] = (("component", "y", "x"), state.previous_phases)
    for name in ("phase_hats", "displacement_hat", "previous_phase_hats"):
        value = getattr(state, name)
        if value is not None:
            data[f"{name}_real"] = (("component", "ky", "kx"), value.real)
            data[f"{name}_imag"] = (("component", "ky", "kx"), value.imag)
    for name, values in series.items():
        data[f"series_{name}"] = (("record",), np.asarray(values, dtype=float))
    counters = {"steps": history.steps, "ffts": history.ffts,
                "stagnations": history.stagnations,
                "converged": int(history.converged),
                "final_residual": float(history.final_residual)}
    attrs = {"spectralcell_checkpoint": CHECKPOINT_VERSION, "time": float(state.time),
             "step": int(state.step),
             "dt": float(state.dt), "previous_dt": float(state.previous_dt),
             "records": int(stream_counts[0]),
             "snapshots": int(stream_counts[1]), "history": json.dumps(counters),
             "run": json.dumps(run_settings, sort_keys=True, default=io._json_default)}
    dataset = xr.Dataset(data, attrs=attrs)
    dataset.attrs["checksum"] = _checksum(dataset)
    with io.atomic_path(path) as temporary:
        dataset.to_netcdf(temporary, engine="netcdf4", format="NETCDF4")


def read_checkpoint(path):
    """``(state, counters, run_settings, (records, snapshots), series)`` of a checkpoint."""
    from .stepping import State

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no checkpoint {path}: only runs started with an output "
                                "file (and a checkpoint schedule) can be resumed")
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            ds = ds.load()
    except (OSError, ValueError, RuntimeError) as error:
        raise ValueError(f"{path} cannot be read as a checkpoint (damaged or truncated?): "
                         f"{error}") from error
    version = ds.attrs.get("spectralcell_checkpoint")
    if version is None:
        raise ValueError(f"{path} is not a spectralcell checkpoint")
    if int(version) not in (1, CHECKPOINT_VERSION):
        raise ValueError(f"{path} is a checkpoint of format {version}; this spectralcell "
                         f"reads formats 1 and {CHECKPOINT_VERSION}")
    if int(version) == 1:
        logger.warning("%s has checkpoint format 1, which has no checksum: its contents "
                       "cannot be verified", path)
    elif ds.attrs.get("checksum") != _checksum(ds):
        raise ValueError(f"{path} is damaged: its checksum does not match its contents; "
                         "resume from another copy or start the run again")

    def spectrum(name):
        if f"{name}_real" not in ds:
            return None
        return np.ascontiguousarray(ds[f"{name}_real"].values + 1j * ds[f"{name}_imag"].values)

    velocity = np.ascontiguousarray(ds["velocity"].values) if "velocity" in ds else None
    previous = (np.ascontiguousarray(ds["previous_phases"].values)
                if "previous_phases" in ds else None)
    state = State(np.ascontiguousarray(ds["rho"].values), np.ascontiguousarray(ds["psi"].values),
                  np.ascontiguousarray(ds["displacement"].values), float(ds.attrs["time"]),
                  int(ds.attrs["step"]), float(ds.attrs["dt"]), velocity,
                  spectrum("phase_hats"), spectrum("displacement_hat"),
                  float(ds.attrs.get("previous_dt", 0.0)), previous,
                  spectrum("previous_phase_hats"))
    series = {name[len("series_"):]: ds[name].values for name in ds.data_vars
              if name.startswith("series_")}
    return (state, json.loads(ds.attrs["history"]), json.loads(ds.attrs["run"]),
            (int(ds.attrs["records"]), int(ds.attrs["snapshots"])), series)


# -- the output of integrate() ---------------------------------------------------------


class StreamingOutput:
    """What :func:`spectralcell.stepping.integrate` calls to stream a run.

    Parameters
    ----------
    stream : ResultStream
    field_names : dict
        Snapshot fields ``{name: (long_name, units)}`` (of ``rho``, ``psi``
        and the displacement components).
    flush, snapshots, checkpoints : Schedule
        When buffered records are appended to the file, when the fields are
        saved (always the initial and the final state; None: only those),
        when a checkpoint is written (None: never).
    run_settings : dict
        Saved in the checkpoint (set-up name, parameters, ``run_id``, t_end,
        schedules), with ``wall_time``: the wall time of the run up to the
        checkpoint (that of the earlier parts, ``run_settings["wall_time"]``
        of a resumed run, included).
    displacement_names : tuple of str
    columns : slice
        The grid columns saved (axial symmetry: the half-plane r > 0).
    """

    def __init__(self, stream: ResultStream, *, field_names: dict, flush: Schedule,
                 snapshots: Schedule | None, checkpoints: Schedule | None, run_settings: dict,
                 displacement_names=("u_x", "u_y"), columns=slice(None)):
        self.stream = stream
        self.field_names = field_names
        self.flush_schedule, self.snapshot_schedule = flush, snapshots
        self.checkpoint_schedule = checkpoints
        self.run_settings = run_settings
        self.displacement_names = displacement_names
        self.columns = columns
        self.rows: list[dict] = []
        self.pending_snapshots: list = []
        self.records, self.snapshot_count = stream.counts()
        self.last_snapshot_time = None
        if self.snapshot_count:
            with netCDF4.Dataset(stream.path, "r") as nc:
                self.last_snapshot_time = float(nc.variables["snapshot_time"][-1])
        self._last_flush = self._last_checkpoint = self._last_snapshot = _time.monotonic()
        self._previous_time = None
        #: (step, time) of the state last saved in the checkpoint, or None before the first
        self.checkpointed = None
        self._position = (0, 0.0)
        #: wall time of the earlier parts of a resumed run (their checkpoints' ``wall_time``)
        self._elapsed_before = float(run_settings.get("wall_time", 0.0))
        self._started = _time.monotonic()

    def snapshot_fields(self, state) -> dict:
        fields = {"rho": state.rho, "psi": state.psi}
        for component, name in enumerate(self.displacement_names):
            fields[name] = state.displacement[component]
        return {name: values[:, self.columns] for name, values in fields.items()
                if name in self.field_names}

    def _snapshot(self, state):
        self.pending_snapshots.append((state.time, self.snapshot_fields(state)))
        self.last_snapshot_time = state.time
        self._last_snapshot = _time.monotonic()

    # -- called by integrate() ----------------------------------------------
    def start(self, state):
        self._previous_time = state.time
        if self.snapshot_count == 0 and not self.pending_snapshots:
            self._snapshot(state)  # the initial state

    def record(self, row: dict):
        """Buffer one record ``{name: value}`` (a row of the run's
        :class:`~spectralcell.series.Schema`, which the History keeps too)."""
        self.rows.append(row)

    def after_step(self, state, history):
        self._position = (state.step, state.time)
        now = _time.monotonic()
        previous, self._previous_time = self._previous_time, state.time
        if self.snapshot_schedule is not None and self.snapshot_schedule.due(
                history.steps, previous, state.time, now - self._last_snapshot):
            self._snapshot(state)
        if self.flush_schedule.due(history.steps, previous, state.time, now - self._last_flush):
            self.flush()
        if self.checkpoint_schedule is not None and self.checkpoint_schedule.due(
                history.steps, previous, state.time, now - self._last_checkpoint):
            self.checkpoint(state, history)

    def finish(self, state, history):
        """At the end of integrate(): a snapshot of the final state, flush,
        and a final checkpoint (so that the run can be extended). Called
        while a KeyboardInterrupt is handled, it is :meth:`interrupt`."""
        if isinstance(sys.exc_info()[1], KeyboardInterrupt):
            return self.interrupt(state, history)
        if self.last_snapshot_time != state.time:
            self._snapshot(state)
        self.flush()
        if self.checkpoint_schedule is not None:
            self.checkpoint(state, history)

    def interrupt(self, state, history):
        """An interrupted run: the checkpoint of ``state`` first, then a
        snapshot of it that the checkpoint does not count, so the file shows
        where the run stopped and resume drops the snapshot (an uninterrupted
        run has none there)."""
        if self.checkpoint_schedule is not None:
            self.checkpoint(state, history)
        if self.last_snapshot_time != state.time:
            self._snapshot(state)
        self.flush()

    # -- actions ----------------------------------------------------------------
    def flush(self):
        try:
            self.stream.append(self.rows, self.pending_snapshots)
        except OSError as error:
            raise self._failure(self.stream.path, error) from error
        self.records += len(self.rows)
        self.snapshot_count += len(self.pending_snapshots)
        self.rows, self.pending_snapshots = [], []
        self._last_flush = _time.monotonic()

    def checkpoint(self, state, history):
        self.flush()
        path = checkpoint_path(self.stream.path)
        try:
            # the History holds the records the file holds (flushed above)
            elapsed = self._elapsed_before + _time.monotonic() - self._started
            write_checkpoint(path, state, history,
                             run_settings={**self.run_settings, "wall_time": elapsed},
                             stream_counts=(self.records, self.snapshot_count),
                             series=history.arrays(self.records))
        except OSError as error:
            raise self._failure(path, error) from error
        self.checkpointed = (state.step, state.time)
        self._last_checkpoint = _time.monotonic()

    def _failure(self, path, error) -> OutputError:
        step, time = self._position
        checkpoint = checkpoint_path(self.stream.path)
        if self.checkpointed is not None:
            kept = (f"the checkpoint {checkpoint} (step {self.checkpointed[0]}, "
                    f"t = {self.checkpointed[1]:.6g} s) is intact: free the space and continue "
                    f"with `spectralcell resume {self.stream.path}`")
        elif checkpoint.exists():
            kept = (f"the earlier checkpoint {checkpoint} is intact: continue with "
                    f"`spectralcell resume {self.stream.path}`")
        else:
            kept = "no checkpoint was written yet: the run has to be started again"
        reason = getattr(error, "strerror", None) or str(error)
        message = f"writing {path} failed after step {step} (t = {time:.6g} s): {reason}; {kept}"
        if getattr(error, "errno", None) is None:
            return OutputError(message)
        return OutputError(error.errno, message)
