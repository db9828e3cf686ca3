"""Set-up 4 (plate compression) at a small size: the quasi-static protocol,
its independence of dt and of the equilibrium tolerance, reversibility, the
output contract."""

import numpy as np
import pytest
import xarray as xr

import spectralcell as sc
from spectralcell.streaming import Schedule

SMALL = dict(grid=64, domain_size=24.0, cell_radius=6.0, interface_width=0.8,
             plate_clearance=0.5, geometry="plane-strain")


@pytest.fixture(scope="module")
def reference():
    return sc.setups.plate_compression(**SMALL, retract=1).execute(progress=False)


def test_force_grows_with_compression_and_matches_the_time_series(reference):
    ds = reference
    force, compression = ds.plate_force.values, ds.compression.values
    assert ds.sizes["compression"] == 3 and np.all(ds.step_converged.values == 1)
    assert np.all(np.diff(compression) > 0) and np.all(np.diff(force) > 0)
    assert force[0] > 0
    # F = (F/L)·L with L = 4/3 R_C
    np.testing.assert_allclose(force, ds.plate_force_per_length.values * 8.0, rtol=1e-12)
    assert float(ds.cylinder_length) == pytest.approx(8.0)
    # the curve holds the last record of each step of the time series
    ends = [np.nonzero(ds.stage.values == i)[0][-1] for i in range(3)]
    np.testing.assert_array_equal(ds.plate_force.values, ds.upper_plate_force.values[ends])
    np.testing.assert_allclose(ds.plate_face.values, ds.plate_position.values[ends])
    # the plates moved one grid spacing per step from R_C + clearance, the last
    # step shortened to stop at max_compression: R_C (1 − 0.1)
    np.testing.assert_allclose(ds.plate_face.values, [6.125, 5.75, 5.4])
    assert ds.compression.attrs["units"] == "1" and ds.plate_force.attrs["units"] == "nN"


def test_xarray_plots_the_curve_with_units_on_the_axes(reference):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lines = reference.plate_force.plot(marker="o")
    ax = lines[0].axes
    assert ax.get_xlabel().startswith("compression δ/(2R_C)") and ax.get_xlabel().endswith("[1]")
    assert ax.get_ylabel().startswith("plate force") and ax.get_ylabel().endswith("[nN]")
    np.testing.assert_array_equal(lines[0].get_ydata(), reference.plate_force.values)
    plt.close(ax.figure)


def test_retraction_retraces_the_loading_curve(reference):
    """Linear elasticity has no hysteresis: with the plates back at a
    position of the loading, force and compression are those of the loading
    (within 2 %, by which the interface path differs)."""
    ds = reference
    faces = list(ds.plate_face.values)
    back = ds.retraction_plate_face.values
    assert list(back) == [5.75, 6.125, 6.5]
    for index, face in enumerate(back[:2]):
        loading = faces.index(face)
        assert float(ds.retraction_plate_force[index]) == pytest.approx(
            float(ds.plate_force[loading]), rel=0.02)
        assert float(ds.retraction_compression[index]) == pytest.approx(
            float(ds.compression[loading]), rel=0.02)
    assert float(ds.retraction_plate_force[-1]) < float(ds.plate_force[0])  # back at the start


def test_snapshots_at_the_end_of_every_step(reference):
    ds = reference
    assert ds.sizes["snapshot"] == 1 + 6  # the initial state and six step ends
    np.testing.assert_array_equal(ds.rho_snapshot.values[-1], ds.rho.values)


@pytest.mark.parametrize("change", [dict(dt=0.002), dict(equilibrium_tolerance=1e-4),
                                    dict(cg_tolerance=3e-3)],
                         ids=["dt", "equilibrium_tolerance", "cg_tolerance"])
def test_quasi_static_forces_do_not_depend_on_dt_or_tolerance(change):
    """The issue's check: within 1 % (the step's local error is controlled,
    error_tolerance = 10⁻³ with the BDF2 coupling; without control dt =
    0.01 s was 3 % off with the first-order one). The set-up's loose inner
    solve (cg_tolerance = 0.3) gives the forces of a tight one too."""
    base = sc.setups.plate_compression(**SMALL).execute(progress=False)
    other = sc.setups.plate_compression(**SMALL, **change).execute(progress=False)
    np.testing.assert_allclose(other.plate_force.values, base.plate_force.values, rtol=0.01)
    np.testing.assert_allclose(other.compression.values, base.compression.values, rtol=0.01)


def test_streamed_run_gives_the_in_memory_curve(tmp_path, reference):
    out = tmp_path / "plates.nc"
    streamed = sc.setups.plate_compression(**SMALL, retract=1).execute(
        progress=False, out=out, checkpoints=Schedule(steps=200))
    for name in ("plate_force", "compression", "retraction_plate_force", "step_converged"):
        np.testing.assert_array_equal(streamed[name].values, reference[name].values)
    with xr.open_dataset(out) as back:
        assert back.attrs["setup"] == "plate-compression"
        np.testing.assert_array_equal(back.snapshot_time.values, reference.snapshot_time.values)


@pytest.mark.parametrize("given,match", [
    (dict(plate_clearance=-1.0), "plate_clearance"),
    (dict(plate_step=2.2250738585072014e-308),  # found by hypothesis: 10³⁰⁸ stages
     r"plate_step = 2.22507e-308 µm is below .*Δz/100 = 0.00375 µm"),
    (dict(cell_radius=11.0), "cell_radius = 11.0 µm .* with plate_clearance = 0.5 µm does not "
                             "fit"),
    (dict(nucleus_volume_fraction=0.95), "nucleus_volume_fraction"),
    (dict(poisson_ratio=0.5), "poisson_ratio"),
    (dict(geometry="plane-stress"), "geometry"),
    # the explicit scheme has no spectral axisymmetric mechanics (the rotated
    # stencil, the default there, has one)
    (dict(geometry="axisymmetric", scheme="semi-implicit", discretisation="fourier"), "scheme"),
    (dict(shape="pancake", grid=65), "grid"),
    (dict(max_compression=0.7), "max_compression"),
])
def test_bad_plate_input(given, match):
    with pytest.raises((ValueError, TypeError), match=match):
        sc.setups.plate_compression(**{**SMALL, **given})


AXISYMMETRIC = dict(SMALL, geometry="axisymmetric")


def test_sphere_between_plates():
    """The sphere in axial symmetry: forces in nN that grow faster than
    linearly with the compression (Hertz: δ^{3/2}), a Hertz fit with its
    slope, outputs on the half-plane r > 0."""
    ds = sc.setups.plate_compression(**AXISYMMETRIC).execute(progress=False)
    assert ds.rho.dims == ("z", "r") and float(ds.r.min()) > 0
    force, compression = ds.plate_force.values, ds.compression.values
    assert np.all(np.diff(force) > 0) and np.all(ds.step_converged.values == 1)
    assert "plate_force_per_length" not in ds and ds.plate_force.attrs["units"] == "nN"
    secant = force / compression
    assert np.all(np.diff(secant) > 0)   # stiffening, unlike a linear spring
    assert 1.2 < float(ds.log_slope) < 1.6
    assert float(ds.initial_height) == pytest.approx(12.0, abs=0.05)
    assert float(ds.contact_radius) == 6.0 and ds.contact_radius.attrs["units"] == "µm"
    assert ds.cell_volume.attrs["units"] == "µm³"
    # the volume of a nearly incompressible cell (ν = 0.48) changes little
    volume = ds.cell_volume.values
    assert abs(volume[-1] / volume[0] - 1) < 0.02


def test_pancake_is_flat_and_has_the_sphere_volume():
    run = sc.setups.plate_compression(**dict(AXISYMMETRIC, shape="pancake", grid=128,
                                             domain_size=36.0, max_compression=0.05,
                                             nucleus_volume_fraction=0.04))
    assert run.model.grid.shape == (64, 128)
    height = float(run.facts["initial_height"])
    assert height == pytest.approx(2 * 6.0 * 2 ** (-2 / 3), rel=0.01)
    # the same volume as the sphere of R_C with the same diffuse edge
    from spectralcell import shapes

    grid, geometry = run.model.grid, run.model.geometry
    sphere = geometry.integrate(shapes.disk(grid, 6.0, 0.8), grid)
    assert geometry.integrate(run.state.rho, grid) == pytest.approx(sphere, rel=0.02)


def test_figures_of_both_geometries(tmp_path):
    """The default figure draws the (z, r) half-plane mirrored about the axis."""
    from spectralcell.plot import save_figure

    run = sc.setups.plate_compression(**AXISYMMETRIC, max_compression=0.02)
    ds = run.execute(progress=False)
    path = save_figure(ds, tmp_path / "sphere.png")
    assert path.stat().st_size > 10_000
    from spectralcell.plot import field_map

    ax = field_map(ds)
    assert ax.get_xlabel() == "r [µm]" and ax.get_ylabel() == "z [µm]"
    low, high = ax.get_xlim()
    assert low == pytest.approx(-high)   # mirrored: the whole cross-section


def test_cortical_tension_relaxes_the_cell_first():
    """MODEL.md set-up 5: with λ_S > 0 the cell relaxes under the tension
    (it shrinks: the Laplace pressure compresses it) before the plates come;
    the compression is then δ/(2r_C) with 2r_C the relaxed height."""
    plain = sc.setups.plate_compression(**AXISYMMETRIC).execute(progress=False)
    run = sc.setups.plate_compression(**AXISYMMETRIC, surface_tension=0.2, friction=0.04)
    assert run.stage_list()[0].name == "relax" and not run.stage_list()[0].changes
    tense = run.execute(progress=False)
    relaxed = float(tense.initial_height)
    assert relaxed < float(plain.initial_height) - 0.05
    assert "relaxed under tension" in tense.compression.attrs["long_name"]
    assert tense.sizes["compression"] == plain.sizes["compression"]
    assert np.all(np.diff(tense.plate_force.values) > 0)
    assert "retraction_compression" not in tense.dims


def test_second_order_plates_hold_the_surface_at_their_faces(reference):
    """interface_model = "second-order": the surface contact (k = α/w) starts
    at the first face position inside the cell's surface (6.125 µm, still
    off it, is not a step), every step ends at equilibrium, and the cell's
    height H = H₀ − 2R_C·(δ/2R_C) exceeds the gap 2h between the faces only
    by its penetration into them, 0 < H − 2h < 0.1 µm, where the seed's
    excluded volume holds it 0.5–1 µm short of the faces (the reference
    fixture) and compresses it 2.5 times as much at h = 5.75 µm."""
    ds = sc.setups.plate_compression(**SMALL, interface_model="second-order",
                                     discretisation="rotated").execute(progress=False)
    np.testing.assert_allclose(ds.plate_face.values, [5.75, 5.4])
    assert np.all(ds.step_converged.values == 1) and np.all(np.diff(ds.plate_force.values) > 0)
    gap = 2 * ds.plate_face.values

    def height(result):
        return float(result.initial_height) - 12.0 * result.compression.values

    assert np.all((height(ds) - gap > 0) & (height(ds) - gap < 0.1))
    seed_gap = 2 * reference.plate_face.values
    assert np.all((seed_gap - height(reference) > 0.5) & (seed_gap - height(reference) < 1.0))
    seed_at_same_face = float(reference.compression.sel(compression=reference.compression[
        reference.plate_face.values == 5.75]).values[0])
    assert seed_at_same_face > 2.5 * float(ds.compression.values[0])


@pytest.mark.parametrize("constant,converges", [(None, True), (1e9, False)])
def test_plates_step_limit_keeps_the_plate_steps_converging(constant, converges,
                                                            monkeypatch, caplog):
    """The excluded-volume force is explicit: its lagged feedback stalls a
    plate step (a residual that never falls below the tolerance) when Δt
    exceeds about C ξE_C e²/α². A stiff contact (α = 24 kPa, w = 0.8 µm, e =
    0.57 µm: limit 1.1·10⁻³ s) with dt = 0.03 s: with the limit both plate
    steps end at equilibrium, the step never above it; without it (C = 10⁹)
    neither does."""
    from spectralcell.forces import Plates

    if constant is not None:
        monkeypatch.setattr(Plates, "step_constant", constant)
    run = sc.setups.plate_compression(**dict(AXISYMMETRIC, plate_clearance=0.2),
                                      excluded_volume=24.0, dt=0.03, max_compression=0.06,
                                      step_duration=3.0)
    limit = run.model.step_limit()
    with caplog.at_level("WARNING"):
        ds = run.execute(progress=False)
    converged = ds.step_converged.values
    assert converged.size == 2
    if converges:
        edge = 0.8 * np.sqrt(0.625 / 1.25)
        assert limit == pytest.approx(500 * 0.004 * 1.0 * edge ** 2 / 24.0 ** 2)
        assert np.all(converged == 1) and ds.dt.values.max() <= limit * (1 + 1e-12)
        warnings = [r.getMessage() for r in caplog.records if "limited to" in r.getMessage()]
        assert len(warnings) == 1 and "plates (C ξE_C e²/α², C = 500)" in warnings[0]
    else:
        assert not np.any(converged == 1)


def test_speed_floor_ends_the_steps_before_contact_and_keeps_the_curve():
    """Before the plates touch the cell they reach it with the tails of both
    edges only: the drive b is a vanishing fraction of the last step's, and
    the relative test ‖ρr‖ ≤ tol ‖ρb‖ asks for a stillness the diffuse
    contact reaches slowly. With ``equilibrium_speed_floor`` v_f the drive's norm is at
    least ξ v_f ‖ρ‖ (scipy's max(rtol‖b‖, atol)): the first step ends in a
    fraction of the steps, the forces in contact stay where they were."""
    case = dict(AXISYMMETRIC, grid=96, interface_width=0.5, plate_clearance=1.5,
                max_compression=0.02)
    plain, floored = (sc.setups.plate_compression(**case, equilibrium_speed_floor=v)
                      for v in (0.0, 0.1))
    assert plain.stepper.numerics.equilibrium_speed_floor == 0.0
    # the set-up's own default is the floor
    assert sc.setups.plate_compression(**AXISYMMETRIC).stepper.numerics \
        .equilibrium_speed_floor == 0.1
    # the floored norm, on the initial state (plates off the cell)
    state = floored.state
    model, stepper = floored.model, floored.stepper
    fields = model.fields(state.rho, state.psi)
    mechanics = model.mechanics(fields)
    u_hat = model.fft.forward(state.displacement)
    _, r_plain, b_plain = plain.stepper.force_residual(state.displacement, u_hat, fields,
                                                        mechanics)
    _, r_floor, b_floor = stepper.force_residual(state.displacement, u_hat, fields, mechanics)
    floor_sq = (model.cell.friction * 0.1) ** 2 * float(np.sum(state.rho ** 2))
    assert b_plain < 1e-3 * floor_sq and r_floor == r_plain
    assert b_floor == pytest.approx(floor_sq, rel=1e-12)
    runs = [run.execute(progress=False) for run in (plain, floored)]
    first = [int(np.sum(ds.stage.values == 0)) for ds in runs]
    assert first[1] < 0.3 * first[0]
    for ds in runs:
        assert np.all(ds.step_converged.values == 1)
    force = [ds.plate_force.values for ds in runs]
    touching = force[0] > 0.01 * force[0].max()
    np.testing.assert_allclose(force[1][touching], force[0][touching], rtol=1e-3)
    np.testing.assert_allclose(runs[1].compression.values, runs[0].compression.values,
                               atol=1e-4)
