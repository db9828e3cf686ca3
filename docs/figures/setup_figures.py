"""Regenerate ``docs/figures/setup_<set-up>.png``: the standard figure
(``spectralcell plot``) of every set-up, from a run at a small grid (the
parameters of ``tests/goldens/cases.py``, seconds each).

    python docs/figures/setup_figures.py [CACHE_DIR]

With ``CACHE_DIR``, the results are kept there and reused on the next call.
"""

import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "tests" / "goldens"))

from cases import BACKEND, CASES  # noqa: E402

import spectralcell as sc  # noqa: E402
from spectralcell import plot  # noqa: E402
from spectralcell.results import open_result  # noqa: E402

#: the golden case drawn for each set-up (and the relaxation mode of set-up 6)
DRAWN = {"adhered-disk": "adhered-disk-pcg", "adhesion-pattern": "adhesion-pattern",
         "adhesion-failure": "adhesion-failure",
         "plate-compression": "plate-compression-axisymmetric",
         "viscoelastic-compression": "viscoelastic-compression",
         "viscoelastic-relaxation": "viscoelastic-relaxation",
         "micropipette": "micropipette"}


def main(cache=None):
    cache = Path(cache or tempfile.mkdtemp())
    cache.mkdir(parents=True, exist_ok=True)
    for name, case in DRAWN.items():
        path = cache / f"{case}.nc"
        if not path.exists():
            setup, parameters = CASES[case]
            sc.setups.get(setup)(**parameters, fft_backend=BACKEND).execute(
                progress=False, out=path)
        with open_result(path) as ds:
            plot.save_figure(ds, HERE / f"setup_{name}.png")
        print(HERE / f"setup_{name}.png")


if __name__ == "__main__":
    main(*sys.argv[1:])
