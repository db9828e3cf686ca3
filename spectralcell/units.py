"""Unit strings and the conversion of (E, ν) to Lamé coefficients per geometry.

Lengths in µm, time in s, force in nN; stress and Young's moduli in kPa
(1 kPa = 1 nN/µm²). In plane stress the moduli and the active stress are
thickness-integrated (times the cell height d, so nN/µm), and friction,
suppression and adhesion densities are per volume (nN·s/µm³, nN/µm³); in
plane strain and axial symmetry they carry one power of length more.
"""

from __future__ import annotations

LENGTH = "µm"
TIME = "s"
FORCE = "nN"
MODULUS = "kPa"
VELOCITY = "µm/s"

GEOMETRIES = ("plane-stress", "plane-strain", "axisymmetric")


def stress_unit(geometry: str) -> str:
    """Unit of the phase-field stress Σ in a geometry."""
    return "nN/µm" if geometry == "plane-stress" else "kPa"


def friction_unit(geometry: str) -> str:
    """Unit of the friction ξ and the suppression γ."""
    return "nN·s/µm³" if geometry == "plane-stress" else "nN·s/µm⁴"


def adhesion_unit(geometry: str) -> str:
    """Unit of the elastic-foundation adhesion density Y."""
    return "nN/µm³" if geometry == "plane-stress" else "nN/µm⁴"


def energy_unit(geometry: str) -> str:
    """Unit of an elastic energy integrated over the grid's measure."""
    return "nN·µm" if geometry != "plane-strain" else "nN"


def lame_coefficients(youngs_modulus: float, poisson_ratio: float, geometry: str,
                      thickness: float = 1.0) -> tuple[float, float]:
    """Lamé coefficients ``(λ, μ)`` of an isotropic material.

    Parameters
    ----------
    youngs_modulus : float
        E, kPa.
    poisson_ratio : float
        ν; ν < 0.5 in plane strain and axial symmetry, ν ≤ 0.5 in plane stress.
    geometry : {"plane-stress", "plane-strain", "axisymmetric"}
    thickness : float
        Cell height d, µm (plane stress only).

    Returns
    -------
    (float, float)
        λ and μ: nN/µm in plane stress (thickness-integrated), kPa otherwise.

    Notes
    -----
    Plane stress: λ = ν E d/(1−ν²), μ = E d/(2(1+ν)).
    Plane strain and axial symmetry: λ = ν E/((1+ν)(1−2ν)), μ = E/(2(1+ν)).
    """
    if geometry == "plane-stress":
        if not -1.0 < poisson_ratio <= 0.5:
            raise ValueError(f"poisson_ratio = {poisson_ratio} is outside the allowed range "
                             "-1 < poisson_ratio <= 0.5 for geometry 'plane-stress'")
        return (poisson_ratio * youngs_modulus * thickness / (1 - poisson_ratio ** 2),
                youngs_modulus * thickness / (2 * (1 + poisson_ratio)))
    if geometry in ("plane-strain", "axisymmetric"):
        if not -1.0 < poisson_ratio < 0.5:
            raise ValueError(f"poisson_ratio = {poisson_ratio} is outside the allowed range "
                             f"-1 < poisson_ratio < 0.5 for geometry {geometry!r}")
        return (poisson_ratio * youngs_modulus / ((1 + poisson_ratio) * (1 - 2 * poisson_ratio)),
                youngs_modulus / (2 * (1 + poisson_ratio)))
    raise ValueError(f"geometry = {geometry!r} is not one of {GEOMETRIES}")
