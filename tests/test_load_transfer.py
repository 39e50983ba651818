"""The film-to-bore load transfer: nodal (interpolation) against distributed (a traction).

``Housing.transfer`` with ``load_transfer = "distributed"`` is Q = D^{-1} M^T,
M[i, j] = int N_i phi_j dA (docs/structures.md, "The load transfer"). Checked here: its
rows sum to 1; Q^T of the film's nodal forces are the bore's consistent nodal forces of
the pressure (against an independent quadrature over the bore triangles); C = Q S_b Q^T
is symmetric and positive semi-definite and the same on both build routes; on a film
much finer than the housing nodal and distributed agree; the compliance of the bore
edge converges under housing refinement with the distributed transfer and grows with the
nodal one. "Measured" numbers are those of the shipped meshes.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import tomllib
from skfem.quadrature import get_quadrature
from skfem.refdom import RefTri

import ehdfem as ef
from ehdfem.cases import CaseError, parse_case
from ehdfem.cases.runners import _case_sections
from ehdfem.structure.compliance import compliance_key, compliance_matrix
from ehdfem.structure.housing import STEEL, ElasticMaterial, Support, load_housing

ROOT = Path(__file__).resolve().parents[1]
MESHES = ROOT / "meshes"
R_I, WIDTH = 23.9e-3, 17.2e-3
GEOM = ef.BearingGeometry(diameter=2 * R_I, width=WIDTH, radial_clearance=24e-6)
SLIDING_ENDS = (Support("end_neg", "z"), Support("end_pos", "z"))
ROD_MATERIALS = {"rod": STEEL, "back": STEEL,
                 "lining": ElasticMaterial(E=70e9, nu=0.33, density=2800)}


@pytest.fixture(autouse=True)
def _skip_slow_unless_selected(request):
    # CI runs plain `pytest`; slow tests run only when selected with -m slow
    selected = "slow" in request.config.getoption("markexpr")
    if request.node.get_closest_marker("slow") and not selected:
        pytest.skip("slow: run with -m slow")


@pytest.fixture(scope="module")
def ring():
    """The P2 ring (bore elements 6 mm around, two 8.6 mm layers), distributed transfer."""
    return load_housing(MESHES / "ring_coarse.msh", ElasticMaterial(210e9, 0.3),
                        supports=SLIDING_ENDS, load_transfer="distributed")


@pytest.fixture(scope="module")
def ring_bore_flexibility(ring):
    """S_b (n_bore x n_bore): radial bore displacement for radial bore nodal forces, m/N."""
    Nr = ring.radial_operator()
    Sb = Nr @ ring.factorize().solve(Nr.T.toarray())
    return 0.5 * (Sb + Sb.T)


def _exact_bore_forces(h, pressure):
    """int N_i p dA over the bore triangles in the (R phi, z) parametrisation, N: a degree-6
    rule on every bore triangle (exact for P2 times a linear pressure), independent of the
    film and of ``Housing.transfer``."""
    R, nb = h.bore_radius, h.bore_nodes
    phi = np.mod(np.arctan2(h.doflocs[1, nb], h.doflocs[0, nb]), 2 * np.pi)
    v = h.bore_facets[:3]
    ph = phi[v]
    ph = ph[0] + np.mod(ph - ph[0] + np.pi, 2 * np.pi) - np.pi  # unwrapped across the seam
    S, Z = R * ph, h.doflocs[2, nb][v]
    X, W = get_quadrature(RefTri, 6)
    l1, l2 = X
    l0 = 1.0 - l1 - l2
    N = np.array([l0 * (2 * l0 - 1), l1 * (2 * l1 - 1), l2 * (2 * l2 - 1),
                  4 * l0 * l1, 4 * l1 * l2, 4 * l2 * l0])
    sq = S[0][:, None] * l0 + S[1][:, None] * l1 + S[2][:, None] * l2
    zq = Z[0][:, None] * l0 + Z[1][:, None] * l1 + Z[2][:, None] * l2
    det = np.abs((S[1] - S[0]) * (Z[2] - Z[0]) - (S[2] - S[0]) * (Z[1] - Z[0]))
    vals = np.einsum("iq,tq,q,t->it", N, pressure(sq, zq), W, det)
    return np.bincount(h.bore_facets.ravel(), weights=vals.ravel(), minlength=nb.size)


def test_rows_sum_to_one_and_the_seam_wraps(ring):
    fm = ef.film_mesh(GEOM, 48, 8)
    Q = ring.transfer(fm)
    assert Q.shape == (fm.n_dofs, ring.bore_nodes.size)
    # the bore's shape functions sum to 1 at every quadrature point: exact to round-off
    np.testing.assert_allclose(np.asarray(Q.sum(axis=1)).ravel(), 1.0, rtol=0, atol=1e-13)
    # a film dof on the seam (phi = 0) draws on bore nodes on both sides of it
    seam = np.flatnonzero(np.isclose(fm.phi, 0.0, atol=1e-12))
    phi_b = ring.bore_phi
    for k in seam:
        cols = Q[k].indices
        assert np.any(phi_b[cols] > np.pi) and np.any(phi_b[cols] < np.pi), k


def test_bore_forces_of_uniform_and_linear_pressures(ring):
    """Q^T (p A) against the consistent bore forces int N_i p dA."""
    pressures = {"uniform": lambda s, z: 1e6 + 0.0 * s,
                 "linear": lambda s, z: 1e6 * (1.0 + 2.0 * z / WIDTH)}
    errors = {}
    for n in ((96, 16), (192, 32)):
        fm = ef.film_mesh(GEOM, *n)
        Q, A = ring.transfer(fm), fm.lumped_mass()
        for name, p in pressures.items():
            g, exact = Q.T @ (A * p(fm.x, fm.z)), _exact_bore_forces(ring, p)
            # the total force is kept to round-off (rows of Q sum to 1; the film covers the
            # bore exactly)
            assert abs(g.sum() / exact.sum() - 1) < 1e-12
            errors[n, name] = np.abs(g - exact).max() / np.abs(exact).max()
    # every film triangle inside one bore triangle integrates N_i phi_j (degree 3) exactly
    # (the film's intorder 4); a film triangle a bore edge crosses sees N_i's kink, an
    # error of second order in the film's element size: measured 0.70 % and 0.69 % on
    # 96 x 16, 0.17 % on 192 x 32 (ratio 4.1); the nodal transfer's forces are off by 5.4 %
    # on 96 x 16 (point values, not integrals)
    for name in pressures:
        assert errors[(96, 16), name] < 0.01
        assert errors[(192, 32), name] < errors[(96, 16), name] / 3.0


def test_compliance_is_symmetric_semidefinite_and_route_independent(ring, ring_bore_flexibility):
    fm = ef.film_mesh(GEOM, 48, 8)
    by_bore = compliance_matrix(ring, fm, use_cache=False, route="bore")
    by_film = compliance_matrix(ring, fm, use_cache=False, route="film")
    # the film route solves one load per film dof: its symmetry is the solver's, measured
    # 4.3e-15; the bore route's C = Q S_b Q^T is symmetric by construction
    assert by_film.symmetry_error < 1e-10
    C = by_bore.matrix
    np.testing.assert_array_equal(C, C.T)
    np.testing.assert_allclose(by_film.matrix, C, rtol=0, atol=1e-12 * np.abs(C).max())
    Q = ring.transfer(fm).toarray()
    np.testing.assert_allclose(Q @ ring_bore_flexibility @ Q.T, C, rtol=0,
                               atol=1e-12 * np.abs(C).max())
    # semi-definite: 384 film dofs on 260 bore nodes, rank 260; the null directions have
    # eigenvalues of round-off size (measured -4.4e-23 against 2.1e-7 m/N)
    w = np.linalg.eigvalsh(C)
    assert w[0] > -1e-12 * w[-1]
    assert np.sum(w > 1e-12 * w[-1]) == ring.bore_nodes.size


def test_fine_film_nodal_and_distributed_agree(ring, ring_bore_flexibility):
    """On a film much finer than the housing, a point force and a traction over a film
    element load the (coarse) bore alike, and interpolation and L2 projection of the
    smooth bore field agree."""
    Sb = ring_bore_flexibility
    nodal = dataclasses.replace(ring, load_transfer="nodal")
    rel = {}
    for n in ((96, 16), (192, 32)):
        fm = ef.film_mesh(GEOM, *n)
        P, Q = nodal.transfer(fm).toarray(), ring.transfer(fm).toarray()
        # ||P Sb P^T - Q Sb Q^T||_F / ||Q Sb Q^T||_F through n_bore-sized products
        X, Y, Z = P.T @ P, Q.T @ Q, P.T @ Q
        nn, dd, nd = (np.trace(Sb @ X @ Sb @ X), np.trace(Sb @ Y @ Sb @ Y),
                      np.trace(Sb @ Z @ Sb @ Z.T))
        f = 1e6 * np.maximum(np.cos(fm.phi), 0.0) * fm.lumped_mass()
        un, ud = P @ (Sb @ (P.T @ f)), Q @ (Sb @ (Q.T @ f))
        rel[n] = (np.sqrt(max(nn + dd - 2 * nd, 0.0) / dd), np.abs(un - ud).max() / ud.max())
    # the film elements are 1/2 and 1/4 of the bore's P2 node spacing around (3.1 mm) and
    # 1/4, 1/8 of it across (4.3 mm): the matrices differ by 1.7 % and 0.61 % (Frobenius,
    # measured), the response to a smooth half-cosine pressure by 0.61 % and 0.14 %
    # (second order: both are O(h_film^2) approximations of the same bore loads)
    assert rel[(96, 16)][0] < 0.025 and rel[(192, 32)][0] < 0.01
    assert rel[(96, 16)][1] < 0.01 and rel[(192, 32)][1] < 0.003


def test_load_transfer_enters_the_cache_key_and_bad_values_are_named(ring):
    fm = ef.film_mesh(GEOM, 48, 8)
    nodal = dataclasses.replace(ring, load_transfer="nodal")
    assert compliance_key(ring, fm) != compliance_key(nodal, fm)
    assert ring.fingerprint() != nodal.fingerprint()
    with pytest.raises(ValueError, match=r"load_transfer must be one of .*got 'mortar'"):
        dataclasses.replace(ring, load_transfer="mortar")
    with pytest.raises(ValueError, match=r"load_transfer .*got None"):
        load_housing(MESHES / "ring_coarse.msh", ElasticMaterial(210e9, 0.3),
                     supports=SLIDING_ENDS, load_transfer=None)


def test_nodal_default_keeps_the_fingerprint_of_before(ring):
    """The default adds nothing to the housing's fingerprint, so the compliance cache and the
    running-in checkpoints of existing nodal cases stay valid."""
    import hashlib

    nodal = load_housing(MESHES / "ring_coarse.msh", ElasticMaterial(210e9, 0.3),
                         supports=SLIDING_ENDS)
    assert nodal.load_transfer == "nodal"
    h = hashlib.sha256()  # the fingerprint as it was computed before the option existed
    h.update(b"ehdfem.housing/1")
    h.update(np.ascontiguousarray(nodal.mesh.p, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(nodal.mesh.t, dtype="<i8").tobytes())
    h.update(np.ascontiguousarray(nodal.element_region, dtype="<i8").tobytes())
    h.update(repr((nodal.order, nodal.rigid_modes, nodal.bore_radius)).encode())
    for name, m in nodal.materials:
        h.update(repr((name, float(m.E), float(m.nu), float(m.density))).encode())
    for s in nodal.supports:
        h.update(repr((s.surface, s.components)).encode())
        h.update(np.ascontiguousarray(nodal.surfaces[s.surface], dtype="<i8").tobytes())
    h.update(np.ascontiguousarray(nodal.bore_facets, dtype="<i8").tobytes())
    assert nodal.fingerprint() == h.hexdigest()


def _main_job(load_transfer=None):
    data = tomllib.loads((ROOT / "studies" / "testrig" / "running_in.toml").read_text())
    if load_transfer is not None:
        data["housing"]["load_transfer"] = load_transfer
    return parse_case(data, source=str(ROOT / "studies" / "testrig" / "running_in.toml"))


def test_case_key_builds_the_housing_and_a_bad_value_names_the_key():
    case = _main_job("distributed")
    sec = case.sections["housing"]
    assert sec.load_transfer == "distributed"
    assert _main_job().sections["housing"].load_transfer == "nodal"
    h = sec.build(MESHES / "rod_coarse.msh")
    assert h.load_transfer == "distributed"
    with pytest.raises(CaseError, match=r"^housing\.load_transfer: must be one of 'nodal', "
                                        r"'distributed'") as err:
        _main_job("mortar")
    assert err.value.key == "housing.load_transfer"
    # the default leaves the running-in checkpoint's fingerprint as it was before the key
    # existed; "distributed" changes the housing's
    base, nodal, dist = (_case_sections(c) for c in (_main_job(), _main_job("nodal"), case))
    assert base == nodal
    assert dist["housing"] != base["housing"]
    assert {k: v for k, v in dist.items() if k != "housing"} == \
        {k: v for k, v in base.items() if k != "housing"}


# ---------------------------------------------------------------------------------------------
# the bore edge under housing refinement: the axially graded family rod_graded_3, _6, _12
# (meshes/README.md: the layers halve at every level, edge layers 4.87, 1.84, 0.75 mm; the
# cross-section fixed, bore elements 4 mm)

#: films: the quick case's (edge cells 0.33 mm across, 1.56 mm around), one and two halvings
#: coarser (the housing's edge layers then as fine as, or finer than, the film's cells)
PROBE_FILMS = {"96x24": (96, 24), "48x12": (48, 12), "24x6": (24, 6)}
_PROBES: dict = {}


def _edge_probe(name):
    """For each film of PROBE_FILMS and each transfer, at the edge film node (phi = 90 deg,
    z = -B/2): its compliance (a unit nodal force there: a point force "nodal", a hat traction
    over its film cells "distributed"), m/N, and its deflection under an edge patch (10 MPa,
    raised cosine over 30 deg, falling linearly to 0 over the outer 1 mm of the width), m.
    One factorisation of the housing and two solves per film and transfer (not the full
    compliance: C e_k = P N S N^T P^T e_k)."""
    if name in _PROBES:
        return _PROBES[name]
    h = load_housing(MESHES / f"{name}.msh", ROD_MATERIALS, supports=(Support("shank_end"),),
                     order=2)
    solver, Nr = h.factorize(), h.radial_operator()
    out = {}
    for film, n in PROBE_FILMS.items():
        fm = ef.film_mesh(GEOM, *n, axial_grading=0.6)
        dphi = np.mod(fm.phi - np.pi / 2 + np.pi, 2 * np.pi) - np.pi
        on = np.isclose(dphi, 0.0, atol=1e-9)
        k = np.flatnonzero(on)[np.argmin(fm.z[on])]
        half = np.radians(15.0)
        bump = np.where(np.abs(dphi) < half, 0.5 * (1 + np.cos(np.pi * dphi / half)), 0.0)
        F = np.zeros((fm.n_dofs, 2))
        F[k, 0] = 1.0
        F[:, 1] = 10e6 * bump * np.clip(1 - (fm.z - fm.z_min) / 1e-3, 0.0, None) * fm.lumped_mass()
        for lt in ("nodal", "distributed"):
            P = dataclasses.replace(h, load_transfer=lt).transfer(fm)
            U = P @ (Nr @ solver.solve(Nr.T @ (P.T @ F)))
            out[film, lt] = (U[k, 0], U[k, 1])
    _PROBES[name] = out
    return out


def test_edge_compliance_stops_growing_with_the_distributed_transfer():
    """rod_graded_3 -> rod_graded_6 (about 20 s: two factorisations, 24 solves)."""
    a, b = _edge_probe("rod_graded_3"), _edge_probe("rod_graded_6")

    def growth(film, lt, q):
        return b[film, lt][q] / a[film, lt][q]

    # a point force on a continuum has no mesh limit: the nodal transfer's edge compliance
    # grows by x 1.73 (7.24 -> 12.53 nm/N, the same on every film: it is the bore's own
    # value at the node); a film-coarse patch load, resolved by few nodal forces, grows with
    # it (24 x 6: 0.555 -> 0.961 um, x 1.73; 48 x 12: 0.200 -> 0.281 um, x 1.40)
    assert growth("24x6", "nodal", 0) > 1.5 and growth("24x6", "nodal", 1) > 1.5
    assert growth("48x12", "nodal", 1) > 1.3
    # the same film cells as tractions: the housing's edge layers (4.87, 1.84 mm) reach the
    # 24 x 6 film's edge cell (1.15 mm across) and the responses settle: +4.7 % (2.898 ->
    # 3.033 nm/N) and +4.6 % (0.2222 -> 0.2325 um); on 48 x 12 the patch +12.5 % (0.1443 ->
    # 0.1624 um), the quick case's 96 x 24 cells (0.33 mm) are finer than either housing
    # (6.04 -> 8.76 nm/N, x 1.45 against the nodal x 1.73; the patch 0.141 -> 0.168 um)
    assert growth("24x6", "distributed", 0) < 1.07 and growth("24x6", "distributed", 1) < 1.07
    assert growth("48x12", "distributed", 1) < 1.2
    assert growth("96x24", "distributed", 0) < growth("96x24", "nodal", 0) - 0.2
    # the distributed edge is stiffer than the nodal one on the same housing (a traction
    # over the cells instead of their nodal forces at points), never softer
    for film in PROBE_FILMS:
        for q in (0, 1):
            assert b[film, "distributed"][q] < b[film, "nodal"][q]


@pytest.mark.slow
def test_edge_compliance_converges_with_the_distributed_transfer():
    """rod_graded_3, _6, _12: the third level's change against the second's (about 2 min:
    rod_graded_12's factorisation, 86 325 dofs, took 81 s beside other work)."""
    levels = [_edge_probe(n) for n in ("rod_graded_3", "rod_graded_6", "rod_graded_12")]

    def ratio(film, lt, q):  # (v12 - v6) / (v6 - v3): < 1 converging, > 1 diverging
        v3, v6, v12 = (lv[film, lt][q] for lv in levels)
        return (v12 - v6) / (v6 - v3)

    # nodal: the point force's compliance grows by more at every level (7.24, 12.53, 19.47
    # nm/N: ratio 1.31), so does the patch's on the films coarser than the housing (48 x 12:
    # 0.200, 0.281, 0.385 um, ratio 1.29; 24 x 6: 0.555, 0.961, 1.492 um, ratio 1.31)
    assert ratio("96x24", "nodal", 0) > 1.1
    assert ratio("48x12", "nodal", 1) > 1.1 and ratio("24x6", "nodal", 1) > 1.1
    # distributed: every response converges. Measured ratios: 96 x 24 point 0.57 (6.04,
    # 8.76, 10.32 nm/N; observed order 0.8, its cells of 0.33 mm still finer than the edge
    # layer of 0.75 mm), patch 0.28 (0.1412, 0.1678, 0.1753 um); 48 x 12 point 0.34
    # (4.51, 5.45, 5.77 nm/N), patch 0.25; 24 x 6 point 0.35 (2.898, 3.033, 3.080 nm/N),
    # patch 0.35 (0.2222, 0.2325, 0.2361 um)
    for film in PROBE_FILMS:
        for q in (0, 1):
            assert 0.0 < ratio(film, "distributed", q) < 0.65, (film, q)
    # and is close to its limit where the housing resolves the film's cells: on 24 x 6 the
    # geometric extrapolation v12 + (v12 - v6) r / (1 - r) lies within 1 % of rod_graded_12
    # (measured 0.8 % for both)
    for q in (0, 1):
        r = ratio("24x6", "distributed", q)
        v6, v12 = levels[1]["24x6", "distributed"][q], levels[2]["24x6", "distributed"][q]
        assert (v12 - v6) * r / (1 - r) < 0.01 * v12
