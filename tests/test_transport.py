"""The phase fields' transport with the material (docs/model.md, "The phase
fields' transport"): a backward-Euler phase update with the advection inside
the stabilised solve carries the interface only c/(c + S + D k²) of the way,
and the equilibrium a march reaches moves with its step;
``Numerics.phase_advection = "exact"`` carries it all the way."""

import numpy as np
import pytest

import spectralcell as sc
from spectralcell import shapes
from spectralcell.geometry import PlaneStress
from spectralcell.grid import Grid
from spectralcell.model import Model
from spectralcell.params import Cell, Numerics
from spectralcell.statics import transport
from spectralcell.stepping import Stepper

GRID = Grid.square(128, 32.0)
WIDTH = 0.5
SPEED = 0.5  # µm/s along x, for 1 s


def _shift(advection: str, dt: float) -> float:
    """How far the centroid of a disk moves when backward-Euler phase updates
    of length ``dt`` carry it with a uniform velocity for 1 s."""
    numerics = Numerics(dt=dt, adaptive=0, phase_advection=advection)
    model = Model(GRID, Cell(interface_width=WIDTH), PlaneStress(), [], numerics)
    stepper = Stepper(model, numerics)
    rho, psi = shapes.disk(GRID, 8.0, WIDTH), shapes.disk(GRID, 3.0, WIDTH)
    fields = model.fields(rho, psi, model.fft.forward(np.stack([rho, psi])))
    velocity = np.zeros((2,) + GRID.shape)
    velocity[0] = SPEED
    moved, _, _ = transport(stepper, fields, velocity, round(1.0 / dt), dt)
    x = GRID.coordinates[0] * np.ones(GRID.shape)  # varies along the arrays' last axis
    return float(np.sum(moved * x) / np.sum(moved) - np.sum(rho * x) / np.sum(rho))


@pytest.mark.parametrize("dt", [0.01, 0.002])
def test_exact_advection_moves_the_interface_with_the_material(dt):
    """Exact: 0.5 µm at any step (to 10⁻³); damped: short by the factor
    1 − c/(c + S + ⟨Dk²⟩) = 19 % at Δt = 0.01 s (S = 20/s, ⟨Dk²⟩ ≈ 0.8 D/w²
    = 4/s for the interface's translation mode), 4.6 % at 0.002 s, so that
    the loss vanishes only as Δt → 0."""
    exact, damped = _shift("exact", dt), _shift("damped", dt)
    assert exact == pytest.approx(SPEED, rel=1e-3)
    well = 2 * Cell(interface_width=WIDTH).well_depth
    loss = 1 - (1 / dt) / (1 / dt + well + 0.8 * 1.25 / WIDTH ** 2)
    assert 1 - damped / SPEED == pytest.approx(loss, rel=0.1)


def test_exact_advection_makes_the_equilibrium_independent_of_the_step():
    """Set-up 1a's disk ((10, 0.75), w = 0.5 µm, at half size: R_C = 6.25 µm,
    128² over 25 µm) marched to equilibrium with steps up to 0.01 and
    0.001 s: with the damped transport r_C moves by 0.010 µm between the two
    (the BDF2 update loses what its extrapolation misses), with the exact
    one by 0.0008 µm (measured: 5.5559 / 5.5659 and 5.5675 / 5.5667 µm)."""
    base = dict(grid=128, domain_size=25.0, cell_radius=6.25, interface_width=0.5,
                stiffness_ratio=10.0, nucleus_radius_ratio=0.75, equilibrium_tolerance=1e-4)
    radius = {}
    for advection in ("damped", "exact"):
        for dt in (0.01, 0.001):
            ds = sc.setups.adhered_disk(**base, dt=dt, phase_advection=advection).execute(
                progress=False)
            radius[advection, dt] = float(ds.equilibrium_cell_radius)
    damped = abs(radius["damped", 0.01] - radius["damped", 0.001])
    exact = abs(radius["exact", 0.01] - radius["exact", 0.001])
    assert damped > 0.006
    assert exact < 0.002
