"""Set-up 4 of docs/model.md: a cell compressed between two parallel plates.

A round cell (R_C = 12.5 µm) with a concentric nucleus lies between two
rigid plates normal to the second grid axis (z in axial symmetry, y in
plane strain), which start just off it and move together one grid spacing
at a time, each time waiting for mechanical equilibrium (quasi-static),
optionally retracting the same way afterwards. No active stress; ν_C = ν_N
= 0.48; the plates push through the excluded-volume force with α = 6 kPa.

Geometry: ``axisymmetric`` (a sphere; the plate force in nN) or
``plane-strain`` (the cross-section of a long cylinder; the force per
length F/L is kept and F = (F/L)·L with L = 4/3 R_C, the length of the
cylinder with the sphere's volume). Shape: ``sphere`` (a disk of radius
R_C on the grid) or ``pancake``, a flattened cell of the sphere's volume:
an ellipse of semi-axes a = 2^(1/3) R_C (in the plane of the plates) and
c = 2^(−2/3) R_C (between them) on a domain twice as wide as high (the
model: 512 × 256).

Outputs: ``plate_force(compression)`` with compression = δ/(2R_C) at the
equilibrium that ends each step, δ = H₀ − H, H the height of the cell (its
ρ = ½ extent between the plates through the centre) and H₀ its initial
height (2R_C for the sphere). The plates act through a diffuse
excluded-volume force, so the cell's surface is not exactly at the plates'
faces h: it is touched before the faces reach it and sinks a little into
them; the cell's own height is what a rigid plate would set.
``plate_face(compression)`` keeps h. With cortical tension (``surface_tension``
> 0, set-up 5 of docs/model.md) the cell first relaxes under it, H₀ is its relaxed
height 2r_C and the compression is δ/(2r_C). The contact law is fitted for δ/(2R_C)
>= ``fit_from``: in axial symmetry Hertz's F = (sqrt(2R) E'/3) δ^{3/2}
(R = R_C; for the pancake the radius of curvature of its poles, a²/c),
with ``effective_modulus`` = E'(1 − ν²), its error, R² and the log-log
slope; in plane strain δ = a (F/L) ln(B/sqrt(F/L)) with
``effective_modulus`` = 4(1 − ν²)/(πa). Snapshots of the fields at the end
of every step.

Interface models (docs/model.md, "Obstacles, plates and cortical
tension"): with ``interface_model = "seed"`` (the default) the plates push
with the excluded-volume force α ρ φ_o² ∇h(ρ)/f on the cell's tail; with
``"second-order"`` with the surface contact
(:class:`~spectralcell.contacts.SurfacePlates`), a penalty k = α/w on the
overlap of the cell's ρ = ½ surface with each face (α = 6 kPa, w = 0.5 µm:
k = 12 kPa/µm), beside the second-order model's suppression and moduli.
That contact exerts nothing before the faces reach the surface, so its
compression steps start at the first face position inside the cell's
initial surface; it is read from ρ, which a step moves after the
mechanics, and limits the step to 1.5 ξw/(0.75k) (3.3·10⁻⁴ s at the
defaults). With ``phase_advection = "exact"`` its increment spring
k|∇h(ρ)| in the implicit operator
(:meth:`~spectralcell.contacts.SurfacePlates.increment_stiffness`) lifts that
limit (about ten times fewer steps at 256²); with the damped transport the
longer steps would move the equilibrium
(:func:`~spectralcell.setups.spec.increment_spring`).

The source's readings (docs/model.md, "The source's readings"), on the
same ``compression`` dimension: ``plate_force_seed``, its compression force
F_seed = ∫|∇·Σ| ρ dV over the whole domain (both plates) at each step's
equilibrium ((F/L)·L in plane strain; every step as ``seed_force``), and
``plate_travel`` δ = H₀ − 2h, the plates' travel since first contact (the
gap 2h between the faces equal to the cell's height H₀; negative before).
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from .. import diagnostics, energetics, io, shapes
from ..fits import fit_cylinder, fit_hertz
from ..contacts import SurfacePlates
from ..forces import CorticalTension, Plates
from ..geometry import make_geometry
from ..grid import Grid
from ..params import Cell
from ..protocols import Stage, quasi_static_stages
from ..runner import Run, complete_dataset, time_coordinate
from ..series import Diagnostics
from .spec import (Parameter, SetupSpec, add_cell_diagnostics, cell_from, check_interface_width,
                   field_parameter, increment_spring, material_parameters, numerics_parameters,
                   table)

NAME = "plate-compression"

#: the diffusion of the obstacle field of docs/model.md, 'Obstacles, plates
#: and cortical tension' (sets the width of its edge)
OBSTACLE_DIFFUSION = 0.625

PARAMETERS = table(
    Parameter("geometry", "axisymmetric", choices=("axisymmetric", "plane-strain"),
              doc="axisymmetric: a sphere; plane-strain: the cross-section of a cylinder"),
    Parameter("stiffness_ratio", 1.0, "1", 0.0, 1000.0, low_open=True, doc="E_N/E_C"),
    Parameter("nucleus_volume_fraction", 0.125, "1", 0.0, 1.0, low_open=True,
              high_open=True,
              doc="V_N/V_C of the sphere: R_N = R_C (V_N/V_C)^(1/3) in both geometries"),
    Parameter("shape", "sphere", choices=("sphere", "pancake"),
              doc="sphere, or pancake: a flattened cell of the same volume (2:1 domain)"),
    Parameter("max_compression", 0.1, "1", 0.0, 0.5, low_open=True,
              doc="largest δ/(2R_C)"),
    Parameter("surface_tension", 0.0, "nN/µm", 0.0, None, doc="cortical tension λ_S"),
    *material_parameters("axisymmetric", poisson_ratio={"default": 0.48, "high_open": True}),
    Parameter("grid", 256, "1", 16, 8192, integer=True,
              doc="grid points per side (the model: 512)"),
    Parameter("excluded_volume", 6.0, "kPa", 0.0, None, low_open=True,
              doc="α of the plates' excluded-volume force"),
    Parameter("cell_radius", 12.5, "µm", 0.0, None, low_open=True, doc="R_C"),
    Parameter("domain_size", 50.0, "µm", 0.0, None, low_open=True, doc="side of the domain"),
    field_parameter(Cell, "interface_width", doc="w"),
    Parameter("plate_clearance", 1.0, "µm", 0.0, None,
              doc="gap between each plate and the cell at the start"),
    Parameter("plate_step", 0.0, "µm", 0.0, None,
              doc="plate travel per quasi-static step (0: one grid spacing)"),
    Parameter("retract", 0, "1", 0, 1, integer=True,
              doc="1: move the plates back to the start the same way afterwards"),
    Parameter("step_duration", 10.0, "s", 0.0, None, low_open=True,
              doc="longest time of one quasi-static step (each ends at equilibrium)"),
    Parameter("fit_from", 0.02, "1", 0.0, 0.5,
              doc="the law is fitted for δ/(2R_C) >= fit_from"),
    # the equilibrium after each plate step depends on the path of the
    # interface through the transient; with the BDF2 coupling of the phase
    # fields a local error of 10⁻³ of u per step keeps the forces within
    # 0.15 % of fixed steps of 10⁻⁴ s (the first-order coupling needed 3·10⁻⁵
    # for 0.2 %)
    # and the quasi-static relaxation needs no accurate inner solve per step:
    # 0.3 of the initial residual halves the wall time (forces within 0.15 %)
    # before the plates touch the cell the drive is the overlap of the two
    # edges' tails, 10⁻¹⁰–10⁻⁵ of the last step's: relative to it alone the
    # first steps of the 512², w = 0.25 µm curve took 8 300 of its 11 800
    # time steps (docs/model.md, "Equilibrium test")
    *numerics_parameters(1e-3, "relative force residual that ends each step",
                         error_tolerance=1e-3, cg_tolerance=0.3, dt=0.01, speed_floor=0.1,
                         speed_floor_doc="the drive of the equilibrium residual is taken "
                                         "at least ξ × this: a plate step off the cell ends "
                                         "once the cell moves slower than "
                                         "equilibrium_tolerance × this"),
)


def _check_fits(p, grid, semi_wide, semi_high, start):
    """ValueError for a cell, a nucleus or a plate step that does not fit."""
    length, radius, width = p["domain_size"], p["cell_radius"], p["interface_width"]
    check_interface_width(width, grid, p["grid"], length)
    margin = 4 * width + 1.0
    if start + margin > grid.lengths[0] / 2 or semi_wide + 4 * width + 2.0 > length / 2:
        raise ValueError(
            f"cell_radius = {radius} µm (shape = {p['shape']!r}) with plate_clearance = "
            f"{p['plate_clearance']} µm does not fit the domain_size = {length} µm: the "
            f"plates need a margin of {margin:g} µm (4 interface_width + 1 µm) beyond "
            f"cell half-height + plate_clearance = {start:g} µm, and the cell 4 "
            f"interface_width + 2 µm beyond its half-width {semi_wide:.4g} µm")
    nucleus_radius = radius * p["nucleus_volume_fraction"] ** (1.0 / 3.0)
    if semi_high - nucleus_radius < 2 * width:
        raise ValueError(
            f"nucleus_volume_fraction = {p['nucleus_volume_fraction']}: the nucleus "
            f"(R_N = {nucleus_radius:.4g} µm) must lie inside the cell (cell_radius = "
            f"{radius} µm, half-height {semi_high:.4g} µm) by 2 interface_width = "
            f"{2 * width:g} µm")
    if 0 < p["plate_step"] < grid.dy / 100:  # (hypothesis found 2e-308 µm: 10³⁰⁸ stages)
        raise ValueError(
            f"plate_step = {p['plate_step']:g} µm is below a hundredth of the grid spacing "
            f"(Δz/100 = {grid.dy / 100:.4g} µm at grid = {p['grid']}): use plate_step >= "
            f"{grid.dy / 100:.4g} µm, or 0 for one grid spacing")
    return nucleus_radius


def layout(parts):
    """The grid (square, or 2:1 for the pancake) and the geometry; the cell's
    semi-axes, nucleus radius and the plates' start in ``parts.facts``."""
    p = parts.parameters
    length, radius = p["domain_size"], p["cell_radius"]
    if p["shape"] == "pancake":
        if p["grid"] % 2:
            raise ValueError(f"grid = {p['grid']} must be even for shape = 'pancake' (the "
                             "domain has grid/2 points between the plates)")
        grid = Grid((p["grid"] // 2, p["grid"]), (length / 2, length))
        semi_wide, semi_high = radius * 2 ** (1 / 3), radius * 2 ** (-2 / 3)
    else:
        grid = Grid.square(p["grid"], length)
        semi_wide = semi_high = radius
    start = semi_high + p["plate_clearance"]
    nucleus_radius = _check_fits(p, grid, semi_wide, semi_high, start)
    parts.facts.update(semi_wide=semi_wide, semi_high=semi_high, plate_start=start,
                       nucleus_radius=nucleus_radius,
                       # the radius of curvature at the poles
                       contact_radius=semi_wide ** 2 / semi_high)
    return grid, make_geometry(p["geometry"])


def cell(p) -> Cell:
    """The passive cell (no active stress)."""
    return cell_from(p, active_stress=0.0, thickness=1.0)


#: k = CONTACT_SCALE α/w of the ``"second-order"`` model's surface contact
CONTACT_SCALE = 1.0


def forces(parts):
    """The plates (and the cortical tension when ``surface_tension`` > 0):
    the excluded-volume plates of the seed model, or with the
    ``"second-order"`` interface model the contact at the cell's surface
    (:class:`~spectralcell.contacts.SurfacePlates`, k = α/w, with its
    increment spring where :func:`~spectralcell.setups.spec.increment_spring` says)."""
    p, cell_ = parts.parameters, parts.cell
    edge = shapes.edge_width(p["interface_width"], OBSTACLE_DIFFUSION, cell_.diffusion)
    start = parts.facts["plate_start"]
    if cell_.interface_model == "second-order":
        width = p["interface_width"]
        terms = [SurfacePlates(parts.grid, start, edge,
                               CONTACT_SCALE * p["excluded_volume"] / width, width,
                               implicit=increment_spring(p))]
    else:
        terms = [Plates(parts.grid, start, edge, p["excluded_volume"], cell_.saturation)]
    if p["surface_tension"] > 0:
        terms.append(CorticalTension(p["surface_tension"], cell_.saturation))
    return terms


def initial_fields(parts):
    """The sphere (disk) or the pancake (ellipse), clear of the plates; its
    height H in ``parts.facts["initial_height"]``."""
    p, grid, facts = parts.parameters, parts.grid, parts.facts
    width = p["interface_width"]
    rho = (shapes.ellipse(grid, facts["semi_wide"], facts["semi_high"], width)
           if p["shape"] == "pancake" else shapes.disk(grid, p["cell_radius"], width))
    parts.force(Plates).check_clear(rho, f"plate_clearance = {p['plate_clearance']} µm")
    facts["initial_height"] = diagnostics.cell_height(rho, grid)
    return rho, shapes.disk(grid, facts["nucleus_radius"], width)


def quasi_static_gaps(parts) -> list:
    """The plates' half gaps (µm) at the end of each compression step (with
    the ``"second-order"`` surface contact only those inside the cell's
    initial surface)."""
    p, start = parts.parameters, parts.facts["plate_start"]
    step = p["plate_step"] or parts.grid.dy
    lowest = parts.facts["semi_high"] - p["cell_radius"] * p["max_compression"]
    count = max(1, math.ceil((start - lowest) / step - 1e-9))
    gaps = [start - step * (i + 1) for i in range(count)]
    gaps[-1] = max(gaps[-1], lowest)
    if parts.cell.interface_model == "second-order":
        # the surface contact exerts nothing before the faces reach the
        # cell's surface: no steps before (their drive would be zero)
        touching = [gap for gap in gaps if gap < parts.facts["semi_high"]]
        gaps = touching or gaps[-1:]
    return gaps


def tension_stages(parts) -> tuple:
    """With cortical tension: relax under it first (set-up 5 of docs/model.md,
    the plates off the cell)."""
    p = parts.parameters
    return (Stage("relax", p["step_duration"], True),) if p["surface_tension"] > 0 else ()


def stages(parts) -> tuple:
    """(Relax,) compress step by step (, retract the same way)."""
    p = parts.parameters
    gaps = quasi_static_gaps(parts)
    programme = tension_stages(parts) + quasi_static_stages(gaps, p["step_duration"],
                                                            "compress")
    if p["retract"]:
        programme += quasi_static_stages(gaps[-2::-1] + [parts.facts["plate_start"]],
                                         p["step_duration"], "retract")
    return programme


#: long name of the source's force (docs/model.md, "The source's readings")
SEED_FORCE = "the source's compression force F_seed = ∫|∇·Σ| ρ dV over the domain (both plates)"


def diagnostics_of(parts) -> Diagnostics:
    """Plate position, plate force and the source's force F_seed (per length
    in plane strain), cell height, ⟨|u|⟩ and volume, every step."""
    grid, geometry, model = parts.grid, parts.geometry, parts.model
    plates = parts.force(Plates)
    weight = geometry.volume_weight(grid)
    axisymmetric = geometry.axisymmetric

    def plate_force(s):
        return plates.plate_force(model.interface_fields(
            s.rho, None if s.phase_hats is None else s.phase_hats[0]), weight)

    def seed_force(s):
        return energetics.seed_compression_force(model, s.rho, s.psi, s.displacement,
                                                 s.displacement_hat)

    table = Diagnostics()
    table.add("plate_position", lambda s: plates.half_gap,
              "µm", "distance h of each plate's face (φ_o = ½) from the centre")
    if axisymmetric:
        table.add("upper_plate_force", plate_force,
                  "nN", "force of the cell on the upper plate, every step")
        table.add("seed_force", seed_force, "nN", f"{SEED_FORCE}, every step")
    else:
        table.add("upper_plate_force_per_length", plate_force,
                  "nN/µm", "force of the cell on the upper plate per length, every step")
        table.add("seed_force_per_length", seed_force, "nN/µm",
                  f"{SEED_FORCE}, per length, every step")
    table.add("cell_height", lambda s: diagnostics.cell_height(s.rho, grid),
              "µm", "height H of the cell: its ρ = ½ extent between the plates through the "
                    "centre")
    return add_cell_diagnostics(table, parts)


STAGE_LONG_NAME = "protocol stage: the quasi-static step (compress 0, 1, …, then retract)"


def _title(p) -> str:
    return (f"Plate compression ({p['geometry']}, {p['shape']}), E_N/E_C = "
            f"{p['stiffness_ratio']:g}, V_N/V_C = {p['nucleus_volume_fraction']:g}")


def plate_compression(**parameters) -> Run:
    """Build the plate-compression run (set-up 4 of docs/model.md).

    Parameters
    ----------
    **parameters
        Any of ``PARAMETERS`` (``spectralcell list plate-compression``):
        ``geometry``, ``stiffness_ratio`` (E_N/E_C), ``nucleus_volume_fraction``,
        ``shape``, ``max_compression`` (of 2R_C), ``surface_tension`` (λ_S),
        ``cytoplasm_modulus`` (E_C), ``friction`` (ξ), ``grid``, ``dt``, ...

    Raises
    ------
    ValueError
        For unknown names or out-of-range values, an interface width under
        two grid spacings, a cell (with the plates' travel) that does not fit
        the domain, or plates that overlap the cell at the start.
    """
    return SPEC(**parameters)


# -- the post-processing ----------------------------------------------------------


def _plate_forces(ds, run, history):
    """(force, force per length or None) of every record, nN (and nN/µm);
    in plane strain ``upper_plate_force`` = (F/L)·L is added to ``ds``."""
    return _per_cylinder_length(ds, run, history, "upper_plate_force",
                                "force of the cell on the upper plate")


def _seed_forces(ds, run, history):
    """(F_seed, F_seed per length or None) of every record, nN (and nN/µm);
    in plane strain ``seed_force`` = (F_seed/L)·L is added to ``ds``."""
    return _per_cylinder_length(ds, run, history, "seed_force", SEED_FORCE)


def _per_cylinder_length(ds, run, history, name, what):
    """The series ``name`` of every record (axial symmetry), or in plane
    strain its per-length series ``name_per_length`` times L = 4/3 R_C,
    added to ``ds`` as ``name``; returns (values, per length or None)."""
    records = history.diagnostics
    if run.model.geometry.axisymmetric:
        return np.asarray(records.get(name, []), dtype=float), None
    per_length = np.asarray(records.get(f"{name}_per_length", []), dtype=float)
    force = per_length * (4.0 / 3.0 * run.parameters["cell_radius"])
    ds[name] = ("time", force, {
        "units": "nN", "long_name": f"{what}, (F/L)·L with L = 4/3 R_C, every step"})
    return force, per_length


def plate_travel(start_height, position):
    """δ_travel = H₀ − 2h (µm): how far the two plates together have moved
    since first contact, the moment their gap 2h equalled the cell's height
    H₀ before the compression (negative before it)."""
    return start_height - 2.0 * np.asarray(position, dtype=float)


#: long name of ``plate_travel`` (docs/model.md, "The source's readings")
TRAVEL = ("the plates' travel from first contact δ = H₀ − 2h (both plates; first contact: "
          "the gap 2h between the faces equal to the cell's height H₀ before the "
          "compression; negative before it)")


def _stage_ends(run, stage):
    """(record index, name) of the last record of each stage that recorded one."""
    ends, names = [], []
    for index, current in enumerate(run.stage_list()):
        records = np.nonzero(stage == index)[0]
        if records.size:
            ends.append(records[-1])
            names.append(current.name)
    return np.asarray(ends, dtype=int), names


def _readings(ds, label, dim, at, seed, seed_per_length, travel, axisymmetric):
    """The source's readings at the records ``at`` on the dimension ``dim``:
    F_seed (and per length) and the plates' travel."""
    ds[f"{label}plate_force_seed"] = (dim, seed[at], {
        "units": "nN", "long_name": f"{SEED_FORCE} at equilibrium"
                                    + ("" if axisymmetric else ", (F/L)·L")})
    if seed_per_length is not None:
        ds[f"{label}plate_force_seed_per_length"] = (dim, seed_per_length[at], {
            "units": "nN/µm", "long_name": f"{SEED_FORCE} per length at equilibrium"})
    ds[f"{label}plate_travel"] = (dim, travel[at], {"units": "µm", "long_name": TRAVEL})


def _curve(ds, run, ends, names, compression, position, force, per_length, seed):
    """The force–compression curve (loading, and retraction) on its own dims,
    with the source's readings (``seed``: F_seed, F_seed per length or None,
    the plates' travel, every record)."""
    tension = run.parameters["surface_tension"] > 0
    axisymmetric = run.model.geometry.axisymmetric
    converged = list(getattr(run, "stage_converged", []))
    ok = np.array([converged[i] if i < len(converged) else False
                   for i in range(ends.size)], dtype=int)
    loading = np.array([name.startswith("compress") for name in names], dtype=bool)
    unloading = np.array([name.startswith("retract") for name in names], dtype=bool)
    for label, mask in (("", loading), ("retraction_", unloading)):
        if not mask.any():
            continue
        dim = f"{label}compression"
        ds = ds.assign_coords({dim: (dim, compression[mask], {
            "units": "1", "long_name": ("compression δ/(2r_C), δ = H₀ − H, 2r_C = H₀ the "
                                        "diameter relaxed under tension" if tension else
                                        "compression δ/(2R_C), δ = H₀ − H") +
                                       f", at the end of each "
                                       f"{'retraction ' if label else ''}step"})})
        ds = ds.assign_coords({f"{label}plate_face": (dim, position[ends][mask], {
            "units": "µm", "long_name": "distance h of each plate's face from the centre"})})
        ds[f"{label}plate_force"] = (dim, force[ends][mask], {
            "units": "nN", "long_name": "plate force at equilibrium"
                                        + ("" if axisymmetric else ", (F/L)·L")})
        if per_length is not None:
            ds[f"{label}plate_force_per_length"] = (dim, per_length[ends][mask], {
                "units": "nN/µm", "long_name": "plate force per length at equilibrium"})
        ds[f"{label}step_converged"] = (dim, ok[mask], {
            "units": "1", "long_name": "1 if the step ended at equilibrium"})
        _readings(ds, label, dim, ends[mask], *seed, axisymmetric)
    return ds, loading


def _contact_fit(ds, run, delta, force, per_length, keep, contact_radius, scalars):
    """Fit Hertz's law (axial symmetry) or the cylinder law (plane strain)."""
    p = run.parameters
    axisymmetric = run.model.geometry.axisymmetric
    try:
        if axisymmetric:
            fit = fit_hertz(delta[keep], force[keep], contact_radius, p["poisson_ratio"])
        else:
            fit = fit_cylinder(delta[keep], per_length[keep], p["poisson_ratio"])
    except (ValueError, RuntimeError) as error:
        ds.attrs["contact_fit"] = f"failed: {error}"
        return
    if axisymmetric:
        ds.attrs["contact_fit"] = (f"Hertz: F = (sqrt(2R) E'/3) δ^(3/2), R = "
                                   f"{contact_radius:.4g} µm, E_eff = E'(1 − ν²)")
        scalars["contact_radius"] = (contact_radius, "µm", "R of the Hertz law (radius of "
                                                           "curvature of the cell's poles)")
        scalars["log_slope"] = (fit["log_slope"], "1",
                                "slope of log F against log δ in the fit range")
        scalars["log_slope_error"] = (fit["log_slope_error"], "1",
                                      "standard error of the slope")
    else:
        ds.attrs["contact_fit"] = ("plane-strain cylinder: δ = a (F/L) ln(B/sqrt(F/L)), "
                                   "E_eff = 4(1 − ν²)/(π a)")
        scalars["contact_law_scale"] = (fit["scale"], "(nN/µm)^0.5", "B of the cylinder law")
    scalars.update({
        "effective_modulus": (fit["effective_modulus"], "kPa", "E_eff of the contact-law fit"),
        "effective_modulus_error": (fit["effective_modulus_error"], "kPa",
                                    "standard error of E_eff"),
        "fit_r_squared": (fit["r_squared"], "1", "R² of the fit"),
        "fit_points": (int(keep.sum()), "1", "compression steps in the fit"),
    })


def postprocess(run: Run, state, history, elapsed, curve: bool = True) -> xr.Dataset:
    """The plate-compression dataset; with ``curve`` the force–compression
    curve at the end of each quasi-static step and its contact-law fit
    (``curve=False``: fields, scalars and time series only, for runs whose
    plates do not move in steps)."""
    p, facts = run.parameters, run.facts
    radius = p["cell_radius"]
    ds = time_coordinate(io.field_dataset(state, run.model), history)
    stage = np.asarray(history.diagnostics.get("stage", []), dtype=float)
    position = np.asarray(history.diagnostics.get("plate_position", []), dtype=float)
    height = np.asarray(history.diagnostics.get("cell_height", []), dtype=float)
    force, per_length = _plate_forces(ds, run, history)
    seed, seed_per_length = _seed_forces(ds, run, history)
    ends, names = _stage_ends(run, stage)
    relaxed = [i for i, name in enumerate(names) if name == "relax"]
    # H₀: the initial height, or with cortical tension the height relaxed under it
    start_height = height[ends[relaxed[0]]] if relaxed else facts["initial_height"]
    diameter = start_height if p["surface_tension"] > 0 else 2.0 * radius
    contact_radius = facts["contact_radius"] * (start_height / facts["initial_height"])
    scalars = {"initial_height": (start_height, "µm",
                                  "height H₀ of the cell before the plates touch it (with "
                                  "cortical tension: relaxed under it)")}
    if not run.model.geometry.axisymmetric:
        scalars["cylinder_length"] = (4.0 / 3.0 * radius, "µm", "L = 4/3 R_C, the length of "
                                      "the cylinder with the volume of the sphere")
    if curve and ends.size:
        # δ/(2R_C), δ = H₀ − H (with tension δ/(2r_C), 2r_C = H₀ the relaxed diameter)
        compression = (start_height - height[ends]) / diameter
        ds, loading = _curve(ds, run, ends, names, compression, position, force, per_length,
                             (seed, seed_per_length, plate_travel(start_height, position)))
        _contact_fit(ds, run, diameter * compression[loading], force[ends][loading],
                     None if per_length is None else per_length[ends][loading],
                     compression[loading] >= p["fit_from"], contact_radius, scalars)
    return complete_dataset(ds, run, history, elapsed, scalars)


# the figure (spectralcell.setups.plate_figures; set-up 6 draws with it too)
from .plate_figures import (_contact_fit_curve, figure, force_compression,  # noqa: E402,F401
                            plates_map, variable_axes)


SPEC = SetupSpec(
    name=NAME,
    summary="set-up 4 of the model: cell between two plates, quasi-static force–compression "
            "curve and contact-law fit",
    parameters=PARAMETERS, layout=layout, cell=cell, forces=forces,
    initial_fields=initial_fields, stages=stages, diagnostics=diagnostics_of,
    postprocess=postprocess, title=_title, stage_long_name=STAGE_LONG_NAME,
    t_end=lambda parts: parts.parameters["step_duration"] * len(parts.stages),
    figure=figure, interface_models=("seed", "second-order"))
