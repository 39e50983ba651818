"""The nested-dissection elimination order of the film's direct solves."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

import ehdfem as ef
from ehdfem.ehd.instant import BearingFilm
from ehdfem.film import newton
from ehdfem.linalg import ordering, solvers
from ehdfem.linalg.ordering import OrderedLU, cavity_coupling_pairs, cavity_last, fill_in, nested_dissection
from ehdfem.linalg.settings import DirectSettings, SolverSettings


def grid_laplacian(n):
    """5-point Laplacian on an n x n grid (Dirichlet), with its node coordinates."""
    t = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n))
    eye = sp.identity(n)
    A = (sp.kron(eye, t) + sp.kron(t, eye)).tocsr()
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    return A, np.column_stack([j.ravel(), i.ravel()]).astype(float)


def test_order_is_a_permutation():
    fm = ef.rectangle_mesh(1.0, 0.3, 37, 11)
    order = fm.elimination_order
    assert np.array_equal(np.sort(order), np.arange(fm.n_dofs))
    assert fm.elimination_order is order  # kept on the mesh


def test_first_cut_of_a_periodic_film_separates_it():
    """On a periodic 120 x 40 film the first cut is across the circumference: the
    last 2 x 41 dofs of the order (the middle column and the seam) cut the cylinder
    into two halves (both separator columns come from the lower half: 58 and 60
    columns)."""
    geom = ef.BearingGeometry(diameter=0.1, width=0.1, radial_clearance=1e-4)
    fm = ef.film_mesh(geom, 120, 40)
    order = fm.elimination_order
    g = fm.ops._pattern
    sep = 2 * 41
    rest = order[:-sep]
    n_comp, labels = connected_components(g[rest][:, rest], directed=False)
    assert n_comp == 2
    assert np.array_equal(np.sort(np.bincount(labels)), [58 * 41, 60 * 41])
    # the separator is two whole columns of nodes: the seam (column 0, next to 119)
    # and the middle (column 59, next to 60)
    cols = np.round(fm.x[order[-sep:]] / (2 * np.pi * 0.05 / 120))
    assert np.array_equal(np.unique(cols), [0, 59])


def test_fill_grows_like_n_log_n():
    """George (1973): nested dissection of an n x n grid has O(N log N) fill
    (N = n^2 unknowns), against N^1.5 for the banded (natural) order. Measured from
    64^2 to 256^2: fill / (N log2 N) within 25 % of constant, the banded fill's
    exponent above 1.45, and at 256^2 less than a third of the banded fill and less
    than COLAMD's."""
    fills, banded = [], []
    sizes = [64, 128, 256]
    for n in sizes:
        A, xy = grid_laplacian(n)
        fills.append(fill_in(A, nested_dissection(A, xy), diag_pivot_thresh=0.0))
        banded.append(fill_in(A, np.arange(n * n), diag_pivot_thresh=0.0))
    N = np.array(sizes, dtype=float) ** 2
    ratio = np.array(fills) / (N * np.log2(N))
    assert ratio.max() / ratio.min() < 1.25
    assert np.log(banded[-1] / banded[0]) / np.log(N[-1] / N[0]) > 1.45
    assert fills[-1] < banded[-1] / 3
    A, _ = grid_laplacian(sizes[-1])
    assert fills[-1] < fill_in(A)


@pytest.fixture(scope="module")
def newton_matrix():
    """The last Newton matrix of a JFO solve at eps 0.8 on a 120 x 40 test-rig film."""
    geom = ef.BearingGeometry(diameter=47.8e-3, width=17.2e-3, radial_clearance=24e-6,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
    oil = ef.Lubricant.newtonian(viscosity=0.01)
    fm = ef.film_mesh(geom, 120, 40)
    caps = []
    orig = solvers.factorize

    def spy(A, **kw):
        caps.append((A.copy(), kw.get("order")))
        return orig(A, **kw)

    solvers.factorize = spy
    try:
        sol = ef.solve_film(fm, geom, oil, eccentricity=(0.0, 0.8 * 24e-6), speed=300.0, nested=False)
    finally:
        solvers.factorize = orig
    A, order = caps[-1]
    assert order is not None  # the solve used the mesh's order
    return A, order, sol, (fm, geom, oil)


def test_ordered_lu_solves_the_newton_system(newton_matrix):
    """The ordered factorisation with its diagonal-preferring pivots is as exact as
    COLAMD's partial pivoting on the JFO Newton matrix (cavity rows at the rupture
    boundary have diagonals of 0.002 of their row sums): relative residual 1e-12."""
    A, order, _, _ = newton_matrix
    b = np.random.default_rng(1).standard_normal(A.shape[0])
    for k in range(2):
        B = b if k == 0 else np.column_stack([b, -2 * b])
        x = solvers.factorize(A, order=order).solve(B)
        r = np.linalg.norm(A @ x - B) / np.linalg.norm(B)
        assert r < 1e-12
    assert fill_in(A, order, diag_pivot_thresh=DirectSettings().ordered_pivot_threshold,
                   options={"SymmetricMode": True}) < 1.05 * fill_in(A)


def test_the_order_does_not_change_the_answer(newton_matrix):
    """Any elimination order solves the same systems: the film from COLAMD agrees
    with the film from the mesh order to 1e-9 of p_max (Newton's tolerance 1e-10)."""
    _, _, sol, (fm, geom, oil) = newton_matrix
    film = BearingFilm(fm, geom, oil, speed=300.0)
    prob = film.state(np.array([0.0, 0.8 * 24e-6])).prob
    assert prob.elimination_order() is fm.elimination_order
    mesh_order = newton.solve_film_problem(prob, "jfo")
    colamd = newton.solve_film_problem(dataclasses.replace(prob, order=None), "jfo")
    p1, s1 = mesh_order.pressure, mesh_order.void_fraction
    p0, s0 = colamd.pressure, colamd.void_fraction
    scale = np.abs(p1).max()
    assert np.abs(p1 - p0).max() < 1e-9 * scale
    assert np.abs(p1 - np.asarray(sol.pressure)).max() < 1e-9 * scale
    assert np.abs(s1 - s0).max() < 1e-9


@pytest.mark.parametrize("grading", [0.0, 0.5])
def test_film_order_from_the_grid_lines_is_the_graph_one(grading):
    """A film_mesh's order, cut in coordinates built from its grid lines (no graph
    pass), is exactly (integer equality) the order read off its graph: on a uniform
    and a graded mesh, with a full-width groove and a partial one (which moves grid
    lines), even and odd counts. A mesh with a supply hole (its nodes snapped onto
    the circle: not a tensor grid) takes the graph path."""
    grooves = [ef.SupplyGroove(angle=np.pi, arc_width=1e-3, pressure=0.0),
               ef.SupplyGroove(angle=1.0, arc_width=0.3, axial_length=0.05, pressure=1e5)]
    for supply, n in ((grooves[:1], (60, 20)), (grooves[1:], (61, 17))):
        geom = ef.BearingGeometry(diameter=0.1, width=0.1, radial_clearance=1e-4, supply=supply)
        fm = ef.film_mesh(geom, *n, axial_grading=grading)
        assert fm._cache.grid_lines is not None
        ref = nested_dissection(fm.ops._pattern, np.column_stack([fm.x, fm.z]))
        np.testing.assert_array_equal(fm.elimination_order, ref)
    hole = ef.BearingGeometry(diameter=0.1, width=0.1, radial_clearance=1e-4,
                              supply=[ef.SupplyHole(angle=1.0, diameter=8e-3, z=0.0, pressure=1e5)])
    fm = ef.film_mesh(hole, 60, 20)
    assert fm._cache.grid_lines is None
    np.testing.assert_array_equal(np.sort(fm.elimination_order), np.arange(fm.n_dofs))


def test_bad_input():
    A, xy = grid_laplacian(4)
    with pytest.raises(ValueError, match="cut_coordinates"):
        nested_dissection(A, xy, cut_coordinates=xy[:-1])
    with pytest.raises(ValueError, match="graph: shape"):
        nested_dissection(A, xy[:-1])
    with pytest.raises(ValueError, match="coords"):
        nested_dissection(A, np.where(xy == 0, np.nan, xy))
    with pytest.raises(ValueError, match="leaf_size"):
        nested_dissection(A, xy, leaf_size=0)
    with pytest.raises(ValueError, match="order"):
        solvers.factorize(A, order=np.arange(3))


def test_housing_factorisation_in_the_order():
    """The housing's stiffness factorised in the nested-dissection order of its node
    positions (the default of Housing.factorize from ORDER_MIN_DOFS free dofs) solves
    as the minimum-degree LU does, to 1e-10 relative (round-off of a 1e4-dof
    elasticity solve)."""
    from pathlib import Path

    from ehdfem.structure.housing import STEEL, load_housing, splu_factorization

    h = load_housing(Path(__file__).parents[1] / "meshes" / "ring_coarse.msh", STEEL, order=2)
    st = h.factorize()
    free = st._free
    K = h.stiffness[free][:, free].tocsc()
    b = np.random.default_rng(2).standard_normal((free.size, 2))
    x_nd = splu_factorization(K, h.doflocs[:, free // 3].T)(b)
    x_mmd = st._solve(b)  # 7.7e3 dofs: below ORDER_MIN_DOFS, minimum degree
    assert np.linalg.norm(K @ x_nd - b) < 1e-10 * np.linalg.norm(b)
    assert np.abs(x_nd - x_mmd).max() < 1e-10 * np.abs(x_mmd).max()
    with pytest.raises(ValueError, match="coords"):
        splu_factorization(K, h.doflocs.T[:10])


def test_the_order_is_built_only_for_direct_solves():
    """An AMG solve never builds the mesh's order (1.4 s at 1e6 dofs), nor does a direct
    solve of a film below ``DirectSettings.mesh_order_min_dofs`` unknowns (the band LU or
    SuperLU's minimum degree there); the first direct solve that uses it builds it and keeps
    it on the mesh. The three give the same film (Newton tolerance 1e-10: pressures within
    1e-9 of p_max; AMG's inexact steps within 1e-8)."""
    geom = ef.BearingGeometry(diameter=0.1, width=0.05, radial_clearance=1e-4)
    oil = ef.Lubricant.newtonian(viscosity=0.01)
    fm = ef.film_mesh(geom, 48, 12)
    kw = dict(eccentricity=(6e-5, 0.0), speed=100.0)
    amg = ef.solve_film(fm, geom, oil, linear_solver="amg", **kw)
    assert fm._cache.elimination_order is None
    small = ef.solve_film(fm, geom, oil, **kw)
    assert fm.n_dofs < DirectSettings().mesh_order_min_dofs
    assert fm._cache.elimination_order is None
    ordered = ef.solve_film(fm, geom, oil, **kw,
                            solver_settings=SolverSettings(direct=DirectSettings(mesh_order_min_dofs=0,
                                                                                 band_max_width=0)))
    assert fm._cache.elimination_order.shape == (fm.n_dofs,)
    assert np.abs(small.pressure - ordered.pressure).max() < 1e-9 * ordered.p_max
    assert np.abs(amg.pressure - ordered.pressure).max() < 1e-8 * ordered.p_max


@pytest.mark.parametrize("seed", range(6))
def test_order_of_irregular_graphs_is_a_permutation(seed):
    """Random geometric graphs in 1 to 3 dimensions, with duplicated points and
    isolated nodes: the order is always a permutation, and the LU in that order
    solves the graph Laplacian (+ identity) to round-off."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 400))
    d = 1 + seed % 3
    xy = rng.random((n, d))
    xy[: n // 5] = xy[0]  # duplicated coordinates
    dist = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=-1)
    adj = sp.csr_matrix((dist < 0.15) & (dist > 0.0), dtype=float)
    order = nested_dissection(adj, xy, leaf_size=int(rng.integers(1, 20)))
    assert np.array_equal(np.sort(order), np.arange(n))
    A = (sp.diags(np.asarray(adj.sum(axis=1)).ravel() + 1.0) - adj).tocsr()
    b = rng.standard_normal(n)
    x = solvers.factorize(A, order=order).solve(b)
    assert np.linalg.norm(A @ x - b) < 1e-10 * np.linalg.norm(b)


def _random_geometric_graph(rng, n, d, radius):
    xy = rng.random((n, d))
    dist = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=-1)
    return sp.csr_matrix((dist < radius) & (dist > 0.0), dtype=float), xy


@pytest.mark.parametrize("seed", range(4))
def test_thinned_separator_separates_and_is_no_larger(seed):
    """``_thin_separator`` on three boxes of random 3-D geometric graphs (no edges
    between the boxes), each cut at the middle of a random axis: no edge joins the two
    halves it returns outside the separator, in any box; each box's separator lies inside
    the chosen side's plain one (the nodes of that half with a neighbour across) and has
    at most as many nodes as the plain lower-side separator."""
    rng = np.random.default_rng(100 + seed)
    parts = [_random_geometric_graph(rng, int(rng.integers(60, 200)), 3, 0.25) for _ in range(3)]
    g = sp.block_diag([a for a, _ in parts]).tocsr()
    g = ((g + g.T) > 0).astype(float).tocsr()
    b = np.concatenate([np.full(a.shape[0], k) for k, (a, _) in enumerate(parts)])
    xyz = np.vstack([xy for _, xy in parts])
    up = xyz[np.arange(b.size), rng.integers(0, 3, size=3)[b]] >= 0.5
    active = np.arange(b.size)
    sep, halves = ordering._thin_separator(g, active, up, b, 3, np.zeros(b.size))
    rest = ~sep
    across = g[np.flatnonzero(rest & halves)][:, np.flatnonzero(rest & ~halves)]
    assert across.nnz == 0
    plain_lo = ~up & ((g @ up.astype(float)) > 0)
    plain_up = up & ((g @ (~up).astype(float)) > 0)
    for k in range(3):
        box = b == k
        inside = np.all(~sep[box] | plain_lo[box]) or np.all(~sep[box] | plain_up[box])
        assert inside
        assert np.count_nonzero(sep[box]) <= np.count_nonzero(plain_lo[box])


def test_thinned_separators_cut_the_fill_of_quadratic_tetrahedra():
    """The stiffness of the ring housing (quadratic tetrahedra, 6 705 free dofs): the
    thinned separators give the LU 0.62 of the fill of the plain bisection (the same
    boxes, cut on the same coordinates, each separator the lower side's nodes with a
    neighbour across; measured 2.04 M against 3.31 M nonzeros, 0.63 and 0.65 on the
    ring's medium mesh and the rig's coarse rod). The order is deterministic, so the
    bound 0.7 guards the thinning itself; the LU in that order solves to round-off."""
    from ehdfem.structure.housing import ElasticMaterial, Support, load_housing

    meshes = Path(__file__).resolve().parents[1] / "meshes"
    ring = load_housing(meshes / "ring_coarse.msh", ElasticMaterial(2.1e11, 0.3),
                        supports=(Support("end_neg", "z"), Support("end_pos", "z")))
    free = ring.free_dofs
    K = ring.stiffness[free][:, free].tocsr()
    xyz = ring.doflocs[:, free // 3].T
    pattern = sp.csr_matrix(K, dtype=float, copy=True)
    pattern.data[:] = 1.0
    thinned = nested_dissection(K, xyz)
    plain = nested_dissection(K, xyz, cut_coordinates=ordering._grid_coordinates(pattern, xyz))
    assert not np.array_equal(thinned, plain)
    ratio = fill_in(K, thinned, diag_pivot_thresh=0.0) / fill_in(K, plain, diag_pivot_thresh=0.0)
    assert ratio < 0.7
    rhs = np.random.default_rng(0).standard_normal(K.shape[0])
    x = OrderedLU(K, thinned, diag_pivot_thresh=0.0).solve(rhs)
    assert np.linalg.norm(K @ x - rhs) < 1e-10 * np.linalg.norm(rhs)


def test_cavity_coupling_pairs_by_hand():
    """A 1-D chain F F C C F F (C: cavitated, negative diagonal): the pressure graph has
    two components, {0, 1} and {4, 5}. Node 2 is fed by component 1 (A[2, 1]) and feeds
    it (A[1, 2]); node 3 likewise with component 2: one pair each, 2 in all. Without
    A[4, 3] component 2 is fed by nothing: 1 pair. The matrix is not changed."""
    A = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(6, 6)).tolil()
    A[2, 2] = A[3, 3] = -2.0
    A = A.tocsr()
    cavity = A.diagonal() < 0
    before = (A.data.copy(), A.indices.copy(), A.indptr.copy())
    assert cavity_coupling_pairs(A, cavity) == 2
    for a, b in zip(before, (A.data, A.indices, A.indptr), strict=True):
        np.testing.assert_array_equal(a, b)
    A = A.tolil()
    A[4, 3] = 0.0
    A = A.tocsr()
    A.eliminate_zeros()
    assert cavity_coupling_pairs(A, cavity) == 1
    assert cavity_coupling_pairs(A, np.zeros(6, dtype=bool)) == 0


def test_cavity_last_order():
    """The pressure unknowns keep their order; the cavitated ones follow, sorted along
    the sliding direction; on a periodic film the sort starts after the widest stretch
    without a cavitated unknown (here from 9 to 1 across the seam at 10)."""
    order = np.array([5, 3, 0, 1, 4, 2, 6])
    cavity = np.array([True, False, True, False, False, True, True])
    x = np.array([9.5, 0.0, 0.2, 5.0, 6.0, 1.0, 9.0])
    new = cavity_last(order, cavity, x, period=10.0)
    np.testing.assert_array_equal(new, [3, 1, 4, 6, 0, 2, 5])
    np.testing.assert_array_equal(cavity_last(order, cavity, x), [3, 1, 4, 2, 5, 6, 0])
    np.testing.assert_array_equal(cavity_last(order, np.zeros(7, dtype=bool), x), order)


def _newton_matrices(geom, n, ecc, speed, settings=None):
    """Every Newton matrix of a cold JFO solve by SuperLU, with the mesh order, the dofs'
    positions and the order the solver chose."""
    fm = ef.film_mesh(geom, *n)
    # SuperLU's orders are the subject: no band LU (DirectSettings.band_max_width)
    settings = SolverSettings() if settings is None else settings
    settings = dataclasses.replace(settings, direct=dataclasses.replace(settings.direct, band_max_width=0))
    caps = []
    orig = solvers.LinearSolver.newton_order

    def spy(self, A):
        chosen = orig(self, A)
        caps.append((A.copy(), self.order, self.position, chosen))
        return chosen

    solvers.LinearSolver.newton_order = spy
    try:
        sol = ef.solve_film(fm, geom, ef.Lubricant.newtonian(viscosity=0.01), eccentricity=ecc,
                            speed=speed, nested=False, solver_settings=settings)
    finally:
        solvers.LinearSolver.newton_order = orig
    return caps, sol


def test_cavity_last_where_it_pays():
    """The predictor's two regimes, on the Newton matrices of a cold JFO solve at
    120 x 40. L/D = 1 with a supply groove across the width at h_max (the ROSS
    comparison's bearing, eps 0.6): the film reforms only at the groove, at most 41
    rupture-reformation pairs against the limit 8 sqrt(n) = 545, the solver takes the
    cavity-last order, and its LU has 0.85 to 0.86 times the mesh order's fill
    (asserted below 0.92, a margin for SuperLU's supernode choices). The test rig
    with its supply hole at eps 0.8: the film reforms behind the hole, 3042 pairs
    and more, the solver keeps the mesh order, where the cavity-last one would have
    1.36 to 1.58 times its fill (asserted above 1.2)."""
    groove = ef.BearingGeometry(diameter=0.1, width=0.1, radial_clearance=1e-4,
                                supply=[ef.SupplyGroove(angle=np.pi, arc_width=1e-3, pressure=0.0)])
    hole = ef.BearingGeometry(diameter=47.8e-3, width=17.2e-3, radial_clearance=24e-6,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
    for geom, ecc, speed, pays in ((groove, (0.6e-4, 0.0), 100.0, True),
                                   (hole, (0.0, 0.8 * 24e-6), 300.0, False)):
        caps, _ = _newton_matrices(geom, (120, 40), ecc, speed)
        with_cavity = [c for c in caps if np.any(c[0].diagonal() < 0)]
        assert len(with_cavity) >= 3
        for A, order, position, chosen in with_cavity:
            cavity = A.diagonal() < 0
            limit = DirectSettings().cavity_last_pairs * np.sqrt(A.shape[0])
            assert (cavity_coupling_pairs(A, cavity) <= limit) == pays
            assert (chosen is not order) == pays
            ratio = OrderedLU(A, cavity_last(order, cavity, *position)).nnz / OrderedLU(A, order).nnz
            assert ratio < 0.92 if pays else ratio > 1.2


def test_cavity_last_does_not_change_the_answer():
    """The cavity-last order solves the same Newton systems: on the groove bearing the
    film with it and with the mesh order alone agree to 1e-9 of p_max (Newton's
    tolerance 1e-10), and the residual of the ordered LU is round-off (1e-12)."""
    geom = ef.BearingGeometry(diameter=0.1, width=0.1, radial_clearance=1e-4,
                              supply=[ef.SupplyGroove(angle=np.pi, arc_width=1e-3, pressure=0.0)])
    # 2790 dofs: the mesh order only with mesh_order_min_dofs below that
    caps, sol = _newton_matrices(geom, (90, 30), (0.6e-4, 0.0), 100.0,
                                 SolverSettings(direct=DirectSettings(mesh_order_min_dofs=0)))
    A, _, _, chosen = caps[-1]
    b = np.random.default_rng(3).standard_normal(A.shape[0])
    x = solvers.factorize(A, order=chosen).solve(b)
    assert np.linalg.norm(A @ x - b) < 1e-12 * np.linalg.norm(b)
    mesh_order_only = SolverSettings(direct=DirectSettings(cavity_last=False, mesh_order_min_dofs=0))
    caps0, sol0 = _newton_matrices(geom, (90, 30), (0.6e-4, 0.0), 100.0, mesh_order_only)
    assert all(c[3] is c[1] for c in caps0)
    assert any(c[3] is not c[1] for c in caps)
    p, p0 = np.asarray(sol.pressure), np.asarray(sol0.pressure)
    assert np.abs(p - p0).max() < 1e-9 * np.abs(p0).max()
    assert np.abs(np.asarray(sol.fill_fraction) - np.asarray(sol0.fill_fraction)).max() < 1e-9
