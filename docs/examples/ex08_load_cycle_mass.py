"""A pulsating load cycle: the JFO film conserves mass, the Reynolds condition does not.

The test-rig bearing (D = 47.8 mm, B = 17.2 mm, c = 24 um, a 5 mm supply hole at
3 bar in the unloaded shell) at 3000 rpm under a load pulsating between 2 kN and
15 kN at 80 Hz. ``run_load_cycle`` repeats the cycle until the journal orbit and
the film content repeat (periodic state), with BDF2 time steps of the film content
theta gap.

Over one periodic cycle the oil that enters through the supply hole must leave
through the axial edges: int (Q_supply - Q_side) dt = content(T) - content(0), which
is about 0. With the mass-conserving JFO model it holds to the periodicity
tolerance. For BDF2 the step balances telescope over a cycle, so what is left is
the content change over the cycle, at most 1e-5 of the film's oil here (the
periodicity residual measures the share of the oil that changed). The same cycle
with the Swift-Stieber (Reynolds) cavitation condition, which sets p = 0 in the
cavity without following the oil there, makes oil where the film re-forms. The
side flow then exceeds the supply by more than the supply itself.

Checked (the reference is the exact conservation law):

- JFO: the balance that ``CycleResult.mass_balance`` records step by step closes
  to 1e-6 (Newton tolerance 1e-9 on nodal residuals, measured 2e-10). The
  independent sum of the recorded flows, int (Q_supply - Q_side) dt, closes to 1e-4
  of int Q_supply dt (periodicity tolerance 1e-5 on the content, times the film's
  oil over the cycle's flow; measured 4e-6);
- a cavity exists during the cycle (the film ruptures: the test is not trivial);
- Reynolds condition: the same sum is off by more than 50 % (measured -145 %);
- the squeeze film delays the smallest gap behind the load peak (t = T/2).
"""

import numpy as np

import ehdfem as ef
from ehdfem.ehd.load_cycle import LoadCycle, run_load_cycle

geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=24e-6,
                          supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
oil = ef.Lubricant.newtonian(viscosity=0.008)
mesh = ef.film_mesh(geom, 32, 8)
cycle = LoadCycle.pulsating(peak=15e3, minimum=2e3, frequency=80, speed=3000 * 2 * np.pi / 60)


def flow_imbalance(res):
    """int (Q_supply - Q_side) dt over the cycle relative to int Q_supply dt, -.

    Each step's flows stand for the step that ends there (implicit time levels).
    """
    dt = np.diff(res.time)
    net = np.sum((res.supply_flow - res.side_flow)[1:] * dt)
    return float(net / np.sum(res.supply_flow[1:] * dt))


jfo = run_load_cycle(mesh, geom, oil, cycle, n_steps=40, max_cycles=12, periodic_tol=1e-5,
                     cavitation="jfo")
reynolds = run_load_cycle(mesh, geom, oil, cycle, n_steps=40, max_cycles=12, periodic_tol=1e-5,
                          cavitation="reynolds")
jfo_mass_balance = jfo.mass_balance
jfo_flow_imbalance = flow_imbalance(jfo)
reynolds_flow_imbalance = flow_imbalance(reynolds)
cycles = jfo.cycles
step_of_peak_load = int(np.argmax(np.linalg.norm(jfo.load, axis=1)))
step_of_min_gap = int(np.argmin(jfo.gap_min))

# periodic state reached (orbit relative to c and film content)
assert jfo.periodicity_residuals[-1] < 1e-5
# the per-step balance closes to Newton tolerance
assert abs(jfo_mass_balance) < 1e-6
# oil in = oil out over the cycle, to the periodicity tolerance times content / flow
assert abs(jfo_flow_imbalance) < 1e-4
# a cavity forms, so conservation is not trivially true
assert jfo.cavity_volume.max() > 0.0
# Swift-Stieber loses track of the oil: far from conserving
assert abs(reynolds_flow_imbalance) > 0.5
# the squeeze film delays the smallest gap behind the load peak, not past the next minimum
assert step_of_peak_load < step_of_min_gap < len(jfo.time) - 1


if __name__ == "__main__":
    residuals = np.array2string(np.array(jfo.periodicity_residuals), precision=2)
    print(f"periodic after {cycles} cycles; residuals {residuals}")
    print(f"JFO: per-step mass balance {jfo_mass_balance:.1e}, "
          f"int(Q_supply - Q_side) dt / int Q_supply dt = {jfo_flow_imbalance:.1e}")
    print(f"Reynolds condition: int(Q_supply - Q_side) dt / int Q_supply dt = {reynolds_flow_imbalance:.2f}")
    print(f"mean supply flow {6e4 * np.mean(jfo.supply_flow):.4f} l/min, largest cavity "
          f"{1e9 * jfo.cavity_volume.max():.2f} mm^3")
    print(f"load peak at step {step_of_peak_load}, smallest gap {1e6 * jfo.gap_min.min():.2f} um at step "
          f"{step_of_min_gap} of {len(jfo.time) - 1}")
