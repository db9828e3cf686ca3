"""Streaming output, checkpoints and exact restart (issue: dynamics and long runs).

The kill test runs the command line in subprocesses: a reference run, a run
killed with SIGKILL at a random moment, and its resumption. All share one
FFTW wisdom file, so they use the same transforms.
"""

import os
import signal
import subprocess
import sys
import time

import netCDF4
import numpy as np
import pytest
import xarray as xr

import spectralcell as sc
from spectralcell.streaming import (ResultStream, Schedule, checkpoint_path, mirror_path,
                                    read_checkpoint)

SMALL = dict(grid=64, domain_size=34.0, cell_radius=8.0, interface_width=1.2,
             scheme="semi-implicit", stop_at_equilibrium=0, dt=0.005)


def test_streamed_run_equals_in_memory_run(tmp_path):
    """A run streamed to a file gives the dataset of a run kept in memory,
    plus snapshots on its schedule; the file holds the final dataset."""
    in_memory = sc.setups.adhered_disk(**SMALL, t_end=0.05).execute(progress=False)
    out = tmp_path / "run.nc"
    streamed = sc.setups.adhered_disk(**SMALL, t_end=0.05).execute(
        progress=False, out=out, snapshots=Schedule(steps=3), checkpoints=Schedule(steps=4))
    for name in ("rho", "u_x", "time", "dt", "edge_radius", "equilibrium_residual"):
        assert np.array_equal(in_memory[name].values, streamed[name].values), name
    with xr.open_dataset(out) as back:
        assert back.attrs["status"] == "completed"
        steps = int(back.steps)
        times = back.snapshot_time.values
        # the initial state, every third step, and the final state
        assert times[0] == 0.0 and times[-1] == pytest.approx(0.05)
        assert len(times) == 2 + (steps - 1) // 3
        np.testing.assert_array_equal(back.rho_snapshot.values[-1], back.rho.values)
        assert back.rho_snapshot.attrs["units"] == "1"
    assert checkpoint_path(out).exists()


def test_result_file_is_readable_while_the_run_goes(tmp_path):
    """Between appends the result file is complete: xarray opens it from a
    callback in the middle of the run, with the records flushed so far."""
    out = tmp_path / "live.nc"
    run = sc.setups.adhered_disk(**SMALL, t_end=0.05)
    seen = []
    original = sc.streaming.StreamingOutput.flush

    def flush_and_look(self):
        original(self)
        with xr.open_dataset(out) as live:
            seen.append((live.sizes["time"], live.attrs["status"]))

    sc.streaming.StreamingOutput.flush = flush_and_look
    try:
        run.execute(progress=False, out=out, flush=Schedule(steps=5))
    finally:
        sc.streaming.StreamingOutput.flush = original
    counts = [n for n, _ in seen]
    assert counts[:3] == [5, 10, 15] and all(s == "running" for _, s in seen)


def test_one_schema_for_history_stream_and_dataset(tmp_path):
    """The run's time series are one table: the History records its rows,
    the stream writes them (nothing is read back and renamed) and the
    dataset carries them with the schema's units and long names."""
    run = sc.setups.adhesion_failure(grid=64, domain_size=28.0, hexagon_edge=8.0,
                                     nucleus_radius=3.0, interface_width=1.0,
                                     contraction_duration=0.05, relaxation_duration=0.05)
    schema = run.schema()
    assert list(schema.entries)[:2] == ["time", "dt"] and "stage" in schema.entries
    ds = run.execute(progress=False, out=tmp_path / "run.nc")
    assert set(run.history.records) == set(schema.entries)
    for name, (unit, long_name) in schema.units().items():
        assert ds[name].attrs["units"] == unit and ds[name].attrs["long_name"] == long_name
        np.testing.assert_array_equal(ds[name].values, run.history.records[name])
    with xr.open_dataset(tmp_path / "run.nc") as back:
        np.testing.assert_array_equal(back["stage"].values, ds["stage"].values)


@pytest.mark.faults
def test_existing_result_is_not_replaced(ledger, tmp_path):
    out = tmp_path / "keep.nc"
    out.write_bytes(b"precious")
    ledger.fault()
    with pytest.raises(FileExistsError):
        sc.setups.adhered_disk(**SMALL, t_end=0.01).execute(progress=False, out=out)
    ledger.intact(out.read_bytes() == b"precious", "an existing result file")


def test_truncate_drops_records_after_the_checkpoint(tmp_path):
    """A result file as it is mid-run, cut back to a checkpoint's counts; a
    damaged one rebuilt from the checkpoint's copy of the series."""
    stream = tmp_path / "stream.nc"
    run = sc.setups.adhered_disk(**SMALL, t_end=0.03)
    template = sc.runner.stream_template(run)
    ResultStream.create(stream, **template)
    rows = [{name: float(i) for name in template["series"]} | {"time": 0.1 * i}
            for i in range(7)]
    snaps = [(0.1 * i, {"rho": np.full((64, 64), i)}) for i in range(3)]
    ResultStream(stream).append(rows, snaps)
    assert ResultStream(stream).counts() == (7, 3)
    ResultStream(stream).truncate(4, 2)
    assert ResultStream(stream).counts() == (4, 2)
    series = ResultStream(stream).series()
    np.testing.assert_allclose(series["time"], [0.0, 0.1, 0.2, 0.3])
    with netCDF4.Dataset(stream) as nc:
        assert nc.variables["rho_snapshot"][1].max() == 1.0
    # a file damaged while appending is restored from its mirror, snapshots included
    stream.write_bytes(b"not netCDF")
    ResultStream(stream).truncate(3, 1)
    np.testing.assert_allclose(ResultStream(stream).series()["time"], [0.0, 0.1, 0.2])
    assert ResultStream(stream).counts() == (3, 1)
    # with the mirror damaged too, it is rebuilt from the checkpoint's copy of the series
    stream.write_bytes(b"not netCDF")
    mirror_path(stream).write_bytes(b"not netCDF either")
    ResultStream(stream).truncate(3, 0, fallback_series={k: v for k, v in series.items()},
                                  template=template)
    np.testing.assert_allclose(ResultStream(stream).series()["time"], [0.0, 0.1, 0.2])
    assert ResultStream(mirror_path(stream)).counts() == (3, 0)  # the mirror made again


def test_checkpoint_restores_the_state_bit_for_bit(tmp_path):
    out = tmp_path / "state.nc"
    run = sc.setups.adhered_disk(**SMALL, t_end=0.02)
    run.execute(progress=False, out=out, checkpoints=Schedule(steps=1))
    state, counters, settings, counts, series = read_checkpoint(checkpoint_path(out))
    final = run.final_state
    for name in ("rho", "psi", "displacement", "velocity", "phase_hats", "displacement_hat"):
        assert np.array_equal(getattr(state, name), getattr(final, name)), name
    assert (state.time, state.step, state.dt) == (final.time, final.step, final.dt)
    assert counters["steps"] == run.history.steps and settings["setup"] == "adhered-disk"
    assert counts[0] == len(series["time"]) == run.history.steps


def _command(*arguments):
    return [sys.executable, "-m", "spectralcell.cli", *arguments]


RUN_ARGUMENTS = ["run", "adhered-disk", "--grid", "64", "--no-png", "--no-progress",
                 "--set", "domain_size=34", "--set", "cell_radius=8",
                 "--set", "interface_width=1.2", "--set", "scheme=semi-implicit",
                 "--set", "stop_at_equilibrium=0", "--set", "dt=0.005", "--set", "t_end=3",
                 "--checkpoint-every-steps", "7", "--snapshot-every-steps", "50"]


FAILURE_ARGUMENTS = ["run", "adhesion-failure", "--grid", "64", "--no-png", "--no-progress",
                     "--set", "domain_size=28", "--set", "hexagon_edge=8",
                     "--set", "nucleus_radius=3", "--set", "interface_width=1",
                     "--set", "dt=0.002", "--set", "equilibrium_tolerance=3e-4",
                     "--checkpoint-every-steps", "9", "--snapshot-every-steps", "40"]

#: set-up 4 in axial symmetry with the rotated stencil (its corner system and
#: cached reference inverse must resume bit for bit too)
PLATES_ROTATED_ARGUMENTS = ["run", "plate-compression", "--grid", "64", "--no-png",
                            "--no-progress", "--set", "domain_size=24", "--set", "cell_radius=6",
                            "--set", "interface_width=0.8", "--set", "plate_clearance=0.5",
                            "--set", "discretisation=rotated", "--set", "max_compression=0.06",
                            "--checkpoint-every-steps", "7", "--snapshot-every-steps", "40"]


def _stage_of(checkpoint):
    try:
        return read_checkpoint(checkpoint)[2].get("stage", 0)
    except (OSError, ValueError, KeyError, RuntimeError):
        return -1


@pytest.mark.parametrize("arguments,stage", [
    pytest.param(RUN_ARGUMENTS, 0, id="adhered-disk"),
    pytest.param(PLATES_ROTATED_ARGUMENTS, 1, id="plates-axisymmetric-rotated"),
    # ~19 s: with -m slow (the default run keeps set-up 6 resumed mid-motion
    # in test_viscoelastic_compression and the goldens' resumed case)
    pytest.param(FAILURE_ARGUMENTS, 1, id="adhesion-failure-after-removal",
                 marks=pytest.mark.slow)])
@pytest.mark.faults
def test_killed_and_resumed_run_equals_uninterrupted_run(ledger, tmp_path, arguments, stage):
    """SIGKILL at a random moment (for the adhesion failure: after the spot
    was removed), then `spectralcell resume`: the final fields equal those
    of an uninterrupted run to the last bit, and the time series has no
    gaps and no duplicates."""
    env = dict(os.environ, SPECTRALCELL_FFTW_WISDOM=str(tmp_path / "wisdom"))
    reference = tmp_path / "reference.nc"
    subprocess.run(_command(*arguments, "--out", str(reference)), env=env, check=True,
                   capture_output=True)
    killed = tmp_path / "killed.nc"
    process = subprocess.Popen(_command(*arguments, "--out", str(killed)), env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while _stage_of(checkpoint_path(killed)) < stage and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(np.random.default_rng(11).uniform(0.02, 0.25))
    assert process.poll() is None, "the run finished before it could be killed"
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    ledger.fault()
    with xr.open_dataset(killed) as partial:  # readable after the kill
        assert partial.attrs["status"] == "running"
    result = subprocess.run(_command("resume", str(killed), "--no-png", "--no-progress"),
                            env=env, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    with xr.open_dataset(reference) as a, xr.open_dataset(killed) as b:
        fields = [name for name in ("rho", "psi", "u_x", "u_y", "u_r", "u_z", "stress_trace")
                  if name in a]
        assert len(fields) == 5, fields
        for name in fields:
            ledger.intact(np.array_equal(a[name].values, b[name].values), name)
        times = b.time.values
        assert np.array_equal(a.time.values, times)
        assert np.all(np.diff(times) > 0)  # no duplicates, in order
        series = [name for name, var in a.data_vars.items() if var.dims == ("time",)]
        assert "dt" in series and "equilibrium_residual" in series
        for name in series:
            assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name
        assert np.array_equal(a.snapshot_time.values, b.snapshot_time.values)
        assert np.array_equal(a.rho_snapshot.values, b.rho_snapshot.values)
        assert int(a.steps) == int(b.steps)
        for name in ("relaxation_time", "removal_time"):
            if name in a:
                assert float(a[name]) == float(b[name])


def test_resume_extends_a_finished_run(tmp_path):
    """A finished run keeps its final checkpoint; resume with a later t_end
    continues from it: the old records stay, the new ones follow without a
    duplicate, and the step counter goes on."""
    out = tmp_path / "extend.nc"
    short = sc.setups.adhered_disk(**SMALL, t_end=0.02).execute(
        progress=False, out=out, checkpoints=Schedule(steps=50))
    longer = sc.setups.resume(out, t_end=0.04)
    assert float(longer.time[-1]) == pytest.approx(0.04)
    n = short.sizes["time"]
    assert np.array_equal(longer.time.values[:n], short.time.values)
    assert np.all(np.diff(longer.time.values) > 0)
    assert int(longer.steps) == longer.sizes["time"] > int(short.steps)
    with xr.open_dataset(out) as back:
        assert float(back.time[-1]) == pytest.approx(0.04)
        assert back.snapshot_time.values[0] == 0.0


def test_resume_without_checkpoint_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="checkpoint"):
        sc.setups.resume(tmp_path / "nothing.nc")


def test_cli_resume_without_checkpoint_exits_2(tmp_path, capsys):
    from spectralcell.cli import main

    assert main(["resume", str(tmp_path / "missing.nc")]) == 2
    assert "no checkpoint" in capsys.readouterr().err
    assert main(["run", "adhered-disk", "--checkpoint-every-steps", "0",
                 "--out", str(tmp_path / "x.nc")]) == 2
    assert "steps" in capsys.readouterr().err


@pytest.mark.faults
def test_damaged_or_foreign_checkpoint_is_refused(ledger, tmp_path):
    """A checkpoint whose contents were altered, or a file that is not one,
    is refused with a clear message instead of being resumed from."""
    out = tmp_path / "run.nc"
    sc.setups.adhered_disk(**SMALL, t_end=0.01).execute(progress=False, out=out,
                                                        checkpoints=Schedule(steps=1))
    checkpoint = checkpoint_path(out)
    read_checkpoint(checkpoint)  # intact
    with netCDF4.Dataset(checkpoint, "a") as nc:
        nc.variables["rho"][3, 4] = 0.25
    ledger.fault(3)  # altered, foreign, truncated
    with pytest.raises(ValueError, match="damaged"):
        read_checkpoint(checkpoint)
    with pytest.raises(ValueError, match="not a spectralcell checkpoint"):
        read_checkpoint(out)            # a result file, not a checkpoint
    from spectralcell.cli import main

    assert main(["resume", str(out), "--no-png"]) == 2  # a clear message, no traceback
    truncated = tmp_path / "short.checkpoint"
    truncated.write_bytes(checkpoint.read_bytes()[:2000])
    with pytest.raises(ValueError, match="cannot be read as a checkpoint"):
        read_checkpoint(truncated)


def test_each_stage_is_integrated_under_its_label(monkeypatch):
    """integrate() gets the stage's name and number for its progress bar."""
    from spectralcell import integration

    labels, original = [], integration.integrate

    def recording(*args, label=None, **kwargs):
        labels.append(label)
        return original(*args, label=label, **kwargs)

    monkeypatch.setattr(integration, "integrate", recording)
    run = sc.setups.adhesion_failure(grid=64, domain_size=28.0, hexagon_edge=8.0,
                                     nucleus_radius=3.0, interface_width=1.0,
                                     contraction_duration=0.02, relaxation_duration=0.02)
    run.execute(progress=False)
    names = [stage.name for stage in run.stages]
    assert labels == [f"adhesion-failure: {name} ({i + 1}/{len(names)})"
                      for i, name in enumerate(names)]
    sc.setups.adhered_disk(**SMALL, t_end=0.01).execute(progress=False)
    assert labels[-1] == "adhered-disk"
