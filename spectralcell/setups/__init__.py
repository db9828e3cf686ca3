"""Reference set-ups of MODEL.md: a registry of functions returning a ready Run.

>>> import spectralcell as sc
>>> run = sc.setups.adhered_disk(stiffness_ratio=10, grid=256)   # doctest: +SKIP
>>> ds = run.execute()                                            # doctest: +SKIP
"""

from __future__ import annotations

from . import adhered_disk as _adhered_disk
from . import adhesion_failure as _adhesion_failure
from . import adhesion_pattern as _adhesion_pattern
from . import micropipette as _micropipette
from . import plate_compression as _plate_compression
from . import viscoelastic_compression as _viscoelastic_compression
from .base import Parameter, Run, RunFailed, resume

adhered_disk = _adhered_disk.adhered_disk
adhesion_failure = _adhesion_failure.adhesion_failure
adhesion_pattern = _adhesion_pattern.adhesion_pattern
micropipette = _micropipette.micropipette
plate_compression = _plate_compression.plate_compression
viscoelastic_compression = _viscoelastic_compression.viscoelastic_compression

REGISTRY = {
    _adhered_disk.NAME: (_adhered_disk.adhered_disk, _adhered_disk.PARAMETERS,
                         "MODEL.md set-up 1: adhered contracting disk with a nucleus vs the "
                         "analytic Bessel solution"),
    _adhesion_failure.NAME: (_adhesion_failure.adhesion_failure, _adhesion_failure.PARAMETERS,
                             "MODEL.md set-up 3: hexagon on six adhesion spots; one spot "
                             "fails, Kelvin–Voigt relaxation"),
    _adhesion_pattern.NAME: (_adhesion_pattern.adhesion_pattern, _adhesion_pattern.PARAMETERS,
                             "MODEL.md set-up 2: rectangle on four corner spots; invaginated "
                             "arcs, tr Σ along y = 0"),
    _plate_compression.NAME: (_plate_compression.plate_compression,
                              _plate_compression.PARAMETERS,
                              "MODEL.md set-up 4: cell between two plates, quasi-static "
                              "force–compression curve and contact-law fit"),
    _viscoelastic_compression.NAME: (_viscoelastic_compression.viscoelastic_compression,
                                     _viscoelastic_compression.PARAMETERS,
                                     "MODEL.md set-up 6: the sphere of 4 between plates at a "
                                     "constant velocity, force against compression in time; "
                                     "mode=relaxation: remove the plates, energies, τ_R, η_eff"),
    _micropipette.NAME: (_micropipette.micropipette, _micropipette.PARAMETERS,
                         "MODEL.md set-up 7: micropipette aspiration of a sphere held by a "
                         "bead; aspiration length and Theret's modulus"),
}


def names() -> list[str]:
    """Registered set-up names."""
    return sorted(REGISTRY)


def get(name: str):
    """The set-up function registered under ``name``."""
    try:
        return REGISTRY[name][0]
    except KeyError:
        raise ValueError(f"unknown set-up {name!r}; valid: {names()}") from None


def parameters(name: str) -> dict[str, Parameter]:
    """Declared parameters of a set-up."""
    get(name)
    return REGISTRY[name][1]


def from_dataset(dataset) -> Run:
    """Rebuild the Run that produced a result dataset (from its ``parameters``)."""
    from ..io import parameters_of

    return get(dataset.attrs["setup"])(**parameters_of(dataset)["setup"])


__all__ = ["Run", "RunFailed", "Parameter", "adhered_disk", "adhesion_failure",
           "adhesion_pattern", "plate_compression", "viscoelastic_compression", "micropipette",
           "names", "get", "parameters",
           "from_dataset", "resume"]
