"""Loading programmes: a run as a sequence of stages.

A :class:`Stage` integrates until mechanical equilibrium or for a duration,
after making its :class:`ModelChange` s (remove an adhesion spot, move the
plates, switch a pressure). The time loop itself knows nothing of them:
the runner (:func:`spectralcell.runner.run_stages`) runs the stages one
after the other with :func:`~spectralcell.integration.integrate`, and a checkpoint
records the stage, so a resumed run re-makes the changes of the stages
already begun (changes are idempotent) and goes on.
"""

from __future__ import annotations

from dataclasses import dataclass

from .forces import ElasticFoundation, Plates
from .params import check_number


class ModelChange:
    """A change of the model made when a stage begins, at ``time`` (s, the
    stage's start). ``apply`` must depend only on the model and ``time``: a
    resumed run applies the changes of every stage already begun again, in
    order, to a freshly built model."""

    name = "change"

    def apply(self, model, time: float = 0.0) -> None:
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

    def apply(self, model, time=0.0):
        terms = [f for f in model.forces if isinstance(f, ElasticFoundation)]
        if len(terms) != 1:
            raise ValueError(f"ReplaceAdhesion needs a model with exactly one elastic "
                             f"foundation, found {len(terms)}")
        terms[0].adhesion = self.term.adhesion
        terms[0].description = dict(self.term.description)

    def to_attrs(self):
        return {"change": self.name, **self.term.to_attrs()}


def plates_of(model) -> Plates:
    """The model's one :class:`~spectralcell.forces.Plates` term."""
    terms = [f for f in model.forces if isinstance(f, Plates)]
    if len(terms) != 1:
        raise ValueError(f"a plate protocol needs a model with exactly one Plates term, "
                         f"found {len(terms)}")
    return terms[0]


class MovePlates(ModelChange):
    """Place the plates' faces at ±``half_gap`` (µm) and hold them there
    (a quasi-static step: the stage then waits for equilibrium)."""

    name = "move_plates"

    def __init__(self, half_gap):
        self.half_gap = check_number("half_gap", half_gap, "µm", 0.0, low_open=True)

    def apply(self, model, time=0.0):
        plates_of(model).move_to(self.half_gap)

    def to_attrs(self):
        return {"change": self.name, "half_gap": self.half_gap}


class PlateVelocity(ModelChange):
    """Move the plates together at ``velocity`` (µm/s each; negative:
    apart, a retraction) from the stage's start, starting where the
    previous motion has brought them at that time."""

    name = "plate_velocity"

    def __init__(self, velocity):
        self.velocity = check_number("plate_velocity", velocity, "µm/s")

    def apply(self, model, time=0.0):
        plates = plates_of(model)
        plates.set_velocity(self.velocity, time, plates.position_at(time))

    def to_attrs(self):
        return {"change": self.name, "velocity": self.velocity}


class RemovePlates(ModelChange):
    """Take the plates away at once (their force vanishes)."""

    name = "remove_plates"

    def apply(self, model, time=0.0):
        plates = plates_of(model)
        plates.move_to(plates.position_at(time))
        plates.strength = 0.0


def quasi_static_stages(half_gaps, duration, label="compress") -> tuple:
    """Stages that place the plates at each of ``half_gaps`` (µm) in turn and
    wait for mechanical equilibrium (at most ``duration`` s each): the
    quasi-static protocol (a compression when the gaps decrease, a
    retraction when they grow)."""
    return tuple(Stage(f"{label} {index}", duration, True, (MovePlates(gap),))
                 for index, gap in enumerate(half_gaps))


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
    quasi_static : bool
        With ``until_equilibrium``: static steps reach the equilibrium the
        time steps reach (checked for this stage), so ``Numerics.
        equilibrium_method = "static"`` may use them. False (the default)
        where the course is the result (a relaxation) or where the
        equilibrium depends on the path to it (a large, non-proportional
        change of shape; a contact): docs/model.md, "Quasi-static stages as
        statics".
    """

    name: str
    duration: float
    until_equilibrium: bool = True
    changes: tuple = ()
    quasi_static: bool = False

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


class SetPressure(ModelChange):
    """Set the suction pressure ΔP of the model's one
    :class:`~spectralcell.forces.Suction` term to ``pressure`` (kPa; < 0:
    suction, 0: off). Idempotent: a resumed run sets it again."""

    name = "set_pressure"

    def __init__(self, pressure):
        self.pressure = check_number("pressure", pressure, "kPa")

    def apply(self, model, time=0.0):
        from .forces import Suction

        terms = [f for f in model.forces if isinstance(f, Suction)]
        if len(terms) != 1:
            raise ValueError(f"SetPressure needs a model with exactly one Suction term, "
                             f"found {len(terms)}")
        terms[0].set_pressure(self.pressure)

    def to_attrs(self):
        return {"change": self.name, "pressure": self.pressure}
