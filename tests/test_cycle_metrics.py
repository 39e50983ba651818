"""Where the extremes of a film are, its contact areas, line gaps, edge flows and friction
split, per film and over a load cycle; the kinds of the cycle scalars; the figures."""

import importlib.util

import numpy as np
import pytest
from scipy.optimize import brentq

import ehdfem as ef
from ehdfem.cases.summary import RESULT_UNITS, format_table, unit_of
from ehdfem.contact import ContactModel
from ehdfem.ehd.load_cycle import (
    KINDS,
    LEGACY_KINDS,
    METRIC_SERIES,
    LoadCycle,
    kind_of,
    metric_keys,
    run_load_cycle,
)
from ehdfem.film.results import ASPERITY_AREA_FRACTION, film_metrics, negative_area
from ehdfem.running_in.loop import RunningInRecord
from ehdfem.running_in.summary import STEP_METRICS, step_history, summarize

C = 24e-6
HAVE_MPL = importlib.util.find_spec("matplotlib") is not None
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def rig():
    """The test rig's bearing without supply features (the gap is c - e cos(phi - phi_e))."""
    geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=C)
    contact = ContactModel.from_surfaces(0.13e-6, 0.28e-6, 0.05, 1e-3, 210e9, 0.3, 210e9, 0.3,
                                         boundary_friction=0.02)
    return geom, ef.Lubricant.newtonian(viscosity=0.008), contact


# ---------------------------------------------------------------------------------------------
# one film


def test_negative_area_is_exact_for_linear_fields(rig):
    """On a P1 mesh a field linear in z is its own interpolant: the area where it is
    negative is a band of the film, to rounding (cells cut with one and with two
    vertices below zero)."""
    geom, _, _ = rig
    mesh = ef.film_mesh(geom, 24, 6)
    L = 2 * np.pi * geom.radius
    z_lin = mesh.z - 0.3 * geom.width / 2  # zero at z = 0.15 B, off the grid lines
    assert negative_area(mesh, z_lin) == pytest.approx((0.5 + 0.15) * geom.width * L, rel=1e-12)
    assert negative_area(mesh, -z_lin) == pytest.approx((0.5 - 0.15) * geom.width * L, rel=1e-12)
    assert negative_area(mesh, np.ones(mesh.n_dofs)) == 0.0
    assert negative_area(mesh, -np.ones(mesh.n_dofs)) == pytest.approx(L * geom.width, rel=1e-12)
    with pytest.raises(ValueError, match="values must have shape"):
        negative_area(mesh, np.ones(3))


@pytest.mark.parametrize("n_circ", [96, 192])
def test_overlap_and_asperity_areas_against_the_arc(rig, n_circ):
    """A prescribed position e = c + 0.5 um towards +Y: the mean planes overlap where
    e cos(phi - pi/2) > c, an arc of half-angle alpha = arccos(c / e) over the whole
    width, area 2 alpha R B. The P1 gap misplaces each end of the arc by at most its
    interpolation error over the slope, dphi^2 max|h''| / (8 |h'|) = dphi^2 cos(alpha) /
    (8 sin(alpha)) (h'' <= e, h' = e sin(alpha) at the ends)."""
    geom, oil, contact = rig
    mesh = ef.film_mesh(geom, n_circ, 8)
    e = C + 0.5e-6
    sol = ef.solve_film(mesh, geom, oil, eccentricity=(0.0, e), speed=10.0,
                        options=ef.FilmOptions(contact=contact))
    m = film_metrics(sol)
    alpha = np.arccos(C / e)
    exact = 2 * alpha * geom.radius * geom.width
    dphi = 2 * np.pi / n_circ
    bound = dphi**2 / (8 * np.tan(alpha)) / alpha  # relative: shift of both ends over alpha
    assert abs(m["contact_area"] / exact - 1) < bound  # measured 3.8e-3 (96), 1.8e-3 (192)
    assert m["contact_area"] == negative_area(mesh, sol.gap)
    # the asperity pressure is a decreasing function of the gap: it exceeds 1 % of the
    # specific load where the gap is below h_f, pc(h_f) = 0.01 abs(F) / (D B), an arc again
    specific = np.linalg.norm(sol.force) / (geom.diameter * geom.width)
    h_f = brentq(lambda h: contact.pressure(h) - ASPERITY_AREA_FRACTION * specific, C - e, 5e-6)
    exact_c = 2 * np.arccos((C - h_f) / e) * geom.radius * geom.width
    # from the nodal (lumped-projected) asperity pressure: second order, measured +8.6 %
    # at 96, +2.0 % at 192 and +0.37 % at 384 cells around
    assert abs(m["asperity_area"] / exact_c - 1) < {96: 0.2, 192: 0.05}[n_circ]
    # where: the gap is smallest on the load line, at a node; the peak asperity pressure
    # at the quadrature point nearest it (within a cell)
    assert m["gap_min_phi"] == pytest.approx(np.pi / 2, abs=1e-12)
    assert abs(m["peak_asperity_pressure_phi"] - np.pi / 2) < dphi
    # aligned: the gap does not vary axially and the mid-plane is reported
    assert m["gap_min_z"] == 0.0 and abs(m["p_max_z"]) < geom.width / 8
    for line in ("mid_plane", "edge_z0", "edge_z1"):
        assert m[f"gap_min_{line}"] == pytest.approx(C - e, rel=1e-12)


def test_positions_and_line_gaps_of_a_tilted_journal(rig):
    """Tilted journal, e(z) = (0, 0.5 c + tY z) with tY B/2 = 0.3 c: the gap is
    c - eY(z) sin(phi), smallest at phi = 90 deg on every axial line, 0.5 c on the
    mid-plane, 0.8 c at z = -B/2 and 0.2 c at z = +B/2 (the film's minimum). The
    nodes lie on phi = 90 deg and on the edges and the mid-plane: exact to rounding."""
    geom, oil, _ = rig
    mesh = ef.film_mesh(geom, 48, 8)
    tY = 0.3 * C / (geom.width / 2)
    sol = ef.solve_film(mesh, geom, oil, eccentricity=(0.0, 0.5 * C), speed=300.0,
                        options=ef.FilmOptions(tilt=(0.0, tY)))
    m = film_metrics(sol)
    for key, value in (("mid_plane", 0.5 * C), ("edge_z0", 0.8 * C), ("edge_z1", 0.2 * C)):
        assert m[f"gap_min_{key}"] == pytest.approx(value, rel=1e-9), key
        assert m[f"gap_min_{key}_phi"] == pytest.approx(np.pi / 2, abs=1e-12), key
    assert m["gap_min_z"] == pytest.approx(geom.width / 2, rel=1e-12)
    assert m["gap_min_phi"] == pytest.approx(np.pi / 2, abs=1e-12)
    # the largest pressure: the argmax of the nodal field, towards the closer edge
    k = int(np.argmax(sol.pressure))
    assert (m["p_max_phi"], m["p_max_z"]) == (np.mod(mesh.phi[k], 2 * np.pi), mesh.z[k])
    assert 0.0 < m["p_max_z"] < geom.width / 2
    # the edge flows are the film's, and sum to its side flow
    assert m["side_flow_z0"] + m["side_flow_z1"] == pytest.approx(sol.side_flow, rel=1e-12)
    assert m["side_flow_z1"] != pytest.approx(m["side_flow_z0"], rel=1e-3)  # not symmetric
    assert np.isnan(m["peak_asperity_pressure_phi"]) and m["asperity_area"] == 0.0
    assert m["contact_area"] == 0.0


# ---------------------------------------------------------------------------------------------
# a load cycle in mixed lubrication


@pytest.fixture(scope="module")
def cycle(rig):
    """A pulsating load of 2 to 40 kN at 20 Hz and 1000 rpm: mixed lubrication, the mean
    planes overlapping at the peak."""
    _, oil, contact = rig
    geom = ef.BearingGeometry(diameter=0.0478, width=0.0172, radial_clearance=C,
                              supply=[ef.SupplyHole(angle=-np.pi / 2, diameter=5e-3, pressure=3e5)])
    mesh = ef.film_mesh(geom, 32, 6)
    cyc = LoadCycle.pulsating(peak=40e3, minimum=2e3, frequency=20.0, speed=1000 * np.pi / 30)
    n = 12
    res = run_load_cycle(mesh, geom, oil, cyc, n_steps=n, max_cycles=12, periodic_tol=1e-5,
                         scheme="euler", options=ef.FilmOptions(contact=contact),
                         snapshot_times=[k * cyc.period / n for k in (3, 6, 9)])
    return mesh, geom, res


def test_cycle_series_are_the_films_metrics(cycle):
    """Each step's recorded positions, areas, line gaps and flows are film_metrics of that
    step's film (the snapshots); the friction split sums to the total."""
    mesh, geom, res = cycle
    assert res.peak_asperity_pressure.max() > 0  # in mixed lubrication
    n = len(res.time) - 1
    for k in (3, 6, 9):
        sol = res.snapshots[float(k * res.time[-1] / n)]
        m = film_metrics(sol)
        for name, v in m.items():
            np.testing.assert_equal(getattr(res, name)[k], v, err_msg=name)
        assert res.friction_torque_hydrodynamic[k] == sol.friction_torque_hydrodynamic
    tot = res.friction_torque_hydrodynamic + res.friction_torque_asperity
    np.testing.assert_allclose(tot, res.friction_torque, rtol=1e-12)
    np.testing.assert_allclose(res.side_flow_z0 + res.side_flow_z1, res.side_flow, rtol=1e-12,
                               atol=1e-12 * np.abs(res.side_flow).max())
    np.testing.assert_allclose(res.gap_min_ratio, res.gap_min / C, rtol=1e-15)
    for name in METRIC_SERIES:
        assert getattr(res, name).shape == res.time.shape, name


def test_cycle_mass_balance_by_edges(cycle):
    """Over the periodic cycle the volume supplied minus the volumes through the two edges
    equals the change of the film content: to the Newton tolerance (backward Euler's
    rectangle rule, the same as the per-step balance), far below the volume through the
    boundaries."""
    _, _, res = cycle
    s = res.summary()
    supply = s["supply_volume_cycle_integral"]
    out = s["side_volume_z0_cycle_integral"] + s["side_volume_z1_cycle_integral"]
    assert abs(s["flow_balance_cycle_integral"]) < 1e-8  # measured 3.4e-12
    dt = np.diff(res.time)
    gross = np.sum((np.abs(res.side_flow_z0) + np.abs(res.side_flow_z1))[1:] * dt)
    assert abs(supply - out - s["film_content_change_cycle_integral"]) < 1e-7 * gross
    # the means of the edge flows: sum to the side flow's (the legacy key)
    assert s["side_flow_z0_cycle_mean"] + s["side_flow_z1_cycle_mean"] == pytest.approx(
        s["side_flow"], rel=1e-9)


def test_cycle_summary_labels_every_scalar(cycle):
    _, _, res = cycle
    s = res.summary()
    kinds = s["kinds"]
    for k in s:
        if k in ("history", "kinds"):
            continue
        assert k in kinds, k
        assert kinds[k] in KINDS + ("run",), (k, kinds[k])
        if kind_of(k) is not None:
            assert kinds[k] == kind_of(k)
    # the older keys are aliases of the suffixed ones
    for legacy, new in (("gap_min", "gap_min_cycle_min"), ("p_max", "p_max_cycle_max"),
                        ("eccentricity_ratio", "eccentricity_ratio_cycle_max"),
                        ("friction_torque", "friction_torque_cycle_mean"),
                        ("friction_torque_asperity", "friction_torque_asperity_cycle_mean"),
                        ("supply_flow", "supply_flow_cycle_mean"),
                        ("peak_asperity_pressure", "peak_asperity_pressure_cycle_max"),
                        ("asperity_load_share", "asperity_load_share_cycle_max"),
                        ("mass_balance", "mass_balance_cycle_integral")):
        assert s[legacy] == s[new], legacy
        assert LEGACY_KINDS[legacy] == kind_of(new)
    # where and when: the cycle extreme's step
    k = int(np.argmin(res.gap_min))
    assert s["gap_min_cycle_min_time"] == res.time[k]
    assert (s["gap_min_cycle_min_phi"], s["gap_min_cycle_min_z"]) == (res.gap_min_phi[k],
                                                                    res.gap_min_z[k])
    k = int(np.argmax(res.peak_asperity_pressure))
    assert s["peak_asperity_pressure_cycle_max_phi"] == res.peak_asperity_pressure_phi[k]
    assert s["gap_min_mid_plane_cycle_min"] == res.gap_min_mid_plane.min()
    assert s["gap_min_final"] == res.gap_min[-1]
    assert s["contact_area_cycle_max"] == res.contact_area.max() > 0
    assert set(s) - {"history", "kinds"} - set(LEGACY_KINDS) == set(metric_keys())
    for k in metric_keys():
        assert k in RESULT_UNITS and RESULT_UNITS[k] == unit_of(k)
    assert unit_of("gap_min_edge_z1_cycle_min_phi") == "rad"
    assert unit_of("side_flow_z0_cycle_mean") == "m^3/s"
    assert unit_of("contact_area_cycle_max_final") == "m^2"


def test_gap_ratio_of_a_rigid_aligned_bearing(cycle):
    """Rigid and aligned: the smallest gap over c is 1 - eccentricity ratio, up to the
    journal's attitude between two nodes: c eps (1 - cos(dphi / 2)) <= c dphi^2 / 8."""
    mesh, _, res = cycle
    dphi = np.diff(np.unique(np.round(np.mod(mesh.phi, 2 * np.pi), 12))).max()
    diff = res.gap_min_ratio - (1 - res.eccentricity_ratio)
    assert np.all(diff >= -1e-12) and np.all(diff <= dphi**2 / 8)


@pytest.mark.skipif(not HAVE_MPL, reason="matplotlib is not installed")
def test_cycle_figures_are_written(cycle, tmp_path):
    from ehdfem import plot

    _, _, res = cycle
    hist = res.summary()["history"]
    paths = [plot.plot_load_diagram(res.load, tmp_path / "load.png", time=res.time),
             plot.plot_cycle_extremes(hist, tmp_path / "extremes.png", marks=[0.005]),
             plot.plot_orbit(res.eccentricity, C, tmp_path / "orbit.png", load=res.load)]
    for p in paths:
        assert p.read_bytes()[:8] == PNG_MAGIC
    with pytest.raises(ValueError, match="load must have shape"):
        plot.plot_load_diagram(np.ones(3), tmp_path / "bad.png")


# ---------------------------------------------------------------------------------------------
# running-in: the per-step metrics


def _record(step, metrics, mesh):
    return RunningInRecord(step=step, point=0, point_name="p", operating_time=60.0 * (step + 1),
                           duration=60.0, peak_asperity_pressure=1e6, asperity_load_share=0.1,
                           gap_min=1e-7, p_max=1e8, friction_power=10.0, friction_torque=0.1,
                           max_wear_depth=1e-7 * (step + 1), max_increment=1e-7, worn_volume=0.0,
                           cycles=2, wear=np.full(mesh.n_dofs, 1e-7 * (step + 1)), metrics=metrics)


def test_running_in_history_and_summary_carry_the_step_metrics(cycle):
    mesh, _, res = cycle
    from ehdfem.running_in.loop import Criteria, OperatingPoint

    m = res.metrics()
    later = {k: v * 0.5 for k, v in m.items()}
    records = [_record(0, m, mesh), _record(1, later, mesh), _record(2, {}, mesh)]  # 2: old checkpoint
    hist = step_history(mesh, records)
    for k in STEP_METRICS:
        assert hist[k] == [m[k], later[k], None], k
    point = OperatingPoint(cycle=LoadCycle.pulsating(1e3, 0.0, 80.0, 30.0), duration=180.0)
    out = summarize(mesh, records[:2], (point,), Criteria())
    for k in STEP_METRICS:
        assert out[f"{k}_first"] == m[k] and out[f"{k}_final"] == later[k]
        assert out["kinds"][f"{k}_final"].startswith("final step, cycle_")
    assert out["kinds"]["gap_min"] == "final step, cycle_min"
    assert out["kinds"]["friction_power_first"] == "first step, cycle_mean"
    # the per-step table shows the line gaps, areas, friction split and flows
    summary = {"kind": "running_in", "name": "x", "source": None, "files": {},
               "results": {**out, "history": step_history(mesh, records[:2])}}
    text = format_table(summary, ".")
    for head in ("h mid (um)", "h -B/2 (um)", "A h<0 (mm2)", "M_h (N m)", "M_c (N m)", "Q +B/2"):
        assert head in text
    assert "mid-plane gap (cycle min), last" in text


def test_vtu_series_carries_the_metrics_as_field_data(cycle, tmp_path):
    """Each VTU of a snapshot series holds its film's metrics as field data (one value
    each, read back as written; XDMF has no field data)."""
    import meshio

    from ehdfem.io import read_vtu_series, write_solution_series

    _, _, res = cycle
    sols = sorted(res.snapshots.items())
    index = write_solution_series(tmp_path / "cycle", sols, file_format="pvd",
                                  field_data=film_metrics)
    assert len(read_vtu_series(index)) == len(sols)
    for j, (_, sol) in enumerate(sols):
        fd = meshio.read(tmp_path / f"cycle_{j:04d}.vtu").field_data
        for k, v in film_metrics(sol).items():
            np.testing.assert_equal(float(fd[k][0]), v, err_msg=k)
