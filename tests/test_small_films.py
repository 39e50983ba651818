"""The small film's per-call cost: fixed-pattern Newton matrices, kept permutations, the
size thresholds of the nested start, the local rounds and the mesh order, and the LU count.

Every change here is arithmetic bookkeeping or a choice of elimination order and start:
the films they give are the same discrete solutions as before (Newton tolerance 1e-10 on
the scaled residuals, so pressures agree to 1e-9 of p_max, the margin of the other
solver-equivalence tests in tests/test_nested.py and tests/test_ordering.py).
"""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import ehdfem as ef
from ehdfem.linalg import ordering, solvers
from ehdfem.linalg.ordering import OrderedLU, PermutedPattern, permuted
from ehdfem.linalg.settings import DirectSettings, NestedSettings, NewtonSettings, SolverSettings
from ehdfem.linalg.sparse import (
    ColumnScaled,
    ColumnScaledSum,
    FactoredColumns,
    FactoredRows,
    GeneratedColumns,
    ProductTerms,
    RowScaled,
    RowStack,
    is_zero,
    scaled_product,
)

#: the ROSS comparison's bearing (studies/benchmarks/bench_ross.py): L/D = 1, c = 0.1 mm,
#: eps = 0.6, 100 rad/s, a supply line of zero gauge pressure at h_max
R, C = 0.05, 1e-4
KW = dict(eccentricity=(0.6 * C, 0.0), speed=100.0)
#: the defaults before the small-film path: the mesh order at every size, local rounds at
#: every size, the nested start from 3000 dofs
OLD_PATH = SolverSettings(direct=DirectSettings(mesh_order_min_dofs=0),
                          newton=NewtonSettings(local_min_dofs=0),
                          nested=NestedSettings(auto_dofs=3000))


@pytest.fixture(scope="module")
def bearing():
    geom = ef.BearingGeometry(diameter=2 * R, width=0.1, radial_clearance=C,
                              supply=[ef.SupplyGroove(angle=np.pi, arc_width=1e-3, pressure=0.0)])
    return geom, ef.Lubricant.newtonian(viscosity=0.01)


def _pair(seed, n=60):
    """Two random CSR matrices, the second with duplicate entries (unsummed) or sharing the
    first's pattern."""
    rng = np.random.default_rng(seed)
    B1 = (sp.random(n, n, 0.08, format="csr", random_state=seed) + sp.eye(n)).tocsr()
    if seed % 2:
        B2 = sp.random(n, n, 0.05, format="coo", random_state=seed + 50)
        B2 = sp.csr_matrix((np.r_[B2.data, B2.data], (np.r_[B2.row, B2.row], np.r_[B2.col, B2.col])),
                           shape=(n, n))  # duplicates: csr_matrix sums them only on request
    else:
        B2 = B1.copy()
        B2.data = rng.standard_normal(B2.data.size)
    return B1, B2, rng.standard_normal(n), rng.standard_normal(n)


@pytest.mark.parametrize("seed", range(6))
def test_column_scaled_sum_is_scipys_sum(seed):
    """B1 diag(v1) + B2 diag(v2) on the kept union pattern equals scipy's product and sum
    to round-off (1e-14 of the largest entry: one addition per entry), also when filled
    in place into one matrix again and again, and with duplicate entries in B2."""
    B1, B2, v1, v2 = _pair(seed)
    cs = ColumnScaledSum(B1, B2)
    assert cs.matches(B1, B2)
    out = cs.new_matrix()
    for k in range(3):
        w1, w2 = v1 * (k + 1), v2 - k
        ref = (B1 @ sp.diags(w1) + B2 @ sp.diags(w2)).toarray()
        for A in (cs.fill(B1, w1, B2, w2), cs.fill(B1, w1, B2, w2, out=out)):
            assert np.abs(A.toarray() - ref).max() <= 1e-14 * np.abs(ref).max()
    assert cs.fill(B1, v1, B2, v2, out=out) is out
    other = B1[:, ::-1].tocsr()
    assert not cs.matches(other, B2)
    with pytest.raises(ValueError, match="B2"):
        ColumnScaledSum(B1, B2[:-1])


@pytest.mark.parametrize("seed", range(3))
def test_border_operators_are_their_dense_matrices(seed):
    """The border's blocks kept as factors (GeneratedColumns: sparse J_g times dense G_g in
    the columns of each group, a column in no group zero; RowScaled: diag(w) A[rows];
    ColumnScaled: sum D_i diag(s_i), also with zero s_i; ProductTerms: a sparse base plus
    U_t (M_t W_t) in some rows and columns) give the dense matrices' products with vectors
    and with blocks of columns, and those matrices by toarray(), to round-off (1e-13 of
    the largest entry: a few additions per entry in another order)."""
    rng = np.random.default_rng(seed)
    n, m = 40, 9
    groups = [np.array([0, 4, 5]), np.array([1, 2]), np.array([6, 8])]  # column 3, 7: none
    terms = [(sp.random(n, n, density=0.1, random_state=seed + k, format="csr"), cols,
              rng.standard_normal((n, cols.size))) for k, cols in enumerate(groups)]
    dense = np.zeros((n, m))
    for J, cols, G in terms:
        dense[:, cols] = J.toarray() @ G
    op = GeneratedColumns(n, m, terms)
    rows, w = np.sort(rng.choice(n, 25, replace=False)), rng.standard_normal(25)
    D1, D2, s1, s2 = (rng.standard_normal((m, n)), rng.standard_normal((m, n)),
                      rng.standard_normal(n), rng.standard_normal(n))
    # ProductTerms: a sparse m x m base plus U_t (M_t W_t) in rows_t x cols_t (d = 7 dofs)
    base = sp.random(m, m, density=0.2, random_state=seed, format="csr") + sp.eye(m)
    pterms = [(np.array([0, 1, 2]), rng.standard_normal((3, 7)),
               sp.random(7, 7, density=0.4, random_state=seed + 5, format="csr"), cols,
               rng.standard_normal((7, cols.size))) for cols in groups[:2]]
    pterms.append((np.array([5, 6, 7, 8]), rng.standard_normal((4, 7)), sp.eye(7, format="csr"),
                   groups[2], rng.standard_normal((7, 2))))
    # as the contact's rows: one block of rows (the same rows and U arrays) in every column
    # group, with its own M per group, summed before U is applied
    shared_rows, shared_U = np.array([3, 4]), rng.standard_normal((2, 7))
    pterms += [(shared_rows, shared_U, sp.random(7, 7, density=0.4, random_state=seed + 9 + k,
                                                 format="csr"), cols, rng.standard_normal((7, cols.size)))
               for k, cols in enumerate(groups)]
    pdense = base.toarray()
    for r, U, M, cols, W in pterms:
        pdense[np.ix_(r, cols)] += U @ M.toarray() @ W
    cases = [(op, dense), (RowScaled(op, rows, w), w[:, None] * dense[rows]),
             (RowScaled(dense, rows, w), w[:, None] * dense[rows]),
             (ColumnScaled([(D1, s1), (D2, s2)]), D1 * s1 + D2 * s2),
             # a film's cavity: zero scales, whose columns a matrix product leaves out
             (ColumnScaled([(D1, s1 * (np.arange(n) % 3 == 0)), (D2, s2)]),
              D1 * (s1 * (np.arange(n) % 3 == 0)) + D2 * s2),
             (ProductTerms(base, pterms), pdense), (ProductTerms(base), base.toarray())]
    for A, ref in cases:
        tol = 1e-13 * np.abs(ref).max() * ref.shape[1]
        assert A.shape == ref.shape
        assert np.abs(A.toarray() - ref).max() <= tol
        v, V = rng.standard_normal(ref.shape[1]), rng.standard_normal((ref.shape[1], 4))
        assert np.abs(A @ v - ref @ v).max() <= tol * np.abs(v).max()
        assert np.abs(A @ V - ref @ V).max() <= tol * np.abs(V).max()
    assert not np.any(op.toarray()[:, [3, 7]])
    # the scaled rows straight from the sparse J_g (what RowScaled.toarray asks for),
    # Fortran-ordered for the multi-column solves
    block = op.toarray(rows, w)
    assert block.flags.f_contiguous
    np.testing.assert_allclose(block, w[:, None] * dense[rows], rtol=0, atol=1e-13 * np.abs(dense).max())


@pytest.mark.parametrize("seed", range(3))
def test_factored_blocks_are_their_dense_matrices(seed):
    """Dense blocks kept as factors (the housing modes through the bore nodes):
    FactoredColumns P X (sparse n x b times dense b x k) and FactoredRows L S (dense m x b
    times sparse b x n), side by side and stacked with dense rows (RowStack), give the
    dense matrices' products from either side, rows, columns and the matrices themselves
    to round-off (1e-13 of the largest entry times the inner dimension: sums in another
    order); in the border's products (GeneratedColumns, ColumnScaled) they stand for the
    dense arrays."""
    rng = np.random.default_rng(seed)
    n, b, k, m = 50, 12, 7, 9
    P = sp.random(n, b, density=0.25, random_state=seed, format="csr")
    X = rng.standard_normal((b, k))
    G = FactoredColumns(P, X)
    Gd = P.toarray() @ X
    tol = 1e-13 * np.abs(Gd).max() * b
    v, V, w = rng.standard_normal(k), rng.standard_normal((k, 3)), rng.standard_normal(n)
    rows = np.array([3, 7, 7, 20])
    assert G.shape == Gd.shape
    assert np.abs(G.toarray() - Gd).max() <= tol
    assert np.abs(G @ v - Gd @ v).max() <= tol * np.abs(v).max() * k
    assert np.abs(G @ V - Gd @ V).max() <= tol * np.abs(V).max() * k
    assert np.abs(w @ G - w @ Gd).max() <= tol * np.abs(w).max() * n
    assert np.abs(G.rmatvec(w) - Gd.T @ w).max() <= tol * np.abs(w).max() * n
    assert np.abs(G[rows] - Gd[rows]).max() <= tol
    J = sp.random(n, n, density=0.1, random_state=seed + 1, format="csr")
    assert np.abs(G.premultiplied(J) - J.toarray() @ Gd).max() <= tol * n
    H = FactoredColumns(sp.csr_matrix(np.ones((n, 1))), np.array([[-2.0]]))
    both = H.hstack(G)
    assert np.abs(both.toarray() - np.hstack([-2.0 * np.ones((n, 1)), Gd])).max() <= tol
    # in GeneratedColumns: the same as the dense generator
    gen, gen_d = (GeneratedColumns(n, k + 1, [(J, np.arange(k + 1), g)]) for g in (both, both.toarray()))
    assert np.abs(gen.toarray() - gen_d.toarray()).max() <= tol * n
    u = rng.standard_normal(k + 1)
    assert np.abs(gen @ u - gen_d @ u).max() <= tol * n * np.abs(u).max() * k
    # FactoredRows and a RowStack with a dense block
    L, S = rng.standard_normal((m, b)), sp.random(b, n, density=0.25, random_state=seed + 2, format="csr")
    R = FactoredRows(L, S)
    D = rng.standard_normal((2, n))
    st = RowStack([D, R])
    ref = np.vstack([D, L @ S.toarray()])
    cols = np.array([0, 5, 6, 30, 49])
    W = rng.standard_normal((n, 4))
    assert st.shape == ref.shape
    for A, Ad in ((R, ref[2:]), (st, ref)):
        t = 1e-13 * np.abs(Ad).max() * b
        assert np.abs(A.toarray() - Ad).max() <= t
        assert np.abs(A @ w - Ad @ w).max() <= t * np.abs(w).max() * n
        assert np.abs(A @ W - Ad @ W).max() <= t * np.abs(W).max() * n
        assert np.abs(A[:, cols].toarray() - Ad[:, cols]).max() <= t
        assert not is_zero(A)
    sc = rng.standard_normal(n) * (np.arange(n) % 2)
    cs, cs_d = ColumnScaled([(st, sc)]), ColumnScaled([(ref, sc)])
    assert np.abs(cs @ W - cs_d @ W).max() <= 1e-12 * np.abs(cs_d @ W).max()
    # a block of columns in Fortran order (a fresh Schur complement's solves) and rows stacked
    # twice over: the scale folded into the sparse factors, the same product
    nested = RowStack([D, RowStack([R, R[:, np.arange(n)]])])
    ref_n = np.vstack([D, L @ S.toarray(), L @ S.toarray()])
    WF = np.asfortranarray(W)
    for A, Ad in ((cs, ref), (ColumnScaled([(nested, sc)]), ref_n)):
        exact = (Ad * sc) @ W
        assert np.abs(A @ WF - exact).max() <= 1e-12 * np.abs(exact).max()
    assert np.abs(scaled_product(nested, sc, W) - (ref_n * sc) @ W).max() <= 1e-12 * np.abs(ref_n @ W).max()
    assert np.abs(cs.toarray() - cs_d.toarray()).max() <= 1e-13 * np.abs(ref).max() * b
    assert is_zero(FactoredRows(np.zeros((2, b)), S)) and is_zero(np.zeros((2, 3)))
    with pytest.raises(IndexError, match=r"\[:, columns\]"):
        R[0]
    with pytest.raises(ValueError, match="X has 3 rows, P 12 columns"):
        FactoredColumns(P, X[:3])


@pytest.mark.parametrize("seed", range(4))
def test_permuted_pattern_is_the_permutation(seed):
    """The kept permutation gives A[order][:, order] with exactly the values and index
    arrays of :func:`permuted`; the LU through it is the same factorisation (the same
    solution, bit for bit) and solves A to round-off (relative residual 1e-12)."""
    B1, _, _, _ = _pair(2 * seed)
    A = (B1 + 3.0 * sp.eye(B1.shape[0])).tocsr()
    order = np.random.default_rng(seed).permutation(A.shape[0])
    pp = PermutedPattern(A, order)
    assert pp.matches(A, order) and not pp.matches(A, order[::-1])
    P, Q = pp.permute(A), permuted(A, order)
    np.testing.assert_array_equal(P.data, Q.data)
    np.testing.assert_array_equal(P.indices, Q.indices)
    np.testing.assert_array_equal(P.indptr, Q.indptr)
    b = np.random.default_rng(seed + 10).standard_normal(A.shape[0])
    x = OrderedLU(A, order, pattern=pp).solve(b)
    np.testing.assert_array_equal(x, OrderedLU(A, order).solve(b))
    assert np.linalg.norm(A @ x - b) < 1e-12 * np.linalg.norm(b)
    with pytest.raises(ValueError, match="order"):
        PermutedPattern(A, order[:-1])


def test_low_rank_update_on_a_shared_pattern():
    """A matrix on the last factorised one's stored pattern (a fixed-pattern Newton
    matrix: the changed columns are value changes, zeros included) is solved by the same
    Woodbury update as through the general difference: both within 1e-12 of the exact
    solution, relative; a change in more columns than allowed is refused."""
    rng = np.random.default_rng(4)
    n = 80
    A0 = (sp.random(n, n, 0.06, format="csr", random_state=4) + 4.0 * sp.eye(n)).tocsr()
    A = A0.copy()
    rows = np.repeat(np.arange(n), np.diff(A.indptr))
    for j in (3, 17, 41):  # new values in three columns; column 17's off-diagonals zeroed
        sel = (A.indices == j) & (rows != j)
        A.data[sel] = 0.0 if j == 17 else rng.standard_normal(np.count_nonzero(sel))
    assert np.array_equal(A.indices, A0.indices)
    lu = spla.splu(A0.tocsc())
    b = rng.standard_normal(n)
    exact = spla.spsolve(A.tocsc(), b)
    shared = solvers.low_rank_update_solve(lu, A0, A, b, 16)
    Az = A.copy()
    Az.eliminate_zeros()  # another stored pattern: the general path
    general = solvers.low_rank_update_solve(lu, A0, Az, b, 16)
    for x in (shared, general):
        assert x is not None and np.linalg.norm(x - exact) < 1e-12 * np.linalg.norm(exact)
    assert solvers.low_rank_update_solve(lu, A0, A, b, 2) is None


def _count_lu(monkeypatch):
    """Every factorisation (SuperLU's and the band LU's), by its size."""
    sizes = []

    def spy(A, *args, _orig=spla.splu, **kw):
        sizes.append(A.shape[0])
        return _orig(A, *args, **kw)

    class BandSpy(solvers.BandLU):
        def __init__(self, A, order, **kw):
            sizes.append(A.shape[0])
            super().__init__(A, order, **kw)

    monkeypatch.setattr(ordering, "splu", spy)
    monkeypatch.setattr(solvers.spla, "splu", spy)
    monkeypatch.setattr(solvers, "BandLU", BandSpy)
    return sizes


def test_small_film_lu_count(bearing, monkeypatch):
    """The ROSS comparison's 120 x 20 film (2520 dofs, 2261 free) as a user solves it, the
    mesh built for the call: after the nested start's coarse level (531 free dofs: its
    linear start and its compact active-set steps) three compact steps on the fine film,
    each a band factorisation (the strip is cut by the supply groove: kl + ku = 39 on the
    fine film) or, where the set moved by at most 6 nodes, a low-rank update of the last
    one. Measured 2 fine factorisations and 1 update, 5 factorisations in all; asserted at
    most 3 fine-sized and 7 in all."""
    geom, oil = bearing
    sizes = _count_lu(monkeypatch)
    mesh = ef.film_mesh(geom, 120, 20)
    sol = ef.solve_film(mesh, geom, oil, **KW)
    fine = int(sol.history.factorizations)
    assert sol.extras["coarse_newton_iterations"] > 0  # the nested start from 2000 dofs
    assert sol.history.local_solves == 0  # no local rounds below 8000 free dofs
    assert fine + sol.history.lu_updates == sol.history.iterations  # one LU or update a step
    assert sum(s == max(sizes) for s in sizes) == fine <= 3
    assert len(sizes) <= 7
    assert sol.history.band_factorizations == fine
    assert mesh._cache.elimination_order is None  # below 3000 unknowns: SuperLU's own order


@pytest.mark.parametrize("grid", [(60, 20), (120, 20), (120, 40)])
def test_small_film_path_gives_the_same_film(bearing, grid):
    """The new defaults and the old path (mesh order, local rounds everywhere, nested from
    3000 dofs) give the same film: pressures within 1e-9 of p_max, the load within 1e-9
    (both converged to the Newton tolerance 1e-10; measured below 1e-14)."""
    geom, oil = bearing
    mesh = ef.film_mesh(geom, *grid)
    new = ef.solve_film(mesh, geom, oil, **KW)
    old = ef.solve_film(ef.film_mesh(geom, *grid), geom, oil, solver_settings=OLD_PATH, **KW)
    assert np.abs(new.pressure - old.pressure).max() < 1e-9 * old.p_max
    assert abs(np.hypot(*new.force) / np.hypot(*old.force) - 1) < 1e-9
    assert np.abs(np.asarray(new.fill_fraction) - np.asarray(old.fill_fraction)).max() < 1e-9


def test_patterns_are_kept_with_the_mesh(bearing):
    """A second solve on the same mesh finds the free-block maps and the Newton matrix's
    union pattern in the mesh's workspace (it builds none) and gives the same film, bit
    for bit; a film of another mesh has its own workspace."""
    geom, oil = bearing
    mesh = ef.film_mesh(geom, 60, 20)
    first = ef.solve_film(mesh, geom, oil, **KW)
    ws = mesh._cache.solver_workspace
    kept = {k: (len(v["sums"]), id(v["sums"][0])) for k, v in ws.items() if k[0] == "free_blocks"}
    assert kept and all(n == 1 for n, _ in kept.values())
    second = ef.solve_film(mesh, geom, oil, **KW)
    again = {k: (len(v["sums"]), id(v["sums"][0])) for k, v in ws.items() if k[0] == "free_blocks"}
    assert again == kept
    np.testing.assert_array_equal(first.pressure, second.pressure)
    other = ef.film_mesh(geom, 60, 20)
    assert other._cache.solver_workspace == {}


def test_warm_start_from_the_solution_needs_no_factorisation(bearing, monkeypatch):
    """A warm start (``initial=``) from the converged film of the same problem starts from
    its active set and values: converged at once, no Newton step and no LU."""
    geom, oil = bearing
    mesh = ef.film_mesh(geom, 120, 20)
    sol = ef.solve_film(mesh, geom, oil, **KW)
    sizes = _count_lu(monkeypatch)
    warm = ef.solve_film(mesh, geom, oil, initial=sol, **KW)
    assert warm.history.iterations == 0 and sizes == []
    np.testing.assert_array_equal(warm.pressure, sol.pressure)


#: the general active-set steps only (the compact ones off)
GENERAL = SolverSettings(newton=NewtonSettings(compact=False))


def _hole_rig():
    """The test rig's bearing with its supply hole (the strip is not cut: a folded band)."""
    geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=24e-6,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
    return geom, ef.Lubricant.newtonian(viscosity=0.008), dict(eccentricity=(0.3 * 24e-6, 0.8 * 24e-6),
                                                                speed=314.0)


@pytest.mark.parametrize("nested", [False, None])
@pytest.mark.parametrize("case", ["ross 120x20", "ross 60x20", "rig 96x24", "groove 96x24"])
def test_compact_steps_give_the_general_steps_film(bearing, case, nested):
    """The compact active-set steps (the kept unknowns solved outright, each step a band LU
    or a low-rank update of the last one where the set moved by a few nodes) take the
    iterates of the general active-set steps: the same number of Newton iterations and the
    same film, pressures and fill fractions within 1e-12 of p_max and of 1 (measured 1.5e-15
    to 5.3e-15: the two differ in round-off only, the general steps solving for
    increments); every compact step is one band factorisation or one update. Cut strips
    (the ROSS bearing's supply line), a folded one (the rig's hole) and a partial groove,
    from the cold and the nested start."""
    name, grid = case.split()
    if name == "ross":
        geom, oil = bearing
        kw = KW
    elif name == "rig":
        geom, oil, kw = _hole_rig()
    else:
        geom = ef.BearingGeometry(diameter=0.05, width=0.025, radial_clearance=30e-6,
                                  supply=[ef.SupplyGroove(angle=np.pi / 2, arc_width=0.3, pressure=2e5,
                                                          axial_length=0.012)])
        oil, kw = ef.Lubricant.newtonian(viscosity=0.008), dict(eccentricity=(0.7 * 30e-6, 0.0), speed=300.0)
    n = tuple(int(v) for v in grid.split("x"))
    compact = ef.solve_film(ef.film_mesh(geom, *n), geom, oil, nested=nested, **kw)
    general = ef.solve_film(ef.film_mesh(geom, *n), geom, oil, nested=nested, solver_settings=GENERAL, **kw)
    h = compact.history
    assert h.converged and h.iterations == general.history.iterations
    assert h.factorizations == h.band_factorizations >= 1
    assert h.factorizations + h.lu_updates == h.iterations
    assert np.abs(compact.pressure - general.pressure).max() < 1e-12 * general.p_max
    assert np.abs(np.asarray(compact.fill_fraction) - np.asarray(general.fill_fraction)).max() < 1e-12


def test_compact_steps_hand_over_to_the_general_steps(bearing):
    """Where the band LU does not take the Newton matrix (``band_max_width=0``: SuperLU only)
    the compact steps stop before their first step and the general steps solve the film;
    where the set has not settled in ``n_active_set`` steps (1 here) the general phases go
    on from the last compact iterate. Both give the film of the general steps alone to
    1e-12 of p_max (the round-off of either path, measured below 1e-14)."""
    geom, oil = bearing
    mesh = ef.film_mesh(geom, 120, 20)
    ref = ef.solve_film(mesh, geom, oil, nested=False, solver_settings=GENERAL, **KW)
    no_band = SolverSettings(direct=DirectSettings(band_max_width=0))
    sol = ef.solve_film(mesh, geom, oil, nested=False, solver_settings=no_band, **KW)
    assert sol.history.band_factorizations == 0 and sol.history.lu_updates >= 1  # the general steps
    assert np.abs(sol.pressure - ref.pressure).max() < 1e-12 * ref.p_max
    prob = ef.ehd.instant.BearingFilm(mesh, geom, oil, speed=KW["speed"]).state(KW["eccentricity"]).prob
    from ehdfem.film.newton import solve_film_problem
    one = solve_film_problem(prob, "jfo", n_active_set=1)
    full = solve_film_problem(prob, "jfo", settings=GENERAL)
    assert one.history.converged and one.history.iterations > 1
    assert np.abs(one.pressure - full.pressure).max() < 1e-9 * full.pressure.max()


def test_compact_steps_in_a_time_step(bearing):
    """A transient film step (backward Euler: the storage term in the void fraction's
    columns), the journal moved from the steady position: the compact steps give the general
    steps' film to 1e-12 of p_max, each step one band LU or one update."""
    geom, oil = bearing
    mesh = ef.film_mesh(geom, 120, 20)
    steady = ef.solve_film(mesh, geom, oil, **KW)
    moved = dict(KW, eccentricity=(0.62 * C, 0.03 * C))
    a = ef.solve_film(mesh, geom, oil, previous=steady, dt=1e-3, **moved)
    b = ef.solve_film(mesh, geom, oil, previous=steady, dt=1e-3, solver_settings=GENERAL, **moved)
    h = a.history
    assert h.converged and h.iterations > 0 and h.factorizations + h.lu_updates == h.iterations
    assert np.abs(a.pressure - b.pressure).max() < 1e-12 * b.p_max


def test_compact_setting_is_a_bool():
    with pytest.raises(TypeError, match="compact"):
        NewtonSettings(compact=1)


def test_compact_steps_update_the_lu_on_a_warm_start(bearing):
    """A solve warm-started from the film at a nearby eccentricity moves the active set by a
    few nodes per step: the compact steps solve those steps by the last band LU and a
    low-rank update (at most (kl + ku) / 5.5 - 1 = 6 columns on this band of 39), and give
    the general steps' film to 1e-12 of p_max (measured below 1e-14)."""
    geom, oil = bearing
    mesh = ef.film_mesh(geom, 120, 20)
    start = ef.solve_film(mesh, geom, oil, **KW)
    near = dict(KW, eccentricity=(0.62 * C, 0.0))
    a = ef.solve_film(mesh, geom, oil, initial=start, **near)
    b = ef.solve_film(mesh, geom, oil, initial=start, solver_settings=GENERAL, **near)
    h = a.history
    assert h.lu_updates >= 1 and h.factorizations + h.lu_updates == h.iterations
    assert h.iterations == b.history.iterations
    assert np.abs(a.pressure - b.pressure).max() < 1e-12 * b.p_max
