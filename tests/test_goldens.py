"""Every set-up (and one interrupted-and-resumed run) computes what it
computed before the house refactoring: each variable of the recorded golden
datasets (``tests/goldens/cases.py`` wrote them) against a run now.

Values must be bit-identical; where a change of operation order is
deliberate the case's tolerance says so (none so far). A failure names
the case, the variable and the largest difference.
"""

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

sys.path.insert(0, str(Path(__file__).resolve().parent / "goldens"))
import additions  # noqa: E402
import cases  # noqa: E402

#: relative tolerance per case (0: bit-identical)
TOLERANCE = {}

#: Per-variable exception. ``fft_count``: the goldens hold the stepper's
#: estimate from its step structure; since issue 17 the FFT engine counts its
#: own transforms, and the step reports the measured count (the computed
#: fields are unchanged). So ``fft_count`` is compared with the measured
#: counts below instead of the goldens' estimate (given as the comment).
MEASURED = {"fft_count": {
    "adhered-disk-semi-implicit": 1504,  # estimate 1498
    "adhered-disk-pcg": 5738,  # estimate 5890
    "adhered-disk-ring": 7128,  # estimate 7292
    "adhesion-pattern": 7126,  # estimate 7326
    "adhesion-failure": 24586,  # estimate 25074
    "plate-compression-plane-strain": 104026,  # estimate 106792
    "plate-compression-axisymmetric": 75858,  # estimate 78690
    "viscoelastic-compression": 132660,  # estimate 142356
    "viscoelastic-relaxation": 422832,  # estimate 430536
    "micropipette": 109590,  # estimate 111450
    "resumed": 822,  # estimate 818
}}


def _compare(golden: xr.Dataset, now: xr.Dataset, tolerance: float, case: str):
    for name, counts in MEASURED.items():
        assert int(now[name]) == counts[case], f"{name}: {int(now[name])} against {counts[case]}"
    compared = [name for name in list(golden.data_vars) + list(golden.coords)
                if name not in cases.UNCOMPARED and name not in MEASURED]
    missing = set(golden.variables) - set(now.variables) - set(cases.UNCOMPARED)
    assert not missing, f"variables the run no longer writes: {sorted(missing)}"
    added = set(now.variables) - set(golden.variables) - set(cases.UNCOMPARED)
    undeclared = added - set(additions.VARIABLES)
    assert not undeclared, f"variables neither in the golden nor in additions.py: {sorted(undeclared)}"
    for name in compared:
        old, new = golden[name].values, now[name].values
        assert old.shape == new.shape, f"{name}: shape {new.shape} against {old.shape}"
        assert golden[name].dims == now[name].dims, f"{name}: dims"
        if old.dtype.kind not in "fiuc":
            assert np.array_equal(old, new), name
            continue
        if tolerance == 0.0:
            same = np.array_equal(old, new, equal_nan=True)
        else:
            same = np.allclose(new, old, rtol=tolerance, atol=0.0, equal_nan=True)
        if not same:
            scale = np.nanmax(np.abs(old)) if old.size else 0.0
            worst = np.nanmax(np.abs(np.asarray(new, float) - np.asarray(old, float)))
            pytest.fail(f"{name}: differs by up to {worst:.3g} (largest |value| {scale:.3g})")
    for key in ("setup", "geometry"):
        assert golden.attrs[key] == now.attrs[key], key
    old, new = json.loads(golden.attrs["parameters"]), json.loads(now.attrs["parameters"])
    assert old == additions.without_added_parameters(old, new), "parameters"


@pytest.mark.parametrize("name", list(cases.CASES))
def test_setup_matches_its_golden(name):
    with xr.open_dataset(cases.FOLDER / f"{name}.nc") as golden:
        _compare(golden.load(), cases.run_case(name), TOLERANCE.get(name, 0.0), name)


def test_interrupted_and_resumed_run_matches_its_golden(tmp_path):
    with xr.open_dataset(cases.FOLDER / "resumed.nc") as golden:
        _compare(golden.load(), cases.run_resumed(tmp_path).load(),
                 TOLERANCE.get("resumed", 0.0), "resumed")
