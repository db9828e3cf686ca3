"""Loading programmes: a run as a sequence of stages.

A :class:`Stage` integrates until mechanical equilibrium or for a duration,
after making its :class:`ModelChange` s (remove an adhesion spot, move the
plates, switch a pressure). The time loop itself knows nothing of them:
:meth:`spectralcell.setups.Run.execute` runs the stages one after the
other with :func:`~spectralcell.stepping.integrate`, and a checkpoint
records the stage, so a resumed run re-makes the changes of the stages
already begun (changes are idempotent) and goes on.
"""

from __future__ import annotations

from dataclasses import dataclass

from .forces import ElasticFoundation
from .params import check_number


class ModelChange:
    """A change of the model made when a stage begins. ``apply`` must be
    idempotent: a resumed run applies it again to a freshly built model."""

    name = "change"

    def apply(self, model) -> None:
        raise NotImplementedError

    def to_attrs(self) -> dict:
        return {"change": self.name}


class ReplaceAdhesion(ModelChange):
    """Replace the adhesion field Y(x) of the model's elastic foundation
    (for example without one of its spots: a focal adhesion fails).

    Parameters
    ----------
    adhesion : float or ndarray
        The new Y(x), nN/µm³ in plane stress.
    description : dict, optional
        Saved with the results (what was removed).
    """

    name = "replace_adhesion"

    def __init__(self, adhesion, description=None):
        self.term = ElasticFoundation(adhesion, description)

    def apply(self, model):
        terms = [f for f in model.forces if isinstance(f, ElasticFoundation)]
        if len(terms) != 1:
            raise ValueError(f"ReplaceAdhesion needs a model with exactly one elastic "
                             f"foundation, found {len(terms)}")
        terms[0].adhesion = self.term.adhesion
        terms[0].description = dict(self.term.description)

    def to_attrs(self):
        return {"change": self.name, **self.term.to_attrs()}


@dataclass(frozen=True)
class Stage:
    """One leg of a loading programme.

    Parameters
    ----------
    name : str
    duration : float
        Longest simulated time of the stage, s (> 0).
    until_equilibrium : bool
        End the stage at mechanical equilibrium (the equilibrium test of
        :class:`~spectralcell.params.Numerics`).
    changes : tuple of ModelChange
        Made when the stage begins.
    """

    name: str
    duration: float
    until_equilibrium: bool = True
    changes: tuple = ()

    def __post_init__(self):
        check_number(f"duration of stage {self.name!r}", self.duration, "s", 0.0, None,
                     low_open=True)
        for change in self.changes:
            if not isinstance(change, ModelChange):
                raise TypeError(f"stage {self.name!r}: {change!r} is not a ModelChange")

    def to_attrs(self) -> dict:
        return {"name": self.name, "duration": float(self.duration),
                "until_equilibrium": bool(self.until_equilibrium),
                "changes": [c.to_attrs() for c in self.changes]}
