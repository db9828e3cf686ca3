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
* :func:`sweep_summary`: a scalar of a parameter sweep against one swept
  parameter, one line per value of the others;
* :func:`figure` / :func:`save_figure`: the standard figure of a result or
  of a sweep; :func:`variable_figure`: the figure of one variable
  (``spectralcell plot --var``).

What a dataset holds (its fields, snapshots, recorded parameters, sweep
description) is read by :mod:`spectralcell.results`; its functions are
importable from here too (:func:`snapshot`, :func:`field_names`,
:func:`sweep_info`, :func:`swept_dims`, :func:`is_sweep`,
:func:`setup_parameters`).

A set-up's own figure lives with the set-up: the function ``figure(dataset)``
of its module in :mod:`spectralcell.setups`, which its spec names (found by
:func:`setup_figure` from the dataset's ``setup`` attribute), drawn with the generic pieces of
this module (:func:`field_map`, :func:`time_series`, :func:`label`,
:func:`setup_parameters`, :func:`stress_scale`, :func:`zoom`,
:func:`draw_spots`, :func:`clipped_limits`). A set-up module may also define
``variable_axes(dataset, name, ax)``, its own drawing of one variable for
:func:`variable_figure` (the adhesion-failure relaxation with its fit, the
plate-compression curve with its contact law).
"""

from __future__ import annotations

import importlib
import itertools
import textwrap

import numpy as np

from .results import (field_names, is_sweep, setup_parameters, snapshot, snapshot_index,
                      sweep_info, swept_dims)

#: the scalars a sweep's standard figure shows, the first present
HEADLINE_SCALARS = ("effective_modulus", "relaxation_time", "edge_displacement_error",
                    "invagination_depth_top", "invagination_depth_left",
                    "invagination_depth_right", "invagination_depth_bottom")

#: profile variables drawn together with a reference curve on the same coordinate
REFERENCE_CURVES = {"u_r_profile": "u_r_analytic", "stress_trace_profile": "stress_trace_analytic"}


def pyplot():
    """``matplotlib.pyplot``, on the non-interactive Agg backend unless the
    user chose a backend or works interactively (imported on first use)."""
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps") and \
            not matplotlib.is_interactive():
        try:
            matplotlib.use("Agg")
        except Exception:  # pragma: no cover - backend already fixed by the user
            pass
    import matplotlib.pyplot as plt

    return plt


_pyplot = pyplot   # the name the experiments' scripts and the tests use


# -- labels ----------------------------------------------------------------------------


def label(variable, width=None) -> str:
    """Axis label ``name [units]`` of a variable on one line (no unit when it
    is dimensionless, ``"1"``). The name is the ``long_name`` up to its first
    ``": "`` (names such as ``"r_C: radius of ..."`` lead with their symbol);
    ``width`` wraps a long name, never inside the unit."""
    name = str(variable.attrs.get("long_name", variable.name)).split(": ")[0]
    unit = variable.attrs.get("units", "")
    if unit in ("", "1", None):
        return textwrap.fill(name, width) if width else name
    unit = f"[{unit}]".replace(" ", "\N{NO-BREAK SPACE}")
    return textwrap.fill(f"{name} {unit}", width, break_long_words=False) if width \
        else f"{name} {unit}"


#: a field whose values of the minority sign stay below this fraction of its
#: largest magnitude is one-signed (the tails of a tanh edge, round-off)
ONE_SIGNED_TOLERANCE = 0.02


def colour_scale(values):
    """``(limits, cmap, extend)`` of a field's map: a sequential map from 0 for
    a one-signed field (``YlOrRd`` for ≥ 0, ``YlGnBu_r`` for ≤ 0; values of
    the other sign below :data:`ONE_SIGNED_TOLERANCE` of the largest are
    clipped, shown by the colour bar's arrow), else a diverging map centred
    on 0 (white at 0)."""
    low, high = float(np.nanmin(values)), float(np.nanmax(values))
    span = max(abs(low), abs(high)) or 1.0
    if low >= -ONE_SIGNED_TOLERANCE * span:
        return (0.0, span), "YlOrRd", "min" if low < 0 else "neither"
    if high <= ONE_SIGNED_TOLERANCE * span:
        return (-span, 0.0), "YlGnBu_r", "max" if high > 0 else "neither"
    return (-span, span), "RdBu_r", "neither"


def stress_scale(ds):
    """σ0 d of the set-up (None when σ0 = 0 or not recorded)."""
    p = setup_parameters(ds)
    sigma = p.get("setup", {}).get("active_stress")
    thickness = p.get("cell", {}).get("thickness", 1.0)
    return sigma * thickness if sigma else None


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
        ``psi``, else :func:`colour_scale`'s: sequential for a one-signed
        field, diverging about 0 for a two-signed one).
    limits : (float, float), optional
        Colour range (after ``scale``), to put several maps on one scale;
        default: the phase fields' range, else :func:`colour_scale`'s (from
        0 for a one-signed field, symmetric about 0 for a two-signed one).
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
    source = _field_source(ds, var, time)
    if ax is None:
        _, ax = plt.subplots(figsize=(5.6, 4.4), constrained_layout=True)
    field = source[var]
    y_name, x_name = field.dims
    x, y = ds[x_name].values, ds[y_name].values
    values, rho, psi = field.values / (scale or 1.0), source["rho"].values, source["psi"].values
    if x_name == "r":  # the half-plane r > 0, mirrored for the picture
        x = np.concatenate([-x[::-1], x])
        values, rho, psi = (np.concatenate([a[:, ::-1], a], axis=1)
                            for a in (values, rho, psi))
    limits, cmap, extend = _map_colours(values, var, limits, cmap)
    vmin, vmax = limits if limits is not None else (None, None)
    mesh = ax.pcolormesh(x, y, values, shading="auto", cmap=cmap, vmin=vmin, vmax=vmax)
    ax.figure.colorbar(mesh, ax=ax, label=scale_label or label(field), extend=extend)
    ax.contour(x, y, rho, levels=[0.5], colors="k", linewidths=1.2)
    if np.nanmax(psi) > 0.5:
        ax.contour(x, y, psi, levels=[0.5], colors="k", linewidths=1.0, linestyles="--")
    ax.set_aspect("equal")
    ax.set_xlabel(label(ds[x_name]))
    ax.set_ylabel(label(ds[y_name]))
    if "snapshot_index" in source.attrs:
        asked = "" if time is None else f", nearest to {time:g} s"
        ax.set_title(f"t = {source.attrs['snapshot_time']:.4g} s (snapshot "
                     f"{source.attrs['snapshot_index'] + 1} of "
                     f"{source.attrs['snapshot_count']}{asked})", fontsize=10)
    return ax


def _map_colours(values, var, limits, cmap):
    """``(limits, cmap, extend)`` of :func:`field_map`: a phase field runs from
    0 to 1 (``viridis``); for the others (stress, displacement) 0 means
    something: sequential from 0 if one-signed, else diverging about 0."""
    if var in ("rho", "psi"):
        return limits, cmap or "viridis", "neither"
    auto_limits, auto_cmap, extend = colour_scale(values)
    if limits is None:
        limits = auto_limits
    else:
        extend = _extend(values, limits)
    return limits, cmap or (auto_cmap if 0 in limits else "RdBu_r"), extend


def _extend(values, limits) -> str:
    """The colour bar's arrows for ``values`` drawn on ``limits``."""
    below = float(np.nanmin(values)) < limits[0]
    above = float(np.nanmax(values)) > limits[1]
    return {(True, True): "both", (True, False): "min", (False, True): "max"}.get(
        (below, above), "neither")


def _field_source(ds, var, time):
    """The dataset that holds the field ``var`` to draw: ``ds`` itself (its
    final state), or its snapshot nearest ``time`` (the last one when the
    final fields are not there yet)."""
    if time is None and var in ds and "rho" in ds:
        return ds
    if time is None and f"{var}_snapshot" not in ds:
        raise ValueError(f"no field {var!r} in the dataset; fields: "
                         f"{', '.join(field_names(ds)) or 'none'}")
    source = snapshot(ds, time)
    if var not in source:
        raise ValueError(f"{var!r} has no snapshots; fields with snapshots: "
                         f"{', '.join(source.data_vars) or 'none'}")
    return source


def time_series(ds, var, ax=None, **style):
    """A time series ``var(time)`` against time (xarray's line plot), labelled
    from the attributes; ``style`` goes to matplotlib."""
    plt = _pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    series = ds[var]
    if series.dims != ("time",):
        names = [name for name, var in ds.data_vars.items() if var.dims == ("time",)]
        raise ValueError(f"{var!r} is not a time series (dims {series.dims}); time series: "
                         f"{', '.join(names)}")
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


def _value_text(ds, name, value) -> str:
    """``name = value unit`` of a swept parameter's value (a line's label)."""
    unit = _parameter_meta(ds, name)[0]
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
    data, errors, x, others = _sweep_curves(ds, var, x)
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
    ax.set_ylabel(label(data))
    if others:
        ax.legend(fontsize=8)
    return ax


def _sweep_curves(ds, var, x):
    """``(data, errors, x, others)`` of :func:`sweep_summary`: ``var`` (and
    ``VAR_error``, or None) transposed to ``(x, *others)`` and sorted by a
    numeric ``x``; raises the ValueError that names the valid choices."""
    results = f"sweep results: {', '.join(sweep_variables(ds)) or 'none'}"
    if var not in ds.data_vars:
        raise ValueError(f"no variable {var!r}; {results}")
    data = ds[var]
    if not np.issubdtype(data.dtype, np.number):
        raise ValueError(f"{var!r} is not numeric; {results}")
    swept = swept_dims(ds) or list(data.dims)
    if [d for d in data.dims if d not in swept] or data.ndim == 0:
        raise ValueError(f"{var!r} (dims {data.dims}) is not a scalar on the swept "
                         f"parameters {swept}; {results}")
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
    return data, errors, x, others


def sweep_variables(ds) -> list[str]:
    """The variables of a sweep dataset that :func:`sweep_summary` can draw
    (dims: swept parameters only)."""
    swept = set(swept_dims(ds))
    return [name for name, var in ds.data_vars.items()
            if var.ndim and np.issubdtype(var.dtype, np.number)
            and (set(var.dims) <= swept if swept else True)]


# -- standard figures ---------------------------------------------------------------


def zoom(ax, half):
    """Show the square [−half, half]² (µm) of a map."""
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)


def draw_spots(ax, centers, radius, removed=()):
    """Draw adhesion spots as green circles of ``radius`` (µm) at ``centers``
    ([(x, y)], µm); those whose index is in ``removed`` dotted."""
    plt = _pyplot()
    for index, (x, y) in enumerate(centers):
        ax.add_patch(plt.Circle((x, y), radius, fill=False, color="tab:green", lw=1.2,
                                ls=":" if index in removed else "-"))


def clipped_limits(values, percentile=99.5):
    """A colour range that the few largest values (at the spots) may exceed:
    from 0 for a one-signed field, else symmetric about 0 (as
    :func:`colour_scale`)."""
    limit = float(np.nanpercentile(np.abs(values), percentile)) or 1.0
    low, high = colour_scale(values)[0]
    return (0.0, limit) if low == 0 else (-limit, 0.0) if high == 0 else (-limit, limit)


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


def setup_module(ds_or_name):
    """The module of the set-up that made a result (named by its ``setup``
    attribute, or given by its registry name, e.g. ``"adhered-disk"``):
    ``spectralcell.setups.<name>``, else the module of the registered
    set-up function (a set-up registered at run time); None for a dataset
    without a set-up, an unknown name, or a module that cannot be imported."""
    name = ds_or_name if isinstance(ds_or_name, str) else ds_or_name.attrs.get("setup")
    from . import setups

    if name not in setups.names():
        return None
    for module_name in (f"{setups.__name__}.{name.replace('-', '_')}",
                        getattr(setups.get(name), "__module__", None)):
        try:
            return importlib.import_module(module_name)
        except (ImportError, TypeError, ValueError):
            continue
    return None


def setup_figure(ds_or_name):
    """The standard figure of a set-up's results, ``figure(dataset)``: the
    one its :class:`~spectralcell.setups.spec.SetupSpec` names, else the
    function ``figure`` of its module (:func:`setup_module`, for a set-up
    registered without a spec); None when there is none."""
    from . import setups

    name = ds_or_name if isinstance(ds_or_name, str) else ds_or_name.attrs.get("setup")
    own = getattr(getattr(setups, "SPECS", {}).get(name), "figure", None)
    return own if callable(own) else getattr(setup_module(ds_or_name), "figure", None)


def figure(ds):
    """The standard figure of a result: a sweep's summary (:func:`sweep_figure`),
    the set-up's figure (:func:`setup_figure`, by the ``setup`` attribute) for
    a completed run, or else :func:`overview_figure`. Returns the Figure."""
    if is_sweep(ds):
        return sweep_figure(ds)
    maker = setup_figure(ds)
    if maker is not None and "stress_trace" in ds and ds.attrs.get("status") != "running":
        return maker(ds)
    return overview_figure(ds)


def variable_figure(ds, var, time=None):
    """The figure of one variable (``spectralcell plot --var``): a field →
    its map (the final state, or the snapshot nearest ``time``, s); a time
    series → against time, a profile or curve → against its coordinate, or
    as the set-up draws it (its module's ``variable_axes``:
    ``mean_displacement_change`` with its fit, ``plate_force`` with its
    contact law);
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
    own = getattr(setup_module(ds), "variable_axes", None)
    if own is None or own(ds, var, ax) is None:   # not drawn the set-up's way
        if data.dims == ("time",):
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
