"""Piezoviscous oil in the film: the Newton's pressure Jacobian and the rig's peak load.

The test-rig case ``studies/testrig/ehd_peak_load.toml`` carries the Roelands law
(Z from the sae_0w20 preset's alpha = 1.5e-8 1/Pa at 100 degC) and Patir-Cheng
flow factors. The Reynolds residual R(p) = K(eta(p)) p + G - C_up (s gap) then
depends on p through the viscosity in K; its Jacobian is K + the pressure
Jacobian of :meth:`ehdfem.ehd.instant.BearingFilm.pressure_jacobian`.
"""

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from ehdfem.cases import load_case, parse_case
from ehdfem.cases.build import (
    bearing_from_case,
    contact_from_case,
    elastic_from_case,
    film_options_from_case,
)
from ehdfem.ehd.instant import BearingFilm, ehd_equilibrium

ROOT = Path(__file__).resolve().parents[1]
PEAK = ROOT / "studies" / "testrig" / "ehd_peak_load.toml"


@pytest.fixture(scope="module")
def rig():
    case = load_case(PEAK)
    geom, oil, mesh = bearing_from_case(case)
    return case, geom, oil, mesh


def _film(rig, *, flow_factors: bool, pressure_law: str = "roelands", density_law=None,
          previous=None, dt=None, shear_thinning=True):
    case, geom, oil, mesh = rig
    contact = contact_from_case(case)
    contact = type(contact)(**{**contact.__dict__, "flow_factors": flow_factors})
    density_law = oil.density_law if density_law is None else density_law
    if pressure_law != oil.pressure_law or density_law != oil.density_law or not shear_thinning:
        oil = type(oil).sae_0w20(case.operating.temperature_C, pressure_law=pressure_law,
                                 density_law=density_law, shear_thinning=shear_thinning)
    options = film_options_from_case(case, mesh, contact)
    return BearingFilm(mesh, geom, oil, speed=case.operating.speed, options=options,
                       previous=previous, dt=dt)


def _pressure(mesh, peak: float) -> np.ndarray:
    """A smooth, positive film pressure with an edge peak near the load line, Pa."""
    phi, z = mesh.phi, mesh.z
    width = z.max() - z.min()
    bump = np.exp(-((phi - np.pi / 2) / 0.4) ** 2) * (1.0 + 2.0 * (2.0 * z / width) ** 2)
    return 1e5 + peak * bump / bump.max()


@pytest.mark.parametrize("flow_factors, density_law, transient", [
    (False, "constant", False), (True, "constant", False),
    (False, "dowson_higginson", False), (True, "dowson_higginson", True)])
def test_pressure_jacobian_matches_central_differences(rig, flow_factors, density_law, transient):
    """Roelands viscosity, and the Dowson-Higginson density in the Poiseuille, Couette,
    shear flow and (transient) storage terms."""
    mesh = rig[3]
    previous = SimpleNamespace(film_content_nodal=np.full(mesh.n_dofs, 1e-12)) if transient else None
    film = _film(rig, flow_factors=flow_factors, density_law=density_law, previous=previous,
                 dt=1e-5 if transient else None)
    mesh, c = film.mesh, film.geom.radial_clearance
    e = (0.0, 0.97 * c)  # m: gaps down to 0.7 um, where the flow factor is far from 1
    p = _pressure(mesh, 400e6)
    s = np.zeros_like(p)
    st = film.state(e, p)
    J = st.prob.K + film.pressure_jacobian(st, p)
    # a smooth direction (a rough one is dominated by K d): the pressure's shape,
    # modulated around the circumference, Pa
    d = (p - 1e5) * (1.0 + 0.5 * np.sin(3.0 * mesh.phi)) / 400.0
    step = 1e-2  # p +- up to 1.5e4 Pa: far from the clip at p = 0, small against 4e8 Pa

    def residual(x):
        return film.state(e, x).prob.residual(x, s)

    fd = (residual(p + step * d) - residual(p - step * d)) / (2.0 * step)
    # central differences: truncation (step |d|)^2 |R'''| plus rounding eps |R| / (step |d|),
    # 1.4e-10 of max |J d| at this step (7e-9 at a 10 times larger one); 1e-8 leaves margin
    # and still detects a missing 1/phi_x (phi_x falls to 0.76 at the smallest gap)
    np.testing.assert_allclose(J @ d, fd, rtol=0, atol=1e-8 * np.abs(fd).max())
    # the viscosity term is not negligible here: K d alone misses 40 % of the derivative
    assert np.abs(st.prob.K @ d - fd).max() > 0.1 * np.abs(fd).max()


@pytest.mark.parametrize("flow_factors", [False, True])
@pytest.mark.parametrize("density_law", ["constant", "dowson_higginson"])
@pytest.mark.parametrize("transient", [False, True])
def test_journal_columns_match_differences(rig, flow_factors, density_law, transient):
    """dR/d(e/c) of the rig's film: Roelands, the Cross shear thinning of the preset
    (eta(|U| / h) depends on the gap: 2 % of the steady column), and the
    Dowson-Higginson density (rho/rho_0 up to 1.14 at 400 MPa) in the Poiseuille,
    Couette and storage terms."""
    from ehdfem.ehd.instant import FilmCoupling

    mesh = rig[3]
    previous = SimpleNamespace(film_content_nodal=np.full(mesh.n_dofs, 1e-12)) if transient else None
    film = _film(rig, flow_factors=flow_factors, density_law=density_law,
                 previous=previous, dt=1e-5 if transient else None)
    assert film.oil.shear_thinning
    c = film.geom.radial_clearance
    cpl = FilmCoupling(film, (0.0, 0.97 * c), load=(0.0, 8e4))
    q = cpl.q0
    p = _pressure(mesh, 400e6)
    s = np.where(np.sin(mesh.phi) < -0.5, 0.3, 0.0)  # a void region, where the density is rho_0
    prob = cpl.problem(q, p)
    if density_law != "constant":
        assert cpl.state_of(prob).density_q.max() > 1.1
    dR = cpl.jacobians(prob, p, s, q)[0]
    for k in range(2):
        h = 1e-6
        qp, qm = q.copy(), q.copy()
        qp[k] += h
        qm[k] -= h
        fd = (cpl.problem(qp, p).residual(p, s) - cpl.problem(qm, p).residual(p, s)) / (2 * h)
        # central differences at h = 1e-6 c: truncation ~ (h / gap)^2 with gap >= 0.03 c,
        # measured <= 9e-10; a missing density factor or shear-thinning term is >= 1e-4
        assert np.linalg.norm(fd - dR[:, k]) / np.linalg.norm(fd) < 1e-6


def _peak_load(case):
    geom, oil, mesh = bearing_from_case(case)
    contact = contact_from_case(case)
    elastic, _ = elastic_from_case(case, mesh)
    options = film_options_from_case(case, mesh, contact)
    return ehd_equilibrium(mesh, geom, oil, np.asarray(case.operating.load), case.operating.speed,
                           elastic, cavitation=case.operating.cavitation, options=options)


@pytest.mark.slow
def test_rig_peak_load_converges_with_roelands():
    """The rig at 80 kN with the shaft and the rod: Roelands and flow factors against neither.

    Both solves: 167 s on 2 shared cores, up to 10 min for the first on busy ones (the
    load continuation takes small steps near the full load).
    """
    case = load_case(PEAK)
    assert case.lubricant.pressure_law == "roelands" and case.contact.flow_factors
    r = _peak_load(case)
    s = r.summary()
    assert r.continuation[-1] == ("load", 1.0)
    # the last Newton (at the full load, warm from 99.9 %): measured 13 iterations
    assert r.solution.history.iterations <= 20
    assert 300e6 < s["p_max"] < 500e6  # measured 441 MPa, at z = 6.8 mm (near the edge)
    assert abs(s["gap_min_z"]) == pytest.approx(8.6e-3, rel=1e-9)  # the edge node

    data = {**case.to_dict()}
    data["lubricant"] = {**data["lubricant"], "pressure_law": "none"}
    data["contact"] = {**data["contact"], "flow_factors": False}
    rigid_oil = _peak_load(parse_case(data, source=str(PEAK)))
    s0 = rigid_oil.summary()
    # the viscosity rises at the edge peak and carries more of the load in the film:
    # measured gap_min -0.27 um against -0.56 um, peak asperity pressure 35 against
    # 121 MPa, asperity share of the load 0.08 % against 0.9 %
    assert s["gap_min"] > s0["gap_min"] + 0.2e-6
    assert s["peak_asperity_pressure"] < 0.5 * s0["peak_asperity_pressure"]
    assert s["asperity_load"] < 0.2 * s0["asperity_load"]


def test_active_set_steps_bound_and_the_monotone_retry():
    """NewtonSettings.active_set_growth*: a full active-set step is taken up to 1e3 times
    the first residual (at least 1); on the retry of a film nonlinear in p that did not
    converge (``monotone``) only below the last residual."""
    from ehdfem.film.newton import _active_set_bound
    from ehdfem.linalg.settings import NewtonSettings, SolverSettings

    state = SimpleNamespace(residuals=[0.5, 0.2], monotone=False)
    film = SimpleNamespace(settings=SolverSettings())
    assert _active_set_bound(film, state) == pytest.approx(1e3)  # max(first, 1) x 1e3
    state.monotone = True
    assert _active_set_bound(film, state) == pytest.approx(0.2)
    loose = SimpleNamespace(settings=SolverSettings(newton=NewtonSettings(active_set_growth_nonlinear=10.0)))
    assert _active_set_bound(loose, state) == pytest.approx(2.0)


def test_a_creeping_first_attempt_of_a_nonlinear_film_stops_early():
    """_stalled: 8 steps shorter than 1e-2 that cut the residual by under 10 % end the first
    attempt of a film nonlinear in p (the monotone retry follows); never a linear film's,
    a retry's, or a film that still converges."""
    from ehdfem.film.newton import _stalled

    film = SimpleNamespace(coupling=SimpleNamespace(pressure_dependent=True))
    creeping = SimpleNamespace(monotone=False, n_start=1, steps=[1e-3] * 8,
                               residuals=[1.0] + [0.99] * 8)
    assert _stalled(film, creeping)
    assert not _stalled(SimpleNamespace(coupling=SimpleNamespace(pressure_dependent=False)), creeping)
    assert not _stalled(film, SimpleNamespace(**{**creeping.__dict__, "monotone": True}))
    falling = SimpleNamespace(monotone=False, n_start=1, steps=[1e-3] * 8,
                              residuals=[1.0] + [0.5] * 8)
    assert not _stalled(film, falling)
    short = SimpleNamespace(monotone=False, n_start=1, steps=[1e-3] * 7, residuals=[1.0] * 8)
    assert not _stalled(film, short)


def test_a_warm_start_at_the_solution_is_the_solution(rig):
    """A Roelands film warm-started from its own solution: no Newton step.

    The film's coefficients (viscosity, density, flow factors) must be those of the warm
    start's pressure: evaluated at p = 0 the start's scaled residual is of order 1e-1
    and the first Newton step is wasted (every time step of a load cycle paid for it).
    """
    from ehdfem.ehd.instant import solve_film

    case, geom, oil, mesh = rig
    options = film_options_from_case(case, mesh, contact_from_case(case))
    e = (0.0, 0.9 * geom.radial_clearance)
    sol = solve_film(mesh, geom, oil, e, case.operating.speed, options=options, tol=1e-9)
    assert sol.p_max > 30e6  # measured 41 MPa: the viscosity there 1.6 times eta(0)
    again = solve_film(mesh, geom, oil, e, case.operating.speed, options=options, tol=1e-9,
                       initial=sol)
    # the start is the converged iterate: its residual is the first solve's last (<= 1e-9)
    assert again.history.iterations == 0
    assert again.history.residuals[0] <= 1e-9
    np.testing.assert_array_equal(again.pressure, sol.pressure)
