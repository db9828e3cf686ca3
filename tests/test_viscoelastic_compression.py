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
    # (viscoelastic-compression resolves the time error and the inner solve
    # further by default)
    reference = sc.setups.plate_compression(**SMALL, plate_step=0.15, error_tolerance=3e-5,
                                            cg_tolerance=3e-2).execute(progress=False)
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
    stop_at = int(reference.steps) // 2  # while the plates move
    assert stop_at > 100  # after the first checkpoint

    def step(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == stop_at:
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


# -- relaxation mode ------------------------------------------------------------------------
RELAX = dict(grid=64, domain_size=24.0, cell_radius=6.0, interface_width=0.8,
             plate_clearance=0.5, geometry="axisymmetric", mode="relaxation",
             release_duration=0.6, compression_limit=0.1)


@pytest.fixture(scope="module")
def relaxation():
    return sc.setups.viscoelastic_compression(**RELAX).execute(progress=False)


def test_relaxation_energies_decay_as_one_exponential_and_balance(relaxation):
    """After the plates are removed, E_ε decays as E_0 exp(−2t/τ_R) (R² >=
    0.99), and the model's energy identity holds: the stored energy (strain
    + the outside springs) plus the dissipated energy, summed independently
    from ξ|∂t u|², minus the interfaces' work, stays at its value at the
    removal."""
    ds = relaxation
    released = np.isfinite(ds.dissipated_energy.values)
    since = ds.time.values[released] - float(ds.release_start)
    strain = ds.strain_energy.values[released]
    dissipated = ds.dissipated_energy.values[released]
    springs = ds.suppression_energy.values[released]
    work = ds.interface_work.values[released]
    assert since[0] == 0 and dissipated[0] == 0 and strain[0] == float(ds.initial_strain_energy)
    # the plates are gone: no force on them after the removal
    assert np.all(ds.upper_plate_force.values[released][1:] == 0)
    # before the removal nothing is dissipated or worked in the bookkeeping
    assert np.all(ds.step_dissipation.values[~released] == 0)
    assert float(ds.strain_energy_fit_r_squared) >= 0.99
    assert float(ds.dissipated_energy_fit_r_squared) >= 0.99
    assert strain[-1] < 1e-3 * strain[0]          # relaxed: nothing stored is left
    assert np.all(np.diff(dissipated) > 0)
    total = strain + springs + dissipated - work
    assert np.max(np.abs(total / total[0] - 1)) == pytest.approx(
        float(ds.energy_balance_error), rel=1e-12)
    # 5·10⁻⁴ measured (the inner solve to 10⁻³, the first step after the removal short)
    assert float(ds.energy_balance_error) < 2e-3
    # each of the two diffuse-interface terms matters at this coarse size: without
    # the springs' energy the balance is off by their share, without W by
    # 0.9 % (the rotated stencil, the default in axial symmetry; 1.4 % spectral)
    assert float(ds.strain_dissipation_balance_error) > 0.1
    assert np.max(np.abs((strain + springs + dissipated) / total[0] - 1)) > 0.005
    # the relaxation's inner solve is tight enough for the bookkeeping, and it is saved
    assert sc.io.parameters_of(ds)["numerics"]["cg_tolerance"] == 1e-3
    assert 0.1 < float(ds.initial_suppression_energy) / strain[0] < 0.3
    # the two fits agree on τ_R, and the strain-energy fit starts near the measured E_0
    tau_strain, tau_dissipated = (float(ds.relaxation_time_strain),
                                  float(ds.relaxation_time_dissipated))
    assert tau_strain == pytest.approx(tau_dissipated, rel=0.1)
    assert float(ds.relaxation_time) == pytest.approx(0.5 * (tau_strain + tau_dissipated))
    assert float(ds.fitted_initial_energy) == pytest.approx(strain[0], rel=0.2)
    assert float(ds.effective_viscosity) == pytest.approx(
        float(ds.effective_modulus) * float(ds.relaxation_time), rel=1e-12)
    assert ds.strain_energy.attrs["units"] == "nN·µm"
    assert ds.effective_viscosity.attrs["units"] == "kPa·s"


def test_relaxation_compresses_as_plate_compression_does(relaxation):
    """The quasi-static part is the plate-compression run to the same
    compression (with the relaxation mode's tighter inner solve and time
    error tolerance): same curve, same E_eff."""
    import dataclasses

    from spectralcell.setups.viscoelastic_compression import RELAXATION_CG_TOLERANCE

    keys = {k: v for k, v in RELAX.items()
            if k not in ("mode", "release_duration", "compression_limit")}
    run = sc.setups.plate_compression(**keys, error_tolerance=3e-5)
    run.stepper.numerics = dataclasses.replace(run.stepper.numerics,
                                               cg_tolerance=RELAXATION_CG_TOLERANCE)
    reference = run.execute(progress=False)
    np.testing.assert_array_equal(relaxation.plate_force.values, reference.plate_force.values)
    assert float(relaxation.effective_modulus) == float(reference.effective_modulus)
    np.testing.assert_array_equal(relaxation.compression.values, reference.compression.values)
    # the plates' faces stop at R_C (1 − max_compression) = 0.9 R_C
    assert float(relaxation.plate_face.min()) == pytest.approx(0.9 * 6.0, rel=1e-12)
    # the v = 0 force at δ/(2R_C) <= compression_limit (0.1 here: the three steps of
    # this small cell reach 0.055, 0.097, 0.139), as the compression mode at v = 0 has it
    below = np.nonzero(reference.compression.values <= 0.1)[0][-1]
    assert 0 < below < reference.compression.size - 1
    assert float(relaxation.force_at_compression_limit) == reference.plate_force.values[below]


@pytest.mark.slow  # ~20-35 s: the default run stays under 10 minutes
def test_relaxation_time_scales_with_the_friction(relaxation):
    """ξ ∂t u = ∇·σ + F: the relaxation time is ξ/E times a length squared,
    so doubling ξ doubles τ_R (up to the phase fields' own, ξ-independent,
    interface relaxation)."""
    slow = sc.setups.viscoelastic_compression(
        **{**RELAX, "friction": 0.008, "release_duration": 1.2}).execute(progress=False)
    ratio = float(slow.relaxation_time) / float(relaxation.relaxation_time)
    assert ratio == pytest.approx(2.0, rel=0.05)


def test_relaxation_mode_refuses_a_plate_velocity():
    with pytest.raises(ValueError, match="plate_velocity = 1.0 µm/s with mode = 'relaxation'"):
        sc.setups.viscoelastic_compression(**RELAX, plate_velocity=1.0)
    with pytest.raises(ValueError, match="release_duration = 0"):
        sc.setups.viscoelastic_compression(**RELAX | {"release_duration": 0})
    run = sc.setups.viscoelastic_compression(**RELAX, plate_velocity=0)
    assert run.stages[-1].name == "release" and run.stages[-2].name.startswith("compress")


def test_relaxation_figure_draws_the_energies_and_their_fits(relaxation):
    from spectralcell import plot

    ds = relaxation
    fig = plot.figure(ds)
    energies = fig.axes[1]
    labels = [line.get_label() for line in energies.lines]
    assert labels[:5] == ["strain energy E_ε", "outside springs E_γ", "dissipated D",
                          "interfaces' work W", "E_ε + E_γ + D − W"]
    released = np.isfinite(ds.dissipated_energy.values)
    stored = float(ds.initial_strain_energy) + float(ds.initial_suppression_energy)
    np.testing.assert_allclose(energies.lines[0].get_ydata(),
                               ds.strain_energy.values[released] / stored)
    assert any("τ_R" in label for label in labels)
    plot._pyplot().close(fig)


@pytest.mark.slow  # ~20-35 s: the default run stays under 10 minutes
def test_relaxation_stopped_after_the_removal_and_resumed_gives_the_same_energies(
        relaxation, tmp_path, monkeypatch):
    """The energies are functions of the recorded states only: a run stopped
    50 steps after the removal and resumed from its checkpoint has the same
    strain, dissipated and interface energies, bit for bit."""
    from spectralcell.protocols import plates_of
    from spectralcell.stepping import Stepper
    from spectralcell.streaming import Schedule

    real, released = Stepper.step, []

    def step(self, *args, **kwargs):
        if plates_of(self.model).strength == 0:
            released.append(1)
            if len(released) == 50:
                raise KeyboardInterrupt
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Stepper, "step", step)
    with pytest.raises(KeyboardInterrupt):
        sc.setups.viscoelastic_compression(**RELAX).execute(
            progress=False, out=tmp_path / "r.nc", checkpoints=Schedule(steps=20))
    monkeypatch.setattr(Stepper, "step", real)
    resumed = sc.setups.resume(tmp_path / "r.nc", progress=False)
    for name in ("strain_energy", "dissipated_energy", "interface_work", "suppression_energy",
                 "u_r", "rho"):
        np.testing.assert_array_equal(resumed[name].values, relaxation[name].values)
    for name in ("relaxation_time", "energy_balance_error", "effective_viscosity"):
        assert float(resumed[name]) == float(relaxation[name])


@pytest.mark.parametrize("discretisation", ["fourier", "rotated"])
def test_relaxation_energy_identity_holds_in_plane_strain_too(discretisation):
    """The cylinder's energies per length close the same identity (3.9·10⁻⁴
    measured; 4.1·10⁻⁴ with the rotated discretisation, whose energies are
    the corner sums its dynamics dissipates: 5 % with spectral energies)
    with the plane volume element."""
    ds = sc.setups.viscoelastic_compression(**{**RELAX, "geometry": "plane-strain",
                                               "discretisation": discretisation}).execute(
        progress=False)
    assert float(ds.energy_balance_error) < 2e-3
    assert float(ds.strain_energy_fit_r_squared) >= 0.99
    assert ds.strain_energy.attrs["units"] == "nN·µm/µm"
