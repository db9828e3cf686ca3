"""The sharp-interface finite-element reference (spectralcell.sharp,
docs/sharp-reference.md) against analytic solutions, with its measured
order of convergence, and each reference value mesh-converged to the few
0.1 % that the width studies need."""

import math

import numpy as np
import pytest

pytest.importorskip("skfem", reason="the validation extra: pip install '.[validation]'")

from skfem import MeshTri, MeshTri2  # noqa: E402

from spectralcell.fits import hertz_force  # noqa: E402
from spectralcell.sharp import (ContactSolver, PipetteMesh, PlateMesh, aspiration,  # noqa: E402
                                assemble, lame_error, plate_compression, plate_moduli,
                                region_moduli)
from spectralcell.sharp.fem import _component_dofs  # noqa: E402
from spectralcell.sharp.plates import johnson_cylinder_compression  # noqa: E402
from spectralcell.sharp.problems import _side_dofs  # noqa: E402

E, NU = 1.0, 0.48


@pytest.mark.parametrize("geometry", ["axisymmetric", "plane-strain"])
@pytest.mark.parametrize("nucleated", [False, True])
def test_lame_third_order(geometry, nucleated):
    """Lamé's thick sphere/cylinder under internal pressure, and a solid
    one with a stiff concentric inclusion (E_N = 10 E_C) under external
    pressure: the L² error of isoparametric P2 falls as h³ (measured
    3.3)."""
    if nucleated:
        kwargs = dict(inner=0.0, outer=12.5, outer_pressure=0.2, inclusion=(6.25, 10.0, NU))
    else:
        kwargs = {}
    errors = np.array([lame_error(geometry, k, **kwargs)[0] for k in (1, 2, 3)])
    orders = np.log2(errors[:-1] / errors[1:])
    assert errors[-1] < 1e-4
    assert np.all((orders > 2.8) & (orders < 3.8)), orders


def test_lame_inclusion_is_felt():
    """The layered solution differs from the homogeneous one by far more
    than the discretisation error, so the inclusion test can fail."""
    from spectralcell.sharp import lame_displacement
    layered = lame_displacement("axisymmetric", 0.0, [(6.25, 10.0, NU), (12.5, E, NU)],
                                outer_pressure=0.2)
    plain = lame_displacement("axisymmetric", 0.0, [(12.5, E, NU)], outer_pressure=0.2)
    s = np.linspace(1.0, 12.5, 20)
    assert np.max(np.abs(layered(s) - plain(s))) > 0.1 * np.max(np.abs(plain(s)))


def _block(geometry, width=3.0, height=4.0, n=6):
    mesh = MeshTri2.from_mesh(MeshTri.init_tensor(np.linspace(0, width, n + 1),
                                                  np.linspace(0, height, n + 1)))
    return mesh, assemble(mesh, geometry, region_moduli(E, NU))


@pytest.mark.parametrize("geometry", ["axisymmetric", "plane-strain"])
def test_frictionless_plate_on_a_block_is_uniaxial(geometry):
    """A rigid frictionless plate pushed d into a block (a solid cylinder of
    radius a in axial symmetry, a slab of half-width a in plane strain)
    whose mid-plane is a symmetry plane: uniaxial stress, exact for P2. The
    plate's force Σλ is E π a² d/h (axial symmetry, the 2π r measure) or
    E/(1 − ν²) a d/h per length (plane strain, ε_out-of-plane = 0), the
    whole top face touches, and the side moves out by ν d a/h or ν/(1 − ν) d a/h."""
    width, height, d = 3.0, 4.0, 0.02
    mesh, body = _block(geometry, width, height)
    top = np.nonzero(np.abs(mesh.doflocs[1] - height) < 1e-12)[0]
    fixed = np.concatenate([_side_dofs(body, mesh, 0.0, 0),
                            _side_dofs(body, mesh, 0.5 * np.pi, 1)])
    top_dofs = _component_dofs(body.basis, top, 1)
    solver = ContactSolver(body, fixed, top_dofs)
    contact = solver.solve(np.zeros(body.basis.N), np.full(top.size, -d))
    strain = d / height
    if geometry == "axisymmetric":
        force, lateral = E * strain * math.pi * width ** 2, NU * strain * width
    else:
        force, lateral = E / (1 - NU ** 2) * strain * width, NU / (1 - NU) * strain * width
    assert contact.reaction.sum() == pytest.approx(force, rel=1e-9)
    assert contact.displacement[top_dofs] == pytest.approx(-d, rel=1e-9)   # all touch
    assert np.all(contact.reaction >= 0)
    corner = np.nonzero((np.abs(mesh.doflocs[0] - width) < 1e-12) &
                        (np.abs(mesh.doflocs[1] - height) < 1e-12))[0]
    assert contact.displacement[_component_dofs(body.basis, corner, 0)][0] == \
        pytest.approx(lateral, rel=1e-9)


def test_lifted_plate_does_not_pull():
    """A plate above the block (positive gap) leaves it unloaded: no
    reaction, no displacement (the contact is unilateral)."""
    mesh, body = _block("axisymmetric")
    top = np.nonzero(np.abs(mesh.doflocs[1] - 4.0) < 1e-12)[0]
    fixed = np.concatenate([_side_dofs(body, mesh, 0.0, 0),
                            _side_dofs(body, mesh, 0.5 * np.pi, 1)])
    solver = ContactSolver(body, fixed, _component_dofs(body.basis, top, 1))
    contact = solver.solve(np.zeros(body.basis.N), np.full(top.size, 0.01))
    assert not contact.active.any() and np.all(contact.displacement == 0)


def test_sphere_tends_to_hertz_with_the_finite_size_correction():
    """At small loads the sphere between plates obeys Hertz's F = (sqrt(2R)
    E'/3) δ^{3/2} (Johnson, Contact Mechanics, 1985, §4.2) up to a finite-
    size correction of relative order a/R ∝ sqrt(δ): F/F_H − 1 is small and
    doubles when δ quadruples (measured 0.0296 and 0.0594)."""
    radius = 12.5
    result = plate_compression("axisymmetric", [0.005, 0.02], radius=radius,
                               mesh=PlateMesh(fine=1 / 200, contact_angle=0.2),
                               candidate_angle=0.3)
    excess = result["force"] / hertz_force(result["delta"], radius, E / (1 - NU ** 2)) - 1
    assert 0.01 < excess[0] < 0.05
    assert excess[1] / excess[0] == pytest.approx(2.0, rel=0.1)
    hertz_radius = np.sqrt(radius * result["delta"] / 2)
    assert result["contact_radius"] == pytest.approx(hertz_radius, rel=0.03)


def test_cylinder_matches_johnson_at_small_loads():
    """Plane strain: the compression of a cylinder between plates, δ = (2P(1
    − ν²)/(πE)) (2 ln(4R/b) − 1), b = sqrt(4PR(1 − ν²)/(πE)) (Johnson,
    Contact Mechanics, 1985, §5.6), holds at small loads (measured within
    0.02 % at δ/(2R) = 0.002 and 0.005)."""
    radius = 12.5
    result = plate_compression("plane-strain", [0.002, 0.005], radius=radius,
                               mesh=PlateMesh(fine=1 / 100, contact_angle=0.15),
                               candidate_angle=0.25)
    johnson = johnson_cylinder_compression(result["force_per_length"], radius, E, NU)
    assert result["delta"] == pytest.approx(johnson, rel=2e-3)


@pytest.mark.parametrize("geometry", ["axisymmetric", "plane-strain"])
def test_plate_readings_are_mesh_converged(geometry):
    """The readings over δ/(2R_C) ∈ [0.02, 0.1] (Hertz's E_eff and slope;
    the cylinder law's E_eff) change by less than 0.1 % when the mesh is
    refined twice (measured: 2·10⁻⁵ sphere, 1·10⁻⁴ cylinder); the sharp
    values are E_eff/E_C = 1.121 (slope 1.544) and 1.031."""
    coarse = plate_moduli(plate_compression(geometry, mesh=PlateMesh(fine=1 / 25)))
    fine = plate_moduli(plate_compression(geometry, mesh=PlateMesh(fine=1 / 50, grade=0.15)))
    assert fine["effective_modulus_ratio"] == pytest.approx(coarse["effective_modulus_ratio"],
                                                            rel=1e-3)
    expected = 1.1215 if geometry == "axisymmetric" else 1.031
    assert fine["effective_modulus_ratio"] == pytest.approx(expected, rel=2e-3)
    if geometry == "axisymmetric":
        assert fine["log_slope"] == pytest.approx(coarse["log_slope"], abs=1e-3)
        assert fine["log_slope"] == pytest.approx(1.544, abs=2e-3)
    else:   # Johnson's closed form, B fixed by E, reads 1 % soft over the window
        assert fine["closed_form_modulus_ratio"] == pytest.approx(0.989, rel=2e-3)


def test_pipette_balance_and_mesh_convergence():
    """The suction |ΔP|πR_p² is taken by the mouth face and the bead
    exactly; ΔL_p at |ΔP|/E_C = 0.5 converges at about first order in the
    rim's element size (the wall's corner; measured order 1.2) and at the
    default mesh is within 0.1 % of the value extrapolated from these
    three meshes (0.14 % of the one from R_C/200–R_C/800: 2.9210 µm at
    R_C/400, 2.9192 µm at R_C/800, limit 2.917 µm)."""
    values = []
    for fine in (1 / 100, 1 / 200, 1 / 400):
        result = aspiration([0.5], mesh=PipetteMesh(fine=fine))
        balance = result["face_force"] + result["bead_force"]
        assert balance == pytest.approx(result["suction_force"], rel=1e-8)
        values.append(result["aspiration_length_increase"][0])
    first, second = values[0] - values[1], values[1] - values[2]
    order = math.log2(first / second)
    assert 0.7 < order < 2.0
    extrapolated = values[2] - second / (2 ** order - 1)
    assert values[2] == pytest.approx(extrapolated, rel=1e-3)
    assert values[2] == pytest.approx(2.921, rel=2e-3)


def test_pipette_corner_choices_bracket_the_limit():
    """The rim's node bounded by the inner wall (the default) or by the
    mouth face: ΔL_p converges to one limit from above and from below, the
    gap halving with the rim's element size (measured 0.30 %, 0.20 %,
    0.10 % of ΔL_p at R_C/200, R_C/400, R_C/800; limit 2.917-2.918 µm)."""
    gaps = []
    for fine in (1 / 200, 1 / 400):
        mesh = PipetteMesh(fine=fine)
        cap = aspiration([0.5], mesh=mesh)["aspiration_length_increase"][0]
        face = aspiration([0.5], mesh=mesh, corner="face")["aspiration_length_increase"][0]
        assert cap > face
        gaps.append((cap - face) / cap)
    assert gaps[1] < 0.7 * gaps[0]
    assert gaps[1] < 3e-3


def test_pressing_the_cell_into_the_face_stiffens_it_a_little():
    """With the face lowered 0.11 µm (how far a diffuse cell relaxes into
    its soft walls) ΔL_p, counted from the pressed state, is smaller, by
    less than 2 % (measured 0.8 %): the sharp cell's just-touching start
    is not what separates it from a diffuse one."""
    mesh = PipetteMesh(fine=1 / 200)
    touching = aspiration([0.5], mesh=mesh)["aspiration_length_increase"][0]
    pressed = aspiration([0.5], mesh=mesh, indentation=0.11)["aspiration_length_increase"][0]
    assert 0.98 * touching < pressed < touching


def test_a_contact_beyond_the_candidates_is_refused():
    """A compression whose contact would reach past the candidate nodes
    is an error, not a silently truncated contact."""
    with pytest.raises(RuntimeError, match="candidate"):
        plate_compression("axisymmetric", [0.1], mesh=PlateMesh(fine=1 / 25, contact_angle=0.1),
                          candidate_angle=0.2)


def test_stiff_nucleus_stiffens_the_sphere():
    """A concentric nucleus R_N = R_C/2 ten times stiffer raises the Hertz
    modulus; a nucleus of the cytoplasm's modulus changes nothing."""
    compressions = [0.02, 0.05, 0.1]
    mesh = PlateMesh(fine=1 / 25)
    plain = plate_moduli(plate_compression("axisymmetric", compressions, mesh=mesh))
    same = plate_moduli(plate_compression("axisymmetric", compressions, mesh=mesh,
                                          inclusion=(6.25, E, NU)))
    stiff = plate_moduli(plate_compression("axisymmetric", compressions, mesh=mesh,
                                           inclusion=(6.25, 10 * E, NU)))
    assert same["effective_modulus_ratio"] == pytest.approx(plain["effective_modulus_ratio"],
                                                            rel=1e-3)
    assert stiff["effective_modulus_ratio"] > 1.05 * plain["effective_modulus_ratio"]


@pytest.mark.slow
def test_reference_values_at_the_finest_meshes():
    """The documented reference (docs/sharp-reference.md) on meshes twice
    finer than the defaults."""
    sphere = plate_moduli(plate_compression("axisymmetric", mesh=PlateMesh(fine=1 / 200)))
    cylinder = plate_moduli(plate_compression("plane-strain", mesh=PlateMesh(fine=1 / 200)))
    pipette = aspiration([0.25, 0.5, 0.75, 1.0], mesh=PipetteMesh(fine=1 / 800))
    assert sphere["effective_modulus_ratio"] == pytest.approx(1.1215, rel=1e-3)
    assert sphere["log_slope"] == pytest.approx(1.544, abs=1e-3)
    assert cylinder["effective_modulus_ratio"] == pytest.approx(1.031, rel=1e-3)
    assert pipette["aspiration_length_increase"] == pytest.approx(
        [1.548, 2.919, 4.248, 5.553], rel=1e-3)   # rim node on the inner wall
