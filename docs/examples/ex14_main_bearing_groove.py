"""A main bearing with a central 360 deg groove under a four-stroke load cycle.

An engine main bearing (D = 60 mm, B = 25 mm, c = 30 um) with a 5 mm full
circumferential groove in the mid-plane at 3 bar: two 10 mm lands coupled only
through the groove pressure. The load over the 720 deg cycle (two revolutions
at 3000 rpm) is a table: a gas-force peak of 14 kN just after firing on a
4 kN base, and a 2 kN inertia component turning with the crank.

The JFO film conserves oil, so over the periodic cycle what the groove feeds
leaves through the two edges. The same bearing without the groove has no supply:
the film loses oil through the edges under pressure and nothing refills it, so it
settles starved, about half of its clearance volume empty (the price of the
groove is load capacity: the journal runs at eccentricity ratios up to 0.95).

Checked:

- the step balances of ``CycleResult.mass_balance`` close to 1e-6 (Newton
  tolerance 1e-9 on nodal residuals; measured 2e-11), and the recorded flows,
  int (Q_groove - Q_side) dt, to 1e-4 of int Q_groove dt (BDF2 telescopes over the
  cycle: what is left is the content change over the cycle, periodicity tolerance
  1e-3 on the content times content / cycle flow; measured 5e-11);
- the two lands are mirror images: each edge takes half the side flow (1e-9);
- the groove keeps the film full: at least 85 % of the clearance volume holds oil
  at every step (measured 91 %), the bearing without supply holds under 60 %
  at every step (measured 52 % at most).
"""

import numpy as np

import ehdfem as ef
from ehdfem.ehd.load_cycle import LoadCycle, run_load_cycle

D, B, c = 0.060, 0.025, 30e-6
groove = ef.SupplyGroove.circumferential(axial_position=0.0, axial_length=0.005, pressure=3e5)
geom = ef.BearingGeometry(diameter=D, width=B, radial_clearance=c, supply=[groove])
oil = ef.Lubricant.newtonian(viscosity=0.008)
mesh = ef.film_mesh(geom, 48, 10)  # 2.5 mm axial cells: grid lines on the groove edges

omega = 3000 * 2 * np.pi / 60
crank = np.linspace(0.0, 4 * np.pi, 24, endpoint=False)  # 720 deg, every 30 deg
gas = 4e3 + 10e3 * np.exp(-(((crank - 0.3) / 0.5) ** 2))
loads = np.column_stack([2e3 * np.cos(crank), -gas])
cycle = LoadCycle.from_table(crank / omega, loads, speed=omega, period=4 * np.pi / omega)

grooved = run_load_cycle(mesh, geom, oil, cycle, n_steps=48, max_cycles=10, periodic_tol=1e-3)

plain_geom = ef.BearingGeometry(diameter=D, width=B, radial_clearance=c)
plain = run_load_cycle(ef.film_mesh(plain_geom, 48, 10), plain_geom, oil, cycle, n_steps=48,
                       max_cycles=6, periodic_tol=1e-3, require_periodic=False)

dt = np.diff(grooved.time)
groove_in = float(np.sum(grooved.supply_flow[1:] * dt))
flow_imbalance = float(np.sum((grooved.supply_flow - grooved.side_flow)[1:] * dt)) / groove_in
mass_balance = grooved.mass_balance
final_edges = grooved.final.boundary_flow
edge_asymmetry = abs(final_edges["z0"] - final_edges["z1"]) / (final_edges["z0"] + final_edges["z1"])
clearance_volume = 2 * np.pi * (D / 2) * B * c
full_fraction_grooved = float(grooved.film_content.min() / clearance_volume)
full_fraction_plain = float(plain.film_content.max() / clearance_volume)
mean_groove_flow_l_min = 6e4 * groove_in / (grooved.time[-1] - grooved.time[0])

print(f"cycles to the periodic state: {grooved.cycles}")
print(f"eccentricity ratio up to {grooved.eccentricity_ratio.max():.3f}, "
      f"smallest gap {grooved.gap_min.min() * 1e6:.2f} um")
print(f"groove flow {mean_groove_flow_l_min:.3f} l/min; mass balance {mass_balance:.1e}, "
      f"flow imbalance {flow_imbalance:.1e}")
print(f"oil in the film: grooved >= {full_fraction_grooved:.0%}, without supply <= "
      f"{full_fraction_plain:.0%} of the clearance volume")

assert abs(mass_balance) < 1e-6  # Newton tolerance 1e-9 on nodal residuals
assert abs(flow_imbalance) < 1e-4  # content change over the cycle / cycle flow
assert edge_asymmetry < 1e-9  # mirror-symmetric lands
assert full_fraction_grooved > 0.85 and full_fraction_plain < 0.6  # fed vs starved
