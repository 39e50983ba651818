"""Compliance matrices: Lame through C, symmetry and definiteness, convergence, cache, low rank.

Reference values and their tolerances are stated at each test; "measured"
numbers are those of the shipped meshes on the CI machine.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.testing import assert_allclose

import ehdfem as ef
from ehdfem.structure.compliance import (
    compliance_key,
    compliance_matrix,
    default_cache_dir,
    diagonal_compliance,
    randomized_low_rank,
    ring_compliance,
    winkler_stiffness,
)
from ehdfem.structure.housing import STEEL, ElasticMaterial, Support, load_housing

MESHES = Path(__file__).resolve().parents[1] / "meshes"
R_I, R_O, WIDTH = 23.9e-3, 40e-3, 17.2e-3
E, NU = 210e9, 0.3
SLIDING_ENDS = (Support("end_neg", "z"), Support("end_pos", "z"))
GEOM = ef.BearingGeometry(diameter=2 * R_I, width=WIDTH, radial_clearance=24e-6)


@pytest.fixture(autouse=True)
def _skip_slow_unless_selected(request):
    # CI runs plain `pytest`; slow tests run only when selected with -m slow
    selected = "slow" in request.config.getoption("markexpr")
    if request.node.get_closest_marker("slow") and not selected:
        pytest.skip("slow: run with -m slow")


def lame_radial_displacement(p, r_i=R_I, r_o=R_O, E=E, nu=NU):
    """Bore radial displacement of a thick cylinder in plane strain under bore pressure p, m."""
    return p * r_i * (1 + nu) / E * ((1 - 2 * nu) * r_i**2 + r_o**2) / (r_o**2 - r_i**2)


def half_cosine(film, p0=1e6):
    """Nodal forces of p = p0 max(cos phi, 0), N."""
    return p0 * np.maximum(np.cos(film.phi), 0.0) * film.lumped_mass()


@pytest.fixture(scope="module")
def ring():
    return load_housing(MESHES / "ring_coarse.msh", ElasticMaterial(E, NU), supports=SLIDING_ENDS)


@pytest.fixture(scope="module")
def film():
    return ef.film_mesh(GEOM, 48, 8)


@pytest.fixture(scope="module")
def C(ring, film):
    return compliance_matrix(ring, film, use_cache=False)


# ----------------------------------------------------------------------------- analytic


def test_lame_mean_displacement_through_the_compliance(C, film):
    """Uniform bore pressure on the ring with sliding ends (plane strain): Lame's solution.

    Tolerance 2 %: the polygonal bore of straight tetrahedra and the film's
    point loads; measured -0.26 % on ring_coarse with a 48 x 8 film.
    """
    p = 1e6
    A = film.lumped_mass()
    u = C.apply(p * A)
    mean = (A @ u) / A.sum()
    assert_allclose(mean, lame_radial_displacement(p), rtol=0.02)
    # pressure opens the gap: u positive (outwards) everywhere
    assert u.min() > 0


# ----------------------------------------------------------------------------- invariants


def test_symmetric_and_positive_semidefinite_on_a_finer_film(C, film, ring):
    """48 x 8 film (432 dofs) on 260 bore nodes: C = P S_b P^T has rank 260."""
    assert C.info.route == "bore"
    assert C.rank == ring.bore_nodes.size
    assert C.symmetry_error < 1e-12  # round-off of the SuperLU solves
    assert_allclose(C.matrix, C.matrix.T, rtol=0, atol=0)
    assert C.positive_definite  # S_b, the bore-node compliance
    w = np.linalg.eigvalsh(C.matrix)
    assert w[0] > -1e-12 * w[-1]
    assert_allclose(C.max_eigenvalue, w[-1], rtol=1e-6)


def test_symmetric_positive_definite_on_a_coarser_film(ring):
    coarse = ef.film_mesh(GEOM, 24, 4)  # 120 dofs < 260 bore nodes: C itself is SPD
    Cc = compliance_matrix(ring, coarse, use_cache=False)
    assert Cc.info.route == "film"
    assert Cc.symmetry_error < 1e-12
    w = np.linalg.eigvalsh(Cc.matrix)
    assert w[0] > 0
    assert_allclose(Cc.min_eigenvalue, w[0], rtol=1e-8)
    # the other route gives the same matrix
    Cb = compliance_matrix(ring, coarse, use_cache=False, route="bore")
    assert_allclose(Cb.matrix, Cc.matrix, rtol=0, atol=1e-10 * np.abs(Cc.matrix).max())


def test_stiffer_material_gives_proportionally_smaller_compliance(ring, film, C):
    h2 = load_housing(MESHES / "ring_coarse.msh", ElasticMaterial(2 * E, NU), supports=SLIDING_ENDS)
    C2 = compliance_matrix(h2, film, use_cache=False)
    # linear elasticity with one material: C scales as 1/E exactly
    assert_allclose(C2.matrix, C.matrix / 2, rtol=0, atol=1e-10 * np.abs(C.matrix).max())


# ----------------------------------------------------------------------------- convergence


@pytest.mark.slow
def test_action_on_a_smooth_pressure_converges_under_refinement():
    """p = p0 max(cos phi, 0), both meshes refined: the relative change falls.

    Compared at the dofs of the coarsest film, which every finer (nested) film
    contains. Measured changes: 5.9e-3, then 3.7e-3.
    """
    levels = [("ring_coarse", 48, 8), ("ring_medium", 96, 16), ("ring_fine", 192, 32)]
    coarse = ef.film_mesh(GEOM, 48, 8)
    fields = []
    for name, nc, na in levels:
        h = load_housing(MESHES / f"{name}.msh", ElasticMaterial(E, NU), supports=SLIDING_ENDS)
        fm = ef.film_mesh(GEOM, nc, na)
        B = h.sampling_operator(fm)
        u = B @ h.factorize().solve(B.T @ half_cosine(fm))
        index = {(round(x * 1e9), round(z * 1e9)): i
                 for i, (x, z) in enumerate(zip(fm.x, fm.z, strict=True))}
        at_coarse = [index[(round(x * 1e9), round(z * 1e9))]
                     for x, z in zip(coarse.x, coarse.z, strict=True)]
        fields.append(u[at_coarse])
    changes = [np.linalg.norm(b - a) / np.linalg.norm(b)
               for a, b in zip(fields[:-1], fields[1:], strict=True)]
    assert changes[1] < changes[0]
    assert changes[1] < 1e-2


# ----------------------------------------------------------------------------- cache


def test_cache_returns_the_same_matrix_and_keys_follow_the_content(ring, film, tmp_path):
    c1 = compliance_matrix(ring, film, cache_dir=tmp_path)
    assert not c1.info.from_cache
    assert len(list(tmp_path.glob("compliance-*.npz"))) == 1
    c2 = compliance_matrix(ring, film, cache_dir=tmp_path)
    assert c2.info.from_cache
    assert c2.key == c1.key
    assert np.array_equal(c2.matrix, c1.matrix)
    assert c2.symmetry_error == c1.symmetry_error
    # 432 film dofs on 260 bore nodes: kept and cached as the factors P and S_b
    from ehdfem.structure.compliance import FactoredCompliance

    assert isinstance(c2, FactoredCompliance) and c2.bore.shape == (c2.rank, c2.rank)
    assert np.array_equal(c2.bore, c1.bore) and (c2.transfer != c1.transfer).nnz == 0
    # the film route (forced) is cached dense, under its own key's file
    d = compliance_matrix(ring, film, cache_dir=tmp_path / "film", route="film")
    d2 = compliance_matrix(ring, film, cache_dir=tmp_path / "film", route="film")
    assert d2.info.from_cache and not isinstance(d2, FactoredCompliance)
    assert np.array_equal(d2.matrix, d.matrix)
    assert_allclose(d.matrix, c1.matrix, rtol=0, atol=1e-10 * np.abs(c1.matrix).max())
    # a changed material, support or film changes the key; the same content keeps it
    same = load_housing(MESHES / "ring_coarse.msh", ElasticMaterial(E, NU), supports=SLIDING_ENDS)
    assert compliance_key(same, film) == c1.key
    # read from the cache, the new housing's stiffness is not assembled (it is on first use,
    # the same matrix)
    assert compliance_matrix(same, film, cache_dir=tmp_path).info.from_cache
    assert same._stiffness._build is not None
    # a housing still pickles with its stiffness deferred (multiprocessing, dask)
    assert (pickle.loads(pickle.dumps(same)).stiffness != ring.stiffness).nnz == 0
    assert (same.stiffness != ring.stiffness).nnz == 0 and same._stiffness._build is None
    softer = load_housing(MESHES / "ring_coarse.msh", ElasticMaterial(0.9 * E, NU),
                          supports=SLIDING_ENDS)
    assert compliance_key(softer, film) != c1.key
    clamped = load_housing(MESHES / "ring_coarse.msh", ElasticMaterial(E, NU),
                           supports=(Support("outer"),))
    assert compliance_key(clamped, film) != c1.key
    assert compliance_key(ring, ef.film_mesh(GEOM, 48, 10)) != c1.key


def test_unreadable_cache_is_rebuilt(ring, tmp_path):
    coarse = ef.film_mesh(GEOM, 12, 2)
    key = compliance_key(ring, coarse)
    (tmp_path / f"compliance-{key}.npz").write_bytes(b"not a numpy file")
    c = compliance_matrix(ring, coarse, cache_dir=tmp_path)
    assert not c.info.from_cache
    assert compliance_matrix(ring, coarse, cache_dir=tmp_path).info.from_cache


def test_default_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("EHDFEM_CACHE", str(tmp_path / "c"))
    assert default_cache_dir() == tmp_path / "c"
    monkeypatch.delenv("EHDFEM_CACHE")
    assert default_cache_dir() == Path.home() / ".cache" / "ehdfem"


# ----------------------------------------------------------------------------- Winkler


def test_diagonal_compliance_is_the_winkler_formula(film):
    t, El, nu = 0.3e-3, 70e9, 0.33
    k = t * (1 + nu) * (1 - 2 * nu) / (El * (1 - nu))
    assert_allclose(winkler_stiffness(t, El, nu), k, rtol=1e-15)
    D = diagonal_compliance(film, t, El, nu)
    p = 1e6 * (1 + np.cos(film.phi))
    assert_allclose(D.apply(p * film.lumped_mass()), k * p, rtol=1e-12)
    assert_allclose(np.diag(D.matrix), D.diagonal, rtol=0)
    with pytest.raises(ValueError, match="nu"):
        winkler_stiffness(t, El, 0.5)


# ----------------------------------------------------------------------------- low rank


def test_low_rank_from_the_eigen_decomposition(C, film):
    f = half_cosine(film)
    u = C.apply(f)
    lr = C.low_rank(100)
    # the reported error is exact: ||C - C_k||_2 / ||C||_2
    assert_allclose(lr.error, np.linalg.norm(C.matrix - lr.matrix, 2) / np.linalg.norm(C.matrix, 2),
                    rtol=1e-6)
    # the action on a smooth pressure converges much faster than the spectral error
    # (measured: spectral 8.3e-3, action 2.6e-3 at 100 modes of 260)
    assert np.linalg.norm(lr.apply(f) - u) < 1e-2 * np.linalg.norm(u)
    assert C.low_rank(C.rank).error < 1e-12
    assert C.modes_for(1e-2) <= 100
    with pytest.raises(ValueError, match="n_modes"):
        C.low_rank(0)


def test_randomized_low_rank_needs_few_solves(ring, film, C):
    f = half_cosine(film)
    u = C.apply(f)
    lr = randomized_low_rank(ring, film, 30, power_iterations=1, seed=1)
    true = np.linalg.norm(C.matrix - lr.matrix, 2) / np.linalg.norm(C.matrix, 2)
    # near the optimum (eigen-decomposition 2.2e-2 at 30 modes; measured 3.1e-2)
    assert true < 2.0 * C.low_rank(30).error
    # the block power estimate is a lower bound, close to the truth (measured 2.9e-2 vs 3.1e-2)
    assert 0.5 * true < lr.error <= 1.01 * true
    assert np.linalg.norm(lr.apply(f) - u) < 5e-2 * np.linalg.norm(u)


# ----------------------------------------------------------------------------- circulant ring


def test_ring_compliance_matches_the_dense_one(ring, film, C):
    rc = ring_compliance(ring, film)
    f = half_cosine(film)
    # the tetrahedral mesh is only approximately axisymmetric: 2 % (measured 0.54 %)
    assert np.linalg.norm(rc.apply(f) - C.apply(f)) < 2e-2 * np.linalg.norm(C.apply(f))
    M = rc.matrix
    assert_allclose(M, M.T, rtol=0, atol=1e-12 * np.abs(M).max())
    F = np.column_stack([f, np.roll(f, 3)])
    assert_allclose(rc.apply(F)[:, 0], rc.apply(f), rtol=1e-12)


# ----------------------------------------------------------------------------- connecting rod


@pytest.fixture(scope="module")
def rod_compliance():
    mats = {"rod": STEEL, "back": STEEL, "lining": ElasticMaterial(E=70e9, nu=0.33, density=2800)}
    h = load_housing(MESHES / "rod_coarse.msh", mats, supports=(Support("shank_end"),))
    fm = ef.film_mesh(GEOM, 48, 8)
    return h, fm, compliance_matrix(h, fm, use_cache=False)


def test_rod_compliance_is_spd_and_stiffer_on_the_shank_side(rod_compliance):
    h, fm, Cr = rod_compliance
    assert h.free_modes.shape[1] == 0  # the clamped shank end removes every rigid mode
    assert Cr.symmetry_error < 1e-12
    assert Cr.positive_definite
    # the shank is along +Y (phi = 90 deg); the cap side (phi = -90 deg) hangs free
    A = fm.lumped_mass()

    def mean_u(phi0):
        f = 1e6 * np.maximum(np.cos(fm.phi - phi0), 0.0) * A
        return A @ Cr.apply(f) / A.sum()

    assert mean_u(np.pi / 2) < mean_u(-np.pi / 2)


def test_full_rod_compliance_is_kept_to_its_numerical_rank():
    # a film finer than the rod's bore trace: C has rank < n; the case files' "all modes"
    # keeps those above FULL_RANK_RTOL, and the dropped ones act on nothing
    from ehdfem.cases.build import FULL_RANK_RTOL

    mats = {"rod": STEEL, "back": STEEL, "lining": ElasticMaterial(E=70e9, nu=0.33, density=2800)}
    h = load_housing(MESHES / "rod_coarse.msh", mats, supports=(Support("shank_end"),))
    fm = ef.film_mesh(GEOM, 96, 12, axial_grading=0.6)
    C = compliance_matrix(h, fm, use_cache=False)
    k = C.modes_for(FULL_RANK_RTOL)
    assert k < 0.5 * C.n  # measured 380 of 1248 (the bore trace's rank)
    rank = C.low_rank(k)
    f = np.random.default_rng(3).normal(size=(C.n, 4)) * 1e3
    # the dropped eigenvalues are below 1e-12 lam_1: the same displacements to 1e-10
    u_full, u_rank = C.apply(f), rank.modes @ (rank.values[:, None] * (rank.modes.T @ f))
    assert np.abs(u_rank - u_full).max() <= 1e-10 * np.abs(u_full).max()
    assert rank.error < FULL_RANK_RTOL


def test_eigenpairs_on_the_range_of_a_rank_deficient_compliance():
    """A film finer than the bore's trace (1248 dofs, rank 380): C = P S_b P^T is kept
    factored, and its eigenpairs from the QR of P are those of the dense eigh to round-off,
    not an approximation; the dense route's range probes (two products with C) give the same
    (measured: eigenvalues 8e-16 of lam_1 apart, the rank-380 C rebuilt to 3e-14, the
    eigenvalues beyond the rank below 1e-18 lam_1)."""
    from ehdfem.cases.build import FULL_RANK_RTOL
    from ehdfem.structure.compliance import RANGE_OVERSAMPLING, Compliance, FactoredCompliance

    mats = {"rod": STEEL, "back": STEEL, "lining": ElasticMaterial(E=70e9, nu=0.33, density=2800)}
    h = load_housing(MESHES / "rod_coarse.msh", mats, supports=(Support("shank_end"),))
    fm = ef.film_mesh(GEOM, 96, 12, axial_grading=0.6)
    C = compliance_matrix(h, fm, use_cache=False)
    assert isinstance(C, FactoredCompliance) and C.info.route == "bore"
    w, V = C._range_eig
    r = C.rank
    assert w.size == r < C.n
    wf = np.linalg.eigvalsh(C.matrix)[::-1]
    assert np.abs(w - wf[:r]).max() < 1e-12 * wf[0]
    assert np.abs(wf[r:]).max() < 1e-14 * wf[0]  # beyond the rank: zero
    assert_allclose(V.T @ V, np.eye(r), rtol=0, atol=1e-12)
    full = C.low_rank(C.modes_for(FULL_RANK_RTOL))
    assert full.modes.shape[1] == r  # the numerical rank, as from the dense eigh
    assert np.abs(full.matrix - C.matrix).max() < 1e-12 * np.abs(C.matrix).max()
    # truncated: the reported error is the exact spectral one, so these are eigenpairs
    lr = C.low_rank(50)
    assert_allclose(lr.error, np.linalg.norm(C.matrix - lr.matrix, 2) / np.linalg.norm(C.matrix, 2),
                    rtol=1e-8)
    # more modes than the rank: the rank's (the others have eigenvalue zero)
    assert C.low_rank(r + 17).modes.shape[1] == r
    # the modes' factors through the bore nodes: V = P X to round-off (the QR's R is well
    # conditioned here), for the truncated and the full set; the dense route has none
    for low in (lr, full):
        P, X = low.factors
        assert P is C.transfer and X.shape == (C.transfer.shape[1], low.n_modes)
        assert np.abs(P @ X - low.modes).max() < 1e-12 * np.abs(low.modes).max()
    # the factors' products are the dense matrix's
    f = half_cosine(fm)
    assert_allclose(C.apply(f), C.matrix @ f, rtol=0, atol=1e-12 * np.abs(C.matrix @ f).max())
    assert_allclose(C.diagonal(), np.diagonal(C.matrix), rtol=1e-12)
    # the dense route's probes of the range of the same matrix
    D = Compliance(matrix=C.matrix, x=C.x, z=C.z, symmetry_error=0.0,
                   min_eigenvalue=C.min_eigenvalue, max_eigenvalue=C.max_eigenvalue, rank=r)
    wd, _ = D._range_eig
    assert wd.size == r + RANGE_OVERSAMPLING
    assert np.abs(wd[:r] - w).max() < 1e-12 * w[0]
    assert D.low_rank(r + RANGE_OVERSAMPLING + 1).modes.shape[1] == r + RANGE_OVERSAMPLING + 1
    assert D.low_rank(50).factors is None


def test_cholesky_and_qr_routes_give_the_same_modes():
    """R from the Cholesky factor of P^T P (the default) and from the dense QR of P give the
    same eigenpairs of C = P S_b P^T: eigenvalues to round-off of lam_1 (measured 2e-16),
    the modes to 1e-10 up to their signs (nearly equal eigenvalues rotate within their
    span; measured 9e-12 on the zone-resolved rod's first 600), and both modes P X
    orthonormal. A transfer whose P^T P is singular (two equal columns) goes to the QR."""
    from dataclasses import replace as dc_replace

    from ehdfem.structure.compliance import FactoredCompliance

    mats = {"rod": STEEL, "back": STEEL, "lining": ElasticMaterial(E=70e9, nu=0.33, density=2800)}
    h = load_housing(MESHES / "rod_coarse.msh", mats, supports=(Support("shank_end"),))
    fm = ef.film_mesh(GEOM, 96, 12, axial_grading=0.6)
    C = compliance_matrix(h, fm, use_cache=False)
    assert isinstance(C, FactoredCompliance)
    wc, Vc, Xc = C._cholesky_range_factors()
    wq, Vq, Xq = C._qr_range_factors()
    assert np.abs(wc - wq).max() < 1e-13 * wq[0]
    k = 100  # the leading modes, well separated enough to compare one by one
    signs = np.sign(np.sum(Vc[:, :k] * Vq[:, :k], axis=0))
    assert np.abs(Vc[:, :k] * signs - Vq[:, :k]).max() < 1e-10 * np.abs(Vq).max()
    assert_allclose(Vc.T @ Vc, np.eye(C.rank), rtol=0, atol=1e-12)
    assert np.abs(C.transfer @ Xc - Vc).max() < 1e-12 * np.abs(Vc).max()
    # a singular P^T P: no Cholesky route; the QR's R has a zero pivot, so no factors X
    P = sp.csr_matrix(C.transfer)
    P2 = sp.hstack([P, P[:, :1]]).tocsr()
    S2 = np.zeros((P2.shape[1], P2.shape[1]))
    S2[:-1, :-1] = C.bore
    D = dc_replace(C, transfer=P2, bore=S2)
    assert D._cholesky_range_factors() is None
    w2, V2, X2 = D._range_factors
    assert X2 is None and np.abs(w2[:k] - wq[:k]).max() < 1e-12 * wq[0]


@pytest.mark.parametrize("n_circ, n_axial, route", [(32, 8, "film"), (96, 12, "bore")])
def test_trailing_block_gives_the_compliance_of_the_solves(n_circ, n_axial, route):
    """A housing held against every rigid mode (the rod, clamped at its shank): one
    factorisation with the bore's radial dofs ordered last gives B K^-1 B^T from its
    trailing block, no right-hand side solved; it is the compliance of one solve per
    right-hand side (the route a custom linear solver takes) to round-off (1e-10 of the
    largest entry: the two eliminations sum in other orders; measured 7.5e-13 on the main
    job's rod), on both routes."""
    from ehdfem.structure.housing import splu_factorization

    mats = {"rod": STEEL, "back": STEEL, "lining": ElasticMaterial(E=70e9, nu=0.33, density=2800)}
    h = load_housing(MESHES / "rod_coarse.msh", mats, supports=(Support("shank_end"),))
    assert h.free_modes.shape[1] == 0  # clamped: no inertia relief
    fm = ef.film_mesh(GEOM, n_circ, n_axial, axial_grading=0.6)
    fast = compliance_matrix(h, fm, use_cache=False)
    ref = compliance_matrix(h, fm, use_cache=False, linear_solver=lambda K: splu_factorization(K))
    assert fast.info.route == ref.info.route == route
    assert fast.info.elimination == "trailing" and ref.info.elimination == "solves"
    a, b = (c.bore if route == "bore" else c.matrix for c in (fast, ref))
    assert np.abs(a - b).max() <= 1e-10 * np.abs(b).max()
    # positive semi-definite to round-off (the film route's C on more film dofs than the
    # coarse film's bore sees has eigenvalues of round-off size, either sign)
    assert fast.min_eigenvalue > -1e-10 * fast.max_eigenvalue and fast.symmetry_error < 1e-10
