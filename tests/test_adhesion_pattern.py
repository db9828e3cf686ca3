"""Set-up 2, a cell on four corner spots, on a small rectangle.

24 × 9 µm cell, R_N = 2.4 µm, w = 1 µm on a 40 × 20 µm domain at 96 × 48
(the reference geometry of MODEL.md is run by experiments/).
"""

import pytest

import spectralcell as sc

SMALL = dict(grid=96, domain_width=40.0, cell_width=24.0, cell_height=9.0,
             nucleus_radius=2.4, interface_width=1.0)
EDGES = ("top", "bottom", "left", "right")


def pattern(**settings):
    return sc.setups.adhesion_pattern(**{**SMALL, **settings}).execute(progress=False)


def depths(ds):
    return {edge: float(ds[f"invagination_depth_{edge}"]) for edge in EDGES}


@pytest.fixture(scope="module")
def centred():
    return pattern()


def test_free_edges_bend_in_and_the_long_ones_most(centred):
    d = depths(centred)
    assert int(centred.converged) == 1
    assert d["top"] == pytest.approx(d["bottom"], abs=1e-4)   # mirror symmetry
    assert d["left"] == pytest.approx(d["right"], abs=1e-4)
    assert d["left"] > 0.3 and d["top"] > d["left"]          # 24 µm edges vs 9 µm edges
    profile = centred.stress_trace_centerline
    assert profile.dims == ("x",) and profile.attrs["units"] == "nN/µm"
    assert float(profile.interp(x=0.0)) > 0   # contractile cell: tension inside


def test_depth_is_proportional_to_active_stress(centred):
    """Linear elasticity: half the active stress, half the bend (up to the
    geometric effect of advecting the interface); none without it."""
    half = depths(pattern(active_stress=0.2))
    ratio = depths(centred)["top"] / half["top"]
    assert 1.8 < ratio < 2.05
    at_rest = depths(pattern(active_stress=0.0))
    assert max(abs(v) for v in at_rest.values()) < 0.01


def test_shifted_nucleus_breaks_the_left_right_symmetry():
    d = depths(pattern(nucleus_shift=3.0, stiffness_ratio=10.0))
    assert d["top"] == pytest.approx(d["bottom"], abs=1e-4)
    assert abs(d["right"] - d["left"]) > 0.02


def test_nucleus_must_fit():
    with pytest.raises(ValueError, match="nucleus"):
        sc.setups.adhesion_pattern(**{**SMALL, "nucleus_shift": 9.0})
    with pytest.raises(ValueError, match="even"):
        sc.setups.adhesion_pattern(**{**SMALL, "grid": 97})


def test_a_nucleus_as_stiff_as_the_cytoplasm_is_invisible(centred):
    """With E_N = E_C (and f = 0) the nucleus enters nowhere: shifting it
    changes no edge."""
    shifted = depths(pattern(nucleus_shift=3.0))
    for edge, value in depths(centred).items():
        assert shifted[edge] == pytest.approx(value, abs=2e-3), edge
