"""Set-up 3, the failure of a focal adhesion, on a small hexagon.

Edge 8 µm, R_N = 3 µm, w = 1 µm on a 28 µm domain at 64² (the reference
geometry of MODEL.md is run by experiments/). The relaxation after the
removal is overdamped: ξ u̇ = −K u gives τ_R = ξ/K, so the fitted τ_R must
scale with ξ and not with dt.
"""

import numpy as np
import pytest

import spectralcell as sc
from spectralcell import diagnostics

SMALL = dict(grid=64, domain_size=28.0, hexagon_edge=8.0, nucleus_radius=3.0,
             interface_width=1.0)


def failure(**settings):
    return sc.setups.adhesion_failure(**{**SMALL, **settings}).execute(progress=False)


@pytest.fixture(scope="module")
def reference():
    return failure()


def test_relaxation_follows_kelvin_voigt(reference):
    ds = reference
    assert int(ds.converged) == 1
    stage = ds.stage.values
    assert stage[0] == 0 and stage[-1] == 1 and np.all(np.diff(stage) >= 0)
    assert float(ds.fit_r_squared) >= 0.99
    # ⟨|u|⟩ grows after the removal: the released corner retracts
    assert float(ds.plateau) > 0.05
    change = ds.mean_displacement_change.values[stage == 1]
    assert change[-1] == pytest.approx(float(ds.plateau), rel=0.05)
    assert 0 < float(ds.relaxation_time) < float(ds.time[-1] - ds.removal_time)


def test_released_corner_retracts(reference):
    """The right-most spot was removed: the cell edge on +x ends closer to
    the centre than the still-adhered corner on −x."""
    grid = sc.Grid.square(64, 28.0)
    profile = diagnostics.centerline(reference.rho.values, grid)
    right = diagnostics.level_crossing(grid.x[grid.x > 0], profile[grid.x > 0])
    left = -diagnostics.level_crossing(-grid.x[grid.x < 0][::-1], profile[grid.x < 0][::-1])
    assert right < abs(left) - 0.3


def test_relaxation_time_scales_with_friction(reference):
    """τ_R ∝ ξ up to the phase fields' own relaxation, which does not scale
    with ξ: measured ratios 2.036 (spectral, 64² and 96²) and 2.040
    (rotated, 64²; 2.036 at 96²)."""
    doubled = failure(friction=0.008)
    ratio = float(doubled.relaxation_time) / float(reference.relaxation_time)
    assert ratio == pytest.approx(2.0, rel=0.03)


def test_bad_geometry_is_rejected():
    with pytest.raises(ValueError, match="nucleus_radius"):
        sc.setups.adhesion_failure(**{**SMALL, "nucleus_radius": 6.5})
    with pytest.raises(ValueError, match="hexagon_edge"):
        sc.setups.adhesion_failure(**{**SMALL, "hexagon_edge": 12.0})


def test_relaxation_time_does_not_depend_on_dt(reference):
    """The issue's check: τ_R at dt = 10⁻³ s (fixed) and 10⁻² s (the
    default, adaptive) within 2 %."""
    fine = failure(dt=1e-3, adaptive=0)
    assert float(fine.relaxation_time) == pytest.approx(float(reference.relaxation_time),
                                                        rel=0.02)


def test_bdf2_is_second_order_where_euler_is_not():
    """Fixed steps of 0.02 s ≈ τ_R/8: variable-step BDF2 (restarted with
    Euler at the removal) keeps τ_R within 1 % of the dt = 2 ms value;
    backward Euler is off by its first-order error ≈ Δt/(2τ_R) ≈ 6 %.

    To compare time schemes alone, the contraction lasts a fixed 0.6 s
    (ended at its force tolerance, its end state depends on Δt) and the
    inner solves go to 10⁻⁴: with the default cg_tolerance of 3·10⁻² their
    error accumulates over the steps (rotated, 64²: τ_R 0.35 % apart between
    Δt = 2 ms and 1 ms; at 10⁻⁴: 0.17157, 0.17094, 0.170903, 0.170902 s at
    Δt = 20, 10, 2, 1 ms)."""
    from spectralcell.protocols import Stage

    def tau(**settings):
        run = sc.setups.adhesion_failure(**{**SMALL, "adaptive": 0, "cg_tolerance": 1e-4,
                                            **settings})
        contraction, relaxation = run.stages
        run.stages = (Stage(contraction.name, 0.6, False, contraction.changes), relaxation)
        return float(run.execute(progress=False).relaxation_time)

    tau_bdf2, tau_euler = (tau(dt=0.02, time_order=order) for order in (2, 1))
    exact = tau(dt=0.002)
    assert tau_bdf2 == pytest.approx(exact, rel=0.01)
    assert abs(tau_euler / exact - 1) > 0.03


def test_long_steps_and_short_steps_end_the_contraction_in_the_same_state():
    """The contracted hexagon keeps creeping slowly after it meets the force
    tolerance (⟨|u|⟩ +2 % over the next 6 s). Fixed steps of 10⁻³ s meet it
    at t ≈ 0.17 s; error-controlled steps up to 0.1 s used to meet it only
    seconds later, since the residual at the start of a long step holds the
    phase fields' move during the step before (⟨|u|⟩ 2.1 % apart). Measured
    after the mechanics (ξ u̇, StepInfo.settled_residual) the test does not
    depend on Δt: now 0.3 % apart (and the plateau of the whole experiment
    −0.9 % off in benchmarks/adhesion_failure.py, where it was −2.7 %)."""
    from spectralcell.protocols import Stage

    def contraction(**settings):
        run = sc.setups.adhesion_failure(**{**SMALL, **settings})
        first = run.stages[0]
        run.stages = (Stage(first.name, first.duration, True, first.changes),)
        ds = run.execute(progress=False)
        assert int(ds.converged) == 1
        return ds

    short = contraction(dt=1e-3, adaptive=0)
    long = contraction(dt=0.1, error_tolerance=3e-3)
    assert float(long.time[-1]) < 2 * float(short.time[-1])
    assert float(long.mean_displacement[-1]) == pytest.approx(
        float(short.mean_displacement[-1]), rel=0.006)
