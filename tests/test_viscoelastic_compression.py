"""Set-up 6 (compression mode): plates at a constant velocity. At v = 0 the
run is the quasi-static plate-compression run; the force at a given
compression grows with the plate speed (the cell has no time to relax)."""

from __future__ import annotations

import numpy as np
import pytest

import spectralcell as sc

SMALL = dict(grid=64, domain_size=24.0, cell_radius=6.0, interface_width=0.8,
             plate_clearance=0.5, geometry="plane-strain", max_compression=0.06)


@pytest.fixture(scope="module")
def quasi_static():
    return sc.setups.viscoelastic_compression(**SMALL, plate_velocity=0.0,
                                              plate_step=0.15).execute(progress=False)


def test_zero_velocity_is_the_quasi_static_plate_compression(quasi_static):
    ds = quasi_static
    reference = sc.setups.plate_compression(**SMALL, plate_step=0.15).execute(progress=False)
    np.testing.assert_array_equal(ds.plate_force.values, reference.plate_force.values)
    np.testing.assert_array_equal(ds.compression.values, reference.compression.values)
    assert float(ds.effective_modulus) == float(reference.effective_modulus)
    # the force at the last equilibrium with δ/(2R_C) <= 0.05
    below = ds.compression.values <= 0.05
    assert below.any() and not below.all()
    assert float(ds.compression_at_limit) == ds.compression.values[below][-1]
    assert float(ds.force_at_compression_limit) == ds.plate_force.values[below][-1]
    assert ds.attrs["setup"] == "viscoelastic-compression"
    assert sc.setups.from_dataset(ds).parameters["plate_velocity"] == 0.0


def test_force_grows_with_the_plate_velocity(quasi_static):
    forces = {}
    for velocity in (0.5, 2.5):
        ds = sc.setups.viscoelastic_compression(**SMALL, plate_velocity=velocity).execute(
            progress=False)
        # the plates move at v from the start until their faces reach R_C(1 − 0.06)
        expected_end = (6.0 + 0.5 - 6.0 * (1 - 0.06)) / velocity
        assert float(ds.time.max()) == pytest.approx(expected_end, rel=1e-9)
        # each step is taken (and its force recorded) with the plates where
        # they were at its start, t − dt: h = h₀ − v (t − dt)
        start_of_step = ds.time.values - ds.dt.values
        np.testing.assert_allclose(ds.plate_position.values, 6.5 - velocity * start_of_step,
                                   rtol=1e-12)
        assert ds.plate_force.dims == ("time",) and ds.compression.dims == ("time",)
        assert ds.plate_force.attrs["units"] == "nN"
        limit = float(ds.compression_at_limit)
        assert 0.045 < limit <= 0.05
        last = np.nonzero(ds.compression.values <= 0.05)[0][-1]
        assert float(ds.force_at_compression_limit) == ds.plate_force.values[last]
        forces[velocity] = (limit, float(ds.force_at_compression_limit))
    slow, fast = forces[0.5], forces[2.5]
    assert fast[1] > 1.1 * slow[1]
    equilibrium = np.interp(slow[0], quasi_static.compression.values,
                            quasi_static.plate_force.values)
    assert slow[1] > equilibrium


def test_bad_input_names_the_parameters():
    with pytest.raises(ValueError, match="compression_limit = 0.2 is above max_compression = "
                                         "0.06"):
        sc.setups.viscoelastic_compression(**SMALL, compression_limit=0.2)
    with pytest.raises(ValueError, match="plate_velocity = -1"):
        sc.setups.viscoelastic_compression(**SMALL, plate_velocity=-1)
    with pytest.raises(ValueError, match="unknown parameter.*'retract'"):
        sc.setups.viscoelastic_compression(**SMALL, retract=1)


def test_figure_draws_the_curve_in_time_and_marks_the_limit():
    from spectralcell import plot

    ds = sc.setups.viscoelastic_compression(**SMALL, plate_velocity=2.5).execute(progress=False)
    fig = plot.figure(ds)
    curve = fig.axes[0].lines[0]
    marker = next(line for line in fig.axes[0].lines if line.get_marker() == "o")
    np.testing.assert_array_equal(curve.get_xdata(), ds.compression.values)
    np.testing.assert_array_equal(curve.get_ydata(), ds.plate_force.values)
    assert marker.get_ydata()[0] == float(ds.force_at_compression_limit)
    assert fig.axes[0].get_ylabel().endswith("[nN]")
    plot._pyplot().close(fig)


def test_stopped_and_resumed_mid_motion_gives_the_same_numbers(tmp_path, monkeypatch):
    """The plates' motion is re-made from the stage's start on resume."""
    from spectralcell.stepping import Stepper
    from spectralcell.streaming import Schedule

    parameters = dict(SMALL, plate_velocity=2.5)
    reference = sc.setups.viscoelastic_compression(**parameters).execute(progress=False)
    real, calls = Stepper.step, []

    def step(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == 450:
            raise KeyboardInterrupt
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Stepper, "step", step)
    with pytest.raises(KeyboardInterrupt):
        sc.setups.viscoelastic_compression(**parameters).execute(
            progress=False, out=tmp_path / "v.nc", checkpoints=Schedule(steps=100))
    monkeypatch.setattr(Stepper, "step", real)
    resumed = sc.setups.resume(tmp_path / "v.nc", progress=False)
    for name in ("u_x", "u_y", "rho", "plate_force", "compression", "plate_position"):
        np.testing.assert_array_equal(resumed[name].values, reference[name].values)
    assert float(resumed.force_at_compression_limit) == float(
        reference.force_at_compression_limit)
