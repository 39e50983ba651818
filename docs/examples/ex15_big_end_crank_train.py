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
rod eye 0. A coarse film (crankpin 48 mm x 20 mm, clearance 25 um, 0.03 Pa s, no
supply feature, 24 x 6 cells, 20 deg steps) runs the cycle to its periodic state; the
numbers of the film are not converged in mesh or step.

Checked:

- the gas force at the pressure peak, p A = 52.8 kN, enters the big-end load along the
  rod as p A / cos(beta) (the forces are linear in p: the load with the gas minus the
  load without it), to round-off;
- the crank work over the cycle equals the gas work, closed integral of p dV (the inertia
  forces do no net work), to the quadrature error;
- the firing load points along the rod towards the small end (rod frame +x), and the
  largest load is the firing one;
- the load cycle reaches its periodic state, keeps a film (gap > 0) and the crankpin is
  pushed towards the small end at firing.
"""

import os
from pathlib import Path

import numpy as np

import ehdfem as ef
from ehdfem.crank import CrankTrain, big_end_load, crank_forces, cylinder_pressure, kinematics
from ehdfem.ehd.load_cycle import LoadCycle, run_load_cycle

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

# the big-end bearing over the cycle
geom = ef.BearingGeometry(diameter=0.048, width=0.020, radial_clearance=25e-6)
oil = ef.Lubricant.newtonian(viscosity=0.03)  # an SAE 40 oil at about 70 deg C
mesh = ef.film_mesh(geom, 24, 6)
cycle = LoadCycle.big_end(train)
res = run_load_cycle(mesh, geom, oil, cycle, n_steps=36, max_cycles=10, periodic_tol=1e-3)
crank_deg = np.rad2deg(train.angle(res.time))
k_fire = int(np.argmin(np.abs(crank_deg - 370.0)))
e_fire = res.eccentricity[k_fire] / geom.radial_clearance
min_gap_um = 1e6 * res.gap_min.min()
min_gap_deg = crank_deg[int(np.argmin(res.gap_min))]

# pictures: EHDFEM_EXAMPLES_OUT if set (the test points it at a temporary folder)
out = Path(os.environ.get("EHDFEM_EXAMPLES_OUT", ".")) / "ex15_output"
try:
    from ehdfem.plot import plot_orbit, plot_polar_load

    pictures = [plot_polar_load(load_rod, out / "polar_load_rod.png", angle_deg=np.rad2deg(theta),
                                frame="rod frame"),
                plot_orbit(res.eccentricity, geom.radial_clearance, out / "orbit_rod.png",
                           time=res.time, load=res.load, title="crankpin orbit, rod frame")]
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
# periodic, a film everywhere, the crankpin pushed towards the small end at firing
assert res.periodic and min_gap_um > 0.0 and res.eccentricity_ratio.max() < 1.0
assert e_fire[0] > 0.5


if __name__ == "__main__":
    print(f"cylinder pressure: peak {peak_pressure_bar:.1f} bar at {peak_angle_deg:.0f} deg, "
          f"IMEP {imep_bar:.1f} bar; p A at the peak {gas_force_kN:.1f} kN")
    print(f"largest big-end load {largest_load_kN:.1f} kN at {largest_load_deg:.0f} deg, "
          f"{largest_load_direction_deg:.1f} deg from the rod axis; gas part error {gas_error:.1e}")
    print(f"crank work {crank_work:.2f} J = gas work {gas_work:.2f} J (relative {work_error:.1e})")
    print(f"load cycle periodic after {res.cycles} cycles; smallest gap {min_gap_um:.2f} um at "
          f"{min_gap_deg:.0f} deg; largest eccentricity ratio {res.eccentricity_ratio.max():.3f}; "
          f"e/c at 370 deg ({e_fire[0]:.2f}, {e_fire[1]:.2f})")
    for p in pictures:
        print("wrote", p)
