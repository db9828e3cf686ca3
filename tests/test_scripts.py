"""The scripts of experiments/ and benchmarks/ are not run by the tests (they
take minutes to hours), but each must import against today's library and
answer ``--help``: a moved function (a figure helper that left
``spectralcell.plot``) must not leave a script broken unnoticed."""

import runpy
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted(path for folder in ("experiments", "benchmarks")
                 for path in (ROOT / folder).glob("*.py") if not path.name.startswith("_"))


def test_there_are_scripts():
    names = {path.name for path in SCRIPTS}
    assert {"adhered_disk.py", "micropipette.py", "viscoelastic_compression.py",
            "static_solve.py", "viscoelastic_relaxation.py"} <= names


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda path: f"{path.parent.name}/{path.name}")
def test_script_imports_and_answers_help(script, monkeypatch, capsys):
    """Run in this process (the library is imported once), as its folder's
    ``python SCRIPT --help`` would: the script's folder first on the path."""
    monkeypatch.setattr(sys, "argv", [str(script), "--help"])
    monkeypatch.syspath_prepend(str(script.parent))
    monkeypatch.syspath_prepend(str(ROOT))
    with pytest.raises(SystemExit) as stopped:
        runpy.run_path(str(script), run_name="__main__")
    assert stopped.value.code in (0, None)
    assert "usage" in capsys.readouterr().out.lower()
