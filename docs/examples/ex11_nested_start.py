"""Mesh-independent Newton iterations: the nested start of the steady film solve.

The test-rig bearing (D = 47.8 mm, B = 17.2 mm, c = 24 um, a 5 mm supply hole at
3 bar) at eccentricity ratio 0.8 and 3000 rpm has a long cavity behind the hole.
From the clipped linear solution (``nested=False``) the active-set Newton moves the
cavitation boundary a few node rows per iteration, so its iteration count grows
with the mesh. The default start (``nested=None``: on from 3000 dofs) solves the
same film on meshes of half the resolution first and interpolates each level's
solution onto the next finer mesh: every level then needs only the last few moves.

Checked (the reference is the cold start's solution on the same mesh):

- both starts give the same discrete solution: pressures equal to 1e-9 of p_max
  (both are converged to the Newton tolerance 1e-10; measured 3e-15);
- the cold start's iterations grow with the mesh (measured 7, 9, 12);
- the nested start's fine-mesh iterations stay at 5 or fewer (measured 4, 4, 5),
  and the coarse levels cost less than 2 fine iterations (measured 1.0 to 1.6).
"""

import time

import numpy as np

import ehdfem as ef

geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=24e-6,
                          supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
oil = ef.Lubricant.newtonian(viscosity=0.008)
position = dict(eccentricity=(0.0, 0.8 * 24e-6), speed=3000 * 2 * np.pi / 60)

rows = []
for n in [(120, 30), (240, 60), (480, 110)]:
    mesh = ef.film_mesh(geom, *n)
    t0 = time.process_time()
    cold = ef.solve_film(mesh, geom, oil, nested=False, **position)
    t1 = time.process_time()
    nested = ef.solve_film(mesh, geom, oil, **position)  # the default start
    t2 = time.process_time()
    rows.append({"mesh": f"{n[0]} x {n[1]}", "dofs": mesh.n_dofs,
                 "cold_its": cold.history.iterations, "nested_its": nested.history.iterations,
                 "coarse_work": nested.extras["coarse_work"],
                 "cold_s": t1 - t0, "nested_s": t2 - t1,
                 "difference": float(np.max(np.abs(cold.pressure - nested.pressure)) / cold.p_max)})

cold_its = [r["cold_its"] for r in rows]
nested_its = [r["nested_its"] for r in rows]
# the same discrete solution from both starts (Newton tolerance 1e-10)
assert max(r["difference"] for r in rows) < 1e-9
# cold: the count grows with the mesh
assert cold_its[-1] > cold_its[0]
# nested: flat to within one iteration, at most 5
assert max(nested_its) <= 5 and max(nested_its) - min(nested_its) <= 1
assert all(0.5 < r["coarse_work"] < 2.0 for r in rows)

if __name__ == "__main__":
    print(f"{'mesh':>10s} {'dofs':>7s} {'cold its':>9s} {'nested its':>11s} {'coarse work':>12s} "
          f"{'cold s':>7s} {'nested s':>9s}")
    for r in rows:
        print(f"{r['mesh']:>10s} {r['dofs']:7d} {r['cold_its']:9d} {r['nested_its']:11d} "
              f"{r['coarse_work']:12.2f} {r['cold_s']:7.2f} {r['nested_s']:9.2f}")
