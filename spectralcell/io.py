"""Datasets and files: ``to_dataset()`` and netCDF writing per the output
contract (docs/api.md, 'The output contract').

Every variable carries ``units`` and ``long_name``; the global attributes
carry ``Conventions``, ``title``, ``source``, ``history``, ``setup``,
``spectralcell_version``, ``fft_backend``, ``discretisation`` (the
mechanics' discretisation the run used, ``"auto"`` resolved), ``geometry``
and ``parameters``
(JSON of every parameter, enough to rebuild the run with
:func:`spectralcell.setups.from_dataset`). Written files follow CF-1.10:
coordinate variables carry no ``_FillValue``, and the time axes are meant to
carry the CF standard name ``time`` (:data:`TIME_ATTRS`; checked with the
IOOS compliance checker, tests/test_cf.py).
"""

from __future__ import annotations

import contextlib
import datetime
import json
import os
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

from . import __version__, units

FIELD_LONG_NAMES = {
    "rho": ("cell phase field ρ", "1"),
    "psi": ("nucleus phase field ψ", "1"),
}


def field_dataset(state, model, stress_trace=None) -> xr.Dataset:
    """The fields of one state on the grid's coordinates (no time axis)."""
    grid, geometry = model.grid, model.geometry
    dims = geometry.dims
    cols = geometry.output_columns(grid)   # axial symmetry: the half-plane r > 0
    coords = {dims[0]: (dims[0], grid.y, {"units": units.LENGTH, "long_name": dims[0]}),
              dims[1]: (dims[1], grid.x[cols], {"units": units.LENGTH, "long_name": dims[1]})}
    data = {}
    for name, (long_name, unit) in FIELD_LONG_NAMES.items():
        data[name] = (dims, getattr(state, name)[:, cols],
                      {"units": unit, "long_name": long_name})
    for component, name in enumerate(geometry.displacement_names):
        data[name] = (dims, state.displacement[component][:, cols],
                      {"units": units.LENGTH, "long_name": f"displacement {name}"})
    if stress_trace is None:
        stress_trace = model.stress_trace(state.rho, state.psi, state.displacement)
    data["stress_trace"] = (dims, stress_trace[:, cols], {
        "units": units.stress_unit(geometry.name),
        "long_name": "trace of the phase-field stress tr Σ (incl. active stress)"})
    return xr.Dataset(data, coords=coords)


#: the attributes of a result's ``time`` axis (and, with its own long name,
#: of ``snapshot_time``): elapsed time since the start of the run, no epoch
#: (see tests/test_cf.py). ``time`` is the one CF standard name (CF standard
#: name table) a result's variables have: the lab-frame lengths x, y, z, r
#: and the fields have none
TIME_ATTRS = {"units": "s", "long_name": "time", "standard_name": "time"}


def global_attributes(*, title, setup, model, parameters: dict) -> dict:
    """Global attributes of the output contract (CF ``source`` and ``history``
    included: the history line is the time this result was made)."""
    made = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    return {
        "Conventions": "CF-1.10",
        "title": title,
        "source": f"spectralcell {__version__}, set-up {setup} "
                  f"({model.geometry.name}, phase-field mechanics simulation)",
        "history": f"{made}: computed by spectralcell {__version__} (set-up {setup})",
        "setup": setup,
        "spectralcell_version": __version__,
        "fft_backend": model.fft.backend,
        "discretisation": model.discretisation,
        "geometry": model.geometry.name,
        "parameters": json.dumps(parameters, sort_keys=True, default=_json_default),
    }


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{value!r} is not JSON serialisable")


def parameters_of(dataset: xr.Dataset) -> dict:
    """The ``parameters`` attribute of a result, decoded."""
    try:
        return json.loads(dataset.attrs["parameters"])
    except KeyError:
        raise ValueError("dataset has no 'parameters' attribute: not a spectralcell result") \
            from None


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path):
    """Write a file atomically: yields a temporary path next to ``path``,
    which replaces ``path`` (with the usual permissions, not mkstemp's
    0600) when the block succeeds and is removed when it fails, so a killed
    or failed write never leaves a half-written ``path``."""
    path = Path(path)  # its directory must exist: nothing is created but the file
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp",
                                         dir=path.parent)
    os.close(handle)
    try:
        yield temporary
        os.chmod(temporary, 0o666 & ~_umask())
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.remove(temporary)
        raise


def write_netcdf(dataset: xr.Dataset, path, overwrite: bool = False,
                 unlimited_dims=None) -> Path:
    """Write ``dataset`` to ``path`` atomically (temporary file + rename).

    ``unlimited_dims`` (names) stay appendable, as in a streamed result.
    Raises FileExistsError when ``path`` exists and ``overwrite`` is False,
    so results are never replaced silently; a failed write leaves any
    previous file untouched.
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; pass overwrite=True (CLI: --overwrite) "
                              "to replace it")
    encoding = {name: {"zlib": True, "complevel": 4}
                for name, var in dataset.data_vars.items()
                if var.dtype.kind == "f" and var.ndim >= 2}
    # CF 2.5.1: coordinate variables must not have a _FillValue (xarray gives
    # floating-point ones NaN unless told otherwise)
    encoding.update({name: {"_FillValue": None} for name in dataset.coords})
    with atomic_path(path) as temporary:
        dataset.to_netcdf(temporary, engine="netcdf4", format="NETCDF4", encoding=encoding,
                          unlimited_dims=[d for d in (unlimited_dims or ()) if d in dataset.dims])
    return path

