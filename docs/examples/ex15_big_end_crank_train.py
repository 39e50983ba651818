"""A four-stroke big-end bearing: the crank train's load in the rod frame, and its load cycle.

A passenger-car petrol engine at 4000 rpm: bore 82 mm, crank radius 45 mm (stroke
90 mm), rod 145 mm centre to centre, piston with pin 0.45 kg, rod 0.55 kg with its
centre of gravity 40 mm from the big end and 0.8 of the two-mass inertia
m a (l - a). These are typical numbers of that class of engine, not one engine's
data. The cylinder pressure (above the crankcase) is a polytropic compression and
expansion (compression ratio 10.5, exponent 1.35) from 1.8 bar boost, raised by a
Wiebe combustion from 340 deg: it peaks at 100 bar at 369 deg (IMEP 13 bar, the
full load of a turbocharged petrol engine); gas exchange at the boost pressure. The
cycle starts at the gas-exchange TDC (0 deg); the firing TDC is at 360 deg.

``ehdfem.crank`` gives the force the crankpin exerts on the rod's big end in the rod
frame over the 720 deg cycle (the polar load diagram), and ``LoadCycle.big_end`` turns
it into a load cycle with the speeds relative to the rod: crankpin omega - beta',
rod eye 0. The crankpin (48 mm x 20 mm, clearance 25 um) is fed through a 6 mm
drilling at 3 bar that turns with it (``SupplyHole(rotates_with="journal")``): over
the 720 deg cycle the crankpin turns exactly twice against the rod, so the hole
returns to where it started and the cycle can be periodic. The film mesh is 36 x 8
(a cell's diagonal, 4.9 mm, below the hole's diameter, as a rotating hole needs),
20 deg steps; the numbers of the film are not converged in mesh or step.

The oil is SAE 40-like, a Vogel law through 0.120 Pa s at 40 degC, 12.5 mPa s at
100 degC and 4.5 mPa s at 150 degC (about 140 and 14.5 mm^2/s at 40 and 100 degC
for 860 kg/m^3, and an HTHS viscosity of 4.5 mPa s at 150 degC: typical values of
that grade, not one oil's data). It is supplied at 90 degC. The film runs at one
effective temperature per cycle, from the heat balance of ``ehdfem.thermal``: the
cycle-mean friction power goes into the cycle-mean side flow (no conduction, the
standards' conservative assumption), T_eff = (T_in + T_out) / 2. Each evaluation of
the balance runs the load cycles to periodicity at its temperature, warm-started
from the previous evaluation's cycle, to 0.25 K.

Checked:

- the gas force at the pressure peak, p A = 52.8 kN, enters the big-end load along the
  rod as p A / cos(beta) (the forces are linear in p: the load with the gas minus the
  load without it), to round-off;
- the crank work over the cycle equals the gas work, closed integral of p dV (the inertia
  forces do no net work), to the quadrature error;
- the firing load points along the rod towards the small end (rod frame +x), and the
  largest load is the firing one;
- the crankpin turns two revolutions against the rod per cycle (the quadrature of the
  cycle's speeds, 4 pi to 1e-9);
- the load cycle reaches its periodic state, keeps a film (gap > 0) and the crankpin is
  pushed towards the small end at firing;
- the drilling conserves oil: the cycle's mass balance closes to 1e-8 and the mean
  supply flow equals the mean side flow; the film stays more than half full;
- the heat balance closes: the friction power equals rho c_p Q (T_out - T_in) to 1 %,
  and T_in < T_eff < T_out.
"""

import os
from pathlib import Path

import numpy as np

import ehdfem as ef
from ehdfem.crank import CrankTrain, big_end_load, crank_forces, cylinder_pressure, kinematics
from ehdfem.ehd.load_cycle import LoadCycle, run_load_cycle
from ehdfem.ehd.options import journal_rotation
from ehdfem.lubricant import vogel_from_points
from ehdfem.thermal import HeatBalance, solve_heat_balance

r, l, bore, rpm = 0.045, 0.145, 0.082, 4000.0
omega = rpm * np.pi / 30.0
m_rod, a_cg = 0.55, 0.040

# the cylinder pressure table, 1 deg steps over the four-stroke cycle
ang = np.arange(0.0, 720.0, 1.0)
area = np.pi * bore**2 / 4
swept = area * 2 * r
V_c = swept / (10.5 - 1.0)  # clearance volume from the compression ratio


def volume(theta_deg):
    """Cylinder volume, m^3 (the stroke from TDC times the piston area, plus V_c)."""
    th = np.deg2rad(theta_deg)
    return V_c + area * (r + l - r * np.cos(th) - np.sqrt(l**2 - (r * np.sin(th)) ** 2))


closed = (ang >= 180.0) & (ang <= 540.0)  # compression and expansion strokes
p_boost = 1.8e5  # intake manifold, absolute: a turbocharged engine at full load
motored = np.where(closed, p_boost * (volume(180.0) / volume(ang)) ** 1.35, p_boost)
# combustion: a Wiebe burned fraction from 340 deg over 40 deg raises the polytrope 2.871-fold
burned = 1.0 - np.exp(-5.0 * (np.clip(ang - 340.0, 0.0, None) / 40.0) ** 3)
p_abs = np.where(closed, motored * (1.0 + 1.871 * burned), motored)
pressure = p_abs - 1e5  # above the crankcase (1 bar): peak 100 bar at 369 deg

train = CrankTrain(crank_radius=r, rod_length=l, bore=bore, speed=omega,
                   reciprocating_mass=0.45, rod_mass=m_rod, rod_cg=a_cg,
                   rod_inertia=0.8 * m_rod * a_cg * (l - a_cg),
                   pressure_angles_deg=ang, pressure=pressure)
k_peak = int(np.argmax(pressure))
peak_pressure_bar, peak_angle_deg = 1e-5 * pressure[k_peak], ang[k_peak]

# the polar load diagram in the rod frame
theta = np.deg2rad(np.arange(0.0, 721.0, 2.0))
load_rod = big_end_load(train, theta, frame="rod")
magnitude = np.linalg.norm(load_rod, axis=1)
k_max = int(np.argmax(magnitude))
largest_load_kN, largest_load_deg = 1e-3 * magnitude[k_max], np.rad2deg(theta[k_max])
largest_load_direction_deg = float(np.rad2deg(np.arctan2(load_rod[k_max, 1], load_rod[k_max, 0])))

# the gas force at the pressure peak enters along the rod as p A / cos(beta)
th_p = np.deg2rad(peak_angle_deg)
no_gas = CrankTrain(crank_radius=r, rod_length=l, bore=bore, speed=omega,
                    reciprocating_mass=0.45, rod_mass=m_rod, rod_cg=a_cg,
                    rod_inertia=0.8 * m_rod * a_cg * (l - a_cg),
                    pressure_angles_deg=ang, pressure=np.zeros_like(ang))
gas_part = big_end_load(train, th_p)[0] - big_end_load(no_gas, th_p)[0]
gas_force_kN = 1e-3 * float(cylinder_pressure(train, th_p)) * area
gas_error = abs(gas_part[0] * np.cos(float(kinematics(train, th_p).beta)) - 1e3 * gas_force_kN) / (
    1e3 * gas_force_kN)

# work over the cycle: the crank's against the gas's (trapezoid rules on one fine grid)
th_w = np.linspace(0.0, 4 * np.pi, 72001)
f = crank_forces(train, th_w)
crank_work = np.trapezoid(f.torque, th_w)
gas_work = np.trapezoid(cylinder_pressure(train, th_w), area * (r + l - f.kinematics.x))
imep_bar = 1e-5 * gas_work / swept
work_error = abs(crank_work - gas_work) / gas_work

# the big-end bearing over the cycle, fed through a drilling in the crankpin
drilling = ef.SupplyHole(angle=0.0, diameter=6e-3, pressure=3e5, rotates_with="journal")
geom = ef.BearingGeometry(diameter=0.048, width=0.020, radial_clearance=25e-6,
                          supply=[drilling])
rho_oil = 860.0  # kg/m^3, an SAE 40 oil near 100 degC
vogel_abc = vogel_from_points([40.0, 100.0, 150.0], [0.120, 0.0125, 0.0045])  # SAE 40-like
oil = ef.Lubricant.vogel(*vogel_abc, 100.0, density=rho_oil)  # each cycle passes its own T
mesh = ef.film_mesh(geom, 36, 8)
cycle = LoadCycle.big_end(train)
turns = journal_rotation(cycle.speed, cycle.shell_speed, cycle.period) / (2 * np.pi)

# the film temperature: one effective temperature per cycle from the heat balance
T_in = 90.0  # degC, the oil gallery
balance = HeatBalance(supply_temperature=T_in, density=rho_oil, specific_heat=2100.0,
                      conduction_share=0.0, tolerance=0.25)
runs = []


def cycle_mean(values, t):
    """Time average over the cycle (trapezoidal rule)."""
    return float(np.trapezoid(values, t) / (t[-1] - t[0]))


def evaluate(temperature):
    """Cycle means (friction power, side flow, supply flow) of the periodic cycle at T."""
    run = run_load_cycle(mesh, geom, oil, cycle, n_steps=36, max_cycles=10, periodic_tol=1e-3,
                         initial=runs[-1] if runs else None,
                         options=ef.FilmOptions(temperature=temperature))
    runs.append(run)
    return (cycle_mean(run.friction_power, run.time), cycle_mean(run.side_flow, run.time),
            cycle_mean(run.supply_flow, run.time))


heat = solve_heat_balance(balance, evaluate, initial_temperature=T_in + 20.0)
res = runs[-1]  # the cycle solved at heat.effective_temperature
cycles_per_evaluation = [r.cycles for r in runs]
T_eff, T_out = heat.effective_temperature, heat.outlet_temperature
friction_power = cycle_mean(res.friction_power, res.time)
side_flow = cycle_mean(res.side_flow, res.time)
supply_flow = cycle_mean(res.supply_flow, res.time)
heat_to_oil = rho_oil * 2100.0 * side_flow * (T_out - T_in)
energy_error = abs(friction_power - heat_to_oil - heat.heat_conducted) / friction_power
flow_error = abs(supply_flow - side_flow) / side_flow
viscosity_eff = float(oil.viscosity(temperature=T_eff))

crank_deg = np.rad2deg(train.angle(res.time))
k_fire = int(np.argmin(np.abs(crank_deg - 370.0)))
e_fire = res.eccentricity[k_fire] / geom.radial_clearance
min_gap_um = 1e6 * res.gap_min.min()
min_gap_deg = crank_deg[int(np.argmin(res.gap_min))]
clearance_volume = np.pi * geom.diameter * geom.width * geom.radial_clearance
film_full_min = float(res.film_content.min() / clearance_volume)

# pictures: EHDFEM_EXAMPLES_OUT if set (the test points it at a temporary folder)
out = Path(os.environ.get("EHDFEM_EXAMPLES_OUT", ".")) / "ex15_output"
try:
    from ehdfem.plot import plot_cycle_extremes, plot_orbit, plot_polar_load

    pictures = [plot_polar_load(load_rod, out / "polar_load_rod.png", angle_deg=np.rad2deg(theta),
                                frame="rod frame"),
                plot_orbit(res.eccentricity, geom.radial_clearance, out / "orbit_rod.png",
                           time=res.time, load=res.load, title="crankpin orbit, rod frame"),
                plot_cycle_extremes(res.summary()["history"], out / "extremes_rod.png",
                                    marks=(res.time[k_fire],),
                                    title=f"big end at T_eff = {T_eff:.0f} degC; "
                                          "crank angle = 2 x cycle angle")]
except ImportError:  # matplotlib is optional
    pictures = []

# the peak pressure as specified (about 100 bar at about 370 deg)
assert abs(peak_pressure_bar - 100.0) < 1.0 and abs(peak_angle_deg - 370.0) <= 3.0
# p A at the peak along the rod: linear in p, round-off (measured ~1e-15)
assert gas_error < 1e-12
# crank work = gas work: O(h^2) trapezoid error at 0.01 deg (measured ~1e-9)
assert work_error < 1e-6
# the largest load is the firing load, along the rod towards the small end
assert 360.0 < largest_load_deg < 380.0 and abs(largest_load_direction_deg) < 5.0
# two crankpin turns against the rod per cycle: quad to 1e-12 rad (measured 0)
assert abs(turns - 2.0) < 1e-9
# periodic, a film everywhere, the crankpin pushed towards the small end at firing
assert res.periodic and min_gap_um > 0.0 and res.eccentricity_ratio.max() < 1.0
assert e_fire[0] > 0.5
# the drilling conserves oil: Newton tolerance 1e-9 on nodal residuals (measured 1.5e-12);
# mean inflow = mean outflow over a periodic cycle, to the periodicity 1e-3 of the content
assert abs(res.mass_balance) < 1e-8 and flow_error < 1e-3
assert film_full_min > 0.5  # fed: the film keeps oil (measured 0.6)
# the balance to |g(T) - T| <= 0.25 K: the energy error is that over g(T) - T_in (~30 K),
# below 0.8 % (measured 7e-4); the means from the cycle's own arrays, as the balance's
assert energy_error < 1e-2 and T_in < T_eff < T_out


if __name__ == "__main__":
    print(f"cylinder pressure: peak {peak_pressure_bar:.1f} bar at {peak_angle_deg:.0f} deg, "
          f"IMEP {imep_bar:.1f} bar; p A at the peak {gas_force_kN:.1f} kN")
    print(f"largest big-end load {largest_load_kN:.1f} kN at {largest_load_deg:.0f} deg, "
          f"{largest_load_direction_deg:.1f} deg from the rod axis; gas part error {gas_error:.1e}")
    print(f"crank work {crank_work:.2f} J = gas work {gas_work:.2f} J (relative {work_error:.1e})")
    print(f"crankpin turns {turns:.12f} times against the rod per cycle")
    print(f"heat balance: T_eff {T_eff:.2f} degC (eta {1e3 * viscosity_eff:.2f} mPa s), "
          f"T_out {T_out:.2f} degC, {heat.iterations} evaluations, cycles each "
          f"{cycles_per_evaluation}; P_f {friction_power:.1f} W, Q {6e4 * side_flow:.4f} l/min, "
          f"energy error {energy_error:.1e}")
    print(f"drilling: mass balance {res.mass_balance:.1e}, supply - side flow {flow_error:.1e}, "
          f"film at least {film_full_min:.0%} full")
    print(f"load cycle periodic after {res.cycles} cycles; smallest gap {min_gap_um:.2f} um at "
          f"{min_gap_deg:.0f} deg; largest eccentricity ratio {res.eccentricity_ratio.max():.3f}; "
          f"e/c at 370 deg ({e_fire[0]:.2f}, {e_fire[1]:.2f})")
    for p in pictures:
        print("wrote", p)
