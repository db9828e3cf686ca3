"""The pipette's surface contact and suction of the "second-order" interface
model (contacts.SurfaceObstacle, contacts.SurfaceSuction, the increment spring;
docs/model.md, "The pipette's surface contact").

Known answers: on a flat face the obstacle's force is the plates' (the
signed distance of a face is ±y − h); beside a corner the push is along
the obstacle's normal at the nearest surface point; the suction's
resultant on a cap that fills the mouth is |ΔP| π R_p² whatever the lumen
begins below the mouth; the increment spring changes the operator and not
the force residual, so the equilibrium is the explicit contact's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import spectralcell as sc
from spectralcell import shapes
from spectralcell.contacts import SurfaceObstacle, SurfacePlates, SurfaceSuction, surface_points
from spectralcell.forces import interface_gradient
from spectralcell.geometry import Axisymmetric, PlaneStrain
from spectralcell.grid import Grid
from spectralcell.model import Model
from spectralcell.params import Cell, Material, Numerics

WIDTH = 0.5
HALF = 5.0
GRID = Grid((128, 8), (20.0, 1.25))


def _cell(width=WIDTH):
    material = Material(1.0, 0.48)
    return Cell(cytoplasm=material, nucleus=material, active_stress=0.0,
                interface_width=width, suppression=0.014, interface_model="second-order")


def test_box_normal_is_the_gradient_of_the_signed_distance():
    """Inside, outside and round the corners of a rectangle the unit normal
    of box_distance_and_normal is the central difference of the signed
    distance (away from the medial lines, where it jumps)."""
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-3, 8, 20000), rng.uniform(-2, 6, 20000)
    box = ((1.0, 3.0), (0.0, 4.0))
    signed, gx, gy = shapes.box_distance_and_normal(x, y, *box)
    np.testing.assert_array_equal(signed, shapes.box_signed_distance(x, y, *box))
    h = 1e-7
    fx = (shapes.box_signed_distance(x + h, y, *box)
          - shapes.box_signed_distance(x - h, y, *box)) / (2 * h)
    fy = (shapes.box_signed_distance(x, y + h, *box)
          - shapes.box_signed_distance(x, y - h, *box)) / (2 * h)
    np.testing.assert_allclose(gx, fx, atol=1e-5)
    np.testing.assert_allclose(gy, fy, atol=1e-5)
    np.testing.assert_allclose(np.hypot(gx, gy), 1.0, atol=1e-15)
    # mirrored in r: even distance, odd radial component
    distance = shapes.pipette_wall_distance(1.0, 2.0, 0.0, 4.0)
    d1, r1, z1 = distance(x, y)
    d2, r2, z2 = distance(-x, y)
    np.testing.assert_array_equal(d1, d2)
    np.testing.assert_array_equal(r1, -r2)
    np.testing.assert_array_equal(z1, z2)


@pytest.mark.parametrize("overlap", [0.05, 0.2])
def test_on_a_flat_face_the_obstacle_is_the_plates(overlap):
    """A slab's surface 0.05–0.2 µm inside a face (the upper plate as an
    obstacle, D = y − h): SurfaceObstacle's force is SurfacePlates' to
    10⁻¹² on the upper half, its increment spring k|∇h(ρ)| where the
    surface point is inside and 0 elsewhere."""
    stiffness = 12.0

    def face(x, y):
        return y - (HALF - overlap), np.zeros_like(x), np.ones_like(y)

    obstacle = SurfaceObstacle(np.zeros(GRID.shape), face, stiffness, WIDTH, implicit=True)
    plates = SurfacePlates(GRID, HALF - overlap, 0.35, stiffness, WIDTH)
    model = Model(GRID, _cell(), PlaneStrain(), [obstacle], Numerics())
    fields = model.interface_fields(shapes.tanh_profile(HALF - np.abs(GRID.coordinates[1]),
                                                        WIDTH))
    upper = GRID.coordinates[1] > 0
    expected, got = plates.force(fields), obstacle.force(fields)
    np.testing.assert_allclose(got[:, upper], expected[:, upper], rtol=1e-12, atol=1e-14)
    assert np.abs(got[1][upper]).max() > 0.5 * stiffness * overlap / WIDTH
    spring = obstacle.increment_stiffness(fields)
    gx, gy = interface_gradient(fields)
    inside = plates.overlap(fields) > 0
    np.testing.assert_allclose(spring[upper & inside],
                               stiffness * np.hypot(gx, gy)[upper & inside], rtol=1e-12)
    assert np.all(spring[upper & ~inside] == 0.0)
    assert math.isinf(obstacle.step_limit(_cell(), GRID))
    explicit = SurfaceObstacle(np.zeros(GRID.shape), face, stiffness, WIDTH, implicit=False)
    assert explicit.increment_stiffness(fields) is None
    assert explicit.step_limit(_cell(), GRID) == pytest.approx(
        plates.step_limit(_cell(), GRID), rel=1e-12)


def _pipette_case(width=1.0, grid_size=96, lift=0.3):
    """A sphere (R = 8 µm) pushed ``lift`` µm up into a pipette of R_p = 3 µm
    whose face touched it at the rim, on an axisymmetric grid."""
    grid = Grid.square(grid_size, 32.0)
    radius, inner, thickness = 8.0, 3.0, 2.0
    mouth = math.sqrt(radius ** 2 - inner ** 2)
    rho = shapes.disk(grid, radius, width, center=(0.0, lift))
    distance = shapes.pipette_wall_distance(inner, thickness, mouth, 14.0)
    walls = SurfaceObstacle(shapes.pipette_walls(grid, inner, thickness, mouth, 14.0, 0.4),
                            distance, 6.0 / width, width, implicit=True)
    model = Model(grid, _cell(width), Axisymmetric(), [walls], Numerics())
    return grid, model, walls, model.interface_fields(rho), (radius, inner, thickness, mouth,
                                                             lift)


def test_the_walls_push_the_surface_out_along_their_normal():
    """A sphere lifted 0.3 µm into the pipette: the force acts only where
    the surface point is inside the wall, along −∇D there (down on the
    face, inwards at the inner wall), is odd in r, and pushes the cell down
    as a whole; the overlap read at the surface points is what the
    geometry gives (the lifted sphere's surface inside the face by up to
    the lift)."""
    grid, model, walls, fields, (radius, inner, thickness, mouth, lift) = _pipette_case()
    force = walls.force(fields)
    signed, (nx, ny) = walls.overlap(fields)
    weight = np.hypot(*interface_gradient(fields))
    significant = weight > 1e-3
    touching = significant & (signed > 0)
    assert touching.any()
    assert np.all(force[:, significant & (signed <= 0)] == 0.0)
    # along −∇D, magnitude k D |∇h|
    magnitude = np.hypot(force[0], force[1])
    np.testing.assert_allclose(magnitude[touching],
                               walls.strength * signed[touching] * weight[touching],
                               rtol=1e-12)
    cosine = -(force[0] * nx + force[1] * ny)[touching] / magnitude[touching]
    np.testing.assert_allclose(cosine, 1.0, atol=1e-12)
    np.testing.assert_allclose(force[0], -force[0][:, ::-1], atol=1e-12)
    np.testing.assert_allclose(force[1], force[1][:, ::-1], atol=1e-12)
    volume = model.geometry.volume_weight(grid)
    assert walls.reaction(fields, volume)[1] > 0            # the cell pushes the walls up
    # the surface points of the lifted sphere within the wall's radii lie
    # above the face by at most the lift (the sphere's cap over the annulus)
    xs, ys = surface_points(fields, WIDTH * 2)
    on_face = significant & (np.abs(xs) > inner + 0.2) & (np.abs(xs) < inner + thickness)
    top = np.sqrt(radius ** 2 - (inner + 0.2) ** 2) + lift - mouth
    assert 0 < signed[on_face].max() <= top + 0.02


def test_suction_resultant_is_the_mouth_area_whatever_the_lumen_depth():
    """The surface suction on a sphere whose cap fills the mouth: the axial
    resultant is |ΔP| π R_p² within 1.5 % for lumens beginning 0.5 or 2
    widths below the mouth, and at widths 1 and 0.5 µm (the seed's grid
    lumen gives 62–70 % of it when the lumen begins at the mouth: the
    diffuse seal); it pulls along +z, and the radial components cancel."""
    radius, inner = 8.0, 3.0
    mouth = math.sqrt(radius ** 2 - inner ** 2)
    totals = []
    for width, size in ((1.0, 96), (0.5, 192)):
        grid = Grid.square(size, 32.0)
        rho = shapes.disk(grid, radius, width)
        model = Model(grid, _cell(width), Axisymmetric(), [], Numerics())
        fields = model.interface_fields(rho)
        volume = model.geometry.volume_weight(grid)
        for depth in (0.5, 2.0):
            bottom = mouth - depth * width
            suction = SurfaceSuction(shapes.pipette_lumen(grid, inner, bottom, 14.0, 0.4),
                                     shapes.pipette_lumen_distance(inner, bottom, 14.0),
                                     width, 0.25 * width, pressure=-0.5)
            total = suction.total(fields, volume)
            assert abs(total[0]) < 1e-9 * abs(total[1])
            totals.append(total[1])
    np.testing.assert_allclose(totals, 0.5 * math.pi * inner ** 2, rtol=0.015)


def test_increment_spring_changes_the_operator_not_the_residual():
    """With the implicit contact the mechanics' stiffness carries k|∇h(ρ)|
    at the contact, and the force residual at a displacement is the
    explicit contact's (to round-off): the equilibrium does not move."""
    grid, model, walls, fields, _ = _pipette_case()
    explicit = SurfaceObstacle(walls.field, walls.distance, walls.strength, walls.interface_width,
                               implicit=False)
    other = Model(grid, model.cell, Axisymmetric(), [explicit], Numerics())
    rng = np.random.default_rng(1)
    displacement = 0.05 * rng.standard_normal((2,) + grid.shape)
    displacement[0] -= displacement[0][:, ::-1]
    displacement[0] *= 0.5
    displacement[1] = 0.5 * (displacement[1] + displacement[1][:, ::-1])
    results = []
    for m in (model, other):
        fields_m = m.interface_fields(fields.rho)
        fields_m = m.fields(fields.rho, np.zeros(grid.shape))
        mechanics = m.mechanics(fields_m)
        results.append((mechanics, m.force_residual(displacement, m.fft.forward(displacement),
                                                    fields_m, mechanics)))
    (implicit_mech, (r1, s1, d1)), (explicit_mech, (r2, s2, d2)) = results
    spring = implicit_mech.increment_stiffness
    assert spring is not None and spring.max() > 1.0 and explicit_mech.increment_stiffness is None
    np.testing.assert_allclose(implicit_mech.stiffness - spring, explicit_mech.stiffness,
                               atol=1e-12)
    np.testing.assert_allclose(r1, r2, atol=1e-10 * np.abs(r2).max())
    assert s1 == pytest.approx(s2, rel=1e-10) and d1 == pytest.approx(d2, rel=1e-12)


#: the small cell of tests/test_micropipette.py
SMALL = dict(grid=80, domain_size=40.0, cell_radius=10.0, interface_width=1.0,
             bead_radius=3.0, error_tolerance=0.0)


@pytest.fixture(scope="module")
def aspirated():
    """|ΔP|/E_C = 0.2 on the small homogeneous cell, second-order model,
    the undamped transport (with it the walls' increment spring)."""
    run = sc.setups.micropipette(**SMALL, pressure_ratio=0.2, interface_model="second-order",
                                 phase_advection="exact")
    return run, run.execute(progress=False)


def test_the_increment_spring_comes_with_the_undamped_transport():
    """The set-ups give the surface contacts their increment spring with
    phase_advection = "exact" only (with the damped transport the long
    steps would move the equilibrium): explicit walls and plates, with
    their step limit, otherwise. The walls' penalty is 8 α/w."""
    for advection, implicit in (("damped", False), ("exact", True)):
        pipette = sc.setups.micropipette(**SMALL, interface_model="second-order",
                                         phase_advection=advection)
        walls = [t for t in pipette.model.forces if isinstance(t, SurfaceObstacle)]
        plates = sc.setups.plate_compression(grid=64, interface_model="second-order",
                                             phase_advection=advection)
        surface = [t for t in plates.model.forces if isinstance(t, SurfacePlates)]
        assert len(walls) == len(surface) == 1
        assert walls[0].implicit is implicit and surface[0].implicit is implicit
        # the pipette's penalty is 8 α/w (the rim's rigid limit), the plates' α/w
        assert walls[0].strength == pytest.approx(8 * 6.0 / SMALL["interface_width"])
        assert surface[0].strength == pytest.approx(
            6.0 / plates.parameters["interface_width"])
        assert math.isinf(pipette.model.step_limit()) is implicit
        assert pipette.model.mechanics_history_allowed() is not implicit


def test_second_order_pipette_holds_the_surface_at_the_walls(aspirated):
    """The second-order set-up builds the surface walls and suction, reaches
    equilibrium, and at equilibrium: the suction is |ΔP| π R_p² within 3 %
    (1.9 % here, under 1 % at the set-up's 128² and 256²: no diffuse
    seal needed), the walls and the bead carry it (the walls most of it),
    the cell's surface sits in the walls by the penalty's overlap d = p/k
    only (below ¼ w; 0.085 w at the rim, where the corner concentrates the
    pressure to about k·0.085 w = 4 kPa), and the tongue's surface stays
    inside the lumen (its ρ = ½ radius below R_p + 0.1 w)."""
    run, ds = aspirated
    kinds = {type(term).__name__ for term in run.model.forces}
    assert {"SurfaceObstacle", "SurfaceSuction", "BeadAdhesion"} <= kinds
    assert int(ds.relax_converged) == 1 and int(ds.aspiration_converged) == 1
    radius, width = float(ds.pipette_radius), SMALL["interface_width"]
    suction = float(ds.suction_force[-1])
    assert suction == pytest.approx(0.2 * math.pi * radius ** 2, rel=0.03)
    assert 0.5 * suction < float(ds.wall_force[-1]) < suction
    walls = [t for t in run.model.forces if isinstance(t, SurfaceObstacle)][0]
    half = ds.rho.values                       # the outputs hold r > 0: mirror them
    rho = np.concatenate([half[:, ::-1], half], axis=1)
    grid = run.model.grid
    rr, zz = grid.coordinates
    np.testing.assert_allclose(rr[0, grid.shape[1] // 2:], ds.r.values)
    fields = run.model.interface_fields(rho)
    signed, _ = walls.overlap(fields)
    surface = np.abs(rho - 0.5) < 0.3
    assert 0 < signed[surface].max() < 0.25 * width
    # the tongue (above the mouth) stays within the lumen
    tongue = (zz > float(ds.mouth_height) + 0.5) & (rho > 0.5)
    assert tongue.any() and np.abs(rr[tongue]).max() < radius + 0.1 * width
    assert float(ds.aspiration_length_increase) > 0


def test_material_reading_follows_the_material_not_the_contour():
    """ΔL_p read from the material (micropipette.material_tip_increase): a
    tip carried by a uniform u_z = U has moved by U (to round-off), and
    under a linear stretch u_z = a(z − z0) the material X reaches z with
    z − a(z − z0) = X (exact for a linear field); the reference height of
    the tip is z_tip − u_z(z_tip) − z_m."""
    from spectralcell.setups.micropipette import (material_tip_increase, tip_height,
                                                  tip_reference_height)

    grid = Grid.square(96, 32.0)
    mouth = 5.0
    rho = shapes.disk(grid, 8.0, 1.0, center=(0.0, 0.0))
    zero = np.zeros((2,) + grid.shape)
    reference = tip_reference_height(rho, zero, grid, mouth)
    column = grid.shape[1] // 2
    tip = tip_height(grid.y, 0.5 * (rho[:, column - 1] + rho[:, column]))
    assert reference == pytest.approx(tip - mouth, abs=1e-12)
    start = reference
    shift = 1.3
    moved = zero.copy()
    moved[1] = shift
    assert material_tip_increase(moved, grid, mouth, reference, start) == pytest.approx(
        shift, abs=1e-12)
    assert tip_reference_height(shapes.disk(grid, 8.0, 1.0, center=(0.0, shift)), moved,
                                grid, mouth) == pytest.approx(reference, abs=1e-3)
    stretch, z0 = 0.2, -8.0
    stretched = zero.copy()
    stretched[1] = stretch * (grid.coordinates[1] - z0)
    expected = (reference + mouth - stretch * z0) / (1 - stretch) - mouth - start
    assert material_tip_increase(stretched, grid, mouth, reference, start) == pytest.approx(
        expected, abs=1e-9)
    assert math.isnan(material_tip_increase(moved, grid, mouth, float("nan"), start))


def test_the_contour_runs_ahead_of_the_material_by_the_transport(aspirated):
    """The second-order set-up's two readings at |ΔP|/E_C = 0.2 on the small
    cell: both positive and within 10 % of each other (1.239 and 1.234 µm
    measured: the contour's lead over the material grows with the
    tongue's strain, +0.30 µm at the reference 256², |ΔP|/E_C = 0.5), and
    the tip's reference height is recorded at every step."""
    _, ds = aspirated
    contour = float(ds.aspiration_length_increase)
    material = float(ds.aspiration_material_increase)
    assert contour > 0 and material > 0
    assert material == pytest.approx(contour, rel=0.1)
    assert ds.tip_reference_height.sizes["time"] == ds.sizes["time"]
    assert ds.aspiration_material_increase.attrs["units"] == "µm"
