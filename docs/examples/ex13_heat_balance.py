"""The film temperature of the test-rig bearing at 7000 rpm from a global heat balance.

The rig bearing (8 kN, 0W-20-like oil supplied at 90 degC through one hole at
3 bar) makes friction heat P_f; all of it leaves with the side flow Q:
P_f = rho c_p Q (T_out - T_in), and the film runs at T_eff = (T_in + T_out) / 2.
:func:`ehdfem.thermal.solve_heat_balance` finds T_eff by secant steps, each a
static equilibrium at the trial temperature.

References:

- the same scalar equation T = g(T) solved by brentq (bracketing, to 1e-4 K),
  each of its evaluations a film solve as well: the two roots agree to 0.02 K
  (the secant stops at |g(T) - T| <= 0.01 K and 1 - g'(T) > 1, so it is within
  0.01 K of the root; brentq's interval is 1e-4 K);
- conservation of energy: the friction power of the returned film equals the heat
  the oil carries off, rho c_p Q (T_out - T_in), to 1e-3 (0.01 K of a 40 K rise
  is 2.5e-4).

Measured on a 48 x 10 film: T_eff = 109.61 degC (brentq the same to 1e-3 K),
T_out = 129.2 degC, P_f = 297 W, energy error 1e-5; the secant needs 4 film
solves, brentq 7.
"""

import numpy as np
from scipy.optimize import brentq

import ehdfem as ef
from ehdfem.thermal import HeatBalance, solve_heat_balance

geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=24e-6,
                          supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
oil = ef.Lubricant.sae_0w20(100.0)  # the reference temperature; each solve passes its own
mesh = ef.film_mesh(geom, 48, 10)
speed = 7000.0 * np.pi / 30.0
balance = HeatBalance(supply_temperature=90.0, density=float(oil.density), specific_heat=2100.0)


def film(temperature):
    """The static equilibrium of the bearing with the film at ``temperature`` (degC)."""
    return ef.static_equilibrium(mesh, geom, oil, load=(0.0, 8e3), speed=speed,
                                 options=ef.FilmOptions(temperature=temperature)).solution


def evaluate(temperature):
    sol = film(temperature)
    return sol.friction_power, sol.side_flow, sol.supply_flow


heat = solve_heat_balance(balance, evaluate, initial_temperature=100.0)

brentq_solves = 0


def residual(temperature):
    global brentq_solves
    brentq_solves += 1
    P, Q, _ = evaluate(temperature)
    return balance.effective_temperature(P, Q) - temperature


root = brentq(residual, 90.0, 150.0, xtol=1e-4)

# energy from the final film itself
sol = film(heat.effective_temperature)
t_out = heat.outlet_temperature
to_oil = balance.density * balance.specific_heat * sol.side_flow * (t_out - 90.0)
energy_error = abs(to_oil - sol.friction_power) / sol.friction_power

assert abs(heat.effective_temperature - root) < 0.02, (heat.effective_temperature, root)
assert energy_error < 1e-3, energy_error
assert heat.iterations < brentq_solves

if __name__ == "__main__":
    print(f"T_eff = {heat.effective_temperature:.4f} degC (brentq {root:.4f} degC), "
          f"T_out = {t_out:.2f} degC")
    print(f"P_f = {sol.friction_power:.1f} W, Q = {sol.side_flow * 6e4:.3f} l/min, "
          f"energy error {energy_error:.1e}")
    print(f"film solves: secant {heat.iterations}, brentq {brentq_solves}")
