"""Every documentation example runs and reproduces its key numbers."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "docs" / "examples"


def load(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_ex01_finite_bearing():
    ex = load("ex01_finite_bearing")
    # Raimondi-Boyd to the table's three digits
    assert ex.sommerfeld == pytest.approx(0.121, rel=4e-3)
    assert ex.attitude_deg == pytest.approx(50.58, abs=0.1)


def test_ex02_long_bearing_jfo():
    ex = load("ex02_long_bearing_jfo")
    assert ex.load_error < 2e-4  # second order: 8e-5 at 240 cells


def test_ex03_stribeck():
    ex = load("ex03_stribeck")
    k = int(np.argmin(ex.mu))
    assert 0 < k < len(ex.mu) - 1
    assert ex.share[0] > 0.8 and ex.share[-1] < 1e-10


def test_ex04_short_bearing():
    ex = load("ex04_short_bearing")
    # Ocvirk's attitude angle at eps = 0.3: atan(pi sqrt(1 - 0.09) / 1.2) = 68.178 deg
    assert ex.ocvirk_attitude_deg == pytest.approx(68.178, abs=1e-3)
    # the short-bearing theory's error is O((L/D)^2); measured slope 1.95
    assert abs(ex.rate - 2.0) < 0.1
    assert np.all(np.diff(ex.attitude_error_deg) < 0)
    # narrowest bearing: Ocvirk to 1 % (theory term ~1e-3 + mesh error ~2e-3)
    assert ex.load_ratio[-1] == pytest.approx(1.0, abs=0.01)
    assert ex.p_max_ratio[-1] == pytest.approx(1.0, abs=0.01)


def test_ex05_greenwood_tripp():
    ex = load("ex05_greenwood_tripp")
    # against the defining integral (quadrature ~1e-13)
    assert ex.F52_error < 1e-9 and ex.F2_error < 1e-9
    # closed form F_5/2(0) = 2^(3/4) Gamma(7/4) / sqrt(2 pi) = 0.6166342...
    assert ex.F52[0] == pytest.approx(0.61663422, rel=1e-8)
    assert ex.F2[0] == pytest.approx(0.5, rel=1e-14)
    # hand calculation for the rig's surfaces at gap = sigma: 3.48 MPa
    assert ex.p_c[2] == pytest.approx(ex.p_c_at_sigma_hand, rel=1e-12)
    assert ex.p_c[2] == pytest.approx(3.483e6, rel=1e-3)
    assert 0.10 < ex.fit_shortfall_0 < 0.12 and 0.73 < ex.fit_shortfall_3 < 0.75


def test_ex06_timoshenko_shaft():
    ex = load("ex06_timoshenko_shaft")
    # the IIE element is exact at the nodes: closed forms to round-off
    assert ex.centre == pytest.approx(ex.centre_bending + ex.centre_shear, rel=1e-10)
    assert ex.bow == pytest.approx(ex.bow_bending + ex.bow_shear, rel=1e-10)
    # L/D ~ 1: shear is 67 % of the centre deflection and 73 % of the bow
    assert 0.6 < ex.shear_share_centre < 0.75 and 0.65 < ex.shear_share_bow < 0.8


def test_ex07_rotating_load():
    ex = load("ex07_rotating_load")
    # synchronous load = static bearing, to discretisation error (measured 2.3e-3)
    assert ex.synchronous_eccentricity_ratio == pytest.approx(ex.static_eccentricity_ratio, abs=5e-3)
    # half-speed load: not carried, the journal sinks like a non-rotating one
    assert np.all(np.diff(ex.half_speed_eccentricity_ratio) > 0)
    assert ex.squeeze_difference[1] < 0.02
    assert ex.squeeze_difference[1] < ex.squeeze_difference[0] / 2.5  # measured 3.9x


def test_ex08_load_cycle_mass():
    ex = load("ex08_load_cycle_mass")
    assert abs(ex.jfo_mass_balance) < 1e-6  # Newton tolerance (measured 9e-13)
    assert abs(ex.jfo_flow_imbalance) < 1e-4  # periodicity tolerance (measured 2e-8)
    assert abs(ex.reynolds_flow_imbalance) > 0.5  # Swift-Stieber makes oil (measured -1.46)
    assert ex.step_of_peak_load < ex.step_of_min_gap


def test_ex09_running_in():
    ex = load("ex09_running_in")
    assert np.all(np.diff(ex.peak_asperity_pressure) < 0)  # monotone fall
    assert ex.peak_asperity_pressure[-1] < ex.peak_asperity_pressure[0] / 3
    assert ex.edge_plus == pytest.approx(ex.edge_minus, rel=0.01)  # symmetric bearing
    assert ex.mid_plane < 0.05 * ex.edge_plus  # edges, not the mid-plane (measured 3 %)
    assert np.all(np.diff(ex.operating_time) > 0)


def test_ex10_vtu_paraview(tmp_path, monkeypatch):
    monkeypatch.setenv("EHDFEM_EXAMPLES_OUT", str(tmp_path))
    ex = load("ex10_vtu_paraview")
    assert ex.plane.parent == tmp_path / "ex10_output" and ex.cylinder.exists()
    # binary VTU keeps float64: exact round trip
    assert max(ex.field_errors.values()) < 1e-12
    assert ex.n_points == ex.mesh.mesh.p.shape[1]


def test_ex11_nested_start():
    ex = load("ex11_nested_start")
    assert [r["dofs"] for r in ex.rows] == [3720, 14640, 53280]
    assert ex.plain_its[-1] >= ex.plain_its[0] + 3             # no local rounds: 7 -> 12
    assert max(r["cold_its"] for r in ex.rows) <= 6            # measured 6, 5, 5
    assert max(r["nested_its"] for r in ex.rows) <= 4          # measured 4, 2, 3


def test_ex13_heat_balance():
    ex = load("ex13_heat_balance")
    # secant stop at 0.01 K: within 0.01 K of brentq's root (1e-4 K), measured 1e-3 K
    assert abs(ex.heat.effective_temperature - ex.root) < 0.02
    assert ex.energy_error < 1e-3                              # measured 1.1e-5
    assert ex.heat.iterations <= 5 < ex.brentq_solves          # measured 4 and 7
    assert 90.0 < ex.heat.effective_temperature < ex.heat.outlet_temperature


def test_ex14_main_bearing_groove():
    ex = load("ex14_main_bearing_groove")
    assert abs(ex.mass_balance) < 1e-6  # Newton tolerance; measured 2e-11
    assert abs(ex.flow_imbalance) < 1e-4  # content change over the cycle; measured 5e-11
    assert ex.edge_asymmetry < 1e-9  # mirror-symmetric lands
    assert ex.full_fraction_grooved > 0.85 and ex.full_fraction_plain < 0.6  # 91 % vs 52 %
    assert ex.grooved.periodic


def test_ex15_big_end_crank_train(tmp_path, monkeypatch):
    monkeypatch.setenv("EHDFEM_EXAMPLES_OUT", str(tmp_path))
    ex = load("ex15_big_end_crank_train")
    # the table as specified: 100 bar at about 370 deg
    assert ex.peak_pressure_bar == pytest.approx(100.0, abs=1.0) and abs(ex.peak_angle_deg - 370) <= 3
    assert ex.gas_error < 1e-12  # p A / cos(beta) along the rod, round-off (measured 1e-16)
    assert ex.work_error < 1e-6  # crank work = gas work, trapezoid O(h^2) (measured 7e-9)
    assert 8.0 < ex.imep_bar < 20.0  # a turbocharged petrol engine at full load (measured 13.2)
    assert abs(ex.largest_load_direction_deg) < 5.0 and 360 < ex.largest_load_deg < 380
    assert ex.res.periodic and ex.min_gap_um > 0.0 and ex.e_fire[0] > 0.5
    # the drilling returns to where it started: two turns against the rod, quad to 1e-12 rad
    assert ex.turns == pytest.approx(2.0, abs=1e-9)
    # oil conserved step by step: Newton tolerance 1e-9 on nodal residuals (measured 1.5e-12);
    # mean supply = mean side flow to the content's periodicity 1e-3 (measured 1.1e-4)
    assert abs(ex.res.mass_balance) < 1e-8 and ex.flow_error < 1e-3
    assert ex.film_full_min > 0.5  # the fed film keeps oil (measured 0.60 of the clearance)
    # the heat balance to 0.25 K: energy error below 0.25 K / (g - T_in ~ 30 K) (measured 7e-4)
    assert ex.energy_error < 1e-2 and ex.T_in < ex.T_eff < ex.T_out
    # where the balance lands (measured 120.9 degC, T_out 151.8 degC): it converges to 0.25 K,
    # so a root more than 1 K away means the film's friction or flow has changed
    assert ex.T_eff == pytest.approx(120.9, abs=1.0) and ex.T_out == pytest.approx(151.8, abs=2.0)
    # warm starts: every evaluation after the first needs at most 2 cycles (measured [3, 2, 2, 2])
    assert max(ex.cycles_per_evaluation[1:]) <= 2
    # polar diagram, orbit and h_min map, when matplotlib is there
    assert len(ex.pictures) == (3 if importlib.util.find_spec("matplotlib") else 0)
    assert all(p.exists() for p in ex.pictures)


def test_every_example_is_tested():
    names = {p.stem for p in EXAMPLES.glob("ex*.py")}
    tested = {n.removeprefix("test_") for n in globals() if n.startswith("test_ex")}
    assert names == tested


def test_ex12_where_the_contact_is():
    ex = load("ex12_where_the_contact_is")
    assert ex.line_gaps["edge_z1"] == pytest.approx(0.2, abs=1e-9)  # exact at the nodes
    # the overlap area within the P1 bound of the arc's ends (measured -3.8e-3, -1.8e-3)
    assert abs(ex.errors[0]) < 1.3e-2 and abs(ex.errors[1]) < 3.2e-3


def test_ex16_memory_estimate():
    ex = load("ex16_memory_estimate")
    # the fill model's fit gives 0.97 to 1.01 of the measured fill (3.5e3 ... 4.6e5 dofs)
    assert 0.9 < ex.fill_ratio < 1.1
    # issue 24: 10.6 GB after 3.5 min, not yet the peak
    assert ex.issue["direct"].total > 10.6e9 and ex.issue["amg"].total > 0.5 * 10.6e9
    assert ex.estimate.total == pytest.approx(sum(ex.estimate.parts.values()))
    assert ex.small.load > 0


def test_ex17_load_transfer():
    ex = load("ex17_load_transfer")
    assert max(ex.force_error.values()) < 1e-12  # rows of both transfers sum to 1
    # both transfers of the fine film, and the distributed one of the coarse film, give the
    # same mid-plane deflection (measured within 0.7 %); the nodal one of the coarse film
    # does not (+3.5 %, +1.8 %)
    for name in ("rod_coarse", "rod_graded_3"):
        ref = ex.fine_mid_um[name, "distributed"]
        assert ex.fine_mid_um[name, "nodal"] == pytest.approx(ref, rel=0.005)
        assert ex.mid_um[name, "distributed"] == pytest.approx(ref, rel=0.01)
    # the edge compliance under housing refinement: x 1.37 nodal, x 1.08 distributed
    assert ex.growth["nodal"] > 1.3 and ex.growth["distributed"] < 1.12


def test_ex18_periodic_start():
    ex = load("ex18_periodic_start")
    # measured 1.92 against 3.12 Newton iterations per step (0.62): the orbit's start is
    # as good as the cycle is periodic; 2/3 leaves room for another machine's round-off
    assert ex.its_orbit <= 2.0 / 3.0 * ex.its_final
    # the same cycle from either start, to the Newton tolerance (measured 8e-10)
    assert ex.p_diff < 1e-6
    assert ex.with_orbit.orbit is not None and len(ex.with_orbit.orbit) == 25


def test_ex19_narrow_film_band_lu():
    ex = load("ex19_narrow_film_band_lu")
    assert ex.band_lus == ex.all_lus and min(ex.all_lus) >= 1
    assert ex.difference < 1e-12  # the same films as SuperLU's (measured 1.9e-15)
    # Raimondi and Boyd at eps = 0.6 (the grid's error: the load -0.46 %)
    assert ex.sommerfeld[ex.k] == pytest.approx(0.121, rel=0.01)
    assert ex.attitude[ex.k] == pytest.approx(50.58, abs=0.2)



def test_ex20_compact_active_set():
    ex = load("ex20_compact_active_set")
    hc, hg = ex.hc, ex.hg
    # the same iterates as the general steps (measured: 6 iterations each, residuals equal
    # to 1e-15 relative but the last, which is round-off in both)
    assert hc.iterations == hg.iterations == len(hc.residuals) - 1
    # one band LU or one update per step (measured 4 and 2)
    assert hc.band_factorizations + hc.lu_updates == hc.iterations
    assert ex.difference < 1e-12  # measured 4.8e-15
