"""Rigid journal bearings: finite-bearing table, mass balance, equilibrium, bad input."""

import numpy as np
import pytest

import ehdfem as ef

OMEGA = 100.0


@pytest.fixture(scope="module")
def rb_bearing():
    """L/D = 1 with a flooded full-width supply line at h_max (phi = pi for eX > 0),
    the set-up the classic finite-bearing tables assume."""
    geom = ef.BearingGeometry(diameter=0.1, width=0.1, radial_clearance=1e-4,
                              supply=[ef.SupplyGroove(angle=np.pi, arc_width=1e-3, pressure=0.0)])
    oil = ef.Lubricant.newtonian(viscosity=0.01)
    return geom, oil


def _solve(geom, oil, n, eps=0.6, **kw):
    mesh = ef.film_mesh(geom, *n)
    return ef.solve_film(mesh, geom, oil, eccentricity=(eps * geom.radial_clearance, 0.0),
                         speed=OMEGA, **kw)


def test_raimondi_boyd_ld1_eps06(rb_bearing):
    geom, oil = rb_bearing
    sol = _solve(geom, oil, (240, 80))
    W = np.linalg.norm(sol.force)
    S = ef.nondim.sommerfeld_number(geom, oil, OMEGA, W)
    attitude = np.degrees(np.arccos(-sol.force[0] / W))
    # Raimondi & Boyd (1958), L/D = 1, eps = 0.6: S = 0.121, phi = 50.58 deg; the table
    # gives S to three digits (+-0.0005, i.e. 0.4 %) and the angle to 0.01 deg.
    assert S == pytest.approx(0.121, rel=4e-3)
    assert attitude == pytest.approx(50.58, abs=0.1)


def test_newton_iterations_flat_under_refinement(rb_bearing):
    geom, oil = rb_bearing
    its = [_solve(geom, oil, n).history.iterations for n in ((60, 20), (120, 40), (240, 80))]
    # measured 4, 6, 6: the active-set phase moves the cavity front in a few steps
    # at any resolution
    assert max(its) <= 10
    assert its[-1] - its[0] <= 4


def test_mass_balance_supply_equals_side_leakage(rb_bearing):
    geom, oil = rb_bearing
    sol = _solve(geom, oil, (120, 40))
    assert sol.supply_flow > 0
    # the discrete operator is conservative, so the balance closes to the Newton
    # tolerance (1e-10 on pressure-relative residuals), not to discretisation error
    assert sol.side_flow == pytest.approx(sol.supply_flow, rel=1e-9)
    assert abs(sol.mass_balance_residual) < 1e-9
    # the symmetric bearing leaks equally at both edges
    edges = sol.side_flow_per_edge
    assert edges["z0"] == pytest.approx(edges["z1"], rel=1e-8)


def test_cavitation_models_ordering(rb_bearing):
    geom, oil = rb_bearing
    full = _solve(geom, oil, (120, 40), cavitation="none")
    ss = _solve(geom, oil, (120, 40), cavitation="reynolds")
    jfo = _solve(geom, oil, (120, 40), cavitation="jfo")
    # full Sommerfeld: antisymmetric pressure, the load is perpendicular to the line of centres
    assert abs(full.force[0]) < 1e-3 * abs(full.force[1])
    assert full.pressure.min() < -0.5 * full.p_max
    for sol in (ss, jfo):
        assert sol.pressure.min() >= 0.0
    # with the supply line at h_max JFO and Swift-Stieber pressures coincide closely
    assert jfo.p_max == pytest.approx(ss.p_max, rel=2e-2)
    assert np.all(ss.fill_fraction == 1.0)
    assert jfo.fill_fraction.min() < 0.9
    assert np.all(jfo.fill_fraction[jfo.pressure > 0] == 1.0)


@pytest.mark.parametrize("eps", [0.01, 0.3, 0.7, 0.98])
def test_static_equilibrium_recovers_position(eps):
    geom = ef.BearingGeometry(diameter=0.05, width=0.02, radial_clearance=25e-6,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=4e-3, pressure=2e5)])
    oil = ef.Lubricant.newtonian(viscosity=0.01)
    mesh = ef.film_mesh(geom, 96, 24)
    psi = np.radians(-30.0)
    e = eps * geom.radial_clearance * np.array([np.cos(psi), np.sin(psi)])
    forward = ef.solve_film(mesh, geom, oil, eccentricity=e, speed=300.0)
    W = -forward.force
    eq = ef.static_equilibrium(mesh, geom, oil, load=W, speed=300.0)
    assert eq.residual < 1e-6  # the bar on the force balance
    assert np.linalg.norm(eq.solution.force + W) / np.linalg.norm(W) < 1e-6
    # the film force is a smooth, invertible map of the position: recover it
    assert eq.eccentricity == pytest.approx(e, abs=1e-4 * eps * geom.radial_clearance + 1e-12)
    assert eq.eccentricity_ratio == pytest.approx(eps, rel=1e-4)


def test_equilibrium_eccentricity_grows_with_load():
    geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=24e-6,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
    oil = ef.Lubricant.newtonian(viscosity=0.008)
    mesh = ef.film_mesh(geom, 96, 24)
    omega = 3000 * 2 * np.pi / 60
    eps = [ef.static_equilibrium(mesh, geom, oil, load=(0.0, W), speed=omega).eccentricity_ratio
           for W in (1e3, 8e3, 3e4)]
    assert eps[0] < eps[1] < eps[2] < 1.0
    # heavier load: smaller attitude angle (Raimondi-Boyd trend)
    att = [ef.static_equilibrium(mesh, geom, oil, load=(0.0, W), speed=omega).attitude_angle
           for W in (1e3, 3e4)]
    assert att[1] < att[0]


# ---- bad input ------------------------------------------------------------------------

def test_geometry_rejects_bad_values():
    with pytest.raises(ValueError, match="radial_clearance"):
        ef.BearingGeometry(diameter=0.05, width=0.02, radial_clearance=-1e-6)
    with pytest.raises(ValueError, match="diameter"):
        ef.BearingGeometry(diameter=float("nan"), width=0.02, radial_clearance=1e-5)
    with pytest.raises(ValueError, match="does not fit"):
        ef.BearingGeometry(diameter=0.05, width=0.02, radial_clearance=1e-5,
                           supply=[ef.SupplyHole(angle=0.0, diameter=5e-3, z=0.009)])
    with pytest.raises(TypeError, match="supply"):
        ef.BearingGeometry(diameter=0.05, width=0.02, radial_clearance=1e-5, supply=["hole"])
    with pytest.raises(ValueError, match="SupplyHole.diameter"):
        ef.SupplyHole(angle=0.0, diameter=0.0)


def test_solver_rejects_bad_input(rb_bearing):
    geom, oil = rb_bearing
    mesh = ef.film_mesh(geom, 24, 8)
    with pytest.raises(ValueError, match="cavitation"):
        ef.solve_film(mesh, geom, oil, eccentricity=(0.0, 0.0), speed=1.0, cavitation="elrod")
    with pytest.raises(ValueError, match="load"):
        ef.static_equilibrium(mesh, geom, oil, load=(np.nan, 1.0), speed=1.0)
    with pytest.raises(ValueError, match="touches"):
        ef.solve_film(mesh, geom, oil, eccentricity=(1.01e-4, 0.0), speed=1.0)
    other = ef.BearingGeometry(diameter=0.2, width=0.1, radial_clearance=1e-4)
    with pytest.raises(ValueError, match="does not fit"):
        ef.solve_film(mesh, other, oil, eccentricity=(0.0, 0.0), speed=1.0)
    with pytest.raises(ValueError, match="n_axial"):
        ef.film_mesh(geom, 24, 0)
    with pytest.raises(ValueError, match="axial_grading"):
        ef.film_mesh(geom, 24, 8, axial_grading=1.5)
    with pytest.raises(ValueError, match="viscosity"):
        ef.Lubricant.newtonian(viscosity=-1.0)
    strip = ef.rectangle_mesh(0.01, 0.01, 4, 4)
    with pytest.raises(ValueError, match="unknown boundary 'x2'"):
        ef.solve_reynolds(strip, gap=1e-5, speed=1.0, viscosity=0.01, pressure_bc={"x2": 0.0})


def test_nonconvergence_reports_history(rb_bearing):
    geom, oil = rb_bearing
    mesh = ef.film_mesh(geom, 60, 20)
    with pytest.raises(ef.ConvergenceError, match="did not converge") as info:
        ef.solve_film(mesh, geom, oil, eccentricity=(0.6e-4, 0.0), speed=OMEGA, max_iter=1,
                      tol=1e-14)
    assert len(info.value.history.residuals) >= 2


def test_nested_start_cuts_fine_iterations():
    geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=24e-6,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
    oil = ef.Lubricant.newtonian(viscosity=0.008)
    mesh = ef.film_mesh(geom, 240, 60)
    cold = ef.solve_film(mesh, geom, oil, eccentricity=(0, 0.8 * 24e-6), speed=314.16, nested=False)
    warm = ef.solve_film(mesh, geom, oil, eccentricity=(0, 0.8 * 24e-6), speed=314.16, nested=True)
    # the same discrete solution (both to the Newton tolerance)
    assert warm.p_max == pytest.approx(cold.p_max, rel=1e-9)
    assert warm.history.iterations < cold.history.iterations  # measured 4 against 9
    assert warm.extras["coarse_newton_iterations"] > 0


def _cells_deg(mesh, geom):
    x = np.unique(np.round(mesh.mesh.p[0], 12))
    return np.degrees(0.5 * (x[1:] + x[:-1]) / geom.radius), np.degrees(np.diff(x) / geom.radius)


@pytest.mark.parametrize("zone_deg", [(0.0, 180.0), (300.0, 60.0)])
def test_circumferential_zone_refines_where_asked(zone_deg):
    geom = ef.BearingGeometry(diameter=0.05, width=0.02, radial_clearance=25e-6)
    mesh = ef.film_mesh(geom, 64, 4, circumferential_zone=np.radians(zone_deg),
                        circumferential_refinement=3.0)
    mid, width = _cells_deg(mesh, geom)
    assert width.size == 64 and width.sum() == pytest.approx(360.0, rel=1e-9)  # 1e-12 m rounding
    inside = (mid - zone_deg[0]) % 360.0 <= (zone_deg[1] - zone_deg[0]) % 360.0
    ahead = (mid - zone_deg[0]) % 360.0 - (zone_deg[1] - zone_deg[0]) % 360.0
    far = ~inside & (ahead > 60.0) & (360.0 - (mid - zone_deg[0]) % 360.0 > 60.0)
    # uniform in the zone and outside the ramps, the ratio asked for (the density's
    # equidistribution on a 64-per-cell sampling: 1e-3 relative)
    assert width[inside].max() / width[inside].min() == pytest.approx(1.0, abs=2e-3)
    assert width[far].min() / width[inside].max() == pytest.approx(3.0, rel=2e-3)
    # neighbouring cells differ by at most about a third (the 60-degree half-cosine ramp)
    assert np.max(np.abs(np.diff(np.r_[width, width[0]])) / width) < 0.35
    # the nested start's coarser mesh keeps the zone
    coarse = mesh._cache.spec.coarser()
    mid_c, width_c = _cells_deg(coarse, geom)
    inside_c = (mid_c - zone_deg[0]) % 360.0 <= (zone_deg[1] - zone_deg[0]) % 360.0
    assert width_c.size == 32 and width_c[inside_c].max() < 0.5 * width_c.max()


def test_circumferential_zone_rejects_bad_input():
    geom = ef.BearingGeometry(diameter=0.05, width=0.02, radial_clearance=25e-6)
    with pytest.raises(ValueError, match="circumferential_refinement must be a finite number >= 1, "
                                         "got 0.5"):
        ef.film_mesh(geom, 24, 4, circumferential_zone=(0.0, 1.0), circumferential_refinement=0.5)
    with pytest.raises(ValueError, match="circumferential_zone must be two finite angles"):
        ef.film_mesh(geom, 24, 4, circumferential_zone=(0.0, np.nan), circumferential_refinement=2)
    with pytest.raises(ValueError, match="circumferential_zone must be two finite angles"):
        ef.film_mesh(geom, 24, 4, circumferential_zone=(0.0, 1.0, 2.0), circumferential_refinement=2)
    # refinement 1 is the uniform mesh, the zone ignored
    a = ef.film_mesh(geom, 24, 4, circumferential_zone=(0.0, 1.0))
    np.testing.assert_array_equal(a.mesh.p, ef.film_mesh(geom, 24, 4).mesh.p)
