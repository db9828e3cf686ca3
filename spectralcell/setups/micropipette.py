"""Set-up 7 of docs/model.md: micropipette aspiration of a cell with a nucleus.

Axial symmetry only: the grid's first axis is r (mirrored), the second z;
the pipette's axis is the z axis. A sphere (R_C = 15 µm) with a concentric
nucleus (R_N = R_C (V_N/V_C)^(1/3) = 7.5 µm at V_N/V_C = 0.125) sits on
the axis at z = ``cell_center`` (the layout from the bead's bottom to the
tube's open top is centred in the periodic domain, with a gap of 2 × (3w +
0.5 µm) across its boundary). The pipette is a rigid tube of inner radius R_p =
``pipette_radius_ratio`` · R_N (2/3 R_N = 5 µm) and wall thickness
``wall_thickness`` along +z, acting through the excluded-volume force of an
:class:`~spectralcell.forces.Obstacle` (α = 6 kPa, as the plates of set-up
4). Its mouth face lies at z_m = sqrt(R_C² − R_p²): it touches the sphere at
the inner rim, so the cell's cap protrudes R_C − z_m into the lumen before
any suction. The opposite pole adheres to a rigid bead (radius
``bead_radius``, overlapping the cell by one interface width) through the
spring :class:`~spectralcell.forces.BeadAdhesion` (Y_b = 5 nN/µm²). The
lumen p(x) (|r| < R_p, z_m − d < z < top of the tube) carries the suction
:class:`~spectralcell.forces.Suction` F_p = ΔP p ∇h(ρ)/f(h(ρ)).

The diffuse seal: the lumen begins d = ``lumen_depth`` · w (default 2w)
below the mouth face. The cap protrudes only R_C − z_m (0.86 µm at the
defaults, less after the walls' push) into the pipette, about one interface
width, so with the lumen starting at z_m the cell's interface would be only
partly inside it: the net suction −ΔP∫h(ρ)∇p dV would then be well below
|ΔP| π R_p² and grow as the tongue enters (measured: 62 % of it at |ΔP|/E_C
= 0.1 and 70 % at 0.2 on the test grid), making ΔL_p grow faster than ΔP.
With d = 2w the plane where p rises lies inside the cell across the whole
mouth and the net suction is |ΔP| π R_p² (within 4 %) from the start.

With ``interface_model = "second-order"`` the walls and the suction act at
the cell's surface ρ = ½ (docs/model.md, "The pipette's surface
contact"): :class:`~spectralcell.contacts.SurfaceObstacle` (a penalty k = 8α/w
on the overlap of the surface with the wall's cross-section; with
``phase_advection = "exact"`` its increment spring lifts its step limit)
and :class:`~spectralcell.contacts.SurfaceSuction` (the
traction −ΔP n on the surface in the lumen, |ΔP| π R_p² without a diffuse
seal); the bead keeps its spring. Those walls exert nothing before the
suction: the relax stage ends by the equilibrium test's speed floor.

Protocol: ``relax`` (against the walls, ΔP = 0, to equilibrium), then
``aspirate`` (:class:`~spectralcell.protocols.SetPressure` to ΔP =
−``pressure_ratio`` · E_C, for ``during_time`` s: the "during" snapshot) and
``aspirate to equilibrium`` (the same pressure, to equilibrium or for
``aspirate_duration`` s). The equilibrium test divides the force residual
by the driving force, which in the aspiration stages is the suction (plus
the walls' reaction): the stage ends when the imbalance is
``equilibrium_tolerance`` of the suction.

Measurement: the aspiration length L_p is the height of the tip of the ρ =
½ contour on the axis above the mouth, L_p = z_tip − z_m, with z_tip the
highest z where the column profile (the mean of the two columns at r = ±Δr/2,
second-order accurate on the axis) falls through ½, interpolated linearly in
artanh(2ρ − 1) (exact for a tanh interface: see :func:`aspiration_length`).
ΔL_p = L_p(end of aspiration) − L_p(end of relax). The same increase read
from the material, ``aspiration_material_increase``: how far the material
that was the relaxed tip has moved (the z with z − u_z(z) = X, X its
reference height, :func:`tip_reference_height`), the pole displacement a
sharp small-strain solution reports; the contour, carried with ∂t u, runs
ahead of it where the tongue is strained. Theret's law for a
half-space (Theret, Levesque, Sato, Nerem & Wheeler, J. Biomech. Eng. 110,
190–199, 1988) gives E = (3ζ/2π) |ΔP| R_p / L_p with the wall factor ζ ≈
2.0–2.1; ``effective_modulus`` applies it with ΔL_p and ζ = ``wall_factor``.
The wall factor for this finite cell has no closed form; the
``calibrated_wall_factor`` ζ_cal = 2π E_C ΔL_p / (3 |ΔP| R_p) is the ζ for
which Theret's law returns E_C: for a homogeneous cell (E_N = E_C) it is the
calibration set-up 7 of docs/model.md asks for, and E_eff(E_N/E_C) = (3ζ_cal/2π) |ΔP| R_p /
ΔL_p with that ζ_cal is the calibrated effective modulus.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from .. import diagnostics, io, shapes
from ..contacts import SurfaceObstacle, SurfaceSuction
from ..forces import BeadAdhesion, Obstacle, Suction
from ..geometry import make_geometry
from ..grid import Grid
from ..params import Cell
from ..protocols import SetPressure, Stage
from ..runner import Run, complete_dataset, time_coordinate
from ..series import Diagnostics
from .pipette_figures import figure
from .spec import (Parameter, SetupSpec, add_cell_diagnostics, cell_from, check_interface_width,
                   field_parameter, increment_spring, material_parameters, numerics_parameters,
                   table)

NAME = "micropipette"

#: the diffusion of the obstacle field of docs/model.md, 'Obstacles, plates
#: and cortical tension' (sets the width of the static fields' edges: walls,
#: lumen, bead)
OBSTACLE_DIFFUSION = 0.625

PARAMETERS = table(
    Parameter("stiffness_ratio", 1.0, "1", 0.0, 1000.0, low_open=True, doc="E_N/E_C"),
    Parameter("nucleus_volume_fraction", 0.125, "1", 0.0, 1.0, low_open=True,
              high_open=True, doc="V_N/V_C: R_N = R_C (V_N/V_C)^(1/3) (the model: 0.125, 0.3)"),
    Parameter("pipette_radius_ratio", 2.0 / 3.0, "1", 0.0, 2.0, low_open=True,
              doc="R_p/R_N, the pipette's inner radius (the model: 2/3, variant 1)"),
    Parameter("pressure_ratio", 0.5, "1", 0.0, 2.0,
              doc="|ΔP|/E_C of the suction, ΔP = −pressure_ratio·E_C (the model: 0.5, 0.75, "
                  "1)"),
    Parameter("bead_adhesion", 5.0, "nN/µm²", 0.0, None, doc="Y_b of the bead's spring"),
    Parameter("wall_factor", 2.1, "1", 0.0, 10.0, low_open=True,
              doc="ζ of Theret's E = (3ζ/2π)|ΔP|R_p/ΔL_p"),
    *material_parameters("axisymmetric", poisson_ratio={"default": 0.48, "high_open": True}),
    Parameter("excluded_volume", 6.0, "kPa", 0.0, None, low_open=True,
              doc="α of the walls' excluded-volume force"),
    Parameter("cell_radius", 15.0, "µm", 0.0, None, low_open=True, doc="R_C"),
    Parameter("wall_thickness", 2.5, "µm", 0.0, None, low_open=True,
              doc="thickness of the pipette's wall"),
    Parameter("bead_radius", 4.0, "µm", 0.0, None, low_open=True,
              doc="radius of the bead at the bottom pole"),
    Parameter("lumen_depth", 2.0, "1", 0.0, 4.0,
              doc="the suction's lumen p(x) begins this many interface widths below the "
                  "mouth face (the diffuse seal: see the module notes)"),
    Parameter("domain_size", 64.0, "µm", 0.0, None, low_open=True,
              doc="side of the domain (r from −L/2 to L/2 mirrored, z from −L/2 to L/2)"),
    # 128 points over 64 µm (Δ = 0.5 µm) hold w = 1 µm: `spectralcell run
    # micropipette` takes ~25 s on one core; the model's w = 0.5 µm needs
    # grid = 256 (~2.5 min with the rotated stencil, the axial default;
    # benchmarks/README.md)
    Parameter("grid", 128, "1", 16, 8192, integer=True,
              doc="grid points per side (with interface_width = 0.5, the model: 256)"),
    field_parameter(Cell, "interface_width", default=1.0,
                    doc="w (the model: 0.5 µm, with grid = 256)"),
    Parameter("relax_duration", 20.0, "s", 0.0, None, low_open=True,
              doc="longest time of the relaxation against the walls (ends at equilibrium)"),
    Parameter("during_time", 0.05, "s", 0.0, None,
              doc="time after the suction starts of the 'during' snapshot (0: none)"),
    Parameter("aspirate_duration", 20.0, "s", 0.0, None, low_open=True,
              doc="longest time of the aspiration (ends at equilibrium)"),
    # the error control compares each increment with the last one: inner
    # solves to the usual 3·10⁻² leave a noise at the level of its 3·10⁻⁵,
    # which rejected 1 795 of 2 769 steps at 128²; to 10⁻³, 9, and the run is
    # 1.7 times faster (ΔL_p within 0.04 %)
    # the speed floor: the second-order model's walls exert nothing before
    # the suction, so the relax stage has no drive (its relative residual
    # would never settle); with the seed's walls the drive is larger
    *numerics_parameters(1e-3, "relative force residual that ends the relax and the "
                               "aspiration", error_tolerance=3e-5, cg_tolerance=1e-3,
                         dt=0.01, speed_floor=0.1,
                         speed_floor_doc="the equilibrium test's drive is at least ξ × this: "
                                         "a stage without forces ends once the cell moves "
                                         "slower than equilibrium_tolerance × this"),
)


def _pipette_radius(p, radius, width) -> tuple[float, float]:
    """(R_N, R_p), µm; ValueError for a nucleus or a pipette that does not fit."""
    nucleus_radius = radius * p["nucleus_volume_fraction"] ** (1.0 / 3.0)
    if radius - nucleus_radius < 2 * width:
        raise ValueError(
            f"nucleus_volume_fraction = {p['nucleus_volume_fraction']}: the nucleus "
            f"(R_N = {nucleus_radius:.4g} µm) must lie inside the cell (cell_radius = "
            f"{radius} µm) by 2 interface_width = {2 * width:g} µm")
    pipette_radius = p["pipette_radius_ratio"] * nucleus_radius
    if pipette_radius > radius - 2 * width:
        raise ValueError(
            f"pipette_radius_ratio = {p['pipette_radius_ratio']}: R_p = {pipette_radius:.4g} "
            f"µm must be at most cell_radius − 2 interface_width = {radius - 2 * width:.4g} "
            f"µm (pipette_radius_ratio <= {(radius - 2 * width) / nucleus_radius:.4g})")
    if pipette_radius < 2 * width:
        raise ValueError(
            f"pipette_radius_ratio = {p['pipette_radius_ratio']}: R_p = {pipette_radius:.4g} "
            f"µm must be at least 2 interface_width = {2 * width:g} µm "
            f"(pipette_radius_ratio >= {2 * width / nucleus_radius:.4g})")
    return nucleus_radius, pipette_radius


def _heights(p, radius, width, pipette_radius) -> dict:
    """The layout along z: the cell's centre, the mouth, the tube's top, the bead.

    The layout from the bead's bottom to the tube's open top is centred in
    the domain: the periodic boundary lies in the middle of the gap of 2
    margins between the tube's top and the bead's (periodic) image.
    """
    length = p["domain_size"]
    margin = 3 * width + 0.5
    bead_bottom_local = -(radius + 2 * p["bead_radius"] - width)
    top_local = bead_bottom_local + length - 2 * margin
    center = -0.5 * (top_local + bead_bottom_local)   # the cell's centre on the axis
    mouth = center + math.sqrt(radius ** 2 - pipette_radius ** 2)
    top = center + top_local
    bead_center = center - (radius + p["bead_radius"] - width)
    outer = pipette_radius + p["wall_thickness"]
    problems = []
    if top - mouth < 2 * pipette_radius:
        problems.append(f"the tube (from the mouth at z_m = {mouth:.4g} µm to its top at "
                        f"{top:.4g} µm, {2 * margin:g} µm below the bead's periodic image) must "
                        f"be at least 2 R_p = {2 * pipette_radius:.4g} µm long")
    if max(radius, outer) + margin > length / 2:
        problems.append(f"the cell (R_C = {radius} µm) and the wall (outer radius "
                        f"{outer:.4g} µm) must end {margin:g} µm (3 interface_width + 0.5 µm) "
                        f"inside r = {length / 2:g} µm")
    if problems:
        raise ValueError(f"domain_size = {length} µm is too small for cell_radius = {radius} "
                         f"µm, bead_radius = {p['bead_radius']} µm and wall_thickness = "
                         f"{p['wall_thickness']} µm: " + "; ".join(problems))
    return {"mouth_height": mouth, "top_height": top, "bead_center": bead_center,
            "cell_center": center}


def _layout(parts):
    """The square (r, z) domain in axial symmetry; the pipette's radius and
    heights in ``parts.facts``."""
    p = parts.parameters
    length, radius, width = p["domain_size"], p["cell_radius"], p["interface_width"]
    grid = Grid.square(p["grid"], length)
    check_interface_width(width, grid, p["grid"], length)
    nucleus_radius, pipette_radius = _pipette_radius(p, radius, width)
    edge = shapes.edge_width(width, OBSTACLE_DIFFUSION, 1.25)
    if p["wall_thickness"] < 3 * edge:
        raise ValueError(f"wall_thickness = {p['wall_thickness']} µm must be at least 3 edge "
                         f"widths of the wall (3 w sqrt(D_o/D_ρ) = {3 * edge:.3g} µm)")
    heights = _heights(p, radius, width, pipette_radius)
    if p["during_time"] >= p["aspirate_duration"] and p["during_time"] > 0:
        raise ValueError(f"during_time = {p['during_time']} s must be below aspirate_duration "
                         f"= {p['aspirate_duration']} s (or 0: no 'during' snapshot)")
    parts.facts.update(pipette_radius=pipette_radius, mouth_height=heights["mouth_height"],
                       top_height=heights["top_height"], wall_thickness=p["wall_thickness"],
                       bead_center=heights["bead_center"], cell_center=heights["cell_center"],
                       pressure=-p["pressure_ratio"] * p["cytoplasm_modulus"],
                       nucleus_radius=nucleus_radius, edge=edge)
    return grid, make_geometry("axisymmetric")


def _cell(p) -> Cell:
    return cell_from(p, active_stress=0.0, thickness=1.0)


#: k = CONTACT_SCALE α/w of the ``"second-order"`` model's walls: eight times
#: the plates' (at α/w the rim yields and ΔL_p is 14 % above its rigid limit
#: at 128², w = 1 µm; at 8 α/w within 0.5 %: docs/validation.md, set-up 7,
#: "the width study")
CONTACT_SCALE = 8.0
#: the edge of the ``"second-order"`` suction's lumen p(x_s), in interface widths
SUCTION_EDGE = 0.25


def _forces(parts):
    """The pipette's walls, the suction in its lumen (off until the
    aspiration) and the bead's spring: the seed's excluded-volume walls and
    grid lumen, or with the ``"second-order"`` interface model the contact
    and the suction at the cell's surface
    (:class:`~spectralcell.contacts.SurfaceObstacle`, k = 8α/w, with its
    increment spring where
    :func:`~spectralcell.setups.spec.increment_spring` says,
    and :class:`~spectralcell.contacts.SurfaceSuction`)."""
    p, grid, facts, saturation = parts.parameters, parts.grid, parts.facts, parts.cell.saturation
    radius, mouth, top, edge = (facts["pipette_radius"], facts["mouth_height"],
                                facts["top_height"], facts["edge"])
    width = p["interface_width"]
    wall_field = shapes.pipette_walls(grid, radius, p["wall_thickness"], mouth, top, edge)
    description = {"pipette_radius": radius, "mouth_height": mouth, "top_height": top,
                   "wall_thickness": p["wall_thickness"]}
    lumen_bottom = mouth - p["lumen_depth"] * width
    lumen = shapes.pipette_lumen(grid, radius, lumen_bottom, top, edge)
    if parts.cell.interface_model == "second-order":
        walls = SurfaceObstacle(
            wall_field, shapes.pipette_wall_distance(radius, p["wall_thickness"], mouth, top),
            CONTACT_SCALE * p["excluded_volume"] / width, width, description=description,
            implicit=increment_spring(p))
        suction = SurfaceSuction(lumen, shapes.pipette_lumen_distance(radius, lumen_bottom, top),
                                 width, SUCTION_EDGE * width)
    else:
        walls = Obstacle(wall_field, p["excluded_volume"], saturation, description=description)
        suction = Suction(lumen, 0.0, saturation)
    bead = BeadAdhesion(shapes.disk(grid, p["bead_radius"], edge,
                                    center=(0.0, facts["bead_center"])),
                        p["bead_adhesion"], grid,
                        description={"bead_radius": p["bead_radius"],
                                     "bead_center": facts["bead_center"]})
    return [walls, suction, bead]


def _initial_fields(parts):
    p, grid, center = parts.parameters, parts.grid, (0.0, parts.facts["cell_center"])
    width = p["interface_width"]
    return (shapes.disk(grid, p["cell_radius"], width, center=center),
            shapes.disk(grid, parts.facts["nucleus_radius"], width, center=center))


def _stages(parts) -> tuple:
    """Relax, aspirate (until the 'during' snapshot), aspirate to equilibrium."""
    p, pressure = parts.parameters, parts.facts["pressure"]
    stages = [Stage("relax", p["relax_duration"], True)]
    if p["during_time"] > 0:
        stages += [Stage("aspirate", p["during_time"], False, (SetPressure(pressure),)),
                   Stage("aspirate to equilibrium", p["aspirate_duration"] - p["during_time"],
                         True)]
    else:
        stages.append(Stage("aspirate", p["aspirate_duration"], True, (SetPressure(pressure),)))
    return tuple(stages)


def _diagnostics(parts) -> Diagnostics:
    grid, geometry, model = parts.grid, parts.geometry, parts.model
    walls, suction = parts.force(Obstacle), parts.force(Suction)
    mouth = parts.facts["mouth_height"]
    weight = geometry.volume_weight(grid)
    column = grid.shape[1] // 2
    last = {}

    def interface(s):
        """ρ and ∇ρ of the state, computed once for the two forces that need them."""
        if last.get("state") is not s:
            hats = s.phase_hats
            last.update(state=s, fields=model.interface_fields(
                s.rho, None if hats is None else hats[0]))
        return last["fields"]

    table = Diagnostics()
    table.add("aspiration_length", lambda s: aspiration_length(s.rho, grid, mouth, column),
              "µm", "aspiration length L_p: height of the tip of the ρ = ½ contour on the "
                    "axis above the pipette's mouth z_m")
    table.add("tip_reference_height",
              lambda s: tip_reference_height(s.rho, s.displacement, grid, mouth, column),
              "µm", "reference height X − z_m of the material at the tip of the ρ = ½ "
                    "contour on the axis (X = z_tip − u_z(z_tip), u the displacement of the "
                    "material now at z), above the pipette's mouth")
    table.add("suction_force", lambda s: float(suction.total(interface(s), weight)[1]),
              "nN", "axial force of the suction on the cell ∫F_p,z dV")
    table.add("wall_force", lambda s: float(walls.reaction(interface(s), weight)[1]),
              "nN", "axial force of the cell on the pipette's walls, −∫F_excl,z dV "
                    "(positive: along +z, into the pipette)")
    return add_cell_diagnostics(table, parts)


def _title(p) -> str:
    return (f"Micropipette aspiration, |ΔP|/E_C = {p['pressure_ratio']:g}, E_N/E_C = "
            f"{p['stiffness_ratio']:g}, V_N/V_C = {p['nucleus_volume_fraction']:g}, "
            f"R_p/R_N = {p['pipette_radius_ratio']:.3g}")


def micropipette(**parameters) -> Run:
    """Build the micropipette-aspiration run (set-up 7 of docs/model.md).

    Parameters
    ----------
    **parameters
        Any of ``PARAMETERS`` (``spectralcell list micropipette``):
        ``stiffness_ratio`` (E_N/E_C), ``nucleus_volume_fraction``,
        ``pipette_radius_ratio`` (R_p/R_N), ``pressure_ratio`` (|ΔP|/E_C),
        ``bead_adhesion`` (Y_b, nN/µm²), ``wall_factor`` (ζ), ``grid``, ...

    Raises
    ------
    ValueError
        For unknown names or out-of-range values, an interface width under
        two grid spacings, a nucleus that does not lie inside the cell, a
        pipette wider than the cell, or a cell, pipette and bead that do not
        fit the domain.
    """
    return SPEC(**parameters)


def aspiration_length(rho, grid, mouth_height, column=None):
    """L_p = z_tip − z_m (µm): z_tip the highest z where the profile of ρ on
    the axis (the mean of the two columns at r = ±Δr/2) falls through ½;
    NaN if it never does.

    Notes
    -----
    The crossing is interpolated linearly in q = artanh(2ρ − 1) between the
    two grid points that bracket it: across a relaxed interface ρ =
    ½[1 + tanh(s/w)], so q = s/w is linear in z and the interpolation is
    exact for it, where linear interpolation of ρ itself errs by up to
    ~Δz²/w² of Δz, depending on where the tip lies between grid points (a
    bias as large as the ΔL_p of a small suction).
    """
    j = grid.shape[1] // 2 if column is None else column
    profile = 0.5 * (rho[:, j - 1] + rho[:, j])
    return tip_height(grid.y, profile) - mouth_height


def _axis_profile(field, column):
    """The mean of the two columns at r = ±Δr/2 (the axis, second order)."""
    return 0.5 * (field[:, column - 1] + field[:, column])


def tip_reference_height(rho, displacement, grid, mouth_height, column=None):
    """X − z_m (µm): the reference height X = z_tip − u_z(z_tip) of the
    material at the tip of the ρ = ½ contour on the axis (u is the
    displacement of the material now at z, so that material came from
    X); NaN without a tip."""
    j = grid.shape[1] // 2 if column is None else column
    tip = tip_height(grid.y, _axis_profile(rho, j))
    if not math.isfinite(tip):
        return float("nan")
    return tip - float(np.interp(tip, grid.y, _axis_profile(displacement[1], j))) - mouth_height


def material_tip_increase(displacement, grid, mouth_height, reference, start, column=None):
    """How far (µm) the material whose reference height above the mouth is
    ``reference`` (:func:`tip_reference_height` of the relaxed tip) has
    moved along the axis from ``start`` (its height above the mouth then):
    the z with z − u_z(z) = X on the axis of ``displacement``, searched
    from 2 µm below ``start`` up, minus ``start``; NaN if it is not found."""
    j = grid.shape[1] // 2 if column is None else column
    z = grid.y
    material = z - _axis_profile(displacement[1], j)
    target = reference + mouth_height
    above = np.nonzero(z >= start + mouth_height - 2.0)[0]
    crossing = above[:-1][(material[above[:-1]] <= target) & (material[above[1:]] > target)]
    if not crossing.size or not math.isfinite(target):
        return float("nan")
    i = crossing[0]
    t = (target - material[i]) / (material[i + 1] - material[i])
    return float(z[i] + t * (z[i + 1] - z[i])) - mouth_height - start


def tip_height(coordinate, profile, level=0.5):
    """Highest position where ``profile`` falls through ``level`` (µm), by
    linear interpolation of artanh(2ρ − 1) between the bracketing points
    (see :func:`aspiration_length`); NaN if it never falls through it."""
    values = np.asarray(profile, dtype=float)
    above = values >= level
    falling = np.nonzero(above[:-1] & ~above[1:])[0]
    if falling.size == 0:
        return float("nan")
    i = falling[-1]
    low, high = 1e-12, 1.0 - 1e-12
    q0, q1, q_level = (np.arctanh(2.0 * np.clip(v, low, high) - 1.0)
                       for v in (values[i], values[i + 1], level))
    t = (q0 - q_level) / (q0 - q1)
    return float(coordinate[i] + t * (coordinate[i + 1] - coordinate[i]))


def postprocess(run: Run, state, history, elapsed) -> xr.Dataset:
    """The micropipette dataset: fields, the time series (L_p, forces,
    stage), and the scalars of the aspiration (L_p before and after, ΔL_p,
    Theret's E_eff with ζ = ``wall_factor``, the calibrated ζ)."""
    p = run.parameters
    geometry = run.facts
    ds = time_coordinate(io.field_dataset(state, run.model), history)
    stage = np.asarray(history.diagnostics.get("stage", []), dtype=float)
    length = np.asarray(history.diagnostics.get("aspiration_length", []), dtype=float)
    relaxed = np.nonzero(stage == 0)[0]
    initial = float(length[relaxed[-1]]) if relaxed.size else float("nan")
    # the final state itself: a stage already at equilibrium when it begins
    # (no suction) takes no step and records nothing
    final = (aspiration_length(state.rho, run.model.grid, geometry["mouth_height"])
             if stage.size else float("nan"))
    increase = final - initial
    references = np.asarray(history.diagnostics.get("tip_reference_height", []), dtype=float)
    material = (material_tip_increase(state.displacement, run.model.grid,
                                      geometry["mouth_height"], float(references[relaxed[-1]]),
                                      initial)
                if relaxed.size and references.size else float("nan"))
    pressure = abs(geometry["pressure"])
    radius = geometry["pipette_radius"]
    zeta = p["wall_factor"]
    modulus = p["cytoplasm_modulus"]
    if pressure > 0 and increase > 0:
        effective = 3 * zeta * pressure * radius / (2 * math.pi * increase)
        calibrated = 2 * math.pi * modulus * increase / (3 * pressure * radius)
    else:
        effective = calibrated = float("nan")
    converged = list(getattr(run, "stage_converged", []))
    scalars = {
        "pipette_radius": (radius, "µm", "inner radius R_p of the pipette"),
        "mouth_height": (geometry["mouth_height"], "µm",
                         "height z_m of the pipette's mouth face, sqrt(R_C² − R_p²)"),
        "cell_center": (geometry["cell_center"], "µm",
                        "height of the cell's initial centre on the axis"),
        "pipette_top_height": (geometry["top_height"], "µm",
                               "height of the pipette's open top end"),
        "pressure": (-pressure, "kPa", "suction pressure ΔP = P1 − P0 in the lumen "
                                       "(negative: suction)"),
        "aspiration_length_initial": (initial, "µm", "aspiration length L_p at the end of "
                                                     "the relax stage (before suction)"),
        "aspiration_length_equilibrium": (final, "µm", "aspiration length L_p at the end of "
                                                       "the aspiration"),
        "aspiration_length_increase": (increase, "µm", "ΔL_p: increase of the aspiration "
                                                       "length under the suction"),
        "aspiration_material_increase": (
            material, "µm", "ΔL_p read from the material: how far the material at the tip of "
                            "the relaxed cell has moved along the axis (where z − u_z(z) is its "
                            "reference height), the pole displacement of a sharp small-strain "
                            "solution; the ρ = ½ contour, carried with ∂t u, runs ahead of it "
                            "where the tongue is strained"),
        "effective_modulus": (effective, "kPa",
                              f"Theret's E_eff = (3ζ/2π)|ΔP| R_p/ΔL_p with ζ = {zeta:g} "
                              "(NaN without suction)"),
        "calibrated_wall_factor": (calibrated, "1",
                                   "ζ = 2π E_C ΔL_p/(3|ΔP| R_p), for which Theret's law "
                                   "gives E_C; with E_N = E_C the calibration of the wall "
                                   "factor for this cell and pipette"),
        "aspiration_converged": (int(bool(converged[-1])) if converged else 0, "1",
                                 "1 if the aspiration ended at equilibrium"),
        "relax_converged": (int(bool(converged[0])) if converged else 0, "1",
                            "1 if the relax stage ended at equilibrium"),
    }
    ds = complete_dataset(ds, run, history, elapsed, scalars)
    if "stage" in ds:
        ds["stage"].attrs["stage_names"] = "; ".join(s.name for s in run.stage_list())
    return ds


SPEC = SetupSpec(
    name=NAME,
    summary="set-up 7 of the model: micropipette aspiration of a sphere held by a bead; "
            "aspiration length and Theret's modulus",
    parameters=PARAMETERS, layout=_layout, cell=_cell, forces=_forces,
    initial_fields=_initial_fields, stages=_stages, diagnostics=_diagnostics,
    postprocess=postprocess, title=_title,
    stage_long_name="protocol stage: 0 relax, 1 aspirate (until the 'during' snapshot), 2 "
                    "aspirate to equilibrium (without the 'during' snapshot: 1 aspirate)",
    figure=figure, interface_models=("seed", "second-order"),
    # a quick look spends most of its time resolving the transient's time
    # error: looser tolerances take 796 steps instead of 2688 at grid 128 and
    # move the aspiration length by 0.3 % (docs/quick-look.md)
    quick_settings={"error_tolerance": 1e-3, "equilibrium_tolerance": 3e-3})
