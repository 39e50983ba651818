"""Load cycles: the transient JFO film with the journal in quasi-static balance."""

import functools

import numpy as np
import pytest

import ehdfem as ef
from ehdfem.ehd.load_cycle import LoadCycle, run_load_cycle

OMEGA, W, PA = 300.0, 2000.0, 2e5


def plain_bearing(n=(48, 12)):
    """No supply features: the ambient pressure above cavitation feeds the film, so the
    problem is rotationally symmetric (needed for the rotating-load equivalence)."""
    geom = ef.BearingGeometry(diameter=0.05, width=0.02, radial_clearance=25e-6)
    oil = ef.Lubricant.newtonian(viscosity=0.01)
    return geom, oil, ef.film_mesh(geom, *n)


def test_constant_load_settles_on_static_equilibrium():
    geom, oil, mesh = plain_bearing()
    eq = ef.static_equilibrium(mesh, geom, oil, load=(0.0, -W), speed=OMEGA,
                               options=ef.FilmOptions(ambient_pressure=PA))
    start = ef.static_equilibrium(mesh, geom, oil, load=(0.0, -W / 3), speed=OMEGA,
                                  options=ef.FilmOptions(ambient_pressure=PA))
    cyc = LoadCycle(period=0.02, load=lambda t: np.array([0.0, -W]), speed=lambda t: OMEGA)
    res = run_load_cycle(mesh, geom, oil, cyc, n_steps=40, max_cycles=30, periodic_tol=1e-6,
                         initial=start.solution, options=ef.FilmOptions(ambient_pressure=PA))
    assert res.cycles > 2  # it really had to travel
    assert res.periodicity_residuals[-1] < 1e-6
    # the settled journal sits where the static solver puts it (both converged to ~1e-8)
    assert np.linalg.norm(res.eccentricity[-1] - eq.eccentricity) < 1e-6 * geom.radial_clearance
    # mass: the per-step balance closes to the Newton tolerance (1e-9 on scaled nodal
    # residuals, summed over ~600 nodes)
    assert abs(res.mass_balance) < 1e-6


def test_synchronously_rotating_load_runs_at_static_eccentricity():
    """In the frame of a load rotating with the journal the sum speed is -omega: the
    mirror image of the static problem, with the same eccentricity ratio. The residual
    difference is spatial discretisation error and shrinks under refinement."""
    diffs = []
    for n in ((24, 6), (48, 12)):
        geom, oil, mesh = plain_bearing(n)
        eq = ef.static_equilibrium(mesh, geom, oil, load=(0.0, -W), speed=OMEGA,
                                   options=ef.FilmOptions(ambient_pressure=PA))
        cyc = LoadCycle.rotating(W, speed=OMEGA, phase=-np.pi / 2)
        res = run_load_cycle(mesh, geom, oil, cyc, n_steps=48, max_cycles=20, periodic_tol=1e-5,
                             options=ef.FilmOptions(ambient_pressure=PA))
        # a circular orbit: the eccentricity ratio is constant over the cycle, up to a
        # ripple as the load sweeps across the cells (1.4e-3 at 24 x 6)
        assert np.ptp(res.eccentricity_ratio) < 3e-3
        diffs.append(abs(res.eccentricity_ratio.mean() - eq.eccentricity_ratio))
    # measured 9.9e-3 and 2.0e-3 (and 1.3e-4 at 96 x 24)
    assert diffs[1] < 4e-3
    assert diffs[1] < 0.35 * diffs[0]


@functools.cache
def _pulsating(n_steps, n=(32, 8), scheme="bdf2", step_refinement=1.0):
    geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=24e-6,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
    oil = ef.Lubricant.newtonian(viscosity=0.008)
    mesh = ef.film_mesh(geom, *n)
    cyc = LoadCycle.pulsating(peak=15e3, minimum=2e3, frequency=80, speed=3000 * 2 * np.pi / 60)
    return run_load_cycle(mesh, geom, oil, cyc, n_steps=n_steps, max_cycles=12, periodic_tol=1e-5,
                          scheme=scheme, step_refinement=step_refinement)


def test_time_step_convergence_of_gap_min(rate):
    # gap_min at the load peak t = T/2, a time level of every run
    def at_peak(n, scheme="bdf2"):
        return _pulsating(n, scheme=scheme).gap_min[n // 2]

    ref = at_peak(240)
    errs = [abs(at_peak(n) - ref) for n in (30, 60, 120)]
    # BDF2: second order in time (the reference at 240 steps biases the last error a
    # little low, hence the band)
    assert 1.6 < rate([1 / 30, 1 / 60, 1 / 120], errs) < 3.0
    euler = abs(at_peak(60, scheme="euler") - ref)
    assert euler > 2 * errs[1]  # first order is visibly worse at the same step


def test_graded_time_steps_converge_and_resolve_the_load_peak(rate):
    """Steps graded by the load (step_refinement = 4: four times shorter at the peak
    than at the minimum) with the variable-step BDF2: gap_min at the load peak T/2, a
    time level of every grid (graded symmetrically about it). The differences of
    successive levels 30, 60, 120 fall at least at second order (measured 3.8; no
    reference needed), and against the 240-step uniform reference the graded error at
    30 steps is a fifth of the uniform one at 30 steps (measured 1.1e-9 against 4.9e-9
    m: the steps near the peak are 1.5 times shorter)."""
    g = {n: _pulsating(n, step_refinement=4.0) for n in (30, 60, 120)}
    peak = {n: r.gap_min[n // 2] for n, r in g.items()}
    d = [abs(peak[30] - peak[60]), abs(peak[60] - peak[120])]
    assert rate([1 / 30, 1 / 60], d) > 1.6
    ref = _pulsating(240).gap_min[120]
    assert abs(peak[30] - ref) < 0.5 * abs(_pulsating(30).gap_min[15] - ref)
    # the levels: from 0 to T, symmetric about T / 2, the step at the peak the shortest
    t = g[30].time
    h = np.diff(t)
    assert t[0] == 0.0 and t[-1] == pytest.approx(1 / 80, rel=1e-15)
    assert np.allclose(h, h[::-1], rtol=1e-9) and t[15] == pytest.approx(1 / 160, rel=1e-12)
    assert 3.0 < h.max() / h.min() < 4.0  # the density's extremes averaged over a step
    assert abs(g[60].mass_balance) < 1e-6  # the cycle's oil balance, as with equal steps


def test_time_grid_rules():
    """cycle_time_grid: step_refinement 1 gives the equal levels n T / N exactly; a load of
    constant magnitude gets equal steps at any refinement; a refinement below 1, NaN, or
    one that puts neighbouring steps more than MAX_STEP_RATIO apart is refused by name."""
    from ehdfem.ehd.load_cycle import MAX_STEP_RATIO, cycle_time_grid

    cyc = LoadCycle.pulsating(peak=15e3, minimum=2e3, frequency=80, speed=300.0)
    assert np.array_equal(cycle_time_grid(cyc, 24), np.arange(25) * (cyc.period / 24))
    rot = LoadCycle.rotating(5e3, speed=300.0, load_speed=150.0)
    np.testing.assert_allclose(np.diff(cycle_time_grid(rot, 12, 5.0)), rot.period / 12, rtol=1e-12)
    for bad in (0.5, float("nan")):
        with pytest.raises(ValueError, match="step_refinement"):
            cycle_time_grid(cyc, 24, bad)
    with pytest.raises(ValueError, match=f"MAX_STEP_RATIO={MAX_STEP_RATIO:g}"):
        cycle_time_grid(cyc, 4, 10.0)
    with pytest.raises(ValueError, match="step_refinement"):
        run_load_cycle(*plain_bearing((12, 4)), cyc, n_steps=4, step_refinement=10.0)


def test_variable_step_bdf2_is_exact_for_a_quadratic():
    """bdf2_previous with a step ratio w: (V - V*) / dt* is V'(t_n+1) exactly for a content
    quadratic in time (the variable-step BDF2's defining property), and w = 1 is the
    equal-step formula."""
    from ehdfem.ehd.instant import bdf2_previous

    class C:
        def __init__(self, v):
            self.film_content_nodal = np.atleast_1d(v)

    a, b, c = 0.3, -1.7, 2.9
    V = lambda t: a + b * t + c * t * t  # noqa: E731
    for h_prev, h in ((0.1, 0.1), (0.1, 0.05), (0.05, 0.09), (0.2, 0.3)):
        t1, t0 = 1.0, 1.0 - h_prev
        vs, dts = bdf2_previous(C(V(t1)), C(V(t0)), h, h_prev)
        rate_ = (V(t1 + h) - vs.film_content_nodal[0]) / dts
        assert rate_ == pytest.approx(b + 2 * c * (t1 + h), rel=1e-12)
    eq, dt_eq = bdf2_previous(C(4.0), C(1.0), 0.3)
    assert eq.film_content_nodal[0] == 5.0 and dt_eq == pytest.approx(0.2)


def test_cycle_mass_conservation_and_histories():
    res = _pulsating(60)
    assert abs(res.mass_balance) < 1e-6  # to solver tolerance (see above)
    assert res.time[-1] == pytest.approx(1 / 80)
    assert res.eccentricity.shape == (61, 2)
    i = int(np.argmax(np.linalg.norm(res.load, axis=1)))
    # the squeeze film delays the smallest gap behind the load peak, but not past the
    # next load minimum
    assert i <= int(np.argmin(res.gap_min)) < 60
    s = res.summary()
    for key in ("gap_min", "p_max", "friction_torque", "friction_power", "supply_flow", "side_flow",
                "history"):
        assert key in s
    assert len(s["history"]["gap_min"]) == 61


def test_mesh_convergence_of_cycle_gap_min():
    g = [_pulsating(40, n).gap_min.min() for n in ((24, 6), (48, 12), (96, 24))]
    d1, d2 = abs(g[1] - g[0]), abs(g[2] - g[1])
    assert d2 < 0.6 * d1  # the differences contract under refinement


def test_bad_cycles_are_rejected():
    with pytest.raises(ValueError, match="load"):
        LoadCycle(period=0.01, load=lambda t: np.array([np.nan, 0.0]), speed=lambda t: 1.0)
    with pytest.raises(ValueError, match="period"):
        LoadCycle(period=-1.0, load=(0.0, 1.0), speed=1.0)
    with pytest.raises(ValueError, match="minimum"):
        LoadCycle.pulsating(peak=1e3, minimum=2e3, frequency=80, speed=1.0)
    with pytest.raises(ValueError, match="times"):
        LoadCycle.from_table([0.0, 0.0], [[0, 1], [0, 2]], speed=1.0)
    geom, oil, mesh = plain_bearing((16, 4))
    with pytest.raises(ValueError, match="scheme"):
        run_load_cycle(mesh, geom, oil, LoadCycle.rotating(W, OMEGA), n_steps=8, scheme="rk4")


def test_non_periodic_run_reports_residuals():
    geom, oil, mesh = plain_bearing((16, 4))
    start = ef.static_equilibrium(mesh, geom, oil, load=(0.0, -W / 3), speed=OMEGA,
                                  options=ef.FilmOptions(ambient_pressure=PA))
    cyc = LoadCycle(period=0.02, load=lambda t: np.array([0.0, -W]), speed=lambda t: OMEGA)
    with pytest.raises(ef.ConvergenceError, match="not periodic") as info:
        run_load_cycle(mesh, geom, oil, cyc, n_steps=8, max_cycles=2, periodic_tol=1e-9,
                       initial=start.solution, options=ef.FilmOptions(ambient_pressure=PA))
    assert len(info.value.history) == 2


def test_table_cycle_interpolates_periodically():
    cyc = LoadCycle.from_table([0.0, 0.25, 0.5], [[0, 0], [0, 10], [0, 0]], speed=1.0, period=0.75)
    assert cyc.load(0.125)[1] == pytest.approx(5.0)
    assert cyc.load(0.125 + 0.75)[1] == pytest.approx(5.0)
    assert cyc.load(0.625)[1] == pytest.approx(0.0)


def test_require_periodic_false_returns_the_transient_flagged():
    """max_cycles reached: ConvergenceError by default, the last cycle (periodic=False) on request."""
    from ehdfem._validation import ConvergenceError

    geom = ef.BearingGeometry(diameter=40e-3, width=20e-3, radial_clearance=40e-6)
    oil = ef.Lubricant.newtonian(viscosity=0.02)
    mesh = ef.film_mesh(geom, 24, 6)
    cycle = LoadCycle.pulsating(6e3, 2e3, frequency=100.0, speed=200.0)
    with pytest.raises(ConvergenceError) as err:
        run_load_cycle(mesh, geom, oil, cycle, n_steps=8, max_cycles=1, periodic_tol=1e-12)
    assert len(err.value.history) == 1
    res = run_load_cycle(mesh, geom, oil, cycle, n_steps=8, max_cycles=1, periodic_tol=1e-12,
                            require_periodic=False)
    assert res.periodic is False and res.cycles == 1
    assert res.periodicity_residuals[0] > 1e-12  # the residual that was not reached
    assert res.summary()["periodic"] is False
    with pytest.raises(ValueError, match="max_cycles"):
        run_load_cycle(mesh, geom, oil, cycle, n_steps=8, max_cycles=0)


def _state(e, content):
    from types import SimpleNamespace

    return SimpleNamespace(extras={"eccentricity": np.asarray(e, dtype=float)},
                           film_content_nodal=np.asarray(content, dtype=float))


def test_periodicity_residual_norms_by_hand():
    """Both measures of the content's change on a film whose content changes on one node."""
    from ehdfem.ehd.load_cycle import periodicity_residual

    geom, _, mesh = plain_bearing((16, 4))
    c = geom.radial_clearance
    w = mesh.lumped_mass()
    v0 = np.full(mesh.n_dofs, 2e-5)
    v1 = v0.copy()
    k = int(np.argmin(w))  # an edge node: the smallest area
    v1[k] += 1e-5  # half the content, on one node
    start, end = _state([0.0, 0.0], v0), _state([0.0, 1e-2 * c], v1)
    # max: 1e-5 / 2e-5 on the node; mass: w_k 1e-5 / (2e-5 sum w)
    assert periodicity_residual(mesh, start, end, c, "max") == pytest.approx(0.5, rel=1e-12)
    mass = w[k] * 1e-5 / (2e-5 * w.sum())
    assert mass < 1e-2  # the orbit's 1e-2 governs the "mass" residual
    assert periodicity_residual(mesh, start, end, c, "mass") == pytest.approx(1e-2, rel=1e-12)
    assert periodicity_residual(mesh, start, _state([0, 0], v1), c) == pytest.approx(mass, rel=1e-12)
    with pytest.raises(ValueError, match="periodic_norm"):
        periodicity_residual(mesh, start, end, c, "l2")
    with pytest.raises(ValueError, match="periodic_norm"):
        run_load_cycle(mesh, geom, ef.Lubricant.newtonian(viscosity=0.01),
                       LoadCycle.rotating(W, OMEGA), n_steps=8, periodic_norm="l2")


def test_mass_norm_stops_earlier_with_the_same_cycle():
    """A front of a few cavitated nodes still filling moves the "max" residual long after
    the film's oil (and every output) repeats: on the pulsating film "mass" accepts a
    cycle earlier (measured 3 cycles against 4 at periodic_tol 1e-3) whose outputs are
    those of the tightly periodic cycle to 2.4e-5 (measured), well inside periodic_tol."""
    tight = _pulsating_tol(3e-7, "max")
    by_max, by_mass = _pulsating_tol(1e-3, "max"), _pulsating_tol(1e-3, "mass")
    assert by_mass.cycles < by_max.cycles
    for res in (by_max, by_mass):
        assert res.periodicity_residuals[-1] < 1e-3
        assert np.abs(res.gap_min - tight.gap_min).max() < 1e-4 * tight.gap_min.min()
        assert np.abs(res.p_max - tight.p_max).max() < 1e-4 * tight.p_max.max()
        assert res.summary()["friction_power"] == pytest.approx(tight.summary()["friction_power"],
                                                                rel=1e-4)


def _pulsating_tol(tol, norm):
    geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=24e-6,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
    oil = ef.Lubricant.newtonian(viscosity=0.008)
    mesh = ef.film_mesh(geom, 32, 8)
    cyc = LoadCycle.pulsating(peak=15e3, minimum=2e3, frequency=80, speed=3000 * 2 * np.pi / 60)
    return run_load_cycle(mesh, geom, oil, cyc, n_steps=24, max_cycles=12, periodic_tol=tol,
                          periodic_norm=norm)
