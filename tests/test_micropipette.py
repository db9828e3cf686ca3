"""Set-up 7 (micropipette aspiration) at a small size: the signs of the
suction, the walls and the bead spring on simple cases; Theret's linear
law ΔL_p ∝ |ΔP|/E; a stiffer nucleus resists; exact resume; bad inputs; the
figure."""

from __future__ import annotations

import math

import numpy as np
import pytest

import spectralcell as sc
from spectralcell import shapes
from spectralcell.forces import BeadAdhesion, Obstacle, Suction
from spectralcell.geometry import Axisymmetric
from spectralcell.grid import Grid
from spectralcell.model import Model
from spectralcell.params import Cell, Material
from spectralcell.protocols import SetPressure
from spectralcell.setups.micropipette import aspiration_length, tip_height

#: a 10 µm cell on an 80² grid (Δ = 0.5 µm, w = 1 µm): R_N = 5 µm, R_p = 3.33 µm
SMALL = dict(grid=80, domain_size=40.0, cell_radius=10.0, interface_width=1.0,
             bead_radius=3.0, error_tolerance=0.0)


# -- the force terms and fields on simple cases --------------------------------------

@pytest.fixture(scope="module")
def disk_model():
    """A sphere of radius 6 µm at the origin on a 64² axisymmetric grid."""
    grid = Grid.square(64, 24.0)
    cell = Cell(cytoplasm=Material(1.0, 0.48), nucleus=Material(1.0, 0.48), friction=0.004,
                suppression=0.014, interface_width=0.8)
    model = Model(grid, cell, Axisymmetric())
    rho = shapes.disk(grid, 6.0, 0.8)
    return grid, model, model.fields(rho, shapes.disk(grid, 3.0, 0.8))


def test_pipette_fields_are_where_they_should_be():
    grid = Grid.square(128, 32.0)
    walls = shapes.pipette_walls(grid, 3.0, 2.0, 5.0, 14.0, 0.3)
    lumen = shapes.pipette_lumen(grid, 3.0, 5.0, 14.0, 0.3)
    r, z = grid.coordinates
    # even in r (the mirrored grid), 1 in the wall / lumen, 0 elsewhere
    np.testing.assert_array_equal(walls, walls[:, ::-1])
    np.testing.assert_array_equal(lumen, lumen[:, ::-1])
    inside_wall = (np.abs(r) > 3.5) & (np.abs(r) < 4.5) & (z > 6) & (z < 13)
    assert walls[inside_wall].min() > 0.96 and lumen[inside_wall].max() < 0.04
    in_lumen = (np.abs(r) < 2.5) & (z > 6) & (z < 13)
    assert lumen[in_lumen].min() > 0.96 and walls[in_lumen].max() < 0.04
    below = z < 4.0
    assert max(walls[below].max(), lumen[below].max()) < 0.04
    # the faces: ½ on the mouth's plane and on the inner face of the wall
    row = np.argmin(np.abs(z[:, 0] - 9.0))
    assert np.interp(3.0, r[row, 64:], walls[row, 64:]) == pytest.approx(0.5, abs=0.02)
    assert np.interp(3.0, r[row, 64:], lumen[row, 64:][::-1][::-1]) == pytest.approx(0.5,
                                                                                  abs=0.02)
    column = 64 + 2   # r = 0.625 µm, in the lumen
    assert np.interp(5.0, z[:, column], lumen[:, column]) == pytest.approx(0.5, abs=0.02)
    with pytest.raises(ValueError, match="mouth_height"):
        shapes.pipette_walls(grid, 3.0, 2.0, 14.0, 5.0, 0.3)
    with pytest.raises(ValueError, match="does not fit the domain"):
        shapes.pipette_walls(grid, 3.0, 20.0, 5.0, 14.0, 0.3)


def test_suction_pulls_the_cap_into_the_lumen(disk_model):
    """ΔP < 0: along +z on the cap in the lumen, nothing elsewhere; the total
    is |ΔP| π R_p² along the axis (the mouth cuts the sphere through its
    interface-free interior), and nothing along r."""
    grid, model, fields = disk_model
    lumen = shapes.pipette_lumen(grid, 3.0, 3.0, 10.0, 0.35)
    suction = Suction(lumen, -0.5, model.cell.saturation)
    force = suction.force(fields)
    r, z = grid.coordinates
    tip = np.abs(r) < 1.0
    at_tip = tip & (np.abs(z - 6.0) < 0.5)
    assert force[1][at_tip].min() > 0          # up, into the pipette
    assert np.abs(force[:, z < 2.0]).max() < 1e-6 * np.abs(force).max()
    total = suction.total(fields, Axisymmetric().volume_weight(grid))
    assert total[1] == pytest.approx(0.5 * math.pi * 3.0 ** 2, rel=0.03)
    assert abs(total[0]) < 1e-9 * total[1]
    assert Suction(lumen, 0.0).force(fields) is None
    # SetPressure finds the term and is idempotent
    model.forces.append(suction)
    try:
        SetPressure(-0.25).apply(model, 1.0)
        SetPressure(-0.25).apply(model, 2.0)
        assert suction.pressure == -0.25
    finally:
        model.forces.remove(suction)
    with pytest.raises(ValueError, match="exactly one Suction"):
        SetPressure(-0.25).apply(model)


def test_walls_push_the_cell_away(disk_model):
    """A wall overlapping the top of the sphere pushes it down (−z)."""
    grid, model, fields = disk_model
    walls = Obstacle(shapes.pipette_walls(grid, 0.5, 3.0, 5.5, 10.0, 0.35), 6.0)
    force = walls.force(fields)
    weight = Axisymmetric().volume_weight(grid)
    assert np.sum(force[1] * weight) < 0
    assert walls.reaction(fields, weight)[1] > 0  # the cell pushes the wall up


def test_bead_spring_is_non_negative_and_sits_at_the_contact(disk_model):
    grid, model, fields = disk_model
    bead = shapes.disk(grid, 2.0, 0.35, center=(0.0, -7.5))
    term = BeadAdhesion(bead, 5.0, grid)
    stiffness = term.stiffness(fields)
    assert stiffness.min() >= 0.0 and stiffness.max() > 1.0
    r, z = grid.coordinates
    # localised at the contact (r ≈ 0, z ≈ −5.75), nothing away from it
    heavy = stiffness > 0.05 * stiffness.max()
    assert np.all(np.abs(r[heavy]) < 2.0) and np.all(np.abs(z[heavy] + 5.75) < 1.5)
    # a bead 3.5 µm (4 interface widths) away from the cell hardly holds it
    far = BeadAdhesion(shapes.disk(grid, 0.8, 0.35, center=(0.0, -10.3)), 5.0, grid)
    assert far.stiffness(fields).max() < 1e-2 * stiffness.max()
    # it resists motion: F = −K u opposes a displacement at the contact
    u = np.zeros((2,) + grid.shape)
    u[1] = 0.1
    assert np.all((-stiffness * u[1])[heavy] < 0)
    # the implicit operator stays positive: u·A u > 0 with the bead's K added
    mechanics = model.mechanics(fields)
    mechanics.stiffness = mechanics.stiffness + stiffness
    u = np.random.default_rng(1).standard_normal((2,) + grid.shape) * 0.01
    u[0] = 0.5 * (u[0] - u[0][:, ::-1])
    u[1] = 0.5 * (u[1] + u[1][:, ::-1])
    applied = model.apply_operator(u, model.fft.forward(u), mechanics, 0.0)
    assert float(np.sum(u * applied * Axisymmetric().volume_weight(grid))) > 0
    assert BeadAdhesion(bead, 0.0, grid).stiffness(fields) is None


def test_tip_height_is_exact_for_a_tanh_interface():
    """The artanh interpolation finds the edge of a tanh profile wherever it
    lies between grid points (plain linear interpolation of ρ does not)."""
    z = (np.arange(64) - 31.5) * 0.5
    for edge in (3.0, 3.1, 3.25, 3.4):
        profile = 0.5 * (1 + np.tanh((edge - z) / 1.0))
        assert tip_height(z, profile) == pytest.approx(edge, abs=1e-9)
    assert math.isnan(tip_height(z, np.zeros_like(z)))
    grid = Grid.square(64, 32.0)
    rho = shapes.disk(grid, 5.2, 1.0)
    # measured on the columns at r = ±Δr/2 (Δr = 0.5 µm): the sphere's edge there
    assert aspiration_length(rho, grid, 4.0) == pytest.approx(
        math.sqrt(5.2 ** 2 - 0.25 ** 2) - 4.0, abs=2e-3)


# -- runs --------------------------------------------------------------------------

def _run(**extra):
    return sc.setups.micropipette(**{**SMALL, **extra}).execute(progress=False)


@pytest.fixture(scope="module")
def base():
    """|ΔP|/E_C = 0.1 on the homogeneous cell (E_N = E_C)."""
    return _run(pressure_ratio=0.1)


def test_suction_pulls_the_cell_into_the_pipette(base):
    ds = base
    stage, length = ds.stage.values, ds.aspiration_length.values
    assert list(np.unique(stage)) == [0, 1, 2] and int(ds.relax_converged) == 1
    assert int(ds.aspiration_converged) == 1
    # before suction the cap protrudes (a little) into the lumen; the suction
    # draws it in: the tip moves up, +z
    relaxed = float(ds.aspiration_length_initial)
    assert relaxed == length[stage == 0][-1] and relaxed > 0
    assert float(ds.aspiration_length_equilibrium) > relaxed + 0.1
    assert float(ds.aspiration_length_increase) == pytest.approx(
        float(ds.aspiration_length_equilibrium) - relaxed, rel=1e-12)
    assert np.all(np.diff(length[stage == 2]) > -1e-6)     # drawn in monotonically
    # the suction pulls along +z with about |ΔP| π R_p² (the lumen reaches a
    # diffuse seal below the mouth); no suction while relaxing
    radius = float(ds.pipette_radius)
    assert radius == pytest.approx(10.0 / 2 * 2 / 3)
    assert float(ds.mouth_height) - float(ds.cell_center) == pytest.approx(
        math.sqrt(10.0 ** 2 - radius ** 2))
    assert np.all(ds.suction_force.values[stage == 0] == 0)
    assert ds.suction_force.values[-1] == pytest.approx(0.1 * math.pi * radius ** 2, rel=0.06)
    # the walls hold the cell back: it pushes them up (+z), more under suction
    walls = ds.wall_force.values
    assert walls[stage == 0][-1] > 0 and walls[-1] > walls[stage == 0][-1]
    # Theret with ζ = 2.1 and the calibrated ζ are the same measurement
    zeta = float(ds.calibrated_wall_factor)
    assert float(ds.effective_modulus) == pytest.approx(2.1 / zeta * 1.0, rel=1e-12)
    assert zeta == pytest.approx(2 * math.pi * float(ds.aspiration_length_increase)
                                 / (3 * 0.1 * radius), rel=1e-12)
    for name in ("aspiration_length", "aspiration_length_increase", "effective_modulus",
                 "calibrated_wall_factor", "stage", "wall_force"):
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"]
    assert ds.aspiration_length.attrs["units"] == "µm"
    assert ds.effective_modulus.attrs["units"] == "kPa"
    # snapshots: the start, the end of relax, of the 'during' stage, the end
    assert ds.sizes["snapshot"] == 4
    np.testing.assert_array_equal(ds.rho_snapshot.values[-1], ds.rho.values)


def test_no_pressure_leaves_the_relaxed_cell_where_it_was(base):
    ds = _run(pressure_ratio=0.0)
    assert abs(float(ds.aspiration_length_increase)) < 1e-3
    assert float(ds.aspiration_length_initial) == pytest.approx(
        float(base.aspiration_length_initial), abs=1e-12)   # the same relax stage
    assert math.isnan(float(ds.effective_modulus))


def test_theret_linearity_in_the_pressure(base):
    """Linear elasticity: ΔL_p ∝ |ΔP| (Theret); over a factor 4 in ΔP the
    ratio ΔL_p/|ΔP| stays within 5 %."""
    ratios = {0.1: float(base.aspiration_length_increase) / 0.1}
    for pressure in (0.05, 0.2):
        ratios[pressure] = float(_run(pressure_ratio=pressure).aspiration_length_increase) \
            / pressure
    values = np.array(list(ratios.values()))
    assert values.max() / values.min() - 1 < 0.05, ratios


def test_response_scales_with_the_moduli(base):
    """Dimensional analysis: with every stress-like parameter (E_C, ΔP, α, Y_b,
    γ, ξ) doubled the equilibrium is the same, so ΔL_p is unchanged and
    Theret's E_eff doubles. A unit slip in any force term breaks this."""
    ds = _run(pressure_ratio=0.1, cytoplasm_modulus=2.0, excluded_volume=12.0,
              bead_adhesion=10.0, suppression=0.028, friction=0.008)
    assert float(ds.pressure) == pytest.approx(-0.2)
    assert float(ds.aspiration_length_increase) == pytest.approx(
        float(base.aspiration_length_increase), rel=1e-6)
    assert float(ds.effective_modulus) == pytest.approx(2 * float(base.effective_modulus),
                                                        rel=1e-6)


def test_a_stiffer_nucleus_is_aspirated_less(base):
    ds = _run(pressure_ratio=0.1, stiffness_ratio=5.0)
    assert float(ds.aspiration_length_increase) < 0.97 * float(base.aspiration_length_increase)
    assert float(ds.effective_modulus) > float(base.effective_modulus)


def test_stopped_and_resumed_run_equals_the_uninterrupted_run(base, tmp_path, monkeypatch):
    """Stopped during the aspiration (after SetPressure), resumed from the
    checkpoint: the pressure is set again and the result is bit-identical."""
    from spectralcell.stepping import Stepper
    from spectralcell.streaming import Schedule, checkpoint_path, read_checkpoint

    real, calls = Stepper.step, []

    def step(self, *args, **kwargs):
        calls.append(1)
        if len(calls) == int(base.steps) - 60:
            raise KeyboardInterrupt
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Stepper, "step", step)
    out = tmp_path / "pipette.nc"
    with pytest.raises(KeyboardInterrupt):
        sc.setups.micropipette(**SMALL, pressure_ratio=0.1).execute(
            progress=False, out=out, checkpoints=Schedule(steps=50))
    monkeypatch.setattr(Stepper, "step", real)
    assert read_checkpoint(checkpoint_path(out))[2]["stage"] == 2   # stopped while aspirating
    resumed = sc.setups.resume(out, progress=False)
    for name in ("rho", "psi", "u_r", "u_z", "aspiration_length", "stage", "wall_force",
                 "suction_force"):
        np.testing.assert_array_equal(resumed[name].values, base[name].values)
    for name in ("aspiration_length_increase", "effective_modulus", "steps"):
        assert float(resumed[name]) == float(base[name])
    # the stages' snapshots and nothing more: the state where the run
    # stopped is no snapshot of the resumed run (docs/restart.md)
    np.testing.assert_array_equal(resumed.snapshot_time.values, base.snapshot_time.values)
    np.testing.assert_array_equal(resumed.rho_snapshot.values, base.rho_snapshot.values)


@pytest.mark.parametrize("given,match", [
    (dict(pressure_ratio=-0.5), "pressure_ratio = -0.5 is outside the allowed range"),
    (dict(pressure_ratio=3.0), "pressure_ratio"),
    (dict(pipette_radius_ratio=1.9), r"pipette_radius_ratio = 1.9: R_p = 9.5 µm must be at "
                                     r"most cell_radius"),
    (dict(pipette_radius_ratio=0.2), "pipette_radius_ratio = 0.2: .* at least 2 "
                                     "interface_width"),
    (dict(nucleus_volume_fraction=0.9), "nucleus_volume_fraction"),
    (dict(domain_size=30.0), "domain_size = 30.0 µm is too small"),
    (dict(bead_radius=8.0), "domain_size = 40.0 µm is too small .* bead_radius = 8.0"),
    (dict(wall_thickness=1.0), "wall_thickness = 1.0 µm must be at least"),
    (dict(poisson_ratio=0.5), "poisson_ratio"),
    (dict(bead_adhesion=-1.0), "bead_adhesion"),
    (dict(grid=40), "interface_width = 1.0 µm is below two grid spacings"),
    (dict(during_time=30.0), "during_time = 30.0 s must be below aspirate_duration"),
    (dict(geometry="plane-strain"), "unknown parameter"),
])
def test_bad_input_names_the_parameter(given, match):
    with pytest.raises((ValueError, TypeError), match=match):
        sc.setups.micropipette(**{**SMALL, **given})


def test_registered_and_rebuilt_from_its_dataset(base):
    assert "micropipette" in sc.setups.names()
    assert sc.setups.get("micropipette") is sc.setups.micropipette
    assert base.attrs["setup"] == "micropipette" and base.rho.dims == ("z", "r")
    assert sc.setups.from_dataset(base).parameters["pressure_ratio"] == 0.1


def test_figure_draws_the_walls_the_stage_contours_and_the_length(base, tmp_path):
    from matplotlib.patches import Rectangle

    from spectralcell import plot

    fig = plot.figure(base)
    ax, series = fig.axes[0], fig.axes[1]
    walls = [p for p in ax.patches if isinstance(p, Rectangle) and p.get_label() ==
             "pipette wall"]
    assert len(walls) == 1
    assert walls[0].get_x() == pytest.approx(float(base.pipette_radius))
    assert walls[0].get_y() == pytest.approx(float(base.mouth_height))
    # the bead, where the set-up put it (its saved parameters), and in view
    bead = [p for p in ax.patches if p.get_label() == "bead"]
    saved = sc.io.parameters_of(base)["forces"]["bead_adhesion"]
    assert len(bead) == 1 and bead[0].get_radius() == saved["bead_radius"]
    assert bead[0].center == (0.0, saved["bead_center"])
    assert ax.get_ylim()[0] <= saved["bead_center"] - saved["bead_radius"]
    labels = [text.get_text() for text in ax.get_legend().get_texts()]
    assert any("end of relax" in t for t in labels)
    assert any("end of aspirate (" in t for t in labels)
    assert any("end of aspirate to equilibrium" in t for t in labels)
    assert ax.get_xlim()[0] == 0.0     # the physical half-plane
    np.testing.assert_array_equal(series.lines[0].get_ydata(), base.aspiration_length.values)
    path = plot.save_figure(base, tmp_path / "pipette.png")
    assert path.stat().st_size > 10_000
    plot._pyplot().close("all")
