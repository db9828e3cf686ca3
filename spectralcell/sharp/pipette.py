"""A sphere aspirated into a rigid micropipette: the sharp-interface problem
of set-up 7 of docs/model.md (axial symmetry).

The geometry is that of :mod:`spectralcell.setups.micropipette`: the cell
(radius R_C = 15 µm, centre at the origin) touches the pipette's mouth
face z = z_m = sqrt(R_C² − R_p²) at the inner rim r = R_p (R_p = ⅔ R_N = 5
µm with R_N = 7.5 µm); the wall is the annulus R_p ≤ r ≤ R_p + t (t = 2.5
µm) above z_m. The whole half body 0 ≤ θ ≤ π is solved (θ the polar angle
from the pipette's axis, +z).

- Suction: the cap r < R_p (θ < θ_p = asin(R_p/R_C)), the part of the
  surface inside the mouth, carries the normal traction |ΔP| n (pulls
  outwards; the suction ΔP = −|ΔP| of the set-up), on the reference
  surface (small displacements).
- Walls, frictionless and unilateral, small-displacement gaps: each
  surface node with R_p < r ≤ R_p + t is bounded by the mouth face, u_z ≤
  z_m − z; each node of the cap, the rim node r = R_p included, by the
  inner wall, u_r ≤ R_p − r (the rim's corner node belongs to the cap;
  ``corner='face'`` gives it to the face instead: the two choices converge
  to the same ΔL_p from either side).
- Bead: the bead of the set-up (radius R_b = 4 µm, overlapping the cell by
  one interface width w = 0.5 µm) holds the opposite pole through a spring
  about 150 times stiffer than the cell (Y_b/w ≈ 10 kPa/µm against E_C/R_C
  ≈ 0.07 kPa/µm): here the patch of the surface inside the lens of the two
  circles, r ≤ a_b (1.74 µm), is bonded, u = 0.
- u_r = 0 on the axis.

The aspiration length is measured as the set-up measures it: L_p = z_tip −
z_m, z_tip the top of the cell on the axis, so ΔL_p = u_z at the pole θ = 0
(the walls hold the cell before any suction: L_p = R_C − z_m at ΔP = 0).
Theret's law for a half-space (Theret, Levesque, Sato, Nerem & Wheeler,
J. Biomech. Eng. 110, 190–199, 1988), E = (3ζ/2π) |ΔP| R_p / ΔL_p, read as
the set-up reads it, gives the wall factor ζ = 2π E_C ΔL_p / (3 |ΔP| R_p)
that makes it return E_C.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .fem import ContactSolver, _component_dofs, assemble, boundary_nodes, region_moduli
from .mesh import sector_mesh
from .problems import _outer_facets, _polar, _side_dofs


def bead_patch_radius(cell_radius=15.0, bead_radius=4.0, overlap=0.5):
    """Radius a_b (µm) of the lens where a bead of radius R_b, its centre
    R_C + R_b − ``overlap`` from the cell's, overlaps the cell: the circles
    cross at x = (d² + R_C² − R_b²)/(2d) from the cell's centre, a_b =
    sqrt(R_C² − x²)."""
    d = cell_radius + bead_radius - overlap
    x = (d ** 2 + cell_radius ** 2 - bead_radius ** 2) / (2 * d)
    return math.sqrt(cell_radius ** 2 - x ** 2)


@dataclass
class PipetteMesh:
    """Mesh choices of the pipette problem, lengths in units of R_C.

    Attributes
    ----------
    fine : float
        Element size at the rim (R_p, z_m), where the wall's corner meets
        the cell.
    grade : float
        Growth of the element size per unit distance from the rim.
    coarse : float
        Largest element size.
    bead : float
        Element size at the edge of the bonded patch (another corner of
        the boundary conditions).
    """

    fine: float = 1.0 / 400
    grade: float = 0.3
    coarse: float = 1.0 / 6
    bead: float = 1.0 / 60


def _target(radius, pipette_radius, patch_radius, m):
    rim = np.array([pipette_radius, math.sqrt(radius ** 2 - pipette_radius ** 2)])
    patch = np.array([patch_radius, -math.sqrt(radius ** 2 - patch_radius ** 2)])

    def target(x):
        x = np.asarray(x)
        to_rim = np.linalg.norm(x - rim[:, None], axis=0)
        to_patch = np.linalg.norm(x - patch[:, None], axis=0)
        size = np.minimum(m.fine * radius + m.grade * to_rim,
                          m.bead * radius + m.grade * to_patch)
        return np.minimum(size, m.coarse * radius)

    return target


def _constraints(body, radius, pipette_radius, wall_thickness, rim_angle, patch_angle,
                 corner="cap", indentation=0.0):
    """The supports, the contact candidates and their gaps, the loaded cap
    and the DOFs that are read (see the module notes)."""
    mesh = body.basis.mesh
    facets, facet_angle = _outer_facets(mesh, radius)
    nodes = boundary_nodes(mesh, facets)
    x = mesh.doflocs[:, nodes]
    _, theta = _polar(x)
    tol = 1e-9
    on_patch = nodes[theta >= patch_angle - tol]
    rim = np.abs(x[0] - pipette_radius) <= tol * pipette_radius
    in_cap = (theta <= rim_angle + tol) & (x[0] > tol * radius)
    face = nodes[((x[0] > pipette_radius * (1 + tol)) | (rim & (corner == "face"))) &
                 (x[0] <= pipette_radius + wall_thickness) & (x[1] > 0)]
    cap = nodes[in_cap & ~(rim & (corner == "face"))]
    fixed = np.unique(np.concatenate([
        _side_dofs(body, mesh, 0.0, 0), _side_dofs(body, mesh, math.pi, 0),
        _component_dofs(body.basis, on_patch, 0), _component_dofs(body.basis, on_patch, 1)]))
    mouth = math.sqrt(radius ** 2 - pipette_radius ** 2) - indentation
    gap = np.concatenate([mouth - mesh.doflocs[1, face], pipette_radius - mesh.doflocs[0, cap]])
    candidates = np.concatenate([_component_dofs(body.basis, face, 1),
                                 _component_dofs(body.basis, cap, 0)])
    pole = np.nonzero((np.abs(mesh.doflocs[0]) < tol) &
                      (np.abs(mesh.doflocs[1] - radius) < tol * radius))[0]
    return {"fixed": fixed, "candidates": candidates, "gap": gap, "face_count": face.size,
            "cap_facets": facets[facet_angle < rim_angle],
            "pole": _component_dofs(body.basis, pole, 1)[0],
            "patch": _component_dofs(body.basis, on_patch, 1)}


def aspiration(pressures, radius=15.0, pipette_radius=5.0, wall_thickness=2.5,
               modulus=1.0, poisson_ratio=0.48, inclusion=None, patch_radius=None,
               mesh=None, corner="cap", indentation=0.0):
    """Aspiration length ΔL_p(|ΔP|) of the sharp problem.

    Parameters
    ----------
    pressures : sequence of float
        |ΔP| (kPa), the suction.
    radius, pipette_radius, wall_thickness : float
        R_C, R_p and the wall's thickness t (µm).
    modulus, poisson_ratio : float
        E_C (kPa), ν_C.
    inclusion : (float, float, float), optional
        A concentric nucleus (R_N in µm, E_N in kPa, ν_N).
    patch_radius : float, optional
        Radius a_b of the bonded patch (µm); default
        :func:`bead_patch_radius` of the set-up's bead and w = 0.5 µm.
    mesh : PipetteMesh, optional
    corner : {"cap", "face"}
        Which wall bounds the rim's node r = R_p: the inner wall (u_r ≤ 0)
        or the mouth face (u_z ≤ 0).
    indentation : float
        The face lowered by this much (µm) below the rim's height, pressing
        the cell before any suction (a diffuse cell relaxed against its
        soft walls sits about 0.1 µm into them); ΔL_p is counted from that
        pressed state.

    Returns
    -------
    dict
        ``pressure`` (kPa), ``aspiration_length_increase`` ΔL_p (µm),
        ``wall_factor`` ζ = 2π E_C ΔL_p/(3|ΔP| R_p), ``face_force`` (nN,
        the face's push on the cell, along −z), ``bead_force`` (nN, the
        axial force the patch takes, positive along −z), ``suction_force``
        (nN, |ΔP| times the cap's projected area π R_p²), ``dofs``.
    """
    if corner not in ("cap", "face"):
        raise ValueError(f"corner = {corner!r} must be 'cap' or 'face'")
    m = mesh or PipetteMesh()
    patch = bead_patch_radius(radius) if patch_radius is None else patch_radius
    rim_angle = math.asin(pipette_radius / radius)
    patch_angle = math.pi - math.asin(patch / radius)
    rings = () if inclusion is None else (inclusion[0],)
    sector = sector_mesh(radius, m.coarse * radius,
                         target=_target(radius, pipette_radius, patch, m),
                         angles=(0.0, math.pi), rings=rings,
                         breaks=(rim_angle, patch_angle))
    mesh_ = sector.mesh
    body = assemble(mesh_, "axisymmetric", region_moduli(modulus, poisson_ratio, inclusion))
    parts = _constraints(body, radius, pipette_radius, wall_thickness, rim_angle, patch_angle,
                         corner, indentation)
    solver = ContactSolver(body, parts["fixed"], parts["candidates"])
    unit = body.pressure_load(parts["cap_facets"], 1.0)
    pole_dof, patch_dofs, gap = parts["pole"], parts["patch"], parts["gap"]
    faces = parts["face_count"]
    stiffness = body.stiffness.tocsr()
    rows = {"aspiration_length_increase": [], "face_force": [], "bead_force": []}
    pressures = np.asarray(pressures, dtype=float)
    start = float(solver.solve(0.0 * unit, gap).displacement[pole_dof])   # pressed, no suction
    for pressure in pressures:
        load = pressure * unit
        solution = solver.solve(load, gap)
        rows["aspiration_length_increase"].append(float(solution.displacement[pole_dof])
                                                  - start)
        rows["face_force"].append(float(solution.reaction[:faces].sum()))
        reaction = stiffness[patch_dofs] @ solution.displacement - load[patch_dofs]
        rows["bead_force"].append(float(-reaction.sum()))
    out = {key: np.array(value) for key, value in rows.items()}
    increase = out["aspiration_length_increase"]
    with np.errstate(divide="ignore", invalid="ignore"):
        out["wall_factor"] = 2 * math.pi * modulus * increase / (3 * pressures * pipette_radius)
    out.update(pressure=pressures, suction_force=math.pi * pipette_radius ** 2 * pressures,
               dofs=int(body.basis.N), patch_radius=patch,
               mouth_height=math.sqrt(radius ** 2 - pipette_radius ** 2))
    return out


def theret_modulus(pressure, pipette_radius, increase, wall_factor=2.1):
    """Theret's E = (3ζ/2π)|ΔP| R_p/ΔL_p (kPa), as set-up 7 reads it."""
    return 3 * wall_factor * pressure * pipette_radius / (2 * math.pi * increase)
