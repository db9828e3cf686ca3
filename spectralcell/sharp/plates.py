"""A sphere (axial symmetry) or a circular cylinder (plane strain) between
two rigid frictionless plates: the sharp-interface problem of set-up 4 of
docs/model.md.

The quarter 0 ≤ θ ≤ π/2 of the body is solved (θ the polar angle from the
plates' normal): u_r = 0 (u_x = 0) on the axis, u_z = 0 on the mid-plane.
The upper plate's face is the plane z = R_C − δ/2 (δ the total
compression); every node of the surface with θ < ``candidate_angle`` is a
candidate, u_z ≤ R_C − δ/2 − z (the small-displacement gap), with the
plate's push λ ≥ 0 (:class:`~spectralcell.sharp.fem.ContactSolver`). The
plate force is Σλ: the total in axial symmetry (nN); in plane strain the
quarter carries half the plate's force per length, F/L = 2Σλ (nN/µm), and
F = (F/L)·L with L = 4/3 R_C (the cylinder with the sphere's volume), as
set-up 4 reports it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import curve_fit

from ..fits import fit_cylinder, fit_hertz
from .fem import ContactSolver, _component_dofs, assemble, boundary_nodes, region_moduli
from .mesh import sector_mesh
from .problems import _arc, _outer_facets, _polar, _side_dofs, _sizes

#: δ/(2R_C) of the set-up's fit window, sampled every 0.005
FIT_COMPRESSIONS = tuple(np.round(np.arange(0.02, 0.1 + 1e-9, 0.005), 6))


@dataclass
class PlateMesh:
    """Mesh choices of the plate problem, lengths in units of R_C.

    Attributes
    ----------
    fine : float
        Element size on the contact arc θ ≤ ``contact_angle``.
    grade : float
        Growth of the element size per unit distance from that arc.
    coarse : float
        Largest element size.
    contact_angle : float
        Polar angle (rad) of the arc meshed finely (covers the contact
        radius a ≈ sqrt(R_C δ/2) ≤ 0.32 R_C of δ/(2R_C) ≤ 0.1).
    """

    fine: float = 1.0 / 100
    grade: float = 0.3
    coarse: float = 1.0 / 5
    contact_angle: float = 0.42


def plate_body(geometry, radius, modulus, poisson_ratio, mesh_choice, inclusion=None):
    """(SectorMesh, Body) of the quarter body; ``inclusion`` = (R_N, E_N, ν_N)."""
    m = mesh_choice
    rings = () if inclusion is None else (inclusion[0],)
    target = _sizes(_arc(radius, 0.0, m.contact_angle), radius, m.fine * radius, m.grade,
                    m.coarse * radius)
    sector = sector_mesh(radius, m.coarse * radius, target=target, rings=rings,
                         breaks=(m.contact_angle,))
    body = assemble(sector.mesh, geometry, region_moduli(modulus, poisson_ratio, inclusion))
    return sector, body


def plate_compression(geometry="axisymmetric", compressions=FIT_COMPRESSIONS, radius=12.5,
                      modulus=1.0, poisson_ratio=0.48, inclusion=None, mesh=None,
                      candidate_angle=0.6):
    """Plate force F(δ) of the sharp problem.

    Parameters
    ----------
    geometry : {"axisymmetric", "plane-strain"}
        A sphere or a long cylinder.
    compressions : sequence of float
        δ/(2R_C) (1).
    radius : float
        R_C (µm).
    modulus, poisson_ratio : float
        E_C (kPa) and ν_C.
    inclusion : (float, float, float), optional
        A concentric nucleus (R_N in µm, E_N in kPa, ν_N).
    mesh : PlateMesh, optional
    candidate_angle : float
        Surface nodes with polar angle below it (rad) may touch the plate.

    Returns
    -------
    dict
        ``compression`` (δ/(2R_C)), ``delta`` (µm), ``force`` (nN; in
        plane strain (F/L)·L, L = 4/3 R_C), ``force_per_length`` (nN/µm,
        plane strain only), ``contact_radius`` (µm, the largest r of a
        touching node), ``dofs``.
    """
    mesh = mesh or PlateMesh()
    if candidate_angle <= mesh.contact_angle:
        raise ValueError(f"candidate_angle = {candidate_angle} must exceed the finely meshed "
                         f"arc's contact_angle = {mesh.contact_angle}")
    sector, body = plate_body(geometry, radius, modulus, poisson_ratio, mesh, inclusion)
    m = sector.mesh
    facets, _ = _outer_facets(m, radius)
    nodes = boundary_nodes(m, facets)
    _, theta = _polar(m.doflocs[:, nodes])
    nodes, theta = nodes[theta < candidate_angle], theta[theta < candidate_angle]
    candidates = _component_dofs(body.basis, nodes, 1)
    fixed = np.concatenate([_side_dofs(body, m, 0.0, 0), _side_dofs(body, m, 0.5 * np.pi, 1)])
    solver = ContactSolver(body, fixed, candidates)
    height = m.doflocs[1, nodes]
    load = np.zeros(body.basis.N)
    forces, widths = [], []
    compressions = np.asarray(compressions, dtype=float)
    for c in compressions:
        face = radius - c * radius          # the plate's face: R_C − δ/2, δ = 2R_C c
        solution = solver.solve(load, face - height)
        forces.append(float(solution.reaction.sum()))
        touching = m.doflocs[0, nodes[solution.active]]
        if touching.size and theta[solution.active].max() >= theta.max() - 1e-12:
            raise RuntimeError(f"plate_compression: at δ/(2R_C) = {c:g} the contact reaches "
                               f"the last candidate node (θ = {theta.max():.3g} rad); raise "
                               f"candidate_angle and the mesh's contact_angle")
        widths.append(float(touching.max()) if touching.size else 0.0)
    forces = np.array(forces)
    out = {"compression": compressions, "delta": 2 * radius * compressions,
           "contact_radius": np.array(widths), "dofs": int(body.basis.N)}
    if geometry == "plane-strain":
        out["force_per_length"] = 2.0 * forces
        out["force"] = 2.0 * forces * (4.0 / 3.0) * radius
    else:
        out["force"] = forces
    return out


def johnson_cylinder_compression(force_per_length, radius, modulus, poisson_ratio):
    """δ = (2P(1 − ν²)/(πE)) (2 ln(4R/b) − 1), b² = 4PR(1 − ν²)/(πE): the
    compression (µm) of a cylinder between two plates under the force per
    length P (nN/µm) in closed form (Johnson, Contact Mechanics, 1985,
    §5.6): :func:`spectralcell.fits.cylinder_compression` with a and B
    fixed by E, ν and R."""
    p = np.asarray(force_per_length, dtype=float)
    reduced = modulus / (1 - poisson_ratio ** 2)
    half_width = np.sqrt(4 * p * radius / (np.pi * reduced))
    return 2 * p / (np.pi * reduced) * (2 * np.log(4 * radius / half_width) - 1)


def plate_moduli(result, radius=12.5, modulus=1.0, poisson_ratio=0.48):
    """The set-up's readings of a :func:`plate_compression` result over
    its whole range: Hertz's E_eff/E_C and log-log slope (axial symmetry,
    :func:`spectralcell.fits.fit_hertz`), or the cylinder law's E_eff/E_C
    (plane strain, :func:`spectralcell.fits.fit_cylinder`, a and B free)
    and, beside it, ``closed_form_modulus_ratio``: the E/E_C of the
    least-squares fit of δ by :func:`johnson_cylinder_compression` (one
    parameter, B fixed by E)."""
    if "force_per_length" in result:
        fit = fit_cylinder(result["delta"], result["force_per_length"], poisson_ratio)
        closed, _ = curve_fit(lambda p, e: johnson_cylinder_compression(p, radius, e,
                                                                        poisson_ratio),
                              result["force_per_length"], result["delta"], p0=(modulus,))
        return {"effective_modulus_ratio": fit["effective_modulus"] / modulus,
                "closed_form_modulus_ratio": float(closed[0]) / modulus,
                "r_squared": fit["r_squared"], "scale": fit["scale"]}
    fit = fit_hertz(result["delta"], result["force"], radius, poisson_ratio)
    return {"effective_modulus_ratio": fit["effective_modulus"] / modulus,
            "log_slope": fit["log_slope"], "r_squared": fit["r_squared"]}
