"""Parameter sweeps: planning and validation, the combined dataset against
the same runs done one by one, skipping what is done, a LocalCluster, an
external `dask scheduler` with `dask worker` processes, and workers killed
mid-sweep."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import xarray as xr

import spectralcell as sc
from spectralcell import cli
from spectralcell import sweeps as sweeping

SMALL = dict(grid=64, domain_size=24.0, cell_radius=6.0, interface_width=0.8)
SWEPT = {"stiffness_ratio": [1.0, 10.0], "nucleus_radius_ratio": [0.4, 0.6]}
#: fixed-step runs that last a few seconds each, for killing workers mid-run
LONG = dict(SMALL, stop_at_equilibrium=0, adaptive=0, dt=0.01, scheme="semi-implicit",
            t_end=30.0)


def assert_same_values(combined, separate: dict):
    """Every variable of every separate run equals the combined dataset at
    its point (ragged dimensions compared on their own length)."""
    for values, ds in separate.items():
        point = combined.sel(dict(values))
        for name, variable in ds.data_vars.items():
            if variable.dtype.kind not in "fiu" or name == "wall_time":
                continue
            got = point[name]
            for dim in variable.dims:
                if f"{dim}_index" in got.dims:
                    got = got.isel({f"{dim}_index": slice(0, ds.sizes[dim])})
            np.testing.assert_array_equal(got.values, variable.values, err_msg=name)
        if "time" in ds.dims:
            np.testing.assert_array_equal(point["time"].values[:ds.sizes["time"]],
                                          ds["time"].values)
            assert np.isnan(point["time"].values[ds.sizes["time"]:]).all()


@pytest.fixture(scope="module")
def separate():
    """The four points run one by one, in memory, without the sweep."""
    results = {}
    for ratio in SWEPT["stiffness_ratio"]:
        for nucleus in SWEPT["nucleus_radius_ratio"]:
            run = sc.setups.adhered_disk(**SMALL, stiffness_ratio=ratio,
                                         nucleus_radius_ratio=nucleus)
            results[(("stiffness_ratio", ratio), ("nucleus_radius_ratio", nucleus))] = \
                run.execute(progress=False)
    return results


@pytest.fixture(scope="module")
def sequential(tmp_path_factory):
    out = tmp_path_factory.mktemp("sequential")
    return out, sc.sweep("adhered-disk", SWEPT, fixed=SMALL, out=out, client="sequential")


# -- planning ------------------------------------------------------------------------
def test_plan_lists_the_product_with_files_named_after_values(tmp_path):
    name, swept, points = sweeping.plan(sc.setups.adhered_disk, SWEPT, SMALL, tmp_path)
    assert name == "adhered-disk" and swept == SWEPT
    assert [p.values for p in points] == [
        {"stiffness_ratio": r, "nucleus_radius_ratio": n}
        for r in SWEPT["stiffness_ratio"] for n in SWEPT["nucleus_radius_ratio"]]
    assert points[1].path == tmp_path / "stiffness_ratio=1_nucleus_radius_ratio=0.6.nc"
    assert points[3].parameters["stiffness_ratio"] == 10.0
    assert points[3].parameters["grid"] == 64
    assert len({p.path for p in points}) == 4


@pytest.mark.parametrize("parameters, fixed, message", [
    ({}, {}, "at least one parameter"),
    ({"stifness_ratio": [1]}, {}, "valid: "),
    ({"stiffness_ratio": [1, -1]}, {}, "stiffness_ratio = -1"),
    ({"stiffness_ratio": []}, {}, "empty"),
    ({"stiffness_ratio": [1, 1.0]}, {}, "repeat"),
    ({"stiffness_ratio": 2}, {}, "list of values"),
    ({"stiffness_ratio": [1, 2]}, {"stiffness_ratio": 3}, "both swept and fixed"),
])
def test_bad_sweeps_are_refused_naming_the_parameter(tmp_path, parameters, fixed, message):
    with pytest.raises(ValueError, match=message):
        sc.sweep("adhered-disk", parameters, fixed=fixed, out=tmp_path, client="sequential")
    assert not any(tmp_path.iterdir())  # nothing ran, nothing written


def test_a_point_the_set_up_refuses_stops_the_sweep_before_anything_runs(tmp_path):
    with pytest.raises(ValueError, match=r"sweep point interface_width = 0.3: .*two grid"):
        sc.sweep("adhered-disk", {"interface_width": [0.8, 0.3]},
                 fixed={k: v for k, v in SMALL.items() if k != "interface_width"},
                 out=tmp_path, client="sequential")
    assert not any(tmp_path.iterdir())
    with pytest.raises(ValueError, match="unknown set-up 'disk'; valid: .*adhered-disk"):
        sc.sweep("disk", SWEPT, out=tmp_path)
    with pytest.raises(TypeError, match="client = 3"):
        sc.sweep("adhered-disk", {"stiffness_ratio": [1.0]}, fixed=SMALL, out=tmp_path,
                 client=3)


# -- the combined dataset -----------------------------------------------------------
def test_sequential_sweep_equals_the_runs_done_one_by_one(sequential, separate):
    out, ds = sequential
    assert ds.stiffness_ratio.dims == ("stiffness_ratio",)
    assert list(ds.stiffness_ratio.values) == SWEPT["stiffness_ratio"]
    assert list(ds.nucleus_radius_ratio.values) == SWEPT["nucleus_radius_ratio"]
    assert ds.edge_displacement_error.dims == ("stiffness_ratio", "nucleus_radius_ratio")
    assert ds.rho.dims == ("stiffness_ratio", "nucleus_radius_ratio", "y", "x")
    # adaptive runs end at different times: `time` is ragged, a coordinate per point
    assert ds.time.dims == ("stiffness_ratio", "nucleus_radius_ratio", "time_index")
    assert ds.stiffness_ratio.attrs["units"] == "1"
    one = next(iter(separate.values()))
    for name in ("rho", "u_x", "stress_trace", "equilibrium_cell_radius", "time", "radius"):
        assert ds[name].attrs == one[name].attrs  # units and long names kept
    assert (ds.point_status == "done").all()
    assert_same_values(ds, separate)
    # the stiffer nucleus holds the cell edge back less: a physical check of the labels
    edge = ds.equilibrium_cell_radius
    assert not np.allclose(edge.sel(stiffness_ratio=1.0), edge.sel(stiffness_ratio=10.0))
    description = json.loads(ds.attrs["sweep"])
    assert description["swept"] == SWEPT and description["fixed"]["grid"] == 64
    point = sweeping.point_parameters(ds, stiffness_ratio=10.0, nucleus_radius_ratio=0.6)
    assert sc.setups.adhered_disk(**point).parameters == \
        json.loads(xr.open_dataset(out / ds.point_file.sel(
            stiffness_ratio=10.0, nucleus_radius_ratio=0.6).item()).attrs["parameters"])["setup"]
    # the file on disk is the same dataset
    with xr.open_dataset(out / sweeping.COMBINED_NAME) as stored:
        xr.testing.assert_identical(stored.load(), ds)


def test_rerun_skips_the_points_done_and_never_replaces_other_results(sequential, tmp_path):
    out, ds = sequential
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("*=*.nc")}
    again = sc.sweep("adhered-disk", SWEPT, fixed=SMALL, out=out, client="sequential")
    assert {p: p.stat().st_mtime_ns for p in out.glob("*=*.nc")} == stamps
    xr.testing.assert_identical(again, ds)
    # the same directory with another fixed parameter: refused, files untouched
    with pytest.raises(FileExistsError, match="hold.*another run"):
        sc.sweep("adhered-disk", SWEPT, fixed={**SMALL, "active_stress": 2.0}, out=out,
                 client="sequential")
    assert {p: p.stat().st_mtime_ns for p in out.glob("*=*.nc")} == stamps


def test_a_point_that_fails_is_recorded_and_the_others_finish(tmp_path, monkeypatch):
    real = sc.setups.base.Run.execute

    def execute(self, *args, **kwargs):
        if self.parameters["stiffness_ratio"] == 10.0:
            raise RuntimeError("injected failure")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(sc.setups.base.Run, "execute", execute)
    ds = sc.sweep("adhered-disk", {"stiffness_ratio": [1.0, 10.0]}, fixed=SMALL,
                  out=tmp_path, client="sequential")
    assert ds.point_status.values.tolist() == ["done", "failed"]
    assert "injected failure" in ds.point_error.sel(stiffness_ratio=10.0).item()
    assert np.isnan(ds.edge_displacement_error.sel(stiffness_ratio=10.0))
    assert np.isfinite(ds.edge_displacement_error.sel(stiffness_ratio=1.0))
    assert json.loads((tmp_path / "sweep.json").read_text())["points"][1]["status"] == "failed"
    with pytest.raises(RuntimeError, match="no point of the sweep .* finished: RuntimeError: "
                                           "injected failure"):
        sc.sweep("adhered-disk", {"stiffness_ratio": [10.0]}, fixed=SMALL,
                 out=tmp_path / "all-fail", client="sequential")
    monkeypatch.setattr(sc.setups.base.Run, "execute", real)
    done = tmp_path / "stiffness_ratio=1.nc"
    stamp = done.stat().st_mtime_ns
    ds = sc.sweep("adhered-disk", {"stiffness_ratio": [1.0, 10.0]}, fixed=SMALL,
                  out=tmp_path, client="sequential")
    assert (ds.point_status == "done").all()
    assert done.stat().st_mtime_ns == stamp  # only the missing point ran


def test_a_point_with_an_unusable_checkpoint_is_run_again(tmp_path, separate):
    swept = {"stiffness_ratio": [1.0], "nucleus_radius_ratio": [0.4]}
    (tmp_path / "stiffness_ratio=1_nucleus_radius_ratio=0.4.nc.checkpoint").write_bytes(
        b"not a checkpoint")
    ds = sc.sweep("adhered-disk", swept, fixed=SMALL, out=tmp_path, client="sequential")
    assert (ds.point_status == "done").all()
    reference = separate[(("stiffness_ratio", 1.0), ("nucleus_radius_ratio", 0.4))]
    np.testing.assert_array_equal(ds.rho.isel(stiffness_ratio=0, nucleus_radius_ratio=0),
                                  reference.rho)


def test_a_swept_grid_makes_the_fields_ragged(tmp_path):
    ds = sc.sweep("adhered-disk", {"grid": [64, 80]}, fixed={k: v for k, v in SMALL.items()
                                                            if k != "grid"},
                  out=tmp_path, client="sequential")
    assert ds.rho.dims == ("grid", "y_index", "x_index")
    assert ds.x.dims == ("grid", "x_index")
    assert int(ds.x.sel(grid=64).count()) == 64 and int(ds.x.sel(grid=80).count()) == 80
    dx = ds.x.diff("x_index")
    assert dx.sel(grid=80).mean() == pytest.approx(24.0 / 80)


# -- dask ----------------------------------------------------------------------------
def test_local_cluster_gives_the_same_values(tmp_path, sequential):
    ds = sc.sweep("adhered-disk", SWEPT, fixed=SMALL, out=tmp_path, workers=2)
    _, reference = sequential
    xr.testing.assert_identical(ds.drop_vars(["wall_time", "point_file"]),
                                reference.drop_vars(["wall_time", "point_file"]))
    assert (ds.point_status == "done").all()


def test_local_workers_have_one_thread_and_no_malloc_trim_threshold():
    """dask's default MALLOC_TRIM_THRESHOLD_ makes a step twice as slow
    (every temporary array mapped anew); the local cluster leaves it out."""
    client, cluster = sweeping._local_cluster(1)
    try:
        environment = client.run(lambda: {k: os.environ.get(k) for k in (
            "MALLOC_TRIM_THRESHOLD_", "OMP_NUM_THREADS")})
        assert list(environment.values()) == [{"MALLOC_TRIM_THRESHOLD_": None,
                                               "OMP_NUM_THREADS": "1"}]
        assert list(client.nthreads().values()) == [1]
    finally:
        client.close()
        cluster.close()


class DaskCluster:
    """`dask scheduler` and `dask worker` processes on 127.0.0.1."""

    def __init__(self, directory, allowed_failures=1):
        self.directory = directory
        self.file = directory / "scheduler.json"
        env = dict(os.environ, OMP_NUM_THREADS="1",
                   DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=str(allowed_failures))
        self.env = env
        self.scheduler = subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
             "--port", "0", "--no-dashboard", "--scheduler-file", str(self.file)],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.workers = []
        deadline = time.monotonic() + 60
        while not self.file.exists():
            assert time.monotonic() < deadline, "the dask scheduler did not start"
            time.sleep(0.1)
        time.sleep(0.2)
        self.address = json.loads(self.file.read_text())["address"]

    def add_worker(self):
        worker = subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", self.address,
             "--nthreads", "1", "--nworkers", "1", "--no-nanny", "--no-dashboard"],
            env=self.env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.workers.append(worker)
        return worker

    def wait_for_workers(self, client, n):
        client.wait_for_workers(n, timeout=120)

    def close(self):
        for process in self.workers + [self.scheduler]:
            if process.poll() is None:
                process.terminate()
        for process in self.workers + [self.scheduler]:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()


@pytest.fixture
def dask_cluster(tmp_path):
    cluster = DaskCluster(tmp_path)
    yield cluster
    cluster.close()


def test_external_scheduler_and_two_workers_give_the_same_values(tmp_path, dask_cluster,
                                                                  separate):
    from distributed import Client

    for _ in range(2):
        dask_cluster.add_worker()
    with Client(dask_cluster.address) as monitor:
        dask_cluster.wait_for_workers(monitor, 2)
        ds = sc.sweep("adhered-disk", SWEPT, fixed=SMALL, out=tmp_path / "points",
                      client=dask_cluster.address)
        assert (ds.point_status == "done").all()
        assert_same_values(ds, separate)
        # a Client passed in is used as it is, and left open
        again = sc.sweep("adhered-disk", SWEPT, fixed=SMALL, out=tmp_path / "points",
                         client=monitor)
        assert monitor.status == "running"
        xr.testing.assert_identical(again, ds)


def _worker_running(monitor, stem):
    """The address of the worker processing the point ``stem``, or None."""
    for address, keys in monitor.processing().items():
        if any(stem in str(key) for key in keys):
            return address
    return None


def _wait(condition, timeout, what):
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


@pytest.mark.slow  # ~20-35 s: the default run stays under 10 minutes
def test_killed_workers_lose_no_other_point_and_a_rerun_completes_the_rest(tmp_path,
                                                                         dask_cluster):
    """Three points on three workers. The worker running point X is killed
    (SIGKILL) after X wrote a checkpoint: X goes to another worker, which
    continues it; that worker is killed too, and X is recorded as failed
    (allowed-failures = 1) while the other points finish. A rerun runs X
    only, from its checkpoint."""
    from distributed import Client

    swept = {"stiffness_ratio": [1.0, 2.0, 10.0]}
    out = tmp_path / "points"
    for _ in range(3):
        dask_cluster.add_worker()
    with Client(dask_cluster.address) as monitor:
        dask_cluster.wait_for_workers(monitor, 3)
        pids = monitor.run(os.getpid)
        result = {}
        sweeper = threading.Thread(target=lambda: result.setdefault("ds", sc.sweep(
            "adhered-disk", swept, fixed=LONG, out=out, client=dask_cluster.address,
            checkpoint_every=0.3)))
        sweeper.start()
        try:
            stem = "stiffness_ratio=10"
            checkpoint = out / f"{stem}.nc.checkpoint"
            first = _wait(lambda: checkpoint.exists() and _worker_running(monitor, stem),
                          120, "point X to checkpoint")
            os.kill(pids[first], signal.SIGKILL)
            second = _wait(lambda: (_worker_running(monitor, stem) or first) != first
                           and _worker_running(monitor, stem), 120, "point X to move")
            time.sleep(0.5)
            os.kill(pids[second], signal.SIGKILL)
        finally:
            sweeper.join(300)
        assert not sweeper.is_alive()
    ds = result["ds"]
    status = dict(zip(ds.stiffness_ratio.values.tolist(), ds.point_status.values.tolist()))
    assert status == {1.0: "done", 2.0: "done", 10.0: "failed"}
    assert "KilledWorker" in ds.point_error.sel(stiffness_ratio=10.0).item()
    assert np.isfinite(ds.mean_displacement.sel(stiffness_ratio=2.0)).any()
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("*=*.nc")}
    dask_cluster.add_worker()
    again = sc.sweep("adhered-disk", swept, fixed=LONG, out=out, client=dask_cluster.address)
    assert (again.point_status == "done").all()
    for path, stamp in stamps.items():
        if not path.name.startswith("stiffness_ratio=10"):
            assert path.stat().st_mtime_ns == stamp  # not run again
    # the fixed-step points share their times: `time` is an ordinary axis
    assert again.time.dims == ("time",)
    assert float(again.time.max()) == pytest.approx(LONG["t_end"])
    np.testing.assert_allclose(np.diff(again.time.values), LONG["dt"], rtol=1e-6)
    assert again.mean_displacement.sel(stiffness_ratio=10.0).notnull().all()
    assert not again.mean_displacement.sel(stiffness_ratio=10.0).equals(
        again.mean_displacement.sel(stiffness_ratio=1.0))


# -- the command line ------------------------------------------------------------------
def test_cli_sweep_in_process_and_its_errors(tmp_path, capsys):
    out = tmp_path / "cli"
    args = ["sweep", "adhered-disk", "--param", "stiffness_ratio=1,10", "--grid", "64",
            "--set", "domain_size=24", "--set", "cell_radius=6", "--set",
            "interface_width=0.8", "--workers", "0", "--out", str(out), "--no-png",
            "--no-progress"]
    assert cli.main(args) == 0
    assert "2 of 2 points done" in capsys.readouterr().out
    with xr.open_dataset(out / "sweep.nc") as ds:
        assert ds.edge_displacement_error.dims == ("stiffness_ratio",)
        lengths = ds.time.notnull().sum("time_index").values
    assert cli.main(["info", str(out / "sweep.nc")]) == 0
    text = capsys.readouterr().out
    assert "2 of 2 points done" in text and "stiffness_ratio = 1, 10" in text
    assert f"{lengths.min()} to {lengths.max()} records a point" in text
    for bad, message in [
        (["--param", "stifness_ratio=1,2"], "valid: .*stiffness_ratio"),
        (["--param", "stiffness_ratio=1,x"], "'x' is not a number"),
        (["--param", "stiffness_ratio=1,-1"], "allowed range"),
        (["--param", "scheme=semi-implicit,euler"], "semi-implicit.*implicit-pcg"),
        (["--param", "stiffness_ratio"], "NAME=V1,V2"),
        (["--param", "stiffness_ratio=1", "--workers", "2", "--scheduler", "tcp://x:1"],
         "not both"),
    ]:
        code = cli.main(["sweep", "adhered-disk", *bad, "--out", str(tmp_path / "bad")])
        assert code == 2
        assert __import__("re").search(message, capsys.readouterr().err), message
    assert cli.main(["sweep", "disk", "--param", "f=0"]) == 2
    assert "valid: adhered-disk" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()


def test_without_dask_the_cli_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    code = cli.main(["sweep", "adhered-disk", "--param", "stiffness_ratio=1,10",
                     "--out", str(tmp_path / "s")])
    assert code == 2
    assert 'pip install "spectralcell[sweep]"' in capsys.readouterr().err
    with pytest.raises(ImportError, match=r"spectralcell\[sweep\]"):
        sc.sweep("adhered-disk", {"stiffness_ratio": [1.0]}, fixed=SMALL, out=tmp_path / "p")
    # in this process it needs no dask
    assert cli.main(["sweep", "adhered-disk", "--param", "stiffness_ratio=1", "--grid", "64",
                     "--set", "domain_size=24", "--set", "cell_radius=6", "--set",
                     "interface_width=0.8", "--workers", "0", "--out", str(tmp_path / "q"),
                     "--no-png"]) == 0
