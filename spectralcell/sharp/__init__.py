"""Sharp-interface finite-element reference for the confinement set-ups.

Small-strain linear elasticity of a homogeneous (or concentrically
nucleated) body with P2 triangles on curved (isoparametric) meshes, in
plane strain and in axial symmetry, with frictionless unilateral contact
against rigid walls: the sphere and the cylinder between two plates
(set-up 4 of docs/model.md) and the sphere in a micropipette (set-up 7).
Built on scikit-fem (Gustafsson & McBain, J. Open Source Softw. 5, 2369,
2020), an optional dependency: ``pip install spectralcell[validation]``.
docs/sharp-reference.md gives the formulation, the meshes and the values.
"""

from .fem import ContactSolver, assemble, lame, region_moduli
from .mesh import SectorMesh, sector_mesh
from .pipette import PipetteMesh, aspiration, bead_patch_radius, theret_modulus
from .plates import (FIT_COMPRESSIONS, PlateMesh, johnson_cylinder_compression,
                     plate_compression, plate_moduli)
from .problems import lame_displacement, lame_error

__all__ = ["ContactSolver", "FIT_COMPRESSIONS", "PipetteMesh", "PlateMesh", "SectorMesh",
           "aspiration", "assemble", "bead_patch_radius", "johnson_cylinder_compression",
           "lame", "lame_displacement",
           "lame_error", "plate_compression", "plate_moduli", "region_moduli", "sector_mesh",
           "theret_modulus"]
