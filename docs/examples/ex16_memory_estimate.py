"""What a film solve will need before it starts: the memory estimate.

``ef.estimate_memory`` (or ``FilmMesh.memory_estimate``) adds up what a solve holds at its
peak: the mesh with its cached operators, the solve's fields and matrices, the sparse
LU's fill (``memory.lu_nonzeros``: n (4.2 log2 n - 16.5) nonzeros under the
nested-dissection order, the n log n of a 2-D grid's separators) or the
AMG hierarchy, the housing compliance and the shaft. Every solve checks it against the
available memory before its set-up and refuses one that would not fit
(``ef.InsufficientMemoryError``); ``MemorySettings(check=False)`` switches that off.

Checked here on the test-rig film (240 x 60, 1.5e4 nodes):

- the LU's nonzeros of the last Newton matrix against the fill model: 0.9 to 1.1 of it
  (the model's fit to 3.5e3 ... 4.6e5 dofs gives 0.97 to 1.01);
- the 1.99e6-node film of issue 24 (10.6 GB after 3.5 minutes, stopped before its peak)
  is estimated above that: 14.2 GB with SuperLU, 9.6 GB with AMG.
"""

import numpy as np

import ehdfem as ef
from ehdfem.linalg import memory, solvers

geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=24e-6,
                          supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
oil = ef.Lubricant.newtonian(viscosity=0.008)
mesh = ef.film_mesh(geom, 240, 60)
estimate = mesh.memory_estimate("direct")
print(f"{mesh.n_dofs} nodes: {estimate.total / 1e6:.0f} MB ({estimate.describe()})")

# the LU's fill, seen by wrapping the factorisation
fills = []
factorize = solvers.factorize


def counting(A, **kw):
    lu = factorize(A, **kw)
    if kw.get("order") is not None:  # a Newton matrix in the mesh's nested-dissection order
        fills.append((A.shape[0], lu.nnz))
    return lu


solvers.factorize = counting
try:
    sol = ef.solve_film(mesh, geom, oil, eccentricity=(0.0, 0.8 * 24e-6), speed=3000 * 2 * np.pi / 60,
                        nested=False)
finally:
    solvers.factorize = factorize
n_free, nnz = fills[-1]
fill_ratio = nnz / memory.lu_nonzeros(n_free)
print(f"LU of {n_free} free dofs: {nnz} nonzeros, {fill_ratio:.2f} of the model")

issue = {s: ef.estimate_memory(1_990_000, linear_solver=s) for s in ("direct", "amg")}
for s, e in issue.items():
    print(f"1.99e6 nodes, {s}: {e.total / 1e9:.1f} GB ({e.describe()})")

# the check switched off for one solve (a case file: [mesh] memory_check = false)
unchecked = ef.SolverSettings(memory=ef.MemorySettings(check=False))
small = ef.solve_film(ef.film_mesh(geom, 60, 16), geom, oil, eccentricity=(0.0, 0.8 * 24e-6),
                      speed=3000 * 2 * np.pi / 60, solver_settings=unchecked)
