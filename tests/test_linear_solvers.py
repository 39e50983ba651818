"""The film's linear solvers: SuperLU against AMG-preconditioned BiCGStab (inexact Newton).

Both paths must give the same film: every Newton solve ends with the scaled residual
below ``tol`` (1e-10 here) whichever linear solver took the steps, and the last Krylov
solves run to a relative residual of at most 0.1 tol / |rhs| or to a residual of at most
0.1 tol in the max norm (Newton's norm). So the pressures differ
by the conditioning of the Newton matrix times ~1e-10; measured 1e-13 to 4e-12 of
p_max on these meshes. The tests assert 1e-8 of p_max: four orders above the
measured agreement, and still 1e-8 is far below any discretisation error.
"""

import logging

import numpy as np
import pytest
import scipy.sparse as sp

import ehdfem as ef
from ehdfem._validation import ConvergenceError
from ehdfem.ehd.instant import BearingFilm, FilmCoupling, solve_instant
from ehdfem.film import newton
from ehdfem.linalg import amg, solvers
from ehdfem.linalg.settings import AMGSettings, DirectSettings, NewtonSettings, SolverSettings

OMEGA = 3000 * 2 * np.pi / 60
#: pressure agreement of the two solvers, relative to p_max (see the module docstring)
P_RTOL = 1e-8


@pytest.fixture(scope="module")
def rig():
    """The test-rig bearing (supply hole, long cavity) at eccentricity ratio 0.8."""
    geom = ef.BearingGeometry(diameter=47.8e-3, width=17.2e-3, radial_clearance=24e-6,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
    oil = ef.Lubricant.newtonian(viscosity=8e-3)
    mesh = ef.film_mesh(geom, 90, 22)
    return geom, oil, mesh


def _close(p, q):
    return np.abs(p - q).max() <= P_RTOL * np.abs(q).max()


def test_jfo_amg_matches_direct_with_cavitation(rig):
    geom, oil, mesh = rig
    e = (0.0, 0.8 * geom.radial_clearance)
    d = ef.solve_film(mesh, geom, oil, eccentricity=e, speed=OMEGA)
    a = ef.solve_film(mesh, geom, oil, eccentricity=e, speed=OMEGA, linear_solver="amg")
    assert np.min(d.fill_fraction) < 0.5  # a real cavity: the complementarity is active
    assert _close(a.pressure, d.pressure)
    assert np.abs(a.fill_fraction - d.fill_fraction).max() < 1e-8
    assert a.history.linear_solver == "amg" and d.history.linear_solver == "direct"
    assert len(a.history.krylov_iterations) == a.history.iterations
    assert a.history.hierarchy_builds >= 1 and d.history.krylov_iterations == ()
    # inexact Newton keeps the outer convergence: measured 5 (direct) and 6 (amg)
    assert a.history.iterations <= d.history.iterations + 3


def test_linear_reynolds_amg_matches_direct():
    # the linear Reynolds equation of a plane slider (negative pressures allowed)
    mesh = ef.rectangle_mesh(0.05, 0.05, 80, 80)
    kw = dict(gap=lambda x, z: 20e-6 * (2.0 - x / 0.05), speed=5.0, viscosity=0.02,
              pressure_bc={b: 0.0 for b in mesh.boundaries}, cavitation="none")
    d = ef.solve_reynolds(mesh, **kw)
    a = ef.solve_reynolds(mesh, linear_solver="amg", **kw)
    assert np.max(d.pressure) > 0.0
    assert _close(a.pressure, d.pressure)
    assert a.history.hierarchy_builds == 1


def test_reynolds_swift_stieber_amg_matches_direct(rig):
    geom, oil, mesh = rig
    e = (0.0, 0.6 * geom.radial_clearance)
    d = ef.solve_film(mesh, geom, oil, eccentricity=e, speed=OMEGA, cavitation="reynolds")
    a = ef.solve_film(mesh, geom, oil, eccentricity=e, speed=OMEGA, cavitation="reynolds",
                      linear_solver="amg")
    assert _close(a.pressure, d.pressure)


def test_global_unknowns_journal_position(rig):
    # the bordered Newton system (journal position): the Schur complement's columns
    # are Krylov solves on the same hierarchy
    geom, oil, mesh = rig
    W = (0.0, -2000.0)
    c = geom.radial_clearance
    e0 = (0.33 * c, -0.92 * c)  # near the equilibrium (0.30, -0.84) c: a steady instant from
    # the centre does not converge with either solver
    sd, ed = solve_instant(mesh, geom, oil, W, OMEGA, tol=1e-10, eccentricity0=e0)
    sa, ea = solve_instant(mesh, geom, oil, W, OMEGA, tol=1e-10, eccentricity0=e0, linear_solver="amg")
    assert np.abs(ea - ed).max() <= 1e-8 * geom.radial_clearance
    assert _close(sa.pressure, sd.pressure)
    assert np.linalg.norm(sa.force + np.array(W)) < 1e-8 * 2000.0
    # every Newton step made m + 1 = 3 Krylov solves of at least one iteration each
    assert all(k >= 3 for k in sa.history.krylov_iterations)


def _instant_auto(rig, amg_settings):
    """The journal position and the film solved together as :func:`solve_instant` does
    (load (0, -2000) N, tol 1e-10), with "auto" under ``amg_settings``."""
    geom, oil, mesh = rig
    e0 = (0.33 * geom.radial_clearance, -0.92 * geom.radial_clearance)  # as the test above
    film = BearingFilm(mesh, geom, oil, speed=OMEGA)
    cpl = FilmCoupling(film, e0, load=np.array([0.0, -2000.0]))
    return newton.solve_film_problem(None, "jfo", tol=1e-10, max_iter=60, coupling=cpl,
                                     linear_solver="auto", settings=SolverSettings(amg=amg_settings))


def test_auto_keeps_superlu_longer_with_global_unknowns(rig):
    """"auto" on a film alone switches to AMG at AMGSettings.min_dofs, with global unknowns
    (here the journal position, m = 2: m + 1 Krylov solves per Newton step) only at
    AMGSettings.min_dofs_coupled."""
    geom, oil, mesh = rig
    n = mesh.n_dofs
    defaults = AMGSettings()
    assert solvers.LinearSolver("auto", defaults.min_dofs).kind == "amg"
    assert solvers.LinearSolver("auto", defaults.min_dofs, border=2).kind == "direct"
    assert solvers.LinearSolver("auto", defaults.min_dofs_coupled, border=2).kind == "amg"
    s = _instant_auto(rig, AMGSettings(min_dofs=0))  # the film alone would take AMG
    assert n < defaults.min_dofs_coupled and s.history.linear_solver == "direct"
    s = _instant_auto(rig, AMGSettings(min_dofs=0, min_dofs_coupled=n // 2))
    assert s.history.linear_solver == "amg"


def test_static_equilibrium_with_amg(rig):
    geom, oil, _ = rig
    mesh = ef.film_mesh(geom, 60, 16)
    W = (0.0, -1500.0)
    d = ef.static_equilibrium(mesh, geom, oil, load=W, speed=OMEGA, tol=1e-9)
    a = ef.static_equilibrium(mesh, geom, oil, load=W, speed=OMEGA, tol=1e-9, linear_solver="amg")
    # both reach |F + W| / |W| < 1e-9: the positions agree to that order
    assert np.abs(a.eccentricity - d.eccentricity).max() < 1e-6 * geom.radial_clearance
    assert a.solution.history.linear_solver == "amg"


def test_auto_switch(rig):
    geom, oil, mesh = rig
    e = (0.0, 0.8 * geom.radial_clearance)
    small = ef.solve_film(mesh, geom, oil, eccentricity=e, speed=OMEGA, linear_solver="auto")
    assert mesh.n_dofs < AMGSettings().min_dofs and small.history.linear_solver == "direct"
    lower = SolverSettings(amg=AMGSettings(min_dofs=mesh.n_dofs // 2))
    big = ef.solve_film(mesh, geom, oil, eccentricity=e, speed=OMEGA, linear_solver="auto",
                        solver_settings=lower)
    assert big.history.linear_solver == "amg"
    assert _close(big.pressure, small.pressure)


@pytest.mark.parametrize("bad", ["lu", "AMG", None])
def test_bad_linear_solver_names_parameter(rig, bad):
    geom, oil, mesh = rig
    with pytest.raises(ValueError, match=r"linear_solver.*" + repr(bad).replace("'", ".")):
        ef.solve_film(mesh, geom, oil, eccentricity=(0.0, 1e-5), speed=OMEGA, linear_solver=bad)
    with pytest.raises(ValueError, match="linear_solver"):
        ef.solve_reynolds(mesh, gap=1e-5, speed=1.0, viscosity=0.01, linear_solver=bad)
    film = BearingFilm(mesh, geom, oil, speed=OMEGA)
    with pytest.raises(ValueError, match="linear_solver"):
        newton.solve_film_problem(film.state(np.array([0.0, 1e-5])).prob, "jfo", linear_solver=bad)


def _rig_problem(rig):
    geom, oil, mesh = rig
    film = BearingFilm(mesh, geom, oil, speed=OMEGA)
    return film.state(np.array([0.0, 0.8 * geom.radial_clearance])).prob


def test_nonconverging_krylov_raises_with_history(rig):
    prob = _rig_problem(rig)
    with pytest.raises(ConvergenceError, match="BiCGStab did not reach") as info:
        newton.solve_film_problem(prob, "jfo", linear_solver="amg", krylov_maxiter=1)
    h = info.value.history
    assert isinstance(h, solvers.KrylovHistory)
    assert len(h.residuals) >= 2 and h.residuals[-1] > h.rtol
    with pytest.raises(ValueError, match="krylov_maxiter"):
        newton.solve_film_problem(prob, "jfo", linear_solver="amg", krylov_maxiter=0)


def test_auto_falls_back_to_direct_with_warning(rig, caplog):
    prob = _rig_problem(rig)
    p_d = newton.solve_film_problem(prob, "jfo").pressure
    always_amg = SolverSettings(amg=AMGSettings(min_dofs=0))
    with caplog.at_level(logging.WARNING, logger="ehdfem.linalg.solvers"):
        out = newton.solve_film_problem(prob, "jfo", linear_solver="auto", krylov_maxiter=1,
                                        settings=always_amg)
    p_a, h = out.pressure, out.history
    assert any("solving this system with SuperLU" in r.getMessage() for r in caplog.records)
    assert h.linear_solver == "amg"
    assert _close(p_a, p_d)


def test_hierarchy_reuse_and_rebuild():
    from pyamg.gallery import poisson

    A = poisson((60, 60), format="csr")
    n = A.shape[0]
    keep = np.ones(n, dtype=bool)
    b = np.ones(n)
    ls = solvers.LinearSolver("amg", n)
    x1, it1 = ls.solve(A, b, rtol=1e-10, pattern=keep)
    x2, it2 = ls.solve(A, b, rtol=1e-10, pattern=keep)  # same matrix: reused
    assert (ls.builds, ls.reuses) == (1, 1) and it2 <= 2 * it1
    flip = keep.copy()
    flip[: n // 10] = False  # a tenth of the nodes changed: rebuilt
    x3, _ = ls.solve(A, b, rtol=1e-10, pattern=flip)
    assert (ls.builds, ls.reuses) == (2, 1)
    for x in (x1, x2, x3):
        assert np.linalg.norm(A @ x - b) <= 1e-10 * np.linalg.norm(b)


def test_reused_hierarchy_goes_on_or_rebuilds_from_its_iterate():
    """A reused hierarchy that misses its iteration limit while it still contracts goes
    on from its iterate instead of being rebuilt (test rig at 1e6 dofs: the last Newton
    step 17 -> 10 iterations, one build fewer); one that must be rebuilt hands the fresh
    one its iterate, so the fresh solve needs fewer iterations than from zero."""
    from pyamg.gallery import poisson

    A = poisson((60, 60), format="csr")
    n = A.shape[0]
    keep = np.ones(n, dtype=bool)
    b = np.ones(n)
    tight = 1e-13  # 5 iterations from zero (measured), the fresh solve to 1e-2 takes 1
    fresh = solvers.LinearSolver("amg", n)
    _, its_fresh = fresh.solve(A, b, rtol=tight, pattern=keep)
    # reuse_slack 0.1: the reused solve's limit is the minimum, 4 iterations, too few
    slack = AMGSettings(reuse_slack=0.1)
    ls = solvers.LinearSolver("amg", n, settings=SolverSettings(amg=slack))
    ls.solve(A, b, rtol=1e-2, pattern=keep)
    x, its = ls.solve(A, b, rtol=tight, pattern=keep)
    assert its_fresh > 4
    assert (ls.builds, ls.reuses) == (1, 1)  # went on: no rebuild
    assert np.linalg.norm(A @ x - b) <= tight * np.linalg.norm(b)
    assert its <= its_fresh + 2  # the same matrix: the reused hierarchy's rate is the fresh one's
    rebuild = AMGSettings(reuse_slack=0.1, rebuild_iterations=-1e9)  # a rebuild always "pays"
    ls = solvers.LinearSolver("amg", n, settings=SolverSettings(amg=rebuild))
    ls.solve(A, b, rtol=1e-2, pattern=keep)
    x, its = ls.solve(A, b, rtol=tight, pattern=keep)
    assert (ls.builds, ls.reuses) == (2, 0)
    assert np.linalg.norm(A @ x - b) <= tight * np.linalg.norm(b)
    # 4 reused iterations, then the fresh hierarchy from their iterate: fewer than its
    # own count from zero after them
    assert its < 4 + its_fresh


@pytest.fixture(scope="module")
def newton_systems():
    """The fine-level Newton systems (matrix, right-hand side, kept unknowns) of one AMG
    JFO solve of the test rig at 480 x 110 (5.2e4 free dofs), as LinearSolver gets them."""
    geom = ef.BearingGeometry(diameter=47.8e-3, width=17.2e-3, radial_clearance=24e-6,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
    oil = ef.Lubricant.newtonian(viscosity=8e-3)
    mesh = ef.film_mesh(geom, 480, 110)
    caught = []
    solve = solvers.LinearSolver.solve

    def spy(self, A, b, **kw):
        if kw.get("pattern") is not None and A.shape[0] > 40_000:
            caught.append((A.tocsr(), np.array(b), np.array(kw["pattern"])))
        return solve(self, A, b, **kw)

    solvers.LinearSolver.solve = spy
    try:
        ef.solve_film(mesh, geom, oil, eccentricity=(0.0, 0.8 * 24e-6), speed=OMEGA, linear_solver="amg")
    finally:
        solvers.LinearSolver.solve = solve
    return caught


def test_refreshed_hierarchy_after_few_switched_nodes(newton_systems):
    """Newton steps 2 and 3 of the rig (14 of 5.2e4 nodes switched between p and s, 2.7e-4;
    30 with the symmetric sweeps and 3 rings, whose Newton path differed):
    step 3 gets step 2's hierarchy with its fine level replaced and the rupture strip
    renewed. No new build, the answer to the same tolerance, and the iterations of a fresh
    hierarchy (measured 8 refreshed, 7 fresh; 2 more allowed). Step 1's hierarchy after 189 switched
    nodes (3.6e-3) is rebuilt."""
    (_, _, k0), (A1, b1, k1), (A2, b2, k2) = newton_systems[:3]
    n = A2.shape[0]
    switched = np.count_nonzero(k1 != k2)
    assert 0 < switched <= AMGSettings().refresh_fraction * n < np.count_nonzero(k0 != k2)
    fresh = solvers.LinearSolver("amg", n)
    _, its_fresh = fresh.solve(A2, b2, rtol=1e-6, pattern=k2)
    ls = solvers.LinearSolver("amg", n)
    ls.solve(A1, b1, rtol=1e-6, pattern=k1)
    x, its = ls.solve(A2, b2, rtol=1e-6, pattern=k2)
    assert (ls.builds, ls.reuses, ls.refreshes) == (1, 1, 1)
    fine = ls.ml.ml.levels[0]
    sign = np.where(A2.diagonal() < 0, -1.0, 1.0)  # the AMG path flips the cavity columns
    assert abs(fine.A - A2 @ sp.diags(sign)).max() == 0.0  # the fine level is step 3's matrix
    # the smoothers are still the sweeps the hierarchy was built with (pyamg's
    # change_solve_matrix would rebuild both with default arguments: forward sweeps)
    assert fine.presmoother.keywords["sweep"] == AMGSettings().presmoother[1]["sweep"] == "forward"
    assert fine.postsmoother.keywords["sweep"] == AMGSettings().postsmoother[1]["sweep"] == "backward"
    assert np.linalg.norm(A2 @ x - b2) <= 1e-6 * np.linalg.norm(b2)
    assert its <= its_fresh + 2
    A0, b0, _ = newton_systems[0]
    ls = solvers.LinearSolver("amg", n)
    ls.solve(A0, b0, rtol=1e-6, pattern=k0)
    ls.solve(A2, b2, rtol=1e-6, pattern=k2)
    assert (ls.builds, ls.refreshes) == (2, 0)


def test_extension_rule():
    """More iterations while the reused rate needs at most AMGSettings.rebuild_iterations more than a
    fresh hierarchy (the last fresh one: 1e-2 in 2 iterations, rate 0.1)."""
    ls = solvers.LinearSolver("amg", 10)
    ls.ml_its, ls.ml_rtol = 2, 1e-2
    # rate 0.1 (as fresh), at 1e-4, target 1e-6: 2 more needed, 1.5 x 2 = 3 granted
    assert ls._extension([1.0, 1e-1, 1e-2, 1e-3, 1e-4], 1e-6, 4) == 3
    # rate 0.5: 6.6 more against 3 + 2 for a fresh one: rebuild
    assert ls._extension([1.0, 0.5, 0.25, 0.125, 0.0625], 1e-3, 4) is None
    # rate 0.5 but close to the target: 1 more needed, 2 granted (the minimum)
    assert ls._extension([1.0, 0.5, 0.25, 0.125, 0.0625], 0.04, 4) == 2
    # no progress, or a non-finite residual: rebuild
    assert ls._extension([1.0, 1.0, 1.2], 1e-6, 2) is None
    assert ls._extension([1.0, np.nan], 1e-6, 1) is None


@pytest.fixture(scope="module")
def newton_matrix(newton_systems):
    """A Newton matrix of the test rig's JFO film at 480 x 110 (5.2e4 free dofs), as the
    AMG path sees it (the cavity columns' sign flipped), with its right-hand side and the
    unknown every node kept (True: p)."""
    A, b, keep = newton_systems[1]  # an active-set step: the free boundary still moving
    sign = np.where(A.diagonal() < 0, -1.0, 1.0)
    return (A @ sp.diags(sign)).tocsr(), b, keep


def test_weak_rows_are_the_rupture_boundary(newton_matrix):
    """The rows the preconditioner solves exactly are cavity rows next to the full film,
    widened into a thin strip: up to AMGSettings.weak_rings rings around a hundred-odd nodes of 5e4,
    each ring adding about two nodes per weak node (measured on this step: 136 weak rows,
    1045 strip nodes with 3 rings, 2395 with 8)."""
    A, _, keep = newton_matrix
    M = amg.amg_hierarchy(A)
    absA = abs(A).tocsr()
    weak = np.abs(A.diagonal()) < AMGSettings().weak_diag * np.asarray(absA.sum(axis=1)).ravel()
    assert 20 <= np.count_nonzero(weak) <= 0.01 * A.shape[0]
    assert not np.any(keep[weak])  # every weak row keeps s (a cavity node) ...
    coo = A.tocoo()
    near_film = np.zeros(A.shape[0], dtype=bool)
    near_film[coo.row[keep[coo.col]]] = True
    assert np.all(near_film[weak])  # ... with a full-film neighbour
    assert np.all(np.isin(np.flatnonzero(weak), M.strip))
    assert M.strip.size <= 3 * AMGSettings().weak_rings * np.count_nonzero(weak)
    assert M.strip.size <= AMGSettings().weak_max_fraction * A.shape[0]


def test_strip_stops_growing_at_its_size_limit(newton_matrix):
    """A strip that would pass AMGSettings.weak_max_fraction of the dofs keeps the rings that fit
    (it used to be dropped whole); one that cannot take a single ring is no strip."""
    A, _, _ = newton_matrix
    n = A.shape[0]
    full = amg.amg_hierarchy(A).strip.size  # 2395 of 51895 with 8 rings
    half = amg.amg_hierarchy(A, AMGSettings(weak_max_fraction=0.5 * full / n)).strip.size
    assert 0 < half <= 0.5 * full
    assert half > 0.25 * full  # the rings grow about linearly: more than 2 of 8 fit
    # below the weak rows and a ring
    assert amg.amg_hierarchy(A, AMGSettings(weak_max_fraction=1e-4)).strip.size == 0


def test_strip_preconditioner_is_exact_on_the_strip_and_cuts_iterations(newton_matrix):
    """Multiplicative Schwarz ends with the strip solve, so the residual of M r vanishes
    on the strip rows (to round-off, 1e-10 of |r|). The iterations to 1e-6: measured 21
    with the plain V-cycle and 8 with the strip of 8 rings (14 and 7 with symmetric sweeps
    and 3 rings); asserted at most 3/4 of the plain count."""
    A, b, _ = newton_matrix
    M = amg.amg_hierarchy(A)
    r = np.random.default_rng(0).standard_normal(A.shape[0])
    z = M.matvec(r)
    assert np.abs((r - A @ z)[M.strip]).max() <= 1e-10 * np.abs(r).max()
    _, h_plain, _ = amg.bicgstab(A, b, M.ml.aspreconditioner(cycle="V"), 1e-6, 200)
    _, h_strip, _ = amg.bicgstab(A, b, M, 1e-6, 200)
    assert h_plain[-1] <= 1e-6 and h_strip[-1] <= 1e-6  # the true relative residuals
    assert len(h_strip) - 2 <= 0.75 * (len(h_plain) - 2)


def test_max_norm_stop(newton_systems):
    """The step that has to reach Newton's max-norm tolerance (tol 1e-10: a linear residual
    of tol / 10) stops at |r|_inf <= 1e-11 instead of the 2-norm bound 1e-11 / |b|_2, which
    is stricter by up to sqrt(n). On the rig's Newton steps at 5.2e4 dofs, each run to that
    bound: the max-norm stop never takes more iterations, and where it takes as many, the
    iteration that reached the max-norm bound also reached the 2-norm one (measured: one
    iteration fewer on three of the four steps; on the other one residual drop passes both
    bounds). Every stop is checked on the true residual, so the max-norm bound holds
    exactly; a max-norm bound that is never reached changes nothing."""
    fewer = 0
    for A, b, _ in newton_systems:
        A = (A @ sp.diags(np.where(A.diagonal() < 0, -1.0, 1.0))).tocsr()
        M = amg.amg_hierarchy(A)
        floor = 1e-11 / np.linalg.norm(b)
        _, h2, ok2 = amg.bicgstab(A, b, M, floor, 200)
        x, hi, oki = amg.bicgstab(A, b, M, floor, 200, inf_tol=1e-11)
        assert ok2 and oki
        assert np.abs(b - A @ x).max() <= 1e-11
        assert len(hi) <= len(h2)
        if len(hi) < len(h2):
            fewer += 1
            assert hi[-1] > floor  # stopped by the max norm, before the 2-norm bound
        else:
            assert hi[-1] <= floor  # the same residual drop passed both
        _, h0, ok0 = amg.bicgstab(A, b, M, floor, 200, inf_tol=1e-300)
        assert ok0 and len(h0) == len(h2)
    assert fewer >= 1


def test_no_weak_rows_is_the_plain_v_cycle():
    """A Poisson matrix has no weak rows: the preconditioner is the V-cycle itself."""
    from pyamg.gallery import poisson

    A = poisson((40, 40), format="csr")
    M = amg.amg_hierarchy(A)
    r = np.random.default_rng(1).standard_normal(A.shape[0])
    assert M.strip.size == 0
    assert np.array_equal(M.matvec(r), M.ml.aspreconditioner(cycle="V") @ r)


# --- low-rank (Woodbury) updates of the last LU (direct solver) -------------------------
#: the updated solve's agreement with a fresh factorisation: both are backward stable to
#: about 1e-16 on these well-conditioned matrices, times the condition number of the
#: k x k capacitance (measured 1.0 to 1.4 here, errors 1e-15 to 2e-15): 1e-11 relative
#: leaves room for harder matrices and is far below any wrong column (O(1) errors)
LU_RTOL = 1e-11
#: the default rank limit of the updates
MAX_RANK = DirectSettings().lu_update_max_rank


def _random_system(n=400, seed=0):
    rng = np.random.default_rng(seed)
    A = sp.random(n, n, density=0.01, random_state=rng, format="csr") + sp.diags(4.0 + rng.random(n))
    return A.tocsr(), rng


@pytest.mark.parametrize("k", [0, 1, 5, MAX_RANK])
def test_low_rank_update_equals_fresh_solve(k):
    A0, rng = _random_system()
    lu = sp.linalg.splu(A0.tocsc())
    A = A0.tolil()
    cols = rng.choice(A0.shape[0], size=k, replace=False)
    for c in cols:  # replace whole columns, as an active-set switch does
        A[:, c] = 0.0
        A[rng.choice(A0.shape[0], size=5, replace=False), c] = rng.standard_normal(5)
        A[c, c] = 3.0 + rng.random()
    A = A.tocsr()
    B = rng.standard_normal((A0.shape[0], 3))
    x = solvers.low_rank_update_solve(lu, A0, A, B, MAX_RANK)
    ref = sp.linalg.spsolve(A.tocsc(), B)
    assert x is not None
    assert np.abs(x - ref).max() <= LU_RTOL * np.abs(ref).max()


def test_low_rank_update_refuses_too_many_columns_and_wrong_shapes():
    A0, rng = _random_system()
    lu = sp.linalg.splu(A0.tocsc())
    A = (A0 + sp.diags(np.r_[np.ones(MAX_RANK + 1), np.zeros(A0.shape[0] - 17)])).tocsr()
    b = rng.standard_normal(A0.shape[0])
    assert solvers.low_rank_update_solve(lu, A0, A, b, MAX_RANK) is None
    assert solvers.low_rank_update_solve(lu, A0, A[:-1, :-1], b[:-1], MAX_RANK) is None


def test_low_rank_update_refuses_a_singular_update():
    # zeroing a column makes A singular: the capacitance is singular (or the backward
    # error huge) and the caller must factorise (and fail) instead
    A0, rng = _random_system()
    lu = sp.linalg.splu(A0.tocsc())
    A = A0.tolil()
    A[:, 7] = 0.0
    b = rng.standard_normal(A0.shape[0])
    assert solvers.low_rank_update_solve(lu, A0, A.tocsr(), b, MAX_RANK) is None


def test_jfo_steps_reuse_the_lu_with_the_same_answer(rig):
    # the general active-set phase's last step switches 2 to 12 nodes: solved by the
    # update, with the film of fresh factorisations (Newton exactness unchanged); the
    # compact steps, which never update, are switched off for both
    geom, oil, mesh = rig
    e = (0.0, 0.8 * geom.radial_clearance)
    general = NewtonSettings(compact=False)
    new = ef.solve_film(mesh, geom, oil, eccentricity=e, speed=OMEGA, nested=False,
                        solver_settings=SolverSettings(newton=general))
    no_updates = SolverSettings(direct=DirectSettings(lu_update_max_rank=0), newton=general)
    old = ef.solve_film(mesh, geom, oil, eccentricity=e, speed=OMEGA, nested=False,
                        solver_settings=no_updates)
    assert old.history.lu_updates == 0
    assert old.history.factorizations == old.history.iterations
    assert new.history.lu_updates >= 1
    assert new.history.factorizations + new.history.lu_updates == new.history.iterations
    assert new.history.iterations == old.history.iterations
    assert np.abs(new.pressure - old.pressure).max() <= 1e-12 * old.pressure.max()


def test_forcing_term_survives_a_diverging_residual():
    """A Newton iterate whose residual jumps by 1e200 (a piezoviscous film far from its
    solution) gets the largest forcing term, not an OverflowError, so the solve goes on to
    its ConvergenceError (or its fallback) with the residual history."""
    from ehdfem.film.newton import _forcing, _NewtonState
    from ehdfem.linalg.settings import KrylovSettings

    k = KrylovSettings()
    state = _NewtonState(it=None, solver=None, blocks=None, residuals=[1e-80, 1e150, 1e300],
                         steps=[], n_start=0, etas=[k.eta_max])
    assert _forcing(k, state) == k.eta_max
    # an ordinary contraction by 10 keeps Eisenstat-Walker's choice 2: gamma (0.1)^2
    state = _NewtonState(it=None, solver=None, blocks=None, residuals=[1.0, 0.1], steps=[],
                         n_start=0, etas=[k.eta_max])
    assert _forcing(k, state) == pytest.approx(k.ew_gamma * 0.01, rel=1e-12)


def test_a_singular_newton_matrix_is_a_convergence_error(monkeypatch):
    """SuperLU's 'exactly singular' in a Newton step (an iterate that diverged) reaches the
    caller as a ConvergenceError with the residual history, which the EHD solves catch for
    their fallback and the command line reports, not as a bare RuntimeError."""
    from ehdfem.linalg import solvers

    geom = ef.BearingGeometry(diameter=0.05, width=0.05, radial_clearance=50e-6)
    oil = ef.Lubricant.newtonian(viscosity=0.02)
    mesh = ef.film_mesh(geom, n_circumferential=24, n_axial=6)
    real, calls = solvers.factorize, []

    def singular_after_the_first(A, **kw):
        calls.append(1)
        if len(calls) > 1:
            raise RuntimeError("Factor is exactly singular")
        return real(A, **kw)

    def singular_band(A, order, **kw):  # the band LU's exactly singular pivot: SuperLU is tried next
        raise RuntimeError("band LU: exactly singular pivot")

    monkeypatch.setattr(solvers, "factorize", singular_after_the_first)
    monkeypatch.setattr(solvers, "BandLU", singular_band)
    with pytest.raises(ef.ConvergenceError, match="singular") as err:
        ef.solve_film(mesh, geom, oil, eccentricity=(35e-6, 0.0), speed=100.0, nested=False)
    assert len(err.value.history.residuals) >= 1


def test_a_singular_schur_complement_is_a_convergence_error(monkeypatch):
    """numpy's 'Singular matrix' for the border's Schur complement (the journal's two
    unknowns here) is a ConvergenceError too, so a continuation halves its step instead of
    failing (seen in a load cycle's static start at 6000 rpm on a 32 x 8 film)."""
    from ehdfem.film import newton

    geom = ef.BearingGeometry(diameter=0.05, width=0.05, radial_clearance=50e-6)
    oil = ef.Lubricant.newtonian(viscosity=0.02)
    mesh = ef.film_mesh(geom, n_circumferential=24, n_axial=6)

    def singular(*args, **kw):
        raise np.linalg.LinAlgError("Singular matrix")

    from ehdfem.ehd.instant import BearingFilm, FilmCoupling

    film = BearingFilm(mesh, geom, oil, speed=100.0)
    coupling = FilmCoupling(film, (0.0, 25e-6), load=(0.0, 2e3))
    monkeypatch.setattr(newton.np.linalg, "solve", singular)  # (AMG's border)
    monkeypatch.setattr(newton.sla, "lu_factor", singular)  # (SuperLU's border)
    with pytest.raises(ef.ConvergenceError, match="singular") as err:
        newton.solve_film_problem(None, "jfo", coupling=coupling)
    assert len(err.value.history.residuals) >= 1


def test_an_exactly_singular_schur_complement_is_a_convergence_error(monkeypatch):
    """A zero pivot of the border's Schur factors (scipy's lu_factor only warns) raises
    numpy's 'Singular matrix' too, and so ends in a ConvergenceError."""
    import scipy.linalg as sla

    from ehdfem.ehd.instant import BearingFilm, FilmCoupling
    from ehdfem.film import newton

    geom = ef.BearingGeometry(diameter=0.05, width=0.05, radial_clearance=50e-6)
    oil = ef.Lubricant.newtonian(viscosity=0.02)
    mesh = ef.film_mesh(geom, n_circumferential=24, n_axial=6)
    film = BearingFilm(mesh, geom, oil, speed=100.0)
    coupling = FilmCoupling(film, (0.0, 25e-6), load=(0.0, 2e3))
    lu_factor = sla.lu_factor
    monkeypatch.setattr(newton.sla, "lu_factor", lambda S, **kw: lu_factor(0.0 * S, **kw))
    with pytest.raises(ef.ConvergenceError, match="singular"):
        newton.solve_film_problem(None, "jfo", coupling=coupling)
