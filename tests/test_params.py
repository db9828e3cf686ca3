"""Parameter dataclasses: validation, messages, round trips (hypothesis)."""

import dataclasses
import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from spectralcell.params import Cell, Material, Numerics

ANY = st.one_of(st.none(), st.booleans(), st.text(max_size=3),
                st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 10))


@pytest.mark.faults
@settings(max_examples=200, deadline=None, database=None)
@given(youngs_modulus=ANY, poisson_ratio=ANY)
def test_material_builds_or_names_the_parameter(ledger, youngs_modulus, poisson_ratio):
    try:
        material = Material(youngs_modulus, poisson_ratio)
    except (ValueError, TypeError) as error:
        ledger.bad_input()
        assert "youngs_modulus" in str(error) or "poisson_ratio" in str(error)
        return
    assert math.isfinite(material.youngs_modulus) and material.youngs_modulus > 0
    assert -1 < material.poisson_ratio <= 0.5


@pytest.mark.faults
@settings(max_examples=200, deadline=None, database=None)
@given(name=st.sampled_from([f.name for f in dataclasses.fields(Cell)
                             if f.name not in ("cytoplasm", "nucleus")]), value=ANY)
def test_cell_builds_or_names_the_parameter(ledger, name, value):
    try:
        cell = Cell(**{name: value})
    except (ValueError, TypeError) as error:
        ledger.bad_input()
        assert name in str(error)
        return
    assert math.isfinite(getattr(cell, name))
    assert Cell.from_attrs(json.loads(json.dumps(cell.to_attrs()))) == cell


@pytest.mark.faults
@settings(max_examples=200, deadline=None, database=None)
@given(name=st.sampled_from([f.name for f in dataclasses.fields(Numerics)]), value=ANY)
def test_numerics_builds_or_names_the_parameter(ledger, name, value):
    try:
        numerics = Numerics(**{name: value})
    except (ValueError, TypeError) as error:
        ledger.bad_input()
        assert name in str(error)
        return
    assert Numerics.from_attrs(numerics.to_attrs()) == numerics


@pytest.mark.faults
def test_messages_give_value_unit_and_range():
    with pytest.raises(ValueError) as info:
        Cell(friction=-1.0)
    assert str(info.value) == ("friction = -1.0 nN·s/µm³ is outside the allowed range "
                               "friction > 0.0 nN·s/µm³")
    with pytest.raises(ValueError, match="must be finite"):
        Material(float("inf"))
    with pytest.raises(TypeError, match="cytoplasm"):
        Cell(cytoplasm=1.0)
    with pytest.raises(ValueError, match="scheme"):
        Numerics(scheme="euler")
    with pytest.raises(ValueError, match="unknown Cell parameter"):
        Cell.from_attrs({"bogus": 1})


def test_well_depth_sets_the_interface_width():
    """c = 2D/w² makes ½[1 + tanh(s/w)] the flat equilibrium profile."""
    cell = Cell(diffusion=1.25, interface_width=0.5)
    assert cell.well_depth == pytest.approx(10.0)


def test_setup_parameters_come_from_the_dataclass_metadata():
    """Every set-up's numerical parameters are Numerics' fields (unit, range,
    integer), only their defaults and help texts changed; ξ and γ take the
    unit of the set-up's geometry (γ is a spring, not a friction)."""
    import spectralcell as sc
    from spectralcell.setups.spec import NUMERICS_FIELDS

    fields = {f.name: f for f in dataclasses.fields(Numerics)}
    for name in sc.setups.names():
        declared = sc.setups.parameters(name)
        for field_name in ("dt",) + NUMERICS_FIELDS:
            meta, parameter = fields[field_name].metadata, declared[field_name]
            if "choices" in meta:
                assert parameter.choices == tuple(meta["choices"]), (name, field_name)
                continue
            assert (parameter.unit, parameter.low, parameter.high, parameter.low_open,
                    parameter.high_open, parameter.integer) == \
                (meta["unit"], meta["low"], meta["high"], meta["low_open"],
                 meta["high_open"], meta["integer"]), (name, field_name)
    plane, axial = sc.setups.parameters("adhered-disk"), sc.setups.parameters("micropipette")
    assert (plane["friction"].unit, plane["suppression"].unit) == ("nN·s/µm³", "nN/µm³")
    assert (axial["friction"].unit, axial["suppression"].unit) == ("nN·s/µm⁴", "nN/µm⁴")
    strain = sc.setups.parameters("plate-compression")
    assert (strain["friction"].unit, strain["suppression"].unit) == ("nN·s/µm⁴", "nN/µm⁴")


def test_numerics_and_cell_are_built_from_the_resolved_parameters():
    import spectralcell as sc

    run = sc.setups.adhered_disk(grid=64, domain_size=24.0, cell_radius=6.0,
                                 interface_width=0.8, dt=0.02, cg_tolerance=0.1,
                                 time_order=1, friction=0.01, f=0.3, stiffness_ratio=4.0,
                                 cytoplasm_modulus=2.0)
    numerics, cell = run.stepper.numerics, run.model.cell
    assert (numerics.dt, numerics.cg_tolerance, numerics.time_order) == (0.02, 0.1, 1)
    assert numerics.cg_max_iterations == Numerics().cg_max_iterations
    assert (cell.friction, cell.nucleus_contraction, cell.interface_width) == (0.01, 0.3, 0.8)
    assert (cell.cytoplasm.youngs_modulus, cell.nucleus.youngs_modulus) == (2.0, 8.0)
