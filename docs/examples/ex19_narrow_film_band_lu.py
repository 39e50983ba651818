"""A design chart on a narrow film: the band LU, and the same answer as SuperLU.

The L/D = 1 bearing of ex01 (D = L = 0.1 m, c = 0.1 mm, 10 mPa s, 100 rad/s, a
supply line of zero gauge pressure at the largest gap) on a 120 x 20 film, at six
eccentricity ratios from 0.2 to 0.85: the Sommerfeld number and the attitude angle of
each, with a new mesh per point as a chart script builds it.

The supply line runs across the whole width, so it cuts the periodic strip of
unknowns: numbered ring by ring from behind it, every Newton matrix is a band of
kl + ku = 39 (19 free nodes per ring), and the direct solver factorises it by
LAPACK's band LU (``DirectSettings.band_max_width`` = 128; docs/linear_solvers.md).

Checked:

- every factorisation of the fine film, at every point, is a band LU
  (``history.band_factorizations``; one per compact active-set step after the nested
  start's coarse level);
- SuperLU (``band_max_width=0``) gives the same films: pressures within 1e-12 of
  p_max (both Newton solves converge to 1e-10 through the same active sets; measured
  below 1e-14);
- at eps = 0.6 the Sommerfeld number and the attitude angle are within 1 % and
  0.2 deg of Raimondi and Boyd's 0.121 and 50.58 deg (the 120 x 20 grid's error: the
  load -0.46 %, performance.md "ehdfem beside ROSS").

The CPU times of both are printed, not asserted (on the 2-core machine the band LU
took 0.87 to 0.93 of SuperLU's time for these six solves, three runs: at this size
the meshes' set-up is most of a solve).
"""

import time

import numpy as np

import ehdfem as ef
from ehdfem.linalg.settings import DirectSettings

R, C, L, MU, OMEGA = 0.05, 1e-4, 0.1, 0.01, 100.0
geom = ef.BearingGeometry(diameter=2 * R, width=L, radial_clearance=C,
                          supply=[ef.SupplyGroove(angle=np.pi, arc_width=1e-3, pressure=0.0)])
oil = ef.Lubricant.newtonian(viscosity=MU)
superlu = ef.SolverSettings(direct=DirectSettings(band_max_width=0))
eps_values = [0.2, 0.4, 0.6, 0.7, 0.8, 0.85]


def chart(settings):
    """(Sommerfeld numbers, attitude angles in deg, solutions, CPU s) over eps_values."""
    out, t0 = [], time.process_time()
    for eps in eps_values:
        mesh = ef.film_mesh(geom, 120, 20)  # a new mesh per point, as a chart script does
        out.append(ef.solve_film(mesh, geom, oil, eccentricity=(eps * C, 0.0), speed=OMEGA,
                                 solver_settings=settings))
    cpu = time.process_time() - t0
    load = np.array([np.hypot(*s.force) for s in out])
    sommerfeld = (R / C) ** 2 * MU * (OMEGA / (2 * np.pi)) * (L * 2 * R) / load
    # the attitude angle: between the eccentricity (+X) and the load -F
    attitude = np.degrees(np.arccos([-s.force[0] / w for s, w in zip(out, load, strict=True)]))
    return sommerfeld, attitude, out, cpu


sommerfeld, attitude, band, band_cpu = chart(None)
_, _, ref, superlu_cpu = chart(superlu)

band_lus = [s.history.band_factorizations for s in band]
all_lus = [s.history.factorizations for s in band]
difference = max(float(np.abs(a.pressure - b.pressure).max() / b.p_max)
                 for a, b in zip(band, ref, strict=True))
k = eps_values.index(0.6)

assert band_lus == all_lus and min(all_lus) >= 1  # every factorisation a band LU
assert all(s.history.band_factorizations == 0 for s in ref)  # SuperLU alone
assert difference < 1e-12
assert abs(sommerfeld[k] / 0.121 - 1) < 0.01 and abs(attitude[k] - 50.58) < 0.2

if __name__ == "__main__":
    print(f"{'eps':>5s} {'S':>8s} {'attitude (deg)':>15s} {'LUs':>4s} {'band LUs':>9s}")
    for e, S, a, s in zip(eps_values, sommerfeld, attitude, band, strict=True):
        print(f"{e:5.2f} {S:8.4f} {a:15.2f} {s.history.factorizations:4d} {s.history.band_factorizations:9d}")
    print(f"films equal to SuperLU's to {difference:.1e} of p_max; CPU {band_cpu:.3f} s with the band LU, "
          f"{superlu_cpu:.3f} s with SuperLU alone ({band_cpu / superlu_cpu:.2f})")
