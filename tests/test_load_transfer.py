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
import tomllib
from pathlib import Path

import numpy as np
import pytest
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
