"""The adhered-disk set-up, its dataset (output contract), netCDF and the CLI."""

import json
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

import spectralcell as sc
from spectralcell import cli
from spectralcell.io import write_netcdf

SMALL = dict(grid=96, domain_size=24.0, cell_radius=6.0, interface_width=0.6, t_end=0.3,
             dt=0.01, scheme="semi-implicit")


@pytest.fixture(scope="module")
def small_result():
    return sc.setups.adhered_disk(**SMALL).execute(progress=False)


def test_dataset_follows_output_contract(small_result):
    ds = small_result
    for name in ("rho", "psi", "u_x", "u_y", "stress_trace"):
        assert ds[name].dims == ("y", "x")
    assert ds["x"].attrs["units"] == "µm" and ds["time"].attrs["units"] == "s"
    for name, var in ds.variables.items():
        assert "units" in var.attrs, name
        assert "long_name" in var.attrs or name in ("x", "y"), name
    for attr in ("Conventions", "title", "setup", "spectralcell_version", "fft_backend",
                 "geometry", "parameters"):
        assert attr in ds.attrs
    assert ds.attrs["Conventions"] == "CF-1.10"
    assert ds.attrs["setup"] == "adhered-disk"
    assert ds.attrs["geometry"] == "plane-stress"
    assert ds["stress_trace"].attrs["units"] == "nN/µm"
    for name in ("u_r_profile", "u_r_analytic", "edge_displacement", "cell_volume",
                 "mean_displacement", "equilibrium_cell_radius"):
        assert name in ds
    assert ds["u_r_profile"].dims == ("radius",)
    assert ds["edge_radius"].dims == ("time",)


def test_result_is_physical(small_result):
    ds = small_result
    # contraction: the edge moved in, the displacement at the edge points inwards
    assert float(ds.equilibrium_cell_radius) < 6.0
    assert float(ds.edge_displacement_simulated) < 0
    assert np.all(np.diff(ds.time.values) > 0)
    assert np.all(ds.dt.values > 0)


def test_parameters_rebuild_the_run(small_result):
    parameters = json.loads(small_result.attrs["parameters"])
    assert parameters["setup"]["grid"] == 96
    run = sc.setups.from_dataset(small_result)
    assert run.parameters == sc.setups.adhered_disk(**SMALL).parameters
    assert sc.Cell.from_attrs(parameters["cell"]) == run.model.cell
    assert sc.Numerics.from_attrs(parameters["numerics"]) == run.stepper.numerics


def test_netcdf_round_trip_and_no_silent_overwrite(small_result, tmp_path):
    path = tmp_path / "disk.nc"
    write_netcdf(small_result, path)
    back = xr.open_dataset(path)
    xr.testing.assert_allclose(back.load(), small_result)
    assert back.attrs["parameters"] == small_result.attrs["parameters"]
    with pytest.raises(FileExistsError, match="overwrite"):
        write_netcdf(small_result, path)
    write_netcdf(small_result, path, overwrite=True)
    assert not list(tmp_path.glob(".*.tmp"))
    assert path.stat().st_mode & 0o044  # readable by others, like any new file


@pytest.mark.parametrize("given,match", [
    (dict(stiffness_ratio=-1.0), "stiffness_ratio"),
    (dict(interface_width=0.1), "interface_width"),
    (dict(nucleus_radius_ratio=1.2), "nucleus_radius_ratio"),
    (dict(nucleus_radius_ratio=0.98), "nucleus_radius_ratio"),
    (dict(cell_radius=24.0), "cell_radius"),
    (dict(dt=-0.1), "dt"),
    (dict(poisson_ratio=0.6), "poisson_ratio"),
    (dict(cytoplasm_modulus=float("nan")), "cytoplasm_modulus"),
    (dict(scheme="explicit"), "scheme"),
    (dict(bogus=1), "bogus"),
])
@pytest.mark.faults
def test_bad_setup_input(ledger, given, match):
    ledger.bad_input()
    with pytest.raises((ValueError, TypeError), match=match):
        sc.setups.adhered_disk(**given)


def test_unknown_setup():
    with pytest.raises(ValueError, match="adhered-disk"):
        sc.setups.get("no-such-setup")


def test_error_message_names_value_unit_and_range():
    with pytest.raises(ValueError) as info:
        sc.setups.adhered_disk(active_stress=-2.0)
    text = str(info.value)
    assert "active_stress" in text and "-2.0" in text and "kPa" in text and ">=" in text


def test_cli_list(capsys):
    assert cli.main(["list"]) == 0
    assert "adhered-disk" in capsys.readouterr().out
    assert cli.main(["list", "adhered-disk"]) == 0
    out = capsys.readouterr().out
    assert "stiffness_ratio" in out and "kPa" in out


@pytest.mark.parametrize("argv,match", [
    (["run", "nope"], "valid: adhered-disk"),
    (["run", "adhered-disk", "--set", "bogus=1"], "valid:.*stiffness_ratio"),
    (["run", "adhered-disk", "--set", "dt=__import__('os').getcwd()"], "dt"),
    (["run", "adhered-disk", "--set", "stiffness_ratio"], "NAME=VALUE"),
    (["run", "adhered-disk", "--set", "poisson_ratio=0.7"], "poisson_ratio"),
    (["run", "adhered-disk", "--grid", "64", "--set", "interface_width=0.5"],
     "interface_width"),
    (["list", "nope"], "valid"),
])
@pytest.mark.faults
def test_cli_errors_exit_2_without_traceback(ledger, argv, match, capsys, tmp_path,
                                             monkeypatch):
    monkeypatch.chdir(tmp_path)  # no result file of an earlier run in the way
    ledger.bad_input()
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert __import__("re").search(match, err)


def test_cli_run_writes_files_and_refuses_overwrite(tmp_path, capsys):
    out = tmp_path / "run.nc"
    argv = ["run", "adhered-disk", "--grid", "96", "--no-progress", "--out", str(out)]
    for name, value in SMALL.items():
        if name != "grid":
            argv += ["--set", f"{name}={value}"]
    assert cli.main(argv) == 0
    assert out.exists() and out.with_suffix(".png").stat().st_size > 10_000
    ds = xr.open_dataset(out)
    assert ds.attrs["setup"] == "adhered-disk"
    before = out.stat().st_mtime_ns
    assert cli.main(argv) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert out.stat().st_mtime_ns == before
    # resuming the finished run says so and rewrites neither the file nor its figure
    png_before = out.with_suffix(".png").stat().st_mtime_ns
    assert cli.main(["resume", str(out), "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert "is complete" in captured.err and "wrote" not in captured.out
    assert out.stat().st_mtime_ns == before
    assert out.with_suffix(".png").stat().st_mtime_ns == png_before


def test_console_script_help():
    result = subprocess.run([sys.executable, "-m", "spectralcell.cli", "run", "--help"],
                            capture_output=True, text=True, check=True)
    assert "--set" in result.stdout and "--grid" in result.stdout



def test_run_repr_names_what_differs_from_the_defaults():
    run = sc.setups.adhered_disk(**SMALL)
    text = repr(run)
    assert text.startswith("Run('adhered-disk': plane-stress, grid 96×96, semi-implicit")
    declared = sc.setups.parameters("adhered-disk")
    changed = [k for k, v in SMALL.items() if declared[k].default != v]
    assert "dt" not in changed  # SMALL gives the default dt: not repeated
    for name in changed:
        assert f"{name}={SMALL[name]!r}" in text
    assert "stiffness_ratio" not in text and "dt=" not in text
    assert f"; {len(declared) - len(changed)} more at their defaults)" in text
    assert repr(sc.setups.adhered_disk()).endswith(
        f"all {len(declared)} parameters at their defaults)")
