"""Film fields to ParaView: write VTU with ``ehdfem.io`` and read them back with meshio.

One film solution of the test-rig bearing (eccentricity ratio 0.6 towards the
upper shell, 3000 rpm) is written twice: on the unwrapped plane, with points
(x, z, 0) and x = R phi, and on the bearing surface, with points (R cos phi,
R sin phi, z). A further field (here the film's Couette shear rate) goes into
the same file. Both files (in ``ex10_output/``) open in ParaView as they are. Reading them back with
plain ``meshio.read`` must give back:

- the points, with the periodic seam's nodes written twice, at x = 0 and at
  x = 2 pi R, carrying the same values;
- the triangles of the film mesh;
- every field, on every node, to the last bit: binary VTU stores float64 exactly.
  The check is 1e-12 of each field's scale, which would catch any rounding
  format.

It also checks that the solution arrays were not changed by writing them.
"""

import os
from pathlib import Path

import meshio
import numpy as np

import ehdfem as ef
from ehdfem.io import write_vtu

geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=24e-6,
                          supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
oil = ef.Lubricant.newtonian(viscosity=0.008)
mesh = ef.film_mesh(geom, 48, 12)
omega = 3000 * np.pi / 30  # rad/s
sol = ef.solve_film(mesh, geom, oil, eccentricity=(0.0, 0.6 * 24e-6), speed=omega)
shear_rate = geom.diameter / 2 * omega / sol.gap  # Couette shear rate on the dofs, 1/s
pressure_before = sol.pressure.copy()

# output folder: EHDFEM_EXAMPLES_OUT if set (the test points it at a temporary folder)
out = Path(os.environ.get("EHDFEM_EXAMPLES_OUT", ".")) / "ex10_output"
plane = write_vtu(out / "film_plane.vtu", sol, fields={"shear_rate": shear_rate})
cylinder = write_vtu(out / "film_cylinder.vtu", sol, fields={"shear_rate": shear_rate},
                     geometry="cylinder")
back_plane = meshio.read(plane)
back_cylinder = meshio.read(cylinder)

R = geom.diameter / 2
x_nodes, z_nodes = mesh.mesh.p  # every node, the seam's twice, m
seam = np.isclose(x_nodes, 0.0) | np.isclose(x_nodes, 2 * np.pi * R)
expected = {name: mesh.to_nodes(values) for name, values in (
    ("pressure", sol.pressure), ("fill_fraction", sol.fill_fraction), ("gap", sol.gap),
    ("shear_rate", shear_rate))}
field_errors = {name: float(np.abs(back_plane.point_data[name] - want).max() / np.abs(want).max())
                for name, want in expected.items()}
n_points = back_plane.points.shape[0]

# points: the plane is (x, z, 0); the cylinder has radius R and the same z
assert np.allclose(back_plane.points[:, :2], mesh.mesh.p.T, rtol=0.0, atol=1e-12 * 2 * np.pi * R)
assert np.all(back_plane.points[:, 2] == 0.0)
assert np.allclose(np.hypot(back_cylinder.points[:, 0], back_cylinder.points[:, 1]), R, rtol=1e-12)
assert np.allclose(back_cylinder.points[:, 2], z_nodes, rtol=0.0, atol=1e-12 * geom.width)
# cells: the film's triangles, in order
assert np.array_equal(back_plane.cells_dict["triangle"], mesh.mesh.t.T)
# fields: exact (float64 in binary VTU), in both files
assert max(field_errors.values()) < 1e-12, field_errors
for name in expected:
    assert np.array_equal(back_cylinder.point_data[name], back_plane.point_data[name])
# the seam is written twice, with the same values on both copies
for z0 in np.unique(z_nodes[seam]):
    pair = seam & (z_nodes == z0)
    assert pair.sum() == 2 and np.ptp(back_plane.point_data["pressure"][pair]) == 0.0
# writing did not touch the solution
assert np.array_equal(sol.pressure, pressure_before)


if __name__ == "__main__":
    print(f"wrote {plane} and {cylinder}: {n_points} points, "
          f"{back_plane.cells_dict['triangle'].shape[0]} triangles")
    print("largest relative difference after the round trip: "
          + ", ".join(f"{k} {v:.0e}" for k, v in field_errors.items()))
    print("open them in ParaView (File > Open); colour by 'pressure' or 'fill_fraction'")
