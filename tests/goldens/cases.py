"""Golden cases: every set-up at a small grid, and one interrupted-and-resumed
run, recorded before the house refactoring (issue 17) so that a test can show
that the library still computes the same numbers.

``python tests/goldens/cases.py`` (re)writes ``tests/goldens/*.nc``; do that
only when a change of results is intended, and say so in the commit.
``tests/test_goldens.py`` reruns every case and compares each variable.
"""

from __future__ import annotations

import contextlib
import errno
import os
import sys
import tempfile
from pathlib import Path

FOLDER = Path(__file__).resolve().parent

PLATES = dict(grid=64, domain_size=24.0, cell_radius=6.0, interface_width=0.8,
              plate_clearance=0.5)

#: name -> (set-up, parameters)
CASES = {
    "adhered-disk-semi-implicit": ("adhered-disk", dict(
        grid=64, domain_size=24.0, cell_radius=6.0, interface_width=0.8, t_end=0.3, dt=0.01,
        scheme="semi-implicit")),
    "adhered-disk-pcg": ("adhered-disk", dict(
        grid=64, domain_size=24.0, cell_radius=6.0, interface_width=0.8)),
    "adhered-disk-ring": ("adhered-disk", dict(
        grid=64, domain_size=24.0, cell_radius=6.0, interface_width=0.8, ring_radius_ratio=0.6,
        f=0.5, time_order=1)),
    "adhesion-pattern": ("adhesion-pattern", dict(
        grid=96, domain_width=40.0, cell_width=24.0, cell_height=9.0, nucleus_radius=2.4,
        interface_width=1.0)),
    "adhesion-failure": ("adhesion-failure", dict(
        grid=64, domain_size=28.0, hexagon_edge=8.0, nucleus_radius=3.0, interface_width=1.0)),
    "plate-compression-plane-strain": ("plate-compression", dict(
        PLATES, geometry="plane-strain", error_tolerance=0.0, equilibrium_tolerance=5e-3,
        retract=1)),
    "plate-compression-axisymmetric": ("plate-compression", dict(
        PLATES, geometry="axisymmetric", max_compression=0.06)),
    "viscoelastic-compression": ("viscoelastic-compression", dict(
        PLATES, geometry="plane-strain", max_compression=0.06, plate_velocity=2.5)),
    "viscoelastic-relaxation": ("viscoelastic-compression", dict(
        PLATES, geometry="axisymmetric", max_compression=0.06, mode="relaxation",
        release_duration=0.1)),
    "micropipette": ("micropipette", dict(
        grid=80, domain_size=40.0, cell_radius=10.0, interface_width=1.0, bead_radius=3.0,
        # the inner solve of the golden (the set-up's default until session 12)
        error_tolerance=0.0, pressure_ratio=0.1, cg_tolerance=3e-2)),
}

#: the interrupted run: streamed with a checkpoint every 3 steps, stopped by a
#: failing write of the third checkpoint, then resumed
RESUMED = ("adhered-disk", dict(grid=64, domain_size=34.0, cell_radius=8.0,
                                interface_width=1.2, scheme="semi-implicit",
                                stop_at_equilibrium=0, dt=0.005, t_end=0.1))

#: pocketfft (scipy.fft) computes the same numbers on every machine; FFTW's
#: measured plans may round differently on another one
BACKEND = "scipy"

#: what the goldens were computed with, where a later default may differ:
#: the FFT library, the spectral discretisation and time steps to
#: equilibrium (issue 18 added the rotated discretisation and static steps,
#: and "auto" for both), and the equilibrium test relative to the drive alone
#: (issue 18 added its speed floor, the plate set-ups' default)
PINNED = {"fft_backend": BACKEND, "discretisation": "fourier", "equilibrium_method": "march",
          "equilibrium_speed_floor": 0.0}

#: variables that measure the machine, not the computation
UNCOMPARED = ("wall_time",)


def run_case(name: str):
    """The dataset of one golden case, computed now."""
    import spectralcell as sc

    setup, parameters = CASES[name]
    return sc.setups.get(setup)(**parameters, **PINNED).execute(progress=False)


@contextlib.contextmanager
def _failing_checkpoint(calls: int):
    """The ``calls``-th checkpoint write fails as a full disk would."""
    from spectralcell import io

    original = io.atomic_path
    seen = {"n": 0}

    @contextlib.contextmanager
    def failing(path):
        with original(path) as temporary:
            yield temporary
            if str(path).endswith(".checkpoint"):
                seen["n"] += 1
                if seen["n"] == calls:
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(temporary))

    io.atomic_path = failing
    try:
        yield
    finally:
        io.atomic_path = original


def run_resumed(folder):
    """The interrupted-and-resumed run's dataset (its files in ``folder``)."""
    import spectralcell as sc
    from spectralcell.streaming import OutputError, Schedule

    out = Path(folder) / "resumed.nc"
    setup, parameters = RESUMED
    with _failing_checkpoint(3):
        try:
            sc.setups.get(setup)(**parameters, **PINNED).execute(
                progress=False, out=out, checkpoints=Schedule(steps=3),
                snapshots=Schedule(steps=4), flush=Schedule(steps=2))
        except OutputError:
            pass
        else:
            raise AssertionError("the injected checkpoint failure did not stop the run")
    return sc.setups.resume(out, progress=False)


def write(dataset, path):
    """Save compressed (every variable, coordinates included)."""
    encoding = {name: {"zlib": True, "complevel": 4}
                for name in list(dataset.data_vars) + list(dataset.coords)
                if dataset[name].dtype.kind in "fiu"}
    dataset.load().to_netcdf(path, encoding=encoding)


def main(names=None):
    names = list(CASES) + ["resumed"] if not names else names
    for name in names:
        if name == "resumed":
            with tempfile.TemporaryDirectory() as folder:
                dataset = run_resumed(folder)
                write(dataset, FOLDER / "resumed.nc")
        else:
            write(run_case(name), FOLDER / f"{name}.nc")
        print("wrote", FOLDER / f"{name}.nc", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
