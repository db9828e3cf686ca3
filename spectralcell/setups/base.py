"""What set-up modules build on: the parameter machinery
(:mod:`spectralcell.setups.spec`), the run (:mod:`spectralcell.runner`) and
:func:`resume`, which rebuilds a streamed run from its checkpoint.

The names here are those set-up modules imported before the specs existed
(``Parameter``, ``Run``, ``cell_from``, ``numerics_from``,
``complete_dataset``, ...); they are the same objects as in
:mod:`~spectralcell.setups.spec` and :mod:`~spectralcell.runner`.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

from ..io import _json_default
from ..params import check_number
from ..runner import Run, RunFailed, complete_dataset, write_final
from .spec import (MAX_ACTIVE_STRESS_RATIO, Parameter, Parts, SetupSpec, check_active_stress,
                   check_interface_width, cell_from, field_parameter, material_parameters,
                   numerics_from, numerics_parameters, resolve_parameters)

logger = logging.getLogger(__name__)


def resume(out, *, t_end=None, progress=None, snapshots=None, checkpoints=None, flush=None):
    """Continue the run streamed to ``out`` from its checkpoint ``out.checkpoint``.

    The run is rebuilt from the parameters in the checkpoint, which must
    belong to ``out`` (same set-up, parameters and ``run_id``; else
    ValueError, and nothing is written). ``t_end`` (s) extends or shortens
    the run; by default the original one. It must lie beyond the
    checkpoint's time (ValueError naming the allowed range). A finished run
    (``status`` completed) is left as it is when no ``t_end`` is given: its
    stored dataset is returned, with a warning, and no file is written;
    with ``t_end`` beyond its end it is extended (see docs/restart.md).
    ``snapshots``, ``checkpoints``, ``flush`` (:class:`~spectralcell.streaming.Schedule`)
    replace the run's schedules from the checkpoint on. Returns the result
    dataset, which is also written to ``out``.
    """
    import xarray as xr

    from . import get
    from ..streaming import checkpoint_path, read_checkpoint

    out = Path(out)
    checkpoint = read_checkpoint(checkpoint_path(out))
    state, _, settings, counts = checkpoint[:4]
    result = _stored_result(out, counts)
    _check_belongs(out, result, settings, counts)
    finished = result is not None and result["status"] in FINISHED
    if finished and t_end is None:
        logger.warning("%s", _complete_line(out, result))
        with xr.open_dataset(out, engine="netcdf4") as ds:
            return ds.load()
    if t_end is not None:
        t_end = check_number("t_end", t_end, "s", 0.0, None, low_open=True)
        if t_end <= state.time:
            what = "the end of the finished run" if finished else "its checkpoint"
            raise ValueError(f"t_end = {t_end:g} s is not after {what} in {out} "
                             f"(t = {state.time:.6g} s): give t_end > {state.time:.6g} s")
    run = get(settings["setup"])(**settings["parameters"])
    run.t_end = settings["t_end"] if t_end is None else t_end
    return run.resume(out, progress=progress, snapshots=snapshots, checkpoints=checkpoints,
                      flush=flush, checkpoint=checkpoint, extend=finished)


#: ``status`` of a result file whose run is over (and can only be extended)
FINISHED = ("completed", "stopped at t_end before equilibrium")


def finished_message(out):
    """The line :func:`resume` logs for a finished run in ``out`` that it
    leaves as it is; None where resume has something to do or to refuse
    (no result file or checkpoint, a damaged or foreign checkpoint, a run
    still running or failed)."""
    from ..streaming import checkpoint_path, read_checkpoint

    out = Path(out)
    try:
        _, _, settings, counts, _ = read_checkpoint(checkpoint_path(out))
        result = _stored_result(out, counts)
        _check_belongs(out, result, settings, counts)
    except (ValueError, OSError):
        return None
    return _complete_line(out, result)


def _complete_line(out, result):
    """The line saying the run is complete, or None if it is not finished."""
    if result is None or result["status"] not in FINISHED:
        return None
    return (f"{out} is complete ({result['status']} at t = {result['end']:.6g} s): nothing to "
            f"resume, the file is left as it is; extend the run with t_end > "
            f"{result['end']:.6g} s (CLI: --t-end)")


def _result_attributes(path) -> dict:
    """Identity, status, counts and end time of a readable result file."""
    import netCDF4

    with netCDF4.Dataset(path, "r") as nc:
        attrs = {k: nc.getncattr(k) for k in nc.ncattrs()}
        records = len(nc.dimensions["time"])
        end = float(nc.variables["time"][records - 1]) if records else float("nan")
        snapshots = len(nc.dimensions["snapshot"])
    try:
        parameters = json.loads(attrs["parameters"])["setup"]
    except (KeyError, TypeError, ValueError):
        parameters = None
    return {"setup": attrs.get("setup"), "parameters": parameters,
            "run_id": attrs.get("run_id"), "status": attrs.get("status"),
            "counts": (records, snapshots), "end": end}


def _stored_result(out, counts):
    """The attributes of the result file, or of its mirror where the file
    cannot be read (a kill while appending); None when neither exists (the
    time series are rebuilt from the checkpoint). A file that cannot be read
    and has no readable mirror is refused: it is never replaced."""
    from ..streaming import _readable_counts, mirror_path

    mirror = mirror_path(out)
    for candidate in (out, mirror):
        if candidate.exists() and _readable_counts(candidate) is not None:
            result = _result_attributes(candidate)
            if candidate == out or all(h >= n for h, n in zip(result["counts"], counts)):
                return {**result, "path": candidate}
    if not out.exists() and not mirror.exists():
        return None
    if not out.exists():
        raise ValueError(f"{mirror} cannot be read as a result file: it is left as it is; "
                         f"move it away to resume {out} from the checkpoint alone")
    raise ValueError(f"{out} cannot be read as a result file and has no readable mirror: "
                     f"it is left as it is; move it away to resume from the checkpoint "
                     f"alone (the time series are rebuilt, without snapshots)")


def _check_belongs(out, result, settings, counts):
    """ValueError unless the checkpoint is one of the run in the result file."""
    if result is None:
        return
    stored = json.dumps(result["parameters"], sort_keys=True)
    expected = json.dumps(json.loads(json.dumps(settings.get("parameters"), sort_keys=True,
                                                default=_json_default)), sort_keys=True)
    for what, mine, theirs in (("set-up", result["setup"], settings.get("setup")),
                               ("parameters", stored, expected),
                               ("run_id", result["run_id"], settings.get("run_id"))):
        if mine != theirs:
            raise ValueError(f"the checkpoint {out}.checkpoint does not belong to {out} (they "
                             f"differ in {what}): nothing resumed, nothing written")
    have, need = result["counts"], tuple(counts)
    if have[0] < need[0] or have[1] < need[1]:
        raise ValueError(f"the checkpoint {out}.checkpoint does not belong to {out} (it has "
                         f"{need[0]} records and {need[1]} snapshots, {result['path']} only "
                         f"{have[0]} and {have[1]}): nothing resumed, nothing written")


__all__ = ["Parameter", "Parts", "SetupSpec", "Run", "RunFailed", "resume", "finished_message", "cell_from",
           "numerics_from", "numerics_parameters", "material_parameters", "field_parameter",
           "resolve_parameters", "check_interface_width", "check_active_stress",
           "MAX_ACTIVE_STRESS_RATIO", "complete_dataset", "write_final"]
