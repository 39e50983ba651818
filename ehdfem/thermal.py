"""An effective film temperature from a global heat balance (in the manner of ISO 7902-2 / DIN 31652-2).

One temperature stands for the whole film. The friction power P_f of the film
leaves the bearing in two ways: with the oil that flows out of the gap, and by
conduction through the journal and the housing to the surroundings,

    P_f = rho c_p Q (T_out - T_in) + P_cond,

where Q is the oil flow leaving the film (its side flow), T_in the supply and
T_out the mean outlet temperature. The conducted part is either a fixed share
of the friction power, ``P_cond = s P_f``, or convective,
``P_cond = k_A A (T_eff - T_amb)`` (a heat transfer coefficient times the
surface that gives the heat off, times the excess of the bearing over the
ambient temperature). The effective temperature, at which the viscosity is
taken, lies between inlet and outlet: ``T_eff = T_in + k (T_out - T_in)``,
with the mixing coefficient ``k`` (0.5, the arithmetic mean, as in the
standards' calculation of pressure-fed bearings).

Friction power and flow depend on the viscosity, hence on ``T_eff``: the
balance is a scalar fixed point ``T_eff = g(T_eff)``, solved by
:func:`solve_heat_balance` with a safeguarded secant iteration on
``r(T) = g(T) - T`` (each evaluation of ``g`` is one film solve at ``T``).

Units: W, m^3/s, kg/m^3, J/(kg K), W/(m^2 K), m^2; temperatures in degC.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

from ._validation import ConvergenceError, finite, positive

__all__ = [
    "HeatBalance",
    "HeatBalanceResult",
    "ThermalIterate",
    "solve_heat_balance",
]

logger = logging.getLogger(__name__)

#: density of a mineral engine oil, kg/m^3 (typical 0.84 to 0.88 g/cm^3 at 15 degC)
MINERAL_OIL_DENSITY = 850.0
#: specific heat of a mineral engine oil, J/(kg K): Cragoe's correlation for petroleum oils
#: (NBS Misc. Publ. 97, 1929), c_p = (1.685 + 0.00339 T/degC) / sqrt(s) kJ/(kg K), at
#: T = 80 degC and a specific gravity s = 0.85; rho c_p = 1.79e6 J/(m^3 K), the value of
#: about 1.8e6 J/(m^3 K) used for mineral oils in the standards' heat balance
MINERAL_OIL_SPECIFIC_HEAT = 2100.0


@dataclass(frozen=True)
class HeatBalance:
    """The coefficients of the global heat balance of a bearing, and its iteration.

    Parameters
    ----------
    supply_temperature : float
        Oil supply (inlet) temperature T_in, degC.
    density : float
        Oil density rho, kg/m^3 (default: a mineral engine oil, :data:`MINERAL_OIL_DENSITY`).
    specific_heat : float
        Oil specific heat c_p, J/(kg K) (default :data:`MINERAL_OIL_SPECIFIC_HEAT`).
    conduction_share : float
        Share s of the friction power conducted away through journal and housing,
        0 <= s < 1 (0: all heat leaves with the oil, the standards' assumption for a
        pressure-fed bearing; a conservative, i.e. hot, estimate).
    heat_transfer_coefficient : float or None
        k_A, W/(m^2 K), of the convective variant ``P_cond = k_A A (T_eff - T_amb)``;
        give it with ``heat_transfer_area`` and ``ambient_temperature`` (and
        ``conduction_share = 0``), or none of the three.
    heat_transfer_area : float or None
        A, m^2: the surface of the housing that gives the heat off.
    ambient_temperature : float or None
        T_amb, degC.
    mixing : float
        k in ``T_eff = T_in + k (T_out - T_in)``, 0 < k <= 1 (0.5: the mean of inlet
        and outlet, as ISO 7902-2 and DIN 31652-2 take it).
    tolerance : float
        Converged when ``abs(g(T) - T) <= tolerance``, K.
    max_iterations : int
        Film solves allowed (evaluations of g), >= 2.
    relaxation : float
        Under-relaxation of the first (fixed-point) step, 0 < omega <= 1; the
        secant steps after it need none.
    max_step : float
        Largest change of the temperature in one step, K (keeps the viscosity law
        in its range while the secant is far from the root).

    Raises
    ------
    TypeError, ValueError
        Naming the parameter and its value.
    """

    supply_temperature: float
    density: float = MINERAL_OIL_DENSITY
    specific_heat: float = MINERAL_OIL_SPECIFIC_HEAT
    conduction_share: float = 0.0
    heat_transfer_coefficient: float | None = None
    heat_transfer_area: float | None = None
    ambient_temperature: float | None = None
    mixing: float = 0.5
    tolerance: float = 0.01
    max_iterations: int = 30
    relaxation: float = 0.7
    max_step: float = 40.0

    def __post_init__(self):
        set_ = object.__setattr__
        set_(self, "supply_temperature", _temperature("supply_temperature",
                                                      self.supply_temperature))
        set_(self, "density", positive("density", self.density))
        set_(self, "specific_heat", positive("specific_heat", self.specific_heat))
        s = positive("conduction_share", self.conduction_share, allow_zero=True)
        if s >= 1.0:
            raise ValueError(f"conduction_share must be below 1, got {self.conduction_share!r}")
        set_(self, "conduction_share", s)
        self._check_convective()
        k = positive("mixing", self.mixing)
        if k > 1.0:
            raise ValueError(f"mixing must be in (0, 1], got {self.mixing!r}")
        set_(self, "mixing", k)
        set_(self, "tolerance", positive("tolerance", self.tolerance))
        if isinstance(self.max_iterations, bool) or not isinstance(self.max_iterations, int):
            raise TypeError(f"max_iterations must be an int, got {self.max_iterations!r}")
        if self.max_iterations < 2:
            raise ValueError(f"max_iterations must be at least 2, got {self.max_iterations!r}")
        w = positive("relaxation", self.relaxation)
        if w > 1.0:
            raise ValueError(f"relaxation must be in (0, 1], got {self.relaxation!r}")
        set_(self, "relaxation", w)
        set_(self, "max_step", positive("max_step", self.max_step))

    def _check_convective(self) -> None:
        names = ("heat_transfer_coefficient", "heat_transfer_area", "ambient_temperature")
        given = [n for n in names if getattr(self, n) is not None]
        if given and len(given) < 3:
            missing = next(n for n in names if n not in given)
            raise ValueError(
                f"{missing} must be given with {', '.join(given)} (the convective variant "
                f"takes all three), got {missing}=None"
            )
        if given and self.conduction_share != 0.0:
            raise ValueError(
                "conduction_share must be 0 with the convective variant (heat_transfer_"
                f"coefficient ...), got conduction_share={self.conduction_share!r}"
            )
        if given:
            set_ = object.__setattr__
            set_(self, "heat_transfer_coefficient",
                 positive("heat_transfer_coefficient", self.heat_transfer_coefficient,
                          allow_zero=True))
            set_(self, "heat_transfer_area", positive("heat_transfer_area",
                                                      self.heat_transfer_area))
            set_(self, "ambient_temperature", _temperature("ambient_temperature",
                                                           self.ambient_temperature))

    @property
    def convective(self) -> bool:
        """True for the convective variant (k_A A (T_eff - T_amb))."""
        return self.heat_transfer_coefficient is not None

    def conducted(self, friction_power: float, effective_temperature: float) -> float:
        """P_cond, W: the heat leaving through journal and housing."""
        if self.convective:
            return (self.heat_transfer_coefficient * self.heat_transfer_area
                    * (effective_temperature - self.ambient_temperature))
        return self.conduction_share * friction_power

    def temperature_rise(self, friction_power: float, flow: float) -> float:
        """T_out - T_in, K, that closes the balance for a friction power and outflow.

        With the convective variant the conducted heat depends on T_eff =
        T_in + k (T_out - T_in), so P_f = rho c_p Q dT + k_A A (T_in + k dT - T_amb)
        is solved for dT.
        """
        P = finite("friction_power", friction_power)
        Q = positive("side_flow", flow)
        rc = self.density * self.specific_heat
        if self.convective:
            hA = self.heat_transfer_coefficient * self.heat_transfer_area
            return (P - hA * (self.supply_temperature - self.ambient_temperature)) / (
                rc * Q + hA * self.mixing)
        return (1.0 - self.conduction_share) * P / (rc * Q)

    def effective_temperature(self, friction_power: float, flow: float) -> float:
        """g(T): T_in + k (T_out - T_in) for the friction power and outflow at T, degC."""
        return self.supply_temperature + self.mixing * self.temperature_rise(friction_power, flow)


def _temperature(name: str, value) -> float:
    t = finite(name, value)
    if t <= -273.15:
        raise ValueError(f"{name} must be above -273.15 degC, got {value!r}")
    return t


@dataclass(frozen=True)
class ThermalIterate:
    """One evaluation of the balance: the film at ``temperature`` and what it implies.

    ``temperature`` (degC) the effective temperature the film was solved at;
    ``friction_power`` W, ``side_flow`` and ``supply_flow`` m^3/s of that film;
    ``implied_temperature`` g(T), degC; ``residual`` g(T) - T, K.
    """

    temperature: float
    friction_power: float
    side_flow: float
    supply_flow: float
    implied_temperature: float

    @property
    def residual(self) -> float:
        return self.implied_temperature - self.temperature

    def as_dict(self) -> dict:
        return {
            "temperature": self.temperature,
            "friction_power": self.friction_power,
            "side_flow": self.side_flow,
            "supply_flow": self.supply_flow,
            "implied_temperature": self.implied_temperature,
            "residual": self.residual,
        }


@dataclass(frozen=True)
class HeatBalanceResult:
    """The converged heat balance, from the film solved at ``effective_temperature``.

    Attributes
    ----------
    effective_temperature, outlet_temperature, supply_temperature : float
        T_eff (the film's), T_out = T_in + (T_eff - T_in) / k and T_in, degC.
    friction_power : float
        P_f of the film at T_eff, W.
    side_flow, supply_flow : float
        m^3/s.
    heat_to_oil : float
        rho c_p Q (T_out - T_in), W.
    heat_conducted : float
        Through journal and housing, W.
    energy_balance_residual : float
        (P_f - heat_to_oil - heat_conducted) / abs(P_f) (divided by 1 W where P_f = 0):
        what is left of the balance at the last film solve (its size follows from
        ``tolerance``).
    history : tuple of ThermalIterate
        Every evaluation, in order; the last is the film at T_eff.
    """

    effective_temperature: float
    outlet_temperature: float
    supply_temperature: float
    friction_power: float
    side_flow: float
    supply_flow: float
    heat_to_oil: float
    heat_conducted: float
    energy_balance_residual: float
    history: tuple

    @property
    def iterations(self) -> int:
        """Film solves (evaluations of the balance)."""
        return len(self.history)

    def summary(self) -> dict:
        """The scalars and the history as plain values (SI, degC), for summary.json."""
        return {
            "effective_temperature": self.effective_temperature,
            "outlet_temperature": self.outlet_temperature,
            "supply_temperature": self.supply_temperature,
            "heat_to_oil": self.heat_to_oil,
            "heat_conducted": self.heat_conducted,
            "energy_balance_residual": self.energy_balance_residual,
            "thermal_iterations": self.iterations,
            "thermal_history": [it.as_dict() for it in self.history],
        }


def _close(balance: HeatBalance, last: ThermalIterate, history: list) -> HeatBalanceResult:
    """The result at the film of ``last`` (the energies from its own P_f, Q and T)."""
    T = last.temperature
    t_in = balance.supply_temperature
    t_out = t_in + (T - t_in) / balance.mixing
    to_oil = balance.density * balance.specific_heat * last.side_flow * (t_out - t_in)
    conducted = balance.conducted(last.friction_power, T)
    P = last.friction_power
    scale = abs(P) if P != 0.0 else 1.0  # without friction: the imbalance in W
    residual = (P - to_oil - conducted) / scale
    return HeatBalanceResult(
        effective_temperature=T,
        outlet_temperature=t_out,
        supply_temperature=t_in,
        friction_power=P,
        side_flow=last.side_flow,
        supply_flow=last.supply_flow,
        heat_to_oil=to_oil,
        heat_conducted=conducted,
        energy_balance_residual=float(residual),
        history=tuple(history),
    )


def _next_temperature(balance: HeatBalance, history: list, bracket: list) -> float:
    """The next temperature: a relaxed fixed-point step first, then secant steps, kept inside
    a sign-change bracket once there is one (regula falsi when it leaves it)."""
    cur = history[-1]
    if len(history) == 1:
        step = balance.relaxation * cur.residual
    else:
        prev = history[-2]
        dr = cur.residual - prev.residual
        dT = cur.temperature - prev.temperature
        step = -cur.residual * dT / dr if dr != 0.0 and dT != 0.0 else cur.residual
    step = math.copysign(min(abs(step), balance.max_step), step)
    T = cur.temperature + step
    lo, hi = bracket
    if lo is not None and hi is not None and not (min(lo.temperature, hi.temperature) < T
                                                  < max(lo.temperature, hi.temperature)):
        # the secant left the bracket: a regula falsi step on it (r(lo) > 0 > r(hi))
        T = lo.temperature - lo.residual * (hi.temperature - lo.temperature) / (
            hi.residual - lo.residual)
    return T


def solve_heat_balance(
    balance: HeatBalance,
    evaluate: Callable[[float], tuple],
    initial_temperature: float | None = None,
) -> HeatBalanceResult:
    """The effective temperature at which the film's friction heat balances.

    Parameters
    ----------
    balance : HeatBalance
        The coefficients and the iteration's settings.
    evaluate : callable
        ``evaluate(T) -> (friction_power, side_flow, supply_flow)`` of the film at
        effective temperature T (degC): W, m^3/s, m^3/s. The side flow (the oil leaving
        the film) carries the heat; it must be positive.
    initial_temperature : float, optional
        Start, degC (default: the supply temperature plus 10 K).

    Returns
    -------
    HeatBalanceResult
        Of the last evaluation, whose ``abs(g(T) - T) <= balance.tolerance``.

    Raises
    ------
    ConvergenceError
        After ``balance.max_iterations`` evaluations; ``history`` holds the
        :class:`ThermalIterate` of each.
    TypeError, ValueError
        For a ``balance`` that is not a HeatBalance, or an evaluation with a
        non-finite friction power or a side flow that is not positive.
    """
    if not isinstance(balance, HeatBalance):
        raise TypeError(f"balance must be a HeatBalance, got {type(balance).__name__}")
    T = (balance.supply_temperature + 10.0 if initial_temperature is None
         else _temperature("initial_temperature", initial_temperature))
    history: list[ThermalIterate] = []
    bracket = [None, None]  # the iterates with r > 0 and r < 0
    for _ in range(balance.max_iterations):
        P, Q_side, Q_supply = (float(v) for v in evaluate(T))
        it = ThermalIterate(T, P, Q_side, Q_supply, balance.effective_temperature(P, Q_side))
        history.append(it)
        logger.info("heat balance: T_eff %.3f degC -> P_f %.4g W, Q %.4g m^3/s, g(T) %.3f degC",
                    T, P, Q_side, it.implied_temperature)
        if abs(it.residual) <= balance.tolerance:
            return _close(balance, it, history)
        if it.residual > 0.0:
            bracket[0] = it
        else:
            bracket[1] = it
        T = _next_temperature(balance, history, bracket)
    raise ConvergenceError(
        f"the heat balance did not converge in {balance.max_iterations} film solves "
        f"(|g(T) - T| = {abs(history[-1].residual):.3g} K > tolerance {balance.tolerance:g} K); "
        "temperatures and residuals: "
        + ", ".join(f"{h.temperature:.3f} degC: {h.residual:+.3g} K" for h in history),
        history=tuple(history),
    )
