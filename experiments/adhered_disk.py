"""MODEL.md reference set-up 1: the adhered, contracting disk with a nucleus.

Reproduces

* 1a  homogeneous adhesion, (E_N/E_C, R_N/R_C) = (10, 0.5), (10, 0.75), (1, 0.5),
      compared with the analytic Bessel solution (:mod:`spectralcell.analytic`);
* 1b  adhesion on a ring R_Y <= r <= R_C only, R_Y/R_C = 0.5, 0.6, 0.7, 0.8
      (E_N/E_C = 10, R_N/R_C = 0.5);
* 1c  contraction restricted to the cytoplasm, f = 0, 0.2, 0.5, 1
      (E_N/E_C = 2, R_N/R_C = 0.5);
* width  interface-width convergence of the 1a cases: the relative error of the
      edge displacement u_r(r_C) against the analytic solution at w = 0.5, 0.35
      and 0.25 µm and its extrapolation error(w) = a + b w + c w² to w -> 0.

Every run is saved as ``<out>/adhered-disk_<case>.nc``; the figures are PNGs in
``<out>``; ``<out>/adhered_disk_summary.csv`` (and ``.json``, with the width
fits) tabulate the edge displacements. Runs are executed one after the other
(one process, single-threaded FFTs).

Usage (from the repository root)::

    PYTHONPATH=. python experiments/adhered_disk.py                 # everything
    PYTHONPATH=. python experiments/adhered_disk.py --only 1a
    PYTHONPATH=. python experiments/adhered_disk.py --only width --reuse

``--scheme`` picks the mechanics scheme of every run (default semi-implicit,
dt = 0.01 s, t_end = 10 s, equilibrium tolerance 1e-3; implicit-pcg uses
dt = 0.01 s, t_end = 20 s, tolerance 1e-4). The default is semi-implicit
because one implicit-pcg run at 512² took 23 min on the 2-core machine of
experiments/README.md, against ~1-2 min semi-implicit; with
``--scheme implicit-pcg --discretisation rotated --equilibrium-method static``
all four sets run in about 2 min (docs/validation.md, "Set-up 1 with
rotated differences and static steps").
``--interface-model``, ``--discretisation`` and ``--equilibrium-method``
pass the set-up's options of those names to every run (e.g. ``--only width
--interface-model second-order``). ``--case`` restricts a
set to the named cases (e.g. ``--only 1a --case 1a-E10-R0.5-w0.5``).
``--reuse`` loads an existing result file instead of running it again when its
parameters match.
"""

from __future__ import annotations

import argparse
import csv
import json
import logging
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import xarray as xr

import spectralcell as sc

logger = logging.getLogger("adhered_disk")

SETS = ("1a", "1b", "1c", "width")

#: scheme-specific numerics (see experiments/README.md for why)
SCHEME_SETTINGS = {
    "implicit-pcg": {"dt": 0.01, "equilibrium_tolerance": 1e-4, "t_end": 20.0},
    "semi-implicit": {"dt": 0.01, "equilibrium_tolerance": 1e-3, "t_end": 10.0},
}

WIDTHS = (0.5, 0.35, 0.25)
TARGETS = {0.5: 0.08, 0.25: 0.04, 0.0: 0.01}   # |relative edge error| targets of the issue


@dataclass
class Case:
    """One run of the adhered-disk set-up."""

    name: str
    label: str
    parameters: dict = field(default_factory=dict)

    @property
    def width(self) -> float:
        return self.parameters.get("interface_width", 0.5)


def _fmt(value: float) -> str:
    return f"{value:g}"


def case_1a(stiffness_ratio, nucleus_radius_ratio, width=0.5) -> Case:
    return Case(f"1a-E{_fmt(stiffness_ratio)}-R{_fmt(nucleus_radius_ratio)}-w{_fmt(width)}",
                f"$E_N/E_C$ = {_fmt(stiffness_ratio)}, $R_N/R_C$ = {_fmt(nucleus_radius_ratio)}",
                {"stiffness_ratio": stiffness_ratio, "nucleus_radius_ratio": nucleus_radius_ratio,
                 "interface_width": width})


CASES_1A = [(10.0, 0.5), (10.0, 0.75), (1.0, 0.5)]


def cases(which: str) -> list[Case]:
    """The runs of one set."""
    if which == "1a":
        return [case_1a(e, r) for e, r in CASES_1A]
    if which == "width":
        return [case_1a(e, r, w) for w in WIDTHS for e, r in CASES_1A]
    if which == "1b":
        return [Case(f"1b-ring{_fmt(ring)}", f"$R_Y/R_C$ = {_fmt(ring)}",
                     {"stiffness_ratio": 10.0, "nucleus_radius_ratio": 0.5,
                      "ring_radius_ratio": ring})
                for ring in (0.5, 0.6, 0.7, 0.8)]
    if which == "1c":
        return [Case(f"1c-f{_fmt(f)}", f"$f$ = {_fmt(f)}",
                     {"stiffness_ratio": 2.0, "nucleus_radius_ratio": 0.5, "f": f})
                for f in (0.0, 0.2, 0.5, 1.0)]
    raise ValueError(f"unknown set {which!r}; valid: {SETS}")


def scheme_for(which: str, args) -> str:
    """The mechanics scheme of a set (one for all sets, see ``--scheme``)."""
    return args.scheme


# ----------------------------------------------------------------------------- running

def _matches(ds: xr.Dataset, parameters: dict) -> bool:
    """True when ``ds`` was run with ``parameters`` and finished (at equilibrium or t_end)."""
    stored = json.loads(ds.attrs["parameters"])["setup"]
    finished = str(ds.attrs.get("status", "")).startswith(("completed", "stopped"))
    return finished and all(stored.get(k) == v for k, v in parameters.items())


def _choices(args) -> dict:
    """The model and discretisation options given on the command line."""
    chosen = {"interface_model": args.interface_model, "discretisation": args.discretisation,
              "equilibrium_method": args.equilibrium_method}
    return {k: v for k, v in chosen.items() if v is not None}


def run_case(case: Case, scheme: str, args) -> tuple[xr.Dataset, bool]:
    """Run (or, with --reuse, load) one case and save it; returns (dataset, ran)."""
    parameters = {**case.parameters, **_choices(args), "grid": args.grid, "scheme": scheme,
                  **SCHEME_SETTINGS[scheme]}
    path = args.out / f"adhered-disk_{case.name}.nc"
    if args.reuse and path.exists():
        with xr.open_dataset(path) as stored:
            if _matches(stored, parameters):
                logger.info("%s: reusing %s", case.name, path)
                return stored.load(), False
        logger.info("%s: %s has other parameters, running again", case.name, path)
    run = sc.setups.adhered_disk(**parameters)
    logger.info("%s: running %r", case.name, run)
    start = time.perf_counter()
    ds = run.execute(progress=args.progress)
    elapsed = time.perf_counter() - start
    sc.write_netcdf(ds, path, overwrite=True)
    logger.info("%s: %d steps, t = %.3g s, converged = %d, %.1f s wall; r_C = %.4f µm, "
                "u(r_C) = %.4f µm (analytic %.4f µm, error %+.2f %%)", case.name,
                int(ds["steps"]), float(ds["time"][-1]), int(ds["converged"]), elapsed,
                float(ds["equilibrium_cell_radius"]), float(ds["edge_displacement_simulated"]),
                float(ds["edge_displacement_analytic"]),
                100 * float(ds["edge_displacement_error"]))
    return ds, True


# ----------------------------------------------------------------------------- summary

SUMMARY_COLUMNS = ["case", "set", "scheme", "interface_model", "discretisation",
                   "equilibrium_method", "grid", "w_um", "stiffness_ratio",
                   "nucleus_radius_ratio", "ring_radius_ratio", "f", "r_C_um", "r_N_um",
                   "u_sim_rC_um", "u_analytic_rC_um", "relative_error", "steps", "t_final_s",
                   "final_residual", "wall_time_s", "converged"]


def summary_row(case: Case, which: str, ds: xr.Dataset) -> dict:
    p = json.loads(ds.attrs["parameters"])["setup"]
    if "final_residual" in ds:
        residual = float(ds["final_residual"])
    elif "equilibrium_residual" in ds:
        residual = float(ds["equilibrium_residual"][-1])
    else:
        residual = np.nan
    return {
        "case": case.name, "set": which, "scheme": p["scheme"],
        "interface_model": p.get("interface_model", "seed"),
        "discretisation": p.get("discretisation", "fourier"),
        "equilibrium_method": p.get("equilibrium_method", "march"), "grid": p["grid"],
        "w_um": p["interface_width"], "stiffness_ratio": p["stiffness_ratio"],
        "nucleus_radius_ratio": p["nucleus_radius_ratio"],
        "ring_radius_ratio": p["ring_radius_ratio"], "f": p["f"],
        "r_C_um": float(ds["equilibrium_cell_radius"]),
        "r_N_um": float(ds["equilibrium_nucleus_radius"]),
        "u_sim_rC_um": float(ds["edge_displacement_simulated"]),
        "u_analytic_rC_um": float(ds["edge_displacement_analytic"]),
        "relative_error": float(ds["edge_displacement_error"]),
        "steps": int(ds["steps"]), "t_final_s": float(ds["time"][-1]),
        "final_residual": residual,
        "wall_time_s": float(ds["wall_time"]), "converged": int(ds["converged"]),
    }


def write_summary(rows: list[dict], fits: dict, out: Path):
    """Merge ``rows`` into the CSV/JSON summary (rows of other sets are kept)."""
    path = out / "adhered_disk_summary.csv"
    existing = {}
    if path.exists():
        with open(path, newline="") as handle:
            for row in csv.DictReader(handle):
                existing[row["set"], row["case"]] = row
    for row in rows:
        existing[row["set"], row["case"]] = row
    order = {name: i for i, name in enumerate(SETS)}
    ordered = sorted(existing.values(), key=lambda r: (order.get(r["set"], 99), r["case"]))
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, SUMMARY_COLUMNS)
        writer.writeheader()
        for row in ordered:
            writer.writerow({k: row[k] for k in SUMMARY_COLUMNS})
    json_path = out / "adhered_disk_summary.json"
    document = {"runs": [], "width_fits": {}}
    if json_path.exists():
        document = json.loads(json_path.read_text())
    document["runs"] = ordered
    document["width_fits"].update(fits)
    document["targets"] = {"|error| at w=0.5": TARGETS[0.5], "|error| at w=0.25": TARGETS[0.25],
                           "|extrapolated error| at w->0": TARGETS[0.0]}
    json_path.write_text(json.dumps(document, indent=1, default=float))
    logger.info("summary: %s, %s", path, json_path)


# ----------------------------------------------------------------------------- figures

def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 10, "axes.grid": True, "grid.alpha": 0.3})
    return plt


COLOURS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]


def _setup(ds):
    return json.loads(ds.attrs["parameters"])


def figure_displacement(results, which, scheme, out: Path):
    """u_r/r_C against r/R_C: simulation solid, analytic dashed, one colour per case;
    left the whole cell, right a zoom on the edge boundary layer."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), constrained_layout=True,
                             gridspec_kw={"width_ratios": [1.25, 1]})
    zoom = (0.7, 1.1)
    window = []
    for colour, (case, ds) in zip(COLOURS, results):
        p = _setup(ds)["setup"]
        r_c = float(ds["equilibrium_cell_radius"])
        x = ds["radius"].values / p["cell_radius"]
        error = 100 * float(ds["edge_displacement_error"])
        inside = (x >= zoom[0]) & (x <= zoom[1])
        for name in ("u_r_profile", "u_r_analytic"):
            window.extend(ds[name].values[inside] / r_c)
        for ax in axes:
            ax.plot(x, ds["u_r_profile"].values / r_c, "-", color=colour, lw=1.6,
                    label=f"{case.label}  (edge error {error:+.1f} %)")
            ax.plot(x, ds["u_r_analytic"].values / r_c, "--", color=colour, lw=1.3)
            ax.plot(r_c / p["cell_radius"], float(ds["edge_displacement_simulated"]) / r_c,
                    "o", color=colour, ms=4)
            ax.plot(r_c / p["cell_radius"], float(ds["edge_displacement_analytic"]) / r_c,
                    "x", color=colour, ms=6)
    axes[0].plot([], [], "k-", label="simulation (dot: at ρ = ½)")
    axes[0].plot([], [], "k--", label="analytic on the equilibrium domain (cross: at $r_C$)")
    for ax in axes:
        ax.axhline(0, color="0.4", lw=0.6)
        ax.set_xlabel("$r/R_C$")
    axes[0].set_xlim(0, 1.15)
    axes[0].set_ylabel("$u_r/r_C$")
    axes[0].legend(fontsize=8, loc="lower left")
    axes[1].set_xlim(*zoom)
    low, high = np.nanmin(window), np.nanmax(window)
    axes[1].set_ylim(low - 0.05 * (high - low), high + 0.05 * (high - low))
    axes[1].set_title("zoom on the edge", fontsize=10)
    fig.suptitle(f"Set-up {which}: radial displacement along +x ({scheme}, "
                 f"{_setup(results[0][1])['setup']['grid']}², w = "
                 f"{_fmt(results[0][0].width)} µm)", fontsize=11)
    path = out / f"adhered-disk_{which}_displacement.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure_phase_fields(results, which, scheme, out: Path):
    """ρ and ψ along +x against r/R_C."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True, sharey=True)
    for colour, (case, ds) in zip(COLOURS, results):
        p = _setup(ds)["setup"]
        x = ds["radius"].values / p["cell_radius"]
        axes[0].plot(x, ds["rho_profile"].values, color=colour, label=case.label)
        axes[1].plot(x, ds["psi_profile"].values, color=colour, label=case.label)
        axes[1].plot(p["nucleus_radius_ratio"], 0.5, "o", color=colour, ms=4, mfc="none")
    axes[0].plot(1.0, 0.5, "o", color="0.3", ms=5, mfc="none")
    axes[0].set_title("cell phase field ρ (open dot: initial edge $R_C$)", fontsize=10)
    axes[1].set_title("nucleus phase field ψ (open dots: initial edge $R_N$)", fontsize=10)
    for ax in axes:
        ax.axhline(0.5, color="0.5", lw=0.6, ls=":")
        ax.set_xlim(0, 1.15)
        ax.set_xlabel("$r/R_C$")
    axes[0].set_ylabel("phase field")
    axes[0].legend(fontsize=8, loc="lower left")
    fig.suptitle(f"Set-up {which}: equilibrium phase-field profiles along +x ({scheme})",
                 fontsize=11)
    path = out / f"adhered-disk_{which}_phase-fields.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure_stress_maps(results, which, scheme, out: Path):
    """tr(Σ)/(σ0 d) maps, one panel per case, shared colour scale, with contours."""
    plt = _pyplot()
    n = len(results)
    fig, axes = plt.subplots(1, n, figsize=(3.3 * n + 1.0, 3.7), constrained_layout=True,
                             squeeze=False)
    axes = axes[0]
    maps = []
    for case, ds in results:
        setup = _setup(ds)
        scale = setup["setup"]["active_stress"] * setup["cell"]["thickness"]
        maps.append(ds["stress_trace"].values / scale)
    low = min(float(np.nanmin(m)) for m in maps)
    high = max(float(np.nanmax(m)) for m in maps)
    if low < -0.02 * high:      # both signs: diverging map centred on zero
        cmap, vmin, vmax = "RdBu_r", -max(high, -low), max(high, -low)
    else:                       # (numerically) non-negative: sequential map from 0
        cmap, vmin, vmax = "viridis", 0.0, high
    half = 1.15 * _setup(results[0][1])["setup"]["cell_radius"]
    mesh = None
    for ax, (case, ds), values in zip(axes, results, maps):
        x, y = ds["x"].values, ds["y"].values
        keep_x, keep_y = np.abs(x) <= half, np.abs(y) <= half
        mesh = ax.pcolormesh(x[keep_x], y[keep_y], values[np.ix_(keep_y, keep_x)],
                             shading="auto", cmap=cmap, vmin=vmin, vmax=vmax,
                             rasterized=True)
        line = "w" if cmap == "viridis" else "k"
        ax.contour(x, y, ds["rho"].values, levels=[0.5], colors=line, linewidths=1.0)
        ax.contour(x, y, ds["psi"].values, levels=[0.5], colors=line, linewidths=0.9,
                   linestyles="--")
        ring = _setup(ds)["setup"]["ring_radius_ratio"] * _setup(ds)["setup"]["cell_radius"]
        if ring > 0:
            theta = np.linspace(0, 2 * np.pi, 200)
            ax.plot(ring * np.cos(theta), ring * np.sin(theta), color="tab:red", lw=1.2, ls=":")
        ax.set_xlim(-half, half)
        ax.set_ylim(-half, half)
        ax.set_aspect("equal")
        ax.set_title(case.label, fontsize=10)
        ax.set_xlabel("x [µm]")
        ax.grid(False)
    axes[0].set_ylabel("y [µm]")
    units = results[0][1]["stress_trace"].attrs.get("units", "nN/µm")
    fig.colorbar(mesh, ax=list(axes), shrink=0.9,
                 label=f"tr Σ / (σ0 d)  [1];  σ0 d = 1 {units}")
    extra = "; dotted: adhesion ring $R_Y$" if which == "1b" else ""
    fig.suptitle(f"Set-up {which}: tr Σ/(σ0 d) at equilibrium; solid: ρ = ½, dashed: ψ = ½"
                 f"{extra} ({scheme})", fontsize=10)
    path = out / f"adhered-disk_{which}_stress-maps.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure_history(results, which, scheme, out: Path):
    """Equilibrium residual and edge-displacement error against time, per run."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.0), constrained_layout=True)
    styles = {0.5: "-", 0.25: "--"}
    settled = []
    for index, (case, ds) in enumerate(results):
        colour = COLOURS[[k for k in CASES_1A].index(
            (case.parameters["stiffness_ratio"], case.parameters["nucleus_radius_ratio"]))
            if which == "width" else index]
        t = ds["time"].values
        analytic = float(ds["edge_displacement_analytic"])
        label = f"{case.label}, w = {_fmt(case.width)} µm"
        style = styles.get(case.width, ":")
        axes[0].loglog(t, ds["equilibrium_residual"].values, style, color=colour, label=label)
        axes[1].semilogx(t, 100 * (ds["edge_displacement"].values - analytic) / abs(analytic),
                         style, color=colour)
        axes[2].semilogx(t, ds["edge_radius"].values, style, color=colour)
        settled.extend(ds["edge_radius"].values[t > 0.1])
    axes[0].axhline(SCHEME_SETTINGS[scheme]["equilibrium_tolerance"], color="0.4", lw=0.8,
                    ls=":")
    axes[0].set_ylabel("equilibrium residual")
    axes[1].set_ylabel("edge error vs final analytic [%]")
    axes[1].set_ylim(-2, 15)
    axes[2].set_ylabel("radius of ρ = ½ along +x [µm]")
    axes[2].set_ylim(min(settled) - 0.05, max(settled) + 0.05)
    from matplotlib.ticker import NullFormatter

    for ax in axes:
        ax.set_xlabel("time [s]")
        ax.set_xlim(left=1e-2)
        ax.xaxis.set_minor_formatter(NullFormatter())
    axes[0].legend(fontsize=7)
    name = "1a width study" if which == "width" else which
    fig.suptitle(f"Set-up {name}: approach to equilibrium ({scheme}; the error uses the "
                 f"analytic value of the final domain)", fontsize=10)
    path = out / f"adhered-disk_{which}_history.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def width_fits(results_by_width: dict) -> dict:
    """Extrapolation of the edge error of each 1a case to w -> 0.

    With two widths: error(w) = a + b w. With three or more: error(w) =
    a + b w + c w² (least squares), the next term of the expansion in w;
    the linear fit through the two smallest widths is kept beside it.
    """
    fits = {}
    for e, r in CASES_1A:
        key = f"E{_fmt(e)}-R{_fmt(r)}"
        points = sorted((w, float(ds["edge_displacement_error"]))
                        for (ew, er, w), ds in results_by_width.items() if (ew, er) == (e, r))
        if len(points) < 2:
            continue
        w, err = np.array(points).T
        b_lin, a_lin = np.polyfit(w[:2], err[:2], 1)
        fit = {"widths_um": w.tolist(), "errors": err.tolist(),
               "linear_smallest_two": {"a": float(a_lin), "b_per_um": float(b_lin)}}
        if len(w) >= 3:
            c, b, a = np.polyfit(w, err, 2)
            fit.update(model="a + b w + c w^2", a_extrapolated=float(a), b_per_um=float(b),
                       c_per_um2=float(c))
        else:
            fit.update(model="a + b w", a_extrapolated=float(a_lin), b_per_um=float(b_lin))
        # the observed order: the log-log slope of |error| between the
        # widest and the narrowest width (1 first order, 2 second)
        fit["order"] = float(np.log(abs(err[-1] / err[0])) / np.log(w[-1] / w[0]))
        fit["pass"] = {f"w={_fmt(wi)}": bool(abs(ei) <= TARGETS.get(wi, np.inf))
                       for wi, ei in zip(w, err) if wi in TARGETS} | {
            "w->0": bool(abs(fit["a_extrapolated"]) <= TARGETS[0.0])}
        fits[key] = fit
    return fits


def figure_width(results_by_width, fits, scheme, out: Path):
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.2, 4.4), constrained_layout=True)
    grid_w = np.linspace(0, 0.55, 50)
    markers = {"E10-R0.5": ("o", None, 8), "E10-R0.75": ("^", None, 8), "E1-R0.5": ("s", "none", 9)}
    for colour, (e, r) in zip(COLOURS, CASES_1A):
        key = f"E{_fmt(e)}-R{_fmt(r)}"
        if key not in fits:
            continue
        fit = fits[key]
        marker, face, size = markers.get(key, ("o", None, 7))
        ax.plot(fit["widths_um"], 100 * np.array(fit["errors"]), marker, color=colour, ms=size,
                mfc=face, mew=1.5,
                label=f"$E_N/E_C$ = {_fmt(e)}, $R_N/R_C$ = {_fmt(r)}:  a = "
                      f"{100 * fit['a_extrapolated']:+.2f} %")
        curve = fit["a_extrapolated"] + fit["b_per_um"] * grid_w + fit.get("c_per_um2", 0.0) * grid_w ** 2
        ax.plot(grid_w, 100 * curve, "-",
                color=colour, lw=1.1)
        ax.plot(0, 100 * fit["a_extrapolated"], "D", color=colour, mfc="none", ms=6)
    from matplotlib.patches import Rectangle

    for w, target in TARGETS.items():
        ax.add_patch(Rectangle((w - 0.018, -100 * target), 0.036, 200 * target,
                               facecolor="0.85", edgecolor="0.45", lw=0.8, zorder=0))
    ax.add_patch(Rectangle((0, 0), 0, 0, facecolor="0.85", edgecolor="0.45", lw=0.8,
                           label="targets: |error| ≤ 8 %, 4 %, 1 % (w → 0)"))
    ax.axhline(0, color="0.4", lw=0.6)
    ax.set_xlim(-0.03, 0.56)
    ax.set_xlabel("interface width w [µm]")
    ax.set_ylabel("relative edge-displacement error [%]\n(u_sim(r_C) − u_an(r_C)) / |u_an(r_C)|")
    ax.set_title(f"Set-up 1a: interface-width convergence ({scheme})\n"
                 f"lines: error = a + b w (+ c w² with three widths), open diamonds: a at w → 0", fontsize=10)
    ax.legend(fontsize=8)
    path = out / "adhered-disk_width-convergence.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------- main

def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--grid", type=int, default=512, help="grid points per side (512)")
    parser.add_argument("--scheme", default="semi-implicit",
                        choices=tuple(SCHEME_SETTINGS),
                        help="mechanics scheme of every run (default semi-implicit)")
    parser.add_argument("--interface-model", choices=("seed", "second-order"),
                        help="interface model of every run (default: the set-up's, seed)")
    parser.add_argument("--discretisation", choices=("auto", "fourier", "rotated"),
                        help="mechanics discretisation (default: the set-up's, auto)")
    parser.add_argument("--equilibrium-method", choices=("auto", "march", "static"),
                        help="how the runs reach equilibrium (default: the set-up's, auto)")
    parser.add_argument("--t-end", type=float,
                        help="override the largest simulated time t_end, s (a convergence check)")
    parser.add_argument("--equilibrium-tolerance", type=float,
                        help="override the equilibrium tolerance (a convergence check)")
    parser.add_argument("--case", action="append",
                        help="run only the named case(s) of the selected sets (repeatable)")
    parser.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    parser.add_argument("--only", choices=SETS, action="append",
                        help="run only this set (repeatable); default: all")
    parser.add_argument("--reuse", action="store_true",
                        help="load existing result files with matching parameters")
    parser.add_argument("--progress", action="store_true", help="show progress bars")
    args = parser.parse_args(argv)
    for settings in SCHEME_SETTINGS.values():
        if args.t_end is not None:
            settings["t_end"] = args.t_end
        if args.equilibrium_tolerance is not None:
            settings["equilibrium_tolerance"] = args.equilibrium_tolerance
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s",
                        datefmt="%H:%M:%S", stream=sys.stdout)
    args.out.mkdir(parents=True, exist_ok=True)
    logger.info("spectralcell %s from %s", sc.__version__, Path(sc.__file__).parent)
    selected = args.only or list(SETS)
    start = time.perf_counter()
    timings = {}
    rows, fits = [], {}
    done = {}          # case name -> dataset, so that width reuses the 1a runs
    for which in [s for s in SETS if s in selected]:
        set_start = time.perf_counter()
        scheme = scheme_for(which, args)
        results = []
        executed = 0
        selected_cases = [c for c in cases(which) if not args.case or c.name in args.case]
        if not selected_cases:
            continue
        for case in selected_cases:
            if case.name in done and _matches(done[case.name], {
                    **case.parameters, **_choices(args), "scheme": scheme, "grid": args.grid,
                    **SCHEME_SETTINGS[scheme]}):
                ds = done[case.name]
            else:
                ds, ran = run_case(case, scheme, args)
                executed += ran
                done[case.name] = ds
            results.append((case, ds))
            rows.append(summary_row(case, which, ds))
        if which == "width":
            by_width = {(c.parameters["stiffness_ratio"], c.parameters["nucleus_radius_ratio"],
                         c.width): ds for c, ds in results}
            fits = width_fits(by_width)
            for key, fit in fits.items():
                logger.info("width %s: errors %s at w = %s µm; order %.2f; extrapolated a = "
                            "%+.3f %% (b = %+.3f %%/µm); pass %s", key,
                            ", ".join(f"{100 * e:+.2f} %" for e in fit["errors"]),
                            fit["widths_um"], fit["order"], 100 * fit["a_extrapolated"],
                            100 * fit["b_per_um"], fit["pass"])
            logger.info("figure %s", figure_width(by_width, fits, scheme, args.out))
            logger.info("figure %s", figure_history(results, which, scheme, args.out))
        else:
            for maker in (figure_displacement, figure_phase_fields, figure_stress_maps):
                logger.info("figure %s", maker(results, which, scheme, args.out))
        elapsed = time.perf_counter() - set_start
        if executed:        # keep the timing of the last invocation that ran the set
            timings[which] = elapsed
        logger.info("set %s done in %.1f s (%d run(s) executed)", which, elapsed, executed)
    write_summary(rows, fits, args.out)
    total = time.perf_counter() - start
    timing_path = args.out / "adhered_disk_timing.json"
    previous = json.loads(timing_path.read_text()) if timing_path.exists() else {}
    previous.update({k: round(v, 1) for k, v in timings.items()})
    if timings:
        previous["last_invocation_total_s"] = round(total, 1)
        previous["last_invocation_sets"] = selected
    timing_path.write_text(json.dumps(previous, indent=1))
    logger.info("all done in %.1f s (%.1f min)", total, total / 60)
    return 0


if __name__ == "__main__":
    sys.exit(main())
