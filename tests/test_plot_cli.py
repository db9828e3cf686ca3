"""Figures (spectralcell.plot) from small real results, and the CLI's plot,
info and --help: the drawn data must be the dataset's, labels must carry
units, the snapshot chosen must be the nearest, errors must list what is
valid."""

import json
import re

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402

import spectralcell as sc  # noqa: E402
from spectralcell import cli, fits, plot  # noqa: E402
from spectralcell.results import open_result  # noqa: E402
from spectralcell.streaming import Schedule  # noqa: E402
from spectralcell.setups.adhesion_failure import relaxation_curve  # noqa: E402
from spectralcell.setups.plate_compression import force_compression  # noqa: E402

SMALL = {
    "adhered-disk": dict(grid=64, domain_size=24.0, cell_radius=6.0, interface_width=0.8,
                         t_end=0.3, dt=0.01, scheme="semi-implicit"),
    "adhesion-pattern": dict(grid=96, domain_width=40.0, cell_width=24.0, cell_height=9.0,
                             nucleus_radius=2.4, interface_width=1.0),
    "adhesion-failure": dict(grid=64, domain_size=28.0, hexagon_edge=8.0, nucleus_radius=3.0,
                             interface_width=1.0),
    "plate-compression": dict(grid=64, domain_size=24.0, cell_radius=6.0, interface_width=0.8,
                              plate_clearance=0.5, geometry="plane-strain",
                              error_tolerance=0.0, equilibrium_tolerance=5e-3),
    "viscoelastic-compression": dict(grid=64, domain_size=24.0, cell_radius=6.0,
                                     interface_width=0.8, plate_clearance=0.5,
                                     geometry="plane-strain", max_compression=0.06,
                                     plate_velocity=2.5),
    "micropipette": dict(grid=80, domain_size=40.0, cell_radius=10.0, interface_width=1.0,
                         bead_radius=3.0, error_tolerance=0.0, pressure_ratio=0.1),
}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """The four set-ups run small once, streamed to files (with snapshots)."""
    folder = tmp_path_factory.mktemp("results")
    paths = {}
    for name, parameters in SMALL.items():
        path = folder / f"{name}.nc"
        sc.setups.get(name)(**parameters).execute(progress=False, out=path,
                                                  snapshots=Schedule(steps=15))
        paths[name] = path
    return paths


@pytest.fixture(scope="module")
def results(files):
    out = {}
    for name, path in files.items():
        with xr.open_dataset(path) as ds:
            out[name] = ds.load()
    return out


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def synthetic_sweep(third=False, sweep_attr="list"):
    """τ_R on (stiffness_ratio, friction[, poisson_ratio]) with a known formula."""
    ratio = np.array([1.0, 2.0, 10.0])
    friction = np.array([0.002, 0.004, 0.008])
    tau = 40 * friction[None, :] * (1 + 0.1 * np.log(ratio)[:, None])
    dims = ("stiffness_ratio", "friction")
    ds = xr.Dataset(
        {"relaxation_time": (dims, tau, {"units": "s", "long_name": "τ_R of the fit"}),
         "steps": (dims, np.full(tau.shape, 100), {"units": "1", "long_name": "steps"}),
         "mean_displacement": (dims + ("time_index",), np.zeros(tau.shape + (4,)),
                               {"units": "µm", "long_name": "⟨|u|⟩"}),
         "point_status": (dims, np.full(tau.shape, "done"))},
        coords={"stiffness_ratio": ("stiffness_ratio", ratio, {"units": "1"}),
                "friction": ("friction", friction,
                             {"units": "nN·s/µm³", "long_name": "friction ξ"})},
        attrs={"title": "a sweep", "setup": "adhesion-failure"})
    swept = list(dims)
    if third:
        ds = ds.expand_dims(poisson_ratio=[0.3, 0.5], axis=2)
        ds = ds.assign(relaxation_time=ds.relaxation_time * (1 + ds.poisson_ratio))
        swept.append("poisson_ratio")
    if sweep_attr == "list":
        ds.attrs["sweep"] = json.dumps({"setup": "adhesion-failure", "swept": swept})
    elif sweep_attr == "dict":   # as spectralcell.sweeps writes it (sorted keys)
        ds.attrs["sweep"] = json.dumps({"setup": "adhesion-failure", "swept": {
            name: ds[name].values.tolist() for name in swept}}, sort_keys=True)
    return ds


# -- field maps --------------------------------------------------------------------


def test_field_map_data_contours_and_colour_bar_units(results):
    ds = results["adhered-disk"]
    ax = plot.field_map(ds, "stress_trace")
    mesh = ax.collections[0]
    np.testing.assert_array_equal(np.asarray(mesh.get_array()).reshape(ds.stress_trace.shape),
                                  ds.stress_trace.values)
    assert "[nN/µm]" in mesh.colorbar.ax.get_ylabel()
    assert len(ax.collections) >= 3          # the map and the ρ = ½, ψ = ½ contours
    assert ax.get_xlabel() == "x [µm]" and ax.get_ylabel() == "y [µm]"
    # tr Σ of the disk is one-signed (>= 0): a sequential map from 0 to its
    # largest value, not a symmetric diverging one (issue 20, item 5)
    low, high = mesh.get_clim()
    assert low == 0 and high == pytest.approx(float(ds.stress_trace.max()))
    assert mesh.get_cmap().name == "YlOrRd"


def test_two_signed_field_map_is_diverging_about_zero(results):
    ds = results["adhered-disk"]
    ax = plot.field_map(ds, "u_x")
    mesh = ax.collections[0]
    low, high = mesh.get_clim()
    assert low == -high and high == pytest.approx(float(abs(ds.u_x).max()))   # white at 0
    assert mesh.get_cmap().name == "RdBu_r"


@pytest.mark.parametrize("values, limits, cmap", [
    (np.array([0.0, 0.96, 1.95]), (0.0, 1.95), "YlOrRd"),
    (np.array([-0.01, 0.96, 1.95]), (0.0, 1.95), "YlOrRd"),     # tails clipped
    (np.array([-2.0, -0.5, 0.0]), (-2.0, 0.0), "YlGnBu_r"),
    (np.array([-2.0, 0.5, 1.0]), (-2.0, 2.0), "RdBu_r"),
])
def test_colour_scale_sequential_for_one_signed_fields(values, limits, cmap):
    got_limits, got_cmap, _ = plot.colour_scale(values)
    assert got_limits == limits and got_cmap == cmap


def test_labels_are_one_line_with_their_unit():
    long = xr.DataArray([1.0], attrs={
        "units": "µm", "long_name": "aspiration length L_p: height of the tip of the ρ = ½ "
                                    "contour on the axis above the pipette's mouth z_m"})
    assert plot.label(long) == "aspiration length L_p [µm]"
    wrapped = plot.label(xr.DataArray([1.0], attrs={"units": "nN·s / µm³", "long_name": "x " * 30}),
                         width=20)
    assert "[nN·s\N{NO-BREAK SPACE}/\N{NO-BREAK SPACE}µm³]" in wrapped.splitlines()[-1]


def test_disk_figure_draws_u_r_inside_the_cell_only(results):
    ds = results["adhered-disk"]
    fig = plot.figure(ds)
    r_c = float(ds.equilibrium_cell_radius)
    for line in fig.axes[0].lines:
        x, y = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
        assert np.all(np.isnan(y[x > 1.0])) and np.isfinite(y[x <= 1.0]).any()
    assert fig.axes[0].get_xlabel() == "r / r_C"
    assert np.allclose(fig.axes[0].lines[0].get_xdata(), ds.radius.values / r_c)


def test_figures_have_one_line_axis_labels_and_no_overlaps(results):
    for setup, ds in results.items():
        fig = plot.figure(ds)
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        boxes = []
        for ax in fig.axes:
            for text in (ax.xaxis.label, ax.yaxis.label):
                assert "\n" not in text.get_text(), (setup, text.get_text())
                if text.get_text():
                    boxes.append((text.get_text(), text.get_window_extent(renderer)))
        for legend in fig.legends + [ax.get_legend() for ax in fig.axes if ax.get_legend()]:
            box = legend.get_window_extent(renderer)
            for name, other in boxes:
                assert not box.overlaps(other), (setup, name)


def test_field_map_shows_the_nearest_snapshot(results):
    ds = results["adhesion-failure"]
    times = ds.snapshot_time.values
    assert times.size >= 3
    k = times.size // 2
    asked = times[k] + 0.4 * (times[k + 1] - times[k])   # nearer to k than to k + 1
    ax = plot.field_map(ds, "u_x", time=asked)
    shown = np.asarray(ax.collections[0].get_array()).reshape(ds.u_x.shape)
    np.testing.assert_array_equal(shown, ds.u_x_snapshot.isel(snapshot=k).values)
    assert not np.array_equal(shown, ds.u_x.values)
    assert f"t = {times[k]:.4g} s" in ax.get_title()
    assert plot.snapshot_index(ds, asked) == k
    before = times[k] - 0.3 * (times[k] - times[k - 1])   # nearer to k than to k − 1
    ax = plot.field_map(ds, "u_x", time=before)
    np.testing.assert_array_equal(np.asarray(ax.collections[0].get_array()).reshape(ds.u_x.shape),
                                  ds.u_x_snapshot.isel(snapshot=k).values)
    with pytest.raises(ValueError, match="outside the snapshots' range"):
        plot.field_map(ds, "u_x", time=times.max() + 10.0)
    with pytest.raises(ValueError, match="fields with snapshots: rho, psi, u_x, u_y"):
        plot.field_map(ds, "stress_trace", time=asked)


def test_field_map_without_snapshots_or_final_fields(results):
    disk = results["adhered-disk"]
    disk = disk.drop_vars([v for v in disk.variables if "snapshot" in disk[v].dims])
    with pytest.raises(ValueError, match="no snapshots"):
        plot.field_map(disk, "rho", time=0.0)
    # a run still streaming has only snapshots: its last one is shown
    ds = results["adhesion-failure"]
    streaming = ds.drop_vars(["rho", "psi", "u_x", "u_y", "stress_trace"])
    ax = plot.field_map(streaming, "u_y")
    np.testing.assert_array_equal(np.asarray(ax.collections[0].get_array()).reshape(ds.u_y.shape),
                                  ds.u_y_snapshot.values[-1])
    assert f"snapshot {ds.sizes['snapshot']} of {ds.sizes['snapshot']}" in ax.get_title()


def test_axisymmetric_map_is_mirrored_about_the_axis():
    r = np.linspace(0.25, 7.75, 16)
    z = np.linspace(-8, 7, 16)
    rr, zz = np.meshgrid(r, z)
    body = (np.hypot(rr, zz) < 5).astype(float)
    ds = xr.Dataset({"rho": (("z", "r"), body), "psi": (("z", "r"), 0 * body),
                     "stress_trace": (("z", "r"), -rr * body,
                                      {"units": "kPa", "long_name": "tr Σ"})},
                    coords={"z": ("z", z, {"units": "µm"}), "r": ("r", r, {"units": "µm"})})
    ax = plot.field_map(ds)
    shown = np.asarray(ax.collections[0].get_array()).reshape(16, 32)
    np.testing.assert_array_equal(shown[:, 16:], ds.stress_trace.values)
    np.testing.assert_array_equal(shown[:, :16], ds.stress_trace.values[:, ::-1])
    assert "[kPa]" in ax.collections[0].colorbar.ax.get_ylabel()


# -- profiles, time series, curves -----------------------------------------------------


def test_radial_profile_with_the_analytic_solution(results):
    ds = results["adhered-disk"]
    ax = plot.profile(ds, "u_r_profile")
    simulation, analytic = ax.lines[:2]
    np.testing.assert_array_equal(simulation.get_xdata(), ds.radius.values)
    np.testing.assert_array_equal(simulation.get_ydata(), ds.u_r_profile.values)
    np.testing.assert_array_equal(analytic.get_ydata(), ds.u_r_analytic.values)
    assert "[µm]" in ax.get_xlabel() and "[µm]" in ax.get_ylabel()


def test_centerline_profile(results):
    ds = results["adhesion-pattern"]
    fig = plot.variable_figure(ds, "stress_trace_centerline")
    ax = fig.axes[0]
    np.testing.assert_array_equal(ax.lines[0].get_xdata(), ds.x.values)
    np.testing.assert_array_equal(ax.lines[0].get_ydata(), ds.stress_trace_centerline.values)
    assert "tr Σ along y = 0 [nN/µm]" == ax.get_ylabel()


def test_time_series(results):
    ds = results["adhesion-failure"]
    fig = plot.variable_figure(ds, "nucleus_mean_stress")
    line = fig.axes[0].lines[0]
    np.testing.assert_array_equal(line.get_xdata(), ds.time.values)
    np.testing.assert_array_equal(line.get_ydata(), ds.nucleus_mean_stress.values)
    assert fig.axes[0].get_xlabel() == "time [s]"
    assert "[nN/µm]" in fig.axes[0].get_ylabel()


def test_relaxation_with_its_kelvin_voigt_fit(results):
    ds = results["adhesion-failure"]
    ax = relaxation_curve(ds)
    data, fit = ax.lines[:2]
    after = ds.stage.values == 1
    np.testing.assert_allclose(data.get_xdata()[1:], ds.time.values[after] - float(ds.removal_time))
    np.testing.assert_array_equal(data.get_ydata()[1:], ds.mean_displacement_change.values[after])
    expected = fits.kelvin_voigt(fit.get_xdata(), float(ds.plateau), float(ds.relaxation_time))
    np.testing.assert_allclose(fit.get_ydata(), expected)
    assert f"{float(ds.relaxation_time):.3g} s" in fit.get_label()
    assert "[µm]" in ax.get_ylabel() and "[s]" in ax.get_xlabel()


def test_force_compression_with_the_cylinder_law(results):
    ds = results["plate-compression"]
    ax = force_compression(ds)
    points, fit = ax.lines[:2]
    np.testing.assert_array_equal(points.get_xdata(), ds.compression.values)
    np.testing.assert_array_equal(points.get_ydata(), ds.plate_force.values)
    # the drawn law: δ = a (F/L) ln(B/sqrt(F/L)) with E_eff = 4(1 − ν²)/(π a)
    nu, radius = 0.48, SMALL["plate-compression"]["cell_radius"]
    prefactor = 4 * (1 - nu ** 2) / (np.pi * float(ds.effective_modulus))
    per_length = fit.get_ydata() / float(ds.cylinder_length)
    delta = fits.cylinder_compression(per_length, prefactor, float(ds.contact_law_scale))
    np.testing.assert_allclose(fit.get_xdata() * 2 * radius, delta, rtol=1e-10)
    assert "E_eff" in fit.get_label() and "[nN]" in ax.get_ylabel()


def test_hertz_curve_of_the_sphere():
    """The Hertz law drawn for an axisymmetric result (synthetic: exact Hertz data),
    with the contact radius of the result (a pancake's poles: 2.5 R_C here)."""
    radius, nu, modulus = 6.0, 0.48, 1.5
    contact_radius = 2.5 * radius
    compression = np.array([0.03, 0.06, 0.09])
    force = fits.hertz_force(2 * radius * compression, contact_radius, modulus / (1 - nu ** 2))
    ds = xr.Dataset({"plate_force": ("compression", force, {"units": "nN",
                                                            "long_name": "plate force"}),
                     "effective_modulus": ((), modulus, {"units": "kPa"}),
                     "contact_radius": ((), contact_radius, {"units": "µm"})},
                    coords={"compression": ("compression", compression, {"units": "1"})},
                    attrs={"geometry": "axisymmetric",
                           "contact_fit": "Hertz: ..., E_eff = ...",
                           "parameters": json.dumps({"setup": {"cell_radius": radius,
                                                               "poisson_ratio": nu}})})
    ax = force_compression(ds)
    fit = ax.lines[1]
    np.testing.assert_allclose(np.interp(compression, fit.get_xdata(), fit.get_ydata()), force,
                               rtol=1e-3)


# -- sweeps ------------------------------------------------------------------------


@pytest.mark.parametrize("sweep_attr", ["list", "dict", None])
def test_sweep_summary_one_line_per_other_value(sweep_attr):
    ds = synthetic_sweep(sweep_attr=sweep_attr)
    if sweep_attr is None:
        ds = ds[["relaxation_time"]]   # no sweep attribute: the variable's dims are swept
    ax = plot.sweep_summary(ds, "relaxation_time")
    assert len(ax.lines) == 3
    for line, friction in zip(ax.lines, ds.friction.values):
        np.testing.assert_array_equal(line.get_xdata(), ds.stiffness_ratio.values)
        np.testing.assert_array_equal(line.get_ydata(),
                                      ds.relaxation_time.sel(friction=friction).values)
        assert f"friction = {friction:g} nN·s/µm³" == line.get_label()
    assert ax.get_ylabel() == "τ_R of the fit [s]"
    ax = plot.sweep_summary(ds, "relaxation_time", x="friction")
    assert len(ax.lines) == 3 and ax.get_xlabel() == "friction ξ [nN·s/µm³]"
    np.testing.assert_array_equal(ax.lines[2].get_ydata(),
                                  ds.relaxation_time.sel(stiffness_ratio=10.0).values)


def test_sweep_summary_of_three_parameters_and_errors():
    ds = synthetic_sweep(third=True)
    ax = plot.sweep_summary(ds, "relaxation_time")
    assert len(ax.lines) == 6   # 3 frictions × 2 Poisson ratios
    labels = [line.get_label() for line in ax.lines]
    assert "friction = 0.008 nN·s/µm³, poisson_ratio = 0.3" in labels
    line = ax.lines[labels.index("friction = 0.008 nN·s/µm³, poisson_ratio = 0.3")]
    np.testing.assert_allclose(line.get_ydata(), ds.relaxation_time.sel(
        friction=0.008, poisson_ratio=0.3).values)
    ds["relaxation_time_error"] = 0.05 * ds.relaxation_time
    ax = plot.sweep_summary(ds, "relaxation_time", x="friction")
    assert len(ax.containers) == 6          # error bars, one set per line
    with pytest.raises(ValueError, match="valid: stiffness_ratio, friction, poisson_ratio"):
        plot.sweep_summary(ds, "relaxation_time", x="grid")


def test_sweep_summary_joins_the_points_in_the_order_of_x():
    """Values swept out of order (--param friction=0.008,0.002,0.004): each
    line runs along x, and its errors stay with their points."""
    ds = synthetic_sweep().isel(friction=[2, 0, 1])
    ds["relaxation_time_error"] = 0.01 * ds.relaxation_time
    ax = plot.sweep_summary(ds, "relaxation_time", x="friction")
    assert len(ax.containers) == 3
    for container, ratio in zip(ax.containers, ds.stiffness_ratio.values):
        line, _, (bars,) = container.lines
        expected = ds.relaxation_time.sel(stiffness_ratio=ratio,
                                          friction=[0.002, 0.004, 0.008]).values
        np.testing.assert_array_equal(line.get_xdata(), [0.002, 0.004, 0.008])
        np.testing.assert_array_equal(line.get_ydata(), expected)
        np.testing.assert_allclose([s[1, 1] - s[0, 1] for s in bars.get_segments()],
                                   0.02 * expected)   # each error bar at its point


def test_sweep_summary_of_one_swept_parameter():
    ds = synthetic_sweep(sweep_attr="dict").isel(friction=1, drop=True)
    ds.attrs["sweep"] = json.dumps({"setup": "adhesion-failure",
                                    "swept": {"stiffness_ratio": [1.0, 2.0, 10.0]}})
    assert plot.swept_dims(ds) == ["stiffness_ratio"]
    fig = plot.figure(ds)
    (line,) = fig.axes[0].lines
    np.testing.assert_array_equal(line.get_ydata(), ds.relaxation_time.values)
    assert fig.axes[0].get_legend() is None


def test_sweep_summary_refuses_what_is_not_a_scalar_result():
    ds = synthetic_sweep()
    with pytest.raises(ValueError, match="sweep results: relaxation_time, steps$"):
        plot.sweep_summary(ds, "mean_displacement")
    with pytest.raises(ValueError, match="not numeric"):
        plot.sweep_summary(ds, "point_status")


def test_sweep_figure_shows_the_headline_scalar():
    ds = synthetic_sweep()
    fig = plot.figure(ds)      # a sweep (it also has a setup attribute)
    assert fig.axes[0].get_ylabel() == "τ_R of the fit [s]"
    assert len(fig.axes[0].lines) == 3


# -- standard figures --------------------------------------------------------------


@pytest.mark.parametrize("setup,panels", [("adhered-disk", 3), ("adhesion-pattern", 2),
                                          ("adhesion-failure", 2), ("plate-compression", 2),
                                          ("viscoelastic-compression", 2),
                                          ("micropipette", 2)])
def test_standard_figure_of_each_setup(results, setup, panels, tmp_path):
    assert all(plot.setup_figure(name) is not None for name in SMALL)
    assert plot.setup_figure("no-such-setup") is None
    ds = results[setup]
    fig = plot.figure(ds)
    axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(axes) == panels
    for ax in axes:        # no empty panel, labelled axes
        assert ax.lines or ax.collections
        assert ax.get_xlabel() and ax.get_ylabel()
    assert fig._suptitle.get_text() == ds.attrs["title"]
    path = plot.save_figure(ds, tmp_path / "f.png")
    assert path.stat().st_size > 10_000


def test_standard_figure_of_a_running_file(results):
    ds = results["plate-compression"]
    running = ds.drop_vars(["rho", "psi", "u_x", "u_y", "stress_trace", "plate_force"])
    running.attrs["status"] = "running"
    fig = plot.figure(running)
    assert "(running)" in fig._suptitle.get_text()
    axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert len(axes) == 2 and "snapshot" in axes[0].get_title()
    np.testing.assert_array_equal(axes[1].lines[0].get_ydata(), ds.mean_displacement.values)


# -- the command line --------------------------------------------------------------


def test_cli_plot_standard_figure_and_overwrite(files, tmp_path, capsys):
    source = tmp_path / "failure.nc"
    source.write_bytes(files["adhesion-failure"].read_bytes())
    assert cli.main(["plot", str(source)]) == 0
    png = source.with_suffix(".png")
    assert png.stat().st_size > 10_000 and str(png) in capsys.readouterr().out
    before = png.stat().st_mtime_ns
    assert cli.main(["plot", str(source)]) == 2
    assert "--overwrite" in capsys.readouterr().err and png.stat().st_mtime_ns == before
    assert cli.main(["plot", str(source), "--overwrite"]) == 0


def test_cli_plot_variables(files, tmp_path, capsys):
    source = files["adhesion-failure"]
    with xr.open_dataset(source) as ds:
        times = ds.snapshot_time.values
    out = tmp_path / "map.png"
    assert cli.main(["plot", str(source), "--var", "rho", "--time", f"{times[1]:.6g}",
                     "--out", str(out)]) == 0
    assert out.stat().st_size > 5_000
    for var in ("mean_displacement_change", "stress_trace", "cell_volume"):
        out = tmp_path / f"{var}.png"
        assert cli.main(["plot", str(source), "--var", var, "--out", str(out)]) == 0, var
        assert out.exists()
    out = tmp_path / "curve.png"
    assert cli.main(["plot", str(files["plate-compression"]), "--var", "plate_force",
                     "--out", str(out)]) == 0 and out.exists()


def test_cli_plot_default_name_with_var(files, tmp_path):
    source = tmp_path / "disk.nc"
    source.write_bytes(files["adhered-disk"].read_bytes())
    assert cli.main(["plot", str(source), "--var", "u_r_profile"]) == 0
    assert (tmp_path / "disk_u_r_profile.png").exists()
    assert cli.main(["plot", str(source), "--var", "rho", "--time", "0"]) == 0
    assert (tmp_path / "disk_rho_t0.png").exists()


@pytest.mark.parametrize("extra,match", [
    (["--var", "nope"], r"no variable 'nope'.*variables to plot: rho, psi, .*"
                        r"mean_displacement_change"),
    (["--var", "relaxation_time"], r"is a scalar \(.* s\).*variables to plot: rho"),
    (["--var", "u_x", "--time", "1e6"], r"outside the snapshots' range 0 … .* s"),
    (["--var", "stress_trace", "--time", "0"], r"fields with snapshots: rho, psi, u_x, u_y"),
    (["--var", "cell_volume", "--time", "0"], r"not a field \(fields: rho, psi"),
    (["--time", "0"], r"--time needs --var"),
])
def test_cli_plot_errors_list_what_is_valid(files, tmp_path, extra, match, capsys):
    argv = ["plot", str(files["adhesion-failure"]), "--out", str(tmp_path / "x.png"), *extra]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and re.search(match, err), err
    assert not (tmp_path / "x.png").exists()


def test_cli_plot_unreadable_or_missing_files(tmp_path, capsys):
    assert cli.main(["plot", str(tmp_path / "none.nc")]) == 2
    assert "no such file" in capsys.readouterr().err
    junk = tmp_path / "junk.nc"
    junk.write_text("not netCDF")
    assert cli.main(["info", str(junk)]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_cli_plot_to_a_folder_that_does_not_exist(files, tmp_path, capsys):
    assert cli.main(["plot", str(files["adhered-disk"]), "--out",
                     str(tmp_path / "none" / "x.png")]) == 2   # checked first (issue 20, item 2)
    err = capsys.readouterr().err
    assert "does not exist" in err and "Traceback" not in err
    assert not (tmp_path / "none").exists()


def test_cli_plot_a_sweep(tmp_path, capsys):
    path = tmp_path / "sweep.nc"
    synthetic_sweep(sweep_attr="dict").to_netcdf(path)
    assert cli.main(["plot", str(path)]) == 0 and path.with_suffix(".png").exists()
    assert cli.main(["plot", str(path), "--var", "relaxation_time", "--out",
                     str(tmp_path / "tau.png")]) == 0
    assert cli.main(["plot", str(path), "--var", "mean_displacement", "--out",
                     str(tmp_path / "u.png")]) == 2
    assert "variables to plot: relaxation_time, steps" in capsys.readouterr().err
    assert cli.main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "friction = 0.002, 0.004, 0.008 nN·s/µm³" in out and "(sweep)" in out


def test_cli_info(files, capsys):
    assert cli.main(["info", str(files["adhesion-failure"])]) == 0
    out = capsys.readouterr().out
    with xr.open_dataset(files["adhesion-failure"]) as ds:
        count, last = ds.sizes["snapshot"], float(ds.time.max())
        title = ds.attrs["title"]
    assert "set-up:     adhesion-failure" in out and title in out
    assert "status:     completed" in out and "geometry:   plane-stress" in out
    assert f"snapshots:  {count}, t = 0 … {last:g} s" in out
    assert "friction = 0.004 nN·s/µm³" in out and "hexagon_edge = 8 µm" in out
    assert re.search(r"relaxation_time +=.* s +τ_R of the Kelvin–Voigt fit", out)
    assert re.search(r"mean_displacement_change +\(time\) +µm +⟨\|u\|⟩ minus", out)
    assert re.search(r"u_x_snapshot +\(snapshot, y, x\) +µm", out)


def test_cli_info_of_a_file_being_written(files, tmp_path, capsys):
    with xr.open_dataset(files["adhered-disk"]) as ds:
        streaming = ds.load().drop_vars(["rho", "psi", "u_x", "u_y", "stress_trace"])
    streaming.attrs["status"] = "running"
    path = tmp_path / "live.nc"
    streaming.to_netcdf(path)
    assert cli.main(["info", str(path)]) == 0
    assert "status:     running (a run is streaming to this file" in capsys.readouterr().out
    assert cli.main(["plot", str(path)]) == 0 and path.with_suffix(".png").exists()


def test_cli_reads_a_file_with_a_half_written_record(tmp_path, capsys):
    """A run appends a record's series one by one and a snapshot's fields
    before its time; what is not written yet reads as netCDF's fill value
    (9.97e36), which info and plot must leave out, not show."""
    import netCDF4

    from spectralcell.streaming import ResultStream

    path = tmp_path / "live.nc"
    axis = (np.arange(8.0) - 4, {"units": "µm", "long_name": "x"})
    stream = ResultStream.create(
        path, coords={"y": axis, "x": axis}, mirror=False,
        field_names={"rho": ("cell phase field ρ", "1"), "psi": ("nucleus phase field ψ", "1")},
        series={"mean_displacement": ("µm", "⟨|u|⟩"), "cell_volume": ("µm²", "cell area")},
        attrs={"title": "live", "setup": "adhered-disk"})
    disk = np.zeros((8, 8))
    disk[2:6, 2:6] = 1.0
    stream.append([{"time": t, "mean_displacement": t, "cell_volume": 16.0} for t in (0.1, 0.2)],
                  [(0.0, {"rho": disk, "psi": 0 * disk}), (0.2, {"rho": disk, "psi": 0 * disk})])
    with netCDF4.Dataset(path, "a") as nc:      # the next record and snapshot, half written
        nc["time"][2], nc["mean_displacement"][2] = 0.3, 0.3
        nc["rho_snapshot"][2] = disk
    assert cli.main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "0.1 … 0.2 s, 2 records" in out and "snapshots:  2, t = 0 … 0.2 s" in out, out
    with open_result(path) as ds:
        assert ds.sizes["time"] == 2 and ds.sizes["snapshot"] == 2
        assert float(ds.cell_volume.max()) == 16.0
    assert cli.main(["plot", str(path), "--var", "psi"]) == 0
    assert cli.main(["plot", str(path)]) == 0


def test_every_command_has_help(capsys):
    parser = cli.build_parser()
    commands = next(a for a in parser._actions if a.dest == "command").choices
    assert {"list", "run", "resume", "plot", "info"} <= set(commands)
    for name in commands:
        with pytest.raises(SystemExit) as exit_info:
            cli.main([name, "--help"])
        assert exit_info.value.code == 0
        out = capsys.readouterr().out
        assert out.startswith(f"usage: spectralcell {name}"), name
        assert "options:" in out or "optional arguments:" in out


@pytest.mark.parametrize("argv,match", [
    (["run", "nope"], r"unknown set-up 'nope'; valid: adhered-disk, adhesion-failure, "
                      r"adhesion-pattern, micropipette, plate-compression"),
    (["list", "nope"], r"valid: adhered-disk"),
    (["run", "adhered-disk", "--set", "nope=1"], r"valid: .*stiffness_ratio"),
    (["run", "plate-compression", "--set", "geometry=round"],
     r"not one of \['axisymmetric', 'plane-strain'\]"),
    (["run", "adhered-disk", "--set", "scheme=explicit"], r"semi-implicit.*implicit-pcg"),
    (["run", "adhered-disk", "--set", "grid=abc"], r"16 <= grid <= 8192"),
    (["run", "adhered-disk", "--set", "friction=fast"], r"friction > 0 nN·s/µm³"),
])
def test_cli_errors_list_what_is_valid(argv, match, capsys, tmp_path):
    assert cli.main(argv + ["--out", str(tmp_path / "x.nc")] if argv[0] == "run" else argv) == 2
    err = capsys.readouterr().err
    assert re.search(match, err), err


@pytest.mark.faults
@pytest.mark.parametrize("setup", sorted(SMALL))
@pytest.mark.parametrize("assignment, name", [("stiffness_ratio=1e308", "stiffness_ratio"),
                                              ("stiffness_ratio=1001", "stiffness_ratio")])
def test_cli_unbounded_ratios_refused_with_their_range(ledger, setup, assignment, name, capsys,
                                                        tmp_path, monkeypatch):
    """A ratio far beyond physics is refused before the first step, naming the
    parameter and its range (issue 20: it used to fail at step 1 with numpy
    warnings)."""
    monkeypatch.chdir(tmp_path)
    ledger.bad_input()
    assert cli.main(["run", setup, "--set", assignment, "--grid", "64"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and f"< {name} <= 1000" in err, err
    assert not any(tmp_path.iterdir())


@pytest.mark.faults
def test_cli_wall_factor_bounded(ledger, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ledger.bad_input()
    assert cli.main(["run", "micropipette", "--set", "wall_factor=1e300"]) == 2
    assert "0.0 < wall_factor <= 10" in capsys.readouterr().err
