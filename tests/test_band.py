"""The band LU of narrow films: the ring order, the factors, and their use in the film solves."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import ehdfem as ef
from ehdfem.linalg import band as band_module
from ehdfem.linalg import solvers
from ehdfem.linalg.band import BandLayout, BandLU, BandTooWide, band_width, ring_order
from ehdfem.linalg.settings import DirectSettings, SolverSettings


def _strip(nx, nz, rng, *, periodic=False, zero_diagonal=0.0):
    """A P1-like seven-point matrix on an nx x nz grid (the rings shuffled), nonsymmetric,
    with a fraction of its diagonal zero (so the LU must pivot); and the x of every unknown."""
    I = np.arange(nx * nz).reshape(nx, nz)
    rows, cols = [], []
    for di, dj in ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, -1)):
        ii, jj = np.meshgrid(np.arange(nx), np.arange(nz), indexing="ij")
        i2, j2 = ii + di, jj + dj
        keep = (j2 >= 0) & (j2 < nz)
        if periodic:
            i2 = np.mod(i2, nx)
        else:
            keep &= (i2 >= 0) & (i2 < nx)
        rows.append(I[ii[keep], jj[keep]])
        cols.append(I[i2[keep], j2[keep]])
    r, c = np.concatenate(rows), np.concatenate(cols)
    v = rng.standard_normal(r.size)
    v[r == c] = np.where(rng.random(nx * nz) < zero_diagonal, 0.0, 6.0 + rng.random(nx * nz))
    A = sp.csr_matrix((v, (r, c)), shape=(nx * nz,) * 2)
    A.eliminate_zeros()
    # the rings numbered in a random order, each ring's nodes across the width in turn (as a
    # film mesh numbers them)
    perm = (rng.permutation(nx)[:, None] * nz + np.arange(nz)).ravel()
    x = np.repeat(np.arange(nx, dtype=float), nz) * 0.1
    return A[perm][:, perm].tocsr(), x[perm]


@pytest.mark.parametrize("zero_diagonal", [0.2, 0.0])
@pytest.mark.parametrize("seed", range(4))
def test_band_lu_solves_to_round_off(seed, zero_diagonal):
    """Nonsymmetric strips in a shuffled ring numbering, with a fifth of their diagonal zero
    (no LU without pivoting: LAPACK's factors and dgbtrs) or a dominant diagonal (no row
    interchange: the two triangular bands and dtbsv / dtbtrs): x = A^-1 b for one and for 17
    right-hand sides, normwise backward error below 1e-14 (partial pivoting: growth is modest
    on these), and equal to SuperLU's solution to 1e-10 relative (the condition numbers are
    up to about 1e4)."""
    rng = np.random.default_rng(seed)
    A, x = _strip(40, 9, rng, zero_diagonal=zero_diagonal)
    lu = BandLU(A, ring_order(x))
    assert (lu.interchanges > 0) == (zero_diagonal > 0)
    n = A.shape[0]
    assert lu.nnz == n * ((2 * lu.kl + lu.ku + 1) if lu.interchanges else (lu.kl + lu.ku + 2))
    assert (lu.kl, lu.ku) == band_width(A, ring_order(x))
    assert lu.kl <= 10 and lu.ku <= 10  # one ring of 9 and the diagonal neighbour
    ref = spla.splu(A.tocsc())
    for b in (rng.standard_normal(A.shape[0]), rng.standard_normal((A.shape[0], 17))):
        y = lu.solve(b)
        assert y.shape == b.shape
        err = np.abs(A @ y - b).max() / (abs(A).sum(axis=1).max() * np.abs(y).max() + np.abs(b).max())
        assert err < 1e-14
        assert np.abs(y - ref.solve(b)).max() < 1e-10 * np.abs(y).max()


def test_a_band_layout_serves_every_matrix_on_its_pattern():
    """A layout computed once for a pattern gives the factors of any matrix stored on it
    (new values, the same indices) bit for bit as a fresh BandLU does; a matrix on another
    pattern does not match it and is laid out afresh; an order that contradicts the layout,
    or neither an order nor a matching layout, is a ValueError."""
    rng = np.random.default_rng(7)
    A, x = _strip(30, 7, rng, zero_diagonal=0.2)
    A.sum_duplicates()  # canonical (sorted indices), as the Newton matrices are
    order = ring_order(x)
    layout = BandLayout(A, order)
    assert (layout.kl, layout.ku) == band_width(A, order) and layout.ldab == 2 * layout.kl + layout.ku + 1
    A2 = A.copy()
    A2.data = rng.standard_normal(A.nnz) + np.where(A.indices == np.repeat(np.arange(A.shape[0]),
                                                                            np.diff(A.indptr)), 5.0, 0.0)
    assert layout.matches(A2)
    b = rng.standard_normal((A.shape[0], 3))
    assert np.array_equal(BandLU(A2, layout=layout).solve(b), BandLU(A2, order).solve(b))
    A3, _ = _strip(30, 7, np.random.default_rng(8), zero_diagonal=0.2)  # another pattern
    assert not layout.matches(A3) and not layout.matches(A2.tocsc())
    y = BandLU(A3, order, layout=layout).solve(b)
    assert np.abs(A3 @ y - b).max() < 1e-12 * np.abs(b).max() * np.abs(y).max()
    with pytest.raises(ValueError, match="order differs from the layout"):
        BandLU(A2, order[::-1], layout=layout)
    with pytest.raises(ValueError, match="needs an order"):
        BandLU(A3, layout=layout)


def test_ring_order_cuts_or_folds_a_periodic_strip():
    """Periodic 60 x 12 strips. Uncut, the folded order's band is at most two rings and two
    neighbours wide (kl, ku <= 26; measured 25), against the whole matrix for the order cut
    at a gap that is not there (the seam). Cut by a missing ring (a line of fixed
    unknowns): the cut order starts behind the gap and the band is one ring and its
    diagonal neighbour wide (kl = ku = 13), narrower than the fold's."""
    rng = np.random.default_rng(0)
    A, x = _strip(60, 12, rng, periodic=True)
    period = 6.0
    folded, cut = ring_order(x, period, cut=False), ring_order(x, period, cut=True)
    for o in (folded, cut):
        assert np.array_equal(np.sort(o), np.arange(A.shape[0]))
    assert max(band_width(A, folded)) <= 26
    assert max(band_width(A, cut)) > A.shape[0] // 2  # the seam, unfolded
    keep = x != 2.0  # the ring at x = 2.0 fixed
    Ac, xc = A[keep][:, keep], x[keep]
    order = ring_order(xc, period, cut=True)
    assert band_width(Ac, order) == (13, 13)
    assert np.all(np.diff(np.mod(xc[order] - 2.1, period)) >= 0)  # from behind the cut on
    assert max(band_width(Ac, ring_order(xc, period, cut=False))) > 13


def test_ring_order_folds_graded_rings_by_count():
    """A graded strip (ring spacing growing tenfold round the circumference): the fold counts
    rings, so its band stays two rings and two neighbours wide (kl, ku <= 26)."""
    rng = np.random.default_rng(1)
    A, x = _strip(60, 12, rng, periodic=True)
    graded = (np.geomspace(1.0, 10.0, 60).cumsum() / 10.0)[np.rint(x / 0.1).astype(int)]
    assert max(band_width(A, ring_order(graded, 40.0, cut=False))) <= 26


def test_ring_order_of_a_non_periodic_film_and_its_inputs():
    """Without a period the rings are taken in increasing x, each ring's unknowns in their
    own numbering; an empty film has an empty order; x must be one-dimensional."""
    x = np.array([0.3, 0.1, 0.2, 0.1, 0.3, 0.2])
    assert ring_order(x).tolist() == [1, 3, 2, 5, 0, 4]
    assert ring_order(np.zeros(0)).size == 0
    with pytest.raises(ValueError, match="x must be one-dimensional"):
        ring_order(np.zeros((2, 3)))


def test_band_lu_refuses_a_singular_matrix_and_bad_input():
    """A zero column is an exactly singular pivot: RuntimeError as SuperLU raises it (the
    solver then tries SuperLU, and a Newton step reports a ConvergenceError). A non-square
    matrix, an order of the wrong length and b of the wrong length are ValueErrors; a band
    wider than ``max_width`` is BandTooWide, naming both."""
    A = sp.csr_matrix(np.array([[1.0, 2.0, 0.0], [3.0, 4.0, 0.0], [0.0, 5.0, 0.0]]))
    with pytest.raises(RuntimeError, match="exactly singular"):
        BandLU(A, np.arange(3))
    with pytest.raises(ValueError, match="square"):
        BandLU(sp.csr_matrix(np.ones((2, 3))), np.arange(2))
    with pytest.raises(ValueError, match="order must have shape"):
        BandLU(sp.identity(3, format="csr"), np.arange(2))
    with pytest.raises(ValueError, match="b must have 3 rows"):
        BandLU(sp.identity(3, format="csr"), np.arange(3)).solve(np.ones(4))
    # a band wider than asked for is refused before anything is allocated
    tri = sp.diags([np.ones(4), 2 * np.ones(5), np.ones(4)], [-1, 0, 1], format="csr")
    assert (BandLU(tri, np.arange(5), max_width=2).kl, BandLU(tri, np.arange(5)).ku) == (1, 1)
    with pytest.raises(BandTooWide, match=r"kl \+ ku = 2 wider than max_width=1"):
        BandLU(tri, np.arange(5), max_width=1)


def test_band_max_width_is_checked():
    """The setting is an integer >= 0; the error names it and the value."""
    with pytest.raises(ValueError, match=r"band_max_width must be an integer >= 0, got -1"):
        DirectSettings(band_max_width=-1)
    with pytest.raises(ValueError, match=r"band_max_width must be an integer >= 0, got 12.5"):
        DirectSettings(band_max_width=12.5)


@pytest.fixture
def groove_bearing():
    """The ROSS comparison's bearing: L/D = 1, a supply groove across the width at h_max."""
    geom = ef.BearingGeometry(diameter=0.1, width=0.1, radial_clearance=1e-4,
                              supply=[ef.SupplyGroove(angle=np.pi, arc_width=1e-3, pressure=0.0)])
    return geom, ef.Lubricant.newtonian(viscosity=0.01)


def test_narrow_films_take_the_band_lu_and_give_the_same_film(groove_bearing):
    """120 x 20, the groove cutting the strip: every factorisation of the JFO solve is a band
    LU (kl + ku = 39: 19 free nodes per ring and the diagonal neighbour); with
    ``band_max_width`` 38 or 0 none is, and the films agree to 1e-12 of p_max (both Newton
    solves converge to 1e-10 of the residual, through the same active sets; measured 1e-15)."""
    geom, oil = groove_bearing
    mesh = ef.film_mesh(geom, 120, 20)
    kw = dict(eccentricity=(0.6e-4, 0.0), speed=100.0, nested=False)
    band = ef.solve_film(mesh, geom, oil, **kw)
    h = band.history
    assert h.factorizations >= 1 and h.band_factorizations == h.factorizations
    for width in (38, 0):
        s = SolverSettings(direct=DirectSettings(band_max_width=width))
        lu = ef.solve_film(mesh, geom, oil, solver_settings=s, **kw)
        assert lu.history.band_factorizations == 0 and lu.history.factorizations >= 1
        assert np.abs(np.asarray(lu.pressure) - band.pressure).max() < 1e-12 * band.p_max
        assert np.abs(np.asarray(lu.fill_fraction) - band.fill_fraction).max() < 1e-12


def test_a_kept_mesh_keeps_its_band_layouts(groove_bearing, monkeypatch):
    """The ring order and the band layouts of a film's matrices are kept with its mesh: a
    second solve on the same mesh lays out no band (the first lays out the linear start's
    and the Newton matrices' patterns) and gives the same film bit for bit."""
    geom, oil = groove_bearing
    mesh = ef.film_mesh(geom, 120, 20)
    kw = dict(eccentricity=(0.6e-4, 0.0), speed=100.0, nested=False)
    built = []
    orig = band_module.BandLayout.__init__

    def counting(self, A, order):
        built.append(A.shape)
        orig(self, A, order)

    monkeypatch.setattr(band_module.BandLayout, "__init__", counting)
    first = ef.solve_film(mesh, geom, oil, **kw)
    n_first = len(built)
    again = ef.solve_film(mesh, geom, oil, **kw)
    assert 1 <= n_first <= first.history.band_factorizations + 1  # the linear start's, the Newton's
    assert len(built) == n_first
    assert again.history.band_factorizations == first.history.band_factorizations >= 1
    assert np.array_equal(np.asarray(again.pressure), np.asarray(first.pressure))


def test_a_film_too_wide_for_the_band_keeps_no_layouts(groove_bearing):
    """A film whose first matrix is wider than ``band_max_width`` in its ring order goes to
    SuperLU, and its workspace keeps the order's width but no band layout (at 2e5 dofs a
    layout's maps would hold about 17 MB per pattern for nothing)."""
    geom, oil = groove_bearing
    mesh = ef.film_mesh(geom, 60, 10)
    narrow = SolverSettings(direct=DirectSettings(band_max_width=10))  # kl + ku = 19 here
    sol = ef.solve_film(mesh, geom, oil, eccentricity=(0.6e-4, 0.0), speed=100.0, nested=False,
                        solver_settings=narrow)
    assert sol.history.band_factorizations == 0 and sol.history.factorizations >= 1
    (entry,) = mesh._cache.solver_workspace["band_orders"]
    assert entry["width"] > 10 and entry["layouts"] == []


def test_a_failed_band_lu_falls_back_to_superlu(groove_bearing, monkeypatch):
    """Where the band LU meets an exactly singular pivot, the same matrix goes to SuperLU
    (whose threshold pivoting may still get through): the solve converges, no band LU counted."""
    geom, oil = groove_bearing
    mesh = ef.film_mesh(geom, 60, 10)

    def singular(A, order, **kw):
        raise RuntimeError("band LU: exactly singular pivot")

    monkeypatch.setattr(solvers, "BandLU", singular)
    sol = ef.solve_film(mesh, geom, oil, eccentricity=(0.6e-4, 0.0), speed=100.0, nested=False)
    assert sol.history.converged and sol.history.band_factorizations == 0
    assert sol.history.factorizations >= 1


def test_an_uncut_film_is_folded():
    """The test rig's film (a supply hole, nothing cuts the strip) at 48 x 12: the solver
    compares the cut and the folded order on its first matrix and keeps the fold (kl + ku =
    46 against the seam's whole width), every factorisation is a band LU, and the film
    equals SuperLU's to 1e-12 of p_max."""
    geom = ef.BearingGeometry(diameter=47.8e-3, width=17.2e-3, radial_clearance=24e-6,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
    oil = ef.Lubricant.newtonian(viscosity=8e-3)
    mesh = ef.film_mesh(geom, 48, 12)
    kw = dict(eccentricity=(0.0, 0.8 * 24e-6), speed=300.0, nested=False)
    chosen = []
    orig = solvers.LinearSolver.band_factors

    def spy(self, A):
        lu = orig(self, A)
        chosen.append((lu, None if lu is None else band_width(A, lu.order)))
        return lu

    solvers.LinearSolver.band_factors = spy
    try:
        band = ef.solve_film(mesh, geom, oil, **kw)
    finally:
        solvers.LinearSolver.band_factors = orig
    assert band.history.band_factorizations == band.history.factorizations >= 1
    assert all(lu is not None and sum(w) <= 50 for lu, w in chosen)
    superlu = SolverSettings(direct=DirectSettings(band_max_width=0))
    ref = ef.solve_film(mesh, geom, oil, solver_settings=superlu, **kw)
    assert np.abs(np.asarray(ref.pressure) - band.pressure).max() < 1e-12 * band.p_max


def test_a_non_finite_band_linear_start_falls_back_to_superlu(groove_bearing, monkeypatch):
    """The linear start (the Reynolds solution without cavitation) takes the band LU; where
    that gives a non-finite pressure, SuperLU's symmetric factorisation solves it instead and
    the linear film equals the one with the band LU off (to 1e-12 of p_max)."""
    geom, oil = groove_bearing
    mesh = ef.film_mesh(geom, 60, 10)
    kw = dict(eccentricity=(0.6e-4, 0.0), speed=100.0, cavitation="none")
    superlu = SolverSettings(direct=DirectSettings(band_max_width=0))
    ref = ef.solve_film(mesh, geom, oil, solver_settings=superlu, **kw)
    calls = []

    class NaNBand(solvers.BandLU):
        def solve(self, b):
            calls.append(1)
            return np.full_like(np.asarray(b, dtype=float), np.nan)

    monkeypatch.setattr(solvers, "BandLU", NaNBand)
    sol = ef.solve_film(mesh, geom, oil, **kw)
    assert calls  # the band LU was tried
    assert np.all(np.isfinite(sol.pressure))
    assert np.abs(np.asarray(sol.pressure) - ref.pressure).max() < 1e-12 * ref.p_max


def test_first_and_later_solves_agree_from_several_threads():
    """A factorisation's first solve goes through LAPACK's dgbtrs, the later ones through the
    two triangular bands copied out at the second solve: the same x to 1e-14 relative (two
    orders of the same substitutions). Four threads solving at once on a fresh factorisation
    (a Schur complement's columns) all get that x."""
    from concurrent.futures import ThreadPoolExecutor

    rng = np.random.default_rng(11)
    A, x = _strip(60, 11, rng)
    b = rng.standard_normal(A.shape[0])
    first = BandLU(A, ring_order(x))
    assert first.interchanges == 0
    y1 = first.solve(b)
    y2 = first.solve(b)
    assert np.abs(y1 - y2).max() < 1e-14 * np.abs(y1).max()
    fresh = BandLU(A, ring_order(x))
    with ThreadPoolExecutor(4) as pool:
        ys = list(pool.map(lambda _: fresh.solve(b), range(16)))
    for y in ys:
        assert np.abs(y - y1).max() < 1e-14 * np.abs(y1).max()
