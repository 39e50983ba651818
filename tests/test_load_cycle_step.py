"""The load-cycle time step's cost: the predicted Newton start and the kept Schur factors.

A smooth cycle: the test-rig bearing (24 x 6 film) with a smooth rank-12 housing
compliance (its modes global unknowns of the film Newton) and Greenwood-Tripp contact,
4-40 kN at 80 Hz, 3000 rpm.
"""

import numpy as np
import pytest
from test_housing_speed import smooth_compliance

import ehdfem as ef
from ehdfem.contact import ContactModel
from ehdfem.ehd.instant import BearingFilm, FilmCoupling, ehd_equilibrium
from ehdfem.ehd.load_cycle import LoadCycle, Orbit, periodic_prediction, predict_state, run_load_cycle
from ehdfem.film import newton
from ehdfem.linalg.settings import DirectSettings, SolverSettings
from ehdfem.structure.coupling import ElasticModel

C = 24e-6


@pytest.fixture(scope="module")
def rig():
    geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=C,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
    oil = ef.Lubricant.newtonian(viscosity=0.007)
    mesh = ef.film_mesh(geom, 24, 6, axial_grading=0.6)
    V, lam = smooth_compliance(mesh, 12)
    el = ElasticModel(housing_modes=V, housing_values=lam)
    contact = ContactModel.from_surfaces(0.13e-6, 0.28e-6, 0.05, 1e-3, 210e9, 0.3, 70e9, 0.33)
    return geom, oil, mesh, el, ef.FilmOptions(contact=contact)


def _cycle(rig, n_steps, predictor):
    geom, oil, mesh, el, opts = rig
    cyc = LoadCycle.pulsating(40e3, 4e3, 80.0, 3000 * np.pi / 30)
    return run_load_cycle(mesh, geom, oil, cyc, n_steps=n_steps, max_cycles=1,
                          require_periodic=False, elastic=el, options=opts, predictor=predictor)


def test_the_predictor_saves_newton_iterations_on_a_smooth_cycle(rig):
    """24 steps per cycle (the journal moves at most 0.055 c a step): from the extrapolation
    the steps take at least 10 % fewer Newton iterations than from the last step (measured
    72 against 83), and the cycle is the same to the Newton tolerance (tol 1e-9 on the
    scaled residuals: 1e-6 relative on the summary leaves a factor of 1000 for the
    conditioning)."""
    with_p = _cycle(rig, 24, True)
    without = _cycle(rig, 24, False)
    n_with, n_without = int(with_p.newton_iterations.sum()), int(without.newton_iterations.sum())
    assert n_with <= 0.9 * n_without
    for key in ("p_max", "gap_min", "peak_asperity_pressure"):
        a, b = np.asarray(getattr(with_p, key)), np.asarray(getattr(without, key))
        assert np.allclose(a, b, rtol=1e-6, atol=1e-6 * np.abs(b).max()), key
    assert with_p.summary()["friction_power"] == pytest.approx(without.summary()["friction_power"],
                                                                rel=1e-6)


def test_the_predictor_is_off_after_a_long_step(rig):
    """4 steps per cycle: after a step that moved the journal by 0.23 c the extrapolation is
    not used (PREDICTOR_MAX_MOVE 0.1; measured from it 38 iterations instead of 6), so no
    step needs more iterations than from the last step plus one."""
    with_p = _cycle(rig, 4, True)
    without = _cycle(rig, 4, False)
    assert np.all(with_p.newton_iterations <= without.newton_iterations + 1)


def test_predict_state_is_the_clipped_linear_extrapolation():
    """2 x_n - x_{n-1}, the pressure clipped at 0 and the fill fraction to [0, 1]."""
    class S:
        def __init__(self, p, f, e, y):
            self.pressure, self.fill_fraction = np.array(p), np.array(f)
            self.extras = {"eccentricity": e, "structural": np.array(y)}

    g = predict_state(S([2.0, 1.0], [1.0, 0.7], (1e-6, 2e-6), [0.1]),
                      S([1.0, 3.0], [0.9, 0.2], (0.5e-6, 3e-6), [0.3]))
    assert np.allclose(g.pressure, [3.0, 0.0])
    assert np.allclose(g.fill_fraction, [1.0, 1.0])
    assert np.allclose(g.extras["eccentricity"], (1.5e-6, 1e-6))
    assert np.allclose(g.extras["structural"], [-0.1])


class _S:
    def __init__(self, p, f, e, y):
        self.pressure, self.fill_fraction = np.array(p), np.array(f)
        self.extras = {"eccentricity": e, "structural": np.array(y)}


def test_periodic_prediction_shifts_the_cycle_before():
    """y_(n+1) + (x_n - y_n), clipped as the linear extrapolation; at x_n = y_n it is
    the cycle before's next state."""
    y0 = _S([1.0, 2.0], [1.0, 0.5], (1e-6, 2e-6), [0.1])
    y1 = _S([3.0, 0.5], [1.0, 0.1], (2e-6, 1e-6), [0.4])
    x = _S([1.5, 1.0], [1.0, 0.6], (1.5e-6, 2e-6), [0.2])
    g = periodic_prediction(x, y0, y1)
    assert np.allclose(g.pressure, [3.5, 0.0])      # 0.5 - 1.0 clipped at 0
    assert np.allclose(g.fill_fraction, [1.0, 0.2])  # 1.0 + 0 (clipped), 0.1 + 0.1
    assert np.allclose(g.extras["eccentricity"], (2.5e-6, 1e-6))
    assert np.allclose(g.extras["structural"], [0.5])
    same = periodic_prediction(y0, y0, y1)
    assert np.array_equal(same.pressure, y1.pressure)
    assert np.array_equal(same.extras["structural"], y1.extras["structural"])


def test_an_orbit_round_trips_and_checks_its_fit():
    """Orbit.of / arrays / from_arrays keep every field; fits() refuses another step count,
    another mesh and another structure."""
    states = [_S([1.0 * k, 2.0], [1.0, 0.5], (k * 1e-6, 0.0), [0.1 * k]) for k in range(5)]
    o = Orbit.of(states)
    assert len(o) == 5 and o.structural.shape == (5, 1)
    back = Orbit.from_arrays(o.arrays("w_"), "w_")
    for k in Orbit.KEYS:
        assert np.array_equal(getattr(back, k), getattr(o, k)), k
    assert np.array_equal(back.point(3).pressure, [3.0, 2.0])
    assert o.fits(4, states[0]) and not o.fits(5, states[0])
    assert not o.fits(4, _S([1.0, 2.0, 3.0], [1.0, 1.0, 1.0], (0.0, 0.0), [0.0]))
    assert not o.fits(4, _S([1.0, 2.0], [1.0, 1.0], (0.0, 0.0), [0.0, 0.0]))
    assert Orbit.from_arrays({}, "w_") is None


def test_the_cycle_before_starts_the_next_run(rig):
    """A second run warm-started from a first (its orbit): the predictor starts every step
    from the first run's orbit, shifted; the steps take at most 80 % of the Newton
    iterations of the same run with the linear extrapolation only (measured 49 against
    72: 2.0 against 3.0 per step), and the cycle is the same to the Newton tolerance (as
    above: 1e-6 relative)."""
    geom, oil, mesh, el, opts = rig
    cyc = LoadCycle.pulsating(40e3, 4e3, 80.0, 3000 * np.pi / 30)
    first = run_load_cycle(mesh, geom, oil, cyc, n_steps=24, max_cycles=2, require_periodic=False,
                           elastic=el, options=opts)
    assert first.orbit is not None and len(first.orbit) == 25

    class Final:  # the first run's end without its orbit: the linear predictor only
        def __init__(self, sol):
            self.final = sol

    kw = dict(n_steps=24, max_cycles=1, require_periodic=False, elastic=el, options=opts)
    with_orbit = run_load_cycle(mesh, geom, oil, cyc, initial=first, **kw)
    without = run_load_cycle(mesh, geom, oil, cyc, initial=Final(first.final), **kw)
    n_with, n_without = int(with_orbit.newton_iterations.sum()), int(without.newton_iterations.sum())
    assert n_with <= 0.8 * n_without, (n_with, n_without)
    for key in ("p_max", "gap_min", "peak_asperity_pressure"):
        a, b = np.asarray(getattr(with_orbit, key)), np.asarray(getattr(without, key))
        assert np.allclose(a, b, rtol=1e-6, atol=1e-6 * np.abs(b).max()), key


def test_no_orbit_is_kept_above_its_memory_bound(rig, monkeypatch):
    """Above ORBIT_MAX_VALUES the cycle keeps no orbit (the linear extrapolation only) and
    gives the same cycle as with one: the orbit changes the starts, not the answer."""
    import ehdfem.ehd.load_cycle as lc

    geom, oil, mesh, el, opts = rig
    cyc = LoadCycle.pulsating(40e3, 4e3, 80.0, 3000 * np.pi / 30)
    kw = dict(n_steps=12, max_cycles=2, require_periodic=False, elastic=el, options=opts)
    kept = run_load_cycle(mesh, geom, oil, cyc, **kw)
    monkeypatch.setattr(lc, "ORBIT_MAX_VALUES", 2 * 13 * mesh.n_dofs - 1)
    none = run_load_cycle(mesh, geom, oil, cyc, **kw)
    assert kept.orbit is not None and none.orbit is None
    np.testing.assert_allclose(none.p_max, kept.p_max, rtol=1e-6)


def test_kept_schur_factors_give_the_same_solve(rig, monkeypatch):
    """A coupled film solve whose border Schur systems go by GMRES on the kept factors of an
    earlier solve (one sparse solve per iteration) gives the solve with every Schur
    complement formed afresh, to 1e-10 (the GMRES tolerance on each direction, the Newton
    step's forcing term min(1e-6, 1e-3 r) for an iterate of residual r, costs no iteration,
    and the converged iterates meet the Newton tolerance 1e-10 either way)."""
    geom, oil, mesh, el, opts = rig
    reused = []
    orig = newton._reused_schur

    def counted(*args):
        out = orig(*args)
        reused.append(out is not None)
        return out

    monkeypatch.setattr(newton, "_reused_schur", counted)

    speed = 3000 * np.pi / 30
    eq = ehd_equilibrium(mesh, geom, oil, (0.0, 20e3), speed, el, options=opts)  # keeps S's factors

    def solve(settings):  # 10 % more load, from the equilibrium at 20 kN
        film = BearingFilm(mesh, geom, oil, speed=speed, options=opts)
        cpl = FilmCoupling(film, eq.eccentricity, load=(0.0, 22e3), elastic=el,
                           y0=eq.structural_unknowns)
        return newton.solve_film_problem(None, "jfo", coupling=cpl, initial=eq.solution,
                                         settings=settings)

    reused.clear()
    a = solve(SolverSettings())
    assert any(reused)
    b = solve(SolverSettings(direct=DirectSettings(schur_reuse_max_iter=0)))
    assert np.abs(a.pressure - b.pressure).max() <= 1e-10 * np.abs(b.pressure).max()
    assert np.allclose(a.globals, b.globals, rtol=1e-10, atol=1e-10 * np.abs(b.globals).max())


def test_schur_reuse_tolerance_is_the_newton_forcing_term():
    """The reused Schur solve's tolerance: min(1e-2, 1e-2 r), never below 1e-12; either
    factor 0 gives 1e-12 always; a bad value is refused with its name."""
    d = DirectSettings()
    assert d.schur_tolerance(3.0) == pytest.approx(1e-2)  # the cap
    assert d.schur_tolerance(0.3) == pytest.approx(3e-3)  # 1e-2 r
    assert d.schur_tolerance(1e-5) == pytest.approx(1e-7)
    assert d.schur_tolerance(1e-12) == pytest.approx(1e-12)  # the floor
    assert DirectSettings(schur_reuse_forcing=0.0).schur_tolerance(0.3) == 1e-12
    assert DirectSettings(schur_reuse_rtol_max=0.0).schur_tolerance(0.3) == 1e-12
    for name, bad in (("schur_reuse_forcing", -1e-3), ("schur_reuse_rtol_max", 1.5),
                      ("schur_reuse_rtol", "1e-12")):
        with pytest.raises(ValueError, match=name):
            DirectSettings(**{name: bad})



def _kept_schur_solve(kept, B, Cq, dQdq, rhs, rq, residual=1e-3, settings=None, used=0):
    """``newton._reused_schur`` on the bordered system with A = I, the kept factors
    ``kept`` having served ``used`` GMRES iterations; returns (result, its shared dict)."""
    import types

    shared = {"schur": kept, "schur_iterations": used}
    film = types.SimpleNamespace(settings=settings or SolverSettings())
    state = types.SimpleNamespace(blocks=types.SimpleNamespace(shared=shared), schur_reused=0)
    out = newton._reused_schur(film, state, lambda b: np.array(b, dtype=float), rhs, B, Cq,
                               dQdq, rq, residual)
    return out, shared


def test_reused_schur_stops_where_the_kept_factors_do_not_fit():
    """GMRES on kept factors: the kept S itself solves the system (one iteration); the
    factors of an unrelated matrix stall (residual above 1e-2 after 8 iterations on this
    random S) and give None, the caller's cue to form S afresh."""
    import scipy.linalg as sla

    rng = np.random.default_rng(3)
    m, n = 30, 50
    B, Cq = rng.standard_normal((n, m)), rng.standard_normal((m, n)) / n
    dQdq = np.eye(m)
    S = dQdq - Cq @ B
    rhs, rq = rng.standard_normal(n), rng.standard_normal(m)

    def solve_with(kept):
        return _kept_schur_solve(kept, B, Cq, dQdq, rhs, rq)[0]

    y, dq = solve_with(sla.lu_factor(S))
    exact = np.linalg.solve(S, rq - Cq @ rhs)
    # the tolerance min(1e-2, 1e-2 * 1e-3) = 1e-5 on the Schur residual; S is well conditioned
    assert np.abs(dq - exact).max() <= 1e-5 * np.abs(exact).max()
    assert np.allclose(y, rhs - B @ dq)
    other = rng.standard_normal((m, m)) + 0.1 * np.eye(m)
    assert solve_with(sla.lu_factor(other)) is None


def _graded_border(seed=5, m=40, n=60):
    """A border whose Schur complement spans six decades (rows of the structure's stiff and
    soft modes side by side): S = D - Cq B with D = diag(1 ... 1e6)."""
    rng = np.random.default_rng(seed)
    B, Cq = rng.standard_normal((n, m)), rng.standard_normal((m, n)) / (4 * n)
    dQdq = np.diag(np.logspace(0, 6, m))
    return B, Cq, dQdq, dQdq - Cq @ B, rng.standard_normal(n), rng.standard_normal(m)


@pytest.mark.parametrize("forcing, cap, tol", [(None, None, 1e-6), (1e-3, 1e-6, 1e-7)])
def test_reused_schur_meets_the_tolerance_in_the_true_residual(forcing, cap, tol):
    """Kept factors of a Schur complement 10 % away from S entry by entry (an earlier Newton
    step's): GMRES, right-preconditioned with them, returns dq whose true residual
    |S dq - b| is within the step's tolerance (the default min(1e-2, 1e-2 r) = 1e-6 for
    r = 1e-4, and a tighter min(1e-6, 1e-3 r) = 1e-7) on a Schur complement spanning six
    decades, and y = rhs - B dq. On such systems a residual measured through the kept
    factors (left preconditioning) meets its test while the true residual is still above
    the tolerance (7 of 10 seeds at 1e-7)."""
    import scipy.linalg as sla

    settings = None if forcing is None else SolverSettings(
        direct=DirectSettings(schur_reuse_forcing=forcing, schur_reuse_rtol_max=cap))
    for seed in range(4):
        B, Cq, dQdq, S, rhs, rq = _graded_border(seed)
        E = np.random.default_rng(100 + seed).standard_normal(S.shape)
        kept = sla.lu_factor(S * (1.0 + 0.1 * E))
        out, shared = _kept_schur_solve(kept, B, Cq, dQdq, rhs, rq, residual=1e-4,
                                        settings=settings)
        assert out is not None
        y, dq = out
        b = rq - Cq @ rhs
        assert np.linalg.norm(S @ dq - b) <= tol * np.linalg.norm(b)
        assert np.allclose(y, rhs - B @ dq, rtol=0, atol=1e-12 * np.abs(y).max())
        assert 1 <= shared["schur_iterations"] <= 100  # counted against the kept factors


def test_aged_schur_factors_are_refreshed():
    """Kept factors that have served more than schur_refresh m GMRES iterations (default
    0.3 m) are not used (None: the caller forms S afresh), below that they are, and
    schur_refresh = 0 switches the age rule off; the iterations of each solve add to the
    factors' count."""
    import scipy.linalg as sla

    B, Cq, dQdq, S, rhs, rq = _graded_border()
    m = S.shape[0]
    kept = sla.lu_factor(S * 1.01)
    limit = DirectSettings().schur_refresh * m
    assert _kept_schur_solve(kept, B, Cq, dQdq, rhs, rq, used=int(limit) + 1)[0] is None
    out, shared = _kept_schur_solve(kept, B, Cq, dQdq, rhs, rq, used=int(limit) - 1)
    assert out is not None and shared["schur_iterations"] > int(limit) - 1
    never = SolverSettings(direct=DirectSettings(schur_refresh=0.0))
    assert _kept_schur_solve(kept, B, Cq, dQdq, rhs, rq, settings=never, used=10 * m)[0] is not None


@pytest.mark.parametrize("name, bad", [("schur_reuse_max_iter", -1), ("schur_reuse_max_iter", 2.5),
                                       ("schur_reuse_max_iter", True), ("schur_refresh", -0.1),
                                       ("schur_refresh", float("inf")), ("schur_refresh", "0.3")])
def test_schur_reuse_settings_are_checked(name, bad):
    with pytest.raises(ValueError, match=name):
        DirectSettings(**{name: bad})


@pytest.mark.parametrize("pressure_law", ["none", "barus"])
def test_a_time_step_assembles_the_film_once_per_newton_iterate(rig, monkeypatch, pressure_law):
    """A coupled time step assembles its film problem at the Newton start (a pressure-dependent
    film at the warm start's pressure, not first at p = 0) and at each trial iterate, and its
    post-processing reads the last iterate's state: assemblies = steps + trial iterates
    (one per Newton iteration, more where the line search backtracks)."""
    geom, _, mesh, el, opts = rig
    oil = ef.Lubricant.newtonian(0.007, pressure_law=pressure_law,
                                 alpha=None if pressure_law == "none" else 2e-8)
    calls = []
    orig = FilmCoupling.problem

    def counted(self, q, p=None):
        calls.append(p is None)
        return orig(self, q, p)

    cyc = LoadCycle.pulsating(40e3, 4e3, 80.0, 3000 * np.pi / 30)
    eq = ehd_equilibrium(mesh, geom, oil, cyc.load(0.0), cyc.speed(0.0), el, options=opts)
    monkeypatch.setattr(FilmCoupling, "problem", counted)
    steps = []
    orig_trial = newton._trial

    def trial(film, it, lam, *args, **kwargs):
        steps.append(lam)
        return orig_trial(film, it, lam, *args, **kwargs)

    monkeypatch.setattr(newton, "_trial", trial)
    res = run_load_cycle(mesh, geom, oil, cyc, n_steps=8, max_cycles=1, require_periodic=False,
                         elastic=el, options=opts, initial=eq.solution)
    its = int(res.newton_iterations.sum())
    assert len(steps) >= its > 8
    assert len(calls) == 8 + len(steps)
    if pressure_law != "none":  # never assembled at p = 0 once a warm start is known
        assert not any(calls)
