"""CF-1.10: the result file of every set-up, written by a run, passes the
IOOS compliance checker's ``cf:1.10`` suite (issue 20, item 6).

The one finding allowed is the reference time of the time axes (CF 4.4
wants ``s since <epoch>``): a run's time is the time elapsed since its start,
in ``s``, with no calendar, and an invented epoch would make netCDF readers
(xarray among them) decode it as dates.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import pytest
import xarray as xr

sys.path.insert(0, str(Path(__file__).resolve().parent / "goldens"))
from cases import BACKEND, CASES  # noqa: E402

checker = pytest.importorskip("compliance_checker.runner")

#: one golden case (a small grid) per set-up
PER_SETUP = {}
for _name, (_setup, _) in CASES.items():
    PER_SETUP.setdefault(_setup, _name)

#: the findings allowed: elapsed time has no epoch (see the module docstring)
ELAPSED_TIME = ("must be in a valid units format <unit> since <epoch>",
                "does not have correct time units")



def cf_findings(path) -> tuple[list[str], list[str]]:
    """(errors, warnings) of the cf:1.10 suite on ``path``."""
    suite = checker.CheckSuite()
    suite.load_all_available_checkers()
    groups, failures = suite.run_all(suite.load_dataset(str(path)), ["cf:1.10"], [])["cf:1.10"]
    assert not failures, failures
    errors, warnings = [], []
    for result in groups:
        scored, possible = result.value if isinstance(result.value, tuple) else (1, 1)
        if scored < possible:
            target = errors if result.weight >= 3 else warnings
            target.extend(f"{result.name}: {msg}" for msg in result.msgs)
    return errors, warnings


@pytest.mark.parametrize("setup", sorted(PER_SETUP))
def test_result_file_is_cf_clean(setup, tmp_path):
    import spectralcell as sc

    _, parameters = CASES[PER_SETUP[setup]]
    path = tmp_path / f"{setup}.nc"
    sc.setups.get(setup)(**parameters, fft_backend=BACKEND).execute(progress=False, out=path)
    errors, warnings = cf_findings(path)
    errors = [e for e in errors if not any(allowed in e for allowed in ELAPSED_TIME)]
    assert errors == [], errors
    assert warnings == [], warnings
    with xr.open_dataset(path) as ds:
        for name in ds.coords:
            assert ds[name].encoding.get("_FillValue") is None, name
        assert ds.attrs["history"] and ds.attrs["source"].startswith("spectralcell")


def test_time_axis_has_its_standard_name(tmp_path):
    import spectralcell as sc

    setup, parameters = CASES["adhered-disk-pcg"]
    path = tmp_path / "disk.nc"
    sc.setups.get(setup)(**parameters, fft_backend=BACKEND).execute(progress=False, out=path)
    errors, _ = cf_findings(path)
    assert not [e for e in errors if "standard_name" in e], errors


def test_time_attrs_are_cf():
    """What ``io.TIME_ATTRS`` gives a file: the standard name's finding goes."""
    from spectralcell import io

    ds = xr.Dataset({"x_series": ("time", [1.0, 2.0], {"units": "1", "long_name": "x"})},
                    coords={"time": ("time", [0.0, 1.0], dict(io.TIME_ATTRS))},
                    attrs={"Conventions": "CF-1.10", "title": "t", "history": "h",
                           "source": "spectralcell"})
    path = io.write_netcdf(ds, Path(tempfile.mkdtemp()) / "t.nc")
    errors, warnings = cf_findings(path)
    assert [e for e in errors if not any(a in e for a in ELAPSED_TIME)] == [] and not warnings
