"""The documentation builds with Sphinx without a warning, and its API page
is generated from the docstrings."""

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parent.parent / "docs"

# Sphinx 9 deprecations inside Sphinx's own napoleon and in myst-parser, not ours
pytestmark = pytest.mark.filterwarnings("ignore::PendingDeprecationWarning")

pytest.importorskip("sphinx", reason="the docs extra: pip install '.[docs]'")
pytest.importorskip("myst_parser", reason="the docs extra: pip install '.[docs]'")


@pytest.fixture(scope="module")
def html(tmp_path_factory):
    from sphinx.cmd.build import build_main

    out = tmp_path_factory.mktemp("html")
    doctrees = tmp_path_factory.mktemp("doctrees")
    status = build_main(["-b", "html", "-q", "-W", "--keep-going", "-E",
                         "-d", str(doctrees), str(DOCS), str(out)])
    assert status == 0, "sphinx-build reported warnings or errors (see the captured output)"
    return out


def text_of(path: Path) -> str:
    return re.sub(r"<[^>]+>", "", path.read_text(encoding="utf-8"))


def test_api_page_documents_the_public_objects(html):
    api = (html / "api.html").read_text(encoding="utf-8")
    for anchor in ("spectralcell.stepping.Stepper", "spectralcell.integration.integrate",
                   "spectralcell.integration.History", "spectralcell.results.describe",
                   "spectralcell.setups.plate_compression", "spectralcell.fits.hertz_force",
                   "spectralcell.forces.ForceTerm", "spectralcell.model.Model",
                   "spectralcell.params.Numerics", "spectralcell.protocols.Stage",
                   "spectralcell.io.write_netcdf", "spectralcell.streaming.Schedule"):
        assert f'id="{anchor}"' in api, anchor
    text = text_of(html / "api.html")
    # numpydoc sections became fields, units survive, |u| is not a substitution
    assert "Parameters" in text and "nN/µm³" in text
    assert "⟨|u|⟩" in text


def test_pages_are_in_the_site(html):
    for page in ("index", "tutorial", "howto-force-term", "howto-setup", "restart", "model",
                 "validation", "analytic", "faults", "architecture", "api"):
        assert (html / f"{page}.html").exists(), page
    index = text_of(html / "index.html")
    assert "How to write a force term" in index and "How to add a set-up" in index
    assert "Architecture" in index
    # the figures are images of the pages, not pages
    assert not (html / "figures").exists()
    assert list((html / "_images").glob("*.png"))
