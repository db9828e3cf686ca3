"""Matplotlib figures drawn from result datasets (never from a model).

Every function here reads an :class:`xarray.Dataset` as the set-ups and
:mod:`spectralcell.sweeps` write it (or as read back from its netCDF file,
also while a run is still streaming to it) and labels its axes from the
variables' ``long_name`` and ``units`` attributes.

* :func:`field_map`: a field on ``(y, x)`` or ``(z, r)`` with the ρ = ½ and
  ψ = ½ contours and a colour bar, the final state or a snapshot
  (:func:`snapshot`);
* :func:`time_series`, :func:`profile`: a variable against time or against
  its own coordinate (radial and centre-line profiles);
* :func:`relaxation_curve`: the adhesion-failure relaxation with its
  Kelvin–Voigt fit; :func:`force_compression`: the plate-compression curve
  with its Hertz or cylinder-law fit;
* :func:`sweep_summary`: a scalar of a parameter sweep against one swept
  parameter, one line per value of the others;
* :func:`figure` / :func:`save_figure`: the standard figure of a result
  (``FIGURES``, by set-up) or of a sweep; :func:`variable_figure`: the
  figure of one variable (``spectralcell plot --var``).
"""

from __future__ import annotations

import itertools
import json
import textwrap

import numpy as np

from . import shapes

#: the scalars a sweep's standard figure shows, the first present
HEADLINE_SCALARS = ("effective_modulus", "relaxation_time", "edge_displacement_error",
                    "invagination_depth_top", "invagination_depth_left",
                    "invagination_depth_right", "invagination_depth_bottom")

#: profile variables drawn together with a reference curve on the same coordinate
REFERENCE_CURVES = {"u_r_profile": "u_r_analytic", "stress_trace_profile": "stress_trace_analytic"}


def _pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps") and \
            not matplotlib.is_interactive():
        try:
            matplotlib.use("Agg")
        except Exception:  # pragma: no cover - backend already fixed by the user
            pass
    import matplotlib.pyplot as plt

    return plt


# -- labels and dataset structure -----------------------------------------------------


def label(variable, width=48) -> str:
    """Axis label ``long_name [units]`` of a variable (no unit when it is
    dimensionless, ``"1"``), wrapped to lines of ``width`` characters."""
    name = variable.attrs.get("long_name", variable.name)
    unit = variable.attrs.get("units", "")
    text = str(name) if unit in ("", "1", None) else f"{name} [{unit}]"
    return textwrap.fill(text, width) if width else text


def _parameters(ds) -> dict:
    from .io import parameters_of

    try:
        return parameters_of(ds)
    except (TypeError, ValueError):   # not recorded (a dataset made by hand)
        return {}


def _stress_scale(ds):
    """σ0 d of the set-up (None when σ0 = 0 or not recorded)."""
    p = _parameters(ds)
    sigma = p.get("setup", {}).get("active_stress")
    thickness = p.get("cell", {}).get("thickness", 1.0)
    return sigma * thickness if sigma else None


def sweep_info(ds) -> dict:
    """The ``sweep`` attribute of a sweep dataset (``{}`` for a single run)."""
    info = ds.attrs.get("sweep")
    if info is None:
        return {}
    if isinstance(info, str):
        try:
            info = json.loads(info)
        except ValueError:
            return {}
    return info if isinstance(info, dict) else {}


def swept_dims(ds) -> list[str]:
    """The swept-parameter dimensions of a sweep dataset (named by its
    ``sweep`` attribute, a list or a ``{name: values}`` dict), in the order
    of the dataset's dimensions; ``[]`` for a single run."""
    swept = set(sweep_info(ds).get("swept", []))
    return [name for name in ds.dims if name in swept]


def is_sweep(ds) -> bool:
    """Whether ``ds`` is a sweep dataset (it has a ``sweep`` attribute)."""
    return bool(sweep_info(ds))


def field_names(ds) -> list[str]:
    """Names of the fields on the grid: final fields on ``(y, x)`` /
    ``(z, r)`` and those kept only as snapshots (``NAME_snapshot``)."""
    names = [name for name, var in ds.data_vars.items()
             if var.dims in (("y", "x"), ("z", "r"))]
    names += [name[:-len("_snapshot")] for name, var in ds.data_vars.items()
              if name.endswith("_snapshot") and var.dims[:1] == ("snapshot",)
              and name[:-len("_snapshot")] not in names]
    return names


def snapshot_index(ds, time: float) -> int:
    """Index of the snapshot nearest ``time`` (s).

    Raises
    ------
    ValueError
        If the dataset has no snapshots, or ``time`` is outside the range of
        the snapshot times.
    """
    if "snapshot_time" not in ds.variables or ds.sizes.get("snapshot", 0) == 0:
        raise ValueError("the dataset has no snapshots (a run keeps them when it streams "
                         "to a file: `spectralcell run` or execute(out=...))")
    times = np.asarray(ds["snapshot_time"].values, dtype=float)
    low, high = np.nanmin(times), np.nanmax(times)
    tolerance = 1e-9 * max(1.0, abs(high))
    if not low - tolerance <= time <= high + tolerance:
        raise ValueError(f"time = {time:g} s is outside the snapshots' range {low:g} … "
                         f"{high:g} s ({times.size} snapshots)")
    return int(np.nanargmin(np.abs(times - time)))


def snapshot(ds, time=None):
    """The fields of the snapshot nearest ``time`` (s; None: the last one).

    Returns a dataset of the snapshot fields under their plain names (``rho``,
    ``psi``, ``u_x``, ...) on the grid coordinates, with attributes
    ``snapshot_time`` (s), ``snapshot_index`` and ``snapshot_count``.
    """
    import xarray as xr

    count = ds.sizes.get("snapshot", 0)
    index = count - 1 if time is None else snapshot_index(ds, time)
    if index < 0:
        snapshot_index(ds, 0.0)   # raises: no snapshots
    fields = {name[:-len("_snapshot")]: ds[name].isel(snapshot=index, drop=True)
              for name in ds.data_vars
              if name.endswith("_snapshot") and ds[name].dims[:1] == ("snapshot",)}
    out = xr.Dataset(fields)
    for name, var in out.data_vars.items():
        long_name = var.attrs.get("long_name", name)
        var.attrs["long_name"] = long_name.removesuffix(", snapshot")
    out.attrs = {"snapshot_time": float(ds["snapshot_time"].values[index]),
                 "snapshot_index": index, "snapshot_count": count}
    return out


# -- the figure kinds ---------------------------------------------------------------


def field_map(ds, var="stress_trace", ax=None, scale=None, scale_label=None, cmap=None,
              limits=None, time=None):
    """A field map with the ρ = ½ (solid) and ψ = ½ (dashed) contours and a
    colour bar.

    Parameters
    ----------
    ds : xarray.Dataset
        A result with ``rho``, ``psi`` and ``var`` on ``(y, x)``, or on
        ``(z, r)`` (axial symmetry: drawn mirrored about the axis, the whole
        cross-section of the body), or with their snapshots
        ``NAME_snapshot``.
    var : str
        Field to show.
    scale : float, optional
        Divide the field by this (e.g. σ0 d to show tr Σ/σ0).
    scale_label : str, optional
        Colour-bar label when ``scale`` is given (default: the field's
        ``long_name [units]``).
    cmap : str, optional
        Colour map (default: ``viridis`` for the phase fields ``rho`` and
        ``psi``, else ``RdBu_r``).
    limits : (float, float), optional
        Colour range (after ``scale``), to put several maps on one scale;
        default: the phase fields' range, for the other fields symmetric
        about 0 (white at 0).
    time : float, optional
        Show the snapshot nearest this time (s) instead of the final state
        (its time goes into the title). A dataset without the final fields
        (a run still streaming) shows its last snapshot.

    Returns
    -------
    matplotlib.axes.Axes

    Raises
    ------
    ValueError
        For a field that the dataset does not hold (or has no snapshots of,
        with ``time``), or a ``time`` outside the snapshots' range.
    """
    plt = _pyplot()
    source, when = ds, None
    if time is not None or var not in ds or "rho" not in ds:
        if time is None and f"{var}_snapshot" not in ds:
            raise ValueError(f"no field {var!r} in the dataset; fields: "
                             f"{', '.join(field_names(ds)) or 'none'}")
        source = snapshot(ds, time)
        when = source.attrs
        if var not in source:
            raise ValueError(f"{var!r} has no snapshots; fields with snapshots: "
                             f"{', '.join(source.data_vars) or 'none'}")
    if ax is None:
        _, ax = plt.subplots(figsize=(5.6, 4.4), constrained_layout=True)
    field = source[var]
    y_name, x_name = field.dims
    values = field.values / (scale or 1.0)
    x, y = ds[x_name].values, ds[y_name].values
    rho, psi = source["rho"].values, source["psi"].values
    if x_name == "r":  # the half-plane r > 0, mirrored for the picture
        x = np.concatenate([-x[::-1], x])
        values, rho, psi = (np.concatenate([a[:, ::-1], a], axis=1)
                            for a in (values, rho, psi))
    # a phase field runs from 0 to 1; for the others (stress, displacement)
    # 0 means something: a diverging map, white at 0
    phase = var in ("rho", "psi")
    if limits is not None:
        vmin, vmax = limits
    elif phase:
        vmin = vmax = None
    else:
        limit = float(np.nanmax(np.abs(values))) or 1.0
        vmin, vmax = -limit, limit
    cmap = cmap or ("viridis" if phase else "RdBu_r")
    mesh = ax.pcolormesh(x, y, values, shading="auto", cmap=cmap, vmin=vmin, vmax=vmax)
    ax.figure.colorbar(mesh, ax=ax, label=scale_label or label(field, width=40))
    ax.contour(x, y, rho, levels=[0.5], colors="k", linewidths=1.2)
    if np.nanmax(psi) > 0.5:
        ax.contour(x, y, psi, levels=[0.5], colors="k", linewidths=1.0, linestyles="--")
    ax.set_aspect("equal")
    ax.set_xlabel(label(ds[x_name]))
    ax.set_ylabel(label(ds[y_name]))
    if when is not None:
        asked = "" if time is None else f", nearest to {time:g} s"
        ax.set_title(f"t = {when['snapshot_time']:.4g} s (snapshot "
                     f"{when['snapshot_index'] + 1} of {when['snapshot_count']}{asked})",
                     fontsize=10)
    return ax


def time_series(ds, var, ax=None, **style):
    """A time series ``var(time)`` against time (xarray's line plot), labelled
    from the attributes; ``style`` goes to matplotlib."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    series = ds[var]
    if series.dims != ("time",):
        raise ValueError(f"{var!r} is not a time series (dims {series.dims}); time series: "
                         f"{', '.join(_by_dims(ds, lambda d: d == ('time',)))}")
    series.plot.line(ax=ax, x="time", **style)
    ax.set_xlabel(label(ds["time"]))
    ax.set_ylabel(label(series))
    ax.set_title("")
    return ax


def profile(ds, var, ax=None, reference=None, **style):
    """A 1-D variable (a radial or centre-line profile, a curve) against its
    coordinate, with a reference curve on the same coordinate drawn dashed
    (default: the analytic solution, ``REFERENCE_CURVES``)."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    curve = ds[var]
    if curve.ndim != 1:
        raise ValueError(f"{var!r} is not a 1-D profile (dims {curve.dims})")
    dim = curve.dims[0]
    reference = REFERENCE_CURVES.get(var) if reference is None else reference
    have_reference = reference in ds and ds[reference].dims == curve.dims
    curve.plot.line(ax=ax, x=dim, label="simulation" if have_reference else None,
                    **({"marker": "o"} if curve.size < 20 else {}), **style)
    if have_reference:
        ds[reference].plot.line(ax=ax, x=dim, color="k", linestyle="--",
                                label="analytic" if "analytic" in reference else reference)
        ax.legend(fontsize=8, loc="best")
    if dim in ds.coords:
        ax.set_xlabel(label(ds[dim]))
    ax.set_ylabel(label(curve))
    ax.set_title("")
    return ax


def relaxation_curve(ds, ax=None):
    """The adhesion-failure relaxation: ⟨|u|⟩ − ⟨|u|⟩(removal) against the time
    since the removal of the spot, with its Kelvin–Voigt fit
    u_max[1 − exp(−t/τ_R)] (``plateau``, ``relaxation_time``) and the fit
    window."""
    from .fits import kelvin_voigt

    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    change = ds["mean_displacement_change"]
    removal = float(ds["removal_time"]) if "removal_time" in ds else 0.0
    time = ds["time"].values
    after = (ds["stage"].values == 1) if "stage" in ds else time > removal
    since = np.concatenate([[0.0], time[after] - removal])
    values = np.concatenate([[0.0], change.values[after]])
    ax.plot(since, values, "-", lw=1.8, label="simulation")
    if "relaxation_time" in ds and "plateau" in ds:
        tau, plateau = float(ds["relaxation_time"]), float(ds["plateau"])
        fine = np.linspace(0.0, since.max(), 200)
        fit_label = f"Kelvin–Voigt fit: τ_R = {tau:.3g} s, u_max = {plateau:.3g} µm"
        if "fit_r_squared" in ds:
            fit_label += f", R² = {float(ds['fit_r_squared']):.4f}"
        ax.plot(fine, kelvin_voigt(fine, plateau, tau), "k--", lw=1, label=fit_label)
        if "fit_window" in ds:
            ax.axvline(float(ds["fit_window"]), color="0.6", lw=0.8, ls=":",
                       label="end of the fit window")
    ax.set_xlabel(f"time since the removal of the spot (t = {removal:.3g} s) [s]")
    ax.set_ylabel(label(change, width=40))
    ax.legend(fontsize=8, loc="lower right")
    return ax


def _contact_fit_curve(ds):
    """(compression, force) of the fitted contact law on a fine grid, or None."""
    from . import fits

    if "effective_modulus" not in ds or ds.sizes.get("compression", 0) < 2:
        return None
    p = _parameters(ds).get("setup", {})
    nu = p.get("poisson_ratio", 0.48)
    radius = p.get("cell_radius", 12.5)
    tension = p.get("surface_tension", 0.0) > 0
    diameter = float(ds["initial_height"]) if tension and "initial_height" in ds \
        else 2.0 * radius
    modulus = float(ds["effective_modulus"])
    top = float(ds["compression"].max())
    if ds.attrs.get("geometry") == "axisymmetric":
        contact_radius = float(ds["contact_radius"]) if "contact_radius" in ds else radius
        compression = np.linspace(0.0, top * 1.05, 200)
        force = fits.hertz_force(compression * diameter, contact_radius, modulus / (1 - nu ** 2))
        return compression, force
    if "contact_law_scale" not in ds or "plate_force_per_length" not in ds:
        return None
    prefactor = 4.0 * (1.0 - nu ** 2) / (np.pi * modulus)
    per_length = np.linspace(1e-6, 1.1 * float(ds["plate_force_per_length"].max()), 400)
    delta = fits.cylinder_compression(per_length, prefactor, float(ds["contact_law_scale"]))
    rising = np.concatenate([[True], np.diff(delta) > 0]) & np.isfinite(delta)
    length = float(ds["cylinder_length"]) if "cylinder_length" in ds else 4.0 / 3.0 * radius
    keep = rising & (delta / diameter <= top * 1.05)
    return delta[keep] / diameter, per_length[keep] * length


def force_compression(ds, ax=None):
    """The plate-compression curve ``plate_force(compression)`` (and the
    retraction, if any) with the fitted contact law: Hertz
    F = (sqrt(2R) E'/3) δ^{3/2} for the sphere (axial symmetry), the
    cylinder law δ = a (F/L) ln(B/sqrt(F/L)) in plane strain."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.2), constrained_layout=True)
    force = ds["plate_force"]
    ax.plot(ds["compression"].values, force.values, "o", color="tab:blue",
            label="simulation (equilibrium of each step)")
    if "retraction_plate_force" in ds:
        ax.plot(ds["retraction_compression"].values, ds["retraction_plate_force"].values,
                "s", mfc="none", color="tab:orange", label="retraction")
    curve = _contact_fit_curve(ds)
    if curve is not None:
        law = "Hertz" if ds.attrs.get("geometry") == "axisymmetric" else "cylinder law"
        modulus = f"E_eff = {float(ds['effective_modulus']):.3g}"
        if "effective_modulus_error" in ds:
            modulus += f" ± {float(ds['effective_modulus_error']):.2g}"
        ax.plot(*curve, "k--", lw=1, label=f"{law} fit: {modulus} kPa")
    fit_from = _parameters(ds).get("setup", {}).get("fit_from")
    if fit_from:
        ax.axvline(fit_from, color="0.6", lw=0.8, ls=":", label="fit from")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.set_xlabel(label(ds["compression"], width=40))
    ax.set_ylabel(label(force, width=40))
    ax.legend(fontsize=8, loc="upper left")
    return ax


def _coordinate_label(ds, name) -> str:
    """Label of a swept coordinate: its attributes, or the unit (and short
    description) that the set-up declares for the parameter of that name."""
    coord = ds[name]
    if "units" in coord.attrs and "long_name" in coord.attrs:
        return label(coord)
    unit, doc = _parameter_meta(ds, name)
    text = f"{name} ({doc})" if doc and len(doc) <= 24 else name
    return text if unit in ("", "1", None) else f"{text} [{unit}]"


def _parameter_meta(ds, name):
    """(unit, doc) of a swept parameter: the coordinate's ``units``, else what
    the sweep's set-up declares (``(None, "")`` if unknown)."""
    coord = ds[name] if name in ds.variables else None
    unit = coord.attrs.get("units") if coord is not None else None
    setup = sweep_info(ds).get("setup") or ds.attrs.get("setup")
    try:
        from . import setups

        declared = setups.parameters(setup)[name]
    except (KeyError, ValueError, TypeError):
        return unit, ""
    return (declared.unit if unit is None else unit), declared.doc


def _parameter_unit(ds, name):
    return _parameter_meta(ds, name)[0]


def _value_text(ds, name, value) -> str:
    unit = _parameter_unit(ds, name)
    text = f"{value:g}" if isinstance(value, (int, float, np.number)) else str(value)
    return f"{name} = {text}" + ("" if unit in ("", "1", None) else f" {unit}")


def sweep_summary(ds, var, x=None, ax=None):
    """A scalar result of a sweep against one swept parameter, one line per
    value (per combination of values) of the other swept parameters.

    Parameters
    ----------
    ds : xarray.Dataset
        A sweep dataset: ``var`` on swept-parameter dimensions only (named by
        the ``sweep`` attribute, ``{"setup": ..., "swept": [...]}``, or else
        taken to be all of ``var``'s dims), with coordinates.
    var : str
        The scalar result (e.g. ``effective_modulus``); a variable
        ``VAR_error`` of the same dims is drawn as error bars.
    x : str, optional
        The swept parameter on the x axis (default: the first swept one).
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.axes.Axes

    Raises
    ------
    ValueError
        For an unknown ``var`` or ``x``, or a ``var`` with dimensions that are
        not swept parameters (a profile or time series per run).
    """
    plt = _pyplot()
    if var not in ds.data_vars:
        raise ValueError(f"no variable {var!r}; sweep results: "
                         f"{', '.join(sweep_variables(ds)) or 'none'}")
    data = ds[var]
    if not np.issubdtype(data.dtype, np.number):
        raise ValueError(f"{var!r} is not numeric; sweep results: "
                         f"{', '.join(sweep_variables(ds)) or 'none'}")
    swept = swept_dims(ds) or list(data.dims)
    other_dims = [d for d in data.dims if d not in swept]
    if other_dims or data.ndim == 0:
        raise ValueError(f"{var!r} (dims {data.dims}) is not a scalar on the swept "
                         f"parameters {swept}; sweep results: "
                         f"{', '.join(sweep_variables(ds)) or 'none'}")
    order = [d for d in data.dims if d in swept]
    x = order[0] if x is None else x
    if x not in order:
        raise ValueError(f"x = {x!r} is not a swept parameter of {var!r}; valid: "
                         f"{', '.join(order)}")
    others = [d for d in order if d != x]
    data = data.transpose(x, *others)
    error_name = f"{var}_error"
    errors = ds[error_name].transpose(x, *others) \
        if error_name in ds and set(ds[error_name].dims) == set(data.dims) else None
    if x in data.coords and np.issubdtype(data[x].dtype, np.number):
        # the line joins the points in the order of x, not in the order swept
        data = data.sortby(x)
        errors = None if errors is None else errors.sortby(x)
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.2), constrained_layout=True)
    abscissa = data[x].values if x in data.coords else np.arange(data.sizes[x])
    for combination in itertools.product(*(range(ds.sizes[d]) for d in others)):
        where = dict(zip(others, combination))
        line_label = ", ".join(_value_text(ds, d, ds[d].values[i]) if d in ds.coords
                               else f"{d} #{i}" for d, i in where.items()) or None
        values = data.isel(where).values
        if errors is not None:
            ax.errorbar(abscissa, values, yerr=errors.isel(where).values, marker="o",
                        capsize=3, label=line_label)
        else:
            ax.plot(abscissa, values, "o-", label=line_label)
    numeric = np.issubdtype(np.asarray(abscissa).dtype, np.number)
    if numeric and np.all(np.asarray(abscissa) > 0) and \
            np.max(abscissa) >= 10 * np.min(abscissa):
        ax.set_xscale("log")
        ax.set_xticks(abscissa, [f"{value:g}" for value in abscissa])
        ax.minorticks_off()
    ax.set_xlabel(_coordinate_label(ds, x) if x in ds.coords else x)
    ax.set_ylabel(label(data, width=40))
    if others:
        ax.legend(fontsize=8)
    return ax


def sweep_variables(ds) -> list[str]:
    """The variables of a sweep dataset that :func:`sweep_summary` can draw
    (dims: swept parameters only)."""
    swept = set(swept_dims(ds))
    return [name for name, var in ds.data_vars.items()
            if var.ndim and np.issubdtype(var.dtype, np.number)
            and (set(var.dims) <= swept if swept else True)]


def _by_dims(ds, test) -> list[str]:
    return [name for name, var in ds.data_vars.items() if test(var.dims)]


# -- standard figures ---------------------------------------------------------------


def _zoom(ax, half):
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)


def adhered_disk_figure(ds):
    """Three panels: u_r/r_C against r/R_C (simulation and analytic), the
    phase-field profiles, and the tr Σ/σ0 map with the ρ = ½ and ψ = ½ contours."""
    plt = _pyplot()
    p = _parameters(ds)["setup"]
    r_c = float(ds["equilibrium_cell_radius"])
    radius_ratio = ds["radius"].values / p["cell_radius"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.3), constrained_layout=True)
    ax = axes[0]
    ax.plot(radius_ratio, ds["u_r_profile"].values / r_c, label="simulation")
    ax.plot(radius_ratio, ds["u_r_analytic"].values / r_c, "k--", label="analytic (on r_C)")
    ax.axvline(r_c / p["cell_radius"], color="0.6", lw=0.8)
    ax.set_xlim(0, 1.2)
    ax.set_xlabel("r / R_C")
    ax.set_ylabel("u_r / r_C")
    error = float(ds["edge_displacement_error"])
    ax.set_title(f"edge error {100 * error:+.2f} %")
    ax.legend()
    ax = axes[1]
    ax.plot(radius_ratio, ds["rho_profile"].values, label="ρ")
    ax.plot(radius_ratio, ds["psi_profile"].values, label="ψ")
    ax.set_xlim(0, 1.2)
    ax.set_xlabel("r / R_C")
    ax.set_ylabel("phase field")
    ax.legend()
    sigma_d = _stress_scale(ds)
    field_map(ds, "stress_trace", ax=axes[2], scale=sigma_d,
              scale_label="tr Σ / (σ0 d)" if sigma_d else None)
    _zoom(axes[2], 1.3 * p["cell_radius"])
    fig.suptitle(ds.attrs.get("title", ""))
    return fig


def _spots(ax, centers, radius, removed=()):
    plt = _pyplot()
    for index, (x, y) in enumerate(centers):
        ax.add_patch(plt.Circle((x, y), radius, fill=False, color="tab:green", lw=1.2,
                                ls=":" if index in removed else "-"))


def _clipped_limits(values, percentile=99.5):
    """A symmetric colour range that the few largest values (at the spots) may
    exceed."""
    limit = float(np.nanpercentile(np.abs(values), percentile)) or 1.0
    return -limit, limit


def adhesion_pattern_figure(ds):
    """tr Σ/(σ0 d) on the rectangular pattern with the spots, and tr Σ/(σ0 d)
    along y = 0 below it on the same x axis, with the invagination depths."""
    plt = _pyplot()
    p = _parameters(ds)["setup"]
    scale = _stress_scale(ds)
    fig, axes = plt.subplots(2, 1, figsize=(8, 7.2), constrained_layout=True,
                             height_ratios=(1.25, 1))
    limits = _clipped_limits(ds["stress_trace"].values / (scale or 1.0))
    field_map(ds, "stress_trace", ax=axes[0], scale=scale, limits=limits,
              scale_label="tr Σ / (σ0 d)" if scale else None)
    _spots(axes[0], shapes.rectangle_vertices(p["cell_width"], p["cell_height"]),
           p["spot_radius"])   # on the corners, as the set-up puts them
    axes[0].axhline(0.0, color="0.3", lw=0.6, ls=":")
    axes[0].set_title("tr Σ with the ρ = ½ (solid) and ψ = ½ (dashed) contours; spots "
                      "green, colours clipped at the spots", fontsize=9)
    ax = axes[1]
    centerline = ds["stress_trace_centerline"]
    ax.plot(ds["x"].values, centerline.values / (scale or 1.0), color="tab:red")
    shift, radius = p.get("nucleus_shift", 0.0), p.get("nucleus_radius", 0.0)
    ax.axvspan(shift - radius, shift + radius, color="0.9", zorder=0, label="initial nucleus")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlim(axes[0].get_xlim())
    ax.set_xlabel(label(ds["x"]))
    ax.set_ylabel("tr Σ / (σ0 d) along y = 0" if scale else label(centerline, width=40))
    depths = {edge: float(ds[f"invagination_depth_{edge}"])
              for edge in ("top", "bottom", "left", "right")
              if f"invagination_depth_{edge}" in ds}
    if depths:
        ax.set_title("invagination depths: " + ", ".join(f"{edge} {value:.3g} µm"
                                                         for edge, value in depths.items()),
                     fontsize=9)
    ax.legend(fontsize=8)
    fig.suptitle(ds.attrs.get("title", ""))
    return fig


def adhesion_failure_figure(ds):
    """The relaxed cell (tr Σ/(σ0 d), the spots, the removed one dotted, the
    ρ = ½ contour at the removal blue dotted) and the relaxation with its
    Kelvin–Voigt fit."""
    plt = _pyplot()
    p = _parameters(ds)["setup"]
    scale = _stress_scale(ds)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6), constrained_layout=True,
                             width_ratios=(1, 1.1))
    ax = axes[0]
    limits = _clipped_limits(ds["stress_trace"].values / (scale or 1.0))
    field_map(ds, "stress_trace", ax=ax, scale=scale, limits=limits,
              scale_label="tr Σ / (σ0 d)" if scale else None)
    from .setups.adhesion_failure import spot_centers

    edge = p["hexagon_edge"]
    _spots(ax, spot_centers(edge), p["spot_radius"], removed=(0,))   # the first is removed
    title = f"relaxed, t = {float(ds['time'][-1]):.3g} s"
    if "removal_time" in ds and ds.sizes.get("snapshot", 0):
        removal = float(ds["removal_time"])
        times = ds["snapshot_time"].values
        index = int(np.argmin(np.abs(times - removal)))
        before = ds["rho_snapshot"].isel(snapshot=index).values
        ax.contour(ds["x"].values, ds["y"].values, before, levels=[0.5], colors="tab:blue",
                   linewidths=1.0, linestyles=":")
        title += f"; blue dotted: ρ = ½ at the removal (t = {times[index]:.3g} s)"
    _zoom(ax, edge + 3 * p["spot_radius"])
    ax.set_title(title, fontsize=9)
    if "mean_displacement_change" in ds:
        relaxation_curve(ds, ax=axes[1])
        axes[1].set_title("relaxation after the removal of the right-most spot (dotted)",
                          fontsize=9)
    else:
        time_series(ds, "mean_displacement", ax=axes[1])
        axes[1].set_title("no relaxation stage recorded", fontsize=9)
    fig.suptitle(ds.attrs.get("title", ""))
    return fig


def plate_compression_figure(ds):
    """The force–compression curve with its contact-law fit, and tr Σ at the
    end with the plates' faces."""
    plt = _pyplot()
    p = _parameters(ds)["setup"]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    if "plate_force" in ds:
        force_compression(ds, ax=axes[0])
    else:
        time_series(ds, "upper_plate_force", ax=axes[0])
    _plates_map(ds, axes[1], p)
    fig.suptitle(ds.attrs.get("title", ""))
    return fig


def viscoelastic_compression_figure(ds):
    """Plates at a velocity: the plate force against the compression while
    they move, with the force at the compression limit marked, and tr Σ at
    the end with the plates' faces (at v = 0: the plate-compression figure)."""
    p = _parameters(ds)["setup"]
    if p.get("mode") == "relaxation":
        return _relaxation_figure(ds, p)
    if not p.get("plate_velocity") or ds["compression"].dims != ("time",):
        return plate_compression_figure(ds)
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    ax = axes[0]
    ax.plot(ds["compression"].values, ds["plate_force"].values,
            label=f"v = {p['plate_velocity']:g} µm/s")
    limit = p.get("compression_limit", 0.05)
    ax.axvline(limit, color="0.6", lw=0.8)
    ax.plot([float(ds["compression_at_limit"])], [float(ds["force_at_compression_limit"])],
            "o", color="k", label=f"last δ/(2R_C) ≤ {limit:g}")
    ax.set_xlabel(label(ds["compression"]))
    ax.set_ylabel(label(ds["plate_force"]))
    ax.legend()
    _plates_map(ds, axes[1], p)
    fig.suptitle(ds.attrs.get("title", ""))
    return fig


def energy_relaxation(ds, ax=None):
    """The strain energy E_ε, the outside springs' energy E_γ, the
    dissipated energy D and the interfaces' work W after the removal of the
    plates, normalised by the energy stored at the removal, with the fits E_0 exp(−2t/τ_R) and
    E_0 [1 − exp(−2t/τ_R)] (viscoelastic-compression, relaxation mode)."""
    from .fits import exponential_decay, kelvin_voigt

    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    released = np.isfinite(ds["dissipated_energy"].values)
    since = ds["time"].values[released] - float(ds["release_start"])
    strain = ds["strain_energy"].values[released]
    springs = ds["suppression_energy"].values[released]
    dissipated = ds["dissipated_energy"].values[released]
    stored = strain[0] + springs[0]
    ax.plot(since, strain / stored, label="strain energy E_ε")
    ax.plot(since, springs / stored, label="outside springs E_γ")
    work = ds["interface_work"].values[released]
    ax.plot(since, dissipated / stored, label="dissipated D")
    ax.plot(since, work / stored, label="interfaces' work W")
    ax.plot(since, (strain + springs + dissipated - work) / stored, color="k", lw=0.8,
            label="E_ε + E_γ + D − W")
    if "relaxation_time_strain" in ds:
        tau_e, tau_d = float(ds["relaxation_time_strain"]), float(ds["relaxation_time_dissipated"])
        ax.plot(since, exponential_decay(since, float(ds["fitted_initial_energy"]), tau_e, 2.0)
                / stored, "--", color="tab:blue",
                label=f"E_0 exp(−2t/τ_R), τ_R = {tau_e:.3g} s")
        ax.plot(since, kelvin_voigt(since, float(ds["fitted_dissipated_plateau"]), tau_d / 2)
                / stored, "--", color="tab:green",
                label=f"E_0 [1 − exp(−2t/τ_R)], τ_R = {tau_d:.3g} s")
    ax.set_xlabel("time since the removal of the plates [s]")
    ax.set_ylabel("energy / (E_ε + E_γ) at the removal")
    title = f"energy balance error {float(ds['energy_balance_error']):.2%}"
    if "effective_viscosity" in ds:
        title += (f"; E_eff = {float(ds['effective_modulus']):.3g} kPa, η_eff = "
                  f"{float(ds['effective_viscosity']):.3g} kPa·s")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    return ax


def _relaxation_figure(ds, p):
    """The quasi-static curve before the removal and the energies after it."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    force_compression(ds, ax=axes[0])
    energy_relaxation(ds, ax=axes[1])
    fig.suptitle(ds.attrs.get("title", ""))
    return fig


def _plates_map(ds, axes, p):
    """tr Σ at the end of a plate run, with the plates' faces."""
    ax = field_map(ds, "stress_trace", ax=axes)
    if "plate_position" in ds and ds.sizes.get("time", 0):
        face = float(ds["plate_position"].values[-1])
        for sign in (-1, 1):
            ax.axhline(sign * face, color="tab:gray", lw=2.0)
    half = 1.4 * p.get("cell_radius", 12.5) * (2 ** (1 / 3) if p.get("shape") == "pancake"
                                                else 1.0)
    ax.set_xlim(-half, half)
    ax.set_ylim(-min(half, float(ds[ds["stress_trace"].dims[0]].max())),
                min(half, float(ds[ds["stress_trace"].dims[0]].max())))
    if ds.sizes.get("compression", 0):
        ax.set_title(f"end of the run (δ/(2R_C) = {float(ds['compression'][-1]):.3g} at the "
                     "last compression step); grey: plate faces", fontsize=9)
    elif "compression" in ds.coords:
        ax.set_title(f"end of the run (δ/(2R_C) = {float(ds['compression'][-1]):.3g}); grey: "
                     "plate faces", fontsize=9)


def sweep_figure(ds):
    """The summary of a sweep's headline scalar (the first of
    ``HEADLINE_SCALARS`` it holds, else its first scalar result) against
    its first swept parameter."""
    plt = _pyplot()
    candidates = sweep_variables(ds)
    if not candidates:
        raise ValueError("the sweep dataset holds no scalar results on its swept parameters")
    name = next((n for n in HEADLINE_SCALARS if n in candidates), candidates[0])
    fig, ax = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
    sweep_summary(ds, name, ax=ax)
    info = sweep_info(ds)
    ax.set_title(ds.attrs.get("title") or f"sweep of {info.get('setup', '')}", fontsize=10)
    return fig


def overview_figure(ds):
    """A result without its set-up's figure (unknown set-up, or a run still
    streaming): the last field map and ⟨|u|⟩ over time."""
    plt = _pyplot()
    series = "mean_displacement" if "mean_displacement" in ds and ds.sizes.get("time", 0) \
        else None
    fields = field_names(ds)
    fig, axes = plt.subplots(1, 2 if series and fields else 1, figsize=(11, 4.4),
                             constrained_layout=True, squeeze=False)
    axes = list(axes[0])
    if fields:
        name = next((n for n in ("stress_trace", "u_x", "u_r") if n in fields), fields[0])
        field_map(ds, name, ax=axes.pop(0))
    if series:
        time_series(ds, series, ax=axes.pop(0))
    status = ds.attrs.get("status")
    fig.suptitle(ds.attrs.get("title", "") + (f" ({status})" if status else ""))
    return fig


def _stage_end_snapshots(ds):
    """``[(stage name, snapshot index)]`` of the snapshots at the end of each
    protocol stage (a snapshot whose time is the stage's last record)."""
    if "snapshot_time" not in ds.variables or "stage" not in ds or not ds.sizes.get("time", 0):
        return []
    names = [n.strip() for n in str(ds["stage"].attrs.get("stage_names", "")).split(";")
             if n.strip()]
    times, stage = ds["time"].values, ds["stage"].values
    shots = np.asarray(ds["snapshot_time"].values, dtype=float)
    out = []
    for index in range(int(np.nanmax(stage)) + 1):
        records = np.nonzero(stage == index)[0]
        if not records.size or not shots.size:
            continue
        end = times[records[-1]]
        nearest = int(np.argmin(np.abs(shots - end)))
        if abs(shots[nearest] - end) <= 1e-9 * max(1.0, abs(end)):
            out.append((names[index] if index < len(names) else f"stage {index}", nearest))
    return out


def pipette_map(ds, ax=None, colorbar=True):
    """ρ of a micropipette result on the physical half-plane r ≥ 0 at the
    end, the pipette's walls (grey), and the ρ = ½ contours at the end of
    each stage (before the suction, during it, at equilibrium); the ψ = ½
    contour at the end dashed."""
    plt = _pyplot()
    from matplotlib.patches import Circle, Rectangle

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 5.2), constrained_layout=True)
    p = _parameters(ds)["setup"]
    r, z = ds["r"].values, ds["z"].values
    mesh = ax.pcolormesh(r, z, ds["rho"].values, shading="auto", cmap="Greys", vmin=0, vmax=1,
                         alpha=0.35)
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax, label=label(ds["rho"], width=40))
    radius, mouth = float(ds["pipette_radius"]), float(ds["mouth_height"])
    top = float(ds["pipette_top_height"])
    ax.add_patch(Rectangle((radius, mouth), p.get("wall_thickness", 2.5), top - mouth,
                           color="0.45", zorder=3, label="pipette wall"))
    bead = _parameters(ds).get("forces", {}).get("bead_adhesion", {})
    if "bead_center" in bead and "bead_radius" in bead:
        ax.add_patch(Circle((0.0, bead["bead_center"]), bead["bead_radius"], color="0.7",
                            zorder=2, label="bead"))
    colours = iter(("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple"))
    for name, index in _stage_end_snapshots(ds):
        rho = ds["rho_snapshot"].isel(snapshot=index).values
        colour = next(colours, "k")
        ax.contour(r, z, rho, levels=[0.5], colors=[colour], linewidths=1.3)
        ax.plot([], [], color=colour, label=f"ρ = ½, end of {name} (t = "
                                            f"{float(ds['snapshot_time'][index]):.3g} s)")
    if "psi" in ds and np.nanmax(ds["psi"].values) > 0.5:
        ax.contour(r, z, ds["psi"].values, levels=[0.5], colors="k", linewidths=0.8,
                   linestyles="--")
    cell = p.get("cell_radius", 15.0)
    center = float(ds["cell_center"]) if "cell_center" in ds else 0.0
    ax.set_xlim(0, 1.3 * cell)
    bottom = center - 1.3 * cell
    if "bead_center" in bead and "bead_radius" in bead:
        bottom = min(bottom, bead["bead_center"] - bead["bead_radius"] - 0.5)
    ax.set_ylim(max(float(z.min()), bottom), top)
    ax.set_aspect("equal")
    ax.set_xlabel(label(ds["r"]))
    ax.set_ylabel(label(ds["z"]))
    ax.legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.1))
    ax.set_title(f"R_p = {radius:.3g} µm, mouth at z_m = {mouth:.3g} µm; dashed: ψ = ½ at "
                 "the end", fontsize=9)
    return ax


def micropipette_figure(ds):
    """Micropipette aspiration: ρ on the physical half-plane r ≥ 0 at the
    end, the pipette's walls (grey), the ρ = ½ contours at the end of each
    stage (before the suction, during it, at equilibrium), and the
    aspiration length L_p against time."""
    plt = _pyplot()
    p = _parameters(ds)["setup"]
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.2), constrained_layout=True)
    pipette_map(ds, ax=axes[0])
    time_series(ds, "aspiration_length", ax=axes[1])
    stage = ds["stage"].values
    for index in range(1, int(np.nanmax(stage)) + 1 if stage.size else 0):
        starts = np.nonzero(stage == index)[0]
        if starts.size:
            axes[1].axvline(float(ds["time"][starts[0]]), color="0.6", lw=0.8, ls=":")
    increase = float(ds["aspiration_length_increase"])
    modulus = float(ds["effective_modulus"])
    axes[1].set_title(f"ΔL_p = {increase:.4g} µm, Theret E_eff = {modulus:.4g} kPa (ζ = "
                      f"{p.get('wall_factor', 2.1):g}); calibrated ζ = "
                      f"{float(ds['calibrated_wall_factor']):.4g}", fontsize=9)
    fig.suptitle(ds.attrs.get("title", ""))
    return fig


#: the standard figure of each set-up's result, by registry name
FIGURES = {"adhered-disk": adhered_disk_figure,
           "adhesion-pattern": adhesion_pattern_figure,
           "adhesion-failure": adhesion_failure_figure,
           "plate-compression": plate_compression_figure,
           "viscoelastic-compression": viscoelastic_compression_figure,
           "micropipette": micropipette_figure}


def figure(ds):
    """The standard figure of a result: a sweep's summary (:func:`sweep_figure`),
    the set-up's figure (``FIGURES``, by the ``setup`` attribute) for a
    completed run, or else :func:`overview_figure`. Returns the Figure."""
    if is_sweep(ds):
        return sweep_figure(ds)
    maker = FIGURES.get(ds.attrs.get("setup"))
    if maker is not None and "stress_trace" in ds and ds.attrs.get("status") != "running":
        return maker(ds)
    return overview_figure(ds)


def variable_figure(ds, var, time=None):
    """The figure of one variable (``spectralcell plot --var``): a field →
    its map (the final state, or the snapshot nearest ``time``, s); a time
    series → against time (``mean_displacement_change`` with its fit); a
    profile or curve → against its coordinate (``plate_force`` with its fit);
    in a sweep dataset, :func:`sweep_summary`. Returns the Figure.

    Raises ValueError naming the valid variables for one it cannot draw.
    """
    plt = _pyplot()
    fields = field_names(ds)
    name = var[:-len("_snapshot")] if var.endswith("_snapshot") and var not in fields else var
    if name in fields:
        fig, ax = plt.subplots(figsize=(6.2, 4.8), constrained_layout=True)
        field_map(ds, name, ax=ax, time=time)
        fig.suptitle(ds.attrs.get("title", ""), fontsize=10)
        return fig
    if time is not None:
        raise ValueError(f"--time / time= selects a snapshot of a field; {var!r} is not a "
                         f"field (fields: {', '.join(fields) or 'none'})")
    plottable = plottable_variables(ds)
    if var not in plottable:
        if var not in ds.data_vars:
            what = f"no variable {var!r}"
        elif ds[var].ndim == 0:
            what = f"{var!r} is a scalar ({_scalar_text(ds[var])}), nothing to plot"
        else:
            what = f"{var!r} (dims {ds[var].dims}) cannot be plotted on its own"
        raise ValueError(f"{what}; variables to plot: {', '.join(plottable) or 'none'}")
    if is_sweep(ds):
        fig, ax = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
        sweep_summary(ds, var, ax=ax)
        return fig
    fig, ax = plt.subplots(figsize=(6.4, 4.4), constrained_layout=True)
    data = ds[var]
    if var == "mean_displacement_change" and "relaxation_time" in ds:
        relaxation_curve(ds, ax=ax)
    elif var == "plate_force" and "compression" in data.dims:
        force_compression(ds, ax=ax)
    elif data.dims == ("time",):
        time_series(ds, var, ax=ax)
    else:
        profile(ds, var, ax=ax)
    fig.suptitle(ds.attrs.get("title", ""), fontsize=10)
    return fig


def _scalar_text(var) -> str:
    unit = var.attrs.get("units", "")
    try:
        value = f"{float(var):.6g}"
    except (TypeError, ValueError):
        value = str(var.values)
    return value + ("" if unit in ("", "1") else f" {unit}")


def plottable_variables(ds) -> list[str]:
    """Variables :func:`variable_figure` can draw: fields (also those kept
    as snapshots only), time series and 1-D profiles or curves; in a sweep,
    the scalars on the swept parameters."""
    if is_sweep(ds):
        return sweep_variables(ds)
    names = field_names(ds)
    names += [name for name, var in ds.data_vars.items()
              if var.ndim == 1 and var.dims != ("snapshot",) and name not in names]
    return names


def save_figure(ds, path, dpi=120, var=None, time=None):
    """Draw :func:`figure` (or :func:`variable_figure` of ``var``) and save it
    as PNG; returns the path."""
    plt = _pyplot()
    fig = figure(ds) if var is None else variable_figure(ds, var, time=time)
    try:
        fig.savefig(path, dpi=dpi)
    finally:
        plt.close(fig)
    return path
