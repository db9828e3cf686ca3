"""Parameter sweeps: one set-up over the product of parameter values, on
dask.distributed or in this process, combined into one labelled dataset
(the module is ``sweeps`` so that ``spectralcell.sweep`` is the function).

>>> import spectralcell as sc
>>> ds = sc.sweep("adhered-disk", {"stiffness_ratio": [1, 10],
...                                "nucleus_radius_ratio": [0.5, 0.75]},
...               fixed={"grid": 64}, out="disk-sweep")          # doctest: +SKIP
>>> ds.edge_displacement_error.sel(stiffness_ratio=10)           # doctest: +SKIP

Each point runs the set-up with its own values and streams to its own
netCDF file in ``out``, named after the swept values
(``stiffness_ratio=10_nucleus_radius_ratio=0.5.nc``), with a checkpoint as
any run; the points are independent dask tasks. A rerun of the same sweep
skips the points done and continues the others from their checkpoints; a
point whose worker dies twice, or whose run fails, is recorded as failed
while the others finish; a file in ``out`` that holds another run is never
replaced (docs/howto-sweep.md, "When things go wrong").

The combined dataset (also ``out/sweep.nc``) has one dimension per swept
parameter, in the order given, with the parameter's unit on its coordinate;
a dimension whose coordinate differs between points (``time`` of adaptive
runs, ``x`` when ``grid`` is swept) becomes ``<dim>_index``, padded with
NaN; ``point_status``, ``point_error`` and ``point_file`` say what happened
at each point (docs/howto-sweep.md, "What lands on disk").
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import logging
import os
import re
import sys
import traceback
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import xarray as xr

logger = logging.getLogger(__name__)

#: the combined dataset of a sweep directory
COMBINED_NAME = "sweep.nc"
#: the description of a sweep directory (set-up, swept and fixed values, points)
MANIFEST_NAME = "sweep.json"

INSTALL_HINT = ('parallel sweeps need dask.distributed: pip install "spectralcell[sweep]" '
                '(or run in this process with client="sequential", CLI --workers 0)')


@dataclasses.dataclass(frozen=True)
class Point:
    """One point of a sweep: its swept values, all set-up parameters, its file."""

    index: tuple
    values: dict
    parameters: dict
    path: Path


def _setup_name(setup) -> str:
    from . import setups

    if callable(setup):
        for name, (function, _, _) in setups.REGISTRY.items():
            if function is setup:
                return name
        raise ValueError(f"setup = {setup!r} is not a registered set-up; valid: "
                         f"{setups.names()}")
    if setup not in setups.REGISTRY:
        raise ValueError(f"unknown set-up {setup!r}; valid: {', '.join(setups.names())}")
    return setup


def _format_value(value) -> str:
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return str(int(value)) if value.is_integer() and abs(value) < 1e15 else repr(value)
    return str(value)


def point_file_name(values: Mapping[str, Any]) -> str:
    """The file name of a sweep point: ``name=value`` pairs joined by ``_``."""
    text = "_".join(f"{name}={_format_value(value)}" for name, value in values.items())
    return re.sub(r"[^A-Za-z0-9._=+-]", "-", text) + ".nc"


def plan(setup, parameters: Mapping[str, Sequence], fixed: Mapping | None = None,
         out=None) -> tuple[str, dict, list[Point]]:
    """Validate a sweep and list its points (nothing runs).

    Returns ``(setup_name, swept, points)``: ``swept`` maps each swept name
    to its validated values. Raises ValueError naming the parameter for an
    unknown name, a bad value (with its allowed range), an empty or repeated
    value list, or a parameter both swept and fixed.
    """
    from . import setups
    from .setups.base import resolve_parameters

    name = _setup_name(setup)
    declared = setups.parameters(name)
    fixed = dict(fixed or {})
    if not parameters:
        raise ValueError("parameters: give at least one parameter to sweep, "
                         "as {name: [values, ...]}")
    unknown = sorted(set(parameters) - set(declared))
    if unknown:
        raise ValueError(f"unknown parameter(s) {unknown} for set-up {name!r}; "
                         f"valid: {sorted(declared)}")
    both = sorted(set(parameters) & set(fixed))
    if both:
        raise ValueError(f"parameter(s) {both} are both swept and fixed; give each once")
    swept = {}
    for parameter, values in parameters.items():
        if isinstance(values, (str, bytes)) or not isinstance(values, Sequence | np.ndarray):
            raise ValueError(f"{parameter}: expected a list of values, got {values!r}")
        values = [declared[parameter].validate(v) for v in values]
        if not values:
            raise ValueError(f"{parameter}: the list of values is empty")
        if len(set(map(_format_value, values))) != len(values):
            raise ValueError(f"{parameter}: values {values} repeat a value")
        swept[parameter] = values
    out = Path(out if out is not None else f"{name}-sweep")
    points = []
    for index in itertools.product(*(range(len(v)) for v in swept.values())):
        values = {p: swept[p][i] for p, i in zip(swept, index)}
        resolved = resolve_parameters(name, declared, {**fixed, **values})
        points.append(Point(index, values, resolved, out / point_file_name(values)))
    return name, swept, points


# -- one point (runs on a worker) ------------------------------------------------
def _stored_state(path: Path, parameters: dict) -> str:
    """``missing``, ``finished``, ``unfinished`` (a run to continue), or
    ``foreign`` (a file with other parameters, or not a result)."""
    from .io import _json_default
    from .streaming import checkpoint_path

    if not path.exists():
        return "unfinished" if checkpoint_path(path).exists() else "missing"
    try:
        with xr.open_dataset(path) as stored:
            status = str(stored.attrs.get("status", ""))
            record = json.loads(stored.attrs["parameters"])["setup"]
    except (OSError, ValueError, KeyError):
        # damaged (a killed append): the checkpoint repairs it
        return "unfinished" if checkpoint_path(path).exists() else "foreign"
    if json.loads(json.dumps(parameters, default=_json_default)) != record:
        return "foreign"
    if status.startswith(("completed", "stopped")):
        return "finished"
    return "unfinished"


def run_point(setup: str, parameters: dict, path, checkpoint_every: float = 60.0) -> dict:
    """Run (or continue) one sweep point to ``path``; never raises for a
    failed run, returns ``{"status": "done" | "failed", "error": str, ...}``.

    A point with a checkpoint at ``path`` is continued from it (a worker
    that died, a stopped sweep); one without is started afresh.
    """
    import time

    from . import setups
    from .streaming import Schedule, checkpoint_path, read_checkpoint

    path = Path(path)
    start = time.perf_counter()
    result = {"path": str(path), "pid": os.getpid()}
    try:
        state = _stored_state(path, parameters)
        if state == "finished":
            return {**result, "status": "done", "error": "", "resumed": False, "wall": None}
        if state == "foreign":
            return {**result, "status": "failed", "resumed": False, "wall": None,
                    "error": f"{path} holds another run; not replaced"}
        resumed = checkpoint_path(path).exists()
        if resumed:
            try:
                read_checkpoint(checkpoint_path(path))
            except (ValueError, OSError) as error:  # an unusable checkpoint: start again
                logger.warning("%s: cannot continue (%s); starting the point again", path, error)
                resumed = False
        if resumed:  # a failure while it runs (a full disk) fails the point, keeping both
            setups.resume(path, progress=False)
        else:
            path.parent.mkdir(exist_ok=True)  # the sweep directory (a worker elsewhere)
            run = setups.get(setup)(**parameters)
            run.execute(progress=False, out=path, overwrite=True,
                        checkpoints=Schedule(wall=checkpoint_every))
        return {**result, "status": "done", "error": "", "resumed": resumed,
                "wall": time.perf_counter() - start}
    except Exception as error:  # the run failed: recorded, the sweep goes on
        logger.debug("%s failed:\n%s", path, traceback.format_exc())
        return {**result, "status": "failed", "error": f"{type(error).__name__}: {error}",
                "resumed": False, "wall": time.perf_counter() - start}


# -- the sweep -----------------------------------------------------------------
def _local_cluster(workers: int):
    import dask
    from distributed import Client, LocalCluster

    # dask's INFO lines (scheduler and nanny start-up and shutdown) would
    # drown the progress bar; its warnings (a worker died) stay
    distributed_logger = logging.getLogger("distributed")
    if distributed_logger.getEffectiveLevel() < logging.WARNING:
        distributed_logger.setLevel(logging.WARNING)
    # A point whose worker dies is tried once more, then recorded as failed.
    # One FFT/BLAS thread per worker and NOT dask's MALLOC_TRIM_THRESHOLD_,
    # which made a point 2× slower (docs/howto-sweep.md, "On a cluster",
    # benchmarks/sweep.py); no statistical profiler (it samples every 10 ms).
    environment = {"OMP_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1, "MKL_NUM_THREADS": 1,
                   "MALLOC_TRIM_THRESHOLD_": None}  # None: not set (distributed's rule)
    with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                          "distributed.worker.profile.enabled": False,
                          "distributed.nanny.pre-spawn-environ": environment,
                          "distributed.admin.tick.interval": "500ms",
                          "distributed.admin.system-monitor.interval": "2s",
                          "distributed.worker.memory.monitor-interval": "1s"}):
        try:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR)
        except RuntimeError as error:
            raise RuntimeError(
                f"the local dask workers did not start ({error}). Called from a script? "
                "Each worker process imports the script's module again: put the call "
                "to sweep() under `if __name__ == \"__main__\":` (as for any "
                "multiprocessing code), or pass client=\"sequential\"") from error
    return Client(cluster), cluster


def default_workers(n_points: int) -> int:
    """Worker processes of a local cluster: one per core, at most one per point."""
    return max(1, min(os.cpu_count() or 1, n_points))


def _client(client, workers, n_points):
    """(client, things to close); None for in-process runs."""
    if isinstance(client, str) and client == "sequential":
        return None, ()
    try:
        import distributed
    except ImportError:
        raise ImportError(INSTALL_HINT) from None
    if client is None:
        if workers is None:
            workers = default_workers(n_points)
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers = {workers!r} must be an integer >= 1 "
                             "(or client='sequential')")
        made, cluster = _local_cluster(workers)
        return made, (made, cluster)
    if isinstance(client, str):
        made = distributed.Client(client, timeout="30s")
        return made, (made,)
    if isinstance(client, distributed.Client):
        return client, ()
    raise TypeError(f"client = {client!r}: expected None (a local cluster), 'sequential', "
                    "a scheduler address such as 'tcp://127.0.0.1:8786', or a "
                    "distributed.Client")


def _progress_bar(total, done, progress):
    from tqdm.auto import tqdm

    disable = (not sys.stderr.isatty()) if progress is None else not progress
    return tqdm(total=total, initial=done, desc="sweep points", unit="point", disable=disable)


def sweep(setup, parameters: Mapping[str, Sequence], *, fixed: Mapping | None = None,
          out=None, client=None, workers: int | None = None, progress: bool | None = None,
          snapshots: bool = False, checkpoint_every: float = 60.0) -> xr.Dataset:
    """Run ``setup`` at every combination of the swept values; one dataset.

    Parameters
    ----------
    setup : str or callable
        A set-up name (``spectralcell list``) or set-up function
        (``spectralcell.setups.plate_compression``).
    parameters : dict of str to list
        The swept parameters and their values, e.g.
        ``{"stiffness_ratio": [1, 2, 10], "nucleus_volume_fraction": [0.125, 0.3]}``;
        each value is checked against the parameter's allowed range first.
    fixed : dict, optional
        Other set-up parameters, the same at every point (e.g. ``{"grid": 128}``).
    out : path, optional
        Directory of the point files, the manifest ``sweep.json`` and the
        combined ``sweep.nc``; default ``SETUP-sweep`` here. Made if missing
        (not its parents: a missing parent is refused, ``OutputPathError``).
    client : None, "sequential", str or distributed.Client
        None: start a ``dask.distributed`` LocalCluster of ``workers``
        processes with one thread each (closed at the end); ``"sequential"``:
        run the points one after another in this process (no dask needed);
        an address (``"tcp://HOST:8786"``) or a Client: use that cluster,
        whose workers must have spectralcell installed and see ``out``.
    workers : int, optional
        Worker processes of the local cluster; default: the number of
        cores, at most the number of points.
    progress : bool, optional
        Progress bar of points done / total (None: only on a terminal).
    snapshots : bool
        Keep the snapshot variables in the combined dataset (they stay in
        the point files either way).
    checkpoint_every : float
        Wall-time seconds between the checkpoints of each point.

    Returns
    -------
    xarray.Dataset
        One dimension per swept parameter (see the module docstring);
        also written to ``out/sweep.nc``.
    """
    from .params import check_number
    from .paths import check_output_dir

    checkpoint_every = check_number("checkpoint_every", checkpoint_every, "s", 0.0, None,
                                    low_open=True)
    name, swept, points = plan(setup, parameters, fixed, out)
    out = check_output_dir(out if out is not None else f"{name}-sweep", "out =")
    _check_points(name, points)
    states = {p.path: _stored_state(p.path, p.parameters) for p in points}
    _refuse_foreign([p for p in points if states[p.path] == "foreign"], out)
    out.mkdir(exist_ok=True)  # the sweep directory only, never its parents
    fixed_record = {k: v for k, v in points[0].parameters.items() if k not in swept}
    outcome = _done_before(points, states, out)
    todo = [p for p in points if p.path not in outcome]
    _write_manifest(out, name, swept, fixed_record, points, outcome)
    logger.info("sweep %s: %d points, %d done before, %d to run", name, len(points),
                len(outcome), len(todo))
    if todo:
        active, closing = _client(client, workers, len(todo))
        try:
            with _progress_bar(len(points), len(outcome), progress) as bar:
                for point, result in _run_all(active, name, todo, checkpoint_every):
                    outcome[point.path] = result
                    _write_manifest(out, name, swept, fixed_record, points, outcome)
                    bar.update(1)
        finally:
            for thing in closing:
                thing.close()
    if not any(result["status"] == "done" for result in outcome.values()):
        errors = sorted({result.get("error", "") for result in outcome.values()} - {""})
        raise RuntimeError(f"no point of the sweep in {out} finished: {'; '.join(errors)}")
    dataset = combine(out, snapshots=snapshots)
    from .io import write_netcdf

    write_netcdf(dataset, out / COMBINED_NAME, overwrite=True)
    return dataset


def _done_before(points, states, out) -> dict:
    """The outcome of the points a run of the sweep finished before, with the
    wall time an earlier manifest in ``out`` recorded."""
    try:
        earlier = {entry["file"]: entry for entry in read_manifest(out)["points"]}
    except (FileNotFoundError, ValueError, KeyError, TypeError):
        earlier = {}
    return {p.path: {"status": "done", "error": "",
                     "wall": earlier.get(p.path.name, {}).get("wall")}
            for p in points if states[p.path] == "finished"}


def _refuse_foreign(foreign, out):
    """Refuse to start a sweep whose ``out`` holds other runs' files."""
    if foreign:
        raise FileExistsError(f"{', '.join(str(p.path) for p in foreign)} hold(s) another "
                              "run (other parameters, or not a spectralcell result); the "
                              "sweep does not replace results: choose another out than "
                              f"{out} or move them away")


def _check_points(name, points):
    """Build every point's run once, so that a combination of values that a
    set-up refuses (an interface narrower than the grid allows, ...) stops
    the sweep before anything runs, naming the point."""
    from . import setups

    function = setups.get(name)
    for point in points:
        try:
            function(**point.parameters)
        except (ValueError, TypeError) as error:
            where = ", ".join(f"{k} = {_format_value(v)}" for k, v in point.values.items())
            raise type(error)(f"sweep point {where}: {error}") from None


def _run_all(client, name, todo, checkpoint_every):
    """Yield ``(point, result)`` as points finish (a failed point logged)."""
    for point, result in _results(client, name, todo, checkpoint_every):
        if result["status"] == "failed":
            logger.warning("sweep point %s failed: %s", point.path.name, result["error"])
        yield point, result


def _results(client, name, todo, checkpoint_every):
    """``(point, result)`` of each point to run, in this process or on ``client``."""
    if client is None:
        for point in todo:
            yield point, run_point(name, point.parameters, point.path, checkpoint_every)
        return
    from distributed import as_completed

    points = {}
    futures = []
    for point in todo:
        key = f"spectralcell-{point.path.stem}-{os.urandom(4).hex()}"
        points[key] = point
        futures.append(client.submit(run_point, name, point.parameters, str(point.path),
                                     checkpoint_every, pure=False, key=key))
    finished = as_completed(futures)
    del futures  # hold no result once taken: a point done on a worker that dies later
    for future in finished:  # must not be computed again
        point = points[future.key]
        try:
            result = future.result()
        except Exception as error:  # KilledWorker: the worker died, twice
            result = {"status": "failed", "error": f"{type(error).__name__}: {error}",
                      "path": str(point.path)}
        future.release()
        yield point, result


def _write_manifest(out: Path, name, swept, fixed, points, outcome):
    """``sweep.json``: per point its values, file, status (pending, done,
    failed), error, and the wall time of its run (s, that of the run that
    finished it; None when unknown)."""
    from .io import _json_default, atomic_path

    def entry(point):
        result = outcome.get(point.path, {})
        return {"values": point.values, "file": point.path.name,
                "status": result.get("status", "pending"), "error": result.get("error", ""),
                "wall": result.get("wall")}

    manifest = {"setup": name, "swept": swept, "fixed": fixed,
                "points": [entry(p) for p in points]}
    with atomic_path(out / MANIFEST_NAME) as temporary:
        Path(temporary).write_text(json.dumps(manifest, indent=1, default=_json_default))


def read_manifest(out) -> dict:
    """The ``sweep.json`` of a sweep directory."""
    path = Path(out) / MANIFEST_NAME
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"{path} does not exist: {out} is not a sweep directory") \
            from None


# -- combining -------------------------------------------------------------------
def _same_coordinate(datasets, dim) -> bool:
    """Whether ``dim`` has the same size and coordinate at every point."""
    first = datasets[0]
    return all(first.sizes.get(dim) == other.sizes.get(dim)
               and (dim in first.coords) == (dim in other.coords)
               and (dim not in first.coords
                    or np.array_equal(first[dim].values, other[dim].values))
               for other in datasets[1:])


def combine(out, *, snapshots: bool = False) -> xr.Dataset:
    """The combined dataset of the sweep directory ``out`` from its point
    files (what :func:`sweep` returns; points not done are NaN)."""
    from . import setups

    out = Path(out)
    manifest = read_manifest(out)
    swept = manifest["swept"]
    declared = setups.parameters(manifest["setup"])
    loaded, rows = _load_points(out, manifest, snapshots)
    datasets = [d for _, d in loaded]
    prepared, ragged = _aligned(datasets)
    stacked = xr.concat(prepared, dim="point", data_vars="all", coords="different",
                        compat="equals", join="outer", combine_attrs="override")
    stacked = stacked.assign_coords({p: ("point", [e["values"][p] for e, _ in loaded])
                                     for p in swept})
    if len(swept) == 1:
        combined = stacked.swap_dims(point=next(iter(swept)))
    else:
        combined = stacked.set_index(point=list(swept)).unstack("point")
    combined = combined.reindex({p: values for p, values in swept.items()})
    combined = combined.transpose(*swept, ...)
    for p in swept:
        parameter = declared[p]
        combined[p].attrs = {"units": parameter.unit, "long_name": parameter.doc or p}
    _add_point_table(combined, swept, rows)
    first = datasets[0].attrs
    combined.attrs = {key: first[key] for key in ("Conventions", "setup", "spectralcell_version",
                                                  "fft_backend", "geometry") if key in first}
    combined.attrs["title"] = f"sweep of {manifest['setup']} over {', '.join(swept)}"
    combined.attrs["sweep"] = json.dumps({"setup": manifest["setup"], "swept": swept,
                                          "fixed": manifest["fixed"]})
    record = json.loads(first["parameters"])
    record["setup"] = {**record["setup"], **{p: list(v) for p, v in swept.items()}}
    combined.attrs["parameters"] = json.dumps(record, sort_keys=True)
    if ragged:
        combined.attrs["ragged_dimensions"] = ", ".join(ragged)
    return combined


def _load_points(out, manifest, snapshots):
    """``(loaded, rows)``: ``[(entry, dataset)]`` of the points done and
    readable (without snapshots unless asked), and ``[(entry, status,
    error)]`` of every point; raises ValueError when none is done."""
    loaded, rows = [], []
    for entry in manifest["points"]:
        path = out / entry["file"]
        status, error = entry["status"], entry["error"]
        dataset = None
        if status == "done":
            try:
                with xr.open_dataset(path) as stored:
                    dataset = stored.load()
                # the files' integer encodings cannot hold the NaN of a failed point
                dataset = dataset.drop_encoding()
            except (OSError, ValueError) as problem:
                status, error = "failed", f"cannot read {path}: {problem}"
        if dataset is not None:
            if not snapshots:
                dataset = dataset.drop_vars([v for v in dataset.variables
                                             if "snapshot" in dataset[v].dims])
            loaded.append((entry, dataset))
        rows.append((entry, status, error))
    if not loaded:
        errors = sorted({e for _, _, e in rows if e})
        raise ValueError(f"no point of the sweep in {out} is done yet: nothing to combine "
                         f"({'; '.join(errors) or 'all pending'})")
    return loaded, rows


def _aligned(datasets):
    """``(prepared, ragged)``: the points' datasets ready to stack, each
    dimension whose coordinate differs between points (``ragged``) renamed
    ``<dim>_index`` and padded with NaN to the longest, the variables some
    points lack (other options) added as NaN, attributes dropped."""
    dims = sorted(set().union(*(d.dims for d in datasets)))
    ragged = [dim for dim in dims if not _same_coordinate(datasets, dim)]
    prepared = []
    for dataset in datasets:
        for dim in ragged:
            if dim not in dataset.dims:
                continue
            if dim in dataset.indexes:
                dataset = dataset.drop_indexes(dim)
            dataset = dataset.rename_dims({dim: f"{dim}_index"})
        prepared.append(dataset)
    sizes = {f"{dim}_index": max(d.sizes.get(f"{dim}_index", 0) for d in prepared)
             for dim in ragged}
    prepared = [d.pad({dim: (0, size - d.sizes[dim]) for dim, size in sizes.items()
                       if dim in d.dims}) for d in prepared]
    names = set().union(*(d.data_vars for d in prepared))
    for i, dataset in enumerate(prepared):
        missing = names - set(dataset.data_vars)
        if missing:
            template = next(d for d in prepared if not missing - set(d.data_vars))
            prepared[i] = dataset.assign({v: xr.full_like(template[v], np.nan, dtype=float)
                                          for v in missing})
    for dataset in prepared:
        dataset.attrs = {}
    return prepared, ragged


def _add_point_table(combined, swept, rows):
    """``point_status``, ``point_error`` and ``point_file`` on the swept dimensions."""
    shape = tuple(len(v) for v in swept.values())
    status, errors, files = (np.full(shape, fill, dtype=object) for fill in ("pending", "", ""))
    for entry, state, error in rows:
        index = tuple(swept[p].index(entry["values"][p]) for p in swept)
        status[index], errors[index], files[index] = state, error, entry["file"]
    dims = tuple(swept)
    combined["point_status"] = (dims, status.astype(str), {"long_name": "done, failed or pending"})
    combined["point_error"] = (dims, errors.astype(str), {"long_name": "error of a failed point"})
    combined["point_file"] = (dims, files.astype(str), {"long_name": "result file of the point"})


def point_parameters(dataset: xr.Dataset, **values) -> dict:
    """The set-up parameters of one point of a combined sweep dataset,
    e.g. ``point_parameters(ds, stiffness_ratio=10, friction=0.008)``."""
    description = json.loads(dataset.attrs["sweep"])
    missing = sorted(set(description["swept"]) - set(values))
    if missing:
        raise ValueError(f"give the value of every swept parameter; missing: {missing}")
    return {**description["fixed"], **values}


__all__ = ["sweep", "plan", "combine", "run_point", "read_manifest", "point_parameters",
           "point_file_name", "Point", "COMBINED_NAME", "MANIFEST_NAME"]
