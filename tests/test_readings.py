"""The source's readings (docs/model.md, "Set-up readings", issue 19): each
output exists with its units and long name, and each is checked against an
independent computation: F_seed = ∫|∇·Σ| ρ dV recomputed from the saved
fields with plain numpy transforms, and at equilibrium against ∫ρ|F_tot| dV
of the forces that hold the cell; the plates' travel against the plates'
positions; the nucleus' stress drops against the mean stresses recomputed
from the snapshots at the removal and at the end; E_γ against a direct
quadrature; the relaxation's energy identity at every time. And every
set-up takes ``interface_model = "seed"`` and refuses any other value.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import spectralcell as sc
import spectralcell.results  # noqa: F401  (sc.results)
from spectralcell import energetics
from spectralcell.forces import Plates
from spectralcell.model import interpolation

PLATES = dict(grid=64, domain_size=24.0, cell_radius=6.0, interface_width=0.8,
              plate_clearance=0.5, max_compression=0.06)

RELAX = dict(PLATES, geometry="axisymmetric", mode="relaxation", release_duration=0.2,
             compression_limit=0.05)

FAILURE = dict(grid=64, domain_size=28.0, hexagon_edge=8.0, nucleus_radius=3.0,
               interface_width=1.0)


@pytest.fixture(scope="module")
def plane_run():
    """Spectral derivatives (the seed's), which the numpy recomputation uses."""
    run = sc.setups.plate_compression(**PLATES, geometry="plane-strain",
                                      discretisation="fourier")
    return run, run.execute(progress=False)


@pytest.fixture(scope="module")
def rotated_run():
    """The rotated discretisation: F_seed takes the model's own ∇·Σ."""
    run = sc.setups.plate_compression(**PLATES, geometry="plane-strain",
                                      discretisation="rotated")
    return run, run.execute(progress=False)


@pytest.fixture(scope="module")
def axial_run():
    run = sc.setups.plate_compression(**PLATES, geometry="axisymmetric")
    return run, run.execute(progress=False)


@pytest.fixture(scope="module")
def failure():
    return sc.setups.adhesion_failure(**FAILURE).execute(progress=False)


@pytest.fixture(scope="module")
def relaxation():
    return sc.setups.viscoelastic_compression(**RELAX).execute(progress=False)


def _has(ds, name, dims, units):
    assert name in ds, name
    assert ds[name].dims == dims, (name, ds[name].dims)
    assert ds[name].attrs["units"] == units, (name, ds[name].attrs["units"])
    assert len(ds[name].attrs["long_name"]) > 20, name


# -- the outputs and their units ------------------------------------------------------


def test_the_plate_readings_exist_on_the_compression_dimension(plane_run, axial_run):
    _, plane = plane_run
    _, axial = axial_run
    for ds in (plane, axial):
        _has(ds, "plate_force_seed", ("compression",), "nN")
        _has(ds, "plate_travel", ("compression",), "µm")
        assert "∫|∇·Σ| ρ dV" in ds.plate_force_seed.attrs["long_name"]
        assert "first contact" in ds.plate_travel.attrs["long_name"]
        _has(ds, "seed_force", ("time",), "nN")
    _has(plane, "plate_force_seed_per_length", ("compression",), "nN/µm")
    _has(plane, "seed_force_per_length", ("time",), "nN/µm")
    assert "seed_force_per_length" not in axial


def test_the_stress_drops_exist_as_relative_changes(failure):
    _has(failure, "nucleus_stress_drop", (), "1")
    _has(failure, "nucleus_elastic_stress_drop", (), "1")
    _has(failure, "nucleus_elastic_mean_stress", ("time",), "nN/µm")


def test_the_relaxation_records_the_springs_energy_and_the_identity(relaxation):
    ds = relaxation
    _has(ds, "suppression_energy", ("time",), "nN·µm")
    _has(ds, "initial_elastic_energy", (), "nN·µm")
    _has(ds, "elastic_energy_balance_error", (), "1")
    # the compression before the removal has the plate readings too
    _has(ds, "plate_force_seed", ("compression",), "nN")
    _has(ds, "plate_travel", ("compression",), "µm")


# -- F_seed ---------------------------------------------------------------------------


def _first_derivative_wavenumbers(n, spacing):
    """2π k/L with the Nyquist entry zeroed (docs/model.md, "Conventions")."""
    k = 2 * np.pi * np.fft.fftfreq(n, spacing)
    k[n // 2] = 0.0
    return k


def _plane_strain_seed_force(ds, run):
    """∫|∇·Σ| ρ dA of the dataset's fields, plane strain, by numpy's FFT:
    ε from û, σ = 2μ ε + λ tr ε 1 with μ, λ interpolated by h(ρ), h(ψ), and
    ∇·σ spectrally (no active stress in the plate set-ups)."""
    rho, psi = ds.rho.values, ds.psi.values
    u = np.stack([ds.u_x.values, ds.u_y.values])
    ny, nx = rho.shape
    dx = float(ds.x[1] - ds.x[0])
    dy = float(ds.y[1] - ds.y[0])
    kx = _first_derivative_wavenumbers(nx, dx)[None, :]
    ky = _first_derivative_wavenumbers(ny, dy)[:, None]

    def d(field, k):
        return np.real(np.fft.ifft2(1j * k * np.fft.fft2(field)))

    exx, eyy = d(u[0], kx), d(u[1], ky)
    exy = 0.5 * (d(u[0], ky) + d(u[1], kx))
    p = run.parameters
    E, nu = p["cytoplasm_modulus"], p["poisson_ratio"]
    lam_c, mu_c = nu * E / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    ratio = p["stiffness_ratio"]
    h_rho, h_psi = interpolation(rho), interpolation(psi)
    mu = (h_rho - h_psi) * mu_c + h_psi * mu_c * ratio
    lam = (h_rho - h_psi) * lam_c + h_psi * lam_c * ratio
    trace = lam * (exx + eyy)
    sxx, syy, sxy = 2 * mu * exx + trace, 2 * mu * eyy + trace, 2 * mu * exy
    div = np.stack([d(sxx, kx) + d(sxy, ky), d(sxy, kx) + d(syy, ky)])
    return float(np.sum(np.hypot(div[0], div[1]) * rho) * dx * dy)


def test_seed_force_recomputed_from_the_saved_fields(plane_run):
    """The last step's F_seed (the run's final state, its equilibrium) from
    the saved ρ, ψ, u by an independent spectral computation; in plane
    strain (F/L)·L with L = 4/3 R_C."""
    run, ds = plane_run
    per_length = _plane_strain_seed_force(ds, run)
    assert float(ds.plate_force_seed_per_length[-1]) == pytest.approx(per_length, rel=1e-9)
    length = 4.0 / 3.0 * run.parameters["cell_radius"]
    assert float(ds.plate_force_seed[-1]) == pytest.approx(per_length * length, rel=1e-9)
    # the last step's value on the curve is the last record of the series
    assert float(ds.plate_force_seed[-1]) == float(ds.seed_force[-1])


@pytest.mark.parametrize("which", ["plane_run", "axial_run", "rotated_run"])
def test_seed_force_at_equilibrium_is_the_weighted_holding_force(which, request):
    """In mechanical equilibrium ∇·Σ = −F_tot, so F_seed = ∫ρ|F_tot| dV with
    F_tot = F_excl − γ(1 − h(ρ))u, computed from the force terms alone (no
    stress): 0.16 % (plane strain) and 0.25 % (axial symmetry) apart at the
    equilibrium tolerance 10⁻³, with either discretisation of ∇·Σ (the
    model's own, spectral or rotated). F_seed counts both plates but weights the
    force by ρ, which is small where the diffuse contact acts: it stays
    below the one plate's reaction force."""
    run, ds = request.getfixturevalue(which)
    state, model = run.final_state, run.model
    assert int(ds.step_converged[-1]) == 1
    plates = next(term for term in model.forces if isinstance(term, Plates))
    held = plates.force(model.interface_fields(state.rho))
    held = held - model.cell.suppression * (1 - interpolation(state.rho)) * state.displacement
    holding = model.geometry.integrate(np.hypot(held[0], held[1]) * state.rho, model.grid)
    seed = energetics.seed_compression_force(model, state.rho, state.psi, state.displacement)
    assert seed == pytest.approx(holding, rel=1e-2)
    series = "seed_force" if model.geometry.axisymmetric else "seed_force_per_length"
    assert seed == pytest.approx(float(ds[series][-1]), rel=1e-9)
    forces, seeds = ds.plate_force.values, ds.plate_force_seed.values
    assert np.all(np.diff(seeds) > 0) and np.all(seeds < forces)


# -- the plates' travel ---------------------------------------------------------------


def test_plate_travel_is_twice_the_plates_motion_since_the_gap_was_the_height(plane_run):
    """δ = H₀ − 2h: H₀ the cell's initial height (≈ 2R_C), h the face's
    distance from the centre after each step (R_C + clearance − k Δy)."""
    run, ds = plane_run
    height = float(ds.initial_height)
    assert height == pytest.approx(2 * PLATES["cell_radius"], abs=0.02)
    np.testing.assert_array_equal(ds.plate_travel.values,
                                  height - 2 * ds.plate_face.values)
    spacing = PLATES["domain_size"] / PLATES["grid"]
    start = PLATES["cell_radius"] + PLATES["plate_clearance"]
    steps = np.arange(1, ds.sizes["compression"] + 1)
    faces = np.maximum(start - steps * spacing, PLATES["cell_radius"] * (1 - 0.06))
    np.testing.assert_allclose(ds.plate_travel.values, height - 2 * faces, rtol=0, atol=1e-12)
    # the diffuse contact compresses the cell before the faces reach it:
    # the first step's travel is negative, its compression positive
    assert ds.plate_travel.values[0] < 0 < float(ds.compression[0])


def test_plate_travel_while_the_plates_move():
    """At v > 0 the readings are on the time axis: the travel grows at 2v."""
    velocity = 2.5
    ds = sc.setups.viscoelastic_compression(**{**PLATES, "max_compression": 0.03},
                                            geometry="plane-strain", plate_velocity=velocity,
                                            compression_limit=0.03).execute(progress=False)
    _has(ds, "plate_force_seed", ("time",), "nN")
    _has(ds, "plate_travel", ("time",), "µm")
    assert ds.compression.dims == ("time",)
    np.testing.assert_array_equal(ds.plate_travel.values,
                                  float(ds.initial_height) - 2 * ds.plate_position.values)
    # the plates' faces at the start of each step, h₀ − v (t − dt)
    start = PLATES["cell_radius"] + PLATES["plate_clearance"]
    expected = float(ds.initial_height) - 2 * (start - velocity * (ds.time - ds.dt).values)
    np.testing.assert_allclose(ds.plate_travel.values, expected, rtol=0, atol=1e-10)
    length = 4.0 / 3.0 * PLATES["cell_radius"]
    np.testing.assert_allclose(ds.plate_force_seed.values,
                               ds.seed_force_per_length.values * length, rtol=1e-15)


# -- set-up 3: the nucleus' stress drops ----------------------------------------------


def _nucleus_mean_stresses(ds, index):
    """(⟨½tr Σ⟩_ψ, ⟨½tr σ⟩_ψ) of snapshot ``index``, plane stress by numpy:
    tr σ = 2(μ + λ)∇·u with the plane-stress moduli (thickness d), tr Σ =
    tr σ + 2s, s = [h(ρ) − f h(ψ)] σ0 d."""
    p = json.loads(ds.attrs["parameters"])
    cell = p["cell"]
    rho = ds.rho_snapshot.values[index]
    psi = ds.psi_snapshot.values[index]
    ux, uy = ds.u_x_snapshot.values[index], ds.u_y_snapshot.values[index]
    ny, nx = rho.shape
    dx = float(ds.x[1] - ds.x[0])
    kx = _first_derivative_wavenumbers(nx, dx)[None, :]
    ky = _first_derivative_wavenumbers(ny, dx)[:, None]
    divergence = np.real(np.fft.ifft2(1j * kx * np.fft.fft2(ux) + 1j * ky * np.fft.fft2(uy)))
    d = cell["thickness"]

    def moduli(material):
        E, nu = material["youngs_modulus"] * d, material["poisson_ratio"]
        return nu * E / (1 - nu ** 2), E / (2 * (1 + nu))

    (lam_c, mu_c), (lam_n, mu_n) = moduli(cell["cytoplasm"]), moduli(cell["nucleus"])
    h_rho, h_psi = interpolation(rho), interpolation(psi)
    mu = (h_rho - h_psi) * mu_c + h_psi * mu_n
    lam = (h_rho - h_psi) * lam_c + h_psi * lam_n
    elastic = 2 * (mu + lam) * divergence
    active = (h_rho - cell["nucleus_contraction"] * h_psi) * cell["active_stress"] * d
    total = elastic + 2 * active
    return tuple(float(np.sum(psi * 0.5 * trace) / np.sum(psi)) for trace in (total, elastic))


def test_stress_drops_recomputed_from_the_snapshots(failure):
    """The drops (before − after)/|before| from the snapshots at the end of
    the contraction (the removal) and of the relaxation; the spot's failure
    lowers the nucleus' tension, and its elastic part, compressed by the
    contraction, is compressed further."""
    ds = failure
    times = ds.snapshot_time.values
    removal = int(np.argmin(np.abs(times - float(ds.removal_time))))
    assert times[removal] == float(ds.removal_time) and removal == ds.sizes["snapshot"] - 2
    before = _nucleus_mean_stresses(ds, removal)
    after = _nucleus_mean_stresses(ds, -1)
    # the series agree with the snapshots at the removal and at the end
    at_removal = np.nonzero(ds.stage.values == 0)[0][-1]
    for value, name in zip(before, ("nucleus_mean_stress", "nucleus_elastic_mean_stress")):
        assert float(ds[name][at_removal]) == pytest.approx(value, rel=1e-9, abs=1e-12)
    for value, name in zip(after, ("nucleus_mean_stress", "nucleus_elastic_mean_stress")):
        assert float(ds[name][-1]) == pytest.approx(value, rel=1e-9, abs=1e-12)
    total = (before[0] - after[0]) / abs(before[0])
    elastic = (before[1] - after[1]) / abs(before[1])
    assert float(ds.nucleus_stress_drop) == pytest.approx(total, rel=1e-8)
    assert float(ds.nucleus_elastic_stress_drop) == pytest.approx(elastic, rel=1e-8)
    assert before[0] > 0 > before[1]           # tension overall, its elastic part compressed
    assert total > 0.05 and elastic > 0.05
    # the active part is the same before and after (the nucleus barely moves)
    assert before[0] - before[1] == pytest.approx(after[0] - after[1], rel=1e-3)
    # and nucleus_mean_stress_change is the drop's numerator
    assert float(ds.nucleus_mean_stress_change) == pytest.approx(after[0] - before[0],
                                                                  rel=1e-8)


# -- set-up 6: E_γ and the energy identity ---------------------------------------------


def _axial_springs_energy(ds, rho, u_r, u_z, axis_correction=True):
    """½γ∫(1 − h(ρ))|u|² 2πr dr dz on the saved half-plane r > 0 by the
    midpoint rule, with (``axis_correction``) the Euler–Maclaurin end
    correction of the column next to the axis: ∫₀ r g dr of an even g errs
    by +Δr² g(0)/24 there, so that column carries 2πΔr²Δz (1/2 − 1/24)."""
    gamma = json.loads(ds.attrs["parameters"])["cell"]["suppression"]
    r = ds.r.values
    dr, dz = float(r[1] - r[0]), float(ds.z[1] - ds.z[0])
    assert r[0] == pytest.approx(dr / 2)
    weight = 2 * np.pi * r * dr * dz
    if axis_correction:
        weight[0] = 2 * np.pi * dr ** 2 * dz * (0.5 - 1.0 / 24.0)
    density = 0.5 * gamma * (1 - interpolation(rho)) * (u_r ** 2 + u_z ** 2)
    return float(np.sum(density * weight[None, :]))


def test_springs_energy_against_a_direct_quadrature(relaxation):
    """E_γ at the end (the saved fields) and at the removal (the snapshot of
    the last compressed equilibrium) by a direct quadrature of the saved
    half-plane, to 10⁻⁶ (the model integrates the whole mirrored grid, whose
    halves agree to 3·10⁻⁸ after the run's 2000 steps), with the volume
    element of the run's discretisation: the plain midpoint rule for the
    rotated stencil (its dual cells, the default in axial symmetry), the
    rule with the axis correction for the spectral one; the other rule
    differs by its O(Δr²) axis error (3·10⁻³ here)."""
    ds = relaxation
    corrected = ds.attrs["discretisation"] == "fourier"
    fields = (ds.rho.values, ds.u_r.values, ds.u_z.values)
    assert float(ds.suppression_energy[-1]) == pytest.approx(
        _axial_springs_energy(ds, *fields, axis_correction=corrected), rel=1e-6)
    assert float(ds.suppression_energy[-1]) == pytest.approx(
        _axial_springs_energy(ds, *fields, axis_correction=not corrected), rel=1e-2)
    times = ds.snapshot_time.values
    removal = int(np.nonzero(times == float(ds.release_start))[0][0])
    at_removal = _axial_springs_energy(ds, *(ds[f"{name}_snapshot"].values[removal]
                                             for name in ("rho", "u_r", "u_z")),
                                       axis_correction=corrected)
    assert float(ds.initial_suppression_energy) == pytest.approx(at_removal, rel=1e-6)
    assert float(ds.initial_elastic_energy) == (float(ds.initial_strain_energy)
                                                + float(ds.initial_suppression_energy))
    assert at_removal > 0.05 * float(ds.initial_strain_energy)


def test_energy_identity_holds_at_every_time(relaxation):
    """E_ε + E_γ + D − W = E_0, E_0 = (E_ε + E_γ) at the removal, within 1 %
    at every recorded time after it (5·10⁻⁴ measured); left out, E_γ would
    break it by its 16–23 % share. Without W, the interfaces' work (a
    diffuse-interface term of the seed model), the identity E_ε + E_γ + D =
    E_0 is off by max|W|/E_0 (about 1 % here), ``elastic_energy_balance_error``."""
    ds = relaxation
    released = np.isfinite(ds.dissipated_energy.values)
    strain = ds.strain_energy.values[released]
    springs = ds.suppression_energy.values[released]
    dissipated = ds.dissipated_energy.values[released]
    work = ds.interface_work.values[released]
    initial = float(ds.initial_elastic_energy)
    assert initial == strain[0] + springs[0]
    assert released.sum() > 50 and strain[-1] < 0.1 * strain[0]
    identity = np.abs(strain + springs + dissipated - work - initial) / initial
    assert np.all(identity <= 1e-2)
    assert np.max(identity) == pytest.approx(float(ds.energy_balance_error), rel=1e-12)
    without_springs = np.abs(strain + dissipated - work - strain[0]) / strain[0]
    assert np.max(without_springs) > 0.05
    elastic = np.max(np.abs(strain + springs + dissipated - initial)) / initial
    assert float(ds.elastic_energy_balance_error) == pytest.approx(elastic, rel=1e-12)
    worked = np.max(np.abs(work)) / initial
    assert abs(elastic - worked) <= float(ds.energy_balance_error) + 1e-12


# -- interface_model -------------------------------------------------------------------


@pytest.mark.parametrize("name", sc.setups.names())
def test_every_setup_takes_the_seed_interface_model(name):
    spec = sc.setups.spec(name)
    assert sc.setups.parameters(name)["interface_model"].default == "seed"
    run = spec(**spec.quick_parameters({"interface_model": "seed"}))
    assert run.model.cell.interface_model == "seed"
    record = run.parameter_record()
    assert record["setup"]["interface_model"] == record["cell"]["interface_model"] == "seed"
    with pytest.raises(ValueError,
                       match=r"interface_model = 'sharp' is not one of \['seed', 'second-order'\]"):
        sc.setups.get(name)(interface_model="sharp")
    with pytest.raises(TypeError, match="interface_model = 1 must be a string"):
        sc.setups.get(name)(interface_model=1)


def test_the_interface_model_is_saved_and_rebuilt(plane_run):
    _, ds = plane_run
    recorded = sc.io.parameters_of(ds)
    assert recorded["setup"]["interface_model"] == "seed"
    assert sc.Cell.from_attrs(recorded["cell"]).interface_model == "seed"
    assert sc.setups.from_dataset(ds).model.cell.interface_model == "seed"
    assert sc.Cell().interface_model == "seed"
    assert set(sc.params.INTERFACE_MODELS) == {"seed", "second-order"}


def test_the_command_line_takes_and_refuses_an_interface_model(tmp_path, capsys):
    from spectralcell import cli

    out = tmp_path / "a.nc"
    assert cli.main(["run", "adhered-disk", "--set", "interface_model=sharp",
                     "--out", str(out)]) == 2
    assert ("interface_model = 'sharp' is not one of ['seed', 'second-order']"
            in capsys.readouterr().err)
    assert not out.exists()
    assert cli.main(["run", "adhered-disk", "--quick", "--set", "interface_model=seed",
                     "--out", str(out), "--no-png"]) == 0
    with sc.results.open_result(out) as ds:
        assert sc.io.parameters_of(ds)["cell"]["interface_model"] == "seed"
    assert cli.main(["list", "micropipette"]) == 0
    assert "interface_model = seed" in capsys.readouterr().out
