"""Result files read back: what a result (or sweep) dataset holds.

A result is the :class:`xarray.Dataset` a set-up or :func:`spectralcell.sweep`
writes (docs/api.md, "The output contract"), read back from its netCDF file,
also while a run is still streaming to it:

* :func:`open_result`: a result file opened lazily, without HDF5's file
  lock, with a half-written last record or snapshot left out;
* :func:`setup_parameters`, :func:`sweep_info`, :func:`swept_dims`,
  :func:`is_sweep`: the parameters and the sweep description it records;
* :func:`field_names`, :func:`snapshot_index`, :func:`snapshot`: its fields
  and the snapshots kept of them;
* :func:`describe`: a readable description (``spectralcell info``).

:mod:`spectralcell.plot` draws from these; :mod:`spectralcell.cli` prints them.
"""

from __future__ import annotations

import contextlib
import json
import os
import time as _time
from pathlib import Path

import numpy as np

#: what netCDF reads for a value not written yet (the variables have no _FillValue)
_UNWRITTEN = 9.969209968386869e36


class ResultFileError(ValueError):
    """A result file that does not exist or cannot be read as netCDF."""


# -- reading a file -----------------------------------------------------------------


@contextlib.contextmanager
def open_result(path):
    """The result file ``path`` opened lazily with xarray (closed on leaving).

    A run streaming to the file opens it for each append; HDF5's file lock
    would refuse that while the file is open here (and stop the run), so the
    file is read without taking the lock, and a read that meets a write half
    done is tried again. A file a run is still streaming to comes without its
    half-written last record (:func:`complete_records`).

    Raises
    ------
    ResultFileError
        For a path that is not a file, or a file that cannot be read as
        netCDF.
    """
    path = Path(path)
    if not path.is_file():
        raise ResultFileError(f"{path}: no such file")
    os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")   # read before HDF5 loads
    import xarray as xr

    for attempt in range(3):
        try:
            dataset = xr.open_dataset(path)
            break
        except OSError as error:
            if attempt == 2:
                raise ResultFileError(f"cannot read {path}: {error}") from None
            _time.sleep(0.3)
        except ValueError as error:   # not a netCDF file at all
            raise ResultFileError(f"cannot read {path} as a netCDF result file: "
                                  f"{error}") from None
    try:
        yield complete_records(dataset) if dataset.attrs.get("status") == "running" \
            else dataset
    finally:
        dataset.close()


def complete_records(ds):
    """A streamed file without its last time record or snapshot when that is
    half written (the run appends a record's series one by one, and a
    snapshot's fields before its time; a run killed while appending leaves
    them so too): unwritten values read as netCDF's fill value."""
    keep = {}
    series = [v for v in ds.variables.values() if v.dims == ("time",)]
    if ds.sizes.get("time", 0) and series:
        written = np.logical_and.reduce([np.asarray(v.values) != _UNWRITTEN for v in series])
        keep["time"] = int(np.argmin(written)) if not written.all() else written.size
    if ds.sizes.get("snapshot", 0) and "snapshot_time" in ds.variables:
        written = np.asarray(ds["snapshot_time"].values) != _UNWRITTEN
        keep["snapshot"] = int(np.argmin(written)) if not written.all() else written.size
    keep = {dim: slice(0, n) for dim, n in keep.items() if n < ds.sizes[dim]}
    return ds.isel(keep) if keep else ds


# -- what a result records ------------------------------------------------------------


def setup_parameters(ds) -> dict:
    """The parameters a result records (``{"setup": ..., "cell": ...,
    "forces": ...}``, :func:`spectralcell.io.parameters_of`); ``{}`` for a
    dataset that records none (made by hand)."""
    from .io import parameters_of

    try:
        return parameters_of(ds)
    except (TypeError, ValueError):   # not recorded (a dataset made by hand)
        return {}


def sweep_info(ds) -> dict:
    """The ``sweep`` attribute of a sweep dataset (``{}`` for a single run)."""
    info = ds.attrs.get("sweep")
    if info is None:
        return {}
    if isinstance(info, str):
        try:
            info = json.loads(info)
        except ValueError:
            return {}
    return info if isinstance(info, dict) else {}


def swept_dims(ds) -> list[str]:
    """The swept-parameter dimensions of a sweep dataset (named by its
    ``sweep`` attribute, a list or a ``{name: values}`` dict), in the order
    of the dataset's dimensions; ``[]`` for a single run."""
    swept = set(sweep_info(ds).get("swept", []))
    return [name for name in ds.dims if name in swept]


def is_sweep(ds) -> bool:
    """Whether ``ds`` is a sweep dataset (it has a ``sweep`` attribute)."""
    return bool(sweep_info(ds))


def field_names(ds) -> list[str]:
    """Names of the fields on the grid: final fields on ``(y, x)`` /
    ``(z, r)`` and those kept only as snapshots (``NAME_snapshot``)."""
    names = [name for name, var in ds.data_vars.items()
             if var.dims in (("y", "x"), ("z", "r"))]
    names += [name[:-len("_snapshot")] for name, var in ds.data_vars.items()
              if name.endswith("_snapshot") and var.dims[:1] == ("snapshot",)
              and name[:-len("_snapshot")] not in names]
    return names


def snapshot_index(ds, time: float) -> int:
    """Index of the snapshot nearest ``time`` (s).

    Raises
    ------
    ValueError
        If the dataset has no snapshots, or ``time`` is outside the range of
        the snapshot times.
    """
    if "snapshot_time" not in ds.variables or ds.sizes.get("snapshot", 0) == 0:
        raise ValueError("the dataset has no snapshots (a run keeps them when it streams "
                         "to a file: `spectralcell run` or execute(out=...))")
    times = np.asarray(ds["snapshot_time"].values, dtype=float)
    low, high = np.nanmin(times), np.nanmax(times)
    tolerance = 1e-9 * max(1.0, abs(high))
    if not low - tolerance <= time <= high + tolerance:
        raise ValueError(f"time = {time:g} s is outside the snapshots' range {low:g} … "
                         f"{high:g} s ({times.size} snapshots)")
    return int(np.nanargmin(np.abs(times - time)))


def snapshot(ds, time=None):
    """The fields of the snapshot nearest ``time`` (s; None: the last one).

    Returns a dataset of the snapshot fields under their plain names (``rho``,
    ``psi``, ``u_x``, ...) on the grid coordinates, with attributes
    ``snapshot_time`` (s), ``snapshot_index`` and ``snapshot_count``.
    """
    import xarray as xr

    count = ds.sizes.get("snapshot", 0)
    index = count - 1 if time is None else snapshot_index(ds, time)
    if index < 0:
        snapshot_index(ds, 0.0)   # raises: no snapshots
    fields = {name[:-len("_snapshot")]: ds[name].isel(snapshot=index, drop=True)
              for name in ds.data_vars
              if name.endswith("_snapshot") and ds[name].dims[:1] == ("snapshot",)}
    out = xr.Dataset(fields)
    for name, var in out.data_vars.items():
        long_name = var.attrs.get("long_name", name)
        var.attrs["long_name"] = long_name.removesuffix(", snapshot")
    out.attrs = {"snapshot_time": float(ds["snapshot_time"].values[index]),
                 "snapshot_index": index, "snapshot_count": count}
    return out


# -- the description ----------------------------------------------------------------


def _unit_text(unit) -> str:
    return "" if unit in (None, "", "1") else f" {unit}"


def _value_text(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def describe(ds, path="") -> str:
    """A readable description of a result (or sweep) dataset: set-up, title,
    status, geometry and grid, time range, snapshots, the set-up's parameters
    with units, the scalar results and the variables (``spectralcell info``).

    Parameters
    ----------
    ds : xarray.Dataset
        A result or sweep dataset (:func:`open_result`).
    path : str or Path, optional
        The file it was read from: the first line, and whether a checkpoint
        lies next to it (a run to resume).
    """
    from . import setups

    sweep = sweep_info(ds)
    setup = ds.attrs.get("setup", "") or sweep.get("setup", "")
    declared = setups.REGISTRY[setup][1] if setup in setups.REGISTRY else {}
    summary = {"title": ds.attrs.get("title", ""),
               "set-up": (setup or "unknown") + (" (sweep)" if sweep else ""),
               "status": _status_text(ds, path),
               "geometry": _geometry_text(ds), "time": _time_text(ds),
               "snapshots": _snapshots_text(ds),
               "written by": f"spectralcell {ds.attrs.get('spectralcell_version', '?')}, FFT "
                             f"{ds.attrs.get('fft_backend', '?')}"}
    lines = [str(path)] if path else []
    lines += [f"  {name + ':':<12}{value}" for name, value in summary.items()]
    lines += _parameter_lines(ds, declared, sweep)
    lines += _result_lines(ds)
    lines += [f"{name}: {ds.attrs[name]}" for name in ("contact_fit", "kelvin_voigt_fit")
              if name in ds.attrs]
    return "\n".join(lines)


def _status_text(ds, path) -> str:
    """The run's status; a sweep's points done; whether a running one can be resumed."""
    status = ds.attrs.get("status", "not recorded")
    if "point_status" in ds and "status" not in ds.attrs:   # a sweep: its points
        states = [str(v) for v in np.asarray(ds["point_status"].values).ravel()]
        status = f"{states.count('done')} of {len(states)} points done" + "".join(
            f", {states.count(s)} {s}" for s in sorted(set(states) - {"done"}))
    if status == "running" and path:
        from .streaming import checkpoint_path

        status += (" (a run is streaming to this file, or was stopped: "
                   f"`spectralcell resume {path}` continues it)"
                   if checkpoint_path(Path(path)).exists() else
                   " (a run is streaming to this file, or was stopped)")
    return status


def _geometry_text(ds) -> str:
    grid_dims = [d for d in ("y", "x", "z", "r") if d in ds.dims]
    extent = ", ".join(f"{d} {ds.sizes[d]} points {float(ds[d].min()):g} … "
                       f"{float(ds[d].max()):g}{_unit_text(ds[d].attrs.get('units'))}"
                       for d in grid_dims if d in ds.coords)
    return ds.attrs.get("geometry", "not recorded") + (f"; {extent}" if extent else "")


def _time_text(ds) -> str:
    if "time" in ds.coords and ds.sizes.get("time", 0):
        times = np.asarray(ds["time"].values, dtype=float)
        return f"{np.nanmin(times):g} … {np.nanmax(times):g} s, {times.size} records"
    if "time" in ds.coords and ds.sizes.get("time_index", 0):  # a sweep of adaptive runs
        times = np.asarray(ds["time"].values, dtype=float)
        counts = np.isfinite(times).sum(axis=-1)
        return (f"{np.nanmin(times):g} … {np.nanmax(times):g} s, {counts.min()} to "
                f"{counts.max()} records a point (on time_index: the points' times differ)")
    return "no records yet" if "time" in ds.dims else "no time series"


def _snapshots_text(ds) -> str:
    count = ds.sizes.get("snapshot", 0)
    if not (count and "snapshot_time" in ds.variables):
        return "none"
    times = np.asarray(ds["snapshot_time"].values, dtype=float)
    kept = [n[:-len("_snapshot")] for n in ds.data_vars if n.endswith("_snapshot")]
    return (f"{count}, t = {np.nanmin(times):g} … {np.nanmax(times):g} s "
            f"(fields {', '.join(kept)})")


def _parameter_lines(ds, declared, sweep) -> list[str]:
    """The swept parameters' values and the set-up's parameters, with units."""
    lines = []
    if sweep:
        lines.append("swept parameters:")
        for name in swept_dims(ds):
            unit = _unit_text(ds[name].attrs.get("units") or
                              (declared[name].unit if name in declared else None))
            values = ", ".join(_value_text(v.item()) for v in ds[name].values)
            lines.append(f"  {name} = {values}{unit}")
    try:
        recorded = json.loads(ds.attrs["parameters"]).get("setup", {})
    except (KeyError, TypeError, ValueError):
        recorded = {}
    if recorded:
        lines.append("parameters of the set-up:")
        for name, value in recorded.items():
            unit = _unit_text(declared[name].unit) if name in declared else ""
            lines.append(f"  {name} = {_value_text(value)}{unit}")
    return lines


def _result_lines(ds) -> list[str]:
    """The scalar results, then every other variable with dims, units, long name."""
    lines = []
    scalars = [name for name, var in ds.data_vars.items() if var.ndim == 0]
    if scalars:
        lines.append("results:")
        width = max(map(len, scalars))
        for name in scalars:
            var = ds[name]
            try:
                value = f"{float(var.values):.6g}"
            except (TypeError, ValueError):
                value = str(var.values)
            value += _unit_text(var.attrs.get("units"))
            lines.append(f"  {name:<{width}} = {value:<16} {var.attrs.get('long_name', '')}"
                         .rstrip())
    others = [name for name, var in ds.data_vars.items() if var.ndim > 0]
    if others:
        lines.append("variables (name, dims, units, long name):")
        width = max(map(len, others))
        dims_width = max(len(", ".join(ds[n].dims)) for n in others) + 2
        for name in others:
            var = ds[name]
            dims = f"({', '.join(var.dims)})"
            lines.append(f"  {name:<{width}}  {dims:<{dims_width}}  "
                         f"{var.attrs.get('units', ''):<9} {var.attrs.get('long_name', '')}"
                         .rstrip())
    return lines


__all__ = ["ResultFileError", "open_result", "complete_records", "setup_parameters",
           "sweep_info", "swept_dims", "is_sweep", "field_names", "snapshot_index",
           "snapshot", "describe"]
