"""Where the film is thinnest and where the surfaces touch: ``film_metrics`` of one film.

Two films of the test-rig bearing (D 47.8 mm, B 17.2 mm, c 24 um, no supply
features, 8 mPa s) at prescribed journal positions, whose answers are known:

- **A tilted journal**, mid-plane eccentricity 0.5 c towards +Y and the axis
  tilted so that the +B/2 edge sits at 0.8 c: the gap is c - eY(z) sin(phi),
  so the smallest gap is on phi = 90 deg on every axial line, 0.5 c on the
  mid-plane, 0.8 c on the edge z = -B/2 and 0.2 c on the edge z = +B/2, which is
  the film's minimum. The mesh has nodes on those lines: exact to rounding.
- **A journal pressed into the shell**, e = c + 0.5 um, with Greenwood-Tripp
  contact: the rough surfaces' mean planes overlap (nominal gap < 0) where
  e sin(phi) > c, an arc of half-angle arccos(c / e) over the whole width. The
  overlap area of the piecewise-linear gap converges to 2 arccos(c / e) R B at
  second order; each end of the arc is misplaced by at most
  dphi^2 / (8 tan(alpha)) (the gap's interpolation error over its slope).
"""

import numpy as np

import ehdfem as ef
from ehdfem.contact import ContactModel
from ehdfem.film.results import film_metrics

C = 24e-6
geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=C)
oil = ef.Lubricant.newtonian(viscosity=0.008)

# the tilted journal at 3000 rpm
mesh = ef.film_mesh(geom, 48, 8)
tilt = 0.3 * C / (geom.width / 2)
tilted = film_metrics(ef.solve_film(mesh, geom, oil, eccentricity=(0.0, 0.5 * C), speed=300.0,
                                    options=ef.FilmOptions(tilt=(0.0, tilt))))
line_gaps = {k: tilted[f"gap_min_{k}"] / C for k in ("mid_plane", "edge_z0", "edge_z1")}
mid, low, high = line_gaps.values()
print(f"tilted journal: smallest gap / c on the mid-plane {mid:.6f}, at z = -B/2 {low:.6f}, "
      f"at z = +B/2 {high:.6f}")
print(f"  the film's smallest gap at phi = {np.degrees(tilted['gap_min_phi']):.1f} deg, "
      f"z = {tilted['gap_min_z'] * 1e3:.2f} mm; p_max at z = {tilted['p_max_z'] * 1e3:.2f} mm")
for key, exact in (("mid_plane", 0.5), ("edge_z0", 0.8), ("edge_z1", 0.2)):
    assert abs(line_gaps[key] - exact) < 1e-9, key  # exact at the nodes, to rounding
assert tilted["gap_min_z"] == geom.width / 2 and abs(tilted["gap_min_phi"] - np.pi / 2) < 1e-12
assert 0 < tilted["p_max_z"] < geom.width / 2  # the pressure peaks towards the closer edge

# the journal pressed into the shell, with asperity contact, at 10 rad/s
contact = ContactModel.from_surfaces(0.13e-6, 0.28e-6, 0.05, 1e-3, 210e9, 0.3, 210e9, 0.3)
e = C + 0.5e-6
alpha = np.arccos(C / e)
exact_area = 2 * alpha * geom.radius * geom.width
errors = []
for n in (96, 192):
    mesh = ef.film_mesh(geom, n, 8)
    m = film_metrics(ef.solve_film(mesh, geom, oil, eccentricity=(0.0, e), speed=10.0,
                                   options=ef.FilmOptions(contact=contact)))
    errors.append(m["contact_area"] / exact_area - 1)
    dphi = 2 * np.pi / n
    bound = dphi**2 / (8 * np.tan(alpha)) / alpha
    print(f"{n} cells around: overlap area {m['contact_area'] * 1e6:.3f} mm^2 "
          f"(exact {exact_area * 1e6:.3f}), error {errors[-1]:+.2e} (bound {bound:.1e}); "
          f"asperity-carrying area {m['asperity_area'] * 1e6:.1f} mm^2")
    assert abs(errors[-1]) < bound
