"""Bad input and faults: clear errors, nothing lost.

Every test here is marked ``faults`` and records what it tries in the fault
ledger (see conftest.py); ``pytest -m faults`` prints the counts of bad
inputs tried, faults injected and results lost.
"""

import errno
import math
import os
import signal
import subprocess
import sys
import time

import netCDF4
import numpy as np
import pytest
import xarray as xr
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from spectralcell import cli, io, setups
from spectralcell.forces import ForceTerm
from spectralcell.params import Cell, Material, Numerics
from spectralcell.streaming import (OutputError, ResultStream, Schedule, checkpoint_path,
                                    mirror_path, read_checkpoint)

pytestmark = pytest.mark.faults

# small valid versions of the three set-ups: the base the fuzzed values go into
SMALL_SETUPS = {
    "adhered-disk": dict(grid=64, domain_size=34.0, cell_radius=8.0, interface_width=1.2,
                         scheme="semi-implicit"),
    "adhesion-failure": dict(grid=64, domain_size=28.0, hexagon_edge=8.0, nucleus_radius=3.0,
                             interface_width=1.0, scheme="semi-implicit"),
    "adhesion-pattern": dict(grid=96, interface_width=1.1, cell_height=12.0,
                             nucleus_radius=3.0, scheme="semi-implicit"),
    "plate-compression": dict(grid=64, domain_size=24.0, cell_radius=6.0, interface_width=0.8,
                              plate_clearance=0.5),
}

# anything a user (or a script) might pass: numbers in and out of range,
# non-finite and huge values, the wrong types
ANY = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-50.0, 50.0),
    st.integers(-10, 200),
    st.integers(-2**70, 2**70),
    st.none(), st.booleans(), st.text(max_size=4),
    st.lists(st.floats(0, 1), max_size=2), st.complex_numbers(max_magnitude=2),
)


def _fuzz_value(parameter):
    if parameter.choices is not None:
        return st.one_of(st.sampled_from(parameter.choices), ANY)
    if parameter.name == "grid":  # keep valid grids small: the test builds them
        return st.one_of(st.integers(-8, 160), st.floats(allow_nan=True), st.text(max_size=3))
    return ANY


def _plausible_value(parameter):
    """A value inside the declared range, near the default (most builds)."""
    if parameter.choices is not None:
        return st.sampled_from(parameter.choices)
    if parameter.name == "grid":
        return st.integers(32, 128)
    low = parameter.low if parameter.low is not None else -abs(parameter.default) - 1
    high = parameter.high if parameter.high is not None else 4 * abs(parameter.default) + 1
    if parameter.integer:
        return st.integers(int(low), int(high))
    if parameter.default > 0:
        low, high = max(low, parameter.default / 4), min(high, parameter.default * 4)
    return st.floats(low, high, exclude_min=parameter.low_open, exclude_max=parameter.high_open)


@st.composite
def setup_inputs(draw):
    name = draw(st.sampled_from(sorted(SMALL_SETUPS)))
    declared = setups.parameters(name)
    chosen = draw(st.lists(st.sampled_from(sorted(declared)), min_size=1, max_size=3,
                           unique=True))
    kind = _plausible_value if draw(st.booleans()) else _fuzz_value
    values = {p: draw(kind(declared[p])) for p in chosen}
    if draw(st.integers(0, 9)) == 0:
        values[draw(st.sampled_from(["bogus", "stiffness", "E_N", "Grid"]))] = 1.0
    return name, values


@settings(max_examples=200, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(setup_inputs())
def test_setup_builds_or_names_the_parameter(ledger, case):
    """Any input to a set-up function builds a run whose fields and first
    step are finite, or raises ValueError/TypeError naming a parameter that
    was given (never another exception, never a NaN later)."""
    name, values = case
    try:
        run = setups.get(name)(**{**SMALL_SETUPS[name], **values})
    except (ValueError, TypeError) as error:
        ledger.bad_input()
        assert any(parameter in str(error) for parameter in values), (values, str(error))
        return
    state = run.state
    assert all(np.all(np.isfinite(a)) for a in (state.rho, state.psi, state.displacement))
    for material in (run.model.cell.cytoplasm, run.model.cell.nucleus):
        assert all(math.isfinite(c) for c in run.model.geometry.lame(material,
                                                                     run.model.cell.thickness))
    new, info = run.stepper.step(state)
    assert np.all(np.isfinite(new.displacement)) and math.isfinite(info.residual)


PARAMETER_CLASSES = {"Material": Material, "Cell": Cell, "Numerics": Numerics}


@settings(max_examples=300, deadline=None, database=None)
@given(cls=st.sampled_from(sorted(PARAMETER_CLASSES)), data=st.data())
def test_parameter_classes_build_or_name_the_parameter(ledger, cls, data):
    """Several fields at once, any values: a valid object whose derived
    quantities are finite, or ValueError/TypeError naming a given field."""
    import dataclasses

    fields = [f.name for f in dataclasses.fields(PARAMETER_CLASSES[cls])]
    chosen = data.draw(st.lists(st.sampled_from(fields), min_size=1, max_size=4, unique=True))
    values = {name: data.draw(ANY) for name in chosen}
    try:
        made = PARAMETER_CLASSES[cls](**values)
    except (ValueError, TypeError) as error:
        ledger.bad_input()
        assert any(name in str(error) for name in values), (values, str(error))
        return
    if isinstance(made, Cell):
        assert math.isfinite(made.well_depth) and made.well_depth > 0
        for material in (made.cytoplasm, made.nucleus):
            assert all(math.isfinite(c) for c in material.lame("plane-stress", made.thickness))
    if isinstance(made, Material):
        assert all(math.isfinite(c) for c in made.lame("plane-stress"))


@settings(max_examples=200, deadline=None, database=None)
@given(name=st.sampled_from(sorted(setups.parameters("adhered-disk"))),
       text=st.one_of(st.text(max_size=12),
                      st.sampled_from(["__import__('os').system('touch PWNED')", "1e999",
                                       "nan", "-inf", "0x10", "1_0", "[1]", "{}", "None",
                                       "True", " 3 ", "1,5", "2**10", "lambda: 1"])))
def test_cli_values_are_parsed_not_evaluated(ledger, tmp_path_factory, name, text):
    """``--set NAME=VALUE`` is parsed as a number or a choice, never
    evaluated: a value either parses to a valid one or is a usage error
    naming the parameter."""
    here = os.getcwd()
    os.chdir(tmp_path_factory.getbasetemp())
    try:
        values = cli._parse_settings("adhered-disk", [f"{name}={text}"])
    except cli.UsageError as error:
        ledger.bad_input()
        assert name in str(error)
        return
    finally:
        assert not os.path.exists("PWNED")
        os.chdir(here)
    declared = setups.parameters("adhered-disk")[name]
    assert declared.validate(values[name]) == values[name]


@pytest.mark.parametrize("argv,match", [
    (["run", "adhered-disk", "--set", "friction=-1"], r"friction = -1.0 nN·s/µm³ .*friction > 0"),
    (["run", "adhered-disk", "--set", "dt=inf"], r"dt = inf s must be finite"),
    (["run", "adhered-disk", "--set", "cell_radius=30"], r"cell_radius = 30.0 µm does not fit"),
    (["run", "adhered-disk", "--set", "nucleus_radius_ratio=0.99"], "nucleus_radius_ratio"),
    (["run", "adhered-disk", "--set", "scheme=rk4"], r"scheme = 'rk4' is not one of"),
    (["run", "adhered-disk", "--set", "grid=12.5"], r"grid = '12.5' is not an integer"),
    (["run", "adhered-disk", "--grid", "100", "--set", "interface_width=0.5"],
     r"interface_width = 0.5 µm is below two"),
    (["run", "adhesion-pattern", "--set", "nucleus_shift=12"], "nucleus_shift"),
    (["run", "adhesion-failure", "--set", "hexagon_edge=30"], "hexagon_edge"),
    (["run", "adhesion-failure", "--set", "stiffness_ratio=0"], "stiffness_ratio"),
    (["run", "adhered-disk", "--checkpoint-every", "-5"], "wall"),
    (["resume", "nothing-here.nc"], "no checkpoint"),
])
def test_cli_bad_input_exits_2_naming_value_and_range(ledger, argv, match, capsys, tmp_path,
                                                      monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    ledger.bad_input()
    assert "Traceback" not in err and __import__("re").search(match, err), err
    assert not any(tmp_path.iterdir())  # nothing written


# -- runaway steps ---------------------------------------------------------------

SMALL = dict(SMALL_SETUPS["adhered-disk"], stop_at_equilibrium=0, dt=0.005, t_end=0.1)


class FailsAfter(ForceTerm):
    """A user force term that goes wrong: from its ``calls``-th use on it
    returns NaN (``mode="nan"``) or a force that grows without bound."""

    name = "faulty"

    def __init__(self, calls, mode):
        self.calls, self.mode, self.count = calls, mode, 0

    def force(self, fields):
        self.count += 1
        if self.count < self.calls:
            return None
        if self.mode == "nan":
            return np.full((2,) + fields.rho.shape, np.nan)
        return np.full((2,) + fields.rho.shape, 1e9 * fields.rho)


@pytest.mark.parametrize("mode,match", [
    ("nan", r"displacement became non-finite at step \d+, t = [\d.e-]+ s .*reduce dt"),
    ("explode", r"displacement exceeds the domain size 34 µm at step \d+, t = .*reduce dt"),
])
def test_runaway_step_stops_with_the_last_good_state_saved(ledger, tmp_path, mode, match):
    out = tmp_path / "runaway.nc"
    run = setups.adhered_disk(**SMALL)
    run.model.forces.append(FailsAfter(8, mode))
    ledger.fault()
    with pytest.raises(setups.RunFailed, match=match) as info:
        run.execute(progress=False, out=out, checkpoints=Schedule(steps=3))
    failed_step = int(__import__("re").search(r"at step (\d+)", str(info.value)).group(1))
    # the dataset of the failure holds the last good state, finite
    dataset = info.value.dataset
    ledger.intact(np.all(np.isfinite(dataset.u_x.values)), "last good fields (in memory)")
    with xr.open_dataset(out) as back:
        assert back.attrs["status"].startswith("failed: ")
        ledger.intact(int(back.steps) == failed_step - 1 and
                      back.sizes["time"] == failed_step - 1, "time series up to the failure")
        ledger.intact(np.all(np.isfinite(back.rho.values)), "last good fields (file)")
        np.testing.assert_array_equal(back.rho_snapshot.values[-1], back.rho.values)
    state = read_checkpoint(checkpoint_path(out))[0]
    ledger.intact(state.step == failed_step - 1 and np.all(np.isfinite(state.displacement)),
                  "the checkpoint holds the last good state")
    assert not mirror_path(out).exists()


def test_cli_reports_a_runaway_with_exit_1(ledger, tmp_path, capsys, monkeypatch):
    """Through the command line: exit 1 and the message, no traceback."""
    original = setups.adhered_disk

    def faulty(**parameters):
        run = original(**parameters)
        run.model.forces.append(FailsAfter(4, "nan"))
        return run

    monkeypatch.setitem(setups.REGISTRY, "adhered-disk",
                        (faulty,) + setups.REGISTRY["adhered-disk"][1:])
    out = tmp_path / "bad.nc"
    arguments = [f"--set={k}={v}" for k, v in SMALL.items() if k != "grid"]
    ledger.fault()
    code = cli.main(["run", "adhered-disk", "--grid", "64", *arguments, "--no-progress",
                     "--no-png", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err
    assert "non-finite at step 4" in err and "last good state is saved" in err
    with xr.open_dataset(out) as back:
        ledger.intact(back.sizes["time"] == 3, "the three good steps")


# -- writes that fail --------------------------------------------------------------


def _uninterrupted(tmp_path, **schedules):
    out = tmp_path / "reference.nc"
    ds = setups.adhered_disk(**SMALL).execute(progress=False, out=out, **schedules)
    return ds


def _disk_full_after(monkeypatch, target_suffix, calls):
    """Make the ``calls``-th atomic write of a file ending in
    ``target_suffix`` fail like a full disk: the temporary file is half
    written when the error comes."""
    original = io.atomic_path
    seen = {"n": 0}
    import contextlib

    @contextlib.contextmanager
    def failing(path):
        with original(path) as temporary:
            yield temporary
            if str(path).endswith(target_suffix):
                seen["n"] += 1
                if seen["n"] == calls:
                    size = os.path.getsize(temporary)
                    with open(temporary, "r+b") as handle:
                        handle.truncate(size // 2)
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(temporary))

    monkeypatch.setattr(io, "atomic_path", failing)
    return seen


def test_failed_checkpoint_write_keeps_the_previous_one(ledger, tmp_path, monkeypatch):
    """The disk fills while the third checkpoint is written: the run stops
    with OutputError naming the file, the cause and the intact checkpoint;
    the previous checkpoint and the streamed results are untouched; once
    there is space again, resume ends with the uninterrupted run's fields."""
    reference = _uninterrupted(tmp_path, checkpoints=Schedule(steps=3))
    out = tmp_path / "full.nc"
    _disk_full_after(monkeypatch, ".checkpoint", 3)
    ledger.fault()
    with pytest.raises(OutputError) as info:
        setups.adhered_disk(**SMALL).execute(progress=False, out=out,
                                             checkpoints=Schedule(steps=3))
    text = str(info.value)
    assert "No space left on device" in text and "full.nc.checkpoint" in text
    assert __import__("re").search(r"\(step 6, t = [\d.]+ s\) is intact", text) and "spectralcell resume" in text
    assert info.value.errno == errno.ENOSPC
    monkeypatch.undo()
    state = read_checkpoint(checkpoint_path(out))[0]  # intact, checksum verified
    ledger.intact(state.step == 6, "the previous checkpoint")
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    with xr.open_dataset(out) as live:
        ledger.intact(live.sizes["time"] >= 6 and live.attrs["status"] == "running",
                      "the streamed time series")
    resumed = setups.resume(out, progress=False)
    for name in ("rho", "psi", "u_x", "u_y", "time", "dt"):
        ledger.intact(np.array_equal(reference[name].values, resumed[name].values),
                      f"{name} after resuming")


def test_failed_append_is_reported_and_resumed(ledger, tmp_path, monkeypatch):
    """The disk fills in the middle of an append to the result file (part
    of the new records written): OutputError, and resume from the last
    checkpoint gives the uninterrupted run, snapshots included."""
    schedules = dict(checkpoints=Schedule(steps=4), snapshots=Schedule(steps=2),
                     flush=Schedule(steps=2))
    reference = _uninterrupted(tmp_path, **schedules)
    out = tmp_path / "append.nc"
    original = ResultStream._append_to
    calls = {"n": 0}

    def failing(path, rows, snapshots):
        calls["n"] += 1
        if calls["n"] == 9:
            original(path, rows[:1], [])  # a part of the records, then the disk is full
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        original(path, rows, snapshots)

    monkeypatch.setattr(ResultStream, "_append_to", staticmethod(failing))
    ledger.fault()
    with pytest.raises(OutputError, match="No space left on device.*is intact"):
        setups.adhered_disk(**SMALL).execute(progress=False, out=out, **schedules)
    monkeypatch.undo()
    resumed = setups.resume(out, progress=False)
    for name in ("rho", "u_x", "time", "equilibrium_residual", "rho_snapshot", "snapshot_time"):
        ledger.intact(np.array_equal(reference[name].values, resumed[name].values),
                      f"{name} after resuming")


def test_failed_final_write_keeps_the_streamed_file(ledger, tmp_path, monkeypatch):
    """The disk fills when the finished run replaces its streamed file by the
    full dataset: OutputError, the streamed file stays; resume writes it."""
    reference = _uninterrupted(tmp_path, checkpoints=Schedule(steps=50))
    out = tmp_path / "final.nc"
    _disk_full_after(monkeypatch, "final.nc", 2)  # 1: created; 2: the final dataset
    ledger.fault()
    with pytest.raises(OutputError, match="final.nc failed .*No space left on device"):
        setups.adhered_disk(**SMALL).execute(progress=False, out=out,
                                             checkpoints=Schedule(steps=50))
    monkeypatch.undo()
    with xr.open_dataset(out) as live:
        ledger.intact(live.attrs["status"] == "running" and
                      live.sizes["time"] == reference.sizes["time"], "the streamed records")
    resumed = setups.resume(out, progress=False)
    ledger.intact(np.array_equal(reference.rho.values, resumed.rho.values), "final fields")
    with xr.open_dataset(out) as back:
        assert back.attrs["status"] == "completed"


def test_interrupt_saves_a_checkpoint_and_resumes(ledger, tmp_path, monkeypatch, capsys):
    """Ctrl-C in the middle of a run from the command line: exit 130 with
    the resume command; the checkpoint holds the state at the interrupt and
    the resumed run ends with the uninterrupted run's fields."""
    from spectralcell.streaming import StreamingOutput

    reference = _uninterrupted(tmp_path, checkpoints=Schedule(steps=50))
    original = StreamingOutput.after_step

    def interrupted(self, state, history):
        original(self, state, history)
        if history.steps == 7:
            raise KeyboardInterrupt

    monkeypatch.setattr(StreamingOutput, "after_step", interrupted)
    out = tmp_path / "stopped.nc"
    arguments = [f"--set={k}={v}" for k, v in SMALL.items() if k != "grid"]
    ledger.fault()
    code = cli.main(["run", "adhered-disk", "--grid", "64", *arguments, "--no-progress",
                     "--no-png", "--checkpoint-every-steps", "50", "--out", str(out)])
    assert code == 130 and f"spectralcell resume {out}" in capsys.readouterr().err
    monkeypatch.undo()
    ledger.intact(read_checkpoint(checkpoint_path(out))[0].step == 7, "the state at Ctrl-C")
    resumed = setups.resume(out, progress=False)
    for name in ("rho", "u_x", "time", "dt"):
        ledger.intact(np.array_equal(reference[name].values, resumed[name].values), name)


def test_a_new_run_does_not_replace_an_earlier_runs_checkpoint(ledger, tmp_path):
    """The result file of a killed run was deleted, its checkpoint is left:
    a new run with the same --out refuses to start (the checkpoint could
    still be resumed) unless told to overwrite."""
    out = tmp_path / "earlier.nc"
    setups.adhered_disk(**dict(SMALL, t_end=0.01)).execute(progress=False, out=out,
                                                           checkpoints=Schedule(steps=1))
    out.unlink()
    saved = checkpoint_path(out).read_bytes()
    ledger.fault()
    assert cli.main(["run", "adhered-disk", "--out", str(out), "--no-png"]) == 2
    with pytest.raises(FileExistsError, match="earlier.nc.checkpoint of an earlier run"):
        setups.adhered_disk(**SMALL).execute(progress=False, out=out)
    ledger.intact(checkpoint_path(out).read_bytes() == saved, "the earlier checkpoint")
    resumed = setups.resume(out, progress=False)  # rebuilt from the checkpoint's series
    assert resumed.sizes["time"] == int(resumed.steps)


# -- damaged files -----------------------------------------------------------------


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("damage") / "run.nc"
    setups.adhered_disk(**dict(SMALL, t_end=0.02)).execute(
        progress=False, out=out, checkpoints=Schedule(steps=2))
    return out


def test_altered_checkpoint_bytes_are_refused(ledger, finished_run, tmp_path):
    """Bytes of a checkpoint changed at 40 random places (seeded), one at a
    time: each copy is refused with a ValueError, or (a byte the format does
    not use) gives back exactly the original state."""
    original = checkpoint_path(finished_run).read_bytes()
    state = read_checkpoint(checkpoint_path(finished_run))[0]
    rng = np.random.default_rng(7)
    copy = tmp_path / "altered.checkpoint"
    refused = 0
    for position in rng.integers(0, len(original), 40):
        data = bytearray(original)
        data[position] ^= 0xFF
        copy.write_bytes(bytes(data))
        ledger.fault()
        try:
            back = read_checkpoint(copy)[0]
        except ValueError as error:
            assert "checkpoint" in str(error) or "damaged" in str(error)
            refused += 1
            continue
        ledger.intact(all(np.array_equal(getattr(back, n), getattr(state, n))
                          for n in ("rho", "psi", "displacement", "velocity")) and
                      (back.time, back.step) == (state.time, state.step),
                      f"an altered checkpoint (byte {position}) read as a different state")
    assert refused >= 20  # most bytes are data or metadata


def test_truncated_checkpoints_are_refused(ledger, finished_run, tmp_path):
    original = checkpoint_path(finished_run).read_bytes()
    copy = tmp_path / "short.checkpoint"
    for fraction in (0.0, 0.01, 0.2, 0.5, 0.9, 0.999):
        copy.write_bytes(original[:int(fraction * len(original))])
        ledger.fault()
        with pytest.raises(ValueError, match="cannot be read as a checkpoint|damaged"):
            read_checkpoint(copy)


def test_foreign_files_are_refused(ledger, finished_run, tmp_path):
    """A result file, a netCDF file of someone else, a pickle, a text file:
    refused as checkpoints with a clear message (a pickle is never loaded)."""
    import pickle

    foreign = tmp_path / "foreign.nc"
    xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(foreign)
    class Boom:
        def __reduce__(self):
            return (os.system, ("touch " + str(tmp_path / "PWNED"),))
    pickled = tmp_path / "pickled.checkpoint"
    pickled.write_bytes(pickle.dumps(Boom()))
    text = tmp_path / "text.checkpoint"
    text.write_text("spectralcell_checkpoint = 2\n")
    for path, match in ((finished_run, "not a spectralcell checkpoint"),
                        (foreign, "not a spectralcell checkpoint"),
                        (pickled, "cannot be read as a checkpoint"),
                        (text, "cannot be read as a checkpoint")):
        ledger.fault()
        with pytest.raises(ValueError, match=match):
            read_checkpoint(path)
    assert not (tmp_path / "PWNED").exists()


def test_checkpoint_of_a_newer_format_is_refused(ledger, finished_run, tmp_path):
    copy = tmp_path / "future.checkpoint"
    copy.write_bytes(checkpoint_path(finished_run).read_bytes())
    with netCDF4.Dataset(copy, "a") as nc:
        nc.spectralcell_checkpoint = 99
    ledger.fault()
    with pytest.raises(ValueError, match="format 99; this spectralcell reads formats 1 and 2"):
        read_checkpoint(copy)


# -- SIGKILL -------------------------------------------------------------------------

KILL_ARGUMENTS = ["run", "adhered-disk", "--grid", "64", "--no-png", "--no-progress",
                  "--set", "domain_size=34", "--set", "cell_radius=8",
                  "--set", "interface_width=1.2", "--set", "scheme=semi-implicit",
                  "--set", "stop_at_equilibrium=0", "--set", "dt=0.005", "--set", "t_end=4",
                  "--checkpoint-every-steps", "5", "--snapshot-every-steps", "20"]


def _command(*arguments):
    return [sys.executable, "-m", "spectralcell.cli", *arguments]


def _records(path):
    try:
        return read_checkpoint(checkpoint_path(path))[0].step
    except (OSError, ValueError):
        return -1


@pytest.mark.slow  # ~20-35 s: the default run stays under 10 minutes
def test_repeated_kills_at_random_moments(ledger, tmp_path):
    """A run killed with SIGKILL three times at random moments (seeded),
    resumed each time, and once with its result file damaged as a kill in
    the middle of an append can leave it: the final fields, the time series
    and the snapshots equal those of a run that was never stopped."""
    env = dict(os.environ, SPECTRALCELL_FFTW_WISDOM=str(tmp_path / "wisdom"))
    reference = tmp_path / "reference.nc"
    subprocess.run(_command(*KILL_ARGUMENTS, "--out", str(reference)), env=env, check=True,
                   capture_output=True)
    out = tmp_path / "killed.nc"
    rng = np.random.default_rng(2026)
    command = _command(*KILL_ARGUMENTS, "--out", str(out))
    for kill in range(3):
        process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL)
        reached = _records(out)
        deadline = time.monotonic() + 120
        while _records(out) <= reached and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(rng.uniform(0.0, 0.3))
        assert process.poll() is None, "the run finished before it could be killed"
        os.kill(process.pid, signal.SIGKILL)
        process.wait()
        ledger.fault()
        if kill == 1:  # the damage a kill during an append can do
            with open(out, "r+b") as handle:
                handle.seek(512)
                handle.write(b"\0" * 4096)
            ledger.fault()
        command = _command("resume", str(out), "--no-png", "--no-progress")
    result = subprocess.run(command, env=env, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    with xr.open_dataset(reference) as a, xr.open_dataset(out) as b:
        for name in ("rho", "psi", "u_x", "u_y", "time", "dt", "equilibrium_residual",
                     "snapshot_time", "rho_snapshot", "u_x_snapshot"):
            ledger.intact(np.array_equal(a[name].values, b[name].values), name)
    assert not mirror_path(out).exists()
