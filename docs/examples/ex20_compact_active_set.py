"""Compact active-set steps: the general steps' iterates without their bookkeeping.

The test rig's bearing (D = 47.8 mm, B = 17.2 mm, c = 24 um, a 5 mm supply hole at
3 bar) at eccentricity ratio 0.85 and 3000 rpm on a 96 x 24 film, from the cold start
(``nested=False``: the clipped linear solution). With the active set fixed the film's
equations are linear in the kept unknowns (the pressure where the film is full, the void
fraction in the cavity); each compact step solves them outright, by a band LU or, where
the set moved by a few nodes, a low-rank update of the last LU, and reads the next
active set from the signs (docs/linear_solvers.md, "Compact active-set steps"). The
general steps (``NewtonSettings(compact=False)``) solve the same linear models for
increments inside the line search's bookkeeping.

Checked:

- both take the same Newton iterations with the same residual history (to 1e-9 of
  each residual or 1e-14 absolute: the two paths differ in round-off only);
- every compact step is one band factorisation or one low-rank update (measured 4 and
  2, as the general steps here);
- the films are equal to 1e-12 of p_max (measured about 5e-15).

The CPU times of both are printed, not asserted (on the 2-core machine the compact steps
took 0.90 to 0.97 of the general steps' time on films of 1 300 to 2 500 dofs with the mesh
kept; docs/dev/small_films.md).
"""

import time

import numpy as np

import ehdfem as ef
from ehdfem.linalg.settings import NewtonSettings

geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=24e-6,
                          supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
oil = ef.Lubricant.newtonian(viscosity=0.008)
position = dict(eccentricity=(0.3 * 24e-6, 0.8 * 24e-6), speed=3000 * 2 * np.pi / 60, nested=False)
general_steps = ef.SolverSettings(newton=NewtonSettings(compact=False))

mesh = ef.film_mesh(geom, 96, 24)
compact = ef.solve_film(mesh, geom, oil, **position)  # the default: compact steps
general = ef.solve_film(mesh, geom, oil, solver_settings=general_steps, **position)

timings = {}
for name, settings in (("compact", None), ("general", general_steps)):
    t0 = time.process_time()
    for _ in range(10):
        ef.solve_film(mesh, geom, oil, solver_settings=settings, **position)
    timings[name] = (time.process_time() - t0) / 10

hc, hg = compact.history, general.history
difference = float(np.abs(compact.pressure - general.pressure).max() / general.p_max)

assert hc.converged and hc.iterations == hg.iterations
assert np.allclose(hc.residuals, hg.residuals, rtol=1e-9, atol=1e-14)
assert hc.factorizations == hc.band_factorizations and hc.factorizations + hc.lu_updates == hc.iterations
assert difference < 1e-12

if __name__ == "__main__":
    print(f"{'':8s} {'its':>4s} {'LUs':>4s} {'updates':>8s} {'CPU ms':>7s}  residuals")
    for name, h in (("compact", hc), ("general", hg)):
        res = ", ".join(f"{r:.1e}" for r in h.residuals)
        print(f"{name:8s} {h.iterations:4d} {h.factorizations:4d} {h.lu_updates:8d} "
              f"{1e3 * timings[name]:7.2f}  {res}")
    print(f"films equal to {difference:.1e} of p_max; compact / general CPU "
          f"{timings['compact'] / timings['general']:.2f}")
