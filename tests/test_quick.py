"""A quick look at a small grid (issue 20, item 4): without a given
interface_width, a grid too coarse for the set-up's width gets 2.5 grid
spacings, with a note in the log and the dataset; a width given too small
is refused as before; where the grid resolves the set-up's width nothing
changes."""

import logging

import pytest
import xarray as xr

from spectralcell import cli, setups
from spectralcell.setups.spec import QUICK_WIDTH_SPACINGS


def test_coarse_grid_without_width_runs_with_a_widened_width_and_a_note(caplog):
    with caplog.at_level(logging.WARNING):
        run = setups.get("adhered-disk")(grid=64)
    width = QUICK_WIDTH_SPACINGS * 50.0 / 64
    assert run.parameters["interface_width"] == pytest.approx(width)
    assert run.model.cell.interface_width == pytest.approx(width)
    assert "widened" in caplog.text and "grid >= 200" in caplog.text
    dataset = run.execute(progress=False)
    assert dataset.attrs["status"] == "completed"
    note = dataset.attrs["interface_width_note"]
    assert "0.5 µm" in note and "grid >= 200" in note and f"{width:.4g} µm" in note


def test_the_issue_command_runs(tmp_path, capsys):
    out = tmp_path / "disk.nc"
    assert cli.main(["run", "adhered-disk", "--grid", "64", "--no-png", "--no-progress",
                     "--out", str(out)]) == 0
    with xr.open_dataset(out) as back:
        assert "grid >= 200" in back.attrs["interface_width_note"]
        assert back.attrs["status"] == "completed"


@pytest.mark.faults
def test_a_given_width_too_small_is_still_refused(ledger):
    ledger.bad_input()
    with pytest.raises(ValueError, match="below two grid spacings"):
        setups.get("adhered-disk")(grid=64, interface_width=0.5)


@pytest.mark.faults
def test_the_cli_still_refuses_a_given_width_too_small(ledger, tmp_path, capsys):
    ledger.bad_input()
    code = cli.main(["run", "adhered-disk", "--grid", "64", "--set", "interface_width=0.5",
                     "--no-png", "--out", str(tmp_path / "x.nc")])
    assert code == 2
    assert "below two grid spacings" in capsys.readouterr().err


@pytest.mark.parametrize("name,grid,width", [
    ("adhered-disk", 256, 0.5),     # the default grid: the model's width
    ("adhered-disk", 220, 0.5),     # 2Δx < w < 2.5Δx: resolved, kept as it was
    ("micropipette", 128, 1.0),     # w = 2Δx exactly: kept
])
def test_a_grid_that_resolves_the_width_keeps_it(name, grid, width):
    spec = setups.SPECS[name]
    p = spec.resolve({"grid": grid})
    assert p["interface_width"] == width
    assert spec.quick_width_note(p) is None


def test_a_given_width_is_never_changed():
    spec = setups.SPECS["adhered-disk"]
    assert spec.resolve({"grid": 64, "interface_width": 2.0})["interface_width"] == 2.0


@pytest.mark.faults
def test_a_layout_that_does_not_fit_the_widened_width_says_so_and_names_the_grid(ledger):
    ledger.bad_input()
    with pytest.raises(ValueError, match=r"do not fit.*widened from the set-up's 0.5 µm.*"
                                         r"fit from grid = 160"):
        setups.get("adhesion-pattern")(grid=64)


def test_quick_grid_is_the_smallest_that_lays_out():
    quick = {name: spec.quick_grid() for name, spec in setups.SPECS.items()}
    assert quick == {"adhered-disk": 64, "adhesion-failure": 80, "adhesion-pattern": 160,
                     "plate-compression": 64, "viscoelastic-compression": 64,
                     "micropipette": 128}   # micropipette: its default grid is the smallest
    # given parameters are kept: a smaller cell fits a smaller grid
    assert setups.SPECS["adhesion-pattern"].quick_grid({"spot_radius": 0.5}) == 128


def test_quick_parameters_keep_what_is_given():
    """--quick: the set-up's quick settings and its quick grid, each
    overridden by what the user gave."""
    spec = setups.SPECS["micropipette"]
    quick = spec.quick_parameters({})
    assert quick["error_tolerance"] == 1e-3 and quick["equilibrium_tolerance"] == 3e-3
    assert quick["grid"] == spec.quick_grid(quick)
    given = spec.quick_parameters({"error_tolerance": 1e-4, "grid": 160})
    assert given["error_tolerance"] == 1e-4 and given["grid"] == 160
    assert setups.SPECS["adhered-disk"].quick_parameters({}) == {"grid": 64}


def test_the_quick_option_runs_at_the_quick_grid(tmp_path, capsys):
    out = tmp_path / "q.nc"
    assert cli.main(["run", "adhesion-pattern", "--quick", "--no-png", "--no-progress",
                     "--out", str(out)]) == 0
    with xr.open_dataset(out) as ds:
        grid = setups.SPECS["adhesion-pattern"].quick_grid()
        assert ds.sizes["x"] == grid and grid < setups.parameters("adhesion-pattern")["grid"].default
        assert "widened" in ds.attrs["interface_width_note"]
