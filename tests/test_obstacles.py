"""Obstacles, plates, cortical tension and the plate protocols (confinement I)."""

import math

import numpy as np
import pytest

from spectralcell import shapes
from spectralcell.forces import CorticalTension, Obstacle, Plates
from spectralcell.geometry import Axisymmetric, PlaneStrain
from spectralcell.grid import Grid
from spectralcell.model import Model
from spectralcell.params import Cell, Material, Numerics
from spectralcell.protocols import (MovePlates, PlateVelocity, RemovePlates, Stage,
                                    quasi_static_stages)
from spectralcell.stepping import Stepper, integrate

GRID = Grid.square(64, 34.0)
WIDTH = 1.2
RADIUS = 8.0


def _cell(nu=0.3, friction=0.004):
    material = Material(1.0, nu)
    return Cell(cytoplasm=material, nucleus=material, active_stress=0.0,
                interface_width=WIDTH, friction=friction)


def _fields(forces, nu=0.3):
    model = Model(GRID, _cell(nu), PlaneStrain(), forces, Numerics())
    rho = shapes.disk(GRID, RADIUS, WIDTH)
    return model, model.fields(rho, shapes.disk(GRID, 3.0, WIDTH))


def test_obstacle_pushes_the_cell_away_and_feels_the_reaction():
    """Plates whose faces cut the disk at y = ±6 µm: the force on the cell
    points away from each plate (−y at the top, +y at the bottom), it
    vanishes where the plates do not reach, and the upper plate is pushed
    up (positive plate force)."""
    plates = Plates(GRID, 6.0, 0.35, 6.0)
    model, fields = _fields([plates])
    force = plates.force(fields)
    _, yy = GRID.coordinates
    top, bottom = (yy > 5) & (yy < 9), (yy < -5) & (yy > -9)
    assert force[1][top].min() < 0 and force[1][top].max() <= 1e-12
    assert force[1][bottom].max() > 0 and force[1][bottom].min() >= -1e-12
    far = np.abs(yy) < 3
    assert np.abs(force[:, far]).max() < 1e-6 * np.abs(force).max()
    assert plates.plate_force(fields, model.geometry.volume_weight(GRID)) > 0
    # by symmetry the two plates take equal and opposite forces: no net force
    total = plates.reaction(fields, model.geometry.volume_weight(GRID))
    assert abs(total[1]) < 1e-9 * plates.plate_force(fields, GRID.cell_area)


def test_obstacle_force_scales_with_strength_and_overlap():
    model, fields = _fields([])
    weight = GRID.cell_area
    forces = [Plates(GRID, gap, 0.35, alpha).plate_force(fields, weight)
              for gap, alpha in ((7.0, 6.0), (7.0, 12.0), (6.0, 6.0))]
    assert forces[1] == pytest.approx(2 * forces[0], rel=1e-12)
    assert forces[2] > forces[0]  # deeper overlap, larger force


def test_overlapping_obstacle_is_refused_at_the_start():
    rho = shapes.disk(GRID, RADIUS, WIDTH)
    Plates(GRID, RADIUS + 2.0, 0.35, 6.0).check_clear(rho, "plate_clearance = 2 µm")
    with pytest.raises(ValueError, match="plate_clearance = -3 µm: the obstacle overlaps"):
        Plates(GRID, RADIUS - 3.0, 0.35, 6.0).check_clear(rho, "plate_clearance = -3 µm")


def test_bad_obstacles_are_refused():
    with pytest.raises(ValueError, match="half_gap"):
        Plates(GRID, 20.0, 0.35, 6.0)  # beyond the half domain (17 µm)
    with pytest.raises(ValueError, match="strength"):
        Plates(GRID, 10.0, 0.35, -1.0)
    with pytest.raises(ValueError, match="in \\[0, 1\\]"):
        Obstacle(np.full(GRID.shape, 2.0), 6.0)
    with pytest.raises(ValueError, match="surface_tension"):
        CorticalTension(-1.0)


def test_tension_curvature_is_one_over_the_radius():
    """On the disk, κ = (n·H·n − Δρ)/|∇ρ| is 1/R at the interface, and the
    force integrates to the Laplace pressure λ_S/R around the edge:
    ∫ F·(−r̂) dA = 2πλ_S (to the saturation f ≈ 1)."""
    tension = CorticalTension(1.5)
    model, fields = _fields([tension])
    curvature_gradient, norm = tension.curvature(fields)
    r = shapes.radial_distance(GRID)
    interface = np.abs(r - RADIUS) < 0.5 * WIDTH
    kappa = (curvature_gradient / norm)[interface]
    np.testing.assert_allclose(kappa * r[interface], 1.0, rtol=0.03)
    force = tension.force(fields)
    xx, yy = GRID.coordinates
    inward = -(force[0] * xx + force[1] * yy) / np.maximum(r, 1e-12)
    assert inward[interface].min() > 0  # the tension compresses
    assert np.sum(inward) * GRID.cell_area == pytest.approx(2 * math.pi * 1.5, rel=0.02)


def test_tension_curvature_of_a_sphere_is_two_over_the_radius():
    """In axial symmetry the geometry adds the azimuthal curvature: on the
    sphere (the disk of the (r, z) grid) κ = 2/R at the interface, the plane
    part n·H·n − Δρ being 1/R of it."""
    tension = CorticalTension(1.5)
    model = Model(GRID, _cell(), Axisymmetric(), [tension], Numerics())
    fields = model.fields(shapes.disk(GRID, RADIUS, WIDTH), shapes.disk(GRID, 3.0, WIDTH))
    curvature_gradient, norm = tension.curvature(fields)
    r = shapes.radial_distance(GRID)
    interface = np.abs(r - RADIUS) < 0.5 * WIDTH
    np.testing.assert_allclose((curvature_gradient / norm)[interface] * r[interface], 2.0,
                               rtol=0.03)
    plane = PlaneStrain().curvature(fields.grad_rho, fields.hessian_rho,
                                    tension.gradient_floor, GRID)
    np.testing.assert_allclose((plane / norm)[interface] * r[interface], 1.0, rtol=0.03)


def _disk_under_tension(points, width, tension=0.1, nu=0.3):
    """Interior strain of a free disk under cortical tension (plane strain)."""
    grid = Grid.square(points, 34.0)
    material = Material(1.0, nu)
    cell = Cell(cytoplasm=material, nucleus=material, active_stress=0.0,
                interface_width=width, friction=0.04)
    numerics = Numerics(dt=0.01, equilibrium_tolerance=2e-4, cg_tolerance=1e-3)
    model = Model(grid, cell, PlaneStrain(), [CorticalTension(tension)], numerics)
    stepper = Stepper(model, numerics)
    state = stepper.initial_state(shapes.disk(grid, RADIUS, width), shapes.disk(grid, 3.0, width))
    state, history = integrate(stepper, state, 40.0, until_equilibrium=True, progress=False)
    assert history.converged
    xx, yy = grid.coordinates
    r = shapes.radial_distance(grid)
    u_r = (state.displacement[0] * xx + state.displacement[1] * yy) / np.maximum(r, 1e-12)
    inside = (r > 2.0) & (r < RADIUS - 2 * width)
    # uniform strain: the fit explains the interior displacement
    slope = np.sum(u_r[inside] * r[inside]) / np.sum(r[inside] ** 2)
    assert np.max(np.abs(u_r[inside] - slope * r[inside])) < 0.05 * abs(slope) * RADIUS
    return slope


def test_tension_compresses_a_free_disk_as_laplace_pressure():
    """A free disk under cortical tension λ_S in plane strain is in uniform
    compression σ_rr = σ_θθ = −λ_S/R, so u_r = −(λ_S/R)(1+ν)(1−2ν) r/E
    (λ_S small: a strain of 0.6 %). The diffuse interface softens the
    response, at first order in w; at two widths the linear extrapolation to
    w = 0 comes within 4 % of the sharp-interface strain (the rest is of
    higher order). ξ = 0.04 as in MODEL.md set-up 5."""
    expected = -(0.1 / RADIUS) * (1 + 0.3) * (1 - 2 * 0.3)
    coarse, fine = _disk_under_tension(64, 1.2), _disk_under_tension(96, 0.8)
    errors = [(coarse - expected) / expected, (fine - expected) / expected]
    assert -0.15 < errors[0] < errors[1] < 0     # less compression, less at smaller w
    extrapolated = errors[1] - 0.8 * (errors[0] - errors[1]) / (1.2 - 0.8)
    assert abs(extrapolated) < 0.04   # measured: −11.2 %, −8.5 %, extrapolated −3.1 %


def test_cell_at_rest_stays_at_rest_between_plates_off_the_cell():
    numerics = Numerics(dt=0.01)
    plates = Plates(GRID, RADIUS + 3.0, 0.35, 6.0)
    model = Model(GRID, _cell(0.48), PlaneStrain(), [plates], numerics)
    stepper = Stepper(model, numerics)
    state = stepper.initial_state(shapes.disk(GRID, RADIUS, WIDTH),
                                  shapes.disk(GRID, 3.0, WIDTH))
    end, _ = integrate(stepper, state, 0.1, progress=False)
    # the tanh tails of cell and plates 3 µm apart still touch: ~1e-4 µm
    assert np.abs(end.displacement).max() < 1e-3
    assert np.abs(end.rho - state.rho).max() < 1e-3  # the phase fields keep their shape


def test_plate_protocols_move_and_record_positions():
    plates = Plates(GRID, 12.0, 0.35, 6.0)
    model = Model(GRID, _cell(), PlaneStrain(), [plates], Numerics())
    MovePlates(11.0).apply(model, 0.0)
    assert plates.half_gap == 11.0 and plates.velocity == 0.0
    PlateVelocity(0.5).apply(model, 2.0)
    model.set_time(4.0)
    assert plates.half_gap == pytest.approx(10.0)
    field = plates.field.copy()
    np.testing.assert_allclose(field, Plates(GRID, 10.0, 0.35, 6.0).field, atol=1e-12)
    # a later velocity stage starts where the previous motion got to
    PlateVelocity(-1.0).apply(model, 6.0)  # at t = 6 the plates were at 9 µm
    model.set_time(7.0)
    assert plates.half_gap == pytest.approx(10.0)
    RemovePlates().apply(model, 7.0)
    assert plates.strength == 0.0
    stages = quasi_static_stages([10.0, 9.9, 9.8], 5.0)
    assert [s.changes[0].half_gap for s in stages] == [10.0, 9.9, 9.8]
    assert all(isinstance(s, Stage) and s.until_equilibrium for s in stages)


def test_replaying_plate_changes_gives_the_same_plates():
    """A resumed run re-applies the changes of the stages begun, each at its
    stage's start time, to a fresh model: the plates end where they were."""
    changes = [(MovePlates(11.0), 0.0), (PlateVelocity(0.25), 1.0), (PlateVelocity(-0.5), 3.0)]

    def build():
        plates = Plates(GRID, 12.0, 0.35, 6.0)
        return plates, Model(GRID, _cell(), PlaneStrain(), [plates], Numerics())

    first, model = build()
    for change, start in changes:
        model.set_time(start)
        change.apply(model, start)
    model.set_time(5.0)
    second, fresh = build()
    for change, start in changes:
        change.apply(fresh, start)
    fresh.set_time(5.0)
    assert second.half_gap == first.half_gap == pytest.approx(11.0 - 0.5 + 1.0)


def test_plates_that_run_out_of_the_domain_stop_the_run():
    plates = Plates(GRID, 12.0, 0.35, 6.0)
    model = Model(GRID, _cell(), PlaneStrain(), [plates], Numerics())
    PlateVelocity(1.0).apply(model, 0.0)
    with pytest.raises(ValueError, match="half_gap = -1 µm at t = 13 s"):
        model.set_time(13.0)


@pytest.mark.parametrize("safety,stable", [(0.5, True), (8.0, False)])
def test_tension_step_limit_keeps_large_steps_stable(safety, stable, monkeypatch, caplog):
    """Cortical tension is explicit: with ξ = 0.004 a fixed dt = 0.01 s blows
    up at once. The step limit 0.5 ξΔx²/λ_S keeps the run stable; 16 times
    that limit (safety 8) is beyond the measured threshold and fails."""
    from spectralcell.stepping import NonFiniteError

    monkeypatch.setattr(CorticalTension, "step_safety", safety)
    numerics = Numerics(dt=0.01, adaptive=0)
    model = Model(GRID, _cell(0.3), PlaneStrain(), [CorticalTension(1.0)], numerics)
    stepper = Stepper(model, numerics)
    state = stepper.initial_state(shapes.disk(GRID, RADIUS, WIDTH),
                                  shapes.disk(GRID, 3.0, WIDTH))
    limit = 0.5 * 0.004 * GRID.dx ** 2 / 1.0
    assert model.step_limit() == pytest.approx(limit * safety / 0.5)
    if stable:
        with caplog.at_level("WARNING", logger="spectralcell.stepping"):
            end, history = integrate(stepper, state, 0.3, progress=False)
        warnings = [r.getMessage() for r in caplog.records if "limited to" in r.getMessage()]
        assert len(warnings) == 1 and "force term cortical_tension" in warnings[0]
        assert max(history.dt) <= model.step_limit() * (1 + 1e-12)
        assert np.abs(end.displacement).max() < 1.0  # u ≈ 0.5 µm at the edge
    else:
        with pytest.raises(NonFiniteError):
            integrate(stepper, state, 0.3, progress=False)
