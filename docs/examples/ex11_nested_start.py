"""Mesh-independent Newton iterations: the nested start and the local active-set rounds.

The test-rig bearing (D = 47.8 mm, B = 17.2 mm, c = 24 um, a 5 mm supply hole at
3 bar) at eccentricity ratio 0.8 and 3000 rpm has a long cavity behind the hole.
From the clipped linear solution (``nested=False``) the active-set Newton moves the
cavitation boundary a few node rows per iteration, so without help its iteration
count grows with the mesh. Two things keep it flat:

- the local active-set rounds (``NewtonSettings.local_max_rounds``, on by default from
  ``NewtonSettings.local_min_dofs`` = 8000 free dofs, here on at every size): after
  each Newton step the nodes whose active set changed, widened by 4 rings, are solved
  again on their own, everything else held, until their active set settles;
- the nested start (``nested=None``: on from 2000 dofs) solves the same film on
  meshes of half the resolution first and interpolates each level's solution onto
  the next finer mesh.

Checked (the reference is the cold start's solution on the same mesh):

- every start gives the same discrete solution: pressures equal to 1e-9 of p_max
  (all are converged to the Newton tolerance 1e-10; measured below 1e-14);
- without the local rounds the cold start's iterations grow with the mesh
  (measured 7, 9, 12);
- with them (the default) the cold start takes at most 6 (measured 6, 5, 5) and the
  nested start at most 4 fine-mesh iterations (measured 4, 2, 3), its coarse levels
  costing less than 2 fine iterations (measured 1.0 to 1.3).
"""

import time

import numpy as np

import ehdfem as ef
from ehdfem.linalg.settings import NewtonSettings

geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=24e-6,
                          supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
oil = ef.Lubricant.newtonian(viscosity=0.008)
position = dict(eccentricity=(0.0, 0.8 * 24e-6), speed=3000 * 2 * np.pi / 60)
no_local_rounds = ef.SolverSettings(newton=NewtonSettings(local_max_rounds=0))
local_rounds = ef.SolverSettings(newton=NewtonSettings(local_min_dofs=0))  # at every size

rows = []
for n in [(120, 30), (240, 60), (480, 110)]:
    mesh = ef.film_mesh(geom, *n)
    t0 = time.process_time()
    plain = ef.solve_film(mesh, geom, oil, nested=False, solver_settings=no_local_rounds, **position)
    t1 = time.process_time()
    cold = ef.solve_film(mesh, geom, oil, nested=False, solver_settings=local_rounds, **position)
    t2 = time.process_time()
    nested = ef.solve_film(mesh, geom, oil, **position)  # the default start
    t3 = time.process_time()
    ref = plain.pressure
    rows.append({"mesh": f"{n[0]} x {n[1]}", "dofs": mesh.n_dofs,
                 "plain_its": plain.history.iterations, "cold_its": cold.history.iterations,
                 "nested_its": nested.history.iterations, "coarse_work": nested.extras["coarse_work"],
                 "plain_s": t1 - t0, "cold_s": t2 - t1, "nested_s": t3 - t2,
                 "difference": max(float(np.max(np.abs(sol.pressure - ref)) / plain.p_max)
                                   for sol in (cold, nested))})

plain_its = [r["plain_its"] for r in rows]
# the same discrete solution from every start (Newton tolerance 1e-10)
assert max(r["difference"] for r in rows) < 1e-9
# without the local rounds the cold start's count grows with the mesh
assert plain_its[-1] > plain_its[0] + 2
# with them: at most 6 from the cold start and 4 from the nested one, at every size
assert max(r["cold_its"] for r in rows) <= 6
assert max(r["nested_its"] for r in rows) <= 4
assert all(0.5 < r["coarse_work"] < 2.0 for r in rows)

if __name__ == "__main__":
    print(f"{'mesh':>10s} {'dofs':>7s} {'cold, no rounds':>16s} {'cold':>5s} {'nested':>7s} "
          f"{'coarse work':>12s}   CPU s: {'no rounds':>9s} {'cold':>6s} {'nested':>7s}")
    for r in rows:
        print(f"{r['mesh']:>10s} {r['dofs']:7d} {r['plain_its']:16d} {r['cold_its']:5d} "
              f"{r['nested_its']:7d} {r['coarse_work']:12.2f}          {r['plain_s']:9.2f} "
              f"{r['cold_s']:6.2f} {r['nested_s']:7.2f}")
