"""Output paths are checked before the first step (issue 20, item 2).

Every case runs through ``cli.main`` with the run, the resume, the sweep
point and the figure replaced by functions that fail the test if called:
the command must stop with exit status 2 and one line on stderr naming
the path, with no traceback and nothing created. Each bad input counts in
the fault ledger (``pytest -m faults``).
"""

import os
from pathlib import Path

import pytest

from spectralcell import cli, plot, runner, setups, sweeps
from spectralcell.paths import OutputPathError, check_output_dir, check_output_file

pytestmark = pytest.mark.faults


def _never(*args, **kwargs):
    raise AssertionError("a step ran (or a figure was drawn) before the paths were checked")


@pytest.fixture
def nothing_runs(monkeypatch, tmp_path):
    """Work in ``tmp_path`` with a small result file ``a.nc`` for resume and
    plot; running, resuming and drawing fail the test."""
    monkeypatch.chdir(tmp_path)
    run = setups.get("adhered-disk")(grid=64, t_end=0.02, stop_at_equilibrium=0,
                                     scheme="semi-implicit")
    run.execute(progress=False, out="a.nc")
    for target, name in ((runner.Run, "execute"), (runner.Run, "resume"),
                         (setups, "resume"), (sweeps, "run_point"), (plot, "save_figure")):
        monkeypatch.setattr(target, name, _never)
    (tmp_path / "d").mkdir()
    return tmp_path


def _listing(root: Path):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def _refused(argv, names, capsys, ledger, root):
    before = _listing(root)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    ledger.bad_input()
    lines = err.strip().splitlines()
    assert "Traceback" not in err and len(lines) == 1, err
    assert lines[0].startswith("spectralcell: error: ") and names in lines[0], err
    assert _listing(root) == before  # nothing created, nothing removed
    return lines[0]


PNG_AND_OUT = [
    # a missing directory: never created
    (["run", "adhered-disk", "--png", "no/such/dir/x.png"], "no/such/dir/x.png",
     "does not exist"),
    (["run", "adhered-disk", "--out", "nonexistent/dir/x.nc"], "nonexistent/dir/x.nc",
     "does not exist"),
    (["run", "adhered-disk", "--out", "a.nc/x.nc"], "a.nc/x.nc", "is not a directory"),
    # a directory where a file is wanted, with or without --overwrite
    (["run", "adhered-disk", "--out", "d", "--overwrite"], "--out d", "is a directory"),
    (["run", "adhered-disk", "--out", "x.nc", "--png", "d"], "--png d", "is a directory"),
    # a device where a result file is wanted: never replaced
    (["run", "adhered-disk", "--out", "/dev/null", "--overwrite"], "/dev/null",
     "not a regular file"),
    # the figure over the result
    (["run", "adhered-disk", "--out", "x.nc", "--png", "x.nc"], "x.nc", "result file itself"),
    # resume's figure, plot's figure
    (["resume", "a.nc", "--t-end", "1", "--png", "no/x.png"], "--png no/x.png", "does not exist"),
    (["resume", "a.nc", "--t-end", "1", "--png", "d"], "--png d", "is a directory"),
    (["plot", "a.nc", "--out", "no/x.png"], "--out no/x.png", "does not exist"),
    (["plot", "a.nc", "--out", "d", "--overwrite"], "--out d", "is a directory"),
    (["plot", "a.nc", "--var", "rho", "--out", "no/x.png"], "no/x.png", "does not exist"),
    # a sweep directory: its parent must exist; a file is not a directory
    (["sweep", "adhered-disk", "--param", "stiffness_ratio=1,2", "--workers", "0",
      "--out", "no/sweep"], "--out no/sweep", "does not exist"),
    (["sweep", "adhered-disk", "--param", "stiffness_ratio=1,2", "--workers", "0",
      "--out", "a.nc"], "--out a.nc", "is not a directory"),
    (["sweep", "adhered-disk", "--param", "stiffness_ratio=1,2", "--workers", "0",
      "--out", "d", "--png", "no/x.png"], "--png no/x.png", "does not exist"),
]


@pytest.mark.parametrize("argv,names,reason", PNG_AND_OUT)
def test_unwritable_output_is_refused_before_the_first_step(argv, names, reason, nothing_runs,
                                                            capsys, ledger):
    line = _refused(argv, names, capsys, ledger, nothing_runs)
    assert reason in line


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc")
@pytest.mark.parametrize("argv", [
    ["run", "adhered-disk", "--out", "/proc/spectralcell-x.nc"],
    ["run", "adhered-disk", "--png", "/proc/spectralcell-x.png"],
    ["plot", "a.nc", "--out", "/proc/spectralcell-x.png"],
    ["sweep", "adhered-disk", "--param", "stiffness_ratio=1,2", "--workers", "0",
     "--out", "/proc/spectralcell-sweep"],
])
def test_location_where_no_file_can_be_made_is_refused(argv, nothing_runs, capsys, ledger):
    """``/proc`` refuses new files even to root: the one-line error, not a
    30-line traceback after the run."""
    line = _refused(argv, "/proc/spectralcell-", capsys, ledger, nothing_runs)
    assert "cannot create a file in /proc" in line


@pytest.mark.skipif(hasattr(os, "geteuid") and os.geteuid() == 0,
                    reason="root writes into read-only directories")
def test_read_only_directory_is_refused(nothing_runs, capsys, ledger):
    locked = nothing_runs / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        line = _refused(["run", "adhered-disk", "--out", "locked/x.nc"], "locked/x.nc",
                        capsys, ledger, nothing_runs)
        assert "cannot create a file in locked" in line
    finally:
        locked.chmod(0o755)


def test_read_only_file_system_is_refused(nothing_runs, capsys, ledger, monkeypatch):
    """A read-only mount (EROFS), simulated where the probe file is made, so
    that it is tried as root too."""
    import errno

    from spectralcell import paths

    def read_only(*args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(paths.tempfile, "mkstemp", read_only)
    line = _refused(["run", "adhered-disk", "--out", "x.nc"], "--out x.nc", capsys, ledger,
                    nothing_runs)
    assert "cannot create a file in . (Read-only file system)" in line


def test_existing_result_is_still_refused_without_overwrite(nothing_runs, capsys, ledger):
    _refused(["run", "adhered-disk", "--out", "a.nc"], "a.nc exists; pass --overwrite",
             capsys, ledger, nothing_runs)


@pytest.mark.parametrize("argv,names", [
    (["run", "adhered-disk", "--set", "grid=64", "--grid", "300"],
     "--grid 300 and --set grid=64 disagree"),
    (["sweep", "adhered-disk", "--param", "stiffness_ratio=1,2", "--workers", "0",
      "--set", "grid=64", "--grid", "128"], "--grid 128 and --set grid=64 disagree"),
    (["run", "adhered-disk", "--set", "dt=0.01", "--set", "dt=0.02"], "--set dt given twice"),
])
def test_conflicting_settings_are_refused(argv, names, nothing_runs, capsys, ledger):
    """``--set grid=64 --grid 300`` silently ran at 300: neither wins now."""
    _refused(argv, names, capsys, ledger, nothing_runs)


def test_the_same_grid_twice_is_no_conflict(nothing_runs, monkeypatch):
    seen = {}

    def execute(self, **kwargs):
        seen["grid"] = self.parameters["grid"]
        raise KeyboardInterrupt

    monkeypatch.setattr(runner.Run, "execute", execute)
    assert cli.main(["run", "adhered-disk", "--set", "grid=64", "--grid", "64",
                     "--set", "interface_width=2", "--no-png"]) == 130
    assert seen == {"grid": 64}


# -- the functions themselves (the Python API uses them) ---------------------------

def test_check_output_file(tmp_path, ledger):
    assert check_output_file(tmp_path / "x.nc") == tmp_path / "x.nc"
    for path, reason in ((tmp_path / "no" / "x.nc", "does not exist"),
                         (tmp_path, "is a directory")):
        with pytest.raises(OutputPathError, match=reason):
            check_output_file(path, "out =")
        ledger.bad_input()
    (tmp_path / "x.nc").write_text("")
    with pytest.raises(FileExistsError, match="overwrite=True"):
        check_output_file(tmp_path / "x.nc", "out =")
    ledger.bad_input()
    assert check_output_file(tmp_path / "x.nc", overwrite=True) == tmp_path / "x.nc"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.nc"]  # the probe is gone


def test_sweep_makes_its_directory_but_never_a_parent(tmp_path, ledger, monkeypatch):
    assert check_output_dir(tmp_path / "new") == tmp_path / "new"
    assert not (tmp_path / "new").exists()  # checked, not made
    monkeypatch.setattr(sweeps, "run_point", _never)
    with pytest.raises(OutputPathError, match="does not exist"):
        sweeps.sweep("adhered-disk", {"stiffness_ratio": [1, 2]}, fixed={"grid": 64},
                     out=tmp_path / "no" / "sweep", client="sequential")
    ledger.bad_input()
    assert not any(tmp_path.iterdir())


def test_python_run_checks_its_out_before_the_first_step(tmp_path, ledger, monkeypatch):
    """Run.execute(out=...) refuses a missing directory before any step
    and creates nothing (the command line and the API share the check)."""
    import spectralcell as sc
    from spectralcell import integration, io

    run = sc.setups.adhered_disk(grid=64)
    monkeypatch.setattr(integration.Stepper, "step", _never)
    with pytest.raises(OutputPathError, match="does not exist"):
        run.execute(progress=False, out=tmp_path / "no" / "x.nc")
    ledger.bad_input()
    with pytest.raises(FileNotFoundError):  # io writes only into a directory that exists
        with io.atomic_path(tmp_path / "no" / "y.nc"):
            pass
    assert not any(tmp_path.iterdir())
