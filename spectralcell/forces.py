"""Force terms of MODEL.md, one small class each.

A term contributes to F_tot = F − γ(1 − h(ρ)) u in one or both of two ways:

* ``stiffness(fields)`` — a field K_i(x) ≥ 0 with F_i = −K_i(x) u. Such
  terms are linear in u and are treated implicitly by the steppers.
* ``force(fields)`` — an explicit, u-independent force density, shape
  ``(2, ny, nx)`` (nN/µm³ in plane stress).

Either may return ``None``. ``fields`` is a :class:`spectralcell.model.Fields`
(phase fields, their interpolations and gradients at the current step).
Later set-ups add terms (obstacles, tension, suction, bead adhesion) without
touching the model.
"""

from __future__ import annotations

import numpy as np

from .params import check_number


class ForceTerm:
    """Base class: no force."""

    name = "force"

    def stiffness(self, fields):
        return None

    def force(self, fields):
        return None

    def to_attrs(self) -> dict:
        return {}

    def __repr__(self):
        args = ", ".join(f"{k}={v!r}" for k, v in self.to_attrs().items())
        return f"{type(self).__name__}({args})"


class ElasticFoundation(ForceTerm):
    """Adhesion to the substrate, F_Y = −Y(x) h(ρ) u.

    Parameters
    ----------
    adhesion : float or ndarray
        Y(x), nN/µm³ in plane stress (≥ 0): a number for homogeneous adhesion
        or a static field on the grid (ring, spots, … from :mod:`spectralcell.shapes`).
    description : dict, optional
        How the field was made (saved with results).
    """

    name = "adhesion"

    def __init__(self, adhesion, description=None):
        if np.ndim(adhesion) == 0:
            adhesion = check_number("adhesion", adhesion, "nN/µm³", 0.0)
        else:
            adhesion = np.asarray(adhesion, dtype=float)
            if not np.all(np.isfinite(adhesion)) or adhesion.min() < 0:
                raise ValueError("adhesion field must be finite and >= 0 nN/µm³ everywhere")
        self.adhesion = adhesion
        self.description = dict(description or {})

    def stiffness(self, fields):
        return self.adhesion * fields.h_rho

    @property
    def maximum(self) -> float:
        return float(np.max(self.adhesion))

    def to_attrs(self):
        out = {"maximum_adhesion": self.maximum}
        out.update(self.description)
        return out


class Suppression(ForceTerm):
    """Suppression of spurious displacement outside the cell, −γ(1 − h(ρ)) u.

    Parameters
    ----------
    suppression : float
        γ, nN·s/µm³ in plane stress (≥ 0). MODEL.md gives it the unit of the
        friction; it multiplies u directly, as a spring density.
    """

    name = "suppression"

    def __init__(self, suppression):
        self.suppression = check_number("suppression", suppression, "nN·s/µm³", 0.0)

    def stiffness(self, fields):
        out = np.subtract(1.0, fields.h_rho)
        out *= self.suppression
        return out

    @property
    def maximum(self) -> float:
        return self.suppression

    def to_attrs(self):
        return {"suppression": self.suppression}
