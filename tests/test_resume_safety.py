"""Resume is safe and exact (issue 20, item 1): a finished run is left as it
is, ``t_end`` is checked, a checkpoint that is not the result's is refused,
an interrupted run resumes to the uninterrupted one (snapshots included)
and its ``wall_time`` sums the parts."""

import hashlib
import logging
import os
import time

import numpy as np
import pytest
import xarray as xr

import spectralcell as sc
from spectralcell.streaming import Schedule, checkpoint_path, read_checkpoint

#: a run that stops at equilibrium (after about 30 steps)
EQUILIBRIUM = dict(grid=64, domain_size=34.0, cell_radius=8.0, interface_width=1.2,
                   fft_backend="scipy")
#: a run that ends at its t_end
TIMED = dict(EQUILIBRIUM, scheme="semi-implicit", stop_at_equilibrium=0, dt=0.005)


def _sha(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def _digests(out):
    return {path: _sha(path) for path in (out, checkpoint_path(out)) if path.exists()}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A run that stopped at equilibrium, streamed to a file (kept pristine)."""
    out = tmp_path_factory.mktemp("finished") / "p.nc"
    sc.setups.adhered_disk(**EQUILIBRIUM).execute(progress=False, out=out)
    return out


def _copy(finished, tmp_path, name="p.nc"):
    out = tmp_path / name
    for source, target in ((finished, out), (checkpoint_path(finished), checkpoint_path(out))):
        target.write_bytes(source.read_bytes())
    return out


@pytest.mark.faults
def test_resume_of_a_finished_run_leaves_it_byte_identical(ledger, finished, tmp_path, caplog):
    """`spectralcell run adhered-disk --out p.nc; spectralcell resume p.nc`
    took one more step and rewrote p.nc; now it says the run is complete,
    returns the stored dataset and writes nothing."""
    out = _copy(finished, tmp_path)
    before = _digests(out)
    ledger.fault()
    with caplog.at_level(logging.WARNING, logger="spectralcell"):
        ds = sc.setups.resume(out, progress=False)
    assert "is complete" in caplog.text and "--t-end" in caplog.text
    ledger.intact(_digests(out) == before, "a finished result resumed without t_end")
    with xr.open_dataset(out) as stored:
        assert int(ds.steps) == int(stored.steps)
        np.testing.assert_array_equal(ds.u_x.values, stored.u_x.values)
    assert sc.setups.base.finished_message(out).startswith(f"{out} is complete")
    from spectralcell.cli import main

    main(["resume", str(out), "--no-png", "--no-progress"])
    ledger.intact(_digests(out) == before, "a finished result after `spectralcell resume`")


@pytest.mark.faults
@pytest.mark.parametrize("t_end", [0.01, "end"])
def test_t_end_at_or_before_the_end_is_refused(ledger, finished, tmp_path, t_end):
    """`resume --t-end 0.01` on a run that ended later did nothing and said
    nothing; now it is refused with the run's end and the allowed range."""
    out = _copy(finished, tmp_path)
    end = read_checkpoint(checkpoint_path(out))[0].time
    t_end = end if t_end == "end" else t_end
    before = _digests(out)
    ledger.bad_input()
    with pytest.raises(ValueError, match=rf"t_end = {t_end:g} s .*\(t = {end:.6g} s\): give "
                                         rf"t_end > {end:.6g} s"):
        sc.setups.resume(out, t_end=t_end, progress=False)
    ledger.intact(_digests(out) == before, "a finished result after a refused t_end")


def test_a_run_stopped_at_equilibrium_is_extended_in_time(finished, tmp_path):
    """t_end beyond the end of a run that stopped at equilibrium continues
    it in time to t_end (the equilibrium test would stop it at once): the
    old records stay, the new ones follow, the run is complete again."""
    out = _copy(finished, tmp_path)
    with xr.open_dataset(out) as short:
        short = short.load()
    end = float(short.time[-1])
    longer = sc.setups.resume(out, t_end=end + 0.05, progress=False)
    n = short.sizes["time"]
    assert float(longer.time[-1]) == pytest.approx(end + 0.05)
    np.testing.assert_array_equal(longer.time.values[:n], short.time.values)
    assert np.all(np.diff(longer.time.values) > 0) and longer.sizes["time"] > n
    assert longer.attrs["status"] == "completed"
    assert longer.attrs["run_id"] == short.attrs["run_id"]
    # extended once, it is finished again: a plain resume leaves it as it is
    before = _digests(out)
    sc.setups.resume(out, progress=False)
    assert _digests(out) == before


def test_a_staged_run_is_extended_in_its_last_stage(tmp_path):
    """A staged run's t_end is its stages'; a later t_end lengthens the last stage."""
    out = tmp_path / "staged.nc"
    short = sc.setups.adhesion_failure(
        grid=64, domain_size=28.0, hexagon_edge=8.0, nucleus_radius=3.0, interface_width=1.0,
        contraction_duration=0.02, relaxation_duration=0.02).execute(progress=False, out=out)
    longer = sc.setups.resume(out, t_end=0.07, progress=False)
    n = short.sizes["time"]
    assert float(longer.time[-1]) == pytest.approx(0.07) and longer.sizes["time"] > n
    np.testing.assert_array_equal(longer.stage.values[:n], short.stage.values)
    assert set(longer.stage.values[n:]) == {float(short.stage.values[-1])}


def _foreign_checkpoints():
    """Checkpoints of other runs: another set-up, other parameters, the same
    parameters but another run."""
    yield "set-up", sc.setups.adhesion_pattern(
        grid=96, domain_width=40.0, cell_width=24.0, cell_height=9.0, nucleus_radius=2.4,
        interface_width=1.0, t_end=0.01, dt=0.005)
    yield "parameters", sc.setups.adhered_disk(**dict(TIMED, t_end=0.03))
    yield "run_id", sc.setups.adhered_disk(**dict(TIMED, t_end=0.02))


@pytest.mark.faults
def test_a_checkpoint_of_another_run_is_refused(ledger, tmp_path):
    """An adhesion-pattern checkpoint beside an adhered-disk a.nc replaced
    the result (exit 0); now a checkpoint of another set-up, other
    parameters or another run is refused and nothing is written."""
    out = tmp_path / "a.nc"
    sc.setups.adhered_disk(**dict(TIMED, t_end=0.02)).execute(progress=False, out=out)
    result = _sha(out)
    for what, other in _foreign_checkpoints():
        other_out = tmp_path / f"other-{what}.nc"
        other.execute(progress=False, out=other_out)
        os.replace(checkpoint_path(other_out), checkpoint_path(out))
        foreign = _sha(checkpoint_path(out))
        ledger.fault()
        with pytest.raises(ValueError, match=f"does not belong to .*differ in {what}"):
            sc.setups.resume(out, t_end=1.0, progress=False)
        ledger.intact(_sha(out) == result and _sha(checkpoint_path(out)) == foreign,
                      f"a result beside a checkpoint of another {what}")
        assert sc.setups.base.finished_message(out) is None  # resume would refuse
        from spectralcell.cli import main

        assert main(["resume", str(out), "--no-png", "--no-progress"]) == 2
        ledger.intact(_sha(out) == result, f"a result after `resume` with another {what}")


@pytest.mark.faults
def test_an_unreadable_result_file_is_not_replaced(ledger, tmp_path):
    """A result file that cannot be read (and has no mirror) is left as it
    is; moved away, the run resumes from the checkpoint alone."""
    out = tmp_path / "r.nc"
    sc.setups.adhered_disk(**dict(TIMED, t_end=0.02)).execute(
        progress=False, out=out, checkpoints=Schedule(steps=2))
    out.write_bytes(b"damaged by something else than a kill")
    ledger.fault()
    with pytest.raises(ValueError, match="cannot be read .* left as it is"):
        sc.setups.resume(out, t_end=0.03, progress=False)
    ledger.intact(out.read_bytes() == b"damaged by something else than a kill",
                  "an unreadable result file")
    out.unlink()
    ds = sc.setups.resume(out, t_end=0.03, progress=False)
    assert float(ds.time[-1]) == pytest.approx(0.03)


def _interrupting(run, calls, pause):
    """Make the run's stepper raise KeyboardInterrupt (Ctrl-C) at its
    ``calls``-th step, after ``pause`` seconds."""
    step, seen = run.stepper.step, {"n": 0}

    def interrupted_step(*args, **kwargs):
        seen["n"] += 1
        if seen["n"] == calls:
            time.sleep(pause)
            raise KeyboardInterrupt
        return step(*args, **kwargs)

    run.stepper.step = interrupted_step
    return run


SCHEDULES = dict(snapshots=Schedule(steps=4), checkpoints=Schedule(steps=3),
                 flush=Schedule(steps=2))


def test_interrupted_and_resumed_run_equals_the_uninterrupted_one(tmp_path):
    """Ctrl-C at step 7, then resume: every variable, the snapshots
    included (an extra snapshot at the interrupt time stayed), equals the
    uninterrupted run's, and ``wall_time`` counts the interrupted part."""
    parameters = dict(TIMED, t_end=0.06)
    reference = sc.setups.adhered_disk(**parameters).execute(
        progress=False, out=tmp_path / "reference.nc", **SCHEDULES)
    out = tmp_path / "interrupted.nc"
    # a pause longer than the whole uninterrupted run (whatever the machine's load)
    pause = 0.5 + 1.5 * float(reference.wall_time)
    run = _interrupting(sc.setups.adhered_disk(**parameters), calls=7, pause=pause)
    with pytest.raises(KeyboardInterrupt):
        run.execute(progress=False, out=out, **SCHEDULES)
    with xr.open_dataset(out) as partial:  # the file shows where the run stopped
        assert partial.attrs["status"] == "running"
        assert partial.snapshot_time.values[-1] == pytest.approx(partial.time.values[-1])
    part = read_checkpoint(checkpoint_path(out))[2].get("wall_time", 0.0)
    resumed = sc.setups.resume(out, progress=False)
    with xr.open_dataset(out) as stored:
        stored = stored.load()
    for ds in (resumed, stored):
        assert set(ds.variables) == set(reference.variables)
        for name in reference.variables:
            if name != "wall_time":
                assert np.array_equal(reference[name].values, ds[name].values,
                                      equal_nan=True), name
    assert part >= pause  # the checkpoint keeps the wall time of the interrupted part
    assert float(resumed.wall_time) >= pause > float(reference.wall_time)


@pytest.mark.faults
def test_from_dataset_of_a_foreign_dataset_is_a_clear_error(ledger):
    ledger.bad_input(2)
    with pytest.raises(ValueError, match="no 'setup' or 'parameters' attribute: not a "
                                         "spectralcell result"):
        sc.setups.from_dataset(xr.Dataset())
    with pytest.raises(ValueError, match="not a spectralcell result"):
        sc.setups.from_dataset(xr.Dataset(attrs={"setup": "adhered-disk",
                                                 "parameters": "[1, 2]"}))
