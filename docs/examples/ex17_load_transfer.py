"""How the film's load reaches the housing: point forces or a traction.

``load_housing(..., load_transfer=)`` chooses how the film's nodal forces f = p A reach
the bore of a 3-D housing. ``"nodal"`` (the default) applies each one as a point force
at its film node; ``"distributed"`` applies the film pressure as the traction it is,
integrated against the bore's shape functions. Both keep the total force and give the
same global compliance; they differ in the local one, which is what the bore edge's
contact sees.

Checked here on the test-rig connecting rod, on a coarse 24 x 6 film (edge cells
1.15 mm across) and two rod meshes, `rod_coarse` (two 8.6 mm layers) and
`rod_graded_3` (edge layers 4.87 mm):

- the total force is kept by both transfers (to round-off);
- a smooth half-cosine pressure deflects the mid-plane as on the main job's 96 x 24 film
  (where both transfers agree to 0.2 %): within 0.7 % with the distributed transfer,
  2-4 % too much with the nodal one, whose few point forces dimple the bore;
- halving the edge layer softens the edge: under the nodal transfer the edge node's
  compliance grows by 37 %, under the distributed one by 8 % (a point force on a
  continuum has no mesh limit, a traction has).
"""

import dataclasses
from pathlib import Path

import numpy as np

import ehdfem as ef
from ehdfem.structure.housing import STEEL, ElasticMaterial, Support, load_housing

MESHES = Path(__file__).resolve().parents[2] / "meshes"
materials = {"rod": STEEL, "back": STEEL,
             "lining": ElasticMaterial(E=70e9, nu=0.33, density=2800)}
geom = ef.BearingGeometry(diameter=47.8e-3, width=17.2e-3, radial_clearance=24e-6)
film = ef.film_mesh(geom, 24, 6, axial_grading=0.6)
A = film.lumped_mass()
dphi = np.mod(film.phi - np.pi / 2 + np.pi, 2 * np.pi) - np.pi  # from the loaded angle
on = np.isclose(dphi, 0.0, atol=1e-9)
edge = np.flatnonzero(on)[np.argmin(film.z[on])]  # the film node at phi = 90 deg, z = -B/2
mid = np.flatnonzero(on)[np.argmin(np.abs(film.z[on]))]
smooth = 10e6 * np.maximum(np.cos(dphi), 0.0) * A  # nodal forces of 10 MPa max(cos, 0), N
unit = np.zeros(film.n_dofs)
unit[edge] = 1.0
fine = ef.film_mesh(geom, 96, 24, axial_grading=0.6)  # the main job's film, for reference
fine_dphi = np.mod(fine.phi - np.pi / 2 + np.pi, 2 * np.pi) - np.pi
fine_on = np.isclose(fine_dphi, 0.0, atol=1e-9)
fine_mid = np.flatnonzero(fine_on)[np.argmin(np.abs(fine.z[fine_on]))]
fine_smooth = 10e6 * np.maximum(np.cos(fine_dphi), 0.0) * fine.lumped_mass()

force_error, mid_um, fine_mid_um, edge_nm_per_N = {}, {}, {}, {}
for name in ("rod_coarse", "rod_graded_3"):
    rod = load_housing(MESHES / f"{name}.msh", materials, supports=(Support("shank_end"),))
    solver, Nr = rod.factorize(), rod.radial_operator()  # one factorisation, a few solves
    for transfer in ("nodal", "distributed"):
        P = dataclasses.replace(rod, load_transfer=transfer).transfer(film)
        g = P.T @ np.column_stack([smooth, unit])  # radial bore nodal forces, N
        force_error[name, transfer] = abs(g[:, 0].sum() / smooth.sum() - 1.0)
        u = P @ (Nr @ solver.solve(Nr.T @ g))  # radial displacement at the film dofs, m
        mid_um[name, transfer] = u[mid, 0] * 1e6
        edge_nm_per_N[name, transfer] = u[edge, 1] * 1e9
        Pf = dataclasses.replace(rod, load_transfer=transfer).transfer(fine)
        fine_mid_um[name, transfer] = (Pf @ (Nr @ solver.solve(Nr.T @ (Pf.T @ fine_smooth))))[
            fine_mid] * 1e6
        print(f"{name:13s} {transfer:12s} mid-plane {mid_um[name, transfer]:.3f} um, "
              f"edge node {edge_nm_per_N[name, transfer]:.3f} nm/N")

growth = {t: edge_nm_per_N["rod_graded_3", t] / edge_nm_per_N["rod_coarse", t]
          for t in ("nodal", "distributed")}
print(f"edge layer 8.6 -> 4.9 mm: the edge compliance x {growth['nodal']:.2f} (nodal), "
      f"x {growth['distributed']:.2f} (distributed)")

# the rows of both transfers sum to 1: the total force is kept to round-off
assert max(force_error.values()) < 1e-12
# the global compliance. On the 96 x 24 film (cells 1.56 mm around, 0.3-1 mm across,
# finer than the rods' bore elements) both transfers give the same mid-plane deflection to
# 0.5 % (measured 0.18 % and 0.07 %: second-order approximations of the same load). On the
# 24 x 6 film (cells 6.3 mm around, 1.2-4 mm across) the distributed transfer stays within
# 1 % of that (measured +0.7 % on both rods), the nodal one is too soft by more than 1 %
# (+3.5 %, +1.8 %)
for name in ("rod_coarse", "rod_graded_3"):
    ref = fine_mid_um[name, "distributed"]
    assert abs(fine_mid_um[name, "nodal"] / ref - 1) < 0.005
    assert abs(mid_um[name, "distributed"] / ref - 1) < 0.01
    assert mid_um[name, "nodal"] / ref - 1 > 0.01
# the local compliance: nodal grows with the housing's refinement (measured x 1.37), the
# distributed one settles (x 1.08; x 1.05 and x 1.02 at the next two halvings, docs/structures.md)
assert growth["nodal"] > 1.3 and growth["distributed"] < 1.12
