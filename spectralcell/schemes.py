"""Time schemes: backward Euler and variable-step BDF2, in a registry.

A time scheme owns the coefficients of one step of length Δt after a step
of length Δt_prev (ω = Δt/Δt_prev) for the two equations the stepper
advances (docs/model.md, "The semi-implicit split" and "Time order: BDF2
for the mechanics and the phase fields"):

* the mechanics, for the increment δ = u⁺ − u,

      (m + A') δ = r₀ + w ξ v_prev,

  m the mass term (ξ/Δt for backward Euler, ξ(1+2ω)/((1+ω)Δt) for BDF2)
  and w the weight of the previous velocity v_prev (0, ω/(1+ω));
* the phase fields,

      (c + S − DΔ) φ⁺ = a φ − b φ_prev + N + S φ*,

  with (a, b, c) = (1/Δt, 0, 1/Δt) for backward Euler and
  ((1+ω)/Δt, ω²/((1+ω)Δt), (1+2ω)/((1+ω)Δt)) for BDF2, where φ* is the
  phase field the explicit part N sees (φ itself, or for BDF2 the
  extrapolation (1+ω) φ − ω φ_prev to the step's end).

Each scheme declares the state it needs from the step before
(:attr:`TimeScheme.needs_previous_velocity`,
:attr:`TimeScheme.needs_previous_phases`). A new scheme is one class
decorated with :func:`add_scheme`.
"""

from __future__ import annotations

from dataclasses import dataclass

#: the registered time schemes by name
SCHEMES: dict[str, type["TimeScheme"]] = {}


def add_scheme(cls):
    """Class decorator: register a :class:`TimeScheme` under its ``name``."""
    if not cls.name or cls.name in SCHEMES:
        raise ValueError(f"time scheme name {cls.name!r} is empty or taken")
    SCHEMES[cls.name] = cls
    return cls


def scheme_for_order(order: int) -> "TimeScheme":
    """A new instance of the registered scheme of time order ``order``."""
    for cls in SCHEMES.values():
        if cls.order == order:
            return cls()
    raise ValueError(f"no time scheme of order {order!r}; registered: {sorted(SCHEMES)}")


@dataclass(frozen=True)
class MechanicsCoefficients:
    """Coefficients of one mechanics step (see the module docs).

    Attributes
    ----------
    mass : float
        Mass term m of the increment's system, the friction's unit per
        second (ξ/Δt for backward Euler).
    velocity_weight : float
        Weight of ξ v_prev on the right-hand side, in the friction's units
        (ξ ω/(1+ω) for BDF2; 0 for backward Euler, which does not read it).
    rate_weights : tuple of float
        (a, b) of the end-of-step velocity u̇⁺ = a δ − b v_prev (1/s and 1).
    omega : float
        The step ratio Δt/Δt_prev the coefficients were made for (0 when
        the scheme does not use it).
    """

    mass: float
    velocity_weight: float
    rate_weights: tuple
    omega: float


class TimeScheme:
    """Interface of a time scheme (see the module docs)."""

    name = ""
    #: order of accuracy in Δt
    order = 0
    #: the step reads the previous step's velocity v_prev and Δt_prev
    needs_previous_velocity = False
    #: the phase update reads the previous phase fields (and their transforms)
    needs_previous_phases = False

    def mechanics(self, friction: float, dt: float, dt_prev: float) -> MechanicsCoefficients:
        """Coefficients of the increment's system for friction ξ (in the
        geometry's ``spectralcell.units.friction_unit``), step ``dt`` and
        previous step ``dt_prev`` (s)."""
        raise NotImplementedError

    def phase_weights(self, dt: float, dt_prev: float) -> tuple:
        """(a, b, c) of the phase update (1/s each; see the module docs)."""
        raise NotImplementedError

    def extrapolation(self, dt: float, dt_prev: float) -> float:
        """ω of the phase fields φ* = (1+ω) φ − ω φ_prev that the explicit
        terms see; 0 means φ itself."""
        return 0.0

    def right_hand_side(self, r0, coefficients: MechanicsCoefficients, velocity):
        """r₀ + w ξ v_prev (r₀ itself where w is zero)."""
        return r0

    def __repr__(self):
        return f"{type(self).__name__}()"


@add_scheme
class BackwardEuler(TimeScheme):
    """First-order backward Euler: m = ξ/Δt, (a, b, c) = (1/Δt, 0, 1/Δt)."""

    name = "backward-euler"
    order = 1

    def mechanics(self, friction, dt, dt_prev):
        return MechanicsCoefficients(friction / dt, 0.0, (1.0 / dt, 0.0), 0.0)

    def phase_weights(self, dt, dt_prev):
        return (1.0 / dt, 0.0, 1.0 / dt)


@add_scheme
class VariableBDF2(TimeScheme):
    """Second-order BDF with variable steps (ω = Δt/Δt_prev).

    u̇⁺ = ((1+2ω)/(1+ω) δ − ω²/(1+ω) δ_prev)/Δt with δ_prev = Δt_prev v_prev,
    so m = ξ(1+2ω)/((1+ω)Δt) and w = ω/(1+ω).
    """

    name = "bdf2"
    order = 2
    needs_previous_velocity = True
    needs_previous_phases = True

    def mechanics(self, friction, dt, dt_prev):
        omega = dt / dt_prev
        mass = friction * (1 + 2 * omega) / ((1 + omega) * dt)
        return MechanicsCoefficients(mass, friction * omega / (1 + omega),
                                     (mass / friction, omega / (1 + omega)), omega)

    def phase_weights(self, dt, dt_prev):
        omega = dt / dt_prev
        return ((1 + omega) / dt, omega * omega / ((1 + omega) * dt),
                (1 + 2 * omega) / ((1 + omega) * dt))

    def extrapolation(self, dt, dt_prev):
        return dt / dt_prev

    def right_hand_side(self, r0, coefficients, velocity):
        return r0 + coefficients.velocity_weight * velocity
