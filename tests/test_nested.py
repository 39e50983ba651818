"""The nested start (grid sequencing) of the steady film solve and its P1 interpolation."""

import numpy as np
import pytest
import scipy.sparse as sp

import ehdfem as ef
from ehdfem.ehd.instant import _coarse_mesh
from ehdfem.film.newton import NewtonHistory
from ehdfem.film.prolong import prolongate
from ehdfem.linalg import sparse
from ehdfem.linalg.settings import NestedSettings, NewtonSettings, SolverSettings

OMEGA = 3000 * 2 * np.pi / 60
#: the local active-set rounds off
NO_LOCAL_ROUNDS = SolverSettings(newton=NewtonSettings(local_max_rounds=0))
#: the local active-set rounds at every size (by default only from NewtonSettings.local_min_dofs)
LOCAL_ROUNDS = SolverSettings(newton=NewtonSettings(local_min_dofs=0))


@pytest.fixture(scope="module")
def rig():
    geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=24e-6,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
    return geom, ef.Lubricant.newtonian(viscosity=0.008)


def _shape(mesh):
    spec = mesh._cache.spec
    return spec.n_circumferential + 1, spec.n_axial + 1


def test_prolongation_exact_for_linear_fields(rig):
    # P1 interpolation reproduces a field linear in z (and periodic in x) exactly at
    # every fine node, the ones snapped onto the hole circle included: round-off only
    geom, _ = rig
    fine = ef.film_mesh(geom, 120, 30, axial_grading=0.6)
    coarse = _coarse_mesh(fine)
    f = prolongate(coarse, fine, (1.0 + 3.0 * coarse.z / geom.width)[:, None], _shape(coarse))
    assert np.max(np.abs(f[:, 0] - (1.0 + 3.0 * fine.z / geom.width))) < 1e-12


def test_prolongation_keeps_where_the_fine_dofs_lie(rig, monkeypatch):
    """The search for the coarse triangle of every fine dof runs once per (coarse mesh,
    shape): a second interpolation onto the same mesh, of other values, only applies the
    kept weights and gives what a fresh search gives, bit for bit; another coarse mesh is
    searched afresh."""
    from ehdfem.film import prolong

    geom, _ = rig
    fine = ef.film_mesh(geom, 120, 30)
    coarse = _coarse_mesh(fine)
    searches = []
    locate = prolong._locate
    monkeypatch.setattr(prolong, "_locate", lambda *a: searches.append(a[0]) or locate(*a))
    rng = np.random.default_rng(3)
    v1, v2 = rng.standard_normal((coarse.n_dofs, 2)), rng.standard_normal((coarse.n_dofs, 2))
    prolongate(coarse, fine, v1, _shape(coarse))
    f2 = prolongate(coarse, fine, v2, _shape(coarse))
    assert len(searches) == 1
    fresh = ef.film_mesh(geom, 120, 30)  # nothing kept on it
    assert np.array_equal(prolongate(coarse, fresh, v2, _shape(coarse)), f2)
    other = ef.film_mesh(geom, 40, 10)
    prolongate(other, fine, rng.standard_normal((other.n_dofs, 1)), _shape(other))
    assert len(searches) == 3 and searches[-1] is other


def test_an_equal_geometry_gets_the_nested_start(rig):
    """The coarse levels are built from the mesh's own geometry: a solve given another
    object with the same dimensions and supply gets the nested start all the same (and the
    same film), one with another supply (the mesh still fits it) starts cold."""
    geom, oil = rig
    mesh = ef.film_mesh(geom, 96, 24)
    kw = dict(eccentricity=(0.0, 0.8 * 24e-6), speed=OMEGA)
    dims = dict(diameter=geom.diameter, width=geom.width, radial_clearance=geom.radial_clearance)
    same = ef.BearingGeometry(**dims, supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
    assert same is not geom and same == geom
    a = ef.solve_film(mesh, geom, oil, **kw)
    b = ef.solve_film(mesh, same, oil, **kw)
    assert a.extras["coarse_newton_iterations"] > 0
    assert b.extras["coarse_newton_iterations"] == a.extras["coarse_newton_iterations"]
    assert np.array_equal(np.asarray(a.pressure), np.asarray(b.pressure))
    other = ef.BearingGeometry(**dims, supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=2e5)])
    assert ef.solve_film(mesh, other, oil, **kw).extras["coarse_newton_iterations"] == 0


def test_prolongation_second_order(rig):
    # a smooth periodic field: the nodal interpolation error of P1 falls as h^2
    # (second order)
    geom, _ = rig
    errs = []
    for n in [(96, 24), (192, 48), (384, 96)]:
        fine = ef.film_mesh(geom, *n)
        coarse = _coarse_mesh(fine)

        def field(m):
            return np.cos(m.x / geom.radius) * np.sin(np.pi * m.z / geom.width)

        f = prolongate(coarse, fine, field(coarse)[:, None], _shape(coarse))
        errs.append(np.max(np.abs(f[:, 0] - field(fine))))
    # observed order over the two halvings (the max-norm ratios per halving are
    # uneven, 2.9 and 5.8, because the grid lines moved onto the hole edges sit at
    # different relative positions on each mesh): 2.04 measured
    order = np.log(errs[0] / errs[2]) / np.log(4.0)
    assert 1.8 < order < 2.3, errs


def test_fine_iterations_independent_of_the_mesh(rig):
    # the test rig's cold start without the local active-set rounds needs 7, 9 Newton
    # iterations at 3.7e3, 1.5e4 dofs (the free boundary creeps a few rows per
    # active-set step); from the nested start the fine mesh needs 2 to 5 at every size
    # (measured 4, 2), and the coarse levels cost at most 2 fine iterations (measured 1.0
    # and 1.3)
    geom, oil = rig
    cold, nested = [], []
    for n in [(120, 30), (240, 60)]:
        mesh = ef.film_mesh(geom, *n)
        kw = dict(eccentricity=(0.0, 0.8 * 24e-6), speed=OMEGA)
        a = ef.solve_film(mesh, geom, oil, nested=False, solver_settings=NO_LOCAL_ROUNDS, **kw)
        b = ef.solve_film(mesh, geom, oil, **kw)  # default: nested from NestedSettings.auto_dofs
        assert mesh.n_dofs >= NestedSettings().auto_dofs
        # the same discrete solution, both to the Newton tolerance 1e-10
        assert np.max(np.abs(a.pressure - b.pressure)) < 1e-9 * a.p_max
        cold.append(a.history.iterations)
        nested.append(b.history.iterations)
        assert b.extras["coarse_newton_iterations"] > 0
        assert 0.0 < b.extras["coarse_work"] < 2.0
    assert cold[1] > cold[0]          # the plain cold count grows with the mesh
    assert max(nested) <= 5 and nested[1] <= nested[0] + 1
    assert nested[1] < cold[1]


def test_local_rounds_keep_the_cold_start_flat(rig):
    # The local active-set rounds (NewtonSettings.local_max_rounds, SuperLU; here at every
    # size, local_min_dofs 0): from the
    # clipped linear start, without them the test rig takes 7, 9, 12 Newton iterations
    # from 3.7e3 to 5.3e4 dofs; with them 6, 5, 5, with 2 to 17 band solves in between.
    # The answer is the same discrete solution: both converge to the Newton tolerance
    # 1e-10 (scaled residual), so the pressures agree to 1e-9 of p_max (measured 5e-15).
    geom, oil = rig
    kw = dict(eccentricity=(0.0, 0.8 * 24e-6), speed=OMEGA, nested=False)
    plain, local = [], []
    for n in [(120, 30), (240, 60), (480, 110)]:
        mesh = ef.film_mesh(geom, *n)
        a = ef.solve_film(mesh, geom, oil, solver_settings=NO_LOCAL_ROUNDS, **kw)
        b = ef.solve_film(mesh, geom, oil, solver_settings=LOCAL_ROUNDS, **kw)
        assert a.history.local_solves == 0 and b.history.local_solves > 0
        assert np.max(np.abs(a.pressure - b.pressure)) < 1e-9 * a.p_max
        plain.append(a.history.iterations)
        local.append(b.history.iterations)
    assert plain[-1] >= plain[0] + 3, plain       # measured 7 -> 12
    assert max(local) <= 6 and local[-1] <= local[0], local  # measured 6, 5, 5


def test_local_rounds_with_amg(rig):
    # AMG's Newton takes the rounds too (NewtonSettings.local_rounds_amg): fewer fine steps,
    # the same film. Both solves end at the Newton tolerance 1e-10, with inexact Krylov
    # steps, so the pressures agree to the conditioning times it (test_linear_solvers:
    # measured below 4e-12 of p_max; here 2.7e-10 of p_max; asserted 1e-8)
    geom, oil = rig
    mesh = ef.film_mesh(geom, 240, 60)
    kw = dict(eccentricity=(0.0, 0.8 * 24e-6), speed=OMEGA, nested=False, linear_solver="amg")
    on = ef.solve_film(mesh, geom, oil, **kw)
    off = ef.solve_film(mesh, geom, oil, **kw,
                        solver_settings=SolverSettings(newton=NewtonSettings(local_rounds_amg=False)))
    assert on.history.linear_solver == "amg" and on.history.local_solves > 0
    assert off.history.local_solves == 0
    assert on.history.iterations < off.history.iterations  # measured 5 against 10
    assert np.max(np.abs(on.pressure - off.pressure)) < 1e-8 * off.p_max


def test_local_rounds_only_on_large_films(rig):
    # below NewtonSettings.local_min_dofs free dofs (default 8000) the rounds are not taken:
    # there the Newton steps they save cost less than the rounds (docs/dev/small_films.md);
    # the answer is the same discrete solution (Newton tolerance 1e-10; measured 1.4e-15)
    geom, oil = rig
    mesh = ef.film_mesh(geom, 120, 30)  # 3720 dofs
    kw = dict(eccentricity=(0.0, 0.8 * 24e-6), speed=OMEGA, nested=False)
    a = ef.solve_film(mesh, geom, oil, **kw)
    b = ef.solve_film(mesh, geom, oil, solver_settings=LOCAL_ROUNDS, **kw)
    assert NewtonSettings().local_min_dofs > mesh.n_dofs
    assert a.history.local_solves == 0 and b.history.local_solves > 0
    assert np.max(np.abs(a.pressure - b.pressure)) < 1e-9 * a.p_max


def test_local_rounds_skip_a_band_too_large(rig):
    # a band above NewtonSettings.local_max_fraction of the free dofs is left to the global steps:
    # with the fraction 0 no band is solved, and the answer is the same
    geom, oil = rig
    mesh = ef.film_mesh(geom, 120, 30)
    kw = dict(eccentricity=(0.0, 0.8 * 24e-6), speed=OMEGA, nested=False)
    a = ef.solve_film(mesh, geom, oil, solver_settings=LOCAL_ROUNDS, **kw)
    b = ef.solve_film(mesh, geom, oil, **kw, solver_settings=SolverSettings(
        newton=NewtonSettings(local_max_fraction=0.0, local_min_dofs=0)))
    assert a.history.local_solves > 0 and b.history.local_solves == 0
    assert np.max(np.abs(a.pressure - b.pressure)) < 1e-9 * a.p_max


def test_coarse_meshes_cached_and_small_meshes_not_nested(rig):
    geom, oil = rig
    mesh = ef.film_mesh(geom, 120, 30)
    c1 = _coarse_mesh(mesh)
    assert _coarse_mesh(mesh) is c1 and c1.n_dofs < mesh.n_dofs / 3
    small = ef.film_mesh(geom, 40, 10)
    assert _coarse_mesh(small) is None
    sol = ef.solve_film(small, geom, oil, eccentricity=(0.0, 0.8 * 24e-6), speed=OMEGA, nested=True)
    assert sol.extras["coarse_newton_iterations"] == 0


def test_nested_not_used_for_warm_or_transient_solves(rig):
    geom, oil = rig
    mesh = ef.film_mesh(geom, 120, 30)
    kw = dict(eccentricity=(0.0, 0.8 * 24e-6), speed=OMEGA)
    first = ef.solve_film(mesh, geom, oil, **kw)
    again = ef.solve_film(mesh, geom, oil, initial=first, **kw)
    assert again.extras["coarse_newton_iterations"] == 0
    assert again.history.iterations <= 1


def test_failed_nested_start_falls_back_to_the_linear_start(rig, monkeypatch, caplog):
    # a fine solve that does not converge from the interpolated start is repeated from the
    # linear start, with a warning, and gives the cold solution
    import ehdfem.ehd.instant as ehd

    geom, oil = rig
    mesh = ef.film_mesh(geom, 120, 30)
    kw = dict(eccentricity=(0.0, 0.8 * 24e-6), speed=OMEGA)
    cold = ef.solve_film(mesh, geom, oil, nested=False, **kw)
    real = ehd.solve_film_problem

    def failing_from_warm_start(prob, cavitation, **k):
        if k.get("initial") is not None and prob.K.shape[0] == mesh.n_dofs:
            raise ef.ConvergenceError("forced", history=NewtonHistory(residuals=(1.0,), steps=(),
                                                                      converged=False))
        return real(prob, cavitation, **k)

    monkeypatch.setattr(ehd, "solve_film_problem", failing_from_warm_start)
    with caplog.at_level("WARNING", logger="ehdfem.ehd.instant"):
        sol = ef.solve_film(mesh, geom, oil, **kw)
    assert "nested start" in caplog.text
    assert sol.extras["coarse_newton_iterations"] == 0
    assert sol.history.iterations == cold.history.iterations
    assert np.max(np.abs(sol.pressure - cold.pressure)) < 1e-12 * cold.p_max


def test_coarse_levels_use_the_loose_tolerance(rig, monkeypatch):
    # every coarse level is solved to NestedSettings.coarse_tol (1e-6), the fine mesh to the
    # tolerance asked for; the answer is still the cold one to 1e-9 of p_max, because
    # the fine level's own Newton iterations reach 1e-10 whatever the start
    import ehdfem.ehd.instant as ehd

    geom, oil = rig
    mesh = ef.film_mesh(geom, 240, 60)  # two coarse levels: 120 x 30 and 60 x 15
    kw = dict(eccentricity=(0.0, 0.8 * 24e-6), speed=OMEGA)
    cold = ef.solve_film(mesh, geom, oil, nested=False, **kw)
    real = ehd.solve_film_problem
    seen = []

    def spy(prob, cavitation, **k):
        out = real(prob, cavitation, **k)
        seen.append((prob.K.shape[0], k["tol"], out.history.residuals[-1]))
        return out

    monkeypatch.setattr(ehd, "solve_film_problem", spy)
    sol = ef.solve_film(mesh, geom, oil, tol=1e-10, **kw)
    sizes = [n for n, _, _ in seen]
    assert sizes == sorted(sizes) and sizes[-1] == mesh.n_dofs and len(sizes) == 3
    for _n, tol, res in seen[:-1]:
        assert tol == NestedSettings().coarse_tol and res < tol
    assert seen[-1][1] == 1e-10 and seen[-1][2] < 1e-10
    assert np.max(np.abs(sol.pressure - cold.pressure)) < 1e-9 * cold.p_max


def test_band_rings_and_block_match_the_dense_formulation():
    # sparse.rings (breadth first over the front's rows) is the band of the
    # repeated products ``band + G @ band > 0``; sparse.principal_block is X[idx][:, idx]
    rng = np.random.default_rng(3)
    G = sp.random(300, 300, density=0.01, random_state=rng, format="csr")
    G = (abs(G) + abs(G).T + sp.identity(300)).tocsr()
    seeds = np.zeros(300, dtype=bool)
    seeds[rng.choice(300, 4, replace=False)] = True
    band = seeds.astype(float)
    for rings in range(4):
        assert np.array_equal(sparse.rings(G, seeds, rings), np.flatnonzero(band))
        band = ((band + G @ band) > 0).astype(float)
    X = sp.random(300, 300, density=0.05, random_state=rng, format="csr")
    idx = np.flatnonzero(band)
    B = sparse.principal_block(X[idx], idx)
    assert B.format == "csc" and B.shape == (idx.size, idx.size)
    assert np.array_equal(B.toarray(), X[idx][:, idx].toarray())
    # sparse.row_indices gathers A[rows].indices: empty rows, repeats, any order
    for rows in (np.array([5, 0, 299, 5]), np.arange(300), np.array([], dtype=np.int64),
                 np.flatnonzero(np.diff(X.indptr) == 0)[:3]):
        np.testing.assert_array_equal(sparse.row_indices(X, rows), X[rows].indices)
